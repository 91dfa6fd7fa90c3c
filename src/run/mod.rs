//! Runs: `riser run` from a scene and `riser resume` from a run directory. The drive
//! loop steps the simulation and hands each step to the run's [`outputs`] (time-series
//! rows, VTK snapshots, checkpoints by steps and by wall time, progress, notices); the
//! layout of the directory they write is [`RunDir`]'s.

pub mod dir;
pub mod export;
pub mod inspect;
pub mod migrate;
pub mod outputs;
pub mod report;
pub mod series;
pub mod state;
pub mod sweep;
pub mod vtk;

pub use dir::{
    RunDir, RunLock, CHECKPOINT_DIR, FLUCTUATIONS_FILE, IMPACTS_FILE, LOCK_FILE, ORIGINAL_SCENE_FILE, SCENE_FILE,
    SERIES_FILE, SNAPSHOT_DIR,
};

use crate::analysis::diagnostics::Diagnostics;
use crate::scene::{CheckpointPolicy, Scene};
use crate::sim::comm::{self, Comm};
use crate::sim::ranks::Rank;
use crate::sim::{SimError, Simulation};
use outputs::{Checkpoints, Output, PackingNotice, Products, Progress, SeriesRows, Snapshots};
use riser_checkpoints::{Checkpoint, CheckpointError};
use series::TimeSeries;
use state::{SeriesState, STATE_SCHEMA};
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
    /// Where this invocation's fluid steps spent their time; `None` without gas.
    pub gas: Option<crate::sim::gas::GasTimers>,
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
    /// Another process holds the run directory's lock.
    Locked {
        dir: PathBuf,
        /// What the lock file says: the holder's pid.
        holder: String,
    },
    /// The directory holds a run that this command would destroy; the message says
    /// whose and what to do instead.
    Occupied(String),
    /// SIGINT or SIGTERM came during set-up, before anything was written.
    Interrupted,
    /// A rank other than 0 of a distributed run stops because rank 0 could not set
    /// the run up (rank 0 reports why).
    SetUpFailed,
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::SetUpFailed => write!(f, "rank 0 could not set the run up"),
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
            Self::Locked { dir, holder } => write!(
                f,
                "{} is in use by riser process {holder} (it holds {}); wait for it to end or stop it first",
                dir.display(),
                dir.join(LOCK_FILE).display()
            ),
            Self::Occupied(message) => write!(f, "{message}"),
            Self::Interrupted => write!(f, "interrupted during set-up; nothing was written"),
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
    /// `start` into a directory that holds a run deletes that run first (never one
    /// whose lock another process holds).
    pub overwrite: bool,
}

impl Default for RunOptions {
    fn default() -> Self {
        Self { until: None, progress: false, checkpoint: None, notify: |_| {}, overwrite: false }
    }
}

/// Catches SIGINT and SIGTERM from now on: a run stops cleanly at the next step (after
/// a checkpoint), or before writing anything when set-up is still under way. Call it
/// before set-up; `start` and `resume` call it too.
pub fn catch_interrupts() {
    interrupted();
}

