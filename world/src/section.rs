//! The scene as a planar scanner sees it: its cross-section at the height
//! of the scan plane. A box yawed about the vertical cuts that plane in a
//! rectangle, a sphere in a disc, and a horizontal beam is a 2-D ray — so
//! casting in the plane gives the same ranges as casting the 3-D shapes
//! (`lidar::tests` checks it against parry3d), with a fraction of the work.

use model::scenario::ObstacleSpec;
use nalgebra::{Vector2, Vector3};
use std::f64::consts::{PI, TAU};

/// A box obstacle's footprint: what of it a horizontal plane can cut.
#[derive(Debug, Clone, Copy)]
pub struct Footprint {
    centre: Vector2<f64>,
    half: Vector2<f64>,
    /// cos, sin of the box's yaw.
    rot: (f64, f64),
    /// Heights of its bottom and top face, m.
    z: (f64, f64),
}

impl Footprint {
    pub fn new(o: &ObstacleSpec) -> Self {
        let (c, h) = (o.center(), o.half_extents());
        let yaw = o.yaw_deg.to_radians();
        Self {
            centre: Vector2::new(c[0], c[1]),
            half: Vector2::new(h[0], h[1]),
            rot: (yaw.cos(), yaw.sin()),
            z: (c[2] - h[2], c[2] + h[2]),
        }
    }

    /// The rectangle this box cuts in the plane at height `z`, if any.
    pub fn at(&self, z: f64) -> Option<Shape> {
        (self.z.0..=self.z.1).contains(&z).then_some(Shape::Rect {
            centre: self.centre,
            half: self.half,
            rot: self.rot,
        })
    }
}

/// The disc a sphere of `radius` at `centre` cuts in the plane at height
/// `z`, if it reaches it.
pub(crate) fn disc(centre: &Vector3<f64>, radius: f64, z: f64) -> Option<Shape> {
    let dz = centre.z - z;
    (dz.abs() < radius).then(|| Shape::Disc {
        centre: centre.xy(),
        radius: (radius * radius - dz * dz).sqrt(),
    })
}

/// A solid shape in the scan plane.
#[derive(Debug, Clone, Copy)]
pub enum Shape {
    Disc {
        centre: Vector2<f64>,
        radius: f64,
    },
    /// A rectangle of half extents `half`, rotated by `rot` = (cos, sin).
    Rect {
        centre: Vector2<f64>,
        half: Vector2<f64>,
        rot: (f64, f64),
    },
}

/// Rotates `v` by −θ, given (cos θ, sin θ): world into a rectangle's frame.
fn unrotate(v: Vector2<f64>, (c, s): (f64, f64)) -> Vector2<f64> {
    Vector2::new(c * v.x + s * v.y, -s * v.x + c * v.y)
}

/// Wraps an angle into (−π, π].
fn wrap(a: f64) -> f64 {
    let a = a.rem_euclid(TAU);
    if a > PI { a - TAU } else { a }
}

impl Shape {
    /// Distance from `o` to the shape (0 inside).
    pub fn distance(&self, o: &Vector2<f64>) -> f64 {
        match *self {
            Shape::Disc { centre, radius } => ((o - centre).norm() - radius).max(0.0),
            Shape::Rect { centre, half, rot } => {
                let l = unrotate(o - centre, rot);
                Vector2::new((l.x.abs() - half.x).max(0.0), (l.y.abs() - half.y).max(0.0)).norm()
            }
        }
    }

