//! The gas phase of a simulation and the fluid step that couples it to the particles
//! (design.md "One fluid step"):
//!
//! 1. deposit: particles -> cells: gas fraction ε^n, drag coefficient K, drag-weighted
//!    particle velocity M (particle state at t^n, gas velocity u^n for the slip);
//! 2. gas advance: predictor with implicit drag, projection, mean gradient for ⟨ε v⟩ = U;
//! 3. interpolate: cells -> particles: the drag and pressure-gradient acceleration,
//!    held over the DEM sub-steps;
//! 4. DEM sub-steps with the gas frozen, the last shortened to end on the fluid clock.
//!
//! Drag per particle uses f̃ = f_gp / (1 + Δt_f f_gp / m) on both sides: backward Euler
//! of the particle-gas relaxation over the fluid step, stable for any Δt_f. The force
//! it gives a particle, f̃ (u^{n+1}(x_p) - v_p^n), is exactly what the gas loses, so the
//! momentum ledger balances to round-off (a deviation from physics.md §6.3's
//! "current v_p in every sub-step", whose exchange does not balance per fluid step; the
//! difference is O(Δt_f/τ_p) ≈ 3e-4 here).

use crate::scene::{GasSpec, Scene};
use riser_kernels::coupling::{cell_gradient, cell_velocity, interpolate, interpolate_vector, weights, Weights};
use riser_kernels::drag::{particle_drag_coefficient, GasProperties};
use riser_kernels::gas::flow::{Exchange, Flow, FlowReport, GasParameters, GasState};
use riser_kernels::gas::poisson::{PeriodicGrid, SolveError};
use riser_kernels::Particles;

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

/// Why a fluid step failed.
#[derive(Clone, Debug, PartialEq)]
pub enum GasError {
    /// The grid could not be set up.
    Grid(SolveError),
    /// A pressure solve failed; `tolerance` and `max_iterations` are the run's settings.
    Solver { error: SolveError, tolerance: f64, max_iterations: usize },
}

impl std::fmt::Display for GasError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Grid(e) => write!(f, "gas grid: {e}"),
            Self::Solver { error, tolerance, max_iterations } => {
                write!(f, "gas pressure solve failed, the run stops rather than continue with an unsolved pressure: {error}; ")?;
                match error {
                    SolveError::NotConverged { stalled: true, .. } => write!(
                        f,
                        "the residual stalled at the round-off floor, so gas.pressure_tolerance = {tolerance:e} cannot \
                         be reached: loosen gas.pressure_tolerance (1e-8 to 1e-10 is usual)"
                    ),
                    SolveError::NotConverged { .. } if *tolerance < 1e-14 => write!(
                        f,
                        "gas.pressure_tolerance = {tolerance:e} is below what double-precision round-off can reach \
                         (about 1e-14 at best): loosen gas.pressure_tolerance (1e-8 to 1e-10 is usual)"
                    ),
                    SolveError::NotConverged { .. } => write!(
                        f,
                        "raise gas.pressure_max_iterations (now {max_iterations}) or loosen gas.pressure_tolerance \
                         (now {tolerance:e}); dense clusters raise the iteration count (physics.md 7.3), and a \
                         smaller gas.dt lowers it"
                    ),
                    _ => write!(f, "the gas state is not usable: reduce gas.dt (and time.dt)"),
                }
            }
        }
    }
}

impl std::error::Error for GasError {}

/// Momentum of the last fluid step, for the ledger [kg m/s].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Ledger {
    /// Gas + particle momentum change over the step.
    pub change: [f64; 3],
    /// Impulse of the external forces over the step (mean gradient, gravity on both).
    pub external: [f64; 3],
    /// Σ |momentum| of gas and particles, the scale of round-off.
    pub scale: f64,
}

