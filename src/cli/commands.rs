//! One function per command: validate the arguments, call the library, print its report.

use super::{CliError, FamilyArg, LawArg, MaterialArgs, RunControl};
use riser::analysis::formulas::{capture_speed_formula, jkr_elastic_capture_speed};
use riser::run::{self, Ending, RunOptions, RunSummary};
use riser::scene::{CohesionSpec, NormalLawSpec, Scene};
use riser::studies::breakage::{self, Threshold};
use riser::studies::collision::{binary_collision, capture_speed, Outcome, STUCK_AFTER};
use riser::studies::tradeoff::{self, Knob};
use riser::Simulation;
use std::path::{Path, PathBuf};

/// `println!` that ends the command quietly when stdout is closed (`riser inspect | head`).
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        writeln!(std::io::stdout(), $($arg)*).map_err(CliError::stdout)?
    }};
}

/// `print!`, likewise.
macro_rules! say_raw {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        write!(std::io::stdout(), $($arg)*).map_err(CliError::stdout)?
    }};
}

/// Prints `value` as pretty JSON: the whole of stdout under `--json`.
fn print_json(value: &impl serde::Serialize) -> Result<(), CliError> {
    let text = serde_json::to_string_pretty(value).expect("riser's reports serialise");
    say!("{text}");
    Ok(())
}

fn load(scene: Option<&PathBuf>) -> Result<Scene, CliError> {
    load_with_text(scene).map(|(_, scene)| scene)
}

/// The scene and the text it was read from (the text is kept in the run directory).
fn load_with_text(scene: Option<&PathBuf>) -> Result<(String, Scene), CliError> {
    match scene {
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| riser::scene::SceneError::Io {
                path: path.display().to_string(),
                message: e.to_string(),
            })?;
            let mut scene = Scene::parse_in(&text, path.parent())
                .map_err(|error| CliError::Scene { origin: Some(path.display().to_string()), error })?;
            if scene.name.is_empty() {
                scene.name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            }
            Ok((text, scene))
        }
        None => Ok((
            riser::DEFAULT_SCENE.to_string(),
            Scene::parse(riser::DEFAULT_SCENE)
                .map_err(|error| CliError::Scene { origin: Some("built-in scene".into()), error })?,
        )),
    }
}

impl RunControl {
    fn options(&self, scene: &Scene) -> Result<RunOptions, CliError> {
        if let Some(t) = self.until {
            if !(t.is_finite() && t >= 0.0) {
                return Err(CliError::Argument(format!("--until {t} is invalid: give a simulated time >= 0 s")));
            }
        }
        if self.checkpoint_every == Some(0) || self.keep == Some(0) {
            return Err(CliError::Argument("--checkpoint-every and --keep must be at least 1".into()));
        }
        if self.checkpoint_seconds.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
            return Err(CliError::Argument("--checkpoint-seconds must be a positive time".into()));
        }
        let mut policy = scene.checkpoint;
        if self.checkpoint_every.is_some() || self.checkpoint_seconds.is_some() {
            policy.every_steps = self.checkpoint_every;
            policy.every_seconds = self.checkpoint_seconds;
        }
        if let Some(k) = self.keep {
            policy.keep = k;
        }
        Ok(RunOptions {
            until: self.until,
            progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            checkpoint: Some(policy),
            notify: |message| eprintln!("riser: {message}"),
            overwrite: false,
        })
    }
}

fn refuse_coarse_dt(scene: &Scene, force: bool) -> Result<(), CliError> {
    if force {
        return Ok(());
    }
    scene.check_time_step().map_err(CliError::Refused)
}

