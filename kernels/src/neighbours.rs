//! The Verlet neighbour list with a displacement-triggered rebuild.
//!
//! A rebuild sorts the particles into cell order (`crate::cells`), permutes every
//! column, and lists each pair closer than `cutoff = reach + skin` once (with particles
//! of several sizes, each pair's own reach: [`Cutoff::PerPair`]). Between
//! rebuilds the pair list is reused; it stays complete while no particle has moved
//! more than skin/2 since the rebuild (then no pair can have closed by more than the
//! skin). The driver checks that with the displacement returned by the integrator.

use crate::cells::CellGrid;
use crate::{Particles, PeriodicBox};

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

/// Which pairs a rebuild lists.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Cutoff {
    /// Pairs closer than this [m] (particles of one size: their reach plus the skin).
    Uniform(f64),
    /// Pairs closer than r_i + r_j + `beyond_contact` [m] (the law's reach beyond touching
    /// plus the skin): a mixture's small pairs are not held to the largest pair's reach,
    /// which at sizes 1:2 lists 3x the pairs. The cell grid stays sized for the largest.
    PerPair { beyond_contact: f64 },
}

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
    /// Whether pairs carry a tangential part (friction): then `shear` and `torque` have
    /// an entry per pair, else they are empty.
    pub tangential: bool,
    /// Tangential displacement ξ of each pair in contact [m] (zero out of contact).
    pub shear: Vec<[f64; 3]>,
    /// n × F_t on the pair's i [N]: each side's torque is its radius times this.
    pub torque: Vec<[f64; 3]>,
    /// Whether pairs carry a rolling resistance: then `roll` and `roll_torque` have an
    /// entry per pair, else they are empty.
    pub rolling: bool,
    /// Rolling displacement ξ_r of each pair in contact [m] (zero out of contact).
    pub roll: Vec<[f64; 3]>,
    /// The rolling torque on the pair's i, R* n × F_r [N m]; j's is its negation.
    pub roll_torque: Vec<[f64; 3]>,
    /// Axes closed by walls (`crate::wall`): no pair reaches across them.
    pub walled: [bool; 3],
    /// How far from touching a walled plane a wall can act on a particle, plus the skin
    /// [m] (with a lining, its grains' radius more): a particle that close keeps its
    /// force through a rebuild.
    pub wall_reach: f64,
}

