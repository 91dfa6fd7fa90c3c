//! Multi-rate DEM never misses a contact (issue 12): on generated scenes (dilute and dense,
//! cohesive, with gravity and gas, fast particles, pairs across the periodic seam) every
//! contact onset (pair and step) is the one full sub-stepping gives, and the end states
//! agree to round-off.

mod common;

use proptest::prelude::*;
use riser::{Scene, Simulation};
use riser_kernels::contact::{ContactLaw, Frictionless, Hertz, SquareForce};
use riser_kernels::integrate::{contact_kick, drift, drift_bounded};
use riser_kernels::multirate::{
    bounds, classify, gather_active, interval_lists, list_covers, scatter_active, Renumbering,
};
use riser_kernels::neighbours::Cutoff;
use riser_kernels::pair::pair_forces;
use riser_kernels::{CellGrid, NeighbourList, Particles, PeriodicBox};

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

/// The paper's cohesion, and van der Waals with the same pull in contact reaching 0.05 d
/// across the gap (so classification must count the attraction's range).
const SQUARE_FORCE: &str = "model = \"square_force\"\nforce = 680e-9";
const VAN_DER_WAALS: &str =
    "model = \"van_der_waals\"\nhamaker_constant = 3.78e-20\ninner_cutoff = \"0.4 nm\"\nouter_cutoff = \"0.05 d\"";

/// A scene of the paper's material: `edge` diameters cubed (gas boxes are 1 x 2 x 1 of
/// it), solid fraction `phi`, granular temperature `temperature` [m²/s²].
fn scene(edge: u32, phi: f64, temperature: f64, cohesion: Option<&str>, gravity: bool, gas: bool, seed: u64) -> String {
    let height = if gas { 2 * edge } else { edge };
    let mut text = format!(
        "format = 1\nname = \"multirate\"\nseed = {seed}\n\n[particles]\ndiameter = \"69 um\"\ndensity = 2500.0\n\
         solid_fraction = {phi}\ngranular_temperature = {temperature:e}\n\n[box]\n\
         size = [\"{edge} d\", \"{height} d\", \"{edge} d\"]\n\n[contact]\nmodel = \"hertz\"\nrestitution = 0.97\n\
         youngs_modulus = 1.0e7\npoisson_ratio = 0.22\ndamping = \"antypov_elliott\"\n\n\
         [time]\ndt = 1.0e-7\nduration = 1.0\nmultirate = true\n\n[neighbours]\nskin = \"0.5 d\"\n\n[output]\ninterval = 1.0e-3\n"
    );
    if let Some(cohesion) = cohesion {
        text.push_str(&format!("\n[cohesion]\n{cohesion}\n"));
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
        cohesion in prop::sample::select(vec![None, Some(SQUARE_FORCE), Some(VAN_DER_WAALS)]),
        gravity in any::<bool>(),
        seed in 0u64..1000,
    ) {
        let text = scene(edge, phi, speed * speed, cohesion, gravity, false, seed);
        let label = format!("{edge} d, phi {phi}, {speed} m/s, cohesion {cohesion:?}, gravity {gravity}, seed {seed}");
        let steps = 3000;
        compare(&label, &run(&text, true, steps), &run(&text, false, steps))?;
    }

    /// The same with gas: drag and pressure forces held over each fluid step.
    #[test]
    fn multirate_sees_every_contact_with_gas(half_edge in 5u32..8, phi in prop::sample::select(vec![0.01, 0.05]), seed in 0u64..1000) {
        let edge = 2 * half_edge;
        let text = scene(edge, phi, 1e-4, Some(SQUARE_FORCE), true, true, seed);
        let label = format!("gas, {edge} d, phi {phi}, seed {seed}");
        compare(&label, &run(&text, true, 2000), &run(&text, false, 2000))?;
    }
}

