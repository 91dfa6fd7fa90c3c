//! Total momentum is conserved to round-off without external forces: pair forces are
//! equal and opposite to the bit, across the periodic seam too.

mod common;

use common::configuration;
use proptest::prelude::*;
use riser::sim::rng::Rng;
use riser::Simulation;
use riser_kernels::Particles;

/// Runs `steps` steps of `p` in `scene` and checks that the total momentum moved by at
/// most 1e-12 of the sum of |m v|.
fn momentum_holds(scene: riser::Scene, p: Particles, steps: usize) -> Result<u64, TestCaseError> {
    let mut sim = Simulation::from_particles(scene, p).unwrap();
    let start = sim.momentum();
    let scale: f64 = (0..sim.particles().len())
        .map(|k| {
            let p = sim.particles();
            (p.vx[k].powi(2) + p.vy[k].powi(2) + p.vz[k].powi(2)).sqrt() / p.inv_mass[k]
        })
        .sum();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    let end = sim.momentum();
    for a in 0..3 {
        prop_assert!(
            (end[a] - start[a]).abs() <= 1e-12 * scale,
            "axis {a}: {} -> {} (scale {scale:e})",
            start[a],
            end[a]
        );
    }
    Ok(sim.history().collisions)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    #[test]
    fn momentum_is_conserved_to_round_off(
        seed in any::<u64>(),
        n in 2usize..400,
        dense in any::<bool>(),
        cohesion in prop::option::of(340e-9f64..2720e-9),
        linear in any::<bool>(),
        e in 0.3f64..1.0,
        log_sigma in -3.0f64..0.0,
    ) {
        let mut scene = common::material(e, cohesion, linear, 71.5);
        let d = scene.diameter;
        // Dense: solid fraction ~0.3; dilute: ~0.01.
        let edge = ((n as f64) * std::f64::consts::PI / 6.0 / if dense { 0.3 } else { 0.01 }).cbrt().max(3.5);
        scene.box_size = [edge * d; 3];
        scene.particle_count = n;
        scene.gravity = None;
        let density = scene.density;
        let p = configuration(seed, n, edge * d, &|_| d, density, 10f64.powf(log_sigma));
        let collisions = momentum_holds(scene, p, 1000)?;
        prop_assert!(collisions > 0 || !dense || n < 50, "a dense run saw no collision");
    }

    /// The same law with sizes up to tenfold (masses up to a thousandfold): every pair
    /// force is still equal and opposite, whatever the two radii and masses.
    #[test]
    fn momentum_is_conserved_with_sizes_up_to_tenfold(
        seed in any::<u64>(),
        n in 2usize..300,
        ratio in 1.0f64..10.0,
        two_sizes in any::<bool>(),
        cohesion in prop::option::of(340e-9f64..2720e-9),
        linear in any::<bool>(),
        e in 0.3f64..1.0,
        log_sigma in -3.0f64..-0.5,
    ) {
        // The smallest grains set the step (their collisions are the shortest).
        let mut scene = common::material(e, cohesion, linear, 71.5);
        let d = scene.diameter;
        let largest = ratio * d;
        let size = |rng: &mut Rng| if two_sizes {
            if rng.uniform() < 0.2 { largest } else { d }
        } else {
            d * ratio.powf(rng.uniform())
        };
        // Solid fraction ~0.2, at least 3.5 of the largest diameters along each edge.
        let mean_volume = std::f64::consts::PI / 6.0 * (0.2 * largest.powi(3) + 0.8 * d.powi(3));
        let length = ((n as f64) * mean_volume / 0.2).cbrt().max(3.5 * largest);
        scene.box_size = [length; 3];
        scene.particle_count = n;
        scene.gravity = None;
        let density = scene.density;
        let p = configuration(seed, n, length, &size, density, 10f64.powf(log_sigma));
        momentum_holds(scene, p, 1000)?;
    }
}

/// Two particles overlapping across the x seam push apart with equal and opposite
/// forces, and their centre of mass does not move.
#[test]
fn a_pair_across_the_seam_is_equal_and_opposite() {
    let mut scene = common::material(0.9, Some(680e-9), false, 71.5);
    let d = scene.diameter;
    scene.box_size = [4.0 * d; 3];
    let mut p = Particles::with_capacity(2);
    let m = scene.particle_mass();
    p.push(0, [0.01 * d, 2.0 * d, 2.0 * d], [-0.1, 0.0, 0.0], 0.5 * d, m);
    p.push(1, [4.0 * d - 0.98 * d, 2.0 * d, 2.0 * d], [0.1, 0.0, 0.0], 0.5 * d, m);
    let mut sim = Simulation::from_particles(scene, p).unwrap();
    sim.step().unwrap();
    assert_eq!(sim.history().active_count(), 1, "the seam pair is in contact");
    let (f0, f1) = {
        let s = sim.slots_by_id();
        let p = sim.particles();
        let (a, b) = (s[0] as usize, s[1] as usize);
        ([p.fx[a], p.fy[a], p.fz[a]], [p.fx[b], p.fy[b], p.fz[b]])
    };
    assert!(f0[0] > 0.0, "particle 0 is pushed away from the seam, into +x: {f0:?}");
    for a in 0..3 {
        assert_eq!(f0[a], -f1[a], "axis {a}");
    }
    assert_eq!(sim.momentum()[0], 0.0);
}

/// Coincident particles have a finite normal, +x from the lower id to the higher
/// whatever their storage order, and a run with them stops with a clear message.
#[test]
fn coincident_particles_stay_finite() {
    let mut scene = common::material(0.9, None, false, 71.5);
    let d = scene.diameter;
    scene.box_size = [4.0 * d; 3];
    let m = scene.particle_mass();
    let mut p = Particles::with_capacity(2);
    p.push(1, [2.0 * d; 3], [0.0; 3], 0.5 * d, m);
    p.push(0, [2.0 * d; 3], [0.0; 3], 0.5 * d, m);
    let bx = riser_kernels::PeriodicBox::new(scene.box_size);
    let state = riser_kernels::pair::pair_state(&p, &bx, 1, 0);
    assert_eq!(state.normal, [1.0, 0.0, 0.0]);
    assert_eq!(riser_kernels::pair::pair_state(&p, &bx, 0, 1).normal, [-1.0, 0.0, 0.0]);
    assert_eq!(state.overlap, d);
    let mut sim = Simulation::from_particles(scene, p).unwrap();
    let err = sim.step().unwrap_err();
    assert!(err.to_string().contains("overlap by 100.0%"), "{err}");
    assert!(sim.particles().x.iter().chain(&sim.particles().vx).all(|v| v.is_finite()));
}
