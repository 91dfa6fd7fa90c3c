//! What `riser analyze` knows about one run: its time series, time averages over the
//! steady window, pooled histograms and the Eq. 1 prediction, read from a run directory.

use crate::analysis::PsiModel;
use crate::diagnostics::{FluctuationHistogram, ImpactSet};
use std::path::PathBuf;

/// A time average with its block-averaging standard error (NaN when there are too few
/// samples for blocks).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Average {
    pub mean: f64,
    pub stderr: f64,
}

/// The diagnostic columns of a run's time series (one entry per row; D is NaN where it
/// was not defined).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Simulated time [s].
    pub time: Vec<f64>,
    /// Heterogeneity index D.
    pub d: Vec<f64>,
    /// Fraction of particles in agglomerates A.
    pub a: Vec<f64>,
    /// Mean agglomerate size a.
    pub mean_size: Vec<f64>,
    /// Granular temperature T_x, T_y, T_z [m²/s²].
    pub temperature: [Vec<f64>; 3],
    /// Domain-mean particle velocity ⟨v_x⟩, ⟨v_y⟩, ⟨v_z⟩ [m/s].
    pub velocity: [Vec<f64>; 3],
}

/// One run, analysed.
#[derive(Clone, Debug)]
pub struct RunReport {
    /// The scene's name.
    pub name: String,
    pub dir: PathBuf,
    /// Box width W in particle diameters (x edge / d).
    pub width_d: f64,
    /// Granular Bond number Bo = F_c/(m g) (0 without cohesion or gravity).
    pub bond_number: f64,
    /// Particle diameter [m].
    pub diameter: f64,
    /// Steady window [s]: from the scene's `average_from` to the last row.
    pub window: (f64, f64),
    /// Time-series rows inside the window.
    pub samples: usize,
    pub series: Series,
    pub d: Average,
    pub a: Average,
    pub mean_size: Average,
    pub temperature: [Average; 3],
    pub velocity: [Average; 3],
    /// Collisions whose onset lies in the window.
    pub impacts: ImpactSet,
    /// Velocity fluctuations pooled over the window's samples.
    pub fluctuations: FluctuationHistogram,
    /// Critical speeds used for ψ_a and ψ_b [m/s].
    pub v_a_crit: f64,
    pub v_b_crit: f64,
    /// ψ_a, ψ_b and Eq. 1 from `impacts.all`; None when no collision fell in the window.
    pub model: Option<PsiModel>,
}
