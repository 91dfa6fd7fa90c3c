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
use riser_kernels::coupling::Scheme;
use riser_kernels::coupling::{Coupling, CouplingScratch, Packing};
use riser_kernels::drag::GasProperties;
use riser_kernels::gas::blocks::{pairwise_sum, Alone, Spread};
use riser_kernels::gas::flow::{Exchange, Flow, FlowReport, FlowTimers, GasParameters, GasState, CHECK_INTERVAL};
use riser_kernels::gas::poisson::{PeriodicGrid, SolveError};
use riser_kernels::Particles;
use std::ops::Range;
use std::time::{Duration, Instant};

/// Columns of [`GasPhase::particle_sums`] per plane: momentum (3), magnitude, mass.
const PARTICLE_SUMS: usize = 5;

/// The particles' sums a fluid step's momentum ledger compares.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ParticleSums {
    /// Σ m v [kg m/s].
    pub momentum: [f64; 3],
    /// Σ m (|v_x| + |v_y| + |v_z|) [kg m/s]: the momentum's round-off scale.
    pub magnitude: f64,
    /// Σ m [kg].
    pub mass: f64,
}

/// Why a fluid step failed.
#[derive(Clone, Debug, PartialEq)]
pub enum GasError {
    /// The grid could not be set up.
    Grid(SolveError),
    /// A pressure solve failed; `tolerance` and `max_iterations` are the run's settings.
    Solver { error: SolveError, tolerance: f64, max_iterations: usize },
    /// A health check found the gas faster than its explicit convection allows.
    Courant { cfl: f64, fastest: f64, dt: f64, cell_size: f64 },
}

/// Courant number above which the explicit convection is no longer stable: a health
/// check past it stops the run (scene loading asks for [`crate::scene::FLUID_CFL`] at the
/// speed it expects).
pub const COURANT_LIMIT: f64 = 1.0;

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
            Self::Courant { cfl, fastest, dt, cell_size } => write!(
                f,
                "gas unstable: the fastest face velocity {fastest:.4e} m/s gives a Courant number {cfl:.3} at gas.dt = \
                 {dt:e} s and gas.cell_size = {cell_size:.4e} m, above the {COURANT_LIMIT} its explicit convection \
                 allows; reduce gas.dt below {:.3e} s (CFL {} at this speed)",
                crate::scene::FLUID_CFL * cell_size / fastest,
                crate::scene::FLUID_CFL
            ),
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
    /// Σ |momentum| of gas and particles before the step plus Σ |external|, the scale of round-off.
    pub scale: f64,
}

impl Ledger {
    /// The step's residual |change − external| (largest axis) relative to the momentum
    /// scale: round-off (≲ 1e-13) when the exchange balances, 0 before any fluid step.
    #[must_use]
    pub fn residual(&self) -> f64 {
        let worst = (0..3).map(|a| (self.change[a] - self.external[a]).abs()).fold(0.0, f64::max);
        if self.scale > 0.0 {
            worst / self.scale
        } else {
            worst
        }
    }
}

/// Where the fluid steps' time went, summed since the phase was built or the
/// simulation's timers were last reset, with the pressure solves' iteration counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct GasTimers {
    /// Particles -> cells: ε, K and M.
    pub deposit: Duration,
    /// The gas step's own stages (predictor, pressure solve, correction, flux, checks).
    pub flow: FlowTimers,
    /// Cells -> particles: the held drag and pressure-gradient accelerations.
    pub interpolate: Duration,
    /// Fluid steps timed.
    pub fluid_steps: u64,
    /// PCG iterations of the pressure solves (0 for the split projection's FFT).
    pub pressure_iterations: u64,
    /// PCG iterations of the exact projection's flux-constraint solves.
    pub flux_iterations: u64,
}

impl GasTimers {
    /// All of the fluid steps' time.
    #[must_use]
    pub fn total(&self) -> Duration {
        self.deposit + self.flow.total() + self.interpolate
    }

