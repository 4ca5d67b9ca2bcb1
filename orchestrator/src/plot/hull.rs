//! 2-D convex hull (Andrew's monotone chain).

/// Convex hull of `points`, counter-clockwise, starting at the point with the
/// smallest x (then smallest y), first point not repeated. Collinear and
/// duplicate points are dropped; non-finite points are ignored. Fewer than
/// three distinct points come back as they are (deduplicated, sorted).
pub fn convex_hull(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut pts: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|p| p.0.is_finite() && p.1.is_finite())
        .collect();
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let mut hull = Vec::with_capacity(2 * pts.len());
    half_hull(&mut hull, pts.iter());
    half_hull(&mut hull, pts.iter().rev());
    hull
}

/// Append one monotone chain; its last point starts the next chain, so it is
/// popped.
fn half_hull<'a>(hull: &mut Vec<(f64, f64)>, pts: impl Iterator<Item = &'a (f64, f64)>) {
    let floor = hull.len();
    for &p in pts {
        while hull.len() >= floor + 2 && cross(hull[hull.len() - 2], hull[hull.len() - 1], p) <= 0.0
        {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop();
}

/// z of (b − a) × (c − a): positive when a → b → c turns left.
fn cross(a: (f64, f64), b: (f64, f64), c: (f64, f64)) -> f64 {
    (b.0 - a.0) * (c.1 - a.1) - (b.1 - a.1) * (c.0 - a.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn square_with_interior_and_edge_points() {
        let pts = [
            (0.0, 0.0),
            (1.0, 0.0),
            (1.0, 1.0),
            (0.0, 1.0),
            (0.5, 0.5),
            (0.5, 0.0),
            (1.0, 1.0),
        ];
        assert_eq!(
            convex_hull(&pts),
            vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)]
        );
    }

    #[test]
    fn degenerate_inputs() {
        assert!(convex_hull(&[]).is_empty());
        assert_eq!(convex_hull(&[(1.0, 2.0), (1.0, 2.0)]), vec![(1.0, 2.0)]);
        assert_eq!(
            convex_hull(&[(2.0, 0.0), (0.0, 0.0)]),
            vec![(0.0, 0.0), (2.0, 0.0)]
        );
        let line = [(0.0, 0.0), (1.0, 1.0), (2.0, 2.0), (3.0, 3.0)];
        assert_eq!(convex_hull(&line), vec![(0.0, 0.0), (3.0, 3.0)]);
        assert_eq!(
            convex_hull(&[(f64::NAN, 0.0), (1.0, 1.0)]),
            vec![(1.0, 1.0)]
        );
    }

    #[test]
    fn triangle_is_counter_clockwise() {
        let hull = convex_hull(&[(0.0, 0.0), (0.0, 2.0), (2.0, 0.0)]);
        assert_eq!(hull, vec![(0.0, 0.0), (2.0, 0.0), (0.0, 2.0)]);
        let area: f64 = (0..hull.len())
            .map(|i| cross((0.0, 0.0), hull[i], hull[(i + 1) % hull.len()]))
            .sum();
        assert!(area > 0.0);
    }

    #[test]
    fn every_point_is_inside_or_on_the_hull() {
        let mut seed = 12345u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let pts: Vec<(f64, f64)> = (0..500)
            .map(|_| (next() * 10.0, next() * 4.0 - 2.0))
            .collect();
        let hull = convex_hull(&pts);
        assert!(hull.len() >= 3);
        for i in 0..hull.len() {
            let (a, b) = (hull[i], hull[(i + 1) % hull.len()]);
            assert!(pts.iter().all(|&p| cross(a, b, p) >= -1e-9));
            assert!(
                cross(a, b, hull[(i + 2) % hull.len()]) > 0.0,
                "strictly convex"
            );
        }
    }
}
