//! SIGINT/SIGTERM as a flag the main loops poll between waits.
//!
//! iceoryx2 only handles signals inside its own waits (its `WaitSet`s);
//! a process killed elsewhere would leave its resources like a crash, so every
//! swarmpass process installs this and leaves its loop to run `Drop`.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set once SIGINT or SIGTERM arrived.
#[derive(Clone)]
pub struct Termination(Arc<AtomicBool>);

impl Termination {
    /// Installs the handlers.
    pub fn install() -> std::io::Result<Self> {
        let flag = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, Arc::clone(&flag))?;
        }
        Ok(Self(flag))
    }

    pub fn requested(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Asks the kernel to SIGKILL this process when its parent dies, and checks
/// the parent did not die already (the race `prctl` alone leaves open).
pub fn die_with_parent() {
    #[cfg(target_os = "linux")]
    // SAFETY: plain syscalls with constant arguments.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL);
        if libc::getppid() == 1 {
            libc::_exit(1);
        }
    }
}
