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

/// The palette (matplotlib's first six): blue, red, green, purple, orange, brown.
const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(140, 86, 75),
];
/// Colours of the x, y, z directions (x blue, y red, z green throughout).
const AXIS_COLOURS: [RGBColor; 3] = [PALETTE[0], PALETTE[1], PALETTE[2]];
const AXIS_NAMES: [&str; 3] = ["x", "y", "z"];
/// Colours of groups of runs (one per Bond number, or per box width): black, then the palette.
const GROUP_COLOURS: [RGBColor; 6] = [RGBColor(0, 0, 0), PALETTE[0], PALETTE[1], PALETTE[2], PALETTE[3], PALETTE[4]];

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

/// The smallest and the largest of the positive finite values, or None without any.
fn positive_bounds(values: impl IntoIterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.into_iter().filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    (lo <= hi).then_some((lo, hi))
}

/// A decade-aligned range through the positive finite values, or None without any.
fn log_range(values: impl IntoIterator<Item = f64>) -> Option<Range<f64>> {
    let (lo, hi) = positive_bounds(values)?;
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

mod paper;
mod tradeoff;

pub use paper::{
    draw_all, draw_all_report, fig2_size, fig3a_velocity_pdf, fig3a_velocity_pdf_by_width, fig3bc_temperature_velocity,
    fig4_impacts, fig4_impacts_by_width, fig5_bond, file_stem, timeseries, Drawn,
};
pub use tradeoff::{pareto_front, tradeoff, TradeoffLadder, TradeoffPoint};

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
    fn finite_runs_break_at_nan() {
        let x = [0.0, 1.0, 2.0, 3.0, 4.0];
        let y = [1.0, f64::NAN, 2.0, 3.0, f64::NAN];
        assert_eq!(finite_runs(&x, &y), vec![vec![(0.0, 1.0)], vec![(2.0, 2.0), (3.0, 3.0)]]);
    }
}