fn print_summary(summary: &RunSummary, dir: &Path) -> Result<(), CliError> {
    let ke: f64 = summary.kinetic_energy.iter().sum();
    say!("simulated            {:.6} s ({} steps in this invocation)", summary.simulated, summary.steps);
    say!(
        "wall time            {:.2} s ({:.3e} particle-steps/s, {} threads)",
        summary.wall.as_secs_f64(),
        summary.particle_steps_per_second,
        rayon::current_num_threads()
    );
    say!("kinetic energy       {ke:.6e} J");
    say!(
        "total momentum       [{:.3e}, {:.3e}, {:.3e}] kg m/s",
        summary.momentum[0],
        summary.momentum[1],
        summary.momentum[2]
    );
    say!("collisions           {} ({} in contact at the end)", summary.collisions, summary.contacts);
    say!("neighbour rebuilds   {}", summary.rebuilds);
    if let Some(gas) = &summary.gas {
        let total = gas.total().as_secs_f64();
        let stages: Vec<String> = gas
            .stages()
            .iter()
            .filter(|(_, d)| !d.is_zero())
            .map(|(name, d)| format!("{name} {:.0}%", 100.0 * d.as_secs_f64() / total.max(1e-12)))
            .collect();
        say!(
            "gas                  {total:.2} s, {:.0}% of the wall, in {} fluid steps ({:.1} pressure iterations per step): {}",
            100.0 * total / summary.wall.as_secs_f64().max(1e-12),
            gas.fluid_steps,
            gas.iterations_per_step(),
            stages.join(", ")
        );
    }
    if let Some(r) = summary.ledger_residual {
        say!("momentum ledger      {r:.3e} of the momentum scale at worst (gas + particles vs external impulse)");
    }
    if let Some(peak) = riser::studies::check::peak_memory() {
        say!("peak memory          {:.1} MB (VmHWM)", peak / 1e6);
    }
    say!("time series          {}", dir.join(run::SERIES_FILE).display());
    if let Some(c) = &summary.checkpoint {
        say!("checkpoint           {}", c.display());
    }
    if summary.ending == Ending::Interrupted {
        say!("interrupted: resume with  riser resume {}", dir.display());
    }
    Ok(())
}

/// Prints the summary (rank 0 only, in a distributed run); an interrupted run ends the
/// command with exit status 130.
fn finish(summary: &RunSummary, dir: &Path) -> Result<(), CliError> {
    if speaks() {
        print_summary(summary, dir)?;
    }
    match summary.ending {
        Ending::Interrupted => Err(CliError::Interrupted),
        Ending::Finished => Ok(()),
    }
}

/// Whether this process speaks for the run: always, except the ranks other than 0 of
/// a distributed run.
fn speaks() -> bool {
    riser::sim::comm::launched_rank().is_none_or(|r| r == 0)
}

pub fn run(
    scene: Option<&PathBuf>,
    out: Option<PathBuf>,
    force: bool,
    overwrite: bool,
    control: &RunControl,
) -> Result<(), CliError> {
    // Before set-up, so a stop during it is a clean stop (exit 130), not a kill.
    run::catch_interrupts();
    let (text, scene) = load_with_text(scene)?;
    refuse_coarse_dt(&scene, force)?;
    riser::studies::check::refuse_beyond_memory(&scene).map_err(CliError::Refused)?;
    let options = RunOptions { overwrite, ..control.options(&scene)? };
    let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&scene.name));
    let ranks = riser::sim::comm::world();
    if let Some(comm) = ranks.as_ref().filter(|c| c.rank() == 0) {
        eprintln!("riser run: {} ranks", comm.size());
    }
    if speaks() {
        eprintln!(
            "riser run: {} ({} particles, dt = {:e} s, to t = {} s) -> {}",
            scene.name,
            scene.particle_count,
            scene.dt,
            options.until.unwrap_or(scene.duration),
            out.display()
        );
    }
    let summary = match ranks {
        Some(comm) => run::start_on(comm, &text, scene, &out, &options)?,
        None => run::start(&text, scene, &out, &options)?,
    };
    finish(&summary, &out)
}

