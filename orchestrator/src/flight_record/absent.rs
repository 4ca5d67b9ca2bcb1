//! [`FlightRecord`] in an orchestrator built without the view: it records
//! nothing, and a run that asks for a recording or the live view is refused
//! before it starts, with the command that builds them.

use std::path::{Path, PathBuf};

use anyhow::{Result, bail};
use model::scenario::Scenario;
use shared::msg::{Beacon, LidarScan};
use shared::outcome::Outcome;

use super::{BUILD_VIEW, LiveOptions};
use crate::ground::Frame;
use crate::summary::RunEvent;

/// Nothing asked for, nothing kept.
pub struct FlightRecord;

impl FlightRecord {
    /// The recorder of a run that asks for neither `record` nor `live`; a
    /// run asking for either is refused.
    pub fn open(
        _run_dir: &Path,
        _scenario: &Scenario,
        record: bool,
        live: Option<LiveOptions>,
    ) -> Result<Self> {
        let asked = match (record, live.is_some()) {
            (true, true) => "--record and --live need",
            (true, false) => "--record needs",
            (false, true) => "--live needs",
            (false, false) => return Ok(Self),
        };
        bail!("{asked} the Foxglove view, which this orchestrator was built without: {BUILD_VIEW}")
    }

    pub fn beacon(&mut self, _: &Beacon) {}

    pub fn frame(&mut self, _: &Frame) {}

    pub fn scan(&mut self, _: &LidarScan) {}

    pub fn events(&mut self, _: &[RunEvent]) {}

    /// No file was written.
    pub fn finish(self, _: &Outcome) -> Result<Option<PathBuf>> {
        Ok(None)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_or_the_live_view_asked_of_a_build_without_them_names_the_build() {
        let s = Scenario::parse(include_str!("../../../scenarios/los-follow.toml"), "s").unwrap();
        let dir = Path::new("/nonexistent");
        assert!(FlightRecord::open(dir, &s, false, None).is_ok());
        let live = LiveOptions {
            addr: "127.0.0.1:0".parse().unwrap(),
            speed: None,
        };
        for (record, live, asked) in [(true, None, "--record"), (false, Some(live), "--live")] {
            let e = FlightRecord::open(dir, &s, record, live)
                .err()
                .unwrap()
                .to_string();
            assert!(e.starts_with(asked) && e.contains("--features view"), "{e}");
        }
    }
}
