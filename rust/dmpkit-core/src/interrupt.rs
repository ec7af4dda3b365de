//! Stopping long calls early (Ctrl-C from Python).
//!
//! A caller that wants long calls to be interruptible registers a poll function for the duration
//! of the call with [`with_poll`]; it is called on the caller's thread about every 50 ms of work
//! and returns `true` to stop. Loops running on that thread check it through a [`Ticker`];
//! parallel work is polled by [`crate::parallel::run`]. The interrupted call returns
//! [`DmpError::Interrupted`] and leaves the model unchanged. Without a registered poll function
//! (plain Rust use) nothing is ever interrupted and the checks cost one comparison per few
//! thousand iterations.

use std::cell::{Cell, RefCell};
use std::time::{Duration, Instant};

use crate::error::{DmpError, Result};

/// The poll function type: returns `true` when the call should stop.
pub type Poll = Box<dyn FnMut() -> bool>;

thread_local! {
    static POLL: RefCell<Option<Poll>> = const { RefCell::new(None) };
    /// When the poll function last ran (or was registered): shared by every [`Ticker`] of the
    /// call, so a phase that starts its own ticker does not restart the interval.
    static LAST_POLL: Cell<Option<Instant>> = const { Cell::new(None) };
}

/// Iterations between two looks at the clock in a [`Ticker`] (a few hundred microseconds of
/// integration).
pub const TICK_EVERY: usize = 4096;

/// Time between two calls of the poll function: Ctrl-C is answered within about this long,
/// and a poll that has to wait for Python's GIL costs at most a few percent.
pub const POLL_INTERVAL: Duration = Duration::from_millis(50);

/// Runs `f` with `poll` registered on this thread (restoring any previous one afterwards).
pub fn with_poll<R>(poll: Poll, f: impl FnOnce() -> R) -> R {
    let previous = POLL.with(|p| p.borrow_mut().replace(poll));
    let previous_time = LAST_POLL.with(|l| l.replace(Some(Instant::now())));
    // restore on every exit path, unwinding included
    struct Restore(Option<Poll>, Option<Instant>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let prev = self.0.take();
            POLL.with(|p| *p.borrow_mut() = prev);
            LAST_POLL.with(|l| l.set(self.1));
        }
    }
    let _restore = Restore(previous, previous_time);
    f()
}

/// Whether a poll function is registered on this thread.
pub fn active() -> bool {
    POLL.with(|p| p.borrow().is_some())
}

/// Calls this thread's poll function; `false` when there is none.
pub fn poll() -> bool {
    LAST_POLL.with(|l| l.set(Some(Instant::now())));
    POLL.with(|p| match p.try_borrow_mut() {
        Ok(mut g) => g.as_mut().is_some_and(|f| f()),
        // re-entered from inside the poll function itself: nothing to do
        Err(_) => false,
    })
}

/// Checks for an interruption every [`TICK_EVERY`] iterations of a loop on the calling thread,
/// calling the poll function at most every [`POLL_INTERVAL`].
pub struct Ticker {
    active: bool,
}

impl Ticker {
    /// A ticker for one loop (or several) of a call.
    pub fn new() -> Self {
        Ticker { active: active() }
    }

    /// To be called with the loop index; `Err(Interrupted)` when the caller asked to stop.
    #[inline]
    pub fn tick(&mut self, k: usize) -> Result<()> {
        if !self.active || k % TICK_EVERY != 0 {
            return Ok(());
        }
        self.check()
    }

    #[cold]
    fn check(&mut self) -> Result<()> {
        let due = LAST_POLL.with(|l| l.get().is_none_or(|t| t.elapsed() >= POLL_INTERVAL));
        if !due {
            return Ok(());
        }
        if poll() {
            Err(DmpError::Interrupted)
        } else {
            Ok(())
        }
    }
}

impl Default for Ticker {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn poll_is_scoped_and_restored() {
        assert!(!active());
        let r = with_poll(Box::new(|| true), || {
            assert!(active());
            poll()
        });
        assert!(r);
        assert!(!active());
        assert!(!poll());
    }

    #[test]
    fn ticker_stops_once_polled_true() {
        let overdue = || {
            LAST_POLL.with(|l| l.set(Some(Instant::now() - POLL_INTERVAL * 2)));
        };
        let mut t = with_poll(Box::new(|| true), || {
            let mut t = Ticker::new();
            assert_eq!(
                t.tick(TICK_EVERY),
                Ok(()),
                "not before POLL_INTERVAL has passed"
            );
            overdue();
            assert_eq!(t.tick(1), Ok(()), "only every TICK_EVERY iterations");
            assert_eq!(t.tick(TICK_EVERY), Err(DmpError::Interrupted));
            // a new ticker of the same call does not restart the interval
            overdue();
            assert_eq!(Ticker::new().tick(0), Err(DmpError::Interrupted));
            t
        });
        // outside the scope the poll function is gone
        overdue();
        assert_eq!(t.tick(0), Ok(()));
    }
}
