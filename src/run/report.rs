//! What `riser analyze` knows about one run: its time series, time averages over the
//! steady window, pooled histograms and the Eq. 1 prediction, read from a run directory.

use crate::analysis::diagnostics::{FluctuationHistogram, ImpactSet};
use crate::analysis::fits::PdfShape;
use crate::analysis::formulas::agglomeration_speed;
use crate::analysis::{self, PsiModel};
use crate::run::{FLUCTUATIONS_FILE, IMPACTS_FILE};
use crate::Scene;
use std::path::{Path, PathBuf};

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
    /// Granular Bond number, [`Scene::bond_number`] (0 without cohesion).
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
    /// Eq. 1 with ψ_a from the singlet–singlet and ψ_b from the singlet–doublet impacts.
    pub tagged_model: Option<PsiModel>,
}

/// Why a run directory could not be analysed.
#[derive(Debug)]
pub enum ReportError {
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    Scene(String),
    /// A file's content is not what riser writes: the file, the line and what is wrong.
    Format {
        path: PathBuf,
        line: usize,
        problem: String,
    },
    /// No time-series row lies at or after `diagnostics.average_from`, so there is
    /// nothing to average (a short run, or one still before its steady window).
    EmptyWindow {
        dir: PathBuf,
        average_from: f64,
        last_row: Option<f64>,
    },
}

impl std::fmt::Display for ReportError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Io { path, error } => write!(f, "{}: {error}", path.display()),
            Self::Scene(e) => write!(f, "{e}"),
            Self::Format { path, line, problem } => write!(f, "{}, line {line}: {problem}", path.display()),
            Self::EmptyWindow { dir, average_from, last_row } => {
                let last =
                    last_row.map_or("it has no rows yet".to_string(), |t| format!("its last row is at t = {t} s"));
                write!(
                    f,
                    "{}: the averaging window is empty: it starts at diagnostics.average_from = {average_from} s and {last}; \
                     run longer (riser resume {} --until T), or set `average_from` in the [diagnostics] section of {} \
                     to a time inside the run{}",
                    dir.display(),
                    dir.display(),
                    dir.join(crate::run::SCENE_FILE).display(),
                    last_row.map_or(String::new(), |t| format!(" (e.g. average_from = {})", t / 2.0))
                )
            }
        }
    }
}

impl std::error::Error for ReportError {}

/// Blocks of the block-averaging standard error.
pub const BLOCKS: usize = 10;

fn read(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path).map_err(|error| ReportError::Io { path: path.to_path_buf(), error })
}

fn format_error(path: &Path, line: usize, problem: impl Into<String>) -> ReportError {
    ReportError::Format { path: path.to_path_buf(), line, problem: problem.into() }
}

/// A CSV of numbers with a header, as columns by name (lines starting with `#` are
/// skipped; a column is found by its name with or without its ` [unit]`).
struct Table {
    header: Vec<String>,
    rows: Vec<csv::StringRecord>,
}

impl Table {
    fn parse(path: &Path, text: &str) -> Result<Self, ReportError> {
        // A live run may be writing its last line: read whole lines only.
        let whole = text.rfind('\n').map_or("", |end| &text[..=end]);
        let mut reader = csv::ReaderBuilder::new().comment(Some(b'#')).from_reader(whole.as_bytes());
        let csv_error = |e: csv::Error| {
            let line = e.position().map_or(1, |p| p.line() as usize);
            format_error(path, line, e.to_string())
        };
        let header: Vec<String> = reader.headers().map_err(csv_error)?.iter().map(str::to_owned).collect();
        if header.is_empty() {
            return Err(format_error(path, 1, "empty file: no header"));
        }
        let rows = reader.records().collect::<Result<Vec<_>, _>>().map_err(csv_error)?;
        Ok(Self { header, rows })
    }

    /// Column `name` as numbers; an empty field reads as NaN.
    fn numbers(&self, path: &Path, name: &str) -> Result<Vec<f64>, ReportError> {
        let c = self.header.iter().position(|h| crate::run::series::bare_name(h) == name).ok_or_else(|| {
            format_error(path, 1, format!("no column `{name}` (is this a riser file of this version?)"))
        })?;
        self.rows
            .iter()
            .map(|row| {
                let line = row.position().map_or(0, |p| p.line() as usize);
                let field = row[c].trim();
                if field.is_empty() {
                    return Ok(f64::NAN);
                }
                field
                    .parse::<f64>()
                    .map_err(|_| format_error(path, line, format!("`{name}` = {field:?} is not a number")))
            })
            .collect()
    }
}

