//! The swarm's heading, the scaling vector and the displacement
//! constraints δ_ij on the leader polygon (thesis §5.2, listing B.4
//! `displacement_change`). The polygon itself, with its validation, is
//! [`shared::containment_spec::polygon`].
//!
//! Scaling (eq. 5.7, `δ̂_ij = s ⊙ δ_ij`): it multiplies the *local* longitudinal
//! and lateral components of `c_i − c_j` (c = local vertex) by
//! `s.longitudinal` and `s.lateral`, and only then rotates into the world by
//! h. So s shrinks the swarm across its path whatever the heading, where the
//! listing's world-frame `Scaling_vector.*Delta_i_j` only does so for axis
//! headings.

use nalgebra::{Unit, Vector2, Vector3};

use super::attribute::{Attribute, Roster};
pub use shared::containment_spec::polygon::{Polygon, PolygonError, Slot};

/// A horizontal unit heading h (the swarm's forward direction).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading(Unit<Vector2<f64>>);

impl Heading {
    /// `None` for a zero or non-finite vector.
    pub fn new(v: Vector2<f64>) -> Option<Self> {
        let ok = v.iter().all(|c| c.is_finite()) && v.norm() > 1e-12;
        ok.then(|| Self(Unit::new_normalize(v)))
    }

    pub fn from_angle(rad: f64) -> Self {
        Self(Unit::new_unchecked(Vector2::new(rad.cos(), rad.sin())))
    }

    /// h = unit(to − from) in the xy-plane (listing B.4 `VL_dir`).
    pub fn towards(from: &Vector3<f64>, to: &Vector3<f64>) -> Option<Self> {
        Self::new((to - from).xy())
    }

    pub fn forward(&self) -> Vector2<f64> {
        self.0.into_inner()
    }

    /// h rotated +90° about z.
    pub fn left(&self) -> Vector2<f64> {
        let f = self.forward();
        Vector2::new(-f.y, f.x)
    }

    pub fn angle(&self) -> f64 {
        self.0.y.atan2(self.0.x)
    }

    /// Local (forward, left) to world xy.
    pub fn to_world(&self, local: &Vector2<f64>) -> Vector2<f64> {
        self.forward() * local.x + self.left() * local.y
    }

    /// World xy to local (forward, left).
    pub fn to_local(&self, world: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(world.dot(&self.forward()), world.dot(&self.left()))
    }
}

/// The scaling vector s of eq. 5.7, in local components.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScaleVector {
    pub longitudinal: f64,
    pub lateral: f64,
}

impl ScaleVector {
    pub const ONE: Self = Self {
        longitudinal: 1.0,
        lateral: 1.0,
    };

    pub fn lateral(lateral: f64) -> Self {
        Self {
            longitudinal: 1.0,
            lateral,
        }
    }

    /// s ⊙ c on local components (eq. 5.7).
    pub fn apply(&self, local: &Vector2<f64>) -> Vector2<f64> {
        Vector2::new(self.longitudinal * local.x, self.lateral * local.y)
    }

    /// Component-wise product (a chokepoint shrink combined with a gain).
    pub fn then(&self, other: &Self) -> Self {
        Self {
            longitudinal: self.longitudinal * other.longitudinal,
            lateral: self.lateral * other.lateral,
        }
    }
}

/// δ_ij for one heading and scale: the desired position of i seen from j.
#[derive(Clone, Copy, Debug)]
pub struct Constraints<'p> {
    polygon: &'p Polygon,
    roster: Roster,
    heading: Heading,
    scale: ScaleVector,
}

impl<'p> Constraints<'p> {
    /// `scale` is the geometry in force (e.g. a chokepoint shrink).
    pub fn new(polygon: &'p Polygon, roster: Roster, heading: Heading, scale: ScaleVector) -> Self {
        Self {
            polygon,
            roster,
            heading,
            scale,
        }
    }

    pub fn heading(&self) -> Heading {
        self.heading
    }

    pub fn scale(&self) -> ScaleVector {
        self.scale
    }

