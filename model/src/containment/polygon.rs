//! The leader polygon (thesis §5.2, listing B.4): which leader sits at
//! which vertex, in the swarm's local frame with V at the origin; and on it
//! the swarm's heading, the scaling vector and the displacement constraints
//! δ_ij (listing B.4 `displacement_change`).
//!
//! `x` is forward along the heading h, `y` left (h rotated +90° about z).
//! Vertices run counter-clockwise seen from above, starting at the
//! front-right leader (attribute M+1) then the front-left one (M+2), so the
//! first edge is the front edge and V lies ahead of it.
//!
//! Scaling (eq. 5.7, `δ̂_ij = s ⊙ δ_ij`): it multiplies the *local* longitudinal
//! and lateral components of `c_i − c_j` (c = local vertex) by
//! `s.longitudinal` and `s.lateral`, and only then rotates into the world by
//! h. So s shrinks the swarm across its path whatever the heading, where the
//! listing's world-frame `Scaling_vector.*Delta_i_j` only does so for axis
//! headings.

use nalgebra::{Unit, Vector2, Vector3};
use thiserror::Error;

use super::attribute::{Attribute, LeaderIndex, Post, Roster};

/// One polygon vertex: which leader sits there, at what local position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Slot {
    pub leader: LeaderIndex,
    /// Local (forward, left) position relative to V, metres.
    pub at: Vector2<f64>,
}

#[derive(Debug, Error, PartialEq)]
pub enum PolygonError {
    #[error("{0} vertices: the leader polygon needs at least 3")]
    TooFew(usize),
    #[error("vertex {slot}: coordinates must be finite")]
    NotFinite { slot: usize },
    #[error(
        "vertices must start with the front-right then the front-left leader (leader indices 0, 1)"
    )]
    FrontOrder,
    #[error("vertex {slot}: leader index {leader} is repeated or not below {count}")]
    NotPermutation {
        slot: usize,
        leader: u16,
        count: usize,
    },
    #[error("vertex {slot}: the polygon must be strictly convex, counter-clockwise from above")]
    NotConvex { slot: usize },
    #[error("V (the local origin) must lie strictly ahead of the front edge")]
    VirtualNotAhead,
    #[error("{what} must be finite and > 0, got {value}")]
    BadDimension { what: &'static str, value: f64 },
}

/// A validated, strictly convex leader polygon (see the module docs).
#[derive(Clone, Debug, PartialEq)]
pub struct Polygon {
    slots: Vec<Slot>,
}

fn cross(a: &Vector2<f64>, b: &Vector2<f64>) -> f64 {
    a.x * b.y - a.y * b.x
}

fn positive(what: &'static str, value: f64) -> Result<f64, PolygonError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(PolygonError::BadDimension { what, value })
    }
}

impl Polygon {
    pub fn new(slots: Vec<Slot>) -> Result<Self, PolygonError> {
        let n = slots.len();
        if n < 3 {
            return Err(PolygonError::TooFew(n));
        }
        if let Some(slot) = slots
            .iter()
            .position(|s| !s.at.iter().all(|c| c.is_finite()))
        {
            return Err(PolygonError::NotFinite { slot });
        }
        check_permutation(&slots)?;
        check_convex(&slots)?;
        let (fr, fl) = (slots[0].at, slots[1].at);
        if cross(&(fl - fr), &(-fr)) >= -1e-9 {
            return Err(PolygonError::VirtualNotAhead);
        }
        Ok(Self { slots })
    }

    /// Listing B.4: L5 front-right, L6 front-left `y1` apart, L7/L8 `x1`
    /// behind them, V `x2` ahead of the front edge's midpoint (so
    /// `y2 = y1 / 2`). Thesis values: `thesis_rectangle(2.0, 3.0, 0.8)`.
    pub fn thesis_rectangle(x1: f64, y1: f64, x2: f64) -> Result<Self, PolygonError> {
        let (x1, y1, x2) = (
            positive("x1", x1)?,
            positive("y1", y1)?,
            positive("x2", x2)?,
        );
        let y2 = y1 / 2.0;
        let slot = |leader, x, y| Slot {
            leader: LeaderIndex(leader),
            at: Vector2::new(x, y),
        };
        Self::new(vec![
            slot(0, -x2, -y2),      // L5 front-right
            slot(1, -x2, y2),       // L6 front-left
            slot(3, -x2 - x1, y2),  // L8 rear-left
            slot(2, -x2 - x1, -y2), // L7 rear-right (behind L5)
        ])
    }

