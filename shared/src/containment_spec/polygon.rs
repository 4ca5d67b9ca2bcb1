//! The leader polygon (thesis §5.2, listing B.4): which leader sits at
//! which vertex, in the swarm's local frame with V at the origin.
//!
//! `x` is forward along the heading h, `y` left (h rotated +90° about z).
//! Vertices run counter-clockwise seen from above, starting at the
//! front-right leader (attribute M+1) then the front-left one (M+2), so the
//! first edge is the front edge and V lies ahead of it. The heading, the
//! scaling vector and the displacement constraints δ_ij built on it live
//! with the control laws (`agent::containment::polygon`).

use nalgebra::Vector2;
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
