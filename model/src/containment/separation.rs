//! Keeping vehicles apart in containment (beyond the thesis, whose laws
//! eq. 5.1-5.10 keep no distance between vehicles at all and which leaves
//! avoidance among many followers open).
//!
//! A settled formation keeps its bodies apart by geometry alone (the
//! polygon and the followers' rest points). Between two settled states,
//! after a loss or a re-labelling at a goal, the laws move every body at
//! once towards new places, and nothing in eq. 5.1-5.10 stops two of them
//! meeting on the way. This layer does, as a last step after the law:
//!
//! * **One-step prediction.** Every agent holds the same step-k table
//!   (positions, velocities, V, the scale in force), so each can evaluate
//!   every other agent's law ([`commands`]) and knows exactly what the
//!   others will fly during the step, as it knows V (kinematic model,
//!   lock-step: `p(k+1) = p(k) + dt·u(k)`).
//! * **Priority.** Leaders at their places outrank followers (they hold
//!   the hull and its wall clearance), followers outrank leaders on their
//!   way to a new place ([`priority`]); a body yields to every body that
//!   outranks it. The agents settle their commands in that order
//!   ([`separate`]), each against the final commands of those above it,
//!   so the prediction of a higher body is its true command, not its
//!   law's. In real time a body whose beacon is stale may be a stalled
//!   vehicle, which flies on its last command and then stops, yielding to
//!   nobody: it outranks everyone, and so does every body it holds up
//!   ([`unyielding`]).
//! * **Velocity obstacle.** Body a flying `u` keeps clear of body b flying
//!   `u_b` over the step if `min_{τ∈[0,dt]} ‖r + τ(u − u_b)‖ ≥ d`
//!   (`r = p_a − p_b`, [`min_distance`]). The velocities that break it form
//!   a convex truncated cone (the union of the balls `B(−r/τ, d/τ)`); a
//!   command inside it is replaced by the closest one outside the
//!   supporting half-spaces at the nearest boundary points, found exactly
//!   (at most three active half-spaces in 3-D). Two bodies already closer
//!   than `d` may not close further.
//!
//! A command that keeps clear is returned bit for bit, so a flight in
//! which no two bodies come within `d` of each other is the thesis's.

use std::collections::BTreeMap;

use nalgebra::{Matrix2, Matrix3, Vector2, Vector3};

use super::attribute::{Attribute, Post, Roster};
use super::crossing::{held, view};
use super::formation::{CONSTRAINT_TOLERANCE_M, Formation};
use super::law::{Gains, Kinematics, follower_command, leader_command};
use super::polygon::Constraints;
use super::scaling::{Clearance, SpacingGain, spacing_vector};

/// How far apart two vehicle centres are kept, over how long a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Separation {
    /// Centre distance kept, m: above two collision radii.
    pub distance_m: f64,
    /// How long a command is flown: the control period, s (> 0).
    pub horizon_s: f64,
}

impl Separation {
    /// Two collision radii plus half the separation margin the formation's
    /// own geometry keeps (`2r + margin` between rest points): the layer
    /// steps in only once two bodies come closer than any settled
    /// formation holds them, and still leaves half the margin to contact.
    pub fn for_clearance(c: &Clearance, dt: f64) -> Self {
        Self {
            distance_m: 2.0 * c.radius_m + c.separation_margin_m / 2.0,
            horizon_s: dt,
        }
    }

    /// Kept `by_m` farther apart (a vehicle's tracking spread in the air,
    /// `super::tolerance`); the same bit for bit at 0.
    pub fn widened(self, by_m: f64) -> Self {
        if by_m == 0.0 {
            return self;
        }
        Self {
            distance_m: self.distance_m + by_m,
            ..self
        }
    }
}

/// A body as the step's table places it, and the command it will fly.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Body {
    pub position: Vector3<f64>,
    pub command: Vector3<f64>,
}

