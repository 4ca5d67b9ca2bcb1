//! Priority avoidance between vehicles (thesis 3.4, eq. 3.15-3.16).

use nalgebra::Vector3;

use crate::attribute::Attribute;

/// Another vehicle as its beacon describes it.
#[derive(Debug, Clone, Copy)]
pub struct Other {
    pub attribute: Attribute,
    pub position: Vector3<f64>,
    pub velocity: Vector3<f64>,
}

/// Whether `a` has priority over `b`: the leader first, then higher
/// attribute numbers over lower (SPEC §2.3).
pub fn outranks(a: Attribute, b: Attribute) -> bool {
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
    me: Attribute,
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

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn attr(n: u32) -> Attribute {
        Attribute::new(n).unwrap()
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
        assert!(yield_velocity(Attribute::LEADER, &p, &[other(5, 0.1, 0.0, 1.0)], 0.8).is_none());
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
}
