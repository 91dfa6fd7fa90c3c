//! `riser snapshot`: a picture of the particles, for looking at a run without ParaView.
//!
//! A slab of the box (20 d thick by default, as the paper's Fig. 1) is drawn in the
//! x–y plane with y up, each particle a disc of its true diameter, coloured by vertical
//! velocity v_y or by agglomerate, with an enlarged square inset (the paper's "enlarged
//! view shows the detected agglomerates from a square region marked on the slice").

use crate::figures::{font, significant, tick_on, write_png, write_svg, DrawFail, Figure, FigureError};
use crate::run::{RunDir, SCENE_FILE};
use crate::scene::Scene;
use plotters::coord::Shift;
use plotters::prelude::*;
use riser_checkpoints::Checkpoint;
use riser_kernels::Particles;
use std::path::{Path, PathBuf};

/// Default slab thickness in particle diameters (the paper's Fig. 1).
pub const DEFAULT_THICKNESS_D: f64 = 20.0;
/// Default side of the inset square in particle diameters.
pub const DEFAULT_INSET_D: f64 = 10.0;

/// What the disc colours show.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SnapshotColour {
    /// Vertical velocity v_y, on a diverging map centred on 0.
    Velocity,
    /// Agglomerate label: singlets grey, each agglomerate its own colour.
    Agglomerate,
}

impl std::str::FromStr for SnapshotColour {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "velocity" => Ok(Self::Velocity),
            "agglomerate" => Ok(Self::Agglomerate),
            other => Err(format!("colour {other:?} is not known: give velocity or agglomerate")),
        }
    }
}

/// How to draw a snapshot. Lengths in metres, like the particle columns.
#[derive(Clone, Debug, PartialEq)]
pub struct SnapshotOptions {
    pub colour: SnapshotColour,
    /// Slab thickness along z [m].
    pub thickness: f64,
    /// z of the slab's mid-plane [m]; None: the middle of the box.
    pub centre_z: Option<f64>,
    /// Centre (x, y) of the inset [m]; None: the slab particle with the most agglomerate
    /// members within the inset square around it (the densest spot without agglomerates).
    pub inset_centre: Option<[f64; 2]>,
    /// Side of the inset square [m]; None: 10 d.
    pub inset_size: Option<f64>,
    /// Simulated time, shown in the title [s], when known.
    pub time: Option<f64>,
}

impl SnapshotOptions {
    /// The defaults for `scene`: velocity colours, a 20 d slab through the middle of the
    /// box, a 10 d inset at the busiest spot.
    #[must_use]
    pub fn for_scene(scene: &Scene) -> Self {
        Self {
            colour: SnapshotColour::Velocity,
            thickness: DEFAULT_THICKNESS_D * scene.diameter,
            centre_z: None,
            inset_centre: None,
            inset_size: None,
            time: None,
        }
    }

    /// The defaults for `scene` with `colour`, a slab `thickness_d` diameters thick and
    /// the simulated `time` in the title.
    fn slab(scene: &Scene, colour: SnapshotColour, thickness_d: f64, time: Option<f64>) -> Self {
        Self { colour, thickness: thickness_d * scene.diameter, time, ..Self::for_scene(scene) }
    }
}

/// Nearest periodic image of a separation on an edge of length `l`: in [−l/2, l/2).
fn wrap(delta: f64, l: f64) -> f64 {
    delta - l * (delta / l + 0.5).floor()
}

/// One particle of the slab, in units of d.
#[derive(Clone, Copy, Debug)]
struct Disc {
    x: f64,
    y: f64,
    radius: f64,
    /// Vertical velocity [m/s], for recolouring on another range.
    vy: f64,
    colour: RGBColor,
    label: u32,
}

/// Diverging blue–grey–red map (Moreland's cool–warm) of s in [−1, 1]. The middle is a
/// light grey, so particles at rest stay visible on the white background.
fn cool_warm(s: f64) -> RGBColor {
    const STOPS: [(f64, [f64; 3]); 5] = [
        (-1.0, [59.0, 76.0, 192.0]),
        (-0.5, [141.0, 176.0, 254.0]),
        (0.0, [221.0, 221.0, 221.0]),
        (0.5, [244.0, 154.0, 123.0]),
        (1.0, [180.0, 4.0, 38.0]),
    ];
    let s = if s.is_nan() { 0.0 } else { s.clamp(-1.0, 1.0) };
    let k = STOPS.windows(2).position(|w| s <= w[1].0).unwrap_or(STOPS.len() - 2);
    let ((s0, c0), (s1, c1)) = (STOPS[k], STOPS[k + 1]);
    let f = (s - s0) / (s1 - s0);
    let mix = |i: usize| (c0[i] + f * (c1[i] - c0[i])).round() as u8;
    RGBColor(mix(0), mix(1), mix(2))
}

const SINGLET_GREY: RGBColor = RGBColor(190, 190, 190);

/// The colour of vertical velocity `vy` on the range ±`limit` [m/s]; grey when unknown.
fn velocity_colour(vy: f64, limit: f64) -> RGBColor {
    if vy.is_finite() {
        cool_warm(vy / limit)
    } else {
        SINGLET_GREY
    }
}

/// A colour for agglomerate `label` ≥ 1: hues a golden angle apart, so neighbouring
/// labels differ strongly.
fn agglomerate_colour(label: u32) -> RGBColor {
    let hue = (f64::from(label) * 0.618_033_988_749_895).fract();
    let lightness = if label % 2 == 0 { 0.42 } else { 0.52 };
    let c = HSLColor(hue, 0.85, lightness).to_rgba();
    RGBColor(c.0, c.1, c.2)
}

