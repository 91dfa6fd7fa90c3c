//! Bitwise determinism: the same scene and seed give identical trajectories for any
//! thread count and any initial storage order of the same particles.

mod common;

use riser::scene::CohesionSpec;
use riser::sim::history::ContactRecord;
use riser::sim::rng::Rng;
use riser::{Scene, Simulation};

/// A cohesive, fairly dense scene with enough particles and pairs that every parallel
/// loop splits, and a thin skin so the neighbour list is rebuilt often.
fn busy_scene() -> Scene {
    let mut s = common::paper_scene();
    s.box_size = [36.0 * s.diameter; 3];
    s.particle_count =
        (0.2 * s.box_size.iter().product::<f64>() / (std::f64::consts::PI / 6.0 * s.diameter.powi(3))) as usize;
    s.cohesion = Some(CohesionSpec::SquareForce { force: 2720e-9 });
    s.granular_temperature = Some(0.05f64.powi(2));
    s.skin = 0.1 * s.diameter;
    s
}

/// Everything that evolves, in id order, as bits.
#[derive(Debug, PartialEq)]
struct Fingerprint {
    columns: Vec<[u64; 9]>,
    contacts: Vec<((u64, u64), [u64; 3])>,
    collisions: u64,
    energy: [u64; 3],
}

fn fingerprint(sim: &Simulation) -> Fingerprint {
    let slots = sim.slots_by_id();
    let p = sim.particles();
    let columns = slots
        .iter()
        .map(|&k| {
            let k = k as usize;
            [p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], p.fx[k], p.fy[k], p.fz[k]].map(f64::to_bits)
        })
        .collect();
    let contacts = sim
        .history()
        .iter()
        .map(|(&key, r): (&(u64, u64), &ContactRecord)| {
            (key, [r.onset_step, r.onset_time.to_bits(), r.impact_speed.to_bits()])
        })
        .collect();
    Fingerprint {
        columns,
        contacts,
        collisions: sim.history().collisions,
        energy: sim.kinetic_energy().map(f64::to_bits),
    }
}

fn run(sim: &mut Simulation, threads: usize, steps: usize) -> Fingerprint {
    // Small leaves, so every parallel loop splits many times even at this size.
    riser_kernels::fork_join::set_grains(STREAM_GRAIN, PAIR_GRAIN);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        for _ in 0..steps {
            sim.step().unwrap();
        }
    });
    fingerprint(sim)
}

/// Dense cohesive random configurations with sizes up to tenfold give the same bits for
/// 1, 2 and 3 threads and for a shuffled storage order.
mod sizes {
    use super::{busy_scene, common, run, Rng, Simulation};
    use proptest::prelude::{any, prop_assert, prop_assert_eq, proptest, ProptestConfig};

    proptest! {
        #![proptest_config(ProptestConfig { cases: 8, ..ProptestConfig::default() })]

        #[test]
        fn sizes_up_to_tenfold_are_identical_for_any_thread_count_and_storage_order(
            seed in any::<u64>(),
            ratio in 1.5f64..10.0,
            n in 200usize..600,
        ) {
            let mut scene = busy_scene();
            let d = scene.diameter;
            let largest = ratio * d;
            let mean_volume = std::f64::consts::PI / 6.0 * (0.2 * largest.powi(3) + 0.8 * d.powi(3));
            let length = ((n as f64) * mean_volume / 0.25).cbrt().max(3.5 * largest);
            scene.box_size = [length; 3];
            scene.particle_count = n;
            let size = |rng: &mut Rng| if rng.uniform() < 0.2 { largest } else { d * ratio.powf(0.3 * rng.uniform()) };
            let particles = common::configuration(seed, n, length, &size, scene.density, 0.05);
            let base = Simulation::from_particles(scene.clone(), particles.clone()).unwrap();
            let one = run(&mut base.clone(), 1, 300);
            prop_assert!(one.collisions > 0, "the case must collide");
            prop_assert_eq!(&one, &run(&mut base.clone(), 2, 300));
            prop_assert_eq!(&one, &run(&mut base.clone(), 3, 300));
            let mut order: Vec<u32> = (0..particles.len() as u32).collect();
            let mut rng = Rng::new(seed ^ 1);
            for k in (1..order.len()).rev() {
                order.swap(k, (rng.next_u64() % (k as u64 + 1)) as usize);
            }
            let mut shuffled = particles;
            shuffled.permute(&order, &mut Vec::new());
            prop_assert_eq!(&one, &run(&mut Simulation::from_particles(scene, shuffled).unwrap(), 2, 300));
        }
    }
}

