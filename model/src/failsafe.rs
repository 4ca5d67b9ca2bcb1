//! Stale inputs fail safe (real time; beyond the thesis, docs/algorithms.md
//! §8). On the wall clock a neighbour's freshest beacon, or the agent's own
//! state, can be many steps old when the machine cannot run every process in
//! time. A method steering on such data steers towards where a vehicle
//! *was*. Whatever the method decided, the agent keeps its distance from
//! every neighbour whose beacon is stale: the part of its command that
//! closes on where that neighbour's vehicle stops, had its agent stalled,
//! is removed while it is within reach of it.
//!
//! Ages are counted in steps from the agent's own state: step numbers are
//! the world's ticks, the same on every host, so no clock of another host is
//! read. A stalled agent's vehicle flies its last command until the world's
//! offboard-loss failsafe holds it (`command_timeout_s`), so where it stops
//! is known from its last beacon, to within a step ([`Staleness::if_stalled`]).
//! Not where it was heard: a vehicle following it passes that point, and
//! would then fly on into it. The agent's own state is judged by the world,
//! with the same bound: a command answering an old state is old, and the
//! vehicle brakes instead of flying it.

use crate::scenario::Scenario;
use nalgebra::Vector3;
use shared::msg::Beacon;

/// The bounds of the check, from the scenario's `[realtime]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Staleness {
    /// Older than this many steps is stale.
    pub after_steps: u64,
    /// The control period, s.
    pub dt: f64,
    /// The world flies a command at most this many steps past the state it
    /// answers, then holds the vehicle (`[realtime] command_timeout_s`).
    pub command_timeout_steps: u64,
    /// Centre distance two vehicles keep at the least, m (two collision
    /// radii and a margin).
    pub keep_out_m: f64,
    /// Centre distance at which two vehicles touch: two collision radii, m.
    pub contact_m: f64,
}

/// Where a vehicle is and how fast it flies.
pub type Motion = (Vector3<f64>, Vector3<f64>);

impl Staleness {
    /// The bounds of `scenario`, in its steps. A beacon is stale once older
    /// than `stale_after_s`, or once its sender's vehicle may be held
    /// without our knowing, whichever comes first: a vehicle may stop
    /// `command_timeout_steps` after its last beacon ([`Self::if_stalled`]),
    /// and one taken as flying on a step after it stopped is flown into.
    pub fn of(scenario: &Scenario) -> Self {
        let (rt, dt) = (&scenario.realtime, scenario.dt);
        let hold = rt.command_timeout_steps(dt);
        Self {
            after_steps: rt.stale_after_steps(dt).min(hold - 1).max(1),
            dt,
            command_timeout_steps: hold,
            // Two bodies and the LOS avoidance margin (eq. 3.15).
            keep_out_m: 2.0 * scenario.collision_radius + 0.5,
            contact_m: 2.0 * scenario.collision_radius,
        }
    }

    /// Whether a beacon `age` steps old is stale.
    pub fn is_stale(&self, age: u64) -> bool {
        age > self.after_steps
    }

