//! Linear spring-dashpot (Cundall & Strack 1979): F_n = k δ + η v_n,
//! η = 2 √(m* k) L/√(π² + L²), L = -ln e, which gives restitution e exactly.

use super::NormalLaw;

/// Linear spring with a constant dashpot calibrated per pair from e.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearSpringDashpot {
    /// Spring stiffness k [N/m].
    pub stiffness: f64,
    /// L/√(π² + L²) from e (see `damping::log_decrement_ratio`).
    pub damping_ratio: f64,
}

impl LinearSpringDashpot {
    /// The stiffness whose damped collision lasts `collision_time` for effective mass
    /// `mass_eff`: t_c = π / √(k/m* - (η/2m*)²)  =>  k = m* (π² + L²) / t_c².
    #[must_use]
    pub fn stiffness_for_collision_time(collision_time: f64, mass_eff: f64, restitution: f64) -> f64 {
        let l = -restitution.ln();
        mass_eff * (std::f64::consts::PI.powi(2) + l * l) / (collision_time * collision_time)
    }
}

impl NormalLaw for LinearSpringDashpot {
    #[inline(always)]
    fn force(&self, overlap: f64, normal_speed: f64, _radius_eff: f64, mass_eff: f64) -> f64 {
        let eta = 2.0 * self.damping_ratio * (mass_eff * self.stiffness).sqrt();
        self.stiffness * overlap + eta * normal_speed
    }

    const JUMPS: bool = true;

    #[inline(always)]
    fn onset_jump(&self, normal_speed: f64, _radius_eff: f64, mass_eff: f64) -> f64 {
        2.0 * self.damping_ratio * (mass_eff * self.stiffness).sqrt() * normal_speed
    }

    fn elastic_energy(&self, overlap: f64, _radius_eff: f64) -> f64 {
        0.5 * self.stiffness * overlap * overlap
    }

    fn elastic_collision_time(&self, _speed: f64, _radius_eff: f64, mass_eff: f64) -> f64 {
        std::f64::consts::PI * (mass_eff / self.stiffness).sqrt()
    }

    fn elastic_max_overlap(&self, speed: f64, _radius_eff: f64, mass_eff: f64) -> f64 {
        speed * (mass_eff / self.stiffness).sqrt()
    }

    /// ω = √(k/m*) and γ = 2 ζ ω with ζ the damping ratio: constant over the contact.
    #[inline(always)]
    fn step_rate(&self, _overlap: f64, _radius_eff: f64, mass_eff: f64) -> f64 {
        (1.0 + 2.0 * self.damping_ratio) * (self.stiffness / mass_eff).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stiffness_from_collision_time_inverts() {
        let m = 2.15e-10;
        let k = LinearSpringDashpot::stiffness_for_collision_time(1e-5, m, 1.0);
        let law = LinearSpringDashpot { stiffness: k, damping_ratio: 0.0 };
        assert!((law.elastic_collision_time(1.0, 0.0, m) / 1e-5 - 1.0).abs() < 1e-12);
    }
}
