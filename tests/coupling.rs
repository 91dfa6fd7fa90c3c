//! The gas-particle coupling at a run's start and in its outputs (issue 13, items 13
//! and 14): the first fluid step sees no spurious continuity source, and the momentum
//! ledger's residual is reported in the time series and the run summary.

mod common;

use riser::run::{start, RunOptions};
use riser::scene::GasSpec;
use riser::{Scene, Simulation};
use riser_kernels::coupling::Scheme;
use riser_kernels::drag::DragLaw;

/// One particle at rest in a 6 x 12 x 6 box of 2 d cells, no gravity, gas of the
/// paper's properties at superficial velocity `u`.
fn lone_particle(u: f64) -> Scene {
    let mut s = common::paper_scene();
    let d = s.diameter;
    s.box_size = [12.0 * d, 24.0 * d, 12.0 * d];
    s.particle_count = 1;
    s.granular_temperature = None;
    s.gravity = None;
    s.gas = Some(GasSpec {
        density: 0.97,
        viscosity: 1.8335e-5,
        superficial_velocity: Some(u),
        drag: DragLaw::Hkl,
        coupling: Scheme::ParticleInCell,
        cell_size: 2.0 * d,
        dt: 1e-5,
        pressure_tolerance: 1e-12,
        projection: riser_kernels::gas::flow::Projection::default(),
    });
    s
}

/// Continuity, ∂ε/∂t + ∇·(ε u) = 0: with the particles at rest ε does not change, so
/// the first projection's d(ε)/dt must be exactly zero (the gas fraction the first
/// step starts from is the deposited one, not the uniform mean), for gas at rest and
/// in uniform flow; and gas at rest around a particle at rest stays at rest to round-off
/// (nothing drives it: no slip, no gravity, no source).
#[test]
fn the_first_fluid_step_sees_no_continuity_source() {
    for u in [0.0, 0.43] {
        let mut sim = Simulation::new(lone_particle(u)).unwrap();
        let before = sim.gas().unwrap().state.eps.clone();
        let occupied = before.iter().filter(|&&e| e < 1.0).count();
        assert_eq!(occupied, 1, "U = {u}: the lone particle is deposited in one cell before the first step");
        sim.step().unwrap();
        let gas = sim.gas().unwrap();
        for (c, (now, was)) in gas.state.eps.iter().zip(&before).enumerate() {
            assert_eq!(now.to_bits(), was.to_bits(), "U = {u}, cell {c}: d(eps)/dt = {:e} 1/s", (now - was) / 1e-5);
        }
        if u == 0.0 {
            let fastest = gas.state.vel.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
            assert!(fastest <= 1e-12, "gas at rest kicked to {fastest:e} m/s at the first step");
        }
    }
}

/// The momentum ledger's residual is a time-series column and a summary figure, and on
/// the default scene (the paper's CFD-DEM case) it is round-off: below 1e-10 of the
/// momentum scale in every row.
#[test]
fn the_momentum_ledger_residual_is_reported_and_is_round_off() {
    let dir = common::scratch_dir("ledger").join("run");
    let text = riser::DEFAULT_SCENE
        .replace("duration = 0.06", "duration = 0.0004")
        .replace("interval = 1.0e-3", "interval = 5.0e-5");
    let summary = start(&text, Scene::parse(&text).unwrap(), &dir, &RunOptions::default()).unwrap();
    let worst = summary.ledger_residual.expect("a gas scene reports its ledger");
    assert!(worst <= 1e-10, "worst residual {worst:e}");
    let series = std::fs::read_to_string(dir.join(riser::run::SERIES_FILE)).unwrap();
    let mut lines = series.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let column = header.iter().position(|&h| h == "ledger_residual").expect("a ledger_residual column");
    let residuals: Vec<f64> = lines.map(|l| l.split(',').nth(column).unwrap().parse().unwrap()).collect();
    assert!(residuals.len() >= 8, "{} rows", residuals.len());
    assert!(residuals[1..].iter().all(|&r| r.is_finite() && r <= 1e-10), "{residuals:?}");
    assert!(residuals[1..].iter().all(|&r| r <= worst), "a row's residual above the summary's worst: {residuals:?}");
}

