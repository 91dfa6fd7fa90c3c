//! The simulation driver: state plus the stage order of one step.
//!
//! One DEM step, in this order (design.md "One fluid step", DEM part):
//! 1. rebuild the cell-sorted neighbour list if any particle has moved more than skin/2;
//! 2. pair forces over the list (law chosen once, at construction);
//! 3. contact history: onsets and separations, keyed by id;
//! 4. health check: the contact step rate and overlap bounds ([`Limits`]), from exact
//!    maxima the pair kernel reduces; after the drift, a finite state (an OR the drift
//!    reduces). A failed check returns before the state is advanced further;
//! 5. gather each particle's force from its pairs, kick, drift, wrap into the box.

pub mod gas;
pub mod history;
pub mod init;
pub mod rng;

use crate::sim::gas::{GasError, GasPhase};
use crate::sim::history::{pair_key, ContactHistory, ContactRecord, PairKey, StepEvents};
use crate::sim::rng::Rng;
use crate::scene::{NormalLawSpec, Scene, TimeStepRule};
use riser_kernels::cells::{GridError, IN_CONTACT};
use riser_kernels::contact::{
    effective_mass, effective_radius, ContactLaw, Hertz, LinearSpringDashpot, NoCohesion, NormalLaw, SquareForce,
};
use riser_kernels::integrate::{contact_kick, drift};
use riser_kernels::pair::{contact_began, contact_ended, pair_forces, pair_state, PairSummary};
use riser_kernels::{CellGrid, NeighbourList, Particles, PeriodicBox};
use std::time::{Duration, Instant};

/// The contact law of a run, monomorphised per combination the scene can ask for.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    Hertz(ContactLaw<Hertz, NoCohesion>),
    HertzCohesive(ContactLaw<Hertz, SquareForce>),
    Linear(ContactLaw<LinearSpringDashpot, NoCohesion>),
    LinearCohesive(ContactLaw<LinearSpringDashpot, SquareForce>),
}

impl Law {
    /// The law a scene asks for. A zero cohesion force is kept as cohesion (the scene
    /// asked for it), so its cost can be measured.
    #[must_use]
    pub fn from_scene(scene: &Scene) -> Self {
        match scene.normal_law {
            NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } => {
                let normal = Hertz::same_material(youngs_modulus, poisson_ratio, damping.alpha(scene.restitution));
                match scene.cohesion_force {
                    None => Self::Hertz(ContactLaw { normal, cohesion: NoCohesion }),
                    Some(force) => Self::HertzCohesive(ContactLaw { normal, cohesion: SquareForce { force } }),
                }
            }
            NormalLawSpec::Linear { stiffness } => {
                let normal = LinearSpringDashpot {
                    stiffness,
                    damping_ratio: riser_kernels::contact::damping::log_decrement_ratio(scene.restitution),
                };
                match scene.cohesion_force {
                    None => Self::Linear(ContactLaw { normal, cohesion: NoCohesion }),
                    Some(force) => Self::LinearCohesive(ContactLaw { normal, cohesion: SquareForce { force } }),
                }
            }
        }
    }
}

impl Law {
    /// Largest centre distance at which two particles of radius `radius` interact [m].
    #[must_use]
    pub fn reach(&self, radius: f64) -> f64 {
        match self {
            Self::Hertz(l) => l.reach(radius, radius),
            Self::HertzCohesive(l) => l.reach(radius, radius),
            Self::Linear(l) => l.reach(radius, radius),
            Self::LinearCohesive(l) => l.reach(radius, radius),
        }
    }
}

/// Why a run stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    Grid(GridError),
    Placement(init::PlacementError),
    /// Two particles overlap by more than [`Limits::max_overlap_ratio`] of their radius sum.
    Overlap(Box<OverlapReport>),
    /// A contact's dt·(ω + γ) exceeds [`Limits::max_step_rate`]: the step cannot follow
    /// the contact and would create energy.
    Unresolved(Box<UnresolvedReport>),
    /// A position or velocity became NaN or infinite.
    NonFinite(Box<NonFiniteReport>),
    /// Particle ids must be 0..N exactly once each.
    BadIds,
    /// The gas phase could not be set up or advanced.
    Gas(GasError),
    /// A saved state that does not fit the scene.
    BadState(String),
}

