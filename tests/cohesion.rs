//! Van der Waals cohesion (MFiX's form, physics.md §4.1) beside the paper's square force:
//! the pair kernel pulls across the gap exactly as the law says and not beyond its
//! outer cut-off, an approach from rest gains the well's energy, the contact-only special
//! case has the square force's capture speed, and a scene names every bad parameter.

mod common;

use common::material;
use proptest::prelude::*;
use riser::scene::{CohesionSpec, Scene};
use riser::studies::collision::capture_speed;
use riser::Simulation;
use riser_kernels::contact::{Cohesion, ContactLaw, Frictionless, Hertz, VanDerWaals};
use riser_kernels::neighbours::{Cutoff, HAS_FORCE};
use riser_kernels::pair::pair_forces;
use riser_kernels::{CellGrid, NeighbourList, Particles, PeriodicBox};

const D: f64 = 69e-6;

/// A smooth-sphere law with its plateau below 5 nm and nothing beyond 300 nm.
const WIDE: VanDerWaals = VanDerWaals { hamaker: 1e-19, inner_cutoff: 5e-9, outer_cutoff: 3e-7, asperities: 0.0 };

proptest! {
    #![proptest_config(ProptestConfig { cases: 128, ..ProptestConfig::default() })]

    /// Two grains at surface gap z, in any direction and across the periodic seam: the
    /// force on each points at the other with magnitude A R_eq/(12 max(z, z0)²), and is
    /// absent from the outer cut-off on.
    #[test]
    fn the_pull_across_a_gap_is_the_law_and_stops_at_the_outer_cutoff(
        gap_fraction in 0.0f64..1.5,
        theta in 0.0f64..std::f64::consts::PI, phi in 0.0f64..std::f64::consts::TAU,
        at in prop::array::uniform3(0.0f64..1.0),
        asperities in prop_oneof![Just(0.0), 1e-9f64..1e-7],
    ) {
        let law = ContactLaw { normal: Hertz::same_material(1e7, 0.22, 0.05), cohesion: VanDerWaals { asperities, ..WIDE } };
        let gap = gap_fraction * WIDE.outer_cutoff;
        let n = [theta.sin() * phi.cos(), theta.sin() * phi.sin(), theta.cos()];
        let length = 4.0 * D;
        let bx = PeriodicBox::new([length; 3]);
        let first = at.map(|f| f * length);
        let second: [f64; 3] = std::array::from_fn(|a| PeriodicBox::wrap(first[a] + (D + gap) * n[a], length));
        let mut p = Particles::with_capacity(2);
        p.push(0, first, [0.0; 3], 0.5 * D, 4.3e-10);
        p.push(1, second, [0.0; 3], 0.5 * D, 4.3e-10);
        let cutoff = law.reach(0.5 * D, 0.5 * D) + 0.1 * D;
        let mut grid = CellGrid::new(&bx, cutoff, 2).unwrap();
        let mut list = NeighbourList::default();
        list.rebuild(&mut grid, &mut p, &bx, Cutoff::Uniform(cutoff), &mut Vec::new());
        prop_assert_eq!(list.pair_count(), 1, "the list reaches past the outer cut-off");
        pair_forces(&law, &Frictionless, &bx, &p, &mut list, 1e-7);
        let has_force = list.contact[0] & HAS_FORCE != 0;
        // The gap as the kernel sees it (rounding in the positions moves it by ~1e-20 m).
        let pulled = gap < WIDE.outer_cutoff * (1.0 - 1e-9);
        if gap > WIDE.outer_cutoff * (1.0 + 1e-9) || pulled {
            prop_assert_eq!(has_force, pulled, "gap {:e} m", gap);
        }
        if pulled {
            let expected = law.cohesion.force_across_gap(gap, 0.25 * D);
            let r_eq = 0.5 * D;
            let z = gap.max(WIDE.inner_cutoff);
            let rough = asperities / (asperities + r_eq) + 1.0 / (1.0 + asperities / z).powi(2);
            let formula = 1e-19 * r_eq / (12.0 * z * z) * rough;
            prop_assert!((expected / formula - 1.0).abs() < 1e-6, "{expected} vs {formula}");
            // Slot order after the rebuild is by cell; the force stored is on pair_j.
            let j = list.pair_j[0] as usize;
            let towards_j = if p.id[j] == 1 { n } else { n.map(|c| -c) };
            let f = list.pair_force[0].force;
            let along = f[0] * towards_j[0] + f[1] * towards_j[1] + f[2] * towards_j[2];
            prop_assert!((along + formula).abs() < 1e-6 * formula, "pull {along} vs -{formula}");
            let across = (0..3).map(|a| (f[a] - along * towards_j[a]).powi(2)).sum::<f64>().sqrt();
            prop_assert!(across < 1e-9 * formula, "the pull is along the line of centres");
        }
    }
}

