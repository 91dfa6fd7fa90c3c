//! Variable-coefficient periodic Poisson solve: PCG with an FFT preconditioner (physics.md §7.3).
//!
//! Solves L φ = b on a fully periodic grid of uniform cubic cells of width Δ, with
//!
//! (Lφ)_c = Σ_{faces f of c} c_f (φ_nb(f) − φ_c) / Δ²,
//!
//! i.e. L = ∇_h·(c_f ∇_h) with the physics sign: L is symmetric **negative** semi-definite
//! and its null space is the constant field. With c_f = ε_g,f C_f this is the pressure
//! correction of physics.md §7.2 step 2 (φ in the units of p', [Pa], when c_f is in
//! [m²/(Pa·s)] = [s·m³/kg] and b in [1/s]); the solver itself is unit-agnostic.
//!
//! Layout: a cell-centred field is a slice of `nx·ny·nz` values, cell (i, j, k) at index
//! `(k·ny + j)·nx + i` (x fastest). Face coefficients come as three slices of the same
//! length: `cx[c]` is on the face between cell c and its +x neighbour (periodic wrap), and
//! likewise `cy`, `cz`. A cell's −x face is thus `cx[c − x̂]`.
//!
//! Degenerate periodic axes work: with one cell along an axis both faces connect the cell
//! to itself and contribute nothing (the coefficients on that axis are validated but never
//! used); with two cells the ±x neighbours coincide and both faces couple the pair.
//!
//! The solver is preconditioned conjugate gradients. The default preconditioner is the
//! exact inverse of c̄ L₀, where L₀ is the unit-coefficient 7-point Laplacian and c̄ the
//! mean face coefficient (over the axes with more than one cell), applied with a 3D FFT
//! (1D complex FFTs along x, y, z, with blocked transposes in between; the field is real,
//! so pairs of x lines share one complex transform and only the k_x ≤ nx/2 half spectrum
//! goes through the y and z transforms). The variant
//! S L₀⁻¹ S, S = diag(c_cell^{−1/2}) with c_cell the mean of a cell's active face
//! coefficients, is available as [`Preconditioner::ScaledFft`].
//!
//! The FFT stages run over fixed blocks of lines in parallel and the conjugate-gradient
//! sums run serially in index order, so results are bitwise reproducible run to run and
//! for any thread count on a given machine and build (rustfft picks its SIMD kernels at
//! run time, so a machine without AVX may round differently). For a constant coefficient
//! [`PoissonSolver::solve_constant`] is the direct solve, one transform pair. All buffers are allocated in
//! [`PoissonSolver::new`]; [`PoissonSolver::solve`] does not allocate.

use std::fmt;
use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use super::blocks::{for_blocks, parts, Alone, Runs, Spread};

type C64 = Complex<f64>;

pub use super::grid::PeriodicGrid;

/// (Lφ)_c = Σ_faces c_f (φ_nb − φ_c)/Δ² on every cell; see the module docs for the layout.
///
/// Symmetric negative semi-definite; exactly zero on a constant φ. Does not check the
/// values (see [`PoissonSolver::solve`] for the validated entry point).
///
/// # Panics
/// If a slice length differs from `grid.len()`.
pub fn apply_operator(grid: &PeriodicGrid, cx: &[f64], cy: &[f64], cz: &[f64], phi: &[f64], out: &mut [f64]) {
    let (nx, ny, nz) = (grid.nx, grid.ny, grid.nz);
    let n = grid.len();
    for (name, len) in [("cx", cx.len()), ("cy", cy.len()), ("cz", cz.len()), ("phi", phi.len()), ("out", out.len())] {
        assert_eq!(len, n, "apply_operator: {name} has {len} values, the {nx}x{ny}x{nz} grid has {n} cells");
    }
    let inv_h2 = 1.0 / (grid.dx * grid.dx);
    for k in 0..nz {
        let km = if k == 0 { nz - 1 } else { k - 1 };
        let kp = if k + 1 == nz { 0 } else { k + 1 };
        for j in 0..ny {
            let jm = if j == 0 { ny - 1 } else { j - 1 };
            let jp = if j + 1 == ny { 0 } else { j + 1 };
            let row = (k * ny + j) * nx;
            let row_ym = (k * ny + jm) * nx;
            let row_yp = (k * ny + jp) * nx;
            let row_zm = (km * ny + j) * nx;
            let row_zp = (kp * ny + j) * nx;
            let p0 = &phi[row..row + nx];
            let p_ym = &phi[row_ym..row_ym + nx];
            let p_yp = &phi[row_yp..row_yp + nx];
            let p_zm = &phi[row_zm..row_zm + nx];
            let p_zp = &phi[row_zp..row_zp + nx];
            let cx0 = &cx[row..row + nx];
            let cy0 = &cy[row..row + nx];
            let cy_m = &cy[row_ym..row_ym + nx];
            let cz0 = &cz[row..row + nx];
            let cz_m = &cz[row_zm..row_zm + nx];
            let o = &mut out[row..row + nx];
            for i in 0..nx {
                let im = if i == 0 { nx - 1 } else { i - 1 };
                let ip = if i + 1 == nx { 0 } else { i + 1 };
                let p = p0[i];
                let s = cx0[i] * (p0[ip] - p)
                    + cx0[im] * (p0[im] - p)
                    + cy0[i] * (p_yp[i] - p)
                    + cy_m[i] * (p_ym[i] - p)
                    + cz0[i] * (p_zp[i] - p)
                    + cz_m[i] * (p_zm[i] - p);
                o[i] = s * inv_h2;
            }
        }
    }
}

/// Which approximate inverse of L the conjugate gradients use.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Preconditioner {
    /// (c̄ L₀)⁻¹ with c̄ the mean face coefficient: exact for constant coefficients.
    #[default]
    MeanFft,
    /// S L₀⁻¹ S with S = diag(c_cell^{−1/2}), c_cell the mean of a cell's face coefficients
    /// (physics.md §7.3's diagonally scaled variant); also exact for constant coefficients.
    ScaledFft,
}

/// What a successful solve did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveReport {
    /// PCG iterations (operator applications after the initial residual).
    pub iterations: usize,
    /// ‖b − Lφ‖₂ / ‖b‖₂ recomputed from the returned φ, b the mean-free right-hand side
    /// (0 when b is zero).
    pub relative_residual: f64,
    /// The mean of the given right-hand side, removed before solving (solvability).
    pub rhs_mean: f64,
}

