//! Multi-rate stepping (issue 12): each interval (a fluid step, or [`INTERVAL_STEPS`] DEM
//! steps without gas) the particles no other can reach fly free and are advanced once in
//! closed form; the rest are sub-stepped. The kernels and the argument for why no contact
//! is missed are in `riser_kernels::multirate`; this is the bookkeeping around them.

use super::{SimError, Simulation};
use riser_kernels::integrate::{drift, drift_bounded, Drift};
use riser_kernels::multirate::{
    advance_free, bound_maxima, bounds_from_maxima, classify, gather_active, interval_lists, list_covers,
    scatter_active, slot_lists, Bounds, FlightClock, Renumbering,
};
use riser_kernels::neighbours::NeighbourList;
use riser_kernels::Particles;
use std::time::Instant;

/// DEM steps per interval in scenes without gas: 1e-5 s at the paper's step, the same
/// interval as its fluid step.
pub const INTERVAL_STEPS: u64 = 100;

/// The fraction of particles a multi-rate interval sub-steps, estimated for `scene` with
/// the fastest particle at `fastest` [m/s]: the chance that another centre lies within
/// reach (contact plus the cohesion's range across a gap) + 2 margin of a particle
/// placed at random (Poisson, outside contact), not
/// counting particles already in agglomerates, which are always sub-stepped.
#[must_use]
pub fn estimated_active_fraction(scene: &crate::scene::Scene, fastest: f64) -> f64 {
    let interval = scene.gas.map_or(INTERVAL_STEPS as f64 * scene.dt, |g| g.dt);
    let strongest = scene.gravity.map_or(0.0, |g| (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt());
    let (_, margin) = riser_kernels::multirate::margin(fastest, strongest, interval, scene.dt);
    // The reference diameter: for a size distribution, a rough estimate.
    let d = scene.diameter;
    let reach = d + scene.cohesion.map_or(0.0, |c| c.range()) + 2.0 * margin;
    let density = scene.particle_count as f64 / (scene.box_size[0] * scene.box_size[1] * scene.box_size[2]);
    1.0 - (-density * 4.0 / 3.0 * std::f64::consts::PI * (reach.powi(3) - d.powi(3))).exp()
}

/// What multi-rate stepping did, summed since the timers were last reset.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MultirateStats {
    /// Intervals taken.
    pub intervals: u64,
    /// Particles sub-stepped, summed over the intervals (divide by intervals x N).
    pub active: u64,
    /// Particles in the system, summed over the intervals.
    pub particles: u64,
    /// Intervals where a sub-stepped particle outran the speed bound, so every particle
    /// was sub-stepped from there on.
    pub woken: u64,
    /// Intervals whose margin the neighbour list could not cover, so every particle was
    /// sub-stepped.
    pub uncovered: u64,
}

impl MultirateStats {
    /// Mean fraction of particles sub-stepped per interval.
    #[must_use]
    pub fn active_fraction(&self) -> f64 {
        self.active as f64 / self.particles.max(1) as f64
    }
}

/// The state of the current interval.
#[derive(Clone, Debug, Default)]
pub(super) struct Multirate {
    /// Per id: sub-stepped in this interval (survives the slot permutation of a rebuild).
    active_by_id: Vec<bool>,
    /// Per slot, scratch of the classification.
    is_active: Vec<bool>,
    /// Sub-stepped and free slots, ascending.
    active: Vec<u32>,
    free: Vec<u32>,
    /// Pairs of two sub-stepped particles, and sub-stepped slots with pairs (ascending).
    pairs: Vec<u32>,
    touched: Vec<u32>,
    bounds: Bounds,
    flight: FlightClock,
    /// Every particle is sub-stepped for the rest of the interval (none is in free flight).
    all_active: bool,
    /// The sub-stepped particles run as a dense system of their own: `Simulation::particles`
    /// and `neighbours` hold them (renumbered 0.. in slot order), `other` the full system.
    compact: bool,
    /// The system not in use: the full one while `compact`, else the last compact
    /// system's buffers, kept for reuse.
    other: Particles,
    other_list: NeighbourList,
    renumbering: Renumbering,
    /// Fraction of the particles classified as sub-stepped at the last interval's start.
    last_active_fraction: f64,
    /// A rank of a distributed run: a drift whose particle outruns the speed bound
    /// leaves the free ones asleep until the ranks agree ([`Simulation::wake_free`]).
    defer_wake: bool,
    /// Between an interval's start and its end.
    in_interval: bool,
    pub(super) stats: MultirateStats,
}

