//! Leaders crossing to a new vertex after a loss (beyond the thesis).
//!
//! Shrinking to the survivors ([`super::loss`]) hands some leaders a new
//! vertex: the next leader along the polygon takes a lost front leader's
//! place, the rear leaders spread along the old rear boundary. Such a
//! leader is metres from its place, and under eq. 5.5 every leader that
//! listens to it is pulled towards where it is rather than where it will
//! be: `ξ_i` holds `p_i − p_j − δ_ij` for its current `p_j`. A rear leader
//! that hears a promoted front-right leader still at the rear-right vertex
//! is pulled towards a place 2 m behind its own, and in the `containment`
//! scenario, the front-right leader lost as the swarm leaves the gap, it
//! flew 1.2 m back and clipped the wall's corner; followers, anchored on
//! every leader (eq. 5.8), are dragged after it.
//!
//! So while leader j crosses, every other agent takes it at its place
//! `V + δ_jV` flying V's velocity: for a leader i that is exactly an edge
//! from V with j's weight (`p_i − (V + δ_jV) − δ_ij = p_i − V − δ_iV`), for
//! a follower an edge from j's vertex. The crossing leader itself flies
//! eq. 5.5 on its real position; it has crossed once within the listing
//! B.3 tolerance of its place, and from then on is what it is again.
//!
//! Its way runs along the hull's edge, and a shrunk formation holds its
//! followers closer to that edge than two bodies may come (0.14 m in the
//! `containment` gap, at 0.27 of the full width). So the followers go
//! first: the crossing leaders hold (fly V's velocity) until every
//! follower rests within [`SETTLED_M`] of where eq. 5.10 puts it with the
//! crossing leaders at their places, its new rest point ([`held`]); then
//! they cross, past followers that are where the new layout keeps them
//! clear. A crossing leader that sits where a follower is to rest is in
//! its way, and goes at once.

use std::borrow::Cow;
use std::collections::BTreeMap;

use nalgebra::Vector3;

use super::attribute::{Attribute, Roster};
use super::formation::{CONSTRAINT_TOLERANCE_M, Formation};
use super::law::Kinematics;
use super::polygon::Constraints;

/// A follower this close to its rest point has settled, m: the layouts
/// keep rest points a separation margin (0.1 m) farther apart than two
/// bodies touch; half of it is left for the follower's own error.
pub(crate) const SETTLED_M: f64 = 0.05;

/// Where leader `a` belongs now, and V's velocity: how the others take it
/// while it crosses. `None` without V or a vertex.
fn place(
    roster: Roster,
    constraints: &Constraints<'_>,
    table: &BTreeMap<Attribute, Kinematics>,
    a: Attribute,
) -> Option<Kinematics> {
    let v = table.get(&roster.virtual_leader())?;
    Some(Kinematics {
        position: constraints.target(a, &v.position)?,
        velocity: v.velocity,
    })
}

/// `table` as agent `me`'s laws see it: every leader of `crossing` but `me`
/// at its place. Borrowed unchanged when none crosses.
pub(crate) fn view<'t>(
    table: &'t BTreeMap<Attribute, Kinematics>,
    crossing: &[Attribute],
    me: Attribute,
    constraints: &Constraints<'_>,
) -> Cow<'t, BTreeMap<Attribute, Kinematics>> {
    let roster = constraints.roster();
    let moved: Vec<(Attribute, Kinematics)> = crossing
        .iter()
        .filter(|a| **a != me && table.contains_key(a))
        .filter_map(|&a| Some((a, place(roster, constraints, table, a)?)))
        .collect();
    if moved.is_empty() {
        return Cow::Borrowed(table);
    }
    let mut out = table.clone();
    out.extend(moved);
    Cow::Owned(out)
}

