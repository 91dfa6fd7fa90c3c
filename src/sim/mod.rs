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

pub mod comm;
pub mod gas;
pub mod health;
pub mod history;
pub mod init;
pub mod multirate;
pub mod ranks;
pub mod rng;

use crate::scene::Scene;
use crate::sim::gas::GasPhase;
use crate::sim::history::{pair_key, ContactHistory, ContactRecord, PairKey, StepEvents, Strain, WallKey};
use crate::sim::rng::Rng;
pub use riser_kernels::contact::{Friction, Law};
use riser_kernels::gas::blocks::{Alone, Spread};
use riser_kernels::gas::flow::GasState;
use riser_kernels::integrate::contact_kick;
use riser_kernels::neighbours::{Cutoff, IN_CONTACT};
use riser_kernels::pair::{contact_began, contact_ended, pair_forces, PairSummary};
use riser_kernels::wall::{wall_forces, wall_kick, WallList};
use riser_kernels::{with_friction, with_law};
use riser_kernels::{CellGrid, NeighbourList, Particles, PeriodicBox};

pub use health::{At, Limits, NonFiniteReport, OverlapReport, SimError, StepAdvice, UnresolvedReport};
pub use health::{MAX_OVERLAP_RATIO, MAX_STEP_RATE, RESOLVED_STEP_RATE};
use std::time::{Duration, Instant};

/// Wall time spent in each stage since the timers were last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimers {
    pub rebuild: Duration,
    pub pair_forces: Duration,
    pub history: Duration,
    pub integrate: Duration,
    /// Multi-rate classification and closed-form free flight.
    pub free_flight: Duration,
    pub rebuilds: u64,
    pub steps: u64,
}

/// The step counter and simulated time.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Clock {
    pub step: u64,
    pub time: f64,
}

/// What a saved state gives back to continue a run exactly.
#[derive(Clone, Debug)]
pub struct RestoredParts {
    /// Particle columns, ids 0..N.
    pub particles: Particles,
    pub history: ContactHistory,
    pub clock: Clock,
    /// The gas fields and the fluid steps taken, when the scene has gas.
    pub gas: Option<(GasState, u64)>,
}

/// A read-only view of the state after a step: what diagnostics and outputs read.
#[derive(Clone, Debug)]
pub struct StepView<'a> {
    pub particles: &'a Particles,
    pub history: &'a ContactHistory,
    /// Contacts that began and ended in the last step.
    pub events: &'a StepEvents,
    pub clock: Clock,
    /// Box edges [m].
    pub box_size: [f64; 3],
    /// Slots in id order (see [`Simulation::slots_by_id`]).
    pub slots_by_id: std::borrow::Cow<'a, [u32]>,
}

/// A simulation: particles, neighbour structures, contact history, clock, and the gas
/// phase when the scene has one.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// The gas phase, when the scene has a `[gas]` section.
    gas: Option<GasPhase>,
    scene: Scene,
    particles: Particles,
    bx: PeriodicBox,
    law: Law,
    /// The tangential law (`Friction::None`: frictionless, no spin columns).
    friction: Friction,
    history: ContactHistory,
    /// Contacts that began and ended in the last step.
    events: StepEvents,
    clock: Clock,
    timers: StageTimers,
    /// Pair summary of the last force evaluation.
    last_pairs: PairSummary,
    /// Health bounds checked every DEM step.
    limits: Limits,
    grid: CellGrid,
    neighbours: NeighbourList,
    /// Contacts with the scene's walls (empty, and never evaluated, without walls).
    walls: WallList,
    needs_rebuild: bool,
    /// Slot of each id, refreshed at every rebuild (valid once one has run).
    slot_of_id: Vec<u32>,
    slot_map_valid: bool,
    permute_scratch: Vec<f64>,
    /// Neighbour-list cutoff: the law's reach for the largest pair plus the skin [m].
    cutoff: f64,
    /// Which pairs a rebuild lists: within `cutoff`, or with particles of several sizes
    /// within each pair's own reach plus the skin.
    list_cutoff: Cutoff,
    began_scratch: Vec<(PairKey, ContactRecord)>,
    ended_scratch: Vec<PairKey>,
    slot_scratch: Vec<u32>,
    /// Multi-rate stepping, when the scene asks for it.
    multirate: Option<multirate::Multirate>,
}

