//! One rank of a distributed run: domain decomposition of the periodic box into slabs,
//! bitwise equal to one process ([`Slabs`]: along y, the tall axis of the paper's
//! W x 4W x W box, or, when the ranks spread the gas step, along z at its planes).
//!
//! Each rank owns the particles whose centre lies in its slab and holds, as ghosts,
//! every particle within the pair reach (cutoff + skin) of the slab. It steps the same
//! `Simulation` a single process does, over its owned particles and ghosts; after each
//! step the owners send their ghosts' new states, so every pair with an owned particle
//! sees the same two states, and each owned particle's force is the same sum, in
//! partner-id order, as in one process. Ghost forces are discarded.
//!
//! When any rank's particle has moved more than skin/2 since the last rebuild, all
//! ranks rebuild together: the contacts are shared, particles migrate to the slab that
//! now holds them, and the ghosts are chosen anew. Rebuild moments never change the
//! trajectory (the single process's own invariant, `tests/determinism.rs`), so
//! rebuilding for another rank's particle costs time, not bits.
//!
//! A contact, and each event of it, is reported by the rank owning the pair's lower id
//! (its canonical rank), so gathered histories and event lists hold each contact once.
//!
//! Multi-rate stepping: the interval's bounds are the maxima over every rank, a
//! particle is classified by its owner as in one process, and when an owned particle
//! outruns the speed bound every rank wakes its free particles at the same step.
//! During an interval the owners send the sub-stepped ghosts' states from the compact
//! system, and free flight needs no message until the interval's end.
//!
//! The gas step is spread over the ranks in slabs of z-planes (whole blocks of z-planes,
//! sized so the ranks' slabs are as even as blocks allow: `Blocks::for_processes`), and
//! then the particles' slabs are those planes: a rank's own particles and ghosts hold
//! every particle of its planes (a particle leaves its slab by at most half the skin
//! between rebuilds, and the ghosts reach a pair reach beyond it). Each rank deposits
//! those, takes its planes of every pass and of the pressure FFT (its z lines on a
//! share of the y rows, with two transposes), swaps halo planes with its neighbours
//! between the passes, and holds the gas forces of the particles in its planes; those
//! of another rank's particles go to their owner, which sends its ghosts' on. The
//! momentum ledger sums the particles per plane. Each rank's gas fields are valid on its
//! planes and their halo; rank 0 gathers them for the outputs. Where the gas step cannot
//! be spread (the exact projection, trilinear coupling, odd ny) the slabs are along y,
//! and every rank takes the gas step whole on the whole system, all-gathered after each
//! fluid step.

use super::comm::{swap_packed, text_words, words_text, Comm, Timed};
use super::history::{ContactHistory, ContactRecord, EndedContact, StepEvents, Strain};
use super::{Clock, FluidPlan, SimError, Simulation};
use riser_kernels::coupling::cell_of;
use riser_kernels::gas::blocks::{Complex, Spread};
use riser_kernels::gas::flow::GasState;
use riser_kernels::gas::grid::PeriodicGrid;
use riser_kernels::Particles;
use std::ops::Range;

/// Bits of the word the ranks OR together after every step.
const REBUILD: u64 = 1;
const STOPPED: u64 = 2;
const INTERRUPTED: u64 = 4;
const EVENTS: u64 = 8;
const WAKE: u64 = 16;
/// Some rank has sub-stepped ghosts to update (always, without multi-rate).
const GHOSTS: u64 = 32;

/// One rank's share of a distributed run.
pub struct Rank {
    comm: Timed,
    /// Owned particles and ghosts.
    sim: Simulation,
    /// Particles in the whole system (ids 0..count).
    count: usize,
    slabs: Slabs,
    /// Ghosts are the particles within this distance of a slab [m].
    ghost_width: f64,
    /// By id: whether this rank owns the particle.
    owned: Vec<bool>,
    /// This rank's particles' ids (owned and ghosts), rising, and their slots.
    local_ids: Vec<u64>,
    local_slots: Vec<u32>,
    /// Ids this rank sends to each rank after every step, and ids it receives.
    send_ids: Vec<Vec<u64>>,
    receive_ids: Vec<Vec<u64>>,
    send_slots: Vec<Vec<u32>>,
    receive_slots: Vec<Vec<u32>>,
    /// The same slots in the columns as they stand (the sub-stepped particles' compact
    /// system during a multi-rate interval); `None` for a particle in free flight.
    send_stepped: Vec<Vec<Option<u32>>>,
    receive_stepped: Vec<Vec<Option<u32>>>,
    /// Whether `send_stepped` holds any sub-stepped ghost.
    sends_ghosts: bool,
    /// Contact onsets counted by this rank as canonical rank (plus, on rank 0, those
    /// of the state the run started from).
    collisions: u64,
    /// On rank 0, the whole system's events of the last step, in key order.
    events: StepEvents,
    interrupted: bool,
    /// On rank 0, the fraction of particles sub-stepped in the last multi-rate interval.
    active_fraction: f64,
    /// The optional columns every particle message carries (even from a rank that
    /// holds no particle).
    layout: Layout,
    /// With gas not spread, the whole system as every rank holds it for the gas step
    /// (all-gathered after each fluid step).
    whole: Option<WholeSystem>,
    /// The spread gas step's message buffers ([`GasSpread`]).
    gas_words: [Vec<u64>; 3],
    /// Whole-system rebuilds (each one a migration).
    pub rebuilds: u64,
    /// Words sent to other ranks by ghost updates and by migrations, since the start.
    pub words_sent: [u64; 2],
    /// Held gas accelerations this rank's particles took from the rank of the planes
    /// they had drifted into (a spread gas step), since the start.
    pub held_forwarded: u64,
}