/// The slab particle with the most agglomerate members (label > 0) within the square of
/// side `side` around it; without agglomerates, the one with the most particles around
/// it. Ties go to the first in `discs`. Positions and lengths in d.
fn busiest_spot(discs: &[Disc], box_xy: [f64; 2], side: f64) -> Option<[f64; 2]> {
    let members: Vec<&Disc> = discs.iter().filter(|d| d.label > 0).collect();
    let candidates: Vec<&Disc> = if members.is_empty() { discs.iter().collect() } else { members };
    if candidates.is_empty() {
        return None;
    }
    // Cells at least `side` wide, so every neighbour is in the 3 x 3 cells around.
    let cells = box_xy.map(|l| ((l / side).floor() as usize).max(1));
    let cell_of = |d: &Disc| -> [usize; 2] {
        let c = |v: f64, l: f64, n: usize| (((v / l).rem_euclid(1.0)) * n as f64) as usize % n;
        [c(d.x, box_xy[0], cells[0]), c(d.y, box_xy[1], cells[1])]
    };
    let mut grid: Vec<Vec<usize>> = vec![Vec::new(); cells[0] * cells[1]];
    for (k, d) in candidates.iter().enumerate() {
        let [i, j] = cell_of(d);
        grid[j * cells[0] + i].push(k);
    }
    let half = side / 2.0;
    let mut best: Option<(usize, usize)> = None;
    for (k, d) in candidates.iter().enumerate() {
        let [i, j] = cell_of(d);
        let mut around: Vec<usize> = Vec::with_capacity(9);
        for dj in [cells[1] - 1, 0, 1] {
            for di in [cells[0] - 1, 0, 1] {
                let cell = ((j + dj) % cells[1]) * cells[0] + (i + di) % cells[0];
                if !around.contains(&cell) {
                    around.push(cell);
                }
            }
        }
        let count = around
            .iter()
            .flat_map(|&c| &grid[c])
            .filter(|&&m| {
                let o = candidates[m];
                wrap(o.x - d.x, box_xy[0]).abs() <= half && wrap(o.y - d.y, box_xy[1]).abs() <= half
            })
            .count();
        match best {
            Some((_, n)) if count <= n => {}
            _ => best = Some((k, count)),
        }
    }
    best.map(|(k, _)| [candidates[k].x, candidates[k].y])
}

/// Everything the picture needs, in units of d, worked out before drawing.
struct Picture {
    title: String,
    colour: SnapshotColour,
    box_xy: [f64; 2],
    /// Slab discs, back (low z) to front.
    discs: Vec<Disc>,
    inset_centre: [f64; 2],
    inset_side: f64,
    /// Whether the main plot marks the inset's square (not in a row, which has no insets).
    marks_inset: bool,
    /// Colour-bar half range [m/s] (velocity colours).
    limit: f64,
    agglomerates: usize,
    members: usize,
    /// Pixels of the main plot per d.
    scale: f64,
}

const MARGIN: u32 = 15;
const X_LABELS: u32 = 55;
const Y_LABELS: u32 = 75;
const TITLE: u32 = 50;
/// The main plot's longer side [px].
const MAIN_PLOT: f64 = 1400.0;
const INSET_PLOT: u32 = 480;
const INSET_CAPTION: u32 = 36;
const LEGEND: u32 = 190;
/// The colour key at the top of a legend [px]; its notes go below.
const KEY_HEIGHT: u32 = LEGEND - 60;

impl Picture {
    fn main_plot(&self) -> (u32, u32) {
        ((self.box_xy[0] * self.scale).round() as u32, (self.box_xy[1] * self.scale).round() as u32)
    }

    fn left_width(&self) -> u32 {
        self.main_plot().0 + Y_LABELS + 2 * MARGIN
    }

    /// The slab's fraction of particles in agglomerates (0 for an empty slab).
    fn slab_fraction(&self) -> f64 {
        if self.discs.is_empty() {
            0.0
        } else {
            self.members as f64 / self.discs.len() as f64
        }
    }

    fn right_width(&self) -> u32 {
        INSET_PLOT + Y_LABELS + 2 * MARGIN
    }
}

/// Paints white over everything of `panel` outside the chart's plotting area, so discs
/// cut by the frame do not spill into the margins.
fn mask_outside<DB: DrawingBackend, CT: CoordTranslate>(
    panel: &DrawingArea<DB, Shift>,
    plot: &DrawingArea<DB, CT>,
) -> Result<(), DrawFail> {
    let (xs, ys) = plot.get_pixel_range();
    let (bx, by) = panel.get_base_pixel();
    let (w, h) = panel.dim_in_pixel();
    let (w, h) = (w as i32, h as i32);
    let (x0, x1, y0, y1) = (xs.start - bx, xs.end - bx, ys.start - by, ys.end - by);
    for rect in [[(0, 0), (w, y0 - 1)], [(0, y1), (w, h)], [(0, 0), (x0 - 1, h)], [(x1, 0), (w, h)]] {
        if rect[1].0 >= rect[0].0 && rect[1].1 >= rect[0].1 {
            panel.draw(&Rectangle::new(rect, WHITE.filled()))?;
        }
    }
    Ok(())
}

macro_rules! frame_mesh {
    ($chart:expr, $x:expr, $y:expr, $width:expr) => {
        $chart
            .configure_mesh()
            .disable_mesh()
            // About a tick per 60 px, so a narrow box of a row keeps its labels apart.
            .x_labels(($width as usize / 60).clamp(3, 10))
            .x_desc($x)
            .y_desc($y)
            .axis_desc_style(font(19.0))
            .label_style(font(15.0))
            .x_label_formatter(&|v| tick_on(*v, 1.0))
            .y_label_formatter(&|v| tick_on(*v, 1.0))
            .draw()?
    };
}