impl Simulation {
    /// The scene the simulation was built from.
    #[must_use]
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The particle columns, in storage (cell) order.
    #[must_use]
    pub fn particles(&self) -> &Particles {
        &self.particles
    }

    /// The periodic box.
    #[must_use]
    pub fn periodic_box(&self) -> &PeriodicBox {
        &self.bx
    }

    /// The contact law chosen from the scene.
    #[must_use]
    pub fn law(&self) -> &Law {
        &self.law
    }

    /// The gas phase, when the scene has a `[gas]` section.
    #[must_use]
    pub fn gas(&self) -> Option<&GasPhase> {
        self.gas.as_ref()
    }

    /// The gas phase, to change (a distributed run's rank 0 fills in the other ranks'
    /// planes of its gathered picture).
    pub(crate) fn gas_mut(&mut self) -> Option<&mut GasPhase> {
        self.gas.as_mut()
    }

    /// Active contacts and the collision count.
    #[must_use]
    pub fn history(&self) -> &ContactHistory {
        &self.history
    }

    /// Contacts that began and ended in the last step.
    #[must_use]
    pub fn events(&self) -> &StepEvents {
        &self.events
    }

    /// Step counter and simulated time.
    #[must_use]
    pub fn clock(&self) -> Clock {
        self.clock
    }

    /// Wall time per stage since construction or [`Simulation::reset_timers`].
    #[must_use]
    pub fn timers(&self) -> StageTimers {
        self.timers
    }

    /// Pair summary of the last force evaluation.
    #[must_use]
    pub fn last_pairs(&self) -> PairSummary {
        self.last_pairs
    }

    /// The health bounds checked every DEM step.
    #[must_use]
    pub fn limits(&self) -> Limits {
        self.limits
    }