pub fn resume(dir: &Path, scene: Option<&PathBuf>, control: &RunControl) -> Result<(), CliError> {
    run::catch_interrupts();
    let original = Scene::load(&dir.join(run::SCENE_FILE))?;
    let scene = scene.map(|p| load(Some(p))).transpose()?;
    let options = control.options(scene.as_ref().unwrap_or(&original))?;
    let summary = match riser::sim::comm::world() {
        Some(comm) => run::resume_on(comm, dir, scene, &options)?,
        None => run::resume(dir, scene, &options)?,
    };
    finish(&summary, dir)
}

pub fn analyze(
    dirs: &[PathBuf],
    out: Option<PathBuf>,
    no_figures: bool,
    csv: Option<&Path>,
    json: bool,
) -> Result<(), CliError> {
    let runs = dirs.iter().map(|d| run::report::load_run(d)).collect::<Result<Vec<_>, _>>()?;
    if let Some(path) = csv {
        run::report::family_csv(&runs, path)?;
    }
    let figures = if no_figures {
        Vec::new()
    } else {
        let out = out.unwrap_or_else(|| match dirs {
            [one] => one.join("figures"),
            _ => PathBuf::from("figures"),
        });
        riser::figures::draw_all(&runs, &out)?
    };
    if json {
        let mut value = run::report::json(&runs);
        value["figures"] = serde_json::json!(figures);
        value["csv"] = serde_json::json!(csv);
        return print_json(&value);
    }
    say_raw!("{}", run::report::table(&runs));
    if runs.len() > 1 {
        say_raw!("\nfamily (block-averaging standard errors; psi and Eq. 1 from impact counts)\n");
        say_raw!("{}", run::report::family_table(&runs));
    }
    if let Some(path) = csv {
        say!("table   {}", path.display());
    }
    for path in figures {
        say!("figure  {}", path.display());
    }
    Ok(())
}

pub fn sweep(scenes: &[PathBuf], family: Option<FamilyArg>, out: &Path, control: &RunControl) -> Result<(), CliError> {
    use riser::run::sweep::{self, Member};
    run::catch_interrupts();
    let mut members = match family {
        Some(FamilyArg::Size) => sweep::family(&sweep::SIZE_FAMILY),
        Some(FamilyArg::Cohesion) => sweep::family(&sweep::COHESION_FAMILY),
        None => Vec::new(),
    };
    for path in scenes {
        let (text, scene) = load_with_text(Some(path))?;
        members.push(Member { name: scene.name, text, folder: path.parent().map(Path::to_path_buf) });
    }
    if members.is_empty() {
        return Err(CliError::Argument("nothing to sweep: give scene files or --family size|cohesion".into()));
    }
    let first = Scene::parse(&members[0].text)?;
    let options = control.options(&first)?;
    let outcomes = sweep::sweep(&members, out, &options);
    let mut failed = 0;
    for (name, dir, outcome) in &outcomes {
        say!("{name:<20} {:<40} {}", dir.display(), sweep::describe(outcome));
        failed += usize::from(matches!(outcome, sweep::Outcome::Failed(_)));
    }
    if outcomes.iter().any(|(_, _, o)| matches!(o, sweep::Outcome::Interrupted)) {
        return Err(CliError::Interrupted);
    }
    if failed > 0 {
        return Err(CliError::SweepFailed { failed, total: outcomes.len() });
    }
    Ok(())
}

/// "2%" or "0.02" as a fraction.
fn parse_tolerance(text: &str) -> Result<f64, CliError> {
    let t = text.trim();
    let value = match t.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().map(|v| v / 100.0),
        None => t.parse::<f64>(),
    };
    match value {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(CliError::Argument(format!(
            "--tolerance {text:?} is invalid: give a positive fraction such as 2% or 0.02"
        ))),
    }
}

/// Writes `text` to `path` whole or not at all.
fn write_whole(path: &Path, text: &str) -> Result<(), CliError> {
    riser_checkpoints::write_atomically(path, |w| std::io::Write::write_all(w, text.as_bytes()))
        .map_err(|e| CliError::Io { path: path.to_path_buf(), error: e.into() })
}