    pub fn polygon(&self) -> &'p Polygon {
        self.polygon
    }

    pub fn roster(&self) -> Roster {
        self.roster
    }

    /// δ_ij (eq. 5.3, rotated with V's heading as listing B.4 does), `None` unless
    /// both are leaders or V.
    pub fn delta(&self, i: Attribute, j: Attribute) -> Option<Vector3<f64>> {
        self.delta_scaled(i, j, &ScaleVector::ONE)
    }

    /// `δ̂_ij = s ⊙ δ_ij` (eq. 5.7) with a further gain `s` on top of the geometry.
    pub fn delta_scaled(
        &self,
        i: Attribute,
        j: Attribute,
        s: &ScaleVector,
    ) -> Option<Vector3<f64>> {
        // δ_ij in the local frame: i's vertex seen from j's (eq. 5.3).
        let c = self.polygon.local(self.roster, i)? - self.polygon.local(self.roster, j)?;
        // δ̂_ij = s ⊙ δ_ij on local components, then rotated by h (eq. 5.7, B.4).
        let world = self.heading.to_world(&s.apply(&self.scale.apply(&c)));
        // z: leaders fly level with V, so the same law holds height.
        Some(Vector3::new(world.x, world.y, 0.0))
    }

    /// Where leader `i` belongs when V is at `v_pos`.
    pub fn target(&self, i: Attribute, v_pos: &Vector3<f64>) -> Option<Vector3<f64>> {
        Some(v_pos + self.delta(i, self.roster.virtual_leader())?)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn attr(n: u16) -> Attribute {
        Attribute::new(n).unwrap()
    }

    fn close(a: Vector3<f64>, b: Vector3<f64>) -> bool {
        (a - b).norm() < 1e-12
    }

    #[test]
    fn thesis_rectangle_matches_listing_b4() {
        let p = Polygon::thesis();
        let c = Constraints::new(
            &p,
            Roster::THESIS,
            Heading::from_angle(0.0),
            ScaleVector::ONE,
        );
        let d = |i, j| c.delta(attr(i), attr(j)).unwrap();
        // Delta_i_j(:,2,1) = y1 * rot90 * h: L6 seen from L5 is 3 m left.
        assert!(close(d(6, 5), Vector3::new(0.0, 3.0, 0.0)));
        // Delta_i_j(:,3,1) = x1 * rot180 * h: L7 is 2 m behind L5.
        assert!(close(d(7, 5), Vector3::new(-2.0, 0.0, 0.0)));
        // Delta_i_j(:,5,1): V is x2 ahead, y2 left of L5.
        assert!(close(d(9, 5), Vector3::new(0.8, 1.5, 0.0)));
        assert!(close(d(8, 6), Vector3::new(-2.0, 0.0, 0.0)));
        assert!(close(d(5, 9), Vector3::new(-0.8, -1.5, 0.0)));
        assert_eq!(c.delta(attr(1), attr(5)), None);
    }

    #[test]
    fn delta_rotates_with_heading() {
        let p = Polygon::thesis();
        let h = Heading::from_angle(std::f64::consts::FRAC_PI_2);
        let c = Constraints::new(&p, Roster::THESIS, h, ScaleVector::ONE);
        // Heading +y: left is −x.
        assert!(close(
            c.delta(attr(6), attr(5)).unwrap(),
            Vector3::new(-3.0, 0.0, 0.0)
        ));
    }

    #[test]
    fn lateral_scale_acts_in_local_frame() {
        let p = Polygon::thesis();
        let h = Heading::from_angle(std::f64::consts::FRAC_PI_4);
        let c = Constraints::new(&p, Roster::THESIS, h, ScaleVector::lateral(0.5));
        let local = h.to_local(&c.delta(attr(9), attr(5)).unwrap().xy());
        // y2 = 1.5 shrinks to 0.75 across the path, x2 stays 0.8 along it.
        assert!((local - Vector2::new(0.8, 0.75)).norm() < 1e-12);
    }

    #[test]
    fn heading_round_trip() {
        let h = Heading::from_angle(1.0);
        let v = Vector2::new(0.3, -2.0);
        assert!((h.to_local(&h.to_world(&v)) - v).norm() < 1e-12);
        assert_eq!(Heading::new(Vector2::zeros()), None);
    }
}
