//! Helpers for the end-to-end tests: fly a scenario as real processes and
//! read back its run directory with the orchestrator's own readers
//! (`orchestrator::trace`).

use shared::outcome::Outcome;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

use orchestrator::trace::{self, TraceRow};

use crate::machine::Share;

/// The workspace root.
pub(crate) fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

/// `tests/fixtures/<name>.toml`: a scenario made for one test.
pub(crate) fn fixture_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(format!("{name}.toml"))
}

/// A folder holding `orchestrator`, `world` and `agent`: links to the
/// copies of the three processes that cargo built into this package for the
/// test run (`e2e-*` in tests/Cargo.toml), so the processes flown are always
/// those of the code under test and nothing is built while the tests run.
/// The orchestrator is always told to take its `world` and `agent` from
/// here (`--bin-dir`): beside its own executable are the workspace's.
pub(crate) fn bin_dir() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = run_dir("bin");
        std::fs::create_dir_all(&dir).unwrap();
        for (name, exe) in [
            ("orchestrator", env!("CARGO_BIN_EXE_e2e-orchestrator")),
            ("world", env!("CARGO_BIN_EXE_e2e-world")),
            ("agent", env!("CARGO_BIN_EXE_e2e-agent")),
            ("bridge", env!("CARGO_BIN_EXE_e2e-bridge")),
        ] {
            std::os::unix::fs::symlink(exe, dir.join(name)).unwrap();
        }
        dir
    })
}

/// A finished `orchestrator up`.
pub(crate) struct Run {
    pub dir: PathBuf,
    pub output: Output,
    pub summary: serde_json::Value,
    pub rows: Vec<TraceRow>,
}

impl Run {
    /// The run a finished `orchestrator up` left in `dir`.
    fn load(dir: PathBuf, output: Output) -> Self {
        let summary_text = std::fs::read_to_string(dir.join("summary.json")).unwrap_or_else(|_| {
            panic!(
                "no summary.json in {}\nstdout:\n{}\nstderr:\n{}",
                dir.display(),
                String::from_utf8_lossy(&output.stdout),
                String::from_utf8_lossy(&output.stderr)
            )
        });
        let rows = trace::read(dir.join("trace.csv")).unwrap();
        Run {
            summary: serde_json::from_str(&summary_text).unwrap(),
            dir,
            output,
            rows,
        }
    }

    /// summary.json's outcome; panics if it is not one.
    pub(crate) fn outcome(&self) -> Outcome {
        serde_json::from_value(self.summary["outcome"].clone()).expect("summary.json: outcome")
    }

    /// Rows of vehicle `id`, in step order.
    pub(crate) fn of(&self, id: u32) -> Vec<&TraceRow> {
        self.rows.iter().filter(|r| r.id == id).collect()
    }

    /// Rows of step `step`.
    pub(crate) fn at(&self, step: u64) -> Vec<&TraceRow> {
        self.rows.iter().filter(|r| r.step == step).collect()
    }

    pub(crate) fn events(&self, kind: &str) -> Vec<&serde_json::Value> {
        self.summary["events"]
            .as_array()
            .map(|a| a.iter().filter(|e| e["kind"] == kind).collect())
            .unwrap_or_default()
    }

    pub(crate) fn pids(&self) -> Vec<u32> {
        let agents = self.summary["agents"].as_array().unwrap();
        let mut pids: Vec<u32> = agents
            .iter()
            .map(|a| a["pid"].as_u64().unwrap() as u32)
            .collect();
        pids.push(self.summary["world_pid"].as_u64().unwrap() as u32);
        pids
    }

    pub(crate) fn stderr(&self) -> String {
        String::from_utf8_lossy(&self.output.stderr).into_owned()
    }
}

