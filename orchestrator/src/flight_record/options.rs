//! `up`'s options for the live view (`--live`, `--speed`), parsed whether
//! or not this orchestrator was built with the view.

use std::net::SocketAddr;

use shared::clock::ClockMode;

/// The default address of `--live`.
pub const DEFAULT_ADDR: &str = "127.0.0.1:8765";
/// `up`'s live-view options.
#[derive(Debug, Clone, clap::Args)]
pub struct LiveArgs {
    /// Serve the flight to Foxglove (WebSocket) at ADDR while it flies
    /// (default 127.0.0.1:8765; port 0 picks a free one). Prints the
    /// address to open.
    #[arg(long, value_name = "ADDR", num_args = 0..=1, default_missing_value = DEFAULT_ADDR)]
    pub live: Option<SocketAddr>,
    /// With --live in lock-step: sim seconds flown per wall second.
    #[arg(long, requires = "live", default_value_t = 1.0, value_parser = positive_speed)]
    pub speed: f64,
}

fn positive_speed(s: &str) -> Result<f64, String> {
    match s.parse::<f64>() {
        Ok(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(format!("--speed {s}: a positive number (1 = real time)")),
    }
}

impl LiveArgs {
    /// What `up` serves live, if anything, flying in `clock`.
    pub fn options(&self, clock: ClockMode) -> Option<LiveOptions> {
        Some(LiveOptions {
            addr: self.live?,
            // Real time paces itself.
            speed: (clock == ClockMode::Lockstep).then_some(self.speed),
        })
    }
}

/// Where to serve and how fast to fly.
#[derive(Debug, Clone, Copy)]
pub struct LiveOptions {
    pub addr: SocketAddr,
    /// Sim seconds per wall second in lock-step; `None`: no pacing.
    pub speed: Option<f64>,
}
