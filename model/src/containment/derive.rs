//! `edges = "auto"`: the interaction topology and its weights derived for
//! any leader polygon and any number of followers, so that eq. 5.8 rests
//! each follower at a point of its own strictly inside the leaders' hull,
//! every pair of bodies keeping two radii plus the separation margin at full
//! width and down to the width the scenario's narrowest gap needs. The
//! scenario loader, `orchestrator check` and `orchestrator gen containment`
//! all derive through [`derive()`].
//!
//! The rest points lie on a grid whose columns (along the heading) are
//! `d + SLACK_M` apart (`d` = 2r + margin) and whose rows (across it) are
//! `(d + SLACK_M / 2) / s` apart, `s` the share of its width the swarm is
//! laid out to narrow to: two followers in different columns never come
//! closer than `d` however far the swarm narrows, two in one column not
//! before it narrows below `s`. Grid points keep `d + SLACK_M` inside every
//! edge and `d` from every leader at every width down to `s`; the nearest
//! the polygon's centre are taken. Each follower hears the three leaders of
//! the fan triangle (from the front-right leader) its rest point lies in,
//! with weights its barycentric coordinates times [`FOLLOWER_GAIN`]: at rest
//! it sits at their weighted mean (eq. 5.10), and as the polygon narrows so
//! do the rest points, affinely. Leaders hear their two ring neighbours,
//! the front pair V too (the rule `containment-hexagon.toml` follows by
//! hand, and fig. 5.3's for the thesis rectangle).

use std::fmt;

use nalgebra::Vector2;
use toml::Spanned;

use super::attribute::Roster;
use super::edge_list::EdgeList;
use super::polygon::Polygon;
use super::spec::{AttrRef, EdgeSpec};
use super::topology::Edge;
use crate::scenario::{Finding, MethodKind, Scenario};

/// Sum of a follower's weights (the thesis's followers use ~0.5).
pub const FOLLOWER_GAIN: f64 = 0.5;
/// Room the grid leaves beyond `d` between columns and from the edges, m.
const SLACK_M: f64 = 0.05;
/// The share of its width a derived swarm is laid out to narrow to when
/// its gap asks for less: the agents narrow in width steps while blocked
/// and measure a gap to within a beam spacing, so a layout that holds down
/// to half its width leaves them room. Tried first; a polygon too crowded
/// for it is laid out for exactly what its gap needs.
pub const DESIGN_SHARE: f64 = 0.5;
/// To tell a crowded polygon how short it falls, the grid is tightened
/// (by bisection, this many steps) down to at most [`TIGHTEST`] of its
/// spacing until the followers fit.
const BISECTIONS: u32 = 12;
const TIGHTEST: f64 = 0.05;
/// No layout is made for a swarm narrower than this share of its width.
const MIN_SHARE: f64 = 0.05;

/// What a layout must keep.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LayoutNeeds {
    /// Two radii plus the separation margin, m.
    pub pair_m: f64,
    /// Radius plus wall margin: a leader's centre from a wall, m.
    pub wall_distance_m: f64,
    /// Width lost per blocked step, m.
    pub width_step_m: f64,
    /// The narrowest gap the path crosses, m (`Scenario::narrowest_gap_m`).
    pub gap_m: Option<f64>,
}

/// A derived topology: one rest point per follower (local: forward, left
/// of V) and the edges that rest them there.
#[derive(Clone, Debug, PartialEq)]
pub struct DerivedTopology {
    pub rest: Vec<Vector2<f64>>,
    pub edges: Vec<Edge>,
    /// The share of its width the layout holds separation down to.
    pub share: f64,
}

/// Why no layout holds: the followers do not fit.
#[derive(Clone, Debug, PartialEq)]
pub struct CrowdedPolygon {
    pub followers: usize,
    pub leaders: usize,
    /// The polygon's width (leaders' centres) at the share laid out for, m.
    pub width_m: f64,
    pub shrunk: bool,
    /// The closest two bodies come in the tightest layout that fits them.
    pub closest_m: f64,
    pub needed_m: f64,
}