    /// The thesis's default rectangle (x1 = 2.0, y1 = 3.0, x2 = 0.8 m).
    pub fn thesis() -> Self {
        Self::thesis_rectangle(2.0, 3.0, 0.8).expect("thesis rectangle is valid")
    }

    /// A regular n-gon with a flat front edge, V `lead` metres ahead of the
    /// front edge's midpoint; leader index k at the k-th vertex counter-clockwise.
    pub fn regular(sides: usize, circumradius: f64, lead: f64) -> Result<Self, PolygonError> {
        if sides < 3 {
            return Err(PolygonError::TooFew(sides));
        }
        let (r, lead) = (
            positive("circumradius", circumradius)?,
            positive("lead", lead)?,
        );
        let half = std::f64::consts::PI / sides as f64;
        let centre = Vector2::new(-lead - r * half.cos(), 0.0);
        let slots = (0..sides)
            .map(|k| {
                let angle = -half + 2.0 * half * k as f64;
                let at = centre + r * Vector2::new(angle.cos(), angle.sin());
                Slot {
                    leader: LeaderIndex(k as u16),
                    at,
                }
            })
            .collect();
        Self::new(slots)
    }

    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// Never true: a polygon has at least 3 vertices.
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// Counter-clockwise, from the front-right leader.
    pub fn slots(&self) -> &[Slot] {
        &self.slots
    }

    /// Position of `leader` in the counter-clockwise order.
    pub fn slot_of(&self, leader: LeaderIndex) -> Option<usize> {
        self.slots.iter().position(|s| s.leader == leader)
    }

    /// Local vertex of `leader`.
    pub fn vertex(&self, leader: LeaderIndex) -> Option<Vector2<f64>> {
        self.slot_of(leader).map(|k| self.slots[k].at)
    }

    /// (rightmost, leftmost) local lateral coordinate of the leaders.
    pub fn lateral_range(&self) -> (f64, f64) {
        let ys = self.slots.iter().map(|s| s.at.y);
        let lo = ys.clone().fold(f64::INFINITY, f64::min);
        (lo, ys.fold(f64::NEG_INFINITY, f64::max))
    }

    /// The local forward coordinate of the front edge (the nearer-to-V of
    /// the front pair): obstacles behind it are beside or behind the swarm.
    pub fn front_forward(&self) -> f64 {
        self.slots[0].at.x.max(self.slots[1].at.x)
    }

    /// Local position of an attribute with a vertex: V at the origin, a
    /// leader at its vertex, a follower (or unknown number) none.
    pub fn local(&self, roster: Roster, a: Attribute) -> Option<Vector2<f64>> {
        match roster.post(a)? {
            Post::Virtual => Some(Vector2::zeros()),
            Post::Leader(li) => self.vertex(li),
            Post::Follower => None,
        }
    }
}

fn check_permutation(slots: &[Slot]) -> Result<(), PolygonError> {
    if slots[0].leader != LeaderIndex::FRONT_RIGHT || slots[1].leader != LeaderIndex::FRONT_LEFT {
        return Err(PolygonError::FrontOrder);
    }
    let count = slots.len();
    let mut seen = vec![false; count];
    for (slot, s) in slots.iter().enumerate() {
        let k = s.leader.get();
        if k >= count || std::mem::replace(&mut seen[k], true) {
            return Err(PolygonError::NotPermutation {
                slot,
                leader: s.leader.0,
                count,
            });
        }
    }
    Ok(())
}