/// Where and when a run stopped, and the step it was taking.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct At {
    /// Steps completed before the failing one.
    pub step: u64,
    pub time: f64,
    /// The DEM step being taken [s] (the last sub-step of a fluid step may be shorter
    /// than time.dt).
    pub dt: f64,
}

/// The time-step advice of a health stop: the largest time.dt the check allows for the
/// contact it saw, one that resolves it well, and that one as a time.dt_fraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepAdvice {
    /// time.dt at which the contact's dt·(ω + γ) would equal the bound [s].
    pub dt_at_bound: f64,
    /// time.dt for dt·(ω + γ) = [`RESOLVED_STEP_RATE`], about 40 steps per collision [s].
    pub dt_resolved: f64,
    /// `dt_resolved` as a fraction of the collision time at `reference_speed`.
    pub dt_fraction: f64,
    /// [m/s]: the scene's reference speed when it uses dt_fraction, else 1 m/s.
    pub reference_speed: f64,
}

impl std::fmt::Display for StepAdvice {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "lower time.dt below {:.3e} s (about {:.3e} s resolves such contacts in ~40 steps), or use \
             time.dt_fraction <= {:.3e} with time.reference_speed = {} m/s",
            self.dt_at_bound, self.dt_resolved, self.dt_fraction, self.reference_speed
        )
    }
}

/// An overlap beyond the bound.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct OverlapReport {
    pub at: At,
    pub ids: (u64, u64),
    /// δ / (R_i + R_j).
    pub ratio: f64,
    pub bound: f64,
    /// δ [m].
    pub overlap: f64,
    /// Normal approach speed now [m/s] (positive when closing).
    pub normal_speed: f64,
    /// Normal speed when the contact began, from the contact history [m/s].
    pub impact_speed: Option<f64>,
    /// Overlap over radius sum of an elastic impact at the impact speed, per the law.
    pub elastic_ratio: Option<f64>,
    pub advice: StepAdvice,
}

/// A contact the step cannot resolve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UnresolvedReport {
    pub at: At,
    pub ids: (u64, u64),
    /// dt·(ω + γ) of the contact.
    pub rate: f64,
    pub bound: f64,
    /// δ / (R_i + R_j).
    pub ratio: f64,
    /// Normal approach speed [m/s].
    pub normal_speed: f64,
    pub advice: StepAdvice,
}

/// The first particle (in id order) whose state is not finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonFiniteReport {
    pub at: At,
    pub id: u64,
    pub position: [f64; 3],
    pub velocity: [f64; 3],
    /// The contact force of the step [N].
    pub contact_force: [f64; 3],
    /// The held gas acceleration, when there is gas [m/s²].
    pub gas_acceleration: Option<[f64; 3]>,
}

fn percent(x: f64) -> String {
    format!("{:.1}%", 100.0 * x)
}

