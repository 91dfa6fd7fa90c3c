//! The gas momentum step on the periodic MAC grid (physics.md §7.1-7.2): MFiX Model A,
//! incompressible gas of constant viscosity, in conservative form so that the grid's
//! total momentum changes only by the drag exchange and the external forces.
//!
//! ρ (ε^n u^{n+1} - ε^{n-1} u^n)/Δt + ∇·(ρ ε u u)^n = -ε^n ∇p'^{n+1} + ε^n G ŷ + ∇·τ^n + ε^n ρ g - K u^{n+1} + M
//!
//! - ε^{n-1}, ε^n: gas fractions from the particles at the previous and this step
//!   (lagged one step, as MFiX); continuity ∇·(ε^n u^{n+1}) = -(ε^n - ε^{n-1})/Δt.
//! - Convection: face fluxes with a second-order upwind (linear upwind) transported
//!   velocity, explicit. Viscous stress τ = μ(∇u + ∇uᵀ) - (2/3)μ(∇·u)I without ε
//!   (MFiX default), explicit: μ∇²u + (μ/3)∇(∇·u).
//! - Drag implicit in the gas velocity (K on the diagonal, M on the right).
//!
//! Two projections ([`Projection`]):
//! - [`Projection::Exact`], physics.md §7.2 as written: the consistent coefficient
//!   C_f = ε_f / a_f, a_f = ε_f ρ/Δt + K_f, solved by PCG, then the mean gradient G chosen
//!   so that ⟨ε v⟩ = U exactly with a second pressure solve (step 3).
//! - [`Projection::Split`] (the default), a deviation from §7.2 for speed: the predictor
//!   is the same (drag implicit, so u* is the drag-relaxed velocity), but the pressure
//!   increment φ and the gradient increment ΔG then act on the gas alone, as if the
//!   particles' share of them arrived one step later: ε_f ρ (u^{n+1} - u*)/Δt = -∇φ + ΔG ŷ.
//!   The projection coefficient is then the constant Δt/ρ, so φ is one FFT solve with no
//!   iterations, continuity is exact to round-off, and ΔG has the closed form
//!   (U - ⟨ε v*⟩) ρ/Δt (a uniform gradient creates no divergence at constant
//!   coefficient). The momentum ledger stays exact because the particles are handed the
//!   counterpart of what the gas felt ([`Flow::coupling`]): drag against u*, and the
//!   pressure p'^n and gradient G^n from before the increment. A steady state (φ = 0,
//!   u* = u^{n+1}) is the exact projection's. Where the drag dominates (K Δt ≫ ε ρ, the
//!   dense clusters) the increment a step applies is a fraction ε/(1 + KΔt/(ερ)) of the
//!   consistent one, so there the pressure relaxes over about (1 + KΔt/(ερ))/ε steps,
//!   ≈ 16 at ε_s = 0.5, K = 3.5e5, Δt = 1e-5 s (physics.md §7.2's "pressure lags").
//!
//! Layout: cell c = (k ny + j) nx + i; `vel[a][c]` is velocity component a on the face
//! between cell c and its +a neighbour; scalars at cell centres. Every pass streams the
//! grid row by row (x lines as slices; the x neighbours from a row copy with periodic
//! ghosts) over fixed blocks of z-planes, in parallel; the sums are per-row partials
//! folded by a fixed tree, so the results are the same bits for any thread count.

use std::time::{Duration, Instant};

use super::blocks::{for_block_range, halo_runs, pairwise_sum, pairwise_sum_of, parts, Alone, Blocks, Runs, Spread};
use super::grid::{wrap, PeriodicGrid};
use super::poisson::{PoissonSolver, SolveError, SolveReport};

/// How the pressure projection is done (see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Projection {
    /// Drag on the predicted velocity, the pressure and gradient increments on the gas
    /// alone: one FFT solve, continuity and the flux exact, no iterations.
    #[default]
    Split,
    /// physics.md §7.2: the consistent coefficient ε_f/(ε_f ρ/Δt + K_f), PCG, and a
    /// second solve for the flux constraint.
    Exact,
}

impl Projection {
    /// All projections, in the order of [`Projection::name`]'s list.
    pub const ALL: [Self; 2] = [Self::Split, Self::Exact];

    /// The name in scene files.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Split => "split",
            Self::Exact => "exact",
        }
    }

    /// The projection of a scene-file name.
    #[must_use]
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.name() == name)
    }
}

/// Gas properties and the flow target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasParameters {
    /// Density ρ_g [kg/m³].
    pub density: f64,
    /// Dynamic viscosity μ_g [Pa s].
    pub viscosity: f64,
    /// Gravity [m/s²].
    pub gravity: [f64; 3],
    /// Superficial velocity U held in +y [m/s], or `None` for no flux control (G fixed).
    pub superficial_velocity: Option<f64>,
    /// Relative residual of the pressure solves (exact projection).
    pub tolerance: f64,
    /// Iteration limit of the pressure solves (exact projection).
    pub max_iterations: usize,
    /// The projection.
    pub projection: Projection,
}

/// The gas state that evolves (everything a checkpoint needs).
#[derive(Clone, Debug, PartialEq)]
pub struct GasState {
    /// Face velocities [m/s], `vel[a][c]` on the +a face of cell c.
    pub vel: [Vec<f64>; 3],
    /// Periodic pressure p' at cell centres [Pa].
    pub pressure: Vec<f64>,
    /// Gas fraction the current velocities belong to (ε^{n-1} of the next step).
    pub eps: Vec<f64>,
    /// Mean pressure gradient G [Pa/m]: total pressure p = p' - G y.
    pub mean_gradient: f64,
}

impl GasState {
    /// Uniform flow: ε = `eps` everywhere, interstitial velocity `velocity`, p' = 0.
    #[must_use]
    pub fn uniform(grid: &PeriodicGrid, eps: f64, velocity: [f64; 3], mean_gradient: f64) -> Self {
        let n = grid.nx * grid.ny * grid.nz;
        Self { vel: velocity.map(|v| vec![v; n]), pressure: vec![0.0; n], eps: vec![eps; n], mean_gradient }
    }
}

/// Cell-centre coupling fields deposited from the particles for one fluid step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Exchange {
    /// New gas fraction ε^n, in (0, 1].
    pub eps: Vec<f64>,
    /// Drag coefficient per volume K ≥ 0 [kg/(m³ s)] (a negative K feeds the gas energy).
    pub drag: Vec<f64>,
    /// Drag-weighted particle velocity per volume M [kg/(m² s²)], per component.
    pub drag_velocity: [Vec<f64>; 3],
}

impl Exchange {
    /// No particles: ε = 1, no drag.
    #[must_use]
    pub fn empty(cells: usize) -> Self {
        Self {
            eps: vec![1.0; cells],
            drag: vec![0.0; cells],
            drag_velocity: [vec![0.0; cells], vec![0.0; cells], vec![0.0; cells]],
        }
    }
}

/// Wall time of the stages of one fluid step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct FlowTimers {
    /// Divergence of u^n and the momentum predictor (with the exact projection's
    /// coefficients).
    pub predictor: Duration,
    /// Right-hand side and the pressure solve (FFT, or PCG for the exact projection).
    pub pressure: Duration,
    /// Velocity and pressure correction (with the split projection's closed-form flux
    /// control).
    pub correction: Duration,
    /// The exact projection's flux-constraint solve and correction (zero for the split).
    pub flux: Duration,
    /// The gas fraction handed on, and on a checked step the continuity residual, CFL
    /// and measured flux.
    pub diagnostics: Duration,
}

impl std::ops::AddAssign for FlowTimers {
    fn add_assign(&mut self, other: Self) {
        self.predictor += other.predictor;
        self.pressure += other.pressure;
        self.correction += other.correction;
        self.flux += other.flux;
        self.diagnostics += other.diagnostics;
    }
}

impl FlowTimers {
    /// All stages.
    #[must_use]
    pub fn total(&self) -> Duration {
        self.predictor + self.pressure + self.correction + self.flux + self.diagnostics
    }
}

/// What one fluid step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowReport {
    /// The projection used.
    pub projection: Projection,
    /// The pressure solve: PCG's iterations and residual, or for the split projection 0
    /// iterations and, on a checked step, the residual ‖∇·(ε u) + ∂ε/∂t‖₂ / ‖rhs‖₂
    /// measured after the step (NaN on an unchecked one).
    pub pressure: SolveReport,
    /// The exact projection's flux-constraint solve, when the superficial velocity is held.
    pub flux: Option<SolveReport>,
    /// The gas's health after the step, when the step was asked to check it.
    pub check: Option<FlowCheck>,
    /// Gas momentum Σ_faces ρ ε_f u_f V after the step [kg m/s], when the step summed it
    /// on the way (the split projection's correction does), as [`Flow::momentum`] does
    /// but with per-row partials folded by the fixed tree.
    pub momentum: Option<[f64; 3]>,
    /// Stage wall times.
    pub timers: FlowTimers,
}

/// Fluid steps between health checks a driver should ask for ([`Flow::step`]'s `check`):
/// a check is a pass as long as the correction's, and it only measures.
pub const CHECK_INTERVAL: u64 = 50;

/// The gas's health after a step: a full pass over the grid, so a driver asks for it
/// every [`CHECK_INTERVAL`] steps rather than every one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowCheck {
    /// ⟨ε v⟩ over the y-faces [m/s] (U when it is held).
    pub superficial_velocity: f64,
    /// Largest face |velocity| [m/s].
    pub fastest: f64,
    /// Largest |velocity| Δt / Δ, the convective Courant number.
    pub cfl: f64,
    /// max |∇·(ε u) + ∂ε/∂t| Δt (dimensionless).
    pub continuity_error: f64,
}

/// The fields the particles are coupled to after a step: the momentum ledger balances
/// when they feel drag against `velocity` and the pressure forces of `pressure` and
/// `mean_gradient`.
#[derive(Clone, Copy, Debug)]
pub struct HeldFields<'a> {
    /// Face velocities the gas drag acted on [m/s].
    pub velocity: &'a [Vec<f64>; 3],
    /// Periodic pressure p' [Pa].
    pub pressure: &'a [f64],
    /// Mean gradient G [Pa/m].
    pub mean_gradient: f64,
}

/// The z-planes a process reads of the gas velocity on each side of its own: the
/// predictor's convection reaches two planes up and down.
const HALO: usize = 2;
/// ... and of every other field: one (face means, differences and cell velocities).
const NEAR_HALO: usize = 1;

/// Ghosted row copies (`nx + 3` values, value at i in slot i + 1) of a block's scratch.
const EPS: usize = 0; // ε^{n-1} on row (j, k)
const EPS_Y: usize = 1; // ε^{n-1} on row (j + 1, k)
const EPS_Z: usize = 2; // ε^{n-1} on row (j, k + 1)
const VEL: usize = 3; // u, v, w on row (j, k): 3, 4, 5
const NEW: usize = 6; // ε^n
const DRAG: usize = 7; // K
const DRAG_X: usize = 8; // M_x
const PRESSURE: usize = 9; // p'^n (or φ in the corrections)
const DIVERGENCE: usize = 10; // ∇·u^n
const GHOSTS: usize = 11;

