//! Vehicle dynamics behind one trait, so the world can fly the thesis's
//! kinematic points or rigid bodies without the rest of it changing.

mod kinematic;
pub mod quadrotor;

pub use kinematic::Kinematic;
pub use quadrotor::{DownwashParams, ParamError, Quadrotor, QuadrotorParams, downwash_force};

use model::scenario::{Finding, Scenario};
use nalgebra::{UnitQuaternion, Vector3};

/// What the surroundings do to a vehicle over one step (world frame).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct External {
    /// Force at the centre of mass, N (e.g. another vehicle's downwash).
    pub force: Vector3<f64>,
    /// Velocity of the air, m/s; drag acts on the velocity relative to it.
    pub wind: Vector3<f64>,
}

impl External {
    /// A force in still air.
    pub fn force(force: Vector3<f64>) -> Self {
        Self {
            force,
            wind: Vector3::zeros(),
        }
    }
}

/// One vehicle's motion model. It receives a velocity setpoint, as a flight
/// controller in offboard velocity mode does, plus what its surroundings do
/// to it.
pub trait Dynamics: Send {
    /// Advances by `dt` seconds flying `setpoint` (world frame, m/s) under
    /// `external` (held for the whole step).
    fn step(&mut self, setpoint: &Vector3<f64>, external: &External, dt: f64);
    fn position(&self) -> Vector3<f64>;
    fn velocity(&self) -> Vector3<f64>;
    fn attitude(&self) -> UnitQuaternion<f64>;
    fn body_rates(&self) -> Vector3<f64>;
    /// Rotor speeds, rad/s; zeros for models without rotors.
    fn motor_speeds(&self) -> [f64; 4];
    /// Collective rotor thrust, N; zero for models without rotors (and so
    /// without a wake).
    fn thrust(&self) -> f64;
}

impl Dynamics for Quadrotor {
    fn step(&mut self, setpoint: &Vector3<f64>, external: &External, dt: f64) {
        Quadrotor::step(self, setpoint, external, dt);
    }
    fn position(&self) -> Vector3<f64> {
        Quadrotor::position(self)
    }
    fn velocity(&self) -> Vector3<f64> {
        Quadrotor::velocity(self)
    }
    fn attitude(&self) -> UnitQuaternion<f64> {
        Quadrotor::attitude(self)
    }
    fn body_rates(&self) -> Vector3<f64> {
        Quadrotor::body_rates(self)
    }
    fn motor_speeds(&self) -> [f64; 4] {
        Quadrotor::motor_speeds(self)
    }
    fn thrust(&self) -> f64 {
        self.total_thrust()
    }
}

/// Vehicle `i`'s rigid-body parameters: the scenario's `[quadrotor]` with
/// its own `quadrotor = { ... }` merged over it (every field optional;
/// defaults: AscTec Hummingbird), or the finding that names the field —
/// `quadrotor.<field>` for the scenario's table, `vehicles[i].quadrotor.<field>`
/// for a vehicle's own, with the place in the file.
pub fn vehicle_params(s: &Scenario, i: usize) -> Result<QuadrotorParams, Finding> {
    let common = s.quadrotor.as_ref();
    let own = s
        .vehicles
        .get(i)
        .filter(|v| v.get_ref().quadrotor.is_some());
    // The shared table first, so its own errors are named as its.
    if let Some(t) = common {
        params_from(Some(t.get_ref())).map_err(|(field, message)| Finding {
            field: format!("quadrotor{field}"),
            at: Some(t.span().start),
            message,
        })?;
    }
    match own {
        None => params_from(common.map(|t| t.get_ref())).map_err(|(field, message)| Finding {
            field: format!("quadrotor{field}"),
            at: common.map(|t| t.span().start),
            message,
        }),
        Some(v) => params_from(s.quadrotor_table(i).as_ref()).map_err(|(field, message)| Finding {
            field: format!("vehicles[{i}].quadrotor{field}"),
            at: Some(v.span().start),
            message,
        }),
    }
}

