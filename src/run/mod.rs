//! Runs: `riser run` from a scene and `riser resume` from a run directory, with the
//! time series, checkpoints (every N steps, every T wall seconds, at the end and on
//! SIGINT/SIGTERM) and progress.
//!
//! A run directory holds `scene.toml` (the scene as given at the start),
//! `timeseries.csv` and `checkpoints/checkpoint-<step>.rkyv`.

pub mod inspect;
pub mod report;
pub mod series;
pub mod state;
pub mod sweep;
pub mod vtk;

use crate::analysis::diagnostics::Diagnostics;
use crate::run::series::TimeSeries;
use crate::scene::{CheckpointPolicy, Scene};
use crate::sim::{SimError, Simulation};
use crate::run::state::{ArchivedSimState, SeriesState, SimState, STATE_SCHEMA};
use indicatif::{ProgressBar, ProgressStyle};
use riser_checkpoints::{Checkpoint, CheckpointError, Meta};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

/// Scene file inside a run directory.
pub const SCENE_FILE: &str = "scene.toml";
/// Time series inside a run directory.
pub const SERIES_FILE: &str = "timeseries.csv";
/// Checkpoint folder inside a run directory.
pub const CHECKPOINT_DIR: &str = "checkpoints";
/// VTK snapshot folder inside a run directory (`[output] snapshot_interval`).
pub const SNAPSHOT_DIR: &str = "snapshots";

/// Writes `snapshots/particles-<step>.vtk` (and `gas-<step>.vtk` with gas): positions,
/// velocities, ids, radii and agglomerate labels; gas fraction and velocity per cell.
fn write_snapshot(sim: &Simulation, dir: &Path) -> Result<(), RunError> {
    let folder = dir.join(SNAPSHOT_DIR);
    std::fs::create_dir_all(&folder).map_err(io(&folder))?;
    let bonds = crate::analysis::bonded_contacts(&sim.history(), sim.clock().time, sim.scene().diagnostics.bond_time);
    let labels = crate::analysis::agglomerate_labels(sim.particles().len(), bonds);
    let path = folder.join(format!("particles-{:012}.vtk", sim.clock().step));
    crate::run::vtk::write_particles(&path, &sim.particles(), &labels).map_err(io(&path))?;
    if let Some(g) = &sim.gas() {
        let v = &g.state.vel;
        let path = folder.join(format!("gas-{:012}.vtk", sim.clock().step));
        let cells = [g.grid.nx, g.grid.ny, g.grid.nz];
        crate::run::vtk::write_gas(&path, cells, g.grid.dx, &g.state.eps, [&v[0], &v[1], &v[2]]).map_err(io(&path))?;
    }
    Ok(())
}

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
    std::fs::create_dir_all(out.join(CHECKPOINT_DIR)).map_err(io(out))?;
    let scene_path = out.join(SCENE_FILE);
    std::fs::write(&scene_path, scene_text).map_err(io(&scene_path))?;
    let mut sim = Simulation::new(scene).map_err(|error| RunError::Sim { error, last_checkpoint: None })?;
    let series_path = out.join(SERIES_FILE);
    let mut series = TimeSeries::create(&series_path).map_err(io(&series_path))?;
    let mut diagnostics = Diagnostics::new(&sim.view(), sim.scene().diagnostics);
    series.write_row(&sim, &mut diagnostics).map_err(io(&series_path))?;
    if sim.scene().snapshot_interval.is_some() {
        write_snapshot(&sim, out)?;
    }
    drive(&mut sim, &mut diagnostics, series, out, options, None)
}

/// Continues the run in `dir` from its newest valid checkpoint (falling back, with a
/// message, past any that fail to open). With `scene`, the physics must equal the
/// run's own; output settings may differ and take effect.
pub fn resume(dir: &Path, scene: Option<Scene>, options: &RunOptions) -> Result<RunSummary, RunError> {
    let scene_path = dir.join(SCENE_FILE);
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
    let (checkpoint, mut sim, series_state, mut diagnostics) =
        restore_newest(&dir.join(CHECKPOINT_DIR), &scene, options.notify)?;
    let series_path = dir.join(SERIES_FILE);
    let series = TimeSeries::resume(&series_path, series_state).map_err(io(&series_path))?;
    (options.notify)(&format!(
        "resuming {} at step {} (t = {:.6} s) from {}",
        dir.display(),
        sim.clock().step,
        sim.clock().time,
        checkpoint.display()
    ));
    drive(&mut sim, &mut diagnostics, series, dir, options, Some(checkpoint))
}

/// Restores `scene` from the newest checkpoint in `dir` that verifies, validates and
/// belongs to this scene's physics, telling `notify` about each newer one skipped.
fn restore_newest(
    dir: &Path,
    scene: &Scene,
    notify: fn(&str),
) -> Result<(PathBuf, Simulation, SeriesState, Diagnostics), RunError> {
    let scene_hash = scene.physics_hash();
    let mut skipped = Vec::new();
    for path in riser_checkpoints::list(dir).map_err(RunError::Checkpoint)?.iter().rev() {
        let reason = match Checkpoint::open(path) {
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
                    return Ok((path.clone(), sim, state.series_state(), diagnostics));
                }
                Err(e) => e.to_string(),
            },
            Err(e) => e.to_string(),
        };
        notify(&format!("{reason}; falling back to the previous checkpoint"));
        skipped.push(reason);
    }
    Err(RunError::NoCheckpoint { dir: dir.to_path_buf(), skipped })
}

