//! The step board: who rings whom in lock-step, so that a process is woken
//! once when everything it waits for is in, not once per message.
//!
//! Every process that waits for a step (the world for the agents' commands,
//! each agent for its neighbours' beacons) owns a seat on a small
//! shared-memory board. The seat holds how many arrivals the owner needs
//! this step and how many came. A sender bumps the count after sending and
//! rings the owner only if its arrival completed the count. The messages
//! themselves still travel on their iceoryx2 topics and the owner decides
//! from what its subscribers hold, so the board changes when a process
//! wakes, never what it sees: lock-step stays exact.
//!
//! When an owner stops expecting someone (a neighbour or an agent lost
//! mid-step), it lowers its need and re-reads its subscribers itself: a
//! sender rings only on the arrival that makes the count equal the need.
//! See ARCHITECTURE.md, "Step protocol".

use std::fs::{File, OpenOptions};
use std::os::unix::fs::OpenOptionsExt;
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering, fence};

use thiserror::Error;

/// Whose seat.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Seat {
    /// The world, counting the agents' commands.
    World,
    /// Agent `.0`, counting its neighbours' beacons.
    Agent(u32),
}

/// The words of a seat, each 8 bytes; a seat fills a cache line of its own
/// so that two owners never share one.
#[derive(Debug, Clone, Copy)]
enum Field {
    /// `[step: 32 | arrivals: 32]`.
    Arrived = 0,
    /// Arrivals the owner needs this step.
    Need = 1,
    /// The world only: non-zero while it blocks on the recorder.
    AwaitsRecorder = 2,
}

const SEAT_BYTES: usize = 64;

#[derive(Debug, Error)]
#[error("step board {path}: {reason}")]
pub struct BoardError {
    path: String,
    reason: String,
}

/// The board of one run, mapped into this process.
pub struct StepBoard {
    map: memmap2::MmapMut,
    vehicles: usize,
}

impl StepBoard {
    /// Where the board of the run with iceoryx2 prefix `prefix` lives: in the
    /// run's own tmpfs directory ([`crate::ipc::run_root`]).
    pub fn path(prefix: &str) -> PathBuf {
        crate::ipc::run_root(prefix).join("step-board")
    }

    /// Creates the zeroed board of a run of `vehicles` vehicles (the
    /// orchestrator, before it starts anyone).
    pub fn create(prefix: &str, vehicles: usize) -> Result<Self, BoardError> {
        let path = Self::path(prefix);
        let err = |reason: String| BoardError {
            path: path.display().to_string(),
            reason,
        };
        // The run's root, and what iceoryx2 puts in it, is the owner's only.
        for dir in [crate::ipc::runs_root(), crate::ipc::run_root(prefix)] {
            crate::ipc::make_private_dir(&dir)
                .map_err(|e| err(format!("{}: {e}", dir.display())))?;
        }
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(true)
            .mode(0o600)
            .open(&path)
            .map_err(|e| err(e.to_string()))?;
        file.set_len(Self::bytes(vehicles) as u64)
            .map_err(|e| err(e.to_string()))?;
        Self::map(&file, vehicles).map_err(err)
    }

    /// Maps the board the orchestrator created.
    pub fn open(prefix: &str, vehicles: usize) -> Result<Self, BoardError> {
        let path = Self::path(prefix);
        let err = |reason: String| BoardError {
            path: path.display().to_string(),
            reason,
        };
        let file = OpenOptions::new()
            .read(true)
            .write(true)
            .open(&path)
            .map_err(|e| err(e.to_string()))?;
        let len = file.metadata().map_err(|e| err(e.to_string()))?.len();
        if len < Self::bytes(vehicles) as u64 {
            return Err(err(format!(
                "{len} bytes, too small for {vehicles} vehicles"
            )));
        }
        Self::map(&file, vehicles).map_err(err)
    }

    fn bytes(vehicles: usize) -> usize {
        (vehicles + 1) * SEAT_BYTES
    }

    fn map(file: &File, vehicles: usize) -> Result<Self, String> {
        // SAFETY: the file lives in the run's private directory and is only
        // ever accessed through the atomics below, by this run's processes;
        // nobody truncates it while the run lives.
        let map = unsafe { memmap2::MmapMut::map_mut(file) }.map_err(|e| e.to_string())?;
        Ok(Self { map, vehicles })
    }

    fn word(&self, seat: Seat, field: Field) -> &AtomicU64 {
        let index = match seat {
            Seat::World => 0,
            Seat::Agent(id) => {
                assert!((id as usize) < self.vehicles, "no seat for agent {id}");
                id as usize + 1
            }
        };
        let offset = index * SEAT_BYTES + field as usize * 8;
        // SAFETY: `offset + 8` lies within the mapping (its length was
        // checked against `vehicles`), the mapping is page-aligned and the
        // offset a multiple of 8, so the pointer is valid and aligned for
        // an AtomicU64 for as long as `self` lives; every process touches
        // these bytes only atomically.
        unsafe { AtomicU64::from_ptr(self.map.as_ptr().add(offset).cast::<u64>().cast_mut()) }
    }

