//! Deterministic fork-join over fixed blocks of a grid (runs of z-planes, of FFT lines).
//!
//! The blocks depend only on the grid's size, and every block computes its cells the
//! same way whoever runs it, so a pass gives the same bits for any thread count. Sums
//! never run across blocks: a pass leaves one partial per grid row (each summed in index
//! order) and [`pairwise_sum`] folds the rows by a fixed tree, which is independent of the
//! blocks too. As in [`crate::fork_join`], idle workers are expected to be kept awake by the
//! driver's [`crate::fork_join::Spinners`].

use super::grid::PeriodicGrid;
pub use rustfft::num_complex::Complex;

/// The partition of a grid's z-planes into blocks of `planes` planes (the last may be
/// shorter).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Blocks {
    /// Planes per block.
    pub planes: usize,
    /// Number of blocks.
    pub count: usize,
    /// Cells per plane.
    pub plane_cells: usize,
    /// Rows per plane.
    pub plane_rows: usize,
}

/// Cells a block should have at least: a few tens of µs of work, so that a block costs
/// far more than the steal that hands it to another worker.
const MIN_BLOCK_CELLS: usize = 4096;
/// At most this many blocks: each block recomputes the z-fluxes of the plane below it.
const MAX_BLOCKS: usize = 8;

impl Blocks {
    /// The default partition for `grid`: an even number of blocks (balanced on 2 workers)
    /// up to [`MAX_BLOCKS`], of at least [`MIN_BLOCK_CELLS`] cells when the grid allows.
    #[must_use]
    pub fn new(grid: &PeriodicGrid) -> Self {
        let mut count = (grid.len() / MIN_BLOCK_CELLS).clamp(1, MAX_BLOCKS);
        if count > 1 && count % 2 == 1 {
            count += 1;
        }
        Self::with_planes(grid, grid.nz.div_ceil(count))
    }

    /// Blocks of `planes` planes (at least 1, at most all).
    #[must_use]
    pub fn with_planes(grid: &PeriodicGrid, planes: usize) -> Self {
        let planes = planes.clamp(1, grid.nz);
        Self { planes, count: grid.nz.div_ceil(planes), plane_cells: grid.nx * grid.ny, plane_rows: grid.ny }
    }

    /// The blocks for a step spread over `size` processes, each computing whole blocks
    /// ([`parts`] of them): of blocks of at most `self.planes` planes, those whose
    /// busiest process has the fewest planes, and of those the largest. Whole blocks of
    /// 4 planes split nz = 30 into 16 and 14 planes, and the process with 16 sets the
    /// pace; blocks of 3 split it 15 and 15. The bits do not depend on the blocks.
    #[must_use]
    pub fn for_processes(self, grid: &PeriodicGrid, size: usize) -> Self {
        let busiest = |planes: usize| Self::with_planes(grid, planes).busiest(grid.nz, size);
        let planes = (1..=self.planes).rev().min_by_key(|&p| busiest(p)).unwrap_or(self.planes);
        Self::with_planes(grid, planes)
    }

    /// The z-planes (of `nz`) each of `size` processes computes: whole blocks, [`parts`]
    /// of them.
    #[must_use]
    pub fn plane_parts(&self, nz: usize, size: usize) -> Vec<std::ops::Range<usize>> {
        parts(self.count, size).iter().map(|r| (r.start * self.planes).min(nz)..(r.end * self.planes).min(nz)).collect()
    }

    /// The most planes any of `size` processes computes.
    fn busiest(&self, nz: usize, size: usize) -> usize {
        self.plane_parts(nz, size).iter().map(ExactSizeIterator::len).max().unwrap_or(0)
    }

    /// Cells per block (the chunk length of a cell field).
    #[must_use]
    pub fn cells(&self) -> usize {
        self.planes * self.plane_cells
    }

    /// Rows per block (the chunk length of a per-row field).
    #[must_use]
    pub fn rows(&self) -> usize {
        self.planes * self.plane_rows
    }
}

/// Runs of indices of a field, sent to or received from each process in turn.
pub type Runs = Vec<Vec<std::ops::Range<usize>>>;