impl Rank {
    /// This rank's share of `full`, the whole system as every rank builds it from the
    /// scene or a checkpoint (no messages are needed to hand it out).
    #[must_use]
    pub fn new(comm: Box<dyn Comm>, full: &Simulation) -> Self {
        let history = full.history_as_it_stands().into_owned();
        let collisions = if comm.rank() == 0 { history.collisions } else { 0 };
        let count = full.particles().len();
        let size = comm.size();
        let planes = full.gas().and_then(|gas| gas.spread_planes(size).map(|planes| (gas.grid, planes)));
        let length = |axis: usize| full.periodic_box().length[axis];
        let slabs = match planes {
            Some((grid, planes)) => Slabs::planes(grid, &planes, length(2)),
            None => Slabs::Even { length: length(1), size },
        };
        let whole = match (&slabs, full.gas()) {
            (Slabs::Even { .. }, Some(gas)) => Some(WholeSystem::new(full.particles(), &gas.grid)),
            _ => None,
        };
        let mut rank = Self {
            sim: full.clone(),
            count,
            slabs,
            ghost_width: full.pair_reach() * (1.0 + 1e-9),
            owned: vec![false; count],
            local_ids: Vec::new(),
            local_slots: Vec::new(),
            send_ids: vec![Vec::new(); size],
            receive_ids: vec![Vec::new(); size],
            send_slots: vec![Vec::new(); size],
            receive_slots: vec![Vec::new(); size],
            send_stepped: vec![Vec::new(); size],
            receive_stepped: vec![Vec::new(); size],
            sends_ghosts: false,
            collisions,
            events: StepEvents::default(),
            interrupted: false,
            active_fraction: 0.0,
            layout: Layout {
                spins: full.particles().spins(),
                held: full.gas().is_some(),
                multirate: full.scene().multirate,
            },
            whole,
            gas_words: [Vec::new(), Vec::new(), Vec::new()],
            rebuilds: 0,
            words_sent: [0; 2],
            held_forwarded: 0,
            comm: Timed::new(comm),
        };
        let p = full.particles();
        let mine: Vec<u32> = (0..count as u32).filter(|&k| rank.slab_of(p, k as usize) == rank.comm.rank()).collect();
        let mut owned = Particles::with_capacity(mine.len());
        p.gather_into(&mine, &mut owned);
        rank.sim.defer_wake();
        rank.settle(owned, &history);
        rank
    }

    /// This rank's simulation (owned particles and ghosts).
    #[must_use]
    pub fn local(&self) -> &Simulation {
        &self.sim
    }

    /// The communicator.
    #[must_use]
    pub fn comm(&self) -> &dyn Comm {
        &self.comm
    }

    /// Wall time in communication (waits for other ranks included) and words sent to
    /// other ranks since the last [`Rank::reset_counters`].
    #[must_use]
    pub fn communication(&self) -> (std::time::Duration, u64) {
        self.comm.spent()
    }

    /// Zeroes the communication counters and the local stage timers (benchmarks).
    pub fn reset_counters(&mut self) {
        self.comm.reset();
        self.sim.reset_timers();
        self.words_sent = [0; 2];
        self.rebuilds = 0;
    }

    /// Whether some rank was interrupted (SIGINT/SIGTERM) by the last step: all ranks
    /// learn it at the same step.
    #[must_use]
    pub fn interrupted(&self) -> bool {
        self.interrupted
    }

