//! What the world adds around the vehicles, optionally and off by default
//! (the control laws need none of it), from the scenario's `[environment]`:
//! rotor downwash between vehicles, wind (a constant part plus gusts) and
//! noise on what the world serves (each vehicle's position and velocity, each
//! LiDAR return).
//!
//! # Determinism
//! Every random number is drawn from a ChaCha8 stream keyed by
//! `(seed, purpose, step, vehicle)`. A draw therefore depends only on what it
//! is for, not on how many draws came before it or in which order the world
//! asked, so a lock-step run is reproduced bit for bit from its scenario.
//!
//! # Models
//! * Downwash: [`downwash_force`] of every other vehicle's wake, summed;
//!   quadrotors only (a kinematic point has no rotors and ignores forces).
//! * Wind: `wind + gust(t)`, uniform in space. Each gust component is a
//!   first-order Gauss-Markov (Ornstein-Uhlenbeck) process with standard
//!   deviation `gust_std_mps` and correlation time `gust_time_constant_s`,
//!   started from its stationary distribution and advanced exactly once per
//!   control period, during which it is held. It enters the vehicles' drag.
//! * State noise: white Gaussian, independent per axis, step and vehicle.
//! * Range noise: white Gaussian per beam on returns that hit something; a
//!   no-hit (exactly max range) stays a no-hit, a hit stays a hit within
//!   `[0, max_range)`.

use model::scenario::EnvironmentSpec;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::dynamics::{DownwashParams, QuadrotorParams, downwash_force};

/// What a random stream is for: part of its key.
#[derive(Debug, Clone, Copy)]
#[repr(u32)]
enum Purpose {
    Gust = 1,
    Position = 2,
    Velocity = 3,
    Range = 4,
}

/// The stream for `purpose` at `step` for vehicle `id`.
fn stream(seed: u64, purpose: Purpose, step: u64, id: u32) -> ChaCha8Rng {
    let mut key = [0u8; 32];
    key[0..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&step.to_le_bytes());
    key[16..20].copy_from_slice(&id.to_le_bytes());
    key[20..24].copy_from_slice(&(purpose as u32).to_le_bytes());
    ChaCha8Rng::from_seed(key)
}

