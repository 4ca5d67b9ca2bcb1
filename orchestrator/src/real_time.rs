//! Whether a real-time run kept real time, from the world's telemetry: how
//! late each tick came (`TelemetryHeader::late_ns`) and how old each
//! vehicle's command was when the world flew it (`VehicleRecord::
//! command_age`, and `RecordFlags::FAILSAFE` where it was too old and the
//! vehicle held), and how fast simulated time went against the wall clock
//! (the frames' stamps: a world whose every tick takes longer than `dt` is
//! never far behind its last tick, but runs slow). The verdict says so when
//! real time was not kept (`Outcome::late`), and `summary.json` carries the
//! figures.

use serde::{Deserialize, Serialize};
use shared::msg::{RecordFlags, TelemetryHeader, VehicleRecord};

/// How a real-time run kept its clock (`summary.json`'s `real_time`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RealTime {
    /// Simulated seconds per wall-clock second (`up --time-scale`).
    pub time_scale: f64,
    /// Ticks recorded.
    pub ticks: u64,
    /// Ticks that came more than one period (`dt` over the time scale)
    /// behind their schedule.
    pub late_ticks: u64,
    /// The latest tick behind its schedule, wall-clock s.
    pub worst_late_s: f64,
    /// The oldest command a vehicle flew, simulated s.
    pub oldest_command_s: f64,
    /// Vehicle-steps held by the offboard-loss failsafe (a command older
    /// than `[realtime] command_timeout_s`).
    pub held_vehicle_steps: u64,
    /// Simulated time over wall-clock time, from the first tick recorded
    /// to the last (the time scale when kept).
    pub speed: f64,
    /// Ticks the world flew whose telemetry the recorder never received.
    pub unrecorded_ticks: u64,
    /// The first and the newest tick recorded: step and when it went out
    /// (monotonic ns).
    #[serde(skip)]
    span: Option<((u64, u64), (u64, u64))>,
}

/// Below this share of its time scale, a run did not keep real time.
const SLOWEST: f64 = 0.95;

impl RealTime {
    /// Nothing recorded yet, on a clock of `time_scale`.
    pub fn new(time_scale: f64) -> Self {
        Self {
            time_scale,
            ..Default::default()
        }
    }

    /// Takes in one tick's telemetry, of a run whose control period is
    /// `dt` simulated seconds.
    pub fn note(&mut self, header: &TelemetryHeader, records: &[VehicleRecord], dt: f64) {
        self.note_span(header.stamp.step, header.stamp.sent_ns, dt);
        let late_s = header.late_ns as f64 * 1e-9;
        self.ticks += 1;
        self.late_ticks += u64::from(late_s > dt / self.time_scale);
        self.worst_late_s = self.worst_late_s.max(late_s);
        let flying = records.iter().filter(|r| {
            r.flags.contains(RecordFlags::LIVE) && !r.flags.contains(RecordFlags::CRASHED)
        });
        for r in flying {
            if r.flags.contains(RecordFlags::FAILSAFE) {
                self.held_vehicle_steps += 1;
            } else {
                self.oldest_command_s = self.oldest_command_s.max(r.command_age as f64 * dt);
            }
        }
    }

    fn note_span(&mut self, step: u64, sent_ns: u64, dt: f64) {
        let (first, last) = self.span.get_or_insert(((step, sent_ns), (step, sent_ns)));
        self.unrecorded_ticks += step.saturating_sub(last.0 + 1);
        *last = (step, sent_ns);
        let wall_s = last.1.saturating_sub(first.1) as f64 * 1e-9;
        if wall_s > 0.0 {
            self.speed = (last.0 - first.0) as f64 * dt / wall_s;
        }
    }

    /// Whether every tick came on time, simulated time kept pace, and no
    /// vehicle had to hold.
    pub fn kept(&self) -> bool {
        let paced =
            self.span.is_none_or(|(f, l)| l.0 == f.0) || self.speed >= SLOWEST * self.time_scale;
        self.late_ticks == 0 && self.held_vehicle_steps == 0 && paced
    }

