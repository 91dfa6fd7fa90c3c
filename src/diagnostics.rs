//! In-run diagnostics (physics.md §10): the collision log tagged by what collided, the
//! pooled velocity-fluctuation histogram, and the sample written to each time-series row.
//!
//! A `Diagnostics` only reads the simulation, so a run's trajectory is the same with
//! or without it. Its accumulators are part of the checkpoint, and its per-particle
//! contact lists are rebuilt from the contact history on restore, so a resumed run
//! continues every histogram exactly.

use crate::analysis::{self, Agglomerates, ImpactHistogram, VelocityMoments};
use crate::history::{ContactRecord, PairKey};
use crate::sim::Simulation;

/// Edge of the fluctuation histogram in units of the instantaneous √T_i.
pub const FLUCTUATION_RANGE: f64 = 8.0;
/// Bins of the fluctuation histogram (0.1 √T_i wide).
pub const FLUCTUATION_BINS: usize = 160;

/// Velocity fluctuations c = v'_i/√T_i(t) pooled over samples, per direction, in linear
/// bins over ±`range` (physics.md §10.4). Scaling by the instantaneous √T_i puts every
/// sample on one axis; the paper scales by the time-averaged ⟨T_i⟩, the same when T_i
/// fluctuates little (said in the analysis output).
#[derive(Clone, Debug, PartialEq)]
pub struct FluctuationHistogram {
    pub range: f64,
    /// Counts per bin, per direction x, y, z.
    pub counts: [Vec<u64>; 3],
    /// Fluctuations beyond ±range, per direction.
    pub outside: [u64; 3],
}

impl Default for FluctuationHistogram {
    fn default() -> Self {
        Self { range: FLUCTUATION_RANGE, counts: std::array::from_fn(|_| vec![0; FLUCTUATION_BINS]), outside: [0; 3] }
    }
}

impl FluctuationHistogram {
    /// Number of bins.
    #[must_use]
    pub fn bins(&self) -> usize {
        self.counts[0].len()
    }

    /// Bin width in units of √T_i.
    #[must_use]
    pub fn width(&self) -> f64 {
        2.0 * self.range / self.bins() as f64
    }

    /// Centre of bin k in units of √T_i.
    #[must_use]
    pub fn centre(&self, k: usize) -> f64 {
        -self.range + (k as f64 + 0.5) * self.width()
    }

    /// Adds one snapshot's fluctuations about `moments` (directions with T_i = 0 are skipped).
    pub fn add(&mut self, velocity: [&[f64]; 3], moments: &VelocityMoments) {
        let bins = self.bins() as f64;
        for a in 0..3 {
            let t = moments.temperature[a];
            if !(t > 0.0) {
                continue;
            }
            let scale = 1.0 / t.sqrt();
            for &v in velocity[a] {
                let p = ((v - moments.mean[a]) * scale + self.range) / (2.0 * self.range) * bins;
                if (0.0..bins).contains(&p) {
                    self.counts[a][p as usize] += 1;
                } else {
                    self.outside[a] += 1;
                }
            }
        }
    }

    /// Probability density per unit c of direction `axis`, normalised over all samples
    /// (those outside the range included), so it integrates to at most 1.
    #[must_use]
    pub fn density(&self, axis: usize) -> Vec<f64> {
        let total = self.counts[axis].iter().sum::<u64>() + self.outside[axis];
        let norm = if total == 0 { 0.0 } else { 1.0 / (total as f64 * self.width()) };
        self.counts[axis].iter().map(|&c| c as f64 * norm).collect()
    }
}

/// Impact histograms of all collisions and of the two tagged kinds (physics.md §10.3).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ImpactSet {
    pub all: ImpactHistogram,
    /// Both partners singlets (no bonds) at impact.
    pub singlet_singlet: ImpactHistogram,
    /// One partner a singlet, the other in a doublet.
    pub singlet_doublet: ImpactHistogram,
}
