//! The figures of `riser analyze`, in the style of Liu & Hrenya 2018 (Figs. 2–5), each
//! written as PNG and SVG: time series of D and A, ⟨D⟩ and ⟨A⟩ against W/d, the
//! fluctuation pdf with its Gaussian and stretched-exponential fit, ⟨T_i⟩ and ⟨v_i⟩
//! against W/d, the impact-velocity distribution with ψ_a and ψ_b, and the Bond-number
//! sweep; and the figure of `riser tradeoff`, worst error against cost with the Pareto
//! front.
//!
//! Text is drawn with a font embedded in the binary (DejaVu Sans, `assets/fonts`), so a
//! machine without fonts draws the same PNGs. Nothing here panics on NaN entries, empty
//! series, single points or zero counts: such elements are left out, and a figure with
//! nothing at all to show is a [`FigureError::Missing`].

pub mod snapshot;

use crate::analysis::{psi_model, ImpactHistogram, PsiModel};
use crate::run::report::{Average, RunReport};
use crate::studies::tradeoff::{self, Knob, Trial};
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::register_font;
use std::fmt;
use std::ops::Range;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// DejaVu Sans (Bitstream Vera licence, `assets/fonts/LICENSE-DejaVu.txt`).
static FONT: &[u8] = include_bytes!("../../assets/fonts/DejaVuSans.ttf");
/// The family every text style here asks for; plotters' own defaults use it too.
const FAMILY: &str = "sans-serif";

/// Colours of the x, y, z directions (x blue, y red, z green throughout).
const AXIS_COLOURS: [RGBColor; 3] = [RGBColor(31, 119, 180), RGBColor(214, 39, 40), RGBColor(44, 160, 44)];
const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];
/// Colours of groups of runs (one per Bond number, or per box width).
const GROUP_COLOURS: [RGBColor; 6] = [
    RGBColor(0, 0, 0),
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
];

/// Why a figure was not drawn.
#[derive(Debug)]
pub enum FigureError {
    /// A file or folder could not be created or read.
    Io { path: PathBuf, error: std::io::Error },
    /// The embedded font was refused by the rasteriser.
    Font,
    /// plotters failed while drawing or writing `path`.
    Draw { path: PathBuf, message: String },
    /// The figure has nothing to draw: `what` names the missing data.
    Missing { figure: String, what: String },
    /// An input that cannot be drawn, or cannot be read (the message names the file,
    /// field or value).
    Invalid(String),
}

impl fmt::Display for FigureError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, error } => write!(f, "{}: {error}", path.display()),
            Self::Font => write!(f, "the embedded font DejaVuSans.ttf could not be loaded"),
            Self::Draw { path, message } => write!(f, "cannot draw {}: {message}", path.display()),
            Self::Missing { figure, what } => write!(f, "figure {figure} not drawn: no {what}"),
            Self::Invalid(message) => write!(f, "{message}"),
        }
    }
}

impl std::error::Error for FigureError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Io { error, .. } => Some(error),
            _ => None,
        }
    }
}

/// A drawing failure inside a figure, before it is tied to a file.
pub(crate) struct DrawFail(pub(crate) String);

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for DrawFail {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        Self(e.to_string())
    }
}

/// Registers the embedded font under the families plotters may ask for (once).
pub(crate) fn ensure_font() -> Result<(), FigureError> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        // Styles other than Normal fall back to Normal, so one registration per family.
        ["sans-serif", "serif", "monospace"]
            .into_iter()
            .all(|family| register_font(family, FontStyle::Normal, FONT).is_ok())
    });
    if ok {
        Ok(())
    } else {
        Err(FigureError::Font)
    }
}

pub(crate) fn font(size: f64) -> TextStyle<'static> {
    (FAMILY, size).into_font().color(&BLACK)
}

/// Something drawn on one canvas, whatever the backend.
pub(crate) trait Figure {
    fn size(&self) -> (u32, u32);
    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail>;
}

/// Draws `figure` on a white canvas of the backend `DB`, naming `path` in errors.
pub(crate) fn render<DB: DrawingBackend>(
    root: DrawingArea<DB, Shift>,
    figure: &impl Figure,
    path: &Path,
) -> Result<(), FigureError> {
    let fail = |e: DrawFail| FigureError::Draw { path: path.to_path_buf(), message: e.0 };
    root.fill(&WHITE).map_err(|e| fail(e.into()))?;
    figure.draw(&root).map_err(fail)?;
    root.present().map_err(|e| fail(e.into()))
}

pub(crate) fn write_png(path: &Path, figure: &impl Figure) -> Result<(), FigureError> {
    ensure_font()?;
    render(BitMapBackend::new(path, figure.size()).into_drawing_area(), figure, path)
}

pub(crate) fn write_svg(path: &Path, figure: &impl Figure) -> Result<(), FigureError> {
    ensure_font()?;
    render(SVGBackend::new(path, figure.size()).into_drawing_area(), figure, path)
}

/// Writes `<stem>.png` and `<stem>.svg` into `out` (created if missing).
fn save(out: &Path, stem: &str, figure: &impl Figure) -> Result<Vec<PathBuf>, FigureError> {
    std::fs::create_dir_all(out).map_err(|error| FigureError::Io { path: out.to_path_buf(), error })?;
    let png = out.join(format!("{stem}.png"));
    let svg = out.join(format!("{stem}.svg"));
    write_png(&png, figure)?;
    write_svg(&svg, figure)?;
    Ok(vec![png, svg])
}

// ---------------------------------------------------------------------------------------
// All figures
// ---------------------------------------------------------------------------------------

/// What `draw_all_report` drew and what it left out.
#[derive(Debug, Default)]
pub struct Drawn {
    /// Every file written (PNG and SVG of each figure).
    pub files: Vec<PathBuf>,
    /// Figures left out for want of data (all [`FigureError::Missing`]).
    pub skipped: Vec<FigureError>,
}

/// Draws every figure of `runs` into `out` (PNG and SVG each) and returns the files.
/// Figures without data are left out silently; see [`draw_all_report`] for the list.
///
/// # Errors
/// The folder cannot be created, or a figure fails to draw or write.
pub fn draw_all(runs: &[RunReport], out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    draw_all_report(runs, out).map(|d| d.files)
}

/// Like [`draw_all`], but also says which figures were left out and why.
///
/// # Errors
/// The folder cannot be created, or a figure fails to draw or write.
pub fn draw_all_report(runs: &[RunReport], out: &Path) -> Result<Drawn, FigureError> {
    std::fs::create_dir_all(out).map_err(|error| FigureError::Io { path: out.to_path_buf(), error })?;
    let mut drawn = Drawn::default();
    let mut keep = |result: Result<Vec<PathBuf>, FigureError>| -> Result<(), FigureError> {
        match result {
            Ok(files) => drawn.files.extend(files),
            Err(e @ FigureError::Missing { .. }) => drawn.skipped.push(e),
            Err(e) => return Err(e),
        }
        Ok(())
    };
    let stems = unique_stems(runs);
    for (run, stem) in runs.iter().zip(&stems) {
        keep(timeseries_as(run, stem, out))?;
        keep(fig3a_velocity_pdf_as(run, stem, out))?;
        keep(fig4_impacts_as(run, stem, out))?;
    }
    keep(fig2_size(runs, out))?;
    keep(fig3bc_temperature_velocity(runs, out))?;
    keep(fig5_bond(runs, out))?;
    Ok(drawn)
}

/// A file-name-safe form of a run name: letters, digits, `-`, `_` and `.` are kept,
/// anything else becomes `_`.
#[must_use]
pub fn file_stem(name: &str) -> String {
    let stem: String =
        name.chars().map(|c| if c.is_ascii_alphanumeric() || "-_.".contains(c) { c } else { '_' }).collect();
    if stem.is_empty() || stem.chars().all(|c| c == '.') {
        "run".to_string()
    } else {
        stem
    }
}