impl Picture {
    fn draw_main<DB: DrawingBackend>(&self, panel: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let [lx, ly] = self.box_xy;
        let mut chart = ChartBuilder::on(panel)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(0.0..lx, 0.0..ly)?;
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        // The layout makes both scales equal; the mean absorbs a pixel of rounding.
        let scale = 0.5 * (f64::from(pw) / lx + f64::from(ph) / ly);
        let outline = self.colour == SnapshotColour::Agglomerate;
        for d in &self.discs {
            let r = (d.radius * scale).max(0.5);
            // Periodic images of discs cut by the frame, so both halves show.
            for ox in [-lx, 0.0, lx] {
                for oy in [-ly, 0.0, ly] {
                    let (x, y) = (d.x + ox, d.y + oy);
                    if x + d.radius < 0.0 || x - d.radius > lx || y + d.radius < 0.0 || y - d.radius > ly {
                        continue;
                    }
                    chart.draw_series(std::iter::once(Circle::new((x, y), r, d.colour.filled())))?;
                    if outline && d.label > 0 && r >= 2.0 {
                        chart.draw_series(std::iter::once(Circle::new((x, y), r, BLACK.mix(0.6).stroke_width(1))))?;
                    }
                }
            }
        }
        mask_outside(panel, chart.plotting_area())?;
        frame_mesh!(chart, "x/d [-]", "y/d [-] (up)", pw);
        let frame = BLACK.stroke_width(1);
        chart.draw_series(std::iter::once(Rectangle::new([(0.0, 0.0), (lx, ly)], frame)))?;
        if !self.marks_inset {
            return Ok(());
        }
        // The inset's square and its periodic images, each clipped to the box.
        let half = self.inset_side / 2.0;
        let [cx, cy] = self.inset_centre;
        for ox in [-lx, 0.0, lx] {
            for oy in [-ly, 0.0, ly] {
                let (x0, x1) = ((cx - half + ox).max(0.0), (cx + half + ox).min(lx));
                let (y0, y1) = ((cy - half + oy).max(0.0), (cy + half + oy).min(ly));
                if x1 > x0 && y1 > y0 {
                    chart.draw_series(std::iter::once(Rectangle::new([(x0, y0), (x1, y1)], BLACK.stroke_width(2))))?;
                }
            }
        }
        Ok(())
    }

    fn draw_inset<DB: DrawingBackend>(&self, panel: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let (caption, body) = panel.split_vertically(INSET_CAPTION);
        let text = format!("enlarged: {} d square (marked on the slab)", significant(self.inset_side, 3));
        caption.draw(&Text::new(text, (i32::try_from(Y_LABELS + MARGIN).unwrap_or(0), 10), font(18.0)))?;
        let half = self.inset_side / 2.0;
        let [cx, cy] = self.inset_centre;
        let mut chart = ChartBuilder::on(&body)
            .margin(MARGIN)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(cx - half..cx + half, cy - half..cy + half)?;
        let (pw, ph) = chart.plotting_area().dim_in_pixel();
        let scale = 0.5 * (f64::from(pw) + f64::from(ph)) / self.inset_side;
        let [lx, ly] = self.box_xy;
        for d in &self.discs {
            let (dx, dy) = (wrap(d.x - cx, lx), wrap(d.y - cy, ly));
            if dx.abs() > half + d.radius || dy.abs() > half + d.radius {
                continue;
            }
            let p = (cx + dx, cy + dy);
            let r = d.radius * scale;
            chart.draw_series(std::iter::once(Circle::new(p, r, d.colour.filled())))?;
            chart.draw_series(std::iter::once(Circle::new(p, r, BLACK.mix(0.7).stroke_width(1))))?;
        }
        mask_outside(&body, chart.plotting_area())?;
        let width = chart.plotting_area().dim_in_pixel().0;
        frame_mesh!(chart, "x/d [-]", "y/d [-]", width);
        let frame = BLACK.stroke_width(2);
        chart.draw_series(std::iter::once(Rectangle::new([(cx - half, cy - half), (cx + half, cy + half)], frame)))?;
        Ok(())
    }

    fn draw_legend<DB: DrawingBackend>(&self, panel: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let (key, notes) = panel.split_vertically(KEY_HEIGHT);
        draw_key(&key, self.colour, self.limit)?;
        let n = self.discs.len();
        let text = match self.colour {
            SnapshotColour::Velocity => format!(
                "{n} particles in the slab; colours saturate beyond ±{} m/s (99th percentile of |v_y|)",
                significant(self.limit, 3)
            ),
            SnapshotColour::Agglomerate => {
                let fraction = self.slab_fraction();
                format!(
                    "slab: {n} particles, {} in {} agglomerates (A = {fraction:.3})",
                    self.members, self.agglomerates
                )
            }
        };
        notes.draw(&Text::new(text, (KEY_LEFT, 10), font(16.0)))?;
        Ok(())
    }
}

/// Left edge of the colour key's texts [px], in line with the plots' frames.
const KEY_LEFT: i32 = (Y_LABELS + MARGIN) as i32;