/// The flag SIGINT and SIGTERM set (catching them from now on), for work other than a
/// run that should stop cleanly too (`riser tradeoff`).
#[must_use]
pub fn interrupt_flag() -> Arc<AtomicBool> {
    Arc::clone(interrupted())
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

/// Starts a run of `scene` (parsed from `scene_text`) in `out`, holding its lock. A
/// directory that holds a run is refused (naming whose run it is) unless
/// `options.overwrite`, which deletes that run first.
pub fn start(scene_text: &str, scene: Scene, out: &Path, options: &RunOptions) -> Result<RunSummary, RunError> {
    let (_lock, dir, mut sim, mut diagnostics, series) = set_up_start(scene_text, scene, out, options)?;
    drive(&mut sim, &mut diagnostics, series, &dir, options, None, None)
}

/// `start` over the ranks of `comm` (`mpirun -np N riser run`): rank 0 sets the run up
/// and writes every product; every rank builds the initial state from the scene and
/// steps its slab (`sim::ranks`).
pub fn start_on(
    comm: Box<dyn Comm>,
    scene_text: &str,
    scene: Scene,
    out: &Path,
    options: &RunOptions,
) -> Result<RunSummary, RunError> {
    if comm.rank() != 0 {
        if comm.broadcast(Vec::new()).is_empty() {
            return Err(RunError::SetUpFailed);
        }
        let sim = Simulation::new(scene).map_err(|error| RunError::Sim { error, last_checkpoint: None })?;
        let end_step = end_step(&sim, options);
        return follow(Rank::new(comm, &sim), end_step);
    }
    let set_up = set_up_start(scene_text, scene, out, options);
    comm.broadcast(if set_up.is_ok() { vec![1] } else { Vec::new() });
    let (_lock, dir, mut sim, mut diagnostics, series) = set_up?;
    let mut rank = Rank::new(comm, &sim);
    drive(&mut sim, &mut diagnostics, series, &dir, options, None, Some(&mut rank))
}

/// What `start` does before the first step: the directory taken and written, the
/// initial state built and its first row.
fn set_up_start(
    scene_text: &str,
    scene: Scene,
    out: &Path,
    options: &RunOptions,
) -> Result<(RunLock, RunDir, Simulation, Diagnostics, TimeSeries), RunError> {
    let flag = interrupted();
    let dir = RunDir::new(out);
    let lock = dir.lock()?;
    if dir.holds_run() {
        if !options.overwrite {
            return Err(RunError::Occupied(occupied(&dir, &scene)));
        }
        dir.clear(&lock)?;
    }
    let sim = Simulation::new(scene).map_err(|error| RunError::Sim { error, last_checkpoint: None })?;
    if flag.load(Ordering::Relaxed) {
        return Err(RunError::Interrupted);
    }
    dir.create().map_err(io(out))?;
    for path in [dir.scene_file(), dir.original_scene_file()] {
        riser_checkpoints::write_atomically(&path, |w| std::io::Write::write_all(w, scene_text.as_bytes()))?;
    }
    keep_particle_file(&sim, &dir)?;
    let series_path = dir.series_file();
    let mut series = TimeSeries::create(&series_path).map_err(io(&series_path))?;
    let mut diagnostics = Diagnostics::new(&sim.view(), sim.scene().diagnostics);
    series.write_row(&sim, &mut diagnostics).map_err(io(&series_path))?;
    if sim.scene().snapshot_interval.is_some() {
        Snapshots::write_now(&sim, &dir)?;
    }
    Ok((lock, dir, sim, diagnostics, series))
}

/// The step a run stops at: `--until`, else the scene's duration.
fn end_step(sim: &Simulation, options: &RunOptions) -> u64 {
    (options.until.unwrap_or(sim.scene().duration) / sim.scene().dt).round() as u64
}

/// A rank other than 0 of a distributed run: the same collective calls as rank 0's
/// `drive`, step by step, with no products of its own.
fn follow(mut rank: Rank, end_step: u64) -> Result<RunSummary, RunError> {
    let flag = interrupted();
    let start = Instant::now();
    let first_step = rank.clock().step;
    let _awake = riser_kernels::fork_join::Spinners::for_items(rank.owned_count());
    while rank.clock().step < end_step {
        rank.step(flag.load(Ordering::Relaxed)).map_err(|error| RunError::Sim { error, last_checkpoint: None })?;
        if rank.comm().broadcast(Vec::new())[0] != 0 {
            rank.gather(None);
        }
        if rank.interrupted() {
            break;
        }
    }
    rank.gather(None);
    let sim = rank.local();
    Ok(RunSummary {
        ending: if rank.interrupted() { Ending::Interrupted } else { Ending::Finished },
        steps: rank.clock().step - first_step,
        simulated: rank.clock().time,
        wall: start.elapsed(),
        particle_steps_per_second: 0.0,
        kinetic_energy: [0.0; 3],
        momentum: [0.0; 3],
        collisions: 0,
        contacts: 0,
        rebuilds: rank.rebuilds,
        ledger_residual: None,
        gas: sim.gas().map(|g| g.timers),
        checkpoint: None,
    })
}

/// A run started from `particles.from` keeps a copy of that file in its directory, at the
/// path the scene gives (relative, inside the directory), so the run's own scene.toml
/// loads there, and a resume on a machine without the original needs nothing else. An
/// absolute path is left as it is (the scene reads it from there on resume too).
fn keep_particle_file(sim: &Simulation, dir: &RunDir) -> Result<(), RunError> {
    let Some(initial) = &sim.scene().initial else { return Ok(()) };
    let given = Path::new(&initial.given);
    let inside = given.is_relative() && given.components().all(|c| matches!(c, std::path::Component::Normal(_)));
    if !inside {
        return Ok(());
    }
    let copy = dir.root().join(given);
    let same = |a: &Path, b: &Path| a.canonicalize().ok().is_some_and(|a| b.canonicalize().ok() == Some(a));
    if same(&copy, &initial.path) {
        return Ok(());
    }
    let bytes = std::fs::read(&initial.path).map_err(io(&initial.path))?;
    if let Some(parent) = copy.parent() {
        std::fs::create_dir_all(parent).map_err(io(parent))?;
    }
    riser_checkpoints::write_atomically(&copy, |w| std::io::Write::write_all(w, &bytes))?;
    Ok(())
}

/// Why `dir`, which holds a run, is refused to `scene`: whose run it is and what to do.
fn occupied(dir: &RunDir, scene: &Scene) -> String {
    let root = dir.root().display();
    let own_path = dir.own_scene_file();
    let ways = format!(
        "continue that run with `riser resume {root}`, run elsewhere with --out, or delete it and start again \
         with --overwrite"
    );
    match Scene::load(&own_path) {
        Ok(own) => {
            let differences = own.physics_differences(scene);
            if differences.is_empty() {
                format!("{root} already holds a run of this scene ({:?}): {ways}", scene.name)
            } else {
                let mut message = format!(
                    "{root} holds a run of another scene: {:?} ({}) differs in physics from this scene {:?}:",
                    own.name,
                    own_path.display(),
                    scene.name
                );
                for (field, was, now) in differences {
                    message.push_str(&format!("\n  {field}: the run has {was}, this scene has {now}"));
                }
                message.push_str(&format!("\n{ways}"));
                message
            }
        }
        Err(e) => format!("{root} holds a run (its scene {} cannot be read: {e}): {ways}", own_path.display()),
    }
}

/// Continues the run in `dir` from its newest valid checkpoint (falling back, with a
/// message, past any that fail to open or hold an impossible state), holding its lock.
/// The scene (`scene`, else `dir/scene.toml`) must have the physics of the run's own
/// scene (`scene.original.toml`); output settings may differ and take effect.
pub fn resume(dir: &Path, scene: Option<Scene>, options: &RunOptions) -> Result<RunSummary, RunError> {
    let (_lock, run, checkpoint, mut sim, series, mut diagnostics) = set_up_resume(dir, scene, options)?;
    drive(&mut sim, &mut diagnostics, series, &run, options, Some(checkpoint), None)
}

/// `resume` over the ranks of `comm`: rank 0 checks the run and picks the checkpoint,
/// and every rank restores the whole state from it and steps its slab, so a checkpoint
/// written under any number of ranks resumes under any other.
pub fn resume_on(
    comm: Box<dyn Comm>,
    dir: &Path,
    scene: Option<Scene>,
    options: &RunOptions,
) -> Result<RunSummary, RunError> {
    let run = RunDir::new(dir);
    let scene = match scene {
        Some(scene) => scene,
        None => Scene::load(&run.scene_file()).map_err(|e| RunError::Scene(e.to_string()))?,
    };
    if comm.rank() != 0 {
        let path = comm::words_text(&comm.broadcast(Vec::new()));
        if path.is_empty() {
            return Err(RunError::SetUpFailed);
        }
        let (_, sim) = restore(Path::new(&path), Some(scene), |_| {})?;
        let end_step = end_step(&sim, options);
        return follow(Rank::new(comm, &sim), end_step);
    }
    let set_up = set_up_resume(dir, Some(scene), options);
    let path = set_up.as_ref().map_or(String::new(), |s| s.2.display().to_string());
    comm.broadcast(comm::text_words(&path));
    let (_lock, run, checkpoint, mut sim, series, mut diagnostics) = set_up?;
    let mut rank = Rank::new(comm, &sim);
    drive(&mut sim, &mut diagnostics, series, &run, options, Some(checkpoint), Some(&mut rank))
}

/// What `resume` does before the first step: the run checked and locked, the newest
/// good checkpoint restored, the time series reopened at its row.
fn set_up_resume(
    dir: &Path,
    scene: Option<Scene>,
    options: &RunOptions,
) -> Result<(RunLock, RunDir, PathBuf, Simulation, TimeSeries, Diagnostics), RunError> {
    let flag = interrupted();
    let run = RunDir::new(dir);
    if !run.holds_run() {
        return Err(RunError::Occupied(format!(
            "{} holds no run to resume (start one with `riser run`)",
            dir.display()
        )));
    }
    let lock = run.lock()?;
    let own_path = run.own_scene_file();
    let own = Scene::load(&own_path).map_err(|e| RunError::Scene(e.to_string()))?;
    let (label, scene) = match scene {
        Some(given) => ("the given scene".to_owned(), given),
        None => {
            let path = run.scene_file();
            (path.display().to_string(), Scene::load(&path).map_err(|e| RunError::Scene(e.to_string()))?)
        }
    };
    let differences = own.physics_differences(&scene);
    if !differences.is_empty() {
        let mut message = format!(
            "refusing to resume {}: {label} differs in physics from the run's own scene ({}):",
            dir.display(),
            own_path.display()
        );
        for (field, was, now) in differences {
            message.push_str(&format!("\n  {field}: the run has {was}, {label} has {now}"));
        }
        message.push_str("\n(undo the change, or give the run's scene with --scene)");
        return Err(RunError::Scene(message));
    }
    let (checkpoint, sim, series_state, diagnostics) = restore_newest(&run, &scene, options.notify)?;
    if flag.load(Ordering::Relaxed) {
        return Err(RunError::Interrupted);
    }
    let series_path = run.series_file();
    let series = TimeSeries::resume(&series_path, series_state).map_err(io(&series_path))?;
    (options.notify)(&format!(
        "resuming {} at step {} (t = {:.6} s) from {}",
        dir.display(),
        sim.clock().step,
        sim.clock().time,
        checkpoint.display()
    ));
    Ok((lock, run, checkpoint, sim, series, diagnostics))
}

/// A restored state: the simulation, its time-series position and its diagnostics.
type Restored = (Simulation, SeriesState, Diagnostics);

/// Restores `scene` from the checkpoint at `path`: `Ok(Err(reason))` when the file does
/// not open, holds an impossible state or belongs to another scene's physics (a reason
/// to fall back to an older one), `Err` when the state opens but cannot be simulated.
fn restore_checkpoint(path: &Path, scene: &Scene) -> Result<Result<Restored, String>, RunError> {
    let scene_hash = scene.physics_hash();
    Ok(match Checkpoint::open(path) {
        Ok(c) if c.meta().scene_hash != scene_hash => Err(format!(
            "checkpoint {} belongs to another scene (physics hash {:016x}, this run's is {scene_hash:016x})",
            path.display(),
            c.meta().scene_hash
        )),
        Ok(c) => match state::open_state(&c, &mut None, Some(scene)) {
            Ok(state) => {
                let sim = state
                    .restore(scene.clone())
                    .map_err(|error| RunError::Sim { error, last_checkpoint: Some(path.to_path_buf()) })?;
                let diagnostics =
                    Diagnostics::restored(&sim.view(), sim.scene().diagnostics, state.diagnostics_state());
                Ok((sim, state.series_state(), diagnostics))
            }
            Err(e) => Err(e.to_string()),
        },
        Err(e) => Err(e.to_string()),
    })
}

/// Restores `scene` from the newest checkpoint of `run` that verifies, validates and
/// belongs to this scene's physics, telling `notify` about each newer one skipped.
fn restore_newest(
    run: &RunDir,
    scene: &Scene,
    notify: fn(&str),
) -> Result<(PathBuf, Simulation, SeriesState, Diagnostics), RunError> {
    let mut skipped = Vec::new();
    for path in run.checkpoints_newest_first().map_err(RunError::Checkpoint)? {
        match restore_checkpoint(&path, scene)? {
            Ok((sim, series, diagnostics)) => return Ok((path, sim, series, diagnostics)),
            Err(reason) => {
                notify(&format!("{reason}; falling back to the previous checkpoint"));
                skipped.push(reason);
            }
        }
    }
    Err(RunError::NoCheckpoint { dir: run.checkpoint_dir(), skipped })
}

/// The simulation saved at `path` (a checkpoint file, or a run directory's newest
/// checkpoint that opens), for studies of a developed state such as `riser bench`. The
/// scene is `scene`, else the `scene.toml` of the run directory holding the checkpoint;
/// its physics must be the checkpoint's. Returns the checkpoint used.
pub fn restore(path: &Path, scene: Option<Scene>, notify: fn(&str)) -> Result<(PathBuf, Simulation), RunError> {
    let scene = match scene {
        Some(scene) => scene,
        None => {
            let run = RunDir::containing(path).ok_or_else(|| {
                RunError::Scene(format!(
                    "{} is not in a run directory (no scene.toml beside its checkpoints/): give the scene with --scene",
                    path.display()
                ))
            })?;
            Scene::load(&run.scene_file()).map_err(|e| RunError::Scene(e.to_string()))?
        }
    };
    if path.is_dir() {
        let (checkpoint, sim, _, _) = restore_newest(&RunDir::new(path), &scene, notify)?;
        return Ok((checkpoint, sim));
    }
    match restore_checkpoint(path, &scene)? {
        Ok((sim, _, _)) => Ok((path.to_path_buf(), sim)),
        Err(reason) => Err(RunError::NoCheckpoint { dir: path.to_path_buf(), skipped: vec![reason] }),
    }
}

/// Steps `sim` to the end time, handing every step to the outputs in order, and stops
/// early (after a checkpoint) on SIGINT/SIGTERM.
///
/// With `ranks` (rank 0 of a distributed run), the ranks step the system and `sim`
/// holds what they gather for the outputs: every step's clock and events, and the
/// particles and contacts whenever an output that reads them is due.
fn drive(
    sim: &mut Simulation,
    diagnostics: &mut Diagnostics,
    mut series: TimeSeries,
    dir: &RunDir,
    options: &RunOptions,
    mut last_checkpoint: Option<PathBuf>,
    mut ranks: Option<&mut Rank>,
) -> Result<RunSummary, RunError> {
    let flag = interrupted();
    let _awake = riser_kernels::fork_join::Spinners::for_items(sim.particles().len());
    let end_step = end_step(sim, options);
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
        let stepped = match ranks.as_deref_mut() {
            Some(rank) => {
                let stepped = rank.step(flag.load(Ordering::Relaxed));
                rank.show_step(sim);
                stepped
            }
            None => sim.step(),
        };
        if let Err(error) = stepped {
            // The state is not written: the newest checkpoint on disk is the last good one.
            outputs.iter_mut().for_each(|o| o.abandon());
            let _ = at.series.flush();
            return Err(RunError::Sim { error, last_checkpoint: at.last_checkpoint.take() });
        }
        at.diagnostics.observe(sim.events());
        let due: Vec<bool> = outputs.iter().map(|o| o.due(sim, &at)).collect();
        if let Some(rank) = ranks.as_deref() {
            let gather = outputs.iter().zip(&due).any(|(o, &due)| due && o.reads_state());
            rank.comm().broadcast(vec![u64::from(gather)]);
            if gather {
                rank.gather(Some(sim));
            }
        }
        for (output, due) in outputs.iter_mut().zip(due) {
            if due {
                output.write(sim, &mut at)?;
            }
        }
        // With ranks, every rank stops at the step where any rank was interrupted.
        if ranks.as_deref().map_or(flag.load(Ordering::Relaxed), Rank::interrupted) {
            ending = Ending::Interrupted;
            break;
        }
    }
    if let Some(rank) = ranks.as_deref() {
        rank.gather(Some(sim));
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
        rebuilds: ranks.as_deref().map_or(sim.timers().rebuilds, |r| r.rebuilds),
        ledger_residual: sim.gas().map(|g| g.worst_residual),
        gas: sim.gas().map(|g| g.timers),
        checkpoint: last_checkpoint,
    })
}
