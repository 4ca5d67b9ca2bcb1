//! `orchestrator plot`: thesis-style PNG figures of a run.
//!
//! [`run_dir::plot_run`] reads a run directory (`trace.csv`, `scenario.toml`,
//! `summary.json`) and [`render`] writes four figures into it:
//! `top.png` (x–y paths, obstacles, goals, swarm hull snapshots),
//! `tracking_error.png` (one panel per follower), `leader_velocity.png`
//! (vx, vy, vz of the current leader) and `separation.png` (minimum
//! vehicle–vehicle distance and vehicle–obstacle clearance).
//!
//! Text is drawn with DejaVu Sans embedded in the binary (via the `dejavu`
//! crate, licence in `orchestrator/licenses/`), so no system font libraries
//! are needed. `cargo test --release -p swarmpass-orchestrator -- --ignored
//! --nocapture plot_bench` times a 5,000-step run.

mod data;
mod decimate;
#[cfg(test)]
mod demo;
mod font;
mod frame;
mod layout;
pub mod run_dir;
mod separation;
mod style;
#[cfg(test)]
mod tests;
mod top;
mod trace;
mod tracking;
mod velocity;

use std::path::{Path, PathBuf};

pub use trace::read_trace_csv;

use crate::trace::TraceRow;

/// Box obstacle, metres: as the scenario gives it, corners before the yaw
/// and the yaw about the vertical axis through its centre.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub yaw_deg: f64,
}

impl Obstacle {
    fn centre(&self) -> [f64; 3] {
        std::array::from_fn(|i| 0.5 * (self.min[i] + self.max[i]))
    }

    /// `p` in the box's own frame (its corners at `min` and `max`).
    pub fn to_local(&self, p: &[f64; 3]) -> [f64; 3] {
        let c = self.centre();
        let (s, k) = self.yaw_deg.to_radians().sin_cos();
        let (dx, dy) = (p[0] - c[0], p[1] - c[1]);
        [c[0] + k * dx + s * dy, c[1] - s * dx + k * dy, p[2]]
    }

    /// The footprint's four corners in x–y, in order round the box.
    pub fn corners_xy(&self) -> [(f64, f64); 4] {
        let c = self.centre();
        let (s, k) = self.yaw_deg.to_radians().sin_cos();
        let local = [
            (self.min[0], self.min[1]),
            (self.max[0], self.min[1]),
            (self.max[0], self.max[1]),
            (self.min[0], self.max[1]),
        ];
        local.map(|(x, y)| {
            let (dx, dy) = (x - c[0], y - c[1]);
            (c[0] + k * dx - s * dy, c[1] + s * dx + k * dy)
        })
    }
}

/// Role of a vehicle at one step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize)]
pub enum Role {
    #[serde(rename = "leader")]
    Leader,
    #[serde(rename = "follower")]
    Follower,
    /// Virtual leader of containment runs (`id = u32::MAX`); not a vehicle.
    #[serde(rename = "virtual")]
    VirtualLeader,
}

/// One agent at one step: its `trace.csv` row and the role the plot
/// draws it in (the trace has no role column; `run_dir::roles` derives it).
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub row: TraceRow,
    pub role: Role,
}

impl std::ops::Deref for Sample {
    type Target = TraceRow;

    fn deref(&self) -> &TraceRow {
        &self.row
    }
}

/// An event of `summary.json` as the figures mark it, e.g.
/// `formation_change` / `"spread -> line"` (`run_dir::events` labels them).
#[derive(Debug, Clone, PartialEq)]
pub struct EventLabel {
    pub step: u64,
    pub kind: String,
    pub label: String,
}

/// Everything the figures are drawn from.
#[derive(Debug, Clone, PartialEq)]
pub struct PlotInput {
    pub title: String,
    pub obstacles: Vec<Obstacle>,
    pub goals: Vec<[f64; 3]>,
    pub collision_radius: f64,
    pub rows: Vec<Sample>,
    pub events: Vec<EventLabel>,
    pub dt: f64,
    /// Vehicles that stopped flying (lost, or crashed): id -> the first
    /// step they no longer fly at. The trace keeps their rows (a body
    /// stays where it stopped), the swarm's outline leaves them out.
    pub gone: std::collections::BTreeMap<u32, u64>,
}

impl PlotInput {
    /// Whether vehicle `id` still flies at `step`.
    pub fn flies(&self, id: u32, step: u64) -> bool {
        self.gone.get(&id).is_none_or(|&from| step < from)
    }
}

#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("{}: {source}", path.display())]
    Io {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(transparent)]
    Trace(#[from] crate::trace::TraceError),
    #[error("nothing to plot: the input has no rows")]
    Empty,
    #[error("cannot load the embedded font: {0}")]
    Font(String),
    #[error("drawing failed: {0}")]
    Draw(String),
}

impl<E: std::error::Error + Send + Sync> From<plotters::drawing::DrawingAreaErrorKind<E>>
    for PlotError
{
    fn from(e: plotters::drawing::DrawingAreaErrorKind<E>) -> Self {
        PlotError::Draw(e.to_string())
    }
}

/// Width of every figure, px.
pub const FIGURE_WIDTH: u32 = 1600;
/// Size of `top.png`, px.
pub const TOP_SIZE: (u32, u32) = (FIGURE_WIDTH, 1000);
/// Size of `leader_velocity.png`, px.
pub const VELOCITY_SIZE: (u32, u32) = (FIGURE_WIDTH, 1000);
/// Size of `separation.png`, px.
pub const SEPARATION_SIZE: (u32, u32) = (FIGURE_WIDTH, 900);

/// Size of `tracking_error.png` for `followers` follower panels: 1600 wide,
/// at least 1000 high, growing so every panel stays legible.
#[cfg(test)]
pub fn tracking_size(followers: usize) -> (u32, u32) {
    tracking::canvas_size(followers)
}

type Job = fn(&data::Prepared, &Path) -> Result<(), PlotError>;

/// Render the four figures into `out_dir` (created if missing) and return
/// their paths: `top.png`, `tracking_error.png`, `leader_velocity.png`,
/// `separation.png`.
pub fn render(input: &PlotInput, out_dir: &Path) -> Result<Vec<PathBuf>, PlotError> {
    if input.rows.is_empty() {
        return Err(PlotError::Empty);
    }
    font::ensure_registered()?;
    std::fs::create_dir_all(out_dir).map_err(|source| PlotError::Io {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let prepared = data::Prepared::new(input);
    let jobs: [(&str, Job); 4] = [
        ("top.png", top::draw),
        ("tracking_error.png", tracking::draw),
        ("leader_velocity.png", velocity::draw),
        ("separation.png", separation::draw),
    ];
    let paths: Vec<PathBuf> = jobs.iter().map(|(name, _)| out_dir.join(name)).collect();
    std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .iter()
            .zip(&paths)
            .map(|((_, job), path)| scope.spawn(|| job(&prepared, path)))
            .collect();
        handles
            .into_iter()
            .try_for_each(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
    })?;
    Ok(paths)
}
