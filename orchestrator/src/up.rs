//! `orchestrator up`: launch a swarm, publish its mission, record it, reap it.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};
use iceoryx2::config::Config;
use model::scenario::{NeighbourGraph, Scenario};
use runtime::signal::Termination;
use runtime::step_board::StepBoard;
use shared::clock::ClockMode;
use shared::msg::{Mission, RunCommand, WORLD_ID};
use shared::topic::Topics;

use crate::death_watch::{DeathWatch, Mourners, Whom};
use crate::flight_record::FlightRecord;
use crate::ground::Ground;
use crate::inject::Injector;
use crate::launch::{self, Proc};
use crate::precedence::Precedence;
use crate::profile::Latency;
use crate::real_time::RealTime;
use crate::recorder::Recorder;
use crate::registry::{AgentEntry, RunEntry};
use crate::summary::{AgentSummary, Summary};
use crate::wakeups::{Switches, Wakeups};
use shared::outcome::Outcome;

use runtime::ipc::WAIT_SLICE as SLICE;
/// How long processes may take to create their ports.
const READY_TIMEOUT: Duration = Duration::from_secs(30);

/// `orchestrator up`'s arguments.
#[derive(Debug, clap::Args)]
pub struct UpArgs {
    /// Scenario file (TOML), e.g. scenarios/los-follow.toml.
    pub scenario: PathBuf,
    /// Run directory (default: `runs/<scenario>-<timestamp>`).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Clock mode (default: the scenario's, normally lock-step).
    #[arg(long)]
    pub clock: Option<ClockMode>,
    /// Where the `world` and `agent` binaries are (default: beside this one).
    #[arg(long)]
    pub bin_dir: Option<PathBuf>,
    /// Draw the figures into the run directory afterwards (as `plot`).
    #[arg(long)]
    pub plot: bool,
    /// Record flight.mcap (scene, LiDAR, beacons, commands, events) for Foxglove.
    #[arg(long)]
    pub record: bool,
    #[command(flatten)]
    pub live: crate::flight_record::LiveArgs,
    /// Profile per-hop latency against a raw iceoryx2 baseline into latency.json.
    #[arg(long)]
    pub profile: bool,
    #[command(flatten)]
    pub hosts: crate::hosts::HostArgs,
    /// Real time: simulated seconds per wall-clock second (0.25: the world
    /// ticks every 4 `dt`), so a large swarm flies asynchronously on a
    /// small machine.
    #[arg(long, default_value_t = 1.0)]
    pub time_scale: f64,
    /// Real time: fly even if this machine is estimated too slow for the
    /// swarm (the verdict then says how late the ticks came).
    #[arg(long)]
    pub force: bool,
}

struct LiveRun {
    scenario: Scenario,
    dir: PathBuf,
    prefix: String,
    ground: Ground,
    /// The world first, then agent 0, 1, ...
    procs: Vec<Proc>,
    /// The run's iceoryx2 config and topics, for the death watch.
    iox: Config,
    topics: Topics,
    /// Each agent's neighbours, whom the death watch rings at its death.
    neighbours: Vec<Vec<u32>>,
    /// World-side latency histograms, when profiling.
    latency: Option<Latency>,
    /// Wall time from spawning to the start command, s.
    startup_s: f64,
    /// Wake-ups during the flight (None without `/proc`).
    wakeups: Option<Wakeups>,
    /// Wall time from the start command to the verdict, s.
    flight_wall_s: f64,
    /// Real time: how the world kept its clock (None in lock-step).
    real_time: Option<RealTime>,
    term: Termination,
    /// How long other hosts may take to join.
    join_timeout: Duration,
}

