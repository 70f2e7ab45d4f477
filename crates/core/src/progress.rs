//! Progress reports and cancellation for long computations.
//!
//! A long call takes `&dyn Progress`: it reports how far it is with [`Progress::set`] and asks
//! [`Progress::cancelled`] between units of work (a pair, a library entry, a refinement step);
//! when that returns true it stops with [`CoreError::Cancelled`](crate::CoreError::Cancelled).
//!
//! ```
//! use viewsync_core::progress::{Cancel, Progress};
//! let c = Cancel::default();
//! assert!(!c.cancelled());
//! c.cancel();
//! assert!(c.cancelled());
//! ```
use std::sync::atomic::{AtomicBool, Ordering};

/// Receives progress and may ask the work to stop.
pub trait Progress: Sync {
    /// `done` of `total` units are finished.
    fn set(&self, done: u64, total: u64) {
        let _ = (done, total);
    }

    /// True when the caller wants the work to stop as soon as it can.
    fn cancelled(&self) -> bool {
        false
    }
}

/// Reports nothing and never cancels.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {}

/// A cancellation flag another thread can raise (e.g. on Ctrl-C).
#[derive(Debug, Default)]
pub struct Cancel(AtomicBool);

impl Cancel {
    /// Asks the work to stop.
    pub fn cancel(&self) {
        self.0.store(true, Ordering::Relaxed);
    }
}

impl Progress for Cancel {
    fn cancelled(&self) -> bool {
        self.0.load(Ordering::Relaxed)
    }
}

/// Progress through a closure `(done, total)`, never cancelling.
pub struct FnProgress<F: Fn(u64, u64) + Sync>(pub F);

impl<F: Fn(u64, u64) + Sync> Progress for FnProgress<F> {
    fn set(&self, done: u64, total: u64) {
        (self.0)(done, total)
    }
}
