//! The sorted cell list: a uniform grid of cells at least one cutoff wide, the particles
//! counting-sorted into it (ties broken by `id`, so the order depends only on the
//! positions, never on the previous order), and the periodic stencil of neighbour
//! cells, pruned per particle to the cells within one cutoff of it. The Verlet list
//! built over it is `crate::neighbours`.

use crate::PeriodicBox;

/// Why a grid cannot be laid over a box.
#[derive(Clone, Debug, PartialEq)]
pub enum GridError {
    /// Minimum image needs every edge to be at least twice the neighbour cutoff.
    BoxTooSmall { axis: usize, length: f64, cutoff: f64 },
    /// The cutoff must be positive and finite.
    BadCutoff(f64),
}

impl std::fmt::Display for GridError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BoxTooSmall { axis, length, cutoff } => write!(
                f,
                "box edge {} = {length:e} m is shorter than twice the neighbour cutoff ({cutoff:e} m = contact reach + skin); \
                 periodic minimum image needs edge >= {:e} m: enlarge the box or reduce the skin",
                ["x", "y", "z"][*axis],
                2.0 * cutoff
            ),
            Self::BadCutoff(c) => write!(f, "neighbour cutoff {c:e} m must be positive and finite"),
        }
    }
}

impl std::error::Error for GridError {}

/// A uniform grid of cells at least `cutoff` wide, with particles counting-sorted into it.
#[derive(Clone, Debug)]
pub struct CellGrid {
    /// Cells along x, y, z.
    pub dims: [usize; 3],
    inv_width: [f64; 3],
    /// Offsets to visit along each axis: {0} for 1 cell, {0, 1} for 2 (where -1 and +1
    /// are the same cell), {-1, 0, 1} otherwise. So each neighbour cell is visited once.
    offsets: [Vec<isize>; 3],
    /// The cutoff in cell widths per axis, widened by 1e-6 of a width so that rounding
    /// in a point's place within its cell never prunes a cell it can reach.
    reach: [f64; 3],
    /// Cell of each particle, in the order before the last sort.
    cell_of: Vec<u32>,
    /// Particles of cell c are slots `cell_start[c]..cell_start[c + 1]` after the sort.
    pub cell_start: Vec<u32>,
    /// The last sort's permutation: new slot k holds old slot `order[k]`.
    pub order: Vec<u32>,
    /// Scatter cursor per cell, reused between sorts.
    cursor: Vec<u32>,
}

impl CellGrid {
    /// Lays cells of width >= `cutoff` over `bx`, coarsened so there are at most about
    /// as many cells as particles (a dilute box would otherwise spend its memory on
    /// empty cells).
    pub fn new(bx: &PeriodicBox, cutoff: f64, particle_count: usize) -> Result<Self, GridError> {
        if !(cutoff.is_finite() && cutoff > 0.0) {
            return Err(GridError::BadCutoff(cutoff));
        }
        for (axis, &length) in bx.length.iter().enumerate() {
            if length < 2.0 * cutoff {
                return Err(GridError::BoxTooSmall { axis, length, cutoff });
            }
        }
        let per_particle = (bx.volume() / particle_count.max(1) as f64).cbrt();
        let width = cutoff.max(per_particle);
        let mut dims = [1usize; 3];
        let mut inv_width = [0.0; 3];
        for a in 0..3 {
            dims[a] = ((bx.length[a] / width).floor() as usize).clamp(1, 1 << 20);
            inv_width[a] = dims[a] as f64 / bx.length[a];
        }
        let offsets = dims.map(|n| match n {
            1 => vec![0],
            2 => vec![0, 1],
            _ => vec![-1, 0, 1],
        });
        let reach = inv_width.map(|inv| cutoff * inv + 1e-6);
        Ok(Self {
            dims,
            inv_width,
            offsets,
            reach,
            cell_of: Vec::new(),
            cell_start: vec![0; dims[0] * dims[1] * dims[2] + 1],
            order: Vec::new(),
            cursor: Vec::new(),
        })
    }

    /// Number of cells.
    #[must_use]
    pub fn cell_count(&self) -> usize {
        self.dims[0] * self.dims[1] * self.dims[2]
    }

    #[inline]
    fn axis_index(&self, a: usize, coordinate: f64) -> usize {
        // A coordinate exactly at L (see `PeriodicBox::wrap`) belongs to the last cell.
        ((coordinate * self.inv_width[a]) as usize).min(self.dims[a] - 1)
    }