/// Runs a scenario to its end; the verdict is in the returned summary.
pub fn up(args: UpArgs, term: Termination) -> Result<Summary> {
    let (scenario, clock, bins) = checked(&args)?;
    let dir = args
        .out
        .clone()
        .unwrap_or_else(|| default_run_dir(&scenario.name));
    let scenario_copy = prepare_run_dir(&dir, &args.scenario)?;
    prepare_machine(scenario.vehicles.len())?;
    let pid = std::process::id();
    let prefix = shared::run::prefix(pid);
    // The machine's own floor, measured seconds before the swarm.
    let baselines = args
        .profile
        .then(|| measure_baselines(pid, scenario.dt))
        .transpose()?;
    let cfg = runtime::ipc::run_config(&prefix)?;
    let cfg_path = runtime::ipc::write_config(&cfg, &dir)?;
    let graph = NeighbourGraph::of(&scenario);
    let topics = Topics::new(scenario.vehicles.len(), graph.max_degree());
    // Before anyone starts: the world and the agents map it.
    let board = StepBoard::create(&prefix, scenario.vehicles.len())?;
    let mut ground = Ground::open(cfg.clone(), topics, board)?;
    let live = args.live.options(args.clock.unwrap_or(scenario.clock));
    if args.record || live.is_some() {
        let n = scenario.vehicles.len() as u32;
        ground.subscribe_scans((0..n).filter(|&i| scenario.has_lidar(i)))?;
    }
    let mut flight = FlightRecord::open(&dir, &scenario, args.record, live)?;
    let started = Instant::now();
    let plan = Launch {
        bins: &bins,
        dir: &dir,
        scenario: &scenario_copy,
        iox_config: &cfg_path,
        iox: &cfg,
        topics,
        clock,
        time_scale: args.time_scale,
        profile: args.profile,
        graph: &graph,
        hosts: &args.hosts,
        python: crate::python::PythonLaunch::new(&scenario, &args.scenario),
    };
    let mut run = plan.spawn(scenario, ground, prefix, term)?;
    let result = run.fly(started, &mut flight);
    run.ground.publish_control(RunCommand::Stop);
    launch::reap_all(&mut run.procs, Duration::from_secs(3));
    let (recorder, verdict) = result?;
    if let Some(baselines) = &baselines {
        run.report_latency(baselines)?;
    }
    let summary = run.summarise(&recorder, verdict, started.elapsed().as_secs_f64());
    std::fs::write(
        dir.join("summary.json"),
        serde_json::to_string_pretty(&summary)?,
    )?;
    flight.events(&summary.events);
    flight.finish(&summary.outcome)?;
    if args.plot {
        plot_into(&dir);
    }
    Ok(summary)
}

/// Draws the figures into run directory `dir` (`up --plot`); a failure is
/// a warning, the run stands.
fn plot_into(dir: &Path) {
    if let Err(e) = crate::plot::run_dir::plot_run(dir) {
        eprintln!("warning: no figures: {e:#}");
    }
}

/// The scenario, the clock it flies on and the binaries' folder, once
/// everything is checked that can be before a file is written.
fn checked(args: &UpArgs) -> Result<(Scenario, ClockMode, PathBuf)> {
    let scenario = crate::python::load(&args.scenario)?;
    crate::hosts::check(&scenario, &args.hosts)?;
    let clock = args.clock.unwrap_or(scenario.clock);
    crate::capacity::check_clock(&scenario, clock, args.time_scale, args.force)?;
    let bins = launch::bin_dir(args.bin_dir.as_deref())?;
    launch::check_binaries(&bins, &["world", "agent"])?;
    if args.hosts.listen.is_some() {
        launch::check_binaries(&bins, &["bridge"])?;
    }
    Ok((scenario, clock, bins))
}

/// Removes what dead runs left, then checks the machine can hold a swarm
/// of `vehicles` (`orchestrator::preflight`).
fn prepare_machine(vehicles: usize) -> Result<()> {
    crate::cleanup::stale_runs();
    crate::preflight::check(vehicles, &runtime::ipc::runs_root())
}

