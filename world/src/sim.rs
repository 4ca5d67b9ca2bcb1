//! The world's physics state: every vehicle's body, the scene, the LiDAR.
//! Pure (no I/O), so the step protocol around it can be tested apart.

use std::cell::RefCell;

use model::scenario::{DynamicsKind, Scenario};
use nalgebra::Vector3;
use shared::msg::{self, LidarScan, RecordFlags, VehicleFlags, VehicleRecord, VehicleState};

use crate::dynamics::{Dynamics, External, Kinematic, Quadrotor, QuadrotorParams};
use crate::environment::Environment;
use crate::lidar::{Lidar, add_range_noise};
use crate::scene::{Contact, Scene, contacts_into};

/// One vehicle as the world sees it.
pub struct Vehicle {
    pub id: u32,
    body: Box<dyn Dynamics>,
    pub has_lidar: bool,
    /// Its agent takes part in the lock-step.
    pub live: bool,
    /// It touched something and is down; it no longer moves or is seen.
    pub crashed: bool,
    /// The setpoint it flies until the next command.
    pub command: Vector3<f64>,
    /// The last command received.
    pub last_command: Option<LastCommand>,
    /// Real time: its command is too old and it holds
    /// ([`crate::failsafe`]).
    pub failsafe: bool,
    pub contact: Option<Contact>,
}

/// What the world keeps of the last command a vehicle received.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LastCommand {
    /// The command's stamp: the step of the state it answers.
    pub stamp: msg::Stamp,
    /// When it arrived, monotonic ns.
    pub at_ns: u64,
    /// Its [`msg::Command::lease_steps`].
    pub lease_steps: u64,
}

impl Vehicle {
    /// How many steps old its command is at `step`
    /// ([`crate::failsafe::command_age`]).
    pub fn command_age(&self, step: u64) -> u64 {
        crate::failsafe::command_age(step, self.last_command.map(|r| r.stamp.step))
    }
}

impl Vehicle {
    pub fn body(&self) -> &dyn Dynamics {
        self.body.as_ref()
    }
}

/// What [`Sim::hold_stale_commands`] found at one tick.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CommandAges {
    /// Vehicles holding on a stale command.
    pub held: u64,
    /// The oldest command flown (not held), steps.
    pub oldest: u64,
}

/// How often, at most, the vehicles' mutual forces (downwash) are
/// re-evaluated within a control period, s: the bodies are integrated
/// together in slices this long, each holding the others' wake fixed.
pub const INTERACTION_PERIOD: f64 = 0.01;

/// Every vehicle plus the static scene and the surroundings.
pub struct Sim {
    pub vehicles: Vec<Vehicle>,
    pub scene: Scene,
    pub lidar: Lidar,
    pub env: Environment,
    /// Each vehicle's rigid-body parameters (by id), when they are
    /// quadrotors.
    pub quadrotor: Option<Vec<QuadrotorParams>>,
    pub radius: f64,
    pub dt: f64,
    pub step: u64,
    /// Slices per control period (1 for kinematic points).
    slices: u32,
    /// Buffers every step reuses, so that a step allocates nothing
    /// (ARCHITECTURE.md, "Cost of a step").
    scratch: SimBuffers,
}

/// [`Sim`]'s per-step buffers, sized at the first step and kept.
#[derive(Default)]
struct SimBuffers {
    /// The other vehicles a scan sees (a scan borrows the world shared).
    others: RefCell<Vec<Vector3<f64>>>,
    present: Vec<Option<Vector3<f64>>>,
    found: Vec<Option<Contact>>,
}

