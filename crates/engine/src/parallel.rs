//! How work is spread over threads, passed to every entry point explicitly.

use crate::error::{SimError, invalid};

/// The most threads a pool is given.
pub const MAX_THREADS: usize = 1024;

/// How work is spread over threads. Results are the same bits either way.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Parallelism {
    /// On the pool the caller runs in: rayon's global pool (one thread per core unless
    /// `RAYON_NUM_THREADS` says) unless the caller installed another.
    #[default]
    Global,
    /// On a pool of this many threads of its own (1: one worker thread).
    Threads(usize),
}

impl Parallelism {
    /// Checks the thread count.
    ///
    /// # Errors
    /// [`SimError::InvalidSetting`] naming `threads` for zero threads.
    pub fn validate(self) -> Result<(), SimError> {
        match self {
            Parallelism::Threads(n) if !(1..=MAX_THREADS).contains(&n) => {
                Err(invalid("threads", n, format!("must be in [1, {MAX_THREADS}]")))
            }
            _ => Ok(()),
        }
    }

    /// Runs `f` on these threads: rayon's parallel iterators inside `f` use them.
    ///
    /// # Errors
    /// An invalid thread count, or a pool that cannot be built.
    pub fn install<R: Send>(self, f: impl FnOnce() -> R + Send) -> Result<R, SimError> {
        self.validate()?;
        let n = match self {
            Parallelism::Global => return Ok(f()),
            Parallelism::Threads(n) => n,
        };
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| {
            SimError::Threads(format!("a pool of {n} threads could not start: {e}"))
        })?;
        Ok(pool.install(f))
    }
}
