//! Gas-particle coupling on the MAC grid (physics.md §6): deposition of particle
//! volume and drag to cells, interpolation of gas fields to particles, and the two
//! loops of a fluid step that do both ([`Coupling::deposit`], [`Coupling::hold_gas_forces`]).
//!
//! Both directions use the same cell weights, so the drag momentum a particle gets is
//! exactly what the gas loses: with face values averaged from cells and cell velocities
//! averaged from faces, Σ_f K_f u_f V = Σ_c K_c ū_c V = Σ_p f_p ū(x_p) by summation by
//! parts on the periodic grid.

use crate::drag::{particle_drag_coefficient, DragLaw, GasProperties};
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

/// The weights of a particle at `position` (inside the periodic box of `grid`).
#[must_use]
pub fn weights(grid: &PeriodicGrid, scheme: Scheme, position: [f64; 3]) -> Weights {
    let n = [grid.nx, grid.ny, grid.nz];
    let index = |i: [usize; 3]| (i[2] * n[1] + i[1]) * n[0] + i[0];
    match scheme {
        Scheme::ParticleInCell => {
            let i = [0, 1, 2].map(|a| ((position[a] / grid.dx) as usize).min(n[a] - 1));
            Weights {
                cells: [index(i), 0, 0, 0, 0, 0, 0, 0],
                weights: [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
                len: 1,
            }
        }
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

/// Gas velocity at cell centres: the mean of the two faces in each direction.
#[must_use]
pub fn cell_velocity(grid: &PeriodicGrid, vel: &[Vec<f64>; 3], c: usize) -> [f64; 3] {
    let n = [grid.nx, grid.ny, grid.nz];
    let x = [c % n[0], (c / n[0]) % n[1], c / (n[0] * n[1])];
    [0, 1, 2].map(|a| {
        let mut m = x;
        m[a] = (x[a] + n[a] - 1) % n[a];
        let below = (m[2] * n[1] + m[1]) * n[0] + m[0];
        0.5 * (vel[a][below] + vel[a][c])
    })
}

/// Gradient of a cell-centred field at cell centres: central differences, i.e. the
/// mean of the two face gradients, consistent with the gas side's face gradients.
#[must_use]
pub fn cell_gradient(grid: &PeriodicGrid, field: &[f64], c: usize) -> [f64; 3] {
    let n = [grid.nx, grid.ny, grid.nz];
    let x = [c % n[0], (c / n[0]) % n[1], c / (n[0] * n[1])];
    [0, 1, 2].map(|a| {
        let (mut up, mut down) = (x, x);
        up[a] = (x[a] + 1) % n[a];
        down[a] = (x[a] + n[a] - 1) % n[a];
        let at = |i: [usize; 3]| field[(i[2] * n[1] + i[1]) * n[0] + i[0]];
        (at(up) - at(down)) / (2.0 * grid.dx)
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
}

impl Coupling {
    fn weights(&self, p: &Particles, k: usize) -> Weights {
        weights(&self.grid, self.scheme, [p.x[k], p.y[k], p.z[k]])
    }

    /// Step 1 of a fluid step, particles -> cells: the gas fraction ε^n (floored at
    /// [`MIN_GAS_FRACTION`]), then each particle's drag coefficient against the gas
    /// velocity `vel` at t^n, deposited with its velocity into `exchange`. `slots` lists
    /// slots in id order: the sums run in id order, so they do not depend on storage.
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
        let grid = &self.grid;
        let volume = grid.dx.powi(3);
        let cells = exchange.eps.len();
        let solid = &mut scratch.solid;
        solid.clear();
        solid.resize(cells, 0.0);
        for &k in slots {
            let k = k as usize;
            let vp = std::f64::consts::PI / 6.0 * (2.0 * p.radius[k]).powi(3);
            for (c, w) in self.weights(p, k).iter() {
                solid[c] += w * vp;
            }
        }
        let mut packing = Packing { densest_gas_fraction: 1.0, ..Packing::default() };
        for (c, s) in solid.iter().enumerate() {
            let eps = 1.0 - s / volume;
            if eps < packing.densest_gas_fraction {
                packing.densest_gas_fraction = eps;
                packing.densest_cell = grid.cell(c);
            }
            packing.floored_cells += usize::from(eps < MIN_GAS_FRACTION);
            // Not `max`, which would turn a NaN (from a non-finite particle) into the floor.
            exchange.eps[c] = if eps < MIN_GAS_FRACTION { MIN_GAS_FRACTION } else { eps };
        }
        if packing.floored_cells > 0 {
            scratch.pressure_share.clear();
            // Only floored cells (where s/V > 1 - MIN_GAS_FRACTION > 0) share; the rest
            // keep exactly their own volume.
            let cap = (1.0 - MIN_GAS_FRACTION) * volume;
            scratch.pressure_share.extend(solid.iter().map(|&s| if s > cap { cap / s } else { 1.0 }));
        }
        exchange.drag.fill(0.0);
        for m in &mut exchange.drag_velocity {
            m.fill(0.0);
        }
        // Each particle's f̃ is its own: computed in parallel and in storage order (which
        // streams the particle columns), the bits do not depend on the split. The scatter
        // into the cells then runs serially in id order, as before.
        scratch.coefficient.resize(p.len(), 0.0);
        let eps = &exchange.eps;
        split_reduce(
            &mut scratch.coefficient[..],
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
        for &k in slots {
            let k = k as usize;
            let f = scratch.coefficient[k];
            let v = [p.vx[k], p.vy[k], p.vz[k]];
            for (c, weight) in self.weights(p, k).iter() {
                exchange.drag[c] += weight * f / volume;
                for a in 0..3 {
                    exchange.drag_velocity[a][c] += weight * f * v[a] / volume;
                }
            }
        }
        packing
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
        let grid = &self.grid;
        let n = p.len();
        for c in [&mut p.ax, &mut p.ay, &mut p.az] {
            c.resize(n, 0.0);
        }
        let g = fields.mean_gradient;
        let floored = packing.floored_cells > 0;
        let Particles { x, y, z, vx, vy, vz, radius, inv_mass, ax, ay, az, .. } = p;
        let (x, y, z, vx, vy, vz, radius, inv_mass) = (&*x, &*y, &*z, &*vx, &*vy, &*vz, &*radius, &*inv_mass);
        // Per particle and independent, so in parallel over storage slots (the bits do
        // not depend on the split).
        split_reduce(
            Accelerations { ax, ay, az },
            Grain::Pair,
            &|offset, part: Accelerations<'_>| {
                for i in 0..part.ax.len() {
                    let k = offset + i;
                    let w = weights(grid, self.scheme, [x[k], y[k], z[k]]);
                    let ug = interpolate_vector(&w, |c| cell_velocity(grid, fields.velocity, c));
                    let vp = std::f64::consts::PI / 6.0 * (2.0 * radius[k]).powi(3);
                    // The unfloored path is kept separate so its bits do not change.
                    let (grad, lift) = if floored {
                        let share = &scratch.pressure_share;
                        let grad =
                            interpolate_vector(&w, |c| cell_gradient(grid, fields.pressure, c).map(|x| share[c] * x));
                        (grad, vp * g * interpolate(&w, |c| share[c]))
                    } else {
                        (interpolate_vector(&w, |c| cell_gradient(grid, fields.pressure, c)), vp * g)
                    };
                    let f = scratch.coefficient[k];
                    let v = [vx[k], vy[k], vz[k]];
                    let force = [0, 1, 2].map(|a| f * (ug[a] - v[a]) - vp * grad[a] + if a == 1 { lift } else { 0.0 });
                    part.ax[i] = force[0] * inv_mass[k];
                    part.ay[i] = force[1] * inv_mass[k];
                    part.az[i] = force[2] * inv_mass[k];
                }
            },
            &|(), ()| (),
        );
    }
}

/// The held-acceleration columns, cut together for the parallel loop.
struct Accelerations<'a> {
    ax: &'a mut [f64],
    ay: &'a mut [f64],
    az: &'a mut [f64],
}

impl Split for Accelerations<'_> {
    fn len(&self) -> usize {
        self.ax.len()
    }
    fn split_at(self, mid: usize) -> (Self, Self) {
        let (ax0, ax1) = self.ax.split_at_mut(mid);
        let (ay0, ay1) = self.ay.split_at_mut(mid);
        let (az0, az1) = self.az.split_at_mut(mid);
        (Self { ax: ax0, ay: ay0, az: az0 }, Self { ax: ax1, ay: ay1, az: az1 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
