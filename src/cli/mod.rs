//! The `riser` command line: clap's argument structs, and [`execute`], which hands each
//! command to its function in [`commands`]. The work is in the library; a command
//! function validates its arguments, calls the library and prints what it returns.

mod commands;
mod error;

pub use error::CliError;

use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;

#[derive(Parser)]
#[command(name = "riser", version, about = "CFD-DEM for dilute gravity-driven gas-solid flows of cohesive grains")]
pub struct Cli {
    /// Worker threads (default: all cores; results are identical for any count).
    #[arg(long, global = true)]
    pub threads: Option<usize>,
    #[command(subcommand)]
    pub command: Command,
}

#[derive(Subcommand)]
pub enum Command {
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
        /// Delete the run the directory holds (its scene, time series, histograms,
        /// checkpoints, snapshots and figures) and start again. A directory a live run
        /// holds (locked) is never cleared.
        #[arg(long)]
        overwrite: bool,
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
        /// Print the result as JSON on stdout (errors stay text on stderr, with a
        /// non-zero exit).
        #[arg(long)]
        json: bool,
    },
    /// Write a saved state for other tools: particles as .vtu (VTK XML), .csv or a
    /// LAMMPS data file (.data or .lmp: units si, atom_style sphere), the gas as .vti.
    Export {
        /// A checkpoint file, or a run directory (its newest valid checkpoint).
        path: PathBuf,
        /// The file to write; its extension picks the format.
        #[arg(long)]
        to: PathBuf,
        /// The run's scene, when PATH has no scene.toml beside it.
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// Draw a 20 d slab of a checkpoint's particles (x-y plane, y up) as a PNG, coloured
    /// by vertical velocity or by agglomerate, with an enlarged inset; several runs side
    /// by side at one scale (the paper's Fig. 3d).
    Snapshot {
        /// A checkpoint file, or a run directory (its newest valid checkpoint); several
        /// are drawn side by side in one image (give --out).
        #[arg(required = true, num_args = 1..)]
        paths: Vec<PathBuf>,
        /// `velocity` (v_y) or `agglomerate` (bonded clusters, singlets grey).
        #[arg(long, default_value = "velocity")]
        colour: riser::figures::snapshot::SnapshotColour,
        /// Slab thickness in particle diameters.
        #[arg(long, default_value_t = riser::figures::snapshot::DEFAULT_THICKNESS_D)]
        thickness_d: f64,
        /// Image to write, .png (or .svg) [default, one run: <run dir>/snapshot-<step>.png].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Contact age beyond which a contact is a bond [s].
        #[arg(long, default_value_t = riser::analysis::T_C_CRIT)]
        bond_time: f64,
        /// The run's scene, when a single PATH has no scene.toml beside it.
        #[arg(long)]
        scene: Option<PathBuf>,
    },
    /// Validate a scene and print its derived numbers.
    Check {
        scene: Option<PathBuf>,
        /// Accept a time step that resolves a 1 m/s collision in fewer than 10 steps.
        #[arg(long)]
        force: bool,
        /// Print the result as JSON on stdout (errors stay text on stderr, with a
        /// non-zero exit).
        #[arg(long)]
        json: bool,
    },
    /// One head-on binary collision of the scene's material: stuck or rebound.
    Collide {
        /// Impact (relative normal) speed [m/s].
        #[arg(long)]
        speed: f64,
        #[command(flatten)]
        material: MaterialArgs,
        /// Print the result as JSON on stdout (errors stay text on stderr, with a
        /// non-zero exit).
        #[arg(long)]
        json: bool,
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
        /// Print the result as JSON on stdout (errors stay text on stderr, with a
        /// non-zero exit).
        #[arg(long)]
        json: bool,
    },
    /// Time-averaged diagnostics of runs over their steady window (D, A, a, T_i, <v_i>,
    /// the fluctuation pdfs' shapes, psi_a, psi_b and the paper's Eq. 1), as a table and
    /// as figures (PNG and SVG).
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
        /// Also write the family table (one row per run, every measure with its
        /// standard error) to this CSV file.
        #[arg(long)]
        csv: Option<PathBuf>,
        /// Print the result as JSON on stdout (errors stay text on stderr, with a
        /// non-zero exit).
        #[arg(long)]
        json: bool,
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
        /// Scene file (default: the built-in scene), or a run directory or checkpoint
        /// to time a developed state from (its newest checkpoint that opens).
        target: Option<PathBuf>,
        /// The scene of a checkpoint outside a run directory (default: the run's
        /// scene.toml).
        #[arg(long)]
        scene: Option<PathBuf>,
        /// Timed steps.
        #[arg(long, default_value_t = 2000)]
        steps: u64,
        /// Untimed steps before timing.
        #[arg(long, default_value_t = 200)]
        warmup: u64,
        /// Print the result as JSON on stdout (errors stay text on stderr, with a
        /// non-zero exit).
        #[arg(long)]
        json: bool,
    },
}