impl NeighbourList {
    /// Sorts `particles` into cell order and rebuilds the pair list for `cutoff` (at most
    /// the grid's cell width).
    /// Every pair's contact state starts cleared; the caller restores the contacts
    /// it knows (the history is keyed by id, which this crate does not know about).
    pub fn rebuild(
        &mut self,
        grid: &mut CellGrid,
        particles: &mut Particles,
        bx: &PeriodicBox,
        cutoff: Cutoff,
        scratch: &mut Vec<f64>,
    ) {
        grid.sort(&particles.x, &particles.y, &particles.z, &particles.id);
        particles.permute(&grid.order, scratch);
        self.find_pairs(grid, particles, bx, cutoff);
        if self.walled.iter().any(|&w| w) {
            self.drop_pairs_across_walls(particles, bx);
        }
        self.index_by_particle(particles);
        self.contact.clear();
        self.contact.resize(self.pair_i.len(), 0);
        self.pair_force.clear();
        self.pair_force.resize(self.pair_i.len(), PairForce::default());
        let columns = [(self.tangential, &mut self.shear), (self.tangential, &mut self.torque)];
        let rolling = [(self.rolling, &mut self.roll), (self.rolling, &mut self.roll_torque)];
        for (present, column) in columns.into_iter().chain(rolling) {
            if present {
                column.clear();
                column.resize(self.pair_i.len(), [0.0; 3]);
            }
        }
        // The contact kick skips particles outside every pair, so their force must read
        // zero (it already does unless a contact ended farther away than the cutoff).
        // Particles with pairs keep theirs: the dashpot's velocity predictor uses it;
        // so do particles by a wall, whose force the wall kick gives them.
        let walled = self.walled.iter().any(|&w| w);
        for q in 0..particles.len() {
            if self.ref_start[q] == self.ref_start[q + 1] && !(walled && self.near_wall(particles, bx, q)) {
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

    /// Whether slot `q` is within its radius plus `wall_reach` of a walled plane.
    #[inline]
    fn near_wall(&self, p: &Particles, bx: &PeriodicBox, q: usize) -> bool {
        let position = [p.x[q], p.y[q], p.z[q]];
        let reach = p.radius[q] + self.wall_reach;
        (0..3).any(|a| self.walled[a] && (position[a] < reach || bx.length[a] - position[a] < reach))
    }

    /// Drops the pairs whose minimum image crosses a walled axis: there the box is
    /// closed, so the two are a box length apart, not neighbours. The scene keeps a
    /// walled edge above twice the cutoff, so a real pair's separation never wraps.
    fn drop_pairs_across_walls(&mut self, p: &Particles, bx: &PeriodicBox) {
        let columns = [&p.x, &p.y, &p.z];
        let mut kept = 0;
        for k in 0..self.pair_i.len() {
            let (i, j) = (self.pair_i[k] as usize, self.pair_j[k] as usize);
            let across = (0..3).any(|a| self.walled[a] && (columns[a][j] - columns[a][i]).abs() > bx.half[a]);
            if !across {
                self.pair_i[kept] = self.pair_i[k];
                self.pair_j[kept] = self.pair_j[k];
                kept += 1;
            }
        }
        self.pair_i.truncate(kept);
        self.pair_j.truncate(kept);
    }

    fn find_pairs(&mut self, grid: &CellGrid, p: &Particles, bx: &PeriodicBox, cutoff: Cutoff) {
        match cutoff {
            Cutoff::Uniform(c) => self.find_pairs_within(grid, p, bx, |_, _| c),
            Cutoff::PerPair { beyond_contact } => {
                self.find_pairs_within(grid, p, bx, |i, j| p.radius[i] + p.radius[j] + beyond_contact);
            }
        }
    }

    fn find_pairs_within(
        &mut self,
        grid: &CellGrid,
        p: &Particles,
        bx: &PeriodicBox,
        cutoff: impl Fn(usize, usize) -> f64,
    ) {
        self.pair_i.clear();
        self.pair_j.clear();
        let [lx, ly, lz] = bx.length;
        let [hx, hy, hz] = bx.half;
        let [nx, ny, nz] = grid.dims;
        let mut cell = 0;
        for cz in 0..nz {
            for cy in 0..ny {
                for cx in 0..nx {
                    let (first, last) = (grid.cell_start[cell] as usize, grid.cell_start[cell + 1] as usize);
                    cell += 1;
                    if first == last {
                        continue;
                    }
                    let stencil = grid.stencil([cx, cy, cz]);
                    for i in first..last {
                        let (xi, yi, zi) = (p.x[i], p.y[i], p.z[i]);
                        grid.for_each_reachable_cell(&stencil, [xi, yi, zi], |start, end| {
                            for j in start.max(i + 1)..end {
                                let dx = PeriodicBox::minimum_image(p.x[j] - xi, lx, hx);
                                let dy = PeriodicBox::minimum_image(p.y[j] - yi, ly, hy);
                                let dz = PeriodicBox::minimum_image(p.z[j] - zi, lz, hz);
                                let c = cutoff(i, j);
                                if dx * dx + dy * dy + dz * dz < c * c {
                                    self.pair_i.push(i as u32);
                                    self.pair_j.push(j as u32);
                                }
                            }
                        });
                    }
                }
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
        let Self {
            pair_i,
            pair_j,
            contact,
            pair_force,
            ref_start,
            refs,
            touched,
            ref_x,
            ref_y,
            ref_z,
            tangential: _,
            shear,
            torque,
            rolling: _,
            roll,
            roll_torque,
            walled: _,
            wall_reach: _,
        } = self;
        [pair_i, pair_j, ref_start, refs, touched].into_iter().map(crate::heap_bytes).sum::<usize>()
            + [shear, torque, roll, roll_torque].into_iter().map(crate::heap_bytes).sum::<usize>()
            + crate::heap_bytes(contact)
            + crate::heap_bytes(pair_force)
            + [ref_x, ref_y, ref_z].into_iter().map(crate::heap_bytes).sum::<usize>()
    }
}
