//! Scene files: TOML -> validated [`Scene`] in SI units.
//!
//! Parsing is two-stage: serde reads the file into [`raw`] structs that reject unknown
//! keys, then `validate` checks every value, one function per section, and converts
//! lengths given in particle diameters ("30 d") to metres, once. Every error names the
//! field, the value and what would be valid. `physics` gives the scene's physics as
//! text and its hash, which checkpoints are tied to.

mod particle_file;
mod physics;
pub mod raw;
mod sizes;
mod validate;

pub use sizes::{ParticleSizes, MAX_SIZE_RATIO};

pub use raw::Length;

use std::fmt;
use std::path::Path;

/// g [m/s²] of the Bond number when a scene has no gravity (physics.md's 9.8).
pub const STANDARD_GRAVITY: f64 = 9.8;

/// The scene format this riser reads.
pub const SCENE_FORMAT: u32 = 1;

/// A scene that failed to load: which field, what it held, what would be valid.
#[derive(Clone, Debug, PartialEq)]
pub enum SceneError {
    /// The file could not be read.
    Io { path: String, message: String },
    /// TOML syntax, an unknown key, or a value of the wrong type (toml's own message,
    /// which names the key and its line).
    Parse(String),
    /// A value outside its valid range.
    Invalid { field: &'static str, value: String, valid: String },
}

impl fmt::Display for SceneError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, message } => write!(f, "cannot read scene {path}: {message}"),
            Self::Parse(message) => write!(f, "scene is not valid: {}", message.trim_end()),
            Self::Invalid { field, value, valid } => write!(f, "scene field `{field}` = {value} is invalid: {valid}"),
        }
    }
}

impl std::error::Error for SceneError {}

fn invalid(field: &'static str, value: impl fmt::Display, valid: impl Into<String>) -> SceneError {
    SceneError::Invalid { field, value: value.to_string(), valid: valid.into() }
}

/// A number as a user would write it: shortest round-trip form, exponent when small.
struct Number(f64);

impl fmt::Display for Number {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{:?}", self.0)
    }
}

pub use riser_kernels::contact::{CohesionSpec, Friction, NormalLawSpec};

/// How the DEM step was set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum TimeStepRule {
    /// Given in seconds.
    Absolute,
    /// dt = fraction × elastic collision time at `reference_speed` [m/s].
    CollisionFraction { fraction: f64, reference_speed: f64 },
}

/// A validated scene, SI units throughout.
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    pub name: String,
    pub seed: u64,
    /// Particle diameter [m], density [kg/m³]. With `sizes`, `diameter` is the reference
    /// size: the unit of lengths given in diameters ("30 d") and of the Bond number.
    pub diameter: f64,
    pub density: f64,
    pub particle_count: usize,
    /// Initial particles from `particles.from` (else random placement from the seed).
    pub initial: Option<InitialParticles>,
    /// Each particle's diameter, when they are not all `diameter` (`particles.sizes`, or
    /// a file of several sizes).
    pub sizes: Option<ParticleSizes>,
    /// Initial granular temperature per component [m²/s²], if any.
    pub granular_temperature: Option<f64>,
    /// Box edges [m] (x, y, z; y is vertical).
    pub box_size: [f64; 3],
    pub restitution: f64,
    pub normal_law: NormalLawSpec,
    /// Cohesion, if any: the square force F_c, or van der Waals.
    pub cohesion: Option<CohesionSpec>,
    /// The tangential law: `Friction::None` for the paper's frictionless grains.
    pub friction: Friction,
    /// Axes closed by rigid walls at 0 and L (`[walls]`); the others are periodic.
    pub walled: [bool; 3],
    /// Fixed grains lining the walled planes (`[walls.grains]`), if any.
    pub lining: Option<riser_kernels::wall::GrainLayer>,
    /// Uniform gravity [m/s²], if any.
    pub gravity: Option<[f64; 3]>,
    pub dt: f64,
    pub dt_rule: TimeStepRule,
    /// Simulated time to run [s].
    pub duration: f64,
    /// Verlet skin [m].
    pub skin: f64,
    /// Multi-rate DEM: particles out of every other's reach over an interval fly free in
    /// closed form (default: on with gas; off without, where it makes a step an interval).
    pub multirate: bool,
    /// Time between time-series rows, i.e. diagnostic samples [s].
    pub output_interval: f64,
    /// Time between VTK snapshots [s], if any.
    pub snapshot_interval: Option<f64>,
    /// How the paper's diagnostics are taken (not physics: may change on resume).
    pub diagnostics: DiagnosticsSpec,
    /// When checkpoints are written and how many are kept.
    pub checkpoint: CheckpointPolicy,
    /// The gas phase, if any.
    pub gas: Option<GasSpec>,
    /// Iteration cap of each pressure solve (`gas.pressure_max_iterations`). A solver
    /// setting, not physics: a solve that converges gives the same bits under any cap, so
    /// a run may be resumed with another; a solve that hits it stops the run.
    pub pressure_max_iterations: usize,
}