    /// The state after the last step, read-only.
    #[must_use]
    pub fn view(&self) -> StepView<'_> {
        StepView {
            particles: &self.particles,
            history: &self.history,
            events: &self.events,
            clock: self.clock,
            box_size: self.scene.box_size,
            slots_by_id: self.slots_by_id(),
        }
    }

    /// Other health bounds, e.g. loosened to see what a step the checks refuse would do.
    /// They only read the state, so a trajectory inside both bounds does not change.
    pub fn set_limits(&mut self, limits: Limits) {
        self.limits = limits;
    }

    /// Contacts that predate the run (a bond placed in the initial state), before the
    /// first step: the first rebuild marks them in contact, so no onset is reported.
    pub fn set_initial_contacts(&mut self, history: ContactHistory) {
        debug_assert_eq!(self.clock.step, 0, "initial contacts are set before the first step");
        self.history = history;
    }

    /// The gas fields as they stand, for perturbing them in tests of the health checks.
    pub fn gas_fields_mut(&mut self) -> Option<&mut GasState> {
        self.gas.as_mut().map(GasPhase::state_mut)
    }

    /// Zeroes the stage timers (benchmarks time only their timed steps).
    pub fn reset_timers(&mut self) {
        self.timers = StageTimers::default();
        if let Some(gas) = self.gas.as_mut() {
            gas.timers = gas::GasTimers::default();
        }
        if let Some(m) = self.multirate.as_mut() {
            m.stats = multirate::MultirateStats::default();
        }
    }

    /// Sets the position and velocity of particle `id` as they stand (no rebuild is
    /// forced): for perturbing a state in tests of the health checks.
    pub fn set_particle_state(&mut self, id: u64, position: [f64; 3], velocity: [f64; 3]) {
        let p = &mut self.particles;
        let k = p.id.iter().position(|&i| i == id).expect("ids are 0..N");
        (p.x[k], p.y[k], p.z[k]) = (position[0], position[1], position[2]);
        (p.vx[k], p.vy[k], p.vz[k]) = (velocity[0], velocity[1], velocity[2]);
    }

    /// Builds the scene's initial state: the particles of `particles.from`, or random
    /// placement and optional Gaussian velocities from the scene's seed.
    pub fn new(scene: Scene) -> Result<Self, SimError> {
        let diameter_of = |id: usize| scene.sizes.as_ref().map_or(scene.diameter, |s| s.diameters[id]);
        if let Some(initial) = &scene.initial {
            let mut particles = Particles::with_capacity(initial.position.len());
            for (id, (&x, &v)) in initial.position.iter().zip(initial.velocity.iter()).enumerate() {
                let d = diameter_of(id);
                particles.push(id as u64, x, v, 0.5 * d, scene.mass_of(d));
            }
            return Self::from_particles(scene, particles);
        }
        let mut rng = Rng::new(scene.seed);
        let sizes = match &scene.sizes {
            Some(s) => init::Sizes::Each(&s.diameters),
            None => init::Sizes::One { count: scene.particle_count, diameter: scene.diameter },
        };
        // With walls, centres are drawn in the box less a largest radius at each wall,
        // so no particle starts against one (periodic in the inset box is stricter than
        // the walled box needs, and leaves a scene without walls' draws as they were).
        let largest = scene.diameter_range().1;
        let inset = 0.5 * largest + scene.lining.map_or(0.0, |l| l.radius);
        let placement_box =
            std::array::from_fn(|a| scene.box_size[a] - if scene.walled[a] { 2.0 * inset } else { 0.0 });
        let mut particles =
            init::random_placement(&mut rng, sizes, scene.density, placement_box).map_err(SimError::Placement)?;
        for (a, column) in [&mut particles.x, &mut particles.y, &mut particles.z].into_iter().enumerate() {
            if scene.walled[a] {
                column.iter_mut().for_each(|c| *c += inset);
            }
        }
        if let Some(t) = scene.granular_temperature {
            init::gaussian_velocities(&mut rng, &mut particles, t);
        }
        Self::from_particles(scene, particles)
    }

    /// A simulation of given particles (ids 0..N in any storage order). With friction,
    /// particles without angular velocity columns start without spin.
    pub fn from_particles(scene: Scene, mut particles: Particles) -> Result<Self, SimError> {
        let n = particles.len();
        let multirate_on = scene.multirate;
        let mut seen = vec![false; n];
        for &id in &particles.id {
            match usize::try_from(id).ok().filter(|&i| i < n) {
                Some(i) if !seen[i] => seen[i] = true,
                _ => return Err(SimError::BadIds),
            }
        }
        let bx = PeriodicBox::new(scene.box_size);
        // The list must hold every pair the law can reach before the next rebuild.
        let law = Law::new(scene.normal_law, scene.restitution, scene.cohesion);
        let largest = particles.radius.iter().fold(0.5 * scene.diameter, |a, &r| a.max(r));
        let cutoff = law.reach(largest) + scene.skin;
        let one_size = particles.radius.iter().all(|&r| r == largest);
        let list_cutoff = if one_size {
            Cutoff::Uniform(cutoff)
        } else {
            Cutoff::PerPair { beyond_contact: law.beyond_contact(0.5 * largest) + scene.skin }
        };
        let grid = CellGrid::new(&bx, cutoff, n).map_err(SimError::Grid)?;
        let friction = scene.friction;
        let (walled, lining) = (scene.walled, scene.lining);
        // How far beyond touching a wall can reach (a plane's R* is the particle's radius,
        // the largest a wall contact has), plus the skin; a particle that near a plane or
        // its lining's grains keeps its force through a rebuild.
        let beyond_contact = law.beyond_contact(largest) + scene.skin;
        let wall_reach = beyond_contact + lining.map_or(0.0, |l| l.radius);
        if friction.is_active() {
            particles.enable_spin();
        }
        let mut gas = scene.gas.map(|spec| GasPhase::new(&scene, spec)).transpose().map_err(SimError::Gas)?;
        if let Some(gas) = gas.as_mut() {
            // The ids were checked above to be 0..n once each.
            let mut slots = vec![0u32; n];
            for (slot, &id) in particles.id.iter().enumerate() {
                slots[id as usize] = slot as u32;
            }
            gas.deposit_gas_fraction(&particles, &slots);
        }
        Ok(Self {
            gas,
            law,
            friction,
            cutoff,
            list_cutoff,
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
            neighbours: NeighbourList {
                tangential: friction.is_active(),
                rolling: friction.rolls(),
                walled,
                wall_reach,
                ..NeighbourList::default()
            },
            walls: WallList {
                walled,
                lining,
                beyond_contact,
                tangential: friction.is_active(),
                rolling: friction.rolls(),
                ..WallList::default()
            },
            needs_rebuild: true,
            slot_of_id: vec![0; n],
            slot_map_valid: false,
            permute_scratch: Vec::new(),
            began_scratch: Vec::new(),
            ended_scratch: Vec::new(),
            slot_scratch: Vec::new(),
            multirate: multirate_on.then(multirate::Multirate::default),
        })
    }

    /// Continues a saved state: the columns (ids 0..N), contact history, clock and gas
    /// fields of `parts`; the neighbour list is rebuilt on the first step. The caller
    /// reads the parts from wherever it saved them (`run::state` for checkpoints), so the
    /// simulation knows no file format.
    pub fn restored(scene: Scene, parts: RestoredParts) -> Result<Self, SimError> {
        let mut sim = Self::from_particles(scene, parts.particles)?;
        sim.history = parts.history;
        sim.clock = parts.clock;
        match (sim.gas.as_mut(), parts.gas) {
            (Some(gas), Some((fields, fluid_steps))) => {
                if fields.pressure.len() != gas.state.pressure.len() {
                    return Err(SimError::BadState("the checkpoint's gas grid differs from the scene's".into()));
                }
                *gas.state_mut() = fields;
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
    ///
    /// With multi-rate stepping (`time.multirate`), a step without gas is an interval of
    /// [`multirate::INTERVAL_STEPS`] DEM steps, so that every step ends with every
    /// particle at the step's time.
    pub fn step(&mut self) -> Result<(), SimError> {
        self.events.clear();
        let dt = self.scene.dt;
        if self.gas.is_some() {
            self.fluid_step()
        } else if self.multirate.is_some() {
            self.begin_interval(multirate::INTERVAL_STEPS as f64 * dt, dt);
            for _ in 0..multirate::INTERVAL_STEPS {
                self.dem_step_in_interval(dt)?;
            }
            self.end_interval(dt)
        } else {
            self.dem_step(dt)
        }
    }

    /// One fluid step of `gas.dt`: deposit, gas advance, held gas forces, then DEM
    /// sub-steps of `time.dt` with the last shortened so the clocks agree; the momentum
    /// ledger of the step is left in `gas.ledger`.
    fn fluid_step(&mut self) -> Result<(), SimError> {
        let mut slots = std::mem::take(&mut self.slot_scratch);
        slots.clear();
        slots.extend_from_slice(&self.slots_by_id());
        let mut gas = self.gas.take().expect("fluid_step runs with gas");
        let plan = FluidPlan::advance(&mut gas, &self.scene, &mut self.particles, &slots, &mut Alone, None);
        self.gas = Some(gas);
        self.slot_scratch = slots;
        let plan = plan?;
        self.begin_interval(plan.dt_fluid, self.scene.dt);
        for k in 0..plan.substeps {
            self.dem_step_in_interval(plan.substep(k, self.scene.dt))?;
        }
        self.end_interval(self.scene.dt)?;
        let slots = self.slots_by_id().into_owned();
        let gas = self.gas.as_mut().expect("restored above");
        plan.close_ledger(gas, &self.particles, &slots, self.bx.volume(), &mut Alone);
        Ok(())
    }

    /// A fluid step's gas advance on `whole` (the whole system; `slots` in id order),
    /// as each rank of a distributed run whose gas step is not spread takes it: the plan
    /// of its sub-steps. Each rank holds the gas forces of the particles `held` of `whole`.
    pub(crate) fn advance_gas_on(
        &mut self,
        whole: &mut Particles,
        slots: &[u32],
        held: &[u32],
    ) -> Result<FluidPlan, SimError> {
        let gas = self.gas.as_mut().expect("a scene with gas");
        FluidPlan::advance(gas, &self.scene, whole, slots, &mut Alone, Some(held))
    }

    /// A fluid step's momentum ledger from `whole` after its sub-steps.
    pub(crate) fn close_ledger_on(&mut self, plan: &FluidPlan, whole: &Particles, slots: &[u32]) {
        let volume = self.bx.volume();
        plan.close_ledger(self.gas.as_mut().expect("a scene with gas"), whole, slots, volume, &mut Alone);
    }

    /// A fluid step's gas advance spread over the ranks by `spread`, on this rank's
    /// particles (`slots` in id order), which hold every particle of its planes: the
    /// plan of its sub-steps. This rank holds the gas forces of the particles in its
    /// planes ([`GasPhase::advance_spread`]).
    pub(crate) fn advance_gas_spread(&mut self, slots: &[u32], spread: &mut dyn Spread) -> Result<FluidPlan, SimError> {
        let gas = self.gas.as_mut().expect("a scene with gas");
        FluidPlan::advance(gas, &self.scene, &mut self.particles, slots, spread, None)
    }

    /// A spread fluid step's momentum ledger after its sub-steps, as
    /// [`Simulation::advance_gas_spread`].
    pub(crate) fn close_ledger_spread(&mut self, plan: &FluidPlan, slots: &[u32], spread: &mut dyn Spread) {
        let volume = self.bx.volume();
        plan.close_ledger(self.gas.as_mut().expect("a scene with gas"), &self.particles, slots, volume, spread);
    }

    /// Forgets the last step's events (a rank of a distributed run, at a step's start).
    pub(crate) fn clear_events(&mut self) {
        self.events.clear();
    }

    /// One DEM step of `dt` inside a multi-rate interval: an error leaves the full
    /// system in place (the compact one written back). Also a rank's DEM step, which
    /// adds its contact events to the step's.
    fn dem_step_in_interval(&mut self, dt: f64) -> Result<(), SimError> {
        let step = self.dem_step(dt);
        if step.is_err() {
            self.leave_compact();
        }
        step
    }

    /// One DEM step of `dt`.
    fn dem_step(&mut self, dt: f64) -> Result<(), SimError> {
        let t0 = Instant::now();
        if self.needs_rebuild {
            // The rebuild sorts the full system; the interval's compact one is gathered
            // again from it.
            self.leave_compact();
            self.rebuild();
            self.enter_compact();
            self.timers.rebuilds += 1;
        }
        let t1 = Instant::now();

        let summary = with_law!(&self.law, l => with_friction!(&self.friction, t => {
            pair_forces(l, t, &self.bx, &self.particles, &mut self.neighbours, dt)
        }));
        self.last_pairs = summary;
        let on_walls = if self.walls.any() {
            with_law!(&self.law, l => with_friction!(&self.friction, t => {
                wall_forces(l, t, &self.bx, &self.particles, &mut self.walls, dt)
            }))
        } else {
            PairSummary::default()
        };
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
        if on_walls.max_step_rate > self.limits.max_step_rate {
            return Err(self.wall_stop(&on_walls, true, dt));
        }
        if on_walls.max_overlap_ratio > self.limits.max_overlap_ratio {
            return Err(self.wall_stop(&on_walls, false, dt));
        }
        let t3 = Instant::now();

        contact_kick(&mut self.particles, &self.neighbours, dt);
        if self.walls.any() {
            wall_kick(&mut self.particles, &self.neighbours, &self.walls, dt);
        }
        let drift = self.drift_particles(dt);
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

    /// Sorts, rebuilds the pair list and marks the pairs the history says are in contact
    /// (with friction, handing on each contact's displacements through the history, by
    /// id).
    fn rebuild(&mut self) {
        if self.friction.is_active() && self.slot_map_valid {
            Self::keep_strain(&self.neighbours, &self.particles.id, &mut self.history);
        }
        if self.walls.any() && self.slot_map_valid {
            Self::keep_wall_contacts(&self.walls, &self.particles.id, &mut self.history);
        }
        self.neighbours.rebuild(
            &mut self.grid,
            &mut self.particles,
            &self.bx,
            self.list_cutoff,
            &mut self.permute_scratch,
        );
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
                    if list.tangential {
                        let strain = self.history.strain((a, b));
                        // Kept as the lower id's; the list's is its i's (r & 1: `a` is j).
                        list.shear[k] = if r & 1 == 1 { strain.shear.map(|c| -c) } else { strain.shear };
                        if list.rolling {
                            list.roll[k] = strain.roll;
                        }
                    }
                }
            }
        }
        if self.walls.any() {
            self.rebuild_walls();
        }
        self.needs_rebuild = false;
        self.remap_interval();
    }

    /// Lists the wall contacts anew and restores those the history holds in contact.
    fn rebuild_walls(&mut self) {
        let walls = &mut self.walls;
        walls.rebuild(&self.particles, &self.bx);
        for k in 0..walls.len() {
            let key: WallKey = (self.particles.id[walls.slot[k] as usize], walls.wall[k], walls.grain[k]);
            if let Some(strain) = self.history.wall_contact(key) {
                walls.contact[k] = IN_CONTACT;
                if walls.tangential {
                    walls.shear[k] = strain.shear;
                }
                if walls.rolling {
                    walls.roll[k] = strain.roll;
                }
            }
        }
    }

    /// Writes every wall contact in contact, with its displacements, into `history`.
    fn keep_wall_contacts(walls: &WallList, ids: &[u64], history: &mut ContactHistory) {
        history.set_wall_contacts((0..walls.len()).filter(|&k| walls.contact[k] & IN_CONTACT != 0).map(|k| {
            let shear = if walls.tangential { walls.shear[k] } else { [0.0; 3] };
            let roll = if walls.rolling { walls.roll[k] } else { [0.0; 3] };
            ((ids[walls.slot[k] as usize], walls.wall[k], walls.grain[k]), Strain { shear, roll })
        }));
    }

    /// Writes the tangential and rolling displacements of every listed pair in contact
    /// into `history`. The list holds a pair's tangential displacement as its i's, and a
    /// rebuild may swap i and j, so the history keeps the lower id's: the slip, and so
    /// the displacement, changes sign with the pair's order, while the rolling one, from
    /// (ω_i - ω_j) × n, does not.
    fn keep_strain(list: &NeighbourList, ids: &[u64], history: &mut ContactHistory) {
        for k in 0..list.pair_count() {
            if list.contact[k] & IN_CONTACT != 0 {
                let (id_i, id_j) = (ids[list.pair_i[k] as usize], ids[list.pair_j[k] as usize]);
                let key = pair_key(id_i, id_j);
                let roll = if list.rolling { list.roll[k] } else { [0.0; 3] };
                let shear = if id_i > id_j { list.shear[k].map(|c| -c) } else { list.shear[k] };
                history.set_strain(key, Strain { shear, roll });
            }
        }
    }

    /// The contact history with every contact's displacements and wall contacts as they
    /// stand (what a checkpoint saves); the history itself without friction and walls.
    #[must_use]
    pub fn history_as_it_stands(&self) -> std::borrow::Cow<'_, ContactHistory> {
        if (self.friction.is_active() || self.walls.any()) && self.slot_map_valid {
            let mut history = self.history.clone();
            if self.friction.is_active() {
                Self::keep_strain(&self.neighbours, &self.particles.id, &mut history);
            }
            if self.walls.any() {
                Self::keep_wall_contacts(&self.walls, &self.particles.id, &mut history);
            }
            std::borrow::Cow::Owned(history)
        } else {
            std::borrow::Cow::Borrowed(&self.history)
        }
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
                        // A pair that starts out in contact (a state from `particles.from`)
                        // may be separating at onset: no impact, speed 0. Contacts that
                        // form in a run always approach.
                        impact_speed: list.pair_force[k].normal_speed.max(0.0),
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

    /// How far apart two listed particles can be [m]: the neighbour-list cutoff, or the
    /// largest pair's own reach with several sizes. A rank of a distributed run holds as
    /// ghosts every particle this near its slab.
    pub(crate) fn pair_reach(&self) -> f64 {
        match self.list_cutoff {
            Cutoff::Uniform(c) => c,
            Cutoff::PerPair { beyond_contact } => {
                let largest = self.particles.radius.iter().fold(0.0f64, |a, &r| a.max(r));
                (2.0 * largest + beyond_contact).max(self.cutoff)
            }
        }
    }

    /// Keeps only `local` (a rank's own particles and its ghosts, ids below the full
    /// system's count) with `history` (contacts between local particles only, since a
    /// rebuild looks each one up by its ids): the state of one rank of a distributed run.
    /// The neighbour list is rebuilt before the next step.
    pub(crate) fn keep_local(&mut self, mut local: Particles, history: ContactHistory) {
        if self.friction.is_active() {
            local.enable_spin();
        }
        if self.gas.is_some() {
            let n = local.len();
            [&mut local.ax, &mut local.ay, &mut local.az].into_iter().for_each(|c| c.resize(n, 0.0));
        }
        self.particles = local;
        self.history = history;
        self.needs_rebuild = true;
        self.slot_map_valid = false;
    }

    /// A rank's particle columns, for writing its ghosts' states from their owners.
    pub(crate) fn particles_mut(&mut self) -> &mut Particles {
        &mut self.particles
    }

    /// Rebuilds the neighbour list now (a rank of a distributed run, after migration).
    pub(crate) fn rebuild_now(&mut self) {
        self.rebuild();
        self.timers.rebuilds += 1;
    }

    /// Whether the last step moved a particle beyond the rebuild trigger; cleared.
    pub(crate) fn take_rebuild_request(&mut self) -> bool {
        std::mem::replace(&mut self.needs_rebuild, false)
    }

    /// Puts in place a state gathered from the ranks of a distributed run (particles in
    /// id order, and the gas every rank holds alike), so that outputs read it as they
    /// read a single process's. The neighbour list is left empty: this simulation is
    /// never stepped.
    pub(crate) fn show_gathered(&mut self, particles: Particles, history: ContactHistory, gas: Option<&GasPhase>) {
        self.particles = particles;
        self.gas = gas.cloned();
        self.history = history;
        self.slot_map_valid = false;
    }

    /// Sets the clock and last step's events of a gathered state (every step, cheaply).
    pub(crate) fn show_step(&mut self, clock: Clock, events: &StepEvents) {
        self.clock = clock;
        self.events.clone_from(events);
    }

    /// Heap bytes held by the state and its scratch.
    #[must_use]
    pub fn heap_bytes(&self) -> usize {
        self.particles.heap_bytes()
            + self.grid.heap_bytes()
            + self.neighbours.heap_bytes()
            + self.walls.heap_bytes()
            + self.history.heap_bytes()
            + riser_kernels::heap_bytes(&self.slot_of_id)
            + riser_kernels::heap_bytes(&self.permute_scratch)
    }
}