/// Why a solve stopped without a solution. The engine should stop on any of these.
#[derive(Clone, Debug, PartialEq)]
pub enum SolveError {
    /// A cell count is zero (or the product overflows), or Δ is not finite and positive.
    InvalidGrid { nx: usize, ny: usize, nz: usize, dx: f64 },
    /// A slice's length differs from the solver's grid.
    LengthMismatch { field: &'static str, expected: usize, found: usize },
    /// A NaN or infinity in an input.
    NonFinite { field: &'static str, index: usize, cell: [usize; 3], value: f64 },
    /// A face coefficient ≤ 0 (L would not be negative semi-definite).
    NonPositiveCoefficient { field: &'static str, index: usize, cell: [usize; 3], value: f64 },
    /// `tol_rel` is not finite and positive.
    InvalidTolerance { tol_rel: f64 },
    /// `max_iter` iterations did not bring the relative residual below `tol_rel`, or the
    /// iteration `stalled` at the round-off floor (tolerance too tight for the problem). φ
    /// holds the last (finite, zero-mean) iterate: usable as a warm start, not as a solution.
    NotConverged { iterations: usize, relative_residual: f64, tol_rel: f64, stalled: bool },
    /// The iteration produced a non-finite quantity (overflow); φ is zeroed.
    Breakdown { iteration: usize, quantity: &'static str, value: f64 },
}

impl fmt::Display for SolveError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidGrid { nx, ny, nz, dx } => write!(
                f,
                "Poisson solver: invalid grid {nx}x{ny}x{nz} with dx = {dx:e} (need at least one cell per axis and a finite dx > 0)"
            ),
            Self::LengthMismatch { field, expected, found } => {
                write!(f, "Poisson solver: {field} has {found} values but the grid has {expected} cells")
            }
            Self::NonFinite { field, index, cell, value } => write!(
                f,
                "Poisson solver: {field}[{index}] (cell i={}, j={}, k={}) is {value}, not finite",
                cell[0], cell[1], cell[2]
            ),
            Self::NonPositiveCoefficient { field, index, cell, value } => write!(
                f,
                "Poisson solver: face coefficient {field}[{index}] (cell i={}, j={}, k={}) is {value:e}, must be > 0",
                cell[0], cell[1], cell[2]
            ),
            Self::InvalidTolerance { tol_rel } => {
                write!(f, "Poisson solver: relative tolerance {tol_rel:e} must be finite and > 0")
            }
            Self::NotConverged { iterations, relative_residual, tol_rel, stalled } => write!(
                f,
                "Poisson solver: PCG did not converge: relative residual {relative_residual:e} after {iterations} \
                 iterations, tolerance {tol_rel:e}{}",
                if *stalled { " (stalled at the round-off floor)" } else { "" }
            ),
            Self::Breakdown { iteration, quantity, value } => write!(
                f,
                "Poisson solver: PCG broke down at iteration {iteration}: {quantity} = {value:e} is not finite \
                 (overflow: inputs too large?)"
            ),
        }
    }
}

impl std::error::Error for SolveError {}

/// PCG for L φ = b with an FFT preconditioner; owns the FFT plans and every scratch buffer.
pub struct PoissonSolver {
    grid: PeriodicGrid,
    preconditioner: Preconditioner,
    /// Forward and inverse plans along x, y, z.
    fft: [[Arc<dyn Fft<f64>>; 2]; 3],
    /// FFT scratch and packed x lines, one per block of lines.
    fft_scratch: Vec<FftScratch>,
    /// 1/λ_k with λ_k = −(4/Δ²) Σ_d sin²(π k_d/N_d) (0 for k = 0) on the half spectrum
    /// k_x ≤ nx/2, in the z-fastest layout `(k_y·(nx/2+1) + k_x)·nz + k_z` that the forward
    /// transform leaves.
    inv_eigen: Vec<f64>,
    /// Half-spectrum work buffers: (nx/2+1) · ny · nz values each.
    spec_a: Vec<C64>,
    spec_b: Vec<C64>,
    r: Vec<f64>,
    z: Vec<f64>,
    p: Vec<f64>,
    q: Vec<f64>,
    /// S = c_cell^{−1/2} for [`Preconditioner::ScaledFft`] (empty otherwise).
    scale: Vec<f64>,
    /// A spread solve's two transposes ([`Transposes`]), for the parts they were made for.
    transposes: Option<Transposes>,
}

/// What one process of a spread solve sends and receives in its two transposes: the
/// y-transformed planes to the processes that own their y rows, and the z lines back to
/// the processes that own their planes.
struct Transposes {
    rank: usize,
    planes: Vec<std::ops::Range<usize>>,
    to_rows: (Runs, Runs),
    to_planes: (Runs, Runs),
}

impl Transposes {
    fn new(grid: &PeriodicGrid, rank: usize, planes: &[std::ops::Range<usize>]) -> Self {
        let PeriodicGrid { nx, ny, nz, .. } = *grid;
        let nh = nx / 2 + 1;
        let rows = parts(ny, planes.len());
        let size = planes.len();
        let mut to_rows = (vec![Vec::new(); size], vec![Vec::new(); size]);
        let mut to_planes = (vec![Vec::new(); size], vec![Vec::new(); size]);
        // [k][kx][j]: plane k's y lines of wavenumber m, the rows of process r.
        let y_run = |k: usize, m: usize, r: usize| (k * nh + m) * ny + rows[r].start..(k * nh + m) * ny + rows[r].end;
        // [j][kx][k]: row j's z lines of wavenumber m, the planes of process r.
        let z_run =
            |j: usize, m: usize, r: usize| (j * nh + m) * nz + planes[r].start..(j * nh + m) * nz + planes[r].end;
        // The runs of lines `outer` (planes or rows) × every wavenumber, by `run`.
        let runs = |outer: std::ops::Range<usize>, run: &dyn Fn(usize, usize) -> std::ops::Range<usize>| {
            outer.flat_map(|a| (0..nh).map(move |m| (a, m))).map(|(a, m)| run(a, m)).collect::<Vec<_>>()
        };
        for other in (0..size).filter(|&r| r != rank) {
            to_rows.0[other] = runs(planes[rank].clone(), &|k, m| y_run(k, m, other));
            to_rows.1[other] = runs(planes[other].clone(), &|k, m| y_run(k, m, rank));
            to_planes.0[other] = runs(rows[rank].clone(), &|j, m| z_run(j, m, other));
            to_planes.1[other] = runs(rows[other].clone(), &|j, m| z_run(j, m, rank));
        }
        Self { rank, planes: planes.to_vec(), to_rows, to_planes }
    }
}

impl fmt::Debug for PoissonSolver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("PoissonSolver").field("grid", &self.grid).field("preconditioner", &self.preconditioner).finish()
    }
}

/// Blocks of lines the FFT stages run in parallel.
const FFT_BLOCKS: usize = 8;

/// One block's FFT scratch and its pairs of x lines packed as complex lines.
struct FftScratch {
    fft: Vec<C64>,
    pack: Vec<C64>,
}

/// `items` lines in blocks: (number of blocks, lines per block), by the count alone.
fn fft_block(items: usize) -> (usize, usize) {
    let per = items.div_ceil(FFT_BLOCKS.min(items).max(1)).max(1);
    (items.div_ceil(per), per)
}

const FORWARD: usize = 0;
const INVERSE: usize = 1;

impl PoissonSolver {
    /// Plans the FFTs and allocates all scratch for `grid` (default preconditioner).
    pub fn new(grid: PeriodicGrid) -> Result<Self, SolveError> {
        Self::with_preconditioner(grid, Preconditioner::default())
    }

    /// As [`PoissonSolver::new`], choosing the preconditioner.
    pub fn with_preconditioner(grid: PeriodicGrid, preconditioner: Preconditioner) -> Result<Self, SolveError> {
        grid.validate()?;
        let n = grid.len();
        let pairs = (grid.ny * grid.nz).div_ceil(2);
        let mut planner = FftPlanner::<f64>::new();
        let mut plan = |len: usize| [planner.plan_fft_forward(len), planner.plan_fft_inverse(len)];
        let fft = [plan(grid.nx), plan(grid.ny), plan(grid.nz)];
        let scratch_len = fft.iter().flatten().map(|p| p.get_inplace_scratch_len()).max().unwrap_or(0);

        let h2 = grid.dx * grid.dx;
        let sin2 = |len: usize| -> Vec<f64> {
            (0..len).map(|m| (std::f64::consts::PI * m as f64 / len as f64).sin().powi(2)).collect()
        };
        let (sx, sy, sz) = (sin2(grid.nx), sin2(grid.ny), sin2(grid.nz));
        let nh = grid.nx / 2 + 1;
        let half = nh * grid.ny * grid.nz;
        let mut inv_eigen = vec![0.0; half];
        for j in 0..grid.ny {
            for m in 0..nh {
                for k in 0..grid.nz {
                    let s = sx[m] + sy[j] + sz[k];
                    inv_eigen[(j * nh + m) * grid.nz + k] = if s > 0.0 { -h2 / (4.0 * s) } else { 0.0 };
                }
            }
        }
        let mut solver = Self {
            grid,
            preconditioner: Preconditioner::MeanFft,
            fft,
            fft_scratch: (0..FFT_BLOCKS)
                .map(|_| FftScratch {
                    fft: vec![C64::default(); scratch_len],
                    pack: vec![C64::default(); fft_block(pairs).1 * grid.nx],
                })
                .collect(),
            inv_eigen,
            spec_a: vec![C64::default(); half],
            spec_b: vec![C64::default(); half],
            r: vec![0.0; n],
            z: vec![0.0; n],
            p: vec![0.0; n],
            q: vec![0.0; n],
            scale: Vec::new(),
            transposes: None,
        };
        // Touch every page now (a transform of zeros, whose output the compiler cannot see
        // through), so the first solve does not pay the page faults of fresh allocations.
        solver.inverse_laplacian(0.0);
        solver.r.copy_from_slice(&solver.z);
        solver.p.copy_from_slice(&solver.z);
        solver.q.copy_from_slice(&solver.z);
        solver.set_preconditioner(preconditioner);
        Ok(solver)
    }

    /// Switches the preconditioner (allocates S's buffer the first time `ScaledFft` is chosen).
    pub fn set_preconditioner(&mut self, preconditioner: Preconditioner) {
        if preconditioner == Preconditioner::ScaledFft && self.scale.len() != self.grid.len() {
            self.scale = vec![0.0; self.grid.len()];
            self.scale.copy_from_slice(&self.z); // touch the pages (z is zero here or irrelevant)
        }
        self.preconditioner = preconditioner;
    }

    /// The grid this solver was planned for.
    #[must_use]
    pub fn grid(&self) -> &PeriodicGrid {
        &self.grid
    }

    /// The preconditioner in use.
    #[must_use]
    pub fn preconditioner(&self) -> Preconditioner {
        self.preconditioner
    }

