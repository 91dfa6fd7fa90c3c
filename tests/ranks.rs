//! Domain decomposition (`riser::sim::ranks`): slabs (along y, or along z at a spread gas
//! step's planes) with ghosts and migration give the single process's bits for any rank
//! count, here with ranks as threads of one process (the MPI build's tests, `tests/mpi.rs`,
//! run the same engine under mpirun).

mod common;

use riser::scene::CohesionSpec;
use riser::sim::comm::Threads;
use riser::sim::history::StepEvents;
use riser::sim::ranks::Rank;
use riser::{Scene, Simulation};

/// Cohesive, dense and hot, with a thin skin: many contacts, many rebuilds, and
/// particles that cross the slabs' faces and the periodic seam between rebuilds.
fn busy_scene() -> Scene {
    let mut s = common::paper_scene();
    s.box_size = [20.0 * s.diameter, 48.0 * s.diameter, 20.0 * s.diameter];
    s.particle_count =
        (0.2 * s.box_size.iter().product::<f64>() / (std::f64::consts::PI / 6.0 * s.diameter.powi(3))) as usize;
    s.cohesion = Some(CohesionSpec::SquareForce { force: 2720e-9 });
    s.granular_temperature = Some(0.3f64.powi(2));
    s.skin = 0.1 * s.diameter;
    s
}

/// Frictional, rolling grains on lined walls at y = 0 and y = L (the decomposed axis).
fn chute_scene() -> Scene {
    let mut s =
        Scene::load(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/rough_chute.toml"))).unwrap();
    s.granular_temperature = Some(0.5f64.powi(2));
    s.skin = 0.1 * s.diameter;
    s
}

/// Everything a step changes, in id order, as bits: columns, contacts with their
/// displacements, wall contacts, collisions, and each step's events.
#[derive(Debug, PartialEq)]
struct Bits {
    columns: Vec<Vec<u64>>,
    contacts: Vec<String>,
    collisions: u64,
    events: Vec<StepEvents>,
}

fn bits(sim: &Simulation, events: Vec<StepEvents>) -> Bits {
    let p = sim.particles();
    let columns = sim
        .slots_by_id()
        .iter()
        .map(|&k| {
            let k = k as usize;
            let mut c = vec![p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], p.fx[k], p.fy[k], p.fz[k]];
            if p.spins() {
                c.extend([p.wx[k], p.wy[k], p.wz[k]]);
            }
            c.into_iter().map(f64::to_bits).collect()
        })
        .collect();
    let history = sim.history_as_it_stands();
    let mut contacts: Vec<String> =
        history.iter().map(|(key, record)| format!("{key:?} {record:?} {:?}", history.strain(*key))).collect();
    contacts.extend(history.wall_contacts().map(|(key, strain)| format!("wall {key:?} {strain:?}")));
    Bits { columns, contacts, collisions: history.collisions, events }
}

fn single(sim: &mut Simulation, steps: usize) -> Bits {
    let mut events = Vec::new();
    for _ in 0..steps {
        sim.step().unwrap();
        events.push(sim.events().clone());
    }
    bits(sim, events)
}

/// Steps `full` on `count` ranks and gathers the state on rank 0, which it returns
/// with the bits and the whole-system rebuilds and migration traffic.
fn decomposed(full: &Simulation, count: usize, steps: usize) -> (Simulation, Bits, u64, u64) {
    let (shown, bits, rebuilds, migrated, _) = decomposed_forwarding(full, count, steps);
    (shown, bits, rebuilds, migrated)
}

