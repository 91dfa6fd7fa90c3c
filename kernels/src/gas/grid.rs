//! The fully periodic grid of uniform cubic cells the gas lives on, and its row layout.
//!
//! A cell-centred field is a slice of `nx·ny·nz` values, cell (i, j, k) at index
//! `(k·ny + j)·nx + i` (x fastest): a row is the x line of cells at fixed (j, k), a plane
//! the `nx·ny` cells at fixed k. The streaming gas kernels walk rows as slices.

use super::poisson::SolveError;

/// A fully periodic grid of `nx × ny × nz` cubic cells of width `dx` [m].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PeriodicGrid {
    /// Cells along x (the fastest index).
    pub nx: usize,
    /// Cells along y.
    pub ny: usize,
    /// Cells along z (the slowest index).
    pub nz: usize,
    /// Cell width Δ [m].
    pub dx: f64,
}

impl PeriodicGrid {
    /// A validated grid: every count at least 1, `dx` finite and positive.
    pub fn new(nx: usize, ny: usize, nz: usize, dx: f64) -> Result<Self, SolveError> {
        let grid = Self { nx, ny, nz, dx };
        grid.validate()?;
        Ok(grid)
    }

    /// Checks the invariants of [`PeriodicGrid::new`] (the fields are public).
    pub fn validate(&self) -> Result<(), SolveError> {
        let cells = self.nx.checked_mul(self.ny).and_then(|p| p.checked_mul(self.nz));
        if self.nx == 0 || self.ny == 0 || self.nz == 0 || cells.is_none() || !(self.dx.is_finite() && self.dx > 0.0) {
            return Err(SolveError::InvalidGrid { nx: self.nx, ny: self.ny, nz: self.nz, dx: self.dx });
        }
        Ok(())
    }

    /// Number of cells.
    #[inline(always)]
    #[must_use]
    pub fn len(&self) -> usize {
        self.nx * self.ny * self.nz
    }

    /// True when the grid has no cells (never for a validated grid).
    #[inline(always)]
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Index of cell (i, j, k).
    #[inline(always)]
    #[must_use]
    pub fn index(&self, i: usize, j: usize, k: usize) -> usize {
        (k * self.ny + j) * self.nx + i
    }

    /// Cell (i, j, k) of an index.
    #[inline(always)]
    #[must_use]
    pub fn cell(&self, index: usize) -> [usize; 3] {
        [index % self.nx, (index / self.nx) % self.ny, index / (self.nx * self.ny)]
    }

    /// The z-plane holding height `z` in the periodic box: the k of
    /// [`crate::coupling::cell_of`] (beyond the last plane, the last; below 0, the first).
    #[inline(always)]
    #[must_use]
    pub fn plane_of(&self, z: f64) -> usize {
        ((z / self.dx) as usize).min(self.nz - 1)
    }

    /// Which axes have more than one cell (the others carry no coupling).
    #[must_use]
    pub fn active_axes(&self) -> [bool; 3] {
        [self.nx > 1, self.ny > 1, self.nz > 1]
    }

    /// First index of row (j, k).
    #[inline(always)]
    #[must_use]
    pub fn row(&self, j: usize, k: usize) -> usize {
        (k * self.ny + j) * self.nx
    }
}

/// `i + d` on a periodic axis of `n` cells, for `i < n` and small |d| (no division: the
/// streaming kernels call this for every row they read).
#[inline(always)]
#[must_use]
pub fn wrap(i: usize, d: isize, n: usize) -> usize {
    let n = n as isize;
    let mut s = i as isize + d;
    while s < 0 {
        s += n;
    }
    while s >= n {
        s -= n;
    }
    s as usize
}