    /// How the box is cut, in words: "along y", or "of the gas's z-planes".
    #[must_use]
    pub fn slabs(&self) -> &'static str {
        match self.slabs {
            Slabs::Even { .. } => "along y",
            Slabs::Planes { .. } => "of the gas's z-planes",
        }
    }

    /// Particles in the whole system.
    #[must_use]
    pub fn particle_count(&self) -> usize {
        self.count
    }

    /// Owned particles here.
    #[must_use]
    pub fn owned_count(&self) -> usize {
        self.owned_slots().len()
    }

    /// The slab holding particle `k` of `p`.
    fn slab_of(&self, p: &Particles, k: usize) -> usize {
        self.slabs.of(self.slabs.coordinate(p, k))
    }

    fn owned_slots(&self) -> Vec<u32> {
        let ids = &self.sim.particles().id;
        (0..ids.len() as u32).filter(|&k| self.owned[ids[k as usize] as usize]).collect()
    }

    /// One step on every rank, as `Simulation::step`: a DEM step, or with gas a fluid
    /// step and its DEM sub-steps. A stop on any rank stops every rank at the same
    /// step; rank 0 returns the first stopped rank's reason.
    pub fn step(&mut self, interrupt: bool) -> Result<(), SimError> {
        self.sim.clear_events();
        self.events.clear();
        self.interrupted = false;
        let dt = self.sim.scene().dt;
        if self.layout.held {
            return self.fluid_step(interrupt);
        }
        if !self.layout.multirate {
            return self.dem_step(dt, interrupt);
        }
        let steps = super::multirate::INTERVAL_STEPS;
        self.begin_interval(steps as f64 * dt, dt);
        for _ in 0..steps {
            self.dem_step(dt, interrupt)?;
        }
        self.end_interval(dt, interrupt)
    }

    /// A multi-rate interval's start on every rank: the whole system's bounds (the
    /// maxima over every rank), a whole-system rebuild when the list cannot cover them,
    /// and each rank's classification of its particles. An owned particle's partners
    /// are all here, so it is classified as in one process; a ghost near an owned
    /// particle is sub-stepped by its owner too, so the owners' updates reach it.
    fn begin_interval(&mut self, interval: f64, dt: f64) {
        let start = std::time::Instant::now();
        let mut b = self.global_bounds(interval, dt);
        if !self.sim.interval_list_covers(&b) {
            self.migrate();
            b = self.global_bounds(interval, dt);
        }
        self.sim.start_interval(b, start, std::time::Duration::ZERO);
        self.refresh_stepped();
        // What one process reports: sub-stepped over all particles, for rank 0's view.
        let owned = self.sim.sub_stepped_count(|id| self.owned[id as usize]);
        let counts = self.comm.gather(vec![owned]);
        let total: u64 = counts.iter().map(|c| c[0]).sum();
        self.active_fraction = total as f64 / self.count.max(1) as f64;
    }

    fn global_bounds(&self, interval: f64, dt: f64) -> riser_kernels::multirate::Bounds {
        let local = self.sim.interval_maxima();
        let all = self.comm.all_gather(local.map(f64::to_bits).to_vec());
        let maxima = all.iter().fold([0.0f64; 3], |m, w| std::array::from_fn(|a| m[a].max(f64::from_bits(w[a]))));
        self.sim.interval_bounds(maxima, interval, dt)
    }

    /// A multi-rate interval's end on every rank: the free particles fly to it in
    /// closed form, then the ranks agree on a rebuild as after a step.
    fn end_interval(&mut self, dt: f64, interrupt: bool) -> Result<(), SimError> {
        let result = self.sim.end_interval(dt);
        let mut word = if interrupt { INTERRUPTED } else { 0 };
        if result.is_err() {
            word |= STOPPED;
        } else if self.sim.take_rebuild_request() {
            word |= REBUILD;
        }
        let all = self.agree(word, result)?;
        if all & REBUILD != 0 {
            self.migrate();
        } else {
            self.refresh_stepped();
            self.update_ghosts();
        }
        Ok(())
    }

    /// ORs `word` over the ranks; when any rank stopped, every rank returns the error
    /// (rank 0 the first stopped rank's reason).
    fn agree(&mut self, word: u64, result: Result<(), SimError>) -> Result<u64, SimError> {
        let all = self.comm.or(word);
        self.interrupted |= all & INTERRUPTED != 0;
        if all & STOPPED == 0 {
            return Ok(all);
        }
        let reason = match &result {
            Err(e) => text_words(&format!("{e}")),
            Ok(()) => Vec::new(),
        };
        let reasons = self.comm.gather(reason);
        Err(match result {
            Err(e) => e,
            Ok(()) => match reasons.iter().enumerate().find(|(_, w)| !w.is_empty()) {
                Some((rank, words)) => SimError::OnRank { rank, reason: words_text(words) },
                None => SimError::OnRank { rank: 0, reason: "another rank stopped; rank 0 reports why".into() },
            },
        })
    }

    /// The send and receive slots in the columns as they stand.
    fn refresh_stepped(&mut self) {
        let sim = &self.sim;
        let map = |lists: &Vec<Vec<u32>>| -> Vec<Vec<Option<u32>>> {
            lists.iter().map(|slots| slots.iter().map(|&s| sim.slot_as_stepped(s)).collect()).collect()
        };
        let (send, receive) = (map(&self.send_slots), map(&self.receive_slots));
        self.sends_ghosts = send.iter().flatten().any(Option::is_some);
        (self.send_stepped, self.receive_stepped) = (send, receive);
    }

    /// A fluid step: the gas step (spread over the ranks' planes, or taken whole by
    /// every rank), the DEM sub-steps over each rank's slab, and the step's momentum
    /// ledger (with the whole system, after sharing its particles again for the ledger and
    /// the next gas step).
    fn fluid_step(&mut self, interrupt: bool) -> Result<(), SimError> {
        let plan = if self.whole.is_some() { self.gas_step_whole() } else { self.gas_step_spread() }?;
        let dt = self.sim.scene().dt;
        if self.layout.multirate {
            self.begin_interval(plan.dt_fluid(), dt);
        }
        for k in 0..plan.substeps {
            self.dem_step(plan.substep(k, dt), interrupt)?;
        }
        if self.layout.multirate {
            self.end_interval(dt, interrupt)?;
        }
        match self.whole.as_mut() {
            Some(system) => {
                system.pack_records(self.sim.particles(), &self.owned);
                self.comm.all_gather_into(&system.sent, &mut system.gathered);
                system.refresh(&self.sim.gas().expect("a scene with gas").grid);
                self.sim.close_ledger_on(&plan, &system.particles, &system.slots);
            }
            None => {
                self.find_local_slots();
                let mut spread = GasSpread { comm: &self.comm, words: &mut self.gas_words };
                self.sim.close_ledger_spread(&plan, &self.local_slots, &mut spread);
            }
        }
        Ok(())
    }

    /// The gas step taken whole by every rank on the whole system: each holds the gas
    /// forces of its own particles and ghosts. (Every rank computes the same step, so
    /// every rank stops at the same one.)
    fn gas_step_whole(&mut self) -> Result<FluidPlan, SimError> {
        let system = self.whole.as_mut().expect("a whole system");
        // In storage order, so they stream the whole system's columns.
        let mut held: Vec<u32> = self.sim.particles().id.iter().map(|&id| system.slots[id as usize]).collect();
        held.sort_unstable();
        let plan = self.sim.advance_gas_on(&mut system.particles, &system.slots, &held)?;
        let (whole, local) = (&system.particles, self.sim.particles_mut());
        for k in 0..local.len() {
            let slot = system.slots[local.id[k] as usize] as usize;
            (local.ax[k], local.ay[k], local.az[k]) = (whole.ax[slot], whole.ay[slot], whole.az[slot]);
        }
        Ok(plan)
    }

    /// The gas step spread over the ranks' planes ([`GasSpread`]), on each rank's own
    /// particles and ghosts, then the held gas forces forwarded ([`Rank::forward_held`]).
    fn gas_step_spread(&mut self) -> Result<FluidPlan, SimError> {
        self.find_local_slots();
        let mut spread = GasSpread { comm: &self.comm, words: &mut self.gas_words };
        let plan = self.sim.advance_gas_spread(&self.local_slots, &mut spread)?;
        self.forward_held();
        Ok(plan)
    }

    /// This rank's particles' slots, in id order, into `local_slots`.
    fn find_local_slots(&mut self) {
        let slot_of = self.sim.slots_by_id();
        self.local_slots.clear();
        self.local_slots.extend(self.local_ids.iter().map(|&id| slot_of[id as usize]));
    }

    /// After a spread gas step each rank holds the gas forces of the particles in its
    /// planes. Those of ghosts go to their owners, which then send every ghost's to the
    /// ranks holding it: each particle's held acceleration is, wherever it is held, the
    /// one the rank of its plane computed.
    fn forward_held(&mut self) {
        let (me, slabs) = (self.comm.rank(), &self.slabs);
        let held = |p: &Particles, k: u32| [p.ax[k as usize], p.ay[k as usize], p.az[k as usize]].map(f64::to_bits);
        let p = self.sim.particles();
        // Each ghost of this rank's planes, by its index in the list its owner sends.
        let to_owners: Vec<Vec<u64>> = self
            .receive_slots
            .iter()
            .map(|slots| {
                let here = slots.iter().enumerate().filter(|&(_, &k)| slabs.of(slabs.coordinate(p, k as usize)) == me);
                here.flat_map(|(index, &k)| std::iter::once(index as u64).chain(held(p, k))).collect()
            })
            .collect();
        let to_owners_sent = self.sent_elsewhere(&to_owners);
        let from_ghosts = self.comm.exchange(to_owners);
        let p = self.sim.particles_mut();
        for (slots, words) in self.send_slots.iter().zip(&from_ghosts) {
            for w in words.chunks_exact(4) {
                self.held_forwarded += 1;
                let k = slots[w[0] as usize] as usize;
                [p.ax[k], p.ay[k], p.az[k]] = [1, 2, 3].map(|i| f64::from_bits(w[i]));
            }
        }
        let p = self.sim.particles();
        let to_holders: Vec<Vec<u64>> =
            self.send_slots.iter().map(|slots| slots.iter().flat_map(|&k| held(p, k)).collect()).collect();
        self.words_sent[0] += to_owners_sent + self.sent_elsewhere(&to_holders);
        let from_owners = self.comm.exchange(to_holders);
        let p = self.sim.particles_mut();
        for (slots, words) in self.receive_slots.iter().zip(&from_owners) {
            for (&k, w) in slots.iter().zip(words.chunks_exact(3)) {
                let k = k as usize;
                [p.ax[k], p.ay[k], p.az[k]] = [0, 1, 2].map(|i| f64::from_bits(w[i]));
            }
        }
    }

    /// One DEM step of `dt` on every rank: the step, then the word every rank ORs
    /// (rebuild, stop, interrupt, events, wake-up, ghosts to update), the events to
    /// rank 0, a wake-up, and the ghosts' new states (or, at a rebuild, migration).
    fn dem_step(&mut self, dt: f64, interrupt: bool) -> Result<(), SimError> {
        let (began, ended) = (self.sim.events().began.len(), self.sim.events().ended.len());
        let result = self.sim.dem_step_in_interval(dt);
        let events = self.canonical_events(began, ended);
        let mut word = if interrupt { INTERRUPTED } else { 0 };
        match &result {
            Err(_) => word |= STOPPED,
            Ok(()) => {
                if self.sim.take_rebuild_request() {
                    word |= REBUILD;
                }
                if !events.is_empty() {
                    word |= EVENTS;
                }
                if self.sim.outran_speed_bound(|id| self.owned[id as usize]) {
                    word |= WAKE;
                }
                if self.sends_ghosts {
                    word |= GHOSTS;
                }
            }
        }
        let mut all = self.agree(word, result)?;
        let new_onsets = &self.sim.events().began[began..];
        self.collisions += new_onsets.iter().filter(|(key, _)| self.owned[key.0 as usize]).count() as u64;
        if all & EVENTS != 0 {
            self.gather_events(events);
        }
        if all & WAKE != 0 {
            // An owned particle somewhere outran the speed bound: every rank wakes its
            // free particles at this step, as one process wakes all of them.
            let woken = self.sim.wake_free(dt);
            let mut again = if woken.is_err() { STOPPED } else { 0 };
            if woken.is_ok() && self.sim.take_rebuild_request() {
                again |= REBUILD;
            }
            all |= self.agree(again, woken)?;
            self.refresh_stepped();
            // Every particle is sub-stepped now: every ghost is updated.
            all |= GHOSTS;
        }
        if all & REBUILD != 0 {
            self.migrate();
        } else if all & GHOSTS != 0 {
            self.update_ghosts();
        }
        Ok(())
    }

    /// The last step's events this rank reports, packed: began (a, b, onset step,
    /// onset time, impact speed), then ended (the same and the duration).
    fn canonical_events(&self, began: usize, ended: usize) -> Vec<u64> {
        let events = self.sim.events();
        let mine = |a: u64| self.owned[a as usize];
        let began: Vec<_> = events.began[began..].iter().filter(|(key, _)| mine(key.0)).collect();
        let ended: Vec<_> = events.ended[ended..].iter().filter(|e| mine(e.pair.0)).collect();
        if began.is_empty() && ended.is_empty() {
            return Vec::new();
        }
        let mut words = vec![began.len() as u64];
        for (key, record) in began {
            words.extend([key.0, key.1]);
            push_record(&mut words, record);
        }
        for e in ended {
            words.extend([e.pair.0, e.pair.1]);
            push_record(&mut words, &e.record);
            words.push(e.duration.to_bits());
        }
        words
    }

    /// Appends a DEM step's events from every rank, in key order, to the step's on
    /// rank 0.
    fn gather_events(&mut self, words: Vec<u64>) {
        let gathered = self.comm.gather(words);
        let (began, ended) = (self.events.began.len(), self.events.ended.len());
        for words in gathered.iter().filter(|w| !w.is_empty()) {
            let mut r = Reader(words);
            let began = r.word() as usize;
            for _ in 0..began {
                let key = (r.word(), r.word());
                self.events.began.push((key, r.record()));
            }
            while !r.done() {
                let pair = (r.word(), r.word());
                let record = r.record();
                self.events.ended.push(EndedContact { pair, record, duration: r.float() });
            }
        }
        self.events.began[began..].sort_unstable_by_key(|e| e.0);
        self.events.ended[ended..].sort_unstable_by_key(|e| e.pair);
    }

    /// The owners' states of this rank's ghosts, after a step: position, velocity,
    /// spin, and the contact force, which the pair law reads as the partner's
    /// acceleration.
    fn update_ghosts(&mut self) {
        let p = self.sim.particles();
        let (spins, sparse) = (self.layout.spins, self.layout.multirate);
        let outgoing: Vec<Vec<u64>> = self
            .send_stepped
            .iter()
            .map(|slots| {
                let mut words = Vec::with_capacity(slots.len() * (9 + 3 * usize::from(spins) + usize::from(sparse)));
                for (index, &slot) in slots.iter().enumerate() {
                    // With multi-rate, only the sub-stepped ones, each after its index in
                    // the list: in free flight the owner has no state of this step.
                    let Some(k) = slot else { continue };
                    if sparse {
                        words.push(index as u64);
                    }
                    let k = k as usize;
                    let moving = [p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], p.fx[k], p.fy[k], p.fz[k]];
                    words.extend(moving.map(f64::to_bits));
                    if spins {
                        words.extend([p.wx[k], p.wy[k], p.wz[k]].map(f64::to_bits));
                    }
                }
                words
            })
            .collect();
        self.words_sent[0] += self.sent_elsewhere(&outgoing);
        let received = self.comm.exchange(outgoing);
        let p = self.sim.particles_mut();
        for (slots, words) in self.receive_stepped.iter().zip(&received) {
            let mut r = Reader(words);
            let mut next = 0;
            while !r.done() {
                let index = if sparse { r.word() as usize } else { next };
                next += 1;
                let mut moving =
                    [&mut p.x, &mut p.y, &mut p.z, &mut p.vx, &mut p.vy, &mut p.vz, &mut p.fx, &mut p.fy, &mut p.fz];
                let mut spin = [&mut p.wx, &mut p.wy, &mut p.wz];
                let columns = moving.iter_mut().chain(spin.iter_mut().filter(|_| spins));
                // A ghost only its owner sub-steps is near no owned particle here (else
                // this rank would sub-step it too), so it may keep its free flight.
                match slots[index] {
                    Some(k) => columns.for_each(|c| c[k as usize] = r.float()),
                    None => columns.for_each(|_| {
                        r.word();
                    }),
                }
            }
        }
    }

    fn sent_elsewhere(&self, outgoing: &[Vec<u64>]) -> u64 {
        let me = self.comm.rank();
        outgoing.iter().enumerate().filter(|(r, _)| *r != me).map(|(_, w)| w.len() as u64).sum()
    }

    /// A whole-system rebuild: contacts shared, owned particles sent to the slab now
    /// holding them, ghosts chosen anew.
    fn migrate(&mut self) {
        self.sim.leave_compact();
        let canonical = self.canonical_history();
        let shared = self.comm.all_gather(canonical);
        let history = unpack_history(&shared, 0);
        let p = self.sim.particles();
        let mut outgoing = vec![Vec::new(); self.comm.size()];
        for k in self.owned_slots() {
            self.pack(&mut outgoing[self.slab_of(p, k as usize)], p, k as usize);
        }
        self.words_sent[1] += self.sent_elsewhere(&outgoing) + shared.iter().map(|w| w.len() as u64).sum::<u64>();
        let received = self.comm.exchange(outgoing);
        let mut owned = Particles::with_capacity(0);
        for words in &received {
            for (id, active) in unpack_particles(words, self.layout, &mut owned) {
                self.sim.set_sub_stepped(id, active);
            }
        }
        self.settle(owned, &history);
        self.rebuilds += 1;
    }

    /// Takes `owned` as this rank's own, receives its ghosts, keeps the contacts of
    /// `shared` among them and rebuilds the neighbour list.
    fn settle(&mut self, owned: Particles, shared: &ContactHistory) {
        let size = self.comm.size();
        let me = self.comm.rank();
        let mut outgoing = vec![Vec::new(); size];
        self.send_ids.iter_mut().for_each(Vec::clear);
        for k in 0..owned.len() {
            for r in (0..size).filter(|&r| r != me) {
                if self.slabs.distance(self.slabs.coordinate(&owned, k), r) < self.ghost_width {
                    self.pack(&mut outgoing[r], &owned, k);
                    self.send_ids[r].push(owned.id[k]);
                }
            }
        }
        self.words_sent[1] += self.sent_elsewhere(&outgoing);
        let received = self.comm.exchange(outgoing);
        self.owned.fill(false);
        owned.id.iter().for_each(|&id| self.owned[id as usize] = true);
        let mut local = owned;
        for (r, words) in received.iter().enumerate() {
            let before = local.len();
            for (id, active) in unpack_particles(words, self.layout, &mut local) {
                self.sim.set_sub_stepped(id, active);
            }
            self.receive_ids[r] = local.id[before..].to_vec();
        }
        let mut present = vec![false; self.count];
        local.id.iter().for_each(|&id| present[id as usize] = true);
        self.local_ids.clear();
        self.local_ids.extend((0..self.count as u64).filter(|&id| present[id as usize]));
        let both = |a: u64, b: u64| present[a as usize] && present[b as usize];
        let mut history = ContactHistory::restored(
            shared.iter().filter(|(key, _)| both(key.0, key.1)).map(|(&key, &record)| (key, record)),
            0,
        );
        for (&key, _) in shared.iter().filter(|(key, _)| both(key.0, key.1)) {
            history.set_strain(key, shared.strain(key));
        }
        history.set_wall_contacts(
            shared.wall_contacts().filter(|(key, _)| present[key.0 as usize]).map(|(&key, &strain)| (key, strain)),
        );
        self.sim.keep_local(local, history);
        self.sim.rebuild_now();
        let slot_of = self.sim.slots_by_id();
        let slots = |ids: &Vec<Vec<u64>>| -> Vec<Vec<u32>> {
            ids.iter().map(|ids| ids.iter().map(|&id| slot_of[id as usize]).collect()).collect()
        };
        let (send, receive) = (slots(&self.send_ids), slots(&self.receive_ids));
        (self.send_slots, self.receive_slots) = (send, receive);
        // Inside a multi-rate interval, back to the sub-stepped particles' system.
        self.sim.enter_compact();
        self.refresh_stepped();
    }

    /// The contacts this rank reports (pairs by their lower id's owner, wall contacts
    /// by their particle's), with their displacements as they stand, packed.
    fn canonical_history(&self) -> Vec<u64> {
        let history = self.sim.history_as_it_stands();
        let mine = |a: u64| self.owned[a as usize];
        let pairs: Vec<_> = history.iter().filter(|(key, _)| mine(key.0)).collect();
        let walls: Vec<_> = history.wall_contacts().filter(|(key, _)| mine(key.0)).collect();
        let mut words = vec![pairs.len() as u64];
        for (&key, record) in pairs {
            words.extend([key.0, key.1]);
            push_record(&mut words, record);
            push_strain(&mut words, &history.strain(key));
        }
        words.push(walls.len() as u64);
        for (&(id, wall, grain), strain) in walls {
            words.extend([id, u64::from(wall), u64::from(grain)]);
            push_strain(&mut words, strain);
        }
        words
    }

    /// Sends this rank's owned particles and contacts to rank 0, which puts the whole
    /// state (particles in id order) into `shown`, for the outputs. Collective.
    pub fn gather(&self, shown: Option<&mut Simulation>) {
        let mut words = vec![self.collisions];
        // A spread gas is this rank's on its own planes only: they go too.
        let planes = self.sim.gas().and_then(|g| g.spread_planes(self.comm.size()));
        let field_cells = |r: usize| {
            let (g, planes) = (self.sim.gas().expect("planes with gas"), planes.as_ref().expect("spread"));
            planes[r].start * g.grid.nx * g.grid.ny..planes[r].end * g.grid.nx * g.grid.ny
        };
        let mut gas_words = Vec::new();
        if let (Some(gas), Some(_)) = (self.sim.gas(), &planes) {
            for field in gas_fields(&gas.state) {
                gas_words.extend(field[field_cells(self.comm.rank())].iter().map(|x| x.to_bits()));
            }
        }
        words.push(gas_words.len() as u64);
        words.extend(gas_words);
        words.extend(self.canonical_history());
        self.pack_owned(&mut words);
        let gathered = self.comm.gather(words);
        let Some(shown) = shown else { return };
        let collisions = gathered.iter().map(|words| words[0]).sum();
        let body = |words: &[u64]| 2 + words[1] as usize;
        let history_end = |words: &[u64]| body(words) + packed_history_len(&words[body(words)..]);
        let histories: Vec<Vec<u64>> = gathered.iter().map(|w| w[body(w)..history_end(w)].to_vec()).collect();
        let particles = self.in_id_order(gathered.iter().map(|w| &w[history_end(w)..]));
        shown.show_gathered(particles, unpack_history(&histories, collisions), self.sim.gas());
        if planes.is_some() {
            let state = &mut shown.gas_mut().expect("gas was shown").state;
            for (r, words) in gathered.iter().enumerate() {
                let mut values = words[2..body(words)].iter().map(|&w| f64::from_bits(w));
                let cells = field_cells(r);
                let [u, v, w] = &mut state.vel;
                for field in [u, v, w, &mut state.pressure, &mut state.eps] {
                    // (the order of `gas_fields`)
                    for x in &mut field[cells.clone()] {
                        *x = values.next().expect("a rank's planes of each field");
                    }
                }
            }
        }
        shown.show_step(self.sim.clock(), &self.events);
    }

    /// Rank 0's picture of the last step for the outputs: the clock and the whole
    /// system's events (cheap; the particles come with [`Rank::gather`]).
    pub fn show_step(&self, shown: &mut Simulation) {
        shown.show_step(self.sim.clock(), &self.events);
        if self.layout.multirate {
            shown.show_active_fraction(self.active_fraction);
        }
    }

    /// Particle `k` of `p` into `words`, with its multi-rate flag.
    fn pack(&self, words: &mut Vec<u64>, p: &Particles, k: usize) {
        push_particle(words, p, k, self.layout, self.sim.sub_stepped(p.id[k]));
    }

    /// This rank's owned particles into `words`.
    fn pack_owned(&self, words: &mut Vec<u64>) {
        let p = self.sim.particles();
        for k in self.owned_slots() {
            self.pack(words, p, k as usize);
        }
    }

    /// The whole system in id order, from every rank's packed owned particles.
    fn in_id_order<'a>(&self, messages: impl Iterator<Item = &'a [u64]>) -> Particles {
        let mut gathered = Particles::with_capacity(self.count);
        for words in messages {
            unpack_particles(words, self.layout, &mut gathered);
        }
        let mut by_id = vec![0u32; gathered.len()];
        for (slot, &id) in gathered.id.iter().enumerate() {
            by_id[id as usize] = slot as u32;
        }
        let mut in_order = Particles::with_capacity(gathered.len());
        gathered.gather_into(&by_id, &mut in_order);
        in_order
    }

    /// The clock (the same on every rank).
    #[must_use]
    pub fn clock(&self) -> Clock {
        self.sim.clock()
    }
}

