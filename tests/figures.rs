//! The figures of `riser analyze` and the `riser snapshot` picture, on hand-built data.

mod common;

use riser::analysis::diagnostics::{FluctuationHistogram, ImpactSet};
use riser::analysis::{psi_model, ImpactHistogram, V_A_CRIT, V_B_CRIT};
use riser::figures::{self, FigureError};
use riser::run::report::{Average, RunReport, Series};
use std::path::{Path, PathBuf};

const PNG_MAGIC: &[u8] = b"\x89PNG\r\n\x1a\n";

/// A fresh folder under the system temp dir, unique to this process and test.
fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("riser-figures-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// A deterministic uniform stream on (0, 1) (64-bit LCG, top 53 bits).
struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (2.0 * std::f64::consts::PI * v).cos()
    }
}

fn average(samples: &[f64]) -> Average {
    match riser::analysis::block_average(samples, 10) {
        Some((mean, stderr)) => Average { mean, stderr },
        None => Average { mean: f64::NAN, stderr: f64::NAN },
    }
}

/// A run that looks like a steady riser: D and A relax to plateaus, speeds are
/// log-normal around 3 cm/s, fluctuations follow A1 exp(-|c/A2|^1.5).
fn synthetic_run(name: &str, width_d: f64, bond_number: f64, seed: u64) -> RunReport {
    let mut rng = Lcg(seed);
    let rows = 400;
    let scale = width_d / 60.0;
    let mut series = Series::default();
    for k in 0..rows {
        let t = 4.0 * k as f64 / (rows - 1) as f64;
        series.time.push(t);
        // D is undefined (NaN) in the first row, as a real series may have it.
        series.d.push(if k == 0 { f64::NAN } else { 0.6 * scale * (1.0 - (-t / 0.4).exp()) + 0.02 * rng.normal() });
        series.a.push((0.3 * (1.0 - (-t / 0.6).exp()) + 0.01 * rng.normal()).max(0.0));
        series.mean_size.push(2.0 + 0.5 * t.min(1.0) + 0.05 * rng.normal());
        for a in 0..3 {
            let base = if a == 1 { 4e-4 } else { 1.5e-4 } * scale;
            series.temperature[a].push(base * (1.0 + 0.05 * rng.normal()));
            series.velocity[a].push(if a == 1 { -0.05 * scale } else { 0.0 } + 1e-3 * rng.normal());
        }
    }
    let window = (1.0, 4.0);
    let inside: Vec<usize> = (0..rows).filter(|&k| series.time[k] >= window.0).collect();
    let pick = |column: &[f64]| inside.iter().map(|&k| column[k]).collect::<Vec<f64>>();
    let mut impacts = ImpactSet::default();
    for _ in 0..20_000 {
        let v = (3e-2f64.ln() + 1.1 * rng.normal()).exp();
        impacts.all.add(v);
        let u = rng.uniform();
        if u < 0.6 {
            impacts.singlet_singlet.add(v);
        } else if u < 0.8 {
            impacts.singlet_doublet.add(v);
        }
    }
    let mut fluctuations = FluctuationHistogram::default();
    for a in 0..3 {
        let (a1, a2) = (0.5, 1.2 + 0.05 * a as f64);
        for k in 0..fluctuations.bins() {
            let c = fluctuations.centre(k);
            let expected = 1e6 * fluctuations.width() * a1 * (-(c / a2).abs().powf(1.5)).exp();
            fluctuations.counts[a][k] = expected.round() as u64;
        }
    }
    let model = psi_model(&impacts.all, V_A_CRIT, V_B_CRIT).ok();
    RunReport {
        name: name.to_string(),
        dir: PathBuf::from(format!("runs/{name}")),
        width_d,
        bond_number,
        diameter: 69e-6,
        window,
        samples: inside.len(),
        d: average(&pick(&series.d)),
        a: average(&pick(&series.a)),
        mean_size: average(&pick(&series.mean_size)),
        temperature: std::array::from_fn(|a| average(&pick(&series.temperature[a]))),
        velocity: std::array::from_fn(|a| average(&pick(&series.velocity[a]))),
        series,
        impacts,
        fluctuations,
        v_a_crit: V_A_CRIT,
        v_b_crit: V_B_CRIT,
        model,
        tagged_model: None,
    }
}