    /// "38 % of ticks late by more than dt (worst 2.1 s); oldest command
    /// flown 0.45 s; 120 vehicle-steps held on stale commands".
    pub fn describe(&self) -> String {
        let share = 100.0 * self.late_ticks as f64 / self.ticks.max(1) as f64;
        let mut s = format!(
            "simulated time ran at {:.2}x the wall clock; {share:.0} % of ticks late by more \
             than dt (worst {:.2} s); oldest command flown {:.2} s",
            self.speed, self.worst_late_s, self.oldest_command_s
        );
        if self.held_vehicle_steps > 0 {
            s += &format!(
                "; {} vehicle-steps held on stale commands",
                self.held_vehicle_steps
            );
        }
        if self.unrecorded_ticks > 0 {
            s += &format!("; {} ticks unrecorded", self.unrecorded_ticks);
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Step `k`'s telemetry, sent at k·50 ms plus `late_ms`.
    fn tick(
        k: u64,
        late_ms: u64,
        records: &[(u32, RecordFlags)],
    ) -> (TelemetryHeader, Vec<VehicleRecord>) {
        let header = TelemetryHeader {
            stamp: shared::msg::Stamp {
                step: k,
                sent_ns: (k * 50 + late_ms) * 1_000_000,
            },
            late_ns: late_ms * 1_000_000,
            ..Default::default()
        };
        let records = records
            .iter()
            .map(|&(age, flags)| VehicleRecord {
                command_age: age,
                flags: flags | RecordFlags::LIVE,
                ..Default::default()
            })
            .collect();
        (header, records)
    }

    #[test]
    fn on_time_ticks_and_fresh_commands_keep_real_time() {
        let mut rt = RealTime::new(1.0);
        for k in 0..10 {
            let (h, r) = tick(
                k,
                2,
                &[(0, RecordFlags::empty()), (1, RecordFlags::empty())],
            );
            rt.note(&h, &r, 0.05);
        }
        assert!(rt.kept());
        assert_eq!(rt.ticks, 10);
        assert!((rt.speed - 1.0).abs() < 1e-9);
        assert!((rt.oldest_command_s - 0.05).abs() < 1e-12);
    }

    #[test]
    fn late_ticks_and_held_vehicles_are_counted_and_said() {
        let mut rt = RealTime::new(1.0);
        for (k, late) in [(0, 0), (1, 80), (2, 0), (4, 2100)] {
            let (h, r) = tick(
                k,
                late,
                &[(3, RecordFlags::empty()), (12, RecordFlags::FAILSAFE)],
            );
            rt.note(&h, &r, 0.05);
        }
        assert!(!rt.kept());
        assert_eq!((rt.late_ticks, rt.held_vehicle_steps), (2, 4));
        assert_eq!(rt.unrecorded_ticks, 1, "step 3 never reached the recorder");
        assert_eq!(
            rt.describe(),
            "simulated time ran at 0.09x the wall clock; 50 % of ticks late by more than dt \
             (worst 2.10 s); oldest command flown 0.15 s; 4 vehicle-steps held on stale \
             commands; 1 ticks unrecorded"
        );
    }

    #[test]
    fn a_world_slower_than_its_ticks_does_not_keep_real_time() {
        // Every tick 40 ms behind the last: never a period late, but 0.56x.
        let mut rt = RealTime::new(1.0);
        for k in 0..20 {
            let header = TelemetryHeader {
                stamp: shared::msg::Stamp {
                    step: k,
                    sent_ns: k * 90_000_000,
                },
                late_ns: 40_000_000,
                ..Default::default()
            };
            rt.note(&header, &[], 0.05);
        }
        assert_eq!(rt.late_ticks, 0);
        assert!((rt.speed - 0.05 / 0.09).abs() < 1e-9);
        assert!(!rt.kept());
    }

    #[test]
    fn a_slower_time_scale_allows_longer_ticks() {
        // At 0.25 a period is 0.2 s of wall time: 80 ms is on time.
        let mut rt = RealTime::new(0.25);
        for k in 0..3 {
            let header = TelemetryHeader {
                stamp: shared::msg::Stamp {
                    step: k,
                    sent_ns: k * 200_000_000,
                },
                late_ns: 80_000_000,
                ..Default::default()
            };
            rt.note(&header, &[], 0.05);
        }
        assert!(rt.kept());
    }
}
