//! The mixer: rotor thrusts to collective thrust and body torque, and back,
//! and rotor thrusts to rotor speed commands.

use nalgebra::{Matrix4, Vector3, Vector4};

use super::QuadrotorParams;

/// Sign of each rotor's drag torque about body z (see the rotor numbering
/// in the `quadrotor` module docs).
const YAW_SIGNS: [f64; 4] = [1.0, -1.0, 1.0, -1.0];

/// Maps rotor thrusts to (collective thrust, body torque) and back.
#[derive(Debug, Clone, PartialEq)]
pub struct Mixer {
    /// Rows: collective thrust, τx, τy, τz; columns: rotors 1..4.
    allocation: Matrix4<f64>,
    inverse: Matrix4<f64>,
    min_rotor_thrust: f64,
    max_rotor_thrust: f64,
}

impl Mixer {
    /// Builds the X-layout allocation from validated parameters.
    pub fn new(params: &QuadrotorParams) -> Self {
        // Rotor hubs on the diagonals; τ = r × (0, 0, f) = (r_y f, -r_x f, 0).
        let l = params.arm_length / std::f64::consts::SQRT_2;
        let hubs = [(l, l), (l, -l), (-l, -l), (-l, l)];
        let yaw_per_thrust = params.torque_coefficient / params.thrust_coefficient;
        let mut allocation = Matrix4::zeros();
        for (i, &(x, y)) in hubs.iter().enumerate() {
            allocation[(0, i)] = 1.0;
            allocation[(1, i)] = y;
            allocation[(2, i)] = -x;
            allocation[(3, i)] = YAW_SIGNS[i] * yaw_per_thrust;
        }
        let inverse = allocation
            .try_inverse()
            .expect("X allocation is invertible for positive arm length and k_m");
        let k_f = params.thrust_coefficient;
        Self {
            allocation,
            inverse,
            min_rotor_thrust: k_f * params.rotor_speed_min.powi(2),
            max_rotor_thrust: k_f * params.rotor_speed_max.powi(2),
        }
    }

    /// Collective thrust (N) and body torque (N·m) produced by rotor thrusts (N).
    pub fn wrench(&self, rotor_thrusts: &Vector4<f64>) -> (f64, Vector3<f64>) {
        let w = self.allocation * rotor_thrusts;
        (w[0], Vector3::new(w[1], w[2], w[3]))
    }

    /// Rotor thrusts realising the wrench, clamped to what rotors can give.
    /// When the exact solution is infeasible, the yaw torque is dropped first
    /// (yaw authority is weak and least important), then thrusts are clipped.
    pub fn rotor_thrusts(&self, thrust: f64, torque: &Vector3<f64>) -> Vector4<f64> {
        let feasible = |f: &Vector4<f64>| {
            f.iter()
                .all(|&fi| (self.min_rotor_thrust..=self.max_rotor_thrust).contains(&fi))
        };
        let mut f = self.inverse * Vector4::new(thrust, torque.x, torque.y, torque.z);
        if !feasible(&f) {
            f = self.inverse * Vector4::new(thrust, torque.x, torque.y, 0.0);
        }
        f.map(|fi| fi.clamp(self.min_rotor_thrust, self.max_rotor_thrust))
    }
}

/// Rotor speed commands (rad/s) that produce the given rotor thrusts (N).
pub fn motor_speed_commands(
    rotor_thrusts: &Vector4<f64>,
    params: &QuadrotorParams,
) -> Vector4<f64> {
    rotor_thrusts.map(|f| {
        (f.max(0.0) / params.thrust_coefficient)
            .sqrt()
            .clamp(params.rotor_speed_min, params.rotor_speed_max)
    })
}