/// The parameters of one merged table, checked; the error is (`.field` or
/// empty, message).
fn params_from(table: Option<&toml::Table>) -> Result<QuadrotorParams, (String, String)> {
    let params: QuadrotorParams = match table {
        None => QuadrotorParams::default(),
        Some(t) => t.clone().try_into().map_err(|e: toml::de::Error| {
            let message = e.message().trim_end().to_string();
            // serde names an unknown key in its message: point at it.
            let key = message
                .strip_prefix("unknown field `")
                .and_then(|rest| rest.split('`').next())
                .map(|k| format!(".{k}"))
                .unwrap_or_default();
            (key, message)
        })?,
    };
    params.validate().map_err(|e| {
        let field = e.field();
        let message = e.to_string();
        let message = message
            .strip_prefix(&format!("`{field}` "))
            .unwrap_or(&message)
            .to_string();
        (format!(".{field}"), message)
    })?;
    Ok(params)
}

/// Every vehicle's parameters (`dynamics = "quadrotor"`), by id.
pub fn all_params(s: &Scenario) -> Result<Vec<QuadrotorParams>, Finding> {
    (0..s.vehicles.len())
        .map(|i| vehicle_params(s, i))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    const BASE: &str = "name = \"t\"\nmethod = \"los\"\ndt = 0.05\nspeed = 1.0\n\
        dynamics = \"quadrotor\"\ngoals = [[5.0, 0.0, 2.0]]\n\
        [[formations]]\nname = \"spread\"\n\
        slots = [{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }]\n\
        [[vehicles]]\nposition = [0.0, 0.0, 2.0]\n\
        [[vehicles]]\nposition = [-1.0, 0.0, 2.0]\n";

    fn scenario(vehicle_1: &str, common: &str) -> Scenario {
        Scenario::parse(&format!("{BASE}{vehicle_1}\n{common}"), "t.toml").unwrap()
    }

    #[test]
    fn a_vehicle_overrides_the_scenarios_parameters_field_by_field() {
        let s = scenario(
            "quadrotor = { mass = 0.6, controller = { max_tilt_deg = 30.0 } }",
            "[quadrotor]\narm_length = 0.2\n[quadrotor.controller]\nmax_tilt_deg = 40.0\n",
        );
        let p = all_params(&s).unwrap();
        assert_eq!((p[0].mass, p[0].arm_length), (0.5, 0.2));
        assert_eq!(p[0].controller.max_tilt_deg, 40.0);
        assert_eq!((p[1].mass, p[1].arm_length), (0.6, 0.2));
        assert_eq!(p[1].controller.max_tilt_deg, 30.0);
        // Everything else is the Hummingbird's.
        let d = QuadrotorParams::default();
        assert_eq!(p[1].inertia, d.inertia);
        assert_eq!(p[1].controller.rate_p_gain, d.controller.rate_p_gain);
    }

    #[test]
    fn a_bad_override_names_the_vehicle_and_the_field() {
        let e = vehicle_params(&scenario("quadrotor = { mass = -0.6 }", ""), 1).unwrap_err();
        assert_eq!(e.field, "vehicles[1].quadrotor.mass");
        assert_eq!(e.message, "must be positive, got -0.6");
        let e = vehicle_params(
            &scenario("quadrotor = { controller = { max_tilt_deg = 95.0 } }", ""),
            1,
        )
        .unwrap_err();
        assert_eq!(e.field, "vehicles[1].quadrotor.controller.max_tilt_deg");
        let e = vehicle_params(&scenario("quadrotor = { mas = 0.6 }", ""), 1).unwrap_err();
        assert_eq!(e.field, "vehicles[1].quadrotor.mas");
        assert!(e.message.contains("unknown field `mas`"), "{}", e.message);
        // Vehicle 0 is fine; the scenario's table is blamed as its own.
        assert!(vehicle_params(&scenario("quadrotor = { mass = -0.6 }", ""), 0).is_ok());
        let e = vehicle_params(&scenario("", "[quadrotor]\nmass = 0.0\n"), 0).unwrap_err();
        assert_eq!(e.field, "quadrotor.mass");
    }
}