/// Fast pairs aimed at each other across the periodic seam, from far apart: the onset is
/// the same step with and without multirate.
#[test]
fn a_fast_pair_across_the_seam_meets_on_the_same_step() {
    for speed in [0.01, 1.0, 10.0] {
        let text = scene(16, 0.0005, 1e-6, Some(SQUARE_FORCE), false, false, 1);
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

/// The columns a step changes, as bits, for the slots `slots`.
fn state_bits(p: &Particles, slots: &[u32]) -> Vec<[u64; 9]> {
    slots
        .iter()
        .map(|&k| {
            let k = k as usize;
            [p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], p.fx[k], p.fy[k], p.fz[k]].map(f64::to_bits)
        })
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]

    /// An interval's sub-stepped particles, gathered into a dense system of their own
    /// (`gather_active`), sub-stepped there and written back (`scatter_active`), end the
    /// interval with the very bits that sub-stepping every particle gives them, and their
    /// pairs with the same contact states and forces; the free ones wait untouched for
    /// their closed form. Generated cohesive configurations, dilute to dense, overlapping
    /// and across the seam, under gravity and a held gas force of each particle's own.
    #[test]
    fn compact_sub_steps_give_the_bits_of_full_sub_stepping(
        seed in 0u64..10_000,
        n in 10usize..250,
        edge in 8.0f64..16.0,
        log_sigma in -3.0f64..-0.7,
    ) {
        let d = 69e-6;
        let length = edge * d;
        let mut p = common::configuration(seed, n, length, &|_| d, 2500.0, 10f64.powf(log_sigma));
        let count = p.len();
        p.ax = (0..count).map(|k| 3.0 * (k as f64).sin()).collect();
        p.ay = (0..count).map(|k| 12.0 * (0.7 * k as f64).cos()).collect();
        p.az = (0..count).map(|k| -2.0 * (1.3 * k as f64).sin()).collect();
        let bx = PeriodicBox::new([length; 3]);
        let law = ContactLaw { normal: Hertz::same_material(1e7, 0.22, 0.05), cohesion: SquareForce { force: 680e-9 } };
        let (dt, steps, gravity, cutoff) = (1e-7, 100, [0.0, -9.8, 0.0], 2.0 * d);
        let mut grid = CellGrid::new(&bx, cutoff, count).unwrap();
        let mut list = NeighbourList::default();
        list.rebuild(&mut grid, &mut p, &bx, Cutoff::Uniform(cutoff), &mut Vec::new());
        let full_step = |p: &mut Particles, list: &mut NeighbourList| {
            pair_forces(&law, &Frictionless, &bx, p, list, dt);
            contact_kick(p, list, dt);
            drift::<true, true>(p, list, &bx, dt, gravity, f64::INFINITY);
        };
        // Contacts made and forces in the columns before the interval starts.
        for _ in 0..20 {
            full_step(&mut p, &mut list);
        }
        let b = bounds(&p, &list, &bx, gravity, steps as f64 * dt, dt);
        prop_assume!(list_covers(&b, cutoff, d));
        let (mut flags, mut active, mut free, mut pairs, mut touched) = Default::default();
        classify(&p, &list, &bx, 0.0, b.margin, &mut flags, &mut active, &mut free);
        interval_lists(&list, &flags, &mut pairs, &mut touched);

        let (mut full, mut full_list) = (p.clone(), list.clone());
        let (mut sub, mut sub_list) = (Particles::default(), NeighbourList::default());
        gather_active(&p, &list, &active, &pairs, &touched, &mut Renumbering::default(), &mut sub, &mut sub_list);
        let free_before = state_bits(&p, &free);
        let mut outran = false;
        for _ in 0..steps {
            full_step(&mut full, &mut full_list);
            pair_forces(&law, &Frictionless, &bx, &sub, &mut sub_list, dt);
            contact_kick(&mut sub, &sub_list, dt);
            outran |= drift_bounded::<true, true>(&mut sub, &sub_list, &bx, dt, gravity, f64::INFINITY, b.speed_bound).1;
        }
        // Beyond the speed bound the driver wakes every free particle; not this case.
        prop_assume!(!outran);
        scatter_active(&sub, &sub_list, &active, &pairs, &mut p, &mut list);
        prop_assert!(state_bits(&p, &active) == state_bits(&full, &active), "sub-stepped particles differ");
        prop_assert!(state_bits(&p, &free) == free_before, "a free particle moved");
        for &k in &pairs {
            let k = k as usize;
            prop_assert_eq!(list.contact[k], full_list.contact[k], "pair {}", k);
            let force = |l: &NeighbourList| l.pair_force[k].force.map(f64::to_bits);
            prop_assert_eq!(force(&list), force(&full_list), "pair {}", k);
        }
    }
}
