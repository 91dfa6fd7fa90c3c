//! The paper's diagnostics (physics.md §10): heterogeneity index, agglomerates, granular
//! temperatures, the impact-velocity distribution and the doublet-balance model (Eq. 1),
//! plus block averaging for time series.
//!
//! Everything here is a pure function of its arguments: no I/O, no global state, and no
//! hash-map iteration. Sums over particles run in the order the caller gives (pass
//! `Simulation::slots_by_id()` for id order), sums over bins in bin order and sums over
//! contacts in key order, so every result is reproducible bit for bit.

use crate::sim::history::ContactHistory;
use std::collections::BTreeMap;
use std::fmt;

/// Critical contact duration after which a contact counts as a bond [s] (physics.md §10.2).
pub const T_C_CRIT: f64 = 59e-6;
/// Agglomeration velocity of singlet–singlet collisions, 0.594 cm/s [m/s] (physics.md §8.1).
pub const V_A_CRIT: f64 = 0.594e-2;
/// Breakage velocity of singlet–doublet collisions, 8.0 cm/s [m/s] (physics.md §8.2).
pub const V_B_CRIT: f64 = 8.0e-2;
/// Singlet–singlet collision cross-section s₁₁ in units of d² (π d², physics.md §10.3).
pub const S11_OVER_D2: f64 = std::f64::consts::PI;
/// Singlet–doublet collision cross-section s₁₂ in units of d² (4.66 d², physics.md §10.3).
pub const S12_OVER_D2: f64 = 4.66;

/// What can go wrong in a diagnostic.
#[derive(Clone, Debug, PartialEq)]
pub enum AnalysisError {
    /// The bin side is not a positive finite length.
    InvalidBin { bin: f64 },
    /// A box edge is not a positive finite length.
    InvalidBox { axis: usize, length: f64 },
    /// A box edge is not a whole number of bins (within 1e-9 relative).
    BoxNotMultipleOfBin { axis: usize, length: f64, bin: f64, ratio: f64 },
    /// The position columns differ in length.
    ColumnLengths { x: usize, y: usize, z: usize },
    /// A statistic over particles was asked for with no particles.
    NoParticles,
    /// A particle position is NaN or infinite.
    NonFinitePosition { index: usize, position: [f64; 3] },
    /// A histogram range or bin count that cannot be used.
    InvalidHistogram { min: f64, max: f64, bins: usize },
    /// Two histograms with different binning cannot be merged.
    HistogramMismatch { left: (f64, f64, usize), right: (f64, f64, usize) },
    /// The impact histogram holds no impacts, so ψ_a and ψ_b are undefined.
    EmptyHistogram,
    /// A critical speed that is not positive and finite.
    InvalidCriticalSpeed { name: &'static str, value: f64 },
}

impl fmt::Display for AnalysisError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::InvalidBin { bin } => write!(f, "bin side {bin:e} m must be positive and finite"),
            Self::InvalidBox { axis, length } => {
                write!(f, "box edge {} = {length:e} m must be positive and finite", axis_name(*axis))
            }
            Self::BoxNotMultipleOfBin { axis, length, bin, ratio } => write!(
                f,
                "box edge {} = {length:e} m is not a whole number of bins of side {bin:e} m \
                 (ratio {ratio}; must be an integer within 1e-9 relative)",
                axis_name(*axis)
            ),
            Self::ColumnLengths { x, y, z } => {
                write!(f, "position columns differ in length: x {x}, y {y}, z {z}")
            }
            Self::NoParticles => write!(f, "no particles: the statistic is undefined"),
            Self::NonFinitePosition { index, position } => {
                write!(f, "particle at index {index} has a non-finite position {position:?}")
            }
            Self::InvalidHistogram { min, max, bins } => write!(
                f,
                "histogram range {min:e}..{max:e} m/s with {bins} bins is invalid \
                 (need 0 < min < max, both finite, and at least one bin)"
            ),
            Self::HistogramMismatch { left, right } => write!(
                f,
                "cannot merge histograms with different binning: {:e}..{:e} m/s in {} bins vs {:e}..{:e} m/s in {} bins",
                left.0, left.1, left.2, right.0, right.1, right.2
            ),
            Self::EmptyHistogram => write!(f, "the impact histogram is empty: ψ_a and ψ_b are undefined"),
            Self::InvalidCriticalSpeed { name, value } => {
                write!(f, "critical speed {name} = {value:e} m/s must be positive and finite")
            }
        }
    }
}

