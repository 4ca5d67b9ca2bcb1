//! What the agent refuses from its own vehicle: a state or a scan that is
//! not its own or not of a flight's size (`shared::msg`'s `is_sane`), is
//! discarded and counted, never flown on. The neighbours' beacons are
//! judged by `radio::neighbours`.

use shared::msg::{LidarScan, VehicleState};

/// Counts of the vehicle's messages discarded as unfit.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Unfit {
    pub states: u64,
    pub scans: u64,
}

impl Unfit {
    /// `s` if it is fit for vehicle `id`; else counted.
    pub fn state(&mut self, id: u32, s: VehicleState) -> Option<VehicleState> {
        if s.is_sane(id) {
            return Some(s);
        }
        self.states += 1;
        tracing::warn!(agent = id, step = s.stamp.step, "discarded an unfit state");
        None
    }

    /// `scan` if it is fit for vehicle `id`; else counted (once per step:
    /// the same scan is asked about again only at its next step).
    pub fn scan<'s>(&mut self, id: u32, scan: Option<&'s LidarScan>) -> Option<&'s LidarScan> {
        let scan = scan?;
        if scan.is_sane(id) {
            return Some(scan);
        }
        self.scans += 1;
        tracing::warn!(
            agent = id,
            step = scan.stamp.step,
            "discarded an unfit scan"
        );
        None
    }
}
