//! Scene files: TOML -> validated [`Scene`] in SI units.
//!
//! Parsing is two-stage: serde reads the file into `raw` structs that reject unknown
//! keys, then [`Scene::from_raw`] checks every value and converts lengths given in
//! particle diameters ("30 d") to metres, once. Every error names the field, the value
//! and what would be valid.

use serde::Deserialize;
use std::fmt;
use std::path::Path;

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

/// A length as written in a scene: metres as a number, or a string "<x> d" (particle
/// diameters), "<x> m", "<x> mm" or "<x> um".
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, expecting = "a length: metres as a number, or a string such as \"30 d\", \"2 mm\", \"69 um\"")]
pub enum Length {
    Metres(f64),
    Text(String),
}

impl Length {
    fn to_metres(&self, field: &'static str, diameter: Option<f64>) -> Result<f64, SceneError> {
        let valid =
            "a length: metres as a number, or a string such as \"30 d\" (particle diameters), \"2 mm\", \"69 um\"";
        let value = match self {
            Self::Metres(v) => *v,
            Self::Text(text) => {
                let t = text.trim();
                let split = t.find(|c: char| c.is_ascii_alphabetic() && c != 'e' && c != 'E').unwrap_or(t.len());
                let (number, unit) = (t[..split].trim(), t[split..].trim());
                let x: f64 = number.parse().map_err(|_| invalid(field, format!("{text:?}"), valid))?;
                match unit {
                    "d" => match diameter {
                        Some(d) => x * d,
                        None => {
                            return Err(invalid(
                                field,
                                format!("{text:?}"),
                                "a length in metres (this field sets the diameter itself)",
                            ))
                        }
                    },
                    "m" => x,
                    "mm" => x * 1e-3,
                    "um" | "µm" => x * 1e-6,
                    _ => return Err(invalid(field, format!("{text:?}"), valid)),
                }
            }
        };
        Ok(value)
    }
}

impl fmt::Display for Length {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Metres(v) => write!(f, "{v}"),
            Self::Text(t) => write!(f, "{t:?}"),
        }
    }
}

/// The file as written, before validation.
pub mod raw {
    use super::Length;
    use serde::Deserialize;

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct SceneFile {
        pub format: u32,
        pub name: Option<String>,
        #[serde(default = "default_seed")]
        pub seed: u64,
        pub particles: Particles,
        #[serde(rename = "box")]
        pub domain: Domain,
        pub contact: Contact,
        pub cohesion: Option<Cohesion>,
        pub gravity: Option<Gravity>,
        pub gas: Option<Gas>,
        pub time: Time,
        #[serde(default)]
        pub neighbours: Neighbours,
        #[serde(default)]
        pub output: Output,
        #[serde(default)]
        pub checkpoint: Checkpoint,
        #[serde(default)]
        pub diagnostics: Diagnostics,
    }