fn push_record(words: &mut Vec<u64>, record: &ContactRecord) {
    words.extend([record.onset_step, record.onset_time.to_bits(), record.impact_speed.to_bits()]);
}

fn push_strain(words: &mut Vec<u64>, strain: &Strain) {
    words.extend(strain.shear.iter().chain(&strain.roll).map(|c| c.to_bits()));
}

/// How the periodic box is cut into the ranks' slabs.
enum Slabs {
    /// Slabs of equal width along y, the tall axis: scenes without gas, and those whose
    /// gas step every rank takes whole.
    Even { length: f64, size: usize },
    /// Slabs along z at the spread gas step's planes, so that a rank's particles are
    /// those its planes deposit: each plane's rank, and each rank's [low, high) heights.
    Planes { grid: PeriodicGrid, owner: Vec<usize>, bounds: Vec<(f64, f64)>, length: f64 },
}

impl Slabs {
    /// The slabs of the spread gas step's `planes` (each rank's) in a box `length` tall.
    fn planes(grid: PeriodicGrid, planes: &[Range<usize>], length: f64) -> Self {
        let mut owner = vec![0; grid.nz];
        for (r, own) in planes.iter().enumerate() {
            owner[own.clone()].fill(r);
        }
        // The last plane's slab reaches the box's top, whatever nz·dx rounds to.
        let height = |k: usize| if k == grid.nz { length } else { k as f64 * grid.dx };
        let bounds = planes.iter().map(|own| (height(own.start), height(own.end))).collect();
        Self::Planes { grid, owner, bounds, length }
    }

