//! The paper's closed-form formulas: the capture speed of the continuous contact model
//! (physics.md §8.1), against which the engine's own bisection is compared.

use crate::scene::{CohesionSpec, NormalLawSpec, Scene};

/// The capture speed of the continuous Hertz + δ^{1/4} damping + square-force model.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FormulaThreshold {
    /// v_a,crit [m/s].
    pub speed: f64,
    /// c(e) in v_a,crit = c F_c^{5/6} (1-ν²)^{1/3} / (d^{5/3} ρ^{1/2} E^{1/3}).
    pub c: f64,
    /// The dimensional scale that multiplies c [m/s].
    pub scale: f64,
}

/// The agglomeration speed the diagnostics use for ψ_a [m/s]: the scene's
/// `diagnostics.v_a_crit` if set, else the formula below; `None` without either.
#[must_use]
pub fn agglomeration_speed(scene: &Scene) -> Option<f64> {
    scene.diagnostics.v_a_crit.or_else(|| capture_speed_formula(scene).map(|f| f.speed))
}

/// v_a,crit = u₀*(α) √(δ_c F_c / m*) with δ_c = (F_c/K_h)^{2/3}, where u₀* is the
/// critical speed of x'' = 1 - x^{3/2} - α x^{1/4} x' (physics.md §8.1), found here by
/// bisection on an RK4 integration. `None` unless the scene is Hertz with cohesion.
#[must_use]
pub fn capture_speed_formula(scene: &Scene) -> Option<FormulaThreshold> {
    let NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } = scene.normal_law else {
        return None;
    };
    let force = scene.square_force().filter(|&f| f > 0.0)?;
    let alpha = damping.alpha(scene.restitution);
    let d = scene.diameter;
    let hertz = riser_kernels::contact::Hertz::same_material(youngs_modulus, poisson_ratio, alpha);
    let k = hertz.stiffness(d / 4.0);
    let m_eff = scene.particle_mass() / 2.0;
    let delta_c = (force / k).powf(2.0 / 3.0);
    let u0 = dimensionless_capture_speed(alpha);
    let speed = u0 * (delta_c * force / m_eff).sqrt();
    let scale = force.powf(5.0 / 6.0) * (1.0 - poisson_ratio * poisson_ratio).cbrt()
        / (d.powf(5.0 / 3.0) * scene.density.sqrt() * youngs_modulus.cbrt());
    Some(FormulaThreshold { speed, c: speed / scale, scale })
}

/// JKR's undamped capture speed v_s = √(2 ΔE / m*) [m/s] for two grains of the
/// reference size, ΔE the energy the neck takes from a collision (`Jkr::hysteresis_energy`):
/// exact at e = 1 (an impact below it sticks, one above rebounds at √(v² - v_s²)); the
/// dashpot raises it. `None` unless the scene's cohesion is JKR.
#[must_use]
pub fn jkr_elastic_capture_speed(scene: &Scene) -> Option<f64> {
    let law = undamped_jkr(scene)?;
    Some((2.0 * law.hysteresis_energy(scene.diameter / 4.0) / (scene.particle_mass() / 2.0)).sqrt())
}

/// The scene's JKR law without its dashpot, when JKR is its cohesion (on a Hertz contact).
#[must_use]
pub fn undamped_jkr(scene: &Scene) -> Option<riser_kernels::contact::Jkr> {
    let (
        Some(CohesionSpec::Jkr { surface_energy, separation }),
        NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, .. },
    ) = (scene.cohesion, scene.normal_law)
    else {
        return None;
    };
    Some(riser_kernels::contact::Jkr::same_material(youngs_modulus, poisson_ratio, surface_energy, 0.0, separation))
}

/// Critical u₀ of x'' = 1 - x^{3/2} - α x^{1/4} x', x(0) = 0, x'(0) = u₀.
fn dimensionless_capture_speed(alpha: f64) -> f64 {
    // Sticks when the energy E = x'²/2 + (2/5) x^{5/2} - x goes negative in contact
    // (exact for the ODE: dE/dτ = -α x^{1/4} x'² <= 0 and E >= 0 at x = 0).
    let sticks = |u0: f64| -> bool {
        let accel = |x: f64, v: f64| {
            let x = x.max(0.0);
            1.0 - x * x.sqrt() - alpha * x.sqrt().sqrt() * v
        };
        let h = 1e-3;
        let (mut x, mut v) = (0.0f64, u0);
        for _ in 0..10_000_000 {
            let (k1x, k1v) = (v, accel(x, v));
            let (k2x, k2v) = (v + 0.5 * h * k1v, accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v));
            let (k3x, k3v) = (v + 0.5 * h * k2v, accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v));
            let (k4x, k4v) = (v + h * k3v, accel(x + h * k3x, v + h * k3v));
            x += h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
            v += h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
            if x <= 0.0 {
                return false;
            }
            if 0.5 * v * v + 0.4 * x * x * x.sqrt() - x < 0.0 {
                return true;
            }
        }
        true
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    while sticks(hi) {
        hi *= 2.0;
    }
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if sticks(mid) {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}
