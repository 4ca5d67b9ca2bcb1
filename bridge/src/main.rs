//! `bridge`: one per host of a swarm flown across machines (ARCHITECTURE.md,
//! "Hosts"). The orchestrator starts it: `up --listen` on the main host
//! (`bridge serve`), `orchestrator join` on every other (`bridge join`).
//! Inside a host everything stays on iceoryx2; between hosts the bridges
//! speak Zenoh, in the wire format of `shared::wire`.

mod handshake;
mod inbound;
mod net;
mod outbound;
mod ping;
mod plan;
mod relay;

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand, ValueEnum};
use shared::scenario::{ClockMode, MAIN_HOST, Scenario};
use shared::signal::Termination;
use shared::wire::{self, JoinReply, JoinRequest, Welcome};
use zenoh::Wait;

use crate::handshake::Door;
use crate::net::{Stream, Streams};
use crate::plan::Plan;
use crate::relay::Relay;

#[derive(Parser)]
#[command(about = "swarmpass host bridge (started by the orchestrator)")]
struct Cli {
    #[command(subcommand)]
    command: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// The main host's bridge: answers joins, relays the run.
    Serve(ServeArgs),
    /// Another host's bridge: joins the run of the main host at `connect`.
    Join(JoinArgs),
}

#[derive(clap::Args)]
struct ServeArgs {
    /// Zenoh endpoint to listen on, e.g. tcp/10.0.0.1:7447.
    #[arg(long)]
    listen: String,
    /// The scenario as flown (the run directory's copy).
    #[arg(long)]
    scenario: PathBuf,
    #[arg(long)]
    iox_config: PathBuf,
    #[arg(long)]
    prefix: String,
    #[arg(long, value_enum)]
    clock: ClockMode,
    /// This build ([`shared::run::build_id`]), hexadecimal.
    #[arg(long)]
    build_id: String,
    /// The run directory (`hosts/` is written there).
    #[arg(long)]
    dir: PathBuf,
    /// Measure the remote hops into `<dir>/profile/` (`up --profile`).
    #[arg(long)]
    profile: bool,
}

