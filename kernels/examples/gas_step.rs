//! Times the gas fluid step (`Flow::step`) on synthetic exchange fields at the paper's
//! grids, in nanoseconds per cell per fluid step, inside a rayon pool with the workers
//! kept awake (as `riser run` and `riser bench` do):
//!
//!     cargo run --release -p riser-kernels --example gas_step -- [threads] [nx] [steps] [case] [projection]
//!
//! `case` is `clusters` (a developed-looking state: blobs of local solid fraction up to
//! 0.5 with the HKL-scale K ≈ 3.5e5 kg/(m³ s) in their cores, falling at 0.1 m/s, so the
//! gas fraction changes every step) or `rest` (the start: lone particles in 15% of the
//! cells, φ = π/48 there). The grid is nx × 4nx × nx cells of 2 d = 138 µm, Δt = 1e-5 s
//! (nx = 30 is W = 60 d, 55 is W = 110 d). Exchange fields are built outside the timing.
//! `projection` is `split` (the default) or `exact`. Prints the stage timers too.

use riser_kernels::gas::flow::{Exchange, Flow, FlowTimers, GasParameters, GasState, CHECK_INTERVAL};
use riser_kernels::gas::poisson::PeriodicGrid;
use std::time::Instant;

/// splitmix64.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// A drag coefficient of the HKL scale: K ≈ 3.5e5 at φ = 0.5, 3.4e4 at 0.2, 900 at 0.01.
fn drag_of(phi: f64) -> f64 {
    0.875e5 * phi / (1.0 - phi).powi(3)
}

struct Blob {
    centre: [f64; 3],
    radius: f64,
}

/// Fills `ex` for step `step`: clusters falling at 0.1 m/s, or lone particles at rest.
fn exchange(grid: &PeriodicGrid, blobs: &[Blob], lone: &[bool], step: usize, dt: f64, ex: &mut Exchange) {
    let n = [grid.nx, grid.ny, grid.nz];
    let fall = 0.1 * dt * step as f64 / grid.dx;
    for c in 0..grid.len() {
        let x = grid.cell(c);
        let phi = if blobs.is_empty() {
            if lone[c] {
                std::f64::consts::PI / 48.0
            } else {
                0.0
            }
        } else {
            let s: f64 = blobs
                .iter()
                .map(|b| {
                    let d2: f64 = (0..3)
                        .map(|a| {
                            let centre = if a == 1 { b.centre[a] - fall } else { b.centre[a] };
                            let d = (x[a] as f64 + 0.5 - centre).rem_euclid(n[a] as f64);
                            d.min(n[a] as f64 - d).powi(2)
                        })
                        .sum();
                    2.0 * (-d2 / (2.0 * b.radius * b.radius)).exp()
                })
                .sum();
            0.495 * s.min(1.0)
        };
        ex.eps[c] = 1.0 - phi;
    }
    // Particles move between cells but their volume is conserved: hold the mean solid
    // fraction at 0.01 by scaling φ (a shift of ε would push it above 1, K below 0).
    let scale = 0.01 / (1.0 - ex.eps.iter().sum::<f64>() / grid.len() as f64);
    let vp = if blobs.is_empty() { [0.0; 3] } else { [0.0, -0.1, 0.0] };
    for c in 0..grid.len() {
        ex.eps[c] = 1.0 - (1.0 - ex.eps[c]) * scale;
        let k = drag_of(1.0 - ex.eps[c]);
        ex.drag[c] = k;
        for a in 0..3 {
            ex.drag_velocity[a][c] = k * vp[a];
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let nx: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(30);
    let steps: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(10);
    let case = args.get(4).map_or("clusters", String::as_str);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("rayon pool");
    pool.install(|| {
        let _awake = riser_kernels::fork_join::Spinners::start();
        let grid = PeriodicGrid::new(nx, 4 * nx, nx, 2.0 * 69e-6).expect("grid");
        let cells = grid.len();
        let dt = 1e-5;
        let mut rng = Rng(7);
        let blobs: Vec<Blob> = if case == "clusters" {
            (0..(12 * cells / 108_000).max(4))
                .map(|_| Blob {
                    centre: [
                        rng.next_f64() * grid.nx as f64,
                        rng.next_f64() * grid.ny as f64,
                        rng.next_f64() * grid.nz as f64,
                    ],
                    radius: 1.5 + 2.0 * rng.next_f64(),
                })
                .collect()
        } else {
            Vec::new()
        };
        let lone: Vec<bool> = (0..cells).map(|_| rng.next_f64() < 0.15).collect();
        let gas = GasParameters {
            density: 0.97,
            viscosity: 1.8335e-5,
            gravity: [0.0, -9.8, 0.0],
            superficial_velocity: Some(0.43),
            tolerance: 1e-10,
            max_iterations: 2000,
            projection: riser_kernels::gas::flow::Projection::from_name(args.get(5).map_or("split", String::as_str))
                .expect("projection: split or exact"),
        };
        let mut ex = Exchange::empty(cells);
        exchange(&grid, &blobs, &lone, 0, dt, &mut ex);
        let mean_eps = ex.eps.iter().sum::<f64>() / cells as f64;
        let mut state = GasState::uniform(&grid, mean_eps, [0.0, 0.43 / mean_eps, 0.0], 254.4);
        state.eps.copy_from_slice(&ex.eps);
        let mut flow = Flow::new(grid).expect("flow");
        let warm = 3;
        let (mut wall, mut iterations) = (0.0, 0usize);
        let mut stages = FlowTimers::default();
        for step in 1..=warm + steps {
            exchange(&grid, &blobs, &lone, step, dt, &mut ex);
            let t = Instant::now();
            let report = flow.step(&mut state, &ex, &gas, dt, step as u64 % CHECK_INTERVAL == 0).expect("fluid step");
            let seconds = t.elapsed().as_secs_f64();
            if step > warm {
                wall += seconds;
                iterations += report.pressure.iterations + report.flux.map_or(0, |f| f.iterations);
                let t = report.timers;
                stages.predictor += t.predictor;
                stages.pressure += t.pressure;
                stages.correction += t.correction;
                stages.flux += t.flux;
                stages.diagnostics += t.diagnostics;
            }
            if step == warm + steps {
                eprintln!("last step: {report:?}");
            }
        }
        println!(
            "{case} {}x{}x{} ({cells} cells), {threads} thread(s): {:.1} ns per cell per fluid step, {:.2} ms per step, \
             {:.1} PCG iterations per step",
            grid.nx,
            grid.ny,
            grid.nz,
            wall / (steps * cells) as f64 * 1e9,
            wall / steps as f64 * 1e3,
            iterations as f64 / steps as f64
        );
        let per_cell = |d: std::time::Duration| d.as_secs_f64() / (steps * cells) as f64 * 1e9;
        println!(
            "  stages, ns per cell: predictor {:.1}, pressure {:.1}, correction {:.1}, flux {:.1}, diagnostics {:.1}",
            per_cell(stages.predictor),
            per_cell(stages.pressure),
            per_cell(stages.correction),
            per_cell(stages.flux),
            per_cell(stages.diagnostics)
        );
    });
}
