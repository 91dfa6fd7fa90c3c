//! Sorted cell list and Verlet neighbour list with a displacement-triggered rebuild.
//!
//! A rebuild counting-sorts the particles into cell order (ties broken by `id`, so the
//! order depends only on the positions, never on the previous order), permutes every
//! column, and lists each pair closer than `cutoff = reach + skin` once. Between
//! rebuilds the pair list is reused; it stays complete while no particle has moved
//! more than skin/2 since the rebuild (then no pair can have closed by more than the
//! skin). The driver checks that with the displacement returned by the integrator.

use crate::{Particles, PeriodicBox};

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

/// Per-pair result of the last force evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairForce {
    /// Force on the pair's second particle `j` [N]; particle `i` gets exactly minus it.
    pub force: [f64; 3],
    /// Normal approach speed (v_i - v_j)·n [m/s], positive when closing.
    pub normal_speed: f64,
}

/// Bit 0 of a pair's contact state: in contact at the last force evaluation.
pub const IN_CONTACT: u8 = 1;
/// Bit 1: in contact at the evaluation before it.
pub const WAS_IN_CONTACT: u8 = 2;
/// Bit 2: the pair's force of the last evaluation is to be applied (in contact, or a
/// jump law's share just before contact).
pub const HAS_FORCE: u8 = 4;

/// The Verlet list: candidate pairs within the cutoff, their contact state and forces,
/// and for each particle the pairs it belongs to, ordered by partner id.
#[derive(Clone, Debug, Default)]
pub struct NeighbourList {
    /// Pair candidates (slot indices, i < j).
    pub pair_i: Vec<u32>,
    pub pair_j: Vec<u32>,
    /// `IN_CONTACT | WAS_IN_CONTACT | HAS_FORCE` bits per pair.
    pub contact: Vec<u8>,
    /// Force and normal speed per pair (valid where `contact & HAS_FORCE`).
    pub pair_force: Vec<PairForce>,
    /// Pairs of particle p are `refs[ref_start[p]..ref_start[p + 1]]`, sorted by the
    /// partner's id so a particle's force sum has the same order whatever the storage
    /// order; each entry is `pair << 1 | (p is the pair's j)`.
    pub ref_start: Vec<u32>,
    pub refs: Vec<u32>,
    /// Slots that have at least one candidate pair, ascending.
    pub touched: Vec<u32>,
    /// Positions at the last rebuild [m], for the skin trigger. f32 is ample: its
    /// rounding (< 1e-9 m in a 1 cm box) is 1e-4 of a typical skin and halves the
    /// bytes the drift pass streams.
    pub ref_x: Vec<f32>,
    pub ref_y: Vec<f32>,
    pub ref_z: Vec<f32>,
}

impl NeighbourList {
    /// Sorts `particles` into cell order and rebuilds the pair list for `cutoff`.
    /// Every pair's contact state starts cleared; the caller restores the contacts
    /// it knows (the history is keyed by id, which this crate does not know about).
    pub fn rebuild(
        &mut self,
        grid: &mut CellGrid,
        particles: &mut Particles,
        bx: &PeriodicBox,
        cutoff: f64,
        scratch: &mut Vec<f64>,
    ) {
        grid.sort(&particles.x, &particles.y, &particles.z, &particles.id);
        particles.permute(&grid.order, scratch);
        self.find_pairs(grid, particles, bx, cutoff);
        self.index_by_particle(particles);
        self.contact.clear();
        self.contact.resize(self.pair_i.len(), 0);
        self.pair_force.clear();
        self.pair_force.resize(self.pair_i.len(), PairForce::default());
        // The contact kick skips particles outside every pair, so their force must read
        // zero (it already does unless a contact ended farther away than the cutoff).
        // Particles with pairs keep theirs: the dashpot's velocity predictor uses it.
        for q in 0..particles.len() {
            if self.ref_start[q] == self.ref_start[q + 1] {
                particles.fx[q] = 0.0;
                particles.fy[q] = 0.0;
                particles.fz[q] = 0.0;
            }
        }
        for (r, x) in
            [(&mut self.ref_x, &particles.x), (&mut self.ref_y, &particles.y), (&mut self.ref_z, &particles.z)]
        {
            r.clear();
            r.extend(x.iter().map(|&c| c as f32));
        }
    }

