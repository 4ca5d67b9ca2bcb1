//! Where followers come to rest after a loss, and the follower edges that
//! put them there (beyond the thesis; docs/algorithms.md §7).
//!
//! Eq. 5.8 brings follower k to rest where `Σ_j a_kj (p_k − p_j) = 0`, so
//! its place is set by its in-edges. Dropping the edges of a lost vehicle
//! moves that place, often badly: in the thesis topology losing L5 (L7
//! takes its vertex) leaves F1 and F3 0.37 m apart next to the front-right
//! vertex, closer than two vehicles may be even at full width, so the swarm
//! cannot narrow at all; losing F2 leaves F1 and F3 on the rectangle's
//! right edge, never strictly inside the hull, so the formation is never
//! complete again. Instead every surviving follower is given a rest point
//! ([`rest_points`]) and leader edges that make it its equilibrium
//! ([`anchor_edges`]):
//!
//! * with the leader polygon unchanged (only followers lost) and the old
//!   rest points safely inside it, each follower keeps its old rest point;
//! * otherwise followers are laid out afresh in the new polygon: in rows
//!   across the heading, at least the separation distance apart along it
//!   where the polygon is deep enough (then no two rows need lateral room,
//!   and the swarm can narrow as far as its leaders allow), front to rear in
//!   the order of their old rest points, spread evenly across each row;
//! * a follower keeps its edges from surviving followers; its leader edges
//!   are replaced by edges from every leader, weighted by the mean value
//!   coordinates of a point that compensates the pull of those follower
//!   edges, so the equilibrium is exactly the rest point.

use nalgebra::Vector2;

use super::polygon::Polygon;

/// A convex polygon as half-planes `n · (p − a) ≥ 0` (n the inward unit
/// normal of the edge starting at vertex a), vertices counter-clockwise.
#[derive(Clone, Debug)]
pub(crate) struct HalfPlanes {
    vertices: Vec<Vector2<f64>>,
    normals: Vec<Vector2<f64>>,
}

impl HalfPlanes {
    pub(crate) fn new(polygon: &Polygon) -> Self {
        let vertices: Vec<Vector2<f64>> = polygon.slots().iter().map(|s| s.at).collect();
        let n = vertices.len();
        let normals = (0..n)
            .map(|k| {
                let e = vertices[(k + 1) % n] - vertices[k];
                Vector2::new(-e.y, e.x) / e.norm()
            })
            .collect();
        Self { vertices, normals }
    }

    /// Signed distance of `p` from each edge (positive inside).
    fn edge_margins<'a>(&'a self, p: &'a Vector2<f64>) -> impl Iterator<Item = f64> + 'a {
        self.vertices
            .iter()
            .zip(&self.normals)
            .map(move |(a, n)| n.dot(&(p - a)))
    }

    /// Distance of `p` inside the polygon (negative outside).
    pub(crate) fn margin(&self, p: &Vector2<f64>) -> f64 {
        self.edge_margins(p).fold(f64::INFINITY, f64::min)
    }

    pub(crate) fn centroid(&self) -> Vector2<f64> {
        self.vertices.iter().sum::<Vector2<f64>>() / self.vertices.len() as f64
    }

    /// (rearmost, foremost) local forward coordinate.
    pub(crate) fn forward_range(&self) -> (f64, f64) {
        let xs = self.vertices.iter().map(|v| v.x);
        let lo = xs.clone().fold(f64::INFINITY, f64::min);
        (lo, xs.fold(f64::NEG_INFINITY, f64::max))
    }

    /// The polygon's (right, left) extent across the heading at forward
    /// coordinate `x`; `None` outside it.
    pub(crate) fn section(&self, x: f64) -> Option<(f64, f64)> {
        let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for (a, n) in self.vertices.iter().zip(&self.normals) {
            let c = a.y - n.x * (x - a.x) / n.y;
            if n.y > 1e-12 {
                lo = lo.max(c);
            } else if n.y < -1e-12 {
                hi = hi.min(c);
            } else if n.x * (x - a.x) < 0.0 {
                return None;
            }
        }
        (lo < hi).then_some((lo, hi))
    }

