//! Starting and reaping the run's processes: one world, one agent per
//! vehicle, each with its own log file in the run directory.

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, Result, bail};

/// A child process and what it is.
pub(crate) struct Proc {
    pub name: String,
    pub child: Child,
    pub exit: Option<std::process::ExitStatus>,
}

impl Proc {
    pub(crate) fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Whether it has exited (reaping it if so).
    pub(crate) fn poll(&mut self) -> Option<std::process::ExitStatus> {
        if self.exit.is_none() {
            self.exit = self.child.try_wait().ok().flatten();
        }
        self.exit
    }

    pub(crate) fn describe_exit(&self) -> String {
        match self.exit {
            None => "running".into(),
            Some(s) if s.success() => "ok".into(),
            Some(s) => match (s.code(), std::os::unix::process::ExitStatusExt::signal(&s)) {
                (Some(c), _) => shared::exit::ExitCode::from_code(c)
                    .map_or_else(|| format!("exit code {c}"), |e| e.to_string()),
                (None, Some(sig)) => format!("killed by signal {sig}"),
                _ => "unknown".into(),
            },
        }
    }
}

/// Where the `world` and `agent` binaries are: `--bin-dir`, else beside
/// this executable.
pub(crate) fn bin_dir(explicit: Option<&Path>) -> Result<PathBuf> {
    if let Some(d) = explicit {
        return Ok(d.to_path_buf());
    }
    let exe = std::env::current_exe().context("locating the orchestrator executable")?;
    Ok(exe.parent().map(Path::to_path_buf).unwrap_or_default())
}

/// Checks the binaries `names` exist in `dir` before anything starts,
/// naming the missing one and the command that builds it.
pub(crate) fn check_binaries(dir: &Path, names: &[&str]) -> Result<()> {
    for &name in names {
        let p = dir.join(name);
        if !p.is_file() {
            let build = match name {
                // The default build is one host's (`default-members`).
                "bridge" => "cargo build --release -p swarmpass-bridge, or --workspace",
                _ => "cargo build --release",
            };
            bail!(
                "the `{name}` binary is missing: expected it at {} (build it with `{build}`, or pass --bin-dir)",
                p.display()
            );
        }
    }
    Ok(())
}

/// Spawns `bin` with `args`, its output into `log`, killed by the kernel if
/// the orchestrator dies (PR_SET_PDEATHSIG).
pub(crate) fn spawn(name: &str, bin: &Path, args: &[String], log: &Path) -> Result<Proc> {
    let out = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let err = out.try_clone()?;
    let mut cmd = Command::new(bin);
    cmd.args(args).stdin(Stdio::null()).stdout(out).stderr(err);
    // SAFETY: prctl and close_range are async-signal-safe system calls;
    // nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            // iceoryx2 opens its files without O_CLOEXEC: without this every
            // agent inherited every port the orchestrator held when it was
            // spawned (about 4 per vehicle already started): N² open files
            // across the swarm, and start-up time growing with them.
            libc::close_range(3, u32::MAX, libc::CLOSE_RANGE_CLOEXEC as i32);
            Ok(())
        });
    }
    let child = cmd
        .spawn()
        .with_context(|| format!("starting {name} ({})", bin.display()))?;
    Ok(Proc {
        name: name.into(),
        child,
        exit: None,
    })
}

/// [`spawn`], with the child's standard output piped to this process (the
/// bridge says on it when it is ready); its errors still go to `log`.
pub(crate) fn spawn_piped(name: &str, bin: &Path, args: &[String], log: &Path) -> Result<Proc> {
    let err = std::fs::File::create(log).with_context(|| format!("creating {}", log.display()))?;
    let mut cmd = Command::new(bin);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(err);
    // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
            Ok(())
        });
    }
    let child = cmd
        .spawn()
        .with_context(|| format!("starting {name} ({})", bin.display()))?;
    Ok(Proc {
        name: name.into(),
        child,
        exit: None,
    })
}

/// Waits up to `grace` for every child to exit, then SIGTERM, then SIGKILL;
/// every child is reaped on return.
pub(crate) fn reap_all(procs: &mut [Proc], grace: Duration) {
    let wait_all = |procs: &mut [Proc], d: Duration| {
        let until = Instant::now() + d;
        while procs.iter_mut().any(|p| p.poll().is_none()) && Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
        }
    };
    wait_all(procs, grace);
    for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
        // SAFETY: sending a signal to our own child's pid.
        unsafe { libc::kill(p.pid() as i32, libc::SIGTERM) };
    }
    wait_all(procs, Duration::from_secs(1));
    for p in procs.iter_mut().filter(|p| p.exit.is_none()) {
        let _ = p.child.kill();
        p.exit = p.child.wait().ok();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// iceoryx2 opens its files without `O_CLOEXEC`; a child must not get
    /// them (each agent used to hold every port the orchestrator had open
    /// when it was spawned).
    #[test]
    fn a_child_inherits_no_descriptor_but_its_output() {
        let dir = std::env::temp_dir().join(format!("swarmpass-launch-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let held = dir.join("held");
        std::fs::write(&held, b"").unwrap();
        let path = std::ffi::CString::new(held.as_os_str().as_encoded_bytes()).unwrap();
        // SAFETY: a NUL-terminated path; the descriptor is closed below.
        let fd = unsafe { libc::open(path.as_ptr(), libc::O_RDONLY) };
        assert!(fd >= 0, "{}", std::io::Error::last_os_error());
        let log = dir.join("child.log");
        let script = format!("[ -e /proc/self/fd/{fd} ] && echo inherited || echo clean");
        let mut child = spawn("probe", Path::new("/bin/sh"), &["-c".into(), script], &log).unwrap();
        child.child.wait().unwrap();
        // SAFETY: our own descriptor, opened above.
        unsafe { libc::close(fd) };
        let said = std::fs::read_to_string(&log).unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(
            said.trim(),
            "clean",
            "descriptor {fd} leaked into the child"
        );
    }
}