/// Calls a kernel generic over <GRAVITY, HELD> with the flags of the run: the model is
/// chosen here, once, outside the kernel's loop.
macro_rules! dispatch {
    ($gravity:expr, $held:expr, $kernel:ident, $($arg:expr),*) => {
        match ($gravity, $held) {
            (true, true) => $kernel::<true, true>($($arg),*),
            (true, false) => $kernel::<true, false>($($arg),*),
            (false, true) => $kernel::<false, true>($($arg),*),
            (false, false) => $kernel::<false, false>($($arg),*),
        }
    };
}

impl Simulation {
    /// Starts an interval of `interval` seconds of DEM steps of `dt`: classifies every
    /// particle from the present state (rebuilding the list first when it cannot cover
    /// the interval's margin).
    pub(super) fn begin_interval(&mut self, interval: f64, dt: f64) {
        if self.multirate.is_none() {
            return;
        }
        let start = Instant::now();
        if self.needs_rebuild {
            self.rebuild();
            self.timers.rebuilds += 1;
        }
        let mut rebuilt = start.elapsed();
        let mut b = self.interval_bounds(self.interval_maxima(), interval, dt);
        if !self.interval_list_covers(&b) {
            let again = Instant::now();
            self.rebuild();
            self.timers.rebuilds += 1;
            rebuilt += again.elapsed();
            b = self.interval_bounds(self.interval_maxima(), interval, dt);
        }
        self.start_interval(b, start, rebuilt);
    }

    /// The squares of the largest speed, acceleration and displacement since the last
    /// rebuild (`riser_kernels::multirate::bound_maxima`).
    pub(super) fn interval_maxima(&self) -> [f64; 3] {
        let gravity = self.scene.gravity.unwrap_or([0.0; 3]);
        bound_maxima(&self.particles, &self.neighbours, &self.bx, gravity)
    }

    /// An interval's bounds from (the whole system's) maxima.
    pub(super) fn interval_bounds(&self, maxima: [f64; 3], interval: f64, dt: f64) -> Bounds {
        bounds_from_maxima(maxima, &self.bx, interval, dt)
    }

    /// Whether the neighbour list covers an interval of bounds `b`.
    pub(super) fn interval_list_covers(&self, b: &Bounds) -> bool {
        list_covers(b, self.cutoff, self.cutoff - self.scene.skin)
    }

    /// Classifies the particles for an interval of bounds `b` (the list covering it or
    /// not) and enters the compact system; `start` and `rebuilt` time the stage.
    pub(super) fn start_interval(&mut self, b: Bounds, start: Instant, rebuilt: std::time::Duration) {
        let Some(mut m) = self.multirate.take() else { return };
        m.bounds = b;
        m.flight = FlightClock::default();
        m.all_active = !self.interval_list_covers(&b);
        m.in_interval = true;
        let n = self.particles.len();
        if m.all_active {
            m.stats.uncovered += 1;
            m.stats.active += n as u64;
        } else {
            classify(
                &self.particles,
                &self.neighbours,
                &self.bx,
                // Across a gap: a held JKR neck is in contact, so active anyway.
                self.law.gap_range(),
                b.margin,
                &mut m.is_active,
                &mut m.active,
                &mut m.free,
            );
            interval_lists(&self.neighbours, &m.is_active, &mut m.pairs, &mut m.touched);
            // By id: a rank of a distributed run holds some ids of 0..N only.
            m.active_by_id.resize(self.slot_of_id.len().max(n), false);
            for (slot, &id) in self.particles.id.iter().enumerate() {
                m.active_by_id[id as usize] = m.is_active[slot];
            }
            m.stats.active += m.active.len() as u64;
        }
        m.last_active_fraction = if m.all_active { 1.0 } else { m.active.len() as f64 / n.max(1) as f64 };
        m.stats.intervals += 1;
        m.stats.particles += n as u64;
        self.multirate = Some(m);
        self.enter_compact();
        self.timers.rebuild += rebuilt;
        self.timers.free_flight += start.elapsed() - rebuilt;
    }

    /// Whether the ranks wake the free particles themselves (after agreeing that an
    /// owned particle outran the speed bound), instead of each drift doing it.
    pub(crate) fn defer_wake(&mut self) {
        if let Some(m) = self.multirate.as_mut() {
            m.defer_wake = true;
        }
    }

