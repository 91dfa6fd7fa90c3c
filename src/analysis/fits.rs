//! Fits to measured distributions.

/// Fits A₁ exp(−|c/A₂|^{3/2}) to a pdf sampled at `centres`: returns (A₁, A₂).
///
/// ln f = ln A₁ − |c|^{3/2}/A₂^{3/2} is linear in u = |c|^{3/2}, so this is a straight-line
/// least-squares fit of ln f on u over the bins with a positive finite density. Each bin
/// is weighted by its density: for histogram counts n the scatter of ln n is about
/// 1/√n, so weights ∝ n (∝ f for equal bins) are the Poisson maximum-likelihood choice,
/// and nearly empty tail bins do not dominate. None with fewer than two distinct u, or
/// when ln f does not fall with |c| (no finite A₂).
#[must_use]
pub fn fit_stretched_exponential(centres: &[f64], density: &[f64]) -> Option<(f64, f64)> {
    let samples: Vec<(f64, f64, f64)> = centres
        .iter()
        .zip(density)
        .filter(|(c, f)| c.is_finite() && f.is_finite() && **f > 0.0)
        .map(|(&c, &f)| (c.abs().powf(1.5), f.ln(), f))
        .collect();
    if samples.len() < 2 {
        return None;
    }
    let sw: f64 = samples.iter().map(|s| s.2).sum();
    let mean_u = samples.iter().map(|s| s.2 * s.0).sum::<f64>() / sw;
    let mean_y = samples.iter().map(|s| s.2 * s.1).sum::<f64>() / sw;
    // Centred sums keep the slope accurate when u is far from 0.
    let suu: f64 = samples.iter().map(|s| s.2 * (s.0 - mean_u).powi(2)).sum();
    let suy: f64 = samples.iter().map(|s| s.2 * (s.0 - mean_u) * (s.1 - mean_y)).sum();
    let spread = samples.iter().map(|s| s.0).fold(0.0, f64::max);
    // All u equal (or NaN): no slope to fit.
    if suu.is_nan() || suu <= 1e-24 * sw * spread * spread {
        return None;
    }
    let slope = suy / suu;
    if slope.is_nan() || slope >= 0.0 {
        return None;
    }
    let a1 = (mean_y - slope * mean_u).exp();
    let a2 = (-1.0 / slope).powf(2.0 / 3.0);
    (a1.is_finite() && a2.is_finite() && a1 > 0.0 && a2 > 0.0).then_some((a1, a2))
}