/// The colour key: a v_y bar over ±`limit` [m/s], or the agglomerate swatches.
fn draw_key<DB: DrawingBackend>(
    panel: &DrawingArea<DB, Shift>,
    colour: SnapshotColour,
    limit: f64,
) -> Result<(), DrawFail> {
    let left = KEY_LEFT;
    match colour {
        SnapshotColour::Velocity => {
            let lim = limit;
            let mut chart = ChartBuilder::on(panel)
                .margin(MARGIN)
                .margin_top(40)
                .x_label_area_size(X_LABELS)
                .y_label_area_size(Y_LABELS)
                .build_cartesian_2d(-lim..lim, 0.0..1.0)?;
            let steps = 200;
            chart.draw_series((0..steps).map(|k| {
                let a = -lim + 2.0 * lim * k as f64 / steps as f64;
                let b = -lim + 2.0 * lim * (k + 1) as f64 / steps as f64;
                Rectangle::new([(a, 0.0), (b, 1.0)], cool_warm(0.5 * (a + b) / lim).filled())
            }))?;
            chart
                .configure_mesh()
                .disable_mesh()
                .y_labels(0)
                .x_labels(5)
                .x_desc("vertical velocity v_y [m/s]")
                .x_label_formatter(&|v| tick_on(*v, 2.0 * lim))
                .axis_desc_style(font(18.0))
                .label_style(font(15.0))
                .draw()?;
            panel.draw(&Text::new("colour: v_y (red up, blue down)", (left, 8), font(18.0)))?;
        }
        SnapshotColour::Agglomerate => {
            panel.draw(&Text::new("colour: agglomerate", (left, 8), font(18.0)))?;
            let disc = |x: i32, y: i32, c: RGBColor| -> Result<(), DrawFail> {
                panel.draw(&Circle::new((x, y), 8, c.filled()))?;
                panel.draw(&Circle::new((x, y), 8, BLACK.mix(0.6).stroke_width(1)))?;
                Ok(())
            };
            disc(left + 8, 51, SINGLET_GREY)?;
            panel.draw(&Text::new("singlet (no bond)", (left + 26, 42), font(17.0)))?;
            for k in 0..5 {
                disc(left + 8 + 20 * k, 90, agglomerate_colour(k as u32 + 1))?;
            }
            panel.draw(&Text::new("one colour per agglomerate", (left + 106, 81), font(17.0)))?;
        }
    }
    Ok(())
}

impl Figure for Picture {
    fn size(&self) -> (u32, u32) {
        let (_, ph) = self.main_plot();
        let left_h = ph + X_LABELS + 2 * MARGIN;
        let right_h = INSET_CAPTION + INSET_PLOT + X_LABELS + 2 * MARGIN + LEGEND;
        (self.left_width() + self.right_width(), TITLE + left_h.max(right_h))
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let (title, body) = root.split_vertically(TITLE);
        title.draw(&Text::new(self.title.clone(), (20, 14), font(21.0)))?;
        let (left, right) = body.split_horizontally(self.left_width());
        self.draw_main(&left)?;
        let (inset, legend) = right.split_vertically(INSET_CAPTION + INSET_PLOT + X_LABELS + 2 * MARGIN);
        self.draw_inset(&inset)?;
        self.draw_legend(&legend)
    }
}

fn invalid(message: String) -> FigureError {
    FigureError::Invalid(message)
}

/// Draws the slab of `particles` described by `options` into `out` (PNG, or SVG when
/// `out` ends in `.svg`). `labels[id]` is the agglomerate label of particle `id` (0 for
/// a singlet, see `analysis::agglomerate_labels`); an empty slice means no labels.
///
/// # Errors
/// Invalid options (non-positive or non-finite thickness or inset, non-finite centres),
/// particle columns of different lengths, labels that do not cover every id, or a
/// drawing or writing error.
pub fn draw_snapshot(
    particles: &Particles,
    labels: &[u32],
    scene: &Scene,
    options: &SnapshotOptions,
    out: &Path,
) -> Result<(), FigureError> {
    write_image(out, &picture(particles, labels, scene, options)?)
}

/// Writes `figure` to `out`, creating its folder: SVG when `out` ends in `.svg`, else PNG.
fn write_image(out: &Path, figure: &impl Figure) -> Result<(), FigureError> {
    if let Some(dir) = out.parent().filter(|p| !p.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir).map_err(|error| FigureError::Io { path: dir.to_path_buf(), error })?;
    }
    if out.extension().is_some_and(|e| e.eq_ignore_ascii_case("svg")) {
        write_svg(out, figure)
    } else {
        write_png(out, figure)
    }
}