/// The mean and block-averaging error of the entries of `values` at `rows` (NaN skipped).
fn average(values: &[f64], rows: &[usize]) -> Average {
    let samples: Vec<f64> = rows.iter().map(|&k| values[k]).filter(|v| !v.is_nan()).collect();
    let mean = if samples.is_empty() { f64::NAN } else { samples.iter().sum::<f64>() / samples.len() as f64 };
    match analysis::block_average(&samples, BLOCKS) {
        Some((_, stderr)) => Average { mean, stderr },
        None => Average { mean, stderr: f64::NAN },
    }
}

fn read_impacts(path: &Path) -> Result<ImpactSet, ReportError> {
    let table = Table::parse(path, &read(path)?)?;
    let mut set = ImpactSet::default();
    let bins = set.all.bins();
    if table.rows.len() != bins + 2 {
        return Err(format_error(
            path,
            1,
            format!("{} rows, expected {} (underflow, {bins} bins, overflow)", table.rows.len(), bins + 2),
        ));
    }
    let low = table.numbers(path, "v_low")?;
    for k in 0..bins {
        let edge = set.all.edge(k);
        if ((low[k + 1] - edge) / edge).abs() > 1e-6 {
            return Err(format_error(
                path,
                k + 3,
                format!("bin edge {:e} m/s, this riser bins from {edge:e}", low[k + 1]),
            ));
        }
    }
    for (name, histogram) in [
        ("all", &mut set.all),
        ("singlet_singlet", &mut set.singlet_singlet),
        ("singlet_doublet", &mut set.singlet_doublet),
    ] {
        let counts = table.numbers(path, name)?;
        if let Some(k) = counts.iter().position(|c| !(c.is_finite() && *c >= 0.0 && c.fract() == 0.0)) {
            return Err(format_error(path, k + 2, format!("`{name}` count {} is not a whole number", counts[k])));
        }
        histogram.underflow = counts[0] as u64;
        histogram.overflow = counts[bins + 1] as u64;
        for k in 0..bins {
            histogram.counts[k] = counts[k + 1] as u64;
        }
    }
    Ok(set)
}

fn read_fluctuations(path: &Path) -> Result<FluctuationHistogram, ReportError> {
    let text = read(path)?;
    let table = Table::parse(path, &text)?;
    let mut histogram = FluctuationHistogram::default();
    let bins = histogram.bins();
    // Files from before the tails had a row each start with a `# samples` line and
    // count both tails in their first row; only the tails' sum is used (normalisation),
    // so that sum is read into `below`.
    let legacy = text.starts_with("# samples");
    let tails = if legacy { 1 } else { 2 };
    if table.rows.len() != bins + tails {
        return Err(format_error(
            path,
            1,
            format!("{} rows, expected {} (below -8, {bins} bins, at or above 8)", table.rows.len(), bins + 2),
        ));
    }
    for (axis, name) in ["x", "y", "z"].into_iter().enumerate() {
        let counts = table.numbers(path, name)?;
        histogram.below[axis] = counts[0] as u64;
        if !legacy {
            histogram.above[axis] = counts[bins + 1] as u64;
        }
        for k in 0..bins {
            histogram.counts[axis][k] = counts[k + 1] as u64;
        }
    }
    Ok(histogram)
}