/// Who yields to whom, highest first: leaders at their places (within the
/// listing B.3 tolerance of `V + δ_iV`), then followers, then leaders on
/// their way to a place, each group by attribute. A settled leader holds
/// the hull's edge and its wall clearance, so the followers inside make
/// way for it; a leader crossing to a new vertex (after a loss, or at a
/// re-labelling) sweeps along the hull's edge, past followers a shrunk
/// formation holds closer to that edge than two bodies may come, so it
/// is the one that waits.
pub fn priority(
    roster: Roster,
    constraints: &Constraints<'_>,
    table: &BTreeMap<Attribute, Kinematics>,
) -> Vec<Attribute> {
    let v = table.get(&roster.virtual_leader()).map(|k| k.position);
    let settled = |a: &Attribute| {
        let target = v.and_then(|v| constraints.target(*a, &v));
        let at = table.get(a).map(|k| k.position);
        matches!((target, at), (Some(t), Some(p)) if (p - t).norm() <= CONSTRAINT_TOLERANCE_M)
    };
    let (placed, moving): (Vec<Attribute>, Vec<Attribute>) =
        roster.leader_attributes().partition(settled);
    placed
        .into_iter()
        .chain(roster.follower_attributes())
        .chain(moving)
        .collect()
}

/// Every body's command under its law (eq. 5.5 for leaders with the
/// eq. 5.7 spacing gain, 5.8 for followers) from the shared table, each on
/// the view its own agent has of it (leaders in `crossing` at their
/// places, holding while the followers settle, `super::crossing`, with
/// `room_m` its `super::crossing::held`); zero for one whose law lacks a
/// neighbour (its agent then holds).
pub fn commands(
    formation: &Formation,
    constraints: &Constraints<'_>,
    (spacing_gain, gains): (SpacingGain, &Gains),
    table: &BTreeMap<Attribute, Kinematics>,
    crossing: &[Attribute],
    room_m: f64,
) -> BTreeMap<Attribute, Vector3<f64>> {
    let t = formation.topology();
    let r = formation.roster();
    r.vehicle_attributes()
        .filter(|a| table.contains_key(a))
        .map(|a| {
            if let Some(v) = held(formation, constraints, table, crossing, a, room_m) {
                return (a, v);
            }
            let seen = view(table, crossing, a, constraints);
            let u = match r.post(a) {
                Some(Post::Follower) => follower_command(t, a, &*seen, gains),
                _ => {
                    let s = spacing_vector(spacing_gain, constraints, &*seen);
                    leader_command(t, constraints, &s, a, &*seen, gains)
                }
            };
            (a, u.unwrap_or_else(|_| Vector3::zeros()))
        })
        .collect()
}

/// The commands of `bodies` (in priority order, highest first) after each
/// has yielded to all before it; `upto` bodies are settled (the rest are
/// not needed by whoever asks).
pub fn separate(bodies: &[Body], sep: Separation, upto: usize) -> Vec<Vector3<f64>> {
    separate_below(&[], bodies, sep, upto)
}

/// [`separate`], every body also yielding to `first`, which yield to none
/// of them.
fn separate_below(
    first: &[Body],
    bodies: &[Body],
    sep: Separation,
    upto: usize,
) -> Vec<Vector3<f64>> {
    let mut settled: Vec<Body> = first.to_vec();
    for b in bodies.iter().take(upto) {
        let command = clear_of(&b.position, b.command, &settled, sep);
        settled.push(Body {
            position: b.position,
            command,
        });
    }
    settled.drain(first.len()..).map(|b| b.command).collect()
}

/// Agent `me`'s command after yielding to every body that outranks it:
/// `laws` holds every body's law command ([`commands`], `me`'s own
/// included), settled down the cascade ([`separate`]) to `me`. In real
/// time the bodies in `stale` (whose beacons are stale) and those they
/// hold up outrank everyone ([`unyielding`]); with none, the cascade is
/// lock-step's.
pub fn yield_command(
    roster: Roster,
    constraints: &Constraints<'_>,
    table: &BTreeMap<Attribute, Kinematics>,
    laws: &BTreeMap<Attribute, Vector3<f64>>,
    me: Attribute,
    (sep, stale): (Separation, &Stale),
) -> Option<Vector3<f64>> {
    let order: Vec<Attribute> = priority(roster, constraints, table)
        .into_iter()
        .filter(|a| laws.contains_key(a) && table.contains_key(a))
        .collect();
    let (first, order) = unyielding(order, stale, table, laws, sep);
    if let Some(held) = first.iter().find(|(a, _)| *a == me) {
        return Some(held.1.command);
    }
    let first: Vec<Body> = first.into_iter().map(|(_, b)| b).collect();
    let rank = order.iter().position(|a| *a == me)?;
    let bodies: Vec<Body> = order[..=rank]
        .iter()
        .map(|a| Body {
            position: table[a].position,
            command: laws[a],
        })
        .collect();
    separate_below(&first, &bodies, sep, rank + 1).pop()
}