    /// Whether any sub-stepped particle `owns` accepts outruns the interval's speed
    /// bound after the last step: the drift's own test (`drift_bounded`), over a rank's
    /// owned particles only.
    pub(crate) fn outran_speed_bound(&self, owns: impl Fn(u64) -> bool) -> bool {
        let Some(m) = self.multirate.as_ref().filter(|m| !m.all_active) else { return false };
        let bound = m.bounds.speed_bound;
        if !(bound < f64::INFINITY) {
            return false;
        }
        let bound_sq = bound * bound;
        let p = &self.particles;
        (0..p.len()).any(|k| {
            let v2 = p.vx[k] * p.vx[k] + p.vy[k] * p.vy[k] + p.vz[k] * p.vz[k];
            owns(p.id[k]) && !(v2 <= bound_sq)
        })
    }

    /// Wakes the free particles (brought to this step in closed form): what a drift
    /// does when a sub-stepped particle outruns the speed bound, for ranks that agreed
    /// to. A rebuild it makes due is left in the rebuild request.
    pub(crate) fn wake_free(&mut self, dt: f64) -> Result<(), SimError> {
        if !self.multirate.as_ref().is_some_and(|m| !m.all_active) {
            return Ok(());
        }
        let woken = self.wake();
        self.needs_rebuild |= woken.beyond_trigger;
        if woken.non_finite {
            return Err(self.non_finite(dt));
        }
        Ok(())
    }

    /// The slot of full-system slot `slot` in the columns as they stand: itself, or
    /// its place among the sub-stepped particles while they run compact; `None` for a
    /// particle in free flight then.
    pub(crate) fn slot_as_stepped(&self, slot: u32) -> Option<u32> {
        match self.multirate.as_ref().filter(|m| m.compact) {
            Some(m) => m.active.binary_search(&slot).ok().map(|k| k as u32),
            None => Some(slot),
        }
    }

    /// The sub-stepped particles among those `owns` accepts, at the interval's start
    /// (all of them when every particle is sub-stepped).
    pub(crate) fn sub_stepped_count(&self, owns: impl Fn(u64) -> bool) -> u64 {
        let Some(m) = self.multirate.as_ref() else { return 0 };
        let ids = if m.compact { &m.other.id } else { &self.particles.id };
        ids.iter().filter(|&&id| owns(id) && (m.all_active || m.active_by_id[id as usize])).count() as u64
    }

    /// Sets the fraction `active_fraction` reports (a gathered view of a distributed
    /// run, from the ranks' counts).
    pub(crate) fn show_active_fraction(&mut self, fraction: f64) {
        if let Some(m) = self.multirate.as_mut() {
            m.last_active_fraction = fraction;
        }
    }

    /// Whether particle `id` is sub-stepped in the current interval.
    pub(crate) fn sub_stepped(&self, id: u64) -> bool {
        self.multirate.as_ref().is_some_and(|m| m.active_by_id.get(id as usize).copied().unwrap_or(true))
    }

    /// Marks particle `id` sub-stepped or free in the current interval (a particle
    /// arriving at a rank of a distributed run, with its owner's flag).
    pub(crate) fn set_sub_stepped(&mut self, id: u64, active: bool) {
        let n = self.slot_of_id.len();
        if let Some(m) = self.multirate.as_mut() {
            m.active_by_id.resize(n, false);
            m.active_by_id[id as usize] = active;
        }
    }

    /// Swaps the interval's sub-stepped particles in as a dense system of their own
    /// (`riser_kernels::multirate::gather_active`), when some particles fly free in a
    /// running interval.
    pub(super) fn enter_compact(&mut self) {
        let Some(m) = self.multirate.as_mut().filter(|m| m.in_interval && !m.all_active && !m.compact) else {
            return;
        };
        gather_active(
            &self.particles,
            &self.neighbours,
            &m.active,
            &m.pairs,
            &m.touched,
            &mut m.renumbering,
            &mut m.other,
            &mut m.other_list,
        );
        std::mem::swap(&mut self.particles, &mut m.other);
        std::mem::swap(&mut self.neighbours, &mut m.other_list);
        m.compact = true;
    }

    /// Brings the full system back, with what the sub-steps changed written into it:
    /// before a rebuild, a wake-up, the interval's end, or an error's return.
    pub(super) fn leave_compact(&mut self) {
        let Some(m) = self.multirate.as_mut().filter(|m| m.compact) else { return };
        std::mem::swap(&mut self.particles, &mut m.other);
        std::mem::swap(&mut self.neighbours, &mut m.other_list);
        scatter_active(&m.other, &m.other_list, &m.active, &m.pairs, &mut self.particles, &mut self.neighbours);
        m.compact = false;
    }

