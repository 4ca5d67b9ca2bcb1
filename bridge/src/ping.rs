//! `up --profile` across hosts: what crossing costs, on the main host's
//! clock alone (hosts' clocks are unrelated: a duration is only ever taken
//! between two instants of one host). Two measures, written beside the
//! agents' histograms in `<run dir>/profile/`:
//!
//! * `zenoh-<host>.hdr`: a Zenoh ping-pong with each other host's bridge,
//!   back to back, before the flight: half of each round trip (the floor a
//!   remote hop cannot beat), on keys of its own (`sp/<run>/ping/<host>`,
//!   answered on `sp/<run>/pong/<host>`), never in the run's streams;
//! * `remote.hdr`: for every command from another host, the world's state
//!   published -> that command published here by the bridge (the state's
//!   stamp travels with the command, `Command::answers`): the end-to-end
//!   of a remote vehicle, two crossings and the remote host's hops in it.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use hdrhistogram::serialization::{Serializer, V2Serializer};
use zenoh::handlers::FifoChannel;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

use crate::error::BridgeError;
use crate::transport::TransportError;

/// Round trips of the ping-pong baseline, per host.
const ROUNDS: u32 = 500;

fn ping_key(run: &str, host: &str) -> String {
    format!("sp/{run}/ping/{host}")
}

fn pong_key(run: &str, host: &str) -> String {
    format!("sp/{run}/pong/{host}")
}

pub(crate) fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds")
}

/// Writes `h` as one HdrHistogram V2 blob.
pub(crate) fn write(h: &Histogram<u64>, path: &Path) -> Result<(), BridgeError> {
    let mut blob = Vec::new();
    V2Serializer::new()
        .serialize(h, &mut blob)
        .map_err(|e| BridgeError::Histogram(format!("{e:?}")))?;
    std::fs::write(path, blob)
        .map_err(|e| BridgeError::io(format!("writing {}", path.display()), e))
}

/// A joined host: answers each ping at once with its own bytes, for as
/// long as the returned subscriber lives.
pub(crate) fn answer(
    session: &Session,
    run: &str,
    me: &str,
) -> Result<zenoh::pubsub::Subscriber<()>, BridgeError> {
    let pong = session
        .declare_publisher(pong_key(run, me))
        .congestion_control(CongestionControl::Block)
        .priority(Priority::DataHigh)
        .express(true)
        .wait()
        .map_err(|e| TransportError::zenoh("pong publisher", e))?;
    session
        .declare_subscriber(ping_key(run, me))
        .callback(move |s| {
            let _ = pong.put(s.payload().clone()).wait();
        })
        .wait()
        .map_err(|e| TransportError::zenoh("ping subscriber", e).into())
}

/// The main host: once `host`'s bridge answers (within `patience`), the
/// ping-pong baseline with it, into `<dir>/zenoh-<host>.hdr`.
pub(crate) fn measure(
    session: &Session,
    run: &str,
    host: &str,
    dir: &Path,
) -> Result<PathBuf, BridgeError> {
    let ping = session
        .declare_publisher(ping_key(run, host))
        .congestion_control(CongestionControl::Block)
        .priority(Priority::DataHigh)
        .express(true)
        .wait()
        .map_err(|e| TransportError::zenoh("ping publisher", e))?;
    let pong = session
        .declare_subscriber(pong_key(run, host))
        .with(FifoChannel::new(16))
        .wait()
        .map_err(|e| TransportError::zenoh("pong subscriber", e))?;
    let patience = Duration::from_secs(300);
    let until = Instant::now() + patience;
    while !ping.matching_status().wait().is_ok_and(|m| m.matching()) {
        if Instant::now() > until {
            return Err(BridgeError::NotListening {
                host: host.to_string(),
                after: patience,
            });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let mut h = histogram();
    for round in 0..ROUNDS {
        let sent = Instant::now();
        ping.put(round.to_le_bytes().to_vec())
            .wait()
            .map_err(|e| TransportError::zenoh(format!("ping to host {host}"), e))?;
        loop {
            let s = pong
                .recv_timeout(Duration::from_secs(2))
                .map_err(|e| TransportError::zenoh(format!("pong from host {host}"), e))?
                .ok_or_else(|| BridgeError::NoPong(host.to_string()))?;
            if s.payload().to_bytes().as_ref() == round.to_le_bytes() {
                break;
            }
        }
        let one_way = sent.elapsed().as_nanos() as u64 / 2;
        h.saturating_record(one_way.max(1));
    }
    let path = dir.join(format!("zenoh-{host}.hdr"));
    write(&h, &path)?;
    Ok(path)
}
