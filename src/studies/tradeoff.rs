//! `riser tradeoff`: what each accuracy knob buys. A scene is run at a ladder of
//! settings per knob; each setting's measures are compared with the most accurate
//! setting of its ladder (the reference), against what it costs.
//!
//! Two kinds of measure. Collision measures come from controlled binary collisions of
//! the setting's material and law (restitution at 5 and 50 cm/s, the capture speed
//! v_a,crit, the energy error of an elastic collision): deterministic, no noise. Bulk
//! measures come from running the scene itself for a short window from a common start
//! (its initial state, or a checkpoint of a developed run): ⟨D⟩, ⟨A⟩, ⟨T_x⟩, ⟨T_y⟩, ψ_a,
//! ψ_b, each with a standard error (block averaging; binomial for ψ), so a difference is
//! reported with its noise and not mistaken for bias.

use crate::analysis;
use crate::analysis::diagnostics::Diagnostics;
use crate::figures::{FigureError, TradeoffLadder, TradeoffPoint};
use crate::run::state::ArchivedSimState;
use crate::scene::{DiagnosticsSpec, GasSpec, NormalLawSpec};
use crate::sim::{SimError, Simulation};
use crate::studies::collision::{binary_collision, capture_speed, Outcome};
use crate::Scene;
use riser_kernels::gas::flow::Projection;

/// CPU time of this process so far [s], all threads (Linux: /proc/self/stat), so that a
/// setting's cost does not depend on what else the machine is running; elsewhere None.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the command name (which is in parentheses and may hold spaces).
    let rest = &stat[stat.rfind(')')? + 2..];
    let fields: Vec<&str> = rest.split(' ').collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    // The kernel reports in USER_HZ, 100 on every Linux configuration riser runs on.
    Some(ticks / 100.0)
}

/// An accuracy knob (named on the command line in kebab case: `fluid-dt`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum Knob {
    /// The DEM step, as a multiple of the scene's.
    Dt,
    /// Hertz, or a linear spring-dashpot with the same restitution and the Hertz
    /// collision time at a matching speed.
    Law,
    /// Young's modulus lowered, the step raised with the collision time (∝ E^{-2/5}).
    Softening,
    /// The Verlet skin (cost only: the trajectory does not depend on it).
    Skin,
    /// The fluid step.
    FluidDt,
    /// The pressure solver's relative residual.
    PressureTolerance,
    /// Multi-rate DEM (free flight in closed form) against full sub-stepping.
    Multirate,
    /// The gas pressure projection: physics.md §7.2's exact one (PCG) against the split
    /// one (one FFT solve per fluid step).
    Projection,
}

impl Knob {
    /// The knob's name on the command line and in the CSV (clap's, so the two agree).
    #[must_use]
    pub fn name(self) -> String {
        clap::ValueEnum::to_possible_value(&self).expect("every knob has a name").get_name().to_owned()
    }

    /// Every knob, in report order.
    pub const ALL: [Self; 8] = [
        Self::Dt,
        Self::Law,
        Self::Softening,
        Self::Skin,
        Self::FluidDt,
        Self::PressureTolerance,
        Self::Multirate,
        Self::Projection,
    ];
}

/// One rung of a knob's ladder: a label and the scene it makes.
#[derive(Clone, Debug)]
pub struct Setting {
    pub knob: Knob,
    pub label: String,
    pub scene: Scene,
}

