//! Singlet–doublet breakage run with the engine itself (physics.md §8.2).
//!
//! A doublet A–B rests at its equilibrium overlap δ_eq, where the spring balances the
//! cohesive pull F_c, with its contact already bonded: the contact history holds A–B
//! from t = 0, so the engine sees no new collision there. A singlet C flies along +x at
//! A so that the normal relative speed at first contact is `v`. Frictionless, no
//! gravity, no gas; the three particles start at the centre of a periodic box of
//! [`BOX_DIAMETERS`] d with zero total momentum, so the fragments stay near it.
//!
//! **Breakage** means three singlets when the collision is over. A trial stops as soon
//! as its outcome is certain, by one of three tests run after every step (in free
//! space, on unwrapped positions):
//!
//! 1. *Three singlets*: no pair touches, and no pair would touch again within
//!    [`FREE_FLIGHT_HORIZON`] of straight free flight. A later re-encounter is a new,
//!    separate collision (in the bed, gas and other grains intervene long before), and
//!    one is common: in the perpendicular impact C keeps the fraction (1 − e)/2 of its
//!    speed towards B and drifts into it milliseconds later.
//! 2. *Bound*: the internal energy (kinetic energy about the centre of mass plus the
//!    pair potentials U(δ) = spring energy − F_c δ) is negative. Three singlets far
//!    apart have E ≥ 0, and the dashpot only removes energy, so they can never form.
//! 3. *Bound pair*: one pair in contact cannot reach separation on its own (its energy
//!    less the centrifugal energy it would have at separation is negative; spin can
//!    hold a pair of positive energy together), and the third particle is done with
//!    it: its straight line relative to the pair's centre of mass stays beyond 1.5 d
//!    (the farthest a partner's surface reaches from that centre) for
//!    [`FREE_FLIGHT_HORIZON`], or it has already flown free for that long.
//!
//! Energies use the leapfrog state synchronised to whole steps (x_n, v_n), whose energy
//! error is second order in dt. A trial that none of these decides within
//! [`SETTLE_TIME`] is counted as unbroken and reported ([`Ending::TimeLimit`]): in the
//! survey these are slow impacts far below threshold where C stuck to A and the chain
//! B–A–C keeps hinging (its spin keeps the internal energy positive).
//! Equal spheres of the scene's diameter and density throughout.

use crate::scene::Scene;
use crate::sim::history::{pair_key, ContactHistory, ContactRecord};
use crate::sim::rng::Rng;
use crate::sim::{SimError, Simulation};
use glam::DVec3;
use rayon::prelude::*;
use riser_kernels::contact::Law;
use riser_kernels::{Particles, PeriodicBox};

/// Highest normal impact speed tried [m/s]; configurations that no scanned speed up to
/// it breaks are excluded from the survey statistics and counted (physics.md §8.2).
pub const SPEED_CAP: f64 = 1.2;

/// Free flight after which a re-encounter counts as a new collision [s]: ~12 periods of
/// the cohesive well and of the longest rebounding contact (8-26 µs, physics.md §3.4),
/// so re-contacts within one interaction fall inside it. The survey barely depends on
/// it: with a plain bisection, 30 µs or 1 ms instead moved the mean of 2000
/// configurations by less than 0.003 cm/s.
pub const FREE_FLIGHT_HORIZON: f64 = 3e-4;

/// Ratio of successive speeds in the scan for the lowest breaking speed: 25% steps
/// reach a typical threshold (3-4 times the energy floor) in about six trials, and the
/// bisection inside the step then costs what a bisection over the whole range would.
pub const SCAN_RATIO: f64 = 1.25;

/// A trial still undecided this long after it starts is counted as unbroken [s]: ~80
/// periods of the cohesive well (21-29 µs), while a decided trial ends within a few.
/// 5 ms instead changed no threshold of 2000 configurations.
pub const SETTLE_TIME: f64 = 2e-3;

/// Box edge in particle diameters. Fragments fly apart, and the engine's minimum image
/// is their true separation only while they are less than half a box apart; a trial
/// still undecided then ends as [`Ending::BoxLimit`]. The cell grid of three particles
/// is a single cell whatever the box, so a large box costs nothing.
pub const BOX_DIAMETERS: f64 = 64.0;