    /// Mean value coordinates of `p` (strictly inside): positive weights
    /// summing to 1 with `Σ λ_i v_i = p`, one per vertex, in slot order.
    pub(crate) fn mean_value(&self, p: &Vector2<f64>) -> Vec<f64> {
        let r: Vec<Vector2<f64>> = self.vertices.iter().map(|v| v - p).collect();
        let n = r.len();
        // tan(α_k / 2), α_k the angle at p from vertex k to vertex k + 1.
        let half_tan: Vec<f64> = (0..n)
            .map(|k| {
                let (a, b) = (&r[k], &r[(k + 1) % n]);
                (a.norm() * b.norm() - a.dot(b)) / (a.x * b.y - a.y * b.x)
            })
            .collect();
        let w: Vec<f64> = (0..n)
            .map(|k| (half_tan[(k + n - 1) % n] + half_tan[k]) / r[k].norm())
            .collect();
        let total: f64 = w.iter().sum();
        w.iter().map(|x| x / total).collect()
    }
}

/// One surviving follower as [`rest_points`] sees it.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Follower {
    /// Where it rested before the loss (local, unscaled).
    pub old_rest: Vector2<f64>,
}

/// How [`rest_points`] lays followers out.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Layout {
    /// How far apart two vehicle centres must stay, m.
    pub spacing_m: f64,
    /// The narrowest lateral factor the swarm is expected to fly at (the
    /// old formation's); rows are placed to keep followers far from the
    /// leaders at that width.
    pub narrowest: f64,
}

/// Rest points (local, unscaled) for `followers` in `polygon`, in the same
/// order. `polygon_unchanged`: no leader was lost (see the module docs).
pub(crate) fn rest_points(
    polygon: &Polygon,
    followers: &[Follower],
    layout: Layout,
    polygon_unchanged: bool,
) -> Vec<Vector2<f64>> {
    let shape = HalfPlanes::new(polygon);
    let keep_margin = (layout.spacing_m / 2.0).min(shape.margin(&shape.centroid()) / 2.0);
    let keep = polygon_unchanged
        && followers
            .iter()
            .all(|f| shape.margin(&f.old_rest) >= keep_margin);
    if keep {
        return followers.iter().map(|f| f.old_rest).collect();
    }
    rows(&shape, followers, layout)
}

/// Rows across the heading, front to rear (see the module docs): evenly
/// spaced through the polygon's depth, then shifted as one block (by up
/// to half a row spacing) to where the nearest leader is farthest at the
/// narrowest width: a triangle's apex is a worse neighbour than its wide
/// front edge.
fn rows(shape: &HalfPlanes, followers: &[Follower], layout: Layout) -> Vec<Vector2<f64>> {
    if followers.is_empty() {
        return Vec::new();
    }
    let plan = Rows::new(shape, followers, layout);
    // Shifts 0, +h, −h, +2h, … : ties keep the smaller shift.
    const STEPS: i32 = 20;
    let h = plan.pitch / 2.0 / STEPS as f64;
    let candidates = (0..=2 * STEPS).map(|k| {
        let j = (k + 1) / 2;
        if k % 2 == 1 { j } else { -j }
    });
    let mut best = (plan.place(0.0), f64::NEG_INFINITY);
    for k in candidates {
        let points = plan.place(k as f64 * h);
        let score = plan.nearest_leader(&points, layout.narrowest.clamp(0.0, 1.0));
        if score > best.1 + 1e-12 {
            best = (points, score);
        }
    }
    best.0
}

/// The rows [`rows`] lays followers out in, before the block shift.
struct Rows<'a> {
    shape: &'a HalfPlanes,
    followers: &'a [Follower],
    /// Followers front to rear by their old rest points.
    order: Vec<usize>,
    rows: usize,
    pitch: f64,
    front: f64,
}

impl<'a> Rows<'a> {
    fn new(shape: &'a HalfPlanes, followers: &'a [Follower], layout: Layout) -> Self {
        let m = followers.len();
        let (rear, front) = shape.forward_range();
        let depth = front - rear;
        // Rows strictly inside, `depth / (rows + 1)` apart and from the ends.
        let fit = (depth / layout.spacing_m + 1e-9).floor() as usize;
        let rows = fit.saturating_sub(1).clamp(1, m);
        let pitch = depth / (rows + 1) as f64;
        let mut order: Vec<usize> = (0..m).collect();
        let key = |k: &usize| followers[*k].old_rest;
        order.sort_by(|a, b| {
            let (pa, pb) = (key(a), key(b));
            (pb.x.total_cmp(&pa.x))
                .then(pa.y.total_cmp(&pb.y))
                .then(a.cmp(b))
        });
        Self {
            shape,
            followers,
            order,
            rows,
            pitch,
            front,
        }
    }

