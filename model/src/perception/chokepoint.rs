//! Chokepoint evidence from the agent's own LiDAR (thesis 4.2, listing A.3):
//! returns that no known vehicle and no goal marker explain are obstacles.

use std::collections::BTreeMap;

use crate::scenario::LidarSpec;
use nalgebra::{Vector2, Vector3};
use shared::msg::LidarScan;
use std::f64::consts::PI;

/// The agent's own LiDAR mounting, from its configuration.
#[derive(Debug, Clone)]
pub(crate) struct Mount {
    fov: f64,
    offset: f64,
}

impl Mount {
    pub(crate) fn new(spec: &LidarSpec) -> Self {
        Self {
            fov: spec.fov_deg.to_radians(),
            offset: spec.offset,
        }
    }

    /// Every return (< max range) of `scan` as a world point (x, y), taken
    /// from a body at `p` with yaw `yaw`; same geometry as the world's.
    pub(crate) fn returns(
        &self,
        scan: &LidarScan,
        p: &Vector3<f64>,
        yaw: f64,
    ) -> Vec<Vector2<f64>> {
        let mut out = Vec::new();
        let beams = scan.beams as usize;
        for s in 0..shared::msg::SCANNERS {
            let (sign, facing) = if s == 0 { (1.0, 0.0) } else { (-1.0, PI) };
            let origin = p.xy() + sign * self.offset * Vector2::new(yaw.cos(), yaw.sin());
            let first = yaw + facing - self.fov / 2.0;
            for (k, &r) in scan.scanner(s).iter().enumerate() {
                if r < scan.max_range && r.is_finite() {
                    let a = first + k as f64 * self.fov / beams as f64;
                    out.push(origin + r as f64 * Vector2::new(a.cos(), a.sin()));
                }
            }
        }
        out
    }
}

/// The returns that nothing known explains: farther than `ignore_radius`
/// (horizontally) from every known vehicle position and from the goal.
pub(crate) fn unexplained(
    returns: &[Vector2<f64>],
    known: &[Vector3<f64>],
    goal: Option<&Vector3<f64>>,
    ignore_radius: f64,
) -> Vec<Vector2<f64>> {
    let near = |q: &Vector2<f64>, p: &Vector3<f64>| (q - p.xy()).norm() <= ignore_radius;
    returns
        .iter()
        .filter(|q| !known.iter().any(|p| near(q, p)) && !goal.is_some_and(|g| near(q, g)))
        .copied()
        .collect()
}

/// Two returns closer than this are of one body, m. No vehicle passes an
/// opening this narrow (it needs two radii and 0.1 m), and a body's own
/// returns lie closer: adjacent beams 4 m out are 0.03 m apart on a face
/// seen head-on, and the last beams before a vehicle's silhouette edge
/// under 0.09 m from the one before.
pub(crate) const BODY_LINK_M: f64 = 0.1;

/// What the obstacle points ahead leave free along a path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Opening {
    /// Obstacles on both sides of the path: the nearest pair of points
    /// across it, one left of the path line and one right of it, each of
    /// another body (its jaws).
    Gap {
        left: Vector2<f64>,
        right: Vector2<f64>,
    },
    /// Obstacles on one side only, nearest this far from the path line.
    OneSide { lateral: f64 },
    /// One body across the path line and nothing else: an obstacle on the
    /// path (a vehicle nobody explains, say), not a gap, so no width; its
    /// nearest return this far ahead, m.
    Across { ahead: f64 },
}

impl Opening {
    /// Width free for the swarm, m. A gap: the distance between its jaws,
    /// whatever the heading (the corridor across the path would shrink by
    /// the cosine of the angle it crosses the gap at). One side only: that
    /// side's distance counts twice (the corridor is at most symmetric
    /// about the path). A body across the path: none.
    pub(crate) fn width(&self) -> Option<f64> {
        match self {
            Opening::Gap { left, right } => Some((left - right).norm()),
            Opening::OneSide { lateral } => Some(2.0 * lateral),
            Opening::Across { .. } => None,
        }
    }

    /// Where to fly through a gap, `beyond` past its narrowest point along
    /// its axis (the normal to its jaws, the way `heading` goes): through
    /// the middle, whoever is off its centre line.
    pub(crate) fn through(&self, heading: &Vector2<f64>, beyond: f64) -> Option<Vector2<f64>> {
        let Opening::Gap { left, right } = self else {
            return None;
        };
        let across = (left - right).try_normalize(1e-12)?;
        let mut axis = Vector2::new(across.y, -across.x);
        if axis.dot(heading) < 0.0 {
            axis = -axis;
        }
        Some(0.5 * (left + right) + beyond * axis)
    }
}

