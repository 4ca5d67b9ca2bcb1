//! Chokepoint evidence from the agent's own LiDAR (thesis 4.2, listing A.3):
//! returns that no known vehicle and no goal marker explain are obstacles.

use nalgebra::{Vector2, Vector3};
use shared::msg::LidarScan;
use shared::scenario::LidarSpec;
use std::f64::consts::PI;

/// The agent's own LiDAR mounting, from its configuration.
#[derive(Debug, Clone)]
pub struct Mount {
    fov: f64,
    offset: f64,
}

impl Mount {
    pub fn new(spec: &LidarSpec) -> Self {
        Self {
            fov: spec.fov_deg.to_radians(),
            offset: spec.offset,
        }
    }

    /// Every return (< max range) of `scan` as a world point (x, y), taken
    /// from a body at `p` with yaw `yaw`; same geometry as the world's.
    pub fn returns(&self, scan: &LidarScan, p: &Vector3<f64>, yaw: f64) -> Vec<Vector2<f64>> {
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
pub fn unexplained(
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

/// Width of the free corridor along `heading` from `origin`, from obstacle
/// points up to `lookahead` ahead (beyond the thesis: the formation is chosen from the
/// measured gap): the nearest point left of the path line plus the nearest
/// right of it. `None`: nothing ahead. One side only: that side's distance
/// counts twice (the corridor is at most symmetric about the path).
pub fn corridor_width(
    points: &[Vector2<f64>],
    origin: &Vector2<f64>,
    heading: &Vector2<f64>,
    lookahead: f64,
) -> Option<f64> {
    let h = heading.try_normalize(1e-12)?;
    let left_normal = Vector2::new(-h.y, h.x);
    let (mut left, mut right) = (f64::INFINITY, f64::INFINITY);
    for q in points {
        let d = q - origin;
        let along = d.dot(&h);
        if along <= 0.0 || along > lookahead {
            continue;
        }
        let lateral = d.dot(&left_normal);
        if lateral >= 0.0 {
            left = left.min(lateral);
        } else {
            right = right.min(-lateral);
        }
    }
    match (left.is_finite(), right.is_finite()) {
        (true, true) => Some(left + right),
        (true, false) => Some(2.0 * left),
        (false, true) => Some(2.0 * right),
        (false, false) => None,
    }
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
        let w = corridor_width(&pts, &Vector2::new(-1.0, -0.15), &Vector2::x(), 4.0).unwrap();
        assert!((w - 1.0).abs() < 1e-9, "{w}");
        // Behind us or beyond the look-ahead does not count.
        assert!(corridor_width(&pts, &Vector2::new(3.0, -0.15), &Vector2::x(), 4.0).is_none());
        assert!(corridor_width(&pts, &Vector2::new(-3.0, -0.15), &Vector2::x(), 4.0).is_none());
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
}
