//! Singlet–doublet breakage with the engine (physics.md §8.2): the collinear and
//! perpendicular thresholds, their F_c scaling, the outcomes on either side of a
//! threshold, the bonded start, and the random survey's determinism.

mod common;

use riser::scene::CohesionSpec;
use riser::sim::history::pair_key;
use riser::studies::breakage::{BreakageError, Configuration, Doublet, Ending, A, B, C};

/// Relative bracket width of the bisections here: 0.1%, well inside the tolerances.
const TOL: f64 = 1e-3;

fn doublet(fc: f64) -> Doublet {
    let mut scene = common::paper_scene();
    scene.cohesion = Some(CohesionSpec::SquareForce { force: fc });
    Doublet::new(&scene).expect("the paper's material makes a doublet")
}

fn threshold(d: &Doublet, c: &Configuration) -> f64 {
    let t = d.threshold(c, TOL).unwrap();
    assert_eq!(t.undecided, 0, "{c:?}: {t:?}");
    t.speed.unwrap_or_else(|| panic!("{c:?} did not break up to the cap"))
}

fn assert_near(what: &str, got: f64, want: f64, rel: f64) {
    assert!((got / want - 1.0).abs() < rel, "{what}: {got} m/s, expected {want} m/s within {}%", 100.0 * rel);
}

#[test]
fn equilibrium_overlap_balances_hertz_and_cohesion() {
    let d = doublet(680e-9);
    let scene = common::paper_scene();
    let riser::scene::NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, .. } = scene.normal_law else {
        panic!("the paper's law is Hertz")
    };
    let k = riser_kernels::contact::Hertz::same_material(youngs_modulus, poisson_ratio, 0.0)
        .stiffness(scene.diameter / 4.0);
    let closed = (680e-9 / k).powf(2.0 / 3.0);
    assert!((d.equilibrium_overlap() / closed - 1.0).abs() < 1e-12, "{} vs {closed}", d.equilibrium_overlap());
    // physics.md §4.2: 82 nm, and a well of depth (3/5) F_c δ_eq.
    assert!((d.equilibrium_overlap() - 82e-9).abs() < 1e-9);
    assert!((d.well_depth() / (0.6 * 680e-9 * closed) - 1.0).abs() < 1e-9);
}

#[test]
fn the_doublet_starts_bonded_and_at_rest_relative_to_itself() {
    let d = doublet(680e-9);
    let mut sim = d.simulation(&Configuration::PERPENDICULAR, 0.1).unwrap();
    sim.step().unwrap();
    // A–B is a contact from before the run: no onset event, no collision counted.
    assert!(sim.events().began.is_empty(), "{:?}", sim.events().began);
    assert_eq!(sim.history().collisions, 0);
    assert!(sim.history().get(pair_key(A, B)).is_some());
    // At δ_eq the spring balances F_c: A and B keep their common velocity.
    let slot = |id| sim.particles().id.iter().position(|&i| i == id).unwrap();
    let (a, b) = (slot(A), slot(B));
    let dv =
        (sim.particles().vx[a] - sim.particles().vx[b]).abs() + (sim.particles().vy[a] - sim.particles().vy[b]).abs();
    assert!(dv < 1e-12, "the doublet deformed by itself: relative speed {dv} m/s");
    // Then C arrives, 2.5 steps of approach after the start, so touching at the fourth
    // force evaluation: its contact with A is the run's first collision.
    while sim.history().collisions == 0 {
        sim.step().unwrap();
    }
    assert_eq!(sim.clock().step, 4);
    assert_eq!(sim.events().began.iter().map(|e| e.0).collect::<Vec<_>>(), [pair_key(A, C)]);
}

#[test]
fn collinear_and_perpendicular_thresholds_match_physics_md() {
    let d = doublet(680e-9);
    assert_near("collinear", threshold(&d, &Configuration::COLLINEAR), 0.0694, 0.02);
    assert_near("perpendicular", threshold(&d, &Configuration::PERPENDICULAR), 0.370, 0.02);
}

#[test]
fn perpendicular_threshold_scales_as_the_square_root_of_cohesion() {
    let v1 = threshold(&doublet(680e-9), &Configuration::PERPENDICULAR);
    let v2 = threshold(&doublet(1360e-9), &Configuration::PERPENDICULAR);
    // Centrifugal breakup: m* v²/d against F_c, so v ∝ F_c^{1/2} (physics.md: 37.0 → 52.3).
    assert_near("2 F_c / F_c", v2 / v1, std::f64::consts::SQRT_2, 0.03);
    // Not the singlet capture law F_c^{5/6} (ratio 1.78).
    assert!(v2 / v1 < 1.6, "{}", v2 / v1);
}

#[test]
fn below_threshold_the_doublet_survives_above_it_three_singlets() {
    let d = doublet(680e-9);
    for config in [Configuration::COLLINEAR, Configuration::PERPENDICULAR] {
        let v = threshold(&d, &config);
        let below = d.trial(&config, 0.97 * v).unwrap();
        let above = d.trial(&config, 1.03 * v).unwrap();
        assert!(
            !below.broken() && matches!(below.ending, Ending::BoundPair(..) | Ending::Bound),
            "{config:?}: {below:?}"
        );
        assert_eq!(above.ending, Ending::ThreeSinglets, "{config:?}");
    }
    // Perpendicular, just below: the spun-up doublet itself holds and C leaves it.
    let v = threshold(&d, &Configuration::PERPENDICULAR);
    assert_eq!(d.trial(&Configuration::PERPENDICULAR, 0.97 * v).unwrap().ending, Ending::BoundPair(A, B));
    // Far below, C sticks or the energy cannot pay for three singlets.
    let slow = d.trial(&Configuration::COLLINEAR, 0.5 * d.energy_floor(&Configuration::COLLINEAR)).unwrap();
    assert_eq!((slow.ending, slow.steps), (Ending::Bound, 1));
}