    /// Particle `k`'s coordinate along the cut axis.
    fn coordinate(&self, p: &Particles, k: usize) -> f64 {
        match self {
            Self::Even { .. } => p.y[k],
            Self::Planes { .. } => p.z[k],
        }
    }

    /// The slab holding `at` (a coordinate along the cut axis).
    fn of(&self, at: f64) -> usize {
        match self {
            Self::Even { length, size } => ((at / length * *size as f64).floor().max(0.0) as usize).min(size - 1),
            Self::Planes { grid, owner, .. } => owner[grid.plane_of(at)],
        }
    }

    /// Distance from `at` to slab `r` across the periodic axis [m].
    fn distance(&self, at: f64, r: usize) -> f64 {
        if self.of(at) == r {
            return 0.0;
        }
        let (low, high, l) = match self {
            Self::Even { length, size } => {
                let (l, n) = (*length, *size as f64);
                (r as f64 * l / n, (r + 1) as f64 * l / n, l)
            }
            Self::Planes { bounds, length, .. } => (bounds[r].0, bounds[r].1, *length),
        };
        (low - at).rem_euclid(l).min((at - high).rem_euclid(l))
    }
}

/// The optional columns of a particle message: spin (friction), the held gas
/// acceleration (gas), the multi-rate flag.
#[derive(Clone, Copy, Debug)]
struct Layout {
    spins: bool,
    held: bool,
    /// Multi-rate stepping: the particle's sub-stepped flag of the current interval.
    multirate: bool,
}

