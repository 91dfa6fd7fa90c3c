//! Order of convergence of the restitution error with the DEM step.
//!
//! Symplectic Euler with the dashpot's half-step velocity predictor and the step
//! fraction weighting of force jumps is second order: halving dt divides the error by
//! about four. This measures it for the linear law at e = 0.3, where the error is
//! largest and free of the phase noise of contact detection; the Hertz law's error at
//! the paper's dt is below 0.4% (see `laws.rs`), with a floor near 2e-4.

mod common;

use riser::studies::collision::{binary_collision, Outcome};

fn error(steps_per_collision: f64) -> f64 {
    let scene = common::material(0.3, None, true, steps_per_collision);
    let Outcome::Rebound { restitution, .. } = binary_collision(&scene, 0.1, [1.0, 0.0, 0.0], 0.5).unwrap().outcome
    else {
        panic!("stuck")
    };
    (restitution / 0.3 - 1.0).abs()
}

#[test]
fn restitution_error_falls_at_second_order() {
    let steps = [20.0, 40.0, 80.0, 160.0];
    let errors: Vec<f64> = steps.iter().map(|&s| error(s)).collect();
    for w in errors.windows(2) {
        let order = (w[0] / w[1]).log2();
        assert!(order > 1.7, "errors {errors:?}: observed order {order}");
        eprintln!("restitution error {:.3e} -> {:.3e}: order {order:.2}", w[0], w[1]);
    }
}