impl fmt::Display for CrowdedPolygon {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let at = if self.shrunk { "the shrunk" } else { "full" };
        write!(
            f,
            "{} followers do not fit in the {}-leader polygon at {at} width {:.2} m: the \
             closest pair comes {:.2} m apart, {:.2} m short of 2r + margin = {:.2} m; fewer \
             followers, more leaders or a wider gap",
            self.followers,
            self.leaders,
            self.width_m,
            self.closest_m,
            self.needed_m - self.closest_m,
            self.needed_m
        )
    }
}

/// Distance from `p` to the polygon's nearest edge, positive inside.
pub fn inside_by(vertices: &[Vector2<f64>], p: &Vector2<f64>) -> f64 {
    let n = vertices.len();
    (0..n)
        .map(|k| {
            let (a, b) = (vertices[k], vertices[(k + 1) % n]);
            // Counter-clockwise: the inside is to the left of every edge.
            // A validated polygon has no zero-length edge.
            (b - a).try_normalize(0.0).map_or(0.0, |u| u.perp(&(p - a)))
        })
        .fold(f64::INFINITY, f64::min)
}

/// Smallest centre distance between any two of `bodies`, the polygon
/// narrowed to `share` of its width (rest points follow it, affinely).
pub fn min_separation(bodies: &[Vector2<f64>], share: f64) -> f64 {
    let squeezed: Vec<Vector2<f64>> = bodies
        .iter()
        .map(|p| Vector2::new(p.x, share * p.y))
        .collect();
    let mut best = f64::INFINITY;
    for (k, a) in squeezed.iter().enumerate() {
        for b in &squeezed[k + 1..] {
            best = best.min((a - b).norm());
        }
    }
    best
}

/// The grid's spacings for pair distance `d`, tightened by `k`.
struct Grid {
    column: f64,
    row: f64,
    inset: f64,
    clear: f64,
    share: f64,
}

impl Grid {
    fn new(d: f64, share: f64, k: f64) -> Self {
        Self {
            column: k * (d + SLACK_M),
            row: k * (d + SLACK_M / 2.0) / share,
            inset: k * (d + SLACK_M),
            clear: k * d,
            share,
        }
    }

    /// Whether a body at `p` keeps the clearance from the leader at `v` at
    /// every width down to the share (closest at the narrowest).
    fn clear_of(&self, p: &Vector2<f64>, v: &Vector2<f64>) -> bool {
        let d = p - v;
        (d.x.powi(2) + (self.share * d.y).powi(2)).sqrt() >= self.clear
    }

    /// Grid points inset inside the polygon and clear of every leader,
    /// nearest its centre first.
    fn points(&self, vertices: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
        let c = vertices.iter().sum::<Vector2<f64>>() / vertices.len() as f64;
        let reach = vertices.iter().map(|v| (v - c).norm()).fold(0.0, f64::max);
        let (ni, nj) = (
            (reach / self.column) as i32 + 1,
            (reach / self.row) as i32 + 1,
        );
        let mut pts: Vec<Vector2<f64>> = (-ni..=ni)
            .flat_map(|i| (-nj..=nj).map(move |j| (i, j)))
            .map(|(i, j)| c + Vector2::new(i as f64 * self.column, j as f64 * self.row))
            .filter(|p| inside_by(vertices, p) >= self.inset)
            .filter(|p| vertices.iter().all(|v| self.clear_of(p, v)))
            .collect();
        let key = |p: &Vector2<f64>| ((p - c).norm() * 1e6).round() as i64;
        pts.sort_by(|a, b| {
            key(a)
                .cmp(&key(b))
                .then(b.x.total_cmp(&a.x))
                .then(a.y.total_cmp(&b.y))
        });
        pts
    }
}

/// Smallest share `s` with `‖(dx, s·dy)‖ ≥ d` for every pair of leaders:
/// the leaders themselves never let the swarm narrow below it.
fn leaders_floor(vertices: &[Vector2<f64>], d: f64) -> f64 {
    let mut floor: f64 = 0.0;
    for (k, a) in vertices.iter().enumerate() {
        for b in &vertices[k + 1..] {
            let delta = a - b;
            if delta.x.abs() < d && delta.y.abs() > 1e-12 {
                floor = floor.max((d * d - delta.x * delta.x).sqrt() / delta.y.abs());
            }
        }
    }
    floor.min(1.0)
}