const STEPS: usize = 3000;
const STREAM_GRAIN: usize = 1000;
const PAIR_GRAIN: usize = 100;

#[test]
fn identical_for_one_two_and_three_threads() {
    let base = Simulation::new(busy_scene()).unwrap();
    assert!(base.particles().len() > 4 * STREAM_GRAIN, "every loop must split");
    let one = run(&mut base.clone(), 1, STEPS);
    let mut two_sim = base.clone();
    let two = run(&mut two_sim, 2, STEPS);
    assert!(two_sim.timers().rebuilds > 5, "the run must cross several rebuilds");
    assert!(two_sim.neighbour_pairs() > 4 * PAIR_GRAIN, "the pair loop must split");
    assert!(one.collisions > 100 && !one.contacts.is_empty(), "collisions {}", one.collisions);
    assert_eq!(one, two);
    assert_eq!(one, run(&mut base.clone(), 3, STEPS));
}

#[test]
fn identical_for_any_initial_storage_order() {
    let scene = busy_scene();
    let reference = Simulation::new(scene.clone()).unwrap();
    for seed in [1u64, 2, 3] {
        let mut particles = reference.particles().clone();
        let mut order: Vec<u32> = (0..particles.len() as u32).collect();
        let mut rng = Rng::new(seed);
        for k in (1..order.len()).rev() {
            order.swap(k, (rng.next_u64() % (k as u64 + 1)) as usize);
        }
        particles.permute(&order, &mut Vec::new());
        let mut shuffled = Simulation::from_particles(scene.clone(), particles).unwrap();
        assert_eq!(run(&mut reference.clone(), 2, STEPS), run(&mut shuffled, 2, STEPS), "shuffle seed {seed}");
    }
}

/// Rebuilding the neighbour list at other moments changes storage order and the pair
/// list, never the trajectory: a particle's force sum runs in partner-id order and the
/// contact state is restored from the id-keyed history.
#[test]
fn identical_for_any_skin() {
    let scene = busy_scene();
    let mut thick = scene.clone();
    thick.skin = 0.4 * scene.diameter;
    let a = run(&mut Simulation::new(scene).unwrap(), 2, STEPS);
    let b = run(&mut Simulation::new(thick).unwrap(), 2, STEPS);
    assert_eq!(a, b);
}

/// With gas, too: the coupling's per-particle loops (drag coefficients, held forces) run
/// in parallel leaves and the deposits' cell sums serially in id order, so the particles
/// and the gas fields come out the same bits for 1, 2 and 3 threads.
#[test]
fn coupled_steps_are_identical_for_one_two_and_three_threads() {
    let base = Simulation::new(Scene::parse(riser::DEFAULT_SCENE).unwrap()).unwrap();
    assert!(base.particles().len() > 10 * PAIR_GRAIN, "the coupling's loops must split");
    let bits = |threads: usize| {
        let mut sim = base.clone();
        let particles = run(&mut sim, threads, 5);
        let gas = sim.gas().unwrap();
        let fields: Vec<u64> = gas.state.vel.iter().flatten().chain(&gas.state.pressure).map(|v| v.to_bits()).collect();
        let held: Vec<u64> = [&sim.particles().ax, &sim.particles().ay, &sim.particles().az]
            .into_iter()
            .flatten()
            .map(|v| v.to_bits())
            .collect();
        (particles, fields, held)
    };
    let one = bits(1);
    assert_eq!(one, bits(2), "2 threads");
    assert_eq!(one, bits(3), "3 threads");
}
