//! The gaps a scenario flies through: between two obstacles whose
//! footprints (boxes seen from above, with their yaw) leave a passage that
//! the path to the goals crosses. A derived containment topology is laid out
//! for the narrowest of them (`containment::spec::derive`).

use nalgebra::Vector2;

use super::{ObstacleSpec, Scenario};

/// The four corners of `o` seen from above, counter-clockwise.
fn footprint(o: &ObstacleSpec) -> [Vector2<f64>; 4] {
    let [cx, cy, _] = o.center();
    let [hx, hy, _] = o.half_extents();
    let (s, c) = o.yaw_deg.to_radians().sin_cos();
    [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
        .map(|(x, y)| Vector2::new(cx + c * x - s * y, cy + s * x + c * y))
}

/// The point of segment `a`-`b` nearest `p`.
fn nearest_on(p: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> Vector2<f64> {
    let e = b - a;
    let t = ((p - a).dot(&e) / e.norm_squared()).clamp(0.0, 1.0);
    a + t * e
}

/// The closest pair of points of two disjoint convex footprints: between
/// two convex polygons it joins a vertex of one to an edge of the other.
fn closest_pair(a: &[Vector2<f64>; 4], b: &[Vector2<f64>; 4]) -> (Vector2<f64>, Vector2<f64>) {
    let mut best = (a[0], b[0]);
    let mut consider = |p: Vector2<f64>, q: Vector2<f64>| {
        if (p - q).norm() < (best.0 - best.1).norm() - 1e-12 {
            best = (p, q);
        }
    };
    for k in 0..4 {
        let (b0, b1) = (b[k], b[(k + 1) % 4]);
        let (a0, a1) = (a[k], a[(k + 1) % 4]);
        for p in a {
            consider(*p, nearest_on(p, &b0, &b1));
        }
        for q in b {
            consider(nearest_on(q, &a0, &a1), *q);
        }
    }
    best
}

/// Whether segments `p`-`q` and `a`-`b` cross (touching counts).
fn crosses(p: &Vector2<f64>, q: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> bool {
    let side = |o: &Vector2<f64>, u: &Vector2<f64>, v: &Vector2<f64>| (u - o).perp(&(v - o));
    let (d1, d2) = (side(a, b, p), side(a, b, q));
    let (d3, d4) = (side(p, q, a), side(p, q, b));
    d1 * d2 <= 0.0 && d3 * d4 <= 0.0
}

impl Scenario {
    /// Where the path to the goals starts: V's start if the containment
    /// table gives it, else the vehicles' mean position.
    fn path_start(&self) -> [f64; 3] {
        if let Some(v) = self.containment.as_ref().and_then(|c| c.virtual_start) {
            return v;
        }
        let n = self.vehicles.len().max(1) as f64;
        std::array::from_fn(|i| {
            self.vehicles
                .iter()
                .map(|v| v.get_ref().position[i])
                .sum::<f64>()
                / n
        })
    }

    /// The narrowest gap between two obstacles (reaching the flight height)
    /// that the straight legs from the start through the goals cross, m;
    /// `None` if the path crosses none. Overlapping or touching boxes are a
    /// wall, not a gap.
    pub fn narrowest_gap_m(&self) -> Option<f64> {
        let mut path = vec![self.path_start()];
        path.extend_from_slice(self.goal_list());
        let low = path.iter().map(|p| p[2]).fold(f64::INFINITY, f64::min);
        let high = path.iter().map(|p| p[2]).fold(f64::NEG_INFINITY, f64::max);
        let boxes: Vec<[Vector2<f64>; 4]> = self
            .obstacles
            .iter()
            .map(|o| o.get_ref())
            .filter(|o| o.min[2] <= high && o.max[2] >= low)
            .map(footprint)
            .collect();
        let legs: Vec<(Vector2<f64>, Vector2<f64>)> = path
            .windows(2)
            .map(|w| {
                (
                    Vector2::new(w[0][0], w[0][1]),
                    Vector2::new(w[1][0], w[1][1]),
                )
            })
            .collect();
        let mut narrowest: Option<f64> = None;
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                let (p, q) = closest_pair(a, b);
                let width = (p - q).norm();
                if width > 1e-9 && legs.iter().any(|(s, e)| crosses(s, e, &p, &q)) {
                    narrowest = Some(narrowest.map_or(width, |w: f64| w.min(width)));
                }
            }
        }
        narrowest
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = r#"
        name = "gaps"
        method = "los"
        dt = 0.1
        speed = 0.5
        goals = [[10.0, 0.0, 2.5]]
        [[formations]]
        name = "spread"
        slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]
        [[vehicles]]
        position = [-2.0, 0.0, 2.5]
        [[vehicles]]
        position = [-3.0, 0.0, 2.5]
    "#;

    fn with_boxes(boxes: &str) -> Scenario {
        Scenario::parse(&format!("{BASE}{boxes}"), "gaps.toml").unwrap()
    }

    /// Two boxes x in [2, 4] either side of a `w` m gap, turned by `yaw`.
    fn pair(w: f64, yaw: f64) -> String {
        let h = w / 2.0;
        format!(
            "[[obstacles]]\nmin = [2.0, {h}, 0.0]\nmax = [4.0, {}, 4.0]\nyaw_deg = {yaw}\n\
             [[obstacles]]\nmin = [2.0, {}, 0.0]\nmax = [4.0, {}, 4.0]\nyaw_deg = {yaw}\n",
            h + 3.0,
            -h - 3.0,
            -h
        )
    }

    #[test]
    fn the_gap_the_path_crosses_is_measured_between_the_faces() {
        let w = with_boxes(&pair(1.6, 0.0)).narrowest_gap_m().unwrap();
        assert!((w - 1.6).abs() < 1e-9, "{w}");
    }

    #[test]
    fn yawed_boxes_leave_a_narrower_gap() {
        // Each box turns about its own centre, 4.6 m from the other's: the
        // inner faces stay parallel, 4.6 cos 10° - 2 x 1.5 m apart.
        let w = with_boxes(&pair(1.6, 10.0)).narrowest_gap_m().unwrap();
        let faces = 4.6 * 10f64.to_radians().cos() - 3.0;
        assert!((w - faces).abs() < 1e-9, "{w} vs {faces}");
    }

    #[test]
    fn boxes_beside_the_path_or_above_it_are_no_gap() {
        let beside = "[[obstacles]]\nmin = [2.0, 3.0, 0.0]\nmax = [4.0, 4.0, 4.0]\n\
                      [[obstacles]]\nmin = [2.0, 5.0, 0.0]\nmax = [4.0, 6.0, 4.0]\n";
        assert_eq!(with_boxes(beside).narrowest_gap_m(), None);
        let above = pair(1.6, 0.0).replace("min = [2.0, 0.8, 0.0]", "min = [2.0, 0.8, 3.0]");
        assert_eq!(with_boxes(&above).narrowest_gap_m(), None);
        assert_eq!(with_boxes("").narrowest_gap_m(), None);
    }
}
