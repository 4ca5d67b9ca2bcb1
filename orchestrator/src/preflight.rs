//! What a swarm of N processes needs from the machine, checked before any
//! process starts, so that a large swarm fails with a sentence naming the
//! limit instead of a port that cannot be created half-way through start-up.
//!
//! The world and the orchestrator hold a few ports per vehicle, each a
//! handful of file descriptors and memory maps; every agent is a process;
//! every service a file on the run's tmpfs root. The per-vehicle figures
//! below are what `orchestrator bench` measures on a 1024-vehicle grid
//! (BENCHMARKS.md, "1024 vehicles in lock-step"), with headroom.

use std::path::Path;

use anyhow::{Result, bail};

/// File descriptors the world (or the orchestrator) holds per vehicle
/// (measured 15.0 each).
const FDS_PER_VEHICLE: u64 = 17;
/// Memory maps the world (or the orchestrator) holds per vehicle
/// (measured 8.1 and 9.1).
const MAPS_PER_VEHICLE: u64 = 11;
/// Bytes of tmpfs per vehicle: the run's segments and its iceoryx2 root
/// (measured 127 KiB).
const SHM_PER_VEHICLE: u64 = 256 << 10;
/// Descriptors and maps a process needs whatever the swarm's size.
const BASE: u64 = 1000;

/// Checks (and where it may, raises) the limits a run of `vehicles` needs;
/// `shm` is where the run's iceoryx2 root lives.
pub(crate) fn check(vehicles: usize, shm: &Path) -> Result<()> {
    let n = vehicles as u64;
    open_files(FDS_PER_VEHICLE * n + BASE)?;
    processes(n + 16)?;
    memory_maps(MAPS_PER_VEHICLE * n + BASE)?;
    shm_space(shm, SHM_PER_VEHICLE * n)?;
    Ok(())
}

/// Raises this process's soft limit on open files to `need` (the world
/// inherits it); refuses if the hard limit is lower.
fn open_files(need: u64) -> Result<()> {
    let Some(mut lim) = rlimit(libc::RLIMIT_NOFILE) else {
        return Ok(());
    };
    if lim.rlim_cur >= need {
        return Ok(());
    }
    if lim.rlim_max < need {
        bail!(
            "open files: this swarm needs about {need} descriptors in the world and the orchestrator, \
             but the hard limit is {} (`ulimit -Hn`); raise it (e.g. `ulimit -n {need}` as root, \
             or `nofile` in /etc/security/limits.conf) or fly fewer vehicles",
            lim.rlim_max
        );
    }
    lim.rlim_cur = need;
    // SAFETY: setrlimit reads the struct it is given.
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &lim) } != 0 {
        bail!(
            "open files: raising the soft limit to {need} failed: {}",
            std::io::Error::last_os_error()
        );
    }
    Ok(())
}

/// This process's limit on `resource`, if it can be read.
fn rlimit(resource: libc::__rlimit_resource_t) -> Option<libc::rlimit> {
    let mut lim = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit writes into the struct it is given.
    (unsafe { libc::getrlimit(resource, &mut lim) } == 0).then_some(lim)
}

/// Refuses if this user may not start `need` more processes.
fn processes(need: u64) -> Result<()> {
    let Some(lim) = rlimit(libc::RLIMIT_NPROC) else {
        return Ok(());
    };
    if lim.rlim_cur != libc::RLIM_INFINITY && lim.rlim_cur < need {
        bail!(
            "processes: this swarm starts {need} processes (one per vehicle, the world, helpers), \
             but this user may run {} (`ulimit -u`); raise it or fly fewer vehicles",
            lim.rlim_cur
        );
    }
    Ok(())
}

/// Refuses if the kernel's per-process limit on memory maps is too low for
/// the world.
fn memory_maps(need: u64) -> Result<()> {
    let Some(max) = std::fs::read_to_string("/proc/sys/vm/max_map_count")
        .ok()
        .and_then(|s| s.trim().parse::<u64>().ok())
    else {
        return Ok(());
    };
    if max < need {
        bail!(
            "memory maps: the world of this swarm maps about {need} segments, \
             but vm.max_map_count is {max}; raise it (`sysctl vm.max_map_count={need}`) or fly fewer vehicles"
        );
    }
    Ok(())
}

/// Refuses if the filesystem holding `dir` has less than `need` bytes free.
fn shm_space(dir: &Path, need: u64) -> Result<()> {
    let probe = dir
        .ancestors()
        .find(|d| d.exists())
        .unwrap_or(Path::new("/"));
    let Ok(c) = std::ffi::CString::new(probe.as_os_str().as_encoded_bytes()) else {
        return Ok(());
    };
    // SAFETY: an all-zero statvfs is a valid value for statvfs to overwrite.
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a NUL-terminated path and `st` a writable struct.
    if unsafe { libc::statvfs(c.as_ptr(), &mut st) } != 0 {
        return Ok(());
    }
    let free = st.f_bavail as u64 * st.f_frsize as u64;
    if free < need {
        bail!(
            "shared memory: this swarm needs about {} MiB on {}, which has {} MiB free; \
             free some (`orchestrator clean`) or fly fewer vehicles",
            need >> 20,
            probe.display(),
            free >> 20
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_swarm_larger_than_the_shared_memory_is_refused_naming_it() {
        let err = shm_space(Path::new("/dev/shm"), u64::MAX >> 1).unwrap_err();
        assert!(err.to_string().starts_with("shared memory:"), "{err}");
    }

    #[test]
    fn more_open_files_than_the_hard_limit_are_refused_naming_the_limit() {
        let hard = rlimit(libc::RLIMIT_NOFILE).map_or(libc::RLIM_INFINITY, |l| l.rlim_max);
        if hard == libc::RLIM_INFINITY {
            eprintln!("no hard limit on open files here: nothing to refuse");
            return;
        }
        let err = open_files(u64::MAX >> 1).unwrap_err();
        assert!(err.to_string().contains("ulimit -Hn"), "{err}");
    }

    #[test]
    fn a_small_swarm_passes() {
        check(5, Path::new("/dev/shm")).unwrap();
    }
}
