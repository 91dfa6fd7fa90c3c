//! Damping coefficients from the coefficient of restitution (physics.md §3.3).
//!
//! The dashpot is η = α(e) √(m* K) with L = -ln e. For a Hertz spring with δ^{1/4}
//! damping, Antypov & Elliott (EPL 94, 2011, 50004) give the exact α_AE = √5 L/√(π²+L²);
//! MFiX reuses the linear-spring formula α = 2 L/√(π²+L²), which overshoots e slightly
//! (0.97 -> 0.97312). For a linear spring, η = 2 √(m* k) L/√(π²+L²) is exact.

/// How a Hertz dashpot is calibrated from e.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DampingCalibration {
    /// α = √5 L / √(π² + L²): restitution equals e at every impact speed.
    AntypovElliott,
    /// α = 2 L / √(π² + L²), as MFiX codes it (DES_ETAN): e_eff = 0.97312 for e = 0.97.
    Mfix,
}

impl DampingCalibration {
    /// The dimensionless α(e) with η₀ = α √(m* K_h).
    #[must_use]
    pub fn alpha(self, restitution: f64) -> f64 {
        let factor = match self {
            Self::AntypovElliott => 5f64.sqrt(),
            Self::Mfix => 2.0,
        };
        factor * log_decrement_ratio(restitution)
    }
}

/// L/√(π² + L²) with L = -ln e: 0 for e = 1, 1 as e -> 0.
#[must_use]
pub fn log_decrement_ratio(restitution: f64) -> f64 {
    let l = -restitution.ln();
    l / (std::f64::consts::PI.powi(2) + l * l).sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn alpha_matches_physics_md_for_e_097() {
        let ae = DampingCalibration::AntypovElliott.alpha(0.97);
        let mfix = DampingCalibration::Mfix.alpha(0.97);
        assert!((ae - 0.021_678_7).abs() < 1e-7, "{ae}");
        assert!((mfix - 0.019_390_0).abs() < 1e-7, "{mfix}");
        assert_eq!(DampingCalibration::AntypovElliott.alpha(1.0), 0.0);
    }
}
