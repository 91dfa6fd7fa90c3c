//! Gas-particle coupling on the MAC grid (physics.md §6): deposition of particle
//! volume and drag to cells, interpolation of gas fields to particles, and the two
//! loops of a fluid step that do both ([`Coupling::deposit`], [`Coupling::hold_gas_forces`]).
//!
//! Both directions use the same cell weights, so the drag momentum a particle gets is
//! exactly what the gas loses: with face values averaged from cells and cell velocities
//! averaged from faces, Σ_f K_f u_f V = Σ_c K_c ū_c V = Σ_p f_p ū(x_p) by summation by
//! parts on the periodic grid.

use crate::drag::{particle_drag_coefficient, AtGasFraction, DragLaw, GasProperties};
use crate::fork_join::{split_reduce, Grain, Split};
use crate::gas::flow::{Exchange, HeldFields};
use crate::gas::grid::PeriodicGrid;
use crate::Particles;

/// How particles and cells share weights.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scheme {
    /// Particle-in-cell: the cell holding the centre gets everything (MFiX's NONE).
    ParticleInCell,
    /// Trilinear weights between the 8 cell centres around the particle (MFiX's LINEAR_HAT).
    LinearHat,
}

/// Up to 8 (cell, weight) pairs whose weights sum to 1.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Weights {
    pub cells: [usize; 8],
    pub weights: [f64; 8],
    pub len: usize,
}

impl Weights {
    /// The pairs in use.
    pub fn iter(&self) -> impl Iterator<Item = (usize, f64)> + '_ {
        self.cells[..self.len].iter().copied().zip(self.weights[..self.len].iter().copied())
    }
}

/// The cell holding `position` (inside the periodic box of `grid`): a particle's one
/// cell under particle-in-cell.
#[must_use]
#[inline]
pub fn cell_of(grid: &PeriodicGrid, position: [f64; 3]) -> usize {
    let n = [grid.nx, grid.ny, grid.nz];
    let [i, j, k] = [0, 1, 2].map(|a| ((position[a] / grid.dx) as usize).min(n[a] - 1));
    grid.index(i, j, k)
}

/// The weights of a particle at `position` (inside the periodic box of `grid`).
#[must_use]
pub fn weights(grid: &PeriodicGrid, scheme: Scheme, position: [f64; 3]) -> Weights {
    let n = [grid.nx, grid.ny, grid.nz];
    let index = |i: [usize; 3]| (i[2] * n[1] + i[1]) * n[0] + i[0];
    match scheme {
        Scheme::ParticleInCell => Weights {
            cells: [cell_of(grid, position), 0, 0, 0, 0, 0, 0, 0],
            weights: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            len: 1,
        },
        Scheme::LinearHat => {
            // Cell centres sit at (i + 1/2) Δ; s = position in centre units.
            let mut low = [0usize; 3];
            let mut frac = [0.0f64; 3];
            for a in 0..3 {
                let s = position[a] / grid.dx - 0.5;
                let f = s.floor();
                frac[a] = s - f;
                low[a] = ((f as isize).rem_euclid(n[a] as isize)) as usize;
            }
            let mut w = Weights { cells: [0; 8], weights: [0.0; 8], len: 8 };
            for corner in 0..8 {
                let mut i = [0usize; 3];
                let mut weight = 1.0;
                for a in 0..3 {
                    let up = (corner >> a) & 1 == 1;
                    i[a] = if up { (low[a] + 1) % n[a] } else { low[a] };
                    weight *= if up { frac[a] } else { 1.0 - frac[a] };
                }
                w.cells[corner] = index(i);
                w.weights[corner] = weight;
            }
            w
        }
    }
}

/// Cell `c`'s indices along each axis and the index strides of the axes.
#[inline]
fn cell_axes(grid: &PeriodicGrid, c: usize) -> ([usize; 3], [usize; 3], [usize; 3]) {
    let n = [grid.nx, grid.ny, grid.nz];
    let row = c / n[0];
    ([c % n[0], row % n[1], row / n[1]], n, [1, n[0], n[0] * n[1]])
}

/// The periodic neighbours of cell `c` below and above it along axis `a`, without a
/// division (a neighbour past the edge wraps to the far side; on an axis of one cell,
/// both are `c`).
#[inline]
fn below_above(c: usize, x: [usize; 3], n: [usize; 3], stride: [usize; 3], a: usize) -> (usize, usize) {
    let span = (n[a] - 1) * stride[a];
    let below = if x[a] == 0 { c + span } else { c - stride[a] };
    let above = if x[a] + 1 == n[a] { c - span } else { c + stride[a] };
    (below, above)
}

/// Gas velocity at cell centres: the mean of the two faces in each direction.
#[must_use]
pub fn cell_velocity(grid: &PeriodicGrid, vel: &[Vec<f64>; 3], c: usize) -> [f64; 3] {
    let (x, n, stride) = cell_axes(grid, c);
    [0, 1, 2].map(|a| {
        let (below, _) = below_above(c, x, n, stride, a);
        0.5 * (vel[a][below] + vel[a][c])
    })
}

/// Gradient of a cell-centred field at cell centres: central differences, i.e. the
/// mean of the two face gradients, consistent with the gas side's face gradients.
#[must_use]
pub fn cell_gradient(grid: &PeriodicGrid, field: &[f64], c: usize) -> [f64; 3] {
    let (x, n, stride) = cell_axes(grid, c);
    [0, 1, 2].map(|a| {
        let (down, up) = below_above(c, x, n, stride, a);
        (field[up] - field[down]) / (2.0 * grid.dx)
    })
}

