//! Particle size distributions: `[particles.sizes]` turned into one diameter per particle.
//!
//! The diameters are fixed by the scene alone (no random draw): discrete sizes get
//! their counts by largest remainder, and a log-normal gets the N quantiles
//! d_k = F⁻¹((k + ½)/N) of the distribution cut to [min, max], so a sample of any size
//! has the distribution's shape without sampling noise. Ids run from the largest
//! particle to the smallest, the order random placement packs best in.

use super::raw::{FractionBasis, Length, Sizes};
use super::validate::DIAMETER_RANGE;
use super::{invalid, Number, SceneError};
use riser_kernels::drag::sphere_volume;

/// Largest ratio of the largest to the smallest diameter: the neighbour search covers
/// cells sized for the largest pair, so a small particle's search grows as the ratio
/// cubed.
pub const MAX_SIZE_RATIO: f64 = 20.0;

/// The particles' diameters, when they are not all the scene's `particles.diameter`.
#[derive(Clone, Debug, PartialEq)]
pub struct ParticleSizes {
    /// The distribution as the scene gave it, in SI (part of the physics hash).
    pub given: String,
    /// Diameter of each particle by id [m].
    pub diameters: std::sync::Arc<Vec<f64>>,
    pub smallest: f64,
    pub largest: f64,
}

impl ParticleSizes {
    /// Sizes of given diameters by id (non-empty, each in the valid range).
    pub(super) fn new(given: String, diameters: Vec<f64>) -> Self {
        let smallest = diameters.iter().copied().fold(f64::INFINITY, f64::min);
        let largest = diameters.iter().copied().fold(0.0, f64::max);
        Self { given, diameters: std::sync::Arc::new(diameters), smallest, largest }
    }

    /// Total solid volume [m³].
    #[must_use]
    pub fn solid_volume(&self) -> f64 {
        self.diameters.iter().map(|&d| sphere_volume(d)).sum()
    }
}

impl Shape {
    /// The distribution `[particles.sizes]` gives, lengths in units of `diameter` ("1.5 d").
    pub(super) fn parse(sizes: &Sizes, diameter: f64) -> Result<Self, SceneError> {
        let length = |field: &'static str, l: &Length| -> Result<f64, SceneError> {
            let v = l.to_metres(field, Some(diameter))?;
            let (lo, hi) = DIAMETER_RANGE;
            if v >= lo && v <= hi {
                Ok(v)
            } else {
                Err(invalid(field, l, format!("must be a diameter in [{lo:e}, {hi:e}] m")))
            }
        };
        let discrete = sizes.diameters.is_some() || sizes.fractions.is_some() || sizes.by.is_some();
        let log_normal = sizes.median.is_some() || sizes.sigma.is_some() || sizes.min.is_some() || sizes.max.is_some();
        match (discrete, log_normal) {
            (true, false) => discrete_shape(sizes, &length),
            (false, true) => log_normal_shape(sizes, &length),
            _ => Err(invalid(
                "particles.sizes",
                "(both or neither forms)",
                "give either `diameters`, `fractions` and `by` (discrete sizes) or `median`, `sigma`, `min` and `max` \
                 (a log-normal by number)",
            )),
        }
    }

    /// The diameters of `count` particles, refused when there are none or when they
    /// span more than [`MAX_SIZE_RATIO`].
    pub(super) fn particles(&self, count: usize) -> Result<ParticleSizes, SceneError> {
        if count == 0 {
            return Err(invalid(
                "particles.count",
                0,
                "a size distribution needs at least one particle (an empty box is `count = 0` without [particles.sizes])",
            ));
        }
        let sizes = ParticleSizes::new(self.describe(), self.diameters(count));
        if sizes.largest > sizes.smallest * MAX_SIZE_RATIO {
            return Err(invalid(
                "particles.sizes",
                format!("(diameters from {:e} to {:e} m)", sizes.smallest, sizes.largest),
                format!(
                    "the largest diameter may be at most {MAX_SIZE_RATIO} times the smallest (the neighbour search \
                     covers cells sized for the largest pair)"
                ),
            ));
        }
        Ok(sizes)
    }
}

/// A distribution before it is cut into particles.
pub(super) enum Shape {
    /// Diameters [m] largest first, number fractions summing to 1.
    Discrete { diameters: Vec<f64>, numbers: Vec<f64> },
    /// ln d normal with median `median` [m] and σ `sigma`, cut to [min, max] [m].
    LogNormal { median: f64, sigma: f64, min: f64, max: f64 },
}

