//! The benchmarks' scenes: `scenes/bench_w60.toml`'s material and settings (d = 69 um,
//! Hertz e = 0.97, E = 1e7, no gravity, T = 2.5e-3 m²/s², dt = 1e-7 s, skin 0.5 d) in a
//! W x 4W x W box sized for a particle count and solid fraction; and the variants of
//! the absent-physics benchmark. Each bench uses a part of it.
#![allow(dead_code)]

use riser::scene::CohesionSpec;
use riser::{Scene, Simulation};
use riser_kernels::contact::{ContactLaw, Frictionless, Hertz, NoCohesion};
use riser_kernels::integrate::{contact_kick, drift};
use riser_kernels::neighbours::Cutoff;
use riser_kernels::pair::pair_forces;
use riser_kernels::periodic::PeriodicBox;
use riser_kernels::{CellGrid, NeighbourList};

/// `count` particles at solid fraction `solid_fraction`, with square-force cohesion of
/// `cohesion` [N] if given.
pub fn bench_scene(name: String, count: usize, solid_fraction: f64, cohesion: Option<f64>) -> Scene {
    let mut scene = Scene::parse(include_str!("../../scenes/bench_w60.toml")).expect("bench_w60 is valid");
    let w = (count as f64 * std::f64::consts::PI / 6.0 / solid_fraction / 4.0).cbrt() * scene.diameter;
    scene.name = name;
    scene.box_size = [w, 4.0 * w, w];
    scene.particle_count = count;
    scene.cohesion = cohesion.map(|force| CohesionSpec::SquareForce { force });
    scene
}

/// Particles of the absent-physics variants.
pub const PHYSICS_COUNT: usize = 16_384;
/// Untimed steps before measuring a variant.
pub const WARMUP_STEPS: usize = 300;

/// The absent-physics variants: name, cohesion force [N], gravity [m/s²].
pub const PHYSICS_VARIANTS: [(&str, Option<f64>, Option<[f64; 3]>); 6] = [
    ("absent", None, None),
    ("zero_cohesion", Some(0.0), None),
    ("zero_gravity", None, Some([0.0; 3])),
    ("zero_both", Some(0.0), Some([0.0; 3])),
    ("cohesion", Some(680e-9), None),
    ("gravity", None, Some([0.0, -9.8, 0.0])),
];

/// The bench scene at `PHYSICS_COUNT` particles with the given cohesion and gravity.
pub fn physics_variant(cohesion: Option<f64>, gravity: Option<[f64; 3]>) -> Scene {
    let mut scene = bench_scene(format!("physics_{PHYSICS_COUNT}"), PHYSICS_COUNT, 0.01, cohesion);
    scene.gravity = gravity;
    scene
}

/// A simulation of `scene` after `WARMUP_STEPS` untimed steps.
pub fn warmed(scene: Scene) -> Simulation {
    let mut sim = Simulation::new(scene).expect("bench state can be placed");
    for _ in 0..WARMUP_STEPS {
        sim.step().expect("warm-up step");
    }
    sim
}

/// The DEM kernels alone, as a DEM-only code would call them.
pub struct KernelOnly {
    particles: riser_kernels::Particles,
    bx: PeriodicBox,
    grid: CellGrid,
    list: NeighbourList,
    law: ContactLaw<Hertz, NoCohesion>,
    cutoff: f64,
    dt: f64,
    trigger: f64,
    rebuild: bool,
    scratch: Vec<f64>,
}

impl KernelOnly {
    pub fn new(scene: &Scene) -> Self {
        let sim = Simulation::new(scene.clone()).expect("bench state can be placed");
        let riser::scene::NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } = scene.normal_law else {
            unreachable!("bench_w60 is Hertz")
        };
        let law = ContactLaw {
            normal: Hertz::same_material(youngs_modulus, poisson_ratio, damping.alpha(scene.restitution)),
            cohesion: NoCohesion,
        };
        let cutoff = scene.neighbour_cutoff();
        let bx = PeriodicBox::new(scene.box_size);
        let grid = CellGrid::new(&bx, cutoff, sim.particles().len()).expect("grid");
        let mut k = Self {
            particles: sim.particles().clone(),
            bx,
            grid,
            list: NeighbourList::default(),
            law,
            cutoff,
            dt: scene.dt,
            trigger: 0.5 * scene.skin,
            rebuild: true,
            scratch: Vec::new(),
        };
        for _ in 0..WARMUP_STEPS {
            k.step();
        }
        k
    }

    pub fn step(&mut self) {
        if self.rebuild {
            self.list.rebuild(
                &mut self.grid,
                &mut self.particles,
                &self.bx,
                Cutoff::Uniform(self.cutoff),
                &mut self.scratch,
            );
        }
        pair_forces(&self.law, &Frictionless, &self.bx, &self.particles, &mut self.list, self.dt);
        contact_kick(&mut self.particles, &self.list, self.dt);
        let d = drift::<false, false>(&mut self.particles, &self.list, &self.bx, self.dt, [0.0; 3], self.trigger);
        self.rebuild = d.beyond_trigger;
    }
}

/// Runs `benches` inside a rayon pool, as `riser` runs its steps (main.rs wraps
/// everything in `pool.install`): a fork-join entered from outside any pool pays a
/// cross-thread hand-off per call, which is not part of the cost of a step. The pool has
/// rayon's default size, so `RAYON_NUM_THREADS` sets it, as for the CLI, and the other
/// workers are kept awake between stages, as `riser run` and `riser bench` do.
pub fn run_in_pool(benches: fn()) {
    let pool = rayon::ThreadPoolBuilder::new().build().expect("rayon pool");
    pool.install(|| {
        let _awake = riser_kernels::fork_join::Spinners::start();
        benches();
    });
    criterion::Criterion::default().configure_from_args().final_summary();
}