/// The profiling floors, under a prefix of their own, paced at `dt` s.
fn measure_baselines(pid: u32, dt: f64) -> Result<crate::profile::Baselines> {
    let prefix = shared::run::baseline_prefix(pid);
    crate::profile::baselines(&prefix, Duration::from_secs_f64(dt))
}

/// Creates the run directory with its `logs/` and a copy of the scenario
/// as flown; returns that copy's path.
fn prepare_run_dir(dir: &Path, scenario: &Path) -> Result<PathBuf> {
    std::fs::create_dir_all(dir.join("logs"))
        .with_context(|| format!("creating {}", dir.display()))?;
    let copy = dir.join("scenario.toml");
    std::fs::copy(scenario, &copy).context("copying the scenario into the run directory")?;
    Ok(copy)
}

fn default_run_dir(name: &str) -> PathBuf {
    let stamp = chrono::Local::now().format("%Y%m%d-%H%M%S%.3f");
    Path::new("runs").join(format!("{name}-{stamp}"))
}

/// What every child of a run is started with.
struct Launch<'a> {
    bins: &'a Path,
    dir: &'a Path,
    /// The scenario as flown (the run directory's copy).
    scenario: &'a Path,
    iox_config: &'a Path,
    iox: &'a Config,
    topics: Topics,
    clock: ClockMode,
    /// Real time: simulated seconds per wall-clock second.
    time_scale: f64,
    profile: bool,
    /// Who hears whom: each agent is given its row.
    graph: &'a NeighbourGraph,
    /// Other hosts: the bridge's endpoint, how long to wait for them.
    hosts: &'a crate::hosts::HostArgs,
    /// What the Python vehicles' agents are told.
    python: crate::python::PythonLaunch,
}

/// The vehicles of `scenario` flying on other hosts.
fn remote_vehicles(scenario: &Scenario) -> Vec<u32> {
    (0..scenario.vehicles.len() as u32)
        .filter(|&i| scenario.host_of(i) != model::scenario::MAIN_HOST)
        .collect()
}