/// Real time: the bodies whose beacons are stale, by attribute, each as the
/// two bodies it may be if its agent stalled: flying its last velocity to
/// where the world held it, a step sooner or not
/// (`crate::failsafe::Staleness::if_stalled`).
pub type Stale = BTreeMap<Attribute, [Body; 2]>;

/// Real time: the bodies nobody can count on to yield, split off the front
/// of `order` with what they fly. First the `stale` ones: their agents may
/// have stalled, and their vehicles fly on their last command or hover
/// where the world held them. Then, one at a time, every body whose law
/// breaks the velocity obstacle of one before it: held up, it does not fly
/// its law either, so those it outranks must yield to it rather than
/// count on it moving on. A body that outranked it and ran into it is how
/// a stalled vehicle used to cause a collision two bodies down the line.
/// The rest keep their order.
pub fn unyielding(
    order: Vec<Attribute>,
    stale: &Stale,
    table: &BTreeMap<Attribute, Kinematics>,
    laws: &BTreeMap<Attribute, Vector3<f64>>,
    sep: Separation,
) -> (Vec<(Attribute, Body)>, Vec<Attribute>) {
    let (stale_ones, mut rest): (Vec<Attribute>, Vec<Attribute>) =
        order.into_iter().partition(|a| stale.contains_key(a));
    let mut first: Vec<(Attribute, Body)> = stale_ones
        .iter()
        .flat_map(|a| stale[a].map(|b| (*a, b)))
        .collect();
    while !first.is_empty() {
        let above: Vec<Body> = first.iter().map(|(_, b)| *b).collect();
        let held = rest.iter().enumerate().find_map(|(i, a)| {
            let u = clear_of(&table[a].position, laws[a], &above, sep);
            (u != laws[a]).then_some((i, u))
        });
        let Some((i, command)) = held else {
            break;
        };
        let a = rest.remove(i);
        let position = table[&a].position;
        first.push((a, Body { position, command }));
    }
    (first, rest)
}

/// Smallest `‖r + τ w‖` over `τ ∈ [0, t]`.
pub fn min_distance(r: &Vector3<f64>, w: &Vector3<f64>, t: f64) -> f64 {
    let ww = w.norm_squared();
    let tau = if ww > 0.0 {
        (-r.dot(w) / ww).clamp(0.0, t)
    } else {
        0.0
    };
    (r + tau * w).norm()
}

/// Violations smaller than this are rounding, m.
const TOLERANCE_M: f64 = 1e-9;

/// Whether flying `w` relative to a body at offset `r` breaks `sep`.
fn breaks(r: &Vector3<f64>, w: &Vector3<f64>, sep: Separation) -> bool {
    let d = sep.distance_m;
    if r.norm() <= d {
        r.dot(w) < 0.0 // already inside: closing at all
    } else {
        min_distance(r, w, sep.horizon_s) < d - TOLERANCE_M
    }
}

/// The command `u` of a body at `p` may keep when `n · u ≥ h`.
#[derive(Clone, Copy, Debug, PartialEq)]
struct HalfSpace {
    n: Vector3<f64>,
    h: f64,
}

impl HalfSpace {
    fn excess(&self, u: &Vector3<f64>) -> f64 {
        self.h - self.n.dot(u)
    }
}

