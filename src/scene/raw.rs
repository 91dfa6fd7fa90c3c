//! The scene file as written, before validation: serde structs that reject unknown
//! keys, and lengths as a user writes them.

use super::{invalid, SceneError};
use serde::Deserialize;
use std::fmt;

/// A length as written in a scene: metres as a number, or a string "<x> d" (particle
/// diameters), "<x> m", "<x> mm", "<x> um" (or "<x> µm") or "<x> nm".
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged, expecting = "a length: metres as a number, or a string such as \"30 d\", \"2 mm\", \"69 um\"")]
pub enum Length {
    Metres(f64),
    Text(String),
}

impl Length {
    pub(super) fn to_metres(&self, field: &'static str, diameter: Option<f64>) -> Result<f64, SceneError> {
        let valid =
            "a length: metres as a number, or a string such as \"30 d\" (particle diameters), \"2 mm\", \"69 um\", \"0.4 nm\"";
        let value = match self {
            Self::Metres(v) => *v,
            Self::Text(text) => {
                let t = text.trim();
                // The number ends at the first character a float cannot hold ('µ' is not ASCII).
                let split = t
                    .find(|c: char| !(c.is_ascii_digit() || "+-.eE".contains(c) || c.is_whitespace()))
                    .unwrap_or(t.len());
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
                    "nm" => x * 1e-9,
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
    pub friction: Option<Friction>,
    pub walls: Option<Walls>,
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

/// `[walls]`: rigid planes closing the box at 0 and L of each named axis.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Walls {
    /// Axes, of "x", "y", "z", each at most once.
    pub axes: Vec<String>,
    pub grains: Option<WallGrains>,
}

/// `[walls.grains]`: a layer of fixed grains centred on each walled plane.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallGrains {
    /// "square" or "hexagonal".
    pub lattice: String,
    /// Centre spacing (a hexagonal lattice's rows are √3/2 of it apart).
    pub spacing: Length,
    pub diameter: Length,
}

fn default_seed() -> u64 {
    1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Particles {
    pub diameter: Length,
    pub density: f64,
    /// A LAMMPS data file or CSV of initial particles (instead of random placement).
    pub from: Option<String>,
    pub solid_fraction: Option<f64>,
    pub count: Option<u64>,
    pub granular_temperature: Option<f64>,
    /// A size distribution (else every particle has `diameter`).
    pub sizes: Option<Sizes>,
}

/// `[particles.sizes]`: discrete sizes with fractions, or a log-normal by number.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sizes {
    pub diameters: Option<Vec<Length>>,
    pub fractions: Option<Vec<f64>>,
    pub by: Option<FractionBasis>,
    pub median: Option<Length>,
    pub sigma: Option<f64>,
    pub min: Option<Length>,
    pub max: Option<Length>,
}

/// What the fractions of discrete sizes count.
#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FractionBasis {
    Number,
    Volume,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Domain {
    /// Three edges; a list of another length is refused by name in validation, not cut.
    pub size: Vec<Length>,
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
    VanDerWaals,
    Jkr,
}

/// `[cohesion]`: `force` for the square force; `hamaker_constant`, `inner_cutoff`,
/// `outer_cutoff` and `asperities` for van der Waals; `surface_energy` [J/m²] and
/// `separation` ("neck_end" or "pull_off") for JKR.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Cohesion {
    pub model: CohesionModel,
    pub force: Option<f64>,
    pub hamaker_constant: Option<f64>,
    pub inner_cutoff: Option<Length>,
    pub outer_cutoff: Option<Length>,
    pub asperities: Option<Length>,
    pub surface_energy: Option<f64>,
    pub separation: Option<String>,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum FrictionModel {
    Mindlin,
    LinearHistory,
}

#[derive(Debug, Deserialize, Clone, Copy, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum RollingModel {
    Sds,
    ConstantTorque,
}

/// `[friction]`: the tangential spring (Mindlin's from the Hertz contact's E and ν, or a
/// linear one of `stiffness` N/m) and the Coulomb `coefficient`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Friction {
    pub model: FrictionModel,
    pub coefficient: f64,
    pub stiffness: Option<f64>,
    /// Rolling resistance: "sds" (spring-dashpot-slider: k_r [N/m], γ_r [N s/m], μ_r)
    /// or "constant_torque" (μ_r).
    pub rolling: Option<RollingModel>,
    pub rolling_stiffness: Option<f64>,
    pub rolling_damping: Option<f64>,
    pub rolling_coefficient: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Gravity {
    /// Three components; a list of another length is refused by name in validation.
    pub acceleration: Vec<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Time {
    pub duration: f64,
    pub dt: Option<f64>,
    pub dt_fraction: Option<f64>,
    pub reference_speed: Option<f64>,
    pub multirate: Option<bool>,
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