impl std::error::Error for AnalysisError {}

fn axis_name(axis: usize) -> &'static str {
    ["x", "y", "z"].get(axis).copied().unwrap_or("?")
}

// ---------------------------------------------------------------------------------------
// Heterogeneity index
// ---------------------------------------------------------------------------------------

/// The heterogeneity index of one snapshot and its ingredients (number densities in 1/m³).
#[derive(Clone, Debug, PartialEq)]
pub struct Heterogeneity {
    /// D = (σ − σ_p)/μ.
    pub d: f64,
    /// Population standard deviation of the bin number densities.
    pub sigma: f64,
    /// Random-placement (Poisson) reference σ_p = sqrt(N/(l³ V)).
    pub sigma_p: f64,
    /// Mean bin number density, N/V.
    pub mu: f64,
    /// Bins along x, y and z.
    pub bins: [usize; 3],
}

/// Heterogeneity index D = (σ − σ_p)/μ over cubic bins of side `bin` (physics.md §10.1, Fessler et al. 1994).
///
/// Particles are binned by `floor(x n / L)` taken periodically, so a position exactly on
/// the far face `L` (or anywhere outside the box) falls in its periodic image. The bin
/// volume is taken as V/(number of bins), which equals `bin`³ within the allowed 1e-9.
///
/// # Errors
/// A non-positive bin or box edge, a box edge that is not a whole number of bins within
/// 1e-9 relative, columns of different length, no particles, or a non-finite position.
pub fn heterogeneity_index(
    positions: (&[f64], &[f64], &[f64]),
    box_size: [f64; 3],
    bin: f64,
) -> Result<Heterogeneity, AnalysisError> {
    let (x, y, z) = positions;
    if !(bin.is_finite() && bin > 0.0) {
        return Err(AnalysisError::InvalidBin { bin });
    }
    let mut bins = [0usize; 3];
    for (axis, &length) in box_size.iter().enumerate() {
        if !(length.is_finite() && length > 0.0) {
            return Err(AnalysisError::InvalidBox { axis, length });
        }
        let ratio = length / bin;
        let whole = ratio.round();
        if whole < 1.0 || (ratio - whole).abs() > 1e-9 * ratio {
            return Err(AnalysisError::BoxNotMultipleOfBin { axis, length, bin, ratio });
        }
        bins[axis] = whole as usize;
    }
    if x.len() != y.len() || x.len() != z.len() {
        return Err(AnalysisError::ColumnLengths { x: x.len(), y: y.len(), z: z.len() });
    }
    let n = x.len();
    if n == 0 {
        return Err(AnalysisError::NoParticles);
    }
    let total_bins = bins[0] * bins[1] * bins[2];
    let mut counts = vec![0u64; total_bins];
    for i in 0..n {
        let p = [x[i], y[i], z[i]];
        if !p.iter().all(|c| c.is_finite()) {
            return Err(AnalysisError::NonFinitePosition { index: i, position: p });
        }
        let mut index = [0usize; 3];
        for a in 0..3 {
            let cells = bins[a] as i64;
            index[a] = ((p[a] * bins[a] as f64 / box_size[a]).floor() as i64).rem_euclid(cells) as usize;
        }
        counts[(index[2] * bins[1] + index[1]) * bins[0] + index[0]] += 1;
    }
    // In counts: m = N/K, s² = mean_b (N_b − m)²; densities divide both by l³ = V/K.
    let volume = box_size[0] * box_size[1] * box_size[2];
    let bin_volume = volume / total_bins as f64;
    let mean_count = n as f64 / total_bins as f64;
    let sum_sq: f64 = counts.iter().map(|&c| (c as f64 - mean_count).powi(2)).sum();
    let sigma = (sum_sq / total_bins as f64).sqrt() / bin_volume;
    let mu = n as f64 / volume;
    let sigma_p = (n as f64 / (bin_volume * volume)).sqrt();
    Ok(Heterogeneity { d: (sigma - sigma_p) / mu, sigma, sigma_p, mu, bins })
}