    fn default_seed() -> u64 {
        1
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Particles {
        pub diameter: Length,
        pub density: f64,
        pub solid_fraction: Option<f64>,
        pub count: Option<u64>,
        pub granular_temperature: Option<f64>,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Domain {
        pub size: [Length; 3],
    }

    #[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
    #[serde(rename_all = "snake_case")]
    pub enum NormalModel {
        Hertz,
        Linear,
    }

    #[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
    #[serde(rename_all = "snake_case")]
    pub enum Damping {
        AntypovElliott,
        Mfix,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Contact {
        pub model: NormalModel,
        pub restitution: f64,
        pub youngs_modulus: Option<f64>,
        pub poisson_ratio: Option<f64>,
        pub damping: Option<Damping>,
        pub stiffness: Option<f64>,
        pub collision_time: Option<f64>,
    }

    #[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
    #[serde(rename_all = "snake_case")]
    pub enum CohesionModel {
        SquareForce,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Cohesion {
        pub model: CohesionModel,
        pub force: f64,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Gravity {
        pub acceleration: [f64; 3],
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Time {
        pub duration: f64,
        pub dt: Option<f64>,
        pub dt_fraction: Option<f64>,
        pub reference_speed: Option<f64>,
    }

    #[derive(Debug, Deserialize, Default)]
    #[serde(deny_unknown_fields)]
    pub struct Neighbours {
        pub skin: Option<Length>,
    }

    #[derive(Debug, Deserialize, Default)]
    #[serde(deny_unknown_fields)]
    pub struct Output {
        pub interval: Option<f64>,
        pub snapshot_interval: Option<f64>,
    }

    #[derive(Debug, Deserialize, Default)]
    #[serde(deny_unknown_fields)]
    pub struct Diagnostics {
        pub bond_time: Option<f64>,
        pub bin: Option<Length>,
        pub average_from: Option<f64>,
        pub v_a_crit: Option<f64>,
        pub v_b_crit: Option<f64>,
    }

    #[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
    #[serde(rename_all = "snake_case")]
    pub enum Drag {
        Hkl,
        WenYu,
        Stokes,
    }

    #[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
    #[serde(rename_all = "snake_case")]
    pub enum Coupling {
        ParticleInCell,
        LinearHat,
    }

    #[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
    #[serde(rename_all = "snake_case")]
    pub enum Projection {
        Split,
        Exact,
    }

    #[derive(Debug, Deserialize)]
    #[serde(deny_unknown_fields)]
    pub struct Gas {
        pub density: f64,
        pub viscosity: f64,
        pub superficial_velocity: Option<f64>,
        pub drag: Option<Drag>,
        pub coupling: Option<Coupling>,
        pub cell_size: Option<Length>,
        pub dt: Option<f64>,
        pub pressure_tolerance: Option<f64>,
        pub pressure_max_iterations: Option<u64>,
        pub projection: Option<Projection>,
    }

    #[derive(Debug, Deserialize, Default)]
    #[serde(deny_unknown_fields)]
    pub struct Checkpoint {
        pub every_steps: Option<u64>,
        pub every_seconds: Option<f64>,
        pub keep: Option<u64>,
    }
}

/// The normal contact law and its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum NormalLawSpec {
    /// Hertz spring, δ^{1/4} dashpot.
    Hertz { youngs_modulus: f64, poisson_ratio: f64, damping: riser_kernels::contact::DampingCalibration },
    /// Linear spring-dashpot with stiffness [N/m].
    Linear { stiffness: f64 },
}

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
    /// Particle diameter [m], density [kg/m³].
    pub diameter: f64,
    pub density: f64,
    pub particle_count: usize,
    /// Initial granular temperature per component [m²/s²], if any.
    pub granular_temperature: Option<f64>,
    /// Box edges [m] (x, y, z; y is vertical).
    pub box_size: [f64; 3],
    pub restitution: f64,
    pub normal_law: NormalLawSpec,
    /// Square-force cohesion F_c [N], if any.
    pub cohesion_force: Option<f64>,
    /// Uniform gravity [m/s²], if any.
    pub gravity: Option<[f64; 3]>,
    pub dt: f64,
    pub dt_rule: TimeStepRule,
    /// Simulated time to run [s].
    pub duration: f64,
    /// Verlet skin [m].
    pub skin: f64,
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

fn positive(field: &'static str, v: f64, what: &str) -> Result<f64, SceneError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(invalid(field, Number(v), format!("must be a positive, finite {what}")))
    }
}

impl Scene {
    /// Reads and validates a scene file.
    pub fn load(path: &Path) -> Result<Self, SceneError> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| SceneError::Io { path: path.display().to_string(), message: e.to_string() })?;
        let mut scene = Self::parse(&text)?;
        if scene.name.is_empty() {
            scene.name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        }
        Ok(scene)
    }

    /// Parses and validates scene text.
    pub fn parse(text: &str) -> Result<Self, SceneError> {
        let raw: raw::SceneFile = toml::from_str(text).map_err(|e| SceneError::Parse(e.to_string()))?;
        Self::from_raw(raw)
    }

    /// Validates a parsed file and converts it to SI.
    #[allow(clippy::too_many_lines)]
    pub fn from_raw(raw: raw::SceneFile) -> Result<Self, SceneError> {
        if raw.format != SCENE_FORMAT {
            return Err(invalid("format", raw.format, format!("this riser reads scene format {SCENE_FORMAT}")));
        }
        let p = &raw.particles;
        let diameter = p.diameter.to_metres("particles.diameter", None)?;
        let diameter = positive("particles.diameter", diameter, "length in metres")
            .map_err(|_| invalid("particles.diameter", &p.diameter, "must be a positive, finite length in metres"))?;
        let density = positive("particles.density", p.density, "density in kg/m^3")?;

        let mut box_size = [0.0; 3];
        for (a, length) in raw.domain.size.iter().enumerate() {
            let v = length.to_metres("box.size", Some(diameter))?;
            if !(v.is_finite() && v > diameter) {
                return Err(invalid(
                    "box.size",
                    length,
                    format!("each edge must be finite and longer than one particle diameter ({diameter:e} m); edge {} is not", ["x", "y", "z"][a]),
                ));
            }
            box_size[a] = v;
        }
        let volume = box_size.iter().product::<f64>();
        let particle_volume = std::f64::consts::PI / 6.0 * diameter.powi(3);
        let particle_count = match (p.solid_fraction, p.count) {
            (Some(phi), None) => {
                if !(phi.is_finite() && phi > 0.0 && phi < 0.6) {
                    return Err(invalid(
                        "particles.solid_fraction",
                        Number(phi),
                        "must be in (0, 0.6): random placement cannot pack denser",
                    ));
                }
                let count = (phi * volume / particle_volume).floor();
                if count < 1.0 {
                    return Err(invalid(
                        "particles.solid_fraction",
                        Number(phi),
                        format!("gives no particle in this box (one particle is solid fraction {:.3e}); use `count = 0` for an empty box", particle_volume / volume),
                    ));
                }
                count as usize
            }
            (None, Some(n)) => {
                let phi = n as f64 * particle_volume / volume;
                if phi >= 0.6 {
                    return Err(invalid(
                        "particles.count",
                        n,
                        format!("gives solid fraction {phi:.3}; it must stay below 0.6"),
                    ));
                }
                usize::try_from(n).map_err(|_| invalid("particles.count", n, "too many particles for this machine"))?
            }
            (Some(_), Some(_)) => {
                return Err(invalid(
                    "particles.count",
                    "(given with solid_fraction)",
                    "give either `count` or `solid_fraction`, not both",
                ))
            }
            (None, None) => {
                return Err(invalid(
                    "particles",
                    "(neither count nor solid_fraction)",
                    "give `count` or `solid_fraction`",
                ))
            }
        };
        if let Some(t) = p.granular_temperature {
            if !(t.is_finite() && t >= 0.0) {
                return Err(invalid(
                    "particles.granular_temperature",
                    Number(t),
                    "must be >= 0 (m^2/s^2 per component)",
                ));
            }
        }

        let c = &raw.contact;
        let restitution = c.restitution;
        if !(restitution > 0.0 && restitution <= 1.0) {
            return Err(invalid("contact.restitution", Number(restitution), "must be in (0, 1]"));
        }
        let mass = density * particle_volume;
        let normal_law = match c.model {
            raw::NormalModel::Hertz => {
                for (field, given) in [
                    ("contact.stiffness", c.stiffness.is_some()),
                    ("contact.collision_time", c.collision_time.is_some()),
                ] {
                    if given {
                        return Err(invalid(
                            field,
                            "(given)",
                            "is for model = \"linear\"; a Hertz spring is set by youngs_modulus and poisson_ratio",
                        ));
                    }
                }
                let youngs_modulus = c.youngs_modulus.ok_or_else(|| {
                    invalid("contact.youngs_modulus", "(missing)", "a Hertz contact needs a Young's modulus in Pa")
                })?;
                let youngs_modulus = positive("contact.youngs_modulus", youngs_modulus, "modulus in Pa")?;
                let poisson_ratio = c.poisson_ratio.unwrap_or(0.22);
                if !(poisson_ratio > -1.0 && poisson_ratio < 0.5) {
                    return Err(invalid("contact.poisson_ratio", Number(poisson_ratio), "must be in (-1, 0.5)"));
                }
                let damping = match c.damping.unwrap_or(raw::Damping::AntypovElliott) {
                    raw::Damping::AntypovElliott => riser_kernels::contact::DampingCalibration::AntypovElliott,
                    raw::Damping::Mfix => riser_kernels::contact::DampingCalibration::Mfix,
                };
                NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping }
            }
            raw::NormalModel::Linear => {
                for (field, given) in [
                    ("contact.youngs_modulus", c.youngs_modulus.is_some()),
                    ("contact.poisson_ratio", c.poisson_ratio.is_some()),
                    ("contact.damping", c.damping.is_some()),
                ] {
                    if given {
                        return Err(invalid(
                            field,
                            "(given)",
                            "is for model = \"hertz\"; a linear spring takes `stiffness` or `collision_time`",
                        ));
                    }
                }
                let stiffness = match (c.stiffness, c.collision_time) {
                    (Some(k), None) => positive("contact.stiffness", k, "stiffness in N/m")?,
                    (None, Some(t)) => {
                        let t = positive("contact.collision_time", t, "time in s")?;
                        riser_kernels::contact::LinearSpringDashpot::stiffness_for_collision_time(
                            t,
                            mass / 2.0,
                            restitution,
                        )
                    }
                    (given, _) => {
                        let value = if given.is_some() {
                            "(given with `collision_time`)"
                        } else {
                            "(missing, and so is `collision_time`)"
                        };
                        return Err(invalid(
                            "contact.stiffness",
                            value,
                            "give exactly one of `stiffness` [N/m] or `collision_time` [s]",
                        ));
                    }
                };
                NormalLawSpec::Linear { stiffness }
            }
        };

        let cohesion_force = match &raw.cohesion {
            None => None,
            Some(coh) => {
                let raw::CohesionModel::SquareForce = coh.model;
                if !(coh.force.is_finite() && coh.force >= 0.0) {
                    return Err(invalid("cohesion.force", Number(coh.force), "must be a finite force >= 0 N"));
                }
                Some(coh.force)
            }
        };
        let gravity = match &raw.gravity {
            None => None,
            Some(g) => {
                if g.acceleration.iter().any(|a| !a.is_finite()) {
                    return Err(invalid(
                        "gravity.acceleration",
                        format!("{:?}", g.acceleration),
                        "must be three finite numbers in m/s^2",
                    ));
                }
                Some(g.acceleration)
            }
        };

        let t = &raw.time;
        if !(t.duration.is_finite() && t.duration >= 0.0) {
            return Err(invalid("time.duration", Number(t.duration), "must be a finite time >= 0 s"));
        }
        let mut scene = Self {
            name: raw.name.clone().unwrap_or_default(),
            seed: raw.seed,
            diameter,
            density,
            particle_count,
            granular_temperature: p.granular_temperature,
            box_size,
            restitution,
            normal_law,
            cohesion_force,
            gravity,
            dt: 0.0,
            dt_rule: TimeStepRule::Absolute,
            duration: t.duration,
            skin: 0.0,
            output_interval: 0.0,
            snapshot_interval: None,
            diagnostics: DiagnosticsSpec {
                bond_time: DEFAULT_BOND_TIME,
                bin: DEFAULT_BIN_DIAMETERS * diameter,
                average_from: DEFAULT_AVERAGE_FROM,
                v_a_crit: None,
                v_b_crit: DEFAULT_V_B_CRIT,
            },
            checkpoint: CheckpointPolicy::default(),
            gas: None,
            pressure_max_iterations: DEFAULT_PRESSURE_MAX_ITERATIONS,
        };
        match (t.dt, t.dt_fraction) {
            (Some(dt), None) => {
                if t.reference_speed.is_some() {
                    return Err(invalid(
                        "time.reference_speed",
                        "(given with dt)",
                        "goes with `dt_fraction`, not with an absolute `dt`",
                    ));
                }
                scene.dt = positive("time.dt", dt, "time step in s")?;
            }
            (None, Some(fraction)) => {
                if !(fraction > 0.0 && fraction <= 1.0) {
                    return Err(invalid(
                        "time.dt_fraction",
                        Number(fraction),
                        "must be in (0, 1]: the fraction of the collision time per step",
                    ));
                }
                let reference_speed =
                    positive("time.reference_speed", t.reference_speed.unwrap_or(1.0), "speed in m/s")?;
                scene.dt_rule = TimeStepRule::CollisionFraction { fraction, reference_speed };
                scene.dt = fraction * scene.collision_time(reference_speed);
            }
            (given, _) => {
                let value =
                    if given.is_some() { "(given with `dt_fraction`)" } else { "(missing, and so is `dt_fraction`)" };
                return Err(invalid(
                    "time.dt",
                    value,
                    "give exactly one of `dt` [s] or `dt_fraction` (of the collision time at `reference_speed`)",
                ));
            }
        }

        let skin = match &raw.neighbours.skin {
            Some(s) => s.to_metres("neighbours.skin", Some(diameter))?,
            None => DEFAULT_SKIN_DIAMETERS * diameter,
        };
        if !(skin.is_finite() && skin > 0.0) {
            let written = raw.neighbours.skin.as_ref().map_or_else(String::new, ToString::to_string);
            return Err(invalid("neighbours.skin", format!("{written} (= {skin:e} m)"), "must be a positive length"));
        }
        scene.skin = skin;
        let cutoff = scene.neighbour_cutoff();
        if let Some(a) = box_size.iter().position(|&l| l < 2.0 * cutoff) {
            return Err(invalid(
                "box.size",
                &raw.domain.size[a],
                format!(
                    "each edge must be at least twice the neighbour cutoff (diameter + skin = {cutoff:.4e} m), i.e. >= {:.4e} m, for periodic minimum image; edge {} is not",
                    2.0 * cutoff,
                    ["x", "y", "z"][a]
                ),
            ));
        }
        let interval = raw.output.interval.unwrap_or(1e-3_f64.min(scene.duration.max(scene.dt) / 10.0));
        scene.output_interval = positive("output.interval", interval, "time in s")?;
        if let Some(t) = raw.output.snapshot_interval {
            scene.snapshot_interval = Some(positive("output.snapshot_interval", t, "time in s")?);
        }
        let d = &raw.diagnostics;
        let spec = &mut scene.diagnostics;
        if let Some(t) = d.bond_time {
            spec.bond_time = positive("diagnostics.bond_time", t, "contact duration in s")?;
        }
        if let Some(bin) = &d.bin {
            let side = bin.to_metres("diagnostics.bin", Some(diameter))?;
            spec.bin = positive("diagnostics.bin", side, "length")
                .map_err(|_| invalid("diagnostics.bin", bin, "must be a positive length, e.g. \"10 d\""))?;
        }
        if let Some(t) = d.average_from {
            if !(t.is_finite() && t >= 0.0) {
                return Err(invalid("diagnostics.average_from", Number(t), "must be a finite time >= 0 s"));
            }
            spec.average_from = t;
        }
        if let Some(v) = d.v_a_crit {
            spec.v_a_crit = Some(positive("diagnostics.v_a_crit", v, "speed in m/s")?);
        }
        if let Some(v) = d.v_b_crit {
            spec.v_b_crit = positive("diagnostics.v_b_crit", v, "speed in m/s")?;
        }
        let c = &raw.checkpoint;
        let mut policy = CheckpointPolicy::default();
        if c.every_steps.is_some() || c.every_seconds.is_some() {
            policy.every_steps = c.every_steps;
            policy.every_seconds = c.every_seconds;
        }
        if policy.every_steps == Some(0) {
            return Err(invalid("checkpoint.every_steps", 0, "must be at least 1"));
        }
        if let Some(t) = policy.every_seconds {
            positive("checkpoint.every_seconds", t, "wall time in s")?;
        }
        if let Some(k) = c.keep {
            if k == 0 {
                return Err(invalid(
                    "checkpoint.keep",
                    0,
                    "must be at least 1: the newest valid checkpoint is never deleted",
                ));
            }
            policy.keep = usize::try_from(k).unwrap_or(usize::MAX);
        }
        scene.checkpoint = policy;
        if let Some(g) = &raw.gas {
            scene.gas = Some(gas_spec(g, &scene)?);
            if let Some(cap) = g.pressure_max_iterations {
                if cap == 0 {
                    return Err(invalid(
                        "gas.pressure_max_iterations",
                        0,
                        format!("must be at least 1 (default {DEFAULT_PRESSURE_MAX_ITERATIONS})"),
                    ));
                }
                scene.pressure_max_iterations = usize::try_from(cap).unwrap_or(usize::MAX);
            }
        }
        Ok(scene)
    }

    /// Particle mass [kg].
    #[must_use]
    pub fn particle_mass(&self) -> f64 {
        self.density * std::f64::consts::PI / 6.0 * self.diameter.powi(3)
    }

    /// Solid fraction of the box.
    #[must_use]
    pub fn solid_fraction(&self) -> f64 {
        self.particle_count as f64 * std::f64::consts::PI / 6.0 * self.diameter.powi(3)
            / self.box_size.iter().product::<f64>()
    }

    /// Neighbour cutoff: the contact law's reach (the diameter; square-force cohesion
    /// acts only in contact) plus the skin.
    #[must_use]
    pub fn neighbour_cutoff(&self) -> f64 {
        self.diameter + self.skin
    }

    /// Elastic collision time of two scene particles at impact speed `speed` [s].
    #[must_use]
    pub fn collision_time(&self, speed: f64) -> f64 {
        use riser_kernels::contact::NormalLaw;
        let (r_eff, m_eff) = (self.diameter / 4.0, self.particle_mass() / 2.0);
        match self.normal_law {
            NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, .. } => {
                riser_kernels::contact::Hertz::same_material(youngs_modulus, poisson_ratio, 0.0)
                    .elastic_collision_time(speed, r_eff, m_eff)
            }
            NormalLawSpec::Linear { stiffness } => {
                riser_kernels::contact::LinearSpringDashpot { stiffness, damping_ratio: 0.0 }
                    .elastic_collision_time(speed, r_eff, m_eff)
            }
        }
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
            "time.dt = {:e} s resolves a 1 m/s collision ({t:.3e} s) in {steps:.1} steps, fewer than \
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
    /// Stokes settling slip ρ_p |g| d² / (18 μ_g) [m/s] (0 without gravity).
    pub slip: f64,
    /// Advection: CFL 0.3 at `speed` [s] (infinite when `speed` is 0).
    pub advection: f64,
    /// Explicit viscous stress at the densest gas fraction the run allows,
    /// ε_min ρ_g Δ² / (6 μ_g) with ε_min = [`crate::gas::MIN_GAS_FRACTION`] [s].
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
        let slip = scene.density * g * scene.diameter.powi(2) / (18.0 * gas.viscosity);
        let speed = gas.superficial_velocity.unwrap_or(0.0).abs() / (1.0 - scene.solid_fraction()) + slip;
        let limit = |length: f64, speed: f64| if speed > 0.0 { length / speed } else { f64::INFINITY };
        Self {
            speed,
            slip,
            advection: limit(FLUID_CFL * h, speed),
            viscous: crate::gas::MIN_GAS_FRACTION * gas.density * h * h / (6.0 * gas.viscosity),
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

fn gas_spec(g: &raw::Gas, scene: &Scene) -> Result<GasSpec, SceneError> {
    let density = positive("gas.density", g.density, "density in kg/m^3")?;
    let viscosity = positive("gas.viscosity", g.viscosity, "viscosity in Pa s")?;
    let superficial_velocity = match g.superficial_velocity {
        Some(u) if !u.is_finite() => {
            return Err(invalid("gas.superficial_velocity", Number(u), "must be finite (m/s)"))
        }
        other => other,
    };
    let cell_size = match &g.cell_size {
        Some(l) => l.to_metres("gas.cell_size", Some(scene.diameter))?,
        None => 2.0 * scene.diameter,
    };
    let cell_size = positive("gas.cell_size", cell_size, "length")?;
    if cell_size < scene.diameter {
        return Err(invalid(
            "gas.cell_size",
            Number(cell_size),
            format!("must be at least one particle diameter ({:e} m)", scene.diameter),
        ));
    }
    for (a, &l) in scene.box_size.iter().enumerate() {
        let cells = l / cell_size;
        if (cells - cells.round()).abs() > 1e-6 * cells || cells.round() < 1.0 {
            return Err(invalid(
                "gas.cell_size",
                Number(cell_size),
                format!(
                    "box edge {} ({l:e} m) must be a whole number of cells; it is {cells:.4} cells",
                    ["x", "y", "z"][a]
                ),
            ));
        }
    }
    let dt = positive("gas.dt", g.dt.unwrap_or(DEFAULT_FLUID_DT), "fluid time step in s")?;
    if dt < scene.dt {
        return Err(invalid("gas.dt", Number(dt), format!("must be at least the DEM step time.dt = {:e} s", scene.dt)));
    }
    let pressure_tolerance = g.pressure_tolerance.unwrap_or(1e-10);
    if !(pressure_tolerance > 0.0 && pressure_tolerance < 1.0) {
        return Err(invalid(
            "gas.pressure_tolerance",
            Number(pressure_tolerance),
            "must be in (0, 1): a relative residual",
        ));
    }
    use riser_kernels::{coupling::Scheme, drag::DragLaw};
    let spec = GasSpec {
        density,
        viscosity,
        superficial_velocity,
        drag: match g.drag.unwrap_or(raw::Drag::Hkl) {
            raw::Drag::Hkl => DragLaw::Hkl,
            raw::Drag::WenYu => DragLaw::WenYu,
            raw::Drag::Stokes => DragLaw::Stokes,
        },
        coupling: match g.coupling.unwrap_or(raw::Coupling::ParticleInCell) {
            raw::Coupling::ParticleInCell => Scheme::ParticleInCell,
            raw::Coupling::LinearHat => Scheme::LinearHat,
        },
        cell_size,
        dt,
        pressure_tolerance,
        projection: match g.projection.unwrap_or(raw::Projection::Split) {
            raw::Projection::Split => riser_kernels::gas::flow::Projection::Split,
            raw::Projection::Exact => riser_kernels::gas::flow::Projection::Exact,
        },
    };
    // A fluid step beyond a stability limit is refused here, at load, rather than run:
    // the explicit advection and viscous terms blow up past theirs, and past the
    // displacement limit the coupling lags the particles by more than the estimates hold.
    let limits = FluidLimits::new(scene, &spec);
    let (binding, limit) = limits.smallest();
    if dt > limit {
        return Err(invalid(
            "gas.dt",
            Number(dt),
            format!(
                "exceeds the fluid step's {binding} limit {limit:.3e} s, so it is refused (limits: advection {:.3e} s \
                 at CFL {FLUID_CFL} and |u| = {:.3} m/s, viscous {:.3e} s at eps_g = {}, particle displacement {:.3e} s \
                 at the Stokes slip {:.3} m/s): use gas.dt <= {limit:.3e} s (physics.md 7.4 recommends 1e-5 to 2e-5 s \
                 for the paper's case)",
                limits.advection,
                limits.speed,
                limits.viscous,
                crate::gas::MIN_GAS_FRACTION,
                limits.displacement,
                limits.slip
            ),
        ));
    }
    Ok(spec)
}

impl Scene {
    /// The settings that decide the trajectory, as (field, exact value) pairs. Output
    /// settings (name, duration, intervals, checkpoint policy) and the skin are left
    /// out: the trajectory does not depend on them (the skin only changes when the
    /// neighbour list is rebuilt, which `tests/determinism.rs` shows changes nothing).
    #[must_use]
    pub fn physics_fields(&self) -> Vec<(&'static str, String)> {
        let law = match self.normal_law {
            NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } => {
                format!("hertz E={youngs_modulus:?} nu={poisson_ratio:?} damping={damping:?}")
            }
            NormalLawSpec::Linear { stiffness } => format!("linear k={stiffness:?}"),
        };
        vec![
            ("seed", self.seed.to_string()),
            ("particles.diameter", format!("{:?}", self.diameter)),
            ("particles.density", format!("{:?}", self.density)),
            ("particles.count", self.particle_count.to_string()),
            ("particles.granular_temperature", format!("{:?}", self.granular_temperature)),
            ("box.size", format!("{:?}", self.box_size)),
            ("contact.restitution", format!("{:?}", self.restitution)),
            ("contact", law),
            ("cohesion.force", format!("{:?}", self.cohesion_force)),
            ("gravity.acceleration", format!("{:?}", self.gravity)),
            ("time.dt", format!("{:?}", self.dt)),
            ("gas", format!("{:?}", self.gas)),
        ]
    }

    /// xxh3 hash of [`Scene::physics_fields`]: what a checkpoint is tied to.
    #[must_use]
    pub fn physics_hash(&self) -> u64 {
        let mut text = String::new();
        for (field, value) in self.physics_fields() {
            text.push_str(field);
            text.push('=');
            text.push_str(&value);
            text.push('\n');
        }
        xxhash_rust::xxh3::xxh3_64(text.as_bytes())
    }

    /// The physics fields in which `other` differs from `self`: (field, self's value,
    /// other's value).
    #[must_use]
    pub fn physics_differences(&self, other: &Self) -> Vec<(&'static str, String, String)> {
        self.physics_fields()
            .into_iter()
            .zip(other.physics_fields())
            .filter(|(a, b)| a.1 != b.1)
            .map(|(a, b)| (a.0, a.1, b.1))
            .collect()
    }
}

/// Fewest DEM steps a 1 m/s collision may take before `check` and `run` refuse the scene.
pub const MIN_STEPS_PER_COLLISION: f64 = 10.0;
