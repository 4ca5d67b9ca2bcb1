//! `orchestrator gen`: writes runnable scenarios, so that a swarm of any
//! size needs no hand-written file.

pub mod containment;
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
    /// Formation-containment: L leaders on a regular polygon around F
    /// followers, the topology and its weights derived; by default through
    /// a gap the swarm must narrow to about 60 % of its width to pass.
    Containment {
        #[arg(long, value_parser = clap::value_parser!(u16).range(3..))]
        leaders: u16,
        #[arg(long, default_value_t = 0)]
        followers: u16,
        /// The gap's width, m, or `none` for no chokepoint.
        #[arg(long, value_parser = parse_gap)]
        gap: Option<GapArg>,
        /// Turn by this many degrees at the first goal towards a second.
        #[arg(long, allow_hyphen_values = true)]
        turn: Option<f64>,
    },
}

/// `--gap W` or `--gap none`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum GapArg {
    None,
    Width(f64),
}

fn parse_gap(s: &str) -> Result<GapArg, String> {
    if s == "none" {
        return Ok(GapArg::None);
    }
    match s.parse::<f64>() {
        Ok(w) if w.is_finite() && w > 0.0 => Ok(GapArg::Width(w)),
        _ => Err(format!(
            "`{s}` is neither a width in metres (> 0) nor `none`"
        )),
    }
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
        Generated::Containment {
            leaders,
            followers,
            gap,
            turn,
        } => containment::scenario(&containment::Request {
            leaders: *leaders,
            followers: *followers,
            gap: match gap {
                None => Some(None),
                Some(GapArg::None) => None,
                Some(GapArg::Width(w)) => Some(Some(*w)),
            },
            turn_deg: *turn,
        }),
    }
}

/// Writes the scenario to `args.out`, or to standard output, once it
/// passes `check` (a containment swarm of fewer than 4 vehicles, say, is
/// refused here with check's reason).
pub fn run(args: &GenArgs) -> Result<()> {
    let text = scenario(&args.what);
    model::scenario::Scenario::parse_with(&text, "generated scenario", world::validate)
        .context("the generated scenario does not pass check")?;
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

/// The generated containment swarms the bench flies in its lock-step
/// table (6 + 26 and 8 + 56, each through the gap sized for it), written
/// into `work`: (row name, scenario file).
pub fn bench_containment(work: &std::path::Path) -> Result<Vec<(String, PathBuf)>> {
    let mut cases = Vec::new();
    for (leaders, followers) in [(6, 26), (8, 56)] {
        let path = work.join(format!("containment-{leaders}x{followers}.toml"));
        let text = containment::scenario(&containment::Request {
            leaders,
            followers,
            gap: Some(None),
            turn_deg: None,
        });
        std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
        cases.push((format!("containment {leaders} + {followers} (gen)"), path));
    }
    Ok(cases)
}
