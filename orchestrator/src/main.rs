//! `orchestrator`: launches swarms, publishes their missions, records them.
//! It computes no control input. See ARCHITECTURE.md.

mod cleanup;
mod ground;
mod launch;
mod recorder;
mod summary;
mod up;

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use shared::scenario::ClockMode;
use shared::signal::Termination;

#[derive(Parser)]
#[command(about = "swarmpass: quadrotor swarms through chokepoints, one process per vehicle")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Launch a swarm on a scenario and fly it to the end.
    Up {
        /// Scenario file (TOML), e.g. scenarios/los-follow.toml.
        scenario: PathBuf,
        /// Run directory (default: runs/<scenario>-<timestamp>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Clock mode (default: the scenario's, normally lock-step).
        #[arg(long, value_enum)]
        clock: Option<ClockMode>,
        /// Where the `world` and `agent` binaries are (default: beside this one).
        #[arg(long)]
        bin_dir: Option<PathBuf>,
    },
    /// Check a scenario file without flying it.
    Check { scenario: PathBuf },
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    match run(Cli::parse()) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        Cmd::Up {
            scenario,
            out,
            clock,
            bin_dir,
        } => {
            let term = Termination::install()?;
            let s = up::up(
                up::UpArgs {
                    scenario,
                    out,
                    clock,
                    bin_dir,
                },
                term,
            )?;
            print_summary(&s);
            Ok(if s.outcome == "completed" {
                ExitCode::SUCCESS
            } else {
                ExitCode::FAILURE
            })
        }
        Cmd::Check { scenario } => {
            let s = shared::scenario::Scenario::load(&scenario)?;
            println!(
                "{}: ok ({} vehicles, {} goals)",
                scenario.display(),
                s.vehicles.len(),
                s.goal_list().len()
            );
            Ok(ExitCode::SUCCESS)
        }
    }
}

fn print_summary(s: &summary::Summary) {
    println!("{}: {}", s.scenario, s.outcome);
    println!(
        "  {} goal(s) reached in {} steps ({:.2} s simulated, {:.2} s wall, {:.1}x real time)",
        s.goals_reached,
        s.steps,
        s.sim_time_s,
        s.wall_time_s,
        s.sim_time_s / s.wall_time_s.max(1e-9)
    );
    let metres = |x: Option<f64>| x.map_or("-".to_string(), |m| format!("{m:.3} m"));
    println!(
        "  collisions: {}   min separation: {}   min obstacle clearance: {}",
        s.collisions.len(),
        metres(s.min_separation_m),
        metres(s.min_obstacle_clearance_m)
    );
    for a in &s.agents {
        println!(
            "  agent {:>2} (pid {:>7}): attribute {:>2}  max tracking error {:.3} m  final {:.3} m  [{}]",
            a.id,
            a.pid,
            a.final_attribute,
            a.max_tracking_error_m,
            a.final_tracking_error_m,
            a.exit
        );
    }
    println!("  run directory: {}", s.run_dir);
}
