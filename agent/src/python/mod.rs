//! A swarm method written in Python (docs/adding-a-method.md, "Your
//! method in Python"): the agent starts one Python child running the
//! runner (`runtime/python/swarmpass.py`) and answers the [`Method`] calls
//! with it, one round trip for `observe` + `beacon`, one for `decide` +
//! `failure`, every number as its 8 bytes. The step protocol, the radio,
//! faults and recording stay the agent's: a Python vehicle is a vehicle
//! like any other. Why one child per agent, and what it costs:
//! ARCHITECTURE.md, "Python methods".

pub(crate) mod child;
pub(crate) mod codec;
#[cfg(test)]
mod tests;

use std::path::{Path, PathBuf};

use model::scenario::{PythonSpec, Scenario};
use nalgebra::Vector3;
use runtime::signal::Termination;
use shared::clock::ClockMode;
use shared::msg::{Beacon, BeaconFlags, Failure, LidarScan};

use child::{ChildError, PythonChild};
use codec::{FrameKind, PyFrame, ScanMount};
use model::method::{Method, Own};
use model::neighbours::Neighbours;

/// What a Python method is started with beyond the scenario.
#[derive(Debug, Clone)]
pub struct PythonSetup {
    /// The Python source.
    pub source: PathBuf,
    /// The scenario file this agent read, and its text (handed to the
    /// class as a dict).
    pub scenario_file: PathBuf,
    pub scenario_text: String,
    /// Where the words of the method's failure go for the recorder
    /// (`logs/agent-<id>.why`), if anywhere.
    pub last_words: Option<PathBuf>,
    /// Who this vehicle hears.
    pub neighbours: Vec<u32>,
}

