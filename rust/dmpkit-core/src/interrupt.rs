//! Stopping long calls early (Ctrl-C from Python).
//!
//! A caller that wants long calls to be interruptible registers a poll function for the duration
//! of the call with [`with_poll`]; it is called on the caller's thread about every 50 ms of work
//! and returns `true` to stop. Loops running on that thread check it through a [`Ticker`], which
//! looks at the clock about every millisecond of work whatever an iteration costs (a 3-D Euler
//! step or a step of a 3000-D DMP); parallel work is polled by [`crate::parallel::run`]. The
//! interrupted call returns [`DmpError::Interrupted`] and leaves the model unchanged. Without a
//! registered poll function (plain Rust use) nothing is ever interrupted and the checks cost one
//! comparison per iteration. A call made from inside the poll function itself (a signal handler
//! that calls the library) runs unpolled.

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

/// The most iterations between two looks at the clock in a [`Ticker`] (the cheapest iterations,
/// 3-D Euler steps, take ~50 ns: a few hundred microseconds).
pub const TICK_EVERY: usize = 4096;

/// The work a [`Ticker`] aims to do between two looks at the clock: its stride doubles while
/// the iterations between two looks take less, and halves while they take more than four
/// times this. One look costs ~25 ns.
pub const TICK_TARGET: Duration = Duration::from_millis(1);

/// Time between two calls of the poll function: Ctrl-C is answered within about this long,
/// and a poll that has to wait for Python's GIL costs at most a few percent.
pub const POLL_INTERVAL: Duration = Duration::from_millis(50);

/// Runs `f` with `poll` registered on this thread (restoring any previous one afterwards).
/// Called from inside the poll function itself (a signal handler calling the library while a
/// long call polls), `f` runs unpolled: the outer call is still polled when it resumes.
pub fn with_poll<R>(poll: Poll, f: impl FnOnce() -> R) -> R {
    let Some(previous) = POLL.with(|p| p.try_borrow_mut().ok().map(|mut g| g.replace(poll))) else {
        return f();
    };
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

/// Whether a poll function is registered on this thread (false inside the poll function
/// itself: a nested call runs unpolled).
pub fn active() -> bool {
    POLL.with(|p| p.try_borrow().is_ok_and(|g| g.is_some()))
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

/// Checks for an interruption in the loops of a call on the calling thread: it looks at the
/// clock every `stride` calls of [`Ticker::tick`], the stride adapting to the cost of an
/// iteration so that a look comes about every [`TICK_TARGET`] of work, and calls the poll
/// function at most every [`POLL_INTERVAL`].
pub struct Ticker {
    active: bool,
    /// Calls left before the next look at the clock.
    left: usize,
    /// Calls between two looks.
    stride: usize,
    /// When the clock was last looked at.
    looked: Option<Instant>,
}

impl Ticker {
    /// A ticker for one loop (or several) of a call.
    pub fn new() -> Self {
        Ticker {
            active: active(),
            left: 0,
            stride: 1,
            looked: None,
        }
    }

    /// To be called once per iteration (the loop index is not needed: the ticker counts);
    /// `Err(Interrupted)` when the caller asked to stop.
    #[inline]
    pub fn tick(&mut self, _k: usize) -> Result<()> {
        if !self.active {
            return Ok(());
        }
        if self.left > 0 {
            self.left -= 1;
            return Ok(());
        }
        self.check()
    }

    /// A look at the clock now, whatever the stride: between the phases of a call (each a
    /// pass over the data without ticks of its own) and per block of a blocked loop.
    #[inline]
    pub fn checkpoint(&mut self) -> Result<()> {
        if !self.active {
            return Ok(());
        }
        self.check()
    }

    #[cold]
    fn check(&mut self) -> Result<()> {
        let now = Instant::now();
        if let Some(before) = self.looked {
            let took = now - before;
            if took < TICK_TARGET {
                self.stride = (self.stride * 2).min(TICK_EVERY);
            } else if took > 4 * TICK_TARGET {
                self.stride = (self.stride / 2).max(1);
            }
        }
        self.looked = Some(now);
        self.left = self.stride - 1;
        let due = LAST_POLL.with(|l| l.get().is_none_or(|t| now - t >= POLL_INTERVAL));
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
            assert_eq!(t.tick(0), Ok(()), "not before POLL_INTERVAL has passed");
            overdue();
            // the clock is read at most every `stride` ticks, and at least every TICK_EVERY
            let stopped = (0..=TICK_EVERY).find(|&k| t.tick(k).is_err());
            assert!(stopped.is_some(), "an overdue poll stops the loop");
            // a new ticker of the same call does not restart the interval
            overdue();
            assert_eq!(Ticker::new().tick(0), Err(DmpError::Interrupted));
            t
        });
        // outside the scope the poll function is gone
        overdue();
        assert_eq!(t.tick(0), Ok(()));
    }

    #[test]
    fn expensive_iterations_are_polled_at_every_one() {
        with_poll(Box::new(|| true), || {
            let mut t = Ticker::new();
            // iterations of 5 ms each: the stride falls to 1, so the poll comes within a few
            // iterations of the interval, not after TICK_EVERY of them
            let start = Instant::now();
            let mut k = 0;
            while t.tick(k).is_ok() {
                std::thread::sleep(Duration::from_millis(5));
                k += 1;
                assert!(k < 100, "not polled after {k} iterations");
            }
            assert!(start.elapsed() < POLL_INTERVAL + Duration::from_millis(100));
        });
    }

    #[test]
    fn a_call_from_inside_the_poll_function_runs_unpolled() {
        let nested = with_poll(
            Box::new(|| {
                // what a Python signal handler calling a long core call does
                let inner = with_poll(Box::new(|| true), || (active(), poll()));
                assert_eq!(inner, (false, false));
                false
            }),
            poll,
        );
        assert!(!nested);
        assert!(!active());
    }
}