/// V's velocity if leader `me`, one of `crossing`, must still hold for
/// the followers to settle (see the module docs); `None` if it flies its
/// law. One that sits within `room_m` (two bodies' spacing) of a
/// follower's new rest point is in that follower's way and goes at once.
pub(crate) fn held(
    formation: &Formation,
    constraints: &Constraints<'_>,
    table: &BTreeMap<Attribute, Kinematics>,
    crossing: &[Attribute],
    me: Attribute,
    room_m: f64,
) -> Option<Vector3<f64>> {
    if !crossing.contains(&me) {
        return None;
    }
    let roster = formation.roster();
    let v = table.get(&roster.virtual_leader())?.velocity;
    let at = table.get(&me)?.position;
    // Everyone's view: every crossing leader at its place.
    let seen = view(table, crossing, roster.virtual_leader(), constraints);
    let leaders: Option<Vec<Vector3<f64>>> = roster
        .leader_attributes()
        .map(|l| seen.get(&l).map(|k| k.position))
        .collect();
    let leaders = leaders?;
    let mix = formation.topology().follower_mixing();
    let rests: Vec<(Attribute, Vector3<f64>)> = roster
        .follower_attributes()
        .map(|f| {
            let row = mix.row(f.index());
            let rest = row.iter().zip(&leaders).map(|(x, p)| *x * p).sum();
            (f, rest)
        })
        .collect();
    if rests.iter().any(|(_, r)| (r - at).norm() < room_m) {
        return None;
    }
    let unsettled = rests.iter().any(|(f, rest)| {
        seen.get(f)
            .is_some_and(|k| (k.position - rest).norm() > SETTLED_M)
    });
    unsettled.then_some(v)
}

/// Whether leader `a` is within the listing B.3 tolerance of its place.
pub(crate) fn arrived(
    constraints: &Constraints<'_>,
    table: &BTreeMap<Attribute, Kinematics>,
    a: Attribute,
) -> bool {
    let at = table.get(&a).map(|k| k.position);
    let place = place(constraints.roster(), constraints, table, a).map(|k| k.position);
    matches!((at, place), (Some(p), Some(t)) if (p - t).norm() <= CONSTRAINT_TOLERANCE_M)
}

#[cfg(test)]
mod tests {
    use nalgebra::Vector3;

    use super::*;
    use crate::containment::formation::{Formation, rest_world_positions};
    use crate::containment::law::{Gains, leader_command};
    use crate::containment::polygon::{Heading, ScaleVector};

    fn attr(n: u16) -> Attribute {
        Attribute::new(n).unwrap()
    }

    fn settled(f: &Formation) -> BTreeMap<Attribute, Kinematics> {
        let v = Vector3::new(1.0, 2.0, 2.5);
        let p = rest_world_positions(f, &v, Heading::from_angle(0.0), &ScaleVector::ONE);
        let r = f.roster();
        r.vehicle_attributes()
            .chain([r.virtual_leader()])
            .map(|a| {
                let k = Kinematics {
                    position: p[a.index()],
                    velocity: Vector3::new(0.5, 0.0, 0.0),
                };
                (a, k)
            })
            .collect()
    }

    #[test]
    fn a_crossing_leader_drags_no_one() {
        let f = Formation::thesis();
        let c = f.constraints(Heading::from_angle(0.0), ScaleVector::ONE);
        let mut table = settled(&f);
        // L7 (rear-right) is 2 m behind its place, on its way forward.
        table.get_mut(&attr(7)).unwrap().position.x -= 2.0;
        let gains = Gains::default();
        // L5 hears L7: on the real table it is pulled back …
        let pulled = leader_command(f.topology(), &c, &ScaleVector::ONE, attr(5), &table, &gains);
        assert!(pulled.unwrap().x < 0.5 - 0.1);
        // … on its view it flies on with V.
        let seen = view(&table, &[attr(7)], attr(5), &c);
        let u = leader_command(f.topology(), &c, &ScaleVector::ONE, attr(5), &*seen, &gains);
        assert!((u.unwrap() - Vector3::new(0.5, 0.0, 0.0)).norm() < 1e-12);
        // L7 itself sees its real position.
        assert!(matches!(
            view(&table, &[attr(7)], attr(7), &c),
            Cow::Borrowed(_)
        ));
        assert!(!arrived(&c, &table, attr(7)));
        table.get_mut(&attr(7)).unwrap().position.x += 1.85;
        assert!(arrived(&c, &table, attr(7)));
    }

    #[test]
    fn nobody_crossing_borrows_the_table() {
        let f = Formation::thesis();
        let c = f.constraints(Heading::from_angle(0.0), ScaleVector::ONE);
        let table = settled(&f);
        assert!(matches!(view(&table, &[], attr(5), &c), Cow::Borrowed(_)));
    }
}
