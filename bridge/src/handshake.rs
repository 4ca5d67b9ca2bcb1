//! The join handshake: a joining host's bridge asks the main host's bridge
//! (a Zenoh query on [`JOIN_KEY`]) with its wire version, its
//! build and its name; the main host answers with the scenario as flown, or
//! refuses with a reason the joining side prints. A refused peer changes
//! nothing of the run.

use std::collections::BTreeSet;
use std::path::PathBuf;
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use shared::clock::ClockMode;
use shared::wire::{self, JoinReply, JoinRequest, Welcome, WireError};
use zenoh::{Session, Wait};

use crate::error::BridgeError;
use crate::transport::TransportError;
use crate::transport::zenoh::JOIN_KEY;

/// What the main host accepts.
pub(crate) struct Door {
    pub(crate) run: String,
    pub(crate) scenario: String,
    pub(crate) clock: ClockMode,
    pub(crate) build_id: u64,
    /// The hosts the scenario names, other than main.
    pub(crate) expected: Vec<String>,
    pub(crate) joined: BTreeSet<String>,
    /// Where each joined host is recorded (`<run dir>/hosts/<host>.joined`).
    pub(crate) dir: PathBuf,
}

impl Door {
    /// The answer to `bytes`; a host accepted is recorded as joined.
    pub(crate) fn answer(&mut self, bytes: &[u8]) -> JoinReply {
        let req = match JoinRequest::decode(bytes) {
            Ok(r) => r,
            Err(e) => return unreadable(&e),
        };
        if let Some(why) = self.refusal(&req) {
            tracing::warn!(host = req.host, "join refused: {why}");
            return JoinReply::Refused(why);
        }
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

/// The refusal of a request that does not read as this version's.
fn unreadable(e: &WireError) -> JoinReply {
    let why = match e {
        WireError::Version { got } => format!(
            "the joining host speaks wire version {got}, this run speaks {}",
            wire::VERSION
        ),
        e => format!("not a join request: {e}"),
    };
    tracing::warn!("join refused: {why}");
    JoinReply::Refused(why)
}

/// Opens the door on `session`: answers every join query while it lives.
pub(crate) fn serve(
    session: &Session,
    door: Arc<Mutex<Door>>,
) -> Result<zenoh::query::Queryable<()>, BridgeError> {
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
        .map_err(|e| TransportError::zenoh(format!("declaring {JOIN_KEY}"), e).into())
}

/// Asks the main host on `session` to join with `req`, retrying until it
/// answers or `timeout` passes.
pub(crate) fn ask(
    session: &Session,
    req: &JoinRequest,
    timeout: Duration,
) -> Result<JoinReply, BridgeError> {
    let until = Instant::now() + timeout;
    let request = req.encode()?;
    loop {
        let replies = session
            .get(JOIN_KEY)
            .payload(request.clone())
            .timeout(Duration::from_secs(2))
            .wait()
            .map_err(|e| TransportError::zenoh("join query", e))?;
        // No queryable yet (the main host still starting): no reply at all.
        while let Ok(r) = replies.recv() {
            match r.result() {
                Ok(sample) => {
                    let bytes = sample.payload().to_bytes();
                    return JoinReply::decode(&bytes).map_err(BridgeError::Unreadable);
                }
                Err(e) => tracing::warn!("join error reply: {:?}", e.payload().to_bytes()),
            }
        }
        if Instant::now() > until {
            return Err(BridgeError::NoAnswer(timeout));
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
