//! The Python runner every Python vehicle's agent starts (`python3 -c`),
//! which is also the `swarmpass` module a method imports its types from:
//! one file (`runtime/python/swarmpass.py`), so the check before a run, the
//! agents and a user's own tests read the same definitions
//! (docs/adding-a-method.md, "Your method in Python").

use std::path::Path;
use std::process::Command;

/// The runner's source, built into every binary.
pub const RUNNER: &str = include_str!("../python/swarmpass.py");

/// The interpreter: `python3` on the `PATH` (3.9 or newer, which the runner
/// checks), unless `SWARMPASS_PYTHON` names another.
pub fn interpreter() -> String {
    std::env::var("SWARMPASS_PYTHON").unwrap_or_else(|_| "python3".into())
}

/// Why the runner refused a source: about its file (missing, a syntax
/// error, an import that raised) or its class (absent, or without one of
/// the four calls); the words name the source's line where Python gives one.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Refusal {
    File(String),
    Class(String),
}

/// Runs the runner's check mode on `source` and `class`. Its one line of
/// output is `ok`, or `error<TAB>file|class<TAB>why`.
pub fn check_source(source: &Path, class: &str) -> Result<(), Refusal> {
    let python = interpreter();
    let out = Command::new(&python)
        .args(["-c", RUNNER, "check"])
        .arg(source)
        .arg(class)
        .env("PYTHONDONTWRITEBYTECODE", "1")
        .output()
        .map_err(|e| {
            Refusal::File(format!(
                "cannot run `{python}` ({e}): a Python method needs python3 (3.9 or newer) on \
                 the PATH, or SWARMPASS_PYTHON naming one"
            ))
        })?;
    let stdout = String::from_utf8_lossy(&out.stdout);
    let line = stdout.lines().last().unwrap_or("");
    let mut parts = line.splitn(3, '\t');
    match (parts.next(), parts.next(), parts.next()) {
        (Some("ok"), _, _) => Ok(()),
        (Some("error"), Some("class"), Some(why)) => Err(Refusal::Class(why.into())),
        (Some("error"), _, Some(why)) => Err(Refusal::File(why.into())),
        _ => Err(Refusal::File(format!(
            "`{python}` could not check it: {}",
            String::from_utf8_lossy(&out.stderr).trim()
        ))),
    }
}
