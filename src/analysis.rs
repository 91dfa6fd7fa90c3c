//! The paper's diagnostics (physics.md §10). Filled in by the diagnostics issue.
