//! `bridge`: one per host of a swarm flown across machines, started by the
//! orchestrator. This file parses the command line and hands over to the
//! `bridge` library. See ARCHITECTURE.md, "Hosts".

use std::process::ExitCode;

use anyhow::Result;
use bridge::{JoiningHostArgs, MainHostArgs};
use clap::{Parser, Subcommand};
use runtime::signal::Termination;

#[derive(Parser)]
#[command(about = "swarmpass host bridge (started by the orchestrator)")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The main host's bridge: answers joins, relays the run.
    Serve(MainHostArgs),
    /// Another host's bridge: joins the run of the main host at `connect`.
    Join(JoiningHostArgs),
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    runtime::signal::die_with_parent();
    match run(Cli::parse().command) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn run(command: Cmd) -> Result<()> {
    let term = Termination::install()?;
    match command {
        Cmd::Serve(a) => bridge::serve(&a, term)?,
        Cmd::Join(a) => bridge::join(&a, term)?,
    }
    Ok(())
}
