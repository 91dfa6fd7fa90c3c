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
    /// contact radius `contact_radius` [m] (see `NormalLaw::contact_radius`), effective
    /// radius and mass, and the step `dt` [s].
    #[allow(clippy::too_many_arguments)]
    fn force(
        &self,
        shear: &mut [f64; 3],
        normal: [f64; 3],
        slip: [f64; 3],
        normal_load: f64,
        contact_radius: f64,
        radius_eff: f64,
        mass_eff: f64,
        dt: f64,
    ) -> [f64; 3];

    /// Whether there is a rolling resistance.
    const ROLLING: bool;

    /// The rolling resistance's "force" F_r [N] on i (its torque on i is R* n × F_r, on
    /// j the opposite), given the stored rolling displacement `roll` [m] (updated here),
    /// the rolling velocity R* (ω_i - ω_j) × n `rolling` [m/s] and the normal load [N].
    fn rolling_force(
        &self,
        roll: &mut [f64; 3],
        normal: [f64; 3],
        rolling: [f64; 3],
        normal_load: f64,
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
    const ROLLING: bool = false;
    #[inline(always)]
    fn rolling_force(&self, _: &mut [f64; 3], _: [f64; 3], _: [f64; 3], _: f64, _: f64) -> [f64; 3] {
        [0.0; 3]
    }
}

/// A rolling resistance (or none) on top of the tangential law.
pub trait Rolling: Copy + Send + Sync {
    const ACTIVE: bool;
    /// See [`Tangential::rolling_force`].
    fn force(&self, roll: &mut [f64; 3], normal: [f64; 3], rolling: [f64; 3], normal_load: f64, dt: f64) -> [f64; 3];
}

/// No rolling resistance: grains roll on each other freely.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct NoRolling;

impl Rolling for NoRolling {
    const ACTIVE: bool = false;
    #[inline(always)]
    fn force(&self, _: &mut [f64; 3], _: [f64; 3], _: [f64; 3], _: f64, _: f64) -> [f64; 3] {
        [0.0; 3]
    }
}

/// Spring-dashpot-slider rolling resistance (LAMMPS `rolling sds`; Wang et al.,
/// Particuology 23, 2015, eq. 31 for the rolling velocity): F_r = -k_r ξ_r - γ_r v_r,
/// at most μ_r times the normal load.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollingSds {
    /// k_r [N/m].
    pub stiffness: f64,
    /// γ_r [N s/m].
    pub damping: f64,
    /// μ_r.
    pub coefficient: f64,
}

impl Rolling for RollingSds {
    const ACTIVE: bool = true;
    #[inline(always)]
    fn force(&self, roll: &mut [f64; 3], n: [f64; 3], rolling: [f64; 3], normal_load: f64, dt: f64) -> [f64; 3] {
        slide(roll, n, rolling, self.stiffness, self.damping, self.coefficient * normal_load.abs(), dt)
    }
}

/// Constant-torque rolling resistance (Ai et al., Powder Technol. 206, 2011, model A;
/// LIGGGHTS `rolling_friction cdt`): a couple of μ_r R* times the normal load against the
/// pair's relative rolling, whatever its speed; no history. At rest it flips each step
/// (bounded by μ_r R* F_n dt / I), as model A does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollingConstant {
    /// μ_r.
    pub coefficient: f64,
}

impl Rolling for RollingConstant {
    const ACTIVE: bool = true;
    /// F_r = -μ_r F_n v_r / |v_r|, so that R* n × F_r = -μ_r R* F_n ω̂ (ω the relative
    /// rotation's part in the tangent plane).
    #[inline(always)]
    fn force(&self, _: &mut [f64; 3], _: [f64; 3], rolling: [f64; 3], normal_load: f64, _: f64) -> [f64; 3] {
        let speed = (rolling[0] * rolling[0] + rolling[1] * rolling[1] + rolling[2] * rolling[2]).sqrt();
        if speed > 0.0 {
            let scale = -self.coefficient * normal_load.abs() / speed;
            rolling.map(|c| c * scale)
        } else {
            [0.0; 3]
        }
    }
}