/// Interpolates a cell-centred quantity to a particle with its weights.
#[must_use]
pub fn interpolate(w: &Weights, value: impl Fn(usize) -> f64) -> f64 {
    w.iter().map(|(c, weight)| weight * value(c)).sum()
}

/// Interpolates a cell-centred vector, evaluating it once per cell.
#[must_use]
pub fn interpolate_vector(w: &Weights, value: impl Fn(usize) -> [f64; 3]) -> [f64; 3] {
    let mut sum = [0.0; 3];
    for (c, weight) in w.iter() {
        let v = value(c);
        for a in 0..3 {
            sum[a] += weight * v[a];
        }
    }
    sum
}

/// The smallest gas fraction a cell is given: 1 - 0.64, random close packing.
///
/// Particle-in-cell deposition counts centres, so a cell of a dense but legitimate packing
/// (a settled bed, a close-packed cluster) can hold more particle volume than random close
/// packing allows on average, and even more than the cell's own volume. Such a cell's gas
/// fraction is floored here rather than stopping the run: the drag laws and the projection
/// then see at most random close packing, and every field stays finite. The particles of
/// a floored cell share the solid volume the gas now sees, 1 - ε, instead of their own:
/// their pressure-gradient and mean-gradient forces are scaled by (1 - ε)/φ_deposited, so
/// those forces still cancel the gas's exactly and the momentum ledger stays exact (drag
/// does not depend on the floor). The cost is that the gas continuity and the buoyancy in
/// those cells see less than all of the particle volume; [`Packing`] reports it, and
/// `riser run` says so once. Overlapping particles, the other way to pack a cell, stop
/// the run in the DEM health check long before.
pub const MIN_GAS_FRACTION: f64 = 0.36;

/// Cells whose deposited gas fraction fell below [`MIN_GAS_FRACTION`] in a fluid step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Packing {
    /// Cells floored.
    pub floored_cells: usize,
    /// The densest cell and its gas fraction before the floor.
    pub densest_cell: [usize; 3],
    pub densest_gas_fraction: f64,
}

/// The coupling of one grid: its weights, drag law and the gas's properties.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coupling {
    pub grid: PeriodicGrid,
    pub scheme: Scheme,
    pub drag: DragLaw,
    pub gas: GasProperties,
}

/// The coupling's working columns, grown once to the run's size, so a fluid step
/// allocates nothing.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CouplingScratch {
    /// Per cell: the particle volume deposited [m³].
    solid: Vec<f64>,
    /// Per storage slot: the particle's drag coefficient f̃ of this step [kg/s].
    coefficient: Vec<f64>,
    /// Per cell, when some cell is floored: (1 - ε)/φ_deposited, the share of their own
    /// volume its particles' pressure forces act on (1 elsewhere).
    pressure_share: Vec<f64>,
    /// Per storage slot and corner: the cells and weights of the particle ([`Weights`]).
    slot_cells: Vec<u32>,
    slot_weights: Vec<f64>,
    /// The (particle, corner) entries grouped by cell: cell c's are
    /// `cell_start[c]..cell_start[c + 1]`, in id order (then corner order) within a cell.
    cell_start: Vec<u32>,
    entry_slot: Vec<u32>,
    entry_weight: Vec<f64>,
    /// Per entry (particle-in-cell): the particle's f̃, before it goes to `coefficient`.
    entry_coefficient: Vec<f64>,
    /// Particle-in-cell: the cells the last deposit found occupied, ascending. Every
    /// other cell of the exchange deposited with this scratch holds the empty values
    /// (ε = 1, no solid, no drag), so a deposit resets only these and writes the
    /// occupied ones, instead of rewriting every cell.
    occupied: Vec<u32>,
}

impl CouplingScratch {
    /// Particle-in-cell, after a deposit: the slots of the particles in cells `cells`,
    /// in cell order (and id order within a cell).
    #[must_use]
    pub fn slots_in_cells(&self, cells: std::ops::Range<usize>) -> &[u32] {
        &self.entry_slot[self.cell_start[cells.start] as usize..self.cell_start[cells.end] as usize]
    }
}

/// The cell-grouped entries of one fluid step, read by the per-cell sums.
#[derive(Clone, Copy)]
struct Entries<'a> {
    cell_start: &'a [u32],
    slot: &'a [u32],
    weight: &'a [f64],
}

impl Entries<'_> {
    /// The (slot, weight) pairs of cell `c`, in the order the sums run.
    #[inline]
    fn of(&self, c: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let range = self.cell_start[c] as usize..self.cell_start[c + 1] as usize;
        self.slot[range.clone()].iter().map(|&k| k as usize).zip(self.weight[range].iter().copied())
    }
}

/// Equally long f64 columns cut together (cell fields, or per-particle accelerations).
struct CellColumns<'a, const N: usize>([&'a mut [f64]; N]);

impl<const N: usize> Split for CellColumns<'_, N> {
    fn len(&self) -> usize {
        self.0[0].len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        let mut left: [&mut [f64]; N] = std::array::from_fn(|_| Default::default());
        let mut right: [&mut [f64]; N] = std::array::from_fn(|_| Default::default());
        for (a, column) in self.0.into_iter().enumerate() {
            (left[a], right[a]) = column.split_at_mut(mid);
        }
        (Self(left), Self(right))
    }
}