fn discrete_shape(
    sizes: &Sizes,
    length: &dyn Fn(&'static str, &Length) -> Result<f64, SceneError>,
) -> Result<Shape, SceneError> {
    let (Some(given), Some(fractions), Some(by)) = (&sizes.diameters, &sizes.fractions, sizes.by) else {
        return Err(invalid(
            "particles.sizes",
            "(incomplete)",
            "discrete sizes need `diameters` (a list of lengths), `fractions` (one per diameter, summing to 1) and \
             `by = \"number\"` or `by = \"volume\"` (what the fractions count)",
        ));
    };
    if given.is_empty() || given.len() != fractions.len() {
        return Err(invalid(
            "particles.sizes.fractions",
            format!("({} fractions for {} diameters)", fractions.len(), given.len()),
            "give one fraction per diameter, at least one",
        ));
    }
    let mut diameters = Vec::with_capacity(given.len());
    for l in given {
        diameters.push(length("particles.sizes.diameters", l)?);
    }
    for &f in fractions {
        if !(f.is_finite() && f > 0.0) {
            return Err(invalid("particles.sizes.fractions", Number(f), "each fraction must be positive"));
        }
    }
    let sum: f64 = fractions.iter().sum();
    if (sum - 1.0).abs() > 1e-6 {
        return Err(invalid(
            "particles.sizes.fractions",
            format!("{fractions:?} (sum {sum})"),
            "the fractions must sum to 1 (within 1e-6)",
        ));
    }
    let mut numbers: Vec<f64> = match by {
        FractionBasis::Number => fractions.clone(),
        FractionBasis::Volume => diameters.iter().zip(fractions).map(|(&d, &f)| f / sphere_volume(d)).collect(),
    };
    let total: f64 = numbers.iter().sum();
    numbers.iter_mut().for_each(|n| *n /= total);
    // Largest first (stable, so equal diameters keep their order).
    let mut order: Vec<usize> = (0..diameters.len()).collect();
    order.sort_by(|&a, &b| diameters[b].total_cmp(&diameters[a]));
    Ok(Shape::Discrete {
        diameters: order.iter().map(|&k| diameters[k]).collect(),
        numbers: order.iter().map(|&k| numbers[k]).collect(),
    })
}

fn log_normal_shape(
    sizes: &Sizes,
    length: &dyn Fn(&'static str, &Length) -> Result<f64, SceneError>,
) -> Result<Shape, SceneError> {
    let (Some(median), Some(sigma), Some(min), Some(max)) = (&sizes.median, sizes.sigma, &sizes.min, &sizes.max) else {
        return Err(invalid(
            "particles.sizes",
            "(incomplete)",
            "a log-normal needs `median` (a length), `sigma` (of ln d, in (0, 2]) and the cut `min` and `max` \
             (lengths, min < median < max)",
        ));
    };
    let median = length("particles.sizes.median", median)?;
    let (min_given, max_given) = (min, max);
    let (min, max) = (length("particles.sizes.min", min)?, length("particles.sizes.max", max)?);
    if !(sigma > 0.0 && sigma <= 2.0) {
        return Err(invalid("particles.sizes.sigma", Number(sigma), "must be in (0, 2] (the σ of ln d)"));
    }
    if !(min < median) {
        return Err(invalid("particles.sizes.min", min_given, format!("must be below the median ({median:e} m)")));
    }
    if !(max > median) {
        return Err(invalid("particles.sizes.max", max_given, format!("must be above the median ({median:e} m)")));
    }
    Ok(Shape::LogNormal { median, sigma, min, max })
}

/// Quantiles of the mean-volume estimate of a log-normal (its error is far below the
/// one-particle rounding of the count).
const MEAN_VOLUME_QUANTILES: usize = 4096;

impl Shape {
    /// Mean particle volume by number [m³].
    pub(super) fn mean_volume(&self) -> f64 {
        match self {
            Self::Discrete { diameters, numbers } => {
                diameters.iter().zip(numbers).map(|(&d, &n)| n * sphere_volume(d)).sum()
            }
            Self::LogNormal { .. } => {
                let d = self.diameters(MEAN_VOLUME_QUANTILES);
                d.iter().map(|&d| sphere_volume(d)).sum::<f64>() / d.len() as f64
            }
        }
    }

    /// `count` diameters, largest first.
    fn diameters(&self, count: usize) -> Vec<f64> {
        match self {
            Self::Discrete { diameters, numbers } => {
                let counts = largest_remainder(numbers, count);
                diameters.iter().zip(counts).flat_map(|(&d, n)| std::iter::repeat_n(d, n)).collect()
            }
            &Self::LogNormal { median, sigma, min, max } => {
                let z = |d: f64| (d / median).ln() / sigma;
                let (lo, hi) = (normal_cdf(z(min)), normal_cdf(z(max)));
                (0..count)
                    .map(|k| {
                        let u = hi - (hi - lo) * (k as f64 + 0.5) / count as f64;
                        (median * (sigma * normal_quantile(u)).exp()).clamp(min, max)
                    })
                    .collect()
            }
        }
    }

    fn describe(&self) -> String {
        match self {
            Self::Discrete { diameters, numbers } => format!("discrete diameters={diameters:?} numbers={numbers:?}"),
            Self::LogNormal { median, sigma, min, max } => {
                format!("log_normal median={median:?} sigma={sigma:?} min={min:?} max={max:?}")
            }
        }
    }
}

/// Integer counts summing to `total` in proportion to `fractions` (summing to 1): the
/// floors, then one more to the largest remainders (the first on ties).
fn largest_remainder(fractions: &[f64], total: usize) -> Vec<usize> {
    let exact: Vec<f64> = fractions.iter().map(|f| f * total as f64).collect();
    let mut counts: Vec<usize> = exact.iter().map(|e| e.floor() as usize).collect();
    let mut order: Vec<usize> = (0..fractions.len()).collect();
    order.sort_by(|&a, &b| (exact[b] - exact[b].floor()).total_cmp(&(exact[a] - exact[a].floor())));
    let short = total.saturating_sub(counts.iter().sum());
    for &k in order.iter().cycle().take(short) {
        counts[k] += 1;
    }
    counts
}

/// Φ(z), the standard normal distribution function.
fn normal_cdf(z: f64) -> f64 {
    0.5 * libm::erfc(-z / std::f64::consts::SQRT_2)
}

/// Φ⁻¹(u) for u in (0, 1), by bisection on [`normal_cdf`] (to the last bit; a few
/// thousand particles' worth of erfc calls is nothing at scene load).
fn normal_quantile(u: f64) -> f64 {
    let (mut lo, mut hi) = (-40.0_f64, 40.0_f64);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if normal_cdf(mid) < u {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn largest_remainder_counts_sum_to_the_total_in_proportion() {
        assert_eq!(largest_remainder(&[0.5, 0.5], 3), vec![2, 1]);
        assert_eq!(largest_remainder(&[0.2, 0.3, 0.5], 10), vec![2, 3, 5]);
        let counts = largest_remainder(&[1.0 / 3.0; 3], 100);
        assert_eq!(counts.iter().sum::<usize>(), 100);
        assert!(counts.iter().all(|&c| c == 33 || c == 34));
    }

    #[test]
    fn normal_quantile_inverts_the_distribution_function() {
        for z in [-6.0, -2.5, -1.0, 0.0, 0.3, 1.96, 5.0] {
            assert!((normal_quantile(normal_cdf(z)) - z).abs() < 1e-9, "{z}");
        }
        assert!((normal_cdf(1.959963984540054) - 0.975).abs() < 1e-15);
    }

    #[test]
    fn log_normal_quantiles_have_the_median_and_stay_in_the_cut() {
        let shape = Shape::LogNormal { median: 1.0, sigma: 0.4, min: 0.1, max: 10.0 };
        let d = shape.diameters(1001);
        assert!(d.windows(2).all(|w| w[0] >= w[1]), "largest first");
        assert!((d[500] - 1.0).abs() < 1e-12, "the middle quantile is the median: {}", d[500]);
        // The sample's σ of ln d is the distribution's (cut at ±5.8σ, so barely changed).
        let mean = d.iter().map(|d| d.ln()).sum::<f64>() / 1001.0;
        let var = d.iter().map(|d| (d.ln() - mean).powi(2)).sum::<f64>() / 1001.0;
        assert!((var.sqrt() - 0.4).abs() < 0.01, "{}", var.sqrt());
        let cut = Shape::LogNormal { median: 1.0, sigma: 1.0, min: 0.8, max: 1.5 }.diameters(500);
        assert!(cut.iter().all(|&d| (0.8..=1.5).contains(&d)));
    }
}