/// Writes the state of `sim` as a checkpoint in `dir/checkpoints`, after making the time
/// series durable, and rotates old ones.
fn write_checkpoint(
    sim: &Simulation,
    diagnostics: &Diagnostics,
    series: &mut TimeSeries,
    dir: &Path,
    keep: usize,
) -> Result<PathBuf, RunError> {
    let series_path = dir.join(SERIES_FILE);
    series.sync().map_err(io(&series_path))?;
    diagnostics.write_histograms(dir).map_err(io(dir))?;
    let state = SimState::capture(sim, series.state(), &diagnostics.state);
    let bytes = state.to_bytes().map_err(|e| RunError::Scene(format!("cannot serialise the state: {e}")))?;
    let meta = Meta {
        schema_version: STATE_SCHEMA,
        scene_hash: sim.scene().physics_hash(),
        step: sim.clock().step,
        time: sim.clock().time,
    };
    let folder = dir.join(CHECKPOINT_DIR);
    let path = folder.join(riser_checkpoints::file_name(sim.clock().step));
    riser_checkpoints::write(&path, &meta, &bytes).map_err(RunError::Checkpoint)?;
    riser_checkpoints::rotate(&folder, keep).map_err(RunError::Checkpoint)?;
    Ok(path)
}

fn drive(
    sim: &mut Simulation,
    diagnostics: &mut Diagnostics,
    mut series: TimeSeries,
    dir: &Path,
    options: &RunOptions,
    mut last_checkpoint: Option<PathBuf>,
) -> Result<RunSummary, RunError> {
    let flag = interrupted();
    let _awake = riser_kernels::split::Spinners::for_items(sim.particles().len());
    let policy = options.checkpoint.unwrap_or(sim.scene().checkpoint);
    let dt = sim.scene().dt;
    let end_step = (options.until.unwrap_or(sim.scene().duration) / dt).round() as u64;
    let row_every = ((sim.scene().output_interval / dt).round() as u64).max(1);
    let first_step = sim.clock().step;
    // Snapshots on the grid of `snapshot_every` steps, like the rows.
    let snapshot_every = sim.scene().snapshot_interval.map(|t| ((t / dt).round() as u64).max(1));
    let mut next_snapshot = snapshot_every.map_or(u64::MAX, |k| (first_step / k + 1) * k);
    let n = sim.particles().len() as f64;
    let series_path = dir.join(SERIES_FILE);
    let bar =
        if options.progress { ProgressBar::new(end_step.saturating_sub(first_step)) } else { ProgressBar::hidden() };
    bar.set_style(
        ProgressStyle::with_template("{bar:30} t = {msg} | {per_sec} | ETA {eta}")
            .expect("the progress template is valid")
            .progress_chars("=> "),
    );
    let start = Instant::now();
    let (mut last_draw, mut last_checkpoint_wall) = (start, start);
    let mut ending = Ending::Finished;
    let mut last_checkpoint_step = first_step;
    let mut told_packing = false;
    while sim.clock().step < end_step {
        if let Err(error) = sim.step() {
            // The state is not written: the newest checkpoint on disk is the last good one.
            bar.finish_and_clear();
            let _ = series.flush();
            return Err(RunError::Sim { error, last_checkpoint });
        }
        diagnostics.observe(sim.events());
        if let Some(packing) = sim.gas().map(|g| g.packing).filter(|p| p.floored_cells > 0 && !told_packing) {
            told_packing = true;
            (options.notify)(&format!(
                "t = {:.6} s: {} gas cell(s) hold more particle volume than random close packing (densest: cell \
                 ({}, {}, {}) at gas fraction {:.3}); their gas fraction is floored at {} (said once per run)",
                sim.clock().time,
                packing.floored_cells,
                packing.densest_cell[0],
                packing.densest_cell[1],
                packing.densest_cell[2],
                packing.densest_gas_fraction,
                crate::sim::gas::MIN_GAS_FRACTION
            ));
        }
        let step = sim.clock().step;
        // Rows on the grid of `row_every` steps; with gas a step call advances a whole
        // fluid step, so the row falls on the first fluid-step end at or after its mark.
        if step >= series.state().rows * row_every {
            series.write_row(sim, diagnostics).map_err(io(&series_path))?;
        }
        if let Some(k) = snapshot_every.filter(|_| step >= next_snapshot) {
            write_snapshot(sim, dir)?;
            next_snapshot = (step / k + 1) * k;
        }
        let by_steps = policy.every_steps.is_some_and(|k| step >= last_checkpoint_step + k);
        let by_wall = policy.every_seconds.is_some_and(|t| last_checkpoint_wall.elapsed().as_secs_f64() >= t);
        if by_steps || by_wall {
            last_checkpoint = Some(write_checkpoint(sim, diagnostics, &mut series, dir, policy.keep)?);
            last_checkpoint_wall = Instant::now();
            last_checkpoint_step = step;
        }
        if flag.load(Ordering::Relaxed) {
            ending = Ending::Interrupted;
            break;
        }
        if options.progress && last_draw.elapsed() > Duration::from_millis(200) {
            last_draw = Instant::now();
            let done = step - first_step;
            let rate = done as f64 / start.elapsed().as_secs_f64();
            bar.set_message(format!(
                "{:.4} s of {:.4} s | {:.3e} particle-steps/s",
                sim.clock().time,
                end_step as f64 * dt,
                rate * n
            ));
            bar.set_position(done);
        }
    }
    bar.finish_and_clear();
    let wall = start.elapsed();
    // The step of the last checkpoint is known; no need to reopen the file.
    if last_checkpoint.is_none() || last_checkpoint_step != sim.clock().step {
        last_checkpoint = Some(write_checkpoint(sim, diagnostics, &mut series, dir, policy.keep)?);
    }
    series.flush().map_err(io(&series_path))?;
    let steps = sim.clock().step - first_step;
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
        checkpoint: last_checkpoint,
    })
}
