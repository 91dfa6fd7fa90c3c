//! Tangential contact with Coulomb friction: a spring on the tangential displacement
//! ξ accumulated while in contact (kept per contact, carried across rebuilds and in
//! checkpoints by id), a dashpot on the tangential slip velocity, and the Coulomb limit
//! |F_t| <= μ |F_n| with sliding beyond it (Cundall & Strack 1979; LAMMPS `pair
//! granular` `tangential linear_history` and `mindlin`, LIGGGHTS `tangential history`).
//!
//! A scene without friction uses [`Frictionless`], whose `ACTIVE = false` compiles the
//! tangential part, the displacement column and the torque out of the pair loop.

use super::damping::log_decrement_ratio;

/// The tangential part of a contact law.
pub trait Tangential: Copy + Send + Sync {
    /// Whether there is a tangential force at all.
    const ACTIVE: bool;

    /// The tangential force on particle i [N] of a pair in contact, given its stored
    /// displacement `shear` [m] (updated here), the unit normal `normal` from i to j, the
    /// contact point's slip velocity of i relative to j `slip` [m/s] (in the tangent
    /// plane), the normal load `normal_load` [N] that the Coulomb limit scales, the
    /// `overlap` [m], effective radius and mass, and the step `dt` [s].
    #[allow(clippy::too_many_arguments)]
    fn force(
        &self,
        shear: &mut [f64; 3],
        normal: [f64; 3],
        slip: [f64; 3],
        normal_load: f64,
        overlap: f64,
        radius_eff: f64,
        mass_eff: f64,
        dt: f64,
    ) -> [f64; 3];
}

/// No tangential force: the paper's frictionless grains.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Frictionless;

impl Tangential for Frictionless {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn force(&self, _: &mut [f64; 3], _: [f64; 3], _: [f64; 3], _: f64, _: f64, _: f64, _: f64, _: f64) -> [f64; 3] {
        [0.0; 3]
    }
}

/// How the tangential spring's stiffness follows the contact.
pub trait ShearStiffness: Copy + Send + Sync {
    /// k_t [N/m] at `overlap` for a pair of effective radius `radius_eff`.
    fn stiffness(&self, overlap: f64, radius_eff: f64) -> f64;
    /// The dashpot's prefactor c in η_t = c ζ(e) √(m* k_t).
    const DAMPING_PREFACTOR: f64;
}

/// Mindlin's no-slip stiffness k_t = 8 G* √(R* δ) (Mindlin 1949; LAMMPS `tangential
/// mindlin`, LIGGGHTS `tangential history` with Hertz).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mindlin {
    /// Effective shear modulus G* = [(2-ν_i)/G_i + (2-ν_j)/G_j]^{-1} [Pa].
    pub shear_modulus_eff: f64,
}

impl Mindlin {
    /// Same material on both sides: G = E/(2(1+ν)), G* = G/(2(2-ν)).
    #[must_use]
    pub fn same_material(youngs_modulus: f64, poisson_ratio: f64) -> Self {
        let shear_modulus = youngs_modulus / (2.0 * (1.0 + poisson_ratio));
        Self { shear_modulus_eff: shear_modulus / (2.0 * (2.0 - poisson_ratio)) }
    }
}

impl ShearStiffness for Mindlin {
    #[inline(always)]
    fn stiffness(&self, overlap: f64, radius_eff: f64) -> f64 {
        8.0 * self.shear_modulus_eff * (radius_eff * overlap).sqrt()
    }
    // LIGGGHTS' 2 √(5/6) β √(S_t m*), with its β = ζ(e).
    const DAMPING_PREFACTOR: f64 = 1.825_741_858_350_553_8;
}

/// A constant tangential stiffness k_t [N/m] (Cundall-Strack linear history).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearShear {
    pub stiffness: f64,
}

impl ShearStiffness for LinearShear {
    #[inline(always)]
    fn stiffness(&self, _: f64, _: f64) -> f64 {
        self.stiffness
    }
    // 2 ζ √(m* k_t): the linear normal dashpot's form.
    const DAMPING_PREFACTOR: f64 = 2.0;
}

/// Spring-dashpot-slider tangential law with Coulomb coefficient `coefficient`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coulomb<S> {
    /// μ, the ratio of the largest tangential force to the normal load.
    pub coefficient: f64,
    pub spring: S,
    /// ζ(e) = L/√(π²+L²), L = -ln e: 0 for elastic grains.
    pub damping_ratio: f64,
}

impl<S: ShearStiffness> Coulomb<S> {
    /// The law with the tangential dashpot calibrated from the normal restitution.
    #[must_use]
    pub fn new(coefficient: f64, spring: S, restitution: f64) -> Self {
        Self { coefficient, spring, damping_ratio: log_decrement_ratio(restitution) }
    }
}

impl<S: ShearStiffness> Tangential for Coulomb<S> {
    const ACTIVE: bool = true;