    /// The owner of `seat` needs `need` arrivals for its next step (or, if
    /// it just lost someone, for the current one).
    pub fn expect(&self, seat: Seat, need: u32) {
        self.word(seat, Field::Need)
            .store(u64::from(need), Ordering::SeqCst);
    }

    /// Counts an arrival for `seat`'s step `step`; true if it was the last
    /// one needed, so the caller must ring the owner.
    pub fn arrive(&self, seat: Seat, step: u64) -> bool {
        arrive(
            self.word(seat, Field::Arrived),
            self.word(seat, Field::Need),
            step,
        )
    }

    /// The arrivals counted at `seat`: the step they belong to (its low 32
    /// bits) and how many. The bridge, which owns the seats of the processes
    /// it stands in for, sets their need from it ([`StepBoard::expect`]).
    pub fn arrivals(&self, seat: Seat) -> (u32, u32) {
        let word = self.word(seat, Field::Arrived).load(Ordering::SeqCst);
        ((word >> 32) as u32, word as u32)
    }

    /// The world says it blocks on the recorder (`true`) or no longer does.
    /// After setting it, the world re-reads the recorder's progress before
    /// it blocks; the recorder publishes before it reads this (both fenced),
    /// so either the world sees the progress or the recorder sees the flag.
    pub fn await_recorder(&self, waiting: bool) {
        self.word(Seat::World, Field::AwaitsRecorder)
            .store(u64::from(waiting), Ordering::SeqCst);
        fence(Ordering::SeqCst);
    }

    /// Whether the world blocks on the recorder (read after publishing).
    pub fn world_awaits_recorder(&self) -> bool {
        fence(Ordering::SeqCst);
        self.word(Seat::World, Field::AwaitsRecorder)
            .load(Ordering::SeqCst)
            != 0
    }
}

/// Counts one arrival of step `step` on `arrived` (`[step: 32 | count: 32]`;
/// the first arrival of a new step restarts the count); true if the count
/// now equals `need`. Lock-step never overlaps two steps' arrivals at one
/// seat: a step's beacons and commands are all sent before the world can
/// publish the next step's states.
pub fn arrive(arrived: &AtomicU64, need: &AtomicU64, step: u64) -> bool {
    let tag = (step & 0xffff_ffff) << 32;
    let mut current = arrived.load(Ordering::SeqCst);
    loop {
        let next = if current & !0xffff_ffff == tag {
            current + 1
        } else {
            tag | 1
        };
        match arrived.compare_exchange_weak(current, next, Ordering::SeqCst, Ordering::SeqCst) {
            Ok(_) => return next & 0xffff_ffff == need.load(Ordering::SeqCst),
            Err(seen) => current = seen,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_arrival_that_completes_the_count_rings() {
        let (arrived, need) = (AtomicU64::new(0), AtomicU64::new(3));
        let rings: Vec<bool> = (0..3).map(|_| arrive(&arrived, &need, 7)).collect();
        assert_eq!(rings, [false, false, true]);
        // The next step starts its own count.
        assert!(!arrive(&arrived, &need, 8));
    }

    #[test]
    fn a_lowered_need_is_met_by_the_next_arrival() {
        let (arrived, need) = (AtomicU64::new(0), AtomicU64::new(3));
        assert!(!arrive(&arrived, &need, 1));
        // One of three was lost: the owner needs two now.
        need.store(2, Ordering::SeqCst);
        assert!(arrive(&arrived, &need, 1));
    }

    #[test]
    fn concurrent_senders_ring_exactly_once() {
        let (arrived, need) = (AtomicU64::new(0), AtomicU64::new(64));
        let rings = std::sync::atomic::AtomicUsize::new(0);
        std::thread::scope(|s| {
            for _ in 0..8 {
                s.spawn(|| {
                    for _ in 0..8 {
                        if arrive(&arrived, &need, 5) {
                            rings.fetch_add(1, Ordering::SeqCst);
                        }
                    }
                });
            }
        });
        assert_eq!(rings.into_inner(), 1);
    }

    #[test]
    fn a_board_is_shared_between_two_mappings() {
        let prefix = format!("swarmpass_test_board_{}_", std::process::id());
        let a = StepBoard::create(&prefix, 4).unwrap();
        let b = StepBoard::open(&prefix, 4).unwrap();
        a.expect(Seat::Agent(2), 2);
        assert!(!b.arrive(Seat::Agent(2), 0));
        assert!(b.arrive(Seat::Agent(2), 0));
        // Other seats are untouched.
        assert!(!a.arrive(Seat::Agent(1), 0));
        assert!(StepBoard::open(&prefix, 9).is_err());
        let _ = std::fs::remove_dir_all(crate::ipc::run_root(&prefix));
    }
}