/// The body each point belongs to: points within [`BODY_LINK_M`] of each
/// other, directly or through others, share a label (single linkage, on a
/// grid of that cell size; labels in order of first appearance).
pub(crate) fn bodies(points: &[Vector2<f64>]) -> Vec<usize> {
    let cell = |q: &Vector2<f64>| {
        (
            (q.x / BODY_LINK_M).floor() as i64,
            (q.y / BODY_LINK_M).floor() as i64,
        )
    };
    let mut grid: BTreeMap<(i64, i64), Vec<usize>> = BTreeMap::new();
    for (i, q) in points.iter().enumerate() {
        grid.entry(cell(q)).or_default().push(i);
    }
    let mut parent: Vec<usize> = (0..points.len()).collect();
    for (i, q) in points.iter().enumerate() {
        let (cx, cy) = cell(q);
        for dx in -1..=1 {
            for dy in -1..=1 {
                for &j in grid.get(&(cx + dx, cy + dy)).into_iter().flatten() {
                    if j < i && (points[j] - q).norm() <= BODY_LINK_M {
                        union(&mut parent, i, j);
                    }
                }
            }
        }
    }
    let mut label = BTreeMap::new();
    (0..points.len())
        .map(|i| {
            let root = find(&mut parent, i);
            let next = label.len();
            *label.entry(root).or_insert(next)
        })
        .collect()
}

fn find(parent: &mut [usize], mut i: usize) -> usize {
    while parent[i] != i {
        parent[i] = parent[parent[i]];
        i = parent[i];
    }
    i
}

fn union(parent: &mut [usize], a: usize, b: usize) {
    let (ra, rb) = (find(parent, a), find(parent, b));
    // The smaller root wins: the same labels whatever order links come in.
    parent[ra.max(rb)] = ra.min(rb);
}

/// A point ahead: its lateral distance from the path line, the point, and
/// its body.
type Side = Vec<(f64, Vector2<f64>, usize)>;

/// The opening along `heading` from `origin`, from obstacle points up to
/// `lookahead` ahead (beyond the thesis: the formation is chosen from the
/// measured gap). The points are clustered into bodies first, so that two
/// returns of one body either side of the path line are never a gap's
/// jaws. `None`: nothing ahead.
pub(crate) fn opening(
    points: &[Vector2<f64>],
    origin: &Vector2<f64>,
    heading: &Vector2<f64>,
    lookahead: f64,
) -> Option<Opening> {
    let h = heading.try_normalize(1e-12)?;
    let left_normal = Vector2::new(-h.y, h.x);
    let ahead: Vec<Vector2<f64>> = points
        .iter()
        .filter(|q| {
            let along = (*q - origin).dot(&h);
            along > 0.0 && along <= lookahead
        })
        .copied()
        .collect();
    let body = bodies(&ahead);
    let (mut left, mut right): (Side, Side) = (Vec::new(), Vec::new());
    for (q, &b) in ahead.iter().zip(&body) {
        let lateral = (q - origin).dot(&left_normal);
        if lateral >= 0.0 {
            left.push((lateral, *q, b));
        } else {
            right.push((-lateral, *q, b));
        }
    }
    let by_lateral =
        |a: &(f64, Vector2<f64>, usize), b: &(f64, Vector2<f64>, usize)| a.0.total_cmp(&b.0);
    left.sort_by(by_lateral);
    right.sort_by(by_lateral);
    match (left.first(), right.first()) {
        (None, None) => None,
        (Some(&(lateral, ..)), None) | (None, Some(&(lateral, ..))) => {
            Some(Opening::OneSide { lateral })
        }
        // Both sides, yet no pair of two bodies: one body across the line.
        (Some(_), Some(_)) => Some(nearest_pair(&left, &right).unwrap_or_else(|| {
            let ahead = ahead.iter().map(|q| (q - origin).dot(&h));
            Opening::Across {
                ahead: ahead.fold(f64::INFINITY, f64::min),
            }
        })),
    }
}