#[test]
fn a_configuration_that_holds_at_the_cap_but_breaks_below_it_is_not_excluded() {
    // A near-grazing impact (b = 0.987 d) drawn in a survey: at 1.2 m/s C glances off
    // without breaking the doublet, at about 0.52 m/s it breaks it. A bisection over the
    // whole range would have excluded it; the scan finds the lowest breaking speed.
    let d = doublet(680e-9);
    let c = Configuration {
        axis: [-0.9346880379351388, -0.0281425459483901, -0.3543533107627237],
        offset: [-0.8168347365481883, 0.552344603957614],
    };
    assert!(!d.trial(&c, riser::studies::breakage::SPEED_CAP).unwrap().broken());
    // (A few of its slow trials end on the time limit, counted unbroken.)
    let v = d.threshold(&c, TOL).unwrap().speed.expect("it breaks below the cap");
    assert!(v < 0.6, "{v}");
    assert!(d.trial(&c, 1.01 * v).unwrap().broken() && !d.trial(&c, 0.99 * v).unwrap().broken());
}

#[test]
fn shielded_configurations_are_refused_and_never_drawn() {
    let d = doublet(680e-9);
    let separation = 1.0 - d.equilibrium_overlap() / d.scene().diameter;
    // B in front of A on C's line: C would hit B first.
    let behind = Configuration { axis: [-1.0, 0.0, 0.0], offset: [0.0, 0.0] };
    assert!(behind.shielded(separation));
    assert!(!Configuration::COLLINEAR.shielded(separation) && !Configuration::PERPENDICULAR.shielded(separation));
    assert!(matches!(d.trial(&behind, 0.1), Err(BreakageError::Invalid(_))));
    let mut rng = riser::sim::rng::Rng::new(5);
    let (mut drawn, mut refused) = (0, 0);
    while drawn < 2000 {
        match Configuration::random(&mut rng, separation) {
            Some(c) => {
                assert!(!c.shielded(separation) && c.impact_parameter() < 1.0, "{c:?}");
                drawn += 1;
            }
            None => refused += 1,
        }
    }
    // B hides a sizeable share of A's disc from directions near its axis.
    assert!(refused > 200 && refused < 1500, "{refused} refused of {}", drawn + refused);
}

#[test]
fn random_survey_is_deterministic_and_its_median_is_bracketed() {
    let d = doublet(680e-9);
    let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    let a = one.install(|| d.survey(16, 7, TOL, &|_, _| {})).unwrap();
    // Progress is told once per configuration, from the workers, counting to 16.
    let told = std::sync::Mutex::new(Vec::new());
    let b = two.install(|| d.survey(16, 7, TOL, &|done, of| told.lock().unwrap().push((done, of)))).unwrap();
    assert_eq!(a, b, "the same seed gave different surveys on 1 and 2 threads");
    let mut told = told.into_inner().unwrap();
    told.sort_unstable();
    assert_eq!(told, (1..=16).map(|k| (k, 16)).collect::<Vec<_>>());
    let other = d.survey(16, 8, TOL, &|_, _| {}).unwrap();
    assert_ne!(a.configurations, other.configurations);
    let collinear = threshold(&d, &Configuration::COLLINEAR);
    let perpendicular = threshold(&d, &Configuration::PERPENDICULAR);
    assert!(a.median > collinear * 0.5 && a.median < perpendicular, "median {} m/s", a.median);
    assert!(a.p10 <= a.median && a.median <= a.p90 && a.std_dev > 0.0, "{a:?}");
    assert_eq!(a.thresholds.len(), 16);
    assert_eq!(a.excluded, a.thresholds.iter().filter(|t| t.speed.is_none()).count());
}

#[test]
fn no_cohesion_is_refused_with_a_clear_error() {
    let mut scene = common::paper_scene();
    scene.cohesion = None;
    let e = Doublet::new(&scene).unwrap_err();
    assert_eq!(e, BreakageError::NoCohesion);
    assert!(e.to_string().contains("F_c"), "{e}");
}

#[test]
fn the_command_line_reports_the_thresholds() {
    let (ok, stdout, stderr) = common::riser(&[
        "threshold",
        "--breakage",
        "--samples",
        "4",
        "--seed",
        "3",
        "--tolerance",
        "1e-2",
        "--threads",
        "1",
    ]);
    assert!(ok, "{stderr}");
    for label in ["collinear", "perpendicular", "mean", "median", "std deviation", "10th / 90th", "excluded"] {
        assert!(stdout.contains(label), "no {label} in:\n{stdout}");
    }
    let (ok, _, stderr) = common::riser(&["threshold", "--samples", "4"]);
    assert!(!ok && stderr.contains("--breakage"), "{stderr}");
}
