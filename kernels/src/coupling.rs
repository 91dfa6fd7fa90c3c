//! Gas-particle coupling on the MAC grid (physics.md §6): deposition of particle
//! volume and drag to cells, interpolation of gas fields to particles.
//!
//! Both directions use the same cell weights, so the drag momentum a particle gets is
//! exactly what the gas loses: with face values averaged from cells and cell velocities
//! averaged from faces, Σ_f K_f u_f V = Σ_c K_c ū_c V = Σ_p f_p ū(x_p) by summation by
//! parts on the periodic grid.

use crate::gas::poisson::PeriodicGrid;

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