pub fn tradeoff(
    scene: Option<&PathBuf>,
    knob: Vec<Knob>,
    window: f64,
    from: Option<&Path>,
    tolerance: &str,
    out: &Path,
) -> Result<(), CliError> {
    let base = load(scene)?;
    let tolerance = parse_tolerance(tolerance)?;
    if !(window.is_finite() && window >= 0.0) {
        return Err(CliError::Argument(format!("--window {window} is invalid: give a simulated time >= 0 s")));
    }
    let knobs = if knob.is_empty() { Knob::ALL.to_vec() } else { knob };
    let checkpoint = match from {
        Some(dir) => {
            let run = run::RunDir::new(dir);
            let (c, _) = run.newest_checkpoint()?;
            Some(c.ok_or_else(|| {
                CliError::Argument(format!(
                    "--from {}: no valid checkpoint in {}",
                    dir.display(),
                    run.checkpoint_dir().display()
                ))
            })?)
        }
        None => None,
    };
    let mut converted = None;
    let start = checkpoint.as_ref().map(|c| run::state::access_state(c, &mut converted)).transpose()?;
    let stop = run::interrupt_flag();
    let options = tradeoff::Options { window, tolerance, stop: Some(stop.clone()) };
    std::fs::create_dir_all(out).map_err(CliError::io(out))?;
    let (csv, text) = (out.join("tradeoff.csv"), out.join("recommendation.txt"));
    // Written after every setting, so a long study stopped or killed keeps what it did.
    let mut written: Result<(), CliError> = Ok(());
    let mut write = |study: &[Vec<tradeoff::Trial>]| {
        if written.is_ok() {
            written = write_whole(&csv, &tradeoff::csv(study))
                .and_then(|()| write_whole(&text, &tradeoff::recommendation(study, tolerance)));
        }
    };
    let study = tradeoff::study(&base, &knobs, start, &options, &|m| eprintln!("riser: {m}"), &mut write);
    written?;
    write_whole(&csv, &tradeoff::csv(&study))?;
    let advice = tradeoff::recommendation(&study, tolerance);
    write_whole(&text, &advice)?;
    if stop.load(std::sync::atomic::Ordering::Relaxed) {
        eprintln!(
            "riser: tradeoff stopped by a signal: {} and {} hold the {} settings that finished",
            csv.display(),
            text.display(),
            study.iter().map(Vec::len).sum::<usize>()
        );
        return Err(CliError::Interrupted);
    }
    say_raw!("{advice}");
    say!("table   {}", csv.display());
    say!("advice  {}", text.display());
    // The table and advice stand without the figure: a study where nothing ran has
    // nothing to plot, which is said, not an error.
    match tradeoff::figure(&study, tolerance, out) {
        Ok(files) => {
            for f in files {
                say!("figure  {}", f.display());
            }
        }
        Err(e @ riser::figures::FigureError::Missing { .. }) => eprintln!("riser: {e}"),
        Err(e) => return Err(e.into()),
    }
    Ok(())
}

pub fn inspect(path: &Path, json: bool) -> Result<(), CliError> {
    let found = run::inspect::inspect(path)?;
    if json {
        return print_json(&found);
    }
    say!("{found}");
    Ok(())
}

pub fn export(path: &Path, to: &Path, scene: Option<&PathBuf>) -> Result<(), CliError> {
    if run::export::Format::of(to).is_none() {
        return Err(CliError::Argument(format!(
            "--to {}: riser exports to {} (the extension picks the format)",
            to.display(),
            run::export::EXTENSIONS
        )));
    }
    let scene = scene.map(|s| load(Some(s))).transpose()?;
    let (checkpoint, sim) = run::restore(path, scene, |m| eprintln!("riser: {m}"))?;
    let format = run::export::export(&sim, to).map_err(|error| CliError::Io { path: to.to_path_buf(), error })?;
    say!("checkpoint           {} (step {}, t = {:.6} s)", checkpoint.display(), sim.clock().step, sim.clock().time);
    say!("wrote                {} ({format:?}, {} particles)", to.display(), sim.particles().len());
    Ok(())
}