impl Launch<'_> {
    /// The arguments every child takes, then `extra`.
    fn args(&self, extra: &[String]) -> Vec<String> {
        let clock = self.clock.name();
        let mut a: Vec<String> = vec![
            "--scenario".into(),
            self.scenario.display().to_string(),
            "--iox-config".into(),
            self.iox_config.display().to_string(),
            "--clock".into(),
            clock.into(),
        ];
        if self.time_scale != 1.0 {
            a.extend(["--time-scale".into(), self.time_scale.to_string()]);
        }
        a.extend_from_slice(extra);
        a
    }

    fn agent_args(&self, id: usize) -> Vec<String> {
        let row: Vec<String> = self
            .graph
            .neighbours(id as u32)
            .iter()
            .map(u32::to_string)
            .collect();
        let mut a = vec![
            "--id".into(),
            id.to_string(),
            format!("--neighbours={}", row.join(",")),
            "--max-degree".into(),
            self.graph.max_degree().to_string(),
            // `up` loaded (and so checked) the file before any process.
            "--checked".into(),
        ];
        if self.profile {
            let hdr = self.dir.join(format!("profile/agent-{id}.hdr"));
            a.extend(["--profile".into(), hdr.display().to_string()]);
        }
        a.extend(self.python.agent_args(self.dir, id));
        self.args(&a)
    }

    /// The main host's bridge, listening on `listen`.
    fn spawn_bridge(&self, prefix: &str, listen: &str) -> Result<Proc> {
        crate::hosts::spawn_bridge(&crate::hosts::ServePlan {
            bins: self.bins,
            dir: self.dir,
            scenario: self.scenario,
            iox_config: self.iox_config,
            prefix,
            clock: self.clock,
            listen,
            profile: self.profile,
        })
    }

    /// Starts the world, then every agent; on a failure stops and reaps
    /// what was started.
    fn spawn(
        &self,
        scenario: Scenario,
        ground: Ground,
        prefix: String,
        term: Termination,
    ) -> Result<LiveRun> {
        // Profiling stops the world exactly one step past the end (no
        // look-ahead), so every message exchanged is accounted for.
        let world_extra: Vec<String> = if self.profile {
            std::fs::create_dir_all(self.dir.join("profile"))?;
            vec!["--recorder-window".into(), "0".into()]
        } else {
            vec![]
        };
        let log = self.dir.join("logs/world.log");
        let world = launch::spawn(
            "world",
            &self.bins.join("world"),
            &self.args(&world_extra),
            &log,
        )?;
        let precedence = (self.clock == ClockMode::Realtime).then(|| {
            let p = crate::precedence::raise_world(world.pid());
            tracing::info!(%p, "real time: the world keeps the clock");
            eprintln!("real time: {p}");
            p
        });
        let mut run = LiveRun {
            // Before the scenario moves in.
            latency: self
                .profile
                .then(|| Latency::leaving_out(remote_vehicles(&scenario))),
            scenario,
            dir: self.dir.to_path_buf(),
            prefix,
            ground,
            procs: vec![world],
            iox: self.iox.clone(),
            topics: self.topics,
            neighbours: self.graph.rows().to_vec(),
            startup_s: 0.0,
            wakeups: None,
            flight_wall_s: 0.0,
            real_time: precedence.map(|_| RealTime::new(self.time_scale)),
            term,
            join_timeout: self.hosts.join_timeout(),
        };
        if let Some(listen) = &self.hosts.listen {
            run.procs.push(self.spawn_bridge(&run.prefix, listen)?);
        }
        self.spawn_agents(&mut run, precedence)?;
        if let Some(pr) = precedence {
            crate::precedence::raise_orchestrator(pr);
        }
        Ok(run)
    }

    /// Starts this host's agents (below the world, in real time); on a
    /// failure stops and reaps what was started.
    fn spawn_agents(&self, run: &mut LiveRun, precedence: Option<Precedence>) -> Result<()> {
        for id in 0..run.scenario.vehicles.len() {
            if run.scenario.host_of(id as u32) != model::scenario::MAIN_HOST {
                continue;
            }
            let name = format!("agent-{id}");
            let log = self.dir.join(format!("logs/{name}.log"));
            match launch::spawn(&name, &self.bins.join("agent"), &self.agent_args(id), &log) {
                Ok(p) => {
                    if let Some(pr) = precedence {
                        crate::precedence::lower_agent(pr, p.pid());
                    }
                    run.procs.push(p);
                }
                Err(e) => {
                    run.ground.publish_control(RunCommand::Stop);
                    launch::reap_all(&mut run.procs, Duration::from_secs(3));
                    return Err(e);
                }
            }
        }
        Ok(())
    }
}

impl LiveRun {
    /// Writes latency.json from the world's and the agents' histograms
    /// beside the ping-pong `baselines`, and prints its table.
    fn report_latency(&self, baselines: &crate::profile::Baselines) -> Result<()> {
        let Some(latency) = &self.latency else {
            return Ok(());
        };
        let files: Vec<PathBuf> = (0..self.scenario.vehicles.len())
            .map(|i| self.dir.join(format!("profile/agent-{i}.hdr")))
            .filter(|f| f.exists())
            .collect();
        let report = latency.write(baselines, &files, &self.dir.join("latency.json"))?;
        print!("{}", report.table());
        Ok(())
    }

    fn world(&mut self) -> &mut Proc {
        &mut self.procs[0]
    }

    /// Agent `id`'s process, if it flies on this host.
    fn agent(&self, id: usize) -> Option<&Proc> {
        let name = shared::topic::node_name::agent(id as u32);
        self.procs.iter().find(|p| p.name == name)
    }

