//! Whether a real-time run kept real time, from the world's telemetry: how
//! many ticks came late and how late (`TelemetryHeader::late_ticks`,
//! `worst_late_ns`), how old the commands the world flew were and how many
//! vehicle-steps held on a stale one (`oldest_command_age`,
//! `held_vehicle_steps`), and how fast simulated time went against the wall clock
//! (the frames' stamps: a world whose every tick takes longer than `dt` is
//! never far behind its last tick, but runs slow). The verdict says so when
//! real time was not kept (`Outcome::late`), and `summary.json` carries the
//! figures.

use serde::{Deserialize, Serialize};
use shared::msg::TelemetryHeader;

/// How a real-time run kept its clock (`summary.json`'s `real_time`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct RealTime {
    /// Simulated seconds per wall-clock second (`up --time-scale`).
    pub time_scale: f64,
    /// Ticks flown, from the first recorded to the newest.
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
    /// `dt` simulated seconds. The world counts the late ticks, the held
    /// vehicle-steps and the oldest command itself, so every frame carries
    /// the totals so far and a frame the recorder missed loses nothing.
    pub fn note(&mut self, header: &TelemetryHeader, dt: f64) {
        self.note_span(header.stamp.step, header.stamp.sent_ns, dt);
        self.late_ticks = self.late_ticks.max(header.late_ticks as u64);
        self.worst_late_s = self.worst_late_s.max(header.worst_late_ns as f64 * 1e-9);
        self.held_vehicle_steps = self.held_vehicle_steps.max(header.held_vehicle_steps);
        self.oldest_command_s = self
            .oldest_command_s
            .max(header.oldest_command_age as f64 * dt);
    }

    fn note_span(&mut self, step: u64, sent_ns: u64, dt: f64) {
        let (first, last) = self.span.get_or_insert(((step, sent_ns), (step, sent_ns)));
        self.ticks = step - first.0 + 1;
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
    use shared::msg::Stamp;

    /// Step `k`'s header, sent at `sent_ms`, with the world's totals.
    fn header(
        k: u64,
        sent_ms: u64,
        late_ticks: u32,
        worst_ms: u64,
        held: u64,
        oldest: u32,
    ) -> TelemetryHeader {
        TelemetryHeader {
            stamp: Stamp {
                step: k,
                sent_ns: sent_ms * 1_000_000,
            },
            late_ticks,
            worst_late_ns: worst_ms * 1_000_000,
            held_vehicle_steps: held,
            oldest_command_age: oldest,
            ..Default::default()
        }
    }

    #[test]
    fn on_time_ticks_and_fresh_commands_keep_real_time() {
        let mut rt = RealTime::new(1.0);
        for k in 0..10 {
            rt.note(&header(k, k * 50 + 2, 0, 2, 0, 1), 0.05);
        }
        assert!(rt.kept());
        assert_eq!(rt.ticks, 10);
        assert!((rt.speed - 1.0).abs() < 1e-9);
        assert!((rt.oldest_command_s - 0.05).abs() < 1e-12);
    }

    #[test]
    fn late_ticks_and_held_vehicles_are_said_even_from_missed_frames() {
        let mut rt = RealTime::new(1.0);
        rt.note(&header(0, 0, 0, 0, 0, 0), 0.05);
        rt.note(&header(1, 130, 1, 80, 2, 3), 0.05);
        // Step 2 never reached the recorder; step 3 carries its count.
        rt.note(&header(3, 2250, 2, 2100, 4, 3), 0.05);
        assert!(!rt.kept());
        assert_eq!((rt.ticks, rt.late_ticks, rt.held_vehicle_steps), (4, 2, 4));
        assert_eq!(rt.unrecorded_ticks, 1);
        assert_eq!(
            rt.describe(),
            "simulated time ran at 0.07x the wall clock; 50 % of ticks late by more than dt \
             (worst 2.10 s); oldest command flown 0.15 s; 4 vehicle-steps held on stale \
             commands; 1 ticks unrecorded"
        );
    }

    #[test]
    fn a_world_slower_than_its_ticks_does_not_keep_real_time() {
        // Every tick 40 ms behind the last: never a period late, but 0.56x.
        let mut rt = RealTime::new(1.0);
        for k in 0..20 {
            rt.note(&header(k, k * 90, 0, 40, 0, 0), 0.05);
        }
        assert_eq!(rt.late_ticks, 0);
        assert!((rt.speed - 0.05 / 0.09).abs() < 1e-9);
        assert!(!rt.kept());
    }

    #[test]
    fn a_slower_time_scale_keeps_its_own_pace() {
        // At 0.25 a period is 0.2 s of wall time.
        let mut rt = RealTime::new(0.25);
        for k in 0..3 {
            rt.note(&header(k, k * 200, 0, 80, 0, 0), 0.05);
        }
        assert!(rt.kept());
    }
}
