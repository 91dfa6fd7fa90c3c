//! riser-checkpoints: the durable, validated, zero-copy checkpoint container.
//!
//! Empty on purpose: the container (header, checksum, atomic write, rotation,
//! memory-mapped validated open) is the checkpoint issue's work. It will know
//! nothing about physics.