/// File stems of the runs, with `_2`, `_3`, … after repeated names so no figure
/// overwrites another.
fn unique_stems(runs: &[RunReport]) -> Vec<String> {
    let mut seen: Vec<String> = Vec::new();
    runs.iter()
        .map(|run| {
            let base = file_stem(&run.name);
            let mut stem = base.clone();
            let mut k = 1;
            while seen.contains(&stem) {
                k += 1;
                stem = format!("{base}_{k}");
            }
            seen.push(stem.clone());
            stem
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// Numbers on axes and in legends
// ---------------------------------------------------------------------------------------

/// `v` to `digits` significant digits (trailing zeros dropped), scientific outside
/// 1e-3 ≤ |v| < 1e5.
#[must_use]
pub fn significant(v: f64, digits: usize) -> String {
    let digits = digits.max(1);
    if !v.is_finite() {
        return if v.is_nan() {
            "NaN".into()
        } else if v > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        };
    }
    if v == 0.0 {
        return "0".into();
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        let s = format!("{:.*e}", digits - 1, v);
        return trim_mantissa(&s);
    }
    let decimals = (digits as i32 - 1 - a.log10().floor() as i32).max(0) as usize;
    trim_decimals(format!("{v:.decimals$}"))
}

/// "60.0" → "60", "0.0120" → "0.012".
fn trim_decimals(s: String) -> String {
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// "1.50e-4" → "1.5e-4", "1.00e-4" → "1e-4".
fn trim_mantissa(s: &str) -> String {
    match s.split_once('e') {
        Some((m, e)) if m.contains('.') => format!("{}e{e}", m.trim_end_matches('0').trim_end_matches('.')),
        _ => s.to_string(),
    }
}

/// A tick label: short, no trailing zeros.
fn tick(v: f64) -> String {
    if v == 0.0 || !v.is_finite() {
        return significant(v, 3);
    }
    let a = v.abs();
    if !(1e-3..1e5).contains(&a) {
        return trim_mantissa(&format!("{v:.2e}"));
    }
    // Enough decimals for ticks spaced a few percent of |v| apart, then trimmed.
    let decimals = (4 - a.log10().floor() as i32).clamp(0, 8) as usize;
    trim_decimals(format!("{v:.decimals$}"))
}

fn average_text(a: &Average) -> String {
    if a.stderr.is_finite() {
        format!("{} ± {}", significant(a.mean, 3), significant(a.stderr, 2))
    } else {
        significant(a.mean, 3)
    }
}

// ---------------------------------------------------------------------------------------
// Axis ranges: always finite and of positive width, whatever the data
// ---------------------------------------------------------------------------------------

/// A padded linear range through the finite values; 0..1 when there are none.
fn linear_range(values: impl IntoIterator<Item = f64>) -> Range<f64> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return 0.0..1.0;
    }
    let scale = lo.abs().max(hi.abs());
    let span = hi - lo;
    // A span below 1e-9 of the magnitude is rounding: treat the values as one.
    let pad = if span.is_finite() && span > 1e-9 * scale {
        0.08 * span
    } else if scale > 0.0 {
        0.1 * scale
    } else {
        0.5
    };
    let range = (lo - pad)..(hi + pad);
    if range.start.is_finite() && range.end.is_finite() && range.end > range.start {
        range
    } else {
        -1.0..1.0
    }
}

/// A decade-aligned range through the positive finite values, or None without any.
fn log_range(values: impl IntoIterator<Item = f64>) -> Option<Range<f64>> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    // A tenth of a decade of room so points do not sit on the frame.
    let a = (lo.log10() - 0.1).floor().max(-300.0);
    let b = (hi.log10() + 0.1).ceil().min(300.0).max(a + 1.0);
    Some(10f64.powf(a)..10f64.powf(b))
}

fn inside(range: &Range<f64>, v: f64) -> bool {
    v >= range.start && v <= range.end
}

/// The corner of the plot with the fewest points near it, for the legend. Positions are
/// fractions of the axes, so pass log10 values for a log axis.
fn quiet_corner(points: impl IntoIterator<Item = (f64, f64)>, x: Range<f64>, y: Range<f64>) -> SeriesLabelPosition {
    // Corners in order of preference, with the box a legend of a few entries covers.
    let corners = [
        (SeriesLabelPosition::UpperLeft, false, true),
        (SeriesLabelPosition::UpperRight, true, true),
        (SeriesLabelPosition::LowerRight, true, false),
        (SeriesLabelPosition::LowerLeft, false, false),
    ];
    let mut crowd = [0usize; 4];
    for (px, py) in points {
        let fx = (px - x.start) / (x.end - x.start);
        let fy = (py - y.start) / (y.end - y.start);
        if !(fx.is_finite() && fy.is_finite()) {
            continue;
        }
        for (k, &(_, right, top)) in corners.iter().enumerate() {
            let near_x = if right { fx > 0.55 } else { fx < 0.45 };
            let near_y = if top { fy > 0.6 } else { fy < 0.4 };
            if near_x && near_y {
                crowd[k] += 1;
            }
        }
    }
    let best = (0..4).min_by_key(|&k| crowd[k]).expect("four corners");
    corners[best].0.clone()
}

/// Contiguous runs of points whose coordinates are both finite (NaN breaks a line).
fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![Vec::new()];
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            runs.last_mut().expect("never empty").push((a, b));
        } else if !runs.last().expect("never empty").is_empty() {
            runs.push(Vec::new());
        }
    }
    runs.retain(|r| !r.is_empty());
    runs
}

/// Puts `message` in the middle of an area (a panel without finite values).
fn note<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, message: &str) -> Result<(), DrawFail> {
    let (w, h) = area.dim_in_pixel();
    let grey = BLACK.mix(0.6);
    let style = font(18.0).color(&grey).pos(plotters::style::text_anchor::Pos::new(
        plotters::style::text_anchor::HPos::Center,
        plotters::style::text_anchor::VPos::Center,
    ));
    area.draw(&Text::new(message.to_string(), (w as i32 / 2, h as i32 / 2), style))?;
    Ok(())
}

/// A tick on an axis spanning `span`: rounding residue of a zero tick prints as 0.
pub(crate) fn tick_on(v: f64, span: f64) -> String {
    if v.abs() <= 1e-9 * span.abs() {
        "0".to_string()
    } else {
        tick(v)
    }
}

macro_rules! mesh {
    ($chart:expr, $x:expr, $y:expr) => {
        let (x_span, y_span) = {
            let (x, y) = ($chart.x_range(), $chart.y_range());
            (x.end - x.start, y.end - y.start)
        };
        $chart
            .configure_mesh()
            .x_desc($x)
            .y_desc($y)
            .axis_desc_style(font(20.0))
            .label_style(font(16.0))
            .x_label_formatter(&|v| tick_on(*v, x_span))
            .y_label_formatter(&|v| tick_on(*v, y_span))
            .bold_line_style(BLACK.mix(0.08))
            .light_line_style(TRANSPARENT)
            .draw()?
    };
}

/// Width of the side panel holding the legend of Figs. 3a and 4 [px].
const SIDE_LEGEND: u32 = 400;

/// How a legend entry is shown.
#[derive(Clone, Copy)]
enum Swatch {
    Line(ShapeStyle),
    Dashed(ShapeStyle),
    Fill(RGBAColor),
    Marker(Marker, ShapeStyle),
    /// A line through a filled marker of one colour (a series joined by a line).
    Series(Marker, RGBColor),
    /// Text only (a number that belongs to no drawn element).
    Blank,
}

/// A legend drawn beside the plot rather than over it, so it never hides data (plotters
/// can only place its own legend inside the plotting area).
fn side_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    top: i32,
    entries: &[(Swatch, String)],
) -> Result<(), DrawFail> {
    const ROW: i32 = 24;
    let (x, w) = (8, area.dim_in_pixel().0 as i32 - 16);
    let bottom = top + 10 + ROW * entries.len() as i32;
    area.draw(&Rectangle::new([(x, top), (x + w, bottom)], BLACK.mix(0.4).stroke_width(1)))?;
    for (k, (swatch, text)) in entries.iter().enumerate() {
        let y = top + 5 + ROW * k as i32 + ROW / 2;
        let (a, b) = (x + 10, x + 34);
        match *swatch {
            Swatch::Line(style) => area.draw(&PathElement::new([(a, y), (b, y)], style))?,
            Swatch::Dashed(style) => {
                for s in [a, a + 10, a + 20] {
                    area.draw(&PathElement::new([(s, y), (s + 5, y)], style))?;
                }
            }
            Swatch::Fill(colour) => area.draw(&Rectangle::new([(a, y - 7), (b, y + 7)], colour.filled()))?,
            Swatch::Marker(marker, style) => legend_marker(area, marker, ((a + b) / 2, y), style)?,
            Swatch::Series(marker, colour) => {
                area.draw(&PathElement::new([(a, y), (b, y)], colour.stroke_width(2)))?;
                legend_marker(area, marker, ((a + b) / 2, y), colour.filled().stroke_width(2))?;
            }
            Swatch::Blank => {}
        }
        let anchor = plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        );
        area.draw(&Text::new(text.clone(), (b + 10, y), font(15.0).pos(anchor)))?;
    }
    Ok(())
}