    /// The first process that exited, by name and how.
    fn exited(&mut self) -> Option<String> {
        self.procs.iter_mut().find_map(|p| {
            p.poll()
                .map(|_| ())
                .map(|_| format!("{} ({})", p.name, p.describe_exit()))
        })
    }

    fn await_ready(&mut self) -> Result<()> {
        let n = self.scenario.vehicles.len();
        let mut ready = vec![false; n];
        let mut world = false;
        let mut ids = Vec::new();
        // Other hosts may take the join timeout to join, and then as long as
        // this one to be ready.
        let remote = !self.scenario.remote_hosts().is_empty();
        let timeout = READY_TIMEOUT
            + if remote {
                self.join_timeout
            } else {
                Duration::ZERO
            };
        let (start, until) = (Instant::now(), Instant::now() + timeout);
        while !(world && ready.iter().all(|r| *r)) {
            if self.term.requested() {
                bail!("interrupted before the swarm was ready");
            }
            if let Some(who) = self.exited() {
                bail!(
                    "{who} exited before the swarm was ready; see {}/logs",
                    self.dir.display()
                );
            }
            if remote && start.elapsed() > self.join_timeout {
                crate::hosts::all_joined(&self.scenario, &self.dir, self.join_timeout)?;
            }
            if Instant::now() > until {
                let agents: Vec<u32> = (0..n as u32).filter(|&i| !ready[i as usize]).collect();
                let missing: Vec<String> = crate::hosts::missing(&self.scenario, &agents)
                    .into_iter()
                    .chain((!world).then(|| "world".to_string()))
                    .collect();
                bail!("not ready after {timeout:?}: {}", missing.join("; "));
            }
            self.ground.wait(SLICE);
            ids.clear();
            self.ground.ready(&mut ids);
            for &id in &ids {
                match id {
                    WORLD_ID => world = true,
                    i if (i as usize) < n => ready[i as usize] = true,
                    _ => {}
                }
            }
        }
        Ok(())
    }

    fn fly(&mut self, started: Instant, flight: &mut FlightRecord) -> Result<(Recorder, Outcome)> {
        self.await_ready()?;
        // From here on a death is announced at once (a process that died
        // before it was ready failed the start already).
        let _watch = self.death_watch()?;
        let goals = self.scenario.goal_list();
        let mut rec = self.recorder(goals.len() as u32)?;
        self.ground.publish_mission(Mission::new(goals))?;
        self.ground.publish_control(RunCommand::Start);
        let flying = Instant::now();
        self.startup_s = (flying - started).as_secs_f64();
        let switches = self.switches();
        let mut progress = ProgressLine::new(self.scenario.dt);
        let mut injector = Injector::new(self.scenario.faults.iter().map(|f| *f.get_ref()));
        let entry = self.entry();
        self.publish_entry(&entry, &rec);
        let mut registry_tick = Instant::now();
        let verdict = loop {
            if let Some((_, v)) = &rec.verdict {
                break v.clone();
            }
            if self.term.requested() {
                break Outcome::Failed("interrupted".into());
            }
            if self.world().poll().is_some() {
                break Outcome::Failed(format!("world lost ({})", self.world().describe_exit()));
            }
            self.ground.wait(SLICE);
            self.ground.beacons(|b| {
                flight.beacon(&b);
                rec.beacon(b);
            });
            self.drain_telemetry(&mut rec, flight, &mut injector)?;
            flight.events(&rec.events);
            progress.show(rec.last_step, started);
            if registry_tick.elapsed() > Duration::from_millis(250) {
                registry_tick = Instant::now();
                self.publish_entry(&entry, &rec);
                if let Some(why) = self.watch_hosts(&mut rec) {
                    break Outcome::Failed(why);
                }
            }
        };
        // A host lost just before the verdict is still named.
        let verdict = match self.watch_hosts(&mut rec) {
            Some(why) if verdict.is_completed() => Outcome::Failed(why),
            _ => crate::hosts::name_lost(verdict, &rec.events),
        };
        self.flight_wall_s = flying.elapsed().as_secs_f64();
        self.wakeups = switches.since(&self.switches(), rec.last_step + 1);
        progress.finish();
        entry.withdraw();
        rec.flush()?;
        Ok((rec, verdict))
    }

