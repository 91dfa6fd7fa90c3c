//! Cohesion laws. The paper's "square-force" model (Liu & Hrenya 2018; physics.md §4.2):
//! a constant attraction F_c along the line of centres while the pair overlaps, zero
//! otherwise (zero cut-off, so its reach is the contact itself).

/// A cohesion law; `ACTIVE = false` lets the pair loop drop the term at compile time.
pub trait Cohesion: Copy + Send + Sync {
    /// Whether this law contributes anything at all.
    const ACTIVE: bool;
    /// Attractive force magnitude while in contact [N].
    fn force_in_contact(&self) -> f64;
    /// Range beyond contact over which it acts [m] (0 for square-force).
    fn range(&self) -> f64;
}

/// No cohesion: a zero-sized type, so an absent model costs nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoCohesion;

impl Cohesion for NoCohesion {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn force_in_contact(&self) -> f64 {
        0.0
    }
    fn range(&self) -> f64 {
        0.0
    }
}

/// Constant attraction `force` [N] while in contact.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SquareForce {
    pub force: f64,
}

impl Cohesion for SquareForce {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn force_in_contact(&self) -> f64 {
        self.force
    }
    fn range(&self) -> f64 {
        0.0
    }
}
