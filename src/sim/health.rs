//! Health of a run: the bounds checked every DEM step ([`Limits`]), the errors that stop
//! a run ([`SimError`]) with the report of what was seen, and the time-step advice those
//! reports give. The checks are two compares per step; everything here beyond them runs
//! only when one fires.

use super::gas::GasError;
use super::init;
use super::Simulation;
use crate::scene::TimeStepRule;
use crate::sim::history::pair_key;
use riser_kernels::cells::GridError;
use riser_kernels::contact::{effective_mass, effective_radius};
use riser_kernels::pair::{pair_state, PairSummary};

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
    /// A particle's contact with a wall overlaps beyond the bound or is not resolved.
    Wall(Box<WallReport>),
    /// Particle ids must be 0..N exactly once each.
    BadIds,
    /// The gas phase could not be set up or advanced.
    Gas(GasError),
    /// A saved state that does not fit the scene.
    BadState(String),
    /// Another rank of a distributed run stopped; its reason.
    OnRank {
        rank: usize,
        reason: String,
    },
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

/// A wall contact beyond a health bound: the overlap (`rate` None) or the step rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WallReport {
    pub at: At,
    pub id: u64,
    /// The wall, as in `riser_kernels::wall`, and the grain of its lining, if one.
    pub wall: u8,
    pub grain: Option<u32>,
    /// δ over the touching distance: the diameter for the plane, R + r for a grain.
    pub ratio: f64,
    /// dt·(ω + γ) when that is the bound crossed.
    pub rate: Option<f64>,
    pub bound: f64,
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
            Self::Wall(r) => {
                let At { step, time, dt } = r.at;
                let wall = riser_kernels::wall::wall_name(r.wall);
                let what = r.grain.map_or(format!("the wall {wall}"), |g| format!("grain {g} lining the wall {wall}"));
                write!(f, "step {step} (t = {time:.6e} s): particle {} against {what} ", r.id)?;
                match r.rate {
                    Some(rate) => write!(
                        f,
                        "(overlap {} of the touching distance, approach speed {:.3e} m/s) is not resolved by the time \
                         step: dt (omega + gamma) = {rate:.3}, above the bound {}. time.dt = {dt:e} s is too \
                         large for this contact: {}",
                        percent(r.ratio),
                        r.normal_speed,
                        r.bound,
                        r.advice
                    ),
                    None => write!(
                        f,
                        "overlaps it by {} of the touching distance (approach speed {:.3e} m/s), more than the {} bound: \
                         time.dt = {dt:e} s is too coarse for this stiffness and speed, or the particle was driven \
                         through the wall: {}",
                        percent(r.ratio),
                        r.normal_speed,
                        percent(r.bound),
                        r.advice
                    ),
                }
            }
            Self::BadIds => write!(f, "particle ids must be 0..N, each once"),
            Self::Gas(e) => write!(f, "{e}"),
            Self::BadState(e) => write!(f, "{e}"),
            Self::OnRank { rank, reason } => write!(f, "rank {rank} stopped: {reason}"),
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

impl Simulation {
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
        self.law.step_rate(overlap, r, m)
    }

    pub(super) fn unresolved(&self, summary: &PairSummary, dt: f64) -> SimError {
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

    pub(super) fn overlap(&self, summary: &PairSummary, dt: f64) -> SimError {
        let ((i, j), ids, ratio, normal_speed) = self.pair_facts(summary.max_overlap_pair as usize);
        let p = &self.particles;
        let sum = p.radius[i] + p.radius[j];
        let impact_speed = self.history.get(ids).map(|r| r.impact_speed);
        let (r, m) = (effective_radius(p.radius[i], p.radius[j]), effective_mass(p.inv_mass[i], p.inv_mass[j]));
        let elastic = |v: f64| self.law.elastic_max_overlap(v, r, m);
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

    /// The wall contact that crossed a bound in `summary` (the wall list's), `unresolved`
    /// for the step rate, else the overlap.
    pub(super) fn wall_stop(&self, summary: &PairSummary, unresolved: bool, dt: f64) -> SimError {
        let k = if unresolved { summary.max_step_rate_pair } else { summary.max_overlap_pair } as usize;
        let (slot, wall, grain) = (self.walls.slot[k] as usize, self.walls.wall[k], self.walls.grain[k]);
        let p = &self.particles;
        let (state, grain_radius) = self.walls.entry_state(p, &self.bx, k);
        let (r_eff, reach) = self.walls.entry_scales(p, k, grain_radius);
        let rate = dt * self.law.step_rate(state.overlap, r_eff, 1.0 / p.inv_mass[slot]);
        SimError::Wall(Box::new(WallReport {
            at: self.at(dt),
            id: p.id[slot],
            wall,
            grain: (grain != riser_kernels::wall::PLANE).then_some(grain),
            ratio: state.overlap / reach,
            rate: unresolved.then_some(summary.max_step_rate),
            bound: if unresolved { self.limits.max_step_rate } else { self.limits.max_overlap_ratio },
            normal_speed: state.normal_speed,
            advice: self.advice(rate, dt),
        }))
    }

    /// The first particle in id order with a non-finite position or velocity (the drift
    /// only ORs a flag; this cold scan names the particle).
    pub(super) fn non_finite(&self, dt: f64) -> SimError {
        let p = &self.particles;
        let bad = |k: usize| ![p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k]].iter().all(|v| v.is_finite());
        // The lowest id of the bad ones, found without the slot map: inside a multi-rate
        // interval the columns may hold only the sub-stepped particles. The flag comes
        // from the positions, so some slot is bad; slot 0 only guards.
        let k = (0..p.len()).filter(|&k| bad(k)).min_by_key(|&k| p.id[k]).unwrap_or(0);
        SimError::NonFinite(Box::new(NonFiniteReport {
            at: self.at(dt),
            id: p.id[k],
            position: [p.x[k], p.y[k], p.z[k]],
            velocity: [p.vx[k], p.vy[k], p.vz[k]],
            contact_force: [p.fx[k], p.fy[k], p.fz[k]],
            gas_acceleration: self.gas.as_ref().map(|_| [p.ax[k], p.ay[k], p.az[k]]),
        }))
    }
}