/// The half-space of commands that keeps a body at `p` clear of `other`,
/// supporting the velocity obstacle at the point nearest `u` (see the
/// module docs); `None` if `u` keeps clear already.
fn half_space(
    p: &Vector3<f64>,
    u: &Vector3<f64>,
    other: &Body,
    sep: Separation,
) -> Option<HalfSpace> {
    let r = p - other.position;
    let w = u - other.command;
    if !breaks(&r, &w, sep) {
        return None;
    }
    let d = sep.distance_m;
    let dist = r.norm();
    // Inside already (or touching): the relative velocity may not close,
    // which keeps ‖r + τw‖² = ‖r‖² + 2τ r·w + τ²‖w‖² ≥ ‖r‖².
    let Some(r_hat) = r.try_normalize(1e-12).filter(|_| dist > d) else {
        let n = r.try_normalize(1e-12).unwrap_or_else(Vector3::x);
        return Some(HalfSpace {
            n,
            h: n.dot(&other.command) + TOLERANCE_M,
        });
    };
    // The cap: the ball B(−r/T, d/T) of the relative velocities that touch
    // exactly at the end of the step, where it faces the apex.
    let s0 = 1.0 / sep.horizon_s;
    let from_cap = w + s0 * r;
    let along = from_cap.dot(&r);
    let (n, q) = if along > 0.0 && along * along > d * d * from_cap.norm_squared() {
        let n = from_cap / from_cap.norm();
        (n, -s0 * r + s0 * d * n)
    } else {
        // A leg: the cone about −r with half-angle asin(d/‖r‖), through 0.
        let e = -r_hat;
        let a = w.dot(&e);
        let radial = w - a * e;
        let m = radial
            .try_normalize(1e-12)
            .unwrap_or_else(|| perpendicular(&e));
        let sin = d / dist;
        let cos = (1.0 - sin * sin).max(0.0).sqrt();
        (-sin * e + cos * m, Vector3::zeros())
    };
    Some(HalfSpace {
        n,
        h: n.dot(&(other.command + q)) + TOLERANCE_M,
    })
}

/// A unit vector perpendicular to unit `e`, the same for the same `e`.
fn perpendicular(e: &Vector3<f64>) -> Vector3<f64> {
    let helper = if e.z.abs() < 0.9 {
        Vector3::z()
    } else {
        Vector3::x()
    };
    // `helper` is never along a non-zero `e`; a zero `e` has no perpendicular.
    e.cross(&helper)
        .try_normalize(0.0)
        .unwrap_or_else(Vector3::zeros)
}

/// The command nearest `nominal` with which a body at `p` keeps clear of
/// every body in `above` (flying their commands); `nominal` itself if it
/// does.
pub fn clear_of(
    p: &Vector3<f64>,
    nominal: Vector3<f64>,
    above: &[Body],
    sep: Separation,
) -> Vector3<f64> {
    let mut planes: Vec<HalfSpace> = Vec::new();
    let mut with_plane = vec![false; above.len()];
    let mut u = nominal;
    // Each round adds a half-space for every body still broken that has
    // none yet; a body's half-space keeps it clear, so at most one round
    // per body.
    for _ in 0..=above.len() {
        let mut added = false;
        for (k, b) in above.iter().enumerate() {
            if with_plane[k] {
                continue;
            }
            if let Some(h) = half_space(p, &u, b, sep) {
                planes.push(h);
                with_plane[k] = true;
                added = true;
            }
        }
        if !added {
            break;
        }
        u = nearest_in(&nominal, &planes);
    }
    u
}

/// The point nearest `x` in the intersection of `planes`: the best of the
/// projections onto every set of at most three of them (the optimum has at
/// most three independent active constraints in 3-D); if the intersection
/// is empty, the candidate that breaks the worst one least.
fn nearest_in(x: &Vector3<f64>, planes: &[HalfSpace]) -> Vector3<f64> {
    let worst = |u: &Vector3<f64>| planes.iter().map(|p| p.excess(u)).fold(0.0, f64::max);
    let mut best: Option<(Vector3<f64>, f64)> = None;
    let mut fallback = (*x, worst(x));
    let mut consider = |u: Vector3<f64>| {
        let excess = worst(&u);
        if excess <= 1e-12 {
            let d = (u - x).norm_squared();
            if best.is_none_or(|(_, b)| d < b) {
                best = Some((u, d));
            }
        } else if excess < fallback.1 {
            fallback = (u, excess);
        }
    };
    consider(*x);
    let n = planes.len();
    for i in 0..n {
        consider(onto(x, &[planes[i]]));
        for j in i + 1..n {
            if let Some(u) = onto2(x, planes[i], planes[j]) {
                consider(u);
            }
            for k in j + 1..n {
                if let Some(u) = onto3(planes[i], planes[j], planes[k]) {
                    consider(u);
                }
            }
        }
    }
    best.map_or(fallback.0, |(u, _)| u)
}