/// A rolling resistance as a scene gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RollingSpec {
    SpringDashpotSlider(RollingSds),
    ConstantTorque(RollingConstant),
}

/// One step of a spring-dashpot-slider on a displacement `history` kept in the contact's
/// tangent plane (normal `n`): the displacement is first turned into today's plane
/// keeping its length (the contact has rolled), then advanced by `velocity` dt; the trial
/// force -k ξ - η v is scaled back to `limit` beyond it, and ξ set to what that force's
/// spring part needs (LAMMPS). Returns the force.
#[inline(always)]
fn slide(history: &mut [f64; 3], n: [f64; 3], velocity: [f64; 3], k: f64, eta: f64, limit: f64, dt: f64) -> [f64; 3] {
    let s = *history;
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
    s = [s[0] + velocity[0] * dt, s[1] + velocity[1] * dt, s[2] + velocity[2] * dt];
    let mut f = [-k * s[0] - eta * velocity[0], -k * s[1] - eta * velocity[1], -k * s[2] - eta * velocity[2]];
    let f_sq = f[0] * f[0] + f[1] * f[1] + f[2] * f[2];
    if f_sq > limit * limit {
        let scale = limit / f_sq.sqrt();
        f = f.map(|c| c * scale);
        s = [0, 1, 2].map(|a| -(f[a] + eta * velocity[a]) / k);
    }
    *history = s;
    f
}

/// How the tangential spring's stiffness follows the contact.
pub trait ShearStiffness: Copy + Send + Sync {
    /// k_t [N/m] at contact radius `contact_radius` [m].
    fn stiffness(&self, contact_radius: f64) -> f64;
    /// The dashpot's prefactor c in η_t = c ζ(e) √(m* k_t).
    const DAMPING_PREFACTOR: f64;
}

/// Mindlin's no-slip stiffness k_t = 8 G* a (Mindlin 1949; LAMMPS `tangential
/// mindlin`, LIGGGHTS `tangential history` with Hertz), a = √(R* δ) for Hertz and the
/// JKR contact radius with JKR (a held neck's overlap is negative, a is not).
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
    fn stiffness(&self, contact_radius: f64) -> f64 {
        8.0 * self.shear_modulus_eff * contact_radius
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
    fn stiffness(&self, _: f64) -> f64 {
        self.stiffness
    }
    // 2 ζ √(m* k_t): the linear normal dashpot's form.
    const DAMPING_PREFACTOR: f64 = 2.0;
}

/// Spring-dashpot-slider tangential law with Coulomb coefficient `coefficient`, and a
/// rolling resistance `R` (none by default).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coulomb<S, R = NoRolling> {
    /// μ, the ratio of the largest tangential force to the normal load.
    pub coefficient: f64,
    pub spring: S,
    /// ζ(e) = L/√(π²+L²), L = -ln e: 0 for elastic grains.
    pub damping_ratio: f64,
    pub rolling: R,
}

impl<S> Coulomb<S, NoRolling> {
    /// The law, without rolling resistance, with the tangential dashpot calibrated from
    /// the normal restitution.
    #[must_use]
    pub fn new(coefficient: f64, spring: S, restitution: f64) -> Self {
        Self { coefficient, spring, damping_ratio: log_decrement_ratio(restitution), rolling: NoRolling }
    }

    /// The same law with the rolling resistance `rolling`.
    #[must_use]
    pub fn with_rolling<R: Rolling>(self, rolling: R) -> Coulomb<S, R> {
        Coulomb { coefficient: self.coefficient, spring: self.spring, damping_ratio: self.damping_ratio, rolling }
    }
}

impl<S: ShearStiffness, R: Rolling> Tangential for Coulomb<S, R> {
    const ACTIVE: bool = true;

    /// The slip is the half-step velocity, so ξ advances by exactly the contact points'
    /// relative tangential travel; k_t from the spring, η_t = c ζ(e) √(m* k_t), the
    /// limit μ |F_n| (see [`slide`]).
    #[inline(always)]
    fn force(
        &self,
        shear: &mut [f64; 3],
        n: [f64; 3],
        slip: [f64; 3],
        normal_load: f64,
        contact_radius: f64,
        _radius_eff: f64,
        mass_eff: f64,
        dt: f64,
    ) -> [f64; 3] {
        let k = self.spring.stiffness(contact_radius);
        let eta = S::DAMPING_PREFACTOR * self.damping_ratio * (mass_eff * k).sqrt();
        slide(shear, n, slip, k, eta, self.coefficient * normal_load.abs(), dt)
    }

