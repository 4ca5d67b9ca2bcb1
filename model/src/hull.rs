//! The one 2-D convex hull of the workspace, with a strict point-in-hull
//! test: containment's completeness check (listing B.3 uses MATLAB's
//! `alphaShape`/`inShape`; containment is about the convex hull), the
//! top-view plot's outlines and the tests' containment margins.

use nalgebra::Vector2;
use thiserror::Error;

/// Distances within this of a hull edge count as "on" the edge (metres).
pub const ON_EDGE_TOLERANCE_M: f64 = 1e-9;

#[derive(Debug, Error, PartialEq, Eq)]
pub enum HullError {
    #[error("the points span no area (fewer than 3 that are not collinear)")]
    Degenerate,
    #[error("a point has a non-finite coordinate")]
    NotFinite,
}

/// A convex hull with positive area: vertices counter-clockwise, no three
/// collinear.
#[derive(Clone, Debug, PartialEq)]
pub struct ConvexHull {
    vertices: Vec<Vector2<f64>>,
}

fn cross(o: &Vector2<f64>, a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    (a.x - o.x) * (b.y - o.y) - (a.y - o.y) * (b.x - o.x)
}

impl ConvexHull {
    /// Andrew's monotone chain, O(n log n).
    pub fn new(points: &[Vector2<f64>]) -> Result<Self, HullError> {
        if points.iter().any(|p| !(p.x.is_finite() && p.y.is_finite())) {
            return Err(HullError::NotFinite);
        }
        let mut sorted = points.to_vec();
        sorted.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
        sorted.dedup();
        let mut lower = half_hull(sorted.iter());
        let mut upper = half_hull(sorted.iter().rev());
        lower.pop();
        upper.pop();
        lower.append(&mut upper);
        if lower.len() < 3 {
            return Err(HullError::Degenerate);
        }
        Ok(Self { vertices: lower })
    }

    pub fn vertices(&self) -> &[Vector2<f64>] {
        &self.vertices
    }

    /// True only for points inside by more than [`ON_EDGE_TOLERANCE_M`]:
    /// a follower on the hull's boundary is not contained (listing B.3).
    pub fn strictly_contains(&self, p: &Vector2<f64>) -> bool {
        self.signed_clearance(p) > ON_EDGE_TOLERANCE_M
    }

    /// Distance from `p` to the nearest edge line, positive inside.
    pub fn signed_clearance(&self, p: &Vector2<f64>) -> f64 {
        let n = self.vertices.len();
        (0..n)
            .map(|k| {
                let (a, b) = (&self.vertices[k], &self.vertices[(k + 1) % n]);
                cross(a, b, p) / (b - a).norm()
            })
            .fold(f64::INFINITY, f64::min)
    }
}

/// One chain of the monotone-chain algorithm: keeps only left turns.
fn half_hull<'a>(points: impl Iterator<Item = &'a Vector2<f64>>) -> Vec<Vector2<f64>> {
    let mut chain: Vec<Vector2<f64>> = Vec::new();
    for p in points {
        while chain.len() >= 2 && cross(&chain[chain.len() - 2], &chain[chain.len() - 1], p) <= 0.0
        {
            chain.pop();
        }
        chain.push(*p);
    }
    chain
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64) -> Vector2<f64> {
        Vector2::new(x, y)
    }

    fn square() -> ConvexHull {
        // Interior point and a collinear edge point are dropped.
        ConvexHull::new(&[
            v(0.0, 0.0),
            v(2.0, 0.0),
            v(2.0, 2.0),
            v(0.0, 2.0),
            v(1.0, 1.0),
            v(1.0, 0.0),
        ])
        .unwrap()
    }

    #[test]
    fn hull_drops_interior_and_collinear_points() {
        assert_eq!(square().vertices().len(), 4);
    }

    #[test]
    fn inside_point_is_contained() {
        assert!(square().strictly_contains(&v(1.0, 1.0)));
        assert!(square().strictly_contains(&v(0.01, 1.99)));
    }

    #[test]
    fn outside_point_is_not() {
        assert!(!square().strictly_contains(&v(3.0, 1.0)));
        assert!(!square().strictly_contains(&v(-0.01, 1.0)));
    }

    #[test]
    fn edge_and_vertex_are_not_strictly_inside() {
        assert!(!square().strictly_contains(&v(1.0, 0.0)));
        assert!(!square().strictly_contains(&v(2.0, 2.0)));
    }

    #[test]
    fn degenerate_inputs() {
        assert_eq!(ConvexHull::new(&[]), Err(HullError::Degenerate));
        assert_eq!(
            ConvexHull::new(&[v(1.0, 1.0); 5]),
            Err(HullError::Degenerate)
        );
        let line = [v(0.0, 0.0), v(1.0, 1.0), v(2.0, 2.0)];
        assert_eq!(ConvexHull::new(&line), Err(HullError::Degenerate));
        assert_eq!(
            ConvexHull::new(&[v(f64::NAN, 0.0)]),
            Err(HullError::NotFinite)
        );
    }

    #[test]
    fn clearance_is_distance_to_nearest_edge() {
        assert!((square().signed_clearance(&v(0.5, 1.0)) - 0.5).abs() < 1e-12);
        assert!((square().signed_clearance(&v(3.0, 1.0)) + 1.0).abs() < 1e-12);
    }
}
