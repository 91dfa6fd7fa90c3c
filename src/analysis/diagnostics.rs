//! In-run diagnostics (physics.md §10): the collision log tagged by what collided, the
//! pooled velocity-fluctuation histogram, and the sample written to each time-series row.
//!
//! A `Diagnostics` only reads the simulation, so a run's trajectory is the same with
//! or without it. Its accumulators are part of the checkpoint, and its per-particle
//! contact lists are rebuilt from the contact history on restore, so a resumed run
//! continues every histogram exactly.

use crate::analysis::fits::PdfShape;
use crate::analysis::{self, Agglomerates, ImpactHistogram, VelocityMoments};
use crate::scene::DiagnosticsSpec;
use crate::sim::history::PairKey;
use crate::sim::history::StepEvents;
use crate::sim::StepView;
use rkyv::{Archive, Deserialize, Serialize};

/// Edge of the fluctuation histogram in units of the instantaneous √T_i.
pub const FLUCTUATION_RANGE: f64 = 8.0;
/// Bins of the fluctuation histogram (0.1 √T_i wide).
pub const FLUCTUATION_BINS: usize = 160;

/// Velocity fluctuations c = v'_i/√T_i(t) pooled over samples, per direction, in linear
/// bins over ±`range` (physics.md §10.4). Scaling by the instantaneous √T_i puts every
/// sample on one axis; the paper scales by the time-averaged ⟨T_i⟩, the same when T_i
/// fluctuates little (said in the analysis output).
#[derive(Archive, Serialize, Deserialize, Clone, Debug, PartialEq)]
pub struct FluctuationHistogram {
    pub range: f64,
    /// Counts per bin, per direction x, y, z.
    pub counts: [Vec<u64>; 3],
    /// Fluctuations below −range, per direction.
    pub below: [u64; 3],
    /// Fluctuations at or above +range, per direction.
    pub above: [u64; 3],
}

impl Default for FluctuationHistogram {
    fn default() -> Self {
        Self {
            range: FLUCTUATION_RANGE,
            counts: std::array::from_fn(|_| vec![0; FLUCTUATION_BINS]),
            below: [0; 3],
            above: [0; 3],
        }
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
                if p < 0.0 {
                    self.below[a] += 1;
                } else if p < bins {
                    self.counts[a][p as usize] += 1;
                } else {
                    self.above[a] += 1;
                }
            }
        }
    }

    /// Every fluctuation counted along `axis`, both tails included.
    #[must_use]
    pub fn samples(&self, axis: usize) -> u64 {
        self.counts[axis].iter().sum::<u64>() + self.below[axis] + self.above[axis]
    }

    /// Probability density per unit c of direction `axis`, normalised over all samples
    /// (those outside the range included), so it integrates to at most 1.
    #[must_use]
    pub fn density(&self, axis: usize) -> Vec<f64> {
        let total = self.samples(axis);
        let norm = if total == 0 { 0.0 } else { 1.0 / (total as f64 * self.width()) };
        self.counts[axis].iter().map(|&c| c as f64 * norm).collect()
    }

    /// The shape of direction `axis`'s pdf (skewness, flatness, stretched-exponential
    /// exponents) from its bins; the few fluctuations beyond ±`range` are left out.
    #[must_use]
    pub fn shape(&self, axis: usize) -> Option<PdfShape> {
        let centres: Vec<f64> = (0..self.bins()).map(|k| self.centre(k)).collect();
        PdfShape::of(&centres, &self.density(axis))
    }
}

/// Impact histograms of all collisions and of the two tagged kinds (physics.md §10.3).
#[derive(Archive, Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct ImpactSet {
    pub all: ImpactHistogram,
    /// Both partners singlets (no bonds) at impact.
    pub singlet_singlet: ImpactHistogram,
    /// One partner a singlet, the other in a doublet.
    pub singlet_doublet: ImpactHistogram,
}

/// What collided, from the bond graph at the moment of impact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CollisionKind {
    SingletSinglet,
    SingletDoublet,
    /// Anything involving a triplet or larger, or two agglomerates.
    Other,
}

