//! The paper's figures (Liu & Hrenya 2018, Figs. 2–5) and the time series of a run,
//! each written as PNG and SVG by `riser analyze`.

use super::*;
use crate::analysis::fits::fit_stretched_exponential;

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
    keep(fig3a_velocity_pdf_by_width(runs, out))?;
    keep(fig4_impacts_by_width(runs, out))?;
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
        let samples = h.samples(0);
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
// Figs. 3a and 4 across a family: one curve per box width
// ---------------------------------------------------------------------------------------

/// The runs of a family by increasing W, each with its label and colour (runs of
/// several Bond numbers are labelled with both).
fn by_width(runs: &[RunReport]) -> Vec<(&RunReport, String, RGBColor)> {
    let mut sorted: Vec<&RunReport> = runs.iter().collect();
    sorted.sort_by(|a, b| a.width_d.total_cmp(&b.width_d).then(a.bond_number.total_cmp(&b.bond_number)));
    let one_bond = groups_by(runs, |r| r.bond_number).len() == 1;
    sorted
        .into_iter()
        .enumerate()
        .map(|(k, r)| {
            let mut label = format!("W = {} d", significant(r.width_d, 3));
            if !one_bond {
                label.push_str(&format!(", Bo = {}", significant(r.bond_number, 3)));
            }
            (r, label, GROUP_COLOURS[k % GROUP_COLOURS.len()])
        })
        .collect()
}

struct VelocityPdfFamilyFigure<'a> {
    runs: Vec<(&'a RunReport, String, RGBColor)>,
}

impl Figure for VelocityPdfFamilyFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1500 + SIDE_LEGEND, 680)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let (plots, side) = root.split_horizontally(root.dim_in_pixel().0 - SIDE_LEGEND);
        let panels = plots.split_evenly((1, 2));
        let mut legend: Vec<(Swatch, String)> = Vec::new();
        for (panel, (axis, title)) in panels.iter().zip([(0, "(a) transverse, x"), (1, "(b) streamwise, y")]) {
            let densities: Vec<(Vec<f64>, Vec<f64>)> = self
                .runs
                .iter()
                .map(|(r, ..)| {
                    let h = &r.fluctuations;
                    ((0..h.bins()).map(|k| h.centre(k)).collect(), h.density(axis))
                })
                .collect();
            let positive = densities.iter().flat_map(|d| d.1.iter().copied()).chain([gaussian(0.0)]);
            let y_range = log_range(positive).unwrap_or(1e-6..1.0);
            let r = self.runs.iter().map(|(r, ..)| r.fluctuations.range).filter(|r| r.is_finite() && *r > 0.0);
            let r = r.fold(0.0f64, f64::max);
            let r = if r > 0.0 { r } else { 8.0 };
            let mut chart = ChartBuilder::on(panel)
                .caption(title, font(22.0))
                .margin(15)
                .x_label_area_size(55)
                .y_label_area_size(90)
                .build_cartesian_2d(-r..r, y_range.clone().log_scale())?;
            mesh!(chart, format!("c = v'_{0} / √T_{0} [-]", AXIS_NAMES[axis]), "pdf f(c) [-]");
            let xs: Vec<f64> = (0..=400).map(|k| -r + 2.0 * r * f64::from(k) / 400.0).collect();
            let ys: Vec<f64> =
                xs.iter().map(|&c| gaussian(c)).map(|y| if inside(&y_range, y) { y } else { f64::NAN }).collect();
            let dashed = BLACK.stroke_width(2);
            for run in finite_runs(&xs, &ys) {
                chart.draw_series(DashedLineSeries::new(run, 8, 5, dashed))?;
            }
            for ((run, label, colour), (centres, density)) in self.runs.iter().zip(&densities) {
                let ys: Vec<f64> =
                    density.iter().map(|&f| if f > 0.0 && inside(&y_range, f) { f } else { f64::NAN }).collect();
                let line = colour.stroke_width(2);
                for part in finite_runs(centres, &ys) {
                    chart.draw_series(LineSeries::new(part, line))?;
                }
                if axis == 0 {
                    let samples = run.fluctuations.samples(0);
                    legend.push((Swatch::Line(line), format!("{label} ({samples} samples)")));
                }
            }
        }
        legend.push((Swatch::Dashed(BLACK.stroke_width(2)), "Gaussian exp(-c²/2)/√(2π)".into()));
        side_legend(&side, 60, &legend)
    }
}

/// `fig3a_velocity_pdf_by_width`: the transverse (x) and streamwise (y) pdfs of
/// c = v'_i/√T_i of every run, one curve per box width, with the unit Gaussian.
///
/// # Errors
/// [`FigureError::Missing`] unless two or more runs have fluctuation counts; drawing or
/// writing errors.
pub fn fig3a_velocity_pdf_by_width(runs: &[RunReport], out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let stem = "fig3a_velocity_pdf_by_width";
    let runs = two_or_more(runs, stem, "velocity fluctuations", |r| {
        r.fluctuations.bins() > 0 && r.fluctuations.counts.iter().any(|c| c.iter().any(|&n| n > 0))
    })?;
    save(out, stem, &VelocityPdfFamilyFigure { runs: by_width(&runs) })
}