impl std::fmt::Display for SimError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Grid(e) => write!(f, "{e}"),
            Self::Placement(e) => write!(f, "{e}"),
            Self::Overlap(r) => {
                let At { step, time, dt } = r.at;
                write!(
                    f,
                    "step {step} (t = {time:.6e} s): particles {} and {} overlap by {} of their radius sum \
                     (delta = {:.3e} m, approach speed {:.3e} m/s), more than the {} bound",
                    r.ids.0,
                    r.ids.1,
                    percent(r.ratio),
                    r.overlap,
                    r.normal_speed,
                    percent(r.bound)
                )?;
                match (r.impact_speed, r.elastic_ratio) {
                    (Some(v), Some(e)) if e > r.bound => write!(
                        f,
                        ". They met at {v:.3e} m/s, and an elastic impact at that speed overlaps {} by itself: \
                         the material is too soft for these speeds (a Hertz contact needs small overlaps): raise \
                         contact.youngs_modulus (or contact.stiffness), or find what drives particles this fast",
                        percent(e)
                    ),
                    (Some(v), Some(e)) => write!(
                        f,
                        ". They met at {v:.3e} m/s, where an elastic impact overlaps only {}: time.dt = {dt:e} s is \
                         too coarse for this stiffness and speed: {}",
                        percent(e),
                        r.advice
                    ),
                    _ => write!(
                        f,
                        ": either the particles were placed overlapping, or time.dt = {dt:e} s is too coarse for \
                         this stiffness and speed: {}",
                        r.advice
                    ),
                }
            }
            Self::Unresolved(r) => {
                let At { step, time, dt } = r.at;
                write!(
                    f,
                    "step {step} (t = {time:.6e} s): the contact of particles {} and {} (overlap {} of the radius \
                     sum, approach speed {:.3e} m/s) is not resolved by the time step: dt (omega + gamma) = {:.3} \
                     for this contact's stiffness and damping, above the bound {} (near 2 the integrator creates \
                     energy and the run blows up). time.dt = {dt:e} s is too large for this contact stiffness: {}",
                    r.ids.0,
                    r.ids.1,
                    percent(r.ratio),
                    r.normal_speed,
                    r.rate,
                    r.bound,
                    r.advice
                )
            }
            Self::NonFinite(r) => {
                let At { step, time, dt } = r.at;
                write!(
                    f,
                    "step {step} (t = {time:.6e} s): particle {} is no longer finite (position {:?} m, velocity \
                     {:?} m/s, contact force {:?} N",
                    r.id, r.position, r.velocity, r.contact_force
                )?;
                if let Some(a) = r.gas_acceleration {
                    write!(f, ", gas acceleration {a:?} m/s^2")?;
                }
                write!(
                    f,
                    "): the forces on it overflowed or the integration became unstable with time.dt = {dt:e} s: \
                     lower time.dt (or use time.dt_fraction <= 0.02){}",
                    if r.gas_acceleration.is_some() {
                        ", and gas.dt if the gas acceleration is not finite"
                    } else {
                        ""
                    }
                )
            }
            Self::BadIds => write!(f, "particle ids must be 0..N, each once"),
            Self::Gas(e) => write!(f, "{e}"),
            Self::BadState(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for SimError {}

/// The run's health bounds, checked after every pair-force evaluation. They never change
/// a trajectory that stays inside them (the checks only read), so they are not part of
/// the physics or of a checkpoint; tests loosen them to see what lies beyond.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Overlap over the radius sum above which the run stops.
    pub max_overlap_ratio: f64,
    /// dt·(ω + γ) above which the run stops.
    pub max_step_rate: f64,
}

/// Overlap above this fraction of the radius sum stops the run. The hardest legitimate
/// impact we support, 10 m/s between two of the paper's grains (E = 10 MPa), peaks at
/// δ = (5 m* v² / (4 K_h))^{2/5} = 15.3 µm = 0.222 d (physics.md §3.4), and coarse but
/// stable steps overshoot that by a few percent; 0.5 leaves a factor 2.25, i.e. impacts
/// up to about 28 m/s for this material. Beyond half a diameter the Hertz law is
/// meaningless, and a pair that keeps closing reaches s = 0, where the normal flips.
pub const MAX_OVERLAP_RATIO: f64 = 0.5;

/// dt·(ω + γ) above which the run stops. An elastic Hertz impact peaks at ω t_c = 4.03,
/// so 1 means about 4 steps per collision for e near 1 (about 9 at e = 0.01, whose dashpot
/// rate adds to ω). There, measured binary collisions are off by up to a few percent for e
/// near 1, either way (a near-elastic rebound can come out 2% faster than it came in: the
/// integrator's bounded energy error), and by 10-20% for e <= 0.5. Beyond it the errors
/// grow fast: at 1.5 steps per collision (≈ 2.7) every rebound is faster than its impact,
/// by 1.4x for e = 1 to 5.4x for e = 0.01, and a run gains energy without bound. Stopping
/// at 1 catches that at the first contact, with margin, and stays far above any step
/// `riser check` accepts (10 steps per 1 m/s collision gives 0.64 at 10 m/s).
pub const MAX_STEP_RATE: f64 = 1.0;