/// A scene of the paper's grains with van der Waals `law`, nothing else (no gravity, gas).
fn scene_with(law: VanDerWaals, dt: f64) -> Scene {
    let mut scene = material(0.97, None, false, 100.0);
    scene.cohesion = Some(CohesionSpec::VanDerWaals(law));
    scene.dt = dt;
    scene
}

/// Two grains released at rest 200 nm apart fall together: at first touch their
/// approach speed is √(2 W / m*), W the well's depth from there to contact,
/// A R_eq/12 (1/z0 - 1/z) + F(z0) z0 (the plateau below z0).
#[test]
fn grains_released_in_the_attraction_meet_with_the_well_energy() {
    let dt = 1e-8;
    let mut scene = scene_with(WIDE, dt);
    scene.particle_count = 2;
    scene.box_size = [8.0 * D; 3];
    let start = 2e-7;
    let mass = scene.particle_mass();
    let mut p = Particles::with_capacity(2);
    p.push(0, [3.0 * D, 4.0 * D, 4.0 * D], [0.0; 3], 0.5 * D, mass);
    p.push(1, [4.0 * D + start, 4.0 * D, 4.0 * D], [0.0; 3], 0.5 * D, mass);
    let mut sim = Simulation::from_particles(scene, p).unwrap();
    let speed = loop {
        sim.step().unwrap();
        if let Some((_, record)) = sim.events().began.first() {
            break record.impact_speed;
        }
        assert!(sim.clock().time < 0.05, "the grains never met");
    };
    let r_eq = 0.5 * D;
    let well = 1e-19 * r_eq / 12.0 * (1.0 / WIDE.inner_cutoff - 1.0 / start)
        + WIDE.force_in_contact(0.25 * D) * WIDE.inner_cutoff;
    let expected = (2.0 * well / (0.5 * mass)).sqrt();
    assert!((speed / expected - 1.0).abs() < 0.01, "approach {speed} m/s, the well gives {expected} m/s");
}

/// Contact-only van der Waals with A = 12 z0² F_c / R_eq is the square force
/// (physics.md §4.2): the same capture speed, measured by the same bisection.
#[test]
fn contact_only_van_der_waals_captures_like_the_square_force() {
    let fc = 680e-9;
    let square = material(0.97, Some(fc), false, 100.0);
    let mimic = scene_with(VanDerWaals::as_square_force(fc, 4e-10, 0.25 * D), square.dt);
    let (a, b) = (capture_speed(&square, 1e-4).unwrap(), capture_speed(&mimic, 1e-4).unwrap());
    assert!((a / b - 1.0).abs() < 3e-4, "square force {a} m/s, its van der Waals form {b} m/s");
}

/// The same contact pull with an attraction reaching across a gap captures faster pairs:
/// the pair leaves contact still inside the well and must climb out of it.
#[test]
fn an_attraction_across_the_gap_raises_the_capture_speed() {
    let fc = 680e-9;
    let contact_only = VanDerWaals::as_square_force(fc, 4e-10, 0.25 * D);
    let reaching = VanDerWaals { outer_cutoff: 1e-7, ..contact_only };
    let dt = material(0.97, None, false, 100.0).dt;
    let (near, far) = (
        capture_speed(&scene_with(contact_only, dt), 1e-3).unwrap(),
        capture_speed(&scene_with(reaching, dt), 1e-3).unwrap(),
    );
    assert!(far > near * 1.001, "contact only {near} m/s, reaching 100 nm {far} m/s");
}

