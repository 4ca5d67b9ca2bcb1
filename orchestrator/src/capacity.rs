//! Before a real-time flight: can this machine keep the scenario's clock?
//!
//! A real-time vehicle-step costs the machine mostly context switches (an
//! agent woken by its state, its beacon and command through shared memory,
//! the world's share of the tick), and what a context switch costs differs
//! several-fold between machines of the same kind. So the estimate is
//! calibrated here, at start-up, in a few milliseconds: two threads ping-pong
//! over a pair of pipes ([`round_trip`]), and a vehicle-step is taken to
//! cost [`ROUND_TRIPS_PER_VEHICLE_STEP`] such round trips of CPU (measured
//! side by side with whole real-time flights by `orchestrator bench`,
//! BENCHMARKS.md). The swarm fits if its vehicle-steps per wall-clock
//! second take at most [`USABLE_SHARE`] of the machine's cores: past about
//! half, the queue of runnable agents delays every wake-up by more than a
//! tick. A calibration made while the machine is busy measures the busy
//! machine, which is the one the flight will get.

use std::io::{Read, Write};
use std::os::unix::net::UnixStream;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use model::scenario::Scenario;
use shared::clock::ClockMode;

/// CPU a real-time vehicle-step costs, in pipe round trips between two
/// threads of the same machine (`orchestrator bench`, "real time").
pub(crate) const ROUND_TRIPS_PER_VEHICLE_STEP: f64 = 16.0;
/// Share of the cores a real-time swarm may use and still keep its ticks.
pub(crate) const USABLE_SHARE: f64 = 0.5;
/// Pins the calibration's round trip, µs (e.g. `SWARMPASS_ROUND_TRIP_US=18.7`
/// estimates for a machine whose pipe round trip takes 18.7 µs).
pub(crate) const ROUND_TRIP_ENV: &str = "SWARMPASS_ROUND_TRIP_US";
/// Round trips the calibration makes.
const CALIBRATION_TRIPS: u32 = 2000;

/// What this machine can fly in real time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Estimate {
    /// One round trip, as measured now.
    pub round_trip: Duration,
    /// Cores the machine offers this process.
    pub cores: usize,
    /// Vehicle-steps per wall-clock second it keeps.
    pub vehicle_steps_per_s: f64,
}

impl Estimate {
    /// Measures this machine now; [`ROUND_TRIP_ENV`] pins the round trip
    /// instead (µs), to reproduce a verdict of another machine.
    pub(crate) fn measure() -> Result<Self> {
        let cores = std::thread::available_parallelism().map_or(1, usize::from);
        let rt = match std::env::var(ROUND_TRIP_ENV) {
            Ok(us) => match us.parse::<f64>() {
                Ok(us) if us.is_finite() && us > 0.0 => Duration::from_secs_f64(us * 1e-6),
                _ => bail!("{ROUND_TRIP_ENV}={us:?}: expected a positive number of microseconds"),
            },
            Err(_) => round_trip(CALIBRATION_TRIPS)?,
        };
        Ok(Self::from(rt, cores))
    }

    /// The estimate for a round trip of `round_trip` on `cores` cores.
    pub(crate) fn from(round_trip: Duration, cores: usize) -> Self {
        let per_step = round_trip.as_secs_f64() * ROUND_TRIPS_PER_VEHICLE_STEP;
        Self {
            round_trip,
            cores,
            vehicle_steps_per_s: USABLE_SHARE * cores as f64 / per_step.max(1e-9),
        }
    }

    /// The most vehicles kept at control period `dt` on a time scale of
    /// `scale` (0.25: a tick every 4 `dt` of wall time).
    pub(crate) fn vehicles(&self, dt: f64, scale: f64) -> usize {
        (self.vehicle_steps_per_s * dt / scale).floor() as usize
    }

    /// The largest time scale at which `n` vehicles at `dt` fit (at most 1).
    pub(crate) fn time_scale_for(&self, n: usize, dt: f64) -> f64 {
        (self.vehicle_steps_per_s * dt / n.max(1) as f64).min(1.0)
    }

    /// Refuses `n` vehicles at `dt` on time scale `scale` if they do not
    /// fit, saying what would.
    pub(crate) fn check(&self, n: usize, dt: f64, scale: f64) -> Result<()> {
        let most = self.vehicles(dt, scale);
        if n <= most {
            return Ok(());
        }
        // Two decimals, rounded down, so that the advice fits.
        let fits = (self.time_scale_for(n, dt) * 100.0).floor() / 100.0;
        let slower = if fits >= 0.01 {
            format!(
                "--time-scale {fits:.2} (a tick every {:.0} ms)",
                1e3 * dt / fits
            )
        } else {
            "a much slower --time-scale".to_string()
        };
        bail!(
            "real time: this machine keeps about {most} vehicles at dt = {dt} s{} (a context \
             switch round trip takes {:.1} µs here, on {} cores; ARCHITECTURE.md, \"Real time \
             past the machine's capacity\"), and the scenario has {n}. Fly it with \
             --clock lockstep (as fast as the machine allows, exactly), or {slower}, or fewer \
             vehicles; or --force to fly it anyway (late ticks are then reported)",
            if scale == 1.0 {
                String::new()
            } else {
                format!(" on a time scale of {scale}")
            },
            self.round_trip.as_secs_f64() * 1e6,
            self.cores,
        )
    }
}