    /// Solves L φ = rhs − mean(rhs) to ‖r‖₂ ≤ `tol_rel`·‖rhs − mean(rhs)‖₂ and returns φ with
    /// zero mean. `phi` is the initial guess on entry (warm start; its mean is irrelevant)
    /// and the solution on return.
    ///
    /// Inputs are validated first (lengths, `tol_rel` > 0, finiteness, c_f > 0); on such an
    /// error `phi` is untouched. Convergence is judged on the recursively updated residual
    /// and then confirmed on the true residual b − Lφ (restarting from it if round-off made
    /// them differ), so the reported residual is the true one. On
    /// [`SolveError::NotConverged`] `phi` holds the last iterate (finite, zero mean); on
    /// [`SolveError::Breakdown`] it is zeroed. A zero (or constant) rhs returns φ = 0 after
    /// 0 iterations.
    #[allow(clippy::too_many_arguments)]
    pub fn solve(
        &mut self,
        cx: &[f64],
        cy: &[f64],
        cz: &[f64],
        rhs: &[f64],
        phi: &mut [f64],
        tol_rel: f64,
        max_iter: usize,
    ) -> Result<SolveReport, SolveError> {
        let grid = self.grid;
        let n = grid.len();
        for (field, len) in
            [("cx", cx.len()), ("cy", cy.len()), ("cz", cz.len()), ("rhs", rhs.len()), ("phi", phi.len())]
        {
            if len != n {
                return Err(SolveError::LengthMismatch { field, expected: n, found: len });
            }
        }
        if !(tol_rel.is_finite() && tol_rel > 0.0) {
            return Err(SolveError::InvalidTolerance { tol_rel });
        }
        for (field, c) in [("cx", cx), ("cy", cy), ("cz", cz)] {
            if let Some((index, &value)) = c.iter().enumerate().find(|(_, v)| !(v.is_finite() && **v > 0.0)) {
                let cell = grid.cell(index);
                return Err(if value.is_finite() {
                    SolveError::NonPositiveCoefficient { field, index, cell, value }
                } else {
                    SolveError::NonFinite { field, index, cell, value }
                });
            }
        }
        for (field, v) in [("rhs", rhs), ("phi (initial guess)", &*phi)] {
            if let Some((index, &value)) = v.iter().enumerate().find(|(_, x)| !x.is_finite()) {
                return Err(SolveError::NonFinite { field, index, cell: grid.cell(index), value });
            }
        }

        let rhs_mean = sum(rhs) / n as f64;
        let b_norm = rhs.iter().map(|&b| (b - rhs_mean) * (b - rhs_mean)).sum::<f64>().sqrt();
        if !b_norm.is_finite() {
            phi.fill(0.0);
            return Err(SolveError::Breakdown { iteration: 0, quantity: "|rhs - mean(rhs)|", value: b_norm });
        }
        if b_norm == 0.0 {
            phi.fill(0.0);
            return Ok(SolveReport { iterations: 0, relative_residual: 0.0, rhs_mean });
        }
        remove_mean(phi);
        let threshold = tol_rel * b_norm;

        // Preconditioner set-up: c̄ over the active axes, or S = c_cell^{-1/2}.
        let active = grid.active_axes();
        let mut coefficient_sum = 0.0;
        let mut active_count = 0usize;
        for (axis, c) in [cx, cy, cz].into_iter().enumerate() {
            if active[axis] {
                coefficient_sum += sum(c);
                active_count += 1;
            }
        }
        let coefficient_mean = coefficient_sum / (active_count.max(1) * n) as f64;
        if self.preconditioner == Preconditioner::ScaledFft {
            self.fill_scale(cx, cy, cz);
        }

        let mut iterations = 0;
        // `fresh`: r is the true residual b − Lφ (not the recursion), so the next search
        // direction restarts at p = z.
        let mut res_norm = self.true_residual(cx, cy, cz, rhs, rhs_mean, phi);
        let mut fresh = true;
        let mut rho = 0.0;
        loop {
            if !res_norm.is_finite() {
                phi.fill(0.0);
                return Err(SolveError::Breakdown { iteration: iterations, quantity: "|r|", value: res_norm });
            }
            if res_norm <= threshold {
                if fresh {
                    break;
                }
                res_norm = self.true_residual(cx, cy, cz, rhs, rhs_mean, phi);
                fresh = true;
                continue;
            }
            if iterations >= max_iter {
                return Err(self.not_converged(phi, iterations, res_norm / b_norm, tol_rel, false));
            }
            self.apply_preconditioner(coefficient_mean);
            let rho_new = dot(&self.r, &self.z);
            if !rho_new.is_finite() {
                phi.fill(0.0);
                return Err(SolveError::Breakdown { iteration: iterations, quantity: "r·M⁻¹r", value: rho_new });
            }
            // Both r·M⁻¹r and p·Lp are < 0 in exact arithmetic. Round-off can break that
            // once the recursive residual has drifted from the true one: restart from the
            // true residual, and give up (stalled) if even that fails.
            if rho_new >= 0.0 {
                if fresh {
                    return Err(self.not_converged(phi, iterations, res_norm / b_norm, tol_rel, true));
                }
                res_norm = self.true_residual(cx, cy, cz, rhs, rhs_mean, phi);
                fresh = true;
                continue;
            }
            if fresh {
                self.p.copy_from_slice(&self.z);
            } else {
                let beta = rho_new / rho;
                for (p, &z) in self.p.iter_mut().zip(&self.z) {
                    *p = z + beta * *p;
                }
            }
            rho = rho_new;
            apply_operator(&grid, cx, cy, cz, &self.p, &mut self.q);
            let p_lp = dot(&self.p, &self.q);
            if !p_lp.is_finite() {
                phi.fill(0.0);
                return Err(SolveError::Breakdown { iteration: iterations, quantity: "p·Lp", value: p_lp });
            }
            if p_lp >= 0.0 {
                if fresh {
                    return Err(self.not_converged(phi, iterations, res_norm / b_norm, tol_rel, true));
                }
                res_norm = self.true_residual(cx, cy, cz, rhs, rhs_mean, phi);
                fresh = true;
                continue;
            }
            let alpha = rho / p_lp;
            let mut r2 = 0.0;
            for (((x, r), &p), &q) in phi.iter_mut().zip(self.r.iter_mut()).zip(&self.p).zip(&self.q) {
                *x += alpha * p;
                *r -= alpha * q;
                r2 += *r * *r;
            }
            res_norm = r2.sqrt();
            fresh = false;
            iterations += 1;
        }
        remove_mean(phi);
        Ok(SolveReport { iterations, relative_residual: res_norm / b_norm, rhs_mean })
    }

    fn not_converged(
        &self,
        phi: &mut [f64],
        iterations: usize,
        relative_residual: f64,
        tol_rel: f64,
        stalled: bool,
    ) -> SolveError {
        remove_mean(phi);
        SolveError::NotConverged { iterations, relative_residual, tol_rel, stalled }
    }

    /// r = (rhs − mean) − Lφ, projected onto zero mean (its mean is round-off in the left
    /// null space, which no φ can remove); returns ‖r‖₂.
    fn true_residual(&mut self, cx: &[f64], cy: &[f64], cz: &[f64], rhs: &[f64], rhs_mean: f64, phi: &[f64]) -> f64 {
        apply_operator(&self.grid, cx, cy, cz, phi, &mut self.q);
        for ((r, &b), &lphi) in self.r.iter_mut().zip(rhs).zip(&self.q) {
            *r = (b - rhs_mean) - lphi;
        }
        remove_mean(&mut self.r);
        dot(&self.r, &self.r).sqrt()
    }

    /// S = c_cell^{−1/2}, c_cell the mean of the cell's faces on the active axes.
    fn fill_scale(&mut self, cx: &[f64], cy: &[f64], cz: &[f64]) {
        let g = self.grid;
        let active = g.active_axes();
        let faces = 2.0 * active.iter().filter(|&&a| a).count().max(1) as f64;
        for k in 0..g.nz {
            let km = if k == 0 { g.nz - 1 } else { k - 1 };
            for j in 0..g.ny {
                let jm = if j == 0 { g.ny - 1 } else { j - 1 };
                for i in 0..g.nx {
                    let im = if i == 0 { g.nx - 1 } else { i - 1 };
                    let c = g.index(i, j, k);
                    let mut s = 0.0;
                    if active[0] {
                        s += cx[c] + cx[g.index(im, j, k)];
                    }
                    if active[1] {
                        s += cy[c] + cy[g.index(i, jm, k)];
                    }
                    if active[2] {
                        s += cz[c] + cz[g.index(i, j, km)];
                    }
                    // With no active axis the operator is zero and `solve` returns before here.
                    self.scale[c] = if s > 0.0 { (faces / s).sqrt() } else { 1.0 };
                }
            }
        }
    }

    /// z = M⁻¹ r for the chosen preconditioner.
    fn apply_preconditioner(&mut self, coefficient_mean: f64) {
        let n = self.grid.len() as f64;
        match self.preconditioner {
            Preconditioner::MeanFft => {
                self.z.copy_from_slice(&self.r);
                self.inverse_laplacian(1.0 / (coefficient_mean * n));
            }
            Preconditioner::ScaledFft => {
                for ((z, &r), &s) in self.z.iter_mut().zip(&self.r).zip(&self.scale) {
                    *z = s * r;
                }
                self.inverse_laplacian(1.0 / n);
                for (z, &s) in self.z.iter_mut().zip(&self.scale) {
                    *z *= s;
                }
            }
        }
    }