/// Projection of `x` onto the plane `n · u = h` if it lies below it.
fn onto(x: &Vector3<f64>, p: &[HalfSpace; 1]) -> Vector3<f64> {
    let p = p[0];
    x + p.excess(x).max(0.0) * p.n
}

/// Projection of `x` onto the line where both planes hold with equality.
fn onto2(x: &Vector3<f64>, a: HalfSpace, b: HalfSpace) -> Option<Vector3<f64>> {
    let g = Matrix2::new(1.0, a.n.dot(&b.n), a.n.dot(&b.n), 1.0);
    let lambda = g.try_inverse()? * Vector2::new(a.excess(x), b.excess(x));
    (g.determinant().abs() > 1e-9).then(|| x + lambda.x * a.n + lambda.y * b.n)
}

/// The point where all three planes hold with equality.
fn onto3(a: HalfSpace, b: HalfSpace, c: HalfSpace) -> Option<Vector3<f64>> {
    let m = Matrix3::from_rows(&[a.n.transpose(), b.n.transpose(), c.n.transpose()]);
    if m.determinant().abs() <= 1e-9 {
        return None;
    }
    Some(m.try_inverse()? * Vector3::new(a.h, b.h, c.h))
}

#[cfg(test)]
mod tests {
    use super::*;

    const SEP: Separation = Separation {
        distance_m: 0.35,
        horizon_s: 0.2,
    };

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    fn body(p: Vector3<f64>, u: Vector3<f64>) -> Body {
        Body {
            position: p,
            command: u,
        }
    }

    /// The smallest distance over the step between `a` and `b` flying
    /// `ua` and `ub`.
    fn gap(a: &Body, ua: Vector3<f64>, b: &Body, ub: Vector3<f64>) -> f64 {
        min_distance(&(a.position - b.position), &(ua - ub), SEP.horizon_s)
    }

    #[test]
    fn a_command_that_keeps_clear_is_kept_bit_for_bit() {
        let above = [body(v(0.0, 0.0, 2.5), v(0.5, 0.0, 0.0))];
        let u = v(0.4999, 0.0123, -0.001);
        let out = clear_of(&v(0.0, 0.5, 2.5), u, &above, SEP);
        assert_eq!(out, u);
    }

    #[test]
    fn minimum_distance_over_the_step() {
        // Passing through the other's centre halfway through the step.
        let d = min_distance(&v(-0.1, 0.0, 0.0), &v(1.0, 0.0, 0.0), 0.2);
        assert!(d.abs() < 1e-12);
        // Moving away: the start is the closest.
        assert_eq!(min_distance(&v(0.4, 0.0, 0.0), &v(1.0, 0.0, 0.0), 0.2), 0.4);
        // Not reaching it within the step: the end is the closest.
        let d = min_distance(&v(-1.0, 0.0, 0.0), &v(1.0, 0.0, 0.0), 0.2);
        assert!((d - 0.8).abs() < 1e-12);
    }

    #[test]
    fn head_on_the_lower_body_stops_short() {
        // b flies at a, which flies at b: only a yields.
        let b = body(v(0.0, 0.0, 2.5), v(1.0, 0.0, 0.0));
        let a = body(v(0.6, 0.0, 2.5), v(-1.0, 0.0, 0.0));
        let u = clear_of(&a.position, a.command, &[b], SEP);
        assert!(gap(&a, u, &b, b.command) >= SEP.distance_m - 1e-9, "{u}");
        // It slows along the line of centres, just enough (b ends the step
        // at x = 0.2, so a may end it at 0.55): no sideways swerve.
        assert!(u.y.abs() < 1e-12 && u.z.abs() < 1e-12, "{u}");
        assert!((u.x + 0.25).abs() < 1e-6, "{u}");
    }

