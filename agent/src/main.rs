//! `agent`: one quadrotor's companion computer for one run.
//! Started by `orchestrator up`; see ARCHITECTURE.md.

use std::path::PathBuf;

use agent::link::iox::IoxLink;
use agent::profile::CpuOf;
use agent::protocol::{Ending, Pilot, PilotConfig};
use agent::python::PythonSetup;
use anyhow::{Context, Result, bail};
use clap::Parser;
use model::scenario::{NeighbourGraph, Scenario};
use runtime::clock::WallClock;
use runtime::ringing::Ringing;
use runtime::signal::{self, Termination};
use shared::clock::ClockMode;
use shared::exit::ExitCode;
use shared::topic::Topics;

#[derive(Parser)]
#[command(about = "swarmpass agent: one quadrotor's companion computer")]
struct Args {
    /// Scenario file.
    #[arg(long)]
    scenario: PathBuf,
    /// The run's iceoryx2 config (written by the orchestrator).
    #[arg(long)]
    iox_config: PathBuf,
    /// This vehicle's id (its index in the scenario's vehicle list).
    #[arg(long)]
    id: u32,
    /// Overrides the scenario's clock.
    #[arg(long)]
    clock: Option<ClockMode>,
    /// Write latency histograms to this file at exit.
    #[arg(long)]
    profile: Option<PathBuf>,
    /// The vehicles this one hears, comma-separated (its row of the
    /// communication graph, which the orchestrator computes once for the
    /// whole swarm); computed from the scenario when absent.
    #[arg(long)]
    neighbours: Option<IdList>,
    /// The most neighbours any vehicle of the swarm has (sizes the topics);
    /// computed from the scenario when absent.
    #[arg(long)]
    max_degree: Option<usize>,
    /// Real time: simulated seconds per wall-clock second (`up --time-scale`).
    #[arg(long, default_value_t = 1.0)]
    time_scale: f64,
    /// The scenario was checked by whoever started this agent (the
    /// orchestrator): parse it without its whole-file checks.
    #[arg(long)]
    checked: bool,
    /// A Python method's source, if not `[python] file` beside the
    /// scenario (the orchestrator passes the original: agents read the run
    /// directory's copy of the scenario).
    #[arg(long)]
    python_file: Option<PathBuf>,
    /// Where to write why this vehicle's method failed, for the recorder.
    #[arg(long)]
    last_words: Option<PathBuf>,
}

/// Vehicle ids as the command line gives them: `3,5,8`, or empty for none.
#[derive(Debug, Clone)]
struct IdList(Vec<u32>);

impl std::str::FromStr for IdList {
    type Err = std::num::ParseIntError;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        s.split(',')
            .filter(|t| !t.is_empty())
            .map(str::parse)
            .collect::<Result<_, _>>()
            .map(IdList)
    }
}

/// This vehicle's neighbours and the swarm's largest degree, from the
/// command line or, when it does not say, from the scenario's graph.
fn graph_row(args: &Args, scenario: &Scenario) -> (Vec<u32>, usize) {
    match (&args.neighbours, args.max_degree) {
        (Some(IdList(row)), Some(degree)) => (row.clone(), degree),
        _ => {
            let graph = NeighbourGraph::of(scenario);
            (graph.neighbours(args.id).to_vec(), graph.max_degree())
        }
    }
}