/// A fluid step between its gas advance and its momentum ledger: its length, its DEM
/// sub-steps, and what the ledger compares against.
#[derive(Clone, Copy, Debug)]
pub(crate) struct FluidPlan {
    dt_fluid: f64,
    pub(crate) substeps: u64,
    /// Gas + particle momentum before the step, and its round-off scale.
    before: ([f64; 3], f64),
    particle_mass: f64,
    gravity: [f64; 3],
    weight: [f64; 3],
    mean_gradient: f64,
}

impl FluidPlan {
    /// Deposit, gas advance and held forces on `p` (`slots` in id order), and the plan:
    /// whole DEM steps, the last shortened (never to less than 1e-9 of one).
    fn advance(
        gas: &mut GasPhase,
        scene: &Scene,
        p: &mut Particles,
        slots: &[u32],
        spread: &mut dyn Spread,
        held: Option<&[u32]>,
    ) -> Result<Self, SimError> {
        let dt_fluid = gas.spec.dt;
        let sums = gas.particle_sums(p, slots, spread);
        let q = gas.momentum();
        let before =
            ([0, 1, 2].map(|a| sums.momentum[a] + q[a]), sums.magnitude + q.iter().map(|v| v.abs()).sum::<f64>());
        gas.advance_spread(p, slots, dt_fluid, spread, held).map_err(SimError::Gas)?;
        let substeps = ((dt_fluid / scene.dt) * (1.0 - 1e-9)).ceil().max(1.0) as u64;
        let gravity = scene.gravity.unwrap_or([0.0; 3]);
        Ok(Self {
            dt_fluid,
            substeps,
            before,
            particle_mass: sums.mass,
            gravity,
            weight: gas.weight(gravity),
            mean_gradient: gas.state.mean_gradient,
        })
    }

