//! Stale inputs fail safe (real time; beyond the thesis, docs/algorithms.md
//! §8). On the wall clock a neighbour's freshest beacon, or the agent's own
//! state, can be many steps old when the machine cannot run every process in
//! time. A method steering on such data steers towards where a vehicle
//! *was*. Whatever the method decided, the agent keeps its distance from
//! every neighbour whose beacon is stale: the part of its command that
//! closes on where that neighbour was last heard is removed while it is
//! within reach of it.
//!
//! Ages are counted in steps from the agent's own state: step numbers are
//! the world's ticks, the same on every host, so no clock of another host is
//! read. A stale neighbour has flown at most `command_timeout_s` on its last
//! command before its own vehicle braked (the world's offboard-loss
//! failsafe), so its reach is bounded. The agent's own state is judged by
//! the world, with the same bound: a command answering an old state is old,
//! and the vehicle brakes instead of flying it.

use nalgebra::Vector3;
use shared::msg::Beacon;

/// The bounds of the check, from the scenario's `[realtime]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Staleness {
    /// Older than this many steps is stale.
    pub after_steps: u64,
    /// The control period, s.
    pub dt: f64,
    /// How long a vehicle flies on an old command before it brakes, s.
    pub command_timeout_s: f64,
    /// Centre distance two vehicles keep at the least, m (two collision
    /// radii and a margin).
    pub keep_out_m: f64,
}

/// What the guard made of a command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Guarded {
    /// Nothing was stale near us: the method's command, bit for bit.
    AsDecided,
    /// The command, with what closed on stale neighbours removed.
    KeptClear(Vector3<f64>),
}

impl Guarded {
    /// The command to send, given the method's `decided` one.
    pub fn command(self, decided: Vector3<f64>) -> Vector3<f64> {
        match self {
            Self::AsDecided => decided,
            Self::KeptClear(v) => v,
        }
    }
}

/// Guards command `v` of a vehicle at `position` whose state is of step
/// `own_step`, against `neighbours`' freshest beacons.
pub fn guard<'a>(
    position: &Vector3<f64>,
    own_step: u64,
    v: &Vector3<f64>,
    neighbours: impl Iterator<Item = &'a Beacon>,
    s: &Staleness,
) -> Guarded {
    let age = |b: &Beacon| own_step.saturating_sub(b.stamp.step);
    let mut out = *v;
    let mut changed = false;
    for b in neighbours.filter(|b| age(b) > s.after_steps) {
        let age_s = age(b) as f64 * s.dt;
        if let Some(w) = keep_clear(position, &out, b, age_s, s) {
            out = w;
            changed = true;
        }
    }
    if changed {
        Guarded::KeptClear(out)
    } else {
        Guarded::AsDecided
    }
}

/// `v` without the part that closes on stale neighbour `b` heard `age_s`
/// ago, if we are within its reach; `None` if `v` needs no change.
fn keep_clear(
    position: &Vector3<f64>,
    v: &Vector3<f64>,
    b: &Beacon,
    age_s: f64,
    s: &Staleness,
) -> Option<Vector3<f64>> {
    let last = shared::msg::v3(b.position);
    let flown = shared::msg::v3(b.velocity).norm() * age_s.min(s.command_timeout_s);
    // Where it may be, and where we may be by the time we hear it again.
    let reach = s.keep_out_m + flown + v.norm() * s.dt * s.after_steps as f64;
    let away = position - last;
    let d = away.norm();
    if d >= reach {
        return None;
    }
    if d < 1e-9 {
        return Some(Vector3::zeros());
    }
    let unit = away / d;
    let closing = v.dot(&unit);
    (closing < 0.0).then(|| v - closing * unit)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::msg::Stamp;

    const S: Staleness = Staleness {
        after_steps: 10,
        dt: 0.05,
        command_timeout_s: 0.5,
        keep_out_m: 0.8,
    };

    fn beacon(step: u64, position: [f64; 3], velocity: [f64; 3]) -> Beacon {
        Beacon {
            stamp: Stamp { step, sent_ns: 0 },
            position,
            velocity,
            ..Default::default()
        }
    }

    #[test]
    fn fresh_beacons_leave_the_command_as_decided() {
        let n = [beacon(99, [0.5, 0.0, 0.0], [1.0, 0.0, 0.0])];
        let g = guard(&Vector3::zeros(), 100, &Vector3::x(), n.iter(), &S);
        assert_eq!(g, Guarded::AsDecided);
        assert_eq!(g.command(Vector3::x()), Vector3::x());
    }

    #[test]
    fn a_late_beacon_ahead_stops_the_approach_but_not_the_sideways_motion() {
        // Neighbour 1 m ahead along +x, last heard 20 steps (1 s) ago.
        let n = [
            beacon(100, [0.0, 5.0, 0.0], [0.0; 3]),
            beacon(80, [1.0, 0.0, 0.0], [0.5, 0.0, 0.0]),
        ];
        let v = Vector3::new(1.0, 0.3, 0.0);
        let g = guard(&Vector3::zeros(), 100, &v, n.iter(), &S);
        let w = g.command(v);
        assert!(matches!(g, Guarded::KeptClear(_)));
        assert!(w.x.abs() < 1e-12, "no closing on the stale one: {w:?}");
        assert!((w.y - 0.3).abs() < 1e-12, "sideways stays: {w:?}");
    }

    #[test]
    fn moving_away_from_a_stale_neighbour_is_allowed() {
        let n = [
            beacon(100, [0.0, 5.0, 0.0], [0.0; 3]),
            beacon(80, [1.0, 0.0, 0.0], [0.0; 3]),
        ];
        let v = Vector3::new(-1.0, 0.0, 0.0);
        assert_eq!(
            guard(&Vector3::zeros(), 100, &v, n.iter(), &S),
            Guarded::AsDecided
        );
    }

    #[test]
    fn a_stale_neighbour_out_of_reach_changes_nothing() {
        let n = [
            beacon(100, [0.0, 5.0, 0.0], [0.0; 3]),
            beacon(80, [6.0, 0.0, 0.0], [0.0; 3]),
        ];
        let v = Vector3::x();
        assert_eq!(
            guard(&Vector3::zeros(), 100, &v, n.iter(), &S),
            Guarded::AsDecided
        );
    }

    #[test]
    fn the_reach_grows_with_how_far_the_neighbour_may_have_flown() {
        // 1.8 m away: out of reach at rest, within it flying at 2 m/s
        // (0.5 s of flight before its vehicle brakes).
        let at = |vel: f64| {
            let n = [
                beacon(100, [0.0, 9.0, 0.0], [0.0; 3]),
                beacon(80, [1.8, 0.0, 0.0], [vel, 0.0, 0.0]),
            ];
            guard(&Vector3::zeros(), 100, &Vector3::x(), n.iter(), &S)
        };
        assert_eq!(at(0.0), Guarded::AsDecided);
        assert!(matches!(at(2.0), Guarded::KeptClear(_)));
    }
}
