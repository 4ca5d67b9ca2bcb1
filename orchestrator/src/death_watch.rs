//! Telling a run at once that one of its processes died.
//!
//! iceoryx2 announces a death (its notifier-dead event, `PEER_DIED` in every
//! inbox the dead process could ring) only when somebody removes what the
//! dead node left. A survivor would have to list every node of the run to
//! find it, so it would notice late. The orchestrator is the parent of every
//! process and learns of a death from the kernel at once (a pidfd per
//! child, readable when the child exits): this thread then removes the dead
//! agent's node through one small service of its own, which rings its
//! neighbours and the world within a fraction of a control period. They
//! still judge for themselves who is gone (`runtime::ipc::Feed::orphaned`):
//! the orchestrator tells them nothing but what iceoryx2 would.

use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::{Context, Result};
use iceoryx2::prelude::*;
use runtime::ipc::{self, Doorbell, Svc, Wake};
use shared::msg::Command;
use shared::topic::Topics;

/// How often the watcher looks at its stop flag.
const POLL: Duration = Duration::from_millis(100);

/// A process to watch: who it is, and the pidfd that says when it exits.
struct Watched {
    who: Whom,
    fd: OwnedFd,
}

/// Whose death it is: an agent's node is removed through its command
/// topic; the world's (rare) through a listing of every node.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Whom {
    World,
    Agent(u32),
}

/// Whom to ring once a dead agent's node is gone: the world and the dead
/// agent's neighbours (`ringing[id]`).
pub(crate) struct Mourners {
    pub topics: Topics,
    pub neighbours: Vec<Vec<u32>>,
}

/// The watching thread; stops (and is joined) when dropped.
pub(crate) struct DeathWatch {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl DeathWatch {
    /// Watches `pids` of the run whose iceoryx2 config is `cfg`.
    pub(crate) fn start(cfg: Config, mourners: Mourners, pids: &[(Whom, u32)]) -> Result<Self> {
        let watched = pids
            .iter()
            .map(|&(who, pid)| {
                pidfd(pid)
                    .map(|fd| Watched { who, fd })
                    .with_context(|| format!("watching {who:?} (pid {pid})"))
            })
            .collect::<Result<Vec<_>>>()?;
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("death-watch".into())
            .spawn(move || watch(&cfg, &mourners, watched, &flag))
            .context("starting the death watch")?;
        Ok(Self {
            stop,
            thread: Some(thread),
        })
    }
}

impl Drop for DeathWatch {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn pidfd(pid: u32) -> std::io::Result<OwnedFd> {
    // SAFETY: a plain system call; the result is checked before use.
    let fd = unsafe { libc::syscall(libc::SYS_pidfd_open, pid as libc::pid_t, 0) };
    if fd < 0 {
        return Err(std::io::Error::last_os_error());
    }
    // SAFETY: `fd` is a fresh descriptor that nothing else owns.
    Ok(unsafe { OwnedFd::from_raw_fd(fd as i32) })
}

fn watch(cfg: &Config, mourners: &Mourners, mut watched: Vec<Watched>, stop: &AtomicBool) {
    let node = match ipc::node(cfg, "death-watch") {
        Ok(n) => n,
        Err(e) => {
            tracing::warn!("no death watch: {e}");
            return;
        }
    };
    while !stop.load(Ordering::Relaxed) && !watched.is_empty() {
        for who in exited(&mut watched) {
            clean_up(&node, cfg, mourners.topics, who);
            if let Whom::Agent(id) = who {
                tell(&node, mourners, id);
            }
        }
    }
}

/// Blocks up to [`POLL`] for exits; returns (and stops watching) who exited.
fn exited(watched: &mut Vec<Watched>) -> Vec<Whom> {
    let mut fds: Vec<libc::pollfd> = watched
        .iter()
        .map(|w| libc::pollfd {
            fd: w.fd.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        })
        .collect();
    // SAFETY: `fds` is a valid array of `fds.len()` pollfd structs.
    let n = unsafe {
        libc::poll(
            fds.as_mut_ptr(),
            fds.len() as libc::nfds_t,
            POLL.as_millis() as i32,
        )
    };
    if n <= 0 {
        return Vec::new();
    }
    let mut out = Vec::new();
    let mut i = 0;
    watched.retain(|w| {
        let done = fds[i].revents != 0;
        i += 1;
        if done {
            out.push(w.who);
        }
        !done
    });
    out
}

fn clean_up(node: &Node<Svc>, cfg: &Config, topics: Topics, who: Whom) {
    let removed = match who {
        Whom::Agent(id) => ipc::clean_up_after::<Command>(node, &topics.command(id)),
        Whom::World => {
            let _ = ipc::node_liveness(cfg, ipc::Cleanup::Remove);
            Ok(0)
        }
    };
    match removed {
        Ok(n) => tracing::debug!(?who, removed = n, "a process exited: cleaned up after it"),
        Err(e) => tracing::warn!(?who, "cleaning up after a dead process: {e}"),
    }
}

/// Rings `PEER_DIED` in the inboxes of the world and of agent `id`'s
/// neighbours once its node is gone. iceoryx2 rang them already, but from
/// inside the clean-up, possibly before the dead agent's topics lost their
/// publishers: whoever looked then found nothing, and looks again now.
fn tell(node: &Node<Svc>, mourners: &Mourners, id: u32) {
    let t = mourners.topics;
    let row = mourners
        .neighbours
        .get(id as usize)
        .map_or(&[][..], Vec::as_slice);
    let inboxes = row
        .iter()
        .map(|&j| t.agent_inbox(j))
        .chain([t.world_inbox()]);
    for inbox in inboxes {
        match Doorbell::open(node, &inbox) {
            Ok(bell) => bell.ring(Wake::PeerDied),
            Err(e) => tracing::debug!("not ringing {}: {e}", inbox.name),
        }
    }
}