/// The shares to lay out for, in the order tried: [`DESIGN_SHARE`] (or
/// less if the gap needs less), then exactly what the gap needs. The gap
/// needs the leaders `wall_distance_m` from each wall, and one width step
/// more in case they overshoot.
fn shares(vertices: &[Vector2<f64>], needs: &LayoutNeeds) -> Vec<f64> {
    let (lo, hi) = lateral_range(vertices);
    let width = hi - lo;
    let need = needs.gap_m.map_or(1.0, |g| {
        (g - 2.0 * needs.wall_distance_m - needs.width_step_m) / width
    });
    let floor = leaders_floor(vertices, needs.pair_m).max(MIN_SHARE);
    let need = need.clamp(floor, 1.0);
    let first = need.min(DESIGN_SHARE).max(floor);
    if need > first {
        vec![first, need]
    } else {
        vec![first]
    }
}

fn lateral_range(vertices: &[Vector2<f64>]) -> (f64, f64) {
    let ys = vertices.iter().map(|v| v.y);
    let lo = ys.clone().fold(f64::INFINITY, f64::min);
    (lo, ys.fold(f64::NEG_INFINITY, f64::max))
}

/// `followers` rest points laid out for `share`, or how short the tightest
/// grid that holds them falls.
fn rest_points(
    vertices: &[Vector2<f64>],
    followers: usize,
    d: f64,
    share: f64,
) -> Result<Vec<Vector2<f64>>, CrowdedPolygon> {
    let n = followers;
    let mut pts = Grid::new(d, share, 1.0).points(vertices);
    if pts.len() >= n {
        pts.truncate(n);
        return Ok(pts);
    }
    // The tightest grid that holds them, by bisection on its spacing
    // (the capacity grows as the grid tightens, if not strictly).
    let fits = |k: f64| {
        let mut pts = Grid::new(d, share, k).points(vertices);
        (pts.len() >= n).then(|| {
            pts.truncate(n);
            pts
        })
    };
    let closest = match fits(TIGHTEST) {
        None => 0.0,
        Some(mut pts) => {
            let (mut lo, mut hi) = (TIGHTEST, 1.0);
            for _ in 0..BISECTIONS {
                let mid = 0.5 * (lo + hi);
                match fits(mid) {
                    Some(p) => (lo, pts) = (mid, p),
                    None => hi = mid,
                }
            }
            let bodies: Vec<Vector2<f64>> = vertices.iter().chain(&pts).copied().collect();
            min_separation(&bodies, share).min(d)
        }
    };
    let (lo, hi) = lateral_range(vertices);
    Err(CrowdedPolygon {
        followers,
        leaders: vertices.len(),
        width_m: share * (hi - lo),
        shrunk: share < 1.0,
        closest_m: closest,
        needed_m: d,
    })
}

/// Barycentric weights of `p` in the fan triangle (from vertex 0) holding
/// it: (vertex index, weight) for every positive coordinate.
pub fn barycentric(vertices: &[Vector2<f64>], p: &Vector2<f64>) -> Vec<(usize, f64)> {
    for k in 1..vertices.len() - 1 {
        let (a, b, c) = (vertices[0], vertices[k], vertices[k + 1]);
        let det = (b - a).perp(&(c - a));
        let lb = (p - a).perp(&(c - a)) / det;
        let lc = (b - a).perp(&(p - a)) / det;
        let la = 1.0 - lb - lc;
        if la >= -1e-12 && lb >= -1e-12 && lc >= -1e-12 {
            return [(0, la), (k, lb), (k + 1, lc)]
                .into_iter()
                .filter(|(_, l)| *l > 1e-6)
                .collect();
        }
    }
    unreachable!("a point inside a convex polygon lies in one of its fan triangles")
}

/// A weight as a file writes it (six decimals), so that a scenario that
/// lists the derived edges flies exactly the numbers `"auto"` derives.
fn written(w: f64) -> f64 {
    (w * 1e6).round() / 1e6
}

