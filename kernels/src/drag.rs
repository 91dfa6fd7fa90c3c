//! Gas-particle drag laws and the drag-relaxation step (physics.md §2, §6.3, §9).
//!
//! Every law is written as one per-particle coefficient f_gp [kg/s] with
//! F_drag = f_gp (u_g − v_p), normalised on the Hill-Koch-Ladd convention
//! f_gp = 3π μ_g d ε_g² F (MFiX "Model A": f_gp = β V_p / ε_s, physics.md §2.3):
//!
//! - HKL (Hill, Koch & Ladd, JFM 448 (2001) 213 and 243) as fitted by Benyahia, Syamlal &
//!   O'Brien, Powder Technol. 162 (2006) 166, in the form MFiX codes it (`model/drag_gs.f`,
//!   `DRAG_KOCH_HILL`): F(φ, Re) of physics.md §2.2 with Re = ρ_g ε_g w d / (2 μ_g).
//! - Wen & Yu (1966), as MFiX codes it (`model/drag_gs.f`, `DRAG_WEN_YU`):
//!   β = (3/4) C_d ρ_g ε_g ε_s w / d · ε_g^{-2.65}, C_d = 24/Re_p (1 + 0.15 Re_p^{0.687}) for
//!   Re_p ≤ 1000 and 0.44 above, Re_p = ε_g ρ_g w d / μ_g. Per particle f_gp = β V_p / ε_s
//!   = 3π μ_g d ε_g^{-2.65} (C_d Re_p / 24), i.e. F = ε_g^{-4.65} C_d Re_p / 24.
//! - Stokes: f_gp = 3π μ_g d, no voidage function at all (F = ε_g^{-2}).
//!
//! At w = 0 (Re = 0) every law here returns its Re → 0 limit, not zero. MFiX differs: both
//! `DRAG_KOCH_HILL` and `DRAG_WEN_YU` set the coefficient to zero when Re is exactly zero.
//! The force is zero either way, but the coefficient also enters the implicit particle
//! update and the gas-side sums K_c, where a spurious zero would be a discontinuity.
//!
//! The particle velocity update for frozen f_gp, u_g and other accelerations is
//! [`exponential_velocity`] (exact for the frozen linear ODE, the one the engine should
//! use) or [`implicit_velocity`] (backward Euler, physics.md §6.3); see their docs.
//!
//! Settling slips ([`terminal_slip`]) solve f_gp(w) w = m g − V_p G, with G the mean
//! upward pressure gradient the particle sits in; this is the balance of physics.md §9.

use std::f64::consts::PI;

/// Gas properties that drag needs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GasProperties {
    /// ρ_g [kg/m³].
    pub density: f64,
    /// μ_g [Pa s].
    pub viscosity: f64,
}

/// Which drag correlation gives f_gp.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum DragLaw {
    /// f_gp = 3π μ_g d: isolated sphere at Re → 0, no voidage or inertia correction.
    Stokes,
    /// Wen & Yu (1966) as in MFiX's `DRAG_WEN_YU`.
    WenYu,
    /// Hill-Koch-Ladd, BSO (2006) fit, as in MFiX's `DRAG_KOCH_HILL` (the paper's law).
    Hkl,
}

/// The BSO fit of HKL for one solids fraction: the pieces of physics.md §2.2 that
/// depend on φ only, so F(φ, ·) can be evaluated at many Re.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HklFit {
    /// φ ≤ 0.01: low-Re branch 1 + (3/8) Re up to Re_T1. Otherwise F0 + F1 Re² up to Re_T2.
    dilute: bool,
    /// F0 and F1 (unused, zero, when `dilute`).
    f0: f64,
    f1: f64,
    /// High-Re branch F2 + F3 Re.
    f2: f64,
    f3: f64,
    /// Re_T1 when `dilute`, else Re_T2: the low branch holds for Re ≤ this.
    re_transition: f64,
}

