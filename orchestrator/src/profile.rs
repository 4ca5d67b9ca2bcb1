//! `up --profile`: per-hop latency from each message's producer stamp to its
//! consumer's receipt, as HDR histograms, beside a raw iceoryx2 ping-pong
//! baseline measured in the same run with the same wait strategy.
//!
//! Hops: `state` (world -> agent, measured by the agent), `beacon`
//! (agent -> neighbour, by the neighbour), `command` (agent -> world, from
//! the world's receipt time in telemetry; in real time the world takes
//! commands at its tick, without being woken for each, so there this is
//! mostly the wait for the tick), `end_to_end` (state published -> that
//! step's command sent by the agent: what the swarm adds to a control
//! period) and `compute` (the agent's own observe + decide time per step).
//! These count this host's vehicles only; across hosts the remote ones are
//! `remote` (`remote`), beside a Zenoh ping-pong baseline.

pub(crate) mod remote;

use std::io::Read;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use hdrhistogram::Histogram;
use hdrhistogram::serialization::Deserializer;
use runtime::ipc::{self, Doorbell, Inbox, Wake};
use serde::Serialize;
use shared::msg::{RecordFlags, Stamp, VehicleRecord};
use shared::topic::{Limits, Topic};

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds")
}

/// One histogram as `latency.json` shows it, in microseconds.
#[derive(Debug, Serialize)]
pub struct Stats {
    pub count: u64,
    pub min_us: f64,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl From<&Histogram<u64>> for Stats {
    fn from(h: &Histogram<u64>) -> Self {
        let us = |ns: u64| ns as f64 / 1e3;
        Self {
            count: h.len(),
            min_us: us(h.min()),
            p50_us: us(h.value_at_quantile(0.5)),
            p90_us: us(h.value_at_quantile(0.9)),
            p99_us: us(h.value_at_quantile(0.99)),
            p999_us: us(h.value_at_quantile(0.999)),
            max_us: us(h.max()),
        }
    }
}

/// The world-side hops, fed from telemetry as the run flies.
pub struct Latency {
    command: Histogram<u64>,
    end_to_end: Histogram<u64>,
    /// Vehicles flying on another host, left out: their commands' stamps
    /// are another clock's.
    others: Vec<u32>,
}

impl Default for Latency {
    fn default() -> Self {
        Self::leaving_out(Vec::new())
    }
}

impl Latency {
    /// Hops of every vehicle but `others` (those on other hosts).
    pub fn leaving_out(others: Vec<u32>) -> Self {
        Self {
            command: histogram(),
            end_to_end: histogram(),
            others,
        }
    }

    /// Takes in one step's records: every command that answered the step.
    pub fn frame(&mut self, records: &[VehicleRecord]) {
        let answered = RecordFlags::LIVE | RecordFlags::ANSWERED;
        for r in records
            .iter()
            .filter(|r| r.flags & answered == answered && !self.others.contains(&r.id))
        {
            let received = r.command_received_ns;
            self.command
                .saturating_record(received.saturating_sub(r.command_sent_ns).max(1));
            self.end_to_end
                .saturating_record(r.command_sent_ns.saturating_sub(r.state_sent_ns).max(1));
        }
    }

