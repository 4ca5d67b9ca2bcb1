//! Two hosts on one machine: each a Linux network namespace of its own,
//! joined by a veth pair; host b's processes also get a mount namespace
//! with private tmpfs on /dev/shm and /tmp, so only the veth carries what
//! crosses hosts. Needs root (CAP_SYS_ADMIN); [`Namespaces::create`] says
//! why not where it cannot. The soak flies its two-host runs here, and the
//! multi-host tests theirs.
//!
//! One pair at a time per machine ([`TURN_FILE`]): with two pairs flying at
//! once on a loaded 2-core machine, now and then a joined host's agents
//! never reached the main host as ready (`not ready after 90s`, a few runs
//! in a hundred; the cause is not found). Two real machines share no
//! kernel, so this limits the stand-in, not the bridge.

use std::fs::File;
use std::path::Path;
use std::process::Command;
use std::sync::atomic::{AtomicU32, Ordering};

/// Why two hosts cannot be made here.
#[derive(Debug, thiserror::Error)]
pub enum HostsError {
    #[error("not root: network namespaces need CAP_SYS_ADMIN")]
    NotRoot,
    #[error("`ip {args}`: {why}")]
    Ip { args: String, why: String },
    #[error("waiting for the turn of two hosts on this machine ({TURN_FILE}): {0}")]
    Turn(std::io::Error),
}

/// Locked while a pair of namespaced hosts exists on this machine.
pub const TURN_FILE: &str = "/run/swarmpass-two-hosts.lock";

/// Two namespaced hosts, `main` and `b`, removed on drop.
#[derive(Debug)]
pub struct Namespaces {
    main: String,
    b: String,
    /// The main host's address on the veth.
    main_ip: String,
    /// This pair's turn: the lock on [`TURN_FILE`], released on drop,
    /// after the namespaces are deleted.
    _turn: File,
}

static NEXT: AtomicU32 = AtomicU32::new(0);

fn ip(args: &[&str]) -> Result<String, HostsError> {
    let failed = |why: String| HostsError::Ip {
        args: args.join(" "),
        why,
    };
    let out = Command::new("ip")
        .args(args)
        .output()
        .map_err(|e| failed(e.to_string()))?;
    if out.status.success() {
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    } else {
        Err(failed(String::from_utf8_lossy(&out.stderr).trim().into()))
    }
}

impl Namespaces {
    /// Two fresh namespaces, named after this process and a counter.
    pub fn create() -> Result<Self, HostsError> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err(HostsError::NotRoot);
        }
        let turn = take_turn()?;
        let n = NEXT.fetch_add(1, Ordering::SeqCst);
        // The maker's pid, whole, so that a dead maker's namespaces can be
        // told apart (`stale`); at most 7 + 1 + 4 characters, which keeps
        // `va<tag>` within a device name's 15.
        let tag = format!("{}-{}", std::process::id(), n % 10_000);
        let subnet = 10 + (std::process::id() + n * 7) % 200;
        let h = Self {
            main: format!("spm{tag}"),
            b: format!("spb{tag}"),
            main_ip: format!("10.214.{subnet}.1"),
            _turn: turn,
        };
        let (va, vb) = (format!("va{tag}"), format!("vb{tag}"));
        let b_ip = format!("10.214.{subnet}.2/24");
        let main_cidr = format!("{}/24", h.main_ip);
        ip(&["netns", "add", &h.main])?;
        ip(&["netns", "add", &h.b])?;
        for step in [
            vec!["link", "add", &va, "type", "veth", "peer", "name", &vb],
            vec!["link", "set", &va, "netns", &h.main],
            vec!["link", "set", &vb, "netns", &h.b],
            vec!["-n", &h.main, "addr", "add", &main_cidr, "dev", &va],
            vec!["-n", &h.b, "addr", "add", &b_ip, "dev", &vb],
            vec!["-n", &h.main, "link", "set", &va, "up"],
            vec!["-n", &h.b, "link", "set", &vb, "up"],
            vec!["-n", &h.main, "link", "set", "lo", "up"],
            vec!["-n", &h.b, "link", "set", "lo", "up"],
        ] {
            ip(&step)?;
        }
        Ok(h)
    }

    /// Where `up --listen` listens and `join` dials.
    pub fn endpoint(&self) -> String {
        format!("tcp/{}:7447", self.main_ip)
    }

    /// `orchestrator` run on the main host (`ip netns exec` execs it, so
    /// the child's pid is the orchestrator's).
    pub fn on_main(&self, orchestrator: &Path) -> Command {
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", &self.main]).arg(orchestrator);
        cmd
    }

    /// The shell command line `line` run on host b, with a /dev/shm and a
    /// /tmp of its own; the folders in `keep` (the binaries, the run
    /// directories) stay visible at the same paths.
    pub fn on_b(&self, keep: &[&Path], line: &str) -> Command {
        let sh = format!(
            "mount -t tmpfs tmpfs /dev/shm && {} && exec {line}",
            private_tmp(keep)
        );
        let mut cmd = Command::new("ip");
        cmd.args(["netns", "exec", &self.b, "unshare", "-m", "sh", "-c", &sh]);
        cmd
    }

    /// Processes still in either namespace.
    pub fn pids(&self) -> Vec<u32> {
        [&self.main, &self.b]
            .into_iter()
            .filter_map(|ns| ip(&["netns", "pids", ns]).ok())
            .flat_map(|out| {
                out.split_whitespace()
                    .filter_map(|p| p.parse().ok())
                    .collect::<Vec<u32>>()
            })
            .collect()
    }
}

