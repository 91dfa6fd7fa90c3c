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
//! - Projection with the consistent coefficient C_f = ε_f / a_f, a_f = ε_f ρ/Δt + K_f,
//!   then the mean gradient G chosen so that ⟨ε v⟩ = U exactly (a Lagrange multiplier,
//!   physics.md §7.2 step 3), with a second pressure solve.
//!
//! Layout: cell c = (k ny + j) nx + i; `vel[a][c]` is velocity component a on the face
//! between cell c and its +a neighbour; scalars at cell centres.

use super::poisson::{PeriodicGrid, PoissonSolver, SolveError, SolveReport};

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
    /// Relative residual of the pressure solves.
    pub tolerance: f64,
    /// Iteration limit of the pressure solves.
    pub max_iterations: usize,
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
    /// New gas fraction ε^n.
    pub eps: Vec<f64>,
    /// Drag coefficient per volume K [kg/(m³ s)].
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

/// What one fluid step did.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FlowReport {
    pub pressure: SolveReport,
    /// The flux-constraint solve, when the superficial velocity is held.
    pub flux: Option<SolveReport>,
    /// Largest |velocity| Δt / Δ after the step.
    pub cfl: f64,
    /// max |∇·(ε u) + ∂ε/∂t| Δt after the step (dimensionless).
    pub continuity_error: f64,
}

/// Periodic neighbour tables: `plus[a][c]` and `minus[a][c]` are the cells next to c
/// along axis a (built once; the step reads them instead of dividing indices).
#[derive(Clone, Debug)]
struct Index {
    plus: [Vec<u32>; 3],
    minus: [Vec<u32>; 3],
}

impl Index {
    fn new(n: [usize; 3]) -> Self {
        let cells = n[0] * n[1] * n[2];
        let table = |a: usize, d: isize| -> Vec<u32> {
            (0..cells)
                .map(|c| {
                    let mut x = [c % n[0], (c / n[0]) % n[1], c / (n[0] * n[1])];
                    let m = n[a] as isize;
                    x[a] = ((x[a] as isize + d).rem_euclid(m)) as usize;
                    ((x[2] * n[1] + x[1]) * n[0] + x[0]) as u32
                })
                .collect()
        };
        Self { plus: [table(0, 1), table(1, 1), table(2, 1)], minus: [table(0, -1), table(1, -1), table(2, -1)] }
    }

    /// Cell c moved by `d` ∈ {-1, 1, 2} cells along axis `a` (periodic).
    #[inline]
    fn shift(&self, c: usize, a: usize, d: isize) -> usize {
        match d {
            1 => self.plus[a][c] as usize,
            -1 => self.minus[a][c] as usize,
            2 => self.plus[a][self.plus[a][c] as usize] as usize,
            _ => unreachable!("shifts of -1, 1 or 2 cells only"),
        }
    }
}

/// Linear upwind value transported across a face with mass flux `flux`, from the
/// upstream pair (`up`, `up_up`) or the downstream pair.
#[inline]
fn upwind(flux: f64, up: f64, up_up: f64, down: f64, down_down: f64) -> f64 {
    if flux >= 0.0 {
        1.5 * up - 0.5 * up_up
    } else {
        1.5 * down - 0.5 * down_down
    }
}

/// Scratch of a fluid step, allocated once.
pub struct Flow {
    pub grid: PeriodicGrid,
    solver: PoissonSolver,
    idx: Index,
    star: [Vec<f64>; 3],
    coeff: [Vec<f64>; 3],
    op: [Vec<f64>; 3],
    rhs: Vec<f64>,
    phi: Vec<f64>,
    psi: Vec<f64>,
    divergence: Vec<f64>,
}

impl Flow {
    /// Scratch for `grid`.
    pub fn new(grid: PeriodicGrid) -> Result<Self, SolveError> {
        let n = grid.nx * grid.ny * grid.nz;
        let col = || vec![0.0; n];
        Ok(Self {
            solver: PoissonSolver::new(grid)?,
            idx: Index::new([grid.nx, grid.ny, grid.nz]),
            grid,
            star: [col(), col(), col()],
            coeff: [col(), col(), col()],
            op: [col(), col(), col()],
            rhs: col(),
            phi: col(),
            psi: col(),
            divergence: col(),
        })
    }

