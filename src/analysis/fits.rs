//! Fits to measured distributions.

/// The weighted least-squares line y = intercept + slope u through (u, y, weight)
/// samples: (intercept, slope, weighted squared residual). None with fewer than two
/// distinct u.
fn weighted_line(samples: &[(f64, f64, f64)]) -> Option<(f64, f64, f64)> {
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
    let intercept = mean_y - slope * mean_u;
    let residual = samples.iter().map(|s| s.2 * (s.1 - intercept - slope * s.0).powi(2)).sum();
    slope.is_finite().then_some((intercept, slope, residual))
}

/// (|c|, ln f, f) of the bins with |c| ≥ `from` and a positive finite density. Each bin is
/// weighted by its density: for histogram counts n the scatter of ln n is about 1/√n, so
/// weights ∝ n (∝ f for equal bins) are the Poisson maximum-likelihood choice, and nearly
/// empty tail bins do not dominate.
fn log_density_bins(centres: &[f64], density: &[f64], from: f64) -> Vec<(f64, f64, f64)> {
    centres
        .iter()
        .zip(density)
        .filter(|(c, f)| c.is_finite() && c.abs() >= from && f.is_finite() && **f > 0.0)
        .map(|(&c, &f)| (c.abs(), f.ln(), f))
        .collect()
}

/// The weighted line of ln f on u = |c|^β through `bins`: ln f = ln A₁ − |c|^β/A₂^β.
fn line_in_power(bins: &[(f64, f64, f64)], beta: f64) -> Option<(f64, f64, f64)> {
    let samples: Vec<(f64, f64, f64)> = bins.iter().map(|&(c, y, w)| (c.powf(beta), y, w)).collect();
    weighted_line(&samples)
}

/// Fits A₁ exp(−|c/A₂|^{3/2}) to a pdf sampled at `centres`: returns (A₁, A₂). A
/// straight-line fit of ln f on |c|^{3/2}, weighted by density. None with fewer than two
/// distinct |c|, or when ln f does not fall with |c| (no finite A₂).
#[must_use]
pub fn fit_stretched_exponential(centres: &[f64], density: &[f64]) -> Option<(f64, f64)> {
    let (intercept, slope, _) = line_in_power(&log_density_bins(centres, density, 0.0), 1.5)?;
    if slope >= 0.0 {
        return None;
    }
    let a1 = intercept.exp();
    let a2 = (-1.0 / slope).powf(2.0 / 3.0);
    (a1.is_finite() && a2.is_finite() && a1 > 0.0 && a2 > 0.0).then_some((a1, a2))
}

/// The exponents β searched by [`fit_exponent`], in hundredths: 0.50 to 3.00.
const EXPONENTS: std::ops::RangeInclusive<u32> = 50..=300;

/// The exponent β of A₁ exp(−|c/A₂|^β) fitted to a pdf over the bins with |c| ≥ `from`
/// (2 for a Gaussian, 3/2 for the tails of a driven granular gas: van Noije & Ernst,
/// Granular Matter 1, 57 (1998)). β is the one of 0.50, 0.51 ... 3.00 whose weighted
/// straight-line fit of ln f on |c|^β leaves the least residual. None when fewer than
/// three bins qualify, when ln f does not fall with |c|, or when the best β is an end
/// of the range (the pdf is no stretched exponential there).
#[must_use]
pub fn fit_exponent(centres: &[f64], density: &[f64], from: f64) -> Option<f64> {
    let bins = log_density_bins(centres, density, from);
    if bins.len() < 3 {
        return None;
    }
    let residual = |hundredths: u32| {
        line_in_power(&bins, f64::from(hundredths) / 100.0)
            .filter(|&(_, slope, residual)| slope < 0.0 && residual.is_finite())
            .map(|(_, _, residual)| (hundredths, residual))
    };
    // The first of equal minima, as a strict `<` scan would keep.
    let (best, _) = EXPONENTS.filter_map(residual).min_by(|a, b| a.1.total_cmp(&b.1))?;
    (best != *EXPONENTS.start() && best != *EXPONENTS.end()).then(|| f64::from(best) / 100.0)
}