/// dt·(ω + γ) that resolves a contact well (about 40 steps per collision): what the
/// health messages recommend.
pub const RESOLVED_STEP_RATE: f64 = 0.1;

impl Default for Limits {
    fn default() -> Self {
        Self { max_overlap_ratio: MAX_OVERLAP_RATIO, max_step_rate: MAX_STEP_RATE }
    }
}

/// Wall time spent in each stage since the timers were last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimers {
    pub rebuild: Duration,
    pub pair_forces: Duration,
    pub history: Duration,
    pub integrate: Duration,
    pub rebuilds: u64,
    pub steps: u64,
}

/// The step counter and simulated time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clock {
    pub step: u64,
    pub time: f64,
}

/// A simulation: particles, neighbour structures, contact history, clock, and the gas
/// phase when the scene has one.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The gas phase, when the scene has a `[gas]` section.
    pub gas: Option<GasPhase>,
    pub scene: Scene,
    pub particles: Particles,
    pub bx: PeriodicBox,
    pub law: Law,
    pub history: ContactHistory,
    /// Contacts that began and ended in the last step.
    pub events: StepEvents,
    pub clock: Clock,
    pub timers: StageTimers,
    /// Pair summary of the last force evaluation.
    pub last_pairs: PairSummary,
    /// Health bounds checked every DEM step.
    pub limits: Limits,
    grid: CellGrid,
    neighbours: NeighbourList,
    needs_rebuild: bool,
    /// Slot of each id, refreshed at every rebuild (valid once one has run).
    slot_of_id: Vec<u32>,
    slot_map_valid: bool,
    permute_scratch: Vec<f64>,
    /// Neighbour-list cutoff: the law's reach plus the skin [m].
    cutoff: f64,
    began_scratch: Vec<(PairKey, ContactRecord)>,
    ended_scratch: Vec<PairKey>,
    slot_scratch: Vec<u32>,
}

impl Simulation {
    /// Builds the scene's initial state: random placement and optional Gaussian
    /// velocities from the scene's seed.
    pub fn new(scene: Scene) -> Result<Self, SimError> {
        let mut rng = Rng::new(scene.seed);
        let mut particles = init::random_placement(
            &mut rng,
            scene.particle_count,
            scene.diameter,
            scene.particle_mass(),
            scene.box_size,
        )
        .map_err(SimError::Placement)?;
        if let Some(t) = scene.granular_temperature {
            init::gaussian_velocities(&mut rng, &mut particles, t);
        }
        Self::from_particles(scene, particles)
    }

    /// A simulation of given particles (ids 0..N in any storage order).
    pub fn from_particles(scene: Scene, particles: Particles) -> Result<Self, SimError> {
        let n = particles.len();
        let mut seen = vec![false; n];
        for &id in &particles.id {
            match usize::try_from(id).ok().filter(|&i| i < n) {
                Some(i) if !seen[i] => seen[i] = true,
                _ => return Err(SimError::BadIds),
            }
        }
        let bx = PeriodicBox::new(scene.box_size);
        // The list must hold every pair the law can reach before the next rebuild.
        let law = Law::from_scene(&scene);
        let largest = particles.radius.iter().fold(0.5 * scene.diameter, |a, &r| a.max(r));
        let cutoff = law.reach(largest) + scene.skin;
        let grid = CellGrid::new(&bx, cutoff, n).map_err(SimError::Grid)?;
        let gas = scene.gas.map(|spec| GasPhase::new(&scene, spec)).transpose().map_err(SimError::Gas)?;
        Ok(Self {
            gas,
            law,
            cutoff,
            scene,
            particles,
            bx,
            history: ContactHistory::default(),
            events: StepEvents::default(),
            clock: Clock::default(),
            timers: StageTimers::default(),
            last_pairs: PairSummary::default(),
            limits: Limits::default(),
            grid,
            neighbours: NeighbourList::default(),
            needs_rebuild: true,
            slot_of_id: vec![0; n],
            slot_map_valid: false,
            permute_scratch: Vec::new(),
            began_scratch: Vec::new(),
            ended_scratch: Vec::new(),
            slot_scratch: Vec::new(),
        })
    }