    /// Cell count.
    #[must_use]
    pub fn cells(&self) -> usize {
        self.rhs.len()
    }

    /// Advances `state` by `dt` with the exchange fields `ex` (ε^n, K, M).
    pub fn step(
        &mut self,
        state: &mut GasState,
        ex: &Exchange,
        gas: &GasParameters,
        dt: f64,
    ) -> Result<FlowReport, SolveError> {
        let n = self.cells();
        let h = self.grid.dx;
        let (rho, mu) = (gas.density, gas.viscosity);
        let idx = &self.idx;
        let face = |f: &[f64], c: usize, a: usize| 0.5 * (f[c] + f[idx.shift(c, a, 1)]);

        // Cell divergence of the old velocity, for the viscous term.
        for c in 0..n {
            self.divergence[c] = (0..3).map(|b| state.vel[b][c] - state.vel[b][idx.shift(c, b, -1)]).sum::<f64>() / h;
        }

        // Predictor.
        for a in 0..3 {
            for c in 0..n {
                let u = &state.vel[a];
                let eps_old = face(&state.eps, c, a);
                let eps_new = face(&ex.eps, c, a);
                let mut convection = 0.0;
                for b in 0..3 {
                    convection +=
                        (self.flux(state, a, b, c, rho) - self.flux(state, a, b, idx.shift(c, b, -1), rho)) / h;
                }
                let mut laplacian = -6.0 * u[c];
                for b in 0..3 {
                    laplacian += u[idx.shift(c, b, 1)] + u[idx.shift(c, b, -1)];
                }
                let viscous = mu * laplacian / (h * h)
                    + mu / 3.0 * (self.divergence[idx.shift(c, a, 1)] - self.divergence[c]) / h;
                let grad_p = (state.pressure[idx.shift(c, a, 1)] - state.pressure[c]) / h;
                let mut body = eps_new * rho * gas.gravity[a] - eps_new * grad_p;
                if a == 1 {
                    body += eps_new * state.mean_gradient;
                }
                let drag = face(&ex.drag, c, a);
                let implicit = eps_new * rho / dt + drag;
                let explicit =
                    eps_old * rho / dt * u[c] - convection + viscous + body + face(&ex.drag_velocity[a], c, a);
                self.star[a][c] = explicit / implicit;
                self.coeff[a][c] = eps_new / implicit;
                self.op[a][c] = eps_new * self.coeff[a][c];
            }
        }

        // Pressure correction: ∇·(ε C ∇φ) = ∇·(ε u*) + (ε^n - ε^{n-1})/Δt.
        for c in 0..n {
            let mut div = 0.0;
            for b in 0..3 {
                let m = idx.shift(c, b, -1);
                div += (face(&ex.eps, c, b) * self.star[b][c] - face(&ex.eps, m, b) * self.star[b][m]) / h;
            }
            self.rhs[c] = div + (ex.eps[c] - state.eps[c]) / dt;
        }
        self.phi.fill(0.0);
        let [ox, oy, oz] = &self.op;
        let pressure = self.solver.solve(ox, oy, oz, &self.rhs, &mut self.phi, gas.tolerance, gas.max_iterations)?;
        for a in 0..3 {
            for c in 0..n {
                let grad = (self.phi[idx.shift(c, a, 1)] - self.phi[c]) / h;
                state.vel[a][c] = self.star[a][c] - self.coeff[a][c] * grad;
            }
        }
        for c in 0..n {
            state.pressure[c] += self.phi[c];
        }

        // Mean-flux constraint: G += ΔG with ⟨ε v⟩ = U; a uniform gradient increment is
        // projected too, ∇·(ε C ∇ψ) = ∇·(ε C ŷ).
        let mut flux = None;
        if let Some(target) = gas.superficial_velocity {
            for c in 0..n {
                let m = idx.shift(c, 1, -1);
                self.rhs[c] = (face(&ex.eps, c, 1) * self.coeff[1][c] - face(&ex.eps, m, 1) * self.coeff[1][m]) / h;
            }
            self.psi.fill(0.0);
            let [ox, oy, oz] = &self.op;
            flux = Some(self.solver.solve(ox, oy, oz, &self.rhs, &mut self.psi, gas.tolerance, gas.max_iterations)?);
            let (mut now, mut per_unit) = (0.0, 0.0);
            for c in 0..n {
                let eps_f = face(&ex.eps, c, 1);
                let dpsi = (self.psi[idx.shift(c, 1, 1)] - self.psi[c]) / h;
                now += eps_f * state.vel[1][c];
                per_unit += eps_f * self.coeff[1][c] * (1.0 - dpsi);
            }
            let delta = (target - now / n as f64) / (per_unit / n as f64);
            for a in 0..3 {
                for c in 0..n {
                    let dpsi = (self.psi[idx.shift(c, a, 1)] - self.psi[c]) / h;
                    let unit = if a == 1 { 1.0 } else { 0.0 };
                    state.vel[a][c] += delta * self.coeff[a][c] * (unit - dpsi);
                }
            }
            for c in 0..n {
                state.pressure[c] += delta * self.psi[c];
            }
            state.mean_gradient += delta;
        }

        // Diagnostics: continuity residual and CFL.
        let mut continuity = 0.0f64;
        let mut fastest = 0.0f64;
        for c in 0..n {
            let mut div = 0.0;
            for b in 0..3 {
                let m = idx.shift(c, b, -1);
                div += (face(&ex.eps, c, b) * state.vel[b][c] - face(&ex.eps, m, b) * state.vel[b][m]) / h;
                fastest = fastest.max(state.vel[b][c].abs());
            }
            continuity = continuity.max(((div + (ex.eps[c] - state.eps[c]) / dt) * dt).abs());
        }
        state.eps.copy_from_slice(&ex.eps);
        Ok(FlowReport { pressure, flux, cfl: fastest * dt / h, continuity_error: continuity })
    }

