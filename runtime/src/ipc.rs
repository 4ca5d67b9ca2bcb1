//! iceoryx2 plumbing every process shares: the per-run configuration, nodes,
//! typed ports with the right limits, inbox events and node liveness.
//!
//! A run is isolated by its own `global.prefix` (a mere service-name
//! prefix would still share node lists and cleanup between runs).

use std::collections::HashMap;
use std::path::Path;
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::Path as IoxPath;
use iceoryx2::prelude::*;

use thiserror::Error;

use shared::topic::{Limits, Topic};

/// How long one wait blocks at most before a process re-checks signals
/// and liveness: bounds how long a dead peer can hold anyone up, and how
/// late Ctrl-C is noticed.
pub const WAIT_SLICE: Duration = Duration::from_millis(50);

/// Lock-step: how long a peer may keep a process waiting before it asks
/// whether the peer's process still lives, unless a death was signalled.
/// Listing the run's nodes costs a file read per node, and a step of a
/// large swarm on two cores legitimately takes longer than a
/// [`WAIT_SLICE`] (about 120 ms at 1024 vehicles), so a slow step must not
/// set every process listing them.
pub const SUSPECT_AFTER: Duration = Duration::from_secs(1);

/// The iceoryx2 service flavour of every swarmpass process.
pub type Svc = ipc::Service;

/// Errors of the IPC layer, naming the service or node concerned.
#[derive(Debug, Error)]
pub enum IpcError {
    #[error("iceoryx2 config {path}: {reason}")]
    Config { path: String, reason: String },
    #[error("node {node}: {reason}")]
    Node { node: String, reason: String },
    #[error("service {service}: {reason}")]
    Service { service: String, reason: String },
}

fn service_err(topic: &Topic, e: impl std::fmt::Debug) -> IpcError {
    IpcError::Service {
        service: topic.name.clone(),
        reason: format!("{e:?}"),
    }
}

/// Where a run keeps its iceoryx2 files (node and service descriptions):
/// a directory of its own on tmpfs. Its own, so a node listing reads only
/// this run's nodes and clean-up removes one directory; on tmpfs, because
/// iceoryx2 syncs every such file it writes, which on a disk made start-up
/// take seconds at a few hundred vehicles (shared-memory segments live in
/// `/dev/shm` anyway). Not in `/dev/shm` itself: iceoryx2 takes every
/// entry there that starts with the run's prefix for one of its segments.
/// Named by the orchestrator's pid, short, because event sockets live
/// there under their prefixed names and a socket path has 108 bytes at
/// most; the run's latency baseline shares it.
pub fn run_root(prefix: &str) -> std::path::PathBuf {
    let name = shared::run::orchestrator_of(prefix)
        .map_or_else(|| prefix.to_string(), |pid| pid.to_string());
    runs_root().join(name)
}

/// Where every run's [`run_root`] is: one directory per user, so that no
/// user's runs can be read or touched by another (the orchestrator creates
/// it owner-only, see [`make_private_dir`]).
pub fn runs_root() -> std::path::PathBuf {
    // SAFETY: getuid has no preconditions and cannot fail.
    let uid = unsafe { libc::getuid() };
    Path::new("/dev/shm").join(format!("swarmpass-{uid}"))
}

/// Creates `dir` (and its parents) readable, writable and searchable by
/// its owner only.
pub fn make_private_dir(dir: &Path) -> std::io::Result<()> {
    use std::os::unix::fs::{DirBuilderExt, PermissionsExt};
    std::fs::DirBuilder::new()
        .recursive(true)
        .mode(0o700)
        .create(dir)?;
    std::fs::set_permissions(dir, std::fs::Permissions::from_mode(0o700))
}

