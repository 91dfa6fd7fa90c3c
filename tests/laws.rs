//! Laws of a binary collision, checked with the engine itself: restitution and the
//! cohesive capture threshold (physics.md §3, §4, §8.1).

mod common;

use common::material;
use proptest::prelude::*;
use riser::analysis::formulas::capture_speed_formula;
use riser::scene::CohesionSpec;
use riser::studies::collision::{binary_collision, capture_speed, Outcome};

fn unit(theta: f64, phi: f64) -> [f64; 3] {
    [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()]
}

fn restitution(e: f64, speed: f64, linear: bool, steps: f64, direction: [f64; 3], phase: f64) -> f64 {
    let scene = material(e, None, linear, steps);
    match binary_collision(&scene, speed, direction, phase).expect("collision runs").outcome {
        Outcome::Rebound { restitution, .. } => restitution,
        Outcome::Stuck => panic!("a cohesionless collision stuck"),
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// Hertz with Antypov-Elliott damping: restitution is e at every impact speed,
    /// here at the paper's resolution (~100 steps per 1 m/s collision).
    #[test]
    fn hertz_restitution_equals_e(
        e in 0.3f64..0.99, log_v in -3.0f64..0.0, theta in 0.0f64..3.14, phi in 0.0f64..6.28, phase in 0.0f64..1.0,
    ) {
        let measured = restitution(e, 10f64.powf(log_v), false, 100.0, unit(theta, phi), phase);
        prop_assert!((measured / e - 1.0).abs() < 5e-3, "e = {e}, measured {measured}");
    }

    /// Linear spring-dashpot, at the same resolution: its dashpot jump at contact is
    /// weighted by the time spent in contact within the step, so it converges too.
    #[test]
    fn linear_restitution_equals_e(
        e in 0.3f64..0.99, log_v in -3.0f64..0.0, theta in 0.0f64..3.14, phi in 0.0f64..6.28, phase in 0.0f64..1.0,
    ) {
        let measured = restitution(e, 10f64.powf(log_v), true, 100.0, unit(theta, phi), phase);
        prop_assert!((measured / e - 1.0).abs() < 5e-3, "e = {e}, measured {measured}");
    }

    /// Square-force cohesion: impacts at or below 0.97 v_a,crit stick, at or above
    /// 1.03 v_a,crit rebound, for any orientation and F_c in the paper's sweep range.
    #[test]
    fn cohesion_capture_threshold(
        fc_nano in 340.0f64..2720.0, theta in 0.0f64..3.14, phi in 0.0f64..6.28, phase in 0.0f64..1.0, below in 0.5f64..0.97,
    ) {
        let scene = material(0.97, Some(fc_nano * 1e-9), false, 71.5);
        let v_crit = capture_speed_formula(&scene).expect("Hertz with cohesion").speed;
        let direction = unit(theta, phi);
        let slow = binary_collision(&scene, below * v_crit, direction, phase).unwrap();
        prop_assert_eq!(slow.outcome, Outcome::Stuck, "{} v_crit rebounded", below);
        let fast = binary_collision(&scene, 1.03 * v_crit, direction, phase).unwrap();
        prop_assert!(matches!(fast.outcome, Outcome::Rebound { .. }), "1.03 v_crit stuck");
    }
}

/// The paper's c = 1.042 (v_a,crit = 0.594 cm/s for 680 nN), found by bisection with
/// the engine at the default dt.
#[test]
fn engine_threshold_reproduces_paper_c() {
    let scene = common::paper_scene();
    let formula = capture_speed_formula(&scene).unwrap();
    assert!((formula.c / 1.042 - 1.0).abs() < 1e-3, "formula c = {}", formula.c);
    assert!((formula.speed / 0.594e-2 - 1.0).abs() < 2e-3, "formula v = {}", formula.speed);
    let v = capture_speed(&scene, 1e-4).unwrap();
    let c = v / formula.scale;
    assert!((c / 1.042 - 1.0).abs() < 0.01, "engine c = {c}");
}

/// The MFiX calibration overshoots: e = 0.97 gives 0.97312 (physics.md §3.3), and its
/// capture constant is 0.983.
#[test]
fn mfix_damping_reproduces_its_known_bias() {
    let mut scene = material(0.97, None, false, 100.0);
    if let riser::scene::NormalLawSpec::Hertz { ref mut damping, .. } = scene.normal_law {
        *damping = riser_kernels::contact::DampingCalibration::Mfix;
    }
    let c = binary_collision(&scene, 0.05, [1.0, 0.0, 0.0], 0.5).unwrap();
    let Outcome::Rebound { restitution, .. } = c.outcome else { panic!("stuck") };
    assert!((restitution - 0.97312).abs() < 2e-4, "{restitution}");
    scene.cohesion = Some(CohesionSpec::SquareForce { force: 680e-9 });
    let f = capture_speed_formula(&scene).unwrap();
    assert!((f.c - 0.9831).abs() < 2e-3, "{}", f.c);
}

/// Collision time and peak overlap of an elastic Hertz impact agree with the
/// closed forms (physics.md §3.4).
#[test]
fn hertz_duration_and_overlap_match_closed_forms() {
    let scene = material(1.0, None, false, 400.0);
    for v in [0.005, 0.05, 0.5] {
        let c = binary_collision(&scene, v, [0.0, 1.0, 0.0], 0.5).unwrap();
        let Outcome::Rebound { restitution, contact_duration } = c.outcome else { panic!("stuck") };
        let t = scene.collision_time(v);
        assert!((contact_duration / t - 1.0).abs() < 0.01, "v = {v}: {contact_duration} vs {t}");
        let hertz = riser_kernels::contact::Hertz::same_material(1e7, 0.22, 0.0);
        let delta = hertz.max_overlap(v, scene.diameter / 4.0, scene.particle_mass() / 2.0);
        assert!((c.max_overlap / delta - 1.0).abs() < 2e-3, "v = {v}: {} vs {delta}", c.max_overlap);
        assert!((restitution - 1.0).abs() < 1e-3);
    }
}