impl HklFit {
    /// Evaluates the φ-dependent terms. φ ≤ 0 is taken as φ = 0, where the fit's own
    /// limits apply (φ ln φ → 0, w_t → 0): F2 = 1, F3 = 0.03667, Re_T1 = 0, hence
    /// F = 1 at Re = 0 and 1 + 0.03667 Re above, the continuous φ → 0⁺ limit. physics.md
    /// §2.2 allows either keeping φ > 0 or skipping the drag when φ ≤ 0; we keep the kernel
    /// total and continuous and leave "no solids, no drag" (MFiX's TFM `EP_SM <= 0` guard)
    /// to the caller. In DEM a particle's own volume keeps φ > 0. A NaN φ gives NaN.
    /// Requires φ < 1.
    #[must_use]
    pub fn new(phi: f64) -> Self {
        let phi = if phi <= 0.0 { 0.0 } else { phi };
        let dilute = phi <= 0.01;
        // The shared dilute expansion 1 + 3√(φ/2) + (135/64) φ ln φ, and the dense limit
        // 10 φ / (1 − φ)³ that w_t = exp(−10 (0.4 − φ)/φ) blends in below φ = 0.4.
        let phi_ln_phi = if phi > 0.0 { phi * phi.ln() } else { 0.0 };
        let expansion = 1.0 + 3.0 * (0.5 * phi).sqrt() + (135.0 / 64.0) * phi_ln_phi;
        let one_minus = 1.0 - phi;
        let dense = 10.0 * phi / (one_minus * one_minus * one_minus);
        let wt = if phi > 0.0 { (-10.0 * (0.4 - phi) / phi).exp() } else { 0.0 };
        let blend = |extra: f64, a2: f64, a3: f64| {
            (1.0 - wt) * (expansion + extra * phi) / (1.0 + 0.681 * phi + phi * phi * (a2 + a3 * phi)) + wt * dense
        };

        let f2 = if phi < 0.4 { blend(17.89, -11.03, 15.41) } else { dense };
        let f3 = if phi < 0.0953 {
            0.9351 * phi + 0.03667
        } else {
            let o2 = one_minus * one_minus;
            0.0673 + 0.212 * phi + 0.0232 / (o2 * o2 * one_minus)
        };
        if dilute {
            let re_t1 = (f2 - 1.0) / (3.0 / 8.0 - f3);
            return Self { dilute, f0: 0.0, f1: 0.0, f2, f3, re_transition: re_t1 };
        }
        let f0 = if phi < 0.4 { blend(17.14, -8.48, 8.16) } else { dense };
        let f1 = if phi <= 0.1 { (2.0 / phi).sqrt() / 40.0 } else { 0.11 + 5.1e-4 * (11.6 * phi).exp() };
        // The larger root of F0 + F1 Re² = F2 + F3 Re; the discriminant stays > 0.013 on (0.01, 1).
        let re_t2 = (f3 + (f3 * f3 - 4.0 * f1 * (f0 - f2)).sqrt()) / (2.0 * f1);
        Self { dilute, f0, f1, f2, f3, re_transition: re_t2 }
    }

    /// Re_T1 (φ ≤ 0.01) or Re_T2 (φ > 0.01): the Reynolds number where the branches meet.
    #[inline]
    #[must_use]
    pub fn transition_reynolds(&self) -> f64 {
        self.re_transition
    }

    /// F(φ, Re) for the HKL Reynolds number Re = ρ_g ε_g w d / (2 μ_g) ≥ 0.
    #[inline]
    #[must_use]
    pub fn eval(&self, re: f64) -> f64 {
        if re <= self.re_transition {
            self.low(re)
        } else {
            self.high(re)
        }
    }

    #[inline(always)]
    fn low(&self, re: f64) -> f64 {
        if self.dilute {
            1.0 + (3.0 / 8.0) * re
        } else {
            self.f0 + self.f1 * re * re
        }
    }

    #[inline(always)]
    fn high(&self, re: f64) -> f64 {
        self.f2 + self.f3 * re
    }
}

/// Dimensionless HKL drag F(φ, Re) exactly as physics.md §2.2 (MFiX `DRAG_KOCH_HILL`),
/// including the jump at φ = 0.01 (`<=` 0.01 is dilute), with Re = ρ_g ε_g w d / (2 μ_g).
/// See [`HklFit::new`] for φ ≤ 0. F is continuous and non-decreasing in Re at fixed φ.
#[inline]
#[must_use]
pub fn hkl(phi: f64, re: f64) -> f64 {
    HklFit::new(phi).eval(re)
}

/// C_d Re_p / 24 of Wen-Yu's single-sphere part (Schiller-Naumann below Re_p = 1000,
/// C_d = 0.44 above; MFiX's `24/(RE+SMALL_NUMBER)` offset is dropped). 1 at Re_p = 0.
#[inline(always)]
fn wen_yu_sphere(re_p: f64) -> f64 {
    if re_p <= 1000.0 {
        1.0 + 0.15 * re_p.powf(0.687)
    } else {
        0.44 / 24.0 * re_p
    }
}

/// Wen-Yu in the HKL normalisation (f_gp = 3π μ_g d ε_g² F): F = ε_g^{-4.65} C_d Re_p / 24,
/// with the diameter-based superficial Reynolds number Re_p = ε_g ρ_g w d / μ_g (twice the
/// HKL Re). Equivalent to MFiX's `DRAG_WEN_YU`, except at Re_p = 0 (see the module doc).
#[inline]
#[must_use]
pub fn wen_yu(eps_g: f64, re_p: f64) -> f64 {
    eps_g.powf(-4.65) * wen_yu_sphere(re_p)
}