#[derive(clap::Args)]
pub struct RunControl {
    /// Stop at this simulated time [s] instead of the scene's duration.
    #[arg(long)]
    pub until: Option<f64>,
    /// Write a checkpoint every N steps (replaces the scene's policy).
    #[arg(long)]
    pub checkpoint_every: Option<u64>,
    /// Write a checkpoint every T seconds of wall time (replaces the scene's policy).
    #[arg(long)]
    pub checkpoint_seconds: Option<f64>,
    /// Keep the newest K checkpoints.
    #[arg(long)]
    pub keep: Option<usize>,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum FamilyArg {
    Size,
    Cohesion,
}

#[derive(Clone, Copy, ValueEnum)]
pub enum LawArg {
    Hertz,
    Linear,
}

#[derive(clap::Args)]
pub struct MaterialArgs {
    /// Scene whose material to use (default: the built-in scene, the paper's material).
    #[arg(long)]
    pub scene: Option<PathBuf>,
    /// Cohesive force F_c [N] (0 for none).
    #[arg(long)]
    pub fc: Option<f64>,
    /// Coefficient of restitution.
    #[arg(long)]
    pub e: Option<f64>,
    /// Normal contact law; `linear` matches Hertz's collision time at 1 m/s.
    #[arg(long, value_enum)]
    pub law: Option<LawArg>,
}

/// Runs one parsed command.
pub fn execute(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Run { scene, out, force, overwrite, control } => {
            commands::run(scene.as_ref(), out, force, overwrite, &control)
        }
        Command::Resume { dir, scene, control } => commands::resume(&dir, scene.as_ref(), &control),
        Command::Inspect { path, json } => commands::inspect(&path, json),
        Command::Snapshot { paths, colour, thickness_d, out, bond_time, scene } => {
            commands::snapshot(riser::figures::snapshot::SnapshotRequest {
                paths,
                scene,
                colour,
                thickness_d,
                out,
                bond_time,
            })
        }
        Command::Export { path, to, scene } => commands::export(&path, &to, scene.as_ref()),
        Command::Check { scene, force, json } => commands::check(scene.as_ref(), force, json),
        Command::Collide { speed, material, json } => commands::collide(speed, &material, json),
        Command::Threshold { material, tolerance, breakage: true, samples, seed, json } => {
            commands::breakage(&material, samples, seed, tolerance, json)
        }
        Command::Threshold { material, tolerance, breakage: false, json, .. } => {
            commands::threshold(&material, tolerance, json)
        }
        Command::Analyze { dirs, out, no_figures, csv, json } => {
            commands::analyze(&dirs, out, no_figures, csv.as_deref(), json)
        }
        Command::Sweep { scenes, family, out, control } => commands::sweep(&scenes, family, &out, &control),
        Command::Tradeoff { scene, knob, window, from, tolerance, out } => {
            commands::tradeoff(scene.as_ref(), knob, window, from.as_deref(), &tolerance, &out)
        }
        Command::Bench { target, scene, steps, warmup, json } => {
            commands::bench(target.as_ref(), scene.as_ref(), steps, warmup, json)
        }
    }
}
