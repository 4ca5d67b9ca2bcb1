//! One host's bridge from start to end, over Zenoh: `bridge serve` on the
//! main host (answers joins, relays the run), `bridge join` on another
//! (joins, receives the scenario, relays its part).

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use model::scenario::{MAIN_HOST, Scenario};
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::wire::{self, JoinReply, JoinRequest, Welcome};
use zenoh::{Session, Wait};

use crate::error::BridgeError;
use crate::handshake::{self, Door};
use crate::placement::VehiclePlacement;
use crate::relay::{LocalIpc, Relay, Side};
use crate::transport::zenoh::{self as net, ZenohTransport};

/// `bridge serve`: the main host's bridge.
#[derive(clap::Args)]
pub struct MainHostArgs {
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
    #[arg(long)]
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

/// `bridge join`: how another host's bridge reaches the main host, and who
/// it is.
#[derive(clap::Args)]
pub struct JoiningHostArgs {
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
    /// How long to wait for the main host to listen and answer, s.
    #[arg(long, default_value_t = wire::JOIN_TIMEOUT_S)]
    timeout: u64,
}

impl JoiningHostArgs {
    fn patience(&self) -> Duration {
        Duration::from_secs(self.timeout)
    }
}

fn build_id(hex: &str) -> Result<u64, BridgeError> {
    u64::from_str_radix(hex, 16).map_err(|_| BridgeError::BuildId(hex.to_string()))
}

fn read(path: &Path) -> Result<String, BridgeError> {
    std::fs::read_to_string(path).map_err(|e| BridgeError::io(path.display(), e))
}

/// The main host's bridge, until the run ends.
pub fn serve(a: &MainHostArgs, term: Termination) -> Result<(), BridgeError> {
    let text = read(&a.scenario)?;
    let scenario = Scenario::parse(&text, &a.scenario.display().to_string())?;
    let plan = VehiclePlacement::new(&scenario, MAIN_HOST);
    let cfg = net::config(Some(&a.listen), None, scenario.network.lease_ms)?;
    let session = net::open(cfg, &format!("listening on {}", a.listen))?;
    let hosts_dir = a.dir.join("hosts");
    std::fs::create_dir_all(&hosts_dir).map_err(|e| BridgeError::io(hosts_dir.display(), e))?;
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
    let transport = ZenohTransport::open(&session, &a.prefix, MAIN_HOST)?;
    let ipc = LocalIpc {
        cfg: runtime::ipc::load_config(&a.iox_config)?,
        prefix: a.prefix.clone(),
    };
    let profile = a.profile.then(|| a.dir.join("profile"));
    if let Some(dir) = &profile {
        ping_every_host(&session, &a.prefix, &plan.peers(), dir);
    }
    let side = Side::Main { hosts_dir, profile };
    let relay = Relay::new(&plan, &transport, ipc, a.clock, side, term)?;
    let ran = relay.run(|| Ok(()));
    relay.tell_the_end();
    ran?;
    relay.report();
    linger(session);
    Ok(())
}

/// The ping-pong baseline with each host, in a thread of its own: each
/// starts once that host's bridge answers, while its agents start.
fn ping_every_host(session: &Session, run: &str, hosts: &[String], dir: &Path) {
    for host in hosts {
        let (session, run, host, dir) = (
            session.clone(),
            run.to_string(),
            host.clone(),
            dir.to_path_buf(),
        );
        std::thread::spawn(move || {
            if let Err(e) = crate::ping::measure(&session, &run, &host, &dir) {
                tracing::warn!(host, "no Zenoh baseline: {e}");
            }
        });
    }
}

/// Lets the last frames out before the session closes (closing does not
/// flush them).
fn linger(session: Session) {
    std::thread::sleep(Duration::from_millis(300));
    let _ = session.close().wait();
}

/// Prints one line for the orchestrator that started this bridge.
fn say(line: &str) {
    let mut out = std::io::stdout().lock();
    let _ = writeln!(out, "{line}");
    let _ = out.flush();
}

/// Another host's bridge: joins the main host's run, then relays its part
/// until the run ends.
pub fn join(a: &JoiningHostArgs, term: Termination) -> Result<(), BridgeError> {
    let req = JoinRequest {
        wire_version: a.wire_version.unwrap_or(wire::VERSION),
        build_id: build_id(&a.build_id)?,
        host: a.host.clone(),
        allow_mixed_builds: a.allow_mixed_builds,
    };
    let hello = net::open(
        net::config(None, Some((&a.connect, a.patience())), 500)?,
        &format!("joining {}", a.connect),
    )?;
    let reply = handshake::ask(&hello, &req, a.patience());
    let _ = hello.close().wait();
    let welcome = match reply? {
        JoinReply::Accepted(welcome) => welcome,
        JoinReply::Refused(why) => {
            say(&format!("refused: {why}"));
            return Err(BridgeError::Refused(why));
        }
    };
    if welcome.build_id != req.build_id {
        let main = welcome.build_id;
        tracing::warn!("joined a run of another build ({main:016x}): --allow-mixed-builds");
    }
    let path = a.dir.join("scenario.toml");
    std::fs::write(&path, &welcome.scenario)
        .map_err(|e| BridgeError::io(format!("writing {}", path.display()), e))?;
    let scenario = Scenario::parse(&welcome.scenario, &path.display().to_string())?;
    fly_joined(a, &scenario, &welcome, term)
}

fn fly_joined(
    a: &JoiningHostArgs,
    scenario: &Scenario,
    welcome: &Welcome,
    term: Termination,
) -> Result<(), BridgeError> {
    let (run, clock) = (welcome.run.as_str(), welcome.clock);
    let plan = VehiclePlacement::new(scenario, &a.host);
    // This host's own board: its /dev/shm is its own. Created in real time
    // too, as the main host's: a beacon round counts on it.
    runtime::step_board::StepBoard::create(&a.prefix, scenario.vehicles.len())?;
    let cfg = net::config(
        None,
        Some((&a.connect, a.patience())),
        scenario.network.lease_ms,
    )?;
    let session = net::open(cfg, &format!("connecting to {}", a.connect))?;
    let transport = ZenohTransport::open(&session, run, &a.host)?;
    let ipc = LocalIpc {
        cfg: runtime::ipc::load_config(&a.iox_config)?,
        prefix: a.prefix.clone(),
    };
    let step_file = a.dir.join(shared::run::JOINED_STEP_FILE);
    let relay = Relay::new(
        &plan,
        &transport,
        ipc,
        clock,
        Side::Joined { step_file },
        term,
    )?;
    // Cheap, and answered only when the main host profiles.
    let _pong = crate::ping::answer(&session, run, &a.host)?;
    let ran = relay.run(|| {
        relay.await_peer(MAIN_HOST, Duration::from_secs(10))?;
        say(&format!("ready {}", clock.name()));
        Ok(())
    });
    relay.tell_the_end();
    ran?;
    relay.report();
    relay.send_logs(&a.dir);
    linger(session);
    Ok(())
}