fn picture(
    particles: &Particles,
    labels: &[u32],
    scene: &Scene,
    options: &SnapshotOptions,
) -> Result<Picture, FigureError> {
    let d = scene.diameter;
    if !(d.is_finite() && d > 0.0) {
        return Err(invalid(format!("scene {}: particle diameter {d:e} m must be positive", scene.name)));
    }
    for (axis, l) in scene.box_size.iter().enumerate() {
        if !(l.is_finite() && *l > 0.0) {
            return Err(invalid(format!(
                "scene {}: box edge {} = {l:e} m must be positive",
                scene.name,
                ["x", "y", "z"][axis]
            )));
        }
    }
    let [lx, ly, lz] = scene.box_size;
    let thickness = options.thickness;
    if !(thickness.is_finite() && thickness > 0.0) {
        return Err(invalid(format!("snapshot slab thickness {thickness:e} m must be positive and finite")));
    }
    let centre_z = options.centre_z.unwrap_or(lz / 2.0);
    if !centre_z.is_finite() {
        return Err(invalid(format!("snapshot slab centre z = {centre_z} m must be finite")));
    }
    let inset_side = options.inset_size.unwrap_or(DEFAULT_INSET_D * d);
    if !(inset_side.is_finite() && inset_side > 0.0) {
        return Err(invalid(format!("snapshot inset size {inset_side:e} m must be positive and finite")));
    }
    if let Some(c) = options.inset_centre {
        if !c.iter().all(|v| v.is_finite()) {
            return Err(invalid(format!("snapshot inset centre {c:?} m must be finite")));
        }
    }
    let p = particles;
    let n = p.id.len();
    let lengths = [p.x.len(), p.y.len(), p.z.len(), p.vy.len(), p.radius.len()];
    if lengths.iter().any(|&l| l != n) {
        return Err(invalid(format!(
            "particle columns differ in length: id {n}, x {}, y {}, z {}, vy {}, radius {}",
            lengths[0], lengths[1], lengths[2], lengths[3], lengths[4]
        )));
    }
    if !labels.is_empty() {
        if let Some(&id) = p.id.iter().find(|&&id| id >= labels.len() as u64) {
            return Err(invalid(format!(
                "agglomerate labels cover ids 0..{}, but there is a particle with id {id}",
                labels.len()
            )));
        }
    }
    let label_of = |k: usize| if labels.is_empty() { 0 } else { labels[p.id[k] as usize] };

    // The slab: |z − z_c| ≤ thickness/2 on the periodic z axis, drawn back to front.
    let half = thickness / 2.0;
    let mut slab: Vec<(f64, u64, usize)> = (0..n)
        .filter(|&k| p.x[k].is_finite() && p.y[k].is_finite() && p.z[k].is_finite())
        .map(|k| (wrap(p.z[k] - centre_z, lz), p.id[k], k))
        .filter(|&(dz, _, _)| thickness >= lz || dz.abs() <= half)
        .collect();
    slab.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));

    let limit = {
        let mut speeds: Vec<f64> = slab.iter().map(|&(_, _, k)| p.vy[k].abs()).filter(|v| v.is_finite()).collect();
        speeds.sort_by(f64::total_cmp);
        // The 99th percentile, so a few fast particles do not wash out the rest.
        let v = speeds.get((speeds.len() as f64 * 0.99) as usize).or(speeds.last()).copied().unwrap_or(0.0);
        if v > 0.0 {
            v
        } else {
            1e-3
        }
    };
    let discs: Vec<Disc> = slab
        .iter()
        .map(|&(_, _, k)| {
            let label = label_of(k);
            let colour = match options.colour {
                SnapshotColour::Velocity => velocity_colour(p.vy[k], limit),
                SnapshotColour::Agglomerate if label > 0 => agglomerate_colour(label),
                SnapshotColour::Agglomerate => SINGLET_GREY,
            };
            let r = p.radius[k];
            Disc {
                x: p.x[k].rem_euclid(lx) / d,
                y: p.y[k].rem_euclid(ly) / d,
                radius: if r.is_finite() && r > 0.0 { r / d } else { 0.5 },
                vy: p.vy[k],
                colour,
                label,
            }
        })
        .collect();
    let box_xy = [lx / d, ly / d];
    let inset_side = (inset_side / d).min(box_xy[0]).min(box_xy[1]);
    let inset_centre = match options.inset_centre {
        Some([x, y]) => [x / d, y / d],
        None => busiest_spot(&discs, box_xy, inset_side).unwrap_or([box_xy[0] / 2.0, box_xy[1] / 2.0]),
    };
    let mut clusters: Vec<u32> = discs.iter().map(|d| d.label).filter(|&l| l > 0).collect();
    let members = clusters.len();
    clusters.sort_unstable();
    clusters.dedup();
    let sig = |v: f64| significant(v, 3);
    let mut title = format!(
        "{} — slab z = {}…{} d ({} d thick), {} of {n} particles",
        if scene.name.is_empty() { "riser" } else { &scene.name },
        sig((centre_z - half) / d),
        sig((centre_z + half) / d),
        sig(thickness / d),
        discs.len(),
    );
    if let Some(t) = options.time {
        title.push_str(&format!(", t = {} s", sig(t)));
    }
    Ok(Picture {
        title,
        colour: options.colour,
        box_xy,
        discs,
        inset_centre,
        inset_side,
        marks_inset: true,
        limit,
        agglomerates: clusters.len(),
        members,
        scale: MAIN_PLOT / box_xy[0].max(box_xy[1]),
    })
}

/// One run's slab in a row of slabs (`draw_snapshot_row`).
#[derive(Clone, Copy, Debug)]
pub struct RowPanel<'a> {
    pub particles: &'a Particles,
    /// Agglomerate labels by id, as for `draw_snapshot`; empty: none.
    pub labels: &'a [u32],
    pub scene: &'a Scene,
    /// Simulated time [s], when known.
    pub time: Option<f64>,
}

/// Slabs of several runs side by side, bottom-aligned at one scale (pixels per d) and
/// under one colour key, so the box widths compare as in the paper's Fig. 3d.
struct Row {
    pictures: Vec<Picture>,
    /// One caption of short lines per picture (a narrow box's panel is narrow).
    captions: Vec<[String; 5]>,
    colour: SnapshotColour,
    limit: f64,
    thickness_d: f64,
}

/// The captions above each slab of a row [px].
const ROW_CAPTION: u32 = 126;
/// The key under a row [px].
const ROW_KEY: u32 = KEY_HEIGHT + 40;
/// The key's width [px], as the single picture's legend.
const KEY_WIDTH: u32 = INSET_PLOT + Y_LABELS + 2 * MARGIN;

impl Row {
    fn tallest(&self) -> u32 {
        self.pictures.iter().map(|p| p.main_plot().1).max().unwrap_or(0)
    }

    fn plots_height(&self) -> u32 {
        ROW_CAPTION + self.tallest() + X_LABELS + 2 * MARGIN
    }
}