    /// Merges the agents' histogram files in `dir` and writes
    /// `latency.json` beside it; returns the report.
    pub fn write(
        &self,
        baselines: &Baselines,
        agent_files: &[std::path::PathBuf],
        out: &Path,
    ) -> Result<Report> {
        let (mut state, mut beacon, mut compute) = (histogram(), histogram(), histogram());
        for f in agent_files {
            let [s, b, c] = read_agent(f)?;
            state.add(&s)?;
            beacon.add(&b)?;
            compute.add(&c)?;
        }
        let report = Report {
            baseline: Stats::from(&baselines.back_to_back),
            baseline_paced: Stats::from(&baselines.paced),
            hops: Hops {
                state: Stats::from(&state),
                beacon: Stats::from(&beacon),
                command: Stats::from(&self.command),
                end_to_end: Stats::from(&self.end_to_end),
                compute: Stats::from(&compute),
            },
            remote: remote::read_dir(&out.with_file_name("profile"))?,
        };
        std::fs::write(out, serde_json::to_string_pretty(&report)?)?;
        Ok(report)
    }
}

#[derive(Debug, Serialize)]
pub struct Hops {
    pub state: Stats,
    pub beacon: Stats,
    pub command: Stats,
    pub end_to_end: Stats,
    pub compute: Stats,
}

#[derive(Debug, Serialize)]
pub struct Report {
    /// Back-to-back ping-pong, one way ([`Baselines::back_to_back`]).
    pub baseline: Stats,
    /// Paced at `dt`, one way to an idle peer ([`Baselines::paced`]).
    pub baseline_paced: Stats,
    pub hops: Hops,
    /// Across hosts only: the remote vehicles' hops, measured on the main
    /// host's clock (`remote::Remote`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub remote: Option<remote::Remote>,
}

impl Report {
    /// The table `up --profile` prints.
    pub fn table(&self) -> String {
        let base = self.baseline.p50_us.max(1e-9);
        let mut out = format!(
            "{:<11} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10}  p50/baseline\n",
            "hop", "count", "p50 µs", "p90 µs", "p99 µs", "p99.9 µs", "max µs"
        );
        let mut rows = vec![
            ("baseline", &self.baseline),
            ("paced", &self.baseline_paced),
            ("state", &self.hops.state),
            ("beacon", &self.hops.beacon),
            ("command", &self.hops.command),
            ("end_to_end", &self.hops.end_to_end),
            ("compute", &self.hops.compute),
        ];
        if let Some(r) = &self.remote {
            rows.push(("zenoh", &r.baseline_zenoh));
            rows.push(("remote e2e", &r.end_to_end));
        }
        for (name, s) in rows {
            out.push_str(&format!(
                "{name:<11} {:>9} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {:>10.1}  {:>6.1}x\n",
                s.count,
                s.p50_us,
                s.p90_us,
                s.p99_us,
                s.p999_us,
                s.max_us,
                s.p50_us / base
            ));
        }
        out
    }
}

fn read_agent(path: &Path) -> Result<[Histogram<u64>; 3]> {
    let mut bytes = Vec::new();
    std::fs::File::open(path)
        .with_context(|| format!("agent profile {}", path.display()))?
        .read_to_end(&mut bytes)?;
    let mut at = 0usize;
    let mut next = || -> Result<Histogram<u64>> {
        let len = u32::from_le_bytes(
            bytes
                .get(at..at + 4)
                .context("truncated profile")?
                .try_into()?,
        ) as usize;
        let blob = bytes
            .get(at + 4..at + 4 + len)
            .context("truncated profile")?;
        at += 4 + len;
        Deserializer::new()
            .deserialize(&mut &blob[..])
            .map_err(|e| anyhow::anyhow!("{}: {e:?}", path.display()))
    };
    Ok([next()?, next()?, next()?])
}

const ROUND_TRIPS: usize = 10_000;

fn baseline_topics() -> [Topic; 4] {
    let l = Limits {
        publishers: 2,
        subscribers: 2,
        nodes: 3,
        buffer: 4,
        history: 0,
    };
    [
        "swarmpass/baseline/ping",
        "swarmpass/baseline/pong",
        "swarmpass/baseline/ping-inbox",
        "swarmpass/baseline/pong-inbox",
    ]
    .map(|n| Topic {
        name: n.into(),
        limits: l,
    })
}

/// Paced round trips: at a 20 Hz `dt`, 5 s of pings.
const PACED_TRIPS: usize = 100;

/// The floors a run's hops are read against, measured by a raw iceoryx2
/// ping-pong with a second process (this binary as `ping-peer`), one
/// 16-byte stamp each way, both waking on an inbox event exactly as the
/// swarm does.
pub struct Baselines {
    /// Back to back: the peer -> us one-way latency while both are busy.
    pub back_to_back: Histogram<u64>,
    /// Paced at the scenario's `dt`, so the peer's CPU idles between pings
    /// as an agent's does between states: us -> peer one-way (the ping's
    /// send to the peer's reply, both stamped on this machine's clock).
    pub paced: Histogram<u64>,
}

/// Measures both [`Baselines`] under the iceoryx2 prefix `prefix`, the
/// paced one at `dt`.
pub fn baselines(prefix: &str, dt: Duration) -> Result<Baselines> {
    let cfg = ipc::run_config(prefix)?;
    let node = ipc::node(&cfg, "baseline-ping")?;
    let [ping, pong, ping_inbox, pong_inbox] = baseline_topics();
    let mut pinger = Pinger {
        tx: ipc::publisher::<Stamp>(&node, &ping)?,
        rx: ipc::subscriber::<Stamp>(&node, &pong, 4)?,
        inbox: Inbox::open(&node, &ping_inbox)?,
        peer_bell: Doorbell::open(&node, &pong_inbox)?,
        peer: spawn_peer(prefix)?,
    };
    let mut back_to_back = histogram();
    for k in 0..ROUND_TRIPS as u64 {
        let (_, reply) = pinger.round_trip(k)?;
        let now = shared::clock::monotonic_ns();
        back_to_back.saturating_record(now.saturating_sub(reply.sent_ns).max(1));
    }
    let mut paced = histogram();
    for k in 0..PACED_TRIPS as u64 {
        std::thread::sleep(dt);
        let (sent, reply) = pinger.round_trip(ROUND_TRIPS as u64 + k)?;
        paced.saturating_record(reply.sent_ns.saturating_sub(sent).max(1));
    }
    let _ = pinger.peer.kill();
    let _ = pinger.peer.wait();
    Ok(Baselines {
        back_to_back,
        paced,
    })
}

fn spawn_peer(prefix: &str) -> Result<std::process::Child> {
    let exe = std::env::current_exe()?;
    let mut peer = Command::new(exe)
        .args(["ping-peer", "--prefix", prefix])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("starting the baseline peer")?;
    // The peer says it is ready on stdout.
    let mut ready = [0u8; 1];
    peer.stdout
        .take()
        .context("peer stdout")?
        .read_exact(&mut ready)?;
    Ok(peer)
}

struct Pinger {
    tx: iceoryx2::port::publisher::Publisher<ipc::Svc, Stamp, ()>,
    rx: iceoryx2::port::subscriber::Subscriber<ipc::Svc, Stamp, ()>,
    inbox: Inbox,
    peer_bell: Doorbell,
    peer: std::process::Child,
}

impl Pinger {
    /// Sends ping `k`; returns when it was sent and the peer's reply.
    fn round_trip(&mut self, k: u64) -> Result<(u64, Stamp)> {
        let ping = Stamp::now(k);
        self.tx
            .send_copy(ping)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        self.peer_bell.ring(Wake::Beacon);
        loop {
            if let Ok(Some(s)) = self.rx.receive() {
                return Ok((ping.sent_ns, *s));
            }
            if self.inbox.wait(Duration::from_secs(2)).is_empty() && self.peer.try_wait()?.is_some()
            {
                bail!("the baseline peer died");
            }
        }
    }
}

/// The peer side of [`baselines`]: answers every ping at once, until no
/// ping has come for a while (or it is killed).
pub fn ping_peer(prefix: &str) -> Result<()> {
    use std::io::Write;
    let cfg = ipc::run_config(prefix)?;
    let node = ipc::node(&cfg, "baseline-pong")?;
    let [ping, pong, ping_inbox, pong_inbox] = baseline_topics();
    let rx = ipc::subscriber::<Stamp>(&node, &ping, 4)?;
    let tx = ipc::publisher::<Stamp>(&node, &pong)?;
    let inbox = Inbox::open(&node, &pong_inbox)?;
    let bell = Doorbell::open(&node, &ping_inbox)?;
    std::io::stdout().write_all(b"r")?;
    std::io::stdout().flush()?;
    let mut silent = 0;
    while silent < 5 {
        let Ok(Some(ping)) = rx.receive() else {
            silent = if inbox.wait(Duration::from_secs(2)).is_empty() {
                silent + 1
            } else {
                0
            };
            continue;
        };
        tx.send_copy(Stamp::now(ping.step))
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        bell.ring(Wake::Beacon);
    }
    Ok(())
}
