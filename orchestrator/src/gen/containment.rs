//! `gen containment`: L leaders on a regular polygon around F followers,
//! with the topology and the barycentric weights derived, so that eq. 5.8
//! rests each follower at a point of its own strictly inside the hull.
//!
//! The rest points lie on a grid whose columns (along the heading) are
//! `COLUMN_M` apart, more than two radii plus the separation margin, and
//! whose rows (across it) are `ROW_M` apart: two followers in different
//! columns never come closer than that however far the swarm narrows, two
//! in one column only when it narrows below `2r + margin` / `ROW_M` of
//! its width. Each follower hears the three leaders of the fan triangle
//! (from the front-right leader) its rest point lies in, with weights its
//! barycentric coordinates times `FOLLOWER_GAIN`: at rest it sits at
//! their weighted mean (eq. 5.10), and as the polygon narrows, so do the
//! rest points, affinely.

use std::fmt::Write as _;

use nalgebra::Vector2;
use shared::containment_spec::polygon::Polygon;

/// Collision radius of the generated vehicles, m.
const RADIUS_M: f64 = 0.15;
/// The spacing margin the generated `clearance` asks for, m.
const SEPARATION_MARGIN_M: f64 = 0.1;
const WALL_MARGIN_M: f64 = 0.35;
/// Rest-point grid: along the heading, and across it, m.
const COLUMN_M: f64 = 0.45;
const ROW_M: f64 = 0.85;
/// Rest points keep this far inside every edge of the polygon, m.
const INSET_M: f64 = 0.45;
/// Sum of a follower's weights (the thesis's followers use ~0.5).
const FOLLOWER_GAIN: f64 = 0.5;
/// V this far ahead of the front edge, m.
const LEAD_M: f64 = 0.8;
/// The swarm narrows to this share of its width for the default gap.
const DEFAULT_SQUEEZE: f64 = 0.6;

/// What to generate.
#[derive(Debug, Clone, PartialEq)]
pub struct Request {
    pub leaders: u16,
    pub followers: u16,
    /// `None`: no chokepoint; `Some(None)`: one the swarm must narrow to
    /// `DEFAULT_SQUEEZE` (0.6) of its width to pass; `Some(Some(w))`: `w` m.
    pub gap: Option<Option<f64>>,
    /// Turn at the first goal towards a second one, degrees.
    pub turn_deg: Option<f64>,
}

/// The derived plan: the polygon and one rest point per follower
/// (local: forward, left of V).
struct PolygonPlan {
    polygon: Polygon,
    circumradius: f64,
    rest: Vec<Vector2<f64>>,
}

/// Distance from `p` to the polygon's nearest edge, positive inside.
fn inside_by(vertices: &[Vector2<f64>], p: &Vector2<f64>) -> f64 {
    let n = vertices.len();
    (0..n)
        .map(|k| {
            let (a, b) = (vertices[k], vertices[(k + 1) % n]);
            let e = (b - a).normalize();
            // Counter-clockwise: the inside is to the left of every edge.
            e.x * (p.y - a.y) - e.y * (p.x - a.x)
        })
        .fold(f64::INFINITY, f64::min)
}

/// The narrowest share of its width the rest points are laid out for: a
/// follower and a leader in nearly one column stay `2r + margin` apart down
/// to it (the default gap asks for [`DEFAULT_SQUEEZE`]).
const NARROWEST: f64 = 0.5;

/// Whether a body at `p` keeps `2r + margin` from the leader at `v` at
/// every width down to [`NARROWEST`] (closest at the narrowest).
fn clear_of(p: &Vector2<f64>, v: &Vector2<f64>) -> bool {
    let d = p - v;
    (d.x.powi(2) + (NARROWEST * d.y).powi(2)).sqrt() >= 2.0 * RADIUS_M + SEPARATION_MARGIN_M
}