    /// The interval of directions `[lo, hi]` (rad, `hi − lo < π`) in which
    /// a ray from `o`, outside the shape, can hit it.
    pub fn angular_span(&self, o: &Vector2<f64>) -> (f64, f64) {
        match *self {
            Shape::Disc { centre, radius } => {
                let to = centre - o;
                let mid = to.y.atan2(to.x);
                let half = (radius / to.norm()).min(1.0).asin();
                (mid - half, mid + half)
            }
            Shape::Rect { centre, half, rot } => {
                let to = centre - o;
                let mid = to.y.atan2(to.x);
                let (c, s) = rot;
                let (lo, hi) = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
                    .iter()
                    .map(|(sx, sy)| {
                        let (x, y) = (sx * half.x, sy * half.y);
                        let corner = to + Vector2::new(c * x - s * y, s * x + c * y);
                        wrap(corner.y.atan2(corner.x) - mid)
                    })
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), a| {
                        (lo.min(a), hi.max(a))
                    });
                (mid + lo, mid + hi)
            }
        }
    }

    /// Distance along the unit direction `d` from `o` to the shape's
    /// boundary; 0 if `o` is inside (solid shapes, as parry3d's `solid`).
    pub fn cast(&self, o: &Vector2<f64>, d: &Vector2<f64>) -> Option<f64> {
        match *self {
            Shape::Disc { centre, radius } => {
                let oc = o - centre;
                let c = oc.norm_squared() - radius * radius;
                if c <= 0.0 {
                    return Some(0.0);
                }
                let b = oc.dot(d);
                let disc = b * b - c;
                // Outside and moving away (b ≥ 0), or passing by.
                (b < 0.0 && disc >= 0.0).then(|| -b - disc.sqrt())
            }
            Shape::Rect { centre, half, rot } => {
                slab_cast(&unrotate(o - centre, rot), &unrotate(*d, rot), &half)
            }
        }
    }
}

/// Ray against the axis-aligned rectangle `[−half, half]` (slab method).
fn slab_cast(o: &Vector2<f64>, d: &Vector2<f64>, half: &Vector2<f64>) -> Option<f64> {
    let (mut near, mut far) = (f64::NEG_INFINITY, f64::INFINITY);
    for i in 0..2 {
        if d[i] == 0.0 {
            if o[i].abs() > half[i] {
                return None;
            }
            continue;
        }
        let (a, b) = ((-half[i] - o[i]) / d[i], (half[i] - o[i]) / d[i]);
        near = near.max(a.min(b));
        far = far.min(a.max(b));
    }
    if far < near.max(0.0) {
        return None;
    }
    Some(near.max(0.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit(a: f64) -> Vector2<f64> {
        Vector2::new(a.cos(), a.sin())
    }

    #[test]
    fn disc_hit_range_and_inside() {
        let s = Shape::Disc {
            centre: Vector2::new(2.0, 0.0),
            radius: 0.5,
        };
        let o = Vector2::zeros();
        assert!((s.cast(&o, &unit(0.0)).unwrap() - 1.5).abs() < 1e-12);
        assert_eq!(s.cast(&o, &unit(PI)), None);
        assert_eq!(s.cast(&Vector2::new(2.1, 0.0), &unit(1.0)), Some(0.0));
        // Tangent directions bound the span: asin(0.5 / 2).
        let (lo, hi) = s.angular_span(&o);
        assert!((hi - 0.25f64.asin()).abs() < 1e-12 && (lo + hi).abs() < 1e-12);
    }

    #[test]
    fn rotated_rectangle_is_hit_on_its_face() {
        // A 2 × 2 square at (3, 0) turned 45°: its nearest corner is at
        // x = 3 − √2.
        let s = Footprint::new(&ObstacleSpec {
            min: [2.0, -1.0, 0.0],
            max: [4.0, 1.0, 3.0],
            yaw_deg: 45.0,
        })
        .at(1.0)
        .unwrap();
        let t = s.cast(&Vector2::zeros(), &unit(0.0)).unwrap();
        assert!((t - (3.0 - 2f64.sqrt())).abs() < 1e-12, "{t}");
        let (lo, hi) = s.angular_span(&Vector2::zeros());
        let edge = (2f64.sqrt() / 3.0).atan();
        assert!((hi - edge).abs() < 1e-12 && (lo + edge).abs() < 1e-12);
        assert!((s.distance(&Vector2::zeros()) - t).abs() < 1e-12);
    }

    #[test]
    fn planes_above_a_box_or_a_sphere_cut_nothing() {
        let b = Footprint::new(&ObstacleSpec {
            min: [0.0; 3],
            max: [1.0, 1.0, 2.0],
            yaw_deg: 0.0,
        });
        assert!(b.at(2.5).is_none() && b.at(1.0).is_some());
        assert!(disc(&Vector3::new(0.0, 0.0, 2.0), 0.15, 2.2).is_none());
        let Some(Shape::Disc { radius, .. }) = disc(&Vector3::new(0.0, 0.0, 2.0), 0.15, 2.09)
        else {
            panic!()
        };
        assert!((radius - (0.15f64.powi(2) - 0.09f64.powi(2)).sqrt()).abs() < 1e-12);
    }
}