impl Sim {
    /// The world of scenario `s`; fails on bad `[quadrotor]` parameters.
    pub fn new(s: &Scenario) -> Result<Self, String> {
        let params = match s.dynamics {
            DynamicsKind::Quadrotor => Some(
                crate::dynamics::all_params(s)
                    .map_err(|f| format!("`{}`: {}", f.field, f.message))?,
            ),
            DynamicsKind::Kinematic => None,
        };
        let obstacles: Vec<_> = s.obstacles.iter().map(|o| o.get_ref().clone()).collect();
        let vehicles = s
            .vehicles
            .iter()
            .enumerate()
            .map(|(i, v)| Vehicle {
                id: i as u32,
                body: body(
                    params.as_ref().map(|p| &p[i]),
                    msg::v3(v.get_ref().position),
                ),
                has_lidar: s.has_lidar(i as u32),
                live: true,
                crashed: false,
                command: Vector3::zeros(),
                last_command: None,
                failsafe: false,
                contact: None,
            })
            .collect();
        // Whole physics periods per slice, so a slice never falls below one.
        // The slowest physics rate among the vehicles sets the slice.
        let slices = params.as_ref().map_or(1, |all| {
            let slowest = all
                .iter()
                .map(|p| p.physics_rate_hz)
                .fold(f64::INFINITY, f64::min);
            let slice = INTERACTION_PERIOD.max(1.0 / slowest);
            (s.dt / slice).round().max(1.0) as u32
        });
        Ok(Self {
            vehicles,
            scene: Scene::new(&obstacles),
            lidar: Lidar::new(&s.lidar),
            env: Environment::new(&s.environment),
            quadrotor: params,
            radius: s.collision_radius,
            dt: s.dt,
            step: 0,
            slices,
            scratch: SimBuffers::default(),
        })
    }

    pub fn t(&self) -> f64 {
        self.step as f64 * self.dt
    }

    /// Vehicles in the scene (not crashed) by id, into `out`.
    fn present(vehicles: &[Vehicle], out: &mut Vec<Option<Vector3<f64>>>) {
        out.clear();
        out.extend(
            vehicles
                .iter()
                .map(|v| (!v.crashed).then(|| v.body.position())),
        );
    }

    /// The state the world serves vehicle `i` at the current step (with the
    /// environment's position/velocity noise; the record keeps the truth).
    pub fn state(&self, i: usize) -> VehicleState {
        let v = &self.vehicles[i];
        let q = v.body.attitude();
        let (position, velocity) =
            self.env
                .observed_state(self.step, v.id, v.body.position(), v.body.velocity());
        VehicleState {
            stamp: msg::Stamp::now(self.step),
            id: v.id,
            flags: if v.crashed {
                VehicleFlags::CRASHED
            } else {
                VehicleFlags::empty()
            },
            t: self.t(),
            position: msg::a3(&position),
            velocity: msg::a3(&velocity),
            attitude: [q.w, q.i, q.j, q.k],
            body_rates: msg::a3(&v.body.body_rates()),
        }
    }

    /// Vehicle `i`'s LiDAR scan at the current step into `out`.
    pub fn scan(&self, i: usize, out: &mut LidarScan) {
        let v = &self.vehicles[i];
        // The other vehicles in the scene, in one pass (no per-id list first).
        let mut others = self.scratch.others.borrow_mut();
        others.clear();
        others.extend(
            self.vehicles
                .iter()
                .enumerate()
                .filter(|(j, o)| *j != i && !o.crashed)
                .map(|(_, o)| o.body.position()),
        );
        let yaw = v.body.attitude().euler_angles().2;
        out.stamp = msg::Stamp::now(self.step);
        out.id = v.id;
        out.beams = self.lidar.beams() as u32;
        out.max_range = self.lidar.max_range();
        let view = crate::lidar::View {
            scene: &self.scene,
            position: v.body.position(),
            yaw,
            others: &others,
            radius: self.radius,
        };
        self.lidar.scan(&view, &mut out.ranges);
        if let Some((std, mut rng)) = self.env.range_noise(self.step, v.id) {
            let beams = self.lidar.beams();
            for ranges in out.ranges.iter_mut() {
                add_range_noise(&mut ranges[..beams], out.max_range, std, &mut rng);
            }
        }
    }

    /// Detects contacts at the current step; newly crashed vehicles stop.
    /// Returns the ids that crashed at this step.
    pub fn detect_contacts(&mut self) -> Vec<(u32, Contact)> {
        let SimBuffers { present, found, .. } = &mut self.scratch;
        Self::present(&self.vehicles, present);
        contacts_into(&self.scene, present, self.radius, found);
        // Empty, and so not allocated, unless a vehicle crashed.
        let mut new = Vec::new();
        for (v, c) in self.vehicles.iter_mut().zip(found.iter().copied()) {
            v.contact = c;
            if let Some(c) = c
                && !v.crashed
            {
                new.push((v.id, c));
            }
        }
        for &(id, _) in &new {
            let v = &mut self.vehicles[id as usize];
            v.crashed = true;
            v.command = Vector3::zeros();
        }
        new
    }

