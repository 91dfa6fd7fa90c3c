//! riser-kernels: the hot numerics of riser.
//!
//! Everything here is a plain data column or a pure function over slices of columns:
//! no I/O, no logging, and no allocation inside a step once the scratch buffers have
//! grown to the run's size. Models are chosen once, outside the loops, by matching a
//! scene enum into a generic kernel, so an absent model compiles to nothing.

pub mod cells;
pub mod contact;
pub mod coupling;
pub mod drag;
pub mod fork_join;
pub mod gas;
pub mod integrate;
pub mod multirate;
pub mod neighbours;
pub mod pair;
pub mod particles;
pub mod periodic;
pub mod wall;

pub use cells::CellGrid;
pub use neighbours::NeighbourList;
pub use particles::Particles;
pub use periodic::PeriodicBox;

/// Heap bytes a column holds (its capacity, not its length), for memory reports.
#[must_use]
pub fn heap_bytes<T>(column: &Vec<T>) -> usize {
    column.capacity() * std::mem::size_of::<T>()
}