/// Ids of the three particles.
pub const A: u64 = 0;
pub const B: u64 = 1;
pub const C: u64 = 2;

/// Why a breakage test could not be run.
#[derive(Clone, Debug, PartialEq)]
pub enum BreakageError {
    /// The scene has no cohesion, so there is no doublet to break.
    NoCohesion,
    /// An input outside its valid range.
    Invalid(String),
    Sim(SimError),
}

impl std::fmt::Display for BreakageError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::NoCohesion => write!(f, "no square-force cohesion: the doublet test needs cohesion.model = \"square_force\" with F_c > 0 (or give --fc)"),
            Self::Invalid(e) => write!(f, "{e}"),
            Self::Sim(e) => write!(f, "{e}"),
        }
    }
}

impl std::error::Error for BreakageError {}

impl From<SimError> for BreakageError {
    fn from(e: SimError) -> Self {
        Self::Sim(e)
    }
}

/// Where the doublet sits relative to C's flight, which is along +x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Configuration {
    /// Unit vector from A to B.
    pub axis: [f64; 3],
    /// Offset of C's line of flight from A's centre, (y, z) in units of d; its length
    /// is the impact parameter b/d < 1.
    pub offset: [f64; 2],
}

impl Configuration {
    /// C → A → B on one line.
    pub const COLLINEAR: Self = Self { axis: [1.0, 0.0, 0.0], offset: [0.0, 0.0] };
    /// Head-on into A with the doublet axis perpendicular to the flight.
    pub const PERPENDICULAR: Self = Self { axis: [0.0, 1.0, 0.0], offset: [0.0, 0.0] };

    /// b/d.
    #[must_use]
    pub fn impact_parameter(&self) -> f64 {
        self.offset[0].hypot(self.offset[1])
    }

    /// cos θ of the impact: the normal relative speed over C's speed.
    #[must_use]
    pub fn impact_cosine(&self) -> f64 {
        let b = self.impact_parameter();
        (1.0 - b * b).max(0.0).sqrt()
    }

    /// Whether C, flying at A's cross-section, would touch B first when the centres are
    /// `separation` (in units of d) apart.
    #[must_use]
    pub fn shielded(&self, separation: f64) -> bool {
        let [oy, oz] = self.offset;
        let hit_a = -self.impact_cosine();
        let b = self.axis.map(|c| c * separation);
        let rho2 = (oy - b[1]).powi(2) + (oz - b[2]).powi(2);
        rho2 < 1.0 && b[0] - (1.0 - rho2).sqrt() < hit_a
    }

    /// A random configuration: axis uniform on the sphere, C's line uniform by area over
    /// A's cross-section. `None` when B is in the way (C would hit B first); redrawing
    /// those gives exactly the configurations of a singlet that hits a randomly oriented
    /// doublet, A being by symmetry whichever particle it hits first.
    pub fn random(rng: &mut Rng, separation: f64) -> Option<Self> {
        let axis = rng.unit_vector();
        let b = rng.uniform().sqrt();
        let phi = std::f64::consts::TAU * rng.uniform();
        let c = Self { axis, offset: [b * phi.cos(), b * phi.sin()] };
        (!c.shielded(separation)).then_some(c)
    }
}

/// How a trial ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// Three singlets that will not touch again within [`FREE_FLIGHT_HORIZON`]: broken.
    ThreeSinglets,
    /// Negative internal energy: three singlets can no longer form.
    Bound,
    /// This pair is bound and the third particle is done with it (module doc, test 3).
    BoundPair(u64, u64),
    /// Not decided within [`SETTLE_TIME`]; counted as unbroken.
    TimeLimit,
    /// Not decided when two particles were half the box apart (a fast fragment while a
    /// slow re-encounter of the other two was still pending); counted as unbroken.
    BoxLimit,
}

/// One singlet–doublet collision.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Trial {
    pub ending: Ending,
    /// Simulated time at which the ending was certain [s].
    pub time: f64,
    pub steps: u64,
}

impl Trial {
    #[must_use]
    pub fn broken(&self) -> bool {
        self.ending == Ending::ThreeSinglets
    }
}

