//! Run output: the time-series CSV.

use crate::sim::Simulation;
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

/// Columns of `timeseries.csv`; energies in J, momenta in kg m/s.
pub const TIME_SERIES_HEADER: &str = "time,step,ke_x,ke_y,ke_z,px,py,pz,contacts,new_collisions";

/// Writes one row per output interval.
pub struct TimeSeries {
    file: BufWriter<File>,
    collisions_at_last_row: u64,
}

impl TimeSeries {
    /// Creates `path` with its header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut file = BufWriter::new(File::create(path)?);
        writeln!(file, "{TIME_SERIES_HEADER}")?;
        Ok(Self { file, collisions_at_last_row: 0 })
    }

    /// Appends the current state's row.
    pub fn write_row(&mut self, sim: &Simulation) -> std::io::Result<()> {
        let ke = sim.kinetic_energy();
        let p = sim.momentum();
        let new = sim.history.collisions - self.collisions_at_last_row;
        self.collisions_at_last_row = sim.history.collisions;
        writeln!(
            self.file,
            "{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{}",
            sim.clock.time,
            sim.clock.step,
            ke[0],
            ke[1],
            ke[2],
            p[0],
            p[1],
            p[2],
            sim.history.active_count(),
            new
        )
    }

    /// Flushes buffered rows to disk.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }
}