    #[test]
    fn a_sweeping_body_is_let_past() {
        // A leader sweeping along +x 0.1 m beside a follower at rest.
        let leader = body(v(-0.5, -0.1, 2.5), v(1.5, 0.0, 0.0));
        let follower = body(v(0.0, 0.0, 2.5), Vector3::zeros());
        let u = clear_of(&follower.position, follower.command, &[leader], SEP);
        assert!(gap(&follower, u, &leader, leader.command) >= SEP.distance_m - 1e-9);
        assert!(u.y > 0.0, "steps aside, away from the leader's line: {u}");
    }

    #[test]
    fn already_too_close_the_two_do_not_close_further() {
        let b = body(v(0.0, 0.0, 2.5), Vector3::zeros());
        let a = body(v(0.32, 0.0, 2.5), v(-0.3, 0.2, 0.0));
        let u = clear_of(&a.position, a.command, &[b], SEP);
        assert!(u.x >= 0.0, "{u}");
        assert!((u.y - 0.2).abs() < 1e-9, "only the closing part goes: {u}");
        // Opening is left alone.
        let away = v(0.3, 0.0, 0.0);
        assert_eq!(clear_of(&a.position, away, &[b], SEP), away);
    }

    #[test]
    fn squeezed_between_two_the_lowest_keeps_clear_of_both() {
        let left = body(v(-0.6, 0.0, 2.5), v(1.0, 0.0, 0.0));
        let right = body(v(0.6, 0.0, 2.5), v(-1.0, 0.0, 0.0));
        let me = body(v(0.0, 0.0, 2.5), Vector3::zeros());
        let u = clear_of(&me.position, me.command, &[left, right], SEP);
        assert!(
            gap(&me, u, &left, left.command) >= SEP.distance_m - 1e-9,
            "{u}"
        );
        assert!(
            gap(&me, u, &right, right.command) >= SEP.distance_m - 1e-9,
            "{u}"
        );
    }

    fn attr(n: u16) -> Attribute {
        Attribute::new(n).unwrap()
    }

    /// One body of a test: attribute, position, velocity, law command.
    type Row = (u16, Vector3<f64>, Vector3<f64>, Vector3<f64>);

    /// The table and the law commands of `rows`.
    type Tables = (
        BTreeMap<Attribute, Kinematics>,
        BTreeMap<Attribute, Vector3<f64>>,
    );

    fn tables(rows: &[Row]) -> Tables {
        let table = rows
            .iter()
            .map(|&(a, position, velocity, _)| (attr(a), Kinematics { position, velocity }))
            .collect();
        let laws = rows.iter().map(|&(a, _, _, u)| (attr(a), u)).collect();
        (table, laws)
    }

    #[test]
    fn with_nothing_stale_the_cascade_is_untouched() {
        let (table, laws) = tables(&[
            (1, v(0.0, 0.0, 2.5), Vector3::zeros(), v(0.5, 0.0, 0.0)),
            (2, v(-0.4, 0.0, 2.5), Vector3::zeros(), v(1.0, 0.0, 0.0)),
        ]);
        let order = vec![attr(1), attr(2)];
        let (first, rest) = unyielding(order.clone(), &Stale::new(), &table, &laws, SEP);
        assert!(first.is_empty());
        assert_eq!(rest, order);
    }