/// One marker of a side legend, centred on `c`.
fn legend_marker<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    marker: Marker,
    c: (i32, i32),
    style: ShapeStyle,
) -> Result<(), DrawFail> {
    match marker {
        Marker::Circle => area.draw(&Circle::new(c, 5, style))?,
        Marker::Triangle => area.draw(&TriangleMarker::new(c, 6, style))?,
        Marker::Square => area.draw(&Rectangle::new([(c.0 - 4, c.1 - 4), (c.0 + 4, c.1 + 4)], style))?,
        Marker::Cross => area.draw(&Cross::new(c, 5, style))?,
    }
    Ok(())
}

macro_rules! legend {
    ($chart:expr, $position:expr) => {
        $chart
            .configure_series_labels()
            .position($position)
            .label_font(font(15.0))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .draw()?
    };
}

// ---------------------------------------------------------------------------------------
// Points with error bars, the common panel of Figs. 2, 3b-c and 5
// ---------------------------------------------------------------------------------------

#[derive(Clone, Copy, Debug)]
enum Marker {
    Circle,
    Triangle,
    Square,
    Cross,
}

const MARKERS: [Marker; 4] = [Marker::Circle, Marker::Square, Marker::Triangle, Marker::Cross];

/// One legend entry of a points panel: (x, mean, stderr) triples.
struct PointSet {
    label: String,
    colour: RGBColor,
    marker: Marker,
    /// Joined by a line (the Eq. 1 prediction), otherwise markers only.
    join: bool,
    points: Vec<(f64, f64, f64)>,
}

fn draw_markers<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    points: &[(f64, f64)],
    marker: Marker,
    style: ShapeStyle,
    label: Option<&str>,
) -> Result<(), DrawFail>
where
    DB: DrawingBackend + 'a,
    CT: CoordTranslate<From = (f64, f64)>,
{
    // One arm per shape: each is its own element type.
    macro_rules! series {
        ($element:expr) => {{
            let series = chart.draw_series(points.iter().map(|&p| $element(p)))?;
            if let Some(label) = label {
                series.label(label).legend(move |p| $element(p));
            }
        }};
    }
    match marker {
        Marker::Circle => series!(|p| Circle::new(p, 5, style)),
        Marker::Triangle => series!(|p| TriangleMarker::new(p, 6, style)),
        Marker::Square => series!(|p| EmptyElement::at(p) + Rectangle::new([(-4, -4), (4, 4)], style)),
        Marker::Cross => series!(|p| Cross::new(p, 5, style)),
    }
    Ok(())
}

fn points_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    caption: &str,
    x_desc: &str,
    y_desc: &str,
    sets: &[PointSet],
) -> Result<(), DrawFail> {
    let finite = |&(x, m, _): &(f64, f64, f64)| x.is_finite() && m.is_finite();
    let xs = sets.iter().flat_map(|s| s.points.iter().filter(|p| finite(p)).map(|p| p.0));
    let ys = sets.iter().flat_map(|s| {
        s.points.iter().filter(|p| finite(p)).flat_map(|&(_, m, e)| {
            let e = if e.is_finite() { e.abs() } else { 0.0 };
            [m - e, m + e]
        })
    });
    let x_range = linear_range(xs);
    let y_range = linear_range(ys);
    let all = sets.iter().flat_map(|s| s.points.iter().map(|p| (p.0, p.1)));
    let corner = quiet_corner(all, x_range.clone(), y_range.clone());
    let mut chart = ChartBuilder::on(area)
        .caption(caption, font(22.0))
        .margin(15)
        .x_label_area_size(55)
        .y_label_area_size(90)
        .build_cartesian_2d(x_range, y_range)?;
    mesh!(chart, x_desc, y_desc);
    let mut labelled = false;
    for set in sets {
        let points: Vec<(f64, f64, f64)> = set.points.iter().copied().filter(finite).collect();
        if points.is_empty() {
            continue;
        }
        let bar = set.colour.stroke_width(1);
        chart.draw_series(
            points
                .iter()
                .filter(|p| p.2.is_finite() && p.2 > 0.0)
                .map(|&(x, m, e)| ErrorBar::new_vertical(x, m - e, m, m + e, bar, 10)),
        )?;
        let xy: Vec<(f64, f64)> = points.iter().map(|p| (p.0, p.1)).collect();
        if set.join && xy.len() >= 2 {
            chart.draw_series(LineSeries::new(xy.clone(), set.colour.stroke_width(2)))?;
        }
        let style = if set.join { set.colour.stroke_width(2) } else { set.colour.filled() };
        draw_markers(&mut chart, &xy, set.marker, style, Some(&set.label))?;
        labelled = true;
    }
    if labelled {
        legend!(chart, corner);
    } else {
        note(area, "no finite values")?;
    }
    Ok(())
}

/// Runs grouped by `key` (equal within 1e-6 relative; NaN keys form one group), in
/// increasing key order, NaN last.
fn groups_by(runs: &[RunReport], key: impl Fn(&RunReport) -> f64) -> Vec<(f64, Vec<&RunReport>)> {
    let mut groups: Vec<(f64, Vec<&RunReport>)> = Vec::new();
    for run in runs {
        let k = key(run);
        let same = |g: &f64| (g.is_nan() && k.is_nan()) || (g - k).abs() <= 1e-6 * g.abs().max(k.abs());
        match groups.iter_mut().find(|(g, _)| same(g)) {
            Some((_, members)) => members.push(run),
            None => groups.push((k, vec![run])),
        }
    }
    groups.sort_by(|a, b| a.0.total_cmp(&b.0));
    groups
}

/// (x, ⟨q⟩) points of a group sorted by x.
fn points_of(
    runs: &[&RunReport],
    x: impl Fn(&RunReport) -> f64,
    q: impl Fn(&RunReport) -> Average,
) -> Vec<(f64, f64, f64)> {
    let mut points: Vec<(f64, f64, f64)> = runs
        .iter()
        .map(|r| {
            let a = q(r);
            (x(r), a.mean, a.stderr)
        })
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    points
}

// ---------------------------------------------------------------------------------------
// Time series of D and A
// ---------------------------------------------------------------------------------------

struct TimeseriesFigure<'a> {
    run: &'a RunReport,
}

impl Figure for TimeseriesFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1100, 900)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let run = self.run;
        let s = &run.series;
        let (w0, w1) = run.window;
        let times = s.time.iter().copied().chain([w0, w1].into_iter().filter(|t| t.is_finite()));
        let t_range = linear_range(times);
        let panels = root.split_evenly((2, 1));
        let rows = [
            ("D [-]", "heterogeneity index D", &s.d, run.d, "⟨D⟩"),
            ("A [-]", "fraction of particles in agglomerates A", &s.a, run.a, "⟨A⟩"),
        ];
        for (panel, (y_desc, title, values, average, symbol)) in panels.iter().zip(rows) {
            let runs = finite_runs(&s.time, values);
            let ys = runs.iter().flatten().map(|p| p.1).chain([average.mean]);
            let y_range = linear_range(ys);
            let caption = format!("{} — {title}", run.name);
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, font(22.0))
                .margin(15)
                .x_label_area_size(55)
                .y_label_area_size(90)
                .build_cartesian_2d(t_range.clone(), y_range.clone())?;
            mesh!(chart, "time t [s]", y_desc);
            let window = w0.max(t_range.start)..w1.min(t_range.end);
            if window.start.is_finite() && window.end > window.start {
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(window.start, y_range.start), (window.end, y_range.end)],
                        BLACK.mix(0.08).filled(),
                    )))?
                    .label(format!("steady window {} – {} s", significant(w0, 3), significant(w1, 3)))
                    .legend(|(x, y)| Rectangle::new([(x, y - 6), (x + 18, y + 6)], BLACK.mix(0.15).filled()));
                if average.mean.is_finite() {
                    let line = [(window.start, average.mean), (window.end, average.mean)];
                    chart
                        .draw_series(DashedLineSeries::new(line, 8, 5, AXIS_COLOURS[1].stroke_width(2)))?
                        .label(format!("{symbol} = {}", average_text(&average)))
                        .legend(|(x, y)| PathElement::new([(x, y), (x + 18, y)], AXIS_COLOURS[1].stroke_width(2)));
                }
            }
            let style = GROUP_COLOURS[0].stroke_width(2);
            let mut first = true;
            for points in &runs {
                if points.len() == 1 {
                    chart.draw_series(points.iter().map(|&p| Circle::new(p, 3, GROUP_COLOURS[0].filled())))?;
                } else {
                    let series = chart.draw_series(LineSeries::new(points.clone(), style))?;
                    if first {
                        series
                            .label(y_desc.split(' ').next().unwrap_or(""))
                            .legend(move |(x, y)| PathElement::new([(x, y), (x + 18, y)], style));
                        first = false;
                    }
                }
            }
            if runs.is_empty() {
                note(panel, "no finite values")?;
            }
            let corner = quiet_corner(runs.iter().flatten().copied(), t_range.clone(), y_range.clone());
            legend!(chart, corner);
        }
        Ok(())
    }
}

