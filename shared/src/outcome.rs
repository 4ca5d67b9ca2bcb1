//! How a run ended: `summary.json`'s `outcome`, the verdict the recorder
//! reaches and what tests assert on.

use serde::{Deserialize, Serialize};

/// The run's outcome. On file it is one string, `completed`,
/// `failed: <reason>` or `interrupted: <what is known>`, exactly as [`std::fmt::Display`] writes it and
/// [`std::str::FromStr`] reads it back.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub enum Outcome {
    /// Every live vehicle reached the last goal, nobody collided.
    Completed,
    /// The run failed, for the reason given.
    Failed(String),
    /// The orchestrator died before a verdict; what its files held was
    /// summarised afterwards (`orchestrator summary`).
    Interrupted(String),
}

impl Outcome {
    pub fn is_completed(&self) -> bool {
        *self == Self::Completed
    }
}

impl std::fmt::Display for Outcome {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Completed => f.write_str("completed"),
            Self::Failed(why) => write!(f, "failed: {why}"),
            Self::Interrupted(what) => write!(f, "interrupted: {what}"),
        }
    }
}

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
        ] {
            assert_eq!(o.to_string(), s);
            assert_eq!(s.parse::<Outcome>().unwrap(), o);
        }
        assert!("done".parse::<Outcome>().is_err());
    }
}