/// Refuses a time scale outside real time, and (unless forced) a real-time
/// swarm this machine cannot keep (`up --time-scale`, `--force`).
pub(crate) fn check_clock(
    scenario: &Scenario,
    clock: ClockMode,
    scale: f64,
    force: bool,
) -> Result<()> {
    if !(scale.is_finite() && scale > 0.0) {
        bail!("--time-scale: must be a positive number, got {scale}");
    }
    if clock == ClockMode::Lockstep {
        if scale != 1.0 {
            bail!("--time-scale: lock-step has no wall clock to scale (add --clock realtime)");
        }
        return Ok(());
    }
    if scale != 1.0 && !scenario.remote_hosts().is_empty() {
        bail!("--time-scale: not yet across hosts (the joined hosts fly at 1.0)");
    }
    let estimate = Estimate::measure()?;
    let n = scenario.vehicles.len();
    eprintln!(
        "real time: this machine keeps about {} vehicles at dt = {} s on a time scale of {scale} \
         (round trip {:.1} µs, {} cores); the scenario has {n}",
        estimate.vehicles(scenario.dt, scale),
        scenario.dt,
        estimate.round_trip.as_secs_f64() * 1e6,
        estimate.cores
    );
    match estimate.check(n, scenario.dt, scale) {
        Ok(()) => Ok(()),
        Err(e) if force => {
            eprintln!("warning: {e:#}; flying anyway (--force)");
            Ok(())
        }
        Err(e) => Err(e),
    }
}

/// The median of `trips` round trips between two threads over a pair of
/// Unix sockets: two context switches each on one core, two wake-ups across
/// cores.
pub(crate) fn round_trip(trips: u32) -> Result<Duration> {
    let (mut a, mut b) = UnixStream::pair()?;
    let echo = std::thread::spawn(move || -> std::io::Result<()> {
        let mut byte = [0u8; 1];
        for _ in 0..trips {
            b.read_exact(&mut byte)?;
            b.write_all(&byte)?;
        }
        Ok(())
    });
    let mut times = Vec::with_capacity(trips as usize);
    let mut byte = [7u8; 1];
    for _ in 0..trips {
        let t = Instant::now();
        a.write_all(&byte)?;
        a.read_exact(&mut byte)?;
        times.push(t.elapsed());
    }
    match echo.join() {
        Ok(r) => r?,
        Err(_) => bail!("the calibration's echo thread panicked"),
    }
    times.sort_unstable();
    Ok(times[times.len() / 2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn machine() -> Estimate {
        Estimate::from(Duration::from_micros(18), 2)
    }

    /// What the model gives for `machine()`: vehicles at 20 Hz.
    fn at_20_hz() -> usize {
        let per_step = 18e-6 * ROUND_TRIPS_PER_VEHICLE_STEP;
        (USABLE_SHARE * 2.0 * 0.05 / per_step).floor() as usize
    }

    #[test]
    fn the_estimate_scales_with_the_cores_the_period_and_the_time_scale() {
        let m = machine();
        let n = at_20_hz();
        assert_eq!(m.vehicles(0.05, 1.0), n);
        let four_times = m.vehicles(0.2, 1.0);
        assert!((4 * n..4 * n + 4).contains(&four_times), "{four_times}");
        assert_eq!(m.vehicles(0.05, 0.25), four_times);
        assert_eq!(
            Estimate::from(Duration::from_micros(18), 4).vehicles(0.05, 1.0) / 2,
            n
        );
        assert!(m.check(n, 0.05, 1.0).is_ok());
        assert!(m.check(n + 1, 0.05, 1.0).is_err());
    }

    #[test]
    fn a_swarm_past_it_is_refused_with_the_estimate_and_the_ways_out() {
        let e = machine().check(1024, 0.05, 1.0).unwrap_err().to_string();
        let scale = (machine().time_scale_for(1024, 0.05) * 100.0).floor() / 100.0;
        for needle in [
            format!("about {} vehicles", at_20_hz()),
            "the scenario has 1024".into(),
            "--clock lockstep".into(),
            format!("--time-scale {scale:.2}"),
            "--force".into(),
            "18.0 µs".into(),
        ] {
            assert!(e.contains(&needle), "{needle:?} missing from: {e}");
        }
        // The advice fits.
        assert!(machine().check(1024, 0.05, scale).is_ok());
    }

    #[test]
    fn a_round_trip_is_measured() {
        let rt = round_trip(200).unwrap();
        assert!(rt > Duration::ZERO && rt < Duration::from_secs(1));
    }
}
