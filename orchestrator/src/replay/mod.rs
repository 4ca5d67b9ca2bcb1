//! `orchestrator replay <run-dir>`: serves a finished run to Foxglove over
//! its WebSocket protocol, with play, pause, speed and seek (the feature
//! `view`, as `up --live`).
//!
//! The run's flight.mcap is played as recorded; a run without one is
//! recorded afresh, in memory, from its trace.csv and scenario.toml
//! (`from_trace`). Serves until interrupted (Ctrl-C).

#[cfg(feature = "view")]
pub(crate) mod from_trace;
#[cfg(feature = "view")]
pub(crate) mod player;
#[cfg(feature = "view")]
mod serve;

use std::net::SocketAddr;
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;

use crate::flight_record::DEFAULT_ADDR;

/// `orchestrator replay`'s arguments.
#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// A run directory left by `orchestrator up`.
    pub run_dir: PathBuf,
    /// Where to serve (port 0 picks a free one).
    #[arg(long, default_value = DEFAULT_ADDR)]
    pub addr: SocketAddr,
}

/// Serves the run until interrupted.
pub fn run(args: &ReplayArgs) -> Result<ExitCode> {
    #[cfg(feature = "view")]
    return serve::run(args);
    #[cfg(not(feature = "view"))]
    anyhow::bail!(
        "replay of {} needs the Foxglove view, which this orchestrator was built without: {}",
        args.run_dir.display(),
        crate::flight_record::BUILD_VIEW
    )
}
