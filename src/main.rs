//! The `riser` command line: parses arguments and dispatches; the work is in the library.

use clap::{Parser, Subcommand, ValueEnum};
use riser::collision::{binary_collision, capture_speed, capture_speed_formula, Outcome};
use riser::scene::{NormalLawSpec, Scene, MIN_STEPS_PER_COLLISION};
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
        /// Run even if the time step resolves a 1 m/s collision in fewer than 10 steps.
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
    let steps = scene.steps_per_fast_collision();
    if steps < MIN_STEPS_PER_COLLISION && !force {
        return Err(format!(
            "time.dt = {:e} s resolves a 1 m/s collision ({:.3e} s) in {steps:.1} steps, fewer than {MIN_STEPS_PER_COLLISION}: \
             reduce time.dt, or pass --force to run anyway",
            scene.dt,
            scene.collision_time(1.0)
        ));
    }
    Ok(())
}

fn print_breakage(scene: &Scene, samples: usize, seed: u64, tolerance: f64) -> Result<(), String> {
    if !(tolerance > 0.0 && tolerance < 1.0) {
        return Err(format!("--tolerance {tolerance} is invalid: give a relative bracket width in (0, 1)"));
    }
    if samples == 0 {
        return Err("--samples 0 is invalid: give at least 1 configuration".into());
    }
    let start = std::time::Instant::now();
    let r = riser::breakage::report(scene, samples, seed, tolerance).map_err(|e| e.to_string())?;
    let cm = |t: &riser::breakage::Threshold| match t.speed {
        Some(v) => format!("{:.4} cm/s", 100.0 * v),
        None => format!("none up to {} m/s", riser::breakage::SPEED_CAP),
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
    println!("  excluded           {} (no breakage up to {} m/s)", s.excluded, riser::breakage::SPEED_CAP);
    println!(
        "  trials             {} ({} undecided, counted unbroken: still clustered after {} s or fragments half a box apart)",
        s.trials,
        s.undecided,
        riser::breakage::SETTLE_TIME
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
        Command::Inspect { path } => {
            println!("{}", riser::inspect::report(&path).map_err(|e| e.to_string())?);
        }
        Command::Check { scene, force } => {
            let scene = load(scene.as_ref())?;
            println!("{}", riser::check::report(&scene));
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
                        riser::collision::STUCK_AFTER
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
            let report = riser::bench::bench(&mut sim, warmup, steps).map_err(|e| e.to_string())?;
            println!("scene                {}", sim.scene.name);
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