/// The iceoryx2 configuration of one run: its own prefix and root, small
/// expired-connection buffers (iceoryx2's default of 128 costs ~485 KiB a
/// subscriber, measured), and no implicit dead-node scans. Each of those
/// scans reads every node of the run, so with one on every node creation,
/// destruction and service open, start-up grew with N². Dead nodes are
/// cleaned up on purpose instead: by the world and the orchestrator when a
/// process dies ([`Obituaries::removing_the_dead`]), and by `up` for runs
/// whose orchestrator died.
pub fn run_config(prefix: &str) -> Result<Config, IpcError> {
    let mut cfg = Config::default();
    cfg.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| IpcError::Config {
        path: "global.prefix".into(),
        reason: format!("{prefix:?} is not a valid file name prefix: {e:?}"),
    })?;
    let root = format!("{}/", run_root(prefix).display());
    let root = IoxPath::new(root.as_bytes()).map_err(|e| IpcError::Config {
        path: "global.root-path".into(),
        reason: format!("{root:?} is not a valid path: {e:?}"),
    })?;
    cfg.global.set_root_path(&root);
    cfg.global.service.cleanup_dead_nodes_on_open = false;
    cfg.global.node.cleanup_dead_nodes_on_creation = false;
    cfg.global.node.cleanup_dead_nodes_on_destruction = false;
    // Hundreds of processes open the same services at once on two cores:
    // one creating a service may take longer than the default second.
    cfg.global.creation_timeout = CREATION_TIMEOUT;
    cfg.defaults
        .publish_subscribe
        .subscriber_expired_connection_buffer = 4;
    Ok(cfg)
}

/// How long a process waits for a service another is still creating.
const CREATION_TIMEOUT: Duration = Duration::from_secs(10);

/// Writes `cfg` as TOML where iceoryx2's own CLI looks for it when started in
/// `run_dir` (`config/iceoryx2.toml`), and returns that path.
pub fn write_config(cfg: &Config, run_dir: &Path) -> Result<std::path::PathBuf, IpcError> {
    let dir = run_dir.join("config");
    let path = dir.join("iceoryx2.toml");
    let err = |reason: String| IpcError::Config {
        path: path.display().to_string(),
        reason,
    };
    std::fs::create_dir_all(&dir).map_err(|e| err(e.to_string()))?;
    let text = toml::to_string(cfg).map_err(|e| err(e.to_string()))?;
    std::fs::write(&path, text).map_err(|e| err(e.to_string()))?;
    Ok(path)
}

/// Reads a run's iceoryx2 configuration written by [`write_config`].
pub fn load_config(path: &Path) -> Result<Config, IpcError> {
    let text = std::fs::read_to_string(path).map_err(|e| IpcError::Config {
        path: path.display().to_string(),
        reason: e.to_string(),
    })?;
    toml::from_str(&text).map_err(|e| IpcError::Config {
        path: path.display().to_string(),
        reason: e.to_string(),
    })
}

/// Creates this process's node, named for people reading `iox2 node list`.
/// Signal handling stays with the process (see `runtime::signal`).
pub fn node(cfg: &Config, name: &str) -> Result<Node<Svc>, IpcError> {
    let err = |reason: String| IpcError::Node {
        node: name.into(),
        reason,
    };
    let node_name = NodeName::new(name).map_err(|e| err(format!("{e:?}")))?;
    NodeBuilder::new()
        .name(&node_name)
        .config(cfg)
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<Svc>()
        .map_err(|e| err(format!("{e:?}")))
}

type PubSubFactory<T> = iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, T, ()>;

fn pubsub<T>(node: &Node<Svc>, topic: &Topic) -> Result<PubSubFactory<T>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    pubsub_builder::<T>(node, topic)?
        .open_or_create()
        .map_err(|e| service_err(topic, e))
}