/// A run with nothing in it: empty series, NaN averages, empty histograms.
fn empty_run(name: &str) -> RunReport {
    let nan = Average { mean: f64::NAN, stderr: f64::NAN };
    RunReport {
        name: name.to_string(),
        dir: PathBuf::new(),
        width_d: f64::NAN,
        bond_number: f64::NAN,
        diameter: 69e-6,
        window: (f64::NAN, f64::NAN),
        samples: 0,
        series: Series::default(),
        d: nan,
        a: nan,
        mean_size: nan,
        temperature: [nan; 3],
        velocity: [nan; 3],
        impacts: ImpactSet::default(),
        fluctuations: FluctuationHistogram::default(),
        v_a_crit: V_A_CRIT,
        v_b_crit: V_B_CRIT,
        model: None,
        tagged_model: None,
    }
}

fn read(path: &Path) -> Vec<u8> {
    std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn svg_text(out: &Path, stem: &str) -> String {
    String::from_utf8(read(&out.join(format!("{stem}.svg")))).expect("SVG is UTF-8")
}

#[test]
fn draw_all_writes_every_figure_as_png_and_svg() {
    let runs = vec![
        synthetic_run("paper_w30", 30.0, 1.2, 1),
        synthetic_run("paper_w60", 60.0, 1.2, 2),
        synthetic_run("paper_w110", 110.0, 1.2, 3),
        synthetic_run("paper_w60_fc2720", 60.0, 4.8, 4),
    ];
    let out = temp_dir("all");
    let files = figures::draw_all(&runs, &out).expect("figures draw");
    let mut stems: Vec<String> = Vec::new();
    for path in &files {
        assert!(path.is_file(), "{} was returned but not written", path.display());
        let bytes = read(path);
        match path.extension().and_then(|e| e.to_str()) {
            Some("png") => assert!(bytes.starts_with(PNG_MAGIC), "{} is not a PNG", path.display()),
            Some("svg") => assert!(String::from_utf8_lossy(&bytes).contains("<svg"), "{} is not SVG", path.display()),
            other => panic!("unexpected file {} ({other:?})", path.display()),
        }
        stems.push(path.file_stem().unwrap().to_string_lossy().into_owned());
    }
    for run in &runs {
        for figure in ["timeseries", "fig3a_velocity_pdf", "fig4_impacts"] {
            let stem = format!("{figure}_{}", run.name);
            assert_eq!(stems.iter().filter(|s| **s == stem).count(), 2, "{stem} as PNG and SVG");
        }
    }
    for stem in [
        "fig2_size",
        "fig3a_velocity_pdf_by_width",
        "fig3bc_temperature_velocity",
        "fig4_impacts_by_width",
        "fig5_bond",
    ] {
        assert_eq!(stems.iter().filter(|s| *s == stem).count(), 2, "{stem} as PNG and SVG");
    }
    assert_eq!(files.len(), 2 * (3 * runs.len() + 5));

    // Axis labels with units, as text in the SVGs.
    let expect = [
        ("timeseries_paper_w60", &["time t [s]", "D [-]", "A [-]", "steady window"][..]),
        ("fig2_size", &["W/d [-]", "⟨D⟩ [-]", "⟨A⟩ [-]", "Eq. 1", "Bo = 4.8"][..]),
        ("fig3a_velocity_pdf_paper_w60", &["c = v'_i / √T_i [-]", "pdf f(c) [-]", "fit x: A1 = ", "Gaussian"][..]),
        ("fig3bc_temperature_velocity", &["⟨T_i⟩ [m²/s²]", "⟨v_i⟩ [m/s]", "W/d [-]"][..]),
        ("fig4_impacts_paper_w60", &["v_n [cm/s]", "f(v_n) [s/cm]", "ψ_a = ", "ψ_b = ", "singlet–doublet"][..]),
        ("fig5_bond", &["Bo = F_c/(m g) [-]", "⟨T_i⟩ [m²/s²]", "W = 60 d"][..]),
        (
            "fig3a_velocity_pdf_by_width",
            &["c = v'_x / √T_x [-]", "c = v'_y / √T_y [-]", "W = 30 d, Bo = 1.2", "W = 60 d, Bo = 4.8", "Gaussian"][..],
        ),
        ("fig4_impacts_by_width", &["f(v_n) [s/cm]", "W = 110 d, Bo = 1.2", "ψ_a (v_n ", "ψ_b (v_n ", "W/d [-]"][..]),
    ];
    for (stem, labels) in expect {
        let text = svg_text(&out, stem).replace("&apos;", "'").replace("&#39;", "'");
        for label in labels {
            assert!(text.contains(label), "{stem}.svg lacks the text {label:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn psi_values_in_the_legend_are_the_reports() {
    let run = synthetic_run("w40", 40.0, 1.2, 7);
    let model = run.model.expect("impacts were recorded");
    let out = temp_dir("psi");
    figures::fig4_impacts(&run, &out).unwrap();
    let text = svg_text(&out, "fig4_impacts_w40");
    assert!(text.contains(&format!("ψ_a = {}", figures::significant(model.psi_a, 3))), "ψ_a in the legend");
    assert!(text.contains(&format!("ψ_b = {}", figures::significant(model.psi_b, 3))), "ψ_b in the legend");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn the_stretched_exponential_fit_recovers_its_parameters() {
    let h = FluctuationHistogram::default();
    let centres: Vec<f64> = (0..h.bins()).map(|k| h.centre(k)).collect();
    for (a1, a2) in [(0.5, 1.2), (0.35, 0.8), (1.3, 2.5)] {
        let density: Vec<f64> = centres.iter().map(|c| a1 * (-(c / a2).abs().powf(1.5)).exp()).collect();
        let (f1, f2) = riser::analysis::fits::fit_stretched_exponential(&centres, &density).expect("a fit");
        assert!((f1 / a1 - 1.0).abs() < 0.01, "A1 = {f1}, expected {a1}");
        assert!((f2 / a2 - 1.0).abs() < 0.01, "A2 = {f2}, expected {a2}");
    }
    // Zero and NaN bins are left out of the fit rather than spoiling it.
    let mut density: Vec<f64> = centres.iter().map(|c| 0.5 * (-(c / 1.2).abs().powf(1.5)).exp()).collect();
    density[3] = 0.0;
    density[80] = f64::NAN;
    let (f1, f2) = riser::analysis::fits::fit_stretched_exponential(&centres, &density).expect("a fit");
    assert!((f1 / 0.5 - 1.0).abs() < 0.01 && (f2 / 1.2 - 1.0).abs() < 0.01, "A1 = {f1}, A2 = {f2}");
    // Nothing to fit: too few bins, or a density that does not fall off.
    assert_eq!(riser::analysis::fits::fit_stretched_exponential(&[0.5], &[0.3]), None);
    assert_eq!(riser::analysis::fits::fit_stretched_exponential(&[1.0, 2.0], &[0.0, 0.0]), None);
    assert_eq!(riser::analysis::fits::fit_stretched_exponential(&[0.5, 1.5], &[0.1, 0.2]), None);
    assert_eq!(riser::analysis::fits::fit_stretched_exponential(&[-1.0, 1.0], &[0.1, 0.2]), None);
}

#[test]
fn empty_and_nan_reports_do_not_panic() {
    let out = temp_dir("empty");
    // No runs at all: nothing drawn, no error.
    assert!(figures::draw_all(&[], &out).unwrap().is_empty());

    // A run with no data: the per-run figures are skipped, naming what was missing.
    let empty = empty_run("empty");
    let drawn = figures::draw_all_report(std::slice::from_ref(&empty), &out).expect("no drawing error");
    for path in &drawn.files {
        assert!(path.is_file());
    }
    let skipped: Vec<String> = drawn.skipped.iter().map(ToString::to_string).collect();
    // The family figures need two runs.
    assert_eq!(skipped.len(), 5, "{skipped:?}");
    assert!(skipped.iter().any(|s| s.contains("fig4_impacts_by_width") && s.contains("two or more")), "{skipped:?}");
    assert!(skipped.iter().any(|s| s.contains("timeseries_empty") && s.contains("time-series rows")), "{skipped:?}");
    assert!(skipped.iter().any(|s| s.contains("fig4_impacts_empty") && s.contains("impacts")), "{skipped:?}");
    assert!(matches!(figures::fig4_impacts(&empty, &out), Err(FigureError::Missing { .. })));

    // NaN entries, single points, zero counts and a lone run all draw.
    let mut odd = synthetic_run("odd", 60.0, 1.2, 9);
    odd.series.time.truncate(1);
    odd.series.d = vec![f64::NAN];
    odd.series.a.truncate(1);
    odd.d = Average { mean: f64::NAN, stderr: f64::NAN };
    odd.a.stderr = f64::NAN;
    odd.temperature[0] = Average { mean: f64::INFINITY, stderr: 1.0 };
    odd.window = (5.0, 2.0);
    odd.fluctuations.counts[1].iter_mut().for_each(|c| *c = 0);
    odd.impacts.singlet_doublet = ImpactHistogram::new();
    odd.model = None;
    let mut lone = synthetic_run("lone", 60.0, 0.0, 10);
    lone.impacts.all = ImpactHistogram::new();
    lone.impacts.all.add(0.02);
    lone.impacts.all.add(f64::NAN);
    let runs = vec![odd, lone, empty];
    let drawn = figures::draw_all_report(&runs, &out).expect("no drawing error");
    for path in &drawn.files {
        assert!(path.is_file());
    }
    assert!(drawn.files.iter().any(|p| p.ends_with("timeseries_odd.png")));
    assert!(drawn.files.iter().any(|p| p.ends_with("fig4_impacts_lone.png")));
    assert!(drawn.files.iter().any(|p| p.ends_with("fig2_size.png")));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn repeated_run_names_do_not_overwrite_each_other() {
    let runs = vec![synthetic_run("same name", 30.0, 1.2, 11), synthetic_run("same name", 40.0, 1.2, 12)];
    let out = temp_dir("names");
    let files = figures::draw_all(&runs, &out).unwrap();
    assert!(files.iter().any(|p| p.ends_with("timeseries_same_name.png")));
    assert!(files.iter().any(|p| p.ends_with("timeseries_same_name_2.png")));
    let _ = std::fs::remove_dir_all(&out);
}

/// Writes example figures for a person to look at (not part of the suite's checks):
/// `RISER_EXAMPLES=dir cargo test --release --test figures examples -- --ignored`.
#[test]
#[ignore = "writes example images for inspection"]
fn examples() {
    let out = PathBuf::from(std::env::var("RISER_EXAMPLES").unwrap_or_else(|_| "examples-out".into()));
    let runs = vec![
        synthetic_run("paper_w30", 30.0, 1.2, 1),
        synthetic_run("paper_w60", 60.0, 1.2, 2),
        synthetic_run("paper_w110", 110.0, 1.2, 3),
        synthetic_run("paper_w60_fc2720", 60.0, 4.8, 4),
    ];
    for f in figures::draw_all(&runs, &out).unwrap() {
        println!("{}", f.display());
    }
    for f in riser::studies::tradeoff::figure(&synthetic_study(), 0.02, &out).unwrap() {
        println!("{}", f.display());
    }
    let failures = out.join("tradeoff_failures");
    for f in riser::studies::tradeoff::figure(&failed_and_zero_study(), 0.01, &failures).unwrap() {
        println!("{}", f.display());
    }
}

// ---------------------------------------------------------------------------------------
// riser snapshot
// ---------------------------------------------------------------------------------------

use riser::figures::snapshot::{self, SnapshotColour, SnapshotOptions};
use riser_kernels::Particles;

/// Singlets scattered through the W = 30 d box and three agglomerates in the mid-plane,
/// stored out of id order as after a neighbour rebuild.
fn synthetic_particles(scene: &riser::Scene) -> (Particles, Vec<u32>) {
    let d = scene.diameter;
    let [lx, ly, lz] = scene.box_size;
    let mut rng = Lcg(5);
    let mut positions: Vec<([f64; 3], u32)> = Vec::new();
    for _ in 0..600 {
        positions.push(([lx * rng.uniform(), ly * rng.uniform(), lz * rng.uniform()], 0));
    }
    // A chain of four, a doublet across the periodic x edge, and a triplet.
    for k in 0..4 {
        positions.push(([10.0 * d + k as f64 * 0.98 * d, 60.0 * d, lz / 2.0], 1));
    }
    positions.push(([0.3 * d, 30.0 * d, lz / 2.0], 2));
    positions.push(([lx - 0.6 * d, 30.0 * d, lz / 2.0], 2));
    for k in 0..3 {
        positions.push(([20.0 * d + 0.5 * k as f64 * d, 90.0 * d + 0.85 * (k % 2) as f64 * d, lz / 2.0 + 0.1 * d], 3));
    }
    let n = positions.len();
    let mut particles = Particles::with_capacity(n);
    let mut labels = vec![0u32; n];
    // Storage order reversed from id order, so labels must be looked up by id.
    for (id, &(p, label)) in positions.iter().enumerate().rev() {
        let v = [0.01 * rng.normal(), 0.02 * rng.normal(), 0.01 * rng.normal()];
        particles.push(id as u64, p, v, d / 2.0, scene.particle_mass());
        labels[id] = label;
    }
    (particles, labels)
}

#[test]
fn snapshots_draw_in_both_colourings() {
    let scene = common::paper_scene();
    let (particles, labels) = synthetic_particles(&scene);
    let out = temp_dir("snapshot");
    let mut options = SnapshotOptions::for_scene(&scene);
    assert_eq!(options.colour, SnapshotColour::Velocity);
    assert!((options.thickness / scene.diameter - 20.0).abs() < 1e-12);
    options.time = Some(0.5);
    let velocity = out.join("velocity.png");
    snapshot::draw_snapshot(&particles, &labels, &scene, &options, &velocity).expect("velocity snapshot");
    assert!(read(&velocity).starts_with(PNG_MAGIC));

    options.colour = SnapshotColour::Agglomerate;
    let agglomerate = out.join("agglomerate.png");
    snapshot::draw_snapshot(&particles, &labels, &scene, &options, &agglomerate).expect("agglomerate snapshot");
    assert!(read(&agglomerate).starts_with(PNG_MAGIC));
    assert_ne!(read(&velocity), read(&agglomerate), "the colourings differ");

    // SVG when asked for, with its labels and units; a given inset centre and size.
    options.inset_centre = Some([5.0 * scene.diameter, 5.0 * scene.diameter]);
    options.inset_size = Some(6.0 * scene.diameter);
    let svg = out.join("nested/agglomerate.svg");
    snapshot::draw_snapshot(&particles, &labels, &scene, &options, &svg).expect("SVG snapshot");
    let text = String::from_utf8(read(&svg)).unwrap();
    for label in ["x/d [-]", "y/d [-]", "enlarged: 6 d square", "3 agglomerates", "t = 0.5 s"] {
        assert!(text.contains(label), "snapshot SVG lacks {label:?}");
    }
    options.colour = SnapshotColour::Velocity;
    snapshot::draw_snapshot(&particles, &labels, &scene, &options, &svg).expect("SVG snapshot");
    assert!(String::from_utf8(read(&svg)).unwrap().contains("vertical velocity v_y [m/s]"));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn snapshots_refuse_bad_input_and_survive_empty_slabs() {
    let scene = common::paper_scene();
    let (particles, labels) = synthetic_particles(&scene);
    let out = temp_dir("snapshot-bad");
    let image = out.join("s.png");
    let mut options = SnapshotOptions::for_scene(&scene);
    options.thickness = 0.0;
    let e = snapshot::draw_snapshot(&particles, &labels, &scene, &options, &image).unwrap_err();
    assert!(e.to_string().contains("thickness"), "{e}");
    let options = SnapshotOptions::for_scene(&scene);
    let e = snapshot::draw_snapshot(&particles, &labels[..10], &scene, &options, &image).unwrap_err();
    assert!(e.to_string().contains("labels cover ids 0..10"), "{e}");
    let mut inset = options.clone();
    inset.inset_size = Some(f64::NAN);
    assert!(snapshot::draw_snapshot(&particles, &labels, &scene, &inset, &image).is_err());

    // No particles, no labels, NaN entries: drawn, not a panic.
    snapshot::draw_snapshot(&Particles::default(), &[], &scene, &options, &image).expect("empty snapshot");
    assert!(read(&image).starts_with(PNG_MAGIC));
    let mut odd = particles.clone();
    odd.x[0] = f64::NAN;
    odd.vy[1] = f64::NAN;
    odd.radius[2] = 0.0;
    snapshot::draw_snapshot(&odd, &[], &scene, &options, &image).expect("snapshot with NaN entries");
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn riser_snapshot_draws_a_run_directory() {
    let dir = common::scratch_dir("snapshot-cli");
    let run = dir.join("run");
    let run_arg = run.to_str().unwrap();
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cooling_w30.toml");
    let (ok, _, stderr) = common::riser(&["--threads", "1", "run", scene, "--until", "0.002", "--out", run_arg]);
    assert!(ok, "riser run failed: {stderr}");

    let (ok, stdout, stderr) = common::riser(&["snapshot", run_arg]);
    assert!(ok, "riser snapshot failed: {stderr}");
    let default = run.join("snapshot-20000.png");
    assert!(stdout.contains(default.to_str().unwrap()), "{stdout}");
    assert!(read(&default).starts_with(PNG_MAGIC));

    // A checkpoint file, agglomerate colours, a thinner slab, an explicit image.
    let checkpoint = riser_checkpoints::list(&run.join("checkpoints")).unwrap().pop().expect("a checkpoint");
    let image = dir.join("agglomerates.png");
    let args = [
        "snapshot",
        checkpoint.to_str().unwrap(),
        "--colour",
        "agglomerate",
        "--thickness-d",
        "10",
        "--bond-time",
        "0",
        "--out",
        image.to_str().unwrap(),
    ];
    let (ok, stdout, stderr) = common::riser(&args);
    assert!(ok, "riser snapshot failed: {stderr}");
    assert!(stdout.contains("agglomerates"), "{stdout}");
    assert!(read(&image).starts_with(PNG_MAGIC));

    // Two runs side by side (here the run and its own checkpoint): one image, both named.
    let row = dir.join("row.svg");
    let args =
        ["snapshot", run_arg, checkpoint.to_str().unwrap(), "--colour", "agglomerate", "--out", row.to_str().unwrap()];
    let (ok, stdout, stderr) = common::riser(&args);
    assert!(ok, "riser snapshot of two runs failed: {stderr}");
    assert_eq!(stdout.matches("checkpoint ").count(), 2, "{stdout}");
    let svg = String::from_utf8(read(&row)).unwrap();
    for line in ["W = 30 d", "t = 0.002 s"] {
        assert_eq!(svg.matches(line).count(), 2, "each panel is captioned: {line}");
    }
    let (ok, _, stderr) = common::riser(&["snapshot", run_arg, run_arg]);
    assert!(!ok && stderr.contains("give it with --out"), "{stderr}");
    let (ok, _, stderr) =
        common::riser(&["snapshot", run_arg, run_arg, "--out", row.to_str().unwrap(), "--scene", scene]);
    assert!(!ok && stderr.contains("names one run's scene"), "{stderr}");

    // Errors name what is wrong.
    let (ok, _, stderr) = common::riser(&["snapshot", run_arg, "--colour", "rainbow"]);
    assert!(!ok && stderr.contains("rainbow"), "{stderr}");
    let (ok, _, stderr) = common::riser(&["snapshot", run_arg, "--thickness-d", "0"]);
    assert!(!ok && stderr.contains("--thickness-d"), "{stderr}");
    let empty = dir.join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    let (ok, _, stderr) = common::riser(&["snapshot", empty.to_str().unwrap()]);
    assert!(!ok && stderr.contains("no valid checkpoint"), "{stderr}");
    let _ = std::fs::remove_dir_all(&dir);
}

// ---------------------------------------------------------------------------------------
// riser tradeoff
// ---------------------------------------------------------------------------------------

use riser::studies::tradeoff::{Compare, Knob, Measure, Setting, Trial};

/// A trial of `knob` with the given measures (name, value, stderr) and cost.
fn trial(knob: Knob, label: &str, cost: f64, measures: &[(&'static str, f64, f64)]) -> Trial {
    let scene = riser::Scene::parse(riser::COOLING_SCENE).expect("the built-in scene parses");
    Trial {
        setting: Setting { knob, label: label.to_string(), scene },
        measures: measures
            .iter()
            .map(|&(name, value, stderr)| Measure { name, value, stderr, compare: Compare::Relative })
            .collect(),
        wall: cost,
        cpu: cost,
        particle_steps_per_second: 1e6 / cost,
        memory_bytes: 1 << 20,
        relative_cost: cost,
        failure: None,
    }
}

fn failed(mut t: Trial, why: &str) -> Trial {
    t.failure = Some(why.to_string());
    t.measures.clear();
    t
}

/// A study shaped like a real one: a step ladder with a deterministic and a noisy
/// measure, a contact-law ladder, and an energy error compared absolutely.
fn synthetic_study() -> Vec<Vec<Trial>> {
    let dt: Vec<Trial> = [(1.0, 0.0), (0.5, 2e-4), (0.25, 3e-3), (0.125, 2e-2)]
        .iter()
        .enumerate()
        .map(|(k, &(cost, bias))| {
            let label = format!("{}x ({:.3e} s)", 1u32 << k, 1e-7 * f64::from(1u32 << k));
            let t = trial(
                Knob::Dt,
                &label,
                cost,
                &[("restitution at 5 cm/s", 0.97 * (1.0 - bias), 0.0), ("<T_x>", 1e-3 * (1.0 + 3.0 * bias), 2e-6)],
            );
            with_energy_error(t, 1e-6 + bias / 10.0)
        })
        .collect();
    let law = vec![
        trial(Knob::Law, "hertz", 1.0, &[("restitution at 5 cm/s", 0.97, 0.0), ("v_a_crit", 5.9e-3, 0.0)]),
        trial(
            Knob::Law,
            "linear, t_c of Hertz at 1 m/s (dt 1e-7 s)",
            1.0,
            &[("restitution at 5 cm/s", 0.969, 0.0), ("v_a_crit", 2.6e-3, 0.0)],
        ),
        trial(
            Knob::Law,
            "linear, t_c of Hertz at 0.05 m/s (dt 1.8e-7 s)",
            0.55,
            &[("restitution at 5 cm/s", 0.969, 0.0), ("v_a_crit", 4.7e-3, 0.0)],
        ),
    ];
    let law = law.into_iter().zip([2e-6, 3e-4, 3e-4]).map(|(t, e)| with_energy_error(t, e)).collect();
    vec![dt, law]
}

/// Adds the energy error of an elastic collision, which every collision study has and
/// which is compared absolutely, so even a reference has a positive error.
fn with_energy_error(mut t: Trial, value: f64) -> Trial {
    t.measures.push(Measure {
        name: "energy error of an elastic collision",
        value,
        stderr: 0.0,
        compare: Compare::Absolute,
    });
    t
}

#[test]
fn tradeoff_draws_png_and_svg() {
    let out = temp_dir("tradeoff");
    let files = riser::studies::tradeoff::figure(&synthetic_study(), 0.02, &out).expect("tradeoff figure");
    assert_eq!(files, vec![out.join("tradeoff.png"), out.join("tradeoff.svg")]);
    for f in &files {
        assert!(f.is_file(), "{} missing", f.display());
    }
    assert!(read(&files[0]).starts_with(PNG_MAGIC));
    let svg = svg_text(&out, "tradeoff");
    for text in [
        "cost relative to the ladder",
        "worst relative error [%]",
        "tolerance 2 %",
        "Pareto front over all knobs",
        "dt: 4 of 4 settings",
        "law: 3 of 3 settings",
        "bars: ±2 standard errors",
        // Short labels: the text before the parenthesis.
        "8x",
        "linear, t_c of Hertz at 0.05 m/s",
    ] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    // Every error here is positive (the dt reference has its energy error): no floor.
    assert!(!svg.contains("error 0 plotted"));
    let _ = std::fs::remove_dir_all(&out);
}

const BULK: [(&str, f64, f64); 2] = [("<D>", 0.4, 0.0), ("<A>", 0.2, 0.0)];

/// A skin ladder whose reference has zero errors and one setting failed, and a law
/// ladder whose reference failed.
fn failed_and_zero_study() -> Vec<Vec<Trial>> {
    let measures = BULK;
    let skin = vec![
        // The reference's errors against itself are exactly 0: drawn at the floor.
        trial(Knob::Skin, "0.5 d", 1.0, &measures),
        failed(trial(Knob::Skin, "0.1 d", 3.0, &measures), "neighbour list overflow"),
        trial(Knob::Skin, "1 d", 0.8, &measures),
        // A noisy measure 0.5 % ± 0.05 % off: drawn with its error bar.
        trial(Knob::Skin, "2 d", 0.9, &[("<D>", 0.4, 0.0), ("<A>", 0.2 * (1.0 + 5e-3), 1e-4)]),
    ];
    // A ladder whose reference failed has no relative error to draw.
    let law = vec![
        failed(trial(Knob::Law, "hertz", 1.0, &measures), "particles overlap"),
        trial(Knob::Law, "linear", 0.5, &measures),
    ];
    vec![skin, law]
}

#[test]
fn tradeoff_draws_failed_trials_and_zero_errors() {
    let out = temp_dir("tradeoff-failed");
    let files =
        riser::studies::tradeoff::figure(&failed_and_zero_study(), 0.01, &out).expect("figure with failures and zeros");
    assert!(read(&files[0]).starts_with(PNG_MAGIC));
    let svg = svg_text(&out, "tradeoff");
    for text in [
        "error 0 plotted at 1e-4 %",
        "skin: 3 of 4 settings, 1 failed",
        "law: reference failed, ladder not drawn",
        "bars: ±2 standard errors",
        "worst relative error [%]",
    ] {
        assert!(svg.contains(text), "SVG lacks {text:?}");
    }
    // The failed setting is not labelled on the plot.
    assert!(!svg.contains(">0.1 d<"));

    // Nothing that ran: no figure, and the error says why.
    let nothing = vec![vec![failed(trial(Knob::Dt, "1x", 1.0, &BULK), "boom")]];
    match riser::studies::tradeoff::figure(&nothing, 0.01, &temp_dir("tradeoff-none")) {
        Err(FigureError::Missing { figure, what }) => {
            assert_eq!(figure, "tradeoff");
            assert!(what.contains("1 failed"), "{what}");
        }
        other => panic!("expected Missing, got {other:?}"),
    }
    assert!(matches!(riser::studies::tradeoff::figure(&[], 0.01, &out), Err(FigureError::Missing { .. })));
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn riser_tradeoff_prints_its_figure() {
    let dir = common::scratch_dir("tradeoff-cli");
    let out = dir.join("tradeoff");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/cooling_w30.toml");
    let args =
        ["tradeoff", scene, "--knob", "dt", "--knob", "law", "--tolerance", "1%", "--out", out.to_str().unwrap()];
    let (ok, stdout, stderr) = common::riser(&args);
    assert!(ok, "riser tradeoff failed: {stderr}");
    for stem in ["tradeoff.png", "tradeoff.svg"] {
        let path = out.join(stem);
        assert!(stdout.contains(&format!("figure  {}", path.display())), "{stdout}");
        assert!(path.is_file());
    }
    assert!(read(&out.join("tradeoff.png")).starts_with(PNG_MAGIC));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The family table's error bars for ψ_a, ψ_b and Eq. 1 are what counting gives: over
/// many runs whose impacts are drawn independently from the same distribution, the spread
/// of each estimate matches its stated standard error within 15%.
#[test]
fn family_errors_of_psi_and_eq1_match_the_spread_of_independent_draws() {
    use riser::run::report::model_with_errors;
    let runs: Vec<RunReport> = (0..200).map(|seed| synthetic_run("draw", 60.0, 161.0, 1000 + seed)).collect();
    let stats: Vec<[Average; 3]> = runs.iter().map(|r| model_with_errors(r).unwrap()).collect();
    for (k, name) in ["psi_a", "psi_b", "Eq. 1"].iter().enumerate() {
        let values: Vec<f64> = stats.iter().map(|s| s[k].mean).collect();
        let mean = values.iter().sum::<f64>() / values.len() as f64;
        let spread = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (values.len() - 1) as f64).sqrt();
        let stated = stats.iter().map(|s| s[k].stderr).sum::<f64>() / stats.len() as f64;
        assert!((stated / spread - 1.0).abs() < 0.15, "{name}: stated {stated:e}, spread of draws {spread:e}");
    }
}

/// `riser analyze` of several real runs prints a family table with one row per run, and
/// `--csv` writes the same numbers, with standard errors, in a file any CSV reader loads.
#[test]
fn analyze_writes_the_family_table_as_csv() {
    let dir = common::scratch_dir("family_csv");
    let csv = dir.join("family.csv");
    let runs = ["results/projection_trade/w30_split_s2019", "results/projection_trade/w30_exact_s2019"];
    let (ok, stdout, stderr) =
        common::riser(&["analyze", runs[0], runs[1], "--no-figures", "--csv", csv.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("family") && stdout.contains("w30_exact_s2019"), "{stdout}");
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..4], &["run", "dir", "W [d]", "Bo"]);
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no column {name}"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2);
    for row in &rows {
        let report = riser::run::report::load_run(Path::new(row[1])).unwrap();
        let value = |name: &str| row[col(name)].parse::<f64>().unwrap();
        assert!((value("<A>") / report.a.mean - 1.0).abs() < 1e-8, "{row:?}");
        assert!((value("<A> stderr") / report.a.stderr - 1.0).abs() < 1e-8, "{row:?}");
        assert!((value("T_z [m2/s2]") / report.temperature[2].mean - 1.0).abs() < 1e-8);
        let m = report.model.unwrap();
        assert!((value("Eq. 1 <A>") / m.predicted_a - 1.0).abs() < 1e-8);
        assert!(value("Eq. 1 <A> stderr") > 0.0 && value("psi_b stderr") > 0.0);
        assert_eq!(value("W [d]"), 30.0);
        // The pdfs' shapes, per direction, are the report's.
        for (axis, name) in ["x", "y", "z"].iter().enumerate() {
            let shape = report.fluctuations.shape(axis).unwrap();
            let near = |column: &str, x: f64| (value(&format!("{column} c_{name}")) - x).abs() <= 1e-8 * x.abs();
            assert!(near("skewness", shape.skewness) && near("flatness", shape.flatness), "{row:?}");
            assert!(near("exponent", shape.exponent.unwrap()), "{row:?}");
        }
    }
}