/// [`decomposed`], and the held gas accelerations the ranks forwarded to owners.
fn decomposed_forwarding(full: &Simulation, count: usize, steps: usize) -> (Simulation, Bits, u64, u64, u64) {
    std::thread::scope(|s| {
        let handles: Vec<_> = Threads::group(count)
            .into_iter()
            .map(|comm| {
                s.spawn(move || {
                    let mut rank = Rank::new(Box::new(comm), full);
                    let mut shown = full.clone();
                    let mut events = Vec::new();
                    for _ in 0..steps {
                        rank.step(false).unwrap();
                        rank.show_step(&mut shown);
                        events.push(shown.events().clone());
                    }
                    let is_root = rank.comm().rank() == 0;
                    rank.gather(is_root.then_some(&mut shown));
                    (shown, events, rank.rebuilds, rank.words_sent[1], rank.held_forwarded)
                })
            })
            .collect();
        let mut results: Vec<_> = handles.into_iter().map(|h| h.join().unwrap()).collect();
        let migrated: u64 = results.iter().map(|r| r.3).sum();
        let forwarded: u64 = results.iter().map(|r| r.4).sum();
        let (shown, events, rebuilds, _, _) = results.swap_remove(0);
        let b = bits(&shown, events);
        (shown, b, rebuilds, migrated, forwarded)
    })
}

#[test]
fn cohesive_steps_are_the_single_process_bits_for_one_to_four_ranks() {
    let scene = busy_scene();
    let full = Simulation::new(scene).unwrap();
    let steps = 300;
    let reference = single(&mut full.clone(), steps);
    assert!(reference.events.iter().map(|e| e.began.len() + e.ended.len()).sum::<usize>() > 50, "contacts happen");
    for count in 1..=4 {
        let (_, got, rebuilds, migrated) = decomposed(&full, count, steps);
        assert!(rebuilds >= 3, "{count} ranks: rebuilds ({rebuilds}) migrate the particles");
        assert!(count == 1 || migrated > 0, "{count} ranks: particles and contacts cross the slabs");
        assert!(got == reference, "{count} ranks differ from one process");
    }
}

#[test]
fn frictional_rolling_grains_on_lined_walls_across_the_slabs() {
    let full = Simulation::new(chute_scene()).unwrap();
    let steps = 600;
    let reference = single(&mut full.clone(), steps);
    assert!(reference.contacts.iter().any(|c| c.starts_with("wall")), "grains touch the lining");
    for count in [2, 3] {
        let (_, got, _, _) = decomposed(&full, count, steps);
        assert!(got == reference, "{count} ranks differ from one process");
    }
}

/// A state gathered from 2 ranks continues on 3 (and on 1) to the bits of one process
/// that never stopped: the gathered state is all a checkpoint holds.
#[test]
fn a_state_gathered_from_two_ranks_continues_on_three_and_on_one() {
    let full = Simulation::new(busy_scene()).unwrap();
    let (first, second) = (150, 150);
    let reference = single(&mut full.clone(), first + second);
    let (gathered, before, _, _) = decomposed(&full, 2, first);
    for count in [3, 1] {
        let (_, after, _, _) = decomposed(&gathered, count, second);
        let mut events = before.events.clone();
        events.extend(after.events.clone());
        assert!(Bits { events, ..after } == reference, "2 ranks, then {count}");
    }
}

/// The built-in CFD-DEM scene, with its gas step spread over the ranks and (trilinear
/// coupling) taken whole by each: particles, gas fields, held accelerations and the
/// momentum ledger are the single process's bits on 2 and 3 ranks.
#[test]
fn coupled_steps_are_the_single_process_bits_for_two_and_three_ranks() {
    let mut scene = Scene::parse(riser::DEFAULT_SCENE).unwrap();
    scene.granular_temperature = Some(0.05f64.powi(2));
    // Multi-rate off: every sub-step steps every grain (multi-rate is tested below).
    scene.multirate = false;
    let full = Simulation::new(scene).unwrap();
    let steps = 30;
    let gas_bits = |sim: &Simulation| {
        let gas = sim.gas().unwrap();
        let fields = gas.state.vel.iter().flatten().chain(&gas.state.pressure).map(|v| v.to_bits());
        let ledger = [gas.ledger.residual(), gas.worst_residual].map(f64::to_bits);
        let p = sim.particles();
        let slots = sim.slots_by_id();
        let held: Vec<u64> = slots
            .iter()
            .flat_map(|&k| [p.ax[k as usize], p.ay[k as usize], p.az[k as usize]].map(f64::to_bits))
            .collect();
        (fields.collect::<Vec<_>>(), ledger, held)
    };
    // Particle-in-cell, whose gas step the ranks spread by z-planes (and their particles'
    // slabs with it), and the trilinear scheme, whose gas step every rank takes whole.
    let mut trilinear = full.scene().clone();
    trilinear.gas.as_mut().unwrap().coupling = riser_kernels::coupling::Scheme::LinearHat;
    for (spread, full) in [(true, full.clone()), (false, Simulation::new(trilinear).unwrap())] {
        let mut one = full.clone();
        let reference = single(&mut one, steps);
        for count in [2, 3] {
            let (shown, got, _, _, forwarded) = decomposed_forwarding(&full, count, steps);
            assert!(got == reference, "{count} ranks: particles differ from one process");
            assert!(gas_bits(&shown) == gas_bits(&one), "{count} ranks: gas differs from one process");
            // Grains drift out of their slabs between rebuilds: the rank of the planes
            // they reach computes their gas forces and sends them to the owner.
            assert_eq!(forwarded > 0, spread, "{count} ranks: {forwarded} held forces forwarded");
        }
    }
}

