//! The LOS leader-follower guidance law (thesis ch. 3, eq. 3.3-3.14,
//! after Simonsen & Ruud). Pure functions; lengths in m.

use std::f64::consts::PI;

use crate::scenario::{LosSpec, SpeedLaw};
use nalgebra::{Matrix3, Vector3};

use crate::los::formation::LosSlot;

/// LosGains of eq. 3.13-3.14.
#[derive(Debug, Clone, Copy)]
pub struct LosGains {
    pub k0: f64,
    pub k_l: f64,
    /// Length unit eq. 3.13 was tuned in (the listing's cm: 0.01 m).
    pub l_u: f64,
    pub k_p: f64,
    pub k_s: f64,
    pub law: SpeedLaw,
    /// Floor on h of eq. 3.13, m; `-inf`: none (the thesis). See
    /// [`LosGains::for_response_time`].
    pub h_min: f64,
}

impl From<&LosSpec> for LosGains {
    fn from(s: &LosSpec) -> Self {
        Self {
            k0: s.k0,
            k_l: s.k_l,
            l_u: s.l_u,
            k_p: s.k_p,
            k_s: s.k_s,
            law: s.speed_law,
            h_min: f64::NEG_INFINITY,
        }
    }
}

impl LosGains {
    /// The gains for a vehicle that answers a command only after `lag`
    /// seconds, following a leader flying at `speed` (beyond the thesis).
    ///
    /// Eq. 3.13-3.14 with the listing's gains steer at about ν/h ≈ 5 s⁻¹
    /// across the path and 2 k_p ‖v_l‖ / (π k_s) ≈ 64 s⁻¹ along it: a point
    /// vehicle (lag 0) flies that, a rigid body with a few tenths of a
    /// second of lag swings across the path and bangs between 0 and twice
    /// the leader's speed along it — in the 1.0 m gap of `los-chokepoint`
    /// that swing is what takes a follower towards the boxes. So the look-
    /// ahead h (eq. 3.13) is kept at least `cross·speed·lag` and k_s
    /// (eq. 3.14) at least `along·speed·lag`, which puts both loop gains
    /// below 1/lag. With `lag = 0` the gains are the thesis's.
    pub fn for_response_time(self, speed: f64, lag: f64, cross: f64, along: f64) -> Self {
        if lag <= 0.0 {
            return self;
        }
        Self {
            h_min: self.h_min.max(cross * speed * lag),
            k_s: self.k_s.max(along * speed * lag),
            ..self
        }
    }
}

/// `R(u, θ) = cosθ I + sinθ [u]× + (1 − cosθ) u uᵀ` (eq. 3.5, listing A.4).
pub fn rodrigues(u: &Vector3<f64>, theta: f64) -> Matrix3<f64> {
    let (s, c) = theta.sin_cos();
    Matrix3::identity() * c + u.cross_matrix() * s + u * u.transpose() * (1.0 - c)
}

/// The leader's local x and z axes: images of e_x, e_z under the rotation
/// R0 that turns world y onto `v_hat` (listing A.5). For `v_hat = −e_y` the
/// axis of R0 is undefined (the listing divides by zero); we turn about e_z.
pub fn leader_axes(v_hat: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
    let ey = Vector3::y();
    let axis = ey.cross(v_hat);
    let angle = axis.norm().atan2(ey.dot(v_hat));
    let r0 = match axis.try_normalize(1e-12) {
        Some(u) => rodrigues(&u, angle),
        None if angle > PI / 2.0 => rodrigues(&Vector3::z(), PI),
        None => Matrix3::identity(),
    };
    (r0 * Vector3::x(), r0 * Vector3::z())
}

/// `D_vec = D R(x_l, φ) R(z_l, ψ) v̂_l` (eq. 3.4): the slot seen from the leader.
pub fn slot_offset(slot: &LosSlot, v_hat: &Vector3<f64>) -> Vector3<f64> {
    let (x_l, z_l) = leader_axes(v_hat);
    slot.distance * rodrigues(&x_l, slot.pitch) * rodrigues(&z_l, slot.yaw) * v_hat
}

