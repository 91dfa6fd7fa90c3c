//! Cohesion laws: the paper's "square-force" model (Liu & Hrenya 2018; physics.md §4.2), a
//! constant attraction F_c along the line of centres while the pair overlaps and zero
//! otherwise, and MFiX's van der Waals attraction (physics.md §4.1), which also acts
//! across a gap up to an outer cut-off.

/// A cohesion law; `ACTIVE = false` lets the pair loop drop the term at compile time, and
/// `ACROSS_GAP = false` drops the search for pairs attracted across a gap.
pub trait Cohesion: Copy + Send + Sync {
    /// Whether this law contributes anything at all.
    const ACTIVE: bool;
    /// Whether it can attract a pair that does not touch.
    const ACROSS_GAP: bool;
    /// Attractive force magnitude while in contact [N], for effective radius `radius_eff`.
    fn force_in_contact(&self, radius_eff: f64) -> f64;
    /// Attractive force magnitude across a surface gap `gap` >= 0 [m] (zero beyond `range`).
    fn force_across_gap(&self, gap: f64, radius_eff: f64) -> f64;
    /// Gap beyond which it vanishes [m] (0 for square-force).
    fn range(&self) -> f64;
    /// How much the attraction rises as the pair touches [N]: what the pair kernel
    /// steps by the fraction of a kick spent in contact.
    #[inline(always)]
    fn onset_jump(&self, radius_eff: f64) -> f64 {
        self.force_in_contact(radius_eff) - self.force_across_gap(0.0, radius_eff)
    }
}

/// No cohesion: a zero-sized type, so an absent model costs nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoCohesion;

impl Cohesion for NoCohesion {
    const ACTIVE: bool = false;
    const ACROSS_GAP: bool = false;
    #[inline(always)]
    fn force_in_contact(&self, _: f64) -> f64 {
        0.0
    }
    #[inline(always)]
    fn force_across_gap(&self, _: f64, _: f64) -> f64 {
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
    const ACROSS_GAP: bool = false;
    #[inline(always)]
    fn force_in_contact(&self, _: f64) -> f64 {
        self.force
    }
    #[inline(always)]
    fn force_across_gap(&self, _: f64, _: f64) -> f64 {
        0.0
    }
    fn range(&self) -> f64 {
        0.0
    }
}

/// Van der Waals attraction between spheres as MFiX computes it (`calc_force_dem.f`,
/// physics.md §4.1): with surface gap z and R_eq = 2 R* (R* the effective radius),
/// F = A R_eq / (12 z²) · [a_s/(a_s + R_eq) + 1/(1 + a_s/z)²] for z0 < z < z_out, the same
/// at z = z0 for any z <= z0 (contact included), zero from z_out on.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VanDerWaals {
    /// Hamaker constant A [J].
    pub hamaker: f64,
    /// Inner cut-off z0 [m]: the gap at which the attraction stops growing.
    pub inner_cutoff: f64,
    /// Outer cut-off z_out [m]: the gap from which it is zero (0: only in contact).
    pub outer_cutoff: f64,
    /// Asperity radius a_s [m] (0: smooth spheres).
    pub asperities: f64,
}

impl VanDerWaals {
    /// The attraction at gap `z` >= `inner_cutoff` [N], ignoring the outer cut-off.
    #[inline(always)]
    fn at(&self, z: f64, radius_eff: f64) -> f64 {
        let r_eq = 2.0 * radius_eff;
        let a = self.asperities;
        let roughness = a / (a + r_eq) + 1.0 / (1.0 + a / z).powi(2);
        self.hamaker * r_eq / (12.0 * z * z) * roughness
    }

    /// The square-force law F_c as a special case (physics.md §4.2): z_out = 0, a_s = 0,
    /// and A = 12 z0² F_c / R_eq for pairs of effective radius `radius_eff`.
    #[must_use]
    pub fn as_square_force(force: f64, inner_cutoff: f64, radius_eff: f64) -> Self {
        let hamaker = 12.0 * inner_cutoff * inner_cutoff * force / (2.0 * radius_eff);
        Self { hamaker, inner_cutoff, outer_cutoff: 0.0, asperities: 0.0 }
    }
}

impl Cohesion for VanDerWaals {
    const ACTIVE: bool = true;
    const ACROSS_GAP: bool = true;
    #[inline(always)]
    fn force_in_contact(&self, radius_eff: f64) -> f64 {
        self.at(self.inner_cutoff, radius_eff)
    }
    #[inline(always)]
    fn force_across_gap(&self, gap: f64, radius_eff: f64) -> f64 {
        if gap < self.outer_cutoff {
            self.at(gap.max(self.inner_cutoff), radius_eff)
        } else {
            0.0
        }
    }
    fn range(&self) -> f64 {
        self.outer_cutoff
    }
}

#[cfg(test)]
mod tests {
    use super::{Cohesion, VanDerWaals};

    const SMOOTH: VanDerWaals =
        VanDerWaals { hamaker: 1e-19, inner_cutoff: 4e-10, outer_cutoff: 1e-7, asperities: 0.0 };

    #[test]
    fn van_der_waals_falls_as_the_gap_squared_between_its_cut_offs() {
        let r_eff = 17.25e-6;
        // Smooth spheres: F = A R_eq / (12 z²), R_eq = 2 R*.
        for z in [1e-9, 3e-9, 2e-8, 9.9e-8] {
            let expected = 1e-19 * 2.0 * r_eff / (12.0 * z * z);
            let f = SMOOTH.force_across_gap(z, r_eff);
            assert!((f - expected).abs() <= 1e-14 * expected, "z = {z}: {f} vs {expected}");
        }
        assert_eq!(SMOOTH.force_across_gap(1e-7, r_eff), 0.0, "zero at the outer cut-off");
        assert_eq!(SMOOTH.force_across_gap(1e-6, r_eff), 0.0);
        // The plateau: the inner cut-off's value for every smaller gap and in contact,
        // so nothing jumps at contact.
        let plateau = SMOOTH.force_in_contact(r_eff);
        assert_eq!(SMOOTH.force_across_gap(0.0, r_eff), plateau);
        assert_eq!(SMOOTH.force_across_gap(1e-10, r_eff), plateau);
        assert_eq!(SMOOTH.onset_jump(r_eff), 0.0);
        assert!((plateau - 1e-19 * 2.0 * r_eff / (12.0 * 1.6e-19)).abs() < 1e-12 * plateau);
    }

    #[test]
    fn asperities_weaken_the_attraction_as_mfix_writes_it() {
        let (r_eff, a) = (10e-6, 50e-9);
        let rough = VanDerWaals { asperities: a, ..SMOOTH };
        let z = 5e-9;
        let r_eq = 2.0 * r_eff;
        let expected = 1e-19 * r_eq / (12.0 * z * z) * (a / (a + r_eq) + 1.0 / (1.0 + a / z).powi(2));
        assert!((rough.force_across_gap(z, r_eff) - expected).abs() < 1e-14 * expected);
        assert!(rough.force_across_gap(z, r_eff) < SMOOTH.force_across_gap(z, r_eff));
    }

    #[test]
    fn square_force_is_the_contact_only_special_case() {
        let (fc, r_eff) = (680e-9, 17.25e-6);
        let square = VanDerWaals::as_square_force(fc, 4e-10, r_eff);
        assert!((square.force_in_contact(r_eff) - fc).abs() < 1e-15 * fc);
        assert_eq!(square.force_across_gap(0.0, r_eff), 0.0, "nothing across a gap");
        assert_eq!(square.onset_jump(r_eff), square.force_in_contact(r_eff));
        assert_eq!(square.range(), 0.0);
    }
}