/// Cell `c`'s deposited particle volume [m³] and its gas fraction before and after the
/// floor at [`MIN_GAS_FRACTION`], summed over its entries in their order.
#[inline]
fn cell_gas_fraction(entries: &Entries<'_>, c: usize, radius: &[f64], volume: f64) -> (f64, f64, f64) {
    let mut sum = 0.0;
    for (k, w) in entries.of(c) {
        sum += w * (std::f64::consts::PI / 6.0 * (2.0 * radius[k]).powi(3));
    }
    let gas_fraction = 1.0 - sum / volume;
    // Not `max`, which would turn a NaN (from a non-finite particle) into the floor.
    let floored = if gas_fraction < MIN_GAS_FRACTION { MIN_GAS_FRACTION } else { gas_fraction };
    (sum, gas_fraction, floored)
}

/// Cells `first..` with their columns and the entries they hold, cut at a cell boundary.
struct CellsAndEntries<'a> {
    first: usize,
    cell_start: &'a [u32],
    cells: [&'a mut [f64]; 6],
    coefficient: &'a mut [f64],
}

impl Split for CellsAndEntries<'_> {
    fn len(&self) -> usize {
        self.cells[0].len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (first, cell_start) = (self.first, self.cell_start);
        let (low, high) = CellColumns(self.cells).split_at(mid);
        let cut = (cell_start[first + mid] - cell_start[first]) as usize;
        let (a, b) = self.coefficient.split_at_mut(cut);
        (
            Self { first, cell_start, cells: low.0, coefficient: a },
            Self { first: first + mid, cell_start, cells: high.0, coefficient: b },
        )
    }
}

impl Coupling {
    fn weights(&self, p: &Particles, k: usize) -> Weights {
        weights(&self.grid, self.scheme, [p.x[k], p.y[k], p.z[k]])
    }

    /// Corners per particle: 1 or 8.
    fn corners(&self) -> usize {
        match self.scheme {
            Scheme::ParticleInCell => 1,
            Scheme::LinearHat => 8,
        }
    }

