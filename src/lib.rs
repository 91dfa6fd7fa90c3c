//! riser: a CFD-DEM engine for dilute, gravity-driven gas-solid flows of cohesive grains.
//!
//! This crate holds everything that is not a hot kernel (those live in `riser-kernels`),
//! in layers; each imports only the layers above it in this list:
//!
//! - [`scene`]: TOML scene -> validated [`Scene`] in SI units, and its physics hash;
//! - [`sim`]: the [`Simulation`] and its stage order, health checks, initial states,
//!   RNG, contact history and the gas phase;
//! - [`analysis`]: the paper's measures, in-run diagnostics, fits and closed-form formulas;
//! - [`run`]: run directories, the drive loop and its outputs, checkpoints, the run
//!   report, sweep and inspect;
//! - [`figures`]: the plot toolkit, the paper's figures, the trade-off figure, snapshots;
//! - [`studies`]: tools that run the engine to answer a question (collisions, thresholds,
//!   breakage, trade-off, bench, check);
//! - `cli` (the binary): argument parsing and printing.
//!
//! `docs/architecture.md` draws the map.

pub mod analysis;
pub mod figures;
pub mod run;
pub mod scene;
pub mod sim;
pub mod studies;

pub use scene::Scene;
pub use sim::Simulation;

/// The built-in default scene of `riser run`: the paper's W = 30 d CFD-DEM case, 60 ms.
pub const DEFAULT_SCENE: &str = include_str!("../scenes/default.toml");

/// Cohesive homogeneous cooling in the W = 30 d box, DEM only: the tests' reference scene.
pub const COOLING_SCENE: &str = include_str!("../scenes/cooling_w30.toml");
