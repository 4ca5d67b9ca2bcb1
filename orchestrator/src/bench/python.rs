//! What a Python method costs: the CPU per agent-step of the LOS port's
//! followers (`examples/python/los-follow-mixed.toml`: a Rust leader, four
//! Python followers) against the Rust followers of `los-follow`, agent and
//! Python child together. Each agent says its CPU and its reaped
//! children's when it ends (its log's `agent CPU` line); start-up (the
//! interpreter, iceoryx2) is taken out by flying each swarm twice, to the
//! goal and for the first steps only, and dividing the difference by the
//! difference in steps.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};

/// Steps of the short flight.
const SHORT_STEPS: u64 = 40;
/// The followers of los-follow.
const FOLLOWERS: [u32; 4] = [1, 2, 3, 4];

/// One flight's steps and its followers' CPU (own + children), µs.
struct Cost {
    steps: u64,
    cpu_us: u64,
}

/// The CPU figures of agent `id`'s log in run `dir`.
fn agent_cpu(dir: &Path, id: u32) -> Result<u64> {
    let log = std::fs::read_to_string(dir.join(format!("logs/agent-{id}.log")))?;
    let plain = strip_ansi(&log);
    let line = plain
        .lines()
        .rev()
        .find(|l| l.contains("agent CPU"))
        .with_context(|| format!("agent {id} of {} said nothing of its CPU", dir.display()))?;
    let field = |name: &str| -> Option<u64> {
        let at = line.find(&format!("{name}="))? + name.len() + 1;
        line[at..].split_whitespace().next()?.parse().ok()
    };
    Ok(field("cpu_us").unwrap_or(0) + field("children_cpu_us").unwrap_or(0))
}

/// `text` without terminal colour codes (the agents' logs have them).
fn strip_ansi(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut escape = false;
    for c in text.chars() {
        match (escape, c) {
            (false, '\u{1b}') => escape = true,
            (true, 'm') => escape = false,
            (true, _) => {}
            (false, c) => out.push(c),
        }
    }
    out
}

/// Flies `scenario` (in `work`), whole and for [`SHORT_STEPS`].
fn costs(exe: &Path, work: &Path, name: &str, scenario: &Path) -> Result<[Cost; 2]> {
    let text = std::fs::read_to_string(scenario)?;
    let short = work.join(format!("{name}-short.toml"));
    let whole = work.join(format!("{name}.toml"));
    // The copies fly from `work`: a Python source beside the original.
    let dir = std::path::absolute(scenario.parent().unwrap_or(Path::new(".")))?;
    let text = match text.contains("file = \"/") {
        true => text,
        false => text.replace("file = \"", &format!("file = \"{}/", dir.display())),
    };
    std::fs::write(&whole, &text)?;
    std::fs::write(
        &short,
        text.replace("max_steps = 400", &format!("max_steps = {SHORT_STEPS}")),
    )?;
    let fly = |path: &PathBuf, tag: &str| -> Result<Cost> {
        let out = work.join(format!("run-{name}-{tag}"));
        let f = fly_logging_agents(exe, path, &out)?;
        let cpu_us = FOLLOWERS
            .iter()
            .map(|&id| agent_cpu(&out, id))
            .sum::<Result<u64>>()?;
        Ok(Cost {
            steps: f.steps,
            cpu_us,
        })
    };
    Ok([fly(&whole, "whole")?, fly(&short, "short")?])
}

/// [`super::fly`], with the agents' info lines (their CPU) in their logs.
fn fly_logging_agents(exe: &Path, scenario: &Path, out: &Path) -> Result<super::Flight> {
    let started = std::time::Instant::now();
    let status = std::process::Command::new(exe)
        .arg("up")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .env("RUST_LOG", "agent=info")
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()?;
    super::Flight::read(out, started.elapsed().as_secs_f64(), status)
}

/// CPU per follower-step of the flight past the short one, µs.
fn per_step([whole, short]: &[Cost; 2]) -> f64 {
    let steps = whole.steps.saturating_sub(short.steps).max(1) * FOLLOWERS.len() as u64;
    whole.cpu_us.saturating_sub(short.cpu_us) as f64 / steps as f64
}

/// CPU per follower-step of followers flying `hover.py` (the floor of
/// the Python path: its runner, frames and pipes).
fn hovering(exe: &Path, work: &Path) -> Result<f64> {
    let mixed = std::fs::read_to_string("examples/python/los-follow-mixed.toml")?;
    let hover = work.join("hover-src.toml");
    let dir = std::path::absolute("examples/python")?;
    std::fs::write(
        &hover,
        mixed
            .replace("los_follower.py", &format!("{}/hover.py", dir.display()))
            .replace("\"LosFollower\"", "\"Hover\""),
    )?;
    Ok(per_step(&costs(exe, work, "hover", &hover)?))
}

/// The table: CPU per follower-step, Rust and Python, and the difference.
pub(super) fn table(exe: &Path, work: &Path) -> Result<String> {
    let rust = per_step(&costs(
        exe,
        work,
        "rust",
        Path::new("scenarios/los-follow.toml"),
    )?);
    let python = per_step(&costs(
        exe,
        work,
        "python",
        Path::new("examples/python/los-follow-mixed.toml"),
    )?);
    let hover = hovering(exe, work)?;
    let mut t = String::from(
        "| followers | CPU per agent-step µs (agent + Python child) | added by Python µs |\n|---|---|---|\n",
    );
    let _ = writeln!(t, "| Rust (`agent::los`) | {rust:.1} | - |");
    let _ = writeln!(
        t,
        "| Python LOS port (`examples/python/los_follower.py`) | {python:.1} | {:.1} |",
        python - rust
    );
    let _ = writeln!(
        t,
        "| Python doing nothing (`examples/python/hover.py`: the frames and two round trips) | {hover:.1} | {:.1} |",
        hover - rust
    );
    eprintln!(
        "python: {rust:.1} µs Rust, {python:.1} µs Python LOS, {hover:.1} µs Python hover per follower-step"
    );
    Ok(t)
}