fn pubsub_builder<T>(
    node: &Node<Svc>,
    topic: &Topic,
) -> Result<iceoryx2::service::builder::publish_subscribe::Builder<T, (), Svc>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    let name = ServiceName::new(&topic.name).map_err(|e| service_err(topic, e))?;
    let l: Limits = topic.limits;
    Ok(node
        .service_builder(&name)
        .publish_subscribe::<T>()
        .max_publishers(l.publishers)
        .max_subscribers(l.subscribers)
        .max_nodes(l.nodes)
        .subscriber_max_buffer_size(l.buffer)
        .history_size(l.history)
        .enable_safe_overflow(true))
}

/// A publisher on `topic`.
pub fn publisher<T>(
    node: &Node<Svc>,
    topic: &Topic,
) -> Result<iceoryx2::port::publisher::Publisher<Svc, T, ()>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    pubsub::<T>(node, topic)?
        .publisher_builder()
        .create()
        .map_err(|e| service_err(topic, e))
}

/// A subscriber on `topic` with a buffer of `buffer` samples (at most the
/// topic's limit).
pub fn subscriber<T>(
    node: &Node<Svc>,
    topic: &Topic,
    buffer: usize,
) -> Result<iceoryx2::port::subscriber::Subscriber<Svc, T, ()>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    pubsub::<T>(node, topic)?
        .subscriber_builder()
        .buffer_size(buffer.min(topic.limits.buffer))
        .create()
        .map_err(|e| service_err(topic, e))
}

/// A subscriber that also knows whether its topic still has a publisher:
/// once iceoryx2 has cleaned up a dead process, its publishers are gone from
/// the service, so a reader learns of the death from shared memory, without
/// listing every node of the run.
pub struct Feed<T: std::fmt::Debug + ZeroCopySend + 'static> {
    service: PubSubFactory<T>,
    pub subscriber: iceoryx2::port::subscriber::Subscriber<Svc, T, ()>,
}

impl<T: std::fmt::Debug + ZeroCopySend + 'static> Feed<T> {
    /// A subscriber on `topic` with a buffer of `buffer` samples.
    pub fn open(node: &Node<Svc>, topic: &Topic, buffer: usize) -> Result<Self, IpcError> {
        let service = pubsub::<T>(node, topic)?;
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer.min(topic.limits.buffer))
            .create()
            .map_err(|e| service_err(topic, e))?;
        Ok(Self {
            service,
            subscriber,
        })
    }

    /// Whether nobody publishes on the topic any more: its publisher closed
    /// its node, or died and was cleaned up. (Before its publisher first
    /// came, too: ask only once the run has started.)
    pub fn orphaned(&self) -> bool {
        self.service.dynamic_config().number_of_publishers() == 0
    }
}

/// Removes what dead processes left in `topic`'s service (and everywhere
/// else their nodes reached), which rings `PEER_DIED` in every inbox they
/// could ring. Cheaper than [`node_liveness`]'s clean-up, which reads every
/// node of the run: this reads only the nodes of one small service. Returns
/// how many dead nodes were removed.
pub fn clean_up_after<T>(node: &Node<Svc>, topic: &Topic) -> Result<u64, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
{
    use iceoryx2::service::port_factory::PortFactory as _;
    // Open, never create: a service already gone has nothing left to clean.
    let service = pubsub_builder::<T>(node, topic)?
        .open()
        .map_err(|e| service_err(topic, e))?;
    Ok(service.try_cleanup_dead_nodes().cleanups)
}

type SliceFactory<T, H> =
    iceoryx2::service::port_factory::publish_subscribe::PortFactory<Svc, [T], H>;

fn slice_pubsub<T, H>(node: &Node<Svc>, topic: &Topic) -> Result<SliceFactory<T, H>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
    H: std::fmt::Debug + ZeroCopySend + Default + 'static,
{
    let name = ServiceName::new(&topic.name).map_err(|e| service_err(topic, e))?;
    let l = topic.limits;
    node.service_builder(&name)
        .publish_subscribe::<[T]>()
        .user_header::<H>()
        .max_publishers(l.publishers)
        .max_subscribers(l.subscribers)
        .max_nodes(l.nodes)
        .subscriber_max_buffer_size(l.buffer)
        .history_size(l.history)
        .enable_safe_overflow(true)
        .open_or_create()
        .map_err(|e| service_err(topic, e))
}

