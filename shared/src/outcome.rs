//! How a run ended: `summary.json`'s `outcome`, the verdict the recorder
//! reaches and what tests assert on.

use serde::{Deserialize, Serialize};

/// The run's outcome. On file it is one string, `completed`,
/// `completed, real time not kept: <how late>`, `failed: <reason>` or
/// `interrupted: <what is known>`, exactly as [`std::fmt::Display`] writes
/// it and [`std::str::FromStr`] reads it back. A failed run that did not
/// keep real time says so at the end of its reason.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Outcome {
    /// Every live vehicle reached the last goal, nobody collided.
    Completed,
    /// As [`Outcome::Completed`], on a wall clock the machine did not keep:
    /// how late its ticks came.
    CompletedLate(String),
    /// The run failed, for the reason given.
    Failed(String),
    /// The orchestrator died before a verdict; what its files held was
    /// summarised afterwards (`orchestrator summary`).
    Interrupted(String),
}

impl Outcome {
    /// Whether the swarm completed its mission, on time or not.
    pub fn is_completed(&self) -> bool {
        matches!(self, Self::Completed | Self::CompletedLate(_))
    }

    /// This outcome, on a wall clock that was not kept (`late`: how late).
    pub fn late(self, late: &str) -> Self {
        match self {
            Self::Completed | Self::CompletedLate(_) => Self::CompletedLate(late.to_string()),
            Self::Failed(why) => Self::Failed(format!("{why}; {LATE}{late}")),
            Self::Interrupted(what) => Self::Interrupted(format!("{what}; {LATE}{late}")),
        }
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Completed => f.write_str("completed"),
            Self::CompletedLate(late) => write!(f, "completed, {LATE}{late}"),
            Self::Failed(why) => write!(f, "failed: {why}"),
            Self::Interrupted(what) => write!(f, "interrupted: {what}"),
        }
    }
}

/// What a run that did not keep real time says, before how late it was.
const LATE: &str = "real time not kept: ";

/// A string that is neither `completed` nor `failed: <reason>`.
#[derive(Debug, thiserror::Error)]
#[error("outcome {0:?} is none of \"completed\", \"failed: <reason>\", \"interrupted: <what>\"")]
pub struct BadOutcome(String);

impl std::str::FromStr for Outcome {
    type Err = BadOutcome;

    fn from_str(s: &str) -> Result<Self, BadOutcome> {
        if s == "completed" {
            return Ok(Self::Completed);
        }
        if let Some(late) = s
            .strip_prefix("completed, ")
            .and_then(|r| r.strip_prefix(LATE))
        {
            return Ok(Self::CompletedLate(late.to_string()));
        }
        if let Some(what) = s.strip_prefix("interrupted: ") {
            return Ok(Self::Interrupted(what.to_string()));
        }
        match s.strip_prefix("failed: ") {
            Some(why) => Ok(Self::Failed(why.to_string())),
            None => Err(BadOutcome(s.to_string())),
        }
    }
}

impl From<Outcome> for String {
    fn from(o: Outcome) -> Self {
        o.to_string()
    }
}

impl TryFrom<String> for Outcome {
    type Error = BadOutcome;

    fn try_from(s: String) -> Result<Self, BadOutcome> {
        s.parse()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_and_reads_the_summary_strings() {
        for (o, s) in [
            (Outcome::Completed, "completed"),
            (
                Outcome::Failed("world lost (crashed)".into()),
                "failed: world lost (crashed)",
            ),
            (
                Outcome::Interrupted("trace.csv ends at step 41".into()),
                "interrupted: trace.csv ends at step 41",
            ),
            (
                Outcome::Completed.late("38 % of ticks late by more than dt (worst 2.1 s)"),
                "completed, real time not kept: 38 % of ticks late by more than dt (worst 2.1 s)",
            ),
            (
                Outcome::Failed("timeout".into()).late("1 % of ticks late"),
                "failed: timeout; real time not kept: 1 % of ticks late",
            ),
        ] {
            assert_eq!(o.to_string(), s);
            assert_eq!(s.parse::<Outcome>().unwrap(), o);
        }
        assert!("done".parse::<Outcome>().is_err());
        assert!(
            "completed, real time not kept: 1 %"
                .parse::<Outcome>()
                .unwrap()
                .is_completed()
        );
    }
}