// ---------------------------------------------------------------------------------------
// Agglomerates
// ---------------------------------------------------------------------------------------

/// Agglomerate statistics of one snapshot.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Agglomerates {
    /// A = (particles in components of size ≥ 2)/N (0 when N = 0).
    pub fraction_in_agglomerates: f64,
    /// a = (particles in agglomerates)/(number of agglomerates), 0 if there are none.
    pub mean_size: f64,
    /// Agglomerate size → number of agglomerates of that size.
    pub sizes: BTreeMap<usize, usize>,
    /// Number of agglomerates.
    pub count: usize,
}

impl Agglomerates {
    /// Particles that belong to an agglomerate.
    #[must_use]
    pub fn members(&self) -> usize {
        self.sizes.iter().map(|(size, count)| size * count).sum()
    }
}

/// Disjoint sets over 0..N with path compression and union by size (ties: lower root wins).
struct UnionFind {
    parent: Vec<usize>,
    size: Vec<usize>,
}

impl UnionFind {
    fn new(n: usize) -> Self {
        Self { parent: (0..n).collect(), size: vec![1; n] }
    }

    fn find(&mut self, mut i: usize) -> usize {
        let mut root = i;
        while self.parent[root] != root {
            root = self.parent[root];
        }
        while self.parent[i] != root {
            let next = self.parent[i];
            self.parent[i] = root;
            i = next;
        }
        root
    }

    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra == rb {
            return;
        }
        let (keep, absorb) = match self.size[ra].cmp(&self.size[rb]) {
            std::cmp::Ordering::Greater => (ra, rb),
            std::cmp::Ordering::Less => (rb, ra),
            std::cmp::Ordering::Equal => (ra.min(rb), ra.max(rb)),
        };
        self.parent[absorb] = keep;
        self.size[keep] += self.size[absorb];
    }
}

/// The connected components of the bond graph over ids 0..N.
fn bond_graph(particle_count: usize, bonds: impl Iterator<Item = (u64, u64)>) -> UnionFind {
    let mut sets = UnionFind::new(particle_count);
    for (a, b) in bonds {
        assert!(
            a < particle_count as u64 && b < particle_count as u64,
            "bond ({a}, {b}) names an id outside 0..{particle_count}"
        );
        sets.union(a as usize, b as usize);
    }
    sets
}

/// Agglomerates as connected components of size ≥ 2 of the bond graph over ids 0..N, by union-find (physics.md §10.2).
///
/// Bonds may come in any order and orientation; a self-bond `(i, i)` changes nothing.
///
/// # Panics
/// If a bond names an id ≥ `particle_count`.
#[must_use]
pub fn agglomerates(particle_count: usize, bonds: impl Iterator<Item = (u64, u64)>) -> Agglomerates {
    let sets = bond_graph(particle_count, bonds);
    let mut sizes = BTreeMap::new();
    let (mut count, mut members) = (0usize, 0usize);
    for i in 0..particle_count {
        if sets.parent[i] == i && sets.size[i] >= 2 {
            *sizes.entry(sets.size[i]).or_insert(0) += 1;
            count += 1;
            members += sets.size[i];
        }
    }
    Agglomerates {
        fraction_in_agglomerates: if particle_count == 0 { 0.0 } else { members as f64 / particle_count as f64 },
        mean_size: if count == 0 { 0.0 } else { members as f64 / count as f64 },
        sizes,
        count,
    }
}