    /// z ← factor · N · L₀⁺ z, N the number of cells (the unnormalised inverse FFT
    /// contributes the N, so `factor` should include 1/N).
    ///
    /// z is real, so only the half spectrum k_x ∈ [0, nx/2] is formed: pairs of x lines
    /// are transformed as one complex line a + ib and separated by Hermitian symmetry,
    /// then y and z transforms run on the half spectrum, and the inverse reverses it.
    /// Five stages, each over fixed blocks of lines in parallel (every line is transformed
    /// alone, so the bits do not depend on the blocks or the threads):
    /// 1. pairs of x lines: pack, x transform, separate into `spec_a` [k][j][kx];
    /// 2. blocks of k: transpose to `spec_b` [k][kx][j], y transforms;
    /// 3. blocks of j: transpose to `spec_a` [j][kx][k], z transform, 1/λ, inverse z;
    /// 4. blocks of k: transpose to `spec_b` [k][kx][j], inverse y transforms;
    /// 5. pairs of x lines: gather from `spec_b`, rebuild, inverse x transform, unpack.
    fn inverse_laplacian(&mut self, factor: f64) {
        let nz = self.grid.nz;
        self.inverse_laplacian_of(factor, None, None, &mut Alone, &[0..nz]);
    }

    /// As [`PoissonSolver::inverse_laplacian`], reading `src` and writing `dst` instead of
    /// z where given (no copies on the direct solve). Spread over processes, process r
    /// transforms the z-planes `planes[r]` (its lines along x and y) and an even share of
    /// the y index (its lines along z), and the two transposes between them go through
    /// `spread`; `dst` is then valid on this process's planes only. Every line is
    /// transformed the same way whoever does it, so the bits do not depend on the split.
    fn inverse_laplacian_of(
        &mut self,
        factor: f64,
        src: Option<&[f64]>,
        dst: Option<&mut [f64]>,
        spread: &mut dyn Spread,
        planes: &[std::ops::Range<usize>],
    ) {
        let PeriodicGrid { nx, ny, nz, .. } = self.grid;
        let nh = nx / 2 + 1;
        let lines = ny * nz;
        let pairs = lines.div_ceil(2);
        if spread.size() > 1 && self.transposes.as_ref().is_none_or(|t| t.rank != spread.rank() || t.planes != planes) {
            self.transposes = Some(Transposes::new(&self.grid, spread.rank(), planes));
        }
        let Self { fft, fft_scratch, inv_eigen, spec_a, spec_b, z, transposes, .. } = self;
        let run = |plan: &Arc<dyn Fft<f64>>, buf: &mut [C64], scratch: &mut FftScratch| {
            let need = plan.get_inplace_scratch_len();
            plan.process_with_scratch(buf, &mut scratch.fft[..need]);
        };
        let own = planes[spread.rank()].clone();
        assert!(spread.size() == 1 || ny % 2 == 0, "a spread transform pairs x lines within planes: ny even");
        // The x-line pairs of this process's planes (all of them alone, ny odd or not).
        let own_pairs = if spread.size() == 1 { 0..pairs } else { own.start * ny / 2..own.end * ny / 2 };
        let rows = parts(ny, spread.size());
        let own_rows = rows[spread.rank()].clone();

        // 1. Pack x lines 2p and 2p+1 as one complex line, transform, separate:
        //    A_k = (Z_k + conj Z_{−k})/2, B_k = −i (Z_k − conj Z_{−k})/2.
        let z_in: &[f64] = src.unwrap_or(z);
        for_lines(own_pairs.clone(), 2 * nh, spec_a, fft_scratch, &|first, spectrum, scratch| {
            let mut packed = std::mem::take(&mut scratch.pack);
            let used = spectrum.len().div_ceil(2 * nh) * nx;
            for (q, line) in packed[..used].chunks_exact_mut(nx).enumerate() {
                let p = first + q;
                let a = &z_in[2 * p * nx..(2 * p + 1) * nx];
                if 2 * p + 1 < lines {
                    let b = &z_in[(2 * p + 1) * nx..(2 * p + 2) * nx];
                    for ((w, &a), &b) in line.iter_mut().zip(a).zip(b) {
                        *w = C64::new(a, b);
                    }
                } else {
                    for (w, &a) in line.iter_mut().zip(a) {
                        *w = C64::new(a, 0.0);
                    }
                }
            }
            run(&fft[0][FORWARD], &mut packed[..used], scratch);
            for (q, line) in packed[..used].chunks_exact(nx).enumerate() {
                let second = 2 * (first + q) + 1 < lines;
                for m in 0..nh {
                    let zk = line[m];
                    let zc = line[(nx - m) % nx].conj();
                    spectrum[2 * q * nh + m] = (zk + zc) * 0.5;
                    if second {
                        spectrum[(2 * q + 1) * nh + m] = (zk - zc) * C64::new(0.0, -0.5);
                    }
                }
            }
            scratch.pack = packed;
        });
        // 2. → [k][kx][j], y lines.
        let plane = ny * nh;
        let a_in: &[C64] = spec_a;
        for_lines(own.clone(), plane, spec_b, fft_scratch, &|k0, out, scratch| {
            for (q, plane_out) in out.chunks_exact_mut(plane).enumerate() {
                let base = (k0 + q) * plane;
                transpose(a_in, base, nh, plane_out, 0, ny, ny, nh);
            }
            run(&fft[1][FORWARD], out, scratch);
        });
        if let Some(t) = transposes.as_ref().filter(|_| spread.size() > 1) {
            spread.swap_complex(spec_b, &t.to_rows.0, &t.to_rows.1);
        }
        // 3. → [j][kx][k], z lines: forward, 1/λ (times factor), inverse.
        let column = nh * nz;
        let b_in: &[C64] = spec_b;
        let eigen: &[f64] = inv_eigen;
        for_lines(own_rows, column, spec_a, fft_scratch, &|j0, out, scratch| {
            let rows = out.len() / column;
            for m in 0..nh {
                transpose(b_in, m * ny + j0, nh * ny, out, m * nz, nh * nz, nz, rows);
            }
            run(&fft[2][FORWARD], out, scratch);
            for (a, &e) in out.iter_mut().zip(&eigen[j0 * column..]) {
                *a *= e * factor;
            }
            run(&fft[2][INVERSE], out, scratch);
        });
        if let Some(t) = transposes.as_ref().filter(|_| spread.size() > 1) {
            spread.swap_complex(spec_a, &t.to_planes.0, &t.to_planes.1);
        }
        // 4. → [k][kx][j], inverse y lines.
        let a_in: &[C64] = spec_a;
        for_lines(own, plane, spec_b, fft_scratch, &|k, out, scratch| {
            let planes = out.len() / plane;
            for m in 0..nh {
                transpose(a_in, m * nz + k, nh * nz, out, m * ny, nh * ny, ny, planes);
            }
            run(&fft[1][INVERSE], out, scratch);
        });
        // 5. Rebuild Z = A + iB on the full x spectrum (A_{−k} = conj A_k; the k = 0 and
        //    Nyquist modes of a real line are real), invert, and split real and imaginary.
        let b_in: &[C64] = spec_b;
        // The half spectrum of x line l = k ny + j, from the [k][kx][j] layout: value m at
        // start + m ny.
        let start = |l: usize| (l / ny) * nh * ny + l % ny;
        let z_out = dst.unwrap_or(z.as_mut_slice());
        for_lines(own_pairs, 2 * nx, z_out, fft_scratch, &|first, z_out, scratch| {
            let mut packed = std::mem::take(&mut scratch.pack);
            let used = z_out.len().div_ceil(2 * nx) * nx;
            for (q, line) in packed[..used].chunks_exact_mut(nx).enumerate() {
                let p = first + q;
                let second = 2 * p + 1 < lines;
                let (first_line, second_line) = (start(2 * p), if second { start(2 * p + 1) } else { 0 });
                let a_at = |m: usize| b_in[first_line + m * ny];
                let b_at = |m: usize| if second { b_in[second_line + m * ny] } else { C64::default() };
                for (m, w) in line.iter_mut().enumerate() {
                    let (am, bm) = if m < nh {
                        let (a, b) = (a_at(m), b_at(m));
                        if m == 0 || 2 * m == nx {
                            (C64::new(a.re, 0.0), C64::new(b.re, 0.0))
                        } else {
                            (a, b)
                        }
                    } else {
                        (a_at(nx - m).conj(), b_at(nx - m).conj())
                    };
                    *w = am + C64::new(-bm.im, bm.re);
                }
            }
            run(&fft[0][INVERSE], &mut packed[..used], scratch);
            for (q, line) in packed[..used].chunks_exact(nx).enumerate() {
                for (z, w) in z_out[2 * q * nx..(2 * q + 1) * nx].iter_mut().zip(line) {
                    *z = w.re;
                }
                if let Some(second) = z_out.get_mut((2 * q + 1) * nx..(2 * q + 2) * nx) {
                    for (z, w) in second.iter_mut().zip(line) {
                        *z = w.im;
                    }
                }
            }
            scratch.pack = packed;
        });
    }

