//! Where each vehicle's agent flies: `[[vehicles]] host = "b"` (default: the
//! host that runs `up`, named [`MAIN_HOST`]), and `[network]`, what the
//! bridge between hosts does (ARCHITECTURE.md, "Hosts").

use serde::Deserialize;

use super::validate::finding;
use super::{Finding, Scenario};

/// The host that runs `orchestrator up`: the world, the recorder and every
/// vehicle without a `host`.
pub const MAIN_HOST: &str = "main";

/// Longest host name: it becomes a key of the bridge and a directory
/// (`logs/<host>/`).
const MAX_HOST_NAME: usize = 32;

/// The links between hosts, as the bridges fly them.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkSpec {
    /// A host (or its bridge) silent this long is lost, with every vehicle
    /// flying there, ms.
    pub lease_ms: u64,
    /// Degrades everything the bridges carry between hosts (real time):
    /// seeded delay, jitter and loss. None: the link as it is.
    pub radio: Option<RadioSpec>,
}

impl Default for NetworkSpec {
    fn default() -> Self {
        Self {
            lease_ms: 500,
            radio: None,
        }
    }
}

/// A bad radio between hosts, applied by the sending bridge.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RadioSpec {
    /// One-way delay, ms.
    pub delay_ms: f64,
    /// Added to the delay: uniform in `[-jitter_ms, jitter_ms]`, ms (never
    /// reordering a stream).
    #[serde(default)]
    pub jitter_ms: f64,
    /// Probability that a beacon between hosts is lost, in `[0, 1)`.
    #[serde(default)]
    pub loss: f64,
    /// Seed of the draws.
    #[serde(default)]
    pub seed: u64,
}

impl Scenario {
    /// The host vehicle `id` flies on.
    pub fn host_of(&self, id: u32) -> &str {
        self.vehicles
            .get(id as usize)
            .and_then(|v| v.get_ref().host.as_deref())
            .unwrap_or(MAIN_HOST)
    }

    /// Every host other than [`MAIN_HOST`] that the scenario names, sorted.
    pub fn remote_hosts(&self) -> Vec<String> {
        let mut hosts: Vec<String> = (0..self.vehicles.len() as u32)
            .map(|i| self.host_of(i).to_string())
            .filter(|h| h != MAIN_HOST)
            .collect();
        hosts.sort();
        hosts.dedup();
        hosts
    }

    /// The vehicles flying on `host`, by id.
    pub fn vehicles_on(&self, host: &str) -> Vec<u32> {
        (0..self.vehicles.len() as u32)
            .filter(|&i| self.host_of(i) == host)
            .collect()
    }

    pub(super) fn validate_hosts(&self) -> Result<(), Finding> {
        for (i, v) in self.vehicles.iter().enumerate() {
            if let Some(host) = &v.get_ref().host
                && let Some(why) = host_name_problem(host)
            {
                return Err(finding(
                    format!("vehicles[{i}].host"),
                    Some(v.span().start),
                    why,
                ));
            }
        }
        self.network.validate()
    }
}

/// Why `name` cannot name a host, if it cannot.
fn host_name_problem(name: &str) -> Option<String> {
    let fits = |c: char| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-';
    if name.is_empty() || name.len() > MAX_HOST_NAME || !name.chars().all(fits) {
        Some(format!(
            "{name:?} is no host name: 1 to {MAX_HOST_NAME} characters of a-z, 0-9 and -"
        ))
    } else {
        None
    }
}

impl NetworkSpec {
    fn validate(&self) -> Result<(), Finding> {
        if !(50..=60_000).contains(&self.lease_ms) {
            return Err(finding(
                "network.lease_ms",
                None,
                format!(
                    "{} ms: a lease lies in [50, 60000] ms (shorter ones lose healthy hosts)",
                    self.lease_ms
                ),
            ));
        }
        let Some(r) = &self.radio else {
            return Ok(());
        };
        for (field, v) in [
            ("network.radio.delay_ms", r.delay_ms),
            ("network.radio.jitter_ms", r.jitter_ms),
        ] {
            if !(v.is_finite() && (0.0..=10_000.0).contains(&v)) {
                return Err(finding(
                    field,
                    None,
                    format!("{v}: must lie in [0, 10000] ms"),
                ));
            }
        }
        if r.jitter_ms > r.delay_ms {
            return Err(finding(
                "network.radio.jitter_ms",
                None,
                format!(
                    "{} ms of jitter on {} ms of delay: a delay cannot go below zero",
                    r.jitter_ms, r.delay_ms
                ),
            ));
        }
        if !(0.0..1.0).contains(&r.loss) {
            return Err(finding(
                "network.radio.loss",
                None,
                format!("{}: a probability in [0, 1)", r.loss),
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::Scenario;
    use super::MAIN_HOST;

    use crate::scenario::tests::MINIMAL;

    /// The second vehicle (the file's last line) flies on host b.
    fn two_hosts() -> String {
        format!("{MINIMAL}host = \"b\"\n")
    }

    fn err(text: &str) -> String {
        Scenario::parse(text, "s.toml").unwrap_err().to_string()
    }

    #[test]
    fn vehicles_fly_on_main_unless_given_a_host() {
        let s = Scenario::parse(&two_hosts(), "s.toml").unwrap();
        assert_eq!((s.host_of(0), s.host_of(1)), (MAIN_HOST, "b"));
        assert_eq!(s.remote_hosts(), ["b"]);
        assert_eq!(s.vehicles_on("b"), [1]);
        assert_eq!(s.network.lease_ms, 500);
    }

    #[test]
    fn a_bad_host_name_is_refused_with_its_line() {
        let e = err(&two_hosts().replace("host = \"b\"", "host = \"B/x\""));
        assert!(e.contains("s.toml:17: `vehicles[1].host`"), "{e}");
        assert!(e.contains("no host name"), "{e}");
    }

    #[test]
    fn a_fault_on_a_remote_vehicle_of_any_kind_is_taken() {
        for kind in ["kind = \"kill\"", "kind = \"stall\"\nms = 300"] {
            let text = format!(
                "{}\n[[faults]]\n{kind}\nagent = 1\nat_step = 10\n",
                two_hosts()
            );
            assert!(Scenario::parse(&text, "s").is_ok(), "{kind}");
        }
    }

    #[test]
    fn the_radio_is_checked() {
        let with = |radio: &str| format!("{}\n[network]\nradio = {{ {radio} }}\n", two_hosts());
        assert!(
            Scenario::parse(&with("delay_ms = 20.0, jitter_ms = 5.0, loss = 0.05"), "s").is_ok()
        );
        assert!(err(&with("delay_ms = 20.0, loss = 1.0")).contains("network.radio.loss"));
        assert!(err(&with("delay_ms = 2.0, jitter_ms = 5.0")).contains("network.radio.jitter_ms"));
        let e = err(&format!("{}\n[network]\nlease_ms = 5\n", two_hosts()));
        assert!(e.contains("network.lease_ms"), "{e}");
    }
}
