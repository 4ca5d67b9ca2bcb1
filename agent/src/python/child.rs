//! The Python process of one agent: started with the runner, killed with
//! the agent (`PR_SET_PDEATHSIG`), spoken to over its standard input and
//! output in frames ([`super::codec`]); its standard error is the agent's
//! (the log). A wait for its answer blocks as long as the method computes
//! (a slow method is a late agent, never a lost one), and ends early only
//! on SIGINT/SIGTERM to the agent or the child's death.

use std::io::{Read, Write};
use std::os::fd::AsRawFd;
use std::os::unix::process::CommandExt;
use std::path::Path;
use std::process::{Child, ChildStdin, ChildStdout, Command, Stdio};

use runtime::signal::Termination;

use super::codec::{FrameKind, HEADER};

/// Why the child gave no answer.
#[derive(Debug, thiserror::Error)]
pub enum ChildError {
    #[error("cannot start `{python}`: {source} (a Python method needs python3, 3.9 or newer)")]
    Start {
        python: String,
        source: std::io::Error,
    },
    #[error("stopped: its Python process ended ({0}); see the agent's log")]
    Ended(String),
    #[error("stopped: its Python process sent a frame of unknown kind {0}")]
    Garbled(u8),
    #[error("the agent was told to stop while its Python method ran")]
    Terminated,
}

pub(crate) struct PythonChild {
    child: Child,
    to: ChildStdin,
    from: ChildStdout,
    term: Termination,
}

impl PythonChild {
    /// Starts `python -c <runner> serve <source> <class> <scenario>`: the
    /// scenario's path (the run directory's copy) only names whose child
    /// it is, in the process table.
    pub(crate) fn start(
        source: &Path,
        class: &str,
        scenario: &Path,
        term: Termination,
    ) -> Result<Self, ChildError> {
        let python = runtime::python::interpreter();
        let mut cmd = Command::new(&python);
        cmd.args(["-c", runtime::python::RUNNER, "serve"])
            .arg(source)
            .arg(class)
            .arg(scenario)
            // Set iteration order does not depend on a per-run seed.
            .env("PYTHONHASHSEED", "0")
            .env("PYTHONDONTWRITEBYTECODE", "1")
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit());
        // SAFETY: prctl and close_range are async-signal-safe system calls;
        // nothing else runs between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
                // iceoryx2's files are open without O_CLOEXEC: the child
                // holds none of the agent's ports (ARCHITECTURE.md,
                // "Topics").
                libc::close_range(3, u32::MAX, libc::CLOSE_RANGE_CLOEXEC as i32);
                Ok(())
            });
        }
        let mut child = cmd
            .spawn()
            .map_err(|source| ChildError::Start { python, source })?;
        let (Some(to), Some(from)) = (child.stdin.take(), child.stdout.take()) else {
            let _ = child.kill();
            return Err(ChildError::Ended("no pipes".into()));
        };
        Ok(Self {
            child,
            to,
            from,
            term,
        })
    }

    /// Sends `frame` and reads the answer into `reply`: its kind.
    pub(crate) fn ask(
        &mut self,
        frame: &[u8],
        reply: &mut Vec<u8>,
    ) -> Result<FrameKind, ChildError> {
        if self
            .to
            .write_all(frame)
            .and_then(|()| self.to.flush())
            .is_err()
        {
            return Err(self.ended());
        }
        let mut head = [0u8; HEADER];
        self.read_exact(&mut head)?;
        let n = u32::from_le_bytes([head[1], head[2], head[3], head[4]]) as usize;
        reply.resize(n, 0);
        self.read_exact(reply)?;
        FrameKind::from_byte(head[0]).ok_or(ChildError::Garbled(head[0]))
    }

    fn read_exact(&mut self, mut buf: &mut [u8]) -> Result<(), ChildError> {
        while !buf.is_empty() {
            self.readable()?;
            match self.from.read(buf) {
                Ok(0) => return Err(self.ended()),
                Ok(n) => buf = &mut buf[n..],
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => return Err(self.ended()),
            }
        }
        Ok(())
    }

    /// Blocks until the child has written something (or closed its end);
    /// a signal to the agent interrupts the wait, and a stop request ends
    /// it.
    fn readable(&mut self) -> Result<(), ChildError> {
        let mut fd = libc::pollfd {
            fd: self.from.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        loop {
            if self.term.requested() {
                self.kill();
                return Err(ChildError::Terminated);
            }
            // SAFETY: one valid pollfd for the duration of the call. A
            // 250 ms slice bounds how late a stop request is seen.
            let r = unsafe { libc::poll(&mut fd, 1, 250) };
            if r > 0 {
                return Ok(());
            }
        }
    }

    /// How the child ended, once it has (reaped).
    fn ended(&mut self) -> ChildError {
        let status = self.child.wait();
        ChildError::Ended(status.map_or_else(|e| e.to_string(), |s| s.to_string()))
    }

    /// Ends the child and reaps it.
    pub(crate) fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for PythonChild {
    fn drop(&mut self) {
        self.kill();
    }
}
