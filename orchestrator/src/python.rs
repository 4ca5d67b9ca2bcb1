//! A Python method as the orchestrator launches it: its source checked
//! with the scenario before anything starts (`check`, `up`), and what each
//! Python vehicle's agent is told: the source as written beside the
//! original scenario (agents read the run directory's copy, beside which
//! a relative `[python] file` is not), and where to leave the words of its
//! method's failure for the recorder (`crate::reason::last_words_file`).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use model::scenario::{PythonEntry, Scenario};
use runtime::python::Refusal;

/// Reads and checks scenario `path` as `check` and `up` do: the schema,
/// the world's checks, and a Python method's source.
pub fn load(path: &Path) -> Result<Scenario> {
    let scenario = Scenario::load_with(path, world::validate)?;
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    scenario.check_python(path, &text, |source, class| {
        runtime::python::check_source(source, class).map_err(|r| match r {
            Refusal::File(why) => (PythonEntry::File, why),
            Refusal::Class(why) => (PythonEntry::Class, why),
        })
    })?;
    Ok(scenario)
}

/// What the Python vehicles' agents are started with.
#[derive(Debug, Clone, Default)]
pub struct PythonLaunch {
    /// The source, absolute.
    source: Option<PathBuf>,
    /// Which vehicles fly it, by id.
    flies: Vec<bool>,
}

impl PythonLaunch {
    /// For `scenario`, read from `path` (the original, not the copy).
    pub fn new(scenario: &Scenario, path: &Path) -> Self {
        let source = scenario.python.as_ref().map(|p| {
            let s = p.get_ref().source(path);
            std::path::absolute(&s).unwrap_or(s)
        });
        let flies = (0..scenario.vehicles.len() as u32)
            .map(|i| scenario.flies_python(i))
            .collect();
        Self { source, flies }
    }

    /// The extra arguments of agent `id`, whose run directory is `dir`.
    pub fn agent_args(&self, dir: &Path, id: usize) -> Vec<String> {
        match (&self.source, self.flies.get(id)) {
            (Some(source), Some(true)) => vec![
                "--python-file".into(),
                source.display().to_string(),
                "--last-words".into(),
                crate::reason::last_words_file(&dir.join("logs"), id as u32)
                    .display()
                    .to_string(),
            ],
            _ => Vec::new(),
        }
    }
}