/// Contacts in key order that are bonds at `time`: time − onset_time > `critical`, strictly (physics.md §10.2).
pub fn bonded_contacts(history: &ContactHistory, time: f64, critical: f64) -> impl Iterator<Item = (u64, u64)> + '_ {
    history.iter().filter(move |(_, record)| time - record.onset_time > critical).map(|(&key, _)| key)
}

// ---------------------------------------------------------------------------------------
// Granular temperature
// ---------------------------------------------------------------------------------------

/// Domain-mean velocity and granular temperatures per direction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct VelocityMoments {
    /// v̄_i = (1/N) Σ_p v_{p,i} [m/s].
    pub mean: [f64; 3],
    /// T_i = (1/N) Σ_p (v_{p,i} − v̄_i)² [m²/s²].
    pub temperature: [f64; 3],
}

/// Instantaneous domain-mean velocity and T_i = mean of (v_i − v̄_i)², summed in the given slot order (physics.md §10.4).
///
/// Pass the slots in id order (`Simulation::slots_by_id()`) and the result does not
/// depend on storage order, bit for bit. Two passes (mean, then deviations) keep the
/// temperature accurate when the mean is large. No slots: all zeros.
///
/// # Panics
/// If the velocity columns differ in length or a slot is out of range.
#[must_use]
pub fn velocity_moments(vx: &[f64], vy: &[f64], vz: &[f64], slots_in_id_order: &[u32]) -> VelocityMoments {
    assert!(
        vx.len() == vy.len() && vx.len() == vz.len(),
        "velocity columns differ in length: {}, {}, {}",
        vx.len(),
        vy.len(),
        vz.len()
    );
    if slots_in_id_order.is_empty() {
        return VelocityMoments::default();
    }
    let columns = [vx, vy, vz];
    let n = slots_in_id_order.len() as f64;
    let mut mean = [0.0; 3];
    for &k in slots_in_id_order {
        for a in 0..3 {
            mean[a] += columns[a][k as usize];
        }
    }
    mean = mean.map(|s| s / n);
    let mut temperature = [0.0; 3];
    for &k in slots_in_id_order {
        for a in 0..3 {
            let dv = columns[a][k as usize] - mean[a];
            temperature[a] += dv * dv;
        }
    }
    VelocityMoments { mean, temperature: temperature.map(|s| s / n) }
}

// ---------------------------------------------------------------------------------------
// Impact-velocity histogram
// ---------------------------------------------------------------------------------------

/// Default lower edge of the impact histogram, 0.01 cm/s [m/s].
pub const IMPACT_MIN: f64 = 1e-4;
/// Default upper edge of the impact histogram, 100 cm/s [m/s].
pub const IMPACT_MAX: f64 = 1.0;
/// Default number of bins (50 per decade).
pub const IMPACT_BINS: usize = 200;
/// Positions within this fraction of a bin of an edge are taken to be on the edge.
pub const EDGE_SNAP: f64 = 1e-9;

/// Histogram of normal impact speeds v_n, log-spaced between `min` and `max` (physics.md §10.3).
///
/// Bin k covers [edge(k), edge(k+1)) with edge(k) = min (max/min)^(k/bins). Speeds below
/// `min` (including zero and negative approach speeds) go to `underflow`, speeds at or
/// above `max` to `overflow`, NaN to `invalid` (not counted in `count()`). All fields are
/// plain fixed-width values so the histogram can be checkpointed as it is.
#[derive(rkyv::Archive, rkyv::Serialize, rkyv::Deserialize, Clone, Debug, PartialEq)]
pub struct ImpactHistogram {
    /// Lower edge of bin 0 [m/s].
    pub min: f64,
    /// Upper edge of the last bin [m/s].
    pub max: f64,
    /// Impacts per bin.
    pub counts: Vec<u64>,
    /// Impacts slower than `min`.
    pub underflow: u64,
    /// Impacts at or faster than `max`.
    pub overflow: u64,
    /// NaN speeds, kept out of every fraction.
    pub invalid: u64,
}

