//! Kernel benchmarks: the pair kernel and the cell-list rebuild, each on a ~16k-particle
//! state at solid fractions 0.01 and 0.3 (the bench_w60 material, with square-force
//! cohesion so the Hertz cohesive law is the one measured).
//!
//!     cargo bench --bench kernels

use criterion::{black_box, criterion_group, BatchSize, BenchmarkId, Criterion, Throughput};
use riser::sim::Law;
use riser::{Scene, Simulation};

mod common;
use common::bench_scene;
use riser_kernels::contact::{Cohesion, ContactLaw, Frictionless, NormalLaw};
use riser_kernels::neighbours::Cutoff;
use riser_kernels::pair::pair_forces;
use riser_kernels::{CellGrid, NeighbourList, Particles, PeriodicBox};
use std::time::Duration;

/// Particles per state.
const PARTICLES: usize = 16_384;
/// Solid fractions measured.
const SOLID_FRACTIONS: [f64; 2] = [0.01, 0.3];
/// Steps run before measuring, so the neighbour list is built and contacts exist.
const SETTLE_STEPS: usize = 10;

/// bench_w60's material plus 680 nN square-force cohesion, at solid fraction `phi`.
fn scene(phi: f64) -> Scene {
    bench_scene(format!("bench_kernels_phi{phi}"), PARTICLES, phi, Some(680e-9))
}

/// A simulation of `scene(phi)` after `SETTLE_STEPS` steps.
fn settled(phi: f64) -> Simulation {
    let mut sim = Simulation::new(scene(phi)).expect("benchmark state can be placed");
    for _ in 0..SETTLE_STEPS {
        sim.step().expect("benchmark state steps");
    }
    sim
}

fn bench_pair<N: NormalLaw, C: Cohesion>(
    c: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    id: BenchmarkId,
    law: &ContactLaw<N, C>,
    bx: &PeriodicBox,
    particles: &Particles,
    list: &NeighbourList,
    dt: f64,
) {
    let mut list = list.clone();
    c.bench_function(id, |b| b.iter(|| black_box(pair_forces(law, &Frictionless, bx, particles, &mut list, dt))));
}

fn pair_kernel(c: &mut Criterion) {
    let mut group = c.benchmark_group("pair_kernel");
    group.measurement_time(Duration::from_secs(3));
    for phi in SOLID_FRACTIONS {
        let sim = settled(phi);
        let list = sim.neighbour_list();
        let pairs = list.pair_count();
        eprintln!(
            "pair_kernel phi={phi}: {} particles, {pairs} candidate pairs ({:.3}/particle), {} contacts",
            sim.particles().len(),
            pairs as f64 / sim.particles().len() as f64,
            sim.last_pairs().contacts
        );
        group.throughput(Throughput::Elements(pairs as u64));
        let (p, bx, dt, g) = (sim.particles(), sim.periodic_box(), sim.scene().dt, &mut group);
        match sim.law() {
            Law::HertzCohesive(law) => bench_pair(g, BenchmarkId::new("hertz_cohesive", phi), law, bx, p, list, dt),
            Law::Hertz(law) => bench_pair(g, BenchmarkId::new("hertz", phi), law, bx, p, list, dt),
            Law::Linear(law) => bench_pair(g, BenchmarkId::new("linear", phi), law, bx, p, list, dt),
            Law::LinearCohesive(law) => bench_pair(g, BenchmarkId::new("linear_cohesive", phi), law, bx, p, list, dt),
            Law::HertzVanDerWaals(law) => bench_pair(g, BenchmarkId::new("hertz_vdw", phi), law, bx, p, list, dt),
            Law::LinearVanDerWaals(law) => bench_pair(g, BenchmarkId::new("linear_vdw", phi), law, bx, p, list, dt),
            Law::Jkr(law) => bench_pair(g, BenchmarkId::new("jkr", phi), law, bx, p, list, dt),
        }
    }
    group.finish();
}

fn cell_rebuild(c: &mut Criterion) {
    let mut group = c.benchmark_group("cell_rebuild");
    group.measurement_time(Duration::from_secs(3));
    for phi in SOLID_FRACTIONS {
        let sim = settled(phi);
        let n = sim.particles().len();
        let cutoff = sim.scene().neighbour_cutoff();
        let bx = sim.periodic_box();
        // Grid, list and scratch persist across iterations, as in a run (no allocation
        // once they have grown); only the particles are fresh each time, since the
        // rebuild permutes them. They start in the order of the simulation's last
        // rebuild, a few steps back: the steady-state case of a run.
        let mut grid = CellGrid::new(&bx, cutoff, n).expect("grid fits the box");
        let mut list = sim.neighbour_list().clone();
        let mut scratch = Vec::new();
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(BenchmarkId::from_parameter(phi), |b| {
            b.iter_batched_ref(
                || sim.particles().clone(),
                |particles| list.rebuild(&mut grid, particles, &bx, Cutoff::Uniform(cutoff), &mut scratch),
                BatchSize::LargeInput,
            );
        });
        black_box(list.pair_count());
    }
    group.finish();
}

criterion_group!(benches, pair_kernel, cell_rebuild);

fn main() {
    common::run_in_pool(benches);
}