/// One block's scratch.
struct Scratch {
    ghost: [Vec<f64>; GHOSTS],
    /// One row of fluxes.
    flux: Vec<f64>,
    /// One row of the convective term.
    convection: Vec<f64>,
    /// F_ay on the row below, per component a.
    below_y: [Vec<f64>; 3],
    /// F_az on the plane below, per component a.
    below_z: [Vec<f64>; 3],
}

impl Scratch {
    fn new(g: &PeriodicGrid) -> Self {
        let row = || vec![0.0; g.nx];
        Self {
            ghost: std::array::from_fn(|_| vec![0.0; g.nx + 3]),
            flux: row(),
            convection: row(),
            below_y: [row(), row(), row()],
            below_z: std::array::from_fn(|_| vec![0.0; g.nx * g.ny]),
        }
    }
}

/// Copies `src` (one row) into `dst` with periodic ghosts: dst[1 + i] = src[i] for
/// i ∈ [-1, nx + 1].
#[inline]
fn ghost(dst: &mut [f64], src: &[f64]) {
    let n = src.len();
    dst[0] = src[n - 1];
    dst[1..=n].copy_from_slice(src);
    dst[n + 1] = src[0];
    dst[n + 2] = src[1 % n];
}

/// The ghosted row seen shifted by `d` ∈ [-1, 2]: element i is the value at i + d.
#[inline(always)]
fn shifted(ghosted: &[f64], d: isize, n: usize) -> &[f64] {
    let start = (1 + d) as usize;
    &ghosted[start..start + n]
}

/// Linear upwind value transported across a face with mass flux `mass`, from the
/// upstream pair (`up`, `up_up`) or the downstream pair.
#[inline(always)]
fn upwind(mass: f64, up: f64, up_up: f64, down: f64, down_down: f64) -> f64 {
    // Both sides computed, then one taken by a bit mask (exactly the chosen value), so
    // the row loops vectorise: a branch or a select on a comparison keeps them scalar.
    let (from_up, from_down) = (1.5 * up - 0.5 * up_up, 1.5 * down - 0.5 * down_down);
    let take_up = u64::from(mass >= 0.0).wrapping_neg();
    f64::from_bits((from_up.to_bits() & take_up) | (from_down.to_bits() & !take_up))
}

/// Flux of a-momentum along a at the cell centre between faces c and c + e_a:
/// ρ ε (u_c + u_{c+a})/2 times the upwinded u. `eps` is ε at that centre; `u` the a
/// velocity at c, c - a, c + a, c + 2a.
#[inline(always)]
fn centre_flux(out: &mut [f64], rho: f64, eps: &[f64], u: [&[f64]; 4]) {
    let n = out.len();
    let (eps, [u0, um, up, upp]) = (&eps[..n], u.map(|s| &s[..n]));
    for i in 0..n {
        let mass = rho * eps[i] * 0.5 * (u0[i] + up[i]);
        out[i] = mass * upwind(mass, u0[i], um[i], up[i], upp[i]);
    }
}

/// Flux of a-momentum along b ≠ a at the edge between faces (c, a) and (c + e_b, a):
/// ρ ε_edge v_b times the upwinded u. `eps` at c, c + a, c + b, c + a + b; `vb` the b
/// velocity at c and c + a; `u` the a velocity at c, c - b, c + b, c + 2b.
#[inline(always)]
fn edge_flux(out: &mut [f64], rho: f64, eps: [&[f64]; 4], vb: [&[f64]; 2], u: [&[f64]; 4]) {
    let n = out.len();
    let ([e0, ea, eb, eab], [v0, va], [u0, um, up, upp]) =
        (eps.map(|s| &s[..n]), vb.map(|s| &s[..n]), u.map(|s| &s[..n]));
    for i in 0..n {
        let eps = 0.25 * (e0[i] + ea[i] + eb[i] + eab[i]);
        let mass = rho * eps * (0.5 * (v0[i] + va[i]));
        out[i] = mass * upwind(mass, u0[i], um[i], up[i], upp[i]);
    }
}

/// The inputs of the predictor, read by every block.
struct Inputs<'a> {
    g: PeriodicGrid,
    vel: &'a [Vec<f64>; 3],
    eps_old: &'a [f64],
    eps_new: &'a [f64],
    drag: &'a [f64],
    drag_velocity: &'a [Vec<f64>; 3],
    pressure: &'a [f64],
    divergence: &'a [f64],
    rho: f64,
    mu: f64,
    dt: f64,
    gravity: [f64; 3],
    mean_gradient: f64,
}

/// The rows around row (j, k): where rows (j + dj, k + dk) start, dj, dk ∈ [-1, 2]
/// (periodic), computed once per row.
#[derive(Clone, Copy, Debug)]
struct Around {
    nx: usize,
    ny: usize,
    ys: [usize; 4],
    zs: [usize; 4],
}

impl Around {
    fn new(g: &PeriodicGrid, j: usize, k: usize) -> Self {
        let (ys, zs) = ([-1, 0, 1, 2].map(|d| wrap(j, d, g.ny)), [-1, 0, 1, 2].map(|d| wrap(k, d, g.nz)));
        Self { nx: g.nx, ny: g.ny, ys, zs }
    }

    /// Row (j + dj, k + dk) of a cell field.
    #[inline(always)]
    fn row<'b>(&self, f: &'b [f64], dj: isize, dk: isize) -> &'b [f64] {
        let start = (self.zs[(dk + 1) as usize] * self.ny + self.ys[(dj + 1) as usize]) * self.nx;
        &f[start..start + self.nx]
    }
}

impl<'a> Inputs<'a> {
    /// Ghost rows the fluxes of row (j, k) read.
    fn fill_flux_ghosts(&self, ghosts: &mut [Vec<f64>; GHOSTS], at: &Around) {
        ghost(&mut ghosts[EPS], at.row(self.eps_old, 0, 0));
        ghost(&mut ghosts[EPS_Y], at.row(self.eps_old, 1, 0));
        ghost(&mut ghosts[EPS_Z], at.row(self.eps_old, 0, 1));
        for a in 0..3 {
            ghost(&mut ghosts[VEL + a], at.row(&self.vel[a], 0, 0));
        }
    }

    /// Ghost rows the predictor of row (j, k) reads besides the fluxes'.
    fn fill_predictor_ghosts(&self, ghosts: &mut [Vec<f64>; GHOSTS], at: &Around) {
        ghost(&mut ghosts[NEW], at.row(self.eps_new, 0, 0));
        ghost(&mut ghosts[DRAG], at.row(self.drag, 0, 0));
        ghost(&mut ghosts[DRAG_X], at.row(&self.drag_velocity[0], 0, 0));
        ghost(&mut ghosts[PRESSURE], at.row(self.pressure, 0, 0));
        ghost(&mut ghosts[DIVERGENCE], at.row(self.divergence, 0, 0));
    }

