//! `orchestrator`: launches swarms, publishes their missions, records them.
//! This file parses the command line and dispatches to the library
//! (`orchestrator::*`). It computes no control input. See ARCHITECTURE.md.

// Timing processes is this crate's job; it decides nothing (clippy.toml).
#![allow(clippy::disallowed_methods)]

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Result;
use clap::{Parser, Subcommand};
use orchestrator::{bench, generate, plot, profile, registry, replay, up};
use runtime::signal::Termination;

#[derive(Parser)]
#[command(about = "swarmpass: quadrotor swarms through chokepoints, one process per vehicle")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Launch a swarm on a scenario and fly it to the end.
    Up(up::UpArgs),
    /// Draw top.png, tracking_error.png, leader_velocity.png and
    /// separation.png into a run directory.
    Plot { run_dir: PathBuf },
    /// Measure lock-step throughput, real-time capacity, LiDAR rays/s and
    /// memory; write them into BENCHMARKS.md. Run from the workspace root.
    Bench {
        #[arg(long, default_value = "BENCHMARKS.md")]
        out: PathBuf,
        /// Print the generated grid scenario of this many vehicles (the
        /// bench's `grid-N` swarm) to stdout instead of benchmarking; the
        /// same as `gen grid N`.
        #[arg(long, value_name = "N")]
        print_grid: Option<usize>,
        /// Run only these parts (repeatable; default: all).
        #[arg(long, value_enum)]
        only: Vec<bench::Part>,
    },
    /// The peer of the latency baseline (started by `up --profile`).
    #[command(hide = true)]
    PingPeer {
        #[arg(long)]
        prefix: String,
    },
    /// List the runs flying on this machine, with their agents' pids and
    /// attributes.
    Ls {
        /// Print a JSON list of runs, each with `agents: [{id, pid, attribute}]`.
        #[arg(long)]
        json: bool,
    },
    /// SIGKILL one agent of a flying run (as a crash would).
    Kill {
        /// The run: its directory name, directory, prefix or orchestrator pid.
        run: String,
        /// The agent's vehicle id.
        agent: u32,
    },
    /// Check a scenario file without flying it.
    Check { scenario: PathBuf },
    /// Serve a finished run to Foxglove (WebSocket) with play, pause and
    /// seek: its flight.mcap, or its trace.csv when it has none.
    Replay(replay::ReplayArgs),
    /// Write a generated scenario (standard output, or `-o FILE`).
    Gen(generate::GenArgs),
    /// Remove what runs whose orchestrator is dead (e.g. after `kill -9`)
    /// left in /dev/shm and /tmp/iceoryx2.
    Clean,
    /// Rebuild summary.json of a run directory from what was written
    /// (trace.csv), e.g. after its orchestrator was killed.
    Summary { run_dir: PathBuf },
    /// Fly this host's part of a swarm whose `up --listen` runs on another
    /// machine: `join tcp/<ip>:<port> --host <name>`.
    Join(orchestrator::join::JoinArgs),
    /// Fly random scenarios of both methods under seeded random faults;
    /// print outcomes by fault kind; exit 0 only if every run ended as allowed.
    Soak(orchestrator::soak::SoakArgs),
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
        Cmd::Up(args) => fly(args),
        Cmd::Plot { run_dir } => {
            for png in plot::run_dir::plot_run(&run_dir)? {
                println!("{}", png.display());
            }
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Bench {
            print_grid: Some(n),
            ..
        } => {
            print!("{}", generate::grid::scenario(n));
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Bench { out, only, .. } => {
            bench::run(&out, &only)?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::PingPeer { prefix } => {
            profile::ping_peer(&prefix)?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Ls { json } => {
            registry::print(json)?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Kill { run, agent } => {
            registry::kill(&run, agent)?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Check { scenario } => check(&scenario),
        Cmd::Replay(args) => replay::run(&args),
        Cmd::Gen(args) => {
            generate::run(&args)?;
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Clean => {
            orchestrator::cleanup::clean();
            Ok(ExitCode::SUCCESS)
        }
        Cmd::Soak(args) => Ok(if orchestrator::soak::run(&args)? {
            ExitCode::SUCCESS
        } else {
            ExitCode::FAILURE
        }),
        Cmd::Join(args) => {
            let term = Termination::install()?;
            let r = orchestrator::join::join(&args, term);
            orchestrator::cleanup::finished_run();
            r.map(|()| ExitCode::SUCCESS)
        }
        Cmd::Summary { run_dir } => {
            let s = orchestrator::rebuild::rebuild(&run_dir)?;
            println!("{}: {}", run_dir.join("summary.json").display(), s.outcome);
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// `orchestrator up`: flies the scenario and prints the summary.
fn fly(args: up::UpArgs) -> Result<ExitCode> {
    let term = Termination::install()?;
    let s = up::up(args, term);
    // Every child is reaped: nothing of this run stays in /dev/shm or
    // /tmp/iceoryx2, however it ended.
    orchestrator::cleanup::finished_run();
    let s = s?;
    print!("{s}");
    Ok(if s.outcome.is_completed() {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// `orchestrator check`: validates a scenario without flying it.
fn check(scenario: &std::path::Path) -> Result<ExitCode> {
    let s = orchestrator::python::load(scenario)?;
    println!(
        "{}: ok ({} vehicles, {} goals)",
        scenario.display(),
        s.vehicles.len(),
        s.goal_list().len()
    );
    Ok(ExitCode::SUCCESS)
}