/// A publisher of `[T]` slices up to `max_len` long, with header `H`.
pub fn slice_publisher<T, H>(
    node: &Node<Svc>,
    topic: &Topic,
    max_len: usize,
) -> Result<iceoryx2::port::publisher::Publisher<Svc, [T], H>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
    H: std::fmt::Debug + ZeroCopySend + Default + 'static,
{
    slice_pubsub::<T, H>(node, topic)?
        .publisher_builder()
        .initial_max_slice_len(max_len.max(1))
        .create()
        .map_err(|e| service_err(topic, e))
}

/// A subscriber of `[T]` slices with header `H`.
pub fn slice_subscriber<T, H>(
    node: &Node<Svc>,
    topic: &Topic,
    buffer: usize,
) -> Result<iceoryx2::port::subscriber::Subscriber<Svc, [T], H>, IpcError>
where
    T: std::fmt::Debug + ZeroCopySend + 'static,
    H: std::fmt::Debug + ZeroCopySend + Default + 'static,
{
    slice_pubsub::<T, H>(node, topic)?
        .subscriber_builder()
        .buffer_size(buffer.min(topic.limits.buffer))
        .create()
        .map_err(|e| service_err(topic, e))
}

/// What rings an inbox: the event id a notifier sends, saying what
/// arrived for the inbox's owner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Wake {
    /// New state or scan from the world.
    Sensor = 1,
    /// A neighbour's beacon.
    Beacon = 2,
    /// A command from an agent (world inbox).
    Command = 3,
    /// Mission or run control from the orchestrator.
    Control = 4,
    /// Telemetry from the world (orchestrator inbox).
    Telemetry = 5,
    /// A process is ready to fly (orchestrator inbox).
    Ready = 6,
    /// The recorder's progress (world inbox).
    Progress = 7,
    /// A process that notified this inbox died (iceoryx2 dead-node cleanup).
    PeerDied = 8,
}

impl Wake {
    /// Largest event id an inbox accepts.
    const MAX_ID: usize = 15;
    /// Every wake, most urgent first ([`Wakes::most_urgent`]).
    pub const URGENCY: [Wake; 8] = [
        Wake::PeerDied,
        Wake::Control,
        Wake::Sensor,
        Wake::Beacon,
        Wake::Command,
        Wake::Progress,
        Wake::Telemetry,
        Wake::Ready,
    ];

    fn id(self) -> EventId {
        EventId::new(self as usize)
    }
}

/// The set of [`Wake`]s one wait received (empty: it timed out).
///
/// Both seams' waits (the agent's `Link::wait`, the world's `Ports::wait`)
/// report it as one `Option<Wake>`, [`Wakes::most_urgent`]: `None` when
/// nothing rang.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Wakes(u32);

impl Wakes {
    pub fn contains(self, w: Wake) -> bool {
        self.0 & (1 << w as u32) != 0
    }

    pub fn is_empty(self) -> bool {
        self.0 == 0
    }

    /// The one wake a wait reports, in the order no loop may overlook: a
    /// death, run control, sensor data, a beacon, then the rest. The caller
    /// reads every topic it waits on after any wake, so the others are
    /// not lost, only not named.
    pub fn most_urgent(self) -> Option<Wake> {
        Wake::URGENCY.into_iter().find(|w| self.contains(*w))
    }

    fn insert(&mut self, id: EventId) {
        self.0 |= 1 << id.as_value().min(31);
    }
}

