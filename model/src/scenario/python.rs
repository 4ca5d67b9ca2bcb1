//! The `[python]` table: a swarm method written in Python (its file,
//! class and settings), which vehicles fly it, and the check of the source
//! itself (`orchestrator check` and `up`), whose Python half the caller
//! runs (`runtime::python::check_source`: this crate starts no process).

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use super::validate::finding;
use super::{Finding, MethodKind, Scenario, ScenarioError};

/// Which entry of `[python]` a refusal of the source is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PythonEntry {
    File,
    Class,
}

/// A method written in Python.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PythonSpec {
    /// The Python source, relative to the scenario file.
    pub file: Spanned<String>,
    /// The class in it that each Python vehicle flies, one instance per
    /// agent.
    pub class: Spanned<String>,
    /// Given to the class as a dict, as written.
    #[serde(default)]
    pub settings: toml::Table,
}

impl PythonSpec {
    /// The source's path, for the scenario at `scenario_file`.
    pub fn source(&self, scenario_file: &Path) -> PathBuf {
        let dir = scenario_file.parent().unwrap_or(Path::new("."));
        dir.join(self.file.get_ref())
    }
}

impl Scenario {
    /// `[python]` exactly when a vehicle flies Python, and every vehicle's
    /// own method of the scenario's family (Python flies as LOS does).
    pub(super) fn validate_python(&self) -> Result<(), Finding> {
        for (i, v) in self.vehicles.iter().enumerate() {
            if let Some(m) = v.get_ref().method
                && m.family() != self.method.family()
            {
                return Err(finding(
                    format!("vehicles[{i}].method"),
                    Some(v.span().start),
                    format!(
                        "{m:?} cannot fly in a swarm of method {:?}: a Python method flies with \
                         LOS vehicles only (containment has no Python form)",
                        self.method
                    ),
                ));
            }
        }
        match (&self.python, self.flies(MethodKind::Python)) {
            (None, true) => Err(finding(
                "python",
                None,
                "a vehicle flies method = \"python\": the [python] table must name its `file` \
                 and `class`",
            )),
            (Some(p), false) => Err(finding(
                "python",
                Some(p.span().start),
                "no vehicle flies method = \"python\"",
            )),
            (Some(p), true) if p.get_ref().class.get_ref().is_empty() => Err(finding(
                "python.class",
                Some(p.get_ref().class.span().start),
                "must name a class",
            )),
            _ => Ok(()),
        }
    }

    /// Checks the Python source of scenario `path` (whose text is `text`),
    /// if it has one: the file exists, then `python` (given the source and
    /// the class) finds it parses and defines the class with `observe`,
    /// `beacon`, `decide` and `failure`. A refusal names the scenario's line
    /// and, where Python gives one, the source's.
    pub fn check_python(
        &self,
        path: &Path,
        text: &str,
        python: impl FnOnce(&Path, &str) -> Result<(), (PythonEntry, String)>,
    ) -> Result<(), ScenarioError> {
        let Some(spec) = &self.python else {
            return Ok(());
        };
        let spec = spec.get_ref();
        let file = path.display().to_string();
        let source = spec.source(path);
        let refusal = if source.is_file() {
            python(&source, spec.class.get_ref()).err()
        } else {
            Some((
                PythonEntry::File,
                format!("no such file: {}", source.display()),
            ))
        };
        let Some((entry, message)) = refusal else {
            return Ok(());
        };
        let (name, at) = match entry {
            PythonEntry::Class => ("python.class", spec.class.span().start),
            PythonEntry::File => ("python.file", spec.file.span().start),
        };
        Err(super::load::locate(
            text,
            &file,
            finding(name, Some(at), message),
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
name = "t"
method = "los"
dt = 0.05
speed = 1.0
goals = [[5.0, 0.0, 2.0]]
[[formations]]
name = "spread"
slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]
[[vehicles]]
position = [0.0, 0.0, 2.0]
[[vehicles]]
position = [-1.0, 0.0, 2.0]
"#;
    const TABLE: &str = "\n[python]\nfile = \"m.py\"\nclass = \"M\"\nsettings = { gain = 2.0 }\n";

    fn parse(text: &str) -> Result<Scenario, ScenarioError> {
        Scenario::parse(text, "t.toml")
    }

    fn second_flies(method: &str) -> String {
        BASE.replacen(
            "position = [-1.0, 0.0, 2.0]",
            &format!("position = [-1.0, 0.0, 2.0]\nmethod = \"{method}\""),
            1,
        )
    }

    #[test]
    fn a_vehicle_of_an_los_swarm_may_fly_python() {
        let s = parse(&format!("{}{TABLE}", second_flies("python"))).unwrap();
        assert_eq!(s.method_of(0), MethodKind::Los);
        assert_eq!(s.method_of(1), MethodKind::Python);
        let spec = s.python.as_ref().unwrap().get_ref();
        assert_eq!(spec.source(Path::new("a/b/t.toml")), Path::new("a/b/m.py"));
        assert_eq!(spec.settings["gain"].as_float(), Some(2.0));
        // A Python swarm flies as LOS does: attribute 1 leads.
        assert!(s.leadership().by_attribute && s.has_lidar(1));
    }

    #[test]
    fn python_needs_its_table_and_the_table_a_python_vehicle() {
        let e = parse(&second_flies("python")).unwrap_err().to_string();
        assert!(
            e.contains("`python`") && e.contains("[python] table"),
            "{e}"
        );
        let e = parse(&format!("{BASE}{TABLE}")).unwrap_err().to_string();
        assert!(
            e.contains("t.toml:15") && e.contains("no vehicle flies"),
            "{e}"
        );
    }

    #[test]
    fn containment_has_no_python_form() {
        let e = parse(&format!("{}{TABLE}", second_flies("containment")))
            .unwrap_err()
            .to_string();
        assert!(e.contains("vehicles[1].method"), "{e}");
    }

    #[test]
    fn a_missing_source_is_named_with_the_scenarios_line() {
        let text = format!("{}{TABLE}", second_flies("python"));
        let s = parse(&text).unwrap();
        let e = s
            .check_python(Path::new("/nowhere/t.toml"), &text, |_, _| Ok(()))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nowhere/t.toml:17") && e.contains("/nowhere/m.py"),
            "{e}"
        );
    }

    #[test]
    fn a_refused_class_is_named_at_the_class_line() {
        let text = format!("{}{TABLE}", second_flies("python"));
        let s = parse(&text).unwrap();
        let here = Path::new(env!("CARGO_MANIFEST_DIR")).join("t.toml");
        // The source must exist for the check to ask Python: this file.
        let s = Scenario {
            python: s.python.map(|p| {
                let mut spec = p.clone().into_inner();
                spec.file = Spanned::new(p.get_ref().file.span(), "Cargo.toml".into());
                Spanned::new(p.span(), spec)
            }),
            ..s
        };
        let e = s
            .check_python(&here, &text, |_, class| {
                Err((PythonEntry::Class, format!("no class {class}")))
            })
            .unwrap_err()
            .to_string();
        assert!(e.contains("t.toml:18") && e.contains("no class M"), "{e}");
    }
}