/// A pdf's shape beside the Gaussian's: the standardised third and fourth moments, and
/// the exponent of a stretched exponential over the whole pdf and over its tails.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PdfShape {
    /// μ₃/μ₂^{3/2} (Gaussian 0; positive when the pdf leans to the left and its long
    /// tail is on the right).
    pub skewness: f64,
    /// μ₄/μ₂² (Gaussian 3; below 3 flatter than the Gaussian, above 3 a sharper peak
    /// and heavier tails).
    pub flatness: f64,
    /// [`fit_exponent`] over the whole pdf.
    pub exponent: Option<f64>,
    /// [`fit_exponent`] over |c| ≥ [`PdfShape::TAIL_FROM`].
    pub tail_exponent: Option<f64>,
}

impl PdfShape {
    /// Where the tails start for `tail_exponent`, in the pdf's own units (√T for c).
    pub const TAIL_FROM: f64 = 2.0;

    /// The shape of a pdf given at bin `centres` (equal bins). The moments are the
    /// bins' (Sheppard's correction for bins of width h adds h²/12 to μ₂, under 0.1%
    /// for c's 0.1-wide bins). None when the pdf holds no weight or no spread.
    #[must_use]
    pub fn of(centres: &[f64], density: &[f64]) -> Option<Self> {
        let bins = || centres.iter().zip(density).filter(|(c, f)| c.is_finite() && f.is_finite() && **f > 0.0);
        let weight: f64 = bins().map(|(_, f)| f).sum();
        if !(weight > 0.0) {
            return None;
        }
        let mean = bins().map(|(c, f)| c * f).sum::<f64>() / weight;
        let moment = |k: i32| bins().map(|(c, f)| (c - mean).powi(k) * f).sum::<f64>() / weight;
        let variance = moment(2);
        if !(variance > 0.0) {
            return None;
        }
        Some(Self {
            skewness: moment(3) / variance.powf(1.5),
            flatness: moment(4) / (variance * variance),
            exponent: fit_exponent(centres, density, 0.0),
            tail_exponent: fit_exponent(centres, density, Self::TAIL_FROM),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Bin centres every 0.1 over ±8, as the fluctuation histogram's.
    fn centres() -> Vec<f64> {
        (0..160).map(|k| -8.0 + (f64::from(k) + 0.5) * 0.1).collect()
    }

    /// Expected counts of `samples` draws from `pdf` in each bin (midpoint rule over ten
    /// sub-intervals), rounded to whole counts as a histogram holds them.
    fn histogram(pdf: impl Fn(f64) -> f64, samples: f64) -> Vec<f64> {
        centres()
            .iter()
            .map(|c| {
                let mass: f64 = (0..10).map(|j| pdf(c - 0.05 + (f64::from(j) + 0.5) * 0.01) * 0.01).sum();
                (mass * samples).round()
            })
            .collect()
    }

    /// exp(−|c/s|^β) scaled to unit variance, as c = v'/√T is (s from the variance of
    /// exp(−|c|^β), integrated numerically).
    fn stretched(beta: f64) -> impl Fn(f64) -> f64 {
        let f = move |c: f64| (-c.abs().powf(beta)).exp();
        let (mut mass, mut second) = (0.0, 0.0);
        for k in 0..40_000 {
            let c = -40.0 + (f64::from(k) + 0.5) * 2e-3;
            mass += f(c);
            second += c * c * f(c);
        }
        let scale = (mass / second).sqrt();
        move |c: f64| f(c / scale)
    }

    #[test]
    fn a_gaussian_has_no_skewness_flatness_three_and_exponent_two() {
        let counts = histogram(|c| (-0.5 * c * c).exp() / (2.0 * std::f64::consts::PI).sqrt(), 1e9);
        let shape = PdfShape::of(&centres(), &counts).expect("a shape");
        assert!(shape.skewness.abs() < 1e-6, "{shape:?}");
        // Sheppard's corrections for bins of width h (h²/12 to μ₂, h²μ₂/2 to μ₄) cancel
        // in μ₄/μ₂² to first order.
        assert!((shape.flatness - 3.0).abs() < 1e-3, "{shape:?}");
        assert_eq!(shape.exponent, Some(2.0), "{shape:?}");
        assert!((shape.tail_exponent.unwrap() - 2.0).abs() <= 0.02, "{shape:?}");
    }

    /// The split normal (σ₁ left of the mode, σ₂ right) has skewness
    /// √(2/π)(σ₂−σ₁)[(4/π−1)(σ₂−σ₁)² + σ₁σ₂] / [(1−2/π)(σ₂−σ₁)² + σ₁σ₂]^{3/2}
    /// (Wallis, Statistical Science 29, 106 (2014)), and its mirror image the opposite.
    #[test]
    fn a_split_normal_has_its_closed_form_skewness_and_its_mirror_the_opposite() {
        use std::f64::consts::PI;
        let (s1, s2) = (0.8, 1.3);
        let split = move |c: f64| (-0.5 * (c / if c < 0.0 { s1 } else { s2 }).powi(2)).exp();
        let d = s2 - s1;
        let expected = (2.0 / PI).sqrt() * d * ((4.0 / PI - 1.0) * d * d + s1 * s2)
            / ((1.0 - 2.0 / PI) * d * d + s1 * s2).powf(1.5);
        let shape = PdfShape::of(&centres(), &histogram(split, 1e9)).unwrap();
        assert!((shape.skewness / expected - 1.0).abs() < 0.01, "{} against {expected}", shape.skewness);
        let mirror = PdfShape::of(&centres(), &histogram(|c| split(-c), 1e9)).unwrap();
        assert!((mirror.skewness + shape.skewness).abs() < 1e-9);
    }

    #[test]
    fn nothing_to_measure_gives_none() {
        let c = centres();
        assert_eq!(PdfShape::of(&c, &vec![0.0; 160]), None);
        let mut one = vec![0.0; 160];
        one[80] = 5.0;
        assert_eq!(PdfShape::of(&c, &one), None, "one bin has no spread");
        // Two bins: moments, but too few bins for an exponent.
        one[81] = 5.0;
        let shape = PdfShape::of(&c, &one).unwrap();
        assert_eq!((shape.exponent, shape.tail_exponent), (None, None));
        // A pdf that rises with |c| is no stretched exponential.
        assert_eq!(fit_exponent(&c, &c.iter().map(|x| 1.0 + x * x).collect::<Vec<_>>(), 0.0), None);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// A stretched exponential's own exponent comes back from whole counts of a
        /// million draws or more (the paper's runs pool 1e7 to 3e8), over the whole pdf
        /// and over its tails.
        #[test]
        fn the_exponent_of_a_stretched_exponential_comes_back(beta in 0.8f64..2.6, samples in 1e6f64..1e10) {
            let counts = histogram(stretched(beta), samples);
            let whole = fit_exponent(&centres(), &counts, 0.0).expect("a fit");
            prop_assert!((whole - beta).abs() <= 0.03, "whole pdf: {whole} for {beta}");
            let tail = fit_exponent(&centres(), &counts, PdfShape::TAIL_FROM).expect("a tail fit");
            prop_assert!((tail - beta).abs() <= 0.06, "tails: {tail} for {beta}");
            // Symmetric: no skewness.
            let shape = PdfShape::of(&centres(), &counts).unwrap();
            prop_assert!(shape.skewness.abs() < 1e-3, "{shape:?}");
        }
    }
}