/// The nearest pair across the path line of two different bodies. Two
/// points on opposite sides are at least the sum of their lateral
/// distances apart, so with both sides sorted by lateral distance the
/// search stops as soon as that sum passes the best pair found.
fn nearest_pair(left: &Side, right: &Side) -> Option<Opening> {
    let mut best: Option<(f64, Vector2<f64>, Vector2<f64>)> = None;
    let beaten = |sum: f64, best: &Option<(f64, _, _)>| best.is_some_and(|(d, ..)| sum >= d);
    for &(l, p, bp) in left {
        if beaten(l + right[0].0, &best) {
            break;
        }
        for &(r, q, bq) in right {
            if beaten(l + r, &best) {
                break;
            }
            let d = (p - q).norm();
            if bp != bq && !beaten(d, &best) {
                best = Some((d, p, q));
            }
        }
    }
    best.map(|(_, left, right)| Opening::Gap { left, right })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scan_with(hits: &[(usize, usize, f32)]) -> Box<LidarScan> {
        let mut s = Box::<LidarScan>::default();
        s.beams = 684;
        s.max_range = 4.0;
        for sc in 0..2 {
            s.ranges[sc][..684].fill(4.0);
        }
        for &(sc, k, r) in hits {
            s.ranges[sc][k] = r;
        }
        s
    }

    #[test]
    fn a_return_straight_ahead_lands_where_it_hit() {
        let m = Mount::new(&LidarSpec::default());
        let pts = m.returns(
            &scan_with(&[(0, 342, 1.9)]),
            &Vector3::new(0.0, 0.0, 2.0),
            0.0,
        );
        assert_eq!(pts.len(), 1);
        assert!(
            (pts[0] - Vector2::new(2.0, 0.0)).norm() < 1e-6,
            "{}",
            pts[0]
        );
    }

    #[test]
    fn a_scan_with_only_neighbours_gives_no_evidence() {
        let m = Mount::new(&LidarSpec::default());
        let p = Vector3::new(0.0, 0.0, 2.0);
        // Scanner 2's middle beam looks backwards: a neighbour 1 m behind.
        let pts = m.returns(&scan_with(&[(1, 342, 0.75), (1, 340, 0.76)]), &p, 0.0);
        assert_eq!(pts.len(), 2);
        let neighbour = Vector3::new(-1.0, 0.0, 2.0);
        assert!(unexplained(&pts, &[neighbour], None, 1.0).is_empty());
    }

    #[test]
    fn one_box_return_gives_evidence() {
        let m = Mount::new(&LidarSpec::default());
        let p = Vector3::new(0.0, 0.0, 2.0);
        let pts = m.returns(&scan_with(&[(1, 342, 0.75), (0, 342, 1.9)]), &p, 0.0);
        let neighbour = Vector3::new(-1.0, 0.0, 2.0);
        let ev = unexplained(&pts, &[neighbour], None, 1.0);
        assert_eq!(ev.len(), 1);
        assert!(ev[0].x > 1.9);
    }

    #[test]
    fn corridor_between_two_walls_is_their_distance() {
        // Wall faces at y = 0.35 and y = −0.65, 2 m ahead: a 1.0 m gap.
        let pts: Vec<Vector2<f64>> = (0..20)
            .flat_map(|i| {
                let y = 0.35 + i as f64 * 0.1;
                [
                    Vector2::new(2.0, y),
                    Vector2::new(2.0, -0.65 - i as f64 * 0.1),
                ]
            })
            .collect();
        let o = opening(&pts, &Vector2::new(-1.0, -0.15), &Vector2::x(), 4.0).unwrap();
        assert!((o.width().unwrap() - 1.0).abs() < 1e-9, "{o:?}");
        // Behind us or beyond the look-ahead does not count.
        assert!(opening(&pts, &Vector2::new(3.0, -0.15), &Vector2::x(), 4.0).is_none());
        assert!(opening(&pts, &Vector2::new(-3.0, -0.15), &Vector2::x(), 4.0).is_none());
        // One wall only: twice its distance.
        let left: Vec<_> = pts.iter().copied().filter(|p| p.y > 0.0).collect();
        let o = opening(&left, &Vector2::new(-1.0, -0.15), &Vector2::x(), 4.0).unwrap();
        assert!((o.width().unwrap() - 1.0).abs() < 1e-9, "{o:?}");
    }

    #[test]
    fn the_goal_marker_is_not_an_obstacle() {
        let m = Mount::new(&LidarSpec::default());
        let pts = m.returns(
            &scan_with(&[(0, 342, 1.9)]),
            &Vector3::new(0.0, 0.0, 2.0),
            0.0,
        );
        let goal = Vector3::new(2.2, 0.0, 2.0);
        assert!(unexplained(&pts, &[], Some(&goal), 1.0).is_empty());
    }

    /// A box seen from above: centre, half extents, yaw.
    struct Block {
        centre: Vector2<f64>,
        half: Vector2<f64>,
        yaw: f64,
    }

    impl Block {
        /// Range along the unit ray `d` from `o` to the box (slabs in the
        /// box's frame), if it hits.
        fn cast(&self, o: &Vector2<f64>, d: &Vector2<f64>) -> Option<f64> {
            let (s, c) = self.yaw.sin_cos();
            let local = |v: Vector2<f64>| Vector2::new(c * v.x + s * v.y, -s * v.x + c * v.y);
            let (lo, ld) = (local(o - self.centre), local(*d));
            let (mut t0, mut t1) = (0.0f64, f64::INFINITY);
            for i in 0..2 {
                let (a, b) = (
                    (-self.half[i] - lo[i]) / ld[i],
                    (self.half[i] - lo[i]) / ld[i],
                );
                t0 = t0.max(a.min(b));
                t1 = t1.min(a.max(b));
            }
            (t0 <= t1).then_some(t0)
        }
    }

    /// Two 2 m deep boxes leaving a gap `width` wide, its mouth centred on
    /// the origin, its axis along `yaw`.
    fn gap(width: f64, yaw: f64) -> [Block; 2] {
        let axis = Vector2::new(yaw.cos(), yaw.sin());
        let across = Vector2::new(-axis.y, axis.x);
        let block = |side: f64| Block {
            centre: axis * 1.0 + across * side * (width / 2.0 + 2.0),
            half: Vector2::new(1.0, 2.0),
            yaw,
        };
        [block(1.0), block(-1.0)]
    }

    /// A vehicle's body seen from above.
    struct Disc {
        centre: Vector2<f64>,
        radius: f64,
    }

    impl Disc {
        /// Range along the unit ray `d` from `o` to the disc, if it hits.
        fn cast(&self, o: &Vector2<f64>, d: &Vector2<f64>) -> Option<f64> {
            let m = o - self.centre;
            let b = m.dot(d);
            let c = m.norm_squared() - self.radius * self.radius;
            let disc = b * b - c;
            (disc >= 0.0 && -b - disc.sqrt() >= 0.0).then(|| -b - disc.sqrt())
        }
    }

    /// The default LiDAR's scan of `blocks` from `p` with yaw `yaw`, cast
    /// with the mount's own geometry.
    fn synthetic(blocks: &[Block], p: &Vector3<f64>, yaw: f64) -> Box<LidarScan> {
        scene_scan(blocks, &[], p, yaw)
    }

    /// The same with vehicles' bodies in the scene.
    fn scene_scan(blocks: &[Block], discs: &[Disc], p: &Vector3<f64>, yaw: f64) -> Box<LidarScan> {
        let spec = LidarSpec::default();
        let mut s = Box::<LidarScan>::default();
        s.beams = spec.beams;
        s.max_range = spec.max_range as f32;
        let fov = spec.fov_deg.to_radians();
        for sc in 0..2 {
            let (sign, facing) = if sc == 0 { (1.0, 0.0) } else { (-1.0, PI) };
            let o = p.xy() + sign * spec.offset * Vector2::new(yaw.cos(), yaw.sin());
            let first = yaw + facing - fov / 2.0;
            for k in 0..spec.beams as usize {
                let a = first + k as f64 * fov / spec.beams as f64;
                let d = Vector2::new(a.cos(), a.sin());
                let hit = blocks
                    .iter()
                    .filter_map(|b| b.cast(&o, &d))
                    .chain(discs.iter().filter_map(|c| c.cast(&o, &d)))
                    .fold(f64::INFINITY, f64::min);
                s.ranges[sc][k] = hit.min(spec.max_range) as f32;
            }
        }
        s
    }

    #[test]
    fn a_gap_is_measured_within_one_beam_spacing_at_any_heading() {
        let m = Mount::new(&LidarSpec::default());
        let spacing = LidarSpec::default().fov_deg.to_radians() / 684.0;
        for width in [0.40, 0.45, 0.7, 1.0, 2.0, 3.0] {
            for yaw_deg in [-40.0f64, -15.0, 0.0, 25.0, 45.0] {
                let yaw = yaw_deg.to_radians();
                let blocks = gap(width, yaw);
                let axis = Vector2::new(yaw.cos(), yaw.sin());
                let across = Vector2::new(-axis.y, axis.x);
                for offset in [-0.4, 0.0, 0.3] {
                    for distance in [0.8, 1.5, 2.5] {
                        // Off the centre line, flying for a goal on the axis
                        // beyond the gap, nose not along the path.
                        let at = -axis * distance + across * offset * width;
                        let heading = axis * 4.0 - at;
                        let p = Vector3::new(at.x, at.y, 2.0);
                        let body_yaw = yaw + 0.3;
                        let scan = synthetic(&blocks, &p, body_yaw);
                        let pts = m.returns(&scan, &p, body_yaw);
                        let o = opening(&pts, &at, &heading, 4.0).unwrap();
                        let w = o.width().unwrap();
                        // The range it is measured at: to the farther of the
                        // two points it is measured between (from the
                        // scanner, up to its offset farther than the body).
                        let Opening::Gap { left, right } = o else {
                            panic!("one side only: {o:?}")
                        };
                        let range = (left - at).norm().max((right - at).norm())
                            + LidarSpec::default().offset;
                        let error = (w - width).abs();
                        assert!(
                            error <= spacing * range,
                            "width {width}, yaw {yaw_deg}°, offset {offset}, {distance} m out: \
                             measured {w:.4}, one beam is {:.4} m there",
                            spacing * range
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn through_a_gap_is_its_middle_along_its_axis() {
        let o = Opening::Gap {
            left: Vector2::new(1.0, 1.0),
            right: Vector2::new(1.0, -0.5),
        };
        let t = o.through(&Vector2::new(1.0, 0.3), 1.0).unwrap();
        assert!((t - Vector2::new(2.0, 0.25)).norm() < 1e-12, "{t}");
        assert!(
            Opening::OneSide { lateral: 1.0 }
                .through(&Vector2::x(), 1.0)
                .is_none()
        );
    }

    /// A vehicle's body 0.15 m in radius, `off` m left of the path line,
    /// `ahead` m out, seen by a leader flying along x from the origin.
    fn body_on_the_path(off: f64, ahead: f64, blocks: &[Block]) -> Option<Opening> {
        let m = Mount::new(&LidarSpec::default());
        let p = Vector3::new(0.0, 0.0, 2.0);
        let body = Disc {
            centre: Vector2::new(ahead, off),
            radius: 0.15,
        };
        let pts = m.returns(&scene_scan(blocks, &[body], &p, 0.0), &p, 0.0);
        opening(&pts, &p.xy(), &Vector2::x(), 4.0)
    }

    #[test]
    fn a_body_across_the_path_line_is_no_gap() {
        for ahead in [0.6, 1.2, 2.5, 3.8] {
            for off in [-0.12, -0.05, 0.0, 0.03, 0.1] {
                let o = body_on_the_path(off, ahead, &[]);
                let Some(Opening::Across { ahead: seen }) = o else {
                    panic!("{ahead} m out, {off} m off: {o:?}");
                };
                assert!((ahead - 0.151..ahead).contains(&seen), "{seen}");
                assert_eq!(o.unwrap().width(), None);
            }
        }
    }

    #[test]
    fn returns_cluster_into_one_label_per_body() {
        let m = Mount::new(&LidarSpec::default());
        let p = Vector3::new(0.0, 0.0, 2.0);
        let discs = [0.0, 1.0, -1.2].map(|y| Disc {
            centre: Vector2::new(2.0, y),
            radius: 0.15,
        });
        let pts = m.returns(&scene_scan(&[], &discs, &p, 0.0), &p, 0.0);
        let labels = bodies(&pts);
        for (q, l) in pts.iter().zip(&labels) {
            let nearest = discs
                .iter()
                .position(|d| ((q - d.centre).norm() - d.radius).abs() < 1e-6)
                .unwrap();
            let first = pts.iter().position(|r| {
                ((r - discs[nearest].centre).norm() - discs[nearest].radius).abs() < 1e-6
            });
            assert_eq!(*l, labels[first.unwrap()], "{q}");
        }
        let distinct: std::collections::BTreeSet<_> = labels.iter().collect();
        assert_eq!(distinct.len(), 3);
    }

    #[test]
    fn a_body_in_a_gap_leaves_the_room_beside_it() {
        // A 2 m gap (jaws at y = ±1, 1 m out to 3 m out) with a vehicle in
        // it on the path line: the opening is between a jaw and the body,
        // never two returns of the body.
        let blocks = gap(2.0, 0.0).map(|mut b| {
            b.centre.x += 1.0;
            b
        });
        let o = body_on_the_path(0.02, 2.0, &blocks).unwrap();
        let w = o.width().unwrap();
        assert!((0.8..1.2).contains(&w), "{o:?}");
    }
}