    /// Every follower's point with the rows shifted by `shift` along the
    /// heading: each in the middle of its equal share of its row.
    fn place(&self, shift: f64) -> Vec<Vector2<f64>> {
        let m = self.followers.len();
        let key = |k: &usize| self.followers[*k].old_rest;
        let xs: Vec<f64> = (0..self.rows)
            .map(|row| self.front - (row + 1) as f64 * self.pitch + shift)
            .collect();
        let sections: Vec<(f64, f64)> = xs
            .iter()
            .map(|x| {
                self.shape.section(*x).unwrap_or_else(|| {
                    let c = self.shape.centroid();
                    (c.y, c.y)
                })
            })
            .collect();
        let counts = row_counts(&sections, m);
        let mut out = vec![Vector2::zeros(); m];
        let mut next = self.order.iter().copied();
        for ((x, (lo, hi)), count) in xs.iter().zip(&sections).zip(counts) {
            let mut members: Vec<usize> = next.by_ref().take(count).collect();
            members.sort_by(|a, b| key(a).y.total_cmp(&key(b).y).then(a.cmp(b)));
            for (j, k) in members.into_iter().enumerate() {
                let y = lo + (j as f64 + 0.5) * (hi - lo) / count as f64;
                out[k] = Vector2::new(*x, y);
            }
        }
        out
    }

    /// The distance from `points` to the nearest vertex with lateral
    /// distances scaled by `s` (the narrowest width).
    fn nearest_leader(&self, points: &[Vector2<f64>], s: f64) -> f64 {
        let pairs = points
            .iter()
            .flat_map(|p| self.shape.vertices.iter().map(move |v| p - v));
        pairs
            .map(|d| Vector2::new(d.x, s * d.y).norm())
            .fold(f64::INFINITY, f64::min)
    }
}

/// How many followers each row takes: one each while they last, then
/// every extra one where it leaves the widest share (ties: the front).
fn row_counts(sections: &[(f64, f64)], m: usize) -> Vec<usize> {
    let mut counts: Vec<usize> = (0..sections.len()).map(|r| usize::from(r < m)).collect();
    for _ in sections.len().min(m)..m {
        let share = |r: usize| (sections[r].1 - sections[r].0) / (counts[r] + 1) as f64;
        let mut best = 0;
        for r in 1..sections.len() {
            if share(r) > share(best) + 1e-12 {
                best = r;
            }
        }
        counts[best] += 1;
    }
    counts
}