/// Gas cells of one diameter, so that the cells holding two grains are floored at
/// random close packing: on 2 and 3 ranks the held forces (through the pressure shares
/// of the floored cells) and the merged packing report are one process's bits.
#[test]
fn floored_cells_on_some_ranks_keep_the_bits() {
    let mut scene = Scene::parse(riser::DEFAULT_SCENE).unwrap();
    scene.granular_temperature = Some(0.05f64.powi(2));
    scene.multirate = false;
    let gas = scene.gas.as_mut().unwrap();
    gas.cell_size = scene.diameter;
    gas.dt = 2.0e-6;
    // Few enough grains that a few cells hold two and some ranks' planes none.
    scene.particle_count /= 3;
    let full = Simulation::new(scene).unwrap();
    let steps = 40;
    let mut one = full.clone();
    let reference = single(&mut one, steps);
    let packing = one.gas().unwrap().packing;
    assert!(packing.floored_cells > 0, "the scene floors cells: {packing:?}");
    let held = |sim: &Simulation| {
        let (p, slots) = (sim.particles(), sim.slots_by_id());
        slots
            .iter()
            .flat_map(|&k| [p.ax[k as usize], p.ay[k as usize], p.az[k as usize]].map(f64::to_bits))
            .collect::<Vec<_>>()
    };
    for count in [2, 3] {
        let (shown, got, _, _) = decomposed(&full, count, steps);
        assert!(got == reference, "{count} ranks: particles differ from one process");
        assert!(held(&shown) == held(&one), "{count} ranks: held forces differ");
        assert_eq!(shown.gas().unwrap().packing, packing, "{count} ranks: packing");
    }
}

/// Multi-rate stepping (the built-in scene's, on by default with gas, and without gas):
/// the whole system's bounds, classification, wake-ups and free flight give one
/// process's bits on 2 and 3 ranks.
#[test]
fn multirate_steps_are_the_single_process_bits_for_two_and_three_ranks() {
    let mut dem = busy_scene();
    dem.multirate = true;
    dem.granular_temperature = Some(0.05f64.powi(2));
    dem.particle_count /= 10;
    let mut coupled = Scene::parse(riser::DEFAULT_SCENE).unwrap();
    coupled.granular_temperature = Some(0.05f64.powi(2));
    assert!(coupled.multirate);
    for (name, scene, steps) in [("dem", dem, 6), ("coupled", coupled, 30)] {
        let full = Simulation::new(scene).unwrap();
        let mut one = full.clone();
        let reference = single(&mut one, steps);
        let stats = one.multirate_stats().unwrap();
        assert!(stats.active_fraction() > 0.0 && stats.active_fraction() < 1.0, "{name}: {stats:?}");
        for count in [2, 3] {
            let (shown, got, _, _) = decomposed(&full, count, steps);
            assert!(got == reference, "{name}: {count} ranks differ from one process");
            let fraction = |s: &Simulation| s.active_fraction().map(f64::to_bits);
            assert_eq!(fraction(&shown), fraction(&one), "{name}: {count} ranks report another active fraction");
        }
    }
}

