//! Time as every process agrees on it: the clock messages are stamped
//! with, and how a run's time advances.

use serde::Deserialize;

/// How time advances (the scenario's `clock`, or `--clock`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ClockMode {
    /// The world steps only when every live agent has answered.
    #[default]
    Lockstep,
    /// Fixed rates against the wall clock; everyone uses its latest sample.
    Realtime,
}

impl ClockMode {
    /// As the scenario and the command line spell it.
    pub fn name(self) -> &'static str {
        match self {
            Self::Lockstep => "lockstep",
            Self::Realtime => "realtime",
        }
    }
}

impl std::fmt::Display for ClockMode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// `--clock lockstep|realtime`.
impl std::str::FromStr for ClockMode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "lockstep" => Ok(Self::Lockstep),
            "realtime" => Ok(Self::Realtime),
            other => Err(format!("`{other}`: the clock is `lockstep` or `realtime`")),
        }
    }
}

/// `CLOCK_MONOTONIC` in nanoseconds: the same clock in every process on this
/// host, so a producer's stamp and a consumer's receipt can be subtracted.
pub fn monotonic_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_MONOTONIC always exists.
    unsafe { libc::clock_gettime(libc::CLOCK_MONOTONIC, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

#[cfg(test)]
mod tests {
    #[test]
    fn monotonic_never_goes_back() {
        let a = super::monotonic_ns();
        let b = super::monotonic_ns();
        assert!(b >= a && a > 0);
    }
}
