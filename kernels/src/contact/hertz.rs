//! Hertz normal spring with δ^{1/4} damping (Tsuji et al. 1992 form; physics.md §3.2).
//!
//! F_n = K_h δ^{3/2} + η₀ δ^{1/4} v_n, K_h = (4/3) E* √R*, η₀ = α(e) √(m* K_h).

use super::NormalLaw;

/// Elastic Hertz collision time: t_c = C_T (m*/K_h)^{2/5} v^{-1/5}, with
/// C_T = 2 (2/5) B(2/5, 1/2) (5/4)^{2/5} from integrating the undamped motion
/// (Johnson 1985); physics.md rounds it to 3.2145.
pub const HERTZ_TIME_CONSTANT: f64 = 3.218_065_459_719_043_5;

/// Hertz spring with Tsuji-form damping.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Hertz {
    /// Effective modulus E* = [(1-ν_i²)/E_i + (1-ν_j²)/E_j]^{-1} [Pa].
    pub modulus_eff: f64,
    /// Dimensionless damping α (see `damping`).
    pub alpha: f64,
}

impl Hertz {
    /// Same material on both sides: E* = E / (2 (1 - ν²)).
    #[must_use]
    pub fn same_material(youngs_modulus: f64, poisson_ratio: f64, alpha: f64) -> Self {
        Self { modulus_eff: youngs_modulus / (2.0 * (1.0 - poisson_ratio * poisson_ratio)), alpha }
    }

    /// K_h = (4/3) E* √R* [N/m^{3/2}].
    #[inline(always)]
    #[must_use]
    pub fn stiffness(&self, radius_eff: f64) -> f64 {
        (4.0 / 3.0) * self.modulus_eff * radius_eff.sqrt()
    }

    /// Largest overlap of an elastic collision at `speed`: (5 m* v² / (4 K_h))^{2/5} [m].
    #[must_use]
    pub fn max_overlap(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        (5.0 * mass_eff * speed * speed / (4.0 * self.stiffness(radius_eff))).powf(0.4)
    }
}

impl NormalLaw for Hertz {
    #[inline(always)]
    fn force(&self, overlap: f64, normal_speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        let k = self.stiffness(radius_eff);
        let eta = self.alpha * (mass_eff * k).sqrt();
        let root = overlap.sqrt();
        k * overlap * root + eta * root.sqrt() * normal_speed
    }

    const JUMPS: bool = false;

    #[inline(always)]
    fn onset_jump(&self, _normal_speed: f64, _radius_eff: f64, _mass_eff: f64) -> f64 {
        0.0
    }

    fn elastic_energy(&self, overlap: f64, radius_eff: f64) -> f64 {
        0.4 * self.stiffness(radius_eff) * overlap * overlap * overlap.sqrt()
    }

    fn elastic_collision_time(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        HERTZ_TIME_CONSTANT * (mass_eff / self.stiffness(radius_eff)).powf(0.4) * speed.powf(-0.2)
    }

    fn elastic_max_overlap(&self, speed: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        self.max_overlap(speed, radius_eff, mass_eff)
    }

    /// k_t = (3/2) K_h δ^{1/2} and c = η₀ δ^{1/4} give ω = √(3/2) √(K_h/m*) δ^{1/4} and
    /// γ = α √(K_h/m*) δ^{1/4}: both grow as δ^{1/4}, so the deepest contact is the one
    /// the step resolves worst. At the peak of an elastic impact ω t_c = 4.03, so
    /// dt (ω + γ) ≈ 4 / (steps per collision) for small α.
    #[inline(always)]
    fn step_rate(&self, overlap: f64, radius_eff: f64, mass_eff: f64) -> f64 {
        let k = self.stiffness(radius_eff);
        (1.5f64.sqrt() + self.alpha) * (k / mass_eff).sqrt() * overlap.sqrt().sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// physics.md §9: d = 69 µm, ρ = 2500, E = 10 MPa, ν = 0.22.
    fn paper() -> (Hertz, f64, f64) {
        let d = 69e-6;
        let m = 2500.0 * std::f64::consts::PI / 6.0 * d * d * d;
        (Hertz::same_material(1e7, 0.22, 0.0), d / 4.0, m / 2.0)
    }

    #[test]
    fn stiffness_and_collision_time_match_physics_md() {
        let (h, r, m) = paper();
        assert!((h.modulus_eff / 5.2543e6 - 1.0).abs() < 1e-4);
        assert!((h.stiffness(r) / 2.9097e4 - 1.0).abs() < 1e-4);
        // physics.md's 13.01 µs uses the rounded constant 3.2145; Johnson's
        // 2.868 (m*² / (R* E*² v))^{1/5} gives 13.04 µs, as this does.
        let t = h.elastic_collision_time(0.05, r, m);
        assert!((t / 13.037e-6 - 1.0).abs() < 1e-3, "{t}");
    }

    /// ω from the tangent stiffness and γ from the dashpot, checked against finite
    /// differences of the force law.
    #[test]
    fn step_rate_is_frequency_plus_damping_rate() {
        let (mut h, r, m) = paper();
        h.alpha = 0.5;
        for &delta in &[1e-9, 1e-7, 5e-6] {
            let (dd, dv) = (delta * 1e-6, 1e-6);
            let k_t = (h.force(delta + dd, 0.0, r, m) - h.force(delta - dd, 0.0, r, m)) / (2.0 * dd);
            let c = (h.force(delta, dv, r, m) - h.force(delta, -dv, r, m)) / (2.0 * dv);
            let want = (k_t / m).sqrt() + c / m;
            assert!((h.step_rate(delta, r, m) / want - 1.0).abs() < 1e-6, "{delta}");
        }
    }

    #[test]
    fn force_is_minus_derivative_of_energy() {
        let (h, r, m) = paper();
        for &delta in &[1e-9, 3e-8, 1e-6, 5e-6] {
            let step = delta * 1e-5;
            let de = (h.elastic_energy(delta + step, r) - h.elastic_energy(delta - step, r)) / (2.0 * step);
            let f = h.force(delta, 0.0, r, m);
            assert!((de / f - 1.0).abs() < 1e-8, "{delta}: {de} vs {f}");
        }
    }
}
