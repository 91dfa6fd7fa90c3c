//! The sorted cell list: a uniform grid of cells at least one cutoff wide, the particles
//! counting-sorted into it (ties broken by `id`, so the order depends only on the
//! positions, never on the previous order), and the periodic stencil of neighbour
//! cells. The Verlet list built over it is `crate::neighbours`.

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
        Ok(Self {
            dims,
            inv_width,
            offsets,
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

    /// Calls `visit(slot range)` for each distinct cell in the 3x3x3 block around
    /// `cell` (periodic), each at most once.
    #[inline]
    pub fn for_each_neighbour_cell(&self, cell: usize, mut visit: impl FnMut(usize, usize)) {
        let [nx, ny, nz] = self.dims;
        let cx = cell % nx;
        let cy = (cell / nx) % ny;
        let cz = cell / (nx * ny);
        let wrap = |c: usize, o: isize, n: usize| ((c + n) as isize + o) as usize % n;
        for &oz in &self.offsets[2] {
            let z = wrap(cz, oz, nz);
            for &oy in &self.offsets[1] {
                let y = wrap(cy, oy, ny);
                for &ox in &self.offsets[0] {
                    let c = (z * ny + y) * nx + wrap(cx, ox, nx);
                    visit(self.cell_start[c] as usize, self.cell_start[c + 1] as usize);
                }
            }
        }
    }
}

impl CellGrid {
    /// Heap bytes held, for memory reports.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        [&self.cell_of, &self.cell_start, &self.order, &self.cursor].into_iter().map(crate::heap_bytes).sum()
    }
}