pub fn snapshot(request: riser::figures::snapshot::SnapshotRequest) -> Result<(), CliError> {
    let done = riser::figures::snapshot::snapshot_checkpoints(&request)?;
    for drawn in &done.panels {
        say!("checkpoint           {} (step {}, t = {:.6} s)", drawn.checkpoint.display(), drawn.step, drawn.time);
        say!("particles            {} ({} agglomerates)", drawn.particles, drawn.agglomerates);
    }
    say!("snapshot             {}", done.image.display());
    Ok(())
}

pub fn check(scene: Option<&PathBuf>, force: bool, json: bool) -> Result<(), CliError> {
    let scene = load(scene)?;
    let derived = riser::studies::check::derived(&scene);
    if !json {
        say!("{derived}");
    }
    refuse_coarse_dt(&scene, force)?;
    riser::studies::check::refuse_beyond_memory(&scene).map_err(CliError::Refused)?;
    if json {
        return print_json(&derived);
    }
    say!("ok: the scene is valid");
    Ok(())
}

/// The scene of `args` with its material overrides applied.
fn material(args: &MaterialArgs) -> Result<Scene, CliError> {
    let mut scene = load(args.scene.as_ref())?;
    if let Some(e) = args.e {
        if !(e > 0.0 && e <= 1.0) {
            return Err(CliError::Argument(format!("--e {e} is invalid: the restitution must be in (0, 1]")));
        }
        scene.restitution = e;
    }
    if let Some(fc) = args.fc {
        if !(fc.is_finite() && fc >= 0.0) {
            return Err(CliError::Argument(format!(
                "--fc {fc} is invalid: the cohesive force must be a finite force >= 0 N"
            )));
        }
        scene.cohesion = (fc > 0.0).then_some(CohesionSpec::SquareForce { force: fc });
    }
    if let Some(LawArg::Linear) = args.law {
        if let Some(CohesionSpec::Jkr { .. }) = scene.cohesion {
            return Err(CliError::Argument(
                "--law linear is invalid with the scene's JKR cohesion: JKR needs a Hertz contact (give --fc to \
                 replace it with a square force)"
                    .into(),
            ));
        }
        scene.normal_law = NormalLawSpec::Linear { stiffness: scene.linear_stiffness_matching(1.0, 1.0) };
    }
    Ok(scene)
}

pub fn collide(speed: f64, args: &MaterialArgs, json: bool) -> Result<(), CliError> {
    if !(speed.is_finite() && speed > 0.0) {
        return Err(CliError::Argument(format!("--speed {speed} is invalid: give a positive impact speed in m/s")));
    }
    let scene = material(args)?;
    let fastest = riser::studies::collision::fastest_impact(&scene, 0.5);
    if speed >= fastest {
        return Err(CliError::Argument(format!(
            "--speed {speed} is too fast for a binary collision at time.dt = {:e} s: the pair starts 2.5 steps of \
             travel apart, which must fit its {} d box; give --speed below {fastest:.4e} m/s (or a smaller time.dt)",
            scene.dt,
            riser::studies::collision::PAIR_BOX_DIAMETERS
        )));
    }
    let c = binary_collision(&scene, speed, [1.0, 0.0, 0.0], 0.5)?;
    if json {
        let (outcome, restitution, duration) = match c.outcome {
            Outcome::Rebound { restitution, contact_duration } => {
                ("rebound", Some(restitution), Some(contact_duration))
            }
            Outcome::Stuck => ("stuck", None, None),
        };
        return print_json(&serde_json::json!({
            "impact_speed_m_s": speed,
            "outcome": outcome,
            "restitution": restitution,
            "contact_duration_s": duration,
            "max_overlap_m": c.max_overlap,
            "max_overlap_d": c.max_overlap / scene.diameter,
        }));
    }
    say!("impact speed         {speed} m/s");
    match c.outcome {
        Outcome::Rebound { restitution, contact_duration } => {
            say!("outcome              rebound");
            say!("restitution          {restitution:.6}");
            say!("contact duration     {contact_duration:.4e} s");
        }
        Outcome::Stuck => {
            say!("outcome              stuck (still in contact {STUCK_AFTER} s after impact)");
        }
    }
    say!("max overlap          {:.4e} m ({:.3e} d)", c.max_overlap, c.max_overlap / scene.diameter);
    Ok(())
}

