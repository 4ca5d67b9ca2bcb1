//! `orchestrator gen`: writes runnable scenarios, so that a swarm of any
//! size needs no hand-written file.

pub mod grid;

use std::path::PathBuf;

use anyhow::{Context, Result};

/// What `gen` writes.
#[derive(Debug, clap::Subcommand)]
pub enum Generated {
    /// An LOS swarm: a leader and N − 1 followers in a grid behind it
    /// (the bench's `grid-N`).
    Grid {
        /// Vehicles in the swarm: a leader and at least one follower.
        #[arg(value_parser = clap::value_parser!(u64).range(2..))]
        n: u64,
    },
}

/// `orchestrator gen <what> [-o FILE]`.
#[derive(Debug, clap::Args)]
pub struct GenArgs {
    #[command(subcommand)]
    pub what: Generated,
    /// Write the scenario to this file instead of standard output.
    #[arg(short = 'o', long = "out", global = true)]
    pub out: Option<PathBuf>,
}

/// The scenario `what` describes, as TOML.
pub fn scenario(what: &Generated) -> String {
    match what {
        Generated::Grid { n } => grid::scenario(*n as usize),
    }
}

/// Writes the scenario to `args.out`, or to standard output.
pub fn run(args: &GenArgs) -> Result<()> {
    let text = scenario(&args.what);
    match &args.out {
        Some(path) => {
            std::fs::write(path, text).with_context(|| format!("writing {}", path.display()))
        }
        None => {
            print!("{text}");
            Ok(())
        }
    }
}
