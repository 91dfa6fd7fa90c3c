//! Variable-coefficient periodic Poisson solve: PCG with an FFT preconditioner (physics.md §7.3).
