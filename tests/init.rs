//! Initial states: random placement without overlap at the asked solid fraction, a
//! clear refusal when it cannot be reached, and Gaussian velocities with zero momentum.

use riser::sim::init::{gaussian_velocities, random_placement, PlacementError, Sizes};
use riser::sim::rng::Rng;
use riser_kernels::Particles;

/// Squared minimum-image distance of slots `i` and `j` in the periodic box `size`.
fn separation_squared(p: &Particles, i: usize, j: usize, size: [f64; 3]) -> f64 {
    [(p.x[i], p.x[j], size[0]), (p.y[i], p.y[j], size[1]), (p.z[i], p.z[j], size[2])]
        .iter()
        .map(|&(a, b, l)| {
            let t = (a - b).abs();
            t.min(l - t).powi(2)
        })
        .sum()
}

#[test]
fn placement_has_no_overlap_and_fills_the_box_uniformly() {
    let d = 69e-6;
    let size = [30.0 * d, 120.0 * d, 30.0 * d];
    let n = 2062;
    let p = random_placement(&mut Rng::new(5), Sizes::One { count: n, diameter: d }, 2500.0, size).unwrap();
    assert_eq!(p.len(), n);
    let mut min_s2 = f64::INFINITY;
    for i in 0..n {
        for j in i + 1..n {
            let s2 = separation_squared(&p, i, j, size);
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
fn placement_of_several_sizes_keeps_every_pair_apart_by_its_own_contact_distance() {
    // A size ratio of 10 at solid fraction 0.06, placed largest first, in a box whose
    // edges are a few large diameters (so pairs straddle the periodic seam).
    let diameters: Vec<f64> = (0..400).map(|k| if k < 40 { 1.0 } else { 0.1 + 0.001 * (k % 7) as f64 }).collect();
    let size = [6.4, 8.0, 7.2];
    let p = random_placement(&mut Rng::new(3), Sizes::Each(&diameters), 1000.0, size).unwrap();
    assert_eq!(p.len(), diameters.len());
    for i in 0..p.len() {
        assert_eq!(p.radius[i], 0.5 * diameters[p.id[i] as usize]);
        let mass = 1000.0 * std::f64::consts::PI / 6.0 * diameters[i].powi(3);
        assert!((1.0 / p.inv_mass[i] / mass - 1.0).abs() < 1e-14);
        for j in i + 1..p.len() {
            let s2 = separation_squared(&p, i, j, size);
            let contact = p.radius[i] + p.radius[j];
            assert!(s2 >= contact * contact, "ids {} and {} overlap", p.id[i], p.id[j]);
        }
    }
}

#[test]
fn an_unreachable_fraction_is_refused_with_the_numbers() {
    let d = 1.0;
    // Solid fraction 0.45 is beyond random sequential addition's jamming limit (~0.38).
    let n = (0.45 * 1000.0 / (std::f64::consts::PI / 6.0)) as usize;
    let err = random_placement(&mut Rng::new(1), Sizes::One { count: n, diameter: d }, 1.0, [10.0; 3]).unwrap_err();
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
    let mut p =
        random_placement(&mut rng, Sizes::One { count: 20_000, diameter: 1.0 }, 2.0, [200.0, 200.0, 200.0]).unwrap();
    let t = 0.0025;
    gaussian_velocities(&mut rng, &mut p, t);
    for v in [&p.vx, &p.vy, &p.vz] {
        let momentum: f64 = v.iter().zip(&p.inv_mass).map(|(v, w)| v / w).sum();
        let scale: f64 = v.iter().zip(&p.inv_mass).map(|(v, w)| v.abs() / w).sum();
        assert!(momentum.abs() < 1e-13 * scale, "{momentum}");
        let variance = v.iter().map(|v| v * v).sum::<f64>() / v.len() as f64;
        assert!((variance / t - 1.0).abs() < 0.04, "{variance}");
    }
}