/// Default [`Scene::pressure_max_iterations`]: the FFT-preconditioned solves of the
/// paper's case take tens of iterations; dense clusters take about ten times more
/// (physics.md §7.3), which this leaves room for.
pub const DEFAULT_PRESSURE_MAX_ITERATIONS: usize = 1000;

/// The gas phase of a scene.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasSpec {
    /// ρ_g [kg/m³].
    pub density: f64,
    /// μ_g [Pa s].
    pub viscosity: f64,
    /// Superficial velocity ⟨ε_g v⟩ held in +y [m/s]; `None` holds G = 0 instead.
    pub superficial_velocity: Option<f64>,
    pub drag: riser_kernels::drag::DragLaw,
    pub coupling: riser_kernels::coupling::Scheme,
    /// Cubic cell width Δ [m].
    pub cell_size: f64,
    /// Fluid step [s]. Scene loading refuses one above the smallest [`FluidLimits`]
    /// (advection, viscous, particle displacement) rather than run it.
    pub dt: f64,
    /// Relative residual of the pressure solves (exact projection).
    pub pressure_tolerance: f64,
    /// The pressure projection (riser_kernels::gas::flow's docs): `split` (the default,
    /// one FFT solve per fluid step) or `exact` (physics.md §7.2's consistent coefficient).
    pub projection: riser_kernels::gas::flow::Projection,
}

impl GasSpec {
    /// Cells along each axis.
    #[must_use]
    pub fn cells(&self, box_size: [f64; 3]) -> [usize; 3] {
        box_size.map(|l| (l / self.cell_size).round() as usize)
    }
}

/// Settings of the diagnostics (physics.md §10); the defaults are the paper's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DiagnosticsSpec {
    /// A contact older than this is a bond, t_c,crit [s].
    pub bond_time: f64,
    /// Side of the cubic bins of the heterogeneity index [m].
    pub bin: f64,
    /// Start of the steady window over which `analyze` averages and impacts are pooled [s].
    pub average_from: f64,
    /// Agglomeration speed for ψ_a [m/s]; `None`: the formula of physics.md §8.1.
    pub v_a_crit: Option<f64>,
    /// Breakage speed for ψ_b [m/s].
    pub v_b_crit: f64,
}

/// Default bond time t_c,crit = 59 µs (physics.md §10.2).
pub const DEFAULT_BOND_TIME: f64 = 59e-6;
/// Default heterogeneity bin side, 10 d (physics.md §10.1).
pub const DEFAULT_BIN_DIAMETERS: f64 = 10.0;
/// Default start of the steady window, 1 s (the paper averages over 1–4 s).
pub const DEFAULT_AVERAGE_FROM: f64 = 1.0;
/// Default breakage speed, the paper's 8.0 cm/s (physics.md §8.2).
pub const DEFAULT_V_B_CRIT: f64 = 0.08;

/// When a run writes checkpoints (always also at its end and on SIGINT/SIGTERM).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CheckpointPolicy {
    /// Every this many steps, if set.
    pub every_steps: Option<u64>,
    /// Every this many seconds of wall time, if set.
    pub every_seconds: Option<f64>,
    /// Newest checkpoints kept on disk (at least 1).
    pub keep: usize,
}

impl Default for CheckpointPolicy {
    /// Every 10 minutes of wall time, keeping 3: a lost hour of a days-long run costs
    /// at most 10 minutes, and a corrupt newest file leaves two to fall back to.
    fn default() -> Self {
        Self { every_steps: None, every_seconds: Some(600.0), keep: 3 }
    }
}

/// Default skin, in particle diameters: at solid fraction 0.01 and speeds of a few cm/s
/// this rebuilds every few hundred steps while adding few candidate pairs.
pub const DEFAULT_SKIN_DIAMETERS: f64 = 0.5;