fn inbox_service(
    node: &Node<Svc>,
    topic: &Topic,
) -> Result<iceoryx2::service::port_factory::event::PortFactory<Svc>, IpcError> {
    let name = ServiceName::new(&topic.name).map_err(|e| service_err(topic, e))?;
    let l = topic.limits;
    node.service_builder(&name)
        .event()
        .max_listeners(l.subscribers)
        .max_notifiers(l.publishers)
        .max_nodes(l.nodes)
        .event_id_max_value(Wake::MAX_ID)
        .notifier_dead_event(Wake::PeerDied.id())
        .open_or_create()
        .map_err(|e| service_err(topic, e))
}

/// The listener of a process's own inbox: everything that process waits for
/// wakes it through here, so one blocking wait serves all its topics.
pub struct Inbox {
    listener: Listener<Svc>,
}

impl Inbox {
    pub fn open(node: &Node<Svc>, topic: &Topic) -> Result<Self, IpcError> {
        let listener = inbox_service(node, topic)?
            .listener_builder()
            .create()
            .map_err(|e| service_err(topic, e))?;
        Ok(Self { listener })
    }

    /// What rang since the last look, without blocking (the bridge, which
    /// waits on several inboxes at once through [`Inbox::listener`]).
    pub fn take(&self) -> Wakes {
        let mut woke = Wakes::default();
        let _ = self.listener.try_wait(|a| woke.insert(a.id));
        woke
    }

    /// The listener, to attach to a waitset.
    pub fn listener(&self) -> &Listener<Svc> {
        &self.listener
    }

    /// Blocks until something arrives or `timeout` passes; returns what
    /// rang (nothing on timeout).
    pub fn wait(&self, timeout: Duration) -> Wakes {
        let mut woke = Wakes::default();
        // An interrupted wait (a signal) is a spurious wake-up: the caller
        // re-checks everything anyway.
        let _ = self.listener.timed_wait(|a| woke.insert(a.id), timeout);
        woke
    }

    /// Like [`Inbox::wait`], but returns on time: a listener's own timed
    /// wait oversleeps by several milliseconds whatever the timeout (a
    /// socket timeout in jiffies), which is a large share of a real-time
    /// period; a wait set's (epoll) is accurate to tens of microseconds.
    pub fn wait_precisely(&self, timeout: Duration) -> Wakes {
        let mut woke = Wakes::default();
        let waited = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Svc>()
            .ok()
            .and_then(|set| {
                let guard = set.attach_notification(&self.listener).ok()?;
                let _ =
                    set.wait_and_process_once_with_timeout(|_| CallbackProgression::Stop, timeout);
                drop(guard);
                Some(())
            });
        if waited.is_none() {
            // No wait set: the coarse wait still serves.
            return self.wait(timeout);
        }
        let _ = self.listener.try_wait(|a| woke.insert(a.id));
        woke
    }
}

/// A notifier on another process's inbox.
pub struct Doorbell {
    notifier: Notifier<Svc>,
}

impl Doorbell {
    pub fn open(node: &Node<Svc>, topic: &Topic) -> Result<Self, IpcError> {
        let notifier = inbox_service(node, topic)?
            .notifier_builder()
            .create()
            .map_err(|e| service_err(topic, e))?;
        Ok(Self { notifier })
    }

    /// Wakes the inbox's owner with what arrived. A missing listener is
    /// not an error: its owner may have exited.
    pub fn ring(&self, what: Wake) {
        let _ = self.notifier.notify_with_custom_event_id(what.id());
    }
}

/// Liveness of a node as iceoryx2 sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Liveness {
    Alive,
    Dead,
}

/// Who removes a dead node's resources when a listing finds it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Cleanup {
    /// Leave them: listing stays a quick read (a joined host's bridge only
    /// needs to know); a clean-up writes and syncs files, and is left to
    /// one process per host.
    #[default]
    Leave,
    /// Remove them, which also rings `PEER_DIED` in every inbox the dead
    /// node could ring (the world and the orchestrator do this).
    Remove,
}