/// `timeseries_<run name>`: D(t) and A(t) in two panels, the steady window shaded and
/// the window means dashed.
///
/// # Errors
/// [`FigureError::Missing`] when no row has a finite time with a finite D or A; drawing
/// or writing errors.
pub fn timeseries(run: &RunReport, out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    timeseries_as(run, &file_stem(&run.name), out)
}

fn timeseries_as(run: &RunReport, stem: &str, out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let s = &run.series;
    if finite_runs(&s.time, &s.d).is_empty() && finite_runs(&s.time, &s.a).is_empty() {
        return Err(FigureError::Missing {
            figure: format!("timeseries_{stem}"),
            what: format!("time-series rows with a finite time and D or A in run {}", run.name),
        });
    }
    save(out, &format!("timeseries_{stem}"), &TimeseriesFigure { run })
}

// ---------------------------------------------------------------------------------------
// Fig. 2: <D>, <A> (with Eq. 1) and <a> against W/d
// ---------------------------------------------------------------------------------------

struct SizeFigure<'a> {
    runs: &'a [RunReport],
}

fn bond_label(bo: f64) -> String {
    format!("Bo = {}", significant(bo, 3))
}

impl Figure for SizeFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1650, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let groups = groups_by(self.runs, |r| r.bond_number);
        let width = |r: &RunReport| r.width_d;
        let sets = |q: fn(&RunReport) -> Average| -> Vec<PointSet> {
            groups
                .iter()
                .enumerate()
                .map(|(k, (bo, members))| PointSet {
                    label: bond_label(*bo),
                    colour: GROUP_COLOURS[k % GROUP_COLOURS.len()],
                    marker: MARKERS[k % MARKERS.len()],
                    join: false,
                    points: points_of(members, width, q),
                })
                .collect()
        };
        let panels = root.split_evenly((1, 3));
        points_panel(&panels[0], "(a) heterogeneity index", "W/d [-]", "⟨D⟩ [-]", &sets(|r| r.d))?;
        let mut a_sets = sets(|r| r.a);
        for (k, (bo, members)) in groups.iter().enumerate() {
            let predicted = |r: &RunReport| Average {
                mean: r.model.map_or(f64::NAN, |m: PsiModel| m.predicted_a),
                stderr: f64::NAN,
            };
            a_sets.push(PointSet {
                label: format!("Eq. 1, {}", bond_label(*bo)),
                colour: GROUP_COLOURS[k % GROUP_COLOURS.len()],
                marker: Marker::Cross,
                join: true,
                points: points_of(members, width, predicted),
            });
        }
        points_panel(&panels[1], "(b) fraction in agglomerates", "W/d [-]", "⟨A⟩ [-]", &a_sets)?;
        points_panel(
            &panels[2],
            "(b, inset) mean agglomerate size",
            "W/d [-]",
            "⟨a⟩ [particles]",
            &sets(|r| r.mean_size),
        )?;
        Ok(())
    }
}

/// `fig2_size`: ⟨D⟩, ⟨A⟩ (with the Eq. 1 prediction) and ⟨a⟩ against W/d, error bars
/// one standard error, one series per Bond number.
///
/// # Errors
/// [`FigureError::Missing`] without runs; drawing or writing errors.
pub fn fig2_size(runs: &[RunReport], out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    if runs.is_empty() {
        return Err(FigureError::Missing { figure: "fig2_size".into(), what: "runs".into() });
    }
    save(out, "fig2_size", &SizeFigure { runs })
}

// ---------------------------------------------------------------------------------------
// Fig. 3a: the fluctuation pdf
// ---------------------------------------------------------------------------------------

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

struct VelocityPdfFigure<'a> {
    run: &'a RunReport,
}

/// The standard normal density.
fn gaussian(c: f64) -> f64 {
    (-0.5 * c * c).exp() / (2.0 * std::f64::consts::PI).sqrt()
}

impl Figure for VelocityPdfFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000 + SIDE_LEGEND, 760)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let h = &self.run.fluctuations;
        let centres: Vec<f64> = (0..h.bins()).map(|k| h.centre(k)).collect();
        let densities: [Vec<f64>; 3] = std::array::from_fn(|a| h.density(a));
        let fits: [Option<(f64, f64)>; 3] = std::array::from_fn(|a| fit_stretched_exponential(&centres, &densities[a]));
        let positive = densities.iter().flatten().copied();
        let peaks = fits.iter().flatten().map(|f| f.0).chain([gaussian(0.0)]);
        let y_range = log_range(positive.chain(peaks)).unwrap_or(1e-6..1.0);
        let r = if h.range.is_finite() && h.range > 0.0 { h.range } else { 8.0 };
        let x_range = -r..r;
        let samples: u64 = h.counts[0].iter().sum::<u64>() + h.outside[0];
        let caption = format!("{} — velocity fluctuations ({samples} samples per direction)", self.run.name);
        let (plot, side) = root.split_horizontally(root.dim_in_pixel().0 - SIDE_LEGEND);
        let mut chart = ChartBuilder::on(&plot)
            .caption(caption, font(22.0))
            .margin(15)
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(x_range.clone(), y_range.clone().log_scale())?;
        mesh!(chart, "c = v'_i / √T_i [-]", "pdf f(c) [-]");
        let mut legend: Vec<(Swatch, String)> = Vec::new();
        let curve = |f: &dyn Fn(f64) -> f64| -> Vec<Vec<(f64, f64)>> {
            let n = 400;
            let xs: Vec<f64> = (0..=n).map(|k| -r + 2.0 * r * k as f64 / n as f64).collect();
            // Points below the axis are left out, which splits the curve into runs.
            let ys: Vec<f64> =
                xs.iter().map(|&c| f(c)).map(|y| if inside(&y_range, y) { y } else { f64::NAN }).collect();
            finite_runs(&xs, &ys)
        };
        let dashed = BLACK.stroke_width(2);
        for run in curve(&gaussian) {
            chart.draw_series(DashedLineSeries::new(run, 8, 5, dashed))?;
        }
        legend.push((Swatch::Dashed(dashed), "Gaussian exp(-c²/2)/√(2π)".into()));
        let markers = [Marker::Circle, Marker::Triangle, Marker::Square];
        for a in 0..3 {
            let colour = AXIS_COLOURS[a];
            let points: Vec<(f64, f64)> = centres
                .iter()
                .zip(&densities[a])
                .filter(|(_, &f)| f > 0.0 && inside(&y_range, f))
                .map(|(&c, &f)| (c, f))
                .collect();
            if points.is_empty() {
                continue;
            }
            let style = if a == 1 { colour.filled() } else { colour.stroke_width(2) };
            draw_markers(&mut chart, &points, markers[a], style, None)?;
            legend.push((Swatch::Marker(markers[a], style), format!("v'_{0} / √T_{0}", AXIS_NAMES[a])));
            if let Some((a1, a2)) = fits[a] {
                let fit = move |c: f64| a1 * (-(c / a2).abs().powf(1.5)).exp();
                let line = colour.stroke_width(2);
                for run in curve(&fit) {
                    chart.draw_series(LineSeries::new(run, line))?;
                }
                let text = format!("fit {}: A1 = {}, A2 = {}", AXIS_NAMES[a], significant(a1, 3), significant(a2, 3));
                legend.push((Swatch::Line(line), text));
            }
        }
        legend.push((Swatch::Blank, "fits: A1 exp(-|c/A2|^1.5)".into()));
        side_legend(&side, 60, &legend)
    }
}