/// Every column of particle `k` (those that change, and radius, mass and id), and the
/// optional ones of `layout` (zero where `p` has none yet: a held acceleration before the
/// first fluid step).
fn push_particle(words: &mut Vec<u64>, p: &Particles, k: usize, layout: Layout, sub_stepped: bool) {
    words.extend([p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], p.fx[k], p.fy[k], p.fz[k]].map(f64::to_bits));
    words.extend([p.radius[k].to_bits(), p.inv_mass[k].to_bits(), p.id[k]]);
    let optional = |column: &Vec<f64>| column.get(k).copied().unwrap_or(0.0).to_bits();
    if layout.spins {
        words.extend([&p.wx, &p.wy, &p.wz].map(optional));
    }
    if layout.held {
        words.extend([&p.ax, &p.ay, &p.az].map(optional));
    }
    if layout.multirate {
        words.push(u64::from(sub_stepped));
    }
}

/// Appends the particles of `words` (as [`push_particle`] wrote them) to `into`;
/// returns each one's id and multi-rate flag (none without multi-rate).
fn unpack_particles(words: &[u64], layout: Layout, into: &mut Particles) -> Vec<(u64, bool)> {
    let width = 12 + 3 * usize::from(layout.spins) + 3 * usize::from(layout.held) + usize::from(layout.multirate);
    let spins = layout.spins;
    let mut flags = Vec::new();
    for w in words.chunks_exact(width) {
        let f = |i: usize| f64::from_bits(w[i]);
        into.push(w[11], [f(0), f(1), f(2)], [f(3), f(4), f(5)], f(9), 1.0);
        let k = into.len() - 1;
        (into.fx[k], into.fy[k], into.fz[k], into.inv_mass[k]) = (f(6), f(7), f(8), f(10));
        if spins {
            // `push` adds spin only to columns that already hold some.
            for (column, value) in [(&mut into.wx, f(12)), (&mut into.wy, f(13)), (&mut into.wz, f(14))] {
                column.resize(k + 1, 0.0);
                column[k] = value;
            }
        }
        if layout.held {
            let at = if spins { 15 } else { 12 };
            for (a, column) in [&mut into.ax, &mut into.ay, &mut into.az].into_iter().enumerate() {
                column.resize(k + 1, 0.0);
                column[k] = f(at + a);
            }
        }
        if layout.multirate {
            flags.push((w[11], w[width - 1] == 1));
        }
    }
    flags
}