/// The nodes of this run by name. A node that is gone (cleaned up) is absent;
/// a dead one is cleaned up here if `cleanup` says so.
pub fn node_liveness(cfg: &Config, cleanup: Cleanup) -> HashMap<String, Liveness> {
    let mut out = HashMap::new();
    let _ = Node::<Svc>::list(cfg, |state| {
        match state {
            NodeState::Alive(view) => {
                if let Some(d) = view.details() {
                    out.insert(d.name().to_string(), Liveness::Alive);
                }
            }
            NodeState::Dead(view) => {
                if let Some(d) = view.details() {
                    out.insert(d.name().to_string(), Liveness::Dead);
                }
                if cleanup == Cleanup::Remove {
                    let _ = view.try_remove_stale_resources();
                }
            }
            _ => {}
        }
        CallbackProgression::Continue
    });
    out
}

/// Whether the node `name` is known and alive in this run.
pub fn is_alive(liveness: &HashMap<String, Liveness>, name: &str) -> bool {
    liveness.get(name) == Some(&Liveness::Alive)
}

/// A peer whose process may be gone, as [`Obituaries::gone`] is asked
/// about it.
#[derive(Debug, Clone)]
pub struct Suspect<K> {
    /// How the caller names the peer.
    pub key: K,
    /// Its node's name.
    pub node: String,
    /// Whether the topic it publishes has lost its only publisher
    /// ([`Feed::orphaned`]).
    pub orphaned: bool,
}

/// Node liveness that must say "gone" twice in a row before it is believed:
/// a node list read while the machine is loaded (or while a node is being
/// cleaned up) can miss a living node once, and dropping a living agent or
/// abandoning a living world would be far worse than noticing a death one
/// wait slice later.
#[derive(Debug, Default)]
pub struct Obituaries {
    suspects: std::collections::HashSet<String>,
    /// What a listing does with the dead it finds.
    pub cleanup: Cleanup,
}

impl Obituaries {
    /// Obituaries whose listings remove what the dead left.
    pub fn removing_the_dead() -> Self {
        Self {
            cleanup: Cleanup::Remove,
            ..Default::default()
        }
    }

    /// Whether the last check saw someone gone who is not confirmed yet.
    pub fn has_suspects(&self) -> bool {
        !self.suspects.is_empty()
    }

    /// Which of `suspects` are gone. A topic whose only publisher is gone
    /// belongs to a process that is gone for certain (it closed its node,
    /// or died and was cleaned up, which is what rang `PEER_DIED`): read
    /// from shared memory, with no listing and no second look. Only when
    /// no suspect's topic is orphaned are the nodes listed ([`Self::confirm`]).
    pub fn gone<K: Copy>(&mut self, cfg: &Config, suspects: &[Suspect<K>]) -> Vec<K> {
        let orphaned: Vec<K> = suspects
            .iter()
            .filter(|s| s.orphaned)
            .map(|s| s.key)
            .collect();
        if !orphaned.is_empty() {
            return orphaned;
        }
        let names: Vec<String> = suspects.iter().map(|s| s.node.clone()).collect();
        let gone = self.confirm(cfg, &names);
        suspects
            .iter()
            .filter(|s| gone.contains(&s.node))
            .map(|s| s.key)
            .collect()
    }

    /// Which of `names` are gone, confirmed by this check and the last one.
    pub fn confirm(&mut self, cfg: &Config, names: &[String]) -> Vec<String> {
        let nodes = node_liveness(cfg, self.cleanup);
        let gone: std::collections::HashSet<String> = names
            .iter()
            .filter(|n| !is_alive(&nodes, n))
            .cloned()
            .collect();
        let confirmed: Vec<String> = names
            .iter()
            .filter(|n| gone.contains(*n) && self.suspects.contains(*n))
            .cloned()
            .collect();
        self.suspects = gone
            .into_iter()
            .filter(|n| !confirmed.contains(n))
            .collect();
        confirmed
    }
}
