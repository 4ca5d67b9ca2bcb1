//! Priority avoidance between vehicles (thesis 3.4, eq. 3.15-3.16), and a
//! braking-aware variant of it for vehicles that cannot reverse their
//! velocity within one control period ([`Braking`]).

use nalgebra::Vector3;

use crate::los::attribute::LosAttribute;

/// Another vehicle as its beacon describes it.
#[derive(Debug, Clone, Copy)]
pub struct Other {
    pub attribute: LosAttribute,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

/// Whether `a` has priority over `b`: the leader first, then higher
/// attribute numbers over lower (thesis 3.4).
pub fn outranks(a: LosAttribute, b: LosAttribute) -> bool {
    match (a.is_leader(), b.is_leader()) {
        (true, false) => true,
        (false, true) => false,
        _ => a > b,
    }
}

fn horizontal(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, v.y, 0.0)
}

/// The command that overrides ours when a vehicle that outranks us is closer
/// than `radius` in the horizontal plane: back away from it at its
/// horizontal speed, no vertical motion (eq. 3.15-3.16). With several, we
/// yield to the highest-ranked. `None`: fly the formation law.
pub fn yield_velocity(
    me: LosAttribute,
    position: &Vector3<f64>,
    others: &[Other],
    radius: f64,
) -> Option<Vector3<f64>> {
    let yielded_to = others
        .iter()
        .filter(|o| outranks(o.attribute, me))
        .filter(|o| horizontal(&(position - o.position)).norm() < radius)
        .max_by(|a, b| {
            if outranks(a.attribute, b.attribute) {
                std::cmp::Ordering::Greater
            } else {
                std::cmp::Ordering::Less
            }
        })?;
    let away = horizontal(&(position - yielded_to.position)).try_normalize(1e-12)?;
    Some(away * horizontal(&yielded_to.velocity).norm())
}

/// What an agent assumes about how its vehicle stops (beyond the thesis;
/// `[los] brake_accel`, `response_time`, see `LosSpec::braking`).
///
/// Eq. 3.15-3.16 presume the thesis's point vehicle, which flies any
/// commanded velocity within one step. A rigid body stops from closing speed
/// `v` only after `v t_lag + v² / (2 a)`; the braking-aware laws below use
/// that distance so the one who yields starts braking early enough.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Braking {
    /// Deceleration counted on, m/s² (> 0; may be infinite).
    pub accel: f64,
    /// Time from a state sample until braking on it begins, s (≥ 0).
    pub lag: f64,
    /// Horizontal centre distance at which two vehicles touch: two
    /// collision radii, m.
    pub contact: f64,
}

impl Braking {
    /// Distance covered from closing speed `v` until it is zero, m.
    pub fn stopping_distance(&self, v: f64) -> f64 {
        let v = v.max(0.0);
        v * self.lag + v * v / (2.0 * self.accel)
    }

    /// The largest closing speed from which the vehicle stops within `room`
    /// metres: the root of `stopping_distance(v) = room`.
    pub fn safe_closing_speed(&self, room: f64) -> f64 {
        if room <= 0.0 {
            return 0.0;
        }
        if self.accel.is_infinite() {
            return if self.lag > 0.0 {
                room / self.lag
            } else {
                f64::INFINITY
            };
        }
        let a = self.accel;
        a * (-self.lag + (self.lag * self.lag + 2.0 * room / a).sqrt())
    }
}

/// Horizontal unit vector from `o` to `position`, their horizontal distance,
/// and how fast we close on `o` (> 0: approaching) flying `velocity`.
fn geometry(
    position: &Vector3<f64>,
    velocity: &Vector3<f64>,
    o: &Other,
) -> Option<(Vector3<f64>, f64, f64)> {
    let r = horizontal(&(position - o.position));
    let d = r.norm();
    let away = r.try_normalize(1e-12)?;
    let closing = -horizontal(&(velocity - o.velocity)).dot(&away);
    Some((away, d, closing))
}