/// The gas fields, their solver and the coupling scratch.
pub struct GasPhase {
    pub spec: GasSpec,
    pub grid: PeriodicGrid,
    pub state: GasState,
    pub flow: Flow,
    pub params: GasParameters,
    exchange: Exchange,
    /// Per id: the particle's drag coefficient f̃ of this step [kg/s].
    coefficient: Vec<f64>,
    /// Per cell, when some cell is floored: (1 - ε)/φ_deposited, the share of their own
    /// volume its particles' pressure forces act on (1 elsewhere).
    pressure_share: Vec<f64>,
    pub last: Option<FlowReport>,
    /// Cells floored at [`MIN_GAS_FRACTION`] in the last fluid step.
    pub packing: Packing,
    pub ledger: Ledger,
    pub fluid_steps: u64,
}

impl Clone for GasPhase {
    fn clone(&self) -> Self {
        Self {
            spec: self.spec,
            grid: self.grid,
            state: self.state.clone(),
            flow: Flow::new(self.grid).expect("the grid was valid when first built"),
            params: self.params,
            exchange: self.exchange.clone(),
            coefficient: self.coefficient.clone(),
            pressure_share: self.pressure_share.clone(),
            last: self.last,
            packing: self.packing,
            ledger: self.ledger,
            fluid_steps: self.fluid_steps,
        }
    }
}

impl std::fmt::Debug for GasPhase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("GasPhase").field("spec", &self.spec).field("grid", &self.grid).finish_non_exhaustive()
    }
}

impl GasPhase {
    /// The scene's gas at its initial state: uniform interstitial velocity U/ε̄_g in +y,
    /// p' = 0, G = 0 (physics.md §1).
    pub fn new(scene: &Scene, spec: GasSpec) -> Result<Self, GasError> {
        let [nx, ny, nz] = spec.cells(scene.box_size);
        let grid = PeriodicGrid::new(nx, ny, nz, spec.cell_size).map_err(GasError::Grid)?;
        let mean_eps = 1.0 - scene.solid_fraction();
        let u = spec.superficial_velocity.unwrap_or(0.0) / mean_eps;
        let state = GasState::uniform(&grid, mean_eps, [0.0, u, 0.0], 0.0);
        let params = GasParameters {
            density: spec.density,
            viscosity: spec.viscosity,
            gravity: scene.gravity.unwrap_or([0.0; 3]),
            superficial_velocity: spec.superficial_velocity,
            tolerance: spec.pressure_tolerance,
            max_iterations: scene.pressure_max_iterations,
            projection: spec.projection,
        };
        let cells = grid.nx * grid.ny * grid.nz;
        Ok(Self {
            spec,
            grid,
            state,
            flow: Flow::new(grid).map_err(GasError::Grid)?,
            params,
            exchange: Exchange::empty(cells),
            coefficient: Vec::new(),
            pressure_share: Vec::new(),
            last: None,
            packing: Packing::default(),
            ledger: Ledger::default(),
            fluid_steps: 0,
        })
    }

    fn weights(&self, p: &Particles, k: usize) -> Weights {
        weights(&self.grid, self.spec.coupling, [p.x[k], p.y[k], p.z[k]])
    }