impl Default for ImpactHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl ImpactHistogram {
    /// The default binning: 200 bins from 1e-4 to 1 m/s (0.01 to 100 cm/s).
    #[must_use]
    pub fn new() -> Self {
        Self::with_range(IMPACT_MIN, IMPACT_MAX, IMPACT_BINS).expect("the default range is valid")
    }

    /// An empty histogram of `bins` log-spaced bins from `min` to `max` [m/s].
    ///
    /// # Errors
    /// Unless 0 < min < max, both finite, and bins ≥ 1.
    pub fn with_range(min: f64, max: f64, bins: usize) -> Result<Self, AnalysisError> {
        if !(min.is_finite() && max.is_finite() && min > 0.0 && max > min && bins >= 1) {
            return Err(AnalysisError::InvalidHistogram { min, max, bins });
        }
        Ok(Self { min, max, counts: vec![0; bins], underflow: 0, overflow: 0, invalid: 0 })
    }

    /// Number of bins.
    #[must_use]
    pub fn bins(&self) -> usize {
        self.counts.len()
    }

    /// Edge k (0 ≤ k ≤ bins) [m/s]: min (max/min)^(k/bins).
    #[must_use]
    pub fn edge(&self, k: usize) -> f64 {
        let (lo, hi) = (self.min.log10(), self.max.log10());
        10f64.powf(lo + (hi - lo) * k as f64 / self.bins() as f64)
    }

    /// Fractional bin coordinate of a positive speed, linear in log v (edge k ↦ k),
    /// snapped to the edge when within `EDGE_SNAP` of one.
    #[must_use]
    pub fn position(&self, speed: f64) -> f64 {
        let (lo, hi) = (self.min.log10(), self.max.log10());
        let p = (speed.log10() - lo) / (hi - lo) * self.bins() as f64;
        let edge = p.round();
        if (p - edge).abs() < EDGE_SNAP {
            edge
        } else {
            p
        }
    }

    /// Records one impact speed [m/s].
    pub fn add(&mut self, speed: f64) {
        if speed.is_nan() {
            self.invalid += 1;
        } else if speed <= 0.0 {
            self.underflow += 1;
        } else {
            let p = self.position(speed);
            if p < 0.0 {
                self.underflow += 1;
            } else if p >= self.bins() as f64 {
                self.overflow += 1;
            } else {
                self.counts[p as usize] += 1;
            }
        }
    }

    /// Adds another histogram's counts to this one.
    ///
    /// # Errors
    /// If the two differ in range or bin count.
    pub fn merge(&mut self, other: &Self) -> Result<(), AnalysisError> {
        if self.min != other.min || self.max != other.max || self.bins() != other.bins() {
            return Err(AnalysisError::HistogramMismatch {
                left: (self.min, self.max, self.bins()),
                right: (other.min, other.max, other.bins()),
            });
        }
        for (mine, theirs) in self.counts.iter_mut().zip(&other.counts) {
            *mine += theirs;
        }
        self.underflow += other.underflow;
        self.overflow += other.overflow;
        self.invalid += other.invalid;
        Ok(())
    }

    /// Impacts recorded, underflow and overflow included, NaN excluded.
    #[must_use]
    pub fn count(&self) -> u64 {
        self.underflow + self.overflow + self.counts.iter().sum::<u64>()
    }

