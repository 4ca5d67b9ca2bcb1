//! How the end-to-end tests share the machine. The test runner flies
//! several tests at once (as many as cores), and the soak several runs,
//! and two kinds of flight need different things of it:
//! * a lock-step flight is deterministic at any speed: its processes run
//!   at a lower priority (nice +10), in the CPU the others leave idle;
//! * a wall-clock flight (`--clock realtime`, and a soak, which flies
//!   some) must keep its rates: its processes keep the runner's priority,
//!   and its test holds one of [`SEATS`] seats on the wall clock while it
//!   flies. More real-time tests at once on 2 cores stretched a leader's
//!   take-over past its bound.
//!
//! A test that loads the machine on purpose (busy loops) takes every seat
//! ([`alone`]): no other test's wall-clock flight flies beside its load,
//! only lock-step ones, which it outranks.

use std::cell::{Cell, RefCell};
use std::os::unix::process::CommandExt;
use std::process::Command;
use std::rc::{Rc, Weak};
use std::sync::{Condvar, Mutex, MutexGuard, PoisonError};

/// Wall-clock tests flying at once, at most.
const SEATS: usize = 2;

/// The seats taken, and whether a test waits to take them all.
struct WallClockSeats {
    taken: usize,
    /// A test waits to be alone: nobody else sits down meanwhile.
    clearing: bool,
}

static WALL_CLOCK: Mutex<WallClockSeats> = Mutex::new(WallClockSeats {
    taken: 0,
    clearing: false,
});
static FREED: Condvar = Condvar::new();

fn seats() -> MutexGuard<'static, WallClockSeats> {
    WALL_CLOCK.lock().unwrap_or_else(PoisonError::into_inner)
}

fn wait(guard: MutexGuard<'static, WallClockSeats>) -> MutexGuard<'static, WallClockSeats> {
    FREED.wait(guard).unwrap_or_else(PoisonError::into_inner)
}

thread_local! {
    /// Whether this test holds every seat: its own flights then take none.
    static ALONE: Cell<bool> = const { Cell::new(false) };
    /// The seat this test's wall-clock flights hold together: a test
    /// flying several at once takes one.
    static HELD: RefCell<Weak<WallClockSeat>> = const { RefCell::new(Weak::new()) };
}

/// One seat on the wall clock, given back when dropped.
struct WallClockSeat;

impl WallClockSeat {
    fn take() -> Self {
        let mut s = seats();
        while s.clearing || s.taken >= SEATS {
            s = wait(s);
        }
        s.taken += 1;
        WallClockSeat
    }
}

impl Drop for WallClockSeat {
    fn drop(&mut self) {
        seats().taken -= 1;
        FREED.notify_all();
    }
}

/// How much lower a lock-step flight's processes run.
const ANY_SPEED_NICE: libc::c_int = 10;

/// What a flight with `orchestrator` arguments `args` holds of the machine
/// while it flies; [`Share::prepare`] its commands.
pub(crate) struct Share {
    wall_clock: bool,
    _seat: Option<Rc<WallClockSeat>>,
}

impl Share {
    /// The share of a flight of `orchestrator <args>`: a seat on the wall
    /// clock if it flies any of it in real time.
    pub(crate) fn of(args: &[&str]) -> Self {
        let wall_clock = args.contains(&"realtime") || args.first() == Some(&"soak");
        if wall_clock {
            return Self::wall_clock();
        }
        Self {
            wall_clock,
            _seat: None,
        }
    }

    /// A share of the wall clock, for a test that flies on it (or is
    /// about to: taken before anything else it waits for).
    pub(crate) fn wall_clock() -> Self {
        let alone = ALONE.with(Cell::get);
        Self {
            wall_clock: true,
            _seat: (!alone).then(held),
        }
    }

    /// Sets `cmd`'s priority (inherited by the world and agents it starts).
    pub(crate) fn prepare(&self, cmd: &mut Command) {
        if self.wall_clock {
            return;
        }
        // SAFETY: the closure runs in the forked child before exec; nice(2)
        // is async-signal-safe and touches no memory of the parent.
        unsafe {
            cmd.pre_exec(|| {
                // Best effort: a runner already at nice 19 stays there.
                libc::nice(ANY_SPEED_NICE);
                Ok(())
            });
        }
    }
}

/// This test's seat, taken if it holds none yet.
fn held() -> Rc<WallClockSeat> {
    HELD.with(|held| {
        let mut held = held.borrow_mut();
        held.upgrade().unwrap_or_else(|| {
            let seat = Rc::new(WallClockSeat::take());
            *held = Rc::downgrade(&seat);
            seat
        })
    })
}

/// Every seat on the wall clock, held by this test until dropped.
pub(crate) struct Alone(());

/// Waits until no other test flies on the wall clock, then keeps them
/// off it until the returned guard is dropped.
pub(crate) fn alone() -> Alone {
    let mut s = seats();
    while s.clearing {
        s = wait(s);
    }
    s.clearing = true;
    while s.taken > 0 {
        s = wait(s);
    }
    ALONE.with(|a| a.set(true));
    Alone(())
}

impl Drop for Alone {
    fn drop(&mut self) {
        ALONE.with(|a| a.set(false));
        seats().clearing = false;
        FREED.notify_all();
    }
}