/// The union of packed canonical histories (each contact is in one of them).
fn unpack_history(packed: &[Vec<u64>], collisions: u64) -> ContactHistory {
    let mut pairs = Vec::new();
    let mut walls = Vec::new();
    for words in packed {
        let mut r = Reader(words);
        let count = r.word() as usize;
        for _ in 0..count {
            let key = (r.word(), r.word());
            pairs.push((key, r.record(), r.strain()));
        }
        for _ in 0..r.word() {
            let key = (r.word(), r.word() as u8, r.word() as u32);
            walls.push((key, r.strain()));
        }
    }
    let mut history = ContactHistory::restored(pairs.iter().map(|&(key, record, _)| (key, record)), collisions);
    for &(key, _, strain) in &pairs {
        history.set_strain(key, strain);
    }
    history.set_wall_contacts(walls);
    history
}

/// Words of a packed history at the start of `words`: its pair count, 11 words a pair
/// (ids, record, strain), its wall-contact count, 9 words a wall contact.
fn packed_history_len(words: &[u64]) -> usize {
    let pairs = words[0] as usize;
    let walls = words[1 + 11 * pairs] as usize;
    2 + 11 * pairs + 9 * walls
}

/// Reads words in the order they were pushed.
struct Reader<'a>(&'a [u64]);

impl Reader<'_> {
    fn word(&mut self) -> u64 {
        let (&w, rest) = self.0.split_first().expect("a message as its sender packed it");
        self.0 = rest;
        w
    }
    fn float(&mut self) -> f64 {
        f64::from_bits(self.word())
    }
    fn done(&self) -> bool {
        self.0.is_empty()
    }
    fn record(&mut self) -> ContactRecord {
        ContactRecord { onset_step: self.word(), onset_time: self.float(), impact_speed: self.float() }
    }
    fn strain(&mut self) -> Strain {
        let mut c = [0.0; 6];
        c.iter_mut().for_each(|c| *c = self.float());
        Strain { shear: [c[0], c[1], c[2]], roll: [c[3], c[4], c[5]] }
    }
}

/// The gas step's exchanges between the ranks ([`Spread`]): halo planes in place
/// ([`Comm::swap_in_place`]), the rest as words.
struct GasSpread<'a> {
    comm: &'a dyn Comm,
    /// The outgoing words, those a transpose receives and those a share gathers, kept
    /// between calls and fluid steps: a fresh buffer of a few hundred kB is mapped anew
    /// and faulted in at every message (at 0.5 MB, ten times the transfer itself here).
    words: &'a mut [Vec<u64>; 3],
}

impl Spread for GasSpread<'_> {
    fn rank(&self) -> usize {
        self.comm.rank()
    }

    fn size(&self) -> usize {
        self.comm.size()
    }

    fn share(&mut self, fields: &mut [&mut [f64]], unit: usize, parts: &[Range<usize>]) {
        let rank = self.comm.rank();
        let cut = |r: usize, len: usize| (parts[r].start * unit).min(len)..(parts[r].end * unit).min(len);
        let [mine, _, all] = &mut *self.words;
        mine.clear();
        for field in fields.iter() {
            mine.extend(field[cut(rank, field.len())].iter().map(|x| x.to_bits()));
        }
        self.comm.all_gather_into(mine, all);
        // Every rank's part, in rank order, is as long as its cuts of the fields.
        let mut at = 0;
        for r in 0..self.comm.size() {
            for field in fields.iter_mut() {
                let range = cut(r, field.len());
                let theirs = &all[at..at + range.len()];
                at += range.len();
                if r != rank {
                    for (x, &w) in field[range].iter_mut().zip(theirs) {
                        *x = f64::from_bits(w);
                    }
                }
            }
        }
        assert_eq!(at, all.len(), "every rank's part of each field");
    }

    fn swap(&mut self, fields: &mut [&mut [f64]], send: &[Vec<Range<usize>>], receive: &[Vec<Range<usize>>]) {
        self.comm.swap_in_place(fields, send, receive);
    }

    fn swap_complex(&mut self, field: &mut [Complex<f64>], send: &[Vec<Range<usize>>], receive: &[Vec<Range<usize>>]) {
        let put = |run: &[Complex<f64>], words: &mut Vec<u64>| {
            words.reserve(2 * run.len());
            run.iter().for_each(|x| words.extend([x.re.to_bits(), x.im.to_bits()]));
        };
        let take = |words: &[u64], run: &mut [Complex<f64>]| {
            for (x, w) in run.iter_mut().zip(words.chunks_exact(2)) {
                *x = Complex::new(f64::from_bits(w[0]), f64::from_bits(w[1]));
            }
        };
        let [outgoing, incoming, _] = &mut *self.words;
        swap_packed(self.comm, &mut [field], send, receive, 2, put, take, outgoing, incoming);
    }

    fn max(&mut self, values: &mut [f64]) {
        let all = self.comm.all_gather(values.iter().map(|x| x.to_bits()).collect());
        for (a, value) in values.iter_mut().enumerate() {
            *value = all.iter().map(|w| f64::from_bits(w[a])).fold(f64::NEG_INFINITY, f64::max);
        }
    }
}