    /// The record of vehicle `i` at the current step.
    pub fn record(&self, i: usize) -> VehicleRecord {
        let v = &self.vehicles[i];
        let q = v.body.attitude();
        let p = v.body.position();
        let answered = v.last_command.is_some_and(|r| r.stamp.step == self.step);
        let flags = [
            (v.live, RecordFlags::LIVE),
            (v.crashed, RecordFlags::CRASHED),
            (answered, RecordFlags::ANSWERED),
            (v.failsafe, RecordFlags::FAILSAFE),
        ]
        .iter()
        .filter(|(on, _)| *on)
        .fold(RecordFlags::empty(), |acc, (_, bit)| acc | *bit);
        VehicleRecord {
            id: v.id,
            flags,
            contact: v.contact.into(),
            command_age: v.command_age(self.step).min(u32::MAX as u64) as u32,
            position: msg::a3(&p),
            velocity: msg::a3(&v.body.velocity()),
            attitude: [q.w, q.i, q.j, q.k],
            command: msg::a3(&v.command),
            motor_speeds: v.body.motor_speeds(),
            obstacle_clearance: self.scene.distance(&p) - self.radius,
            command_received_ns: v.last_command.map_or(0, |r| r.at_ns),
            command_sent_ns: v.last_command.map_or(0, |r| r.stamp.sent_ns),
            // Filled in by the ports, which know when the state went out.
            state_sent_ns: 0,
        }
    }

    /// Real time: each live vehicle whose command is older than
    /// `timeout_steps`, or than its lease, brakes and hovers
    /// ([`crate::failsafe`]); one that has a fresh command again flies it.
    /// Says how many hold and how old the commands flown are.
    pub fn hold_stale_commands(&mut self, timeout_steps: u64) -> CommandAges {
        let step = self.step;
        let mut ages = CommandAges::default();
        for v in self.vehicles.iter_mut().filter(|v| v.live && !v.crashed) {
            let age = v.command_age(step);
            let lease = v.last_command.map_or(timeout_steps, |r| r.lease_steps);
            let set = crate::failsafe::setpoint(v.command, age, timeout_steps.min(lease));
            let holding = set == crate::failsafe::Setpoint::Hold;
            if holding && !v.failsafe {
                tracing::warn!(
                    vehicle = v.id,
                    step,
                    age,
                    "command too old: braking to a hover"
                );
            }
            if holding {
                ages.held += 1;
            } else {
                ages.oldest = ages.oldest.max(age);
            }
            v.failsafe = holding;
            v.command = set.velocity();
        }
        ages
    }

    /// [`INTERACTION_PERIOD`] slices: each slice re-evaluates the downwash
    /// from where the vehicles are; the wind is held for the whole period.
    /// Then the gusts advance.
    pub fn integrate(&mut self) {
        let h = self.dt / self.slices as f64;
        let wind = self.env.wind();
        for _ in 0..self.slices {
            // No downwash: every force is zero, and nothing is allocated.
            let forces = self.downwash();
            let force_of = |i: usize| forces.as_ref().map_or_else(Vector3::zeros, |f| f[i]);
            for (i, v) in self.vehicles.iter_mut().enumerate() {
                if !v.crashed {
                    let force = force_of(i);
                    v.body.step(&v.command, &External { force, wind }, h);
                }
            }
        }
        self.env.advance(self.step, self.dt);
        self.step += 1;
    }

    /// The downwash on each vehicle now (none when off or kinematic).
    fn downwash(&self) -> Option<Vec<Vector3<f64>>> {
        let params = self
            .quadrotor
            .as_ref()
            .filter(|_| self.env.has_downwash())?;
        let bodies: Vec<_> = self
            .vehicles
            .iter()
            .zip(params)
            .map(|(v, p)| (!v.crashed).then(|| (v.body.position(), v.body.thrust(), p)))
            .collect();
        Some(self.env.downwash(&bodies))
    }
}