/// Initial particles read from `particles.from` ([`particle_file`]), in id order.
#[derive(Clone, Debug, PartialEq)]
pub struct InitialParticles {
    /// The path as the scene gives it.
    pub given: String,
    /// Where it was read: relative to the scene file's folder (or the working folder
    /// for scene text).
    pub path: std::path::PathBuf,
    /// xxh3 of the file's bytes, part of the physics hash.
    pub digest: u64,
    /// Positions [m] in [0, L) and velocities [m/s], by riser id.
    pub position: std::sync::Arc<Vec<[f64; 3]>>,
    pub velocity: std::sync::Arc<Vec<[f64; 3]>>,
}

pub use particle_file::MAX_OVERLAP as MAX_IMPORT_OVERLAP;

impl Scene {
    /// Reads and validates a scene file; `particles.from` is read relative to its folder.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::Io { path: path.display().to_string(), message: e.to_string() })?;
        let mut scene = Self::parse_in(&text, path.parent())?;
        if scene.name.is_empty() {
            scene.name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        }
        Ok(scene)
    }

    /// Parses and validates scene text (`particles.from` relative to the working folder).
    pub fn parse(text: &str) -> Result<Self, SceneError> {
        Self::parse_in(text, None)
    }

    /// Parses and validates scene text whose `particles.from` is relative to `folder`.
    pub fn parse_in(text: &str, folder: Option<&Path>) -> Result<Self, SceneError> {
        let raw: raw::SceneFile = toml::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))?;
        validate::scene(raw, folder)
    }

    /// The square-force F_c [N], when that is the scene's cohesion: what the results
    /// that hold for that law alone use (the capture-speed formula, the paper's Eq. 1).
    #[must_use]
    pub fn square_force(&self) -> Option<f64> {
        self.cohesion.and_then(|c| c.square_force())
    }

    /// Granular Bond number Bo = F_c / (m g) (`None` without cohesion; F_c the pull in
    /// contact of two grains of the reference size), with g the
    /// scene's gravity, or [`STANDARD_GRAVITY`] when it has none (a DEM-only cooling
    /// scene has the paper's Bo of its material). `check` and `analyze` both print this.
    #[must_use]
    pub fn bond_number(&self) -> Option<f64> {
        let g = self.gravity.map_or(0.0, |g| g.iter().map(|c| c * c).sum::<f64>().sqrt());
        let g = if g > 0.0 { g } else { STANDARD_GRAVITY };
        self.cohesion.map(|c| c.peak_force(self.diameter / 4.0) / (self.particle_mass() * g))
    }

    /// Particle mass [kg] (of the reference diameter, with `sizes`).
    #[must_use]
    pub fn particle_mass(&self) -> f64 {
        self.mass_of(self.diameter)
    }

    /// Mass of a particle of `diameter` [kg].
    #[must_use]
    pub fn mass_of(&self, diameter: f64) -> f64 {
        self.density * std::f64::consts::PI / 6.0 * diameter.powi(3)
    }

    /// The smallest and the largest particle diameter [m].
    #[must_use]
    pub fn diameter_range(&self) -> (f64, f64) {
        self.sizes.as_ref().map_or((self.diameter, self.diameter), |s| (s.smallest, s.largest))
    }

    /// Solid fraction of the box.
    #[must_use]
    pub fn solid_fraction(&self) -> f64 {
        let solid = match &self.sizes {
            Some(sizes) => sizes.solid_volume(),
            None => self.particle_count as f64 * std::f64::consts::PI / 6.0 * self.diameter.powi(3),
        };
        solid / self.box_size.iter().product::<f64>()
    }

    /// Neighbour cutoff: the contact law's reach for the largest pair (the diameter;
    /// square-force cohesion acts only in contact) plus the skin.
    #[must_use]
    pub fn neighbour_cutoff(&self) -> f64 {
        self.diameter_range().1 + self.skin
    }

    /// Elastic collision time at impact speed `speed` [s] of two scene particles of the
    /// smallest size: the shortest collision of the scene (both laws' collisions shorten
    /// with the size, Hertz's as d, a linear spring's as d^{3/2}).
    #[must_use]
    pub fn collision_time(&self, speed: f64) -> f64 {
        let (radius_eff, mass_eff) = self.smallest_pair();
        self.normal_law.elastic_collision_time(speed, radius_eff, mass_eff)
    }

    /// Effective radius and mass of a pair of the smallest particles.
    fn smallest_pair(&self) -> (f64, f64) {
        let d = self.diameter_range().0;
        (d / 4.0, self.mass_of(d) / 2.0)
    }

    /// The stiffness of a linear spring-dashpot whose collision of two of the smallest
    /// particles (damped for `restitution`; 1 for the elastic time) lasts as long as this
    /// scene's law's elastic collision at `speed` [N/m].
    #[must_use]
    pub fn linear_stiffness_matching(&self, speed: f64, restitution: f64) -> f64 {
        let t = self.collision_time(speed);
        riser_kernels::contact::LinearSpringDashpot::stiffness_for_collision_time(
            t,
            self.smallest_pair().1,
            restitution,
        )
    }

    /// Steps per collision at 1 m/s; below 10 the run is refused without `--force`.
    #[must_use]
    pub fn steps_per_fast_collision(&self) -> f64 {
        self.collision_time(1.0) / self.dt
    }

    /// The check `riser check` and `riser run` make before running (skipped by
    /// `--force`): a time step that resolves a 1 m/s collision in fewer than
    /// [`MIN_STEPS_PER_COLLISION`] steps is refused, with the fix. `--force` skips only
    /// this; the runtime health checks still stop a run at the first contact the step
    /// cannot resolve.
    pub fn check_time_step(&self) -> Result<(), String> {
        let steps = self.steps_per_fast_collision();
        if steps >= MIN_STEPS_PER_COLLISION {
            return Ok(());
        }
        let t = self.collision_time(1.0);
        Err(format!(
            "scene field `time.dt` is too coarse: time.dt = {:e} s resolves a 1 m/s collision ({t:.3e} s) in {steps:.1} steps, fewer than \
             {MIN_STEPS_PER_COLLISION}: lower time.dt to <= {:.3e} s, or use time.dt_fraction <= {} (50 steps per \
             collision at time.reference_speed), or pass --force to run anyway (the run still stops at the first \
             contact its step cannot resolve)",
            self.dt,
            t / MIN_STEPS_PER_COLLISION,
            1.0 / 50.0
        ))
    }
}

