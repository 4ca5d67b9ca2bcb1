//! `world`: integrates every vehicle and serves its sensors for one run.
//! Started by `orchestrator up`; see ARCHITECTURE.md.

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Parser;
use model::scenario::Scenario;
use runtime::clock::WallClock;
use runtime::signal::{self, Termination};
use runtime::step_board::StepBoard;
use shared::clock::ClockMode;
use world::ports::IoxPorts;
use world::sim::Sim;
use world::stepper::{Exit, Stepper, StepperConfig};

#[derive(Parser)]
#[command(about = "swarmpass world: physics and sensors of one run")]
struct WorldArgs {
    /// Scenario file.
    #[arg(long)]
    scenario: PathBuf,
    /// The run's iceoryx2 config (written by the orchestrator).
    #[arg(long)]
    iox_config: PathBuf,
    /// Overrides the scenario's clock.
    #[arg(long)]
    clock: Option<ClockMode>,
    /// Steps the world may run ahead of the recorder in lock-step.
    #[arg(long, default_value_t = shared::topic::RECORDER_WINDOW)]
    recorder_window: u64,
    /// Real time: simulated seconds per wall-clock second (0.25: a tick
    /// every 4 `dt`).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
}

fn main() -> Result<()> {
    signal::die_with_parent();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args = WorldArgs::parse();
    if !(args.time_scale.is_finite() && args.time_scale > 0.0) {
        anyhow::bail!(
            "--time-scale: must be a positive number, got {}",
            args.time_scale
        );
    }
    let term = Termination::install().context("installing signal handlers")?;
    let scenario = Scenario::load(&args.scenario)?;
    let cfg = runtime::ipc::load_config(&args.iox_config)?;
    let sim =
        Sim::new(&scenario).map_err(|e| anyhow::anyhow!("{}: {e}", args.scenario.display()))?;
    let graph = model::scenario::NeighbourGraph::of(&scenario);
    let topics = shared::topic::Topics::new(scenario.vehicles.len(), graph.max_degree());
    let clock = args.clock.unwrap_or(scenario.clock);
    let board = (clock == ClockMode::Lockstep)
        .then(|| StepBoard::open(&cfg.global.prefix.to_string(), scenario.vehicles.len()))
        .transpose()?;
    let ports = IoxPorts::open(cfg, &topics, &sim, board).context("opening the world's topics")?;
    let sync_steps = scenario
        .faults
        .iter()
        .filter(|f| f.get_ref().is_process_fault())
        .map(|f| f.get_ref().at_step)
        .collect();
    let config = StepperConfig {
        scan_every: scenario.lidar.scan_every,
        sync_steps,
        window: args.recorder_window.min(shared::topic::RECORDER_WINDOW),
        time_scale: args.time_scale,
        command_timeout_steps: scenario.realtime.command_timeout_steps(scenario.dt),
    };
    let mut stepper = Stepper::new(sim, ports, WallClock, term, config);
    stepper.ports.announce_ready()?;
    if let Err(exit) = stepper.wait_for_start() {
        tracing::info!(?exit, "stopped before start");
        return Ok(());
    }
    let exit = stepper.run(clock);
    tracing::info!(
        ?exit,
        step = stepper.sim.step,
        bad_commands = stepper.bad_commands,
        ticks = stepper.lateness.ticks,
        late_ticks = stepper.lateness.late_ticks,
        worst_late_ms = stepper.lateness.worst.as_secs_f64() * 1e3,
        "world done"
    );
    if exit == Exit::Terminated {
        shared::exit::ExitCode::Terminated.exit();
    }
    Ok(())
}