/// `fig3a_velocity_pdf_<run name>`: pdf of c = v'_i/√T_i for x, y, z on a log axis with
/// the unit Gaussian and the fitted A₁ exp(−|c/A₂|^{3/2}) (values in the legend).
///
/// # Errors
/// [`FigureError::Missing`] when the fluctuation histogram has no counts; drawing or
/// writing errors.
pub fn fig3a_velocity_pdf(run: &RunReport, out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    fig3a_velocity_pdf_as(run, &file_stem(&run.name), out)
}

fn fig3a_velocity_pdf_as(run: &RunReport, stem: &str, out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let h = &run.fluctuations;
    if h.bins() == 0 || h.counts.iter().all(|c| c.iter().all(|&n| n == 0)) {
        return Err(FigureError::Missing {
            figure: format!("fig3a_velocity_pdf_{stem}"),
            what: format!("velocity fluctuations inside ±{} √T in run {}", h.range, run.name),
        });
    }
    save(out, &format!("fig3a_velocity_pdf_{stem}"), &VelocityPdfFigure { run })
}

// ---------------------------------------------------------------------------------------
// Fig. 3b-c: <T_i> and <v_i> against W/d
// ---------------------------------------------------------------------------------------

struct TemperatureVelocityFigure<'a> {
    runs: &'a [RunReport],
}

/// One point set per direction and group: colour by direction, marker by group.
fn direction_sets(
    groups: &[(f64, Vec<&RunReport>)],
    group_label: impl Fn(f64) -> String,
    x: impl Fn(&RunReport) -> f64 + Copy,
    q: impl Fn(&RunReport, usize) -> Average + Copy,
    symbol: &str,
) -> Vec<PointSet> {
    let mut sets = Vec::new();
    for (g, (key, members)) in groups.iter().enumerate() {
        for a in 0..3 {
            let mut label = format!("{symbol}_{}", AXIS_NAMES[a]);
            if groups.len() > 1 {
                label.push_str(&format!(", {}", group_label(*key)));
            }
            sets.push(PointSet {
                label,
                colour: AXIS_COLOURS[a],
                marker: MARKERS[g % MARKERS.len()],
                join: false,
                points: points_of(members, x, move |r| q(r, a)),
            });
        }
    }
    sets
}

impl Figure for TemperatureVelocityFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1300, 580)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let groups = groups_by(self.runs, |r| r.bond_number);
        let width = |r: &RunReport| r.width_d;
        let panels = root.split_evenly((1, 2));
        let t = direction_sets(&groups, bond_label, width, |r, a| r.temperature[a], "T");
        points_panel(&panels[0], "(b) granular temperature", "W/d [-]", "⟨T_i⟩ [m²/s²]", &t)?;
        let v = direction_sets(&groups, bond_label, width, |r, a| r.velocity[a], "v");
        points_panel(&panels[1], "(c) mean particle velocity", "W/d [-]", "⟨v_i⟩ [m/s]", &v)?;
        Ok(())
    }
}

/// `fig3bc_temperature_velocity`: ⟨T_i⟩ and ⟨v_i⟩ against W/d for i = x, y, z.
///
/// # Errors
/// [`FigureError::Missing`] without runs; drawing or writing errors.
pub fn fig3bc_temperature_velocity(runs: &[RunReport], out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    if runs.is_empty() {
        return Err(FigureError::Missing { figure: "fig3bc_temperature_velocity".into(), what: "runs".into() });
    }
    save(out, "fig3bc_temperature_velocity", &TemperatureVelocityFigure { runs })
}

// ---------------------------------------------------------------------------------------
// Fig. 4: impact-velocity distribution
// ---------------------------------------------------------------------------------------

/// Per-bin density of a histogram in s/cm, normalised by `total` impacts: (lower edge,
/// upper edge, density) in cm/s for the bins with impacts.
fn impact_density(h: &ImpactHistogram, total: u64) -> Vec<(f64, f64, f64)> {
    if total == 0 {
        return Vec::new();
    }
    (0..h.bins())
        .filter(|&k| h.counts[k] > 0)
        .map(|k| {
            let (lo, hi) = (100.0 * h.edge(k), 100.0 * h.edge(k + 1));
            (lo, hi, h.counts[k] as f64 / (total as f64 * (hi - lo)))
        })
        .filter(|b| b.0.is_finite() && b.1 > b.0 && b.2.is_finite())
        .collect()
}

/// The outline of a step histogram, split where bins are empty.
fn step_outline(bins: &[(f64, f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut last_hi = f64::NAN;
    for &(lo, hi, f) in bins {
        if runs.is_empty() || (lo - last_hi).abs() > 1e-9 * lo {
            runs.push(Vec::new());
        }
        let run = runs.last_mut().expect("just pushed");
        run.push((lo, f));
        run.push((hi, f));
        last_hi = hi;
    }
    runs
}

struct ImpactFigure<'a> {
    run: &'a RunReport,
    psi: Option<PsiModel>,
}

impl Figure for ImpactFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000 + SIDE_LEGEND, 780)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let run = self.run;
        let set = &run.impacts;
        let total = set.all.count();
        let all = impact_density(&set.all, total);
        let tagged = [
            ("singlet–singlet", &set.singlet_singlet, RGBColor(255, 127, 14)),
            ("singlet–doublet", &set.singlet_doublet, RGBColor(148, 103, 189)),
        ]
        .map(|(name, h, colour)| (name, impact_density(h, total), colour));
        let (va, vb) = (100.0 * run.v_a_crit, 100.0 * run.v_b_crit);
        let crit = [va, vb].into_iter().filter(|v| v.is_finite() && *v > 0.0);
        let speeds = all.iter().flat_map(|b| [b.0, b.1]).chain(crit);
        // Decades through the impacts and both critical speeds, within the bins' range.
        let (lo, hi) = (100.0 * set.all.min, 100.0 * set.all.max);
        let x_range =
            log_range(speeds).map(|r| r.start.max(lo)..r.end.min(hi)).filter(|r| r.end > r.start).unwrap_or(lo..hi);
        let densities = all.iter().chain(tagged.iter().flat_map(|t| t.1.iter())).map(|b| b.2);
        let y_range = log_range(densities).unwrap_or(1e-6..1.0);
        let caption = format!(
            "{} — normal impact speeds ({total} impacts; {} below, {} above the bins)",
            run.name, set.all.underflow, set.all.overflow
        );
        let (plot, side) = root.split_horizontally(root.dim_in_pixel().0 - SIDE_LEGEND);
        let mut chart = ChartBuilder::on(&plot)
            .caption(caption, font(21.0))
            .margin(15)
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(x_range.clone().log_scale(), y_range.clone().log_scale())?;
        mesh!(chart, "normal impact speed v_n [cm/s]", "f(v_n) [s/cm]");
        let mut legend: Vec<(Swatch, String)> = Vec::new();
        let clamp_x = |v: f64| v.clamp(x_range.start, x_range.end);
        let floor = y_range.start;
        let psi = self.psi;
        let shade = |colour: RGBColor, below: Option<f64>, above: Option<f64>| {
            all.iter()
                .filter_map(|&(lo, hi, f)| {
                    let lo = above.map_or(lo, |v| lo.max(v));
                    let hi = below.map_or(hi, |v| hi.min(v));
                    (hi > lo).then(|| {
                        Rectangle::new(
                            [(clamp_x(lo), floor), (clamp_x(hi), f.min(y_range.end))],
                            colour.mix(0.35).filled(),
                        )
                    })
                })
                .collect::<Vec<_>>()
        };
        if va.is_finite() && va > 0.0 {
            let text = psi.map_or("undefined".to_string(), |m| significant(m.psi_a, 3));
            chart.draw_series(shade(BLACK, Some(va), None))?;
            legend.push((Swatch::Fill(BLACK.mix(0.35)), format!("ψ_a = {text} (v_n < v_a,crit)")));
        }
        if vb.is_finite() && vb > 0.0 {
            let text = psi.map_or("undefined".to_string(), |m| significant(m.psi_b, 3));
            chart.draw_series(shade(RED, None, Some(vb)))?;
            legend.push((Swatch::Fill(RED.mix(0.35)), format!("ψ_b = {text} (v_n > v_b,crit)")));
        }
        let line = BLACK.stroke_width(2);
        for run in step_outline(&all) {
            chart.draw_series(LineSeries::new(run, line))?;
        }
        legend.push((Swatch::Line(line), "all impacts".into()));
        for (name, bins, colour) in &tagged {
            let style = colour.stroke_width(2);
            let outline = step_outline(bins);
            if !outline.is_empty() {
                legend.push((Swatch::Line(style), format!("{name} (share of all)")));
            }
            for run in outline {
                chart.draw_series(LineSeries::new(run, style))?;
            }
        }
        for (name, v, colour) in [("v_a,crit", va, BLACK), ("v_b,crit", vb, RED)] {
            if inside(&x_range, v) {
                let style = colour.stroke_width(2);
                chart.draw_series(DashedLineSeries::new([(v, y_range.start), (v, y_range.end)], 8, 6, style))?;
                legend.push((Swatch::Dashed(style), format!("{name} = {} cm/s", significant(v, 3))));
            }
        }
        if let Some(m) = psi {
            legend.push((Swatch::Blank, format!("Eq. 1: ⟨A⟩ = {}", significant(m.predicted_a, 3))));
            legend.push((Swatch::Blank, format!("run: ⟨A⟩ = {}", average_text(&run.a))));
        }
        side_legend(&side, 60, &legend)
    }
}

