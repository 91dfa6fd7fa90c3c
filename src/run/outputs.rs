//! What a run writes, each on its own schedule. An [`Output`] says whether it is due
//! after a step, writes when it is, and finishes when the run ends; the drive loop is a
//! loop over them (`run::drive`). Outputs read the simulation as it stands and write
//! into the [`Products`] of the run: its diagnostics, the time-series file, the run
//! directory and the newest checkpoint.
//!
//! Their order is the order of the old loop, and it matters twice: a checkpoint comes
//! after the row of its step (it syncs the series first, so it never refers to rows a
//! crash could lose), and the progress bar last.

use super::series::TimeSeries;
use super::state::SimState;
use super::{export, vtk};
use super::{RunDir, RunError, STATE_SCHEMA};
use crate::analysis::diagnostics::Diagnostics;
use crate::scene::CheckpointPolicy;
use crate::sim::Simulation;
use indicatif::{ProgressBar, ProgressStyle};
use riser_checkpoints::Meta;
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// What the outputs of a run write into (the simulation is handed to them beside it).
pub struct Products<'a> {
    pub diagnostics: &'a mut Diagnostics,
    pub series: &'a mut TimeSeries,
    pub dir: &'a RunDir,
    /// The newest checkpoint written (or resumed from): the run's last good state.
    pub last_checkpoint: &'a mut Option<PathBuf>,
    pub notify: fn(&str),
}

/// One output of a run.
pub trait Output {
    /// Whether the output writes after the step that brought `sim` where it stands.
    fn due(&self, sim: &Simulation, at: &Products) -> bool;
    /// Writes the output of the step.
    fn write(&mut self, sim: &Simulation, at: &mut Products) -> Result<(), RunError>;
    /// The run has ended (finished or interrupted); write what its end needs.
    fn finish(&mut self, _sim: &Simulation, _at: &mut Products) -> Result<(), RunError> {
        Ok(())
    }
    /// The run has failed: let go without writing.
    fn abandon(&mut self) {}
    /// Whether writing reads the particles and contacts (a distributed run gathers
    /// them onto rank 0 first), not only the clock.
    fn reads_state(&self) -> bool {
        true
    }
}

fn io(path: PathBuf) -> impl FnOnce(std::io::Error) -> RunError {
    move |error| RunError::Io { path, error }
}

/// Steps between two outputs of `interval` seconds at DEM step `dt` (at least 1).
fn every(interval: f64, dt: f64) -> u64 {
    ((interval / dt).round() as u64).max(1)
}

/// A time-series row on the grid of `output.interval` (multiples of it from t = 0).
/// The schedule starts from where the simulation stands: the first row is at the
/// first mark after the current step, so a resume with another interval neither
/// repeats nor skips a stretch, and one with the same interval continues the grid.
pub struct SeriesRows {
    every: u64,
    next: u64,
}

impl SeriesRows {
    /// The rows after the step `sim` stands at (its own row is written by then).
    #[must_use]
    pub fn new(sim: &Simulation) -> Self {
        let every = every(sim.scene().output_interval, sim.scene().dt);
        Self { every, next: next_mark(sim.clock().step, every) }
    }
}

/// The first multiple of `every` after `step`.
fn next_mark(step: u64, every: u64) -> u64 {
    (step / every).saturating_add(1).saturating_mul(every)
}

impl Output for SeriesRows {
    // With gas a step advances a whole fluid step, so the row falls on the first
    // fluid-step end at or after its mark.
    fn due(&self, sim: &Simulation, _at: &Products) -> bool {
        sim.clock().step >= self.next
    }

    fn write(&mut self, sim: &Simulation, at: &mut Products) -> Result<(), RunError> {
        self.next = next_mark(sim.clock().step, self.every);
        at.series.write_row(sim, at.diagnostics).map_err(io(at.dir.series_file()))
    }

    fn finish(&mut self, _sim: &Simulation, at: &mut Products) -> Result<(), RunError> {
        at.series.flush().map_err(io(at.dir.series_file()))
    }
}

/// VTK snapshots on the grid of `output.snapshot_interval`, like the rows.
pub struct Snapshots {
    every: u64,
    next: u64,
}

