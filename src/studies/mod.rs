//! Studies: tools that run the engine to answer one question each.

pub mod bench;
pub mod breakage;
pub mod check;
pub mod collision;
pub mod tradeoff;
