//! Explicit parallelism: every function that can use several threads takes a [`Par`].
//!
//! In the spirit of faer's `Par`: the caller decides, nothing reads a global setting.
//! `Par::Seq` runs on the caller's thread; `Par::Rayon(n)` runs on a pool of `n` threads (one
//! pool per size, made once and kept). Results never depend on the choice: the parallel
//! engines are tested bit-identical to the sequential ones.
//!
//! ```
//! use viewsync_core::par::Par;
//! assert_eq!(Par::rayon(1), Par::Seq);
//! assert_eq!(Par::rayon(2).install(|| 1 + 1), 2);
//! ```
use std::collections::HashMap;
use std::num::NonZeroUsize;
use std::sync::{Arc, Mutex, OnceLock};

/// How many threads a computation may use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Par {
    /// On the caller's thread only.
    #[default]
    Seq,
    /// On a rayon pool of this many threads.
    Rayon(NonZeroUsize),
}

/// The machine's cores (1 when unknown).
pub fn available_cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

impl Par {
    /// `threads` threads, at most the machine's cores (more would only add contention);
    /// 0 means all cores, 1 is [`Par::Seq`].
    pub fn rayon(threads: usize) -> Par {
        let cores = available_cores();
        let t = if threads == 0 { cores } else { threads.min(cores) };
        match NonZeroUsize::new(t) {
            Some(n) if n.get() > 1 => Par::Rayon(n),
            _ => Par::Seq,
        }
    }

    /// The number of threads.
    pub fn threads(self) -> usize {
        match self {
            Par::Seq => 1,
            Par::Rayon(n) => n.get(),
        }
    }

    /// Runs `f` with this parallelism: inside a pool of one thread for `Seq`, of this size for
    /// `Rayon` (rayon's parallel iterators in `f` then use that pool).
    pub fn install<R: Send>(self, f: impl FnOnce() -> R + Send) -> R {
        match self {
            // A pool of one, not the caller's thread alone: rayon's parallel iterators in `f`
            // would otherwise run on the global pool (every core), behind the caller's back.
            // One per calling thread: callers on several threads (Python threads, a server's
            // requests) must not queue behind one shared thread.
            Par::Seq => {
                SEQ_POOL.with(
                    |p| match p.get_or_init(|| rayon::ThreadPoolBuilder::new().num_threads(1).build().ok()) {
                        Some(p) => install_in(p, f),
                        None => f(),
                    },
                )
            }
            Par::Rayon(n) => match pool(n.get()) {
                Some(p) => install_in(&p, f),
                None => f(),
            },
        }
    }
}

/// `pool.install(f)`, without the caller stealing work meanwhile. A worker of *another* pool
/// that waits in `install` runs its own pool's pending jobs on its stack until `f` is done
/// (rayon's cross-pool install); when those jobs install again, they nest: an evaluation's
/// cases, each aligning with `Par::Seq`, piled 124 deep on one worker and overflowed its stack.
/// From such a worker the install is made from a plain thread that the worker joins (a join
/// blocks, it does not steal).
fn install_in<R: Send>(pool: &rayon::ThreadPool, f: impl FnOnce() -> R + Send) -> R {
    if pool.current_thread_index().is_some() || rayon::current_thread_index().is_none() {
        return pool.install(f);
    }
    std::thread::scope(|s| match s.spawn(|| pool.install(f)).join() {
        Ok(r) => r,
        Err(panic) => std::panic::resume_unwind(panic),
    })
}

thread_local! {
    /// The calling thread's pool of one thread (see [`Par::install`]).
    static SEQ_POOL: std::cell::OnceCell<Option<rayon::ThreadPool>> = const { std::cell::OnceCell::new() };
}

/// The pool of `n` threads, made on first use (`None` if the system refuses threads).
fn pool(n: usize) -> Option<Arc<rayon::ThreadPool>> {
    static POOLS: OnceLock<Mutex<HashMap<usize, Arc<rayon::ThreadPool>>>> = OnceLock::new();
    let mut pools = POOLS.get_or_init(Default::default).lock().ok()?;
    if let Some(p) = pools.get(&n) {
        return Some(p.clone());
    }
    let p = Arc::new(rayon::ThreadPoolBuilder::new().num_threads(n).build().ok()?);
    pools.insert(n, p.clone());
    Some(p)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rayon::prelude::*;
    use std::cell::Cell;
    use std::sync::atomic::{AtomicUsize, Ordering};

    thread_local! {
        static DEPTH: Cell<usize> = const { Cell::new(0) };
    }

    /// Jobs of an outer pool that each install a sequential computation never run nested on
    /// one thread's stack (they did, 124 deep, in an evaluation).
    #[test]
    fn installs_from_another_pools_jobs_do_not_nest() {
        let deepest = AtomicUsize::new(0);
        let total: usize = Par::rayon(2).install(|| {
            (0..400usize)
                .into_par_iter()
                .map(|k| {
                    let d = DEPTH.with(|c| {
                        c.set(c.get() + 1);
                        c.get()
                    });
                    deepest.fetch_max(d, Ordering::Relaxed);
                    let r = Par::Seq.install(|| {
                        std::thread::sleep(std::time::Duration::from_micros(200));
                        (0..100usize).into_par_iter().map(|x| x * k).sum::<usize>()
                    });
                    DEPTH.with(|c| c.set(c.get() - 1));
                    r
                })
                .sum()
        });
        assert_eq!(total, (0..400).map(|k| 4950 * k).sum::<usize>());
        assert_eq!(deepest.load(Ordering::Relaxed), 1);
    }

    #[test]
    fn a_panic_inside_an_install_reaches_the_caller() {
        let r = std::panic::catch_unwind(|| {
            Par::rayon(2).install(|| (0..4).into_par_iter().for_each(|k| Par::Seq.install(|| assert!(k < 3))))
        });
        assert!(r.is_err());
    }
}
