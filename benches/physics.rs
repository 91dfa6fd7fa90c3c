//! Absent physics costs nothing (issue 6): one DEM scene (bench_w60's material, 16,384
//! particles at solid fraction 0.01, 5 cm/s, no gravity) stepped
//! - `kernel_only`: the DEM kernels called directly (cell rebuild, pair forces, contact
//!   kick, drift) with the non-cohesive law and no gravity: a DEM-only build;
//! - `absent`: `Simulation::step` of the scene without cohesion, gravity or gas;
//! - `zero_cohesion`, `zero_gravity`, `zero_both`: the sections present at zero
//!   strength (F_c = 0, g = 0), which riser keeps as asked, so their cost shows;
//! - `cohesion`, `gravity`: at the paper's strength (680 nN, 9.8 m/s²).
//! The gas module's cost is `gas/with` against `gas/without`: the paper's W = 30 d
//! scene with and without its `[gas]` section, per fluid step (100 DEM steps).
//!
//!     cargo bench --bench physics

//! For instruction counts that do not depend on the machine's load, the same variants
//! run a given number of steps in `examples/absent_physics.rs` under callgrind.

use criterion::{criterion_group, Criterion, Throughput};
use riser::{Scene, Simulation};
use std::time::Duration;

mod common;
use common::{physics_variant as variant, warmed, KernelOnly, PHYSICS_VARIANTS};

fn dem_modules(c: &mut Criterion) {
    let mut group = c.benchmark_group("absent_physics");
    group
        .sample_size(30)
        .measurement_time(Duration::from_secs(4))
        .throughput(Throughput::Elements(common::PHYSICS_COUNT as u64));
    let mut kernel: Option<KernelOnly> = None;
    group.bench_function("kernel_only", |b| {
        let k = kernel.get_or_insert_with(|| KernelOnly::new(&variant(None, None)));
        b.iter(|| k.step());
    });
    for (name, cohesion, gravity) in PHYSICS_VARIANTS {
        let mut sim: Option<Simulation> = None;
        group.bench_function(name, |b| {
            let s = sim.get_or_insert_with(|| warmed(variant(cohesion, gravity)));
            b.iter(|| s.step().expect("step"));
        });
    }
    group.finish();
}

fn gas_module(c: &mut Criterion) {
    let mut group = c.benchmark_group("gas");
    group.sample_size(10).measurement_time(Duration::from_secs(10));
    let with = Scene::parse(include_str!("../scenes/paper_w30.toml")).expect("paper_w30 is valid");
    let mut without = with.clone();
    without.gas = None;
    let steps_per_fluid_step = (with.gas.expect("paper_w30 has gas").dt / with.dt).round() as usize;
    for (name, scene) in [("with", with), ("without", without)] {
        let mut sim: Option<Simulation> = None;
        group.bench_function(name, |b| {
            let s = sim.get_or_insert_with(|| {
                let mut s = Simulation::new(scene.clone()).expect("paper_w30 can be placed");
                s.step().expect("first step");
                s
            });
            // One fluid step with gas; as many DEM steps without.
            let calls = if s.gas().is_some() { 1 } else { steps_per_fluid_step };
            b.iter(|| {
                for _ in 0..calls {
                    s.step().expect("step");
                }
            });
        });
    }
    group.finish();
}

criterion_group!(benches, dem_modules, gas_module);

fn main() {
    common::run_in_pool(benches);
}