/// The accumulators a checkpoint carries (everything else is rebuilt from the state).
#[derive(Archive, Serialize, Deserialize, Clone, Debug, Default, PartialEq)]
pub struct DiagnosticsState {
    /// Every collision since the run began.
    pub totals: ImpactSet,
    /// Collisions whose onset lies in the steady window (t ≥ `average_from`).
    pub window: ImpactSet,
    /// Fluctuations pooled over the samples in the steady window.
    pub fluctuations: FluctuationHistogram,
    /// Samples taken in the steady window.
    pub window_samples: u64,
}

/// One time-series sample of the diagnostics (physics.md §10).
#[derive(Clone, Debug, PartialEq)]
pub struct Sample {
    /// Heterogeneity index, None when the box is not a whole number of bins.
    pub heterogeneity: Option<f64>,
    pub agglomerates: Agglomerates,
    pub moments: VelocityMoments,
}

/// In-run diagnostics of one simulation.
#[derive(Clone, Debug)]
pub struct Diagnostics {
    spec: DiagnosticsSpec,
    pub state: DiagnosticsState,
    /// Active contacts of each id: (partner id, onset time) — the bond graph's adjacency.
    partners: Vec<Vec<(u64, f64)>>,
    events: Vec<(f64, bool, PairKey, f64)>,
    visit: Vec<u64>,
}

impl Diagnostics {
    /// Diagnostics taken by `spec` of a simulation standing at `step`, with empty
    /// accumulators.
    #[must_use]
    pub fn new(step: &StepView, spec: DiagnosticsSpec) -> Self {
        Self::restored(step, spec, DiagnosticsState::default())
    }

    /// Diagnostics continuing `state`; the bond graph is rebuilt from `step`'s contacts.
    #[must_use]
    pub fn restored(step: &StepView, spec: DiagnosticsSpec, state: DiagnosticsState) -> Self {
        let mut partners = vec![Vec::new(); step.particles.len()];
        for (&(a, b), record) in step.history.iter() {
            partners[a as usize].push((b, record.onset_time));
            partners[b as usize].push((a, record.onset_time));
        }
        Self { spec, state, partners, events: Vec::new(), visit: Vec::new() }
    }

    /// Logs the collisions of `sim`'s last step (call after every `Simulation::step`).
    ///
    /// Contact ends and onsets are replayed in time order (ends first at equal times: a
    /// pair that separated at t is no longer touching at t), so each impact is tagged
    /// with the bond graph as it stood at its own onset, also when one call covers the
    /// DEM sub-steps of a fluid step.
    pub fn observe(&mut self, events: &StepEvents) {
        if events.began.is_empty() && events.ended.is_empty() {
            return;
        }
        self.events.clear();
        for e in &events.ended {
            self.events.push((e.record.onset_time + e.duration, false, e.pair, 0.0));
        }
        for (key, record) in &events.began {
            self.events.push((record.onset_time, true, *key, record.impact_speed));
        }
        self.events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let events = std::mem::take(&mut self.events);
        for &(time, began, (a, b), speed) in &events {
            if began {
                let kind = self.kind(a, b, time);
                self.record(kind, speed, time);
                self.partners[a as usize].push((b, time));
                self.partners[b as usize].push((a, time));
            } else {
                for (me, other) in [(a, b), (b, a)] {
                    let list = &mut self.partners[me as usize];
                    if let Some(k) = list.iter().position(|&(p, _)| p == other) {
                        list.swap_remove(k);
                    }
                }
            }
        }
        self.events = events;
    }

    fn record(&mut self, kind: CollisionKind, speed: f64, time: f64) {
        let add = |set: &mut ImpactSet| {
            set.all.add(speed);
            match kind {
                CollisionKind::SingletSinglet => set.singlet_singlet.add(speed),
                CollisionKind::SingletDoublet => set.singlet_doublet.add(speed),
                CollisionKind::Other => {}
            }
        };
        add(&mut self.state.totals);
        if time >= self.spec.average_from {
            add(&mut self.state.window);
        }
    }

    /// The kind of a collision of `a` and `b` at `time`.
    #[must_use]
    pub fn kind(&mut self, a: u64, b: u64, time: f64) -> CollisionKind {
        match (self.component_size(a, time), self.component_size(b, time)) {
            (1, 1) => CollisionKind::SingletSinglet,
            (1, 2) | (2, 1) => CollisionKind::SingletDoublet,
            _ => CollisionKind::Other,
        }
    }