    /// ξ is first turned into today's tangent plane keeping its length (the contact
    /// has rolled), then advanced by the slip over the step. The slip is the
    /// half-step velocity, so ξ advances by exactly the contact points' relative
    /// tangential travel. Trial force F = -k_t ξ - η_t v_t; beyond μ|F_n| it is scaled
    /// back to the limit and ξ set to what that force's spring part needs (LAMMPS).
    #[inline(always)]
    fn force(
        &self,
        shear: &mut [f64; 3],
        n: [f64; 3],
        slip: [f64; 3],
        normal_load: f64,
        overlap: f64,
        radius_eff: f64,
        mass_eff: f64,
        dt: f64,
    ) -> [f64; 3] {
        let s = *shear;
        let old_sq = s[0] * s[0] + s[1] * s[1] + s[2] * s[2];
        let mut s = if old_sq > 0.0 {
            let along = s[0] * n[0] + s[1] * n[1] + s[2] * n[2];
            let t = [s[0] - along * n[0], s[1] - along * n[1], s[2] - along * n[2]];
            let new_sq = t[0] * t[0] + t[1] * t[1] + t[2] * t[2];
            // A displacement (almost) along the new normal has no direction left in the
            // plane worth keeping: the normal would have turned by ~90° in one step.
            if new_sq > 1e-6 * old_sq {
                let keep = (old_sq / new_sq).sqrt();
                [t[0] * keep, t[1] * keep, t[2] * keep]
            } else {
                [0.0; 3]
            }
        } else {
            s
        };
        s = [s[0] + slip[0] * dt, s[1] + slip[1] * dt, s[2] + slip[2] * dt];
        let k = self.spring.stiffness(overlap, radius_eff);
        let eta = S::DAMPING_PREFACTOR * self.damping_ratio * (mass_eff * k).sqrt();
        let mut f = [-k * s[0] - eta * slip[0], -k * s[1] - eta * slip[1], -k * s[2] - eta * slip[2]];
        let f_sq = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
        let limit = self.coefficient * normal_load.abs();
        if f_sq > limit * limit {
            let scale = limit / f_sq.sqrt();
            f = f.map(|c| c * scale);
            s = [0, 1, 2].map(|a| -(f[a] + eta * slip[a]) / k);
        }
        *shear = s;
        f
    }
}

/// The tangential law of a run, as a scene gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Friction {
    None,
    Mindlin(Coulomb<Mindlin>),
    LinearHistory(Coulomb<LinearShear>),
}

impl Friction {
    /// Whether the run has a tangential force (and so spin and per-contact history).
    #[must_use]
    pub fn is_active(&self) -> bool {
        !matches!(self, Self::None)
    }
}

/// `with_friction!(friction, t => expr)`: evaluates `expr` with `t` bound to the concrete
/// [`Tangential`] law, one match per call (see `with_law!`).
#[macro_export]
macro_rules! with_friction {
    ($friction:expr, $t:ident => $body:expr) => {
        match $friction {
            $crate::contact::Friction::None => {
                let $t = &$crate::contact::Frictionless;
                $body
            }
            $crate::contact::Friction::Mindlin($t) => $body,
            $crate::contact::Friction::LinearHistory($t) => $body,
        }
    };
}

#[cfg(test)]
mod tests {
    use super::*;

    fn linear(mu: f64) -> Coulomb<LinearShear> {
        Coulomb::new(mu, LinearShear { stiffness: 100.0 }, 1.0)
    }

    #[test]
    fn below_the_limit_the_spring_holds_the_displacement() {
        let law = linear(0.5);
        let mut shear = [0.0; 3];
        let f = law.force(&mut shear, [1.0, 0.0, 0.0], [0.0, 2.0, 0.0], 10.0, 1e-3, 1e-3, 1e-3, 1e-3);
        assert_eq!(shear, [0.0, 2e-3, 0.0]);
        assert_eq!(f, [-0.0, -0.2, -0.0]);
    }

    #[test]
    fn beyond_the_limit_the_force_is_mu_times_the_load_against_the_slip() {
        let law = linear(0.3);
        let mut shear = [0.0, 0.0, 0.5];
        let f = law.force(&mut shear, [1.0, 0.0, 0.0], [0.0, 0.0, 1.0], 2.0, 1e-3, 1e-3, 1e-3, 1e-3);
        let magnitude = (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
        assert!((magnitude - 0.6).abs() < 1e-15, "{magnitude}");
        assert!(f[2] < 0.0);
        // The spring holds exactly the limited force (no damping at e = 1).
        assert!((-100.0 * shear[2] - f[2]).abs() < 1e-15);
    }

    #[test]
    fn the_displacement_turns_into_the_new_tangent_plane_keeping_its_length() {
        let law = linear(1e9);
        let mut shear = [0.1, 0.0, 0.0];
        let n = [std::f64::consts::FRAC_1_SQRT_2; 2];
        law.force(&mut shear, [n[0], n[1], 0.0], [0.0; 3], 1.0, 1e-3, 1e-3, 1e-3, 1e-3);
        assert!(shear.iter().zip([n[0], n[1], 0.0]).map(|(s, n)| s * n).sum::<f64>().abs() < 1e-17, "{shear:?}");
        let length = shear.iter().map(|s| s * s).sum::<f64>().sqrt();
        assert!((length - 0.1).abs() < 1e-16, "{length}");
        assert!(shear[0] > 0.0 && shear[1] < 0.0, "{shear:?}");
        // Along the new normal: round-off's direction is not kept.
        let mut parallel = [0.1, 0.1, 0.0];
        law.force(&mut parallel, [n[0], n[1], 0.0], [0.0; 3], 1.0, 1e-3, 1e-3, 1e-3, 1e-3);
        assert_eq!(parallel, [0.0; 3]);
    }

    #[test]
    fn mindlin_stiffness_is_8_g_sqrt_r_delta() {
        let m = Mindlin::same_material(10e6, 0.22);
        let g = 10e6 / (2.0 * 1.22) / (2.0 * 1.78);
        assert!((m.stiffness(1e-7, 1e-5) - 8.0 * g * 1e-6).abs() < 1e-9);
    }
}