    /// Splits the impacts at `speed`: (whole count below, whole count above, the bin the
    /// speed falls in with the fraction of its log-width below the speed).
    fn split(&self, speed: f64) -> (u64, u64, Option<(u64, f64)>) {
        let total = self.count();
        let p = if speed > 0.0 { self.position(speed) } else { f64::NEG_INFINITY };
        if p <= 0.0 {
            return (self.underflow, total - self.underflow, None);
        }
        if p >= self.bins() as f64 {
            return (total - self.overflow, self.overflow, None);
        }
        let k = p as usize;
        let below = self.underflow + self.counts[..k].iter().sum::<u64>();
        let above = self.overflow + self.counts[k + 1..].iter().sum::<u64>();
        (below, above, Some((self.counts[k], p - k as f64)))
    }

    /// Fraction of impacts slower than `speed`: ∫₀^v f dv_n (physics.md §10.3).
    ///
    /// Exact at bin edges; inside a bin its impacts are taken as spread uniformly in
    /// log v, so the bin contributes the fraction of its log-width below `speed`. At or
    /// below `min` this is the underflow fraction, at or above `max` everything but the
    /// overflow. 0 for an empty histogram; NaN for a NaN speed.
    #[must_use]
    pub fn fraction_below(&self, speed: f64) -> f64 {
        if speed.is_nan() {
            return f64::NAN;
        }
        let total = self.count();
        if total == 0 {
            return 0.0;
        }
        let (below, _, part) = self.split(speed);
        let partial = part.map_or(0.0, |(c, frac)| c as f64 * frac);
        (below as f64 + partial) / total as f64
    }

    /// Fraction of impacts at or faster than `speed`: ∫_v^∞ f dv_n (physics.md §10.3).
    ///
    /// The complement of `fraction_below`, computed directly so that small tails keep
    /// their precision; same interpolation and limits.
    #[must_use]
    pub fn fraction_above(&self, speed: f64) -> f64 {
        if speed.is_nan() {
            return f64::NAN;
        }
        let total = self.count();
        if total == 0 {
            return 0.0;
        }
        let (_, above, part) = self.split(speed);
        let partial = part.map_or(0.0, |(c, frac)| c as f64 * (1.0 - frac));
        (above as f64 + partial) / total as f64
    }
}

// ---------------------------------------------------------------------------------------
// The doublet-balance model (Eq. 1)
// ---------------------------------------------------------------------------------------

/// ψ_a, ψ_b and the agglomerate fraction they predict.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PsiModel {
    /// Fraction of impacts slower than v_a,crit.
    pub psi_a: f64,
    /// Fraction of impacts faster than v_b,crit.
    pub psi_b: f64,
    /// ⟨A⟩ = [1 + s₁₂ψ_b/(s₁₁ψ_a)]⁻¹.
    pub predicted_a: f64,
}

/// ψ_a = ∫₀^{v_a} f, ψ_b = ∫_{v_b}^∞ f and ⟨A⟩ = [1 + s₁₂ψ_b/(s₁₁ψ_a)]⁻¹ with s₁₂/s₁₁ = 4.66/π (Liu & Hrenya 2018 Eq. 1).
///
/// Evaluated as s₁₁ψ_a/(s₁₁ψ_a + s₁₂ψ_b). ψ_a = 0 means no collision can form a doublet,
/// so ⟨A⟩ = 0 (also when ψ_b = 0, where the formula is 0/0); ψ_a > 0 with ψ_b = 0 gives 1.
///
/// # Errors
/// An empty histogram, or a critical speed that is not positive and finite.
pub fn psi_model(histogram: &ImpactHistogram, v_a_crit: f64, v_b_crit: f64) -> Result<PsiModel, AnalysisError> {
    for (name, value) in [("v_a_crit", v_a_crit), ("v_b_crit", v_b_crit)] {
        if !(value.is_finite() && value > 0.0) {
            return Err(AnalysisError::InvalidCriticalSpeed { name, value });
        }
    }
    if histogram.count() == 0 {
        return Err(AnalysisError::EmptyHistogram);
    }
    let psi_a = histogram.fraction_below(v_a_crit);
    let psi_b = histogram.fraction_above(v_b_crit);
    Ok(PsiModel { psi_a, psi_b, predicted_a: doublet_balance(psi_a, psi_b) })
}