    /// Size of `id`'s agglomerate at `time`, counted up to 3 (3 means "3 or more").
    fn component_size(&mut self, id: u64, time: f64) -> usize {
        let bond_time = self.spec.bond_time;
        self.visit.clear();
        self.visit.push(id);
        let mut next = 0;
        while next < self.visit.len() && self.visit.len() < 3 {
            let here = self.visit[next];
            next += 1;
            for &(partner, onset) in &self.partners[here as usize] {
                if time - onset > bond_time && !self.visit.contains(&partner) {
                    self.visit.push(partner);
                }
            }
        }
        self.visit.len().min(3)
    }

    /// Takes a time-series sample of `sim`, pooling its fluctuations when in the window.
    pub fn sample(&mut self, step: &StepView) -> Sample {
        let q = step.particles;
        let heterogeneity =
            analysis::heterogeneity_index((&q.x, &q.y, &q.z), step.box_size, self.spec.bin).ok().map(|h| h.d);
        let bonds = analysis::bonded_contacts(step.history, step.clock.time, self.spec.bond_time);
        let agglomerates = analysis::agglomerates(q.len(), bonds);
        let moments = analysis::velocity_moments(&q.vx, &q.vy, &q.vz, &step.slots_by_id);
        if step.clock.time >= self.spec.average_from {
            self.state.fluctuations.add([&q.vx, &q.vy, &q.vz], &moments);
            self.state.window_samples += 1;
        }
        Sample { heterogeneity, agglomerates, moments }
    }

    /// The CSV of the window's tagged impact histograms (`impacts.csv` of a run): first
    /// row the underflow below 0.01 cm/s, last the overflow.
    #[must_use]
    pub fn impacts_csv(&self) -> String {
        let w = &self.state.window;
        let header = ["v_low [m/s]", "v_high [m/s]", "all", "singlet_singlet", "singlet_doublet"].map(String::from);
        let row = |lo: f64, hi: f64, f: &dyn Fn(&ImpactHistogram) -> u64| {
            [format!("{lo:.9e}"), format!("{hi:.9e}")]
                .into_iter()
                .chain([&w.all, &w.singlet_singlet, &w.singlet_doublet].map(|h| f(h).to_string()))
                .collect::<Vec<_>>()
        };
        let mut rows = vec![header.to_vec(), row(0.0, w.all.min, &|h| h.underflow)];
        for k in 0..w.all.bins() {
            rows.push(row(w.all.edge(k), w.all.edge(k + 1), &|h| h.counts[k]));
        }
        rows.push(row(w.all.max, f64::INFINITY, &|h| h.overflow));
        csv_text(rows)
    }

    /// The CSV of the pooled velocity-fluctuation pdfs (`fluctuations.csv` of a run): c = v'/√T_i
    /// in bins 0.1 wide, the first row counting c < −8, the last c ≥ 8; the counts of a
    /// column sum to the samples of that direction (particles times snapshots).
    #[must_use]
    pub fn fluctuations_csv(&self) -> String {
        let f = &self.state.fluctuations;
        let header = ["c_low", "c_high", "x", "y", "z"].map(String::from).to_vec();
        let row = |lo: f64, hi: f64, counts: [u64; 3]| {
            [format!("{lo:.9e}"), format!("{hi:.9e}")].into_iter().chain(counts.map(|c| c.to_string())).collect()
        };
        let mut rows = vec![header, row(f64::NEG_INFINITY, -f.range, f.below)];
        for k in 0..f.bins() {
            let lo = f.centre(k) - 0.5 * f.width();
            rows.push(row(lo, lo + f.width(), [0, 1, 2].map(|a| f.counts[a][k])));
        }
        rows.push(row(f.range, f64::INFINITY, f.above));
        csv_text(rows)
    }
}

/// Records as CSV text, quoted where a field needs it.
fn csv_text(records: impl IntoIterator<Item = Vec<String>>) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    for record in records {
        w.write_record(&record).expect("writing CSV to memory cannot fail");
    }
    String::from_utf8(w.into_inner().expect("flushing to memory cannot fail")).expect("the fields are UTF-8")
}