/// Every turn strictly left and the turns add up to one revolution: a
/// simple, strictly convex, counter-clockwise polygon.
fn check_convex(slots: &[Slot]) -> Result<(), PolygonError> {
    let n = slots.len();
    let mut total_turn = 0.0;
    for k in 0..n {
        let (a, b, c) = (slots[k].at, slots[(k + 1) % n].at, slots[(k + 2) % n].at);
        let (ab, bc) = (b - a, c - b);
        if cross(&ab, &bc) <= 1e-9 * ab.norm() * bc.norm() {
            return Err(PolygonError::NotConvex { slot: (k + 1) % n });
        }
        total_turn += cross(&ab, &bc).atan2(ab.dot(&bc));
    }
    if (total_turn - std::f64::consts::TAU).abs() > 1e-6 {
        return Err(PolygonError::NotConvex { slot: 0 });
    }
    Ok(())
}

/// A horizontal unit heading h (the swarm's forward direction).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Heading(Unit<Vector2<f64>>);

impl Heading {
    /// `None` for a zero or non-finite vector.
    pub fn new(v: Vector2<f64>) -> Option<Self> {
        let ok = v.iter().all(|c| c.is_finite()) && v.norm() > 1e-12;
        ok.then(|| Unit::try_new(v, 0.0)).flatten().map(Self)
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

    #[test]
    fn regular_hexagon_is_valid_with_flat_front() {
        let p = Polygon::regular(6, 1.5, 0.8).unwrap();
        assert_eq!(p.len(), 6);
        let (fr, fl) = (p.slots()[0].at, p.slots()[1].at);
        assert!((fr.x - fl.x).abs() < 1e-12 && (fr.x + 0.8).abs() < 1e-12);
        assert!((fl.y - 0.75).abs() < 1e-12 && (fr.y + 0.75).abs() < 1e-12);
    }

    #[test]
    fn thesis_rectangle_vertices() {
        let p = Polygon::thesis();
        let at: Vec<(f64, f64)> = p.slots().iter().map(|s| (s.at.x, s.at.y)).collect();
        assert_eq!(
            at,
            vec![(-0.8, -1.5), (-0.8, 1.5), (-2.8, 1.5), (-2.8, -1.5)]
        );
        assert_eq!(p.lateral_range(), (-1.5, 1.5));
        assert_eq!(p.front_forward(), -0.8);
    }

    fn slot(k: u16, x: f64, y: f64) -> Slot {
        Slot {
            leader: LeaderIndex(k),
            at: Vector2::new(x, y),
        }
    }

    #[test]
    fn rejects_bad_polygons() {
        let cw = vec![
            slot(0, -1.0, -1.0),
            slot(1, -3.0, -1.0),
            slot(2, -3.0, 1.0),
            slot(3, -1.0, 1.0),
        ];
        assert!(matches!(
            Polygon::new(cw),
            Err(PolygonError::NotConvex { .. })
        ));
        let behind = vec![slot(0, 1.0, -1.0), slot(1, 1.0, 1.0), slot(2, -1.0, 0.0)];
        assert_eq!(Polygon::new(behind), Err(PolygonError::VirtualNotAhead));
        let order = vec![slot(1, -1.0, -1.0), slot(0, -1.0, 1.0), slot(2, -3.0, 0.0)];
        assert_eq!(Polygon::new(order), Err(PolygonError::FrontOrder));
        let repeat = vec![slot(0, -1.0, -1.0), slot(1, -1.0, 1.0), slot(1, -3.0, 0.0)];
        assert!(matches!(
            Polygon::new(repeat),
            Err(PolygonError::NotPermutation { slot: 2, .. })
        ));
        let flat = vec![slot(0, -1.0, -1.0), slot(1, -1.0, 1.0), slot(2, -1.0, 2.0)];
        assert!(matches!(
            Polygon::new(flat),
            Err(PolygonError::NotConvex { .. })
        ));
        assert_eq!(Polygon::new(vec![]), Err(PolygonError::TooFew(0)));
        assert!(Polygon::thesis_rectangle(2.0, -3.0, 0.8).is_err());
    }
}

#[cfg(test)]
mod constraint_tests {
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
