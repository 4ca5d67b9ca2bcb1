//! Reading a scenario file: TOML through serde, then the whole-file checks;
//! a finding gets the file name and the line of the field it names.

use std::path::Path;

use super::{Finding, Scenario, ScenarioError};

impl Scenario {
    /// Reads, parses and validates `path`.
    pub fn load(path: &Path) -> Result<Self, ScenarioError> {
        let (file, text) = read(path)?;
        Self::parse(&text, &file)
    }

    /// Reads and parses `path`, which the orchestrator has loaded (and so
    /// checked) already: the whole-file checks are not run again, the
    /// derived parts are. A swarm's every agent reads the file, and the
    /// checks that compare vehicles with vehicles made each read grow with
    /// the swarm.
    pub fn load_checked(path: &Path) -> Result<Self, ScenarioError> {
        let (file, text) = read(path)?;
        let mut scenario: Scenario = toml::from_str(&text).map_err(|e| ScenarioError::Parse {
            file: file.clone(),
            message: e.to_string().trim_end().to_string(),
        })?;
        crate::containment::derive::derive_scenario_edges(&mut scenario)
            .map_err(|f| locate(&text, &file, f))?;
        Ok(scenario)
    }

    /// [`Scenario::load`] plus the checks of another crate (the world's:
    /// `world::validate`), whose findings get the file and line too.
    pub fn load_with(
        path: &Path,
        check: impl Fn(&Scenario) -> Result<(), Finding>,
    ) -> Result<Self, ScenarioError> {
        let (file, text) = read(path)?;
        Self::parse_with(&text, &file, check)
    }

    /// [`Scenario::parse`] plus `check`.
    pub fn parse_with(
        text: &str,
        file: &str,
        check: impl Fn(&Scenario) -> Result<(), Finding>,
    ) -> Result<Self, ScenarioError> {
        let scenario = Self::parse(text, file)?;
        check(&scenario).map_err(|f| locate(text, file, f))?;
        Ok(scenario)
    }

    /// Parses and validates scenario `text`; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, ScenarioError> {
        let mut scenario: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Parse {
            file: file.into(),
            message: e.to_string().trim_end().to_string(),
        })?;
        // `edges = "auto"` is derived once the rest of the file holds.
        if let Err(f) = scenario
            .validate()
            .and_then(|()| crate::containment::derive::derive_scenario_edges(&mut scenario))
        {
            return Err(locate(text, file, f));
        }
        Ok(scenario)
    }
}

/// The name and text of the file at `path`.
fn read(path: &Path) -> Result<(String, String), ScenarioError> {
    let file = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((file, text)),
        Err(source) => Err(ScenarioError::Read { file, source }),
    }
}

/// `f` as an error of `file` (whose text is `text`), with its line.
pub(super) fn locate(text: &str, file: &str, f: Finding) -> ScenarioError {
    let line =
        f.at.map_or(1, |at| line_of(text, field_offset(text, at, &f.field)));
    ScenarioError::Invalid {
        file: file.into(),
        line,
        field: f.field,
        message: f.message,
    }
}

/// Where the leaf key of `field` (e.g. `position` of `vehicles[2].position`)
/// is written, searching from the element's start `at`; else `at`.
fn field_offset(text: &str, at: usize, field: &str) -> usize {
    let leaf = field.rsplit('.').next().unwrap_or(field);
    let leaf = leaf.split('[').next().unwrap_or(leaf);
    if leaf.is_empty() || !field.contains('.') {
        return at;
    }
    let window = &text[at.min(text.len())..(at + 2000).min(text.len())];
    window.find(leaf).map_or(at, |i| at + i)
}

/// 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text[..at.min(text.len())].matches('\n').count() + 1
}