/// Stokes drag in the HKL normalisation: F = ε_g^{-2}, so that f_gp = 3π μ_g d exactly.
#[inline]
#[must_use]
pub fn stokes(eps_g: f64) -> f64 {
    1.0 / (eps_g * eps_g)
}

/// Sphere volume π d³ / 6 [m³].
#[inline(always)]
#[must_use]
pub fn sphere_volume(diameter: f64) -> f64 {
    PI / 6.0 * diameter * diameter * diameter
}

/// Per-particle drag coefficient f_gp [kg/s], F_drag = f_gp (u_g − v_p), for a sphere of
/// `diameter` [m] in gas fraction `eps_g` (interpolated to the particle, own volume
/// included) at slip speed |u_g − v_p| = `slip_speed` [m/s]:
///
/// - `Hkl`: f_gp = 3π μ_g d ε_g² F(1 − ε_g, Re), Re = ρ_g ε_g w d / (2 μ_g).
/// - `WenYu`: f_gp = 3π μ_g d ε_g^{-2.65} C_d Re_p / 24, Re_p = ε_g ρ_g w d / μ_g.
/// - `Stokes`: f_gp = 3π μ_g d, independent of ε_g and w.
///
/// HKL takes φ = 1 − ε_g, as MFiX's `DES_DRAG_GP` does (`PHIS = ONE - EPg`). Beware the
/// rounding at the branch jump: ε_g = 0.99 gives φ = 0.01 + 9e-18, on the *dense* side
/// (F ≈ 1.28 + 0.354 Re² instead of 1 + 0.375 Re, settling slip 0.272 instead of 0.297 m/s),
/// exactly as in MFiX. Only the next f64 above 0.99 is on the dilute side. Call [`hkl`]
/// with φ directly where the solids fraction itself is known.
#[inline]
#[must_use]
pub fn particle_drag_coefficient(law: DragLaw, gas: &GasProperties, diameter: f64, eps_g: f64, slip_speed: f64) -> f64 {
    AtGasFraction::new(law, eps_g).coefficient(gas, diameter, slip_speed)
}

/// The part of a drag law that depends on the gas fraction alone (HKL's φ fit, Wen-Yu's
/// ε_g^{-2.65}): computed once per cell where every particle sees the cell's ε_g
/// (particle-in-cell), with the same bits as [`particle_drag_coefficient`], which is it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum AtGasFraction {
    Stokes,
    WenYu { eps_g: f64, factor: f64 },
    Hkl { eps_g: f64, fit: HklFit },
}

impl AtGasFraction {
    #[inline]
    #[must_use]
    pub fn new(law: DragLaw, eps_g: f64) -> Self {
        match law {
            DragLaw::Stokes => Self::Stokes,
            DragLaw::WenYu => Self::WenYu { eps_g, factor: eps_g.powf(-2.65) },
            DragLaw::Hkl => Self::Hkl { eps_g, fit: HklFit::new(1.0 - eps_g) },
        }
    }

    /// f_gp [kg/s] of a sphere of `diameter` at slip speed `slip_speed` (see
    /// [`particle_drag_coefficient`]).
    #[inline]
    #[must_use]
    pub fn coefficient(&self, gas: &GasProperties, diameter: f64, slip_speed: f64) -> f64 {
        let stokes = 3.0 * PI * gas.viscosity * diameter;
        let re_p = |eps_g: f64| gas.density * eps_g * slip_speed * diameter / gas.viscosity;
        match *self {
            Self::Stokes => stokes,
            Self::WenYu { eps_g, factor } => stokes * factor * wen_yu_sphere(re_p(eps_g)),
            Self::Hkl { eps_g, fit } => stokes * eps_g * eps_g * fit.eval(0.5 * re_p(eps_g)),
        }
    }
}

/// One backward-Euler drag step (physics.md §6.3, "used in the literature"):
/// v' = [v + dt (k u_g + a_other)] / (1 + k dt), k = `relax_rate` = f_gp / m [1/s] ≥ 0.
///
/// Unconditionally stable and monotone: v' − v_∞ = (v − v_∞) / (1 + k dt) with the
/// fixed point v_∞ = u_g + a_other / k, for any dt ≥ 0. Its one-step error against the
/// exact solution is (v − v_∞)(k dt)²/2 + O(dt³), so it is first order over a fixed time
/// and lags the true decay at k dt ≳ 0.1 (decay 1/(1 + x) instead of e^{−x}).
#[inline]
#[must_use]
pub fn implicit_velocity(v: f64, gas_velocity: f64, other_accel: f64, relax_rate: f64, dt: f64) -> f64 {
    v + dt / (1.0 + relax_rate * dt) * (relax_rate * (gas_velocity - v) + other_accel)
}