    /// Convective flux of momentum component `a` in direction `b`: for b = a at the
    /// centre of cell `shift(c, a, 1)`... expressed so that the flux out of the control
    /// volume of face (c, a) through its +b side is `flux(a, b, c)` and through its -b
    /// side is `flux(a, b, shift(c, b, -1))`.
    fn flux(&self, s: &GasState, a: usize, b: usize, c: usize, rho: f64) -> f64 {
        let idx = &self.idx;
        let u = &s.vel[a];
        if a == b {
            // At the centre of cell c + e_a, between faces c and c + e_a.
            let centre = idx.shift(c, a, 1);
            let mass = rho * s.eps[centre] * 0.5 * (u[c] + u[centre]);
            mass * upwind(mass, u[c], u[idx.shift(c, a, -1)], u[centre], u[idx.shift(c, a, 2)])
        } else {
            // At the edge between faces (c, a) and (c + e_b, a).
            let (cb, ca, cab) = (idx.shift(c, b, 1), idx.shift(c, a, 1), idx.shift(idx.shift(c, a, 1), b, 1));
            let eps = 0.25 * (s.eps[c] + s.eps[ca] + s.eps[cb] + s.eps[cab]);
            let v = 0.5 * (s.vel[b][c] + s.vel[b][ca]);
            let mass = rho * eps * v;
            mass * upwind(mass, u[c], u[idx.shift(c, b, -1)], u[cb], u[idx.shift(c, b, 2)])
        }
    }