/// `fig4_impacts_<run name>`: f(v_n) of all impacts on log-log axes [s/cm against cm/s],
/// with the singlet–singlet and singlet–doublet impacts as fractions of the same total,
/// the ψ_a and ψ_b areas shaded and the critical speeds marked.
///
/// # Errors
/// [`FigureError::Missing`] when no impact lies inside the histogram's bins; drawing or
/// writing errors.
pub fn fig4_impacts(run: &RunReport, out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    fig4_impacts_as(run, &file_stem(&run.name), out)
}

fn fig4_impacts_as(run: &RunReport, stem: &str, out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let all = &run.impacts.all;
    if impact_density(all, all.count()).is_empty() {
        return Err(FigureError::Missing {
            figure: format!("fig4_impacts_{stem}"),
            what: format!(
                "impacts between {} and {} cm/s in run {} ({} recorded)",
                significant(100.0 * all.min, 3),
                significant(100.0 * all.max, 3),
                run.name,
                all.count()
            ),
        });
    }
    // The report's ψ when it has them, else from the histogram itself.
    let psi = run.model.or_else(|| psi_model(all, run.v_a_crit, run.v_b_crit).ok());
    save(out, &format!("fig4_impacts_{stem}"), &ImpactFigure { run, psi })
}

// ---------------------------------------------------------------------------------------
// Fig. 5: the Bond-number sweep
// ---------------------------------------------------------------------------------------

struct BondFigure<'a> {
    runs: &'a [RunReport],
}

impl Figure for BondFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1650, 560)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let groups = groups_by(self.runs, |r| r.width_d);
        let width_label = |w: f64| format!("W = {} d", significant(w, 3));
        let bond = |r: &RunReport| r.bond_number;
        let sets = |q: fn(&RunReport) -> Average| -> Vec<PointSet> {
            groups
                .iter()
                .enumerate()
                .map(|(k, (w, members))| PointSet {
                    label: width_label(*w),
                    colour: GROUP_COLOURS[k % GROUP_COLOURS.len()],
                    marker: MARKERS[k % MARKERS.len()],
                    join: false,
                    points: points_of(members, bond, q),
                })
                .collect()
        };
        let panels = root.split_evenly((1, 3));
        let x_desc = "Bo = F_c/(m g) [-]";
        points_panel(&panels[0], "(a) fraction in agglomerates", x_desc, "⟨A⟩ [-]", &sets(|r| r.a))?;
        points_panel(&panels[1], "(b) heterogeneity index", x_desc, "⟨D⟩ [-]", &sets(|r| r.d))?;
        let t = direction_sets(&groups, width_label, bond, |r, a| r.temperature[a], "T");
        points_panel(&panels[2], "(c) granular temperature", x_desc, "⟨T_i⟩ [m²/s²]", &t)?;
        Ok(())
    }
}

/// `fig5_bond`: ⟨A⟩, ⟨D⟩ and ⟨T_i⟩ against the granular Bond number, one series per box
/// width.
///
/// # Errors
/// [`FigureError::Missing`] without runs; drawing or writing errors.
pub fn fig5_bond(runs: &[RunReport], out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    if runs.is_empty() {
        return Err(FigureError::Missing { figure: "fig5_bond".into(), what: "runs".into() });
    }
    save(out, "fig5_bond", &BondFigure { runs })
}

// ---------------------------------------------------------------------------------------
// riser tradeoff: worst error against cost
// ---------------------------------------------------------------------------------------

/// Marks the points of `points`, (cost, error) pairs, that lie on the Pareto front: no
/// other point is as cheap and as accurate and strictly better in one of the two. Equal
/// points do not dominate each other, so all copies of a front point are on the front.
/// A point with a NaN coordinate is never on the front and dominates nothing. O(n²):
/// a study has tens of settings.
#[must_use]
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<bool> {
    points
        .iter()
        .map(|&(cost, error)| {
            !cost.is_nan()
                && !error.is_nan()
                // NaN compares false, so NaN points never dominate.
                && !points.iter().any(|&(c, e)| c <= cost && e <= error && (c < cost || e < error))
        })
        .collect()
}

/// Where a zero error is drawn on the log axis [%]: 1e-4 %, or a decade below the
/// smallest positive error when that is close to or under 1e-4 %, so a clamped zero is
/// never mistaken for (or drawn above) a measured error.
const ZERO_ERROR_FLOOR_PERCENT: f64 = 1e-4;

/// Colours of the knobs, in the order of [`Knob::ALL`] so a knob keeps its colour in
/// every study. Black is left for the Pareto front.
const KNOB_COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];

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

/// One drawable setting: cost relative to its ladder's reference, worst error (a
/// fraction) and that measure's standard error.
struct TradeoffPoint {
    cost: f64,
    error: f64,
    stderr: f64,
    label: String,
}

/// One knob's ladder as drawn, with what was left out.
struct TradeoffLadder {
    knob: Knob,
    points: Vec<TradeoffPoint>,
    settings: usize,
    failed: usize,
    /// Settings that ran but have no finite error or no positive finite cost.
    undrawable: usize,
    /// Without its reference no setting of the ladder has a relative error.
    reference_failed: bool,
}