/// Grid points at least [`INSET_M`] inside the polygon and clear of every
/// leader, nearest its centre first.
fn rest_points(vertices: &[Vector2<f64>]) -> Vec<Vector2<f64>> {
    let c = vertices.iter().sum::<Vector2<f64>>() / vertices.len() as f64;
    let reach = vertices.iter().map(|v| (v - c).norm()).fold(0.0, f64::max);
    let (ni, nj) = ((reach / COLUMN_M) as i32 + 1, (reach / ROW_M) as i32 + 1);
    let mut pts: Vec<Vector2<f64>> = (-ni..=ni)
        .flat_map(|i| (-nj..=nj).map(move |j| (i, j)))
        .map(|(i, j)| c + Vector2::new(i as f64 * COLUMN_M, j as f64 * ROW_M))
        .filter(|p| inside_by(vertices, p) >= INSET_M)
        .filter(|p| vertices.iter().all(|v| clear_of(p, v)))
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

/// The smallest regular polygon (in 0.05 m steps of circumradius, at least
/// 1.5 m) whose grid holds `followers` rest points.
fn formation(leaders: u16, followers: u16) -> PolygonPlan {
    let mut circumradius: f64 = 1.5;
    loop {
        let polygon = Polygon::regular(usize::from(leaders), circumradius, LEAD_M)
            .expect("a regular polygon of >= 3 sides and positive size");
        let vertices: Vec<Vector2<f64>> = polygon.slots().iter().map(|s| s.at).collect();
        let mut rest = rest_points(&vertices);
        if rest.len() >= usize::from(followers) {
            rest.truncate(usize::from(followers));
            return PolygonPlan {
                polygon,
                circumradius,
                rest,
            };
        }
        circumradius += 0.05;
    }
}

/// Barycentric weights of `p` in the fan triangle (from vertex 0) holding
/// it: (vertex index, weight) for every positive coordinate.
fn barycentric(vertices: &[Vector2<f64>], p: &Vector2<f64>) -> Vec<(usize, f64)> {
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

/// The leaders' edges: every leader hears its two ring neighbours (0.2 the
/// one nearer the front, 0.1 the other); the front pair hears V (0.2) and
/// each other (0.1), as `containment-hexagon.toml` does by hand.
fn leader_edges(out: &mut String, f: &PolygonPlan, followers: u16) {
    let slots = f.polygon.slots();
    let n = slots.len();
    let label = |k: usize| format!("L{}", usize::from(followers) + 1 + k);
    for k in 0..n {
        let (prev, next) = ((k + n - 1) % n, (k + 1) % n);
        let mut heard: Vec<(String, f64)> = Vec::new();
        if k < 2 {
            let partner = 1 - k;
            let other = if next == partner { prev } else { next };
            heard.push(("V".into(), 0.2));
            heard.push((label(partner), 0.1));
            heard.push((label(other), 0.2));
        } else {
            let (front, back) = if slots[prev].at.x >= slots[next].at.x {
                (prev, next)
            } else {
                (next, prev)
            };
            heard.push((label(front), 0.2));
            heard.push((label(back), 0.1));
        }
        for (from, w) in heard {
            let _ = writeln!(
                out,
                "  {{ to = \"{}\", from = \"{from}\", weight = {w} }},",
                label(k)
            );
        }
    }
}

/// The followers' edges: barycentric weights on their fan triangle.
fn follower_edges(out: &mut String, f: &PolygonPlan, followers: u16) {
    let vertices: Vec<Vector2<f64>> = f.polygon.slots().iter().map(|s| s.at).collect();
    for (i, p) in f.rest.iter().enumerate() {
        for (k, l) in barycentric(&vertices, p) {
            let _ = writeln!(
                out,
                "  {{ to = \"F{}\", from = \"L{}\", weight = {:.6} }},",
                i + 1,
                usize::from(followers) + 1 + k,
                FOLLOWER_GAIN * l
            );
        }
    }
}

/// Two boxes x in [2, 4] leaving a gap `width` wide centred on y = 0.
fn gap_boxes(width: f64) -> String {
    let h = width / 2.0;
    format!(
        "[[obstacles]]\nmin = [2.0, {h:.4}, 0.0]\nmax = [4.0, {:.4}, 4.0]\n\
         [[obstacles]]\nmin = [2.0, {:.4}, 0.0]\nmax = [4.0, {:.4}, 4.0]\n\n",
        h + 4.0,
        -h - 4.0,
        -h
    )
}

/// The full width of the leaders' polygon, m.
fn full_width(f: &PolygonPlan) -> f64 {
    let (lo, hi) = f.polygon.lateral_range();
    hi - lo
}

/// Followers at their rest points, then leaders at their vertices, with V
/// starting at (`x0`, 0).
fn vehicles(out: &mut String, f: &PolygonPlan, x0: f64) {
    for p in &f.rest {
        let _ = write!(
            out,
            "[[vehicles]]\nposition = [{:.4}, {:.4}, 2.5]\nrole = \"follower\"\n",
            x0 + p.x,
            p.y
        );
    }
    for s in f.polygon.slots() {
        let _ = write!(
            out,
            "[[vehicles]]\nposition = [{:.4}, {:.4}, 2.5]\n",
            x0 + s.at.x,
            s.at.y
        );
    }
}

/// The scenario `r` describes, as TOML.
pub fn scenario(r: &Request) -> String {
    let f = formation(r.leaders, r.followers);
    let (l, m) = (r.leaders, r.followers);
    let start = [-3.0, 0.0, 2.5];
    let depth = LEAD_M + 2.0 * f.circumradius;
    let goal1 = [6.0 + depth, 0.0, 2.5];
    let mut goals = format!("[{:.3}, 0.0, 2.5]", goal1[0]);
    let mut length = goal1[0] - start[0];
    if let Some(t) = r.turn_deg {
        let (s, c) = t.to_radians().sin_cos();
        let _ = write!(goals, ", [{:.3}, {:.3}, 2.5]", goal1[0] + 8.0 * c, 8.0 * s);
        length += 8.0 + depth;
    }
    let gap = r.gap.map(|g| {
        g.unwrap_or(DEFAULT_SQUEEZE * full_width(&f) + 2.0 * (RADIUS_M + WALL_MARGIN_M) + 0.1)
    });
    let max_steps = (length / 0.1 * 3.0).ceil() as u64 + 200;
    let mut out = format!(
        "# Generated by `orchestrator gen containment --leaders {l} --followers {m}`:\n\
         # a regular {l}-gon of leaders (circumradius {:.2} m) around {m} followers,\n\
         # the topology and weights derived (orchestrator/src/gen/containment.rs).\n\
         name = \"containment-{l}x{m}\"\n\
         description = \"{l} leaders and {m} followers{}.\"\n\
         method = \"containment\"\ndt = 0.2\nspeed = 0.5\nmax_steps = {max_steps}\n\
         dynamics = \"kinematic\"\ncollision_radius = {RADIUS_M}\n\ngoals = [{goals}]\n\n",
        f.circumradius,
        gap.map_or(String::new(), |w| format!(" through a {w:.2} m gap"))
    );
    if let Some(w) = gap {
        out.push_str(&gap_boxes(w));
    }
    let _ = write!(
        out,
        "[containment]\nfollowers = {m}\nleaders = {l}\nkp = 0.5\nspacing_gain = \"thesis-table\"\n\
         width_step_m = 0.05\nvirtual_start = [{}, {}, {}]\n\
         clearance = {{ separation_margin_m = {SEPARATION_MARGIN_M}, wall_margin_m = {WALL_MARGIN_M} }}\n\
         edges = [\n",
        start[0], start[1], start[2]
    );
    leader_edges(&mut out, &f, m);
    follower_edges(&mut out, &f, m);
    let _ = write!(
        out,
        "]\n\n[containment.polygon]\nshape = \"regular\"\nsides = {l}\ncircumradius = {:.2}\nlead = {LEAD_M}\n\n",
        f.circumradius
    );
    vehicles(&mut out, &f, start[0]);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared::scenario::Scenario;

    fn vertices(f: &PolygonPlan) -> Vec<Vector2<f64>> {
        f.polygon.slots().iter().map(|s| s.at).collect()
    }

    /// Smallest centre distance between any two bodies, the polygon
    /// narrowed to `scale` of its width (the rest points follow it,
    /// affinely).
    fn min_separation(f: &PolygonPlan, scale: f64) -> f64 {
        let squeeze = |p: &Vector2<f64>| Vector2::new(p.x, scale * p.y);
        let bodies: Vec<Vector2<f64>> = vertices(f).iter().chain(&f.rest).map(squeeze).collect();
        let mut best = f64::INFINITY;
        for (k, a) in bodies.iter().enumerate() {
            for b in &bodies[k + 1..] {
                best = best.min((a - b).norm());
            }
        }
        best
    }

    #[test]
    fn rest_points_lie_inside_and_bodies_keep_apart_at_full_and_narrowed_width() {
        let needed = 2.0 * RADIUS_M + SEPARATION_MARGIN_M;
        for leaders in [3, 4, 5, 6, 8, 10] {
            for followers in [0, 1, 5, 26, 56] {
                let f = formation(leaders, followers);
                assert_eq!(f.rest.len(), usize::from(followers));
                let v = vertices(&f);
                for p in &f.rest {
                    assert!(inside_by(&v, p) > 0.0, "{leaders}+{followers}: {p} outside");
                    // Eq. 5.10 at rest: the weighted mean of its leaders.
                    let w = barycentric(&v, p);
                    let total: f64 = w.iter().map(|(_, l)| l).sum();
                    let mean = w.iter().map(|&(k, l)| l * v[k]).sum::<Vector2<f64>>() / total;
                    assert!(
                        (mean - p).norm() < 1e-9,
                        "{leaders}+{followers}: {mean} vs {p}"
                    );
                }
                for scale in [1.0, DEFAULT_SQUEEZE, NARROWEST] {
                    let d = min_separation(&f, scale);
                    assert!(
                        d >= needed,
                        "{leaders}+{followers} at {scale} of its width: bodies {d:.3} m apart"
                    );
                }
            }
        }
    }

    #[test]
    fn generated_swarms_pass_check_with_their_counts() {
        for (leaders, followers, gap, turn_deg) in [
            (3, 1, Some(None), None),
            (4, 4, None, Some(90.0)),
            (6, 26, Some(None), None),
            (8, 56, Some(Some(5.0)), Some(-45.0)),
        ] {
            let r = Request {
                leaders,
                followers,
                gap,
                turn_deg,
            };
            let text = scenario(&r);
            let s = Scenario::parse_with(&text, "gen", world::validate)
                .unwrap_or_else(|e| panic!("{r:?}: {e}"));
            assert_eq!(s.vehicles.len(), usize::from(leaders + followers));
            assert_eq!(s.obstacles.len(), if gap.is_some() { 2 } else { 0 });
            assert_eq!(s.goal_list().len(), if turn_deg.is_some() { 2 } else { 1 });
        }
    }
}
