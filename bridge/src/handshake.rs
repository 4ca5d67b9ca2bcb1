//! The join handshake: a joining host's bridge asks the main host's bridge
//! (a Zenoh query on [`crate::net::JOIN_KEY`]) with its wire version, its
//! build and its name; the main host answers with the scenario as flown, or
//! refuses with a reason the joining side prints. A refused peer changes
//! nothing of the run.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use anyhow::{Result, anyhow, bail};
use shared::scenario::ClockMode;
use shared::wire::{self, JoinReply, JoinRequest, Welcome, WireError};
use zenoh::{Session, Wait};

use crate::net::JOIN_KEY;

/// What the main host accepts.
pub struct Door {
    pub run: String,
    pub scenario: String,
    pub clock: ClockMode,
    pub build_id: u64,
    /// The hosts the scenario names, other than main.
    pub expected: Vec<String>,
    pub joined: BTreeSet<String>,
    /// Where each joined host is recorded (`<run dir>/hosts/<host>.joined`).
    pub dir: PathBuf,
}

impl Door {
    /// The answer to `bytes`; a host accepted is recorded as joined.
    pub fn answer(&mut self, bytes: &[u8]) -> JoinReply {
        let req = match JoinRequest::decode(bytes) {
            Ok(r) => r,
            Err(WireError::Version { got }) => {
                let why = format!(
                    "the joining host speaks wire version {got}, this run speaks {}",
                    wire::VERSION
                );
                tracing::warn!("join refused: {why}");
                return JoinReply::Refused(why);
            }
            Err(e) => return JoinReply::Refused(format!("not a join request: {e}")),
        };
        match self.refusal(&req) {
            Some(why) => {
                tracing::warn!(host = req.host, "join refused: {why}");
                JoinReply::Refused(why)
            }
            None => {
                self.joined.insert(req.host.clone());
                let _ = std::fs::create_dir_all(&self.dir);
                let _ = std::fs::write(self.dir.join(format!("{}.joined", req.host)), "");
                if req.build_id != self.build_id {
                    tracing::warn!(
                        host = req.host,
                        "joined with another build (--allow-mixed-builds)"
                    );
                }
                JoinReply::Accepted(Welcome {
                    build_id: self.build_id,
                    run: self.run.clone(),
                    clock: self.clock,
                    scenario: self.scenario.clone(),
                })
            }
        }
    }

    fn refusal(&self, req: &JoinRequest) -> Option<String> {
        if !self.expected.contains(&req.host) {
            let named = if self.expected.is_empty() {
                "none".to_string()
            } else {
                self.expected.join(", ")
            };
            return Some(format!(
                "the scenario has no host {:?} (its hosts besides main: {named})",
                req.host
            ));
        }
        if self.joined.contains(&req.host) {
            return Some(format!("host {:?} has already joined this run", req.host));
        }
        if req.build_id != self.build_id && !req.allow_mixed_builds {
            return Some(format!(
                "host {:?} runs another build ({:016x}, this run {:016x}): containment needs \
                 bit-identical maths; pass --allow-mixed-builds to join anyway",
                req.host, req.build_id, self.build_id
            ));
        }
        None
    }
}

/// Opens the door on `session`: answers every join query while it lives.
pub fn serve(session: &Session, door: Arc<Mutex<Door>>) -> Result<zenoh::query::Queryable<()>> {
    session
        .declare_queryable(JOIN_KEY)
        .callback(move |q| {
            let body = q
                .payload()
                .map(|p| p.to_bytes().into_owned())
                .unwrap_or_default();
            let reply = match door.lock() {
                Ok(mut d) => d.answer(&body),
                Err(_) => JoinReply::Refused("the main host's bridge failed".into()),
            };
            match reply.encode() {
                Ok(bytes) => {
                    if let Err(e) = q.reply(q.key_expr().clone(), bytes).wait() {
                        tracing::warn!("join reply not sent: {e}");
                    }
                }
                Err(e) => tracing::warn!("join reply not sent: {e}"),
            }
        })
        .wait()
        .map_err(|e| anyhow!("declaring {JOIN_KEY}: {e}"))
}

/// Asks the main host on `session` to join with `req`, retrying until it
/// answers or `timeout` passes.
pub fn ask(session: &Session, req: &JoinRequest, timeout: Duration) -> Result<JoinReply> {
    let until = Instant::now() + timeout;
    let request = req.encode()?;
    loop {
        let replies = session
            .get(JOIN_KEY)
            .payload(request.clone())
            .timeout(Duration::from_secs(2))
            .wait()
            .map_err(|e| anyhow!("join query: {e}"))?;
        // No queryable yet (the main host still starting): no reply at all.
        while let Ok(r) = replies.recv() {
            match r.result() {
                Ok(sample) => {
                    let bytes = sample.payload().to_bytes();
                    return JoinReply::decode(&bytes)
                        .map_err(|e| anyhow!("the main host's answer is unreadable: {e}"));
                }
                Err(e) => tracing::warn!("join error reply: {:?}", e.payload().to_bytes()),
            }
        }
        if Instant::now() > until {
            bail!("no main host answered within {timeout:?}");
        }
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn door() -> Door {
        Door {
            run: "swarmpass_1_".into(),
            scenario: String::new(),
            clock: ClockMode::Lockstep,
            build_id: 7,
            expected: vec!["b".into()],
            joined: BTreeSet::new(),
            dir: std::env::temp_dir().join(format!("swarmpass-door-{}", std::process::id())),
        }
    }

    fn ask(d: &mut Door, host: &str, version: u16, build_id: u64, mixed: bool) -> JoinReply {
        let req = JoinRequest {
            wire_version: version,
            build_id,
            host: host.into(),
            allow_mixed_builds: mixed,
        };
        d.answer(&req.encode().unwrap())
    }

    fn refused(r: JoinReply) -> String {
        match r {
            JoinReply::Refused(why) => why,
            other => panic!("accepted: {other:?}"),
        }
    }

    #[test]
    fn strangers_are_refused_and_the_expected_host_joins_once() {
        let mut d = door();
        assert!(refused(ask(&mut d, "c", wire::VERSION, 7, false)).contains("no host \"c\""));
        assert!(refused(ask(&mut d, "b", wire::VERSION + 1, 7, false)).contains("wire version"));
        assert!(
            refused(ask(&mut d, "b", wire::VERSION, 8, false)).contains("--allow-mixed-builds")
        );
        assert!(refused(d.answer(b"hello")).contains("not a join"));
        assert!(d.joined.is_empty(), "a refused peer changes nothing");
        assert!(matches!(
            ask(&mut d, "b", wire::VERSION, 8, true),
            JoinReply::Accepted(_)
        ));
        assert!(refused(ask(&mut d, "b", wire::VERSION, 7, false)).contains("already joined"));
        let _ = std::fs::remove_dir_all(&d.dir);
    }
}
