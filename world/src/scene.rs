//! The static world: box obstacles held in parry3d, and the contact test.

use model::scenario::ObstacleSpec;
use nalgebra::Vector3;
use parry3d::math::{Pose, Rot3, Vector};
use parry3d::query::{PointQuery, Ray, RayCast};
use parry3d::shape::{Compound, SharedShape};

use crate::section::Footprint;

/// Obstacles as one parry3d compound (it builds its own BVH) for contacts
/// and clearances, and as footprints for the planar scanners.
pub struct Scene {
    obstacles: Option<Compound>,
    footprints: Vec<Footprint>,
}

pub use shared::msg::Contact;

pub(crate) fn vec(v: &Vector3<f64>) -> Vector {
    Vector::new(v.x as f32, v.y as f32, v.z as f32)
}

impl Scene {
    pub fn new(specs: &[ObstacleSpec]) -> Self {
        let shapes: Vec<(Pose, SharedShape)> = specs
            .iter()
            .map(|o| {
                let c = o.center();
                let h = o.half_extents();
                let pose = Pose::from_parts(
                    Vector::new(c[0] as f32, c[1] as f32, c[2] as f32),
                    Rot3::from_rotation_z(o.yaw_deg.to_radians() as f32),
                );
                let shape = SharedShape::cuboid(h[0] as f32, h[1] as f32, h[2] as f32);
                (pose, shape)
            })
            .collect();
        Self {
            obstacles: (!shapes.is_empty()).then(|| Compound::new(shapes)),
            footprints: specs.iter().map(Footprint::new).collect(),
        }
    }

    /// The obstacles' footprints, for casting in a scan plane.
    pub fn footprints(&self) -> &[Footprint] {
        &self.footprints
    }

    /// Distance from `p` to the nearest obstacle surface (0 inside), m;
    /// infinity without obstacles.
    pub fn distance(&self, p: &Vector3<f64>) -> f64 {
        self.obstacles.as_ref().map_or(f64::INFINITY, |c| {
            c.distance_to_local_point(vec(p), true) as f64
        })
    }

    /// First obstacle hit along `ray` within `max`, as a time of impact.
    pub fn cast(&self, ray: &Ray, max: f32) -> Option<f32> {
        self.obstacles
            .as_ref()
            .and_then(|c| c.cast_local_ray(ray, max, true))
    }
}

/// Contacts among spheres of `radius` at `positions` (None = not in the
/// scene) and the obstacles: a contact is a crash, the vehicle is down
/// (docs/algorithms.md §1). A vehicle that
/// touches several things reports the obstacle first, then the lowest id.
pub fn contacts(
    scene: &Scene,
    positions: &[Option<Vector3<f64>>],
    radius: f64,
) -> Vec<Option<Contact>> {
    let mut out: Vec<Option<Contact>> = positions
        .iter()
        .map(|p| {
            p.filter(|p| scene.distance(p) < radius)
                .map(|_| Contact::Obstacle)
        })
        .collect();
    for (i, a) in positions.iter().enumerate() {
        let Some(a) = a else { continue };
        for (j, b) in positions.iter().enumerate().skip(i + 1) {
            let Some(b) = b else { continue };
            if (a - b).norm() < 2.0 * radius {
                out[i].get_or_insert(Contact::Vehicle(j as u32));
                out[j].get_or_insert(Contact::Vehicle(i as u32));
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall() -> Scene {
        Scene::new(&[ObstacleSpec {
            min: [2.0, -5.0, 0.0],
            max: [4.0, -0.65, 4.0],
            yaw_deg: 0.0,
        }])
    }

    #[test]
    fn distance_to_a_box_face() {
        let d = wall().distance(&Vector3::new(3.0, 0.0, 2.0));
        assert!((d - 0.65).abs() < 1e-5, "{d}");
        assert_eq!(wall().distance(&Vector3::new(3.0, -1.0, 2.0)), 0.0);
    }

    #[test]
    fn contacts_with_box_and_between_vehicles() {
        let p = vec![
            Some(Vector3::new(3.0, -0.55, 2.0)),
            Some(Vector3::new(0.0, 0.0, 2.0)),
            Some(Vector3::new(0.2, 0.0, 2.0)),
            None,
            Some(Vector3::new(-3.0, 0.0, 2.0)),
        ];
        let c = contacts(&wall(), &p, 0.15);
        assert_eq!(c[0], Some(Contact::Obstacle));
        assert_eq!(c[1], Some(Contact::Vehicle(2)));
        assert_eq!(c[2], Some(Contact::Vehicle(1)));
        assert_eq!(c[3], None);
        assert_eq!(c[4], None);
    }

    #[test]
    fn empty_scene_is_infinitely_far() {
        assert!(Scene::new(&[]).distance(&Vector3::zeros()).is_infinite());
    }
}
