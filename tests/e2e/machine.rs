//! How the end-to-end tests share the machine. The test runner flies
//! several tests at once (`RUST_TEST_THREADS` in .cargo/config.toml), and
//! two kinds of flight need different things of it:
//! * a lock-step flight is deterministic at any speed: its processes run
//!   at a lower priority (nice +10), in the CPU the others leave idle;
//! * a wall-clock flight (`--clock realtime`, and a soak, which flies
//!   some) must keep its rates: its processes keep the runner's priority,
//!   and it holds a share of the wall clock while it flies.
//!
//! A test that loads the machine on purpose (busy loops) takes the wall
//! clock to itself ([`alone`]): no other test's wall-clock flight flies
//! beside its load, only lock-step ones, which it outranks.

use std::cell::{Cell, RefCell};
use std::os::unix::process::CommandExt;
use std::process::Command;
use std::rc::{Rc, Weak};
use std::sync::{PoisonError, RwLock, RwLockReadGuard, RwLockWriteGuard};

/// Shared by wall-clock flights, taken whole by a test that loads the
/// machine.
static WALL_CLOCK: RwLock<()> = RwLock::new(());

thread_local! {
    /// Whether this test holds the wall clock alone: its own flights then
    /// take no share.
    static ALONE: Cell<bool> = const { Cell::new(false) };
    /// The share this test's wall-clock flights hold together: a test
    /// flying several at once takes the lock once, as a second read could
    /// wait behind a test waiting to be alone, which waits for the first.
    static HELD: RefCell<Weak<RwLockReadGuard<'static, ()>>> = const { RefCell::new(Weak::new()) };
}

/// How much lower a lock-step flight's processes run.
const ANY_SPEED_NICE: libc::c_int = 10;

/// What a flight with `orchestrator` arguments `args` holds of the machine
/// while it flies; [`Share::prepare`] its commands.
pub(crate) struct Share {
    wall_clock: bool,
    _guard: Option<Rc<RwLockReadGuard<'static, ()>>>,
}

impl Share {
    /// The share of a flight of `orchestrator <args>`: the wall clock's if
    /// it flies any of it in real time.
    pub(crate) fn of(args: &[&str]) -> Self {
        let wall_clock = args.contains(&"realtime") || args.first() == Some(&"soak");
        let alone = ALONE.with(Cell::get);
        let guard = (wall_clock && !alone).then(held);
        Self {
            wall_clock,
            _guard: guard,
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

/// This test's share of the wall clock, taken if it holds none yet.
fn held() -> Rc<RwLockReadGuard<'static, ()>> {
    HELD.with(|held| {
        let mut held = held.borrow_mut();
        held.upgrade().unwrap_or_else(|| {
            let guard = Rc::new(WALL_CLOCK.read().unwrap_or_else(PoisonError::into_inner));
            *held = Rc::downgrade(&guard);
            guard
        })
    })
}

/// The wall clock to this test alone, until dropped.
pub(crate) struct Alone {
    _guard: RwLockWriteGuard<'static, ()>,
}

/// Waits until no other test flies on the wall clock, then keeps them
/// off it until the returned guard is dropped.
pub(crate) fn alone() -> Alone {
    let guard = WALL_CLOCK.write().unwrap_or_else(PoisonError::into_inner);
    ALONE.with(|a| a.set(true));
    Alone { _guard: guard }
}

impl Drop for Alone {
    fn drop(&mut self) {
        ALONE.with(|a| a.set(false));
    }
}
