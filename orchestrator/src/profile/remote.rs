//! `up --profile` across hosts: the remote hops the main host's bridge
//! measured (`bridge::ping`: all on the main host's clock, never one host's
//! stamp against another's), read back from `<run dir>/profile/`.

use std::path::Path;

use anyhow::Result;
use hdrhistogram::Histogram;
use hdrhistogram::serialization::Deserializer;
use serde::Serialize;

use super::{Stats, histogram};

/// The remote rows of `latency.json` (key `remote`).
#[derive(Debug, Serialize)]
pub struct Remote {
    /// Zenoh ping-pong between the main host's bridge and every other
    /// host's, back to back before the flight: one way (half a round trip).
    pub baseline_zenoh: Stats,
    /// A remote vehicle's state published by the world -> that step's
    /// command published back on the main host: the local `end_to_end`
    /// plus two crossings and both bridges.
    pub end_to_end: Stats,
}

fn read(path: &Path) -> Result<Histogram<u64>> {
    let bytes = std::fs::read(path)?;
    Deserializer::new()
        .deserialize(&mut &bytes[..])
        .map_err(|e| anyhow::anyhow!("{}: {e:?}", path.display()))
}

/// What the bridge left in `profile` (a run dir's `profile/`), or `None`
/// for a run on one host.
pub(crate) fn read_dir(profile: &Path) -> Result<Option<Remote>> {
    let remote = profile.join("remote.hdr");
    if !remote.exists() {
        return Ok(None);
    }
    let mut baseline = histogram();
    for entry in std::fs::read_dir(profile)?.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        if name.starts_with("zenoh-") && name.ends_with(".hdr") {
            baseline.add(read(&entry.path())?)?;
        }
    }
    Ok(Some(Remote {
        baseline_zenoh: Stats::from(&baseline),
        end_to_end: Stats::from(&read(&remote)?),
    }))
}