    /// Where a vehicle heard `age` steps ago at `position` flying
    /// `velocity` is now, and how fast it flies, if its agent stalled: the
    /// world flew its last command (taken at that velocity) at the step it
    /// answered and the `command_timeout_steps` after it, then held it at
    /// rest. That command answered the beacon's step or, stalled between
    /// its beacon and its command, the step before: the vehicle stops one
    /// step sooner. Both, the sooner first.
    ///
    /// A command's [`lease`] may hold it sooner still, anywhere on its way
    /// from where it was heard: only when, flying it, the vehicle could
    /// reach a neighbour (flying on, or held) within the timeout. LOS's
    /// guard keeps clear of that whole way; containment's separation layer
    /// takes these two places (docs/algorithms.md §8).
    pub fn if_stalled(
        &self,
        position: Vector3<f64>,
        velocity: Vector3<f64>,
        age: u64,
    ) -> [Motion; 2] {
        let t = self.command_timeout_steps;
        [t, t + 1].map(|flights| {
            let at = position + velocity * (self.dt * age.min(flights) as f64);
            let flying = age < flights;
            (at, if flying { velocity } else { Vector3::zeros() })
        })
    }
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
    let mut out = *v;
    let mut changed = false;
    for b in neighbours {
        let age = own_step.saturating_sub(b.stamp.step);
        if !s.is_stale(age) {
            continue;
        }
        if let Some(w) = keep_clear(position, &out, b, age, s) {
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

/// `v` without the part that closes on either place stale neighbour `b`,
/// heard `age` steps ago, stops at if its agent stalled, if we are within
/// reach of it; `None` if `v` needs no change.
fn keep_clear(
    position: &Vector3<f64>,
    v: &Vector3<f64>,
    b: &Beacon,
    age: u64,
    s: &Staleness,
) -> Option<Vector3<f64>> {
    let heard = (shared::msg::v3(b.position), shared::msg::v3(b.velocity));
    let stops = s.if_stalled(heard.0, heard.1, age);
    // Held at either stop, or sooner on a short lease: anywhere on its way
    // from where it was heard, of which the place nearest to us counts.
    let nearest = nearest_on((heard.0, stops[1].0), position);
    let mut out = None;
    for at in stops.iter().map(|(at, _)| *at).chain([nearest]) {
        let w = out.unwrap_or(*v);
        out = away_from(position, &w, &at, s).or(out);
    }
    out
}

/// The point of segment `(a, b)` nearest to `p`.
fn nearest_on((a, b): (Vector3<f64>, Vector3<f64>), p: &Vector3<f64>) -> Vector3<f64> {
    let ab = b - a;
    let len2 = ab.norm_squared();
    if len2 < 1e-18 {
        return a;
    }
    a + ab * ((p - a).dot(&ab) / len2).clamp(0.0, 1.0)
}

/// How many steps past its state a vehicle at `position`, whose state is of
/// step `own_step`, may fly command `v` blind before its flight controller
/// should hold it ([`shared::msg::Command::lease_steps`]): the whole steps
/// it keeps out of contact with every neighbour, each taken where its
/// freshest beacon puts it now, flying on as that beacon says or held
/// there, less the step it takes to stop; at most `command_timeout_steps`.
///
/// This is what fails safe when neighbours stall together (beyond the
/// thesis, docs/algorithms.md §8): the world flies a late agent's last
/// command until a newer one comes, and two agents of one overloaded host
/// fall silent at the same steps, so neither can yield to the other. A
/// follower backing away from the one it yields to (eq. 3.16) at that
/// one's speed, into the one behind it, closes at twice the swarm's speed
/// on a line spaced one avoidance radius apart: two steps flown blind
/// were a collision.
pub fn lease<'a>(
    position: &Vector3<f64>,
    own_step: u64,
    v: &Vector3<f64>,
    neighbours: impl Iterator<Item = &'a Beacon>,
    s: &Staleness,
) -> u64 {
    let horizon = s.command_timeout_steps;
    neighbours
        .filter_map(|b| {
            let age = own_step.saturating_sub(b.stamp.step).min(horizon);
            let velocity = shared::msg::v3(b.velocity);
            let now = shared::msg::v3(b.position) + velocity * (s.dt * age as f64);
            // Flying on as heard, or held where it is: the world holds any
            // vehicle whose own command is late past its lease.
            let r = position - now;
            let flying_on = time_to_contact(r, v - velocity, s.contact_m);
            let held = time_to_contact(r, *v, s.contact_m);
            let t = [flying_on, held].into_iter().flatten().reduce(f64::min)?;
            // Flown at an age of k, the command carries the vehicle to
            // where it is k + 1 steps past its state.
            Some(((t / s.dt).floor() as u64).saturating_sub(1))
        })
        .fold(horizon, u64::min)
}

/// When two bodies `r` apart (ours minus theirs), closing at relative
/// velocity `u` (ours minus theirs), come within `contact` of each other;
/// `None` if they never do. Zero if they are in contact and not parting.
fn time_to_contact(r: Vector3<f64>, u: Vector3<f64>, contact: f64) -> Option<f64> {
    let closing = r.dot(&u);
    if closing >= 0.0 {
        return None;
    }
    let gap2 = r.norm_squared() - contact * contact;
    if gap2 <= 0.0 {
        return Some(0.0);
    }
    // |r + u t| = contact: a t² + 2 closing t + gap2 = 0, the first root.
    let a = u.norm_squared();
    let disc = closing * closing - a * gap2;
    (disc >= 0.0).then(|| (-closing - disc.sqrt()) / a)
}

/// `v` without the part that closes on `stops`, if we are within reach of
/// it; `None` if `v` needs no change.
fn away_from(
    position: &Vector3<f64>,
    v: &Vector3<f64>,
    stops: &Vector3<f64>,
    s: &Staleness,
) -> Option<Vector3<f64>> {
    // Where it may be, and where we may be by the time we hear it again.
    let reach = s.keep_out_m + v.norm() * s.dt * s.after_steps as f64;
    let away = position - stops;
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

    /// LOS's: dt = 0.05 s, both bounds 0.5 s.
    const S: Staleness = Staleness {
        after_steps: 9,
        dt: 0.05,
        command_timeout_steps: 10,
        keep_out_m: 0.8,
        contact_m: 0.3,
    };

    /// Containment's: dt = 0.2 s, both bounds 0.5 s.
    const C: Staleness = Staleness {
        after_steps: 1,
        dt: 0.2,
        command_timeout_steps: 2,
        keep_out_m: 0.8,
        contact_m: 0.3,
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
    fn the_reach_is_around_where_the_neighbour_stops_not_where_it_was_heard() {
        // Heard 1.8 m ahead: out of reach at rest; flying at us at 2 m/s it
        // stopped 1 m or 1.1 m nearer (10 or 11 steps of 0.05 s before its
        // vehicle held); flying away, farther.
        let at = |vel: f64| {
            let n = [
                beacon(100, [0.0, 9.0, 0.0], [0.0; 3]),
                beacon(80, [1.8, 0.0, 0.0], [vel, 0.0, 0.0]),
            ];
            guard(&Vector3::zeros(), 100, &Vector3::x(), n.iter(), &S)
        };
        assert_eq!(at(0.0), Guarded::AsDecided);
        assert!(matches!(at(-2.0), Guarded::KeptClear(_)));
        assert_eq!(at(2.0), Guarded::AsDecided);
    }

    #[test]
    fn a_vehicle_past_where_a_stalled_neighbour_was_heard_does_not_fly_into_it() {
        // Two followers 0.46 m apart in a column (soak seed 2026, run 383);
        // the one ahead stalled after its beacon of step 37, and its
        // vehicle stopped 2 or 3 steps on. At step 41 the one behind is
        // beside where it was heard, and would fly on into where it stops.
        let heard = beacon(37, [4.104, 0.954, 2.25], [-0.492, -0.25, 0.0]);
        let (me, v) = (
            Vector3::new(4.065, 1.025, 2.25),
            Vector3::new(-0.513, -0.262, 0.0),
        );
        let g = guard(&me, 41, &v, [heard].iter(), &C);
        assert!(matches!(g, Guarded::KeptClear(_)), "{g:?}");
        let w = g.command(v);
        let stops = C.if_stalled(
            shared::msg::v3(heard.position),
            shared::msg::v3(heard.velocity),
            4,
        );
        for (at, flying) in stops {
            assert_eq!(flying, Vector3::zeros(), "held by now");
            let towards = (at - me).try_normalize(0.0).unwrap();
            assert!(w.dot(&towards) <= 1e-9, "closes on {at:?}: {w:?}");
        }
    }

    #[test]
    fn a_stalled_vehicle_flies_its_last_command_until_the_world_holds_it() {
        let (p, v) = (Vector3::zeros(), Vector3::x());
        // Its last command answered the beacon's step or the one before.
        let flown = |age| {
            C.if_stalled(p, v, age)
                .map(|(at, vel)| ((at.x * 1e9).round() / 1e9, vel.x))
        };
        assert_eq!(flown(1), [(0.2, 1.0), (0.2, 1.0)]);
        assert_eq!(
            flown(2),
            [(0.4, 0.0), (0.4, 1.0)],
            "held, or flown once more"
        );
        assert_eq!(flown(3), [(0.4, 0.0), (0.6, 0.0)], "held either way");
        assert_eq!(flown(9), [(0.4, 0.0), (0.6, 0.0)]);
    }

    #[test]
    fn a_vehicle_held_short_of_its_timeout_is_not_flown_into() {
        // Heard 10 steps ago at (1.5, 0.5) flying -x at 2 m/s: it stops at
        // x = 0.5 or 0.4, or, held on a short lease, anywhere on its way
        // from x = 1.5. We are 0.5 m below the middle of that way, flying
        // straight at it.
        let n = [beacon(90, [1.5, 0.5, 0.0], [-2.0, 0.0, 0.0])];
        let (me, v) = (Vector3::new(1.0, 0.0, 0.0), Vector3::y());
        let g = guard(&me, 100, &v, n.iter(), &S);
        assert!(matches!(g, Guarded::KeptClear(_)), "{g:?}");
        let w = g.command(v);
        assert!(w.y.abs() < 1e-12, "no closing on its way: {w:?}");
    }

    #[test]
    fn a_command_closing_on_nobody_is_leased_for_the_whole_timeout() {
        let n = [
            beacon(100, [1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            beacon(100, [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]),
        ];
        let v = Vector3::new(1.0, -0.5, 0.0);
        assert_eq!(lease(&Vector3::zeros(), 100, &v, n.iter(), &S), 10);
        assert_eq!(lease(&Vector3::zeros(), 100, &v, [].iter(), &S), 10);
    }

    #[test]
    fn a_command_backing_into_the_vehicle_behind_is_leased_short() {
        // The line at the chokepoint (multi-host run, step 186): we back at
        // 1.96 m/s, the one 0.83 m behind comes on at 1.98 m/s, heard a
        // step ago. Contact 0.3 m: 0.43 m to go at 3.94 m/s, 2.2 steps.
        let behind = beacon(99, [-0.93, 0.0, 0.0], [1.98, 0.0, 0.0]);
        let v = Vector3::new(-1.96, 0.0, 0.0);
        assert_eq!(lease(&Vector3::zeros(), 100, &v, [behind].iter(), &S), 1);
        // Already touching and closing: not one step blind.
        let touching = beacon(100, [-0.2, 0.0, 0.0], [0.0; 3]);
        assert_eq!(lease(&Vector3::zeros(), 100, &v, [touching].iter(), &S), 0);
        // Parting, however close: the whole timeout.
        assert_eq!(
            lease(&Vector3::zeros(), 100, &-v, [touching].iter(), &S),
            10
        );
    }

    #[test]
    fn following_one_that_may_be_held_is_leased_short() {
        // In the line at 2 m/s, 0.81 m behind the one ahead: flying on
        // together nobody closes, but held, it is reached in 0.255 s.
        let ahead = beacon(100, [0.81, 0.0, 0.0], [2.0, 0.0, 0.0]);
        let v = Vector3::new(2.0, 0.0, 0.0);
        assert_eq!(lease(&Vector3::zeros(), 100, &v, [ahead].iter(), &S), 4);
    }

    #[test]
    fn flying_the_lease_blind_keeps_out_of_contact() {
        // Whatever the geometry, both flying on for lease + 1 steps stay
        // at least contact apart at every step, and so do we and the
        // neighbour held where it is.
        let cases = [
            ([-0.93, 0.0, 0.0], [1.98, 0.0, 0.0], [-1.96, 0.0, 0.0]),
            ([1.0, 0.4, 0.0], [-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]),
            ([0.6, -0.6, 0.1], [0.0, 1.0, 0.0], [0.5, -0.5, 0.0]),
        ];
        for (p, vb, v) in cases {
            let b = beacon(100, p, vb);
            let v = Vector3::from(v);
            let k = lease(&Vector3::zeros(), 100, &v, [b].iter(), &S);
            for j in 0..=k + 1 {
                let t = S.dt * j as f64;
                for w in [Vector3::from(vb), Vector3::zeros()] {
                    let d = (v * t - (Vector3::from(p) + w * t)).norm();
                    assert!(d >= S.contact_m, "{p:?}: lease {k}, {d:.3} m at step {j}");
                }
            }
        }
    }

    #[test]
    fn a_neighbour_is_stale_before_the_world_may_have_held_it() {
        let bundled = |name: &str| {
            let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
            Scenario::load(&dir.join(format!("../scenarios/{name}.toml"))).unwrap()
        };
        // Both bounds 0.5 s: held after 2 steps (dt = 0.2 s) or 10.
        let c = Staleness::of(&bundled("containment"));
        assert_eq!((c.after_steps, c.command_timeout_steps), (1, 2));
        let mut los = bundled("los-follow");
        assert_eq!(Staleness::of(&los).after_steps, 9);
        los.realtime.stale_after_s = 0.2;
        assert_eq!(Staleness::of(&los).after_steps, 4, "stale_after_s first");
    }
}