/// How a fluid step's passes are shared out over processes: each computes its part of
/// every pass (whole blocks of z-planes, so each cell gets the same bits whoever computes
/// it) and exchanges with the others what they read of it. [`Alone`] is one process,
/// which computes everything and exchanges nothing.
pub trait Spread {
    /// This process, `0..size`.
    fn rank(&self) -> usize;
    /// The number of processes.
    fn size(&self) -> usize;
    /// Gives every process, in each of `fields`, the values process r computed: units
    /// `parts[r]` of `unit` values each (the last unit may be cut short by the field's
    /// end). For small things: per-row partial sums, a few numbers per process.
    fn share(&mut self, fields: &mut [&mut [f64]], unit: usize, parts: &[std::ops::Range<usize>]);
    /// Sends the runs `send[r]` of each of `fields` (in order) to process r, and fills
    /// the runs `receive[r]` from what process r sent here: halo planes, transposes.
    fn swap(
        &mut self,
        fields: &mut [&mut [f64]],
        send: &[Vec<std::ops::Range<usize>>],
        receive: &[Vec<std::ops::Range<usize>>],
    );
    /// [`Spread::swap`] for a complex field (the pressure solve's spectra).
    fn swap_complex(
        &mut self,
        field: &mut [Complex<f64>],
        send: &[Vec<std::ops::Range<usize>>],
        receive: &[Vec<std::ops::Range<usize>>],
    );
    /// The largest of each value over the processes (exact in any order).
    fn max(&mut self, values: &mut [f64]);
}

/// One process: every pass is whole here, nothing to exchange.
#[derive(Clone, Copy, Debug, Default)]
pub struct Alone;

impl Spread for Alone {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn share(&mut self, _: &mut [&mut [f64]], _: usize, _: &[std::ops::Range<usize>]) {}
    fn swap(&mut self, _: &mut [&mut [f64]], _: &[Vec<std::ops::Range<usize>>], _: &[Vec<std::ops::Range<usize>>]) {}
    fn swap_complex(
        &mut self,
        _: &mut [Complex<f64>],
        _: &[Vec<std::ops::Range<usize>>],
        _: &[Vec<std::ops::Range<usize>>],
    ) {
    }
    fn max(&mut self, _: &mut [f64]) {}
}

/// The halo of process `rank` that owns z-planes `planes[rank]` of planes of
/// `plane_cells` cells: the `width` planes below and above its own (periodic), as
/// (what it sends to each process, what it receives from each), in the order both
/// sides list them. A process with no planes reads nothing.
#[must_use]
pub fn halo_runs(
    planes: &[std::ops::Range<usize>],
    rank: usize,
    nz: usize,
    plane_cells: usize,
    width: usize,
) -> (Runs, Runs) {
    let size = planes.len();
    let owner = |k: usize| planes.iter().position(|p| p.contains(&k)).expect("the parts cover the planes");
    // The planes process r reads from others, in order.
    let halo = |r: usize| -> Vec<usize> {
        let own = &planes[r];
        if own.is_empty() {
            return Vec::new();
        }
        let mut list = Vec::new();
        for d in 1..=width.min(nz) {
            for k in [(own.start + nz * width - d) % nz, (own.end - 1 + d) % nz] {
                if !own.contains(&k) && !list.contains(&k) {
                    list.push(k);
                }
            }
        }
        list
    };
    let plane = |k: usize| k * plane_cells..(k + 1) * plane_cells;
    let mut send = vec![Vec::new(); size];
    let mut receive = vec![Vec::new(); size];
    for r in 0..size {
        for k in halo(r) {
            let s = owner(k);
            if r == rank {
                receive[s].push(plane(k));
            }
            if s == rank {
                send[r].push(plane(k));
            }
        }
    }
    (send, receive)
}

/// `count` units cut into `size` contiguous parts, the first ones shorter by at most 1.
#[must_use]
pub fn parts(count: usize, size: usize) -> Vec<std::ops::Range<usize>> {
    (0..size).map(|r| r * count / size..(r + 1) * count / size).collect()
}