/// ⟨A⟩ = s₁₁ψ_a/(s₁₁ψ_a + s₁₂ψ_b), the doublet balance of Eq. 1; 0 when ψ_a = 0.
#[must_use]
pub fn doublet_balance(psi_a: f64, psi_b: f64) -> f64 {
    if psi_a == 0.0 {
        0.0
    } else {
        S11_OVER_D2 * psi_a / (S11_OVER_D2 * psi_a + S12_OVER_D2 * psi_b)
    }
}

/// Eq. 1 with each ψ from the collisions it is about: ψ_a from the singlet–singlet
/// impacts and ψ_b from the singlet–doublet impacts (the paper pools all collisions in
/// one f(v_n); the doublet balance itself speaks of these two kinds).
///
/// # Errors
/// Either histogram empty, or a critical speed that is not positive and finite.
pub fn psi_model_tagged(
    singlet_singlet: &ImpactHistogram,
    singlet_doublet: &ImpactHistogram,
    v_a_crit: f64,
    v_b_crit: f64,
) -> Result<PsiModel, AnalysisError> {
    let psi_a = psi_model(singlet_singlet, v_a_crit, v_b_crit)?.psi_a;
    let psi_b = psi_model(singlet_doublet, v_a_crit, v_b_crit)?.psi_b;
    Ok(PsiModel { psi_a, psi_b, predicted_a: doublet_balance(psi_a, psi_b) })
}

// ---------------------------------------------------------------------------------------
// Time averages
// ---------------------------------------------------------------------------------------

/// Mean and block-averaging standard error sqrt(Σ_b (m_b − m̄)²/(B(B−1))) over B equal contiguous blocks (Flyvbjerg & Petersen 1989).
///
/// With n samples each block holds ⌊n/B⌋; the first n mod B samples (the earliest, nearest
/// any transient) are dropped, and the mean is that of the samples kept. The error is
/// honest for correlated series when blocks are much longer than the correlation time.
/// None when B < 2 or there are fewer samples than blocks. NaN in, NaN out.
#[must_use]
pub fn block_average(samples: &[f64], blocks: usize) -> Option<(f64, f64)> {
    if blocks < 2 || samples.len() < blocks {
        return None;
    }
    let len = samples.len() / blocks;
    let kept = &samples[samples.len() - len * blocks..];
    let means: Vec<f64> = kept.chunks_exact(len).map(|c| c.iter().sum::<f64>() / len as f64).collect();
    let b = blocks as f64;
    let mean = means.iter().sum::<f64>() / b;
    let sum_sq: f64 = means.iter().map(|m| (m - mean).powi(2)).sum();
    Some((mean, (sum_sq / (b * (b - 1.0))).sqrt()))
}

/// Agglomerate label of every id 0..N: 0 for a particle in no agglomerate, otherwise
/// 1, 2, … numbering the agglomerates in order of their smallest id (physics.md §10.2).
///
/// # Panics
/// If a bond names an id ≥ `particle_count`.
#[must_use]
pub fn agglomerate_labels(particle_count: usize, bonds: impl Iterator<Item = (u64, u64)>) -> Vec<u32> {
    let mut sets = bond_graph(particle_count, bonds);
    let mut label_of_root = vec![0u32; particle_count];
    let mut next = 0u32;
    (0..particle_count)
        .map(|i| {
            let root = sets.find(i);
            if sets.size[root] < 2 {
                return 0;
            }
            if label_of_root[root] == 0 {
                next += 1;
                label_of_root[root] = next;
            }
            label_of_root[root]
        })
        .collect()
}