/// Reads and analyses the run in `dir` (`scene.toml`, `timeseries.csv`, `impacts.csv`,
/// `fluctuations.csv`). The window starts at the scene's `diagnostics.average_from`;
/// a run that has not reached it is refused ([`ReportError::EmptyWindow`]) rather than
/// averaged into NaN.
pub fn load_run(dir: &Path) -> Result<RunReport, ReportError> {
    let scene = Scene::load(&dir.join(crate::run::SCENE_FILE)).map_err(|e| ReportError::Scene(e.to_string()))?;
    let path = dir.join(crate::run::SERIES_FILE);
    let table = Table::parse(&path, &read(&path)?)?;
    let column = |name: &str| table.numbers(&path, name);
    let series = Series {
        time: column("time")?,
        d: column("D")?,
        a: column("A")?,
        mean_size: column("a")?,
        temperature: [column("T_x")?, column("T_y")?, column("T_z")?],
        velocity: [column("v_x")?, column("v_y")?, column("v_z")?],
    };
    let spec = scene.diagnostics;
    let rows: Vec<usize> = (0..series.time.len()).filter(|&k| series.time[k] >= spec.average_from).collect();
    let end = series.time.last().copied().unwrap_or(0.0);
    // Written with each checkpoint: a run before its first has none yet.
    let (impacts_path, fluctuations_path) = (dir.join(IMPACTS_FILE), dir.join(FLUCTUATIONS_FILE));
    let impacts = if impacts_path.exists() { read_impacts(&impacts_path)? } else { ImpactSet::default() };
    let fluctuations = if fluctuations_path.exists() {
        read_fluctuations(&fluctuations_path)?
    } else {
        FluctuationHistogram::default()
    };
    if rows.is_empty() {
        return Err(ReportError::EmptyWindow {
            dir: dir.to_path_buf(),
            average_from: spec.average_from,
            last_row: series.time.last().copied(),
        });
    }
    let v_a_crit = agglomeration_speed(&scene).unwrap_or(f64::NAN);
    let (model, tagged_model) = if v_a_crit.is_nan() {
        (None, None)
    } else {
        (
            analysis::psi_model(&impacts.all, v_a_crit, spec.v_b_crit).ok(),
            analysis::psi_model_tagged(&impacts.singlet_singlet, &impacts.singlet_doublet, v_a_crit, spec.v_b_crit)
                .ok(),
        )
    };
    let bond_number = scene.bond_number().unwrap_or(0.0);
    Ok(RunReport {
        name: scene.name.clone(),
        dir: dir.to_path_buf(),
        width_d: scene.box_size[0] / scene.diameter,
        bond_number,
        diameter: scene.diameter,
        window: (spec.average_from, end.max(spec.average_from)),
        samples: rows.len(),
        d: average(&series.d, &rows),
        a: average(&series.a, &rows),
        mean_size: average(&series.mean_size, &rows),
        temperature: std::array::from_fn(|i| average(&series.temperature[i], &rows)),
        velocity: std::array::from_fn(|i| average(&series.velocity[i], &rows)),
        series,
        impacts,
        fluctuations,
        v_a_crit,
        v_b_crit: spec.v_b_crit,
        model,
        tagged_model,
    })
}

/// `mean ± stderr` with the error left out when unknown.
fn shown(a: Average) -> String {
    if a.stderr.is_nan() {
        format!("{:.4e}", a.mean)
    } else {
        format!("{:.4e} ± {:.1e}", a.mean, a.stderr)
    }
}

/// A pdf's shape for the table: c_i = v'_i/√T_i against the Gaussian's 0, 3 and 2.
fn shape_shown(shape: Option<PdfShape>) -> String {
    let Some(s) = shape else { return "no fluctuations in the window".into() };
    let exponent = |b: Option<f64>| b.map_or("none".to_string(), |b| format!("{b:.2}"));
    format!(
        "skewness {:+.3}, flatness {:.2}, exponent {} (whole pdf), {} (|c| >= {}) [Gaussian 0, 3, 2]",
        s.skewness,
        s.flatness,
        exponent(s.exponent),
        exponent(s.tail_exponent),
        PdfShape::TAIL_FROM
    )
}

/// The table `riser analyze` prints: one block per run.
#[must_use]
pub fn table(runs: &[RunReport]) -> String {
    let mut out = String::new();
    for r in runs {
        out.push_str(&format!("run {} ({})\n", r.name, r.dir.display()));
        out.push_str(&format!("  W                 {:.0} d, Bo = {:.1}\n", r.width_d, r.bond_number));
        out.push_str(&format!(
            "  window            {:.3} s to {:.3} s, {} samples, {BLOCKS}-block standard errors\n",
            r.window.0, r.window.1, r.samples
        ));
        out.push_str(&format!("  <D>               {}\n", shown(r.d)));
        out.push_str(&format!("  <A>               {}\n", shown(r.a)));
        out.push_str(&format!("  <a>               {}\n", shown(r.mean_size)));
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            out.push_str(&format!("  <T_{axis}> [m²/s²]     {}\n", shown(r.temperature[i])));
        }
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            out.push_str(&format!("  <v_{axis}> [m/s]       {}\n", shown(r.velocity[i])));
        }
        for (i, axis) in ["x", "y", "z"].iter().enumerate() {
            out.push_str(&format!("  pdf of c_{axis}        {}\n", shape_shown(r.fluctuations.shape(i))));
        }
        let all = &r.impacts.all;
        out.push_str(&format!(
            "  collisions        {} in the window ({} singlet-singlet, {} singlet-doublet)\n",
            all.count(),
            r.impacts.singlet_singlet.count(),
            r.impacts.singlet_doublet.count()
        ));
        match r.model {
            Some(m) => {
                out.push_str(&format!(
                    "  psi_a             {:.4e} (v_n < v_a,crit = {:.4} cm/s)\n",
                    m.psi_a,
                    100.0 * r.v_a_crit
                ));
                out.push_str(&format!(
                    "  psi_b             {:.4e} (v_n > v_b,crit = {:.4} cm/s)\n",
                    m.psi_b,
                    100.0 * r.v_b_crit
                ));
                out.push_str(&format!("  Eq. 1 <A>         {:.4}  (measured {:.4})\n", m.predicted_a, r.a.mean));
                if let Some(t) = r.tagged_model {
                    out.push_str(&format!(
                        "  Eq. 1, tagged     {:.4}  (psi_a {:.4e} of singlet-singlet, psi_b {:.4e} of singlet-doublet impacts)\n",
                        t.predicted_a, t.psi_a, t.psi_b
                    ));
                }
            }
            None => out.push_str("  Eq. 1             needs collisions in the window and cohesion\n"),
        }
    }
    out
}