/// Why a Python method could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("the scenario has no [python] table")]
    NoTable,
    #[error("the scenario is not valid TOML for the method's dict: {0}")]
    Scenario(#[from] toml::de::Error),
    #[error("agent {id}'s method {words}")]
    Failed { id: u32, words: String },
    #[error(transparent)]
    Child(#[from] ChildError),
}

pub struct PythonMethod {
    id: u32,
    child: Option<PythonChild>,
    frame: PyFrame,
    reply: Vec<u8>,
    mount: ScanMount,
    /// Whether the method looks at scans (`scans = False` in Python: none
    /// is sent).
    scans: bool,
    /// What `beacon` answers: the runner's reply to this step's observe.
    beacon: Beacon,
    /// Why the method cannot go on, in the words of the run's outcome
    /// (after `agent <id>'s method`); the child is gone by then.
    failed: Option<String>,
    last_words: Option<PathBuf>,
}

impl PythonMethod {
    /// Starts vehicle `id`'s Python method and makes its instance.
    pub fn start(
        s: &Scenario,
        id: u32,
        clock: ClockMode,
        setup: &PythonSetup,
    ) -> Result<Self, StartError> {
        let spec = s.python.as_ref().ok_or(StartError::NoTable)?.get_ref();
        let term = Termination::install().map_err(|e| ChildError::Ended(e.to_string()))?;
        let child = PythonChild::start(
            &setup.source,
            spec.class.get_ref(),
            &setup.scenario_file,
            term,
        )?;
        let mut m = Self {
            id,
            child: Some(child),
            frame: PyFrame::default(),
            reply: Vec::new(),
            mount: ScanMount::new(&s.lidar),
            scans: true,
            beacon: Beacon::default(),
            failed: None,
            last_words: setup.last_words.clone(),
        };
        let init = init_json(s, id, clock, spec, setup)?;
        m.frame.start(FrameKind::Init);
        m.frame.bytes(init.as_bytes());
        match m.ask()? {
            Some(FrameKind::Ready) => {
                m.scans = m.reply.first() != Some(&0);
                Ok(m)
            }
            _ => Err(StartError::Failed {
                id,
                words: m.failed.clone().unwrap_or_default(),
            }),
        }
    }

    /// Sends the frame built in `self.frame`; the reply's kind, or `None`
    /// once the method has failed (its words kept, the child gone).
    fn ask(&mut self) -> Result<Option<FrameKind>, ChildError> {
        let Some(child) = &mut self.child else {
            return Ok(None);
        };
        let answer = child.ask(self.frame.finish(), &mut self.reply);
        match answer {
            Ok(FrameKind::ErrorReply) => {
                let words = error_words(&self.reply);
                self.fail(words);
                Ok(None)
            }
            Ok(kind) => Ok(Some(kind)),
            Err(ChildError::Terminated) => {
                self.child = None;
                Err(ChildError::Terminated)
            }
            Err(e) => {
                self.fail(e.to_string());
                Ok(None)
            }
        }
    }

    /// The method cannot go on: says so in the log and where the recorder
    /// reads it, and ends the child.
    fn fail(&mut self, words: String) {
        tracing::error!(agent = self.id, "method {words}");
        if let Some(path) = &self.last_words
            && let Err(e) = std::fs::write(path, &words)
        {
            tracing::warn!(agent = self.id, "cannot write {}: {e}", path.display());
        }
        self.failed = Some(words);
        if let Some(mut c) = self.child.take() {
            c.kill();
        }
    }

    /// A reply of the wrong kind or shape: the runner and the agent
    /// disagree on the frames (a runner of another build).
    fn garbled(&mut self, what: &str) {
        self.fail(format!("sent a {what} the agent cannot read"));
    }

    /// The beacon of a vehicle whose method failed: where it is, holding.
    fn failed_beacon(own: &Own) -> Beacon {
        Beacon {
            flags: BeaconFlags::FAILED | BeaconFlags::HOLDING,
            failure: Failure::Method as u32,
            position: shared::msg::a3(&own.position),
            velocity: shared::msg::a3(&own.velocity),
            gap_m: f64::INFINITY,
            reference_step: u64::MAX,
            ..Default::default()
        }
    }
}

/// The dict the class is made with (`swarmpass.Setup`), as JSON: serde's
/// shortest round-trip numbers, which Python's `json` reads back exactly.
fn init_json(
    s: &Scenario,
    id: u32,
    clock: ClockMode,
    spec: &PythonSpec,
    setup: &PythonSetup,
) -> Result<String, StartError> {
    let scenario: toml::Table = toml::from_str(&setup.scenario_text)?;
    let clock = match clock {
        ClockMode::Lockstep => "lockstep",
        ClockMode::Realtime => "realtime",
    };
    let value = serde_json::json!({
        "id": id,
        "settings": spec.settings,
        "scenario": scenario,
        "dt": s.dt,
        "clock": clock,
        "neighbours": setup.neighbours,
    });
    Ok(value.to_string())
}

/// The words of an error frame (`{"words": ..., "detail": ...}`).
fn error_words(reply: &[u8]) -> String {
    serde_json::from_slice::<serde_json::Value>(reply)
        .ok()
        .and_then(|v| v.get("words")?.as_str().map(str::to_string))
        .unwrap_or_else(|| "failed (its error could not be read)".into())
}

impl Method for PythonMethod {
    fn observe(
        &mut self,
        own: &Own,
        scan: Option<&LidarScan>,
        n: &Neighbours,
        goals: &[Vector3<f64>],
    ) {
        self.frame.start(FrameKind::Observe);
        self.frame.own(own);
        self.frame
            .scan(scan.filter(|_| self.scans), own, &self.mount);
        self.frame.neighbours(n);
        self.frame.goals(goals);
        match self.ask() {
            Ok(Some(FrameKind::BeaconReply)) => match codec::read_beacon(&self.reply) {
                Some(b) => self.beacon = b,
                None => self.garbled("beacon"),
            },
            Ok(Some(_)) => self.garbled("reply to observe"),
            Ok(None) | Err(_) => {}
        }
        if self.failed.is_some() || self.child.is_none() {
            self.beacon = Self::failed_beacon(own);
        }
    }

    fn beacon(&self, _own: &Own) -> Beacon {
        self.beacon
    }

    fn decide(&mut self, own: &Own, n: &Neighbours, goals: &[Vector3<f64>]) -> Vector3<f64> {
        self.frame.start(FrameKind::Decide);
        self.frame.own(own);
        self.frame.neighbours(n);
        self.frame.goals(goals);
        match self.ask() {
            Ok(Some(FrameKind::CommandReply)) => match codec::read_command(&self.reply) {
                Some((v, None)) => return v,
                Some((_, Some(why))) => self.fail(format!("gave up at step {}: {why}", own.step)),
                None => self.garbled("command"),
            },
            Ok(Some(_)) => self.garbled("reply to decide"),
            Ok(None) | Err(_) => {}
        }
        Vector3::zeros()
    }

    fn failure(&self) -> Option<&str> {
        self.failed.as_deref()
    }
}

/// The Python source vehicle `id`'s agent runs: `explicit` (the
/// orchestrator's `--python-file`, the original beside the scenario as
/// written, since agents read the run directory's copy), else `[python]
/// file` beside `scenario_file`.
pub fn source_of(s: &Scenario, scenario_file: &Path, explicit: Option<&Path>) -> Option<PathBuf> {
    explicit
        .map(Path::to_path_buf)
        .or_else(|| Some(s.python.as_ref()?.get_ref().source(scenario_file)))
}

/// The method vehicle `id` flies: a Python one started here with `python`
/// (a process of its own, which the pure [`model::registry`] does not
/// start), any other from the registry.
pub fn build(
    s: &Scenario,
    id: u32,
    clock: ClockMode,
    python: Option<&PythonSetup>,
) -> Result<Box<dyn Method>, model::registry::MethodError> {
    match python.filter(|_| s.flies_python(id)) {
        Some(setup) => Ok(Box::new(PythonMethod::start(s, id, clock, setup)?)),
        None => model::registry::build(s, id, clock),
    }
}