impl Figure for Row {
    fn size(&self) -> (u32, u32) {
        let width = self.pictures.iter().map(Picture::left_width).sum::<u32>();
        (width.max(KEY_WIDTH + 2 * MARGIN), TITLE + self.plots_height() + ROW_KEY)
    }

    fn draw<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), DrawFail> {
        let (title, body) = root.split_vertically(TITLE);
        let text = format!(
            "riser — {} d slabs through the middle of each box, at one scale",
            significant(self.thickness_d, 3)
        );
        title.draw(&Text::new(text, (20, 14), font(21.0)))?;
        let (mut plots, key) = body.split_vertically(self.plots_height());
        let tallest = self.tallest();
        for (picture, caption) in self.pictures.iter().zip(&self.captions) {
            let (panel, rest) = plots.split_horizontally(picture.left_width());
            plots = rest;
            let (_, below) = panel.split_vertically(tallest - picture.main_plot().1);
            let (head, plot) = below.split_vertically(ROW_CAPTION);
            for (k, line) in caption.iter().enumerate() {
                head.draw(&Text::new(line.clone(), (KEY_LEFT, 4 + 24 * k as i32), font(17.0)))?;
            }
            picture.draw_main(&plot)?;
        }
        let (key, notes) = key.split_vertically(KEY_HEIGHT);
        draw_key(&key.split_horizontally(KEY_WIDTH).0, self.colour, self.limit)?;
        let text = match self.colour {
            SnapshotColour::Velocity => format!(
                "colours saturate beyond ±{} m/s (the largest of the slabs' 99th percentiles of |v_y|)",
                significant(self.limit, 3)
            ),
            SnapshotColour::Agglomerate => "A: the slab's fraction of particles in agglomerates".to_string(),
        };
        notes.draw(&Text::new(text, (KEY_LEFT, 10), font(16.0)))?;
        Ok(())
    }
}