/// One standard normal draw (Box-Muller).
pub fn standard_normal(rng: &mut impl Rng) -> f64 {
    // 1 - U lies in (0, 1], so the logarithm is finite.
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

fn normal3(rng: &mut impl Rng, std: f64) -> Vector3<f64> {
    Vector3::from_fn(|_, _| std * standard_normal(rng))
}

/// The surroundings of one run.
#[derive(Debug, Clone)]
pub struct Environment {
    spec: EnvironmentSpec,
    wake: Option<DownwashParams>,
    gust: Vector3<f64>,
}

impl Environment {
    /// From a validated `[environment]`.
    pub fn new(spec: &EnvironmentSpec) -> Self {
        let mut first = stream(spec.seed, Purpose::Gust, 0, 0);
        Self {
            wake: spec.downwash.then(|| DownwashParams::from(spec)),
            gust: normal3(&mut first, spec.gust_std_mps),
            spec: spec.clone(),
        }
    }

    pub fn spec(&self) -> &EnvironmentSpec {
        &self.spec
    }

    /// The air velocity during the current control period, m/s.
    pub fn wind(&self) -> Vector3<f64> {
        Vector3::from(self.spec.wind) + self.gust
    }

    /// The gust part of [`Self::wind`], m/s.
    pub fn gust(&self) -> Vector3<f64> {
        self.gust
    }

    /// Advances the gusts over the control period `dt` that ends step
    /// `step` (exact discretisation of the Ornstein-Uhlenbeck process).
    pub fn advance(&mut self, step: u64, dt: f64) {
        let sigma = self.spec.gust_std_mps;
        if sigma == 0.0 {
            return;
        }
        let a = (-dt / self.spec.gust_time_constant_s).exp();
        let mut rng = stream(self.spec.seed, Purpose::Gust, step + 1, 0);
        self.gust = a * self.gust + normal3(&mut rng, sigma * (1.0 - a * a).sqrt());
    }

    /// Whether vehicles push each other down.
    pub fn has_downwash(&self) -> bool {
        self.wake.is_some()
    }

    /// The downwash on every vehicle from every other one: `bodies[i]` is
    /// vehicle i's (position, collective thrust, parameters), `None` when it
    /// is not in the scene (it neither pushes nor is pushed). The wake's
    /// geometry is the upper vehicle's. O(n²).
    pub fn downwash(
        &self,
        bodies: &[Option<(Vector3<f64>, f64, &QuadrotorParams)>],
    ) -> Vec<Vector3<f64>> {
        let mut out = vec![Vector3::zeros(); bodies.len()];
        let Some(wake) = &self.wake else {
            return out;
        };
        for (i, lower) in bodies.iter().enumerate() {
            let Some((lower, _, _)) = lower else { continue };
            for (j, upper) in bodies.iter().enumerate() {
                if let (true, Some((upper, thrust, params))) = (i != j, upper) {
                    out[i] += downwash_force(upper, lower, *thrust, params, wake);
                }
            }
        }
        out
    }

    /// Position and velocity as served to vehicle `id` at `step`.
    pub fn observed_state(
        &self,
        step: u64,
        id: u32,
        position: Vector3<f64>,
        velocity: Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let s = &self.spec;
        let mut p = position;
        let mut v = velocity;
        if s.position_noise_std_m > 0.0 {
            let mut rng = stream(s.seed, Purpose::Position, step, id);
            p += normal3(&mut rng, s.position_noise_std_m);
        }
        if s.velocity_noise_std_mps > 0.0 {
            let mut rng = stream(s.seed, Purpose::Velocity, step, id);
            v += normal3(&mut rng, s.velocity_noise_std_mps);
        }
        (p, v)
    }

    /// The range noise of vehicle `id`'s scan at `step`, if any: its
    /// standard deviation (m) and its stream.
    pub fn range_noise(&self, step: u64, id: u32) -> Option<(f32, ChaCha8Rng)> {
        let std = self.spec.range_noise_std_m;
        (std > 0.0).then(|| (std as f32, stream(self.spec.seed, Purpose::Range, step, id)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> EnvironmentSpec {
        EnvironmentSpec {
            seed: 42,
            ..EnvironmentSpec::default()
        }
    }

    fn mean_std(xs: &[f64]) -> (f64, f64) {
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0);
        (mean, var.sqrt())
    }

    #[test]
    fn standard_normal_has_zero_mean_and_unit_spread() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let xs: Vec<f64> = (0..200_000).map(|_| standard_normal(&mut rng)).collect();
        let (mean, std) = mean_std(&xs);
        // Standard error of the mean: 1/sqrt(2e5) ≈ 0.0022.
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((std - 1.0).abs() < 0.01, "std {std}");
        let beyond_2 = xs.iter().filter(|x| x.abs() > 2.0).count() as f64 / xs.len() as f64;
        assert!((beyond_2 - 0.0455).abs() < 0.003, "P(|z|>2) = {beyond_2}");
    }

    #[test]
    fn state_noise_is_a_function_of_seed_step_and_vehicle_only() {
        let s = EnvironmentSpec {
            position_noise_std_m: 0.05,
            velocity_noise_std_mps: 0.1,
            ..spec()
        };
        let env = Environment::new(&s);
        let (p, v) = (Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.5, 0.0, 0.0));
        let a = env.observed_state(7, 3, p, v);
        // Asking for other draws in between changes nothing.
        let _ = env.observed_state(8, 3, p, v);
        let _ = env.observed_state(7, 2, p, v);
        assert_eq!(env.observed_state(7, 3, p, v), a);
        assert_eq!(Environment::new(&s).observed_state(7, 3, p, v), a);
        assert_ne!(env.observed_state(7, 2, p, v), a);
        assert_ne!(env.observed_state(8, 3, p, v), a);
        let other_seed = Environment::new(&EnvironmentSpec {
            seed: 43,
            ..s.clone()
        });
        assert_ne!(other_seed.observed_state(7, 3, p, v), a);
        // Off: the truth.
        assert_eq!(Environment::new(&spec()).observed_state(7, 3, p, v), (p, v));
    }

    #[test]
    fn state_noise_has_the_asked_spread() {
        let s = EnvironmentSpec {
            position_noise_std_m: 0.05,
            ..spec()
        };
        let env = Environment::new(&s);
        let xs: Vec<f64> = (0..20_000)
            .map(|k| {
                env.observed_state(k, 0, Vector3::zeros(), Vector3::zeros())
                    .0
                    .y
            })
            .collect();
        let (mean, std) = mean_std(&xs);
        assert!(mean.abs() < 0.002, "mean {mean}");
        assert!((std / 0.05 - 1.0).abs() < 0.03, "std {std}");
    }

    #[test]
    fn gusts_have_the_asked_spread_and_correlation_time() {
        let s = EnvironmentSpec {
            wind: [1.0, -0.5, 0.0],
            gust_std_mps: 0.8,
            gust_time_constant_s: 1.0,
            ..spec()
        };
        let dt = 0.05;
        let mut env = Environment::new(&s);
        let mut xs = Vec::new();
        for k in 0..200_000 {
            xs.push(env.gust().x);
            assert!((env.wind() - env.gust() - Vector3::new(1.0, -0.5, 0.0)).norm() < 1e-12);
            env.advance(k, dt);
        }
        let (mean, std) = mean_std(&xs);
        // 10 000 s of a process with a 1 s correlation time: ~5000
        // independent samples, so the mean is known to ~0.8/70.
        assert!(mean.abs() < 0.05, "mean {mean}");
        assert!((std / 0.8 - 1.0).abs() < 0.05, "std {std}");
        // Autocorrelation at one time constant: e^-1.
        let lag = (1.0 / dt) as usize;
        let r = xs
            .iter()
            .zip(&xs[lag..])
            .map(|(a, b)| (a - mean) * (b - mean))
            .sum::<f64>()
            / (xs.len() - lag) as f64
            / (std * std);
        assert!((r - (-1.0f64).exp()).abs() < 0.05, "r(τ) = {r}");
        // The same seed replays the same gusts.
        let mut again = Environment::new(&s);
        for k in 0..100 {
            again.advance(k, dt);
        }
        let mut first = Environment::new(&s);
        for k in 0..100 {
            first.advance(k, dt);
        }
        assert_eq!(again.gust(), first.gust());
    }

    #[test]
    fn calm_air_is_still() {
        let mut env = Environment::new(&spec());
        for k in 0..10 {
            env.advance(k, 0.05);
        }
        assert_eq!(env.wind(), Vector3::zeros());
        assert!(env.range_noise(3, 1).is_none());
    }

    #[test]
    fn downwash_acts_only_on_the_vehicle_below_and_only_when_on() {
        let params = QuadrotorParams::default();
        let thrust = params.mass * crate::dynamics::quadrotor::GRAVITY;
        let bodies = [
            Some((Vector3::new(0.0, 0.0, 2.5), thrust, &params)),
            Some((Vector3::new(0.05, 0.0, 2.0), thrust, &params)),
            Some((Vector3::new(3.0, 0.0, 2.0), thrust, &params)),
            None,
        ];
        let off = Environment::new(&spec()).downwash(&bodies);
        assert!(off.iter().all(|f| *f == Vector3::zeros()));
        let on = Environment::new(&EnvironmentSpec {
            downwash: true,
            ..spec()
        })
        .downwash(&bodies);
        assert_eq!(on[0], Vector3::zeros());
        assert!(on[1].z < -0.1 && on[1].xy().norm() == 0.0, "{:?}", on[1]);
        assert_eq!(on[2], Vector3::zeros());
        assert_eq!(on[3], Vector3::zeros());
    }
}
