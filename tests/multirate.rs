//! Multi-rate DEM never misses a contact (issue 12): on generated scenes (dilute and dense,
//! cohesive, with gravity and gas, fast particles, pairs across the periodic seam) every
//! contact onset (pair and step) is the one full sub-stepping gives, and the end states
//! agree to round-off.

use proptest::prelude::*;
use riser::{Scene, Simulation};

/// Onsets (pair, step) in order, and the end state (positions and velocities in id order).
struct Outcome {
    onsets: Vec<((u64, u64), u64)>,
    positions: Vec<[f64; 3]>,
    velocities: Vec<[f64; 3]>,
    box_size: [f64; 3],
}

fn run(text: &str, multirate: bool, until_step: u64) -> Outcome {
    let text = text.replace("multirate = true", &format!("multirate = {multirate}"));
    let mut sim = Simulation::new(Scene::parse(&text).unwrap()).unwrap();
    let mut onsets = Vec::new();
    while sim.clock().step < until_step {
        sim.step().unwrap();
        onsets.extend(sim.events().began.iter().map(|(key, record)| (*key, record.onset_step)));
    }
    let p = sim.particles();
    let slots = sim.slots_by_id();
    let positions = slots.iter().map(|&k| [p.x[k as usize], p.y[k as usize], p.z[k as usize]]).collect();
    let velocities = slots.iter().map(|&k| [p.vx[k as usize], p.vy[k as usize], p.vz[k as usize]]).collect();
    Outcome { onsets, positions, velocities, box_size: sim.scene().box_size }
}

/// A scene of the paper's material: `edge` diameters cubed (gas boxes are 1 x 2 x 1 of
/// it), solid fraction `phi`, granular temperature `temperature` [m²/s²].
fn scene(edge: u32, phi: f64, temperature: f64, cohesion: bool, gravity: bool, gas: bool, seed: u64) -> String {
    let height = if gas { 2 * edge } else { edge };
    let mut text = format!(
        "format = 1\nname = \"multirate\"\nseed = {seed}\n\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\n\
         solid_fraction = {phi}\ngranular_temperature = {temperature:e}\n\n[box]\n\
         size = [\"{edge} d\", \"{height} d\", \"{edge} d\"]\n\n[contact]\nmodel = \"hertz\"\nrestitution = 0.97\n\
         youngs_modulus = 1.0e7\npoisson_ratio = 0.22\ndamping = \"antypov_elliott\"\n\n\
         [time]\ndt = 1.0e-7\nduration = 1.0\nmultirate = true\n\n[neighbours]\nskin = \"0.5 d\"\n\n[output]\ninterval = 1.0e-3\n"
    );
    if cohesion {
        text.push_str("\n[cohesion]\nmodel = \"square_force\"\nforce = 680e-9\n");
    }
    if gravity {
        text.push_str("\n[gravity]\nacceleration = [0.0, -9.8, 0.0]\n");
    }
    if gas {
        text.push_str(
            "\n[gas]\ndensity = 0.97\nviscosity = 1.8335e-5\nsuperficial_velocity = 0.43\ndrag = \"hkl\"\n\
             coupling = \"particle_in_cell\"\ncell_size = \"2 d\"\ndt = 1.0e-5\npressure_tolerance = 1.0e-10\n",
        );
    }
    text
}

fn compare(label: &str, a: &Outcome, b: &Outcome) -> Result<(), TestCaseError> {
    prop_assert_eq!(&a.onsets, &b.onsets, "{}: contact onsets differ", label);
    let seam = |d: f64, l: f64| d - l * (d / l).round();
    for (k, (p, q)) in a.positions.iter().zip(&b.positions).enumerate() {
        for axis in 0..3 {
            let d = seam(p[axis] - q[axis], a.box_size[axis]).abs();
            prop_assert!(d < 1e-12, "{}: particle {} axis {} differs by {:e} m", label, k, axis, d);
        }
    }
    for (k, (v, w)) in a.velocities.iter().zip(&b.velocities).enumerate() {
        for axis in 0..3 {
            let d = (v[axis] - w[axis]).abs();
            prop_assert!(
                d < 1e-9 * (1.0 + v[axis].abs()),
                "{}: particle {} velocity {} differs by {:e}",
                label,
                k,
                axis,
                d
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, failure_persistence: None, ..ProptestConfig::default() })]

    /// Dilute to dense, slow to 10 m/s, with and without cohesion and gravity: the same
    /// onsets and end state as full sub-stepping.
    #[test]
    fn multirate_sees_every_contact_of_full_sub_stepping(
        edge in 12u32..24,
        phi in prop::sample::select(vec![0.002, 0.01, 0.05, 0.2]),
        speed in prop::sample::select(vec![1e-3, 1e-2, 0.1, 1.0, 3.0]),
        cohesion in any::<bool>(),
        gravity in any::<bool>(),
        seed in 0u64..1000,
    ) {
        let text = scene(edge, phi, speed * speed, cohesion, gravity, false, seed);
        let label = format!("{edge} d, phi {phi}, {speed} m/s, cohesion {cohesion}, gravity {gravity}, seed {seed}");
        let steps = 3000;
        compare(&label, &run(&text, true, steps), &run(&text, false, steps))?;
    }

    /// The same with gas: drag and pressure forces held over each fluid step.
    #[test]
    fn multirate_sees_every_contact_with_gas(half_edge in 5u32..8, phi in prop::sample::select(vec![0.01, 0.05]), seed in 0u64..1000) {
        let edge = 2 * half_edge;
        let text = scene(edge, phi, 1e-4, true, true, true, seed);
        let label = format!("gas, {edge} d, phi {phi}, seed {seed}");
        compare(&label, &run(&text, true, 2000), &run(&text, false, 2000))?;
    }
}

/// Fast pairs aimed at each other across the periodic seam, from far apart: the onset is
/// the same step with and without multirate.
#[test]
fn a_fast_pair_across_the_seam_meets_on_the_same_step() {
    for speed in [0.01, 1.0, 10.0] {
        let text = scene(16, 0.0005, 1e-6, true, false, false, 1);
        let scene_on = Scene::parse(&text).unwrap();
        let scene_off = Scene::parse(&text.replace("multirate = true", "multirate = false")).unwrap();
        let l = scene_on.box_size[0];
        let d = scene_on.diameter;
        let run = |scene: Scene| {
            let mut p = riser_kernels::Particles::with_capacity(2);
            let m = scene.particle_mass();
            // 3 d apart across x = 0, closing at `speed`.
            p.push(0, [l - 1.5 * d, 0.5 * l, 0.5 * l], [speed / 2.0, 0.0, 0.0], d / 2.0, m);
            p.push(1, [1.5 * d, 0.5 * l, 0.5 * l], [-speed / 2.0, 0.0, 0.0], d / 2.0, m);
            let mut sim = Simulation::from_particles(scene, p).unwrap();
            // A whole number of multi-rate intervals, so both runs stop at the same step.
            let steps = (((2.5 * d / speed) / 1e-7) as u64 / 100 + 10) * 100;
            let mut onsets = Vec::new();
            while sim.clock().step < steps {
                sim.step().unwrap();
                onsets.extend(sim.events().began.iter().map(|(key, r)| (*key, r.onset_step)));
            }
            onsets
        };
        let (on, off) = (run(scene_on), run(scene_off));
        assert!(!off.is_empty(), "{speed} m/s: the pair never met");
        assert_eq!(on, off, "{speed} m/s");
    }
}