/// ψ_a, ψ_b and Eq. 1's ⟨A⟩ of a run with standard errors from the multinomial counting
/// of its window's impacts (a lower bound: successive impacts are correlated). For
/// Eq. 1, A = [1 + r ψ_b/ψ_a]⁻¹ gives σ_A = A (1 − A) √(1/(n ψ_a) + 1/(n ψ_b)).
#[must_use]
pub fn model_with_errors(r: &RunReport) -> Option<[Average; 3]> {
    let m = r.model?;
    let n = r.impacts.all.count() as f64;
    let binomial = |p: f64| Average { mean: p, stderr: (p * (1.0 - p) / n).sqrt() };
    let a = m.predicted_a;
    let relative = (1.0 / (n * m.psi_a) + 1.0 / (n * m.psi_b)).sqrt();
    let eq1 = Average { mean: a, stderr: if relative.is_finite() { a * (1.0 - a) * relative } else { f64::NAN } };
    Some([binomial(m.psi_a), binomial(m.psi_b), eq1])
}

/// The columns of the family table and CSV, in order (SI units).
pub const FAMILY_COLUMNS: [&str; 13] = [
    "<D>",
    "<A>",
    "<a>",
    "T_x [m2/s2]",
    "T_y [m2/s2]",
    "T_z [m2/s2]",
    "<v_y> [m/s]",
    "psi_a",
    "psi_b",
    "Eq. 1 <A>",
    "window start [s]",
    "window end [s]",
    "impacts",
];

/// The pdf-shape columns of the family CSV, one set per direction (`skewness c_x` ...).
pub const SHAPE_COLUMNS: [&str; 4] = ["skewness", "flatness", "exponent", "tail exponent"];

/// A pdf's shape in [`SHAPE_COLUMNS`] order (NaN where undefined).
fn shape_row(shape: Option<PdfShape>) -> [f64; 4] {
    shape.map_or([f64::NAN; 4], |s| {
        [s.skewness, s.flatness, s.exponent.unwrap_or(f64::NAN), s.tail_exponent.unwrap_or(f64::NAN)]
    })
}

/// A run's family-table values, in [`FAMILY_COLUMNS`] order (NaN where undefined).
fn family_row(r: &RunReport) -> [Average; 13] {
    let none = Average { mean: f64::NAN, stderr: f64::NAN };
    let exact = |x: f64| Average { mean: x, stderr: f64::NAN };
    let [psi_a, psi_b, eq1] = model_with_errors(r).unwrap_or([none; 3]);
    [
        r.d,
        r.a,
        r.mean_size,
        r.temperature[0],
        r.temperature[1],
        r.temperature[2],
        r.velocity[1],
        psi_a,
        psi_b,
        eq1,
        exact(r.window.0),
        exact(r.window.1),
        exact(r.impacts.all.count() as f64),
    ]
}

/// The runs ordered as a family: by box width, then Bond number, then name.
fn family_order(runs: &[RunReport]) -> Vec<&RunReport> {
    let mut order: Vec<&RunReport> = runs.iter().collect();
    order.sort_by(|a, b| {
        a.width_d.total_cmp(&b.width_d).then(a.bond_number.total_cmp(&b.bond_number)).then(a.name.cmp(&b.name))
    });
    order
}

/// One row per run (ordered by W, then Bo): the paper's measures with their standard
/// errors (block averages over the window; ψ and Eq. 1 from counting), the table
/// `riser analyze` prints after the per-run blocks when given several runs.
#[must_use]
pub fn family_table(runs: &[RunReport]) -> String {
    let mut out = format!("{:<18} {:>5} {:>7}", "run", "W/d", "Bo");
    for name in &FAMILY_COLUMNS[..10] {
        out.push_str(&format!(" {name:>21}"));
    }
    out.push('\n');
    for r in family_order(runs) {
        out.push_str(&format!("{:<18} {:>5.0} {:>7.1}", r.name, r.width_d, r.bond_number));
        for value in &family_row(r)[..10] {
            out.push_str(&format!(" {:>21}", shown(*value)));
        }
        out.push('\n');
    }
    out
}

