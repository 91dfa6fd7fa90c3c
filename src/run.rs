//! `riser run`: a scene from start to its duration, with a time series and progress.

use crate::output::TimeSeries;
use crate::sim::Simulation;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::path::Path;
use std::time::{Duration, Instant};

/// What a finished run reports.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunSummary {
    pub steps: u64,
    pub simulated: f64,
    pub wall: Duration,
    pub particle_steps_per_second: f64,
    pub kinetic_energy: [f64; 3],
    pub momentum: [f64; 3],
    pub collisions: u64,
    pub contacts: usize,
    pub rebuilds: u64,
}

/// An error of a run: the simulation stopped, or output could not be written.
#[derive(Debug)]
pub enum RunError {
    Sim(crate::sim::SimError),
    Io(std::io::Error),
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Sim(e) => write!(f, "{e}"),
            Self::Io(e) => write!(f, "cannot write output: {e}"),
        }
    }
}

impl std::error::Error for RunError {}

impl From<std::io::Error> for RunError {
    fn from(e: std::io::Error) -> Self {
        Self::Io(e)
    }
}

/// Runs `sim` to its scene's duration, writing `out/timeseries.csv`. Shows a progress
/// bar on stderr when `progress` is set and stderr is a terminal.
pub fn run(sim: &mut Simulation, out: &Path, progress: bool) -> Result<RunSummary, RunError> {
    std::fs::create_dir_all(out)?;
    let mut series = TimeSeries::create(&out.join("timeseries.csv"))?;
    let dt = sim.scene.dt;
    let total_steps = (sim.scene.duration / dt).round() as u64;
    let row_every = ((sim.scene.output_interval / dt).round() as u64).max(1);
    let n = sim.particles.len() as f64;
    let bar = if progress { ProgressBar::new(total_steps) } else { ProgressBar::hidden() };
    if !progress {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar.set_style(
        ProgressStyle::with_template("{bar:30} t = {msg} | {per_sec} | ETA {eta}")
            .expect("the progress template is valid")
            .progress_chars("=> "),
    );
    series.write_row(sim)?;
    let start = Instant::now();
    let mut last_draw = start;
    let first_step = sim.clock.step;
    while sim.clock.step - first_step < total_steps {
        sim.step().map_err(RunError::Sim)?;
        let done = sim.clock.step - first_step;
        if done % row_every == 0 || done == total_steps {
            series.write_row(sim)?;
        }
        if progress && last_draw.elapsed() > Duration::from_millis(200) {
            last_draw = Instant::now();
            let rate = done as f64 / start.elapsed().as_secs_f64();
            bar.set_message(format!(
                "{:.4} s of {:.4} s | {:.3e} particle-steps/s",
                sim.clock.time,
                sim.scene.duration,
                rate * n
            ));
            bar.set_position(done);
        }
    }
    series.flush()?;
    bar.finish_and_clear();
    let wall = start.elapsed();
    Ok(RunSummary {
        steps: total_steps,
        simulated: sim.clock.time,
        wall,
        particle_steps_per_second: total_steps as f64 * n / wall.as_secs_f64().max(1e-9),
        kinetic_energy: sim.kinetic_energy(),
        momentum: sim.momentum(),
        collisions: sim.history.collisions,
        contacts: sim.history.active_count(),
        rebuilds: sim.timers.rebuilds,
    })
}