    /// The stages in the order of a fluid step, with their names.
    #[must_use]
    pub fn stages(&self) -> [(&'static str, Duration); 7] {
        let f = &self.flow;
        [
            ("deposit", self.deposit),
            ("predictor", f.predictor),
            ("pressure solve", f.pressure),
            ("correction", f.correction),
            ("flux constraint", f.flux),
            ("gas checks", f.diagnostics),
            ("interpolation", self.interpolate),
        ]
    }

    /// Pressure-solve iterations per fluid step (both solves of the exact projection).
    #[must_use]
    pub fn iterations_per_step(&self) -> f64 {
        (self.pressure_iterations + self.flux_iterations) as f64 / self.fluid_steps.max(1) as f64
    }
}

/// The gas fields, their solver and the coupling scratch.
pub struct GasPhase {
    pub spec: GasSpec,
    pub grid: PeriodicGrid,
    pub state: GasState,
    pub flow: Flow,
    pub params: GasParameters,
    exchange: Exchange,
    coupling: Coupling,
    scratch: CouplingScratch,
    pub last: Option<FlowReport>,
    /// Cells floored at `riser_kernels::coupling::MIN_GAS_FRACTION` in the last fluid step.
    pub packing: Packing,
    pub ledger: Ledger,
    /// The largest [`Ledger::residual`] of the fluid steps since this phase was built
    /// (a run's start or resume), for the run summary.
    pub worst_residual: f64,
    pub fluid_steps: u64,
    /// Stage times since the phase was built or last reset (not part of the state).
    pub timers: GasTimers,
    /// The gas momentum of the state as it stands, when known: the ledger's sum at a fluid
    /// step's end is the next one's start (a serial pass over every face saved). Cleared
    /// by whatever changes the fields outside a fluid step.
    momentum_now: Option<[f64; 3]>,
    /// The gas mass of the state as it stands, when known (as `momentum_now`).
    mass_now: Option<f64>,
    /// Scratch: ε's row sums (a spread step), the ledger's particle sums by plane.
    mass_rows: Vec<f64>,
    plane_sums: Vec<f64>,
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
            coupling: self.coupling,
            scratch: self.scratch.clone(),
            last: self.last,
            packing: self.packing,
            ledger: self.ledger,
            worst_residual: self.worst_residual,
            fluid_steps: self.fluid_steps,
            timers: self.timers,
            momentum_now: self.momentum_now,
            mass_now: self.mass_now,
            mass_rows: Vec::new(),
            plane_sums: Vec::new(),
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
            coupling: Coupling {
                grid,
                scheme: spec.coupling,
                drag: spec.drag,
                gas: GasProperties { density: spec.density, viscosity: spec.viscosity },
            },
            scratch: CouplingScratch::default(),
            last: None,
            packing: Packing::default(),
            ledger: Ledger::default(),
            worst_residual: 0.0,
            fluid_steps: 0,
            timers: GasTimers::default(),
            momentum_now: None,
            mass_now: None,
            mass_rows: Vec::new(),
            plane_sums: Vec::new(),
        })
    }

    /// Sets the gas fraction to the one the particles deposit, so that the first
    /// projection's d(ε)/dt is that of the particles' motion alone. (Left at the uniform
    /// mean, the first step saw (ε_deposited − ε̄)/Δt_f, about −5,500 1/s in every
    /// occupied cell, as a spurious continuity source that kicked the gas.) The gas
    /// velocity stays the uniform U/ε̄.
    pub fn deposit_gas_fraction(&mut self, p: &Particles, slots: &[u32]) {
        let dt = self.spec.dt;
        let _ = self.coupling.deposit(&self.state.vel, p, slots, dt, &mut self.exchange, &mut self.scratch);
        self.state.eps.copy_from_slice(&self.exchange.eps);
        self.momentum_now = None;
        self.mass_now = None;
    }

    /// Steps 1-3 of a fluid step: deposit, advance the gas by `dt`, and set each
    /// particle's held acceleration (the loops are `riser_kernels::coupling`'s). `slots`
    /// lists slots in id order (deposition sums run in id order, so they do not depend
    /// on storage order).
    pub fn advance(&mut self, p: &mut Particles, slots: &[u32], dt: f64) -> Result<(), GasError> {
        self.advance_spread(p, slots, dt, &mut Alone, None)
    }

    /// [`GasPhase::advance`] spread over processes: where [`GasPhase::spread_planes`]
    /// allows, each deposits into, advances and holds the gas forces of the particles in
    /// its own z-planes (`p` must hold every particle there), swapping halo planes
    /// between the passes; the fields are then valid on its planes and their halo only,
    /// and the other particles of `p` keep their held accelerations (the caller takes
    /// them from the processes whose planes hold them). Otherwise each takes the whole
    /// step with the whole system `p` and holds the gas forces of the particles `held`
    /// (all when `None`). The same bits as one process either way.
    pub fn advance_spread(
        &mut self,
        p: &mut Particles,
        slots: &[u32],
        dt: f64,
        spread: &mut dyn Spread,
        held: Option<&[u32]>,
    ) -> Result<(), GasError> {
        let planes = self.spread_planes(spread.size());
        let mut alone = Alone;
        let spread: &mut dyn Spread = if planes.is_some() { spread } else { &mut alone };
        let plane_cells = self.grid.nx * self.grid.ny;
        let own_cells = planes.as_ref().map(|planes| {
            let own = &planes[spread.rank()];
            own.start * plane_cells..own.end * plane_cells
        });
        let start = Instant::now();
        let coupling = self.coupling;
        // This process's cells' packing: its held forces take the floored path where its
        // own cells are floored (with the pressure shares it computed); the other path
        // gives the same bits where no cell is (a share of exactly 1).
        let own_packing = coupling.deposit_cells(
            &self.state.vel,
            p,
            slots,
            dt,
            &mut self.exchange,
            &mut self.scratch,
            own_cells.clone(),
        );
        self.packing = own_packing;
        if planes.is_some() {
            self.packing = self.packing_over(spread);
            let ex = &mut self.exchange;
            let [mx, my, mz] = &mut ex.drag_velocity;
            self.flow.swap_halos(&mut [&mut ex.eps, &mut ex.drag, mx, my, mz], spread);
        }
        let deposited = Instant::now();
        let (tolerance, max_iterations) = (self.params.tolerance, self.params.max_iterations);
        // The health check every CHECK_INTERVAL fluid steps from the phase's start (a
        // run's start or resume): it only measures, so the schedule changes no bits.
        let check = self.fluid_steps % CHECK_INTERVAL == 0;
        let report = self
            .flow
            .step_spread(&mut self.state, &self.exchange, &self.params, dt, check, spread)
            .map_err(|error| GasError::Solver { error, tolerance, max_iterations })?;
        let stepped = Instant::now();
        self.momentum_now = report.momentum;
        self.mass_now = Some(self.mass_over(spread, planes.as_deref()));
        self.last = Some(report);
        self.fluid_steps += 1;
        if let Some(health) = report.check {
            // Not `<=`, so that a NaN speed stops too.
            if !(health.cfl <= COURANT_LIMIT) {
                return Err(GasError::Courant {
                    cfl: health.cfl,
                    fastest: health.fastest,
                    dt,
                    cell_size: self.grid.dx,
                });
            }
        }
        // The fields the gas's drag and pressure forces acted with (for the split
        // projection u* and p'^n, G^n; see riser_kernels::gas::flow), so the ledger closes.
        // Spread, the particles of this process's planes (the caller takes the others');
        // not spread, its own packing is the whole one.
        let only = own_cells.map(|cells| self.scratch.slots_in_cells(cells)).or(held);
        coupling.hold_gas_forces_of(&self.flow.held_fields(&self.state), p, &self.scratch, &own_packing, only);
        let t = &mut self.timers;
        t.deposit += deposited - start;
        t.flow += report.timers;
        t.interpolate += stepped.elapsed();
        t.fluid_steps += 1;
        t.pressure_iterations += report.pressure.iterations as u64;
        t.flux_iterations += report.flux.map_or(0, |f| f.iterations as u64);
        Ok(())
    }

    /// The z-planes each of `size` processes owns in a spread fluid step, when this
    /// phase's steps spread over that many (several processes, particle-in-cell, and
    /// [`Flow::spreads`]); `None` when each takes the whole step.
    #[must_use]
    pub fn spread_planes(&self, size: usize) -> Option<Vec<Range<usize>>> {
        let spreads =
            size > 1 && self.coupling.scheme == Scheme::ParticleInCell && self.flow.spreads(self.params.projection);
        spreads.then(|| self.flow.plane_parts(size))
    }

    /// The processes' packings as one: the floored cells summed, the densest cell the
    /// first of the lowest gas fraction (processes in plane order, as one process's
    /// cell order).
    fn packing_over(&self, spread: &mut dyn Spread) -> Packing {
        let (rank, size) = (spread.rank(), spread.size());
        let mut all = vec![0.0; 3 * size];
        let mine = self.packing;
        let [i, j, k] = mine.densest_cell;
        all[3 * rank..3 * rank + 3].copy_from_slice(&[
            mine.floored_cells as f64,
            mine.densest_gas_fraction,
            self.grid.index(i, j, k) as f64,
        ]);
        spread.share(&mut [&mut all], 3, &(0..size).map(|r| r..r + 1).collect::<Vec<_>>());
        let mut packing = Packing { floored_cells: 0, densest_cell: [0; 3], densest_gas_fraction: f64::INFINITY };
        for theirs in all.chunks_exact(3) {
            packing.floored_cells += theirs[0] as usize;
            if theirs[1] < packing.densest_gas_fraction {
                packing.densest_gas_fraction = theirs[1];
                packing.densest_cell = self.grid.cell(theirs[2] as usize);
            }
        }
        packing
    }

    /// Gas mass [kg]: row sums of ε in index order folded by the fixed tree, each process
    /// summing the rows of its `planes` (all, alone) and sharing them.
    fn mass_over(&mut self, spread: &mut dyn Spread, planes: Option<&[Range<usize>]>) -> f64 {
        let g = self.grid;
        self.mass_rows.resize(g.ny * g.nz, 0.0);
        let own = planes.map_or(0..g.nz, |p| p[spread.rank()].clone());
        for row in own.start * g.ny..own.end * g.ny {
            self.mass_rows[row] = self.state.eps[row * g.nx..(row + 1) * g.nx].iter().sum();
        }
        if let Some(planes) = planes {
            spread.share(&mut [&mut self.mass_rows], g.ny, planes);
        }
        pairwise_sum(&self.mass_rows) * g.dx.powi(3) * self.spec.density
    }

    /// The momentum ledger's particle sums over `slots` of `p` (in id order). Each is
    /// summed per z-plane of the grid in id order and the planes folded by the fixed tree,
    /// so processes spreading the step ([`GasPhase::spread_planes`]) each sum the
    /// particles of their own planes and share the planes' sums, to the same bits.
    pub fn particle_sums(&mut self, p: &Particles, slots: &[u32], spread: &mut dyn Spread) -> ParticleSums {
        let g = self.grid;
        let planes = self.spread_planes(spread.size());
        let own = planes.as_ref().map_or(0..g.nz, |p| p[spread.rank()].clone());
        self.plane_sums.clear();
        self.plane_sums.resize(PARTICLE_SUMS * g.nz, 0.0);
        let mut columns = self.plane_sums.chunks_exact_mut(g.nz);
        let mut columns: [&mut [f64]; PARTICLE_SUMS] = std::array::from_fn(|_| columns.next().expect("a column"));
        for &k in slots {
            let k = k as usize;
            let plane = g.plane_of(p.z[k]);
            if !own.contains(&plane) {
                continue;
            }
            let (m, [vx, vy, vz]) = (1.0 / p.inv_mass[k], [p.vx[k], p.vy[k], p.vz[k]]);
            let [px, py, pz, magnitude, mass] = &mut columns;
            px[plane] += m * vx;
            py[plane] += m * vy;
            pz[plane] += m * vz;
            magnitude[plane] += (vx.abs() + vy.abs() + vz.abs()) * m;
            mass[plane] += m;
        }
        if let Some(planes) = &planes {
            spread.share(&mut columns, 1, planes);
        }
        let [px, py, pz, magnitude, mass] = columns.map(|c| pairwise_sum(c));
        ParticleSums { momentum: [px, py, pz], magnitude, mass }
    }

    /// Pressure-solve iterations of the last fluid step (both solves of the exact
    /// projection; 0 for the split), `None` before the first.
    #[must_use]
    pub fn last_iterations(&self) -> Option<usize> {
        self.last.map(|r| r.pressure.iterations + r.flux.map_or(0, |f| f.iterations))
    }

    /// Gas momentum [kg m/s] (sums in face order).
    #[must_use]
    pub fn momentum(&self) -> [f64; 3] {
        self.momentum_now.unwrap_or_else(|| self.flow.momentum(&self.state, self.spec.density))
    }

    /// The gas momentum, computed and kept until the fields change.
    pub fn momentum_kept(&mut self) -> [f64; 3] {
        let q = self.momentum();
        self.momentum_now = Some(q);
        q
    }

    /// The fields, for changing them outside a fluid step (tests of the health checks).
    pub fn state_mut(&mut self) -> &mut GasState {
        self.momentum_now = None;
        self.mass_now = None;
        &mut self.state
    }

    /// Gas mass [kg] and its weight's impulse rate [N] under `gravity`: the mass of the
    /// last fluid step (rows of ε folded by the fixed tree), or of the state as it stands.
    #[must_use]
    pub fn weight(&self, gravity: [f64; 3]) -> [f64; 3] {
        let mass = self.mass_now.unwrap_or_else(|| {
            let g = self.grid;
            let rows: Vec<f64> = self.state.eps.chunks_exact(g.nx).map(|row| row.iter().sum()).collect();
            pairwise_sum(&rows) * g.dx.powi(3) * self.spec.density
        });
        gravity.map(|g| mass * g)
    }
}