impl Snapshots {
    /// The scene's snapshots from where `sim` stands; `None` without an interval.
    #[must_use]
    pub fn new(sim: &Simulation) -> Option<Self> {
        let every = every(sim.scene().snapshot_interval?, sim.scene().dt);
        Some(Self { every, next: next_mark(sim.clock().step, every) })
    }

    /// Writes `snapshots/particles-<step>.vtu` (and `gas-<step>.vti` with gas):
    /// positions, velocities, ids, radii and agglomerate labels; gas fraction, velocity
    /// and superficial velocity per cell; and lists each in its collection
    /// (`particles.pvd`, `gas.pvd`) with its simulated time. Entries at or after this
    /// time (from a stretch a resume went back over) give way to the new file.
    pub fn write_now(sim: &Simulation, dir: &RunDir) -> Result<(), RunError> {
        let folder = dir.snapshot_dir();
        std::fs::create_dir_all(&folder).map_err(io(folder.clone()))?;
        let (step, time) = (sim.clock().step, sim.clock().time);
        let name = RunDir::snapshot_name("particles", step, "vtu");
        let path = folder.join(&name);
        export::particles_vtu(sim, &path).map_err(io(path))?;
        list(dir, "particles", name, time)?;
        let name = RunDir::snapshot_name("gas", step, "vti");
        let path = folder.join(&name);
        if export::gas_vti(sim, &path).map_err(io(path))? {
            list(dir, "gas", name, time)?;
        }
        Ok(())
    }
}

/// Adds `file` at `time` to the collection of `what`, after the entries before `time`.
fn list(dir: &RunDir, what: &str, file: String, time: f64) -> Result<(), RunError> {
    let path = dir.collection_file(what);
    let mut entries = vtk::read_collection(&path).map_err(io(path.clone()))?;
    entries.retain(|e| e.time < time);
    entries.push(vtk::Entry { time, file });
    vtk::write_collection(&path, &entries).map_err(io(path))
}

impl Output for Snapshots {
    fn due(&self, sim: &Simulation, _at: &Products) -> bool {
        sim.clock().step >= self.next
    }

    fn write(&mut self, sim: &Simulation, at: &mut Products) -> Result<(), RunError> {
        Self::write_now(sim, at.dir)?;
        self.next = next_mark(sim.clock().step, self.every);
        Ok(())
    }
}

/// Checkpoints every N steps and every T seconds of wall time (as the policy says), and
/// at the end: finished, or stopped by SIGINT/SIGTERM.
pub struct Checkpoints {
    policy: CheckpointPolicy,
    last_step: u64,
    last_wall: Instant,
}

impl Checkpoints {
    #[must_use]
    pub fn new(policy: CheckpointPolicy, sim: &Simulation) -> Self {
        Self { policy, last_step: sim.clock().step, last_wall: Instant::now() }
    }

    /// Writes the state as a checkpoint, after making the time series and histograms
    /// durable, and rotates old ones.
    fn write_now(&mut self, sim: &Simulation, at: &mut Products) -> Result<(), RunError> {
        let dir = at.dir;
        at.series.sync().map_err(io(dir.series_file()))?;
        for (path, text) in [
            (dir.impacts_file(), at.diagnostics.impacts_csv()),
            (dir.fluctuations_file(), at.diagnostics.fluctuations_csv()),
        ] {
            riser_checkpoints::write_atomically(&path, |w| std::io::Write::write_all(w, text.as_bytes()))?;
        }
        let state = SimState::capture(sim, at.series.state(), &at.diagnostics.state);
        let bytes = state.to_bytes().map_err(|e| RunError::Scene(format!("cannot serialise the state: {e}")))?;
        let clock = sim.clock();
        let meta = Meta {
            schema_version: STATE_SCHEMA,
            scene_hash: sim.scene().physics_hash(),
            step: clock.step,
            time: clock.time,
        };
        let path = dir.checkpoint_file(clock.step);
        riser_checkpoints::write(&path, &meta, &bytes).map_err(RunError::Checkpoint)?;
        riser_checkpoints::rotate(&dir.checkpoint_dir(), self.policy.keep).map_err(RunError::Checkpoint)?;
        *at.last_checkpoint = Some(path);
        self.last_step = clock.step;
        self.last_wall = Instant::now();
        Ok(())
    }
}