/// Every leader hears its two ring neighbours (0.2 the one nearer the
/// front, 0.1 the other); the front pair hears V (0.2) and each other (0.1).
fn leader_edges(roster: Roster, polygon: &Polygon) -> Vec<Edge> {
    let slots = polygon.slots();
    let n = slots.len();
    let at = |k: usize| roster.leader(slots[k].leader);
    let mut edges = Vec::new();
    for k in 0..n {
        let (prev, next) = ((k + n - 1) % n, (k + 1) % n);
        if k < 2 {
            let partner = 1 - k;
            let other = if next == partner { prev } else { next };
            edges.push((at(k), roster.virtual_leader(), 0.2));
            edges.push((at(k), at(partner), 0.1));
            edges.push((at(k), at(other), 0.2));
        } else {
            let (front, back) = if slots[prev].at.x >= slots[next].at.x {
                (prev, next)
            } else {
                (next, prev)
            };
            edges.push((at(k), at(front), 0.2));
            edges.push((at(k), at(back), 0.1));
        }
    }
    edges
        .into_iter()
        .map(|(to, from, weight)| Edge { to, from, weight })
        .collect()
}

/// The followers' edges: barycentric weights on their fan triangle.
fn follower_edges(roster: Roster, polygon: &Polygon, rest: &[Vector2<f64>]) -> Vec<Edge> {
    let slots = polygon.slots();
    let vertices: Vec<Vector2<f64>> = slots.iter().map(|s| s.at).collect();
    let followers: Vec<_> = roster.follower_attributes().collect();
    let mut edges = Vec::new();
    for (to, p) in followers.into_iter().zip(rest) {
        for (k, l) in barycentric(&vertices, p) {
            let weight = written(FOLLOWER_GAIN * l);
            if weight > 0.0 {
                let from = roster.leader(slots[k].leader);
                edges.push(Edge { to, from, weight });
            }
        }
    }
    edges
}

/// The derived topology of `roster` on `polygon` (see the module docs).
pub fn derive(
    roster: Roster,
    polygon: &Polygon,
    needs: &LayoutNeeds,
) -> Result<DerivedTopology, CrowdedPolygon> {
    let vertices: Vec<Vector2<f64>> = polygon.slots().iter().map(|s| s.at).collect();
    let followers = roster.followers();
    let mut last = None;
    for share in shares(&vertices, needs) {
        match rest_points(&vertices, followers, needs.pair_m, share) {
            Ok(rest) => {
                let mut edges = leader_edges(roster, polygon);
                edges.extend(follower_edges(roster, polygon, &rest));
                return Ok(DerivedTopology { rest, edges, share });
            }
            Err(e) => last = Some(e),
        }
    }
    Err(last.expect("at least one share is tried"))
}

/// The loader's step after validation: a containment scenario whose
/// `edges` are `"auto"` gets the derived ones, or the finding that says
/// why its followers do not fit and by how much.
pub fn derive_scenario_edges(s: &mut Scenario) -> Result<(), Finding> {
    let gap_m = s.narrowest_gap_m();
    let radius = s.collision_radius;
    let Some(spec) = s.containment.as_mut() else {
        return Ok(());
    };
    if s.method != MethodKind::Containment || spec.edges != EdgeList::Auto {
        return Ok(());
    }
    let refuse = |message: String| Finding {
        field: "containment.edges".into(),
        at: None,
        message,
    };
    let roster = spec.roster().map_err(|e| refuse(e.to_string()))?;
    let polygon = spec.polygon().map_err(|e| refuse(e.to_string()))?;
    let needs = LayoutNeeds {
        pair_m: 2.0 * radius + spec.clearance.separation_margin_m,
        wall_distance_m: radius + spec.clearance.wall_margin_m,
        width_step_m: spec.width_step_m,
        gap_m,
    };
    let derived = derive(roster, &polygon, &needs).map_err(|e| refuse(format!("\"auto\": {e}")))?;
    let listed = derived
        .edges
        .iter()
        .map(|e| {
            let spec = EdgeSpec {
                to: AttrRef::label(e.to, roster),
                from: AttrRef::label(e.from, roster),
                weight: e.weight,
            };
            Spanned::new(0..0, spec)
        })
        .collect();
    spec.edges = EdgeList::Listed(listed);
    Ok(())
}

#[cfg(test)]
mod tests;