    /// After a rebuild inside an interval: the slots moved, so the lists follow the ids.
    pub(super) fn remap_interval(&mut self) {
        if let Some(m) = self.multirate.as_mut().filter(|m| !m.all_active && !m.active_by_id.is_empty()) {
            m.is_active.clear();
            m.is_active.extend(self.particles.id.iter().map(|&id| m.active_by_id[id as usize]));
            slot_lists(&m.is_active, &mut m.active, &mut m.free);
            interval_lists(&self.neighbours, &m.is_active, &mut m.pairs, &mut m.touched);
        }
    }

    /// Kick and drift of one DEM step of `dt`: over the sub-stepped particles only while
    /// an interval has free ones, else over all. A sub-stepped particle beyond the speed
    /// bound wakes the free ones (brought to this step in closed form).
    pub(super) fn drift_particles(&mut self, dt: f64) -> Drift {
        let trigger = 0.5 * self.scene.skin;
        let (gravity, held) = (self.scene.gravity, self.gas.is_some());
        let g = gravity.unwrap_or([0.0; 3]);
        let (p, list, bx) = (&mut self.particles, &self.neighbours, &self.bx);
        let Some(m) = self.multirate.as_mut().filter(|m| !m.all_active) else {
            return dispatch!(gravity.is_some(), held, drift, p, list, bx, dt, g, trigger);
        };
        // While some particles fly free, the columns hold only the sub-stepped ones.
        debug_assert!(m.compact);
        let bound = m.bounds.speed_bound;
        let (step, beyond_speed_bound) =
            dispatch!(gravity.is_some(), held, drift_bounded, p, list, bx, dt, g, trigger, bound);
        m.flight.tick(dt);
        if !beyond_speed_bound || m.defer_wake {
            return step;
        }
        Drift::merge(step, self.wake())
    }

    /// Wakes the free particles: brought to this step in closed form, and every
    /// particle sub-stepped for the rest of the interval.
    fn wake(&mut self) -> Drift {
        self.leave_compact();
        let trigger = 0.5 * self.scene.skin;
        let (gravity, held) = (self.scene.gravity, self.gas.is_some());
        let g = gravity.unwrap_or([0.0; 3]);
        let (p, list, bx) = (&mut self.particles, &self.neighbours, &self.bx);
        let m = self.multirate.as_mut().expect("multi-rate is on");
        let woken = dispatch!(gravity.is_some(), held, advance_free, p, &m.free, list, bx, m.flight, g, trigger);
        m.all_active = true;
        m.stats.woken += 1;
        m.stats.active += m.free.len() as u64;
        woken
    }

    /// Ends the interval: the free particles fly to its end in closed form.
    pub(super) fn end_interval(&mut self, dt: f64) -> Result<(), SimError> {
        let start = Instant::now();
        self.leave_compact();
        if let Some(m) = self.multirate.as_mut() {
            m.in_interval = false;
        }
        let Some(m) = self.multirate.as_mut().filter(|m| !m.all_active) else { return Ok(()) };
        let trigger = 0.5 * self.scene.skin;
        let gravity = self.scene.gravity;
        let g = gravity.unwrap_or([0.0; 3]);
        let (p, list, bx) = (&mut self.particles, &self.neighbours, &self.bx);
        let flight = m.flight;
        let landed =
            dispatch!(gravity.is_some(), self.gas.is_some(), advance_free, p, &m.free, list, bx, flight, g, trigger);
        m.all_active = true;
        self.needs_rebuild |= landed.beyond_trigger;
        self.timers.free_flight += start.elapsed();
        if landed.non_finite {
            return Err(self.non_finite(dt));
        }
        Ok(())
    }

    /// Fraction of the particles sub-stepped in the last interval (classified at its
    /// start, a function of the state alone), when multi-rate stepping is on.
    #[must_use]
    pub fn active_fraction(&self) -> Option<f64> {
        self.multirate.as_ref().map(|m| m.last_active_fraction)
    }

    /// What multi-rate stepping did since the timers were reset, when it is on.
    #[must_use]
    pub fn multirate_stats(&self) -> Option<MultirateStats> {
        self.multirate.as_ref().map(|m| m.stats)
    }
}
