//! Runs: `riser run` from a scene and `riser resume` from a run directory. The drive
//! loop steps the simulation and hands each step to the run's [`outputs`] (time-series
//! rows, VTK snapshots, checkpoints by steps and by wall time, progress, notices); the
//! layout of the directory they write is [`RunDir`]'s.

pub mod dir;
pub mod inspect;
pub mod outputs;
pub mod report;
pub mod series;
pub mod state;
pub mod sweep;
pub mod vtk;

pub use dir::{RunDir, CHECKPOINT_DIR, FLUCTUATIONS_FILE, IMPACTS_FILE, SCENE_FILE, SERIES_FILE, SNAPSHOT_DIR};

use crate::analysis::diagnostics::Diagnostics;
use crate::scene::{CheckpointPolicy, Scene};
use crate::sim::{SimError, Simulation};
use outputs::{Checkpoints, Output, PackingNotice, Products, Progress, SeriesRows, Snapshots};
use riser_checkpoints::{Checkpoint, CheckpointError};
use series::TimeSeries;
use state::{ArchivedSimState, SeriesState, STATE_SCHEMA};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ending {
    /// Reached its end time.
    Finished,
    /// Stopped by SIGINT or SIGTERM after writing a checkpoint.
    Interrupted,
}

/// What a run reports.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSummary {
    pub ending: Ending,
    pub steps: u64,
    pub simulated: f64,
    pub wall: Duration,
    pub particle_steps_per_second: f64,
    pub kinetic_energy: [f64; 3],
    pub momentum: [f64; 3],
    pub collisions: u64,
    pub contacts: usize,
    pub rebuilds: u64,
    /// The largest gas-particle momentum ledger residual of this invocation's fluid
    /// steps, relative to the momentum scale (`sim::gas::Ledger::residual`); `None`
    /// without gas.
    pub ledger_residual: Option<f64>,
    /// The last checkpoint written.
    pub checkpoint: Option<PathBuf>,
}

/// Why a run could not start or continue.
#[derive(Debug)]
pub enum RunError {
    Sim {
        error: SimError,
        last_checkpoint: Option<PathBuf>,
    },
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    Checkpoint(CheckpointError),
    Scene(String),
    /// `resume` found no checkpoint that opens.
    NoCheckpoint {
        dir: PathBuf,
        skipped: Vec<String>,
    },
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Sim { error, last_checkpoint } => {
                write!(f, "{error}")?;
                match last_checkpoint {
                    Some(p) => write!(f, "\nthe last good checkpoint is kept: {}", p.display()),
                    None => write!(f, "\n(no checkpoint had been written yet)"),
                }
            }
            Self::Io { path, error } => write!(f, "{}: {error}", path.display()),
            Self::Checkpoint(e) => write!(f, "{e}"),
            Self::Scene(e) => write!(f, "{e}"),
            Self::NoCheckpoint { dir, skipped } => {
                write!(f, "no valid checkpoint in {}", dir.display())?;
                for s in skipped {
                    write!(f, "\n  skipped: {s}")?;
                }
                Ok(())
            }
        }
    }
}

impl std::error::Error for RunError {}

impl From<riser_checkpoints::WriteError> for RunError {
    fn from(e: riser_checkpoints::WriteError) -> Self {
        Self::Io { path: e.path, error: e.error }
    }
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |error| RunError::Io { path: path.to_path_buf(), error }
}

/// Settings of one invocation (not part of the physics).
#[derive(Clone, Debug)]
pub struct RunOptions {
    /// Stop at this simulated time instead of the scene's duration.
    pub until: Option<f64>,
    /// Show a progress bar (when stderr is a terminal).
    pub progress: bool,
    /// Overrides the scene's checkpoint policy.
    pub checkpoint: Option<CheckpointPolicy>,
    /// Messages for the user (fallbacks, where a run stands) go here.
    pub notify: fn(&str),
}

impl Default for RunOptions {
    fn default() -> Self {
        Self { until: None, progress: false, checkpoint: None, notify: |_| {} }
    }
}

/// Set by SIGINT or SIGTERM; the run loop checks it after every step.
fn interrupted() -> &'static Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            // Registration only fails for signals that cannot be caught; these can.
            let _ = signal_hook::flag::register(signal, Arc::clone(&flag));
        }
        flag
    })
}

/// Starts a run of `scene` (parsed from `scene_text`) in `out`.
pub fn start(scene_text: &str, scene: Scene, out: &Path, options: &RunOptions) -> Result<RunSummary, RunError> {
    let dir = RunDir::new(out);
    dir.create().map_err(io(out))?;
    let scene_path = dir.scene_file();
    riser_checkpoints::write_atomically(&scene_path, |w| std::io::Write::write_all(w, scene_text.as_bytes()))?;
    let mut sim = Simulation::new(scene).map_err(|error| RunError::Sim { error, last_checkpoint: None })?;
    let series_path = dir.series_file();
    let mut series = TimeSeries::create(&series_path).map_err(io(&series_path))?;
    let mut diagnostics = Diagnostics::new(&sim.view(), sim.scene().diagnostics);
    series.write_row(&sim, &mut diagnostics).map_err(io(&series_path))?;
    if sim.scene().snapshot_interval.is_some() {
        Snapshots::write_now(&sim, &dir)?;
    }
    drive(&mut sim, &mut diagnostics, series, &dir, options, None)
}

