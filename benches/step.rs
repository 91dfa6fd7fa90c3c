//! Full DEM step benchmark: `Simulation::step()` at 2k, 16k, 100k and 1M particles, with
//! and without cohesion, on the bench_w60 material (d = 69 um, Hertz e = 0.97, E = 1e7,
//! no gravity, T = 2.5e-3 m^2/s^2, dt = 1e-7 s, solid fraction 0.01, W x 4W x W box).
//! Throughput is in particles, so criterion reports particle-steps per second.
//!
//!     cargo bench --bench step

use criterion::{black_box, criterion_group, BenchmarkId, Criterion, Throughput};
use riser::sim::StageTimers;
use riser::{Scene, Simulation};

mod common;
use common::bench_scene;
use std::time::Duration;

const SIZES: [u64; 4] = [2_000, 16_000, 100_000, 1_000_000];
const SOLID_FRACTION: f64 = 0.01;
/// Square-force cohesion of the cohesive variant [N].
const COHESION_FORCE: f64 = 680e-9;
/// Untimed steps before measuring: the neighbour list is built on the first.
const WARMUP_STEPS: usize = 300;

fn scene(n: u64, cohesive: bool) -> Scene {
    bench_scene(format!("bench_step_{n}"), n as usize, SOLID_FRACTION, cohesive.then_some(COHESION_FORCE))
}

/// Prints, from the simulation's own stage timers over every step since `before` (the
/// criterion warm-up and measurement), the amortised cost per particle-step and where
/// it went: a cross-check of criterion's rate that always includes the rebuilds.
fn report(label: &str, sim: &Simulation, before: &StageTimers) {
    let t = &sim.timers();
    let steps = t.steps - before.steps;
    let rebuilds = t.rebuilds - before.rebuilds;
    let stages = [
        ("rebuild", t.rebuild - before.rebuild),
        ("pairs", t.pair_forces - before.pair_forces),
        ("history", t.history - before.history),
        ("integrate", t.integrate - before.integrate),
    ];
    let total: f64 = stages.iter().map(|(_, d)| d.as_secs_f64()).sum();
    let particle_steps = steps as f64 * sim.particles().len() as f64;
    let shares: Vec<String> =
        stages.iter().map(|(s, d)| format!("{s} {:.0}%", 100.0 * d.as_secs_f64() / total)).collect();
    eprintln!(
        "{label}: {steps} steps, {rebuilds} rebuilds (every {:.0} steps); stage timers: {:.3} ns/particle-step \
         ({:.4e} particle-steps/s; {}); {} candidate pairs ({:.3}/particle), {} contacts",
        steps as f64 / rebuilds.max(1) as f64,
        1e9 * total / particle_steps,
        particle_steps / total,
        shares.join(", "),
        sim.neighbour_pairs(),
        sim.neighbour_pairs() as f64 / sim.particles().len() as f64,
        sim.history().active_count(),
    );
}

/// A simulation of `scene(n, cohesive)` after `WARMUP_STEPS` untimed steps.
fn warmed_up(n: u64, cohesive: bool) -> Simulation {
    let s = scene(n, cohesive);
    assert_eq!(s.particle_count as u64, n);
    let mut sim = Simulation::new(s).expect("benchmark state can be placed");
    for _ in 0..WARMUP_STEPS {
        sim.step().expect("warm-up step");
    }
    sim
}

fn dem_step(c: &mut Criterion) {
    let mut group = c.benchmark_group("dem_step");
    for n in SIZES {
        // Few, long samples for the large systems so the run stays within minutes.
        // The neighbour list is rebuilt every ~600-900 steps (the fastest particle
        // crossing skin/2), and a rebuild costs some 50-100 steps (5-10% of the total),
        // so the 1M window is long enough (~3000 steps) to hold several rebuilds;
        // otherwise its rate would leave the rebuild out.
        let (samples, seconds) = match n {
            0..=20_000 => (30, 3),
            20_001..=200_000 => (10, 3),
            _ => (10, 15),
        };
        group.sample_size(samples);
        group.measurement_time(Duration::from_secs(seconds));
        group.throughput(Throughput::Elements(n));
        for cohesive in [false, true] {
            let name = if cohesive { "hertz_cohesive" } else { "hertz" };
            // Built on the first call of the routine (criterion calls it for the warm-up
            // and again per sample), so a benchmark filtered out costs no setup.
            let mut state: Option<(Simulation, StageTimers)> = None;
            group.bench_function(BenchmarkId::new(name, n), |b| {
                let (sim, _) = state.get_or_insert_with(|| {
                    let sim = warmed_up(n, cohesive);
                    let timers = sim.timers();
                    (sim, timers)
                });
                b.iter(|| sim.step().expect("benchmark step"));
            });
            if let Some((sim, before)) = &state {
                report(&format!("dem_step/{name}/{n}"), sim, before);
                black_box(sim.particles());
            }
        }
    }
    group.finish();
}

criterion_group!(benches, dem_step);

fn main() {
    common::run_in_pool(benches);
}