/// The pressure solves' iterations are a time-series column and the gas stages are summed
/// in the run summary (issue 11): the split projection's direct FFT solve is 0 iterations
/// in every row, the exact projection's PCG at least one per solve; the summary counts one
/// fluid step per 100 DEM steps and its stages add up to its total.
#[test]
fn pressure_iterations_and_gas_stage_times_are_reported() {
    let short = riser::DEFAULT_SCENE
        .replace("duration = 0.06", "duration = 0.0004")
        .replace("interval = 1.0e-3", "interval = 5.0e-5");
    for (projection, text) in [
        (
            "split",
            short.replace("pressure_tolerance = 1.0e-10", "pressure_tolerance = 1.0e-10\nprojection = \"split\""),
        ),
        (
            "exact",
            short.replace("pressure_tolerance = 1.0e-10", "pressure_tolerance = 1.0e-10\nprojection = \"exact\""),
        ),
    ] {
        let dir = common::scratch_dir(&format!("iterations_{projection}")).join("run");
        let summary = start(&text, Scene::parse(&text).unwrap(), &dir, &RunOptions::default()).unwrap();
        let gas = summary.gas.expect("a gas scene reports its gas stages");
        assert_eq!(gas.fluid_steps, summary.steps / 100, "{projection}");
        let stages: std::time::Duration = gas.stages().iter().map(|(_, d)| *d).sum();
        assert_eq!(stages, gas.total(), "{projection}");
        assert!(!gas.total().is_zero() && gas.total() <= summary.wall, "{projection}: {gas:?}");
        let series = std::fs::read_to_string(dir.join(riser::run::SERIES_FILE)).unwrap();
        let mut lines = series.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        let column = header.iter().position(|&h| h == "pressure_iterations").expect("a pressure_iterations column");
        // The first row is the initial state, before any fluid step: empty.
        assert_eq!(lines.next().unwrap().split(',').nth(column), Some(""), "{projection}");
        let counts: Vec<usize> = lines.map(|l| l.split(',').nth(column).unwrap().parse().unwrap()).collect();
        assert!(counts.len() >= 8, "{projection}: {} rows", counts.len());
        match projection {
            "split" => {
                assert!(counts.iter().all(|&n| n == 0), "{counts:?}");
                assert_eq!(gas.pressure_iterations + gas.flux_iterations, 0);
            }
            _ => {
                // Two PCG solves per fluid step (pressure and flux constraint).
                assert!(counts.iter().all(|&n| n >= 2), "{counts:?}");
                assert!(gas.pressure_iterations >= gas.fluid_steps && gas.flux_iterations >= gas.fluid_steps);
            }
        }
    }
}

/// The ledger closes after the gas fields are changed between fluid steps: the gas
/// momentum a fluid step starts from is that of the fields as they stand, not the one
/// kept from the previous step's end.
#[test]
fn the_ledger_closes_after_the_gas_fields_are_changed() {
    let mut sim = Simulation::new(Scene::parse(riser::DEFAULT_SCENE).unwrap()).unwrap();
    for _ in 0..2 {
        sim.step().unwrap();
    }
    let before = sim.gas().unwrap().momentum();
    for v in &mut sim.gas_fields_mut().unwrap().vel[1] {
        *v += 1e-3;
    }
    let changed = sim.gas().unwrap().momentum();
    assert!(changed[1] > before[1], "the change should show in the gas momentum: {before:?} {changed:?}");
    sim.step().unwrap();
    let residual = sim.gas().unwrap().ledger.residual();
    assert!(residual <= 1e-10, "residual {residual:e} after changing the fields");
}