    /// Records hosts the bridge found lost; why the run cannot go on, if
    /// another host stopped it or the bridge itself is gone.
    fn watch_hosts(&mut self, rec: &mut Recorder) -> Option<String> {
        let bridge = self.procs.iter_mut().find(|p| p.name == "bridge")?;
        // Before the bridge's exit: it leaves once such a stop is relayed.
        if let Some(host) = crate::hosts::stopped_by(&self.dir) {
            return Some(format!("interrupted on host {host}"));
        }
        if bridge.poll().is_some() {
            return Some(format!(
                "bridge lost ({}); see logs/bridge.log",
                bridge.describe_exit()
            ));
        }
        for (host, step) in crate::hosts::lost(&self.dir) {
            let known = rec.events.iter().any(
                |e| matches!(&e.kind, crate::summary::EventKind::HostLost { host: h, .. } if *h == host),
            );
            if !known {
                let step = step.unwrap_or(rec.last_step);
                eprintln!("host {host} lost at step {step}");
                rec.events.push(crate::summary::RunEvent {
                    step,
                    kind: crate::summary::EventKind::HostLost {
                        vehicles: self.scenario.vehicles_on(&host),
                        host,
                    },
                });
            }
        }
        None
    }

    fn death_watch(&self) -> Result<DeathWatch> {
        // Only this host's agents: another host's are its orchestrator's.
        let mut pids = vec![(Whom::World, self.procs[0].pid())];
        pids.extend(
            (0..self.scenario.vehicles.len())
                .filter_map(|i| Some((Whom::Agent(i as u32), self.agent(i)?.pid()))),
        );
        let mourners = Mourners {
            topics: self.topics,
            neighbours: self.neighbours.clone(),
        };
        DeathWatch::start(self.iox.clone(), mourners, &pids)
    }

    /// The processes' context-switch counters now, the world's first.
    fn switches(&self) -> Switches {
        Switches::sample(self.procs.iter().map(Proc::pid))
    }

    fn recorder(&self, goals: u32) -> Result<Recorder> {
        let formations = self
            .scenario
            .formations
            .iter()
            .map(|f| f.get_ref().name.clone())
            .collect();
        Recorder::new(
            &self.dir,
            self.scenario.method.traits(),
            self.scenario.vehicles.len(),
            formations,
            self.scenario.max_steps,
            goals,
        )
        .map(|r| {
            let channel = (0..self.scenario.vehicles.len() as u32)
                .flat_map(|i| self.scenario.channel_faults(i))
                .collect();
            r.with_channel_faults(channel)
        })
    }

    /// Records every frame the world has published since the last look, fires
    /// the faults due at its step and lets the world go on.
    fn drain_telemetry(
        &mut self,
        rec: &mut Recorder,
        flight: &mut FlightRecord,
        injector: &mut Injector,
    ) -> Result<()> {
        while let Some(frame) = self.ground.telemetry() {
            self.ground.scans(|s| flight.scan(s));
            flight.frame(&frame);
            self.ground.beacons(|b| {
                flight.beacon(&b);
                rec.beacon(b);
            });
            let step = frame.header.stamp.step;
            if let Some(l) = &mut self.latency {
                l.frame(&frame.records);
            }
            if let Some(rt) = &mut self.real_time {
                rt.note(&frame.header, self.scenario.dt);
            }
            rec.frame(frame)?;
            injector.at(step, &mut self.procs, &mut rec.events);
            // Once the verdict is in, the world is held where it is.
            if rec.verdict.is_none() {
                self.ground.publish_progress(step);
            }
        }
        Ok(())
    }

