//! The analysis layer: the paper's measures (pure functions), the in-run diagnostics
//! that feed them from a simulation, fits and the closed-form formulas. No file I/O.

pub mod diagnostics;
pub mod fits;
pub mod formulas;
mod measures;

pub use measures::*;