/// Shell commands giving a host a /tmp of its own. A folder of `keep` under
/// /tmp (a CI clone may be there) stays visible at the same path: the
/// private tmpfs is staged in the new /dev/shm, the folder bound into it,
/// and the whole moved onto /tmp.
fn private_tmp(keep: &[&Path]) -> String {
    // A folder inside another kept one is kept with it.
    let outer = |k: &&&Path| !keep.iter().any(|o| o != *k && k.starts_with(o));
    let keep: Vec<&Path> = keep
        .iter()
        .filter(outer)
        .filter_map(|k| k.strip_prefix("/tmp").ok())
        .filter(|k| !k.as_os_str().is_empty())
        .collect();
    if keep.is_empty() {
        return "mount -t tmpfs tmpfs /tmp".into();
    }
    let stage = "/dev/shm/.host-tmp";
    let mut sh = format!("mkdir {stage} && mount -t tmpfs tmpfs {stage}");
    for rel in keep {
        let rel = rel.display();
        sh += &format!(" && mkdir -p {stage}/{rel} && mount --bind /tmp/{rel} {stage}/{rel}");
    }
    sh + &format!(" && mount --move {stage} /tmp && rmdir {stage}")
}

/// Waits until no other pair of hosts exists on this machine, and holds
/// the turn until the returned file is closed (a process that dies
/// releases it with its files).
fn take_turn() -> Result<File, HostsError> {
    let file = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(TURN_FILE)
        .map_err(HostsError::Turn)?;
    file.lock().map_err(HostsError::Turn)?;
    Ok(file)
}

/// The pid of the process that made namespace `name` (`spm<pid>-<n>` or
/// `spb<pid>-<n>`), if it is one of ours.
fn maker(name: &str) -> Option<u32> {
    let rest = name
        .strip_prefix("spm")
        .or_else(|| name.strip_prefix("spb"))?;
    let (pid, n) = rest.split_once('-')?;
    n.parse::<u32>().ok()?;
    pid.parse().ok()
}

/// Removes the namespaces of makers that died without removing them (a
/// soak killed mid-run): those whose maker is gone and which hold no
/// process. Returns how many; 0 where `ip` cannot list them (not root).
pub fn remove_stale() -> usize {
    let Ok(list) = ip(&["netns", "list"]) else {
        return 0;
    };
    let alive = |pid: u32| Path::new(&format!("/proc/{pid}")).exists();
    let stale: Vec<&str> = list
        .lines()
        .filter_map(|l| l.split_whitespace().next())
        .filter(|name| maker(name).is_some_and(|pid| !alive(pid)))
        .filter(|name| ip(&["netns", "pids", name]).is_ok_and(|p| p.trim().is_empty()))
        .collect();
    for name in &stale {
        let _ = ip(&["netns", "del", name]);
        tracing::info!(name, "removed a dead soak's network namespace");
    }
    stale.len()
}

impl Drop for Namespaces {
    fn drop(&mut self) {
        // Deleting a namespace deletes its end of the veth, and so the pair.
        let _ = ip(&["netns", "del", &self.main]);
        let _ = ip(&["netns", "del", &self.b]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_namespace_names_its_maker_and_others_are_not_ours() {
        assert_eq!(maker("spm3088012-0"), Some(3088012));
        assert_eq!(maker("spb17-42"), Some(17));
        assert_eq!(maker("spm3088012"), None, "no counter: not of this build");
        assert_eq!(maker("netns-of-someone"), None);
        assert_eq!(maker("spx12-1"), None);
    }

    #[test]
    fn only_folders_under_tmp_are_bound_into_the_private_tmp() {
        assert_eq!(
            private_tmp(&[Path::new("/work/x")]),
            "mount -t tmpfs tmpfs /tmp"
        );
        let sh = private_tmp(&[Path::new("/tmp/ci/clone"), Path::new("/work/bin")]);
        assert!(
            sh.contains("mount --bind /tmp/ci/clone /dev/shm/.host-tmp/ci/clone"),
            "{sh}"
        );
        assert!(!sh.contains("/work/bin"), "{sh}");
        let nested = private_tmp(&[Path::new("/tmp/ci"), Path::new("/tmp/ci/target")]);
        assert_eq!(nested.matches("mount --bind").count(), 1, "{nested}");
        assert!(sh.ends_with("mount --move /dev/shm/.host-tmp /tmp && rmdir /dev/shm/.host-tmp"));
    }
}