    #[test]
    fn a_stale_body_outranks_the_one_it_flies_into() {
        // F1 slows ahead; F3 behind it is stale, its vehicle flying on at
        // its last velocity (a stall), and would reach F1 within the step.
        // F1 outranks F3, but F3 cannot yield: F1 must.
        let f3 = (v(-0.4, 0.0, 2.5), v(0.45, 0.0, 0.0));
        let (table, laws) = tables(&[
            (1, v(0.0, 0.0, 2.5), v(0.1, 0.0, 0.0), v(0.05, 0.0, 0.0)),
            (3, f3.0, f3.1, v(0.1, 0.0, 0.0)),
        ]);
        let stale = Stale::from([(attr(3), [body(f3.0, f3.1); 2])]);
        let (first, rest) = unyielding(vec![attr(1), attr(3)], &stale, &table, &laws, SEP);
        assert!(rest.is_empty(), "{rest:?}");
        assert_eq!(first[0], (attr(3), body(f3.0, f3.1)), "flying on");
        let (a, f1) = first[2];
        assert_eq!(a, attr(1));
        let d = min_distance(&(f1.position - f3.0), &(f1.command - f3.1), SEP.horizon_s);
        assert!(d >= SEP.distance_m - 1e-9, "F1 flies {} to {d}", f1.command);
    }

    #[test]
    fn a_body_a_stale_one_holds_up_is_yielded_to() {
        // A column: S stale and at rest, F behind it held up by it, L (a
        // leader at its place, outranking F) behind F. Counting on F's law,
        // L would fly into F where S holds it.
        let (s, f, l) = (v(0.0, 0.0, 2.5), v(-0.4, 0.0, 2.5), v(-0.8, 0.0, 2.5));
        let ahead = v(0.5, 0.0, 0.0);
        let (table, laws) = tables(&[
            (5, l, ahead, ahead),
            (1, f, ahead, ahead),
            (2, s, Vector3::zeros(), ahead),
        ]);
        let order = vec![attr(5), attr(1), attr(2)];
        // It stopped here or a step further on.
        let stops = [
            body(s, Vector3::zeros()),
            body(s + 0.2 * ahead, Vector3::zeros()),
        ];
        let stale = Stale::from([(attr(2), stops)]);
        let (first, rest) = unyielding(order, &stale, &table, &laws, SEP);
        let held: Vec<Attribute> = first.iter().map(|(a, _)| *a).collect();
        assert_eq!(
            held,
            vec![attr(2), attr(2), attr(1)],
            "S, then F it holds up"
        );
        assert_eq!(rest, vec![attr(5)]);
        let above: Vec<Body> = first.iter().map(|(_, b)| *b).collect();
        let out = separate_below(&above, &[body(l, ahead)], SEP, 1);
        let f_flies = first[2].1.command;
        let d = min_distance(&(l - f), &(out[0] - f_flies), SEP.horizon_s);
        assert!(d >= SEP.distance_m - 1e-9, "L flies {} to {d} of F", out[0]);
        // Without knowing S stale, L keeps its law and F is left to yield.
        assert_eq!(
            separate(&[body(l, ahead), body(f, ahead)], SEP, 1)[0],
            ahead
        );
    }

    /// Deterministic pseudo-random numbers in [-1, 1).
    struct Lcg(u64);

    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            (self.0 >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        }

        fn vec(&mut self, scale: f64) -> Vector3<f64> {
            v(self.next(), self.next(), 0.3 * self.next()) * scale
        }
    }

    #[test]
    fn the_cascade_keeps_every_pair_apart_over_the_step() {
        let mut rng = Lcg(17);
        let mut adjusted = 0;
        let mut broken = 0;
        for _ in 0..2000 {
            // Six bodies at least d apart, commands up to 1.5 m/s.
            let mut bodies: Vec<Body> = Vec::new();
            while bodies.len() < 6 {
                let p = rng.vec(1.0) + v(0.0, 0.0, 2.5);
                if bodies
                    .iter()
                    .all(|b| (b.position - p).norm() > SEP.distance_m)
                {
                    bodies.push(body(p, rng.vec(1.5)));
                }
            }
            let out = separate(&bodies, SEP, bodies.len());
            adjusted += out
                .iter()
                .zip(&bodies)
                .filter(|(u, b)| **u != b.command)
                .count();
            for i in 0..bodies.len() {
                for j in 0..i {
                    let g = gap(&bodies[i], out[i], &bodies[j], out[j]);
                    if g < SEP.distance_m - 1e-6 {
                        broken += 1;
                    }
                }
            }
        }
        assert_eq!(broken, 0);
        assert!(adjusted > 100, "the test exercises the layer: {adjusted}");
    }
}