/// The effective step h = (1 − e^{−k dt}) / k of [`exponential_velocity`] (h → dt as
/// k dt → 0, h → 1/k as k dt → ∞). It depends only on f_gp/m and dt, so with f_gp frozen
/// per fluid step it can be computed once per particle and reused for every sub-step of
/// the same length.
#[inline]
#[must_use]
pub fn exponential_weight(relax_rate: f64, dt: f64) -> f64 {
    let x = relax_rate * dt;
    if x > 1e-8 {
        -(-x).exp_m1() / relax_rate
    } else {
        // (1 − e^{−x})/x = 1 − x/2 + x²/6 − …; the x² term is below 1e-16 here.
        dt * (1.0 - 0.5 * x)
    }
}

/// Exact drag-relaxation step for frozen k = `relax_rate` = f_gp/m, u_g and a_other:
/// v' = v_∞ + (v − v_∞) e^{−k dt}, v_∞ = u_g + a_other / k, written as
/// v' = v + h [k (u_g − v) + a_other] with h = [`exponential_weight`] so that k = 0 gives
/// v + a_other dt.
///
/// This is the one the engine should use when drag is integrated implicitly. Under
/// physics.md §6.3's recommended coupling (f_gp, u_g(x_p), ε_g and ∇p frozen per fluid
/// step) the drag part of the sub-step ODE is exactly this linear constant-coefficient
/// equation, so the step carries no drag truncation error at any k dt; it is as stable
/// and monotone as backward Euler (factor e^{−k dt} ∈ (0, 1]) with the same fixed point,
/// and costs one `exp_m1` per particle per fluid step if h is cached. Overall order stays
/// that of the outer scheme, since contacts in a_other change within the step. At the
/// paper's Δt_DEM k ≈ 5e-6 it, backward Euler and MFiX's explicit update agree to ~1e-11.
/// The drag impulse delivered over the step is m (v' − v) − m a_other dt, which is what a
/// momentum-conserving gas reaction should use.
#[inline]
#[must_use]
pub fn exponential_velocity(v: f64, gas_velocity: f64, other_accel: f64, relax_rate: f64, dt: f64) -> f64 {
    v + exponential_weight(relax_rate, dt) * (relax_rate * (gas_velocity - v) + other_accel)
}

/// Mean upward pressure gradient G = (ε_s ρ_p + (1 − ε_s) ρ_g) g [Pa/m] that holds up a
/// suspension of solids fraction ε_s at steady state (physics.md §5.2). The paper's box
/// (ε̄_s = 0.01) gives 254.4 Pa/m; G = ρ_g g is a single particle in hydrostatic gas.
#[inline]
#[must_use]
pub fn suspension_gradient(eps_s: f64, density_p: f64, gas_density: f64, g: f64) -> f64 {
    (eps_s * density_p + (1.0 - eps_s) * gas_density) * g
}

