//! The `[python]` table: a swarm method written in Python (its file,
//! class and settings), which vehicles fly it, and the check of the
//! source itself (`orchestrator check` and `up`), which runs the same
//! runner the agents run, in its check mode (docs/adding-a-method.md).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde::Deserialize;
use toml::Spanned;

use super::validate::finding;
use super::{Finding, MethodKind, Scenario, ScenarioError};

/// The runner every Python vehicle's agent starts (`python3 -c`), and the
/// `swarmpass` module a method imports its types from: one file, so the
/// check, the agents and a user's own tests read the same definitions.
pub const PYTHON_RUNNER: &str = include_str!("../../python/swarmpass.py");

/// The interpreter: `python3` on the `PATH`, 3.9 or newer (the runner
/// checks), unless `SWARMPASS_PYTHON` names another.
pub fn python_interpreter() -> String {
    std::env::var("SWARMPASS_PYTHON").unwrap_or_else(|_| "python3".into())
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
    /// if it has one: the file exists, parses, defines the class with
    /// `observe`, `beacon`, `decide` and `failure`. A finding names the
    /// scenario's line and, where Python gives one, the source's.
    pub fn check_python(&self, path: &Path, text: &str) -> Result<(), ScenarioError> {
        let Some(spec) = &self.python else {
            return Ok(());
        };
        let spec = spec.get_ref();
        let file = path.display().to_string();
        let source = spec.source(path);
        let at_file = Some(spec.file.span().start);
        if !source.is_file() {
            let f = finding(
                "python.file",
                at_file,
                format!("no such file: {}", source.display()),
            );
            return Err(super::load::locate(text, &file, f));
        }
        match run_check(&source, spec.class.get_ref()) {
            Ok(()) => Ok(()),
            Err(CheckFailure { field, message }) => {
                let at = match field {
                    CheckField::Class => Some(spec.class.span().start),
                    CheckField::File => at_file,
                };
                let name = match field {
                    CheckField::Class => "python.class",
                    CheckField::File => "python.file",
                };
                Err(super::load::locate(text, &file, finding(name, at, message)))
            }
        }
    }
}

/// Which entry of `[python]` a failed check is about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum CheckField {
    File,
    Class,
}

#[derive(Debug)]
struct CheckFailure {
    field: CheckField,
    message: String,
}

/// Runs the runner's check mode on `source` and `class`. Its one line of
/// output is `ok`, or `error<TAB>file|class<TAB>message`.
fn run_check(source: &Path, class: &str) -> Result<(), CheckFailure> {
    let python = python_interpreter();
    let out = Command::new(&python)
        .args(["-c", PYTHON_RUNNER, "check"])
        .arg(source)
        .arg(class)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .map_err(|e| CheckFailure {
            field: CheckField::File,
            message: format!(
                "cannot run `{python}` ({e}): a Python method needs python3 (3.9 or newer) on \
                 the PATH, or SWARMPASS_PYTHON naming one"
            ),
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().unwrap_or("");
    let mut parts = line.splitn(3, '\t');
    match (parts.next(), parts.next(), parts.next()) {
        (Some("ok"), _, _) => Ok(()),
        (Some("error"), Some(field), Some(message)) => Err(CheckFailure {
            field: match field {
                "class" => CheckField::Class,
                _ => CheckField::File,
            },
            message: message.to_string(),
        }),
        _ => Err(CheckFailure {
            field: CheckField::File,
            message: format!(
                "`{python}` could not check it: {}",
                String::from_utf8_lossy(&out.stderr).trim()
            ),
        }),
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
            .check_python(Path::new("/nowhere/t.toml"), &text)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("/nowhere/t.toml:17") && e.contains("/nowhere/m.py"),
            "{e}"
        );
    }
}