    /// The fluid step's length [s].
    pub(crate) fn dt_fluid(&self) -> f64 {
        self.dt_fluid
    }

    /// Sub-step `k`'s length of DEM steps of `dt`.
    pub(crate) fn substep(&self, k: u64, dt: f64) -> f64 {
        if k + 1 == self.substeps {
            self.dt_fluid - (self.substeps - 1) as f64 * dt
        } else {
            dt
        }
    }

    /// The step's momentum ledger into `gas.ledger`, from `p` after the sub-steps (its
    /// `slots` in id order; with processes spreading the step, as [`FluidPlan::advance`]).
    fn close_ledger(&self, gas: &mut GasPhase, p: &Particles, slots: &[u32], box_volume: f64, spread: &mut dyn Spread) {
        let m = gas.particle_sums(p, slots, spread).momentum;
        let q = gas.momentum_kept();
        let after = [m[0] + q[0], m[1] + q[1], m[2] + q[2]];
        let (g, dt) = (self.mean_gradient, self.dt_fluid);
        let external = [0, 1, 2].map(|a| {
            (self.weight[a] + self.particle_mass * self.gravity[a] + if a == 1 { g * box_volume } else { 0.0 }) * dt
        });
        // The round-off scale counts the impulse too: from rest the step's momenta are
        // the impulse's own size, and the momentum before the step is zero.
        let scale = self.before.1 + external.iter().map(|j| j.abs()).sum::<f64>();
        gas.ledger =
            crate::sim::gas::Ledger { change: [0, 1, 2].map(|a| after[a] - self.before.0[a]), external, scale };
        gas.worst_residual = gas.worst_residual.max(gas.ledger.residual());
    }
}