fn body(quadrotor: Option<&QuadrotorParams>, p: Vector3<f64>) -> Box<dyn Dynamics> {
    match quadrotor {
        None => Box::new(Kinematic::new(p)),
        Some(params) => {
            Box::new(Quadrotor::new(params.clone(), p).expect("parameters validated in Sim::new"))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Two vehicles, the second 0.5 m straight below the first.
    fn stacked(dynamics: &str, environment: &str) -> Sim {
        let text = format!(
            "name = \"t\"\nmethod = \"los\"\ndt = 0.05\nspeed = 1.0\n\
             dynamics = \"{dynamics}\"\ngoals = [[5.0, 0.0, 2.0]]\n\
             [[formations]]\nname = \"spread\"\n\
             slots = [{{ attribute = 2, distance = 1.0, yaw_deg = 180.0 }}]\n\
             [[vehicles]]\nposition = [0.0, 0.0, 2.5]\n\
             [[vehicles]]\nposition = [0.0, 0.0, 2.0]\n{environment}"
        );
        Sim::new(&Scenario::parse(&text, "t.toml").unwrap()).unwrap()
    }

    fn fly(sim: &mut Sim, steps: usize) -> f64 {
        let mut lowest = f64::INFINITY;
        for _ in 0..steps {
            sim.integrate();
            lowest = lowest.min(sim.vehicles[1].body().position().z);
        }
        lowest
    }

    #[test]
    fn the_vehicle_below_sinks_only_with_downwash_on() {
        let mut off = stacked("quadrotor", "");
        let mut on = stacked("quadrotor", "[environment]\ndownwash = true\n");
        let (calm, washed) = (fly(&mut off, 40), fly(&mut on, 40));
        println!("lowest z: {calm:.4} m without, {washed:.4} m with downwash");
        assert!(2.0 - calm < 1e-6);
        assert!(2.0 - washed > 0.05);
        // The upper one feels nothing.
        assert!((on.vehicles[0].body().position().z - 2.5).abs() < 1e-6);
        // A kinematic point ignores the wake.
        let mut points = stacked("kinematic", "[environment]\ndownwash = true\n");
        assert_eq!(fly(&mut points, 40), 2.0);
    }

    #[test]
    fn a_command_flown_past_its_lease_is_held() {
        let mut sim = stacked("kinematic", "");
        for v in &mut sim.vehicles {
            v.command = Vector3::x();
        }
        let received = |lease_steps| LastCommand {
            stamp: msg::Stamp::now(0),
            at_ns: 0,
            lease_steps,
        };
        sim.vehicles[0].last_command = Some(received(1));
        sim.vehicles[1].last_command = Some(received(10));
        let held = |sim: &mut Sim, step| {
            sim.step = step;
            sim.hold_stale_commands(4).held
        };
        assert_eq!(held(&mut sim, 1), 0, "within both leases");
        assert_eq!(held(&mut sim, 2), 1, "past the first's lease");
        assert_eq!(sim.vehicles[0].command, Vector3::zeros());
        assert_eq!(sim.vehicles[1].command, Vector3::x());
        assert_eq!(held(&mut sim, 5), 2, "past the world's timeout");
    }

    #[test]
    fn noise_reaches_the_served_state_not_the_record() {
        let env = "[environment]\nseed = 9\nposition_noise_std_m = 0.02\n\
                   velocity_noise_std_mps = 0.05\n";
        let sim = stacked("kinematic", env);
        let served = sim.state(1);
        let record = sim.record(1);
        assert_eq!(record.position, [0.0, 0.0, 2.0]);
        assert_ne!(served.position, record.position);
        assert_ne!(served.velocity, record.velocity);
        // Served twice at the same step: the same numbers.
        assert_eq!(sim.state(1).position, served.position);
        assert_eq!(stacked("kinematic", env).state(1).position, served.position);
    }

    #[test]
    fn gusty_flight_replays_exactly() {
        let env = "[environment]\nseed = 5\nwind = [1.0, 0.5, 0.0]\ngust_std_mps = 0.7\n\
                   gust_time_constant_s = 0.5\ndownwash = true\n";
        let run = || {
            let mut sim = stacked("quadrotor", env);
            sim.vehicles[1].command = Vector3::new(0.3, 0.0, 0.0);
            fly(&mut sim, 60);
            (
                sim.vehicles[0].body().position(),
                sim.vehicles[1].body().position(),
            )
        };
        let (a, b) = (run(), run());
        assert_eq!(a, b);
        // And the wind did move the vehicle that was told to hold.
        assert!(a.0.xy().norm() > 0.05, "{:?}", a.0);
    }
}