/// Leader weights (slot order) that, with follower in-edges
/// `(weight, rest point of that follower)`, make `rest` follower k's
/// equilibrium of eq. 5.8. `leader_weight` is the total wanted for the
/// leader edges; it grows if the follower edges pull hard enough that the
/// compensating point would leave the polygon (it keeps half of `rest`'s
/// margin). `rest` must be strictly inside.
pub(crate) fn anchor_edges(
    polygon: &Polygon,
    rest: &Vector2<f64>,
    follower_edges: &[(f64, Vector2<f64>)],
    leader_weight: f64,
) -> Vec<f64> {
    let shape = HalfPlanes::new(polygon);
    // Σ_f a_kf (p_k − p_f) + β (p_k − t) = 0  ⇒  t = p_k + pull / β.
    let pull: Vector2<f64> = follower_edges.iter().map(|(w, p)| *w * (rest - p)).sum();
    let margin = shape.margin(rest);
    let mut beta = leader_weight;
    for (m_e, n) in shape.edge_margins(rest).zip(&shape.normals) {
        let towards = n.dot(&pull);
        if towards < 0.0 {
            beta = beta.max(-towards / (m_e - margin / 2.0));
        }
    }
    let t = rest + pull / beta;
    shape.mean_value(&t).into_iter().map(|l| beta * l).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    const LAYOUT: Layout = Layout {
        spacing_m: 0.4,
        narrowest: 0.25,
    };

    #[test]
    fn sections_and_margins_of_the_thesis_rectangle() {
        let s = HalfPlanes::new(&Polygon::thesis());
        assert_eq!(s.forward_range(), (-2.8, -0.8));
        let (lo, hi) = s.section(-1.5).unwrap();
        assert!((lo + 1.5).abs() < 1e-12 && (hi - 1.5).abs() < 1e-12);
        assert_eq!(s.section(-0.5), None);
        assert!((s.margin(&v(-1.8, 0.0)) - 1.0).abs() < 1e-12);
        assert!(s.margin(&v(0.0, 0.0)) < 0.0);
    }

    #[test]
    fn mean_value_coordinates_reproduce_the_point() {
        for polygon in [Polygon::thesis(), Polygon::regular(6, 1.5, 0.8).unwrap()] {
            let s = HalfPlanes::new(&polygon);
            let p = s.centroid() + v(0.3, -0.2);
            let l = s.mean_value(&p);
            assert!(l.iter().all(|x| *x > 0.0));
            assert!((l.iter().sum::<f64>() - 1.0).abs() < 1e-12);
            let back: Vector2<f64> = l.iter().zip(&s.vertices).map(|(l, v)| *l * v).sum();
            assert!((back - p).norm() < 1e-12, "{back} {p}");
        }
    }

    #[test]
    fn a_triangle_gets_one_follower_per_row_spacing_apart() {
        // The thesis rectangle without its rear-right vertex.
        let mut slots = Polygon::thesis().slots().to_vec();
        slots.pop();
        slots[2].leader = super::super::attribute::LeaderIndex(2);
        let tri = Polygon::new(slots).unwrap();
        let old = [v(-1.4, -1.0), v(-1.4, 1.0), v(-1.8, -0.9), v(-1.8, 0.9)];
        let f: Vec<Follower> = old.iter().map(|&old_rest| Follower { old_rest }).collect();
        let p = rest_points(&tri, &f, LAYOUT, false);
        // Four rows 0.4 m apart, in the old front-to-rear order, the block
        // shifted forward, away from the rear apex.
        let xs: Vec<f64> = p.iter().map(|p| p.x).collect();
        for pair in xs.windows(2) {
            assert!((pair[0] - pair[1] - 0.4).abs() < 1e-9, "{xs:?}");
        }
        assert!(xs[0] > -1.2 && xs[0] < -0.8 - 0.2, "{xs:?}");
        let s = HalfPlanes::new(&tri);
        assert!(p.iter().all(|p| s.margin(p) > 0.1), "{p:?}");
    }

    #[test]
    fn unchanged_polygon_keeps_old_rest_points_unless_on_the_edge() {
        let rect = Polygon::thesis();
        let inside = [Follower {
            old_rest: v(-1.4, -1.0),
        }];
        assert_eq!(
            rest_points(&rect, &inside, LAYOUT, true),
            vec![v(-1.4, -1.0)]
        );
        let on_edge = [Follower {
            old_rest: v(-1.4, -1.5),
        }];
        let p = rest_points(&rect, &on_edge, LAYOUT, true);
        assert!(HalfPlanes::new(&rect).margin(&p[0]) > 0.5, "{p:?}");
    }

    #[test]
    fn anchoring_compensates_follower_edges() {
        let rect = Polygon::thesis();
        let rest = v(-1.2, -1.2);
        // A heavy pull towards a follower far to the left.
        let others = [(0.5, v(-1.2, 1.2))];
        let w = anchor_edges(&rect, &rest, &others, 0.3);
        let s = HalfPlanes::new(&rect);
        let beta: f64 = w.iter().sum();
        assert!(beta > 0.3 && w.iter().all(|x| *x > 0.0), "{w:?}");
        // Equilibrium: Σ a (p − p_j) = 0 over leaders and the follower.
        let mut residual = others[0].0 * (rest - others[0].1);
        for (a, vtx) in w.iter().zip(&s.vertices) {
            residual += *a * (rest - vtx);
        }
        assert!(residual.norm() < 1e-12, "{residual}");
    }
}