/// A heavy grain hits a light one across the slabs' face: the light one leaves faster
/// than the speed bound (1.25 times the fastest grain), so every free grain is woken
/// mid-interval; fast grains and a thin skin rebuild the list inside intervals too.
#[test]
fn wake_ups_and_rebuilds_inside_multirate_intervals_keep_the_bits() {
    let mut scene = busy_scene();
    scene.multirate = true;
    scene.cohesion = None;
    // Wide enough that the list covers an interval's margin at 0.6 m/s.
    scene.skin = 0.6 * scene.diameter;
    let (d, l) = (scene.diameter, scene.box_size);
    let r = 0.5 * d;
    let mass = scene.mass_of(d);
    let mut particles = riser_kernels::Particles::with_capacity(64);
    let y0 = 0.5 * l[1] - 2.0 * d;
    particles.push(0, [0.5 * l[0], y0, 0.5 * l[2]], [0.0, 0.5, 0.0], 2.0 * r, 8.0 * mass);
    particles.push(1, [0.5 * l[0], y0 + 3.0 * r + 0.1 * d, 0.5 * l[2]], [0.0; 3], r, mass);
    // Slow grains on a lattice away from the pair: free in most intervals.
    let mut id = 2;
    for i in 0..4 {
        for j in 0..6 {
            for k in 0..2 {
                let at = [(2.0 + 4.0 * i as f64) * d, (2.0 + 8.0 * j as f64) * d, (2.0 + 12.0 * k as f64) * d];
                let v = [0.01 * (i as f64 - 1.5), 0.01 * (j as f64 - 2.5), 0.01 * (k as f64 - 0.5)];
                particles.push(id, at, v, r, mass);
                id += 1;
            }
        }
    }
    scene.particle_count = particles.len();
    let full = Simulation::from_particles(scene, particles).unwrap();
    let steps = 12;
    let mut one = full.clone();
    let reference = single(&mut one, steps);
    let stats = one.multirate_stats().unwrap();
    assert!(stats.woken > 0, "the light grain outruns the bound: {stats:?}");
    for count in [2, 3] {
        let (_, got, _, _) = decomposed(&full, count, steps);
        assert!(got == reference, "{count} ranks differ from one process");
    }
}

/// The other cohesion laws and several sizes: JKR (a neck held into negative overlap),
/// van der Waals across a gap, and a log-normal CFD-DEM bed with multi-rate stepping,
/// each on 2 and 3 ranks, give one process's bits.
#[test]
fn jkr_van_der_waals_and_several_sizes_keep_the_bits() {
    let dense = |text: String| {
        let mut s = Scene::parse(&text).unwrap();
        s.box_size = [16.0 * s.diameter, 36.0 * s.diameter, 16.0 * s.diameter];
        s.particle_count =
            (0.15 * s.box_size.iter().product::<f64>() / (std::f64::consts::PI / 6.0 * s.diameter.powi(3))) as usize;
        s.granular_temperature = Some(0.1f64.powi(2));
        s.skin = 0.2 * s.diameter;
        s
    };
    let read = |name: &str| {
        std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(name)).unwrap()
    };
    let mut sized = Scene::parse(&riser::DEFAULT_SCENE.replace(
        "solid_fraction = 0.01\n",
        "solid_fraction = 0.01\n\n[particles.sizes]\nmedian = \"1 d\"\nsigma = 0.25\nmin = \"0.6 d\"\nmax = \"1.8 d\"\n",
    ))
    .unwrap();
    sized.granular_temperature = Some(0.05f64.powi(2));
    assert!(sized.sizes.is_some() && sized.multirate);
    for (name, scene, steps) in [
        ("jkr", dense(read("bench_w60_jkr.toml")), 400),
        ("van der waals", dense(read("bench_w60_vdw.toml")), 400),
        ("log-normal sizes", sized, 20),
    ] {
        let full = Simulation::new(scene).unwrap();
        let reference = single(&mut full.clone(), steps);
        assert!(reference.collisions > 10, "{name}: contacts happen ({})", reference.collisions);
        for count in [2, 3] {
            let (_, got, _, _) = decomposed(&full, count, steps);
            assert!(got == reference, "{name}: {count} ranks differ from one process");
        }
    }
}
