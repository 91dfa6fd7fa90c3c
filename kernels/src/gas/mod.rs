//! The gas phase on a periodic staggered (MAC) grid (physics.md §7).

pub mod flow;
pub mod poisson;
