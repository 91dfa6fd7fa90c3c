//! Deterministic fork-join over column slices.
//!
//! Work is split by halving at fixed points that depend only on the length, never on
//! how many threads run or who steals what, so even a floating-point sum combined up
//! this tree gives the same bits for 1 or N threads.

/// A bundle of equally long slices that can be cut in two at the same index.
pub trait Split: Sized + Send {
    /// Number of items (all slices agree).
    fn len(&self) -> usize;
    /// The first `mid` items and the rest.
    fn split_at(self, mid: usize) -> (Self, Self);
}

use std::sync::atomic::{AtomicUsize, Ordering};

/// The kinds of loop, each with its own leaf size.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Grain {
    /// Streaming loops over particles (a few ns per item).
    Stream,
    /// Loops over pairs or contact particles (tens of ns per item).
    Pair,
}

/// Default leaf sizes, a few tens of µs of work each. The drivers keep the workers awake
/// with [`Spinners`] so a split costs a steal, not a wake-up. Pairs go 4,096 to a leaf:
/// with 1,024 the few thousand candidate pairs of a dilute W = 60 d step ran 1.8x slower
/// on 2 threads than on 1 (the steal and the force columns moving between cores cost more
/// than the work).
pub const DEFAULT_STREAM_GRAIN: usize = 8192;
pub const DEFAULT_PAIR_GRAIN: usize = 4096;

static STREAM_GRAIN: AtomicUsize = AtomicUsize::new(DEFAULT_STREAM_GRAIN);
static PAIR_GRAIN: AtomicUsize = AtomicUsize::new(DEFAULT_PAIR_GRAIN);

impl Grain {
    /// The current leaf size.
    #[must_use]
    pub fn size(self) -> usize {
        match self {
            Self::Stream => STREAM_GRAIN.load(Ordering::Relaxed),
            Self::Pair => PAIR_GRAIN.load(Ordering::Relaxed),
        }
    }
}

/// Sets the leaf sizes (process-wide). Results never depend on them, since the
/// reductions are exact or order-free; tests shrink them to make small systems split.
pub fn set_grains(stream: usize, pair: usize) {
    STREAM_GRAIN.store(stream.max(1), Ordering::Relaxed);
    PAIR_GRAIN.store(pair.max(1), Ordering::Relaxed);
}

/// Runs `leaf(offset, part)` on every leaf of the fixed halving tree (leaves of at most
/// `grain.size()` items) and folds the results with `combine` up the same tree. `offset` is
/// the leaf's first index within the whole.
pub fn split_reduce<S, R, L, C>(whole: S, grain: Grain, leaf: &L, combine: &C) -> R
where
    S: Split,
    R: Send,
    L: Fn(usize, S) -> R + Sync,
    C: Fn(R, R) -> R + Sync,
{
    let parallel = rayon::current_num_threads() > 1;
    recurse(whole, 0, grain.size(), parallel, leaf, combine)
}

fn recurse<S, R, L, C>(part: S, offset: usize, grain: usize, parallel: bool, leaf: &L, combine: &C) -> R
where
    S: Split,
    R: Send,
    L: Fn(usize, S) -> R + Sync,
    C: Fn(R, R) -> R + Sync,
{
    let len = part.len();
    if len <= grain {
        return leaf(offset, part);
    }
    let mid = len / 2;
    let (left, right) = part.split_at(mid);
    let (a, b) = if parallel {
        rayon::join(
            || recurse(left, offset, grain, parallel, leaf, combine),
            || recurse(right, offset + mid, grain, parallel, leaf, combine),
        )
    } else {
        (
            recurse(left, offset, grain, parallel, leaf, combine),
            recurse(right, offset + mid, grain, parallel, leaf, combine),
        )
    };
    combine(a, b)
}

impl<T: Send> Split for &mut [T] {
    fn len(&self) -> usize {
        <[T]>::len(self)
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sum_is_identical_for_any_thread_count() {
        let values: Vec<f64> = (0..100_000).map(|i| 1.0 / (1.0 + i as f64).powf(1.3)).collect();
        let run = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut v = values.clone();
            set_grains(1000, 1000);
            pool.install(|| {
                split_reduce(v.as_mut_slice(), Grain::Stream, &|_, s: &mut [f64]| s.iter().sum::<f64>(), &|a, b| a + b)
            })
        };
        assert_eq!(run(1).to_bits(), run(2).to_bits());
        assert_eq!(run(1).to_bits(), run(3).to_bits());
    }
}

/// Keeps the pool's other workers awake for as long as it lives.
///
/// Each of them runs a job that polls for work with `rayon::yield_now` instead of going
/// to sleep between the parallel stages of a step: on a small VM, waking a sleeping
/// worker costs more (~100 µs) than half the drift of a 16k-particle step. The cost is
/// that those cores spin while the step's serial parts run. Results do not change:
/// the split points are the same with or without it.
pub struct Spinners {
    stop: std::sync::Arc<std::sync::atomic::AtomicBool>,
    running: std::sync::Arc<AtomicUsize>,
}

impl Spinners {
    /// Occupies every worker of the current pool but the calling one, if `items` (the
    /// particle count) is large enough for the streaming loops to split at all.
    #[must_use]
    pub fn for_items(items: usize) -> Self {
        if items > Grain::Stream.size() {
            Self::start()
        } else {
            Self { stop: std::sync::Arc::default(), running: std::sync::Arc::default() }
        }
    }

    /// Occupies every worker of the current pool but the calling one.
    #[must_use]
    pub fn start() -> Self {
        let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
        let running = std::sync::Arc::new(AtomicUsize::new(0));
        if rayon::current_thread_index().is_some() {
            for _ in 1..rayon::current_num_threads() {
                let (stop, running) = (stop.clone(), running.clone());
                running.fetch_add(1, Ordering::SeqCst);
                rayon::spawn(move || {
                    while !stop.load(Ordering::Relaxed) {
                        if rayon::yield_now() != Some(rayon::Yield::Executed) {
                            std::hint::spin_loop();
                        }
                    }
                    running.fetch_sub(1, Ordering::SeqCst);
                });
            }
        }
        Self { stop, running }
    }
}

impl Drop for Spinners {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        while self.running.load(Ordering::SeqCst) > 0 {
            if rayon::yield_now() != Some(rayon::Yield::Executed) {
                std::hint::spin_loop();
            }
        }
    }
}