pub fn threshold(args: &MaterialArgs, tolerance: f64, json: bool) -> Result<(), CliError> {
    let scene = material(args)?;
    if scene.cohesion.is_none() {
        return Err(CliError::Argument(
            "no cohesion: every impact rebounds, so there is no capture speed (give --fc)".into(),
        ));
    }
    let v = capture_speed(&scene, tolerance)?;
    if json {
        let formula = capture_speed_formula(&scene);
        return print_json(&serde_json::json!({
            "capture_speed_m_s": v,
            "dt_s": scene.dt,
            "tolerance": tolerance,
            "implied_c": formula.map(|f| v / f.scale),
            "formula_capture_speed_m_s": formula.map(|f| f.speed),
            "formula_c": formula.map(|f| f.c),
            "jkr_elastic_capture_speed_m_s": jkr_elastic_capture_speed(&scene),
        }));
    }
    say!("v_a,crit (engine)    {:.5} cm/s (dt = {:e} s)", 100.0 * v, scene.dt);
    match (capture_speed_formula(&scene), jkr_elastic_capture_speed(&scene)) {
        (Some(f), _) => {
            say!("c(e) implied         {:.4}", v / f.scale);
            say!("v_a,crit (formula)   {:.5} cm/s, c = {:.4}", 100.0 * f.speed, f.c);
            say!("engine / formula     {:.5}", v / f.speed);
        }
        (None, Some(v_s)) => {
            say!("v_s (JKR, undamped)  {:.5} cm/s = sqrt(2 dE / m*), dE the neck's hysteresis", 100.0 * v_s);
            say!("engine / v_s         {:.5} (1 at e = 1; the dashpot raises it)", v / v_s);
        }
        (None, None) => say!("(the closed formula is for the Hertz law with square-force cohesion only)"),
    }
    Ok(())
}

