//! Stopping long calls early (Ctrl-C from Python).
//!
//! A caller that wants long calls to be interruptible registers a poll function for the duration
//! of the call with [`with_poll`]; it is called on the caller's thread about every 50 ms of work
//! and returns `true` to stop. Loops running on that thread check it through a [`Ticker`];
//! parallel work is polled by [`crate::parallel::run`]. The interrupted call returns
//! [`DmpError::Interrupted`] and leaves the model unchanged. Without a registered poll function
//! (plain Rust use) nothing is ever interrupted and the checks cost one comparison per few
//! thousand iterations.

use std::cell::RefCell;
use std::time::{Duration, Instant};

use crate::error::{DmpError, Result};

/// The poll function type: returns `true` when the call should stop.
pub type Poll = Box<dyn FnMut() -> bool>;

thread_local! {
    static POLL: RefCell<Option<Poll>> = const { RefCell::new(None) };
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
    // restore on every exit path, unwinding included
    struct Restore(Option<Poll>);
    impl Drop for Restore {
        fn drop(&mut self) {
            let prev = self.0.take();
            POLL.with(|p| *p.borrow_mut() = prev);
        }
    }
    let _restore = Restore(previous);
    f()
}

/// Whether a poll function is registered on this thread.
pub fn active() -> bool {
    POLL.with(|p| p.borrow().is_some())
}

/// Calls this thread's poll function; `false` when there is none.
pub fn poll() -> bool {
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
    last: Instant,
}

impl Ticker {
    /// A ticker for one call.
    pub fn new() -> Self {
        Ticker {
            active: active(),
            last: Instant::now(),
        }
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
        if self.last.elapsed() < POLL_INTERVAL {
            return Ok(());
        }
        self.last = Instant::now();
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
        let mut t = with_poll(Box::new(|| true), || {
            let mut t = Ticker::new();
            t.last -= POLL_INTERVAL * 2;
            assert_eq!(t.tick(1), Ok(()), "only every TICK_EVERY iterations");
            assert_eq!(t.tick(TICK_EVERY), Err(DmpError::Interrupted));
            t
        });
        // outside the scope the poll function is gone
        t.last -= POLL_INTERVAL * 2;
        assert_eq!(t.tick(0), Ok(()));
    }
}