/// Eq. 3.15-3.16 for a vehicle that needs room to stop (`b`).
///
/// * Trigger (eq. 3.15): a vehicle that outranks us is horizontally closer
///   than `radius`, *or* closer than contact plus our stopping distance at
///   the speed we close on it now (`velocity`, ours) — the radius grows with
///   the closing speed so the braking starts in time.
/// * Command (eq. 3.16, changed): match its velocity along the line of
///   centres, so the gap stops shrinking, plus a back-off speed that grows
///   from 0 at `radius` to its horizontal speed (eq. 3.16's) at contact.
///   Eq. 3.16 backs away at the other's full speed even when it is flying
///   away from us; a vehicle with inertia then reverses, overshoots and
///   swings back into it (the line formation spaces followers exactly one
///   radius apart).
///
/// With several, we yield to the highest-ranked, as in the thesis. No
/// vertical motion. `None`: fly the formation law (see [`cap_closing`]).
pub fn yield_velocity_braking(
    me: LosAttribute,
    position: &Vector3<f64>,
    velocity: &Vector3<f64>,
    others: &[Other],
    radius: f64,
    b: &Braking,
) -> Option<Vector3<f64>> {
    let (away, d, o) = others
        .iter()
        .filter(|o| outranks(o.attribute, me))
        .filter_map(|o| geometry(position, velocity, o).map(|(away, d, c)| (away, d, c, o)))
        .filter(|(_, d, c, _)| *d < radius.max(b.contact + b.stopping_distance(*c)))
        .map(|(away, d, _, o)| (away, d, o))
        .max_by(|a, b| {
            if outranks(a.2.attribute, b.2.attribute) {
                std::cmp::Ordering::Greater
            } else {
                std::cmp::Ordering::Less
            }
        })?;
    let depth = ((radius - d) / (radius - b.contact).max(1e-9)).clamp(0.0, 1.0);
    let back = depth * horizontal(&o.velocity).norm();
    Some(away * (horizontal(&o.velocity).dot(&away) + back))
}

