//! How a swarmpass process ends, as its exit code: the agent and the world
//! exit with one of these, the orchestrator reads them back to say why a
//! process is gone.

/// A process's exit, beyond plain success (0) and errors (1, from `anyhow`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ExitCode {
    /// The agent's vehicle touched an obstacle or another vehicle.
    Crashed,
    /// The world no longer flies the agent's vehicle.
    VehicleLost,
    /// SIGINT or SIGTERM: the shell's convention, 128 + 2.
    Terminated,
}

impl ExitCode {
    pub const fn code(self) -> i32 {
        match self {
            Self::Crashed => 3,
            Self::VehicleLost => 4,
            Self::Terminated => 130,
        }
    }

    pub fn from_code(code: i32) -> Option<Self> {
        [Self::Crashed, Self::VehicleLost, Self::Terminated]
            .into_iter()
            .find(|e| e.code() == code)
    }

    /// Ends this process with the code.
    pub fn exit(self) -> ! {
        std::process::exit(self.code())
    }
}

impl std::fmt::Display for ExitCode {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Crashed => "crashed",
            Self::VehicleLost => "vehicle lost",
            Self::Terminated => "terminated",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_code_reads_back_as_itself() {
        for e in [
            ExitCode::Crashed,
            ExitCode::VehicleLost,
            ExitCode::Terminated,
        ] {
            assert_eq!(ExitCode::from_code(e.code()), Some(e));
        }
        assert_eq!(ExitCode::from_code(1), None);
    }
}
