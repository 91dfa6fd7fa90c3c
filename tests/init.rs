//! Initial states: random placement without overlap at the asked solid fraction, a
//! clear refusal when it cannot be reached, and Gaussian velocities with zero momentum.

use riser::sim::init::{gaussian_velocities, random_placement, PlacementError};
use riser::sim::rng::Rng;

#[test]
fn placement_has_no_overlap_and_fills_the_box_uniformly() {
    let d = 69e-6;
    let size = [30.0 * d, 120.0 * d, 30.0 * d];
    let n = 2062;
    let p = random_placement(&mut Rng::new(5), n, d, 1.0, size).unwrap();
    assert_eq!(p.len(), n);
    let mut min_s2 = f64::INFINITY;
    for i in 0..n {
        for j in i + 1..n {
            let s2: f64 = [(p.x[i], p.x[j], size[0]), (p.y[i], p.y[j], size[1]), (p.z[i], p.z[j], size[2])]
                .iter()
                .map(|&(a, b, l)| {
                    let t = (a - b).abs();
                    t.min(l - t).powi(2)
                })
                .sum();
            min_s2 = min_s2.min(s2);
        }
    }
    assert!(min_s2 >= d * d, "closest pair {} d apart", min_s2.sqrt() / d);
    // Each half of the box along y holds about half the particles (binomial, 5 sigma).
    let lower = p.y.iter().filter(|&&y| y < 0.5 * size[1]).count() as f64;
    assert!((lower - 0.5 * n as f64).abs() < 5.0 * (0.25 * n as f64).sqrt());
    assert_eq!(p.id, (0..n as u64).collect::<Vec<_>>());
}

#[test]
fn an_unreachable_fraction_is_refused_with_the_numbers() {
    let d = 1.0;
    // Solid fraction 0.45 is beyond random sequential addition's jamming limit (~0.38).
    let n = (0.45 * 1000.0 / (std::f64::consts::PI / 6.0)) as usize;
    let err = random_placement(&mut Rng::new(1), n, d, 1.0, [10.0; 3]).unwrap_err();
    let PlacementError::Jammed { placed, wanted, .. } = err.clone();
    assert!(placed < wanted);
    let message = err.to_string();
    assert!(
        message.contains("solid fraction 0.450") && message.contains("lower particles.solid_fraction"),
        "{message}"
    );
}

#[test]
fn gaussian_velocities_have_zero_momentum_and_the_asked_temperature() {
    let mut rng = Rng::new(9);
    let mut p = random_placement(&mut rng, 20_000, 1.0, 2.0, [200.0, 200.0, 200.0]).unwrap();
    let t = 0.0025;
    gaussian_velocities(&mut rng, &mut p, t);
    for v in [&p.vx, &p.vy, &p.vz] {
        let momentum: f64 = v.iter().map(|v| 2.0 * v).sum();
        let scale: f64 = v.iter().map(|v| 2.0 * v.abs()).sum();
        assert!(momentum.abs() < 1e-13 * scale, "{momentum}");
        let variance = v.iter().map(|v| v * v).sum::<f64>() / v.len() as f64;
        assert!((variance / t - 1.0).abs() < 0.04, "{variance}");
    }
}