    /// Steps 1-3 of a fluid step: deposit, advance the gas by `dt`, and set each
    /// particle's held acceleration. `slots` lists slots in id order (deposition sums
    /// run in id order, so they do not depend on storage order).
    pub fn advance(&mut self, p: &mut Particles, slots: &[u32], dt: f64) -> Result<(), GasError> {
        let volume = self.grid.dx.powi(3);
        let gas = GasProperties { density: self.spec.density, viscosity: self.spec.viscosity };
        let cells = self.exchange.eps.len();
        // 1. Deposit volume, then drag with the slip against the gas at t^n.
        let mut solid = vec![0.0; cells];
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
                packing.densest_cell = self.grid.cell(c);
            }
            packing.floored_cells += usize::from(eps < MIN_GAS_FRACTION);
            // Not `max`, which would turn a NaN (from a non-finite particle) into the floor.
            self.exchange.eps[c] = if eps < MIN_GAS_FRACTION { MIN_GAS_FRACTION } else { eps };
        }
        self.packing = packing;
        if packing.floored_cells > 0 {
            self.pressure_share.clear();
            // Only floored cells (where s/V > 1 - MIN_GAS_FRACTION > 0) share; the rest
            // keep exactly their own volume.
            let cap = (1.0 - MIN_GAS_FRACTION) * volume;
            self.pressure_share.extend(solid.iter().map(|&s| if s > cap { cap / s } else { 1.0 }));
        }
        self.exchange.drag.fill(0.0);
        for m in &mut self.exchange.drag_velocity {
            m.fill(0.0);
        }
        self.coefficient.resize(p.len(), 0.0);
        for (id, &k) in slots.iter().enumerate() {
            let k = k as usize;
            let w = self.weights(p, k);
            let eps = interpolate(&w, |c| self.exchange.eps[c]);
            let ug = interpolate_vector(&w, |c| cell_velocity(&self.grid, &self.state.vel, c));
            let v = [p.vx[k], p.vy[k], p.vz[k]];
            let slip = ((ug[0] - v[0]).powi(2) + (ug[1] - v[1]).powi(2) + (ug[2] - v[2]).powi(2)).sqrt();
            let f = particle_drag_coefficient(self.spec.drag, &gas, 2.0 * p.radius[k], eps, slip);
            let f = f / (1.0 + dt * f * p.inv_mass[k]);
            self.coefficient[id] = f;
            for (c, weight) in w.iter() {
                self.exchange.drag[c] += weight * f / volume;
                for a in 0..3 {
                    self.exchange.drag_velocity[a][c] += weight * f * v[a] / volume;
                }
            }
        }
        // 2. The gas.
        let (tolerance, max_iterations) = (self.params.tolerance, self.params.max_iterations);
        let report = self
            .flow
            .step(&mut self.state, &self.exchange, &self.params, dt)
            .map_err(|error| GasError::Solver { error, tolerance, max_iterations })?;
        self.last = Some(report);
        self.fluid_steps += 1;
        // 3. Held accelerations: drag against the new gas velocity, -V_p ∇p' + V_p G ŷ.
        for c in [&mut p.ax, &mut p.ay, &mut p.az] {
            c.resize(slots.len(), 0.0);
        }
        // The fields the gas's drag and pressure forces acted with (for the split
        // projection u* and p'^n, G^n; see riser_kernels::gas::flow), so the ledger closes.
        let coupled = self.flow.coupling(&self.state);
        let g = coupled.mean_gradient;
        let floored = self.packing.floored_cells > 0;
        for (id, &k) in slots.iter().enumerate() {
            let k = k as usize;
            let w = self.weights(p, k);
            let ug = interpolate_vector(&w, |c| cell_velocity(&self.grid, coupled.velocity, c));
            let vp = std::f64::consts::PI / 6.0 * (2.0 * p.radius[k]).powi(3);
            // (-∇p' + G ŷ) V_p, with V_p shared out in floored cells (see MIN_GAS_FRACTION);
            // the unfloored path is kept separate so its bits do not change.
            let (grad, lift) = if floored {
                let share = &self.pressure_share;
                let grad = interpolate_vector(&w, |c| {
                    cell_gradient(&self.grid, coupled.pressure, c).map(|x| share[c] * x)
                });
                (grad, vp * g * interpolate(&w, |c| share[c]))
            } else {
                (interpolate_vector(&w, |c| cell_gradient(&self.grid, coupled.pressure, c)), vp * g)
            };
            let f = self.coefficient[id];
            let v = [p.vx[k], p.vy[k], p.vz[k]];
            let force = [0, 1, 2].map(|a| f * (ug[a] - v[a]) - vp * grad[a] + if a == 1 { lift } else { 0.0 });
            p.ax[k] = force[0] * p.inv_mass[k];
            p.ay[k] = force[1] * p.inv_mass[k];
            p.az[k] = force[2] * p.inv_mass[k];
        }
        Ok(())
    }

    /// Gas momentum [kg m/s].
    #[must_use]
    pub fn momentum(&self) -> [f64; 3] {
        self.flow.momentum(&self.state, self.spec.density)
    }

    /// Gas mass [kg] and its weight's impulse rate [N] under `gravity`.
    #[must_use]
    pub fn weight(&self, gravity: [f64; 3]) -> [f64; 3] {
        let mass = self.state.eps.iter().sum::<f64>() * self.grid.dx.powi(3) * self.spec.density;
        gravity.map(|g| mass * g)
    }
}