fn tradeoff_ladders(study: &[Vec<Trial>]) -> Vec<TradeoffLadder> {
    study
        .iter()
        .filter_map(|rows| {
            let reference = rows.first()?;
            let mut ladder = TradeoffLadder {
                knob: reference.setting.knob,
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
                let measured = row.measures.iter().any(|m| tradeoff::error(m, lookup(m.name)).0.is_finite());
                let cost = row.relative_cost;
                if !(measured && cost.is_finite() && cost > 0.0) {
                    ladder.undrawable += 1;
                    continue;
                }
                let (error, stderr) = tradeoff::worst(row, reference);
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

/// A log range through the positive finite values, `pad` decades wider on each side
/// and at least one decade wide (so 1-2-5 ticks always fall inside); None without any.
fn log_span(values: impl IntoIterator<Item = f64>, pad: f64) -> Option<Range<f64>> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if lo > hi {
        return None;
    }
    let (mut a, mut b) = (lo.log10() - pad, hi.log10() + pad);
    if b - a < 1.0 {
        let mid = 0.5 * (a + b);
        (a, b) = (mid - 0.5, mid + 0.5);
    }
    Some(10f64.powf(a.max(-300.0))..10f64.powf(b.min(300.0)))
}

/// Ticks of a log axis: 1, 2, 5 per decade over at most 2.5 decades, else powers of ten,
/// every second, third, … power beyond 9 decades so the labels do not crowd.
fn log_ticks(range: &Range<f64>) -> Vec<f64> {
    let (a, b) = (range.start.log10(), range.end.log10());
    if !(a.is_finite() && b.is_finite() && b > a) {
        return Vec::new();
    }
    let decades = b - a;
    let mantissas: &[f64] = if decades <= 2.5 { &[1.0, 2.0, 5.0] } else { &[1.0] };
    let every = (decades / 9.0).ceil().max(1.0) as i32;
    let mut ticks = Vec::new();
    for k in (a.floor() as i32)..=(b.ceil() as i32) {
        if k.rem_euclid(every) != 0 {
            continue;
        }
        for m in mantissas {
            let v = m * 10f64.powi(k);
            // A relative slack of 1e-9 keeps a tick that sits on the range's end.
            if v >= range.start * (1.0 - 1e-9) && v <= range.end * (1.0 + 1e-9) {
                ticks.push(v);
            }
        }
    }
    ticks
}

/// A rectangle in pixels, for keeping point labels off markers and each other.
#[derive(Clone, Copy)]
struct PixelBox {
    x0: i32,
    y0: i32,
    x1: i32,
    y1: i32,
}

impl PixelBox {
    fn around((x, y): (i32, i32), r: i32) -> Self {
        Self { x0: x - r, y0: y - r, x1: x + r, y1: y + r }
    }

    fn overlap(&self, other: &Self) -> i64 {
        let w = (self.x1.min(other.x1) - self.x0.max(other.x0)).max(0);
        let h = (self.y1.min(other.y1) - self.y0.max(other.y0)).max(0);
        i64::from(w) * i64::from(h)
    }

    /// Area of `self` outside `frame`.
    fn outside(&self, frame: &Self) -> i64 {
        let area = i64::from(self.x1 - self.x0) * i64::from(self.y1 - self.y0);
        area - self.overlap(frame)
    }
}

/// Top-left offset from the point of a `w` × `h` label at each candidate place, nearest
/// first: right, left, above, below, then diagonals and a row further out.
fn label_offsets(w: i32, h: i32) -> Vec<(i32, i32)> {
    let gap = 8;
    let mut offsets = vec![
        (gap, -h / 2),
        (-w - gap, -h / 2),
        (-w / 2, -h - gap),
        (-w / 2, gap),
        (gap, -h - gap / 2),
        (gap, gap / 2),
        (-w - gap, -h - gap / 2),
        (-w - gap, gap / 2),
    ];
    for row in [2, 3] {
        offsets.extend([(gap, -h / 2 - row * h), (gap, -h / 2 + row * h), (-w - gap, -h / 2 - row * h)]);
        offsets.extend([(-w - gap, -h / 2 + row * h)]);
    }
    offsets
}

struct TradeoffFigure {
    scene: String,
    ladders: Vec<TradeoffLadder>,
    tolerance: f64,
}

impl Figure for TradeoffFigure {
    fn size(&self) -> (u32, u32) {
        (1050 + SIDE_LEGEND, 780)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let points: Vec<&TradeoffPoint> = self.ladders.iter().flat_map(|l| &l.points).collect();
        let percent = |e: f64| 100.0 * e;
        let zeros = points.iter().any(|p| p.error == 0.0);
        let smallest = points.iter().map(|p| percent(p.error)).filter(|&e| e > 0.0).fold(f64::INFINITY, f64::min);
        let floor = if smallest < 10.0 * ZERO_ERROR_FLOOR_PERCENT {
            10f64.powf(smallest.log10().floor() - 1.0)
        } else {
            ZERO_ERROR_FLOOR_PERCENT
        };
        let shown = |e: f64| if e > 0.0 { percent(e) } else { floor };
        let tolerance = percent(self.tolerance);
        let tolerance = (tolerance.is_finite() && tolerance > 0.0).then_some(tolerance);
        let x_range = log_span(points.iter().map(|p| p.cost), 0.12).unwrap_or(0.1..1.0);
        let ys = points.iter().flat_map(|p| [shown(p.error), percent(p.error + 2.0 * p.stderr)]);
        let y_range = log_span(ys.chain(tolerance), 0.15).unwrap_or(1e-4..1.0);
        let caption = format!("{} — worst error against cost, {} settings", self.scene, points.len());
        let (plot, side) = root.split_horizontally(root.dim_in_pixel().0 - SIDE_LEGEND);
        let mut chart = ChartBuilder::on(&plot)
            .caption(caption, font(21.0))
            .margin(15)
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(
                x_range.clone().log_scale().with_key_points(log_ticks(&x_range)),
                y_range.clone().log_scale().with_key_points(log_ticks(&y_range)),
            )?;
        mesh!(chart, "cost relative to the ladder's reference [-]", "worst relative error [%]");
        let mut legend: Vec<(Swatch, String)> = Vec::new();

        if let Some(t) = tolerance {
            let style = BLACK.mix(0.5).stroke_width(2);
            chart.draw_series(LineSeries::new([(x_range.start, t), (x_range.end, t)], style))?;
            legend.push((Swatch::Line(style), format!("tolerance {} %", significant(t, 3))));
        }

        // The front over every knob: the least error bought at each cost.
        let pairs: Vec<(f64, f64)> = points.iter().map(|p| (p.cost, p.error)).collect();
        let on_front = pareto_front(&pairs);
        let mut front: Vec<(f64, f64)> =
            pairs.iter().zip(&on_front).filter(|(_, &on)| on).map(|(&(c, e), _)| (c, shown(e))).collect();
        front.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
        if let (Some(&first), Some(&last)) = (front.first(), front.last()) {
            // A step: a setting's error holds until a dearer one does better, and past
            // the dearest front point nothing does.
            let mut step = vec![first];
            for pair in front.windows(2) {
                step.push((pair[1].0, pair[0].1));
                step.push(pair[1]);
            }
            step.push((x_range.end, last.1));
            let style = BLACK.stroke_width(3);
            chart.draw_series(DashedLineSeries::new(step, 12, 7, style))?;
            legend.push((Swatch::Dashed(style), "Pareto front over all knobs".into()));
        }

        let mut bars = false;
        for ladder in &self.ladders {
            let k = Knob::ALL.iter().position(|&k| k == ladder.knob).unwrap_or(0);
            let (colour, marker) = (KNOB_COLOURS[k % KNOB_COLOURS.len()], MARKERS[k % MARKERS.len()]);
            let name = ladder.knob.name();
            if ladder.reference_failed {
                legend.push((Swatch::Blank, format!("{name}: reference failed, ladder not drawn")));
                continue;
            }
            let xy: Vec<(f64, f64)> = ladder.points.iter().map(|p| (p.cost, shown(p.error))).collect();
            let bar = colour.stroke_width(1);
            let noisy: Vec<&TradeoffPoint> = ladder.points.iter().filter(|p| p.stderr > 0.0).collect();
            bars |= !noisy.is_empty();
            chart.draw_series(noisy.into_iter().map(|p| {
                // The lower end may fall below zero error: it stops at the axis.
                let (mid, hi) = (shown(p.error), percent(p.error + 2.0 * p.stderr));
                let lo = percent(p.error - 2.0 * p.stderr).max(y_range.start);
                ErrorBar::new_vertical(p.cost, lo.min(mid), mid, hi.max(mid), bar, 10)
            }))?;
            if xy.len() >= 2 {
                chart.draw_series(LineSeries::new(xy.clone(), colour.mix(0.8).stroke_width(2)))?;
            }
            // Filled and 2 px wide, so the cross marker is as visible as the solid ones.
            draw_markers(&mut chart, &xy, marker, colour.filled().stroke_width(2), None)?;
            let mut text = format!("{name}: {} of {} settings", ladder.points.len(), ladder.settings);
            if ladder.failed > 0 {
                text.push_str(&format!(", {} failed", ladder.failed));
            }
            if ladder.undrawable > 0 {
                text.push_str(&format!(", {} unmeasured", ladder.undrawable));
            }
            legend.push((Swatch::Series(marker, colour), text));
        }

        let ring = BLACK.stroke_width(2);
        let ringed: Vec<(f64, f64)> =
            pairs.iter().zip(&on_front).filter(|(_, &on)| on).map(|(&(c, e), _)| (c, shown(e))).collect();
        chart.draw_series(ringed.iter().map(|&p| Circle::new(p, 10, ring)))?;
        if !ringed.is_empty() {
            legend.push((Swatch::Marker(Marker::Circle, ring), "ringed: on the Pareto front".into()));
        }
        self.label_points(&chart, &plot, &points, &on_front, shown)?;

        legend.push((Swatch::Blank, "error: the worst measure of a setting".into()));
        if bars {
            legend.push((Swatch::Blank, "bars: ±2 standard errors".into()));
        }
        if zeros {
            legend.push((Swatch::Blank, format!("error 0 plotted at {} %", significant(floor, 2))));
        }
        if points.is_empty() {
            note(&plot, "no setting with a finite cost and error")?;
        }
        side_legend(&side, 60, &legend)
    }
}

impl TradeoffFigure {
    /// Writes each point's short label beside it, at the first candidate place that
    /// covers no marker, ring or earlier label (else the least covered one).
    fn label_points<DB: DrawingBackend, X: Ranged<ValueType = f64>, Y: Ranged<ValueType = f64>>(
        &self,
        chart: &ChartContext<'_, DB, Cartesian2d<X, Y>>,
        plot: &DrawingArea<DB, Shift>,
        points: &[&TradeoffPoint],
        on_front: &[bool],
        shown: impl Fn(f64) -> f64,
    ) -> Result<(), DrawFail> {
        let style = font(13.0).color(&RGBColor(60, 60, 60));
        let pixels: Vec<(i32, i32)> = points.iter().map(|p| chart.backend_coord(&(p.cost, shown(p.error)))).collect();
        let mut taken: Vec<PixelBox> =
            pixels.iter().zip(on_front).map(|(&c, &ring)| PixelBox::around(c, if ring { 11 } else { 6 })).collect();
        let (xs, ys) = chart.plotting_area().get_pixel_range();
        let frame = PixelBox { x0: xs.start, y0: ys.start, x1: xs.end, y1: ys.end };
        let base = plot.get_base_pixel();
        // Points drawn on top of each other (the references of several ladders are often
        // the same scene) share one label, "hertz / E x 1", rather than two that read as one.
        let mut groups: Vec<((i32, i32), String)> = Vec::new();
        for (p, &(px, py)) in points.iter().zip(&pixels) {
            if p.label.is_empty() {
                continue;
            }
            match groups.iter_mut().find(|((x, y), _)| (x - px).abs() <= 3 && (y - py).abs() <= 3) {
                Some((_, text)) if !text.split(" / ").any(|l| l == p.label) => {
                    text.push_str(" / ");
                    text.push_str(&p.label);
                }
                Some(_) => {}
                None => groups.push(((px, py), p.label.clone())),
            }
        }
        for ((px, py), label) in groups {
            let (w, h) = plot.estimate_text_size(&label, &style)?;
            let (w, h) = (w as i32, h as i32);
            let place =
                |&(dx, dy): &(i32, i32)| PixelBox { x0: px + dx, y0: py + dy, x1: px + dx + w, y1: py + dy + h };
            // Leaving the frame costs more than covering a marker.
            let crowding = |b: &PixelBox| 4 * b.outside(&frame) + taken.iter().map(|t| t.overlap(b)).sum::<i64>();
            let best = label_offsets(w, h)
                .iter()
                .map(place)
                .min_by_key(|b| crowding(b))
                .expect("label_offsets is never empty");
            plot.draw(&Text::new(label, (best.x0 - base.0, best.y0 - base.1), style.clone()))?;
            taken.push(best);
        }
        Ok(())
    }
}

/// `tradeoff`: the worst relative error of every setting of a `riser tradeoff` study
/// against its cost relative to its ladder's reference, both on log axes, one series
/// per knob, error bars ±2 standard errors of the worst measure, the Pareto front over
/// all knobs as a dashed step with its points ringed, and `tolerance` (a fraction) as a
/// horizontal line. Failed settings are left out (and counted in the legend); a ladder
/// whose reference failed is not drawn. Zero errors are drawn at a floor the legend
/// names (normally 1e-4 %).
///
/// # Errors
/// [`FigureError::Missing`] when no setting ran with a finite cost and error; drawing or
/// writing errors.
pub fn tradeoff(study: &[Vec<Trial>], tolerance: f64, out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let ladders = tradeoff_ladders(study);
    if ladders.iter().all(|l| l.points.is_empty()) {
        let settings: usize = study.iter().map(Vec::len).sum();
        let failed: usize = study.iter().flatten().filter(|t| t.failure.is_some()).count();
        return Err(FigureError::Missing {
            figure: "tradeoff".into(),
            what: format!("setting with a finite cost and error ({settings} settings, {failed} failed)"),
        });
    }
    let scene = study.iter().flatten().next().map_or_else(String::new, |t| t.setting.scene.name.clone());
    save(out, "tradeoff", &TradeoffFigure { scene, ladders, tolerance })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_are_finite_and_wide() {
        assert_eq!(linear_range([]), 0.0..1.0);
        assert_eq!(linear_range([f64::NAN]), 0.0..1.0);
        let r = linear_range([2.0]);
        assert!(r.start < 2.0 && r.end > 2.0);
        let r = linear_range([0.0, 0.0]);
        assert!(r.start < 0.0 && r.end > 0.0);
        let r = log_range([1e-3, 0.5, 0.0, -1.0, f64::NAN]).unwrap();
        assert!(r.start <= 1e-3 && r.end >= 0.5);
        assert!(log_range([0.0, -1.0]).is_none());
    }

    #[test]
    fn numbers_read_well() {
        assert_eq!(significant(0.012345, 3), "0.0123");
        assert_eq!(significant(1.5e-4, 3), "1.5e-4");
        assert_eq!(significant(250.0, 3), "250");
        assert_eq!(tick(0.25), "0.25");
        assert_eq!(tick(1e-5), "1e-5");
        assert_eq!(tick(40.0), "40");
        assert_eq!(file_stem("w60/run 1"), "w60_run_1");
        assert_eq!(file_stem(""), "run");
    }

    #[test]
    fn pareto_front_keeps_the_undominated() {
        // (cost, error): (2, 0.5) is beaten by (1, 0.5) at equal error; (3, 0.1) is not.
        let points = [(1.0, 0.5), (2.0, 0.5), (3.0, 0.1), (0.5, 2.0), (4.0, 0.2)];
        assert_eq!(pareto_front(&points), vec![true, false, true, true, false]);
    }

    #[test]
    fn pareto_front_ties_and_nan() {
        // Equal points do not dominate each other: both stay.
        assert_eq!(pareto_front(&[(1.0, 0.1), (1.0, 0.1)]), vec![true, true]);
        // Equal cost, the lower error wins; equal error, the lower cost wins.
        assert_eq!(pareto_front(&[(1.0, 0.1), (1.0, 0.2)]), vec![true, false]);
        assert_eq!(pareto_front(&[(2.0, 0.1), (1.0, 0.1)]), vec![false, true]);
        // A NaN point is never on the front and does not push others off it.
        assert_eq!(pareto_front(&[(f64::NAN, 0.0), (1.0, f64::NAN), (5.0, 5.0)]), vec![false, false, true]);
        // Zero error is a value like any other.
        assert_eq!(pareto_front(&[(1.0, 0.0), (0.5, 0.0), (0.1, 0.3)]), vec![false, true, true]);
    }

    #[test]
    fn pareto_front_of_one_and_none() {
        assert_eq!(pareto_front(&[(3.0, 7.0)]), vec![true]);
        assert_eq!(pareto_front(&[(f64::NAN, f64::NAN)]), vec![false]);
        assert!(pareto_front(&[]).is_empty());
    }

    #[test]
    fn short_labels_drop_the_parenthesis() {
        assert_eq!(short_label("4x (4.000e-7 s, 18 steps per 1 m/s collision)"), "4x");
        assert_eq!(short_label("E x 0.3 (3.00e6 Pa, dt 1.619e-7 s)"), "E x 0.3");
        assert_eq!(short_label("linear, t_c of Hertz at 1 m/s (dt 1.000e-7 s)"), "linear, t_c of Hertz at 1 m/s");
        assert_eq!(short_label("hertz"), "hertz");
        assert_eq!(short_label("(odd)"), "(odd)");
    }

    #[test]
    fn log_axes_have_ticks_inside() {
        let r = log_span([0.0625, 1.0], 0.12).unwrap();
        assert!(r.start < 0.0625 && r.end > 1.0);
        let labels: Vec<String> = log_ticks(&r).into_iter().map(tick).collect();
        assert_eq!(labels, ["0.05", "0.1", "0.2", "0.5", "1"]);
        // One value still gets a decade, and 1-2-5 ticks in it.
        let r = log_span([3.0], 0.0).unwrap();
        assert!((r.end / r.start - 10.0).abs() < 1e-9 && !log_ticks(&r).is_empty());
        // Many decades: powers of ten only, thinned.
        let ticks = log_ticks(&(1e-14..1e3));
        assert!(ticks.len() <= 10 && ticks.iter().all(|t| (t.log10() - t.log10().round()).abs() < 1e-9));
        assert!(log_span([0.0, -1.0, f64::NAN], 0.1).is_none());
    }

    #[test]
    fn finite_runs_break_at_nan() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::NAN];
        assert_eq!(finite_runs(&x, &y), vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