    /// Number of candidate pairs.
    #[must_use]
    pub fn pair_count(&self) -> usize {
        self.pair_i.len()
    }

    fn find_pairs(&mut self, grid: &CellGrid, p: &Particles, bx: &PeriodicBox, cutoff: f64) {
        self.pair_i.clear();
        self.pair_j.clear();
        let cutoff_sq = cutoff * cutoff;
        let [lx, ly, lz] = bx.length;
        let [hx, hy, hz] = bx.half;
        for cell in 0..grid.cell_count() {
            let (first, last) = (grid.cell_start[cell] as usize, grid.cell_start[cell + 1] as usize);
            for i in first..last {
                let (xi, yi, zi) = (p.x[i], p.y[i], p.z[i]);
                grid.for_each_neighbour_cell(cell, |start, end| {
                    for j in start.max(i + 1)..end {
                        let dx = PeriodicBox::minimum_image(p.x[j] - xi, lx, hx);
                        let dy = PeriodicBox::minimum_image(p.y[j] - yi, ly, hy);
                        let dz = PeriodicBox::minimum_image(p.z[j] - zi, lz, hz);
                        if dx * dx + dy * dy + dz * dz < cutoff_sq {
                            self.pair_i.push(i as u32);
                            self.pair_j.push(j as u32);
                        }
                    }
                });
            }
        }
    }

    fn index_by_particle(&mut self, p: &Particles) {
        let n = p.len();
        self.ref_start.clear();
        self.ref_start.resize(n + 1, 0);
        for (&i, &j) in self.pair_i.iter().zip(&self.pair_j) {
            self.ref_start[i as usize + 1] += 1;
            self.ref_start[j as usize + 1] += 1;
        }
        for k in 1..=n {
            self.ref_start[k] += self.ref_start[k - 1];
        }
        self.refs.clear();
        self.refs.resize(self.ref_start[n] as usize, 0);
        // Fill using ref_start[p] as a cursor, then restore it by shifting back.
        for (k, (&i, &j)) in self.pair_i.iter().zip(&self.pair_j).enumerate() {
            let k = k as u32;
            for (slot, tag) in [(i, 0), (j, 1)] {
                let cursor = &mut self.ref_start[slot as usize];
                self.refs[*cursor as usize] = k << 1 | tag;
                *cursor += 1;
            }
        }
        for k in (1..=n).rev() {
            self.ref_start[k] = self.ref_start[k - 1];
        }
        self.ref_start[0] = 0;
        let (pair_i, pair_j) = (&self.pair_i, &self.pair_j);
        let partner = |r: u32| -> u64 {
            let k = (r >> 1) as usize;
            let slot = if r & 1 == 1 { pair_i[k] } else { pair_j[k] };
            p.id[slot as usize]
        };
        self.touched.clear();
        self.touched.extend((0..n as u32).filter(|&q| self.ref_start[q as usize] != self.ref_start[q as usize + 1]));
        for q in 0..n {
            let own = &mut self.refs[self.ref_start[q] as usize..self.ref_start[q + 1] as usize];
            if own.len() > 1 {
                own.sort_unstable_by_key(|&r| partner(r));
            }
        }
    }

    /// Heap bytes held, for memory reports.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        4 * (self.pair_i.capacity()
            + self.pair_j.capacity()
            + self.ref_start.capacity()
            + self.refs.capacity()
            + self.touched.capacity())
            + self.contact.capacity()
            + std::mem::size_of::<PairForce>() * self.pair_force.capacity()
            + 4 * (self.ref_x.capacity() + self.ref_y.capacity() + self.ref_z.capacity())
    }
}

impl CellGrid {
    /// Heap bytes held, for memory reports.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        4 * (self.cell_of.capacity() + self.cell_start.capacity() + self.order.capacity() + self.cursor.capacity())
    }
}