/// The ladder of `knob` for `base`, most accurate first (the reference). Empty when the
/// knob does not apply (gas knobs without gas).
#[must_use]
pub fn ladder(knob: Knob, base: &Scene) -> Vec<Setting> {
    let mut out = Vec::new();
    let mut push = |label: String, scene: Scene| out.push(Setting { knob, label, scene });
    let fluid_dt = base.gas.map_or(f64::INFINITY, |g| g.dt);
    match knob {
        Knob::Dt => {
            for f in [0.5, 1.0, 2.0, 4.0, 8.0] {
                let mut s = base.clone();
                s.dt = base.dt * f;
                if s.dt <= fluid_dt {
                    push(
                        format!("{f}x ({:.3e} s, {:.0} steps per 1 m/s collision)", s.dt, s.steps_per_fast_collision()),
                        s,
                    );
                }
            }
        }
        Knob::Law => {
            push("hertz".into(), base.clone());
            for speed in [1.0, 0.05] {
                let mut s = base.clone();
                let t = base.collision_time(speed);
                s.normal_law =
                    NormalLawSpec::Linear { stiffness: base.linear_stiffness_matching(speed, base.restitution) };
                // Same steps per collision as the reference has at 1 m/s.
                s.dt = (base.dt * t / base.collision_time(1.0)).min(fluid_dt);
                push(format!("linear, t_c of Hertz at {speed} m/s (dt {:.3e} s)", s.dt), s);
            }
        }
        Knob::Softening => {
            if let NormalLawSpec::Hertz { youngs_modulus, poisson_ratio, damping } = base.normal_law {
                for f in [1.0, 0.3, 0.1, 0.01] {
                    let mut s = base.clone();
                    s.normal_law = NormalLawSpec::Hertz { youngs_modulus: youngs_modulus * f, poisson_ratio, damping };
                    s.dt = (base.dt * f.powf(-0.4)).min(fluid_dt);
                    push(format!("E x {f} ({:.2e} Pa, dt {:.3e} s)", youngs_modulus * f, s.dt), s);
                }
            }
        }
        Knob::Skin => {
            let d = base.diameter;
            for f in [0.5, 0.1, 0.25, 1.0, 2.0] {
                let mut s = base.clone();
                s.skin = f * d;
                push(format!("{f} d"), s);
            }
        }
        Knob::FluidDt => {
            if let Some(g) = base.gas {
                for f in [0.5, 1.0, 2.0, 4.0] {
                    let mut s = base.clone();
                    let mut gas = g;
                    gas.dt = g.dt * f;
                    s.gas = Some(gas);
                    s.dt = base.dt.min(gas.dt);
                    push(format!("{f}x ({:.2e} s)", gas.dt), s);
                }
            }
        }
        Knob::Multirate => {
            for on in [false, true] {
                let mut s = base.clone();
                s.multirate = on;
                push(if on { "on".into() } else { "off (every particle sub-stepped)".into() }, s);
            }
        }
        Knob::Projection => {
            if let Some(g) = base.gas {
                for (projection, what) in
                    [(Projection::Exact, "PCG, physics.md 7.2"), (Projection::Split, "one FFT solve")]
                {
                    let mut s = base.clone();
                    s.gas = Some(GasSpec { projection, ..g });
                    push(format!("{} ({what})", projection.name()), s);
                }
            }
        }
        Knob::PressureTolerance => {
            if let Some(g) = base.gas {
                for tol in [1e-10, 1e-8, 1e-6, 1e-4] {
                    let mut s = base.clone();
                    let mut gas = g;
                    gas.pressure_tolerance = tol;
                    s.gas = Some(gas);
                    push(format!("{tol:e}"), s);
                }
            }
        }
    }
    out
}

/// How a measure is compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Compare {
    /// Relative difference from the reference's value.
    Relative,
    /// The value is itself an error (e.g. energy error of an elastic collision).
    Absolute,
}

/// One measured quantity of one setting.
#[derive(Clone, Debug, PartialEq)]
pub struct Measure {
    pub name: &'static str,
    pub value: f64,
    /// Standard error (0 for deterministic measures, NaN if unknown).
    pub stderr: f64,
    pub compare: Compare,
}

/// One setting measured.
#[derive(Clone, Debug)]
pub struct Trial {
    pub setting: Setting,
    pub measures: Vec<Measure>,
    /// Wall time of the bulk window [s] (0 without one).
    pub wall: f64,
    /// CPU time of the bulk window, all threads [s] (0 without one; the wall time where
    /// the operating system does not tell).
    pub cpu: f64,
    pub particle_steps_per_second: f64,
    pub memory_bytes: usize,
    /// Cost relative to the reference: bulk CPU time when there is a bulk window, else
    /// DEM steps per simulated second.
    pub relative_cost: f64,
    /// Why the setting could not run, if it could not.
    pub failure: Option<String>,
}