/// The breakage threshold of one configuration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Threshold {
    /// v_n,crit [m/s]: the midpoint of the last bracket; `None` if no scanned speed up
    /// to [`SPEED_CAP`] broke the doublet.
    pub speed: Option<f64>,
    /// Trials run.
    pub trials: u32,
    /// Trials counted unbroken undecided ([`Ending::TimeLimit`], [`Ending::BoxLimit`]).
    pub undecided: u32,
}

/// The breakage test for one material: the three-particle scene and the doublet's
/// equilibrium.
#[derive(Clone, Debug)]
pub struct Doublet {
    scene: Scene,
    /// The scene's law; its spring, at zero approach speed, holds the doublet.
    law: Law,
    /// F_c [N].
    cohesion: f64,
    /// δ_eq [m].
    overlap_eq: f64,
    mass: f64,
    r_eff: f64,
}

impl Doublet {
    /// The test for `scene`'s material and time step (its box, gravity and gas are not
    /// used).
    pub fn new(scene: &Scene) -> Result<Self, BreakageError> {
        // The well's depth and the thresholds are the square force's (in contact only).
        let cohesion = scene.square_force().ok_or(BreakageError::NoCohesion)?;
        let law = Law::new(scene.normal_law, scene.restitution, scene.cohesion);
        if !(cohesion.is_finite() && cohesion > 0.0) {
            return Err(BreakageError::NoCohesion);
        }
        let d = scene.diameter;
        let mut pair_scene = scene.clone();
        pair_scene.particle_count = 3;
        pair_scene.box_size = [BOX_DIAMETERS * d; 3];
        pair_scene.gravity = None;
        pair_scene.gas = None;
        pair_scene.granular_temperature = None;
        let mass = scene.particle_mass();
        let r_eff = d / 4.0;
        // δ_eq solves spring(δ) = F_c; the spring is increasing, so bisect (for Hertz it
        // is (F_c/K_h)^{2/3}; the bisection serves any spring).
        let (mut lo, mut hi) = (0.0, 0.5 * d);
        if law.spring_force(hi, r_eff, mass / 2.0) <= cohesion {
            return Err(BreakageError::Invalid(format!(
                "cohesion force {cohesion:e} N exceeds the spring force at an overlap of d/2: no doublet equilibrium"
            )));
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if law.spring_force(mid, r_eff, mass / 2.0) < cohesion {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Ok(Self { scene: pair_scene, law, cohesion, overlap_eq: 0.5 * (lo + hi), mass, r_eff })
    }

    /// Equilibrium overlap δ_eq of the doublet [m].
    #[must_use]
    pub fn equilibrium_overlap(&self) -> f64 {
        self.overlap_eq
    }

    /// Depth of the cohesive well, −U(δ_eq) [J].
    #[must_use]
    pub fn well_depth(&self) -> f64 {
        -self.potential(self.overlap_eq)
    }

    /// The three-particle scene the trials run.
    #[must_use]
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// U(δ) = spring energy − F_c δ in contact, 0 apart [J].
    fn potential(&self, overlap: f64) -> f64 {
        if overlap > 0.0 {
            self.law.elastic_energy(overlap, self.r_eff) - self.cohesion * overlap
        } else {
            0.0
        }
    }

    /// Centre distance of the doublet in units of d.
    fn separation(&self) -> f64 {
        1.0 - self.overlap_eq / self.scene.diameter
    }

    /// The lowest normal speed at which breakup is energetically possible: C's kinetic
    /// energy about the centre of mass, (1/2)(2m/3) v_C², equals the well depth. Below
    /// it the bound test ends every trial at its first step.
    #[must_use]
    pub fn energy_floor(&self, config: &Configuration) -> f64 {
        (3.0 * self.well_depth() / self.mass).sqrt() * config.impact_cosine()
    }

    /// The simulation a trial runs, before its first step: C placed so that contact
    /// with A begins half-way through the third step, the A–B bond in the history.
    pub fn simulation(&self, config: &Configuration, normal_speed: f64) -> Result<Simulation, BreakageError> {
        if !(normal_speed.is_finite() && normal_speed > 0.0) {
            return Err(BreakageError::Invalid(format!(
                "impact speed {normal_speed} m/s is invalid: give a positive normal speed"
            )));
        }
        let norm = config.axis.iter().map(|c| c * c).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > 1e-9 || config.impact_parameter() >= 1.0 {
            return Err(BreakageError::Invalid(format!(
                "configuration {config:?} is invalid: the axis must be a unit vector and the impact parameter below 1 d"
            )));
        }
        if config.shielded(self.separation()) {
            return Err(BreakageError::Invalid(format!(
                "configuration {config:?} is invalid: B shields A, so C would hit B first"
            )));
        }
        let d = self.scene.diameter;
        let speed = normal_speed / config.impact_cosine();
        let centre = self.scene.box_size.map(|l| 0.5 * l);
        let s = self.separation() * d;
        let (centre, axis) = (DVec3::from(centre), DVec3::from(config.axis));
        let a = (centre - 0.5 * s * axis).to_array();
        let b = (centre + 0.5 * s * axis).to_array();
        let gap = speed * self.scene.dt * 2.5;
        let c = [a[0] - config.impact_cosine() * d - gap, a[1] + config.offset[0] * d, a[2] + config.offset[1] * d];
        // Zero total momentum: C carries 2/3 of its speed, the doublet -1/3.
        let mut particles = Particles::with_capacity(3);
        let radius = 0.5 * d;
        particles.push(A, a, [-speed / 3.0, 0.0, 0.0], radius, self.mass);
        particles.push(B, b, [-speed / 3.0, 0.0, 0.0], radius, self.mass);
        particles.push(C, c, [2.0 * speed / 3.0, 0.0, 0.0], radius, self.mass);
        let mut sim = Simulation::from_particles(self.scene.clone(), particles)?;
        // The bond predates the run: with its record in the history, the first rebuild
        // marks A–B as in contact, so the engine reports no onset (and counts no
        // collision) for it.
        let bond = ContactRecord { onset_step: 0, onset_time: 0.0, impact_speed: 0.0 };
        sim.set_initial_contacts(ContactHistory::restored([(pair_key(A, B), bond)], 0));
        Ok(sim)
    }

    /// One collision of C with the doublet at normal relative speed `normal_speed`.
    pub fn trial(&self, config: &Configuration, normal_speed: f64) -> Result<Trial, BreakageError> {
        let mut sim = self.simulation(config, normal_speed)?;
        let dt = self.scene.dt;
        let d = self.scene.diameter;
        let bx = *sim.periodic_box();
        let mut track = Unwrapped::new(sim.particles());
        // Per id: the last time it was within force range of another particle [s].
        let mut last_touch = [0.0f64; 3];
        loop {
            sim.step()?;
            track.update(sim.particles(), &bx);
            let time = sim.clock().time;
            let steps = sim.clock().step;
            let done = |ending| Ok(Trial { ending, time, steps });
            // State after the step: x_{n+1}, v_{n+1/2}, and the force f_n it was kicked with.
            let now = State::read(sim.particles(), &track);
            for (p, q) in [(A, B), (A, C), (B, C)] {
                if now.in_reach(p, q, d, dt) {
                    last_touch[p as usize] = time;
                    last_touch[q as usize] = time;
                }
            }
            if now.all_free(d, dt) {
                return done(Ending::ThreeSinglets);
            }
            let sync = now.synchronised(dt, self.mass);
            if self.internal_energy(&sync) < 0.0 {
                return done(Ending::Bound);
            }
            for (p, q, r) in [(A, B, C), (A, C, B), (B, C, A)] {
                // The third particle is done with the pair when it cannot reach it within
                // the horizon, or has been out of reach of both for the horizon already
                // (it may still drift back into a spinning pair, but only as a new
                // collision after that much free flight).
                let apart = now.left_pair(p, q, r, d, dt) || time - last_touch[r as usize] > FREE_FLIGHT_HORIZON;
                if apart && self.pair_binding_energy(&sync, p, q) < 0.0 {
                    return done(Ending::BoundPair(p, q));
                }
            }
            if time > SETTLE_TIME {
                return done(Ending::TimeLimit);
            }
            if now.largest_separation() > 0.5 * bx.length[0] - d {
                return done(Ending::BoxLimit);
            }
        }
    }

    /// Kinetic energy about the centre of mass plus all pair potentials [J].
    fn internal_energy(&self, s: &State) -> f64 {
        let mean = (s.v[0] + s.v[1] + s.v[2]) / 3.0;
        let kinetic: f64 = s.v.iter().map(|&v| 0.5 * self.mass * (v - mean).length_squared()).sum();
        kinetic
            + [(A, B), (A, C), (B, C)]
                .iter()
                .map(|&(p, q)| self.potential(s.overlap(p, q, self.scene.diameter)))
                .sum::<f64>()
    }

    /// E − L²/(2 m* d²) of the pair `p`, `q` [J]: its energy of relative motion plus U,
    /// less the centrifugal energy it would have at separation, s = d. Alone, the pair
    /// moves radially in V(s) = L²/(2 m* s²) + U(d − s) with L conserved (all forces are
    /// central, the dashpot included) and E only falling. V is convex in contact (V' =
    /// F_c − spring(δ) − L²/(m* s³) rises with s), so its largest value on the way out
    /// is at s = d, and a negative result means the pair can never separate. Without
    /// spin this is just E < 0; with spin E may be positive and the pair still bound.
    /// A pair not in contact is not bound: +∞.
    fn pair_binding_energy(&self, s: &State, p: u64, q: u64) -> f64 {
        let d = self.scene.diameter;
        if s.overlap(p, q, d) <= 0.0 {
            return f64::INFINITY;
        }
        let m_eff = 0.5 * self.mass;
        let r = s.x[q as usize] - s.x[p as usize];
        let w = s.v[q as usize] - s.v[p as usize];
        let l = r.cross(w);
        0.5 * m_eff * (w.length_squared() - l.length_squared() / (d * d)) + self.potential(s.overlap(p, q, d))
    }

    /// v_n,crit of one configuration: the lowest normal speed at which it breaks, to
    /// relative width `rel_tol`. Speeds are scanned up from the energy floor (where no
    /// breakup is possible) in steps of [`SCAN_RATIO`] to [`SPEED_CAP`], and the first
    /// step that breaks is refined by geometric bisection. Breakup is not monotonic in v
    /// for a few percent of configurations, so a bisection over the whole range would
    /// find an arbitrary boundary (or none, when the cap survives but a lower speed
    /// breaks); the scan finds the lowest one, missing only breaking windows narrower
    /// than a step.
    pub fn threshold(&self, config: &Configuration, rel_tol: f64) -> Result<Threshold, BreakageError> {
        if !(rel_tol > 0.0 && rel_tol < 1.0) {
            return Err(BreakageError::Invalid(format!(
                "tolerance {rel_tol} is invalid: give a relative bracket width in (0, 1)"
            )));
        }
        let mut result = Threshold { speed: None, trials: 0, undecided: 0 };
        let mut breaks = |v: f64| -> Result<bool, BreakageError> {
            let t = self.trial(config, v)?;
            result.trials += 1;
            result.undecided += u32::from(matches!(t.ending, Ending::TimeLimit | Ending::BoxLimit));
            Ok(t.broken())
        };
        // `lo` always survives (the floor by energy), `hi` is the first speed that breaks.
        let mut lo = self.energy_floor(config);
        let mut hi = loop {
            if lo >= SPEED_CAP {
                return Ok(result);
            }
            let v = (lo * SCAN_RATIO).min(SPEED_CAP);
            if breaks(v)? {
                break v;
            }
            lo = v;
        };
        while hi - lo > rel_tol * hi {
            let mid = (lo * hi).sqrt();
            if breaks(mid)? {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        result.speed = Some(0.5 * (lo + hi));
        Ok(result)
    }

    /// Thresholds of `samples` random configurations drawn from `seed`, in draw order.
    /// Configurations are drawn serially and run independently (in parallel), so the
    /// result does not depend on the thread count. `progress(done, samples)` is called
    /// as each configuration's threshold is found (from the worker threads, in any order).
    pub fn survey(
        &self,
        samples: usize,
        seed: u64,
        rel_tol: f64,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<Survey, BreakageError> {
        if samples == 0 {
            return Err(BreakageError::Invalid("samples = 0 is invalid: give at least 1 configuration".into()));
        }
        let mut rng = Rng::new(seed);
        let mut configurations = Vec::with_capacity(samples);
        let mut redrawn = 0;
        while configurations.len() < samples {
            match Configuration::random(&mut rng, self.separation()) {
                Some(c) => configurations.push(c),
                None => redrawn += 1,
            }
        }
        let done = std::sync::atomic::AtomicUsize::new(0);
        let thresholds = configurations
            .par_iter()
            .map(|c| {
                let t = self.threshold(c, rel_tol);
                progress(done.fetch_add(1, std::sync::atomic::Ordering::Relaxed) + 1, samples);
                t
            })
            .collect::<Result<Vec<_>, _>>()?;
        Ok(Survey::new(configurations, thresholds, redrawn))
    }
}

/// The random-configuration survey and its statistics of v_n,crit [m/s].
#[derive(Clone, Debug, PartialEq)]
pub struct Survey {
    pub configurations: Vec<Configuration>,
    pub thresholds: Vec<Threshold>,
    /// Draws rejected because B shielded A.
    pub redrawn: usize,
    /// Configurations that broke at no scanned speed up to [`SPEED_CAP`], left out of
    /// the statistics.
    pub excluded: usize,
    pub mean: f64,
    pub median: f64,
    /// Sample standard deviation (n − 1).
    pub std_dev: f64,
    pub p10: f64,
    pub p90: f64,
    /// Trials over the survey, and those counted unbroken undecided.
    pub trials: u64,
    pub undecided: u64,
}

impl Survey {
    fn new(configurations: Vec<Configuration>, thresholds: Vec<Threshold>, redrawn: usize) -> Self {
        let mut v: Vec<f64> = thresholds.iter().filter_map(|t| t.speed).collect();
        v.sort_by(f64::total_cmp);
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let std_dev =
            if n > 1 { (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt() } else { f64::NAN };
        Self {
            excluded: thresholds.len() - n,
            mean,
            median: percentile(&v, 0.5),
            std_dev,
            p10: percentile(&v, 0.1),
            p90: percentile(&v, 0.9),
            trials: thresholds.iter().map(|t| u64::from(t.trials)).sum(),
            undecided: thresholds.iter().map(|t| u64::from(t.undecided)).sum(),
            configurations,
            thresholds,
            redrawn,
        }
    }
}

/// The `q` quantile of ascending `v`, linear between order statistics; NaN if empty.
fn percentile(v: &[f64], q: f64) -> f64 {
    match v.len() {
        0 => f64::NAN,
        1 => v[0],
        n => {
            let x = q * (n - 1) as f64;
            let i = (x.floor() as usize).min(n - 2);
            v[i] + (x - i as f64) * (v[i + 1] - v[i])
        }
    }
}

/// What `riser threshold --breakage` reports.
#[derive(Clone, Debug, PartialEq)]
pub struct BreakageReport {
    pub overlap_eq: f64,
    pub collinear: Threshold,
    pub perpendicular: Threshold,
    pub survey: Survey,
}

/// Collinear and perpendicular thresholds and a survey of `samples` configurations;
/// `progress(done, samples + 2)` hears each threshold found, the two fixed ones first.
pub fn report(
    scene: &Scene,
    samples: usize,
    seed: u64,
    rel_tol: f64,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<BreakageReport, BreakageError> {
    let doublet = Doublet::new(scene)?;
    let total = samples + 2;
    let collinear = doublet.threshold(&Configuration::COLLINEAR, rel_tol)?;
    progress(1, total);
    let perpendicular = doublet.threshold(&Configuration::PERPENDICULAR, rel_tol)?;
    progress(2, total);
    Ok(BreakageReport {
        overlap_eq: doublet.equilibrium_overlap(),
        collinear,
        perpendicular,
        survey: doublet.survey(samples, seed, rel_tol, &|done, _| progress(done + 2, total))?,
    })
}

/// Unwrapped positions by id, followed step by step (each step moves a particle far
/// less than half the box, so the minimum image of the wrapped move is the true move).
struct Unwrapped {
    position: [DVec3; 3],
    wrapped: [DVec3; 3],
}

impl Unwrapped {
    fn new(p: &Particles) -> Self {
        let mut position = [DVec3::ZERO; 3];
        for slot in 0..3 {
            position[p.id[slot] as usize] = DVec3::new(p.x[slot], p.y[slot], p.z[slot]);
        }
        Self { position, wrapped: position }
    }

    fn update(&mut self, p: &Particles, bx: &PeriodicBox) {
        for slot in 0..3 {
            let id = p.id[slot] as usize;
            let now = DVec3::new(p.x[slot], p.y[slot], p.z[slot]);
            let step = (now - self.wrapped[id]).to_array();
            let moved = [0, 1, 2].map(|k| PeriodicBox::minimum_image(step[k], bx.length[k], bx.half[k]));
            self.position[id] += DVec3::from(moved);
            self.wrapped[id] = now;
        }
    }
}

/// The three particles by id: position, velocity, last applied force.
struct State {
    x: [DVec3; 3],
    v: [DVec3; 3],
    f: [DVec3; 3],
}

impl State {
    fn read(p: &Particles, track: &Unwrapped) -> Self {
        let mut s = Self { x: track.position, v: [DVec3::ZERO; 3], f: [DVec3::ZERO; 3] };
        for slot in 0..3 {
            let id = p.id[slot] as usize;
            s.v[id] = DVec3::new(p.vx[slot], p.vy[slot], p.vz[slot]);
            s.f[id] = DVec3::new(p.fx[slot], p.fy[slot], p.fz[slot]);
        }
        s
    }

    /// From (x_{n+1}, v_{n+1/2}, f_n) to the leapfrog's whole-step state (x_n, v_n).
    fn synchronised(&self, dt: f64, mass: f64) -> Self {
        let x = [0, 1, 2].map(|i| self.x[i] - self.v[i] * dt);
        let v = [0, 1, 2].map(|i| self.v[i] - 0.5 * dt * self.f[i] / mass);
        Self { x, v, f: self.f }
    }

    fn overlap(&self, p: u64, q: u64, d: f64) -> f64 {
        d - (self.x[q as usize] - self.x[p as usize]).length()
    }

    /// Whether `p` and `q` touch or are within one step's relative travel of touching,
    /// where the kernel may apply part of the contact jump (pair.rs).
    fn in_reach(&self, p: u64, q: u64, d: f64, dt: f64) -> bool {
        let w = self.v[q as usize] - self.v[p as usize];
        self.overlap(p, q, d) > -dt * w.length()
    }

    /// Every pair apart and staying apart on straight lines for the horizon, with a
    /// margin of one step's relative travel so that the kernel's share of a contact
    /// jump just before or after touching (pair.rs) cannot act either.
    fn all_free(&self, d: f64, dt: f64) -> bool {
        [(A, B), (A, C), (B, C)].iter().all(|&(p, q)| {
            let r = self.x[q as usize] - self.x[p as usize];
            let w = self.v[q as usize] - self.v[p as usize];
            time_to_reach(r, w, d + dt * w.length()) > FREE_FLIGHT_HORIZON
        })
    }

    /// Whether `r`, flying straight, stays beyond 1.5 d (plus one step's travel) from the
    /// centre of mass of the pair `p`, `q` for the horizon: a partner of a bound pair is
    /// within d/2 of that centre, so `r` cannot touch it.
    fn left_pair(&self, p: u64, q: u64, r: u64, d: f64, dt: f64) -> bool {
        let (p, q, r) = (p as usize, q as usize, r as usize);
        let g = 0.5 * (self.x[p] + self.x[q]);
        let vg = 0.5 * (self.v[p] + self.v[q]);
        let (rel, w) = (self.x[r] - g, self.v[r] - vg);
        time_to_reach(rel, w, 1.5 * d + dt * w.length()) > FREE_FLIGHT_HORIZON
    }

    fn largest_separation(&self) -> f64 {
        [(0, 1), (0, 2), (1, 2)].iter().map(|&(p, q)| (self.x[q] - self.x[p]).length()).fold(0.0, f64::max)
    }
}

/// First time at which a separation `r` moving at constant `w` is no longer than
/// `reach`: 0 if it already is, infinite if it never will be.
fn time_to_reach(r: DVec3, w: DVec3, reach: f64) -> f64 {
    let (rr, rw, ww) = (r.length_squared(), r.dot(w), w.length_squared());
    let excess = rr - reach * reach;
    if excess <= 0.0 {
        return 0.0;
    }
    // |r + w t|² = reach²: ww t² + 2 rw t + excess = 0, the smaller root when approaching.
    let discriminant = rw * rw - ww * excess;
    if rw >= 0.0 || discriminant < 0.0 {
        return f64::INFINITY;
    }
    // The stable form of the smaller root, excess / (-rw + √disc), avoids cancellation.
    excess / (-rw + discriminant.sqrt())
}