/// Continues the run in `dir` from its newest valid checkpoint (falling back, with a
/// message, past any that fail to open). With `scene`, the physics must equal the
/// run's own; output settings may differ and take effect.
pub fn resume(dir: &Path, scene: Option<Scene>, options: &RunOptions) -> Result<RunSummary, RunError> {
    let run = RunDir::new(dir);
    let scene_path = run.scene_file();
    let original = Scene::load(&scene_path).map_err(|e| RunError::Scene(e.to_string()))?;
    let scene = match scene {
        None => original,
        Some(new) => {
            let differences = original.physics_differences(&new);
            if !differences.is_empty() {
                let mut message = format!(
                    "refusing to resume {} with a scene whose physics differs from the run's ({}):",
                    dir.display(),
                    scene_path.display()
                );
                for (field, was, now) in differences {
                    message.push_str(&format!("\n  {field}: run has {was}, scene has {now}"));
                }
                return Err(RunError::Scene(message));
            }
            new
        }
    };
    let (checkpoint, mut sim, series_state, mut diagnostics) = restore_newest(&run, &scene, options.notify)?;
    let series_path = run.series_file();
    let series = TimeSeries::resume(&series_path, series_state).map_err(io(&series_path))?;
    (options.notify)(&format!(
        "resuming {} at step {} (t = {:.6} s) from {}",
        dir.display(),
        sim.clock().step,
        sim.clock().time,
        checkpoint.display()
    ));
    drive(&mut sim, &mut diagnostics, series, &run, options, Some(checkpoint))
}

/// Restores `scene` from the newest checkpoint of `run` that verifies, validates and
/// belongs to this scene's physics, telling `notify` about each newer one skipped.
fn restore_newest(
    run: &RunDir,
    scene: &Scene,
    notify: fn(&str),
) -> Result<(PathBuf, Simulation, SeriesState, Diagnostics), RunError> {
    let scene_hash = scene.physics_hash();
    let mut skipped = Vec::new();
    for path in run.checkpoints_newest_first().map_err(RunError::Checkpoint)? {
        let reason = match Checkpoint::open(&path) {
            Ok(c) if c.meta().scene_hash != scene_hash => format!(
                "checkpoint {} belongs to another scene (physics hash {:016x}, this run's is {scene_hash:016x})",
                path.display(),
                c.meta().scene_hash
            ),
            Ok(c) => match c.access::<ArchivedSimState>(STATE_SCHEMA) {
                Ok(state) => {
                    let sim = state
                        .restore(scene.clone())
                        .map_err(|error| RunError::Sim { error, last_checkpoint: Some(path.clone()) })?;
                    let diagnostics =
                        Diagnostics::restored(&sim.view(), sim.scene().diagnostics, state.diagnostics_state());
                    return Ok((path, sim, state.series_state(), diagnostics));
                }
                Err(e) => e.to_string(),
            },
            Err(e) => e.to_string(),
        };
        notify(&format!("{reason}; falling back to the previous checkpoint"));
        skipped.push(reason);
    }
    Err(RunError::NoCheckpoint { dir: run.checkpoint_dir(), skipped })
}

/// Steps `sim` to the end time, handing every step to the outputs in order, and stops
/// early (after a checkpoint) on SIGINT/SIGTERM.
fn drive(
    sim: &mut Simulation,
    diagnostics: &mut Diagnostics,
    mut series: TimeSeries,
    dir: &RunDir,
    options: &RunOptions,
    mut last_checkpoint: Option<PathBuf>,
) -> Result<RunSummary, RunError> {
    let flag = interrupted();
    let _awake = riser_kernels::fork_join::Spinners::for_items(sim.particles().len());
    let dt = sim.scene().dt;
    let end_step = (options.until.unwrap_or(sim.scene().duration) / dt).round() as u64;
    let first_step = sim.clock().step;
    let mut outputs: Vec<Box<dyn Output>> = vec![Box::new(PackingNotice::default()), Box::new(SeriesRows::new(sim))];
    if let Some(snapshots) = Snapshots::new(sim) {
        outputs.push(Box::new(snapshots));
    }
    outputs.push(Box::new(Checkpoints::new(options.checkpoint.unwrap_or(sim.scene().checkpoint), sim)));
    outputs.push(Box::new(Progress::new(sim, end_step, options.progress)));
    let start = Instant::now();
    let mut ending = Ending::Finished;
    let mut at = Products {
        diagnostics,
        series: &mut series,
        dir,
        last_checkpoint: &mut last_checkpoint,
        notify: options.notify,
    };
    while sim.clock().step < end_step {
        if let Err(error) = sim.step() {
            // The state is not written: the newest checkpoint on disk is the last good one.
            outputs.iter_mut().for_each(|o| o.abandon());
            let _ = at.series.flush();
            return Err(RunError::Sim { error, last_checkpoint: at.last_checkpoint.take() });
        }
        at.diagnostics.observe(sim.events());
        for output in &mut outputs {
            if output.due(sim, &at) {
                output.write(sim, &mut at)?;
            }
        }
        if flag.load(Ordering::Relaxed) {
            ending = Ending::Interrupted;
            break;
        }
    }
    let wall = start.elapsed();
    for output in &mut outputs {
        output.finish(sim, &mut at)?;
    }
    let steps = sim.clock().step - first_step;
    let n = sim.particles().len() as f64;
    Ok(RunSummary {
        ending,
        steps,
        simulated: sim.clock().time,
        wall,
        particle_steps_per_second: steps as f64 * n / wall.as_secs_f64().max(1e-9),
        kinetic_energy: sim.kinetic_energy(),
        momentum: sim.momentum(),
        collisions: sim.history().collisions,
        contacts: sim.history().active_count(),
        rebuilds: sim.timers().rebuilds,
        ledger_residual: sim.gas().map(|g| g.worst_residual),
        checkpoint: last_checkpoint,
    })
}
