//! riser: a CFD-DEM engine for dilute, gravity-driven gas-solid flows of cohesive grains.
//!
//! This crate holds everything that is not a hot kernel: scenes, the simulation driver,
//! contact history, initial states, output and the command-line tools' logic. The
//! kernels live in `riser-kernels`.

pub mod breakage;
pub mod collision;
pub mod diagnostics;
pub mod figures;
pub mod gas;
pub mod history;
pub mod init;
pub mod inspect;
pub mod output;
pub mod report;
pub mod rng;
pub mod scene;
pub mod sim;
pub mod snapshot;
pub mod state;
pub mod vtk;

pub use scene::Scene;
pub use sim::Simulation;
pub mod analysis;
pub mod bench;
pub mod check;
pub mod run;
pub mod sweep;
pub mod tradeoff;

/// The built-in default scene of `riser run`: the paper's W = 30 d CFD-DEM case, 60 ms.
pub const DEFAULT_SCENE: &str = include_str!("../scenes/default.toml");

/// Cohesive homogeneous cooling in the W = 30 d box, DEM only: the tests' reference scene.
pub const COOLING_SCENE: &str = include_str!("../scenes/cooling_w30.toml");