    /// Continues a saved state: the columns, contact history, counters and clock are
    /// taken from `state`; the neighbour list is rebuilt on the first step.
    pub fn restore(scene: Scene, state: &crate::run::state::ArchivedSimState) -> Result<Self, SimError> {
        let mut sim = Self::from_particles(scene, state.particles())?;
        sim.history = ContactHistory::restored(state.contacts(), state.collisions.to_native());
        sim.clock = Clock { step: state.step.to_native(), time: state.time.to_native() };
        match (sim.gas.as_mut(), state.gas_state()) {
            (Some(gas), Some((fields, fluid_steps))) => {
                if fields.pressure.len() != gas.state.pressure.len() {
                    return Err(SimError::BadState("the checkpoint's gas grid differs from the scene's".into()));
                }
                gas.state = fields;
                gas.fluid_steps = fluid_steps;
            }
            (None, None) => {}
            _ => {
                return Err(SimError::BadState("the checkpoint and the scene disagree on whether there is gas".into()))
            }
        }
        Ok(sim)
    }

    /// Advances one step: with gas, one fluid step and its DEM sub-steps; without, one
    /// DEM step of `scene.dt`. `events` collects the contacts that began and ended in it.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.events.clear();
        if self.gas.is_some() {
            self.fluid_step()
        } else {
            self.dem_step(self.scene.dt)
        }
    }

    /// One fluid step of `gas.dt`: deposit, gas advance, held gas forces, then DEM
    /// sub-steps of `time.dt` with the last shortened so the clocks agree; the momentum
    /// ledger of the step is left in `gas.ledger`.
    fn fluid_step(&mut self) -> Result<(), SimError> {
        let mut gas = self.gas.take().expect("fluid_step runs with gas");
        let dt_fluid = gas.spec.dt;
        let before = self.total_momentum(&gas);
        let mut slots = std::mem::take(&mut self.slot_scratch);
        slots.clear();
        slots.extend_from_slice(&self.slots_by_id());
        let result = gas.advance(&mut self.particles, &slots, dt_fluid);
        self.slot_scratch = slots;
        if let Err(e) = result {
            self.gas = Some(gas);
            return Err(SimError::Gas(e));
        }
        // Sub-steps: whole DEM steps, the last shortened (never to less than 1e-9 of one).
        let dt = self.scene.dt;
        let substeps = ((dt_fluid / dt) * (1.0 - 1e-9)).ceil().max(1.0) as u64;
        let gravity = self.scene.gravity.unwrap_or([0.0; 3]);
        let particle_mass: f64 = self.particles.inv_mass.iter().map(|w| 1.0 / w).sum();
        let weight = gas.weight(gravity);
        let g = gas.state.mean_gradient;
        let box_volume = self.bx.volume();
        self.gas = Some(gas);
        for k in 0..substeps {
            let h = if k + 1 == substeps { dt_fluid - (substeps - 1) as f64 * dt } else { dt };
            self.dem_step(h)?;
        }
        let p = self.particles.momentum_in_order(&self.slots_by_id());
        let gas = self.gas.as_mut().expect("restored above");
        let q = gas.momentum();
        let after = [p[0] + q[0], p[1] + q[1], p[2] + q[2]];
        let external = [0, 1, 2]
            .map(|a| (weight[a] + particle_mass * gravity[a] + if a == 1 { g * box_volume } else { 0.0 }) * dt_fluid);
        gas.ledger =
            crate::sim::gas::Ledger { change: [0, 1, 2].map(|a| after[a] - before.0[a]), external, scale: before.1 };
        Ok(())
    }

    /// Gas + particle momentum and the sum of magnitudes of both (the round-off scale).
    fn total_momentum(&self, gas: &GasPhase) -> ([f64; 3], f64) {
        let slots = self.slots_by_id();
        let p = self.particles.momentum_in_order(&slots);
        let q = gas.momentum();
        let scale = slots
            .iter()
            .map(|&k| {
                let k = k as usize;
                let pp = &self.particles;
                (pp.vx[k].abs() + pp.vy[k].abs() + pp.vz[k].abs()) / pp.inv_mass[k]
            })
            .sum::<f64>()
            + q.iter().map(|v| v.abs()).sum::<f64>();
        ([p[0] + q[0], p[1] + q[1], p[2] + q[2]], scale)
    }

    /// One DEM step of `dt`.
    fn dem_step(&mut self, dt: f64) -> Result<(), SimError> {
        let t0 = Instant::now();
        if self.needs_rebuild {
            self.rebuild();
            self.timers.rebuilds += 1;
        }
        let t1 = Instant::now();

        let summary = match &self.law {
            Law::Hertz(l) => pair_forces(l, &self.bx, &self.particles, &mut self.neighbours, dt),
            Law::HertzCohesive(l) => pair_forces(l, &self.bx, &self.particles, &mut self.neighbours, dt),
            Law::Linear(l) => pair_forces(l, &self.bx, &self.particles, &mut self.neighbours, dt),
            Law::LinearCohesive(l) => pair_forces(l, &self.bx, &self.particles, &mut self.neighbours, dt),
        };
        self.last_pairs = summary;
        let t2 = Instant::now();

        if summary.changes > 0 {
            self.update_history();
        }
        // Health: exact maxima from the pair kernel, so these two compares are the whole
        // per-step cost; the reports are assembled only when one fires.
        if summary.max_step_rate > self.limits.max_step_rate {
            return Err(self.unresolved(&summary, dt));
        }
        if summary.max_overlap_ratio > self.limits.max_overlap_ratio {
            return Err(self.overlap(&summary, dt));
        }
        let t3 = Instant::now();

        contact_kick(&mut self.particles, &self.neighbours, dt);
        let trigger = 0.5 * self.scene.skin;
        let (p, list, bx) = (&mut self.particles, &self.neighbours, &self.bx);
        let drift = match (self.scene.gravity, self.gas.is_some()) {
            (Some(g), true) => drift::<true, true>(p, list, bx, dt, g, trigger),
            (Some(g), false) => drift::<true, false>(p, list, bx, dt, g, trigger),
            (None, true) => drift::<false, true>(p, list, bx, dt, [0.0; 3], trigger),
            (None, false) => drift::<false, false>(p, list, bx, dt, [0.0; 3], trigger),
        };
        if drift.non_finite {
            return Err(self.non_finite(dt));
        }
        self.needs_rebuild = drift.beyond_trigger;
        self.clock.step += 1;
        self.clock.time += dt;
        let t4 = Instant::now();

        self.timers.rebuild += t1 - t0;
        self.timers.pair_forces += t2 - t1;
        self.timers.history += t3 - t2;
        self.timers.integrate += t4 - t3;
        self.timers.steps += 1;
        Ok(())
    }

    fn at(&self, dt: f64) -> At {
        At { step: self.clock.step, time: self.clock.time, dt }
    }

    /// Slots, ids, overlap ratio and normal speed of pair `k` in the current list.
    fn pair_facts(&self, k: usize) -> ((usize, usize), (u64, u64), f64, f64) {
        let (i, j) = (self.neighbours.pair_i[k] as usize, self.neighbours.pair_j[k] as usize);
        let state = pair_state(&self.particles, &self.bx, i, j);
        let ratio = state.overlap / (self.particles.radius[i] + self.particles.radius[j]);
        ((i, j), pair_key(self.particles.id[i], self.particles.id[j]), ratio, state.normal_speed)
    }

    /// The step advice for a contact whose dt·(ω + γ) is `rate` at step `dt`.
    fn advice(&self, rate: f64, dt: f64) -> StepAdvice {
        // The rate is proportional to dt, so the steps that bring it to a target follow.
        let dt_at_bound = dt * self.limits.max_step_rate / rate;
        let dt_resolved = dt * RESOLVED_STEP_RATE / rate;
        let reference_speed = match self.scene.dt_rule {
            TimeStepRule::CollisionFraction { reference_speed, .. } => reference_speed,
            TimeStepRule::Absolute => 1.0,
        };
        StepAdvice {
            dt_at_bound,
            dt_resolved,
            dt_fraction: dt_resolved / self.scene.collision_time(reference_speed),
            reference_speed,
        }
    }

    fn rate_of(&self, i: usize, j: usize, overlap: f64) -> f64 {
        let p = &self.particles;
        let (r, m) = (effective_radius(p.radius[i], p.radius[j]), effective_mass(p.inv_mass[i], p.inv_mass[j]));
        match &self.law {
            Law::Hertz(l) => l.step_rate(overlap, r, m),
            Law::HertzCohesive(l) => l.step_rate(overlap, r, m),
            Law::Linear(l) => l.step_rate(overlap, r, m),
            Law::LinearCohesive(l) => l.step_rate(overlap, r, m),
        }
    }

    fn unresolved(&self, summary: &PairSummary, dt: f64) -> SimError {
        let (_, ids, ratio, normal_speed) = self.pair_facts(summary.max_step_rate_pair as usize);
        SimError::Unresolved(Box::new(UnresolvedReport {
            at: self.at(dt),
            ids,
            rate: summary.max_step_rate,
            bound: self.limits.max_step_rate,
            ratio,
            normal_speed,
            advice: self.advice(summary.max_step_rate, dt),
        }))
    }

    fn overlap(&self, summary: &PairSummary, dt: f64) -> SimError {
        let ((i, j), ids, ratio, normal_speed) = self.pair_facts(summary.max_overlap_pair as usize);
        let p = &self.particles;
        let sum = p.radius[i] + p.radius[j];
        let impact_speed = self.history.get(ids).map(|r| r.impact_speed);
        let (r, m) = (effective_radius(p.radius[i], p.radius[j]), effective_mass(p.inv_mass[i], p.inv_mass[j]));
        let elastic = |v: f64| match &self.law {
            Law::Hertz(l) => l.normal.elastic_max_overlap(v, r, m),
            Law::HertzCohesive(l) => l.normal.elastic_max_overlap(v, r, m),
            Law::Linear(l) => l.normal.elastic_max_overlap(v, r, m),
            Law::LinearCohesive(l) => l.normal.elastic_max_overlap(v, r, m),
        };
        let elastic_ratio = impact_speed.filter(|v| *v > 0.0).map(|v| elastic(v) / sum);
        // The advice aims at this overlap's stiffness: deeper contacts need shorter steps.
        let rate = dt * self.rate_of(i, j, ratio * sum);
        SimError::Overlap(Box::new(OverlapReport {
            at: self.at(dt),
            ids,
            ratio,
            bound: self.limits.max_overlap_ratio,
            overlap: ratio * sum,
            normal_speed,
            impact_speed,
            elastic_ratio,
            advice: self.advice(rate, dt),
        }))
    }

    /// The first particle in id order with a non-finite position or velocity (the drift
    /// only ORs a flag; this cold scan names the particle).
    fn non_finite(&self, dt: f64) -> SimError {
        let p = &self.particles;
        let bad = |k: usize| ![p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k]].iter().all(|v| v.is_finite());
        let slots = self.slots_by_id();
        // The flag comes from the positions, so some slot is bad; slot 0 only guards.
        let k = slots.iter().map(|&k| k as usize).find(|&k| bad(k)).unwrap_or(0);
        SimError::NonFinite(Box::new(NonFiniteReport {
            at: self.at(dt),
            id: p.id[k],
            position: [p.x[k], p.y[k], p.z[k]],
            velocity: [p.vx[k], p.vy[k], p.vz[k]],
            contact_force: [p.fx[k], p.fy[k], p.fz[k]],
            gas_acceleration: self.gas.as_ref().map(|_| [p.ax[k], p.ay[k], p.az[k]]),
        }))
    }

    /// Sorts, rebuilds the pair list and marks the pairs the history says are in contact.
    fn rebuild(&mut self) {
        self.neighbours.rebuild(&mut self.grid, &mut self.particles, &self.bx, self.cutoff, &mut self.permute_scratch);
        for (slot, &id) in self.particles.id.iter().enumerate() {
            self.slot_of_id[id as usize] = slot as u32;
        }
        self.slot_map_valid = true;
        let list = &mut self.neighbours;
        for (&(a, b), _) in self.history.iter() {
            let slot = self.slot_of_id[a as usize] as usize;
            for &r in &list.refs[list.ref_start[slot] as usize..list.ref_start[slot + 1] as usize] {
                let k = (r >> 1) as usize;
                let other = if r & 1 == 1 { list.pair_i[k] } else { list.pair_j[k] };
                if self.particles.id[other as usize] == b {
                    list.contact[k] = IN_CONTACT;
                }
            }
        }
        self.needs_rebuild = false;
    }

    fn update_history(&mut self) {
        let list = &self.neighbours;
        let ids = &self.particles.id;
        self.began_scratch.clear();
        self.ended_scratch.clear();
        for k in 0..list.pair_count() {
            let state = list.contact[k];
            if contact_began(state) || contact_ended(state) {
                let key = pair_key(ids[list.pair_i[k] as usize], ids[list.pair_j[k] as usize]);
                if contact_began(state) {
                    let record = ContactRecord {
                        onset_step: self.clock.step,
                        onset_time: self.clock.time,
                        impact_speed: list.pair_force[k].normal_speed,
                    };
                    self.began_scratch.push((key, record));
                } else {
                    self.ended_scratch.push(key);
                }
            }
        }
        // Key order, so the history and the event lists never depend on storage order.
        self.began_scratch.sort_unstable_by_key(|e| e.0);
        self.ended_scratch.sort_unstable();
        for &(key, record) in &self.began_scratch {
            self.history.begin(key, record, &mut self.events);
        }
        for &key in &self.ended_scratch {
            self.history.end(key, self.clock.time, &mut self.events);
        }
    }

    /// Slots in id order: iterate this for sums that must not depend on storage order.
    #[must_use]
    pub fn slots_by_id(&self) -> std::borrow::Cow<'_, [u32]> {
        if !self.slot_map_valid {
            // Before the first rebuild the map is not filled yet.
            let mut slots = vec![0u32; self.particles.len()];
            for (slot, &id) in self.particles.id.iter().enumerate() {
                slots[id as usize] = slot as u32;
            }
            std::borrow::Cow::Owned(slots)
        } else {
            std::borrow::Cow::Borrowed(&self.slot_of_id)
        }
    }

    /// Total momentum [kg m/s], summed in id order.
    #[must_use]
    pub fn momentum(&self) -> [f64; 3] {
        self.particles.momentum_in_order(&self.slots_by_id())
    }

    /// Kinetic energy per direction [J], summed in id order.
    #[must_use]
    pub fn kinetic_energy(&self) -> [f64; 3] {
        self.particles.kinetic_energy_in_order(&self.slots_by_id())
    }

    /// Candidate pairs in the neighbour list.
    #[must_use]
    pub fn neighbour_pairs(&self) -> usize {
        self.neighbours.pair_count()
    }

    /// The neighbour list (read-only), for diagnostics and tests.
    #[must_use]
    pub fn neighbour_list(&self) -> &NeighbourList {
        &self.neighbours
    }

    /// Heap bytes held by the state and its scratch.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        let p = &self.particles;
        8 * (p.x.capacity() * 11 + p.id.capacity())
            + self.grid.heap_bytes()
            + self.neighbours.heap_bytes()
            + self.history.heap_bytes()
            + 4 * self.slot_of_id.capacity()
            + 8 * self.permute_scratch.capacity()
    }
}
