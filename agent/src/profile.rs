//! Latency profiling on the agent's side of each hop (`up --profile`):
//! the world -> agent state hop, the neighbour -> agent beacon hop, and the
//! agent's own compute time per step, as HDR histograms in nanoseconds; and
//! the CPU an agent spent, said in its log when it ends (`cpu_us`).

use std::path::Path;

use hdrhistogram::Histogram;
use hdrhistogram::serialization::{Serializer, V2Serializer};

/// Histograms of one agent.
pub struct Profile {
    pub state: Histogram<u64>,
    pub beacon: Histogram<u64>,
    pub compute: Histogram<u64>,
}

fn histogram() -> Histogram<u64> {
    // 1 ns .. 60 s at 3 significant figures.
    Histogram::new_with_bounds(1, 60_000_000_000, 3).expect("valid bounds")
}

impl Default for Profile {
    fn default() -> Self {
        Self {
            state: histogram(),
            beacon: histogram(),
            compute: histogram(),
        }
    }
}

/// Records `now − then` (ns) into `h`, saturating into its range.
pub fn record(h: &mut Histogram<u64>, then_ns: u64, now_ns: u64) {
    h.saturating_record(now_ns.saturating_sub(then_ns).max(1));
}

impl Profile {
    /// Writes the three histograms (state, beacon, compute), each as a
    /// length-prefixed HdrHistogram V2 blob.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let mut out = Vec::new();
        for h in [&self.state, &self.beacon, &self.compute] {
            let mut blob = Vec::new();
            V2Serializer::new()
                .serialize(h, &mut blob)
                .map_err(|e| std::io::Error::other(format!("{e:?}")))?;
            out.extend_from_slice(&(blob.len() as u32).to_le_bytes());
            out.extend_from_slice(&blob);
        }
        std::fs::write(path, out)
    }
}

/// Whose CPU [`cpu_us`] reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CpuOf {
    /// This process, every thread.
    Process,
    /// Its children that have ended and been reaped (a Python method's
    /// process, once the method is dropped).
    ReapedChildren,
}

/// User plus system CPU of `who` so far, µs (`orchestrator bench`,
/// "Python methods", reads it from the agent's last log line).
pub fn cpu_us(who: CpuOf) -> u64 {
    let who = match who {
        CpuOf::Process => libc::RUSAGE_SELF,
        CpuOf::ReapedChildren => libc::RUSAGE_CHILDREN,
    };
    // SAFETY: getrusage only fills the struct it is given.
    let u = unsafe {
        let mut u: libc::rusage = std::mem::zeroed();
        libc::getrusage(who, &mut u);
        u
    };
    let us = |t: libc::timeval| t.tv_sec as u64 * 1_000_000 + t.tv_usec as u64;
    us(u.ru_utime) + us(u.ru_stime)
}