/// Options of a trade-off study.
#[derive(Clone, Debug)]
pub struct Options {
    /// Simulated time of each bulk run [s]; 0 for collision measures only.
    pub window: f64,
    /// Relative tolerance of the recommendation.
    pub tolerance: f64,
    /// Set (by SIGINT, say) to stop the study: the setting under way is dropped and the
    /// study returns the trials it finished.
    pub stop: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl Options {
    fn stopped(&self) -> bool {
        self.stop.as_ref().is_some_and(|s| s.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// Collision measures of `scene`'s material and law.
fn collision_measures(scene: &Scene) -> Result<Vec<Measure>, SimError> {
    let mut m = Vec::new();
    let mut plain = scene.clone();
    plain.cohesion = None;
    for (name, speed) in [("restitution at 5 cm/s", 0.05), ("restitution at 50 cm/s", 0.5)] {
        let e = match binary_collision(&plain, speed, [1.0, 0.0, 0.0], 0.5)?.outcome {
            Outcome::Rebound { restitution, .. } => restitution,
            Outcome::Stuck => 0.0,
        };
        m.push(Measure { name, value: e, stderr: 0.0, compare: Compare::Relative });
    }
    let mut elastic = plain.clone();
    elastic.restitution = 1.0;
    if let Outcome::Rebound { restitution, .. } = binary_collision(&elastic, 0.5, [1.0, 0.0, 0.0], 0.5)?.outcome {
        m.push(Measure {
            name: "energy error of an elastic collision",
            value: (1.0 - restitution * restitution).abs(),
            stderr: 0.0,
            compare: Compare::Absolute,
        });
    }
    if scene.cohesion.is_some() {
        m.push(Measure {
            name: "v_a_crit",
            value: capture_speed(scene, 1e-4)?,
            stderr: 0.0,
            compare: Compare::Relative,
        });
    }
    Ok(m)
}

/// Runs `scene` for `window` from `start` (or its initial state) and returns the bulk
/// measures, the wall time, particle-steps/s and memory.
/// What a bulk run cost.
struct Cost {
    wall: f64,
    cpu: f64,
    rate: f64,
    memory: usize,
}

/// The bulk measures of a run of `options.window` from `start`; `None` when stopped.
fn bulk_measures(
    scene: &Scene,
    start: Option<&ArchivedSimState>,
    options: &Options,
) -> Result<Option<(Vec<Measure>, Cost)>, SimError> {
    let window = options.window;
    let mut sim = match start {
        Some(state) => state.restore(scene.clone())?,
        None => Simulation::new(scene.clone())?,
    };
    let t0 = sim.clock().time;
    // The window opens at the start: every bulk run pools from its first step.
    let spec = DiagnosticsSpec { average_from: t0, ..scene.diagnostics };
    let mut diagnostics = Diagnostics::new(&sim.view(), spec);
    let (mut d, mut a) = (Vec::new(), Vec::new());
    let mut t: [Vec<f64>; 3] = Default::default();
    let row_every = scene.output_interval;
    let mut next_row = t0 + row_every;
    // No spinning workers here: their polling would count as CPU time.
    let (steps0, clock, cpu0) = (sim.clock().step, std::time::Instant::now(), cpu_seconds());
    while sim.clock().time < t0 + window * (1.0 - 1e-12) {
        if options.stopped() {
            return Ok(None);
        }
        sim.step()?;
        diagnostics.observe(sim.events());
        if sim.clock().time >= next_row * (1.0 - 1e-12) {
            next_row += row_every;
            let s = diagnostics.sample(&sim.view());
            d.push(s.heterogeneity.unwrap_or(f64::NAN));
            a.push(s.agglomerates.fraction_in_agglomerates);
            for (samples, value) in t.iter_mut().zip(s.moments.temperature) {
                samples.push(value);
            }
        }
    }
    let wall = clock.elapsed().as_secs_f64();
    let cpu = match (cpu0, cpu_seconds()) {
        (Some(a), Some(b)) => b - a,
        _ => wall,
    };
    let rate = (sim.clock().step - steps0) as f64 * sim.particles().len() as f64 / wall.max(1e-9);
    let mut m = Vec::new();
    let [tx, ty, tz] = t;
    for (name, samples) in [("<D>", d), ("<A>", a), ("<T_x>", tx), ("<T_y>", ty), ("<T_z>", tz)] {
        let (mean, stderr) = analysis::block_average(&samples, 10).unwrap_or((f64::NAN, f64::NAN));
        m.push(Measure { name, value: mean, stderr, compare: Compare::Relative });
    }
    let impacts = &diagnostics.state.window.all;
    let n = impacts.count() as f64;
    if n > 0.0 {
        let psi_a = crate::analysis::formulas::agglomeration_speed(scene).map(|v| ("psi_a", impacts.fraction_below(v)));
        let psi_b = Some(("psi_b", impacts.fraction_above(scene.diagnostics.v_b_crit)));
        for (name, p) in [psi_a, psi_b].into_iter().flatten() {
            m.push(Measure { name, value: p, stderr: (p * (1.0 - p) / n).sqrt(), compare: Compare::Relative });
        }
    }
    Ok(Some((m, Cost { wall, cpu, rate, memory: sim.heap_bytes() })))
}

/// Runs every knob's ladder: each setting's collision measures, and with a window its
/// bulk measures. `notify` hears each setting as it starts (`[k/N]`, with the time left
/// estimated from the settings done); `on_trial` gets the study so far after each
/// setting, so a caller can write results as they come. Stops early, dropping the
/// setting under way, when `options.stop` is set.
pub fn study(
    base: &Scene,
    knobs: &[Knob],
    start: Option<&ArchivedSimState>,
    options: &Options,
    notify: &dyn Fn(&str),
    on_trial: &mut dyn FnMut(&[Vec<Trial>]),
) -> Vec<Vec<Trial>> {
    let ladders: Vec<Vec<Setting>> = knobs.iter().map(|&k| ladder(k, base)).collect();
    let total: usize = ladders.iter().map(Vec::len).sum();
    let began = std::time::Instant::now();
    let mut study: Vec<Vec<Trial>> = Vec::new();
    let mut done = 0;
    for settings in ladders {
        study.push(Vec::new());
        for setting in settings {
            if options.stopped() {
                return study;
            }
            let left = if done == 0 {
                String::new()
            } else {
                let per = began.elapsed().as_secs_f64() / done as f64;
                format!(" (about {:.0} s left)", per * (total - done) as f64)
            };
            notify(&format!("tradeoff [{}/{total}]: {} = {}{left}", done + 1, setting.knob.name(), setting.label));
            let mut row = Trial {
                setting: setting.clone(),
                measures: Vec::new(),
                wall: 0.0,
                cpu: 0.0,
                particle_steps_per_second: f64::NAN,
                memory_bytes: 0,
                relative_cost: f64::NAN,
                failure: None,
            };
            let mut stopped = false;
            let result = collision_measures(&setting.scene).and_then(|mut m| {
                if options.window > 0.0 {
                    match bulk_measures(&setting.scene, start, options)? {
                        Some((bulk, cost)) => {
                            m.extend(bulk);
                            row.wall = cost.wall;
                            row.cpu = cost.cpu;
                            row.particle_steps_per_second = cost.rate;
                            row.memory_bytes = cost.memory;
                        }
                        None => stopped = true,
                    }
                }
                Ok(m)
            });
            if stopped {
                return study;
            }
            match result {
                Ok(m) => row.measures = m,
                Err(e) => row.failure = Some(e.to_string()),
            }
            let rows = study.last_mut().expect("a ladder was pushed");
            let reference = rows.first().unwrap_or(&row);
            row.relative_cost = if options.window > 0.0 {
                row.cpu / reference.cpu
            } else {
                reference.setting.scene.dt / setting.scene.dt
            };
            rows.push(row);
            done += 1;
            on_trial(&study);
        }
    }
    study
}

/// Error of `m` against the reference measure `r`: (error, its standard error), both
/// relative to the reference's value for `Compare::Relative`.
#[must_use]
pub fn error(m: &Measure, r: Option<&Measure>) -> (f64, f64) {
    match (m.compare, r) {
        (Compare::Absolute, _) => (m.value, m.stderr),
        (Compare::Relative, Some(r)) => {
            let scale = r.value.abs();
            ((m.value - r.value).abs() / scale, (m.stderr.powi(2) + r.stderr.powi(2)).sqrt() / scale)
        }
        (Compare::Relative, None) => (f64::NAN, f64::NAN),
    }
}

/// The largest error of a setting over its measures, with that measure's standard
/// error (non-finite errors, from a reference value of 0, are left out).
#[must_use]
pub fn worst(row: &Trial, reference: &Trial) -> (f64, f64) {
    let mut worst = (0.0f64, 0.0f64);
    for m in &row.measures {
        let (e, s) = error(m, reference.measures.iter().find(|r| r.name == m.name));
        if e.is_finite() && e > worst.0 {
            worst = (e, if s.is_nan() { 0.0 } else { s });
        }
    }
    worst
}

/// The CSV of a study: one line per setting and measure (a failed setting: one line whose
/// measure is `failed: <why>`), quoted where a field needs it.
#[must_use]
pub fn csv(study: &[Vec<Trial>]) -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let header = [
        "knob",
        "setting",
        "measure",
        "value",
        "stderr",
        "error",
        "error_stderr",
        "wall [s]",
        "cpu [s]",
        "particle_steps_per_s [1/s]",
        "memory [bytes]",
        "relative_cost",
    ];
    w.write_record(header).expect("writing CSV to memory cannot fail");
    for rows in study {
        let Some(reference) = rows.first() else { continue };
        for row in rows {
            let mut line = |name: &str, value: f64, stderr: f64, e: f64, es: f64| {
                let record = [
                    row.setting.knob.name().to_string(),
                    row.setting.label.clone(),
                    name.to_string(),
                    format!("{value:.9e}"),
                    format!("{stderr:.3e}"),
                    format!("{e:.6e}"),
                    format!("{es:.3e}"),
                    format!("{:.3}", row.wall),
                    format!("{:.3}", row.cpu),
                    format!("{:.4e}", row.particle_steps_per_second),
                    row.memory_bytes.to_string(),
                    format!("{:.4}", row.relative_cost),
                ];
                w.write_record(&record).expect("writing CSV to memory cannot fail");
            };
            if let Some(f) = &row.failure {
                line(&format!("failed: {f}"), f64::NAN, f64::NAN, f64::NAN, f64::NAN);
            }
            for m in &row.measures {
                let (e, s) = error(m, reference.measures.iter().find(|r| r.name == m.name));
                line(m.name, m.value, m.stderr, e, s);
            }
        }
    }
    String::from_utf8(w.into_inner().expect("flushing to memory cannot fail")).expect("the fields are UTF-8")
}

/// The printed recommendation: per knob, the cheapest setting whose every measure is
/// within `tolerance` of the reference (or within two standard errors of it).
#[must_use]
pub fn recommendation(study: &[Vec<Trial>], tolerance: f64) -> String {
    let mut out = format!("Cheapest settings within {:.3}% of each ladder's reference:\n", 100.0 * tolerance);
    for rows in study {
        let Some(reference) = rows.first() else { continue };
        let knob = reference.setting.knob.name();
        let within = |row: &&Trial| {
            row.failure.is_none()
                && row.measures.iter().all(|m| {
                    let (e, s) = error(m, reference.measures.iter().find(|r| r.name == m.name));
                    let s = if s.is_nan() { 0.0 } else { s };
                    match m.compare {
                        Compare::Absolute => e <= tolerance + 2.0 * s,
                        Compare::Relative => e.is_nan() || e <= tolerance + 2.0 * s,
                    }
                })
        };
        let best = rows.iter().filter(within).min_by(|a, b| a.relative_cost.total_cmp(&b.relative_cost));
        match best {
            Some(row) => {
                let (e, s) = worst(row, reference);
                let unresolved: Vec<&str> = row
                    .measures
                    .iter()
                    .filter(|m| {
                        let (_, s) = error(m, reference.measures.iter().find(|r| r.name == m.name));
                        2.0 * s > tolerance
                    })
                    .map(|m| m.name)
                    .collect();
                out.push_str(&format!(
                    "  {knob:<20} {} — cost {:.3} of the reference, worst error {:.3}% (± {:.3}% standard error)\n",
                    row.setting.label,
                    row.relative_cost,
                    100.0 * e,
                    100.0 * s
                ));
                if !unresolved.is_empty() {
                    out.push_str(&format!(
                        "  {:<20} (noise exceeds the tolerance for {}: lengthen --window to resolve them)\n",
                        "",
                        unresolved.join(", ")
                    ));
                }
            }
            None => out.push_str(&format!("  {knob:<20} only the reference is within tolerance\n")),
        }
    }
    out
}

/// The label of a setting on the plot: its text before any parenthesis (which holds the
/// derived step or modulus), without a trailing comma; "E x 0.3 (3.00e6 Pa, …)" → "E x 0.3".
#[must_use]
fn short_label(label: &str) -> &str {
    let head = label.split('(').next().unwrap_or("").trim().trim_end_matches(',').trim_end();
    if head.is_empty() {
        label.trim()
    } else {
        head
    }
}

/// The study as the trade-off figure draws it: per knob, each setting that ran with a
/// finite error and cost, at its worst error.
#[must_use]
pub fn ladders(study: &[Vec<Trial>]) -> Vec<TradeoffLadder> {
    study
        .iter()
        .filter_map(|rows| {
            let reference = rows.first()?;
            let mut ladder = TradeoffLadder {
                knob: reference.setting.knob.name(),
                colour: Knob::ALL.iter().position(|&k| k == reference.setting.knob).unwrap_or(0),
                points: Vec::new(),
                settings: rows.len(),
                failed: rows.iter().filter(|r| r.failure.is_some()).count(),
                undrawable: 0,
                reference_failed: reference.failure.is_some(),
            };
            if ladder.reference_failed {
                return Some(ladder);
            }
            for row in rows.iter().filter(|r| r.failure.is_none()) {
                let lookup = |name: &str| reference.measures.iter().find(|r| r.name == name);
                // `worst` skips measures without a finite error and reports 0 when none
                // has one: such a setting is not "exact", it is unmeasured.
                let measured = row.measures.iter().any(|m| error(m, lookup(m.name)).0.is_finite());
                let cost = row.relative_cost;
                if !(measured && cost.is_finite() && cost > 0.0) {
                    ladder.undrawable += 1;
                    continue;
                }
                let (error, stderr) = worst(row, reference);
                ladder.points.push(TradeoffPoint {
                    cost,
                    error,
                    stderr: if stderr.is_finite() { stderr.max(0.0) } else { 0.0 },
                    label: short_label(&row.setting.label).to_string(),
                });
            }
            ladder.points.sort_by(|a, b| a.cost.total_cmp(&b.cost));
            Some(ladder)
        })
        .collect()
}

/// Draws the study's figure into `out` (`figures::tradeoff`).
///
/// # Errors
/// `FigureError::Missing` when no setting ran with a finite cost and error; drawing or
/// writing errors.
pub fn figure(
    study: &[Vec<Trial>],
    tolerance: f64,
    out: &std::path::Path,
) -> Result<Vec<std::path::PathBuf>, FigureError> {
    let scene = study.iter().flatten().next().map_or_else(String::new, |t| t.setting.scene.name.clone());
    crate::figures::tradeoff(&scene, ladders(study), tolerance, out)
}

#[cfg(test)]
mod tests {
    use super::short_label;

    #[test]
    fn short_labels_drop_the_parenthesis() {
        assert_eq!(short_label("4x (4.000e-7 s, 18 steps per 1 m/s collision)"), "4x");
        assert_eq!(short_label("E x 0.3 (3.00e6 Pa, dt 1.619e-7 s)"), "E x 0.3");
        assert_eq!(short_label("linear, t_c of Hertz at 1 m/s (dt 1.000e-7 s)"), "linear, t_c of Hertz at 1 m/s");
        assert_eq!(short_label("hertz"), "hertz");
        assert_eq!(short_label("(odd)"), "(odd)");
    }
}