    /// F_ab on row (j, k): the flux of a-momentum out of the control volume of face
    /// (c, a) through its +b side (its -b side is F_ab at c - e_b). Reads the flux ghosts
    /// of row (j, k).
    #[inline(always)]
    fn flux<'b>(&'b self, ghosts: &'b [Vec<f64>; GHOSTS], a: usize, b: usize, at: &Around, out: &mut [f64]) {
        let g = &self.g;
        let n = g.nx;
        let x = |slot: usize, d: isize| shifted(&ghosts[slot], d, n);
        let r = |f: &'b [f64], dj: isize, dk: isize| -> &'b [f64] { at.row(f, dj, dk) };
        let (e, [u, v, w]) = (self.eps_old, [&self.vel[0][..], &self.vel[1][..], &self.vel[2][..]]);
        let rho = self.rho;
        let (gu, gv, gw) = (VEL, VEL + 1, VEL + 2);
        match (a, b) {
            (0, 0) => centre_flux(out, rho, x(EPS, 1), [x(gu, 0), x(gu, -1), x(gu, 1), x(gu, 2)]),
            (1, 1) => centre_flux(out, rho, r(e, 1, 0), [r(v, 0, 0), r(v, -1, 0), r(v, 1, 0), r(v, 2, 0)]),
            (2, 2) => centre_flux(out, rho, r(e, 0, 1), [r(w, 0, 0), r(w, 0, -1), r(w, 0, 1), r(w, 0, 2)]),
            (0, 1) => edge_flux(
                out,
                rho,
                [x(EPS, 0), x(EPS, 1), x(EPS_Y, 0), x(EPS_Y, 1)],
                [x(gv, 0), x(gv, 1)],
                [r(u, 0, 0), r(u, -1, 0), r(u, 1, 0), r(u, 2, 0)],
            ),
            (0, 2) => edge_flux(
                out,
                rho,
                [x(EPS, 0), x(EPS, 1), x(EPS_Z, 0), x(EPS_Z, 1)],
                [x(gw, 0), x(gw, 1)],
                [r(u, 0, 0), r(u, 0, -1), r(u, 0, 1), r(u, 0, 2)],
            ),
            (1, 0) => edge_flux(
                out,
                rho,
                [x(EPS, 0), x(EPS_Y, 0), x(EPS, 1), x(EPS_Y, 1)],
                [r(u, 0, 0), r(u, 1, 0)],
                [x(gv, 0), x(gv, -1), x(gv, 1), x(gv, 2)],
            ),
            (1, 2) => edge_flux(
                out,
                rho,
                [r(e, 0, 0), r(e, 1, 0), r(e, 0, 1), r(e, 1, 1)],
                [r(w, 0, 0), r(w, 1, 0)],
                [r(v, 0, 0), r(v, 0, -1), r(v, 0, 1), r(v, 0, 2)],
            ),
            (2, 0) => edge_flux(
                out,
                rho,
                [x(EPS, 0), x(EPS_Z, 0), x(EPS, 1), x(EPS_Z, 1)],
                [r(u, 0, 0), r(u, 0, 1)],
                [x(gw, 0), x(gw, -1), x(gw, 1), x(gw, 2)],
            ),
            (2, 1) => edge_flux(
                out,
                rho,
                [r(e, 0, 0), r(e, 0, 1), r(e, 1, 0), r(e, 1, 1)],
                [r(v, 0, 0), r(v, 0, 1)],
                [r(w, 0, 0), r(w, -1, 0), r(w, 1, 0), r(w, 2, 0)],
            ),
            _ => unreachable!("axes are 0, 1, 2"),
        }
    }

    /// u* on row (j, k) of component a, from the row's convective term; reads all the
    /// ghosts of row (j, k).
    #[inline(always)]
    fn predict<'b>(
        &'b self,
        ghosts: &'b [Vec<f64>; GHOSTS],
        convection: &[f64],
        a: usize,
        at: &Around,
        out: &mut [f64],
    ) {
        let g = &self.g;
        let n = g.nx;
        let x = |slot: usize, d: isize| shifted(&ghosts[slot], d, n);
        let here = |f: &'b [f64]| -> &'b [f64] { at.row(f, 0, 0) };
        // The field at c + e_a: from the ghost row along x, the next row or plane otherwise.
        let next = |f: &'b [f64], slot: usize| -> &'b [f64] {
            match a {
                0 => shifted(&ghosts[slot], 1, n),
                1 => at.row(f, 1, 0),
                _ => at.row(f, 0, 1),
            }
        };
        let u = &self.vel[a][..];
        let u0 = x(VEL + a, 0);
        let (uxm, uxp) = (x(VEL + a, -1), x(VEL + a, 1));
        let (uym, uyp) = (at.row(u, -1, 0), at.row(u, 1, 0));
        let (uzm, uzp) = (at.row(u, 0, -1), at.row(u, 0, 1));
        let eps_old_next = match a {
            0 => x(EPS, 1),
            1 => x(EPS_Y, 0),
            _ => x(EPS_Z, 0),
        };
        let (eo, eo_a) = (here(self.eps_old), eps_old_next);
        let (en, en_a) = (here(self.eps_new), next(self.eps_new, NEW));
        let (kd, kd_a) = (here(self.drag), next(self.drag, DRAG));
        let m = &self.drag_velocity[a][..];
        let (md, md_a) = (here(m), next(m, DRAG_X));
        let (p, p_a) = (here(self.pressure), next(self.pressure, PRESSURE));
        let (dv, dv_a) = (here(self.divergence), next(self.divergence, DIVERGENCE));
        let (rho, mu) = (self.rho, self.mu);
        let (inv_h, rho_dt) = (1.0 / g.dx, rho / self.dt);
        let (inv_h2, mu_3) = (inv_h * inv_h, mu / 3.0);
        let weight = rho * self.gravity[a] + if a == 1 { self.mean_gradient } else { 0.0 };
        let out = &mut out[..n];
        let conv = &convection[..n];
        // Cut to the row length so the loop has no bounds checks and vectorises.
        let [u0, uxm, uxp, uym, uyp, uzm, uzp] = [u0, uxm, uxp, uym, uyp, uzm, uzp].map(|s| &s[..n]);
        let [eo, eo_a, en, en_a, kd, kd_a, md, md_a] = [eo, eo_a, en, en_a, kd, kd_a, md, md_a].map(|s| &s[..n]);
        let [p, p_a, dv, dv_a] = [p, p_a, dv, dv_a].map(|s| &s[..n]);
        // Two simple loops (the explicit terms, then body forces and the implicit divide)
        // vectorise where one long one does not.
        for i in 0..n {
            let laplacian = (uxp[i] + uxm[i]) + (uyp[i] + uym[i]) + (uzp[i] + uzm[i]) - 6.0 * u0[i];
            let viscous = mu * laplacian * inv_h2 + mu_3 * (dv_a[i] - dv[i]) * inv_h;
            out[i] = 0.5 * (eo[i] + eo_a[i]) * rho_dt * u0[i] - conv[i] * inv_h + viscous + 0.5 * (md[i] + md_a[i]);
        }
        for i in 0..n {
            let eps_new_f = 0.5 * (en[i] + en_a[i]);
            let body = eps_new_f * (weight - (p_a[i] - p[i]) * inv_h);
            let implicit = eps_new_f * rho_dt + 0.5 * (kd[i] + kd_a[i]);
            out[i] = (out[i] + body) / implicit;
        }
    }

    /// [`Inputs::predictor_block`] compiled for AVX2 when `avx2` (the CPU has it: see
    /// [`Flow::avx2`]), else for the baseline's SSE2. The same operations in the same
    /// order either way, only wider (and no fused multiply-adds, which would round
    /// differently), so the same bits; the predictor is a fifth faster with AVX2.
    fn predictor_block_widest(&self, avx2: bool, first_plane: usize, star: [&mut [f64]; 3], s: &mut Scratch) {
        #[cfg(target_arch = "x86_64")]
        if avx2 {
            // The one unsafe call in riser: a function compiled for a CPU feature may only
            // run where the CPU has it.
            #[allow(unsafe_code)]
            // SAFETY: `avx2` is true only where `is_x86_feature_detected!("avx2")` is.
            return unsafe { self.predictor_block_avx2(first_plane, star, s) };
        }
        let _ = avx2;
        self.predictor_block(first_plane, star, s);
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn predictor_block_avx2(&self, first_plane: usize, star: [&mut [f64]; 3], s: &mut Scratch) {
        self.predictor_block(first_plane, star, s);
    }

    /// The predictor on the planes of `block`: u* into `star` (this block's chunks).
    #[inline(always)]
    fn predictor_block(&self, first_plane: usize, star: [&mut [f64]; 3], s: &mut Scratch) {
        let PeriodicGrid { nx, ny, nz, .. } = self.g;
        let planes = star[0].len() / (nx * ny);
        // z-fluxes through the top of the plane below the block.
        let below = wrap(first_plane, -1, nz);
        for j in 0..ny {
            let at = Around::new(&self.g, j, below);
            self.fill_flux_ghosts(&mut s.ghost, &at);
            for a in 0..3 {
                self.flux(&s.ghost, a, 2, &at, &mut s.below_z[a][j * nx..(j + 1) * nx]);
            }
        }
        for q in 0..planes {
            let k = first_plane + q;
            // y-fluxes through the top of the last row (the row below row 0).
            let last = Around::new(&self.g, ny - 1, k);
            self.fill_flux_ghosts(&mut s.ghost, &last);
            for a in 0..3 {
                self.flux(&s.ghost, a, 1, &last, &mut s.below_y[a]);
            }
            for j in 0..ny {
                let around = Around::new(&self.g, j, k);
                self.fill_flux_ghosts(&mut s.ghost, &around);
                self.fill_predictor_ghosts(&mut s.ghost, &around);
                let at = (q * ny + j) * nx;
                for a in 0..3 {
                    let conv = &mut s.convection;
                    self.flux(&s.ghost, a, 0, &around, &mut s.flux);
                    conv[0] = s.flux[0] - s.flux[nx - 1];
                    for i in 1..nx {
                        conv[i] = s.flux[i] - s.flux[i - 1];
                    }
                    self.flux(&s.ghost, a, 1, &around, &mut s.flux);
                    for ((c, f), below) in conv.iter_mut().zip(&s.flux).zip(s.below_y[a].iter_mut()) {
                        *c += f - *below;
                        *below = *f;
                    }
                    self.flux(&s.ghost, a, 2, &around, &mut s.flux);
                    let below_z = &mut s.below_z[a][j * nx..(j + 1) * nx];
                    for ((c, f), below) in conv.iter_mut().zip(&s.flux).zip(below_z.iter_mut()) {
                        *c += f - *below;
                        *below = *f;
                    }
                    self.predict(&s.ghost, &s.convection, a, &around, &mut star[a][at..at + nx]);
                }
            }
        }
    }
}

/// ε_f v on the +a faces of the row `at` into `out`, with ε_f the face mean of `eps`
/// (`eps_ghost` its ghosted row) and `v` the a velocity.
#[inline]
#[allow(clippy::too_many_arguments)]
fn face_flux(g: &PeriodicGrid, eps: &[f64], eps_ghost: &[f64], v: &[f64], a: usize, at: &Around, out: &mut [f64]) {
    let n = g.nx;
    let e0 = at.row(eps, 0, 0);
    let ea = match a {
        0 => shifted(eps_ghost, 1, n),
        1 => at.row(eps, 1, 0),
        _ => at.row(eps, 0, 1),
    };
    let v = at.row(v, 0, 0);
    for i in 0..n {
        out[i] = 0.5 * (e0[i] + ea[i]) * v[i];
    }
}

/// Divergence ∇·(ε_f v) of a face field on the row `at` into `out`; returns Σ of the row's
/// +y face fluxes ε_f v. Uses `flux` as scratch and the ghost slot NEW (for ε, filled
/// here).
#[allow(clippy::too_many_arguments)]
fn divergence_row(
    g: &PeriodicGrid,
    eps: &[f64],
    vel: [&[f64]; 3],
    ghosts: &mut [Vec<f64>; GHOSTS],
    flux: &mut [f64],
    at: &Around,
    out: &mut [f64],
) -> f64 {
    let n = g.nx;
    let inv_h = 1.0 / g.dx;
    ghost(&mut ghosts[NEW], at.row(eps, 0, 0));
    // Fluxes through the -y and -z faces are those of the rows below, recomputed.
    let e0 = at.row(eps, 0, 0);
    let (ey, ez) = (at.row(eps, 1, 0), at.row(eps, 0, 1));
    let (eym, ezm) = (at.row(eps, -1, 0), at.row(eps, 0, -1));
    let (v, vm) = (at.row(vel[1], 0, 0), at.row(vel[1], -1, 0));
    let (w, wm) = (at.row(vel[2], 0, 0), at.row(vel[2], 0, -1));
    face_flux(g, eps, &ghosts[NEW], vel[0], 0, at, flux);
    let (flux, out) = (&flux[..n], &mut out[..n]);
    let [e0, ey, ez, eym, ezm, v, vm, w, wm] = [e0, ey, ez, eym, ezm, v, vm, w, wm].map(|s| &s[..n]);
    let mut through_top = 0.0;
    for i in 0..n {
        let fy = 0.5 * (e0[i] + ey[i]) * v[i];
        let fy_minus = 0.5 * (eym[i] + e0[i]) * vm[i];
        let fz = 0.5 * (e0[i] + ez[i]) * w[i];
        let fz_minus = 0.5 * (ezm[i] + e0[i]) * wm[i];
        out[i] = (fy - fy_minus) + (fz - fz_minus);
        through_top += fy;
    }
    // The x fluxes last, in the order (x + (y + z)) for every cell, the first one's
    // -x face being the row's last.
    out[0] = ((flux[0] - flux[n - 1]) + out[0]) * inv_h;
    for i in 1..n {
        out[i] = ((flux[i] - flux[i - 1]) + out[i]) * inv_h;
    }
    through_top
}

/// Scratch of a fluid step, allocated once.
pub struct Flow {
    pub grid: PeriodicGrid,
    blocks: Blocks,
    solver: PoissonSolver,
    scratch: Vec<Scratch>,
    /// u*, which the split projection's drag acted on.
    star: [Vec<f64>; 3],
    /// The exact projection's C_f and ε_f C_f (allocated on its first step).
    coeff: [Vec<f64>; 3],
    op: [Vec<f64>; 3],
    rhs: Vec<f64>,
    phi: Vec<f64>,
    psi: Vec<f64>,
    divergence: Vec<f64>,
    /// p'^n and G^n, what the particles see after a split step.
    pressure_before: Vec<f64>,
    gradient_before: f64,
    /// Per-row partial sums.
    row_sums: [Vec<f64>; 3],
    /// ‖rhs − mean‖₂ of the last split solve.
    rhs_norm: f64,
    /// The projection of the last step (None before the first).
    last: Option<Projection>,
    /// The CPU has AVX2, so the predictor runs its AVX2 build (the same bits).
    avx2: bool,
    /// The blocks of one process; `blocks` are those of the current spread
    /// ([`Blocks::for_processes`]).
    alone: Blocks,
    /// The blocks each process computes (all of them, alone) and their z-planes.
    block_parts: Vec<std::ops::Range<usize>>,
    plane_parts: Vec<std::ops::Range<usize>>,
    /// This process's halos of [`NEAR_HALO`] and [`HALO`] planes: the planes it sends to
    /// and receives from each process; and the (rank, size) they were made for.
    near: (Runs, Runs),
    halo: (Runs, Runs),
    spread_of: (usize, usize),
}