/// A fresh run directory for `name` under the target folder.
pub(crate) fn run_dir(name: &str) -> PathBuf {
    let dir = root()
        .join("target")
        .join("test-runs")
        .join(format!("{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// `orchestrator <args>` from the workspace root, sharing the machine as
/// its clock needs (`machine`).
pub(crate) fn orchestrator(args: &[&str]) -> Output {
    let share = Share::of(args);
    orchestrator_command(args, &share)
        .output()
        .expect("running the orchestrator")
}

/// `orchestrator <args>` from the workspace root, not yet started, its
/// priority set for `share`.
pub(crate) fn orchestrator_command(args: &[&str], share: &Share) -> Command {
    let mut cmd = Command::new(bin_dir().join("orchestrator"));
    cmd.current_dir(root()).env("RUST_LOG", "warn").args(args);
    share.prepare(&mut cmd);
    cmd
}

/// `up <scenario> --out <dir> --bin-dir <bin_dir()>`, then `extra`.
fn up_args<'a>(scenario: &'a str, dir: &'a str, extra: &[&'a str]) -> Vec<&'a str> {
    let bins = bin_dir().to_str().unwrap();
    let mut args = vec!["up", scenario, "--out", dir, "--bin-dir", bins];
    args.extend_from_slice(extra);
    args
}

/// Flies `scenario` (relative to the workspace root) to its end.
pub(crate) fn up(scenario: &str, name: &str, extra: &[&str]) -> Run {
    let dir = run_dir(name);
    let d = dir.display().to_string();
    let args = up_args(scenario, &d, extra);
    let output = orchestrator(&args);
    Run::load(dir, output)
}

/// Whether a process with `pid` still exists (zombies count as gone).
pub(crate) fn alive(pid: u32) -> bool {
    match std::fs::read_to_string(format!("/proc/{pid}/stat")) {
        Ok(stat) => !stat
            .rsplit(')')
            .next()
            .unwrap_or("")
            .trim_start()
            .starts_with('Z'),
        Err(_) => false,
    }
}

/// Processes whose command line mentions `needle`.
pub(crate) fn processes_mentioning(needle: &str) -> Vec<u32> {
    let mut out = Vec::new();
    for entry in std::fs::read_dir("/proc").unwrap().flatten() {
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        if let Ok(cmd) = std::fs::read(entry.path().join("cmdline"))
            && String::from_utf8_lossy(&cmd).contains(needle)
            && alive(pid)
        {
            out.push(pid);
        }
    }
    out
}

/// A copy of bundled `scenario` with `extra` TOML appended (faults, say),
/// written under the test's run directory; returns its path.
pub(crate) fn scenario_with(scenario: &str, name: &str, extra: &str) -> String {
    let text = std::fs::read_to_string(root().join(scenario)).unwrap();
    let dir = run_dir(&format!("{name}-scenario"));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(Path::new(scenario).file_name().unwrap());
    std::fs::write(&file, format!("{text}\n{extra}\n")).unwrap();
    file.display().to_string()
}

/// An `orchestrator up` flying in the background.
pub(crate) struct Flying {
    pub child: std::process::Child,
    pub dir: PathBuf,
    /// Held until the flight is finished.
    pub share: Share,
}

impl Flying {
    /// The run's name, as `orchestrator ls` shows it: its directory's.
    pub(crate) fn run_name(&self) -> String {
        self.dir.file_name().unwrap().to_string_lossy().into_owned()
    }
}

/// `orchestrator up` started in the background; finish it with [`finish`].
pub(crate) fn spawn_up(scenario: &str, name: &str, extra: &[&str]) -> Flying {
    let dir = run_dir(name);
    let d = dir.display().to_string();
    let args = up_args(scenario, &d, extra);
    let share = Share::of(&args);
    let child = orchestrator_command(&args, &share)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("starting the orchestrator");
    Flying { child, dir, share }
}

/// The run a finished `orchestrator up` (started elsewhere) left in `dir`.
pub(crate) fn load_run(dir: PathBuf, output: Output) -> Run {
    Run::load(dir, output)
}

/// Waits for a background `up` and reads its run directory.
pub(crate) fn finish(flying: Flying) -> Run {
    let output = flying.child.wait_with_output().unwrap();
    Run::load(flying.dir, output)
}

/// `orchestrator ls --json`: the runs flying now.
pub(crate) fn ls() -> Vec<serde_json::Value> {
    let out = orchestrator(&["ls", "--json"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice::<serde_json::Value>(&out.stdout)
        .unwrap()
        .as_array()
        .cloned()
        .unwrap_or_default()
}