/// The formation command `v` with its closing speed on every vehicle that
/// outranks us capped so that we can still stop before `radius` (beyond the
/// thesis: eq. 3.14 catches up at up to (1 + k_p)·‖v_l‖, which a point
/// vehicle sheds in one step and a rigid body does not). Only the component
/// along each line of centres is reduced; the rest of `v` is kept.
pub fn cap_closing(
    me: LosAttribute,
    position: &Vector3<f64>,
    v: Vector3<f64>,
    others: &[Other],
    radius: f64,
    b: &Braking,
) -> Vector3<f64> {
    let mut v = v;
    for o in others.iter().filter(|o| outranks(o.attribute, me)) {
        let Some((away, d, closing)) = geometry(position, &v, o) else {
            continue;
        };
        let allowed = b.safe_closing_speed(d - radius);
        if closing > allowed {
            v += away * (closing - allowed);
        }
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn attr(n: u32) -> LosAttribute {
        LosAttribute::new(n).unwrap()
    }

    fn other(n: u32, x: f64, y: f64, vx: f64) -> Other {
        Other {
            attribute: attr(n),
            position: Vector3::new(x, y, 2.0),
            velocity: Vector3::new(vx, 0.0, 0.3),
        }
    }

    #[test]
    fn leader_outranks_all_then_higher_numbers() {
        assert!(outranks(attr(1), attr(5)));
        assert!(!outranks(attr(5), attr(1)));
        assert!(outranks(attr(5), attr(2)));
        assert!(!outranks(attr(3), attr(3)));
    }

    #[test]
    fn lower_priority_backs_away_at_the_higher_ones_horizontal_speed() {
        // Follower 2 at the origin, follower 4 at (0.5, 0) flying 1 m/s.
        let v = yield_velocity(
            attr(2),
            &Vector3::new(0.0, 0.0, 2.5),
            &[other(4, 0.5, 0.0, 1.0)],
            0.8,
        )
        .unwrap();
        assert_relative_eq!(v, Vector3::new(-1.0, 0.0, 0.0), epsilon = 1e-12);
    }

    #[test]
    fn higher_priority_and_distant_vehicles_do_not_yield() {
        let p = Vector3::new(0.0, 0.0, 2.0);
        assert!(yield_velocity(attr(4), &p, &[other(2, 0.5, 0.0, 1.0)], 0.8).is_none());
        assert!(yield_velocity(attr(2), &p, &[other(4, 0.0, 0.9, 1.0)], 0.8).is_none());
        assert!(
            yield_velocity(LosAttribute::LEADER, &p, &[other(5, 0.1, 0.0, 1.0)], 0.8).is_none()
        );
    }

    #[test]
    fn with_several_close_it_yields_to_the_leader() {
        let p = Vector3::new(0.0, 0.0, 2.0);
        let v = yield_velocity(
            attr(2),
            &p,
            &[other(5, 0.0, 0.5, 2.0), other(1, 0.5, 0.0, 1.0)],
            0.8,
        )
        .unwrap();
        assert_relative_eq!(v, Vector3::new(-1.0, 0.0, 0.0), epsilon = 1e-12);
    }

    fn quad() -> Braking {
        Braking {
            accel: 3.0,
            lag: 0.35,
            contact: 0.3,
        }
    }

    fn moving(n: u32, x: f64, vx: f64) -> Other {
        Other {
            attribute: attr(n),
            position: Vector3::new(x, 0.0, 2.0),
            velocity: Vector3::new(vx, 0.0, 0.0),
        }
    }

    #[test]
    fn stopping_distance_and_safe_speed_are_inverse() {
        let b = quad();
        // 1 m/s: 0.35 m of lag plus 1/6 m of braking.
        assert_relative_eq!(b.stopping_distance(1.0), 0.35 + 1.0 / 6.0, epsilon = 1e-12);
        assert_eq!(b.stopping_distance(-1.0), 0.0);
        for v in [0.1, 0.5, 1.0, 2.0, 3.0] {
            assert_relative_eq!(
                b.safe_closing_speed(b.stopping_distance(v)),
                v,
                epsilon = 1e-9
            );
        }
        assert_eq!(b.safe_closing_speed(-0.1), 0.0);
        let instant = Braking {
            accel: f64::INFINITY,
            lag: 0.0,
            contact: 0.3,
        };
        assert_eq!(instant.stopping_distance(2.0), 0.0);
        assert_eq!(instant.safe_closing_speed(0.01), f64::INFINITY);
    }

    #[test]
    fn closing_fast_triggers_the_yield_outside_the_radius() {
        // Follower 2 at x = 0 flying 2 m/s at follower 3, 1.2 m ahead and
        // at rest: stopping from 2 m/s takes 0.7 + 0.667 m, so it brakes now,
        // though it is beyond the 0.8 m radius; the thesis law would not.
        let (p, v) = (Vector3::new(0.0, 0.0, 2.0), Vector3::new(2.0, 0.0, 0.0));
        let ahead = [moving(3, 1.2, 0.0)];
        assert!(yield_velocity(attr(2), &p, &ahead, 0.8).is_none());
        let cmd = yield_velocity_braking(attr(2), &p, &v, &ahead, 0.8, &quad()).unwrap();
        // Outside the radius: no back-off, only stop closing (it is at rest).
        assert_relative_eq!(cmd, Vector3::zeros(), epsilon = 1e-12);
        // Slow, the same spot is no reason to yield.
        let slow = Vector3::new(0.3, 0.0, 0.0);
        assert!(yield_velocity_braking(attr(2), &p, &slow, &ahead, 0.8, &quad()).is_none());
    }

    #[test]
    fn yields_at_the_closing_speed_not_at_the_others_absolute_speed() {
        // Follower 3 0.7 m ahead flies away at 1 m/s. Eq. 3.16 reverses us to
        // -1 m/s; the braking-aware law follows it along the line at 1 m/s,
        // less a back-off of 1/5 of its speed (0.1 m inside a 0.5 m band).
        let p = Vector3::new(0.0, 0.0, 2.0);
        let ahead = [moving(3, 0.7, 1.0)];
        let thesis = yield_velocity(attr(2), &p, &ahead, 0.8).unwrap();
        assert_relative_eq!(thesis, Vector3::new(-1.0, 0.0, 0.0), epsilon = 1e-12);
        let v = Vector3::new(1.0, 0.0, 0.0);
        let cmd = yield_velocity_braking(attr(2), &p, &v, &ahead, 0.8, &quad()).unwrap();
        assert_relative_eq!(cmd, Vector3::new(0.8, 0.0, 0.0), epsilon = 1e-12);
        // At contact the back-off is eq. 3.16's full speed.
        let touching = [moving(3, 0.3, 1.0)];
        let cmd = yield_velocity_braking(attr(2), &p, &v, &touching, 0.8, &quad()).unwrap();
        assert_relative_eq!(cmd, Vector3::zeros(), epsilon = 1e-12);
        // One coming at us: back away at its closing speed plus the back-off.
        let coming = [moving(3, 0.55, -1.0)];
        let cmd = yield_velocity_braking(attr(2), &p, &v, &coming, 0.8, &quad()).unwrap();
        assert_relative_eq!(cmd, Vector3::new(-1.5, 0.0, 0.0), epsilon = 1e-12);
    }

    #[test]
    fn braking_aware_yield_keeps_priorities() {
        let (p, v) = (Vector3::new(0.0, 0.0, 2.0), Vector3::new(2.0, 0.0, 0.0));
        // Higher priority never yields to a lower one, however fast.
        assert!(
            yield_velocity_braking(attr(4), &p, &v, &[moving(2, 0.5, 0.0)], 0.8, &quad()).is_none()
        );
        // With two to yield to, the leader wins.
        let two = [moving(5, 0.5, 0.0), moving(1, -0.5, 1.0)];
        let cmd = yield_velocity_braking(attr(2), &p, &v, &two, 0.8, &quad()).unwrap();
        // Away from the leader (+x), at its closing speed 1 plus 3/5 back-off.
        assert_relative_eq!(cmd, Vector3::new(1.6, 0.0, 0.0), epsilon = 1e-12);
    }

    #[test]
    fn catch_up_is_capped_to_what_can_stop_before_the_radius() {
        let p = Vector3::new(0.0, 0.0, 2.0);
        // Formation law: 2 m/s forward and 0.5 m/s sideways; follower 3 is
        // 1.6 m ahead flying 1 m/s: room 0.8 m, safe closing speed
        // 3 (-0.35 + sqrt(0.1225 + 0.5333)) = 1.3794 m/s > 1: no change.
        let v = Vector3::new(2.0, 0.5, 0.3);
        let ahead = [moving(3, 1.6, 1.0)];
        let cmd = cap_closing(attr(2), &p, v, &ahead, 0.8, &quad());
        assert_relative_eq!(cmd, v, epsilon = 1e-12);
        // 1.0 m ahead: room 0.2 m, safe 3 (-0.35 + sqrt(0.1225 + 0.1333))
        // = 0.4669 m/s: forward speed 1.4669, sideways and vertical kept.
        let ahead = [moving(3, 1.0, 1.0)];
        let cmd = cap_closing(attr(2), &p, v, &ahead, 0.8, &quad());
        let safe = 3.0 * (-0.35 + (0.35f64.powi(2) + 2.0 * 0.2 / 3.0).sqrt());
        assert_relative_eq!(cmd, Vector3::new(1.0 + safe, 0.5, 0.3), epsilon = 1e-9);
        // A lower priority ahead is its own business (it yields to us).
        let cmd = cap_closing(attr(4), &p, v, &ahead, 0.8, &quad());
        assert_relative_eq!(cmd, v, epsilon = 1e-12);
    }
}