#[derive(clap::Args)]
struct JoinArgs {
    /// The main host's Zenoh endpoint, e.g. tcp/10.0.0.1:7447.
    #[arg(long)]
    connect: String,
    /// This host's name in the scenario.
    #[arg(long)]
    host: String,
    #[arg(long)]
    iox_config: PathBuf,
    #[arg(long)]
    prefix: String,
    #[arg(long)]
    build_id: String,
    /// Where the scenario received is written (`scenario.toml`).
    #[arg(long)]
    dir: PathBuf,
    #[arg(long)]
    allow_mixed_builds: bool,
    /// Claim another wire version (tests of the refusal).
    #[arg(long, hide = true)]
    wire_version: Option<u16>,
    /// How long to wait for the main host to answer, s.
    #[arg(long, default_value_t = 30)]
    timeout: u64,
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(
            tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "warn".into()),
        )
        .with_writer(std::io::stderr)
        .init();
    shared::signal::die_with_parent();
    let result = match Cli::parse().command {
        Cmd::Serve(a) => serve(&a),
        Cmd::Join(a) => join(&a),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn build_id(hex: &str) -> Result<u64> {
    u64::from_str_radix(hex, 16).with_context(|| format!("--build-id {hex:?} is not hexadecimal"))
}

/// The clock's name on the command line (`--clock`), which `join` reads
/// back from the `ready` line.
fn clock_name(c: ClockMode) -> String {
    c.to_possible_value()
        .map(|v| v.get_name().to_string())
        .unwrap_or_default()
}

fn serve(a: &ServeArgs) -> Result<()> {
    let term = Termination::install()?;
    let text = std::fs::read_to_string(&a.scenario)
        .with_context(|| format!("reading {}", a.scenario.display()))?;
    let scenario = Scenario::parse(&text, &a.scenario.display().to_string())?;
    let plan = Plan::new(&scenario, MAIN_HOST);
    let cfg = net::config(Some(&a.listen), None, scenario.network.lease_ms)?;
    let session = net::open(cfg, &format!("listening on {}", a.listen))?;
    let hosts_dir = a.dir.join("hosts");
    std::fs::create_dir_all(&hosts_dir)?;
    let door = Arc::new(Mutex::new(Door {
        run: a.prefix.clone(),
        scenario: text,
        clock: a.clock,
        build_id: build_id(&a.build_id)?,
        expected: scenario.remote_hosts(),
        joined: Default::default(),
        dir: hosts_dir.clone(),
    }));
    let _door = handshake::serve(&session, door)?;
    let _token = session
        .liveliness()
        .declare_token(net::alive_key(&a.prefix, MAIN_HOST))
        .wait()
        .map_err(|e| anyhow::anyhow!("liveliness token: {e}"))?;
    let mut streams = Streams::default();
    let radio = radio(&scenario, a.clock);
    for host in plan.peers() {
        let stream = Stream::declare(&session, &a.prefix, (MAIN_HOST, &host), radio)?;
        streams.0.push((host.clone(), stream));
    }
    let relay = Relay {
        plan: &plan,
        run: a.prefix.clone(),
        session: session.clone(),
        streams,
        cfg: shared::ipc::load_config(&a.iox_config)?,
        prefix: a.prefix.clone(),
        clock: a.clock,
        term,
        hosts_dir: Some(hosts_dir),
        stop: AtomicBool::new(false),
        profile: a.profile.then(|| a.dir.join("profile")),
        step_file: None,
    };
    if let Some(dir) = &relay.profile {
        ping_every_host(&session, &a.prefix, &plan.peers(), dir);
    }
    let ran = relay.run(|| Ok(()));
    relay.tell_the_end();
    ran?;
    relay.streams.report();
    linger(session);
    Ok(())
}

/// The ping-pong baseline with each host, in a thread of its own: each
/// starts once that host's bridge answers, while its agents start.
fn ping_every_host(session: &zenoh::Session, run: &str, hosts: &[String], dir: &std::path::Path) {
    for host in hosts {
        let (session, run, host, dir) = (
            session.clone(),
            run.to_string(),
            host.clone(),
            dir.to_path_buf(),
        );
        std::thread::spawn(move || {
            if let Err(e) = ping::measure(&session, &run, &host, &dir) {
                tracing::warn!(host, "no Zenoh baseline: {e:#}");
            }
        });
    }
}

/// The scenario's bad radio between hosts, in real time (lock-step must
/// lose nothing and wait for everything: delay would only slow it).
fn radio(scenario: &Scenario, clock: ClockMode) -> Option<shared::scenario::RadioSpec> {
    let r = scenario.network.radio?;
    if clock == ClockMode::Lockstep {
        tracing::warn!(
            "[network] radio applies in real time only; lock-step flies the link as it is"
        );
        return None;
    }
    Some(r)
}

/// Lets the last frames out before the session closes (closing does not
/// flush them).
fn linger(session: zenoh::Session) {
    std::thread::sleep(Duration::from_millis(300));
    let _ = session.close().wait();
}

/// Prints one line for the orchestrator that started this bridge.
fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

fn join(a: &JoinArgs) -> Result<()> {
    let term = Termination::install()?;
    let req = JoinRequest {
        wire_version: a.wire_version.unwrap_or(wire::VERSION),
        build_id: build_id(&a.build_id)?,
        host: a.host.clone(),
        allow_mixed_builds: a.allow_mixed_builds,
    };
    let hello = net::open(
        net::config(None, Some(&a.connect), 500)?,
        &format!("joining {}", a.connect),
    )?;
    let reply = handshake::ask(&hello, &req, Duration::from_secs(a.timeout));
    let _ = hello.close().wait();
    let Welcome {
        build_id: main_build,
        run,
        clock,
        scenario: text,
    } = match reply? {
        JoinReply::Accepted(welcome) => welcome,
        JoinReply::Refused(why) => {
            say(&format!("refused: {why}"));
            bail!("the main host refused: {why}");
        }
    };
    if main_build != req.build_id {
        tracing::warn!("joined a run of another build ({main_build:016x}): --allow-mixed-builds");
    }
    let path = a.dir.join("scenario.toml");
    std::fs::write(&path, &text).with_context(|| format!("writing {}", path.display()))?;
    let scenario = Scenario::parse(&text, &path.display().to_string())?;
    fly_joined(a, &scenario, &run, clock, term)
}

fn fly_joined(
    a: &JoinArgs,
    scenario: &Scenario,
    run: &str,
    clock: ClockMode,
    term: Termination,
) -> Result<()> {
    let plan = Plan::new(scenario, &a.host);
    // This host's own board: its /dev/shm is its own. Created in real time
    // too, as the main host's: a beacon round counts on it.
    shared::step_board::StepBoard::create(&a.prefix, scenario.vehicles.len())?;
    let cfg = net::config(None, Some(&a.connect), scenario.network.lease_ms)?;
    let session = net::open(cfg, &format!("connecting to {}", a.connect))?;
    let _token = session
        .liveliness()
        .declare_token(net::alive_key(run, &a.host))
        .wait()
        .map_err(|e| anyhow::anyhow!("liveliness token: {e}"))?;
    let mut streams = Streams::default();
    let main = Stream::declare(&session, run, (&a.host, MAIN_HOST), radio(scenario, clock))?;
    streams.0.push((MAIN_HOST.to_string(), main.clone()));
    let relay = Relay {
        plan: &plan,
        run: run.to_string(),
        session: session.clone(),
        streams,
        cfg: shared::ipc::load_config(&a.iox_config)?,
        prefix: a.prefix.clone(),
        clock,
        term,
        hosts_dir: None,
        stop: AtomicBool::new(false),
        profile: None,
        step_file: Some(a.dir.join(shared::run::JOINED_STEP_FILE)),
    };
    // Cheap, and answered only when the main host profiles.
    let _pong = ping::answer(&session, run, &a.host)?;
    let ran = relay.run(|| {
        main.lock()
            .map_err(|_| anyhow::anyhow!("poisoned"))?
            .await_peer(Duration::from_secs(10))?;
        say(&format!("ready {}", clock_name(clock)));
        Ok(())
    });
    relay.tell_the_end();
    ran?;
    relay.streams.report();
    relay::send_logs(&relay.cfg, &plan, &a.dir, &relay.streams);
    linger(session);
    Ok(())
}