/// `ℓ = (p_l − p_f) + D_vec` (eq. 3.8-3.9); `‖ℓ‖` is the tracking error.
pub fn tracking_vector(
    p_leader: &Vector3<f64>,
    p_follower: &Vector3<f64>,
    d_vec: &Vector3<f64>,
) -> Vector3<f64> {
    (p_leader - p_follower) + d_vec
}

/// The follower's velocity command `ν ν̂` (eq. 3.10-3.14) for tracking
/// vector `l`, leader velocity `v_leader` and leader heading `v_hat`.
pub fn follower_velocity(
    l: &Vector3<f64>,
    v_leader: &Vector3<f64>,
    v_hat: &Vector3<f64>,
    g: &LosGains,
) -> Vector3<f64> {
    let h = (g.k0 + g.k_l / (1.0 + l.norm() / g.l_u)).max(g.h_min); // eq. 3.13 (floor: see LosGains)
    let f = l + h * v_hat; // eq. 3.12
    let Some(nu_hat) = f.try_normalize(1e-12) else {
        return Vector3::zeros();
    };
    let along = l.dot(v_hat);
    let along = match g.law {
        SpeedLaw::Signed => along,
        SpeedLaw::ListingAbs => along.abs(), // listing A.1 l. 422
    };
    let nu = v_leader.norm() * (1.0 + (2.0 * g.k_p / PI) * (along / g.k_s).atan()); // eq. 3.14
    nu * nu_hat // eq. 3.10
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn gains() -> LosGains {
        LosGains::from(&LosSpec::default())
    }

    #[test]
    fn rodrigues_quarter_turn_about_z() {
        let r = rodrigues(&Vector3::z(), PI / 2.0);
        assert_relative_eq!(r * Vector3::x(), Vector3::y(), epsilon = 1e-12);
    }

    #[test]
    fn axes_for_heading_plus_x() {
        // R0 turns e_y onto e_x: a −90° turn about z, so x_l = −e_y, z_l = e_z.
        let (x, z) = leader_axes(&Vector3::x());
        assert_relative_eq!(x, -Vector3::y(), epsilon = 1e-12);
        assert_relative_eq!(z, Vector3::z(), epsilon = 1e-12);
    }

    #[test]
    fn degenerate_headings_plus_and_minus_y() {
        let (x, z) = leader_axes(&Vector3::y());
        assert_eq!((x, z), (Vector3::x(), Vector3::z()));
        let (x, z) = leader_axes(&-Vector3::y());
        assert_relative_eq!(x, -Vector3::x(), epsilon = 1e-12);
        assert_relative_eq!(z, Vector3::z(), epsilon = 1e-12);
        assert!(x.iter().chain(z.iter()).all(|c| c.is_finite()));
    }

    #[test]
    fn slot_behind_right_of_a_leader_flying_plus_x() {
        let slot = LosSlot {
            distance: 2.0,
            yaw: (-140.0f64).to_radians(),
            pitch: 0.0,
        };
        let d = slot_offset(&slot, &Vector3::x());
        // 2 (cos −140°, sin −140°, 0) = (−1.532, −1.286, 0).
        assert_relative_eq!(d, Vector3::new(-1.532089, -1.285575, 0.0), epsilon = 1e-6);
    }

    #[test]
    fn pitch_lifts_the_slot_about_the_local_x_axis() {
        let slot = LosSlot {
            distance: 1.0,
            yaw: PI,
            pitch: PI / 2.0,
        };
        // Behind the leader (−e_x), then a quarter turn about x_l = −e_y,
        // which takes −e_x to −e_z: below it.
        let d = slot_offset(&slot, &Vector3::x());
        assert_relative_eq!(d, Vector3::new(0.0, 0.0, -1.0), epsilon = 1e-12);
    }

    #[test]
    fn follower_on_its_slot_flies_at_leader_speed_along_the_heading() {
        let v = Vector3::new(1.0, 0.0, 0.0);
        let cmd = follower_velocity(&Vector3::zeros(), &v, &Vector3::x(), &gains());
        assert_relative_eq!(cmd, v, epsilon = 1e-12);
    }

    #[test]
    fn hand_computed_follower_command() {
        // ℓ = (0.1, 0.05, 0): h = 0.05 + 2/(1 + 11.1803) = 0.214196;
        // f = (0.314196, 0.05, 0), ν̂ = f/0.318150 = (0.987572, 0.157159, 0);
        // ν = 1 + (2/π) atan(0.1/0.01) = 1.936549.
        let l = Vector3::new(0.1, 0.05, 0.0);
        let cmd = follower_velocity(&l, &Vector3::x(), &Vector3::x(), &gains());
        assert_relative_eq!(cmd, Vector3::new(1.912479, 0.304349, 0.0), epsilon = 1e-5);
    }

    #[test]
    fn signed_law_slows_a_follower_ahead_of_its_slot_and_abs_does_not() {
        let ahead = Vector3::new(-0.1, 0.0, 0.0); // slot is behind it
        let signed = follower_velocity(&ahead, &Vector3::x(), &Vector3::x(), &gains());
        let abs = follower_velocity(
            &ahead,
            &Vector3::x(),
            &Vector3::x(),
            &LosGains {
                law: SpeedLaw::ListingAbs,
                ..gains()
            },
        );
        assert!(signed.norm() < 0.1, "{signed}");
        assert!(abs.norm() > 1.9, "{abs}");
    }

    #[test]
    fn a_resting_leader_gives_no_command() {
        let cmd = follower_velocity(
            &Vector3::new(1.0, 1.0, 0.0),
            &Vector3::zeros(),
            &Vector3::x(),
            &gains(),
        );
        assert_eq!(cmd, Vector3::zeros());
    }

    #[test]
    fn response_time_floors_the_look_ahead_and_k_s_and_lag_zero_changes_nothing() {
        let g = gains();
        let same = g.for_response_time(1.0, 0.0, 2.0, 1.0);
        assert_eq!((same.k_s, same.h_min), (g.k_s, g.h_min));
        let slow = g.for_response_time(1.0, 0.35, 2.0, 1.0);
        assert_relative_eq!(slow.h_min, 0.7, epsilon = 1e-12);
        assert_relative_eq!(slow.k_s, 0.35, epsilon = 1e-12);
        // 0.1 m to the side of the slot: the thesis gains steer across at
        // 1.2 m/s·0.1/‖(0, 0.1) + 0.232 x̂‖ ≈ 0.4 m/s, the floored ones at
        // about 1/7 of the speed.
        let l = Vector3::new(0.0, 0.1, 0.0);
        let fast = follower_velocity(&l, &Vector3::x(), &Vector3::x(), &g);
        let calm = follower_velocity(&l, &Vector3::x(), &Vector3::x(), &slow);
        assert!(fast.y / fast.norm() > 0.39, "{fast}");
        assert_relative_eq!(
            calm.y / calm.norm(),
            0.1 / (0.1f64.hypot(0.7)),
            epsilon = 1e-9
        );
        // Along the path, 0.1 m behind the slot: 1.94 m/s with k_s = 0.01,
        // 1 + (2/π) atan(0.1/0.35) = 1.177 with the floor.
        let behind = Vector3::new(0.1, 0.0, 0.0);
        let calm = follower_velocity(&behind, &Vector3::x(), &Vector3::x(), &slow);
        let expect = 1.0 + (2.0 / PI) * (0.1f64 / 0.35).atan();
        assert_relative_eq!(calm.norm(), expect, epsilon = 1e-9);
    }
}
