//! The gas phase on a periodic staggered (MAC) grid (physics.md §7).

pub mod blocks;
pub mod flow;
pub mod grid;
pub mod poisson;
