//! The coupled gas phase: exact momentum ledger, terminal settling, the mean gradient.

mod common;

use proptest::prelude::*;
use riser::scene::GasSpec;
use riser::{Scene, Simulation};
use riser_kernels::coupling::Scheme;
use riser_kernels::drag::{terminal_slip, DragLaw, GasProperties};

fn gas_scene(
    cells: [usize; 3],
    cell_diameters: f64,
    count: usize,
    drag: DragLaw,
    coupling: Scheme,
    u: Option<f64>,
) -> Scene {
    let mut s = common::paper_scene();
    let d = s.diameter;
    s.box_size = cells.map(|n| n as f64 * cell_diameters * d);
    s.particle_count = count;
    s.granular_temperature = None;
    s.gravity = Some([0.0, -9.8, 0.0]);
    s.gas = Some(GasSpec {
        density: 0.97,
        viscosity: 1.8335e-5,
        superficial_velocity: u,
        drag,
        coupling,
        cell_size: cell_diameters * d,
        dt: 1e-5,
        pressure_tolerance: 1e-12,
        projection: riser_kernels::gas::flow::Projection::default(),
    });
    s
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 12, ..ProptestConfig::default() })]

    /// Gas + particle momentum changes over a fluid step only by the impulse of the
    /// external forces (the mean gradient G and gravity on both phases), to 1e-10 of the
    /// momentum scale, for random configurations, schemes and flows.
    #[test]
    fn momentum_ledger_balances_every_fluid_step(
        seed in any::<u64>(),
        count in 1usize..300,
        hat in any::<bool>(),
        hkl in any::<bool>(),
        u in prop::option::of(0.0f64..1.0),
        temperature in 0.0f64..0.01,
    ) {
        let coupling = if hat { Scheme::LinearHat } else { Scheme::ParticleInCell };
        let drag = if hkl { DragLaw::Hkl } else { DragLaw::WenYu };
        let mut scene = gas_scene([6, 12, 6], 2.0, count, drag, coupling, u);
        scene.seed = seed;
        scene.granular_temperature = Some(temperature);
        let mut sim = Simulation::new(scene).unwrap();
        for _ in 0..4 {
            sim.step().unwrap();
            let ledger = sim.gas().unwrap().ledger;
            for a in 0..3 {
                let residual = ledger.change[a] - ledger.external[a];
                prop_assert!(residual.abs() <= 1e-10 * ledger.scale.max(1e-30), "axis {a}: {ledger:?}");
            }
        }
    }
}

/// One particle in a large quiescent box (⟨ε v⟩ = 0 held) falls until its slip against
/// the gas it sees equals its drag law's terminal slip, f(w) w = m g - V_p G, with the
/// gas fraction it sees (linear-hat coupling, so what it sees varies smoothly as it
/// crosses cells). The slip is averaged over the last 50 ms.
#[test]
fn a_single_particle_settles_at_its_terminal_slip() {
    for drag in [DragLaw::Stokes, DragLaw::Hkl] {
        let mut scene = gas_scene([8, 8, 8], 4.0, 1, drag, Scheme::LinearHat, Some(0.0));
        // A lone particle never collides: coarse steps are fine (the viscous limit of
        // the 4 d cells is 0.7 ms).
        scene.dt = 1e-5;
        scene.gas.as_mut().unwrap().dt = 1e-4;
        let mut sim = Simulation::new(scene).unwrap();
        let (mut sum, mut samples) = (0.0, 0);
        while sim.clock().time < 0.35 {
            sim.step().unwrap();
            if sim.clock().time > 0.3 {
                let gas = sim.gas().unwrap();
                let p = sim.particles();
                let w = riser_kernels::coupling::weights(&gas.grid, Scheme::LinearHat, [p.x[0], p.y[0], p.z[0]]);
                let ug = riser_kernels::coupling::interpolate(&w, |c| {
                    riser_kernels::coupling::cell_velocity(&gas.grid, &gas.state.vel, c)[1]
                });
                sum += ug - p.vy[0];
                samples += 1;
            }
        }
        let slip = sum / f64::from(samples);
        let gas = sim.gas().unwrap();
        let d = sim.scene().diameter;
        let props = GasProperties { density: 0.97, viscosity: 1.8335e-5 };
        // The hat spreads the particle's volume over 8 cells; the gas fraction it sees
        // back is the same weighted mean, 1 - V_p Σ w² / V_cell, averaged over its path.
        let p = sim.particles();
        let w = riser_kernels::coupling::weights(&gas.grid, Scheme::LinearHat, [p.x[0], p.y[0], p.z[0]]);
        let eps = riser_kernels::coupling::interpolate(&w, |c| gas.state.eps[c]);
        let expected = terminal_slip(drag, &props, d, 2500.0, 9.8, eps, gas.state.mean_gradient);
        assert!((slip / expected - 1.0).abs() < 0.01, "{drag:?}: slip {slip} vs {expected}");
        if drag == DragLaw::Stokes {
            let stokes = 2500.0 * 9.8 * d * d / (18.0 * 1.8335e-5);
            assert!((slip / stokes - 1.0).abs() < 0.01, "Stokes slip {slip} vs {stokes}");
        }
        eprintln!(
            "{drag:?}: slip {slip:.5} m/s (law {expected:.5}), particle velocity {:.5} m/s, G = {:.3} Pa/m",
            sim.particles().vy[0],
            gas.state.mean_gradient
        );
    }
}

/// The gas health check stops a run whose gas outruns its explicit convection, with a
/// message that names the Courant number and the gas.dt that would hold it.
#[test]
fn gas_faster_than_its_courant_limit_stops_the_run() {
    let scene = gas_scene([6, 12, 6], 2.0, 20, DragLaw::Hkl, Scheme::ParticleInCell, Some(0.43));
    let dx = scene.gas.as_ref().unwrap().cell_size;
    let mut sim = Simulation::new(scene).unwrap();
    // 1.5 cells per fluid step across every x-face (a uniform cross-flow, which the
    // projection keeps); the first fluid step is checked.
    let fast = 1.5 * dx / 1e-5;
    sim.gas_fields_mut().unwrap().vel[0].fill(fast);
    let error = sim.step().unwrap_err();
    let message = error.to_string();
    match error {
        riser::sim::SimError::Gas(riser::sim::gas::GasError::Courant { cfl, .. }) => {
            assert!((cfl / 1.5 - 1.0).abs() < 0.2, "{cfl}");
        }
        other => panic!("expected the Courant stop, got {other}"),
    }
    assert!(message.contains("Courant number") && message.contains("reduce gas.dt below"), "{message}");
    eprintln!("{message}");
}