impl Flow {
    /// Scratch for `grid`, its z-planes in the default blocks.
    pub fn new(grid: PeriodicGrid) -> Result<Self, SolveError> {
        grid.validate()?;
        Self::with_blocks(grid, Blocks::new(&grid))
    }

    /// As [`Flow::new`] with blocks of `planes` z-planes (the results do not depend on
    /// them; tests use small blocks to make small grids run in parallel).
    pub fn with_block_planes(grid: PeriodicGrid, planes: usize) -> Result<Self, SolveError> {
        grid.validate()?;
        Self::with_blocks(grid, Blocks::with_planes(&grid, planes))
    }

    fn with_blocks(grid: PeriodicGrid, blocks: Blocks) -> Result<Self, SolveError> {
        let n = grid.len();
        let col = || vec![0.0; n];
        let rows = || vec![0.0; grid.ny * grid.nz];
        Ok(Self {
            solver: PoissonSolver::new(grid)?,
            scratch: (0..blocks.count).map(|_| Scratch::new(&grid)).collect(),
            blocks,
            alone: blocks,
            grid,
            star: [col(), col(), col()],
            coeff: Default::default(),
            op: Default::default(),
            rhs: col(),
            phi: col(),
            psi: Vec::new(),
            divergence: col(),
            pressure_before: col(),
            gradient_before: 0.0,
            row_sums: [rows(), rows(), rows()],
            rhs_norm: 0.0,
            last: None,
            avx2: Self::cpu_has_avx2(),
            block_parts: vec![0..blocks.count],
            plane_parts: vec![0..grid.nz],
            near: (vec![Vec::new()], vec![Vec::new()]),
            halo: (vec![Vec::new()], vec![Vec::new()]),
            spread_of: (0, 1),
        })
    }

    fn cpu_has_avx2() -> bool {
        #[cfg(target_arch = "x86_64")]
        return std::arch::is_x86_feature_detected!("avx2");
        #[cfg(not(target_arch = "x86_64"))]
        false
    }

    /// Cell count.
    #[must_use]
    pub fn cells(&self) -> usize {
        self.rhs.len()
    }

    /// Whether [`Flow::step_spread`] spreads a step of `projection` over processes
    /// (else each takes the whole step): the split projection on a grid of even ny.
    #[must_use]
    pub fn spreads(&self, projection: Projection) -> bool {
        projection == Projection::Split && self.grid.ny % 2 == 0
    }

    /// The z-planes each of `size` processes computes (whole blocks of
    /// [`Blocks::for_processes`]).
    #[must_use]
    pub fn plane_parts(&self, size: usize) -> Vec<std::ops::Range<usize>> {
        self.alone.for_processes(&self.grid, size).plane_parts(self.grid.nz, size)
    }

    /// Sets the blocks, the parts and this process's halo for `spread`.
    fn spread_over(&mut self, spread: &dyn Spread) {
        let key = (spread.rank(), spread.size());
        if self.spread_of != key || self.block_parts.len() != key.1 {
            let g = self.grid;
            self.blocks = self.alone.for_processes(&g, key.1);
            if self.scratch.len() < self.blocks.count {
                self.scratch.resize_with(self.blocks.count, || Scratch::new(&g));
            }
            self.block_parts = parts(self.blocks.count, key.1);
            self.plane_parts = self.blocks.plane_parts(g.nz, key.1);
            self.near = halo_runs(&self.plane_parts, key.0, g.nz, g.nx * g.ny, NEAR_HALO);
            self.halo = halo_runs(&self.plane_parts, key.0, g.nz, g.nx * g.ny, HALO);
            self.spread_of = key;
        }
    }

    /// Gives each process the [`NEAR_HALO`] planes around its own of each cell field in
    /// `fields` (not the velocity) from their owners: what a pass reads of its
    /// neighbours' planes.
    pub fn swap_halos(&mut self, fields: &mut [&mut [f64]], spread: &mut dyn Spread) {
        self.spread_over(spread);
        spread.swap(fields, &self.near.0, &self.near.1);
    }

    /// The fields the particles must feel after the last step (see [`HeldFields`]): for
    /// the exact projection, the new state itself.
    #[must_use]
    pub fn held_fields<'a>(&'a self, state: &'a GasState) -> HeldFields<'a> {
        match self.last {
            Some(Projection::Split) => HeldFields {
                velocity: &self.star,
                pressure: &self.pressure_before,
                mean_gradient: self.gradient_before,
            },
            _ => HeldFields { velocity: &state.vel, pressure: &state.pressure, mean_gradient: state.mean_gradient },
        }
    }

    /// Advances `state` by `dt` with the exchange fields `ex` (ε^n, K, M), and with
    /// `check` measures the gas's health after it ([`FlowReport::check`]).
    ///
    /// # Panics
    /// If a field's length differs from the grid's cell count.
    pub fn step(
        &mut self,
        state: &mut GasState,
        ex: &Exchange,
        gas: &GasParameters,
        dt: f64,
        check: bool,
    ) -> Result<FlowReport, SolveError> {
        self.step_spread(state, ex, gas, dt, check, &mut Alone)
    }

    /// [`Flow::step`] spread over processes ([`Spread`]): each computes whole blocks of
    /// z-planes ([`Flow::plane_parts`]) of every pass and of the pressure solve, and
    /// swaps halo planes with the others between the passes, so each ends with the new
    /// state on its planes and their halo ([`HALO`] planes of velocity, [`NEAR_HALO`] of
    /// the rest), bitwise what one process computes there.
    /// `state` and `ex` must hold the same (their planes and halo, or whole). The sums
    /// and the health check are whole on every process. Only where [`Flow::spreads`] is
    /// the step spread; otherwise each process takes the whole step, from whole inputs.
    ///
    /// # Panics
    /// If a field's length differs from the grid's cell count.
    pub fn step_spread(
        &mut self,
        state: &mut GasState,
        ex: &Exchange,
        gas: &GasParameters,
        dt: f64,
        check: bool,
        spread: &mut dyn Spread,
    ) -> Result<FlowReport, SolveError> {
        let mut alone = Alone;
        let spread: &mut dyn Spread = if self.spreads(gas.projection) { spread } else { &mut alone };
        self.spread_over(spread);
        let n = self.cells();
        for (name, len) in [
            ("state.vel[0]", state.vel[0].len()),
            ("state.vel[1]", state.vel[1].len()),
            ("state.vel[2]", state.vel[2].len()),
            ("state.pressure", state.pressure.len()),
            ("state.eps", state.eps.len()),
            ("exchange.eps", ex.eps.len()),
            ("exchange.drag", ex.drag.len()),
            ("exchange.drag_velocity[0]", ex.drag_velocity[0].len()),
            ("exchange.drag_velocity[1]", ex.drag_velocity[1].len()),
            ("exchange.drag_velocity[2]", ex.drag_velocity[2].len()),
        ] {
            assert_eq!(len, n, "Flow::step: {name} has {len} values, the grid has {n} cells");
        }
        let mut timers = FlowTimers::default();
        let start = Instant::now();
        self.predictor(state, ex, gas, dt, spread);
        let predicted = Instant::now();
        timers.predictor = predicted - start;
        let (pressure, flux, momentum) = match gas.projection {
            Projection::Split => {
                let (pressure, momentum) = self.split_projection(state, ex, gas, dt, &mut timers, spread)?;
                (pressure, None, Some(momentum))
            }
            Projection::Exact => {
                let (pressure, flux) = self.exact_projection(state, ex, gas, dt, &mut timers)?;
                (pressure, flux, None)
            }
        };
        let checked = Instant::now();
        let mut pressure = pressure;
        let health = if check {
            let (continuity, fastest, superficial, residual) = self.diagnostics(state, ex, dt, spread);
            if gas.projection == Projection::Split {
                // The split solve is direct: its residual is the continuity residual
                // (both norms carry the factor Δt).
                pressure.relative_residual = if self.rhs_norm > 0.0 { residual / (self.rhs_norm * dt) } else { 0.0 };
            }
            Some(FlowCheck {
                superficial_velocity: superficial,
                fastest,
                cfl: fastest * dt / self.grid.dx,
                continuity_error: continuity,
            })
        } else {
            state.eps.copy_from_slice(&ex.eps);
            None
        };
        timers.diagnostics = checked.elapsed();
        self.last = Some(gas.projection);
        Ok(FlowReport { projection: gas.projection, pressure, flux, check: health, momentum, timers })
    }

    /// ∇·u^n, then u* on every face (and for the exact projection C_f, ε_f C_f).
    fn predictor(&mut self, state: &GasState, ex: &Exchange, gas: &GasParameters, dt: f64, spread: &mut dyn Spread) {
        let g = self.grid;
        let (b, avx2) = (self.blocks, self.avx2);
        let vel = [&state.vel[0][..], &state.vel[1][..], &state.vel[2][..]];
        let inv_h = 1.0 / g.dx;
        let own = self.block_parts[spread.rank()].clone();
        let plane_cells = g.nx * g.ny;
        let divergence_plane = |k: usize, out: &mut [f64]| {
            for j in 0..g.ny {
                let around = Around::new(&g, j, k);
                let out = &mut out[j * g.nx..(j + 1) * g.nx];
                let (u, v, w) = (around.row(vel[0], 0, 0), around.row(vel[1], 0, 0), around.row(vel[2], 0, 0));
                let (vm, wm) = (around.row(vel[1], -1, 0), around.row(vel[2], 0, -1));
                for i in 0..g.nx {
                    let um = if i == 0 { u[g.nx - 1] } else { u[i - 1] };
                    out[i] = ((u[i] - um) + (v[i] - vm[i]) + (w[i] - wm[i])) * inv_h;
                }
            }
        };
        for_block_range(
            own.clone(),
            [b.cells()],
            [self.divergence.as_mut_slice()],
            &mut self.scratch,
            &|block, [out], _| {
                for (q, plane) in out.chunks_exact_mut(plane_cells).enumerate() {
                    divergence_plane(block * b.planes + q, plane);
                }
            },
            &|(), ()| (),
        );
        // Its halo planes (a run each) too, rather than swapped: plane k reads the velocity
        // of k - 1, within the velocity's wider halo, and the same formula gives the same bits.
        for run in self.near.1.iter().flatten() {
            divergence_plane(run.start / plane_cells, &mut self.divergence[run.clone()]);
        }
        let inputs = Inputs {
            g,
            vel: &state.vel,
            eps_old: &state.eps,
            eps_new: &ex.eps,
            drag: &ex.drag,
            drag_velocity: &ex.drag_velocity,
            pressure: &state.pressure,
            divergence: &self.divergence,
            rho: gas.density,
            mu: gas.viscosity,
            dt,
            gravity: gas.gravity,
            mean_gradient: state.mean_gradient,
        };
        let [s0, s1, s2] = &mut self.star;
        for_block_range(
            own,
            [b.cells(); 3],
            [s0.as_mut_slice(), s1.as_mut_slice(), s2.as_mut_slice()],
            &mut self.scratch,
            &|block, star, scratch| inputs.predictor_block_widest(avx2, block * b.planes, star, scratch),
            &|(), ()| (),
        );
        spread.swap(&mut [s0, s1, s2], &self.near.0, &self.near.1);
    }

