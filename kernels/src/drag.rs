//! Gas-particle drag laws (physics.md §2). Filled in by the gas issue.