    /// This run as `orchestrator ls` shows it.
    fn entry(&self) -> RunEntry {
        RunEntry {
            run: self
                .dir
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            run_dir: self.dir.display().to_string(),
            prefix: self.prefix.clone(),
            scenario: self.scenario.name.clone(),
            orchestrator_pid: std::process::id(),
            world_pid: self.procs[0].pid(),
            step: 0,
            agents: Vec::new(),
        }
    }

    fn publish_entry(&self, entry: &RunEntry, rec: &Recorder) {
        let mut e = entry.clone();
        e.step = rec.last_step;
        e.agents = (0..self.scenario.vehicles.len())
            .filter_map(|i| {
                Some(AgentEntry {
                    id: i as u32,
                    pid: self.agent(i)?.pid(),
                    attribute: rec.agent_stats(i).0,
                })
            })
            .collect();
        if let Err(err) = e.publish() {
            tracing::warn!("run registry not written: {err:#}");
        }
    }

    fn summarise(&mut self, rec: &Recorder, verdict: Outcome, wall: f64) -> Summary {
        let agents = (0..self.scenario.vehicles.len())
            .map(|i| {
                let (attr, max_e, final_e) = rec.agent_stats(i);
                let host = self.scenario.host_of(i as u32).to_string();
                AgentSummary {
                    id: i as u32,
                    pid: self.agent(i).map_or(0, Proc::pid),
                    final_attribute: attr,
                    max_tracking_error_m: max_e,
                    final_tracking_error_m: final_e,
                    exit: self.agent(i).map_or_else(
                        || format!("on host {host} (see its run directory there)"),
                        Proc::describe_exit,
                    ),
                    host,
                }
            })
            .collect();
        let outcome = match &self.real_time {
            Some(rt) if !rt.kept() => rec.outcome(&verdict).late(&rt.describe()),
            _ => rec.outcome(&verdict),
        };
        Summary {
            scenario: self.scenario.name.clone(),
            outcome,
            goals_reached: rec.goals_reached,
            steps: rec.last_step,
            sim_time_s: rec.last_t,
            wall_time_s: wall,
            startup_s: self.startup_s,
            wakeups: self.wakeups,
            flight_wall_time_s: self.flight_wall_s,
            collisions: rec.collisions.clone(),
            min_separation_m: rec.min_separation.is_finite().then_some(rec.min_separation),
            min_obstacle_clearance_m: rec.min_clearance.is_finite().then_some(rec.min_clearance),
            agents,
            events: rec.events.clone(),
            assignment_disagreements: rec.disagreements,
            discarded_beacons: rec.discarded_beacons(),
            discarded_commands: rec.bad_commands,
            real_time: self.real_time.clone(),
            run_dir: self.dir.display().to_string(),
            prefix: self.prefix.clone(),
            world_pid: self.procs[0].pid(),
        }
    }
}

/// The progress line: steps, sim time, speed-up over real time.
struct ProgressLine {
    dt: f64,
    tty: bool,
    last: Instant,
}

impl ProgressLine {
    fn new(dt: f64) -> Self {
        Self {
            dt,
            tty: std::io::stderr().is_terminal(),
            last: Instant::now(),
        }
    }

    fn show(&mut self, step: u64, started: Instant) {
        if self.last.elapsed() < Duration::from_millis(500) {
            return;
        }
        self.last = Instant::now();
        let sim = step as f64 * self.dt;
        let wall = started.elapsed().as_secs_f64();
        let line = format!(
            "step {step:>6}  sim {sim:>8.2} s  {:>6.1}x real time",
            sim / wall.max(1e-9)
        );
        if self.tty {
            eprint!("\r{line}");
            let _ = std::io::stderr().flush();
        } else {
            eprintln!("{line}");
        }
    }

    fn finish(&self) {
        if self.tty {
            eprintln!();
        }
    }
}