    /// ∇·(ε^n u*) + (ε^n - ε^{n-1})/Δt into `rhs`; returns (⟨ε v*⟩, Σ rhs, Σ rhs²).
    fn right_hand_side(
        &mut self,
        state: &GasState,
        ex: &Exchange,
        dt: f64,
        spread: &mut dyn Spread,
    ) -> (f64, f64, f64) {
        let g = self.grid;
        let b = self.blocks;
        let star = [&self.star[0][..], &self.star[1][..], &self.star[2][..]];
        let inv_dt = 1.0 / dt;
        let [top, sum, squares] = &mut self.row_sums;
        for_block_range(
            self.block_parts[spread.rank()].clone(),
            [b.cells(), b.rows(), b.rows(), b.rows()],
            [self.rhs.as_mut_slice(), top.as_mut_slice(), sum.as_mut_slice(), squares.as_mut_slice()],
            &mut self.scratch,
            &|block, [rhs, top, sum, squares], s| {
                for q in 0..rhs.len() / (g.nx * g.ny) {
                    let k = block * b.planes + q;
                    for j in 0..g.ny {
                        let (at, r) = ((q * g.ny + j) * g.nx, q * g.ny + j);
                        let out = &mut rhs[at..at + g.nx];
                        let around = Around::new(&g, j, k);
                        top[r] = divergence_row(&g, &ex.eps, star, &mut s.ghost, &mut s.flux, &around, out);
                        let (en, eo) = (around.row(&ex.eps, 0, 0), around.row(&state.eps, 0, 0));
                        let (mut total, mut total2) = (0.0, 0.0);
                        for i in 0..g.nx {
                            out[i] += (en[i] - eo[i]) * inv_dt;
                            total += out[i];
                            total2 += out[i] * out[i];
                        }
                        (sum[r], squares[r]) = (total, total2);
                    }
                }
            },
            &|(), ()| (),
        );
        spread.share(&mut [top, sum, squares], b.rows(), &self.block_parts);
        let n = g.len() as f64;
        (pairwise_sum(top) / n, pairwise_sum(sum), pairwise_sum(squares))
    }

    /// The split projection (module docs): one FFT solve and the closed-form ΔG; returns
    /// the solve's report and the new gas momentum, summed in the correction's pass.
    fn split_projection(
        &mut self,
        state: &mut GasState,
        ex: &Exchange,
        gas: &GasParameters,
        dt: f64,
        timers: &mut FlowTimers,
        spread: &mut dyn Spread,
    ) -> Result<(SolveReport, [f64; 3]), SolveError> {
        let start = Instant::now();
        let g = self.grid;
        let n = g.len() as f64;
        let (predicted_flux, sum, squares) = self.right_hand_side(state, ex, dt, spread);
        // A non-finite input anywhere reaches the right-hand side (or the flux): stop here,
        // before the state changes, as the exact projection's input check does.
        if !(sum.is_finite() && squares.is_finite() && predicted_flux.is_finite()) {
            // Every process stops here (the sums are shared); each names the first bad cell.
            spread.share(&mut [&mut self.rhs], self.blocks.cells(), &self.block_parts);
            let (index, &value) =
                self.rhs.iter().enumerate().find(|(_, x)| !x.is_finite()).unwrap_or((0, &predicted_flux));
            return Err(SolveError::NonFinite { field: "rhs", index, cell: g.cell(index), value });
        }
        // (Δt/ρ) ∇²φ = rhs: the FFT drops the mean of rhs (round-off when deposition
        // conserves volume).
        self.solver.solve_constant_spread(dt / gas.density, &self.rhs, &mut self.phi, spread, &self.plane_parts);
        spread.swap(&mut [&mut self.phi], &self.near.0, &self.near.1);
        let rhs_mean = sum / n;
        let rhs_norm = (squares - n * rhs_mean * rhs_mean).max(0.0).sqrt();
        let solved = Instant::now();
        timers.pressure = solved - start;

        // u = u* - Δt/(ρ ε_f) (∇φ - ΔG ŷ): ⟨ε_f Δt/(ρ ε_f)⟩ = Δt/ρ and ⟨∂_y φ⟩ = 0, so ΔG
        // from ⟨ε v*⟩ holds ⟨ε v⟩ = U to round-off.
        let delta = gas.superficial_velocity.map_or(0.0, |target| (target - predicted_flux) * gas.density / dt);
        self.gradient_before = state.mean_gradient;
        state.mean_gradient += delta;
        let b = self.blocks;
        let (star, phi, eps) = (&self.star, &self.phi[..], &ex.eps[..]);
        let dt_rho = dt / gas.density;
        let inv_h = 1.0 / g.dx;
        let [u, v, w] = &mut state.vel;
        let [mu, mv, mw] = &mut self.row_sums;
        let c = b.cells();
        let r = b.rows();
        for_block_range(
            self.block_parts[spread.rank()].clone(),
            [c, c, c, c, c, r, r, r],
            [
                u.as_mut_slice(),
                v.as_mut_slice(),
                w.as_mut_slice(),
                state.pressure.as_mut_slice(),
                self.pressure_before.as_mut_slice(),
                mu.as_mut_slice(),
                mv.as_mut_slice(),
                mw.as_mut_slice(),
            ],
            &mut self.scratch,
            &|block, [u, v, w, pressure, before, mu, mv, mw], s| {
                let mut vel = [u, v, w];
                let row_momentum = [mu, mv, mw];
                for q in 0..pressure.len() / (g.nx * g.ny) {
                    let k = block * b.planes + q;
                    for j in 0..g.ny {
                        let around = Around::new(&g, j, k);
                        let (at, row) = ((q * g.ny + j) * g.nx, q * g.ny + j);
                        ghost(&mut s.ghost[NEW], around.row(eps, 0, 0));
                        ghost(&mut s.ghost[PRESSURE], around.row(phi, 0, 0));
                        let (e0, p0) = (around.row(eps, 0, 0), around.row(phi, 0, 0));
                        for (a, vel) in vel.iter_mut().enumerate() {
                            let (ea, pa) = match a {
                                0 => (shifted(&s.ghost[NEW], 1, g.nx), shifted(&s.ghost[PRESSURE], 1, g.nx)),
                                1 => (around.row(eps, 1, 0), around.row(phi, 1, 0)),
                                _ => (around.row(eps, 0, 1), around.row(phi, 0, 1)),
                            };
                            let lift = if a == 1 { delta } else { 0.0 };
                            let st = around.row(&star[a], 0, 0);
                            let out = &mut vel[at..at + g.nx];
                            let [e0, ea, p0, pa] = [e0, ea, p0, pa].map(|s| &s[..g.nx]);
                            for i in 0..g.nx {
                                let eps_f = 0.5 * (e0[i] + ea[i]);
                                out[i] = st[i] - dt_rho / eps_f * ((pa[i] - p0[i]) * inv_h - lift);
                            }
                            let mut lanes = [0.0; 4];
                            add_face_momentum(&mut lanes, e0, ea, out);
                            row_momentum[a][row] = fold_lanes(lanes);
                        }
                        let (p, old) = (&mut pressure[at..at + g.nx], &mut before[at..at + g.nx]);
                        for i in 0..g.nx {
                            old[i] = p[i];
                            p[i] += p0[i];
                        }
                    }
                }
            },
            &|(), ()| (),
        );
        spread.swap(&mut [u, v, w], &self.halo.0, &self.halo.1);
        spread.swap(&mut [&mut state.pressure, &mut self.pressure_before], &self.near.0, &self.near.1);
        spread.share(&mut [mu, mv, mw], r, &self.block_parts);
        timers.correction = solved.elapsed();
        self.rhs_norm = rhs_norm;
        let scale = gas.density * g.dx.powi(3);
        let momentum = std::array::from_fn(|a| pairwise_sum(&self.row_sums[a]) * scale);
        // The residual is measured after the correction (in `step`, when it checks).
        Ok((SolveReport { iterations: 0, relative_residual: f64::NAN, rhs_mean }, momentum))
    }

    /// physics.md §7.2 as written: PCG with the consistent coefficient, then the second
    /// solve for the flux constraint.
    fn exact_projection(
        &mut self,
        state: &mut GasState,
        ex: &Exchange,
        gas: &GasParameters,
        dt: f64,
        timers: &mut FlowTimers,
    ) -> Result<(SolveReport, Option<SolveReport>), SolveError> {
        let start = Instant::now();
        let g = self.grid;
        let n = g.len();
        if self.coeff[0].len() != n {
            self.coeff = std::array::from_fn(|_| vec![0.0; n]);
            self.op = std::array::from_fn(|_| vec![0.0; n]);
            self.psi = vec![0.0; n];
        }
        let rho_dt = gas.density / dt;
        let h = g.dx;
        let plus = |c: usize, a: usize| {
            let mut x = g.cell(c);
            x[a] = (x[a] + 1) % [g.nx, g.ny, g.nz][a];
            g.index(x[0], x[1], x[2])
        };
        let face = |f: &[f64], c: usize, a: usize| 0.5 * (f[c] + f[plus(c, a)]);
        for a in 0..3 {
            for c in 0..n {
                let eps_f = face(&ex.eps, c, a);
                self.coeff[a][c] = eps_f / (eps_f * rho_dt + face(&ex.drag, c, a));
                self.op[a][c] = eps_f * self.coeff[a][c];
            }
        }
        self.right_hand_side(state, ex, dt, &mut Alone);
        self.phi.fill(0.0);
        let [ox, oy, oz] = &self.op;
        let pressure = self.solver.solve(ox, oy, oz, &self.rhs, &mut self.phi, gas.tolerance, gas.max_iterations)?;
        let solved = Instant::now();
        timers.pressure = solved - start;
        for a in 0..3 {
            for c in 0..n {
                let grad = (self.phi[plus(c, a)] - self.phi[c]) / h;
                state.vel[a][c] = self.star[a][c] - self.coeff[a][c] * grad;
            }
        }
        for c in 0..n {
            state.pressure[c] += self.phi[c];
        }
        let corrected = Instant::now();
        timers.correction = corrected - solved;

        // Mean-flux constraint: G += ΔG with ⟨ε v⟩ = U; a uniform gradient increment is
        // projected too, ∇·(ε C ∇ψ) = ∇·(ε C ŷ).
        let mut flux = None;
        if let Some(target) = gas.superficial_velocity {
            let minus = |c: usize| {
                let [i, j, k] = g.cell(c);
                g.index(i, wrap(j, -1, g.ny), k)
            };
            for c in 0..n {
                let m = minus(c);
                self.rhs[c] = (face(&ex.eps, c, 1) * self.coeff[1][c] - face(&ex.eps, m, 1) * self.coeff[1][m]) / h;
            }
            self.psi.fill(0.0);
            let [ox, oy, oz] = &self.op;
            flux = Some(self.solver.solve(ox, oy, oz, &self.rhs, &mut self.psi, gas.tolerance, gas.max_iterations)?);
            let (mut now, mut per_unit) = (0.0, 0.0);
            for c in 0..n {
                let eps_f = face(&ex.eps, c, 1);
                let dpsi = (self.psi[plus(c, 1)] - self.psi[c]) / h;
                now += eps_f * state.vel[1][c];
                per_unit += eps_f * self.coeff[1][c] * (1.0 - dpsi);
            }
            let delta = (target - now / n as f64) / (per_unit / n as f64);
            for a in 0..3 {
                for c in 0..n {
                    let dpsi = (self.psi[plus(c, a)] - self.psi[c]) / h;
                    let unit = if a == 1 { 1.0 } else { 0.0 };
                    state.vel[a][c] += delta * self.coeff[a][c] * (unit - dpsi);
                }
            }
            for c in 0..n {
                state.pressure[c] += delta * self.psi[c];
            }
            state.mean_gradient += delta;
        }
        timers.flux = corrected.elapsed();
        Ok((pressure, flux))
    }

