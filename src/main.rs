//! The `riser` command line: parses arguments and dispatches; the work is in the library.

use clap::{Parser, Subcommand, ValueEnum};
use riser::analysis::formulas::capture_speed_formula;
use riser::studies::collision::{binary_collision, capture_speed, Outcome};
use riser::scene::{NormalLawSpec, Scene};
use riser::Simulation;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(name = "riser", version, about = "CFD-DEM for dilute gravity-driven gas-solid flows of cohesive grains")]
struct Cli {
    /// Worker threads (default: all cores; results are identical for any count).
    #[arg(long, global = true)]
    threads: Option<usize>,
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene (default: the built-in W = 30 d paper box) into a run directory:
    /// time series, checkpoints, and the scene itself.
    Run {
        /// Scene file (TOML). Omit for the built-in default scene.
        scene: Option<PathBuf>,
        /// Run directory (default: runs/<scene name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Run even if the time step resolves a 1 m/s collision in fewer than 10 steps
        /// (the run still stops at the first contact its step cannot resolve).
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        control: RunControl,
    },
    /// Continue a run from the newest valid checkpoint in its run directory.
    Resume {
        /// Run directory written by `riser run`.
        dir: PathBuf,
        /// A scene with the same physics whose output settings (duration, intervals,
        /// checkpoint policy) replace the run's.
        #[arg(long)]
        scene: Option<PathBuf>,
        #[command(flatten)]
        control: RunControl,
    },
    /// Print a checkpoint's step, time, particles, energy, momentum, contacts and scene
    /// hash, read from the mapped archive without loading the state.
    Inspect {
        /// A checkpoint file, or a run directory (its newest checkpoint).
        path: PathBuf,
    },
    /// Draw a 20 d slab of a checkpoint's particles (x-y plane, y up) as a PNG, coloured
    /// by vertical velocity or by agglomerate, with an enlarged inset.
    Snapshot {
        /// A checkpoint file, or a run directory (its newest valid checkpoint).
        path: PathBuf,
        /// `velocity` (v_y) or `agglomerate` (bonded clusters, singlets grey).
        #[arg(long, default_value = "velocity")]
        colour: riser::figures::snapshot::SnapshotColour,
        /// Slab thickness in particle diameters.
        #[arg(long, default_value_t = riser::figures::snapshot::DEFAULT_THICKNESS_D)]
        thickness_d: f64,
        /// Image to write, .png (or .svg) [default: <run dir>/snapshot-<step>.png].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Contact age beyond which a contact is a bond [s].
        #[arg(long, default_value_t = riser::analysis::T_C_CRIT)]
        bond_time: f64,
        /// The run's scene, when PATH has no scene.toml beside it.
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// Validate a scene and print its derived numbers.
    Check {
        scene: Option<PathBuf>,
        /// Accept a time step that resolves a 1 m/s collision in fewer than 10 steps.
        #[arg(long)]
        force: bool,
    },
    /// One head-on binary collision of the scene's material: stuck or rebound.
    Collide {
        /// Impact (relative normal) speed [m/s].
        #[arg(long)]
        speed: f64,
        #[command(flatten)]
        material: MaterialArgs,
    },
    /// Find the capture speed v_a,crit by bisection with the engine itself, or with
    /// --breakage the singlet-doublet breakage speed v_b,crit (physics.md §8.2).
    Threshold {
        #[command(flatten)]
        material: MaterialArgs,
        /// Relative width at which the bisection stops.
        #[arg(long, default_value_t = 1e-4)]
        tolerance: f64,
        /// Singlet-doublet breakage: collinear and perpendicular impacts, and a survey of
        /// random configurations.
        #[arg(long)]
        breakage: bool,
        /// Random configurations in the breakage survey.
        #[arg(long, default_value_t = 200, requires = "breakage")]
        samples: usize,
        /// Seed of the breakage survey's configurations.
        #[arg(long, default_value_t = 1, requires = "breakage")]
        seed: u64,
    },
    /// Time-averaged diagnostics of runs over their steady window (D, A, a, T_i, <v_i>,
    /// psi_a, psi_b and the paper's Eq. 1), as a table and as figures (PNG and SVG).
    Analyze {
        /// Run directories written by `riser run` (finished or still running).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Folder for the figures (default: <dir>/figures for one run, else ./figures).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print the table only.
        #[arg(long)]
        no_figures: bool,
    },
    /// Run a family of scenes one after another into <out>/<scene name>, resuming the
    /// unfinished and skipping the finished: give the same command again after a stop.
    Sweep {
        /// Scene files of the family (or use --family).
        scenes: Vec<PathBuf>,
        /// One of the paper's families, built in: `size` (W = 30..110 d) or `cohesion`
        /// (F_c = 340..2720 nN at W = 60 d).
        #[arg(long, value_enum)]
        family: Option<FamilyArg>,
        /// Folder holding the run directories.
        #[arg(long, default_value = "runs")]
        out: PathBuf,
        #[command(flatten)]
        control: RunControl,
    },
    /// Speed against accuracy: run SCENE at a ladder of settings per knob, compare each
    /// with the ladder's most accurate setting, and recommend the cheapest within a
    /// tolerance. Writes tradeoff.csv and recommendation.txt (and a figure) to --out.
    Tradeoff {
        /// Scene file (default: the built-in scene).
        scene: Option<PathBuf>,
        /// Knobs to vary (default: all that apply).
        #[arg(long, value_enum)]
        knob: Vec<riser::studies::tradeoff::Knob>,
        /// Simulated time of each bulk run [s] (0: binary-collision measures only).
        #[arg(long, default_value_t = 0.0)]
        window: f64,
        /// Start every bulk run from the newest checkpoint of this run directory (a
        /// developed state) instead of the scene's initial state.
        #[arg(long)]
        from: Option<PathBuf>,
        /// Tolerance of the recommendation, e.g. 2% or 0.02.
        #[arg(long, default_value = "2%")]
        tolerance: String,
        /// Output folder.
        #[arg(long, default_value = "tradeoff")]
        out: PathBuf,
    },
    /// Measure particle-steps per second and the per-stage breakdown.
    Bench {
        /// Scene file (default: the built-in scene).
        scene: Option<PathBuf>,
        /// Timed steps.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Untimed steps before timing.
        #[arg(long, default_value_t = 200)]
        warmup: u64,
    },
}

#[derive(clap::Args)]
struct RunControl {
    /// Stop at this simulated time [s] instead of the scene's duration.
    #[arg(long)]
    until: Option<f64>,
    /// Write a checkpoint every N steps (replaces the scene's policy).
    #[arg(long)]
    checkpoint_every: Option<u64>,
    /// Write a checkpoint every T seconds of wall time (replaces the scene's policy).
    #[arg(long)]
    checkpoint_seconds: Option<f64>,
    /// Keep the newest K checkpoints.
    #[arg(long)]
    keep: Option<usize>,
}

impl RunControl {
    fn options(&self, scene: &Scene) -> Result<riser::run::RunOptions, String> {
        if let Some(t) = self.until {
            if !(t.is_finite() && t >= 0.0) {
                return Err(format!("--until {t} is invalid: give a simulated time >= 0 s"));
            }
        }
        if self.checkpoint_every == Some(0) || self.keep == Some(0) {
            return Err("--checkpoint-every and --keep must be at least 1".into());
        }
        if self.checkpoint_seconds.is_some_and(|t| !(t.is_finite() && t > 0.0)) {
            return Err("--checkpoint-seconds must be a positive time".into());
        }
        let mut policy = scene.checkpoint;
        if self.checkpoint_every.is_some() || self.checkpoint_seconds.is_some() {
            policy.every_steps = self.checkpoint_every;
            policy.every_seconds = self.checkpoint_seconds;
        }
        if let Some(k) = self.keep {
            policy.keep = k;
        }
        Ok(riser::run::RunOptions {
            until: self.until,
            progress: std::io::IsTerminal::is_terminal(&std::io::stderr()),
            checkpoint: Some(policy),
            notify: |message| eprintln!("riser: {message}"),
        })
    }
}

/// "2%" or "0.02" as a fraction.
fn parse_tolerance(text: &str) -> Result<f64, String> {
    let t = text.trim();
    let value = match t.strip_suffix('%') {
        Some(p) => p.trim().parse::<f64>().map(|v| v / 100.0),
        None => t.parse::<f64>(),
    };
    match value {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        _ => Err(format!("--tolerance {text:?} is invalid: give a positive fraction such as 2% or 0.02")),
    }
}

#[derive(Clone, Copy, ValueEnum)]
enum FamilyArg {
    Size,
    Cohesion,
}

#[derive(Clone, Copy, ValueEnum)]
enum LawArg {
    Hertz,
    Linear,
}

#[derive(clap::Args)]
struct MaterialArgs {
    /// Scene whose material to use (default: the built-in scene, the paper's material).
    #[arg(long)]
    scene: Option<PathBuf>,
    /// Cohesive force F_c [N] (0 for none).
    #[arg(long)]
    fc: Option<f64>,
    /// Coefficient of restitution.
    #[arg(long)]
    e: Option<f64>,
    /// Normal contact law; `linear` matches Hertz's collision time at 1 m/s.
    #[arg(long, value_enum)]
    law: Option<LawArg>,
}

fn load(scene: Option<&PathBuf>) -> Result<Scene, String> {
    load_with_text(scene).map(|(_, scene)| scene)
}

/// The scene and the text it was read from (the text is kept in the run directory).
fn load_with_text(scene: Option<&PathBuf>) -> Result<(String, Scene), String> {
    match scene {
        Some(path) => {
            let text =
                std::fs::read_to_string(path).map_err(|e| format!("cannot read scene {}: {e}", path.display()))?;
            let mut scene = Scene::parse(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            if scene.name.is_empty() {
                scene.name = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
            }
            Ok((text, scene))
        }
        None => Ok((
            riser::DEFAULT_SCENE.to_string(),
            Scene::parse(riser::DEFAULT_SCENE).map_err(|e| format!("built-in scene: {e}"))?,
        )),
    }
}

fn print_summary(summary: &riser::run::RunSummary, dir: &std::path::Path) {
    let ke: f64 = summary.kinetic_energy.iter().sum();
    println!("simulated            {:.6} s ({} steps in this invocation)", summary.simulated, summary.steps);
    println!(
        "wall time            {:.2} s ({:.3e} particle-steps/s, {} threads)",
        summary.wall.as_secs_f64(),
        summary.particle_steps_per_second,
        rayon::current_num_threads()
    );
    println!("kinetic energy       {ke:.6e} J");
    println!(
        "total momentum       [{:.3e}, {:.3e}, {:.3e}] kg m/s",
        summary.momentum[0], summary.momentum[1], summary.momentum[2]
    );
    println!("collisions           {} ({} in contact at the end)", summary.collisions, summary.contacts);
    println!("neighbour rebuilds   {}", summary.rebuilds);
    println!("time series          {}", dir.join(riser::run::SERIES_FILE).display());
    if let Some(c) = &summary.checkpoint {
        println!("checkpoint           {}", c.display());
    }
    if summary.ending == riser::run::Ending::Interrupted {
        println!("interrupted: resume with  riser resume {}", dir.display());
    }
}

fn material(args: &MaterialArgs) -> Result<Scene, String> {
    let mut scene = load(args.scene.as_ref())?;
    if let Some(e) = args.e {
        if !(e > 0.0 && e <= 1.0) {
            return Err(format!("--e {e} is invalid: the restitution must be in (0, 1]"));
        }
        scene.restitution = e;
    }
    if let Some(fc) = args.fc {
        if !(fc.is_finite() && fc >= 0.0) {
            return Err(format!("--fc {fc} is invalid: the cohesive force must be a finite force >= 0 N"));
        }
        scene.cohesion_force = (fc > 0.0).then_some(fc);
    }
    if let Some(LawArg::Linear) = args.law {
        let t = scene.collision_time(1.0);
        let k = riser_kernels::contact::LinearSpringDashpot::stiffness_for_collision_time(
            t,
            scene.particle_mass() / 2.0,
            1.0,
        );
        scene.normal_law = NormalLawSpec::Linear { stiffness: k };
    }
    Ok(scene)
}

fn refuse_coarse_dt(scene: &Scene, force: bool) -> Result<(), String> {
    if force {
        return Ok(());
    }
    scene.check_time_step()
}

fn print_breakage(scene: &Scene, samples: usize, seed: u64, tolerance: f64) -> Result<(), String> {
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(format!("--tolerance {tolerance} is invalid: give a relative bracket width in (0, 1)"));
    }
    if samples == 0 {
        return Err("--samples 0 is invalid: give at least 1 configuration".into());
    }
    let start = std::time::Instant::now();
    let r = riser::studies::breakage::report(scene, samples, seed, tolerance).map_err(|e| e.to_string())?;
    let cm = |t: &riser::studies::breakage::Threshold| match t.speed {
        Some(v) => format!("{:.4} cm/s", 100.0 * v),
        None => format!("none up to {} m/s", riser::studies::breakage::SPEED_CAP),
    };
    let s = &r.survey;
    println!(
        "delta_eq             {:.4e} m (dt = {:e} s, F_c = {:e} N)",
        r.overlap_eq,
        scene.dt,
        scene.cohesion_force.unwrap_or(0.0)
    );
    println!("collinear C->A->B    {}", cm(&r.collinear));
    println!("perpendicular        {}", cm(&r.perpendicular));
    println!("random configs       {} (seed {seed}; {} redrawn because B shielded A)", s.thresholds.len(), s.redrawn);
    println!("  mean               {:.4} cm/s", 100.0 * s.mean);
    println!("  median             {:.4} cm/s", 100.0 * s.median);
    println!("  std deviation      {:.4} cm/s", 100.0 * s.std_dev);
    println!("  10th / 90th pct    {:.4} / {:.4} cm/s", 100.0 * s.p10, 100.0 * s.p90);
    println!("  excluded           {} (no breakage up to {} m/s)", s.excluded, riser::studies::breakage::SPEED_CAP);
    println!(
        "  trials             {} ({} undecided, counted unbroken: still clustered after {} s or fragments half a box apart)",
        s.trials,
        s.undecided,
        riser::studies::breakage::SETTLE_TIME
    );
    println!("wall time            {:.2} s", start.elapsed().as_secs_f64());
    Ok(())
}

/// Marks an error return that is a clean SIGINT/SIGTERM stop (exit status 130).
struct Interrupted;

impl From<Interrupted> for String {
    fn from(_: Interrupted) -> Self {
        INTERRUPTED.to_string()
    }
}

const INTERRUPTED: &str = "interrupted";

fn execute(cli: Cli) -> Result<(), String> {
    match cli.command {
        Command::Run { scene, out, force, control } => {
            let (text, scene) = load_with_text(scene.as_ref())?;
            refuse_coarse_dt(&scene, force)?;
            let options = control.options(&scene)?;
            let out = out.unwrap_or_else(|| PathBuf::from("runs").join(&scene.name));
            eprintln!(
                "riser run: {} ({} particles, dt = {:e} s, to t = {} s) -> {}",
                scene.name,
                scene.particle_count,
                scene.dt,
                options.until.unwrap_or(scene.duration),
                out.display()
            );
            let summary = riser::run::start(&text, scene, &out, &options).map_err(|e| e.to_string())?;
            print_summary(&summary, &out);
            if summary.ending == riser::run::Ending::Interrupted {
                return Err(Interrupted.into());
            }
        }
        Command::Resume { dir, scene, control } => {
            let original = Scene::load(&dir.join(riser::run::SCENE_FILE)).map_err(|e| e.to_string())?;
            let scene = scene.map(|p| load(Some(&p))).transpose()?;
            let options = control.options(scene.as_ref().unwrap_or(&original))?;
            let summary = riser::run::resume(&dir, scene, &options).map_err(|e| e.to_string())?;
            print_summary(&summary, &dir);
            if summary.ending == riser::run::Ending::Interrupted {
                return Err(Interrupted.into());
            }
        }
        Command::Analyze { dirs, out, no_figures } => {
            let runs = dirs
                .iter()
                .map(|d| riser::run::report::load_run(d).map_err(|e| e.to_string()))
                .collect::<Result<Vec<_>, _>>()?;
            print!("{}", riser::run::report::table(&runs));
            if !no_figures {
                let out = out.unwrap_or_else(|| match dirs.as_slice() {
                    [one] => one.join("figures"),
                    _ => PathBuf::from("figures"),
                });
                for path in riser::figures::draw_all(&runs, &out).map_err(|e| e.to_string())? {
                    println!("figure  {}", path.display());
                }
            }
        }
        Command::Sweep { scenes, family, out, control } => {
            let mut members = match family {
                Some(FamilyArg::Size) => riser::run::sweep::family(&riser::run::sweep::SIZE_FAMILY),
                Some(FamilyArg::Cohesion) => riser::run::sweep::family(&riser::run::sweep::COHESION_FAMILY),
                None => Vec::new(),
            };
            for path in &scenes {
                let (text, scene) = load_with_text(Some(path))?;
                members.push(riser::run::sweep::Member { name: scene.name, text });
            }
            if members.is_empty() {
                return Err("nothing to sweep: give scene files or --family size|cohesion".into());
            }
            let first = Scene::parse(&members[0].text).map_err(|e| e.to_string())?;
            let options = control.options(&first)?;
            let outcomes = riser::run::sweep::sweep(&members, &out, &options);
            let mut failed = 0;
            for (name, dir, outcome) in &outcomes {
                println!("{name:<20} {:<40} {}", dir.display(), riser::run::sweep::describe(outcome));
                failed += usize::from(matches!(outcome, riser::run::sweep::Outcome::Failed(_)));
            }
            if outcomes.iter().any(|(_, _, o)| matches!(o, riser::run::sweep::Outcome::Interrupted)) {
                return Err(Interrupted.into());
            }
            if failed > 0 {
                return Err(format!("{failed} of {} runs failed", outcomes.len()));
            }
        }
        Command::Tradeoff { scene, knob, window, from, tolerance, out } => {
            let base = load(scene.as_ref())?;
            let tolerance = parse_tolerance(&tolerance)?;
            if !(window.is_finite() && window >= 0.0) {
                return Err(format!("--window {window} is invalid: give a simulated time >= 0 s"));
            }
            let knobs = if knob.is_empty() { riser::studies::tradeoff::Knob::ALL.to_vec() } else { knob };
            let checkpoint = match &from {
                Some(dir) => {
                    let folder = dir.join(riser::run::CHECKPOINT_DIR);
                    let (c, _) = riser_checkpoints::newest_valid(&folder).map_err(|e| e.to_string())?;
                    Some(c.ok_or_else(|| {
                        format!("--from {}: no valid checkpoint in {}", dir.display(), folder.display())
                    })?)
                }
                None => None,
            };
            let start = checkpoint
                .as_ref()
                .map(|c| c.access::<riser::run::state::ArchivedSimState>(riser::run::state::STATE_SCHEMA))
                .transpose()
                .map_err(|e| e.to_string())?;
            let options = riser::studies::tradeoff::Options { window, tolerance };
            let study = riser::studies::tradeoff::study(&base, &knobs, start, &options, &|m| eprintln!("riser: {m}"));
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let csv = out.join("tradeoff.csv");
            std::fs::write(&csv, riser::studies::tradeoff::csv(&study)).map_err(|e| format!("{}: {e}", csv.display()))?;
            let advice = riser::studies::tradeoff::recommendation(&study, tolerance);
            let text = out.join("recommendation.txt");
            std::fs::write(&text, &advice).map_err(|e| format!("{}: {e}", text.display()))?;
            print!("{advice}");
            println!("table   {}", csv.display());
            println!("advice  {}", text.display());
            // The table and advice stand without the figure: a study where nothing ran
            // has nothing to plot, which is said, not an error.
            match riser::figures::tradeoff(&study, tolerance, &out) {
                Ok(files) => files.iter().for_each(|f| println!("figure  {}", f.display())),
                Err(e @ riser::figures::FigureError::Missing { .. }) => eprintln!("riser: {e}"),
                Err(e) => return Err(e.to_string()),
            }
        }
        Command::Inspect { path } => {
            println!("{}", riser::run::inspect::report(&path).map_err(|e| e.to_string())?);
        }
        Command::Snapshot { path, colour, thickness_d, out, bond_time, scene } => {
            let request = riser::figures::snapshot::SnapshotRequest { path, scene, colour, thickness_d, out, bond_time };
            let done = riser::figures::snapshot::snapshot_checkpoint(&request).map_err(|e| e.to_string())?;
            println!("checkpoint           {} (step {}, t = {:.6} s)", done.checkpoint.display(), done.step, done.time);
            println!("particles            {} ({} agglomerates)", done.particles, done.agglomerates);
            println!("snapshot             {}", done.image.display());
        }
        Command::Check { scene, force } => {
            let scene = load(scene.as_ref())?;
            println!("{}", riser::studies::check::report(&scene));
            refuse_coarse_dt(&scene, force)?;
            println!("ok: the scene is valid");
        }
        Command::Collide { speed, material: args } => {
            if !(speed.is_finite() && speed > 0.0) {
                return Err(format!("--speed {speed} is invalid: give a positive impact speed in m/s"));
            }
            let scene = material(&args)?;
            let c = binary_collision(&scene, speed, [1.0, 0.0, 0.0], 0.5).map_err(|e| e.to_string())?;
            println!("impact speed         {speed} m/s");
            match c.outcome {
                Outcome::Rebound { restitution, contact_duration } => {
                    println!("outcome              rebound");
                    println!("restitution          {restitution:.6}");
                    println!("contact duration     {contact_duration:.4e} s");
                }
                Outcome::Stuck => {
                    println!(
                        "outcome              stuck (still in contact {} s after impact)",
                        riser::studies::collision::STUCK_AFTER
                    );
                }
            }
            println!("max overlap          {:.4e} m ({:.3e} d)", c.max_overlap, c.max_overlap / scene.diameter);
        }
        Command::Threshold { material: args, tolerance, breakage: true, samples, seed } => {
            let scene = material(&args)?;
            print_breakage(&scene, samples, seed, tolerance)?;
        }
        Command::Threshold { material: args, tolerance, breakage: false, .. } => {
            let scene = material(&args)?;
            if scene.cohesion_force.is_none() {
                return Err("no cohesion: every impact rebounds, so there is no capture speed (give --fc)".into());
            }
            let v = capture_speed(&scene, tolerance).map_err(|e| e.to_string())?;
            println!("v_a,crit (engine)    {:.5} cm/s (dt = {:e} s)", 100.0 * v, scene.dt);
            match capture_speed_formula(&scene) {
                Some(f) => {
                    println!("c(e) implied         {:.4}", v / f.scale);
                    println!("v_a,crit (formula)   {:.5} cm/s, c = {:.4}", 100.0 * f.speed, f.c);
                    println!("engine / formula     {:.5}", v / f.speed);
                }
                None => println!("(the closed formula is for the Hertz law only)"),
            }
        }
        Command::Bench { scene, steps, warmup } => {
            let scene = load(scene.as_ref())?;
            let mut sim = Simulation::new(scene).map_err(|e| e.to_string())?;
            let report = riser::studies::bench::bench(&mut sim, warmup, steps).map_err(|e| e.to_string())?;
            println!("scene                {}", sim.scene().name);
            println!("{report}");
        }
    }
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    if cli.threads == Some(0) {
        eprintln!("error: --threads 0 is invalid: give at least 1");
        return ExitCode::from(2);
    }
    // Everything runs inside the pool, so the serial stages run on a worker and no
    // extra thread competes with the workers for the cores.
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(cli.threads.unwrap_or(0)).build() {
        Ok(pool) => pool,
        Err(e) => {
            eprintln!("error: cannot start the thread pool: {e}");
            return ExitCode::FAILURE;
        }
    };
    match pool.install(|| execute(cli)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) if message == INTERRUPTED => ExitCode::from(130),
        Err(message) => {
            eprintln!("error: {message}");
            ExitCode::FAILURE
        }
    }
}