pub fn breakage(args: &MaterialArgs, samples: usize, seed: u64, tolerance: f64, json: bool) -> Result<(), CliError> {
    let scene = material(args)?;
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(CliError::Argument(format!(
            "--tolerance {tolerance} is invalid: give a relative bracket width in (0, 1)"
        )));
    }
    if samples == 0 {
        return Err(CliError::Argument("--samples 0 is invalid: give at least 1 configuration".into()));
    }
    let start = std::time::Instant::now();
    // On a terminal only (indicatif draws nothing when stderr is not one).
    let bar = indicatif::ProgressBar::new(samples as u64 + 2);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} configurations | {elapsed} | ETA {eta}")
            .expect("the progress template is valid")
            .progress_chars("=> "),
    );
    let r = breakage::report(&scene, samples, seed, tolerance, &|done, _| bar.set_position(done as u64));
    bar.finish_and_clear();
    let r = r?;
    let cm = |t: &Threshold| match t.speed {
        Some(v) => format!("{:.4} cm/s", 100.0 * v),
        None => format!("none up to {} m/s", breakage::SPEED_CAP),
    };
    let s = &r.survey;
    if json {
        return print_json(&serde_json::json!({
            "equilibrium_overlap_m": r.overlap_eq,
            "dt_s": scene.dt,
            "cohesion_force_n": scene.square_force(),
            "speed_cap_m_s": breakage::SPEED_CAP,
            "collinear_m_s": r.collinear.speed,
            "perpendicular_m_s": r.perpendicular.speed,
            "survey": {
                "seed": seed,
                "configurations": s.thresholds.len(),
                "thresholds_m_s": s.thresholds.iter().map(|t| t.speed).collect::<Vec<_>>(),
                "redrawn": s.redrawn,
                "mean_m_s": s.mean,
                "median_m_s": s.median,
                "std_dev_m_s": s.std_dev,
                "p10_m_s": s.p10,
                "p90_m_s": s.p90,
                "excluded": s.excluded,
                "trials": s.trials,
                "undecided": s.undecided,
            },
            "wall_s": start.elapsed().as_secs_f64(),
        }));
    }
    say!(
        "delta_eq             {:.4e} m (dt = {:e} s, F_c = {:e} N)",
        r.overlap_eq,
        scene.dt,
        scene.square_force().unwrap_or(0.0)
    );
    say!("collinear C->A->B    {}", cm(&r.collinear));
    say!("perpendicular        {}", cm(&r.perpendicular));
    say!("random configs       {} (seed {seed}; {} redrawn because B shielded A)", s.thresholds.len(), s.redrawn);
    say!("  mean               {:.4} cm/s", 100.0 * s.mean);
    say!("  median             {:.4} cm/s", 100.0 * s.median);
    say!("  std deviation      {:.4} cm/s", 100.0 * s.std_dev);
    say!("  10th / 90th pct    {:.4} / {:.4} cm/s", 100.0 * s.p10, 100.0 * s.p90);
    say!("  excluded           {} (no breakage up to {} m/s)", s.excluded, breakage::SPEED_CAP);
    say!(
        "  trials             {} ({} undecided, counted unbroken: still clustered after {} s or fragments half a box apart)",
        s.trials,
        s.undecided,
        breakage::SETTLE_TIME
    );
    say!("wall time            {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// `riser bench`: from a scene's start, or from a saved (developed) state when the
/// target is a run directory or a checkpoint.
pub fn bench(
    target: Option<&PathBuf>,
    scene: Option<&PathBuf>,
    steps: u64,
    warmup: u64,
    json: bool,
) -> Result<(), CliError> {
    let saved = target.filter(|t| t.is_dir() || t.extension().is_some_and(|e| e == "rkyv"));
    let (mut sim, from) = match saved {
        Some(path) => {
            let scene = scene.map(|s| load(Some(s))).transpose()?;
            let (checkpoint, sim) = run::restore(path, scene, |m| eprintln!("riser: {m}"))?;
            (sim, Some(checkpoint))
        }
        None => {
            let scene = load(target.or(scene))?;
            riser::studies::check::refuse_beyond_memory(&scene).map_err(CliError::Refused)?;
            (Simulation::new(scene)?, None)
        }
    };
    let (report, time) = match riser::sim::comm::world() {
        Some(comm) => {
            let mut rank = riser::sim::ranks::Rank::new(comm, &sim);
            let report = riser::studies::bench::bench_ranks(&mut rank, warmup, steps)?;
            if !speaks() {
                return Ok(());
            }
            (report, rank.clock().time)
        }
        None => {
            let report = riser::studies::bench::bench(&mut sim, warmup, steps)?;
            (report, sim.clock().time)
        }
    };
    if json {
        let mut value = report.json();
        value["scene"] = serde_json::json!(sim.scene().name);
        value["from"] = serde_json::json!(from);
        value["time_s"] = serde_json::json!(time);
        return print_json(&value);
    }
    say!("scene                {}", sim.scene().name);
    if let Some(checkpoint) = from {
        say!("from                 {} (t = {:.4} s at the timed steps' end)", checkpoint.display(), time);
    }
    say!("{report}");
    Ok(())
}
