//! A run with no flight.mcap, recorded afresh from its trace.csv and
//! scenario.toml through the same channels as `up --record` (in memory):
//! vehicles, frames, commands and beacons' attributes. What the trace does
//! not hold is missing: LiDAR scans, events, and which vehicles were down.

use std::collections::BTreeMap;
use std::path::Path;

use anyhow::{Context, Result};
use model::scenario::Scenario;
use shared::msg::{Beacon, RecordFlags, Stamp, TelemetryHeader, VehicleRecord};
use shared::outcome::Outcome;

use crate::flight_record::{FlightRecord, McapTarget};
use crate::ground::Frame;
use crate::trace::{self, TraceRow};

/// flight.mcap's bytes as `up --record` would have written them, from
/// `<run_dir>/trace.csv` and `<run_dir>/scenario.toml`.
pub(crate) fn record(run_dir: &Path) -> Result<Vec<u8>> {
    let scenario_path = run_dir.join("scenario.toml");
    let scenario = Scenario::load_with(&scenario_path, world::validate)
        .with_context(|| format!("{}: no recording to replay", run_dir.display()))?;
    let rows = trace::read(run_dir.join("trace.csv"))?;
    let mut flight = FlightRecord::start(&scenario, Some(McapTarget::Memory), None)?;
    let mut steps: BTreeMap<u64, Vec<TraceRow>> = BTreeMap::new();
    for r in rows {
        steps.entry(r.step).or_default().push(r);
    }
    for (step, rows) in &steps {
        for r in rows {
            flight.beacon(&beacon(*step, r));
        }
        flight.frame(&frame(*step, rows));
    }
    flight.finish_to_bytes(outcome(run_dir).as_ref())
}

/// summary.json's outcome, if the run left one.
fn outcome(run_dir: &Path) -> Option<Outcome> {
    let summary = crate::summary::read(&run_dir.join("summary.json")).ok()??;
    Some(summary.outcome)
}

fn beacon(step: u64, r: &TraceRow) -> Beacon {
    Beacon {
        stamp: Stamp { step, sent_ns: 0 },
        id: r.id,
        attribute: r.attribute,
        position: r.pos(),
        velocity: r.vel(),
        tracking_error: r.tracking_error,
        ..Default::default()
    }
}

fn frame(step: u64, rows: &[TraceRow]) -> Frame {
    let records = rows
        .iter()
        .map(|r| {
            let q = nalgebra::UnitQuaternion::from_euler_angles(r.roll, r.pitch, r.yaw);
            VehicleRecord {
                id: r.id,
                flags: RecordFlags::LIVE,
                position: r.pos(),
                velocity: r.vel(),
                command: r.cmd(),
                attitude: [q.w, q.i, q.j, q.k],
                ..Default::default()
            }
        })
        .collect();
    Frame {
        header: TelemetryHeader {
            stamp: Stamp { step, sent_ns: 0 },
            t: rows.first().map_or(0.0, |r| r.t),
            ..Default::default()
        },
        records,
    }
}