    /// Solves the constant-coefficient problem `coefficient`·L₀ φ = rhs − mean(rhs) with one
    /// FFT transform pair: no iterations, exact to round-off. φ has zero mean (the k = 0 mode
    /// is dropped). `coefficient` must be finite and positive; not validated (this is the
    /// gas step's inner solve, whose inputs are its own).
    ///
    /// # Panics
    /// If a slice's length differs from the grid's.
    pub fn solve_constant(&mut self, coefficient: f64, rhs: &[f64], phi: &mut [f64]) {
        let n = self.grid.len();
        assert!(
            rhs.len() == n && phi.len() == n,
            "solve_constant: slices of {} and {}, grid of {n}",
            rhs.len(),
            phi.len()
        );
        let nz = self.grid.nz;
        self.inverse_laplacian_of(1.0 / (coefficient * n as f64), Some(rhs), Some(phi), &mut Alone, &[0..nz]);
    }

    /// [`PoissonSolver::solve_constant`] spread over processes: process r reads `rhs` and
    /// writes `phi` on its z-planes `planes[r]` only (ny must be even when there are
    /// several), with the same bits as one process's solve there.
    ///
    /// # Panics
    /// If a slice's length differs from the grid's, or several processes share a grid of
    /// odd ny.
    pub fn solve_constant_spread(
        &mut self,
        coefficient: f64,
        rhs: &[f64],
        phi: &mut [f64],
        spread: &mut dyn Spread,
        planes: &[std::ops::Range<usize>],
    ) {
        let n = self.grid.len();
        assert!(
            rhs.len() == n && phi.len() == n,
            "solve_constant_spread: slices of {} and {}, grid of {n}",
            rhs.len(),
            phi.len()
        );
        self.inverse_laplacian_of(1.0 / (coefficient * n as f64), Some(rhs), Some(phi), spread, planes);
    }
}

/// Runs `leaf(first, chunk, scratch)` over the items `range` of `buf` (`unit` values
/// each, the last item possibly cut short by `buf`'s end), in the FFT stages' blocks of
/// lines, in parallel: `first` is the chunk's first item. Every line is transformed
/// alike whichever block holds it.
fn for_lines<T: Send>(
    range: std::ops::Range<usize>,
    unit: usize,
    buf: &mut [T],
    scratch: &mut [FftScratch],
    leaf: &(impl Fn(usize, &mut [T], &mut FftScratch) + Sync),
) {
    if range.is_empty() {
        return;
    }
    let (count, per) = fft_block(range.len());
    let end = (range.end * unit).min(buf.len());
    let first = range.start;
    for_blocks(
        count,
        [per * unit],
        [&mut buf[first * unit..end]],
        scratch,
        &|block, [chunk], s| leaf(first + block * per, chunk, s),
        &|(), ()| (),
    );
}

/// dst[dst_base + c·dst_stride + r] = src[src_base + r·src_stride + c] for r < rows, c < cols,
/// in cache-sized tiles.
#[allow(clippy::too_many_arguments)]
fn transpose(
    src: &[C64],
    src_base: usize,
    src_stride: usize,
    dst: &mut [C64],
    dst_base: usize,
    dst_stride: usize,
    rows: usize,
    cols: usize,
) {
    const TILE: usize = 16;
    for r0 in (0..rows).step_by(TILE) {
        let r1 = (r0 + TILE).min(rows);
        for c0 in (0..cols).step_by(TILE) {
            let c1 = (c0 + TILE).min(cols);
            for r in r0..r1 {
                let s = &src[src_base + r * src_stride..];
                for c in c0..c1 {
                    dst[dst_base + c * dst_stride + r] = s[c];
                }
            }
        }
    }
}

/// Serial sum in index order (bitwise reproducible).
fn sum(v: &[f64]) -> f64 {
    v.iter().sum()
}

/// Serial dot product in index order (bitwise reproducible).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