/// The runs with data (`has_data`), when there are two or more: a family figure's.
fn two_or_more(
    runs: &[RunReport],
    figure: &str,
    data: &str,
    has_data: impl Fn(&RunReport) -> bool,
) -> Result<Vec<RunReport>, FigureError> {
    let kept: Vec<RunReport> = runs.iter().filter(|r| has_data(r)).cloned().collect();
    if kept.len() < 2 {
        return Err(FigureError::Missing { figure: figure.into(), what: format!("two or more runs with {data}") });
    }
    Ok(kept)
}

struct ImpactFamilyFigure<'a> {
    runs: Vec<(&'a RunReport, String, RGBColor)>,
}

impl Figure for ImpactFamilyFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (1000 + SIDE_LEGEND + 560, 700)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let (left, inset) = root.split_horizontally(1000 + SIDE_LEGEND);
        let (plot, side) = left.split_horizontally(1000);
        let densities: Vec<Vec<(f64, f64, f64)>> =
            self.runs.iter().map(|(r, ..)| impact_density(&r.impacts.all, r.impacts.all.count())).collect();
        let (va, vb) = (100.0 * self.runs[0].0.v_a_crit, 100.0 * self.runs[0].0.v_b_crit);
        let speeds = densities.iter().flatten().flat_map(|b| [b.0, b.1]);
        let x_range =
            log_range(speeds.chain([va, vb].into_iter().filter(|v| v.is_finite() && *v > 0.0))).unwrap_or(1e-2..1e2);
        let y_range = log_range(densities.iter().flatten().map(|b| b.2)).unwrap_or(1e-6..1.0);
        let mut chart = ChartBuilder::on(&plot)
            .caption("(a) normal impact speeds, all impacts", font(22.0))
            .margin(15)
            .x_label_area_size(55)
            .y_label_area_size(90)
            .build_cartesian_2d(x_range.clone().log_scale(), y_range.clone().log_scale())?;
        mesh!(chart, "normal impact speed v_n [cm/s]", "f(v_n) [s/cm]");
        let mut legend: Vec<(Swatch, String)> = Vec::new();
        for ((run, label, colour), bins) in self.runs.iter().zip(&densities) {
            let line = colour.stroke_width(2);
            for part in step_outline(bins) {
                chart.draw_series(LineSeries::new(part, line))?;
            }
            legend.push((Swatch::Line(line), format!("{label} ({} impacts)", run.impacts.all.count())));
        }
        for (name, v, colour) in [("v_a,crit", va, BLACK), ("v_b,crit", vb, RED)] {
            if inside(&x_range, v) {
                let style = colour.stroke_width(2);
                chart.draw_series(DashedLineSeries::new([(v, y_range.start), (v, y_range.end)], 8, 6, style))?;
                legend.push((Swatch::Dashed(style), format!("{name} = {} cm/s", significant(v, 3))));
            }
        }
        side_legend(&side, 60, &legend)?;
        // ψ with its binomial standard error over the window's impacts.
        let psi = |pick: fn(&PsiModel) -> f64| -> Vec<(f64, f64, f64)> {
            self.runs
                .iter()
                .filter_map(|(r, ..)| {
                    let m = r.model?;
                    let (p, n) = (pick(&m), r.impacts.all.count() as f64);
                    Some((r.width_d, p, (p * (1.0 - p) / n).sqrt()))
                })
                .collect()
        };
        let sets = [
            PointSet {
                label: "ψ_a (v_n < v_a,crit)".into(),
                colour: BLACK,
                marker: Marker::Circle,
                join: false,
                points: psi(|m| m.psi_a),
            },
            PointSet {
                label: "ψ_b (v_n > v_b,crit)".into(),
                colour: RED,
                marker: Marker::Square,
                join: false,
                points: psi(|m| m.psi_b),
            },
        ];
        points_panel(&inset, "(b) ψ_a and ψ_b", "W/d [-]", "ψ [-]", &sets)
    }
}

/// `fig4_impacts_by_width`: f(v_n) of all impacts of every run, one curve per box width,
/// with the critical speeds, and ψ_a, ψ_b against W beside it (the paper's Fig. 4 inset).
///
/// # Errors
/// [`FigureError::Missing`] unless two or more runs have impacts in their bins; drawing or
/// writing errors.
pub fn fig4_impacts_by_width(runs: &[RunReport], out: &Path) -> Result<Vec<PathBuf>, FigureError> {
    let stem = "fig4_impacts_by_width";
    let runs =
        two_or_more(runs, stem, "impacts", |r| !impact_density(&r.impacts.all, r.impacts.all.count()).is_empty())?;
    save(out, stem, &ImpactFamilyFigure { runs: by_width(&runs) })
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