/// The family table as CSV: `run,dir,W_d,Bo`, then each column of [`FAMILY_COLUMNS`] with
/// its standard error (`<name> stderr`, empty where none applies), then the fluctuation
/// pdfs' shapes ([`SHAPE_COLUMNS`] for c_x, c_y, c_z; no errors: the pdfs are pooled).
pub fn family_csv(runs: &[RunReport], path: &Path) -> Result<(), ReportError> {
    let io = |error: std::io::Error| ReportError::Io { path: path.to_path_buf(), error };
    let mut w = csv::Writer::from_path(path).map_err(|e| io(e.into()))?;
    let mut header = vec!["run".to_owned(), "dir".to_owned(), "W [d]".to_owned(), "Bo".to_owned()];
    for name in FAMILY_COLUMNS {
        header.push(name.to_owned());
        header.push(format!("{name} stderr"));
    }
    for axis in ["x", "y", "z"] {
        header.extend(SHAPE_COLUMNS.map(|name| format!("{name} c_{axis}")));
    }
    w.write_record(&header).map_err(|e| io(e.into()))?;
    let number = |x: f64| if x.is_nan() { String::new() } else { format!("{x:.9e}") };
    for r in family_order(runs) {
        let mut record = vec![r.name.clone(), r.dir.display().to_string(), number(r.width_d), number(r.bond_number)];
        for value in family_row(r) {
            record.push(number(value.mean));
            record.push(number(value.stderr));
        }
        for axis in 0..3 {
            record.extend(shape_row(r.fluctuations.shape(axis)).map(number));
        }
        w.write_record(&record).map_err(|e| io(e.into()))?;
    }
    w.flush().map_err(io)
}

/// Runs as JSON for `riser analyze --json`: per run its window, every time average with
/// its block-averaging standard error (`{"mean", "stderr"}`, null where undefined), the
/// window's collisions, the fluctuation pdfs' shapes and the Eq. 1 model (ψ and Eq. 1
/// with binomial errors from the impact counts; the tagged variant without errors).
#[must_use]
pub fn json(runs: &[RunReport]) -> serde_json::Value {
    use serde_json::json;
    let value = |a: Average| json!({ "mean": a.mean, "stderr": a.stderr });
    let axes = |a: &[Average; 3]| json!({ "x": value(a[0]), "y": value(a[1]), "z": value(a[2]) });
    let shape = |s: Option<PdfShape>| {
        s.map(|s| {
            json!({ "skewness": s.skewness, "flatness": s.flatness, "exponent": s.exponent,
                    "tail_exponent": s.tail_exponent, "tail_from": PdfShape::TAIL_FROM })
        })
    };
    let reports: Vec<serde_json::Value> = runs
        .iter()
        .map(|r| {
            let model = model_with_errors(r).map(|[psi_a, psi_b, eq1]| {
                json!({ "psi_a": value(psi_a), "psi_b": value(psi_b), "predicted_A": value(eq1) })
            });
            let tagged =
                r.tagged_model.map(|m| json!({ "psi_a": m.psi_a, "psi_b": m.psi_b, "predicted_A": m.predicted_a }));
            json!({
                "name": r.name,
                "dir": r.dir,
                "width_d": r.width_d,
                "bond_number": r.bond_number,
                "diameter_m": r.diameter,
                "window_s": [r.window.0, r.window.1],
                "samples": r.samples,
                "D": value(r.d),
                "A": value(r.a),
                "a": value(r.mean_size),
                "granular_temperature_m2_s2": axes(&r.temperature),
                "mean_velocity_m_s": axes(&r.velocity),
                "fluctuation_pdf": {
                    "x": shape(r.fluctuations.shape(0)),
                    "y": shape(r.fluctuations.shape(1)),
                    "z": shape(r.fluctuations.shape(2)),
                },
                "collisions": {
                    "all": r.impacts.all.count(),
                    "singlet_singlet": r.impacts.singlet_singlet.count(),
                    "singlet_doublet": r.impacts.singlet_doublet.count(),
                },
                "v_a_crit_m_s": r.v_a_crit,
                "v_b_crit_m_s": r.v_b_crit,
                "model": model,
                "tagged_model": tagged,
            })
        })
        .collect();
    json!({ "runs": reports })
}