fn remove_mean(v: &mut [f64]) {
    let mean = sum(v) / v.len() as f64;
    for x in v {
        *x -= mean;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::collection::vec;
    use proptest::prelude::*;
    use std::f64::consts::PI;
    use std::time::Instant;

    /// splitmix64: a small deterministic generator for test fields.
    struct Rng(u64);

    impl Rng {
        fn next_f64(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn uniform(&mut self, n: usize, lo: f64, hi: f64) -> Vec<f64> {
            (0..n).map(|_| lo + (hi - lo) * self.next_f64()).collect()
        }
    }

    fn grid(nx: usize, ny: usize, nz: usize, dx: f64) -> PeriodicGrid {
        PeriodicGrid::new(nx, ny, nz, dx).unwrap()
    }

    fn max_abs(v: &[f64]) -> f64 {
        v.iter().fold(0.0, |m, x| m.max(x.abs()))
    }

    fn mean(v: &[f64]) -> f64 {
        v.iter().sum::<f64>() / v.len() as f64
    }

    /// Independent log-uniform face coefficients in [scale, scale·contrast].
    fn random_faces(n: usize, contrast: f64, scale: f64, rng: &mut Rng) -> [Vec<f64>; 3] {
        let mut one = || -> Vec<f64> { (0..n).map(|_| scale * contrast.powf(rng.next_f64())).collect() };
        [one(), one(), one()]
    }

    /// Cluster-like field: a cell value c = scale · contrast^{−g}, g ∈ [0, 1] a sum of
    /// saturated periodic Gaussian blobs (g = 1 in cluster cores, ≈ 0 far away); faces
    /// take the arithmetic mean of the two cells (physics.md §7.2).
    fn cluster_faces(g: &PeriodicGrid, contrast: f64, scale: f64, seed: u64) -> [Vec<f64>; 3] {
        let mut rng = Rng(seed);
        let (lx, ly, lz) = (g.nx as f64, g.ny as f64, g.nz as f64);
        let blobs: Vec<[f64; 4]> = (0..12)
            .map(|_| {
                [rng.next_f64() * lx, rng.next_f64() * ly, rng.next_f64() * lz, (0.04 + 0.06 * rng.next_f64()) * lx]
            })
            .collect();
        let wrap = |d: f64, l: f64| {
            let d = d.rem_euclid(l);
            d.min(l - d)
        };
        let mut cell = vec![0.0; g.len()];
        for k in 0..g.nz {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let (x, y, z) = (i as f64 + 0.5, j as f64 + 0.5, k as f64 + 0.5);
                    let s: f64 = blobs
                        .iter()
                        .map(|b| {
                            let d2 =
                                wrap(x - b[0], lx).powi(2) + wrap(y - b[1], ly).powi(2) + wrap(z - b[2], lz).powi(2);
                            2.0 * (-d2 / (2.0 * b[3] * b[3])).exp()
                        })
                        .sum();
                    cell[g.index(i, j, k)] = scale * contrast.powf(-s.min(1.0));
                }
            }
        }
        cell_to_faces(g, &cell)
    }

    /// Independent log-uniform cell values in [scale/contrast, scale], faces the mean of
    /// the two cells (noisy, particle-resolved gas fractions).
    fn noisy_cell_faces(g: &PeriodicGrid, contrast: f64, scale: f64, rng: &mut Rng) -> [Vec<f64>; 3] {
        let cell: Vec<f64> = (0..g.len()).map(|_| scale * contrast.powf(-rng.next_f64())).collect();
        cell_to_faces(g, &cell)
    }

    /// Face values as arithmetic means of the two adjacent cells (physics.md §7.2).
    fn cell_to_faces(g: &PeriodicGrid, cell: &[f64]) -> [Vec<f64>; 3] {
        let mut faces = [vec![0.0; g.len()], vec![0.0; g.len()], vec![0.0; g.len()]];
        for k in 0..g.nz {
            for j in 0..g.ny {
                for i in 0..g.nx {
                    let c = g.index(i, j, k);
                    faces[0][c] = 0.5 * (cell[c] + cell[g.index((i + 1) % g.nx, j, k)]);
                    faces[1][c] = 0.5 * (cell[c] + cell[g.index(i, (j + 1) % g.ny, k)]);
                    faces[2][c] = 0.5 * (cell[c] + cell[g.index(i, j, (k + 1) % g.nz)]);
                }
            }
        }
        faces
    }

    fn contrast_of(faces: &[Vec<f64>; 3]) -> f64 {
        let all = faces.iter().flatten();
        let max = all.clone().fold(0.0f64, |m, &x| m.max(x));
        let min = all.fold(f64::INFINITY, |m, &x| m.min(x));
        max / min
    }

    fn small_case() -> impl Strategy<Value = (PeriodicGrid, [Vec<f64>; 3], Vec<f64>, Vec<f64>)> {
        (1usize..=6, 1usize..=6, 1usize..=6, 0.01f64..10.0).prop_flat_map(|(nx, ny, nz, dx)| {
            let n = nx * ny * nz;
            let c = || vec(0.05f64..20.0, n);
            (
                Just(PeriodicGrid { nx, ny, nz, dx }),
                (c(), c(), c()).prop_map(|(a, b, c)| [a, b, c]),
                vec(-1.0f64..1.0, n),
                vec(-1.0f64..1.0, n),
            )
        })
    }

    proptest! {
        #[test]
        fn operator_is_symmetric_negative_and_kills_constants(
            (g, [cx, cy, cz], a, b) in small_case(), level in -1e3f64..1e3,
        ) {
            let n = g.len();
            let (mut la, mut lb) = (vec![0.0; n], vec![0.0; n]);
            apply_operator(&g, &cx, &cy, &cz, &a, &mut la);
            apply_operator(&g, &cx, &cy, &cz, &b, &mut lb);
            let a_lb = dot(&a, &lb);
            let la_b = dot(&la, &b);
            let size: f64 = a.iter().zip(&lb).chain(la.iter().zip(&b)).map(|(x, y)| (x * y).abs()).sum();
            prop_assert!((a_lb - la_b).abs() <= 1e-13 * size + 1e-300, "<a,Lb> = {a_lb}, <La,b> = {la_b}");
            let a_la = dot(&a, &la);
            let size: f64 = a.iter().zip(&la).map(|(x, y)| (x * y).abs()).sum();
            prop_assert!(a_la <= 1e-13 * size, "<a,La> = {a_la} > 0");
            let constant = vec![level; n];
            apply_operator(&g, &cx, &cy, &cz, &constant, &mut la);
            prop_assert!(la.iter().all(|&x| x == 0.0), "L const = {la:?}");
        }

        #[test]
        fn solver_recovers_random_fields_on_small_grids(
            (g, [cx, cy, cz], truth, _) in small_case(), constant in any::<bool>(),
        ) {
            let n = g.len();
            let (cx, cy, cz) = if constant { (vec![cx[0]; n], vec![cx[0]; n], vec![cx[0]; n]) } else { (cx, cy, cz) };
            let mut rhs = vec![0.0; n];
            apply_operator(&g, &cx, &cy, &cz, &truth, &mut rhs);
            let offset = 0.25; // a non-zero-mean rhs must be accepted and its mean reported
            rhs.iter_mut().for_each(|x| *x += offset);
            let mut solver = PoissonSolver::new(g).unwrap();
            let mut phi = vec![0.0; n];
            let report = solver.solve(&cx, &cy, &cz, &rhs, &mut phi, 1e-12, 500).unwrap();
            prop_assert!(report.relative_residual <= 1e-12);
            if n > 1 {
                prop_assert!((report.rhs_mean - offset).abs() <= 1e-12 * (1.0 + max_abs(&rhs)));
            }
            if constant {
                prop_assert!(report.iterations <= 2, "{} iterations with constant coefficients", report.iterations);
            }
            let shift = mean(&truth);
            let scale = max_abs(&truth).max(1e-300);
            for (x, t) in phi.iter().zip(&truth) {
                prop_assert!((x - (t - shift)).abs() <= 1e-7 * scale, "{x} vs {}", t - shift);
            }
            prop_assert!(mean(&phi).abs() <= 1e-14 * scale.max(max_abs(&phi)));
        }
    }

    proptest! {
        /// L₀ (N·factor·L₀⁺ r) = r − mean(r) for unit coefficients, on odd, even and
        /// degenerate axes (and odd numbers of x lines, where one line has no partner).
        #[test]
        fn fft_inverse_is_exact_on_small_grids((g, _, r, _) in small_case()) {
            let n = g.len();
            let mut solver = PoissonSolver::new(g).unwrap();
            solver.z.copy_from_slice(&r);
            solver.inverse_laplacian(1.0 / n as f64);
            let ones = vec![1.0; n];
            let mut back = vec![0.0; n];
            apply_operator(&g, &ones, &ones, &ones, &solver.z, &mut back);
            let shift = mean(&r);
            for (b, x) in back.iter().zip(&r) {
                prop_assert!((b - (x - shift)).abs() <= 1e-12, "{b} vs {}", x - shift);
            }
            prop_assert!(mean(&solver.z).abs() <= 1e-12 * (1.0 + max_abs(&solver.z)));
        }
    }

    /// The direct constant-coefficient solve inverts c L₀ on the mean-free fields: c L₀ φ =
    /// rhs − mean(rhs) to round-off, φ of zero mean, on odd, even and degenerate axes.
    #[test]
    fn the_constant_coefficient_solve_is_exact() {
        for (nx, ny, nz) in [(1, 1, 1), (3, 4, 5), (2, 7, 1), (8, 6, 4), (15, 60, 15)] {
            let g = grid(nx, ny, nz, 1.38e-4);
            let n = g.len();
            let rhs = Rng(n as u64).uniform(n, -1.0, 1.0);
            let c = 1e-5 / 0.97;
            let mut solver = PoissonSolver::new(g).unwrap();
            let mut phi = vec![0.0; n];
            solver.solve_constant(c, &rhs, &mut phi);
            let faces = vec![c; n];
            let mut back = vec![0.0; n];
            apply_operator(&g, &faces, &faces, &faces, &phi, &mut back);
            let shift = mean(&rhs);
            let scale = max_abs(&rhs);
            for (b, r) in back.iter().zip(&rhs) {
                assert!((b - (r - shift)).abs() <= 1e-12 * scale, "{nx}x{ny}x{nz}: {b} vs {}", r - shift);
            }
            assert!(mean(&phi).abs() <= 1e-12 * max_abs(&phi).max(1e-300), "{nx}x{ny}x{nz}");
        }
    }

    /// Constant coefficients: the preconditioner is the exact inverse, so PCG stops after
    /// one iteration (two at most, if round-off in the FFT needs a correction).
    #[test]
    fn exact_preconditioner_converges_in_at_most_two_iterations() {
        for (nx, ny, nz) in [(15, 60, 15), (55, 220, 55)] {
            let g = grid(nx, ny, nz, 2.76e-4);
            let n = g.len();
            let c = 3.7e-7;
            let faces = vec![c; n];
            let mut rng = Rng(7);
            let start = Instant::now();
            let mut solver = PoissonSolver::new(g).unwrap();
            let setup = start.elapsed();
            // White noise, and a smooth field (worst case for FFT round-off after 1/λ).
            let white = rng.uniform(n, -1.0, 1.0);
            let smooth: Vec<f64> = (0..n)
                .map(|c| {
                    let [i, j, k] = g.cell(c);
                    (2.0 * PI * i as f64 / nx as f64).sin() * (2.0 * PI * j as f64 / ny as f64).cos()
                        + (2.0 * PI * k as f64 / nz as f64).cos()
                })
                .collect();
            for (name, rhs) in [("white", &white), ("smooth", &smooth)] {
                let mut phi = vec![0.0; n];
                let t = Instant::now();
                let report = solver.solve(&faces, &faces, &faces, rhs, &mut phi, 1e-12, 2).unwrap();
                eprintln!(
                    "constant c, {nx}x{ny}x{nz} {name} rhs: {} iterations, residual {:.2e}, solve {:.1} ms, set-up {:.1} ms",
                    report.iterations,
                    report.relative_residual,
                    t.elapsed().as_secs_f64() * 1e3,
                    setup.as_secs_f64() * 1e3
                );
                assert!(report.iterations <= 2 && report.relative_residual <= 1e-12, "{report:?}");
            }
        }
    }

    const TWO_PI: f64 = 2.0 * PI;

    /// φ = sin(2πx/Lx) cos(4πy/Ly) + ½ cos(2πz/Lz) sin(2πy/Ly + 0.7) on L = (1, 4, 1).
    fn phi_exact(x: f64, y: f64, z: f64) -> f64 {
        let (a, b, g) = (TWO_PI, TWO_PI / 4.0, TWO_PI);
        (a * x).sin() * (2.0 * b * y).cos() + 0.5 * (g * z).cos() * (b * y + 0.7).sin()
    }

    /// c = 1 + ½ sin(2πx/Lx + 0.3) cos(2πy/Ly) sin(2πz/Lz + 1.1) (contrast 3).
    fn c_exact(x: f64, y: f64, z: f64) -> f64 {
        let (a, b, g) = (TWO_PI, TWO_PI / 4.0, TWO_PI);
        1.0 + 0.5 * (a * x + 0.3).sin() * (b * y).cos() * (g * z + 1.1).sin()
    }

    /// ∇·(c∇φ) = c Δφ + ∇c·∇φ, by hand.
    fn div_c_grad_phi(x: f64, y: f64, z: f64) -> f64 {
        let (a, b, g) = (TWO_PI, TWO_PI / 4.0, TWO_PI);
        let (sx, cx2y) = ((a * x).sin(), (2.0 * b * y).cos());
        let phi_x = a * (a * x).cos() * cx2y;
        let phi_y = -2.0 * b * sx * (2.0 * b * y).sin() + 0.5 * b * (g * z).cos() * (b * y + 0.7).cos();
        let phi_z = -0.5 * g * (g * z).sin() * (b * y + 0.7).sin();
        let lap = -(a * a + 4.0 * b * b) * sx * cx2y - 0.5 * (g * g + b * b) * (g * z).cos() * (b * y + 0.7).sin();
        let (s1, c2, s3) = ((a * x + 0.3).sin(), (b * y).cos(), (g * z + 1.1).sin());
        let c_x = 0.5 * a * (a * x + 0.3).cos() * c2 * s3;
        let c_y = -0.5 * b * s1 * (b * y).sin() * s3;
        let c_z = 0.5 * g * s1 * c2 * (g * z + 1.1).cos();
        c_exact(x, y, z) * lap + c_x * phi_x + c_y * phi_y + c_z * phi_z
    }

    /// Cell-centre samples of φ and f = ∇·(c∇φ), and face-centre samples of c, for an
    /// m × 4m × m grid on the box (1, 4, 1).
    struct Manufactured {
        g: PeriodicGrid,
        faces: [Vec<f64>; 3],
        phi: Vec<f64>,
        f: Vec<f64>,
    }

    fn manufactured(m: usize) -> Manufactured {
        let g = grid(m, 4 * m, m, 1.0 / m as f64);
        let h = g.dx;
        let n = g.len();
        let mut faces = [vec![0.0; n], vec![0.0; n], vec![0.0; n]];
        let (mut phi, mut f) = (vec![0.0; n], vec![0.0; n]);
        for c in 0..n {
            let [i, j, k] = g.cell(c);
            let (x, y, z) = ((i as f64 + 0.5) * h, (j as f64 + 0.5) * h, (k as f64 + 0.5) * h);
            phi[c] = phi_exact(x, y, z);
            f[c] = div_c_grad_phi(x, y, z);
            faces[0][c] = c_exact(x + 0.5 * h, y, z);
            faces[1][c] = c_exact(x, y + 0.5 * h, z);
            faces[2][c] = c_exact(x, y, z + 0.5 * h);
        }
        Manufactured { g, faces, phi, f }
    }

    #[test]
    fn analytic_divergence_matches_finite_differences() {
        let (x, y, z, e) = (0.31, 1.7, 0.83, 1e-4);
        let flux = |x: f64, y: f64, z: f64, d: usize| {
            let mut p = [x, y, z];
            p[d] += e;
            let plus = phi_exact(p[0], p[1], p[2]);
            p[d] -= 2.0 * e;
            let minus = phi_exact(p[0], p[1], p[2]);
            c_exact(x, y, z) * (plus - minus) / (2.0 * e)
        };
        let fd = (flux(x + e, y, z, 0) - flux(x - e, y, z, 0)) / (2.0 * e)
            + (flux(x, y + e, z, 1) - flux(x, y - e, z, 1)) / (2.0 * e)
            + (flux(x, y, z + e, 2) - flux(x, y, z - e, 2)) / (2.0 * e);
        let exact = div_c_grad_phi(x, y, z);
        assert!((fd - exact).abs() < 1e-5 * exact.abs().max(1.0), "{fd} vs {exact}");
    }

    #[test]
    fn manufactured_solution_is_recovered_with_variable_coefficients() {
        let Manufactured { g, faces: [cx, cy, cz], phi: truth, .. } = manufactured(15);
        let n = g.len();
        let mut rhs = vec![0.0; n];
        apply_operator(&g, &cx, &cy, &cz, &truth, &mut rhs);
        for preconditioner in [Preconditioner::MeanFft, Preconditioner::ScaledFft] {
            let mut solver = PoissonSolver::with_preconditioner(g, preconditioner).unwrap();
            let mut phi = vec![0.0; n];
            let report = solver.solve(&cx, &cy, &cz, &rhs, &mut phi, 1e-12, 200).unwrap();
            let shift = mean(&truth);
            let err = phi.iter().zip(&truth).fold(0.0f64, |m, (x, t)| m.max((x - (t - shift)).abs()));
            eprintln!("manufactured 15x60x15, {preconditioner:?}: {report:?}, max error {err:.2e}");
            assert!(err <= 1e-9 * max_abs(&truth), "max error {err}");
        }
    }

    fn sci(v: &[f64]) -> String {
        v.iter().map(|x| format!("{x:.3e}")).collect::<Vec<_>>().join(", ")
    }

    /// Order of accuracy from max errors on grids refined by 2.
    fn orders(errors: &[f64]) -> Vec<f64> {
        errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect()
    }

    #[test]
    fn discrete_operator_is_second_order() {
        let errors: Vec<f64> = [12, 24, 48]
            .into_iter()
            .map(|m| {
                let Manufactured { g, faces: [cx, cy, cz], phi, f } = manufactured(m);
                let mut lphi = vec![0.0; g.len()];
                apply_operator(&g, &cx, &cy, &cz, &phi, &mut lphi);
                lphi.iter().zip(&f).fold(0.0f64, |e, (a, b)| e.max((a - b).abs()))
            })
            .collect();
        let p = orders(&errors);
        eprintln!("operator truncation errors {}, orders {p:.3?}", sci(&errors));
        assert!(p.iter().all(|&p| p > 1.9), "orders {p:?}");
    }

    #[test]
    fn discrete_solution_is_second_order() {
        let errors: Vec<f64> = [8, 16, 32]
            .into_iter()
            .map(|m| {
                let Manufactured { g, faces: [cx, cy, cz], phi: truth, f } = manufactured(m);
                let mut solver = PoissonSolver::new(g).unwrap();
                let mut phi = vec![0.0; g.len()];
                let report = solver.solve(&cx, &cy, &cz, &f, &mut phi, 1e-12, 300).unwrap();
                assert!(report.rhs_mean.abs() < 1e-10, "{report:?}");
                let shift = mean(&truth);
                phi.iter().zip(&truth).fold(0.0f64, |e, (x, t)| e.max((x - (t - shift)).abs()))
            })
            .collect();
        let p = orders(&errors);
        eprintln!("solution errors {}, orders {p:.3?}", sci(&errors));
        assert!(p.iter().all(|&p| p > 1.9), "orders {p:?}");
    }

    fn solve_timed(
        solver: &mut PoissonSolver,
        faces: &[Vec<f64>; 3],
        rhs: &[f64],
        tol: f64,
        max_iter: usize,
    ) -> (Result<SolveReport, SolveError>, f64, Vec<f64>) {
        let mut phi = vec![0.0; rhs.len()];
        let t = Instant::now();
        let result = solver.solve(&faces[0], &faces[1], &faces[2], rhs, &mut phi, tol, max_iter);
        (result, t.elapsed().as_secs_f64() * 1e3, phi)
    }

    /// physics.md §7.3: contrasts 5 and 75 must converge; the iteration counts are printed.
    #[test]
    fn coefficient_contrast_5_and_75_converge() {
        let g = grid(15, 60, 15, 2.76e-4);
        let n = g.len();
        let mut rng = Rng(11);
        let rhs = rng.uniform(n, -1.0, 1.0);
        for contrast in [5.0, 75.0] {
            let fields = [
                ("independent faces", random_faces(n, contrast, 1e-6, &mut rng)),
                ("noisy cells", noisy_cell_faces(&g, contrast, 1e-6, &mut rng)),
                ("clusters", cluster_faces(&g, contrast, 1e-6, 3)),
            ];
            for (name, faces) in &fields {
                for preconditioner in [Preconditioner::MeanFft, Preconditioner::ScaledFft] {
                    let mut solver = PoissonSolver::with_preconditioner(g, preconditioner).unwrap();
                    let (result, ms, _) = solve_timed(&mut solver, faces, &rhs, 1e-10, 1000);
                    let report = result.unwrap();
                    eprintln!(
                        "15x60x15 contrast {contrast} ({name}, actual {:.1}), {preconditioner:?}: {} iterations, \
                         residual {:.2e}, {ms:.0} ms",
                        contrast_of(faces),
                        report.iterations,
                        report.relative_residual
                    );
                    assert!(report.relative_residual <= 1e-10);
                }
            }
        }
    }

    #[test]
    fn too_few_iterations_is_an_error_not_a_result() {
        let g = grid(15, 60, 15, 1e-3);
        let n = g.len();
        let faces = cluster_faces(&g, 75.0, 1.0, 5);
        let rhs = Rng(2).uniform(n, -1.0, 1.0);
        let mut solver = PoissonSolver::new(g).unwrap();
        let (result, _, phi) = solve_timed(&mut solver, &faces, &rhs, 1e-10, 1);
        match result {
            Err(SolveError::NotConverged { iterations, relative_residual, tol_rel, .. }) => {
                assert_eq!(iterations, 1);
                assert!(relative_residual.is_finite() && relative_residual > tol_rel);
                let message = result.unwrap_err().to_string();
                assert!(message.contains("did not converge") && message.contains("after 1 iterations"), "{message}");
            }
            other => panic!("expected NotConverged, got {other:?}"),
        }
        assert!(phi.iter().all(|x| x.is_finite()));
        // max_iter = 0 with a non-trivial rhs also fails.
        let (result, _, _) = solve_timed(&mut solver, &faces, &rhs, 1e-10, 0);
        assert!(matches!(result, Err(SolveError::NotConverged { iterations: 0, .. })), "{result:?}");
        // An unreachable tolerance fails too, after max_iter.
        let (result, _, phi) = solve_timed(&mut solver, &faces, &rhs, 1e-300, 400);
        assert!(matches!(result, Err(SolveError::NotConverged { iterations: 1..=400, .. })), "{result:?}");
        assert!(phi.iter().all(|x| x.is_finite()));
    }

    #[test]
    fn bad_inputs_are_rejected_with_clear_messages() {
        assert!(PeriodicGrid::new(0, 4, 4, 1.0).is_err());
        assert!(PeriodicGrid::new(4, 4, 4, 0.0).is_err());
        assert!(PeriodicGrid::new(4, 4, 4, f64::NAN).is_err());
        let bad = PeriodicGrid { nx: 3, ny: 0, nz: 3, dx: 1.0 };
        let message = PoissonSolver::new(bad).unwrap_err().to_string();
        assert!(message.contains("invalid grid 3x0x3"), "{message}");

        let g = grid(3, 4, 5, 0.5);
        let n = g.len();
        let mut solver = PoissonSolver::new(g).unwrap();
        let ones = vec![1.0; n];
        let rhs: Vec<f64> = (0..n).map(|c| c as f64).collect();
        let mut phi = vec![0.5; n];
        let mut expect = |cx: &[f64], cy: &[f64], cz: &[f64], rhs: &[f64], phi: &mut [f64], tol: f64, want: &str| {
            let before = phi.to_vec();
            let err = solver.solve(cx, cy, cz, rhs, phi, tol, 100).unwrap_err();
            let message = err.to_string();
            assert!(message.contains(want), "'{message}' should mention '{want}'");
            assert!(before.iter().zip(phi.iter()).all(|(a, b)| a.to_bits() == b.to_bits()), "phi was changed");
        };
        let mut negative = ones.clone();
        negative[g.index(1, 2, 3)] = -0.5;
        expect(&ones, &negative, &ones, &rhs, &mut phi, 1e-8, "cy[43] (cell i=1, j=2, k=3) is -5e-1, must be > 0");
        let mut zero = ones.clone();
        zero[7] = 0.0;
        expect(&zero, &ones, &ones, &rhs, &mut phi, 1e-8, "cx[7]");
        let mut nan = ones.clone();
        nan[2] = f64::NAN;
        expect(&ones, &ones, &nan, &rhs, &mut phi, 1e-8, "cz[2] (cell i=2, j=0, k=0) is NaN, not finite");
        let mut inf_rhs = rhs.clone();
        inf_rhs[5] = f64::INFINITY;
        expect(&ones, &ones, &ones, &inf_rhs, &mut phi, 1e-8, "rhs[5]");
        expect(&ones, &ones, &ones, &rhs[1..], &mut phi, 1e-8, "rhs has 59 values but the grid has 60 cells");
        expect(&ones, &ones, &ones, &rhs, &mut phi, 0.0, "tolerance");
        expect(&ones, &ones, &ones, &rhs, &mut phi, f64::NAN, "tolerance");
        let mut bad_guess = vec![0.0; n];
        bad_guess[0] = f64::NAN;
        expect(&ones, &ones, &ones, &rhs, &mut bad_guess, 1e-8, "phi (initial guess)[0]");
        // Overflow inside the iteration is caught rather than returned as a solution.
        let huge = vec![1e300; n];
        let mut big_rhs = rhs.clone();
        big_rhs[0] = 1e300;
        let mut phi = vec![0.0; n];
        let err = solver.solve(&huge, &huge, &huge, &big_rhs, &mut phi, 1e-8, 100).unwrap_err();
        assert!(matches!(err, SolveError::Breakdown { .. }), "{err}");
        assert!(phi.iter().all(|&x| x == 0.0));
    }

    #[test]
    fn zero_rhs_and_warm_start() {
        let g = grid(6, 8, 5, 1.0);
        let n = g.len();
        let mut rng = Rng(4);
        let [cx, cy, cz] = random_faces(n, 10.0, 1.0, &mut rng);
        let mut solver = PoissonSolver::new(g).unwrap();
        // A constant rhs is all mean: the solution is zero.
        let mut phi = rng.uniform(n, -1.0, 1.0);
        let report = solver.solve(&cx, &cy, &cz, &vec![2.5; n], &mut phi, 1e-10, 10).unwrap();
        assert_eq!((report.iterations, report.relative_residual, report.rhs_mean), (0, 0.0, 2.5));
        assert!(phi.iter().all(|&x| x == 0.0));
        // Warm start from a solution shifted by a constant: no iterations needed.
        let rhs = rng.uniform(n, -1.0, 1.0);
        let cold = solver.solve(&cx, &cy, &cz, &rhs, &mut phi, 1e-11, 200).unwrap();
        let mut warm_phi: Vec<f64> = phi.iter().map(|x| x + 3.0).collect();
        let warm = solver.solve(&cx, &cy, &cz, &rhs, &mut warm_phi, 1e-10, 200).unwrap();
        assert!(cold.iterations > 5 && warm.iterations == 0, "cold {cold:?}, warm {warm:?}");
        assert!(phi.iter().zip(&warm_phi).all(|(a, b)| (a - b).abs() < 1e-12));
    }

    #[test]
    fn results_are_bitwise_reproducible() {
        let g = grid(15, 60, 15, 2.76e-4);
        let n = g.len();
        let faces = cluster_faces(&g, 20.0, 1e-6, 9);
        let rhs = Rng(8).uniform(n, -1.0, 1.0);
        for preconditioner in [Preconditioner::MeanFft, Preconditioner::ScaledFft] {
            let mut first = PoissonSolver::with_preconditioner(g, preconditioner).unwrap();
            let (a, _, phi_a) = solve_timed(&mut first, &faces, &rhs, 1e-10, 500);
            let (b, _, phi_b) = solve_timed(&mut first, &faces, &rhs, 1e-10, 500);
            let mut second = PoissonSolver::with_preconditioner(g, preconditioner).unwrap();
            let (c, _, phi_c) = solve_timed(&mut second, &faces, &rhs, 1e-10, 500);
            let (a, b, c) = (a.unwrap(), b.unwrap(), c.unwrap());
            assert_eq!(a.iterations, b.iterations);
            assert_eq!(a.iterations, c.iterations);
            assert_eq!(a.relative_residual.to_bits(), c.relative_residual.to_bits());
            assert!(phi_a.iter().zip(&phi_b).all(|(x, y)| x.to_bits() == y.to_bits()));
            assert!(phi_a.iter().zip(&phi_c).all(|(x, y)| x.to_bits() == y.to_bits()));
        }
    }

    /// Timings at the production grids (slow: `cargo test --release -p riser-kernels
    /// poisson_timings -- --ignored --nocapture`).
    #[test]
    #[ignore]
    fn poisson_timings() {
        for (nx, ny, nz) in [(30, 120, 30), (55, 220, 55)] {
            let g = grid(nx, ny, nz, 2.76e-4);
            let n = g.len();
            let rhs = Rng(1).uniform(n, -1.0, 1.0);
            let t = Instant::now();
            let mut solver = PoissonSolver::new(g).unwrap();
            eprintln!("{nx}x{ny}x{nz}: set-up {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
            let cases = [
                ("constant", [vec![1e-6; n], vec![1e-6; n], vec![1e-6; n]]),
                ("clusters contrast 5", cluster_faces(&g, 5.0, 1e-6, 3)),
                ("clusters contrast 75", cluster_faces(&g, 75.0, 1e-6, 3)),
                ("noisy cells contrast 5", noisy_cell_faces(&g, 5.0, 1e-6, &mut Rng(5))),
                ("noisy cells contrast 75", noisy_cell_faces(&g, 75.0, 1e-6, &mut Rng(6))),
                ("independent faces contrast 5", random_faces(n, 5.0, 1e-6, &mut Rng(5))),
                ("independent faces contrast 75", random_faces(n, 75.0, 1e-6, &mut Rng(6))),
            ];
            for (name, faces) in &cases {
                for preconditioner in [Preconditioner::MeanFft, Preconditioner::ScaledFft] {
                    solver.set_preconditioner(preconditioner);
                    let (result, ms, _) = solve_timed(&mut solver, faces, &rhs, 1e-10, 2000);
                    let report = result.unwrap();
                    eprintln!(
                        "  {name}, {preconditioner:?}: {} iterations, residual {:.2e}, {ms:.0} ms ({:.1} ms/iteration)",
                        report.iterations,
                        report.relative_residual,
                        ms / report.iterations.max(1) as f64
                    );
                }
            }
            // Cost of the pieces.
            let reps = 20;
            let t = Instant::now();
            for _ in 0..reps {
                apply_operator(&g, &cases[1].1[0], &cases[1].1[1], &cases[1].1[2], &rhs, &mut solver.q);
            }
            let op = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
            solver.r.copy_from_slice(&rhs);
            solver.set_preconditioner(Preconditioner::MeanFft);
            let t = Instant::now();
            for _ in 0..reps {
                solver.apply_preconditioner(1.0);
            }
            let pc = t.elapsed().as_secs_f64() * 1e3 / reps as f64;
            eprintln!("  operator {op:.2} ms, FFT preconditioner {pc:.2} ms");
        }
    }
}