#[test]
fn a_van_der_waals_scene_names_each_bad_parameter() {
    let base = |cohesion: &str| {
        format!(
            "format = 1\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\ncount = 10\n[box]\nsize = [\"20 d\", \"20 d\", \"20 d\"]\n\
             [contact]\nmodel = \"hertz\"\nrestitution = 0.97\nyoungs_modulus = 1e7\npoisson_ratio = 0.22\n\
             [cohesion]\n{cohesion}\n[time]\ndt = 1e-7\nduration = 0.001\n"
        )
    };
    let good =
        "model = \"van_der_waals\"\nhamaker_constant = 1e-19\ninner_cutoff = \"0.4 nm\"\nouter_cutoff = \"100 nm\"";
    let scene = Scene::parse(&base(good)).expect("a valid van der Waals scene");
    let Some(CohesionSpec::VanDerWaals(vdw)) = scene.cohesion else { panic!("not van der Waals") };
    assert!((vdw.inner_cutoff - 4e-10).abs() < 1e-22 && (vdw.outer_cutoff - 1e-7).abs() < 1e-20);
    assert!(scene.bond_number().unwrap() > 0.0);
    for (cohesion, field, hint) in [
        (
            "model = \"van_der_waals\"\ninner_cutoff = \"0.4 nm\"\nouter_cutoff = 0.0",
            "cohesion.hamaker_constant",
            "needs",
        ),
        ("model = \"van_der_waals\"\nhamaker_constant = 1e-19\nouter_cutoff = 0.0", "cohesion.inner_cutoff", "needs"),
        (
            "model = \"van_der_waals\"\nhamaker_constant = 1e-19\ninner_cutoff = \"0.4 nm\"",
            "cohesion.outer_cutoff",
            "needs",
        ),
        (
            "model = \"van_der_waals\"\nhamaker_constant = 1e-19\ninner_cutoff = \"5 nm\"\nouter_cutoff = \"1 nm\"",
            "cohesion.outer_cutoff",
            "beyond inner_cutoff",
        ),
        (
            "model = \"van_der_waals\"\nhamaker_constant = -1e-19\ninner_cutoff = \"0.4 nm\"\nouter_cutoff = 0.0",
            "cohesion.hamaker_constant",
            "J",
        ),
        ("model = \"van_der_waals\"\nforce = 1e-6\nhamaker_constant = 1e-19", "cohesion.force", "not a parameter"),
        ("model = \"square_force\"\nforce = 1e-6\nouter_cutoff = \"1 nm\"", "cohesion.outer_cutoff", "not a parameter"),
        ("model = \"square_force\"", "cohesion.force", "needs"),
        (
            "model = \"van_der_waals\"\nhamaker_constant = 1e-16\ninner_cutoff = 1e-12\nouter_cutoff = 0.0",
            "cohesion.hamaker_constant",
            "weight",
        ),
    ] {
        let message = Scene::parse(&base(cohesion)).expect_err(cohesion).to_string();
        assert!(message.contains(field) && message.contains(hint), "{cohesion:?}: {message}");
    }
}

/// As a user meets it: `riser check` names the law, its pull and range, and `riser
/// threshold` bisects its capture speed.
#[test]
fn check_and_threshold_speak_van_der_waals() {
    let dir = common::scratch_dir("vdw-cli");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("vdw.toml");
    std::fs::write(
        &path,
        "format = 1\nname = \"vdw\"\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\nsolid_fraction = 0.01\n\
         [box]\nsize = [\"20 d\", \"20 d\", \"20 d\"]\n[contact]\nmodel = \"hertz\"\nrestitution = 0.97\n\
         youngs_modulus = 1e7\npoisson_ratio = 0.22\n[cohesion]\nmodel = \"van_der_waals\"\nhamaker_constant = 3.78e-20\n\
         inner_cutoff = \"0.4 nm\"\nouter_cutoff = \"100 nm\"\n[time]\ndt = 1e-7\nduration = 0.001\n",
    )
    .unwrap();
    let path = path.to_str().unwrap();
    let (ok, out, err) = common::riser(&["check", path]);
    assert!(ok, "{err}");
    assert!(out.contains("van der Waals") && out.contains("across gaps up to 1.0000e-7 m"), "{out}");
    let (ok, out, err) = common::riser(&["check", path, "--json"]);
    assert!(ok, "{err}");
    let check: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(check["cohesion"]["model"], "van_der_waals");
    let force = check["cohesion"]["force"].as_f64().unwrap();
    assert!((force / 680e-9 - 1.0).abs() < 0.01, "the pull in contact {force} N");
    let (ok, out, err) = common::riser(&["threshold", "--scene", path, "--tolerance", "1e-3", "--json"]);
    assert!(ok, "{err}");
    let threshold: serde_json::Value = serde_json::from_str(&out).unwrap();
    let speed = threshold["capture_speed_m_s"].as_f64().unwrap();
    // Above the contact-only 0.594 cm/s of the same pull (see the test above).
    assert!(speed > 0.0059 && speed < 0.007, "capture speed {speed} m/s");
    assert!(threshold["formula_capture_speed_m_s"].is_null());
}