    /// Groups every particle's (cell, weight) entries by cell, in id order within a cell
    /// (`slots` lists slots in id order): a counting sort, so that each cell's sums run
    /// in the order the old serial scatter visited them (the same bits) while cells are
    /// summed in parallel. The weights are computed in parallel in storage order.
    fn group_by_cell(&self, p: &Particles, slots: &[u32], scratch: &mut CouplingScratch) {
        let corners = self.corners();
        let cells = self.grid.len();
        scratch.slot_cells.resize(p.len() * corners, 0);
        scratch.slot_weights.resize(p.len() * corners, 0.0);
        split_reduce(
            SlotWeights { cells: &mut scratch.slot_cells, weights: &mut scratch.slot_weights, corners },
            Grain::Pair,
            &|offset, part: SlotWeights<'_>| {
                for i in 0..part.cells.len() / corners {
                    let w = self.weights(p, offset + i);
                    for corner in 0..corners {
                        part.cells[i * corners + corner] = w.cells[corner] as u32;
                        part.weights[i * corners + corner] = w.weights[corner];
                    }
                }
            },
            &|(), ()| (),
        );
        let start = &mut scratch.cell_start;
        start.clear();
        start.resize(cells + 1, 0);
        for &c in &scratch.slot_cells {
            start[c as usize + 1] += 1;
        }
        let mut running = 0;
        for entries_to_here in start.iter_mut() {
            running += *entries_to_here;
            *entries_to_here = running;
        }
        // Placement moves each cell's cursor from its start to the next cell's start, so
        // the cursors are kept in the slots of the cell above and shifted back after.
        scratch.entry_slot.resize(scratch.slot_cells.len(), 0);
        scratch.entry_weight.resize(scratch.slot_cells.len(), 0.0);
        for &k in slots {
            let first = k as usize * corners;
            for e in first..first + corners {
                let c = scratch.slot_cells[e] as usize;
                let at = start[c] as usize;
                start[c] += 1;
                scratch.entry_slot[at] = k;
                scratch.entry_weight[at] = scratch.slot_weights[e];
            }
        }
        start.copy_within(0..cells, 1);
        start[0] = 0;
    }

    /// Step 1 of a fluid step, particles -> cells: the gas fraction ε^n (floored at
    /// [`MIN_GAS_FRACTION`]), then each particle's drag coefficient against the gas
    /// velocity `vel` at t^n, deposited with its velocity into `exchange`. `slots` lists
    /// slots in id order: each cell's sums run in id order, so they do not depend on
    /// storage order, and cells are summed in parallel.
    ///
    /// Drag per particle uses f̃ = f_gp / (1 + Δt_f f_gp / m): backward Euler of the
    /// particle-gas relaxation over the fluid step, stable for any Δt_f.
    pub fn deposit(
        &self,
        vel: &[Vec<f64>; 3],
        p: &Particles,
        slots: &[u32],
        dt: f64,
        exchange: &mut Exchange,
        scratch: &mut CouplingScratch,
    ) -> Packing {
        self.deposit_cells(vel, p, slots, dt, exchange, scratch, None)
    }

    /// [`Coupling::deposit`] into the cells `only`, when given (a process of a
    /// spread gas step deposits its own planes): the other cells, and the drag
    /// coefficients of particles outside them, are left as they were, and the packing
    /// is these cells'. `vel` is read at these cells and the planes just below them.
    /// Particle-in-cell only: the trilinear scheme's coefficients read the gas fraction
    /// around each particle.
    ///
    /// # Panics
    /// With `only` given and the trilinear scheme.
    #[allow(clippy::too_many_arguments)]
    pub fn deposit_cells(
        &self,
        vel: &[Vec<f64>; 3],
        p: &Particles,
        slots: &[u32],
        dt: f64,
        exchange: &mut Exchange,
        scratch: &mut CouplingScratch,
        only: Option<std::ops::Range<usize>>,
    ) -> Packing {
        assert!(
            only.is_none() || self.scheme == Scheme::ParticleInCell,
            "a deposit into some cells is particle-in-cell's"
        );
        let grid = &self.grid;
        let volume = grid.dx.powi(3);
        self.group_by_cell(p, slots, scratch);
        let cells = exchange.eps.len();
        scratch.solid.resize(cells, 0.0);
        let CouplingScratch {
            solid,
            coefficient,
            pressure_share,
            slot_cells,
            cell_start,
            entry_slot,
            entry_weight,
            entry_coefficient,
            occupied,
            ..
        } = scratch;
        let entries = Entries { cell_start, slot: entry_slot, weight: entry_weight };
        let radius = &p.radius;
        let densest = |a: (f64, usize), b: (f64, usize)| if b.0 < a.0 { b } else { a };
        let (floored_cells, (densest_gas_fraction, densest)) = match self.scheme {
            Scheme::ParticleInCell => {
                let [mx, my, mz] = &mut exchange.drag_velocity;
                entry_coefficient.resize(entry_slot.len(), 0.0);
                let range = only.unwrap_or(0..solid.len());
                let r = || range.clone();
                let entry_range = cell_start[range.start] as usize..cell_start[range.end] as usize;
                let whole = CellsAndEntries {
                    first: range.start,
                    cell_start: entries.cell_start,
                    cells: [
                        &mut solid[r()],
                        &mut exchange.eps[r()],
                        &mut exchange.drag[r()],
                        &mut mx[r()],
                        &mut my[r()],
                        &mut mz[r()],
                    ],
                    coefficient: &mut entry_coefficient[entry_range],
                };
                // The cells occupied last time back to the empty values (no solid, ε = 1
                // and no drag, as their sums give; every other cell holds them already),
                // then one pass per occupied cell, found from its entries: its solid
                // volume and ε, then its particles' f̃ (the drag law's ε part once per
                // cell, the gas velocity the cell's own) and their sums K and M; the exact
                // reductions as below. At ε_s = 0.01 most cells are empty, and a pass
                // over all of them would stream the six columns for nothing.
                let (slot_cells, previous) = (&slot_cells[..], &occupied[..]);
                let reduced = split_reduce(
                    whole,
                    Grain::Stream,
                    &|_, part: CellsAndEntries<'_>| {
                        let CellsAndEntries { first, cell_start, cells: [solid, eps, drag, mx, my, mz], coefficient } =
                            part;
                        let cells = first..first + solid.len();
                        let from = previous.partition_point(|&c| (c as usize) < cells.start);
                        let to = previous.partition_point(|&c| (c as usize) < cells.end);
                        for &c in &previous[from..to] {
                            let i = c as usize - first;
                            (solid[i], eps[i], drag[i], mx[i], my[i], mz[i]) = (0.0, 1.0, 0.0, 0.0, 0.0, 0.0);
                        }
                        let (base, end) = (cell_start[cells.start] as usize, cell_start[cells.end] as usize);
                        let (mut floored, mut low) = (0usize, (1.0f64, 0usize));
                        // The law's ε part is a function of ε alone, and most occupied
                        // cells hold one particle of the same size, so their ε repeats
                        // to the bit: the last one is kept (the same bits as computing it).
                        let mut last_law: Option<(u64, AtGasFraction)> = None;
                        let mut e = base;
                        while e < end {
                            // Particle-in-cell: one entry per particle, at its slot's cell.
                            let c = slot_cells[entry_slot[e] as usize] as usize;
                            let i = c - first;
                            let range = cell_start[c] as usize..cell_start[c + 1] as usize;
                            // A slot listed twice (and so another left out) leaves a stale
                            // entry, whose cell may lie behind: stop, rather than loop back.
                            assert!(
                                range.contains(&e),
                                "deposit: entry {e} is not in its slot's cell {c} ({range:?}): the slot list is not \
                                 a permutation of the particles' slots"
                            );
                            e = range.end;
                            let (sum, gas_fraction, cell_eps) = cell_gas_fraction(&entries, c, radius, volume);
                            solid[i] = sum;
                            low = densest(low, (gas_fraction, c));
                            floored += usize::from(gas_fraction < MIN_GAS_FRACTION);
                            eps[i] = cell_eps;
                            let (mut k_sum, mut m_sum) = (0.0, [0.0; 3]);
                            let law = match last_law {
                                Some((bits, law)) if bits == cell_eps.to_bits() => law,
                                _ => {
                                    let law = AtGasFraction::new(self.drag, cell_eps);
                                    last_law = Some((cell_eps.to_bits(), law));
                                    law
                                }
                            };
                            let ug = cell_velocity(grid, vel, c);
                            for e in range {
                                let (k, weight) = (entry_slot[e] as usize, entry_weight[e]);
                                let v = [p.vx[k], p.vy[k], p.vz[k]];
                                let slip =
                                    ((ug[0] - v[0]).powi(2) + (ug[1] - v[1]).powi(2) + (ug[2] - v[2]).powi(2)).sqrt();
                                let f = law.coefficient(&self.gas, 2.0 * radius[k], slip);
                                let f = f / (1.0 + dt * f * p.inv_mass[k]);
                                coefficient[e - base] = f;
                                k_sum += weight * f / volume;
                                for a in 0..3 {
                                    m_sum[a] += weight * f * v[a] / volume;
                                }
                            }
                            drag[i] = k_sum;
                            [mx[i], my[i], mz[i]] = m_sum;
                        }
                        (floored, low)
                    },
                    &|a, b| (a.0 + b.0, densest(a.1, b.1)),
                );
                coefficient.resize(p.len(), 0.0);
                occupied.clear();
                for (&k, &f) in entry_slot.iter().zip(entry_coefficient.iter()) {
                    coefficient[k as usize] = f;
                    let c = slot_cells[k as usize];
                    if occupied.last() != Some(&c) {
                        occupied.push(c);
                    }
                }
                reduced
            }
            Scheme::LinearHat => self.deposit_by_particle(vel, p, dt, exchange, solid, coefficient, entries),
        };
        let packing = Packing { floored_cells, densest_cell: grid.cell(densest), densest_gas_fraction };
        if packing.floored_cells > 0 {
            pressure_share.clear();
            // Only floored cells (where s/V > 1 - MIN_GAS_FRACTION > 0) share; the rest
            // keep exactly their own volume.
            let cap = (1.0 - MIN_GAS_FRACTION) * volume;
            pressure_share.extend(solid.iter().map(|&s| if s > cap { cap / s } else { 1.0 }));
        }
        packing
    }

    /// The deposit's cell sums with the trilinear weights, where a particle's ε and gas
    /// velocity are interpolated from 8 cells: ε per cell, then f̃ per particle, then the
    /// sums K and M per cell. Returns the floored count and the densest cell.
    #[allow(clippy::too_many_arguments)]
    fn deposit_by_particle(
        &self,
        vel: &[Vec<f64>; 3],
        p: &Particles,
        dt: f64,
        exchange: &mut Exchange,
        solid: &mut [f64],
        coefficient: &mut Vec<f64>,
        entries: Entries<'_>,
    ) -> (usize, (f64, usize)) {
        let grid = &self.grid;
        let volume = grid.dx.powi(3);
        let radius = &p.radius;
        let densest = |a: (f64, usize), b: (f64, usize)| if b.0 < a.0 { b } else { a };
        // Per cell: the solid volume and ε, with the densest cell (the first in cell order
        // on a tie) and the floored count, exact reductions.
        let reduced = split_reduce(
            CellColumns([&mut solid[..], &mut exchange.eps[..]]),
            Grain::Stream,
            &|offset, CellColumns([solid, eps]): CellColumns<'_, 2>| {
                let (mut floored, mut low) = (0usize, (1.0f64, 0usize));
                for (i, (s, e)) in solid.iter_mut().zip(eps.iter_mut()).enumerate() {
                    let gas_fraction;
                    (*s, gas_fraction, *e) = cell_gas_fraction(&entries, offset + i, radius, volume);
                    low = densest(low, (gas_fraction, offset + i));
                    floored += usize::from(gas_fraction < MIN_GAS_FRACTION);
                }
                (floored, low)
            },
            &|a, b| (a.0 + b.0, densest(a.1, b.1)),
        );
        // Each particle's f̃ is its own: computed in parallel and in storage order (which
        // streams the particle columns), the bits do not depend on the split.
        coefficient.resize(p.len(), 0.0);
        let eps = &exchange.eps;
        split_reduce(
            &mut coefficient[..],
            Grain::Pair,
            &|offset, part: &mut [f64]| {
                for (i, coefficient) in part.iter_mut().enumerate() {
                    let k = offset + i;
                    let w = self.weights(p, k);
                    let eps = interpolate(&w, |c| eps[c]);
                    let ug = interpolate_vector(&w, |c| cell_velocity(grid, vel, c));
                    let v = [p.vx[k], p.vy[k], p.vz[k]];
                    let slip = ((ug[0] - v[0]).powi(2) + (ug[1] - v[1]).powi(2) + (ug[2] - v[2]).powi(2)).sqrt();
                    let f = particle_drag_coefficient(self.drag, &self.gas, 2.0 * p.radius[k], eps, slip);
                    *coefficient = f / (1.0 + dt * f * p.inv_mass[k]);
                }
            },
            &|(), ()| (),
        );
        let coefficient = &coefficient[..];
        let [mx, my, mz] = &mut exchange.drag_velocity;
        split_reduce(
            CellColumns([&mut exchange.drag[..], &mut mx[..], &mut my[..], &mut mz[..]]),
            Grain::Stream,
            &|offset, CellColumns([drag, mx, my, mz]): CellColumns<'_, 4>| {
                for i in 0..drag.len() {
                    let (mut k_sum, mut m_sum) = (0.0, [0.0; 3]);
                    for (k, weight) in entries.of(offset + i) {
                        let f = coefficient[k];
                        let v = [p.vx[k], p.vy[k], p.vz[k]];
                        k_sum += weight * f / volume;
                        for a in 0..3 {
                            m_sum[a] += weight * f * v[a] / volume;
                        }
                    }
                    drag[i] = k_sum;
                    [mx[i], my[i], mz[i]] = m_sum;
                }
            },
            &|(), ()| (),
        );
        reduced
    }

    /// Step 3 of a fluid step, cells -> particles: each particle's held acceleration,
    /// drag against the new gas velocity plus (-∇p' + G ŷ) V_p, with V_p shared out in
    /// floored cells (see [`MIN_GAS_FRACTION`]). The force f̃ (u^{n+1}(x_p) - v_p^n) is
    /// exactly what the gas lost in the advance, so the momentum ledger balances to
    /// round-off. `scratch` and `packing` are the deposit's of this fluid step.
    pub fn hold_gas_forces(
        &self,
        fields: &HeldFields<'_>,
        p: &mut Particles,
        scratch: &CouplingScratch,
        packing: &Packing,
    ) {
        self.hold_gas_forces_of(fields, p, scratch, packing, None);
    }

    /// [`Coupling::hold_gas_forces`] on the particles of `slots` only, when given (a
    /// process of a distributed run holds its own); the others' accelerations are left.
    pub fn hold_gas_forces_of(
        &self,
        fields: &HeldFields<'_>,
        p: &mut Particles,
        scratch: &CouplingScratch,
        packing: &Packing,
        slots: Option<&[u32]>,
    ) {
        let grid = &self.grid;
        let n = p.len();
        for c in [&mut p.ax, &mut p.ay, &mut p.az] {
            c.resize(n, 0.0);
        }
        let g = fields.mean_gradient;
        let floored = packing.floored_cells > 0;
        let Particles { x, y, z, vx, vy, vz, radius, inv_mass, ax, ay, az, .. } = p;
        let (x, y, z, vx, vy, vz, radius, inv_mass) = (&*x, &*y, &*z, &*vx, &*vy, &*vz, &*radius, &*inv_mass);
        let held = |k: usize| -> [f64; 3] {
            let w = weights(grid, self.scheme, [x[k], y[k], z[k]]);
            let ug = interpolate_vector(&w, |c| cell_velocity(grid, fields.velocity, c));
            let vp = std::f64::consts::PI / 6.0 * (2.0 * radius[k]).powi(3);
            // The unfloored path is kept separate so its bits do not change.
            let (grad, lift) = if floored {
                let share = &scratch.pressure_share;
                let grad = interpolate_vector(&w, |c| cell_gradient(grid, fields.pressure, c).map(|x| share[c] * x));
                (grad, vp * g * interpolate(&w, |c| share[c]))
            } else {
                (interpolate_vector(&w, |c| cell_gradient(grid, fields.pressure, c)), vp * g)
            };
            let f = scratch.coefficient[k];
            let v = [vx[k], vy[k], vz[k]];
            let force = [0, 1, 2].map(|a| f * (ug[a] - v[a]) - vp * grad[a] + if a == 1 { lift } else { 0.0 });
            force.map(|f| f * inv_mass[k])
        };
        if let Some(slots) = slots {
            for &k in slots {
                let k = k as usize;
                [ax[k], ay[k], az[k]] = held(k);
            }
            return;
        }
        // Per particle and independent, so in parallel over storage slots (the bits do
        // not depend on the split).
        split_reduce(
            CellColumns([&mut ax[..], &mut ay[..], &mut az[..]]),
            Grain::Pair,
            &|offset, CellColumns([part_ax, part_ay, part_az]): CellColumns<'_, 3>| {
                for i in 0..part_ax.len() {
                    [part_ax[i], part_ay[i], part_az[i]] = held(offset + i);
                }
            },
            &|(), ()| (),
        );
    }
}