/// [`for_blocks`] over blocks `range` only: output `i`'s chunks start at block
/// `range.start`, and `leaf` is told the blocks' own indices.
///
/// # Panics
/// If `scratch` has fewer than `range.len()` entries (and `range` is not empty).
pub fn for_block_range<T, S, R, const N: usize>(
    range: std::ops::Range<usize>,
    sizes: [usize; N],
    outputs: [&mut [T]; N],
    scratch: &mut [S],
    leaf: &(impl Fn(usize, [&mut [T]; N], &mut S) -> R + Sync),
    combine: &(impl Fn(R, R) -> R + Sync),
) -> Option<R>
where
    T: Send,
    S: Send,
    R: Send,
{
    if range.is_empty() {
        return None;
    }
    let mut i = 0;
    let outputs = outputs.map(|o| {
        let (from, to) = (range.start * sizes[i], range.end * sizes[i]);
        i += 1;
        let len = o.len();
        &mut o[from.min(len)..to.min(len)]
    });
    let first = range.start;
    Some(for_blocks(range.len(), sizes, outputs, scratch, &|block, chunks, s| leaf(first + block, chunks, s), combine))
}

/// Runs `leaf(block, chunks, scratch)` for blocks `0..count` and folds the results with
/// `combine` up a fixed halving tree. Output `i` is cut into chunks of `sizes[i]` items,
/// one per block (the last chunk takes what is left); `scratch` has one entry per block.
/// Blocks run in parallel (`rayon::join`) when the pool has more than one thread.
///
/// # Panics
/// If `scratch` has fewer than `count` entries.
pub fn for_blocks<T, S, R, const N: usize>(
    count: usize,
    sizes: [usize; N],
    outputs: [&mut [T]; N],
    scratch: &mut [S],
    leaf: &(impl Fn(usize, [&mut [T]; N], &mut S) -> R + Sync),
    combine: &(impl Fn(R, R) -> R + Sync),
) -> R
where
    T: Send,
    S: Send,
    R: Send,
{
    assert!(count >= 1 && scratch.len() >= count, "for_blocks: {count} blocks, {} scratch entries", scratch.len());
    let parallel = rayon::current_num_threads() > 1;
    recurse(0, count, sizes, outputs, &mut scratch[..count], parallel, leaf, combine)
}

#[allow(clippy::too_many_arguments)]
fn recurse<T, S, R, const N: usize>(
    first: usize,
    count: usize,
    sizes: [usize; N],
    outputs: [&mut [T]; N],
    scratch: &mut [S],
    parallel: bool,
    leaf: &(impl Fn(usize, [&mut [T]; N], &mut S) -> R + Sync),
    combine: &(impl Fn(R, R) -> R + Sync),
) -> R
where
    T: Send,
    S: Send,
    R: Send,
{
    if count == 1 {
        return leaf(first, outputs, &mut scratch[0]);
    }
    let half = count / 2;
    let (low, high) = split_all(outputs, sizes.map(|s| s * half));
    let (scratch_low, scratch_high) = scratch.split_at_mut(half);
    let (a, b) = if parallel {
        rayon::join(
            || recurse(first, half, sizes, low, scratch_low, parallel, leaf, combine),
            || recurse(first + half, count - half, sizes, high, scratch_high, parallel, leaf, combine),
        )
    } else {
        (
            recurse(first, half, sizes, low, scratch_low, parallel, leaf, combine),
            recurse(first + half, count - half, sizes, high, scratch_high, parallel, leaf, combine),
        )
    };
    combine(a, b)
}

/// Cuts every slice at its own index (clamped to its length).
fn split_all<'a, T, const N: usize>(
    mut outputs: [&'a mut [T]; N],
    at: [usize; N],
) -> ([&'a mut [T]; N], [&'a mut [T]; N]) {
    let mut low: [&mut [T]; N] = std::array::from_fn(|_| <&mut [T]>::default());
    let mut high: [&mut [T]; N] = std::array::from_fn(|_| <&mut [T]>::default());
    for i in 0..N {
        let whole = std::mem::take(&mut outputs[i]);
        let (l, h) = whole.split_at_mut(at[i].min(whole.len()));
        low[i] = l;
        high[i] = h;
    }
    (low, high)
}

/// Sum by a fixed pairwise tree (leaves of up to 8 values summed in order): the same bits
/// whatever computed the values.
#[must_use]
pub fn pairwise_sum(v: &[f64]) -> f64 {
    if v.len() <= 8 {
        return v.iter().sum();
    }
    let (a, b) = v.split_at(v.len() / 2);
    pairwise_sum(a) + pairwise_sum(b)
}

