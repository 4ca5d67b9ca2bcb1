//! Every bundled scenario on quadrotors in the air: wind of 0, 0.5, 1 and
//! 2 m/s (gusts a third of it, the heading drawn per seed), downwash, and
//! sensor noise 0, 1x and 2x an outdoor figure, a few seeds each, in
//! lock-step: outcome, steps against the same scenario in still air,
//! minimum separation and minimum obstacle clearance.

use std::path::Path;

use anyhow::{Context, Result};

use super::fly;

const SCENARIOS: [&str; 5] = [
    "los-follow",
    "los-chokepoint",
    "containment",
    "containment-turn",
    "containment-hexagon",
];
/// Mean wind speeds, m/s.
const WINDS: [f64; 4] = [0.0, 0.5, 1.0, 2.0];
/// Noise as multiples of [`NOISE_1X`].
const NOISE: [f64; 3] = [0.0, 1.0, 2.0];
/// Position (m), velocity (m/s) and range (m) noise at 1x.
const NOISE_1X: (f64, f64, f64) = (0.02, 0.05, 0.01);
/// Seeds, each with its own wind heading (degrees from +x).
const SEEDS: [(u64, f64); 2] = [(1, 30.0), (2, 200.0)];

/// One cell's flights.
#[derive(Default)]
struct Cell {
    runs: usize,
    completed: usize,
    worst_ratio: f64,
    min_separation_m: f64,
    min_clearance_m: f64,
    /// Outcomes other than completed, shortened.
    other: Vec<String>,
}

/// The figures of one run that the table shows.
struct AirRun {
    steps: u64,
    outcome: String,
    separation_m: f64,
    clearance_m: f64,
}

fn environment(wind: f64, noise: f64, seed: u64, heading_deg: f64) -> String {
    let (p, v, r) = NOISE_1X;
    let (s, c) = heading_deg.to_radians().sin_cos();
    format!(
        "\n[environment]\nseed = {seed}\ndownwash = true\nwind = [{}, {}, 0.0]\n\
         gust_std_mps = {}\ngust_time_constant_s = 2.0\nposition_noise_std_m = {}\n\
         velocity_noise_std_mps = {}\nrange_noise_std_m = {}\n",
        wind * c,
        wind * s,
        wind / 3.0,
        noise * p,
        noise * v,
        noise * r
    )
}

fn flown(exe: &Path, work: &Path, name: &str, tag: &str, extra: &str) -> Result<AirRun> {
    let file = format!("scenarios/{name}.toml");
    let text = std::fs::read_to_string(&file).with_context(|| file.clone())?;
    let text = text.replace("dynamics = \"kinematic\"", "dynamics = \"quadrotor\"") + extra;
    let scenario = work.join(format!("air-{name}-{tag}.toml"));
    std::fs::write(&scenario, text)?;
    let out = work.join(format!("air-{name}-{tag}"));
    let flight = fly(exe, &scenario, &out, &[])?;
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json"))?)?;
    let _ = std::fs::remove_dir_all(&out);
    Ok(AirRun {
        steps: flight.steps,
        outcome: flight.outcome,
        separation_m: s["min_separation_m"].as_f64().unwrap_or(f64::NAN),
        clearance_m: s["min_obstacle_clearance_m"]
            .as_f64()
            .unwrap_or(f64::INFINITY),
    })
}

impl Cell {
    fn add(&mut self, f: &AirRun, calm_steps: u64) {
        if self.runs == 0 {
            self.min_separation_m = f64::INFINITY;
            self.min_clearance_m = f64::INFINITY;
        }
        self.runs += 1;
        if f.outcome == "completed" {
            self.completed += 1;
            self.worst_ratio = self.worst_ratio.max(f.steps as f64 / calm_steps as f64);
        } else {
            self.other.push(short(&f.outcome));
        }
        self.min_separation_m = self.min_separation_m.min(f.separation_m);
        self.min_clearance_m = self.min_clearance_m.min(f.clearance_m);
    }

    /// Its table row; `steps` in place of the ratio (the calm row).
    fn row(&self, name: &str, wind: &str, noise: &str, steps: Option<&str>) -> String {
        let ratio = match steps {
            Some(s) => s.to_string(),
            None if self.completed > 0 => format!("{:.2}", self.worst_ratio),
            None => "-".into(),
        };
        let clearance = if self.min_clearance_m.is_finite() {
            format!("{:.3}", self.min_clearance_m)
        } else {
            "-".into()
        };
        format!(
            "| {name} | {wind} | {noise} | {}/{} | {ratio} | {:.3} | {clearance} | {} |\n",
            self.completed,
            self.runs,
            self.min_separation_m,
            self.other.join("; ")
        )
    }
}

/// The outcome's first 90 characters (the verdict and its reason).
fn short(outcome: &str) -> String {
    outcome.chars().take(90).collect()
}

/// The sweep's table.
pub(super) fn table(exe: &Path, work: &Path) -> Result<String> {
    let mut t = String::from(
        "| scenario | wind m/s | noise | completed | steps / calm (worst) | min separation m | \
         min surface clearance m | other outcomes |\n|---|---|---|---|---|---|---|---|\n",
    );
    for name in SCENARIOS {
        let calm = flown(exe, work, name, "calm", "")?;
        let mut still = Cell::default();
        still.add(&calm, calm.steps);
        let steps = format!("{} steps", calm.steps);
        t.push_str(&still.row(name, "still air", "none", Some(&steps)));
        for wind in WINDS {
            for noise in NOISE {
                let mut cell = Cell::default();
                for (seed, heading) in SEEDS {
                    let tag = format!("w{wind}-n{noise}-s{seed}");
                    let f = flown(
                        exe,
                        work,
                        name,
                        &tag,
                        &environment(wind, noise, seed, heading),
                    )?;
                    eprintln!("air {name} {tag}: {} in {} steps", f.outcome, f.steps);
                    cell.add(&f, calm.steps);
                }
                t.push_str(&cell.row(name, &wind.to_string(), &format!("{noise}x"), None));
            }
        }
    }
    Ok(t)
}