/// The per-slot weight columns, `corners` entries per slot, cut at slot boundaries.
struct SlotWeights<'a> {
    cells: &'a mut [u32],
    weights: &'a mut [f64],
    corners: usize,
}

impl Split for SlotWeights<'_> {
    fn len(&self) -> usize {
        self.cells.len() / self.corners
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (c0, c1) = self.cells.split_at_mut(mid * self.corners);
        let (w0, w1) = self.weights.split_at_mut(mid * self.corners);
        (Self { cells: c0, weights: w0, corners: self.corners }, Self { cells: c1, weights: w1, corners: self.corners })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's gas (air at the riser's conditions).
    const GAS: GasProperties = GasProperties { density: 0.97, viscosity: 1.8335e-5 };

    #[test]
    fn weights_sum_to_one_and_wrap() {
        let grid = PeriodicGrid { nx: 4, ny: 5, nz: 3, dx: 0.1 };
        for p in [[0.0, 0.0, 0.0], [0.399, 0.499, 0.299], [0.05, 0.25, 0.15], [0.01, 0.33, 0.29]] {
            for scheme in [Scheme::ParticleInCell, Scheme::LinearHat] {
                let w = weights(&grid, scheme, p);
                let total: f64 = w.iter().map(|(_, x)| x).sum();
                assert!((total - 1.0).abs() < 1e-14, "{scheme:?} {p:?}: {total}");
                assert!(w.iter().all(|(c, x)| c < 60 && x >= 0.0));
            }
        }
        // At a cell centre the hat puts everything in that cell.
        let w = weights(&grid, Scheme::LinearHat, [0.15, 0.25, 0.05]);
        let (c, x) = w.iter().fold((0, 0.0), |best, (c, x)| if x > best.1 { (c, x) } else { best });
        assert_eq!(c, (0 * 5 + 2) * 4 + 1);
        assert!((x - 1.0).abs() < 1e-12, "{x}");
    }

    /// A rank's slab of planes is the cells particle-in-cell puts its particles in: the
    /// plane of a height is the k of its cell, at the planes' edges and the box's too.
    #[test]
    fn plane_of_is_the_cell_s_plane() {
        let grid = PeriodicGrid { nx: 3, ny: 4, nz: 7, dx: 0.1 };
        let top = grid.nz as f64 * grid.dx;
        let edges = (0..=grid.nz).map(|k| k as f64 * grid.dx);
        let heights: Vec<f64> = edges
            .flat_map(|z| [z, z * (1.0 - f64::EPSILON), z * (1.0 + f64::EPSILON), z + 1e-300])
            .chain([-1e-17, 0.05, top * (1.0 - 1e-16), top, top * 1.5])
            .collect();
        for z in heights {
            let k = grid.cell(cell_of(&grid, [0.15, 0.25, z]))[2];
            assert_eq!(grid.plane_of(z), k, "z = {z:e}");
        }
    }

    /// The cell-centre velocity and gradient read the periodic neighbours that modular
    /// index arithmetic names, on every cell, also on axes of one and two cells.
    #[test]
    fn cell_neighbours_wrap_as_modular_indices_do() {
        for [nx, ny, nz] in [[4, 5, 3], [1, 3, 2], [2, 1, 1], [1, 1, 1], [7, 2, 5]] {
            let grid = PeriodicGrid { nx, ny, nz, dx: 0.1 };
            let len = nx * ny * nz;
            let field: Vec<f64> = (0..len).map(|c| (c as f64 * 0.37).sin()).collect();
            let vel: [Vec<f64>; 3] = std::array::from_fn(|a| field.iter().map(|v| v * (a + 2) as f64).collect());
            let n = [nx, ny, nz];
            let index = |x: [usize; 3]| (x[2] * ny + x[1]) * nx + x[0];
            for c in 0..len {
                let x = [c % nx, (c / nx) % ny, c / (nx * ny)];
                let shifted = |a: usize, d: usize| {
                    let mut m = x;
                    m[a] = (x[a] + d) % n[a];
                    index(m)
                };
                let velocity = cell_velocity(&grid, &vel, c);
                let gradient = cell_gradient(&grid, &field, c);
                for a in 0..3 {
                    let expected = 0.5 * (vel[a][shifted(a, n[a] - 1)] + vel[a][c]);
                    assert_eq!(velocity[a].to_bits(), expected.to_bits(), "{n:?} cell {c} axis {a}");
                    let expected = (field[shifted(a, 1)] - field[shifted(a, n[a] - 1)]) / (2.0 * grid.dx);
                    assert_eq!(gradient[a].to_bits(), expected.to_bits(), "{n:?} cell {c} axis {a}");
                }
            }
        }
    }

    /// A slot list that is not a permutation (one slot twice, another left out) stops the
    /// particle-in-cell deposit with a message, where a stale entry could send its pass
    /// over the cells back for ever.
    #[test]
    fn a_slot_list_with_a_slot_twice_stops_the_deposit() {
        let grid = PeriodicGrid { nx: 4, ny: 4, nz: 4, dx: 1e-3 };
        let coupling = Coupling { grid, scheme: Scheme::ParticleInCell, drag: DragLaw::Hkl, gas: GAS };
        let vel: [Vec<f64>; 3] = std::array::from_fn(|_| vec![0.0; grid.len()]);
        let mut p = Particles::with_capacity(3);
        // Id 1 in the first cell, 0 in a middle one, 2 in the last. With slot 0 twice and
        // slot 1 left out, the first cell's range is empty and its entry is left from the
        // deposit before, naming slot 1 and so that cell: the pass would stay there.
        for (id, at) in [[1.5e-3; 3], [0.5e-3; 3], [3.5e-3; 3]].iter().enumerate() {
            p.push(id as u64, *at, [0.0; 3], 3.45e-5, 4.3e-10);
        }
        let (done, result) = std::sync::mpsc::channel();
        std::thread::spawn(move || {
            let (mut ex, mut scratch) = (Exchange::empty(grid.len()), CouplingScratch::default());
            coupling.deposit(&vel, &p, &[0, 1, 2], 1e-5, &mut ex, &mut scratch);
            let twice = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                coupling.deposit(&vel, &p, &[0, 0, 2], 1e-5, &mut ex, &mut scratch);
            }));
            let message = twice.err().and_then(|e| e.downcast_ref::<String>().cloned());
            done.send(message).unwrap();
        });
        let message = result.recv_timeout(std::time::Duration::from_secs(20)).expect("the deposit stops, not loops");
        assert!(message.as_ref().is_some_and(|m| m.contains("not a permutation")), "a clear stop: {message:?}");
    }

    /// The old serial deposit in id order, the reference the grouped sums must equal: ε
    /// per cell, f̃ per particle from its interpolated ε and gas velocity, then K and M.
    fn scatter_in_id_order(
        c: &Coupling,
        vel: &[Vec<f64>; 3],
        p: &Particles,
        slots: &[u32],
        dt: f64,
    ) -> (Exchange, Vec<f64>) {
        let volume = c.grid.dx.powi(3);
        let mut ex = Exchange::empty(c.grid.len());
        let mut solid = vec![0.0; c.grid.len()];
        for &k in slots {
            let vp = std::f64::consts::PI / 6.0 * (2.0 * p.radius[k as usize]).powi(3);
            for (cell, w) in c.weights(p, k as usize).iter() {
                solid[cell] += w * vp;
            }
        }
        for (e, s) in ex.eps.iter_mut().zip(&solid) {
            let eps = 1.0 - s / volume;
            *e = if eps < MIN_GAS_FRACTION { MIN_GAS_FRACTION } else { eps };
        }
        let mut coefficient = vec![0.0; p.len()];
        for &k in slots {
            let k = k as usize;
            let w = c.weights(p, k);
            let eps = interpolate(&w, |cell| ex.eps[cell]);
            let ug = interpolate_vector(&w, |cell| cell_velocity(&c.grid, vel, cell));
            let slip = ((ug[0] - p.vx[k]).powi(2) + (ug[1] - p.vy[k]).powi(2) + (ug[2] - p.vz[k]).powi(2)).sqrt();
            let f = particle_drag_coefficient(c.drag, &c.gas, 2.0 * p.radius[k], eps, slip);
            coefficient[k] = f / (1.0 + dt * f * p.inv_mass[k]);
            let f = coefficient[k];
            for (cell, weight) in w.iter() {
                ex.drag[cell] += weight * f / volume;
                ex.drag_velocity[0][cell] += weight * f * p.vx[k] / volume;
                ex.drag_velocity[1][cell] += weight * f * p.vy[k] / volume;
                ex.drag_velocity[2][cell] += weight * f * p.vz[k] / volume;
            }
        }
        (ex, coefficient)
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// Cells summed in parallel from the cell-grouped entries (and, particle-in-cell,
        /// the drag law's ε part once per cell) give exactly the bits of the serial
        /// deposit in id order, for any storage order and thread count, with
        /// particles piled into one cell (floored), on the seam, and on a grid of 1 cell
        /// along an axis (where the hat's two corners are the same cell), cells split
        /// between leaves.
        #[test]
        fn grouped_deposit_is_the_serial_scatter_bit_for_bit(
            n in proptest::sample::select(vec![1usize, 3, 5]),
            particles in proptest::collection::vec(
                (0.0f64..1.0, 0.0f64..1.0, 0.0f64..1.0, -1.0f64..1.0, 0u8..4), 1..120),
            hat in proptest::bool::ANY,
            threads in 1usize..4,
            shuffle in 0u64..1000,
            law in 0usize..3,
        ) {
            // Enough cells (9,216 to 46,080) that the cell passes split into 2 to 8 leaves
            // at the default grain, so the entries are cut between leaves. (Tests here must
            // not change the process-wide grains: others fold floats with them.)
            let grid = PeriodicGrid { nx: n, ny: 96, nz: 96, dx: 2e-4 };
            let length = [n as f64 * 2e-4, 96.0 * 2e-4, 96.0 * 2e-4];
            let mut p = Particles::with_capacity(particles.len());
            for (id, &(x, y, z, v, kind)) in particles.iter().enumerate() {
                let at = match kind {
                    0 => [1e-5, 1e-5, 1e-5], // a pile in one cell
                    1 => [length[0] - 1e-12, y * length[1], 0.0], // on the seam
                    _ => [x * length[0], y * length[1], z * length[2]],
                };
                p.push(id as u64, at, [v, -v, 0.5 * v], 3.45e-5, 4.3e-10);
            }
            // Storage order: a fixed shuffle of the ids.
            let mut order: Vec<usize> = (0..p.len()).collect();
            order.sort_by_key(|&k| (k as u64).wrapping_mul(0x9e37_79b9_7f4a_7c15 ^ shuffle) >> 7);
            let mut stored = Particles::with_capacity(p.len());
            for &k in &order {
                stored.push(p.id[k], [p.x[k], p.y[k], p.z[k]], [p.vx[k], p.vy[k], p.vz[k]], p.radius[k], 1.0 / p.inv_mass[k]);
            }
            let mut slots = vec![0u32; stored.len()];
            for (slot, &id) in stored.id.iter().enumerate() {
                slots[id as usize] = slot as u32;
            }
            let coupling = Coupling {
                grid,
                scheme: if hat { Scheme::LinearHat } else { Scheme::ParticleInCell },
                drag: [DragLaw::Hkl, DragLaw::WenYu, DragLaw::Stokes][law],
                gas: GAS,
            };
            let vel: [Vec<f64>; 3] = std::array::from_fn(|a| (0..grid.len()).map(|c| 0.1 * a as f64 + 1e-3 * c as f64).collect());
            let (mut ex, mut scratch) = (Exchange::empty(grid.len()), CouplingScratch::default());
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let packing = pool.install(|| coupling.deposit(&vel, &stored, &slots, 1e-5, &mut ex, &mut scratch));
            let (reference, coefficient) = scatter_in_id_order(&coupling, &vel, &stored, &slots, 1e-5);
            let floored = reference.eps.iter().filter(|&&e| e == MIN_GAS_FRACTION).count();
            proptest::prop_assert_eq!(packing.floored_cells, floored);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            proptest::prop_assert_eq!(bits(&ex.eps), bits(&reference.eps));
            proptest::prop_assert_eq!(bits(&scratch.coefficient), bits(&coefficient));
            proptest::prop_assert_eq!(bits(&ex.drag), bits(&reference.drag));
            for a in 0..3 {
                proptest::prop_assert_eq!(bits(&ex.drag_velocity[a]), bits(&reference.drag_velocity[a]));
            }
            // Deposited again into the same exchange and scratch after the even ids moved
            // by a third of the box along y and z (cells emptied, filled and kept): the
            // bits of a deposit from scratch, though particle-in-cell resets only the
            // cells it occupied before.
            for k in 0..stored.len() {
                if stored.id[k] % 2 == 0 {
                    stored.y[k] = (stored.y[k] + length[1] / 3.0) % length[1];
                    stored.z[k] = (stored.z[k] + length[2] / 3.0) % length[2];
                }
            }
            pool.install(|| coupling.deposit(&vel, &stored, &slots, 1e-5, &mut ex, &mut scratch));
            let (reference, coefficient) = scatter_in_id_order(&coupling, &vel, &stored, &slots, 1e-5);
            proptest::prop_assert_eq!(bits(&ex.eps), bits(&reference.eps));
            proptest::prop_assert_eq!(bits(&scratch.coefficient), bits(&coefficient));
            proptest::prop_assert_eq!(bits(&ex.drag), bits(&reference.drag));
            for a in 0..3 {
                proptest::prop_assert_eq!(bits(&ex.drag_velocity[a]), bits(&reference.drag_velocity[a]));
            }
        }
    }
}