    /// Index of the cell holding point (x, y, z), x fastest.
    #[inline]
    #[must_use]
    pub fn cell_index(&self, x: f64, y: f64, z: f64) -> usize {
        let (cx, cy, cz) = (self.axis_index(0, x), self.axis_index(1, y), self.axis_index(2, z));
        (cz * self.dims[1] + cy) * self.dims[0] + cx
    }

    /// Counting sort into cell order, ties broken by id. Leaves the permutation in
    /// `order` and the cell offsets (valid once the columns are permuted) in `cell_start`.
    pub fn sort(&mut self, x: &[f64], y: &[f64], z: &[f64], id: &[u64]) {
        let n = x.len();
        let mut cell_of = std::mem::take(&mut self.cell_of);
        cell_of.clear();
        cell_of.extend((0..n).map(|k| self.cell_index(x[k], y[k], z[k]) as u32));
        self.cell_of = cell_of;
        self.cell_start.fill(0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        for c in 1..self.cell_start.len() {
            self.cell_start[c] += self.cell_start[c - 1];
        }
        self.order.clear();
        self.order.resize(n, 0);
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..self.cell_count()]);
        for (k, &c) in self.cell_of.iter().enumerate() {
            let cursor = &mut self.cursor[c as usize];
            self.order[*cursor as usize] = k as u32;
            *cursor += 1;
        }
        for c in 0..self.cell_count() {
            let cell = &mut self.order[self.cell_start[c] as usize..self.cell_start[c + 1] as usize];
            if cell.len() > 1 {
                cell.sort_unstable_by_key(|&k| id[k as usize]);
            }
        }
    }

    /// The periodic 3x3x3 block of cells around cell (`cx`, `cy`, `cz`), each distinct
    /// cell once. Made once per cell, not per particle.
    #[inline]
    #[must_use]
    pub fn stencil(&self, [cx, cy, cz]: [usize; 3]) -> Stencil {
        let cell = [cx, cy, cz];
        let wrapped: [[usize; 3]; 3] = std::array::from_fn(|a| {
            std::array::from_fn(|k| match cell[a] as isize + self.offsets[a].get(k).copied().unwrap_or(0) {
                -1 => self.dims[a] - 1,
                w if w as usize == self.dims[a] => 0,
                w => w as usize,
            })
        });
        let [nx, ny, _] = self.dims;
        Stencil { cell, row: wrapped[2].map(|z| wrapped[1].map(|y| (z * ny + y) * nx)), column: wrapped[0] }
    }

    /// Calls `visit(slot range)` for each cell of `stencil` that can hold a particle
    /// within the cutoff of `point` (which lies in the stencil's centre cell), in stencil
    /// order (z, y, x, each offset ascending). A cell wider than the cutoff is reached
    /// across a face only by points near that face, so a dilute box's coarse cells
    /// prune most of the block.
    #[inline]
    pub fn for_each_reachable_cell(&self, stencil: &Stencil, point: [f64; 3], mut visit: impl FnMut(usize, usize)) {
        let reachable: [(usize, [usize; 3]); 3] = std::array::from_fn(|a| {
            let within = point[a] * self.inv_width[a] - stencil.cell[a] as f64;
            let (low, high) = (within < self.reach[a], within > 1.0 - self.reach[a]);
            match (self.offsets[a].len(), low, high) {
                (1, ..) | (2, false, false) => (1, [0, 0, 0]),
                (2, ..) => (2, [0, 1, 0]),
                (_, false, false) => (1, [1, 0, 0]),
                (_, true, false) => (2, [0, 1, 0]),
                (_, false, true) => (2, [1, 2, 0]),
                (_, true, true) => (3, [0, 1, 2]),
            }
        });
        let [(nx, kx), (ny, ky), (nz, kz)] = reachable;
        for &z in &kz[..nz] {
            for &y in &ky[..ny] {
                let row = stencil.row[z][y];
                for &x in &kx[..nx] {
                    let c = row + stencil.column[x];
                    visit(self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
                }
            }
        }
    }
}

/// The cells around one cell: `row[kz][ky] + column[kx]` is the cell at stencil offset
/// index k along each axis (see `CellGrid::stencil`).
#[derive(Clone, Copy, Debug)]
pub struct Stencil {
    cell: [usize; 3],
    row: [[usize; 3]; 3],
    column: [usize; 3],
}

impl CellGrid {
    /// Heap bytes held, for memory reports.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        [&self.cell_of, &self.cell_start, &self.order, &self.cursor].into_iter().map(crate::heap_bytes).sum()
    }
}