    const ROLLING: bool = R::ACTIVE;

    #[inline(always)]
    fn rolling_force(
        &self,
        roll: &mut [f64; 3],
        n: [f64; 3],
        rolling: [f64; 3],
        normal_load: f64,
        dt: f64,
    ) -> [f64; 3] {
        self.rolling.force(roll, n, rolling, normal_load, dt)
    }
}

/// The tangential law of a run, as a scene gives it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Friction {
    None,
    Mindlin(Coulomb<Mindlin>),
    LinearHistory(Coulomb<LinearShear>),
    MindlinRolling(Coulomb<Mindlin, RollingSds>),
    LinearHistoryRolling(Coulomb<LinearShear, RollingSds>),
    MindlinRollingConstant(Coulomb<Mindlin, RollingConstant>),
    LinearHistoryRollingConstant(Coulomb<LinearShear, RollingConstant>),
}

impl Friction {
    /// Whether the run has a tangential force (and so spin and per-contact history).
    #[must_use]
    pub fn is_active(&self) -> bool {
        fn active<T: Tangential>(_: &T) -> bool {
            T::ACTIVE
        }
        crate::with_friction!(self, t => active(t))
    }

    /// Whether it has a rolling resistance (and so a rolling displacement per contact).
    #[must_use]
    pub fn rolls(&self) -> bool {
        fn rolling<T: Tangential>(_: &T) -> bool {
            T::ROLLING
        }
        crate::with_friction!(self, t => rolling(t))
    }

    /// The tangential law with the rolling resistance `rolling` added.
    #[must_use]
    pub fn with_rolling(self, rolling: RollingSpec) -> Self {
        use RollingSpec::{ConstantTorque, SpringDashpotSlider};
        match (self, rolling) {
            (Self::Mindlin(c), SpringDashpotSlider(r)) => Self::MindlinRolling(c.with_rolling(r)),
            (Self::LinearHistory(c), SpringDashpotSlider(r)) => Self::LinearHistoryRolling(c.with_rolling(r)),
            (Self::Mindlin(c), ConstantTorque(r)) => Self::MindlinRollingConstant(c.with_rolling(r)),
            (Self::LinearHistory(c), ConstantTorque(r)) => Self::LinearHistoryRollingConstant(c.with_rolling(r)),
            (other, _) => other,
        }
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
            $crate::contact::Friction::MindlinRolling($t) => $body,
            $crate::contact::Friction::LinearHistoryRolling($t) => $body,
            $crate::contact::Friction::MindlinRollingConstant($t) => $body,
            $crate::contact::Friction::LinearHistoryRollingConstant($t) => $body,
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
    fn the_constant_torque_opposes_the_rolling_at_mu_r_times_the_load() {
        let law = RollingConstant { coefficient: 0.2 };
        let f = law.force(&mut [0.0; 3], [1.0, 0.0, 0.0], [0.0, 3.0, -4.0], 5.0, 1e-3);
        for (got, want) in f.into_iter().zip([0.0, -0.6, 0.8]) {
            assert!((got - want).abs() < 1e-15, "{f:?}");
        }
        assert_eq!(law.force(&mut [0.0; 3], [1.0, 0.0, 0.0], [0.0; 3], 5.0, 1e-3), [0.0; 3]);
    }

    #[test]
    fn mindlin_stiffness_is_8_g_sqrt_r_delta() {
        let m = Mindlin::same_material(10e6, 0.22);
        let g = 10e6 / (2.0 * 1.22) / (2.0 * 1.78);
        // a = √(R* δ) = 1 µm for R* = 10 µm, δ = 0.1 µm.
        assert!((m.stiffness((1e-5f64 * 1e-7).sqrt()) - 8.0 * g * 1e-6).abs() < 1e-9);
    }
}