    /// Continuity residual max |·|Δt, fastest |u|, ⟨ε v⟩ and ‖∇·(εu) + ∂ε/∂t‖₂ Δt after the
    /// step; hands ε^n on as the state's fraction.
    fn diagnostics(
        &mut self,
        state: &mut GasState,
        ex: &Exchange,
        dt: f64,
        spread: &mut dyn Spread,
    ) -> (f64, f64, f64, f64) {
        let g = self.grid;
        let b = self.blocks;
        let vel = [&state.vel[0][..], &state.vel[1][..], &state.vel[2][..]];
        let inv_dt = 1.0 / dt;
        let [top, squares, _] = &mut self.row_sums;
        let (continuity, fastest) = for_block_range(
            self.block_parts[spread.rank()].clone(),
            [b.cells(), b.rows(), b.rows()],
            [state.eps.as_mut_slice(), top.as_mut_slice(), squares.as_mut_slice()],
            &mut self.scratch,
            &|block, [eps, top, squares], s| {
                let (mut worst, mut fastest) = (0.0f64, 0.0f64);
                for q in 0..eps.len() / (g.nx * g.ny) {
                    let k = block * b.planes + q;
                    for j in 0..g.ny {
                        let (at, r) = ((q * g.ny + j) * g.nx, q * g.ny + j);
                        let around = Around::new(&g, j, k);
                        top[r] =
                            divergence_row(&g, &ex.eps, vel, &mut s.ghost, &mut s.flux, &around, &mut s.convection);
                        let residual = &s.convection;
                        let en = around.row(&ex.eps, 0, 0);
                        let eo = &mut eps[at..at + g.nx];
                        let mut total2 = 0.0;
                        for i in 0..g.nx {
                            let e = (residual[i] + (en[i] - eo[i]) * inv_dt) * dt;
                            worst = worst.max(e.abs());
                            total2 += e * e;
                            eo[i] = en[i];
                        }
                        squares[r] = total2;
                        for v in vel {
                            for &x in around.row(v, 0, 0) {
                                fastest = fastest.max(x.abs());
                            }
                        }
                    }
                }
                (worst, fastest)
            },
            &|a: (f64, f64), c: (f64, f64)| (a.0.max(c.0), a.1.max(c.1)),
        )
        .unwrap_or((0.0, 0.0));
        let mut worst = [continuity, fastest];
        spread.max(&mut worst);
        let [continuity, fastest] = worst;
        spread.share(&mut [top, squares], b.rows(), &self.block_parts);
        // ε^n as the exchange holds it: this process's planes and their halo.
        state.eps.copy_from_slice(&ex.eps);
        let n = g.len() as f64;
        (continuity, fastest, pairwise_sum(top) / n, pairwise_sum(squares).sqrt())
    }

    /// Total gas momentum Σ_faces ρ ε_f u_f V_cell [kg m/s], with ε the fraction the
    /// velocities belong to: per-row sums in index order folded by the fixed pairwise
    /// tree, the same bits as the split projection's [`FlowReport::momentum`].
    #[must_use]
    pub fn momentum(&self, state: &GasState, density: f64) -> [f64; 3] {
        let g = &self.grid;
        let n = g.nx;
        let row = |r: usize| {
            let around = Around::new(g, r % g.ny, r / g.ny);
            let e0 = around.row(&state.eps, 0, 0);
            std::array::from_fn(|a| {
                let u = around.row(&state.vel[a], 0, 0);
                let mut lanes = [0.0; 4];
                match a {
                    // The x-faces' east neighbour wraps: the last face is added on its own,
                    // in its lane and in its place (the last of that lane).
                    0 => {
                        add_face_momentum(&mut lanes, &e0[..n - 1], &e0[1..], &u[..n - 1]);
                        lanes[(n - 1) % 4] += 0.5 * (e0[n - 1] + e0[0]) * u[n - 1];
                    }
                    1 => add_face_momentum(&mut lanes, e0, around.row(&state.eps, 1, 0), u),
                    _ => add_face_momentum(&mut lanes, e0, around.row(&state.eps, 0, 1), u),
                }
                fold_lanes(lanes)
            })
        };
        let scale = density * g.dx.powi(3);
        pairwise_sum_of(0..g.ny * g.nz, &row).map(|t| t * scale)
    }
}

/// Adds ε_f u over one row's faces to four running sums, face i to sum i mod 4 in index
/// order: a fixed order (the same bits wherever it runs) whose four chains do not wait
/// on each other, unlike one running sum. ε_f is the mean of `eps` and `eps_next`.
#[inline]
fn add_face_momentum(lanes: &mut [f64; 4], eps: &[f64], eps_next: &[f64], u: &[f64]) {
    let n = u.len();
    let (eps, eps_next) = (&eps[..n], &eps_next[..n]);
    let whole = n / 4 * 4;
    for at in (0..whole).step_by(4) {
        for (l, lane) in lanes.iter_mut().enumerate() {
            let i = at + l;
            *lane += 0.5 * (eps[i] + eps_next[i]) * u[i];
        }
    }
    for i in whole..n {
        lanes[i - whole] += 0.5 * (eps[i] + eps_next[i]) * u[i];
    }
}