/// Equilibrium settling slip w = (u_g − v_p)·ŷ [m/s] of a sphere at gas fraction `eps_g`
/// in a mean upward pressure gradient `mean_gradient` = G [Pa/m] under gravity g > 0
/// [m/s²]: the root of f_gp(w) w = m g − V_p G (physics.md §6.2 at rest, ∇p' = 0),
/// found by bisection. Negative when the net weight is negative (the particle rises).
///
/// This is the balance physics.md §9 uses (checked in the tests): G = 254.4 Pa/m of the
/// paper's box for the isolated (ε_g = 1) and lone-in-a-cell particles,
/// G = [`suspension_gradient`] at ε_s = 1 − ε_g for the "homogeneous φ" slips (net weight
/// ε_g (ρ_p − ρ_g) V_p g, Richardson-Zaki style), and G = 0 for v_t = ρ_p g d²/(18 μ_g).
/// f_gp(w) w is continuous and increasing in w for every law here, so the root is unique.
#[must_use]
pub fn terminal_slip(
    law: DragLaw,
    gas: &GasProperties,
    diameter: f64,
    density_p: f64,
    g: f64,
    eps_g: f64,
    mean_gradient: f64,
) -> f64 {
    let volume = sphere_volume(diameter);
    let net = volume * (density_p * g - mean_gradient);
    if net == 0.0 || net.is_nan() {
        return net;
    }
    let target = net.abs();
    let excess = |w: f64| particle_drag_coefficient(law, gas, diameter, eps_g, w) * w - target;
    // Bracket from the Stokes slip, doubling while the drag is still short of the weight
    // (HKL's ε_g² F can be below 1 in dilute cells).
    let mut lo = 0.0;
    let mut hi = target / (3.0 * PI * gas.viscosity * diameter);
    while excess(hi) < 0.0 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if excess(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi) * net.signum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// physics.md §1 and §9: the paper's gas and particles, g = 9.8.
    const GAS: GasProperties = GasProperties { density: 0.97, viscosity: 1.8335e-5 };
    const D: f64 = 69e-6;
    const RHO_P: f64 = 2500.0;
    const G: f64 = 9.8;

    fn mass() -> f64 {
        RHO_P * sphere_volume(D)
    }

    fn box_gradient() -> f64 {
        suspension_gradient(0.01, RHO_P, GAS.density, G)
    }

    /// The largest ε_g whose φ = 1 − ε_g is not above `phi` (ε_g = 1 − φ itself can
    /// round to a φ just above, e.g. 1 − 0.99 > 0.01).
    fn gas_fraction(phi: f64) -> f64 {
        let mut eps_g: f64 = 1.0 - phi;
        while 1.0 - eps_g > phi {
            eps_g = f64::from_bits(eps_g.to_bits() + 1);
        }
        eps_g
    }

    fn close(got: f64, want: f64, rel: f64) -> bool {
        (got / want - 1.0).abs() <= rel
    }

    #[test]
    fn hkl_matches_the_reference_table() {
        let res = [0.01, 0.1, 0.5, 1.0, 5.0];
        let table: [(f64, [f64; 5]); 8] = [
            (0.001, [1.003750, 1.037500, 1.088487, 1.107289, 1.257710]),
            (0.01, [1.003750, 1.037500, 1.187500, 1.332551, 1.516635]),
            (0.0100001, [1.278795, 1.282295, 1.309542, 1.332553, 1.516637]),
            (0.05, [1.987830, 1.989396, 2.027343, 2.119207, 2.452907]),
            (0.1, [2.924102, 2.925209, 2.952041, 3.035894, 3.694936]),
            (0.2, [5.447942, 5.449082, 5.476728, 5.563120, 6.826670]),
            (0.3, [9.850034, 9.851287, 9.881660, 9.976576, 12.053252]),
            (0.45, [27.047353, 27.049376, 27.098412, 27.251649, 30.165693]),
        ];
        for (phi, row) in table {
            for (re, want) in res.iter().zip(row) {
                let f = hkl(phi, *re);
                assert!(close(f, want, 1e-6), "F({phi}, {re}) = {f}, want {want}");
            }
        }
    }

    #[test]
    fn hkl_jumps_at_one_percent_and_has_the_documented_limits() {
        // physics.md §2.2: at Re = 0.1, 1.0375 just below and 1.2823 just above.
        assert!(close(hkl(0.01, 0.1), 1.0375, 1e-12));
        assert!(close(hkl(0.01 + 1e-12, 0.1), 1.2823, 1e-4));
        // Re_T1 = 0.21, 0.54, 0.87 at φ = 0.001, 0.005, 0.01.
        for (phi, re_t1) in [(0.001, 0.21), (0.005, 0.54), (0.01, 0.87)] {
            let t = HklFit::new(phi).transition_reynolds();
            assert!((t - re_t1).abs() < 0.006, "Re_T1({phi}) = {t}");
        }
        assert!(close(hkl(0.001, 0.5), 1.0885, 1e-4));
        // φ ≤ 0 is the φ → 0⁺ limit 1 + 0.03667 Re (1 at Re = 0), continuous with tiny φ.
        for re in [0.0, 0.3, 2.0, 100.0] {
            let limit = if re > 0.0 { 1.0 + 0.03667 * re } else { 1.0 };
            assert!(close(hkl(0.0, re), limit, 1e-15));
            assert!(close(hkl(-0.2, re), limit, 1e-15));
            assert!(close(hkl(1e-13, re), limit, 1e-5), "{re}: {}", hkl(1e-13, re));
        }
        assert!(hkl(f64::NAN, 1.0).is_nan());
    }

    proptest! {
        #[test]
        fn hkl_is_positive_finite_and_increasing_in_re(phi in 1e-12f64..0.6, re in 0.0f64..1e3, dre in 0.0f64..10.0) {
            let f = hkl(phi, re);
            prop_assert!(f.is_finite() && f > 0.0, "F({phi}, {re}) = {f}");
            prop_assert!(hkl(phi, re + dre) >= f * (1.0 - 1e-15));
        }

        #[test]
        fn hkl_branches_meet_at_the_transition(phi in 1e-12f64..0.6) {
            let fit = HklFit::new(phi);
            let t = fit.transition_reynolds();
            prop_assert!(t.is_finite() && t > 0.0, "Re_T({phi}) = {t}");
            let (low, high) = (fit.low(t), fit.high(t));
            prop_assert!((low - high).abs() <= 1e-12 * high, "{phi}: {low} vs {high}");
            let eps = 1e-9 * t;
            let (below, above) = (fit.eval(t - eps), fit.eval(t + eps));
            prop_assert!((below - above).abs() <= 1e-8 * above, "{phi}: {below} vs {above}");
        }

        #[test]
        fn both_update_forms_are_stable_and_head_for_the_fixed_point(
            log_dt in -9.0f64..3.0, log_k in -3.0f64..6.0, v in -10.0f64..10.0, ug in -1.0f64..1.0, a in -20.0f64..20.0,
        ) {
            let (dt, k) = (10f64.powf(log_dt), 10f64.powf(log_k));
            let v_inf = ug + a / k;
            let err = (v - v_inf).abs();
            for step in [implicit_velocity, exponential_velocity] {
                let v1 = step(v, ug, a, k, dt);
                prop_assert!(v1.is_finite());
                // Contraction towards v_∞ without overshoot.
                let slack = 1e-12 * (v.abs() + v_inf.abs());
                prop_assert!((v1 - v_inf).abs() <= err + slack);
                prop_assert!((v1 - v_inf) * (v - v_inf) >= -slack * err);
                prop_assert!((step(v_inf, ug, a, k, dt) - v_inf).abs() <= 1e-12 * (v_inf.abs() + ug.abs()));
            }
            // The exponential step is the exact solution.
            let exact = v_inf + (v - v_inf) * (-k * dt).exp();
            prop_assert!((exponential_velocity(v, ug, a, k, dt) - exact).abs() <= 1e-10 * (v.abs() + v_inf.abs() + 1e-3));
        }
    }

    #[test]
    fn wen_yu_and_stokes_share_the_normalisation() {
        let w = 0.3;
        for eps_g in [0.6, 0.9, 0.99, 1.0] {
            let eps_s: f64 = 1.0 - eps_g;
            let re_p = GAS.density * eps_g * w * D / GAS.viscosity;
            // MFiX DRAG_WEN_YU: DgA = 0.75 C_d w ROPg ε_g^-2.65 / d, F_GP = DgA V_p.
            let cd = 24.0 / re_p * (1.0 + 0.15 * re_p.powf(0.687));
            let mfix = 0.75 * cd * w * GAS.density * eps_g * eps_g.powf(-2.65) / D * sphere_volume(D);
            let ours = particle_drag_coefficient(DragLaw::WenYu, &GAS, D, eps_g, w);
            assert!(close(ours, mfix, 1e-12), "{eps_g}: {ours} vs {mfix}");
            let normalised = 3.0 * PI * GAS.viscosity * D * eps_g * eps_g * wen_yu(eps_g, re_p);
            assert!(close(ours, normalised, 1e-12));
            // HKL: f_gp = β V_p / ε_s with β = 18 μ ε_g² ε_s F / d².
            if eps_s > 0.0 {
                let re = 0.5 * re_p;
                let beta = 18.0 * GAS.viscosity * eps_g * eps_g * eps_s * hkl(eps_s, re) / (D * D);
                let hkl_fgp = particle_drag_coefficient(DragLaw::Hkl, &GAS, D, eps_g, w);
                assert!(close(hkl_fgp, beta * sphere_volume(D) / eps_s, 1e-12));
            }
            let stokes_fgp = 3.0 * PI * GAS.viscosity * D * eps_g * eps_g * stokes(eps_g);
            assert!(close(particle_drag_coefficient(DragLaw::Stokes, &GAS, D, eps_g, w), stokes_fgp, 1e-15));
        }
        // Above Re_p = 1000, C_d = 0.44.
        assert!(close(wen_yu(1.0, 2000.0), 0.44 * 2000.0 / 24.0, 1e-15));
    }

    #[test]
    fn zero_slip_gives_the_stokes_limit_not_zero() {
        let stokes = 3.0 * PI * GAS.viscosity * D;
        assert!(close(particle_drag_coefficient(DragLaw::Stokes, &GAS, D, 0.99, 0.0), stokes, 1e-15));
        // Isolated sphere: every law reduces to Stokes.
        for law in [DragLaw::Stokes, DragLaw::WenYu, DragLaw::Hkl] {
            assert!(close(particle_drag_coefficient(law, &GAS, D, 1.0, 0.0), stokes, 1e-15), "{law:?}");
        }
        let eps_g: f64 = 0.95;
        let wy = particle_drag_coefficient(DragLaw::WenYu, &GAS, D, eps_g, 0.0);
        assert!(close(wy, stokes * eps_g.powf(-2.65), 1e-15));
        let h = particle_drag_coefficient(DragLaw::Hkl, &GAS, D, eps_g, 0.0);
        assert!(close(h, stokes * eps_g * eps_g * HklFit::new(0.05).f0, 1e-12));
        assert!(h > 0.0 && wy > 0.0);
    }

    #[test]
    fn homogeneous_one_percent_numbers_match_physics_md() {
        // §9: slip 0.297, Re_HKL = 0.537, F = 1.2013, f_gp = 1.404e-8 kg/s, τ_p = 30.6 ms.
        let eps_g = gas_fraction(0.01);
        assert!(1.0 - eps_g <= 0.01 && 1.0 - 0.99 > 0.01);
        let w = 0.297;
        let re = GAS.density * eps_g * w * D / (2.0 * GAS.viscosity);
        assert!(close(re, 0.537, 1e-3), "{re}");
        assert!(close(hkl(0.01, re), 1.2013, 1e-4));
        let f_gp = particle_drag_coefficient(DragLaw::Hkl, &GAS, D, eps_g, w);
        assert!(close(f_gp, 1.404e-8, 5e-4), "{f_gp}");
        assert!(close(mass() / f_gp, 30.6e-3, 2e-3), "{}", mass() / f_gp);
        // And 0.297 is the equilibrium slip of that suspension.
        let slip =
            terminal_slip(DragLaw::Hkl, &GAS, D, RHO_P, G, eps_g, suspension_gradient(0.01, RHO_P, GAS.density, G));
        assert!(close(slip, 0.297, 5e-3), "{slip}");
        let at_slip = particle_drag_coefficient(DragLaw::Hkl, &GAS, D, eps_g, slip);
        assert!(close(at_slip * slip, mass() * G - sphere_volume(D) * box_gradient(), 1e-12));

        // The rounding trap: the literal ε_g = 0.99 is φ = 0.01 + 9e-18, across the jump.
        let across = terminal_slip(DragLaw::Hkl, &GAS, D, RHO_P, G, 0.99, box_gradient());
        assert!(close(across, 0.2726, 2e-3), "{across}");

        // §9: φ = 0.0101, just across the jump: slip 0.272, F = 1.311, τ_p = 28.1 ms.
        let eps_g = 1.0 - 0.0101;
        let gradient = suspension_gradient(0.0101, RHO_P, GAS.density, G);
        let slip = terminal_slip(DragLaw::Hkl, &GAS, D, RHO_P, G, eps_g, gradient);
        assert!(close(slip, 0.272, 5e-3), "{slip}");
        let re = GAS.density * eps_g * slip * D / (2.0 * GAS.viscosity);
        assert!(close(hkl(0.0101, re), 1.311, 1e-3));
        let tau = mass() / particle_drag_coefficient(DragLaw::Hkl, &GAS, D, eps_g, slip);
        assert!(close(tau, 28.1e-3, 2e-3), "{tau}");
    }

    #[test]
    fn settling_slips_match_physics_md() {
        let hkl_slip = |eps_g: f64, gradient: f64| terminal_slip(DragLaw::Hkl, &GAS, D, RHO_P, G, eps_g, gradient);
        let gradient = box_gradient();
        assert!(close(gradient, 254.4, 1e-4), "{gradient}");

        // Stokes v_t = ρ_p g d² / (18 μ): no buoyancy and no gradient at all.
        let vt = terminal_slip(DragLaw::Stokes, &GAS, D, RHO_P, G, 1.0, 0.0);
        assert!(close(vt, 0.3534, 2e-4), "{vt}");
        assert!(close(vt, RHO_P * G * D * D / (18.0 * GAS.viscosity), 1e-12));

        // Isolated particle (φ → 0) and a lone particle in a 2d cell (φ = π/48), both in the
        // paper's box gradient G = 254.4 Pa/m.
        let isolated = hkl_slip(1.0, gradient);
        assert!(close(isolated, 0.341, 5e-3), "{isolated}");
        assert!(close(hkl_slip(1.0 - 1e-12, gradient), isolated, 1e-5));
        let lone = hkl_slip(1.0 - PI / 48.0, gradient);
        assert!(close(lone, 0.176, 5e-3), "{lone}");
        // The other candidate balances miss 0.341 by more than 1%: weight only (0.3454) and
        // weight minus gas buoyancy, G = ρ_g g (0.3453).
        for wrong in [0.0, GAS.density * G] {
            assert!(!close(hkl_slip(1.0, wrong), 0.341, 1e-2));
        }

        // Homogeneous suspensions, each in its own gradient G(φ) = (φ ρ_p + (1 − φ) ρ_g) g.
        for (phi, want) in [(0.01, 0.297), (0.05, 0.186), (0.1, 0.134), (0.2, 0.081), (0.3, 0.051)] {
            let slip = hkl_slip(gas_fraction(phi), suspension_gradient(phi, RHO_P, GAS.density, G));
            assert!(close(slip, want, 5e-3), "φ = {phi}: {slip} vs {want}");
        }

        // A particle lighter than the gradient holds up rises: negative slip, same magnitude.
        let up = terminal_slip(DragLaw::WenYu, &GAS, D, 1000.0, G, 0.99, 2000.0 * G);
        let down = terminal_slip(DragLaw::WenYu, &GAS, D, 3000.0, G, 0.99, 2000.0 * G);
        assert!(up < 0.0 && close(-up, down, 1e-12));
        assert_eq!(terminal_slip(DragLaw::Hkl, &GAS, D, RHO_P, G, 0.99, RHO_P * G), 0.0);
    }

    #[test]
    fn implicit_update_is_stable_for_any_step_and_converges() {
        // τ_p = 30.6 ms, gas at the mean interstitial velocity, gravity less the box gradient.
        let k = 1.0 / 30.6e-3;
        let (ug, a) = (0.434, -G + box_gradient() / RHO_P);
        let v_inf = ug + a / k;
        for i in 0..=48 {
            let dt = 10f64.powf(-9.0 + 0.25 * f64::from(i));
            let decay = 1.0 / (1.0 + k * dt);
            let mut v = 0.0;
            let mut err = (v - v_inf).abs();
            let first = err;
            for n in 1..=200 {
                v = implicit_velocity(v, ug, a, k, dt);
                let e = (v - v_inf).abs();
                assert!(v.is_finite() && e <= err + 1e-15, "dt = {dt}, step {n}: {e} > {err}");
                assert!((e - first * decay.powi(n)).abs() <= 1e-12, "dt = {dt}, step {n}");
                err = e;
            }
            if k * dt >= 1.0 {
                assert!(err <= 1e-12, "dt = {dt}: {err}");
            }
        }
    }

    #[test]
    fn implicit_update_is_second_order_per_step() {
        let k = 1.0 / 30.6e-3;
        let (v0, ug, a) = (0.0, 0.434, -9.7);
        let v_inf = ug + a / k;
        let local = |dt: f64| {
            let exact = v_inf + (v0 - v_inf) * (-k * dt).exp();
            (implicit_velocity(v0, ug, a, k, dt) - exact).abs()
        };
        for dt in [1e-3, 1e-4, 1e-5, 1.4e-7] {
            let x = k * dt;
            // Leading term (v0 − v_∞) x² / 2.
            let ratio = local(dt) / ((v0 - v_inf).abs() * x * x / 2.0);
            assert!((ratio - 1.0).abs() <= 3.0 * x + 1e-4, "dt = {dt}: {ratio}");
        }
        let fourfold = local(1e-4) / local(0.5e-4);
        assert!((fourfold - 4.0).abs() < 0.02, "{fourfold}");
        // At k = 0 both forms are the plain kick v + a dt.
        assert!(close(implicit_velocity(0.1, 5.0, -9.8, 0.0, 0.01), 0.1 - 0.098, 1e-15));
        assert!(close(exponential_velocity(0.1, 5.0, -9.8, 0.0, 0.01), 0.1 - 0.098, 1e-15));
    }

    #[test]
    fn exponential_update_is_exact_over_many_steps() {
        let k = 1.0 / 30.6e-3;
        let (ug, a) = (0.434, -9.7);
        let v_inf = ug + a / k;
        for dt in [1e-9, 1.4e-7, 1e-4, 1e-2, 1.0, 1e3] {
            let h = exponential_weight(k, dt);
            assert!(h > 0.0 && h <= dt && h <= 1.0 / k * (1.0 + 1e-15));
            let mut v = 0.2;
            for _ in 0..100 {
                v = exponential_velocity(v, ug, a, k, dt);
            }
            let exact = v_inf + (0.2 - v_inf) * (-k * dt * 100.0).exp();
            assert!((v - exact).abs() <= 1e-12, "dt = {dt}: {v} vs {exact}");
        }
        // The small-x branch of the weight joins the exp_m1 branch smoothly.
        let (below, above) = (exponential_weight(1.0, 0.99999e-8), exponential_weight(1.0, 1.00001e-8));
        assert!(below < above && close(above / below, 1.00001 / 0.99999, 1e-12));
    }
}