/// Draws the `thickness_d` thick slabs of `panels` side by side into `out` (PNG, or SVG
/// when `out` ends in `.svg`): each box at the same pixels per d, bottom-aligned, under
/// one colour key (velocity colours on the largest of the panels' ranges).
///
/// # Errors
/// No panels, or any panel's error from `draw_snapshot`'s checks, or a drawing or
/// writing error.
pub fn draw_snapshot_row(
    panels: &[RowPanel<'_>],
    colour: SnapshotColour,
    thickness_d: f64,
    out: &Path,
) -> Result<(), FigureError> {
    write_image(out, &row(panels, colour, thickness_d)?)
}

fn row(panels: &[RowPanel<'_>], colour: SnapshotColour, thickness_d: f64) -> Result<Row, FigureError> {
    if panels.is_empty() {
        return Err(invalid("a row of snapshots needs at least one run".to_string()));
    }
    let mut pictures = Vec::with_capacity(panels.len());
    let mut captions = Vec::with_capacity(panels.len());
    for panel in panels {
        let options = SnapshotOptions::slab(panel.scene, colour, thickness_d, panel.time);
        let picture = picture(panel.particles, panel.labels, panel.scene, &options)?;
        let sig = |v: f64| significant(v, 3);
        let name = if panel.scene.name.is_empty() { "riser".to_string() } else { panel.scene.name.clone() };
        let size = format!("W = {} d", sig(picture.box_xy[0]));
        let time = panel.time.map_or(String::new(), |t| format!("t = {} s", sig(t)));
        let n = picture.discs.len();
        let fraction = match colour {
            SnapshotColour::Agglomerate => format!("A = {:.3}", picture.slab_fraction()),
            SnapshotColour::Velocity => String::new(),
        };
        pictures.push(picture);
        captions.push([name, size, time, fraction, format!("{n} in slab")]);
    }
    // One scale for all: the largest box edge of the row gets the single picture's size.
    let largest = pictures.iter().map(|p| p.box_xy[0].max(p.box_xy[1])).fold(0.0, f64::max);
    let limit = pictures.iter().map(|p| p.limit).fold(0.0, f64::max);
    for picture in &mut pictures {
        picture.scale = MAIN_PLOT / largest;
        picture.marks_inset = false;
        picture.limit = limit;
        if colour == SnapshotColour::Velocity {
            for disc in &mut picture.discs {
                disc.colour = velocity_colour(disc.vy, limit);
            }
        }
    }
    Ok(Row { pictures, captions, colour, limit, thickness_d })
}

// ---------------------------------------------------------------------------------------
// `riser snapshot PATH`
// ---------------------------------------------------------------------------------------

/// What `riser snapshot` was asked for.
#[derive(Clone, Debug)]
pub struct SnapshotRequest {
    /// Checkpoint files or run directories (each its newest valid checkpoint); several
    /// are drawn side by side in one image.
    pub paths: Vec<PathBuf>,
    /// The run's scene (one path only); None: `scene.toml` of each run directory.
    pub scene: Option<PathBuf>,
    pub colour: SnapshotColour,
    /// Slab thickness in particle diameters.
    pub thickness_d: f64,
    /// The image; None (one path only): `snapshot-<step>.png` in the run directory.
    pub out: Option<PathBuf>,
    /// Contact age beyond which a contact is a bond [s] (t_c,crit).
    pub bond_time: f64,
}

/// What `riser snapshot` drew.
#[derive(Clone, Debug)]
pub struct SnapshotDone {
    pub image: PathBuf,
    /// The checkpoints drawn, in the order of the request's paths.
    pub panels: Vec<DrawnCheckpoint>,
}

/// One checkpoint of a snapshot.
#[derive(Clone, Debug)]
pub struct DrawnCheckpoint {
    pub checkpoint: PathBuf,
    pub step: u64,
    pub time: f64,
    pub particles: usize,
    /// Agglomerates in the whole box at the checkpoint.
    pub agglomerates: usize,
}

/// The checkpoint `path` names (a file, a run directory or its checkpoint folder) and
/// the run directory it belongs to, when there is one.
fn open_checkpoint(path: &Path) -> Result<(Checkpoint, Option<RunDir>), FigureError> {
    let read = |e: riser_checkpoints::CheckpointError| invalid(e.to_string());
    let run = RunDir::containing(path);
    if !path.is_dir() {
        return Ok((Checkpoint::open(path).map_err(read)?, run));
    }
    let folder = RunDir::checkpoint_folder_of(path);
    match RunDir::newest_in(&folder).map_err(read)? {
        (Some(c), _) => Ok((c, run)),
        (None, skipped) => {
            let mut message = format!("no valid checkpoint in {}", folder.display());
            for e in skipped {
                message.push_str(&format!("\n  skipped: {e}"));
            }
            Err(invalid(message))
        }
    }
}

/// A checkpoint's particles with their agglomerate labels, ready to draw.
struct Loaded {
    particles: Particles,
    labels: Vec<u32>,
    scene: Scene,
    drawn: DrawnCheckpoint,
    /// Where the single picture goes by default.
    default_image: PathBuf,
}

/// Reads the checkpoint `path` names with its scene (`scene`, or the run directory's),
/// and labels its agglomerates from the archived contacts older than `bond_time`.
fn load(path: &Path, scene: Option<&Path>, bond_time: f64) -> Result<Loaded, FigureError> {
    let (checkpoint, run_dir) = open_checkpoint(path)?;
    let scene_path = match (scene, &run_dir) {
        (Some(p), _) => p.to_path_buf(),
        (None, Some(dir)) => dir.scene_file(),
        (None, None) => {
            return Err(invalid(format!(
                "no {SCENE_FILE} beside {}: pass --scene with the run's scene",
                path.display()
            )))
        }
    };
    let scene = Scene::load(&scene_path).map_err(|e| invalid(format!("{}: {e}", scene_path.display())))?;
    let meta = *checkpoint.meta();
    if scene.physics_hash() != meta.scene_hash {
        return Err(invalid(format!(
            "checkpoint {} belongs to another scene (physics hash {:016x}; {} has {:016x})",
            checkpoint.path().display(),
            meta.scene_hash,
            scene_path.display(),
            scene.physics_hash()
        )));
    }
    let mut converted = None;
    let state = crate::run::state::access_state(&checkpoint, &mut converted).map_err(|e| invalid(e.to_string()))?;
    let particles = state.particles();
    let n = particles.len();
    let time = state.time.to_native();
    let mut bonds = Vec::new();
    for ((a, b), record) in state.contacts() {
        if a >= n as u64 || b >= n as u64 {
            return Err(invalid(format!(
                "checkpoint {}: contact ({a}, {b}) names a particle outside 0..{n}",
                checkpoint.path().display()
            )));
        }
        if time - record.onset_time > bond_time {
            bonds.push((a, b));
        }
    }
    let labels = crate::analysis::agglomerate_labels(n, bonds.into_iter());
    let agglomerates = labels.iter().copied().max().unwrap_or(0) as usize;
    let folder = run_dir
        .as_ref()
        .map(|d| d.root().to_path_buf())
        .or_else(|| checkpoint.path().parent().map(Path::to_path_buf))
        .unwrap_or_default();
    Ok(Loaded {
        particles,
        labels,
        scene,
        drawn: DrawnCheckpoint {
            checkpoint: checkpoint.path().to_path_buf(),
            step: meta.step,
            time,
            particles: n,
            agglomerates,
        },
        default_image: folder.join(format!("snapshot-{}.png", meta.step)),
    })
}

/// `riser snapshot`: draws the newest valid checkpoint of a run (or a given checkpoint),
/// or several side by side, with agglomerates found from the archived contacts older
/// than `bond_time`.
///
/// # Errors
/// No checkpoint or scene can be read, a scene is not its checkpoint's (physics hash),
/// invalid arguments (several paths without `out` or with `scene`), or a drawing error.
pub fn snapshot_checkpoints(request: &SnapshotRequest) -> Result<SnapshotDone, FigureError> {
    let t = request.thickness_d;
    if !(t.is_finite() && t > 0.0) {
        return Err(invalid(format!("--thickness-d {t} is invalid: give a slab thickness > 0 in diameters")));
    }
    let bond_time = request.bond_time;
    if !(bond_time.is_finite() && bond_time >= 0.0) {
        return Err(invalid(format!("--bond-time {bond_time} is invalid: give a contact age >= 0 s")));
    }
    let several = request.paths.len() > 1;
    match (request.paths.len(), &request.out, &request.scene) {
        (0, _, _) => return Err(invalid("give a checkpoint or run directory to draw".to_string())),
        (_, None, _) if several => {
            return Err(invalid(format!(
                "{} runs go into one image: give it with --out (.png or .svg)",
                request.paths.len()
            )))
        }
        (_, _, Some(scene)) if several => {
            return Err(invalid(format!(
                "--scene {} names one run's scene, but {} runs were given: each needs its {SCENE_FILE} beside it",
                scene.display(),
                request.paths.len()
            )))
        }
        _ => {}
    }
    let loaded = request
        .paths
        .iter()
        .map(|path| load(path, request.scene.as_deref(), bond_time))
        .collect::<Result<Vec<_>, _>>()?;
    let image = request.out.clone().unwrap_or_else(|| loaded[0].default_image.clone());
    if let [one] = loaded.as_slice() {
        let options = SnapshotOptions::slab(&one.scene, request.colour, t, Some(one.drawn.time));
        draw_snapshot(&one.particles, &one.labels, &one.scene, &options, &image)?;
    } else {
        let panels: Vec<RowPanel<'_>> = loaded
            .iter()
            .map(|l| RowPanel { particles: &l.particles, labels: &l.labels, scene: &l.scene, time: Some(l.drawn.time) })
            .collect();
        draw_snapshot_row(&panels, request.colour, t, &image)?;
    }
    Ok(SnapshotDone { image, panels: loaded.into_iter().map(|l| l.drawn).collect() })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_gives_the_nearest_image() {
        assert!((wrap(0.9, 1.0) + 0.1).abs() < 1e-12);
        assert!((wrap(-0.9, 1.0) - 0.1).abs() < 1e-12);
        assert_eq!(wrap(0.25, 1.0), 0.25);
    }

    #[test]
    fn the_colour_map_is_diverging() {
        assert_eq!(cool_warm(0.0), RGBColor(221, 221, 221));
        assert_eq!(cool_warm(-1.0), RGBColor(59, 76, 192));
        assert_eq!(cool_warm(2.0), RGBColor(180, 4, 38));
        assert_eq!(cool_warm(f64::NAN), RGBColor(221, 221, 221));
        assert_ne!(agglomerate_colour(1), agglomerate_colour(2));
    }

    /// A scene of the paper's material in a box `w` d wide (W x 4W x W), with `n`
    /// particles spread through it, moving up at `vy` m/s.
    fn box_of(w: f64, n: usize, vy: f64) -> (Scene, Particles) {
        let mut scene = Scene::parse(crate::COOLING_SCENE).expect("the built-in scene is valid");
        let d = scene.diameter;
        scene.box_size = [w * d, 4.0 * w * d, w * d];
        scene.name = format!("w{w}");
        let mut particles = Particles::with_capacity(n);
        for k in 0..n {
            let f = (k as f64 + 0.5) / n as f64;
            let p = [scene.box_size[0] * f, scene.box_size[1] * (0.37 * k as f64).fract(), scene.box_size[2] / 2.0];
            particles.push(k as u64, p, [0.0, vy * f, 0.0], d / 2.0, scene.particle_mass());
        }
        (scene, particles)
    }

    #[test]
    fn a_row_draws_every_box_at_one_scale_and_one_colour_range() {
        let (narrow, slow) = box_of(30.0, 200, 0.1);
        let (wide, fast) = box_of(90.0, 400, 0.5);
        let panel = |scene, particles| RowPanel { particles, labels: &[], scene, time: Some(3.0) };
        let row = row(&[panel(&narrow, &slow), panel(&wide, &fast)], SnapshotColour::Velocity, 20.0).unwrap();
        let [(w0, h0), (w1, h1)] = [row.pictures[0].main_plot(), row.pictures[1].main_plot()];
        // Three times the width in d, three times the pixels, within a pixel of rounding.
        assert!(w1.abs_diff(3 * w0) <= 2 && h1.abs_diff(3 * h0) <= 2, "{w0}x{h0} against {w1}x{h1}");
        assert_eq!(h1, MAIN_PLOT as u32, "the largest box keeps the single picture's size");
        // One colour range, the wider of the two, and the slow box's discs recoloured on it.
        assert!(row.limit > 0.45 && row.pictures.iter().all(|p| p.limit == row.limit));
        let fastest_slow = row.pictures[0].discs.iter().max_by(|a, b| a.vy.total_cmp(&b.vy)).unwrap();
        assert_eq!(fastest_slow.colour, cool_warm(fastest_slow.vy / row.limit));
        assert_ne!(fastest_slow.colour, cool_warm(1.0), "0.1 m/s does not saturate a 0.5 m/s range");
        assert_eq!([&row.captions[1][1], &row.captions[1][2]], ["W = 90 d", "t = 3 s"]);
        let (width, _) = row.size();
        assert_eq!(width, row.pictures[0].left_width() + row.pictures[1].left_width());
        assert!(matches!(super::row(&[], SnapshotColour::Velocity, 20.0), Err(FigureError::Invalid(_))));
    }

    #[test]
    fn the_busiest_spot_is_among_the_agglomerates() {
        let disc = |x: f64, y: f64, label: u32| Disc { x, y, radius: 0.5, vy: 0.0, colour: SINGLET_GREY, label };
        let mut discs: Vec<Disc> = (0..20).map(|k| disc(1.0 + k as f64, 50.0, 0)).collect();
        discs.extend([disc(20.0, 90.0, 1), disc(21.0, 90.0, 1), disc(20.5, 91.0, 2), disc(5.0, 10.0, 3)]);
        assert_eq!(busiest_spot(&discs, [30.0, 120.0], 10.0), Some([20.0, 90.0]));
        // Across the periodic edge: members at x = 0.5 and 29.5 are neighbours.
        let edge = vec![disc(0.5, 5.0, 1), disc(29.5, 5.0, 1), disc(15.0, 60.0, 2)];
        assert_eq!(busiest_spot(&edge, [30.0, 120.0], 10.0), Some([0.5, 5.0]));
        // Without agglomerates, the densest place.
        let singlets: Vec<Disc> = discs.iter().filter(|d| d.label == 0).copied().collect();
        assert!(busiest_spot(&singlets, [30.0, 120.0], 10.0).is_some());
        assert_eq!(busiest_spot(&[], [30.0, 120.0], 10.0), None);
    }
}