/// The fluid step's stability limits (physics.md §7.4), as `riser check` prints them and
/// as scene loading enforces them on `gas.dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FluidLimits {
    /// Gas speed the advection limit assumes: the interstitial |U|/ε̄_g plus the Stokes
    /// settling slip under the scene's gravity [m/s].
    pub speed: f64,
    /// Stokes settling slip ρ_p |g| d² / (18 μ_g) [m/s] of the largest particles (0
    /// without gravity).
    pub slip: f64,
    /// Advection: CFL 0.3 at `speed` [s] (infinite when `speed` is 0).
    pub advection: f64,
    /// Explicit viscous stress at the densest gas fraction the run allows,
    /// ε_min ρ_g Δ² / (6 μ_g) with ε_min = [`riser_kernels::coupling::MIN_GAS_FRACTION`] [s].
    pub viscous: f64,
    /// Particles move less than 0.2 Δ per fluid step at `slip` [s] (infinite without gravity).
    pub displacement: f64,
}

/// CFL number the advection limit allows.
pub const FLUID_CFL: f64 = 0.3;

impl FluidLimits {
    /// The limits of `gas` in `scene`.
    #[must_use]
    pub fn new(scene: &Scene, gas: &GasSpec) -> Self {
        let h = gas.cell_size;
        let g = scene.gravity.map_or(0.0, |g| (g[0] * g[0] + g[1] * g[1] + g[2] * g[2]).sqrt());
        // The largest particles settle fastest.
        let slip = scene.density * g * scene.diameter_range().1.powi(2) / (18.0 * gas.viscosity);
        let speed = gas.superficial_velocity.unwrap_or(0.0).abs() / (1.0 - scene.solid_fraction()) + slip;
        let limit = |length: f64, speed: f64| if speed > 0.0 { length / speed } else { f64::INFINITY };
        Self {
            speed,
            slip,
            advection: limit(FLUID_CFL * h, speed),
            viscous: riser_kernels::coupling::MIN_GAS_FRACTION * gas.density * h * h / (6.0 * gas.viscosity),
            displacement: limit(0.2 * h, slip),
        }
    }

    /// The binding limit: (name, seconds).
    #[must_use]
    pub fn smallest(&self) -> (&'static str, f64) {
        [("advection", self.advection), ("viscous", self.viscous), ("particle displacement", self.displacement)]
            .into_iter()
            .fold(("viscous", f64::INFINITY), |a, b| if b.1 < a.1 { b } else { a })
    }
}

/// Default fluid step: physics.md §7.4 recommends 1-2e-5 s for the paper's case.
pub const DEFAULT_FLUID_DT: f64 = 1e-5;

/// Fewest DEM steps a 1 m/s collision may take before `check` and `run` refuse the scene.
pub const MIN_STEPS_PER_COLLISION: f64 = 10.0;