/// The row sum of [`add_face_momentum`]'s lanes.
#[inline]
fn fold_lanes(lanes: [f64; 4]) -> f64 {
    (lanes[0] + lanes[1]) + (lanes[2] + lanes[3])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still_air(projection: Projection) -> GasParameters {
        GasParameters {
            density: 0.97,
            viscosity: 1.8335e-5,
            gravity: [0.0; 3],
            superficial_velocity: None,
            tolerance: 1e-12,
            max_iterations: 500,
            projection,
        }
    }

    /// Decay rate of a 2D Taylor-Green vortex of wavelength L on an n x n grid,
    /// relative to the analytic 2 ν k².
    fn taylor_green_rate_error(n: usize, projection: Projection) -> f64 {
        let length = 1e-3;
        let grid = PeriodicGrid::new(n, n, 1, length / n as f64).unwrap();
        let gas = still_air(projection);
        let (k, u0) = (std::f64::consts::TAU / length, 1e-3);
        let mut state = GasState::uniform(&grid, 1.0, [0.0; 3], 0.0);
        let h = grid.dx;
        for j in 0..n {
            for i in 0..n {
                let c = j * n + i;
                let (xf, yc) = ((i + 1) as f64 * h, (j as f64 + 0.5) * h);
                let (xc, yf) = ((i as f64 + 0.5) * h, (j + 1) as f64 * h);
                state.vel[0][c] = u0 * (k * xf).sin() * (k * yc).cos();
                state.vel[1][c] = -u0 * (k * xc).cos() * (k * yf).sin();
            }
        }
        let amplitude = |s: &GasState| s.vel[0].iter().map(|v| v * v).sum::<f64>().sqrt();
        let start = amplitude(&state);
        let ex = Exchange::empty(n * n);
        let mut flow = Flow::new(grid).unwrap();
        let nu = gas.viscosity / gas.density;
        let rate = 2.0 * nu * k * k;
        let (dt, steps) = (2e-7, 2500);
        for _ in 0..steps {
            flow.step(&mut state, &ex, &gas, dt, true).unwrap();
        }
        let measured = -(amplitude(&state) / start).ln() / (dt * steps as f64);
        (measured / rate - 1.0).abs()
    }

    #[test]
    fn taylor_green_decays_at_the_viscous_rate_with_second_order_error() {
        for projection in Projection::ALL {
            let errors: Vec<f64> = [8, 16, 32].iter().map(|&n| taylor_green_rate_error(n, projection)).collect();
            eprintln!("{projection:?}: Taylor-Green decay-rate errors at 8, 16, 32 cells: {errors:?}");
            assert!(errors[2] < 0.01, "{errors:?}");
            for w in errors.windows(2) {
                let order = (w[0] / w[1]).log2();
                assert!(order > 1.8, "errors {errors:?}, order {order}");
            }
        }
    }

    #[test]
    fn uniform_flow_stays_uniform_to_round_off() {
        for projection in Projection::ALL {
            let grid = PeriodicGrid::new(6, 10, 4, 1e-4).unwrap();
            let n = 240;
            let gas = still_air(projection);
            let mut state = GasState::uniform(&grid, 0.9, [0.01, 0.43, -0.02], 0.0);
            let mut ex = Exchange::empty(n);
            ex.eps.fill(0.9);
            let mut flow = Flow::with_block_planes(grid, 1).unwrap();
            for _ in 0..20 {
                flow.step(&mut state, &ex, &gas, 1e-5, true).unwrap();
            }
            for (a, v) in [0.01, 0.43, -0.02].iter().enumerate() {
                assert!(state.vel[a].iter().all(|u| (u - v).abs() < 1e-15), "{projection:?} component {a}");
            }
            assert!(state.pressure.iter().all(|p| p.abs() < 1e-12), "{projection:?}");
        }
    }

    /// A moving cluster-like exchange field on `grid` at step `step`: two blobs of solid
    /// falling through the box, their volume conserved (the solid fraction scaled so the
    /// mean gas fraction is 0.97, which keeps ε ≤ 1 and K ≥ 0 everywhere), HKL-scale drag
    /// K ≈ 0.875e5 φ/(1 - φ)³ kg/(m³ s), and particles moving at `particles` [m/s] in y.
    fn clusters(grid: &PeriodicGrid, step: usize, particles: f64, ex: &mut Exchange) {
        let n = [grid.nx, grid.ny, grid.nz].map(|m| m as f64);
        let centres = [[0.3, 0.2 + 0.01 * step as f64, 0.6], [0.7, 0.65 - 0.013 * step as f64, 0.25]];
        for c in 0..grid.len() {
            let x = grid.cell(c);
            let s: f64 = centres
                .iter()
                .map(|centre| {
                    let d2: f64 = (0..3)
                        .map(|a| {
                            let d = (x[a] as f64 + 0.5 - centre[a] * n[a]).rem_euclid(n[a]);
                            d.min(n[a] - d).powi(2)
                        })
                        .sum();
                    2.0 * (-d2 / 3.0).exp()
                })
                .sum();
            ex.eps[c] = 1.0 - 0.5 * s.min(1.0);
        }
        // Scaled, not shifted: a shift pushes ε above 1 between the blobs of a small grid,
        // and the K < 0 it gives there feeds the gas energy (an unbounded growth once
        // mistaken for an instability of the scheme).
        let scale = 0.03 / (1.0 - ex.eps.iter().sum::<f64>() / grid.len() as f64);
        for c in 0..grid.len() {
            ex.eps[c] = 1.0 - (1.0 - ex.eps[c]) * scale;
            let phi = 1.0 - ex.eps[c];
            ex.drag[c] = 0.875e5 * phi / (1.0 - phi).powi(3);
            ex.drag_velocity = [0, 1, 2].map(|a| {
                let mut m = std::mem::take(&mut ex.drag_velocity[a]);
                m[c] = if a == 1 { particles * ex.drag[c] } else { 0.0 };
                m
            });
        }
    }

    /// Σ_faces ε_f u², the gas kinetic energy up to the factor ρ V / 2.
    fn energy(grid: &PeriodicGrid, eps: &[f64], vel: &[Vec<f64>; 3]) -> f64 {
        let mut total = 0.0;
        for (a, v) in vel.iter().enumerate() {
            for (c, u) in v.iter().enumerate() {
                let mut x = grid.cell(c);
                x[a] = (x[a] + 1) % [grid.nx, grid.ny, grid.nz][a];
                total += 0.5 * (eps[c] + eps[grid.index(x[0], x[1], x[2])]) * u * u;
            }
        }
        total
    }

    /// Gas flowing through dense clusters of particles at rest (φ up to 0.5, K up to
    /// 3.5e6 kg/(m³ s), no gravity, no flux control) only loses energy. Backward Euler in
    /// the drag with a pressure gradient that is the divergence's adjoint gives
    /// Σ (ε_f ρ/Δt + K_f) u_{n+1}² = Σ ε_f ρ/Δt u_n·u_{n+1} + (viscous ≤ 0), so at an
    /// amplitude where convection is round-off (1e-8 m/s) the energy falls every step; at
    /// the paper's 0.43 m/s, with convection, it falls too (and by half within 200 steps
    /// of the split projection). For Δt from 1e-6 to 1e-4 s (K Δt/(ε ρ) up to 72 in the
    /// cores), both projections.
    #[test]
    fn gas_through_clusters_at_rest_only_loses_energy() {
        let grid = PeriodicGrid::new(6, 12, 6, 1.38e-4).unwrap();
        for projection in Projection::ALL {
            for (drag_scale, dt) in [(1.0, 1e-6), (1.0, 1e-5), (10.0, 1e-5), (1.0, 1e-4)] {
                let mut ex = Exchange::empty(grid.len());
                clusters(&grid, 0, 0.0, &mut ex);
                // Cores at φ = 0.5: the blobs' solid fraction scaled up (so ε stays ≤ 1).
                let densest = ex.eps.iter().fold(1.0f64, |m, &e| m.min(e));
                for (e, k) in ex.eps.iter_mut().zip(&mut ex.drag) {
                    *e = 1.0 - (1.0 - *e) * 0.5 / (1.0 - densest);
                    let phi = 1.0 - *e;
                    *k = drag_scale * 0.875e5 * phi / (1.0 - phi).powi(3);
                }
                let peak = ex.drag.iter().fold(0.0f64, |m, &k| m.max(k));
                assert!((peak / (drag_scale * 3.5e5) - 1.0).abs() < 1e-9, "K peak {peak:e}");
                assert!(ex.eps.iter().all(|&e| e <= 1.0) && ex.drag.iter().all(|&k| k >= 0.0));
                for amplitude in [1e-8, 0.43] {
                    let gas = still_air(projection);
                    let mut state = GasState::uniform(&grid, 0.97, [0.1, 1.0, -0.2].map(|v| v * amplitude), 0.0);
                    state.eps.copy_from_slice(&ex.eps);
                    let mut flow = Flow::with_block_planes(grid, 2).unwrap();
                    let what = format!("{projection:?}, K x {drag_scale}, dt {dt:e}, amplitude {amplitude} m/s");
                    let start = energy(&grid, &ex.eps, &state.vel);
                    let mut last = start;
                    let mut worst = 0.0f64;
                    // The exact projection's PCG needs hundreds of iterations at this
                    // contrast: fewer steps keep the test short.
                    let steps = if projection == Projection::Split { 200 } else { 5 };
                    for _ in 0..steps {
                        flow.step(&mut state, &ex, &gas, dt, true).unwrap();
                        let now = energy(&grid, &ex.eps, &state.vel);
                        worst = worst.max(now / last);
                        last = now;
                    }
                    assert!(worst < 1.0, "{what}: the energy grew by {worst} in one step");
                    if projection == Projection::Split {
                        assert!(last < 0.5 * start, "{what}: energy {start:e} -> {last:e} in {steps} steps");
                    }
                }
            }
        }
    }

    fn upflow(projection: Projection) -> GasParameters {
        GasParameters {
            superficial_velocity: Some(0.43),
            gravity: [0.0, -9.8, 0.0],
            tolerance: 1e-12,
            ..still_air(projection)
        }
    }

    /// Continuity ∇·(ε u) = -∂ε/∂t holds to round-off after every step and the flux
    /// ⟨ε v⟩ = U to 1e-12 of U every step (the issue asks 1e-6 every step and 1e-9 on
    /// average), with moving dense clusters, for both projections.
    #[test]
    fn continuity_and_superficial_velocity_hold_with_moving_clusters() {
        for projection in Projection::ALL {
            let grid = PeriodicGrid::new(8, 16, 6, 1.38e-4).unwrap();
            let gas = upflow(projection);
            let mut ex = Exchange::empty(grid.len());
            clusters(&grid, 0, -0.1, &mut ex);
            let mut state = GasState::uniform(&grid, 0.97, [0.0, 0.43 / 0.97, 0.0], 0.0);
            state.eps.copy_from_slice(&ex.eps);
            let mut flow = Flow::with_block_planes(grid, 2).unwrap();
            let mut bias = 0.0;
            let steps = 30;
            for step in 1..=steps {
                clusters(&grid, step, -0.1, &mut ex);
                let report = flow.step(&mut state, &ex, &gas, 1e-5, true).unwrap();
                let check = report.check.expect("asked for");
                assert!(check.continuity_error < 1e-12, "{projection:?} step {step}: {report:?}");
                let plus_y = |c: usize| {
                    let [i, j, k] = grid.cell(c);
                    grid.index(i, (j + 1) % grid.ny, k)
                };
                let superficial: f64 =
                    (0..grid.len()).map(|c| 0.5 * (state.eps[c] + state.eps[plus_y(c)]) * state.vel[1][c]).sum::<f64>()
                        / grid.len() as f64;
                let error = superficial / 0.43 - 1.0;
                assert!(error.abs() < 1e-12, "{projection:?} step {step}: flux error {error:e}");
                assert!((check.superficial_velocity / superficial - 1.0).abs() < 1e-13, "{report:?}");
                bias += error / steps as f64;
                if projection == Projection::Split {
                    assert!(report.pressure.iterations == 0 && report.pressure.relative_residual < 1e-10, "{report:?}");
                }
            }
            assert!(bias.abs() < 1e-13, "{projection:?}: mean flux error {bias:e}");
        }
    }

    /// Without particles to carry a share, the mean gradient carries the gas weight alone:
    /// ε G = ε ρ g. (The split projection reaches it over the steps: each hands on the
    /// share (1 - ε) of the increment it leaves to the particles.)
    #[test]
    fn the_mean_gradient_carries_the_gas_weight() {
        for projection in Projection::ALL {
            let grid = PeriodicGrid::new(4, 8, 4, 1.38e-4).unwrap();
            let gas = upflow(projection);
            let mut ex = Exchange::empty(grid.len());
            ex.eps.fill(0.99);
            let mut state = GasState::uniform(&grid, 0.99, [0.0, 0.43 / 0.99, 0.0], 0.0);
            let mut flow = Flow::new(grid).unwrap();
            for _ in 0..10 {
                flow.step(&mut state, &ex, &gas, 2e-5, true).unwrap();
            }
            let weight = 0.97 * 9.8;
            assert!((state.mean_gradient / weight - 1.0).abs() < 1e-12, "{projection:?}: G = {}", state.mean_gradient);
        }
    }

    /// A non-finite velocity stops the step with an error naming the field, and leaves the
    /// state as it was, for both projections.
    #[test]
    fn a_non_finite_velocity_is_an_error_before_the_state_changes() {
        for projection in Projection::ALL {
            let grid = PeriodicGrid::new(5, 6, 4, 1.38e-4).unwrap();
            let mut state = GasState::uniform(&grid, 0.97, [0.0, 0.43 / 0.97, 0.0], 1.0);
            state.vel[0][17] = f64::NAN;
            let before = state.clone();
            let mut flow = Flow::new(grid).unwrap();
            let mut ex = Exchange::empty(grid.len());
            ex.eps.fill(0.97);
            let error = flow.step(&mut state, &ex, &upflow(projection), 1e-5, true).unwrap_err();
            assert!(error.to_string().contains("not finite"), "{projection:?}: {error}");
            assert!(matches!(error, SolveError::NonFinite { field: "rhs", .. }), "{projection:?}: {error:?}");
            assert_eq!(format!("{state:?}"), format!("{before:?}"), "{projection:?}");
        }
    }

    /// Same bits for 1, 2 and 3 threads and for any block size: the blocks and the
    /// reduction trees depend on the grid alone.
    #[test]
    fn results_are_identical_for_any_thread_count_and_blocks() {
        let grid = PeriodicGrid::new(7, 10, 9, 1.38e-4).unwrap();
        let run = |threads: usize, planes: usize, projection: Projection| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            pool.install(|| {
                let gas = upflow(projection);
                let (mut ex, mut state, mut flow) = clustered_start(grid, [0.01, 0.43 / 0.97, 0.0], planes);
                let mut reports = Vec::new();
                for step in 1..=6 {
                    clusters(&grid, step, -0.1, &mut ex);
                    let report = flow.step(&mut state, &ex, &gas, 1e-5, true).unwrap();
                    reports.push(FlowReport { timers: FlowTimers::default(), ..report });
                }
                let coupling = flow.held_fields(&state);
                let handed = (coupling.velocity.clone(), coupling.pressure.to_vec(), coupling.mean_gradient);
                let momentum = flow.momentum(&state, 0.97);
                (state, reports, handed, momentum)
            })
        };
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for projection in Projection::ALL {
            let reference = run(1, 9, projection);
            for (threads, planes) in [(2, 1), (3, 2), (2, 4), (1, 3), (3, 9)] {
                let other = run(threads, planes, projection);
                let what = format!("{projection:?}, {threads} threads, blocks of {planes} planes");
                for a in 0..3 {
                    assert_eq!(bits(&reference.0.vel[a]), bits(&other.0.vel[a]), "{what}: velocity {a}");
                    assert_eq!(bits(&reference.2 .0[a]), bits(&other.2 .0[a]), "{what}: coupling velocity {a}");
                }
                assert_eq!(bits(&reference.0.pressure), bits(&other.0.pressure), "{what}: pressure");
                assert_eq!(bits(&reference.2 .1), bits(&other.2 .1), "{what}: coupling pressure");
                assert_eq!(reference.0.mean_gradient.to_bits(), other.0.mean_gradient.to_bits(), "{what}");
                assert_eq!(reference.1, other.1, "{what}: reports");
                assert_eq!(bits(&reference.3), bits(&other.3), "{what}: momentum");
            }
        }
    }

    /// Gas at `velocity` over the clusters' first step, its fraction theirs, and a flow in
    /// blocks of `planes` planes.
    fn clustered_start(grid: PeriodicGrid, velocity: [f64; 3], planes: usize) -> (Exchange, GasState, Flow) {
        let mut ex = Exchange::empty(grid.len());
        clusters(&grid, 0, -0.1, &mut ex);
        let mut state = GasState::uniform(&grid, 0.97, velocity, 0.0);
        state.eps.copy_from_slice(&ex.eps);
        (ex, state, Flow::with_block_planes(grid, planes).unwrap())
    }

    /// Processes as threads for the spread tests: every call posts this process's
    /// values to the others through shared mailboxes.
    struct ThreadSpread {
        rank: usize,
        size: usize,
        shared: std::sync::Arc<(std::sync::Mutex<Vec<Vec<Vec<f64>>>>, std::sync::Barrier)>,
    }

    impl ThreadSpread {
        fn group(size: usize) -> Vec<Self> {
            let boxes = std::sync::Mutex::new(vec![vec![Vec::new(); size]; size]);
            let shared = std::sync::Arc::new((boxes, std::sync::Barrier::new(size)));
            (0..size).map(|rank| Self { rank, size, shared: shared.clone() }).collect()
        }

        /// Sends `outgoing[r]` to process r; returns what each sent here.
        fn post(&self, outgoing: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
            let (boxes, barrier) = &*self.shared;
            boxes.lock().unwrap()[self.rank] = outgoing;
            barrier.wait();
            let received = boxes.lock().unwrap().iter().map(|from| from[self.rank].clone()).collect();
            barrier.wait();
            received
        }
    }

    impl Spread for ThreadSpread {
        fn rank(&self) -> usize {
            self.rank
        }
        fn size(&self) -> usize {
            self.size
        }
        fn share(&mut self, fields: &mut [&mut [f64]], unit: usize, parts: &[std::ops::Range<usize>]) {
            let runs: Vec<Vec<_>> = (0..self.size).map(|r| vec![parts[r].start * unit..parts[r].end * unit]).collect();
            let len = fields[0].len();
            let clip = |v: &Vec<std::ops::Range<usize>>| v.iter().map(|r| r.start.min(len)..r.end.min(len)).collect();
            let send: Vec<Vec<_>> =
                (0..self.size).map(|r| if r == self.rank { Vec::new() } else { clip(&runs[self.rank]) }).collect();
            let receive: Vec<Vec<_>> =
                (0..self.size).map(|r| if r == self.rank { Vec::new() } else { clip(&runs[r]) }).collect();
            self.swap(fields, &send, &receive);
        }
        fn swap(
            &mut self,
            fields: &mut [&mut [f64]],
            send: &[Vec<std::ops::Range<usize>>],
            receive: &[Vec<std::ops::Range<usize>>],
        ) {
            let outgoing = send
                .iter()
                .map(|runs| fields.iter().flat_map(|f| runs.iter().flat_map(|run| f[run.clone()].to_vec())).collect())
                .collect();
            for (r, theirs) in self.post(outgoing).into_iter().enumerate() {
                let mut values = theirs.into_iter();
                for f in fields.iter_mut() {
                    for run in &receive[r] {
                        for x in &mut f[run.clone()] {
                            *x = values.next().unwrap();
                        }
                    }
                }
                assert!(values.next().is_none(), "process {r} sent more than was asked");
            }
        }
        fn swap_complex(
            &mut self,
            field: &mut [super::super::blocks::Complex<f64>],
            send: &[Vec<std::ops::Range<usize>>],
            receive: &[Vec<std::ops::Range<usize>>],
        ) {
            let mut re: Vec<f64> = field.iter().map(|c| c.re).collect();
            let mut im: Vec<f64> = field.iter().map(|c| c.im).collect();
            self.swap(&mut [&mut re, &mut im], send, receive);
            for (c, (re, im)) in field.iter_mut().zip(re.into_iter().zip(im)) {
                *c = super::super::blocks::Complex::new(re, im);
            }
        }
        fn max(&mut self, values: &mut [f64]) {
            let all = self.post(vec![values.to_vec(); self.size]);
            for (a, v) in values.iter_mut().enumerate() {
                *v = all.iter().map(|w| w[a]).fold(f64::NEG_INFINITY, f64::max);
            }
        }
    }

    /// The gas step spread over 2-7 processes (more than the grid has blocks, too) gives
    /// each process one process's bits on its own planes, and the mean gradient, summed
    /// momentum and health check whole; on a grid of odd ny, and with the exact
    /// projection, every process takes the whole step. Leave out a halo swap or a
    /// transpose and it does not.
    #[test]
    fn a_spread_step_gives_every_process_the_bits_of_one() {
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (nx, ny, nz) in [(7, 10, 9), (6, 9, 8)] {
            let grid = PeriodicGrid::new(nx, ny, nz, 1.38e-4).unwrap();
            for projection in Projection::ALL {
                let gas = upflow(projection);
                // The bits of planes `planes` of the fields, and of the whole-valued results.
                let run = |spread: &mut dyn Spread, planes: std::ops::Range<usize>| {
                    let (mut ex, mut state, mut flow) = clustered_start(grid, [0.03, 0.43 / 0.97, -0.02], 2);
                    let mut b = Vec::new();
                    for step in 1..=5 {
                        clusters(&grid, step, -0.1, &mut ex);
                        let r = flow.step_spread(&mut state, &ex, &gas, 1e-5, step % 2 == 1, spread).unwrap();
                        b.extend(r.momentum.into_iter().flatten().map(f64::to_bits));
                        if let Some(c) = r.check {
                            b.extend([c.superficial_velocity, c.fastest, c.cfl, c.continuity_error].map(f64::to_bits));
                        }
                        b.push(r.pressure.relative_residual.to_bits());
                    }
                    let cells = planes.start * nx * ny..planes.end * nx * ny;
                    for f in state.vel.iter().chain([&state.pressure, &state.eps]) {
                        b.extend(bits(&f[cells.clone()]));
                    }
                    b.push(state.mean_gradient.to_bits());
                    b
                };
                let flow = Flow::with_block_planes(grid, 2).unwrap();
                for size in [2, 3, 7] {
                    let planes = if flow.spreads(projection) { flow.plane_parts(size) } else { vec![0..nz; size] };
                    let got: Vec<Vec<u64>> = std::thread::scope(|scope| {
                        let handles: Vec<_> = ThreadSpread::group(size)
                            .into_iter()
                            .zip(planes.clone())
                            .map(|(mut spread, own)| scope.spawn(move || run(&mut spread, own)))
                            .collect();
                        handles.into_iter().map(|h| h.join().unwrap()).collect()
                    });
                    for (rank, got) in got.iter().enumerate() {
                        let one = run(&mut Alone, planes[rank].clone());
                        assert!(
                            *got == one,
                            "{nx}x{ny}x{nz} {projection:?}: process {rank} of {size} differs from one process"
                        );
                    }
                }
            }
        }
    }

    /// The predictor's AVX2 build gives the baseline's bits (trivially so on a CPU
    /// without AVX2, where both are the baseline).
    #[test]
    fn the_avx2_predictor_gives_the_baseline_bits() {
        let grid = PeriodicGrid::new(13, 10, 6, 1.38e-4).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for projection in Projection::ALL {
            let run = |avx2: bool| {
                let gas = upflow(projection);
                let (mut ex, mut state, mut flow) = clustered_start(grid, [0.03, 0.43 / 0.97, -0.02], 2);
                flow.avx2 = avx2 && Flow::cpu_has_avx2();
                for step in 1..=5 {
                    clusters(&grid, step, -0.1, &mut ex);
                    flow.step(&mut state, &ex, &gas, 1e-5, false).unwrap();
                }
                state
            };
            let (wide, baseline) = (run(true), run(false));
            for a in 0..3 {
                assert_eq!(bits(&wide.vel[a]), bits(&baseline.vel[a]), "{projection:?}: velocity {a}");
            }
            assert_eq!(bits(&wide.pressure), bits(&baseline.pressure), "{projection:?}: pressure");
        }
    }

    /// The health check only measures: steps without it leave the same bits, and the
    /// momentum the split correction sums on the way is [`Flow::momentum`]'s, bit for bit.
    #[test]
    fn unchecked_steps_change_nothing_and_the_summed_momentum_is_exact() {
        let grid = PeriodicGrid::new(7, 10, 9, 1.38e-4).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for projection in Projection::ALL {
            let run = |check: &dyn Fn(usize) -> bool| {
                let gas = upflow(projection);
                let (mut ex, mut state, mut flow) = clustered_start(grid, [0.01, 0.43 / 0.97, -0.02], 2);
                for step in 1..=6 {
                    clusters(&grid, step, -0.1, &mut ex);
                    let report = flow.step(&mut state, &ex, &gas, 1e-5, check(step)).unwrap();
                    assert_eq!(report.check.is_some(), check(step));
                    let summed = report.momentum.map(|m| m.map(f64::to_bits));
                    let expected = flow.momentum(&state, 0.97).map(f64::to_bits);
                    match projection {
                        Projection::Split => assert_eq!(summed, Some(expected), "step {step}"),
                        Projection::Exact => assert_eq!(summed, None),
                    }
                }
                state
            };
            let (every, never, some) = (run(&|_| true), run(&|_| false), run(&|step| step % 3 == 0));
            for other in [&never, &some] {
                for a in 0..3 {
                    assert_eq!(bits(&every.vel[a]), bits(&other.vel[a]), "{projection:?}: velocity {a}");
                }
                assert_eq!(bits(&every.pressure), bits(&other.pressure), "{projection:?}: pressure");
                assert_eq!(bits(&every.eps), bits(&other.eps), "{projection:?}: gas fraction");
                assert_eq!(every.mean_gradient.to_bits(), other.mean_gradient.to_bits());
            }
        }
    }
}