impl Output for Checkpoints {
    fn due(&self, sim: &Simulation, _at: &Products) -> bool {
        let by_steps = self.policy.every_steps.is_some_and(|k| sim.clock().step >= self.last_step + k);
        let by_wall = self.policy.every_seconds.is_some_and(|t| self.last_wall.elapsed().as_secs_f64() >= t);
        by_steps || by_wall
    }

    fn write(&mut self, sim: &Simulation, at: &mut Products) -> Result<(), RunError> {
        self.write_now(sim, at)
    }

    // The step of the last checkpoint is known; no need to reopen the file.
    fn finish(&mut self, sim: &Simulation, at: &mut Products) -> Result<(), RunError> {
        if at.last_checkpoint.is_none() || self.last_step != sim.clock().step {
            self.write_now(sim, at)?;
        }
        Ok(())
    }
}

/// The progress bar on a terminal: simulated time, rate, ETA.
pub struct Progress {
    bar: ProgressBar,
    shown: bool,
    first_step: u64,
    end_step: u64,
    start: Instant,
    last_draw: Instant,
}

impl Progress {
    /// A bar from where `sim` stands to `end_step`; hidden unless `shown`.
    #[must_use]
    pub fn new(sim: &Simulation, end_step: u64, shown: bool) -> Self {
        let first_step = sim.clock().step;
        let bar = if shown { ProgressBar::new(end_step.saturating_sub(first_step)) } else { ProgressBar::hidden() };
        bar.set_style(
            ProgressStyle::with_template("{bar:30} t = {msg} | ETA {eta}")
                .expect("the progress template is valid")
                .progress_chars("=> "),
        );
        let now = Instant::now();
        Self { bar, shown, first_step, end_step, start: now, last_draw: now }
    }
}

impl Output for Progress {
    fn reads_state(&self) -> bool {
        false
    }
    fn due(&self, _sim: &Simulation, _at: &Products) -> bool {
        self.shown && self.last_draw.elapsed() > Duration::from_millis(200)
    }

    fn write(&mut self, sim: &Simulation, _at: &mut Products) -> Result<(), RunError> {
        self.last_draw = Instant::now();
        let (clock, dt) = (sim.clock(), sim.scene().dt);
        let done = clock.step - self.first_step;
        let rate = done as f64 / self.start.elapsed().as_secs_f64();
        self.bar.set_message(format!(
            "{:.4} s of {:.4} s | {:.3e} particle-steps/s",
            clock.time,
            self.end_step as f64 * dt,
            rate * sim.particles().len() as f64
        ));
        self.bar.set_position(done);
        Ok(())
    }

    fn finish(&mut self, _sim: &Simulation, _at: &mut Products) -> Result<(), RunError> {
        self.bar.finish_and_clear();
        Ok(())
    }

    fn abandon(&mut self) {
        self.bar.finish_and_clear();
    }
}

/// Says once per run when gas cells were floored at random close packing.
#[derive(Default)]
pub struct PackingNotice {
    told: bool,
}

impl Output for PackingNotice {
    fn due(&self, sim: &Simulation, _at: &Products) -> bool {
        !self.told && sim.gas().is_some_and(|g| g.packing.floored_cells > 0)
    }

    fn write(&mut self, sim: &Simulation, at: &mut Products) -> Result<(), RunError> {
        self.told = true;
        let packing = sim.gas().expect("due only with gas").packing;
        (at.notify)(&format!(
            "t = {:.6} s: {} gas cell(s) hold more particle volume than random close packing (densest: cell \
             ({}, {}, {}) at gas fraction {:.3}); their gas fraction is floored at {} (said once per run)",
            sim.clock().time,
            packing.floored_cells,
            packing.densest_cell[0],
            packing.densest_cell[1],
            packing.densest_cell[2],
            packing.densest_gas_fraction,
            riser_kernels::coupling::MIN_GAS_FRACTION
        ));
        Ok(())
    }
}