    /// Total gas momentum Σ_faces ρ ε_f u_f V_cell [kg m/s], with ε the fraction the
    /// velocities belong to.
    #[must_use]
    pub fn momentum(&self, state: &GasState, density: f64) -> [f64; 3] {
        let volume = self.grid.dx.powi(3);
        let idx = &self.idx;
        [0, 1, 2].map(|a| {
            (0..self.cells())
                .map(|c| 0.5 * (state.eps[c] + state.eps[idx.shift(c, a, 1)]) * state.vel[a][c])
                .sum::<f64>()
                * density
                * volume
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn still_air() -> GasParameters {
        GasParameters {
            density: 0.97,
            viscosity: 1.8335e-5,
            gravity: [0.0; 3],
            superficial_velocity: None,
            tolerance: 1e-12,
            max_iterations: 500,
        }
    }

    /// Decay rate of a 2D Taylor-Green vortex of wavelength L on an n x n grid,
    /// relative to the analytic 2 ν k².
    fn taylor_green_rate_error(n: usize) -> f64 {
        let length = 1e-3;
        let grid = PeriodicGrid::new(n, n, 1, length / n as f64).unwrap();
        let gas = still_air();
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
            flow.step(&mut state, &ex, &gas, dt).unwrap();
        }
        let measured = -(amplitude(&state) / start).ln() / (dt * steps as f64);
        (measured / rate - 1.0).abs()
    }

    #[test]
    fn taylor_green_decays_at_the_viscous_rate_with_second_order_error() {
        let errors: Vec<f64> = [8, 16, 32].iter().map(|&n| taylor_green_rate_error(n)).collect();
        eprintln!("Taylor-Green decay-rate errors at 8, 16, 32 cells: {errors:?}");
        assert!(errors[2] < 0.01, "{errors:?}");
        for w in errors.windows(2) {
            let order = (w[0] / w[1]).log2();
            assert!(order > 1.8, "errors {errors:?}, order {order}");
        }
    }

    #[test]
    fn uniform_flow_stays_uniform_to_round_off() {
        let grid = PeriodicGrid::new(6, 10, 4, 1e-4).unwrap();
        let n = 240;
        let gas = still_air();
        let mut state = GasState::uniform(&grid, 0.9, [0.01, 0.43, -0.02], 0.0);
        let mut ex = Exchange::empty(n);
        ex.eps.fill(0.9);
        let mut flow = Flow::new(grid).unwrap();
        for _ in 0..20 {
            flow.step(&mut state, &ex, &gas, 1e-5).unwrap();
        }
        for (a, v) in [0.01, 0.43, -0.02].iter().enumerate() {
            assert!(state.vel[a].iter().all(|u| (u - v).abs() < 1e-15), "component {a}");
        }
        assert!(state.pressure.iter().all(|p| p.abs() < 1e-12));
    }

    /// A prescribed change of gas fraction is met by ∇·(ε u) = -∂ε/∂t to tolerance, and
    /// the flux constraint holds ⟨ε v⟩ = U exactly.
    #[test]
    fn continuity_and_superficial_velocity_hold() {
        let grid = PeriodicGrid::new(8, 12, 6, 1.38e-4).unwrap();
        let n = 8 * 12 * 6;
        let mut gas = still_air();
        gas.superficial_velocity = Some(0.43);
        gas.gravity = [0.0, -9.8, 0.0];
        let mut state = GasState::uniform(&grid, 0.99, [0.0, 0.43 / 0.99, 0.0], 0.0);
        let mut ex = Exchange::empty(n);
        let mut flow = Flow::new(grid).unwrap();
        for step in 0..10 {
            // Solids move between cells: ε changes with zero mean change.
            for c in 0..n {
                let x = (c as f64 * 0.37 + step as f64).sin();
                ex.eps[c] = 0.99 + 0.005 * x - 0.005 * ((c + 1) as f64 * 0.37 + step as f64).sin() * 0.0;
            }
            let mean: f64 = ex.eps.iter().sum::<f64>() / n as f64;
            ex.eps.iter_mut().for_each(|e| *e += 0.99 - mean);
            let report = flow.step(&mut state, &ex, &gas, 2e-5).unwrap();
            assert!(report.continuity_error < 1e-10, "{report:?}");
            let superficial: f64 = (0..n)
                .map(|c| 0.5 * (state.eps[c] + state.eps[flow.idx.shift(c, 1, 1)]) * state.vel[1][c])
                .sum::<f64>()
                / n as f64;
            assert!((superficial / 0.43 - 1.0).abs() < 1e-12, "{superficial}");
        }
        // Without particles the mean gradient carries the gas weight: G = ε̄ ρ g.
        assert!((state.mean_gradient / (0.99 * 0.97 * 9.8) - 1.0).abs() < 0.05, "G = {}", state.mean_gradient);
    }
}