/// [`pairwise_sum`] of `value(r)` over `rows`, per component, without storing them:
/// the same tree, so the same bits as summing the stored values.
pub fn pairwise_sum_of(rows: std::ops::Range<usize>, value: &impl Fn(usize) -> [f64; 3]) -> [f64; 3] {
    if rows.len() <= 8 {
        // The leaf through `pairwise_sum` itself, so that even the zeros' signs agree.
        let mut leaf = [[0.0; 8]; 3];
        let n = rows.len();
        for (i, r) in rows.enumerate() {
            let v = value(r);
            for a in 0..3 {
                leaf[a][i] = v[a];
            }
        }
        return leaf.map(|column| pairwise_sum(&column[..n]));
    }
    let mid = rows.start + rows.len() / 2;
    let (low, high) = (pairwise_sum_of(rows.start..mid, value), pairwise_sum_of(mid..rows.end, value));
    [low[0] + high[0], low[1] + high[1], low[2] + high[2]]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_cover_the_planes_and_run_every_block_once() {
        for (nx, ny, nz, planes) in [(3, 4, 7, 2), (30, 120, 30, 4), (5, 5, 1, 1), (2, 2, 9, 9)] {
            let grid = PeriodicGrid::new(nx, ny, nz, 1.0).unwrap();
            let b = Blocks::with_planes(&grid, planes);
            let mut owner = vec![usize::MAX; grid.len()];
            let mut scratch = vec![0usize; b.count];
            let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
            let total = pool.install(|| {
                for_blocks(
                    b.count,
                    [b.cells()],
                    [owner.as_mut_slice()],
                    &mut scratch,
                    &|block, [chunk], runs| {
                        *runs += 1;
                        chunk.fill(block);
                        chunk.len()
                    },
                    &|a, c| a + c,
                )
            });
            assert_eq!(total, grid.len());
            assert!(scratch.iter().all(|&r| r == 1), "{scratch:?}");
            for (c, &o) in owner.iter().enumerate() {
                assert_eq!(o, grid.cell(c)[2] / b.planes, "cell {c}");
            }
        }
        let w60 = PeriodicGrid::new(30, 120, 30, 1.0).unwrap();
        assert_eq!(Blocks::new(&w60).count, 8);
    }

    /// Spread over processes, the busiest one has as few planes as whole blocks allow,
    /// in blocks as large as that allows: nz = 30 over 2 processes in blocks of 3
    /// (15 planes each, where the default blocks of 4 give 16 and 14).
    #[test]
    fn blocks_for_processes_balance_the_planes() {
        let w60 = PeriodicGrid::new(30, 120, 30, 1.0).unwrap();
        let default = Blocks::new(&w60);
        assert_eq!(default.for_processes(&w60, 1), default);
        assert_eq!(default.for_processes(&w60, 2).planes, 3);
        assert_eq!(default.for_processes(&w60, 3).planes, 2);
        for (nz, planes) in [(30, 4), (9, 2), (17, 8), (1, 1), (64, 8)] {
            let grid = PeriodicGrid::new(4, 4, nz, 1.0).unwrap();
            let given = Blocks::with_planes(&grid, planes);
            for size in 1..=9 {
                let b = given.for_processes(&grid, size);
                let busiest = |b: Blocks| b.busiest(nz, size);
                let covered: usize = b.plane_parts(nz, size).iter().map(ExactSizeIterator::len).sum();
                assert_eq!(covered, nz);
                assert!(b.planes <= planes);
                // No block size up to the given one does better, and none larger does as well.
                for p in 1..=planes {
                    let other = Blocks::with_planes(&grid, p);
                    assert!(busiest(b) <= busiest(other), "nz {nz}, {size} processes: {p} beats {}", b.planes);
                    if p > b.planes {
                        assert!(busiest(other) > busiest(b), "nz {nz}, {size} processes: {p} as good as {}", b.planes);
                    }
                }
                assert!(busiest(b) >= nz.div_ceil(size));
            }
        }
    }

    #[test]
    fn pairwise_sum_is_a_fixed_tree() {
        let v: Vec<f64> = (0..1000).map(|i| 1.0 / (1.0 + f64::from(i)).powf(1.7)).collect();
        let direct: f64 = v.iter().sum();
        assert!((pairwise_sum(&v) - direct).abs() < 1e-14);
        let (a, b) = v.split_at(500);
        assert_eq!(pairwise_sum(&v).to_bits(), (pairwise_sum(a) + pairwise_sum(b)).to_bits());
    }
}