/// The gas fields a rank's planes carry to rank 0 for the outputs, in order.
fn gas_fields(g: &GasState) -> [&Vec<f64>; 5] {
    [&g.vel[0], &g.vel[1], &g.vel[2], &g.pressure, &g.eps]
}

/// Words of a particle's record in the whole system's refresh: its slot there, position
/// and velocity.
const RECORD_WORDS: usize = 7;

/// Fluid steps between re-sorts of the whole system into cell order. Between them each
/// particle keeps its slot, and the order drifts as particles cross cells; the order only
/// sets how well the gas step's reads stream, never a bit.
const RESORT_INTERVAL: u64 = 16;

/// The whole system as every rank holds it for the gas step: only what that step reads
/// (positions, velocities, radii, masses and ids; the held accelerations are its
/// output), stored in the order of the particle-in-cell gas cells as of the last
/// re-sort. The gas step's sums run over the id-order slot list, so the storage order
/// changes no bits; in cell order the deposit and the held forces read the particle
/// columns and the gas fields in order, not at random as in id order.
struct WholeSystem {
    particles: Particles,
    /// Each id's slot in `particles`.
    slots: Vec<u32>,
    /// This rank's owned particles' records ([`RECORD_WORDS`] each), and every rank's,
    /// all-gathered (buffers kept between fluid steps: large fresh allocations fault
    /// their pages in at every step).
    sent: Vec<u64>,
    gathered: Vec<u64>,
    /// The local slot of each of this system's slots' particles, when owned here.
    by_slot: Vec<u32>,
    /// The re-sort's scratch: each slot's cell, the cell starts, the old slot of each
    /// new one, and a column.
    cell: Vec<u32>,
    cell_start: Vec<u32>,
    order: Vec<u32>,
    column: Vec<f64>,
    refreshes: u64,
}

impl WholeSystem {
    fn new(p: &Particles, grid: &PeriodicGrid) -> Self {
        let mut particles = Particles::with_capacity(p.len());
        for k in 0..p.len() {
            // Neither spins nor contact forces are read by the gas step.
            particles.push(p.id[k], [p.x[k], p.y[k], p.z[k]], [p.vx[k], p.vy[k], p.vz[k]], p.radius[k], 1.0);
        }
        particles.inv_mass.copy_from_slice(&p.inv_mass);
        for column in [&mut particles.ax, &mut particles.ay, &mut particles.az] {
            column.resize(p.len(), 0.0);
        }
        let mut system = Self {
            particles,
            slots: vec![0; p.len()],
            sent: Vec::new(),
            gathered: Vec::new(),
            by_slot: Vec::new(),
            cell: Vec::new(),
            cell_start: Vec::new(),
            order: Vec::new(),
            column: Vec::new(),
            refreshes: 0,
        };
        system.resort(grid);
        system
    }

    /// The records of the particles of `p` that `owned` (by id) marks, into `sent`, in
    /// this system's storage order: the refresh then writes each rank's records in
    /// rising slots, not at random.
    fn pack_records(&mut self, p: &Particles, owned: &[bool]) {
        let by_slot = &mut self.by_slot;
        by_slot.clear();
        by_slot.resize(self.slots.len(), u32::MAX);
        for (k, &id) in p.id.iter().enumerate().filter(|&(_, &id)| owned[id as usize]) {
            by_slot[self.slots[id as usize] as usize] = k as u32;
        }
        self.sent.clear();
        for (slot, k) in by_slot.iter().enumerate().filter(|&(_, &k)| k != u32::MAX) {
            let k = *k as usize;
            self.sent.push(slot as u64);
            self.sent.extend([p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k]].map(f64::to_bits));
        }
    }

    /// Every particle's new position and velocity from `gathered` (every slot once),
    /// written at its slot; every [`RESORT_INTERVAL`] refreshes, a re-sort.
    fn refresh(&mut self, grid: &PeriodicGrid) {
        debug_assert_eq!(self.gathered.len(), RECORD_WORDS * self.particles.len(), "every particle once");
        let p = &mut self.particles;
        for w in self.gathered.chunks_exact(RECORD_WORDS) {
            let at = w[0] as usize;
            [p.x[at], p.y[at], p.z[at], p.vx[at], p.vy[at], p.vz[at]] =
                [1, 2, 3, 4, 5, 6].map(|i| f64::from_bits(w[i]));
        }
        self.refreshes += 1;
        if self.refreshes.is_multiple_of(RESORT_INTERVAL) {
            self.resort(grid);
        }
    }

    /// The particles stored anew in the order of their cells (then as they were).
    fn resort(&mut self, grid: &PeriodicGrid) {
        let p = &self.particles;
        self.cell.clear();
        self.cell.extend((0..p.len()).map(|k| cell_of(grid, [p.x[k], p.y[k], p.z[k]]) as u32));
        let start = &mut self.cell_start;
        start.clear();
        start.resize(grid.len() + 1, 0);
        for &c in &self.cell {
            start[c as usize + 1] += 1;
        }
        for c in 0..grid.len() {
            start[c + 1] += start[c];
        }
        self.order.resize(self.cell.len(), 0);
        for (slot, &c) in self.cell.iter().enumerate() {
            self.order[start[c as usize] as usize] = slot as u32;
            start[c as usize] += 1;
        }
        self.particles.permute(&self.order, &mut self.column);
        for (slot, &id) in self.particles.id.iter().enumerate() {
            self.slots[id as usize] = slot as u32;
        }
    }
}