/// This vehicle's settings and its link: its row of the graph, the run's
/// topics and whom it rings (the step board: ARCHITECTURE.md).
fn connect(args: &Args, scenario: &Scenario, clock: ClockMode) -> Result<(PilotConfig, IoxLink)> {
    let (id, n) = (args.id, scenario.vehicles.len());
    let cfg = runtime::ipc::load_config(&args.iox_config)?;
    let (neighbours, degree) = graph_row(args, scenario);
    if let Some(bad) = neighbours.iter().find(|&&j| j as usize >= n || j == id) {
        bail!("--neighbours: vehicle {bad} is not another vehicle of the scenario (0..{n})");
    }
    if !(args.time_scale.is_finite() && args.time_scale > 0.0) {
        bail!(
            "--time-scale: must be a positive number, got {}",
            args.time_scale
        );
    }
    let pilot_cfg = PilotConfig {
        profile: args.profile.is_some(),
        ..PilotConfig::new(scenario, id, clock, neighbours).time_scaled(args.time_scale)
    };
    let topics = Topics::new(n, degree.max(pilot_cfg.neighbours.len()));
    let round = pilot_cfg.beacon_round.is_some();
    let ringing = Ringing::open(clock, round, &cfg.global.prefix.to_string(), n)?;
    let link = IoxLink::open(
        cfg,
        &topics,
        id,
        &pilot_cfg.neighbours,
        pilot_cfg.has_lidar,
        ringing,
    )
    .with_context(|| format!("agent {id}: opening topics"))?;
    Ok((pilot_cfg, link))
}

/// What this vehicle's Python method is started with, if it flies one.
fn python_setup(
    args: &Args,
    scenario: &Scenario,
    neighbours: &[u32],
) -> Result<Option<PythonSetup>> {
    if !scenario.flies_python(args.id) {
        return Ok(None);
    }
    let source = agent::python::source_of(scenario, &args.scenario, args.python_file.as_deref())
        .context("the scenario names no Python source")?;
    let scenario_text = std::fs::read_to_string(&args.scenario)
        .with_context(|| format!("reading {}", args.scenario.display()))?;
    Ok(Some(PythonSetup {
        source,
        scenario_file: args.scenario.clone(),
        scenario_text,
        last_words: args.last_words.clone(),
        neighbours: neighbours.to_vec(),
    }))
}

fn main() -> Result<()> {
    signal::die_with_parent();
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    let id = args.id;
    // A panic in our own code is a loss of this vehicle: say who it was.
    std::panic::set_hook(Box::new(move |info| {
        tracing::error!(agent = id, "agent panicked: {info}");
        eprintln!("agent {id} panicked: {info}");
    }));
    let term = Termination::install().context("installing signal handlers")?;
    let scenario = if args.checked {
        Scenario::load_checked(&args.scenario)?
    } else {
        Scenario::load(&args.scenario)?
    };
    let n = scenario.vehicles.len();
    if id as usize >= n {
        bail!("--id {id}: the scenario has vehicles 0..{n}");
    }
    let clock = args.clock.unwrap_or(scenario.clock);
    let (pilot_cfg, mut link) = connect(&args, &scenario, clock)?;
    let python = python_setup(&args, &scenario, &pilot_cfg.neighbours)?;
    let mut method = agent::python::build(&scenario, id, clock, python.as_ref())
        .map_err(|e| anyhow::anyhow!(e))
        .with_context(|| format!("agent {id}: building the {:?} method", scenario.method))?;
    let mut pilot = Pilot::new(pilot_cfg, &mut link, method.as_mut(), &WallClock, term);
    let ending = pilot.fly();
    if let (Some(path), Some(p)) = (&args.profile, &pilot.profile) {
        p.write(path)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    tracing::info!(
        agent = id,
        ?ending,
        discarded_beacons = pilot.neighbours.discarded,
        guarded_commands = pilot.guarded,
        discarded_states = pilot.unfit.states,
        discarded_scans = pilot.unfit.scans,
        "agent done"
    );
    // Close the ports and the node cleanly before exiting: a node left
    // behind looks dead, and whoever cleans it up would also take the
    // sign-off beacon its neighbours have yet to read.
    drop(pilot);
    drop(method);
    drop(link);
    // After the method: a Python method's child is reaped by then, so its
    // CPU is among the children's (`orchestrator bench`, "Python methods").
    tracing::info!(
        agent = id,
        cpu_us = agent::profile::cpu_us(CpuOf::Process),
        children_cpu_us = agent::profile::cpu_us(CpuOf::ReapedChildren),
        "agent CPU"
    );
    match ending {
        Ending::Stopped => Ok(()),
        Ending::Terminated => ExitCode::Terminated.exit(),
        Ending::VehicleLost => ExitCode::VehicleLost.exit(),
        Ending::Crashed => ExitCode::Crashed.exit(),
    }
}
