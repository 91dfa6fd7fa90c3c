//! The figure of `riser tradeoff`: worst error against cost, one series per knob, with
//! the Pareto front over all knobs. It draws what `studies::tradeoff` measured, handed
//! over as [`TradeoffLadder`]s.

use super::*;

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

/// Colours of the knobs, by [`TradeoffLadder::colour`], so a knob keeps its colour in
/// every study. Black is left for the Pareto front.
const KNOB_COLOURS: [RGBColor; 6] = PALETTE;

/// One drawable setting: cost relative to its ladder's reference, worst error (a
/// fraction), that measure's standard error, and its label on the plot.
#[derive(Clone, Debug, PartialEq)]
pub struct TradeoffPoint {
    pub cost: f64,
    pub error: f64,
    pub stderr: f64,
    pub label: String,
}

/// One knob's ladder as drawn, with what was left out.
#[derive(Clone, Debug, PartialEq)]
pub struct TradeoffLadder {
    /// The knob's name.
    pub knob: String,
    /// Its colour and marker, by the knob's place in the list of all knobs, so a knob
    /// keeps its colour in every study.
    pub colour: usize,
    /// Drawable settings, by ascending cost.
    pub points: Vec<TradeoffPoint>,
    pub settings: usize,
    pub failed: usize,
    /// Settings that ran but have no finite error or no positive finite cost.
    pub undrawable: usize,
    /// Without its reference no setting of the ladder has a relative error.
    pub reference_failed: bool,
}

/// A log range through the positive finite values, `pad` decades wider on each side
/// and at least one decade wide (so 1-2-5 ticks always fall inside); None without any.
fn log_span(values: impl IntoIterator<Item = f64>, pad: f64) -> Option<Range<f64>> {
    let (lo, hi) = positive_bounds(values)?;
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
            let k = ladder.colour;
            let (colour, marker) = (KNOB_COLOURS[k % KNOB_COLOURS.len()], MARKERS[k % MARKERS.len()]);
            let name = &ladder.knob;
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
pub fn tradeoff(
    scene: &str,
    ladders: Vec<TradeoffLadder>,
    tolerance: f64,
    out: &Path,
) -> Result<Vec<PathBuf>, FigureError> {
    if ladders.iter().all(|l| l.points.is_empty()) {
        let settings: usize = ladders.iter().map(|l| l.settings).sum();
        let failed: usize = ladders.iter().map(|l| l.failed).sum();
        return Err(FigureError::Missing {
            figure: "tradeoff".into(),
            what: format!("setting with a finite cost and error ({settings} settings, {failed} failed)"),
        });
    }
    save(out, "tradeoff", &TradeoffFigure { scene: scene.to_string(), ladders, tolerance })
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
