//! Run output: the time-series CSV.

use crate::analysis::diagnostics::Diagnostics;
use crate::run::state::SeriesState;
use crate::sim::Simulation;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, BufWriter, Seek, SeekFrom, Write};
use std::path::Path;

/// Columns of `timeseries.csv`; energies in J, momenta in kg m/s (particles), the
/// gas's mean pressure gradient G in Pa/m (0 without gas), then the paper's
/// instantaneous diagnostics (physics.md §10): heterogeneity index D over 10 d bins
/// (empty when the box is not a whole number of bins), fraction of particles in
/// agglomerates A and their mean size a (bonds older than 59 µs), granular temperatures
/// T_i [m²/s²] about the domain-mean velocity v_i [m/s]; then the row's new
/// singlet–singlet and singlet–doublet collisions and the agglomerate size distribution
/// as space-separated `size:count` (e.g. `2:14 3:2 7:1`); then the gas-particle
/// momentum ledger's residual of the latest fluid step relative to the momentum scale
/// (`Ledger::residual`: round-off when the exchange balances; 0 without gas); last, the
/// fraction of particles sub-stepped in the last multi-rate interval (empty when
/// `time.multirate` is off); last, the pressure-solve iterations of the latest fluid
/// step (PCG, both solves of the exact projection; 0 for the split projection's direct
/// FFT solve; empty without gas).
pub const TIME_SERIES_HEADER: &str =
    "time,step,ke_x,ke_y,ke_z,px,py,pz,contacts,new_collisions,mean_pressure_gradient,\
D,A,a,T_x,T_y,T_z,v_x,v_y,v_z,new_singlet_singlet,new_singlet_doublet,agglomerate_sizes,ledger_residual,active_fraction,pressure_iterations";

/// Writes one row per output interval.
pub struct TimeSeries {
    file: BufWriter<File>,
    state: SeriesState,
}

impl TimeSeries {
    /// Creates `path` with its header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut file = BufWriter::new(File::create(path)?);
        writeln!(file, "{TIME_SERIES_HEADER}")?;
        Ok(Self { file, state: SeriesState::default() })
    }

    /// Reopens `path` for a resumed run: keeps the header and the first `state.rows`
    /// rows (those up to the checkpoint) and drops any written after it, so the series
    /// continues without duplicated or missing rows.
    pub fn resume(path: &Path, state: SeriesState) -> std::io::Result<Self> {
        let mut keep = 0u64;
        {
            let mut reader = BufReader::new(File::open(path)?);
            let mut line = String::new();
            for _ in 0..=state.rows {
                line.clear();
                let n = reader.read_line(&mut line)?;
                if n == 0 || !line.ends_with('\n') {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidData,
                        format!("holds fewer rows than the checkpoint's {} (was it edited?)", state.rows),
                    ));
                }
                keep += n as u64;
            }
        }
        let mut file = OpenOptions::new().write(true).open(path)?;
        file.set_len(keep)?;
        file.seek(SeekFrom::End(0))?;
        Ok(Self { file: BufWriter::new(file), state })
    }

    /// Rows written so far and the collision count at the last one.
    #[must_use]
    pub fn state(&self) -> SeriesState {
        self.state
    }

    /// Samples the diagnostics of the current state and appends its row.
    pub fn write_row(&mut self, sim: &Simulation, diagnostics: &mut Diagnostics) -> std::io::Result<()> {
        let ke = sim.kinetic_energy();
        let p = sim.momentum();
        let sample = diagnostics.sample(&sim.view());
        let heterogeneity = sample.heterogeneity.map_or(String::new(), |d| format!("{d:.9e}"));
        let (agglomerates, moments) = (&sample.agglomerates, &sample.moments);
        let sizes: Vec<String> = agglomerates.sizes.iter().map(|(size, count)| format!("{size}:{count}")).collect();
        let totals = &diagnostics.state.totals;
        let tagged = [totals.singlet_singlet.count(), totals.singlet_doublet.count()];
        let last = self.state;
        writeln!(
            self.file,
            "{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{},{:.9e},{},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{:.9e},{},{},{},{:.3e},{},{}",
            sim.clock().time,
            sim.clock().step,
            ke[0],
            ke[1],
            ke[2],
            p[0],
            p[1],
            p[2],
            sim.history().active_count(),
            sim.history().collisions - last.collisions_at_last_row,
            sim.gas().map_or(0.0, |g| g.state.mean_gradient),
            heterogeneity,
            agglomerates.fraction_in_agglomerates,
            agglomerates.mean_size,
            moments.temperature[0],
            moments.temperature[1],
            moments.temperature[2],
            moments.mean[0],
            moments.mean[1],
            moments.mean[2],
            tagged[0] - last.tagged_at_last_row[0],
            tagged[1] - last.tagged_at_last_row[1],
            sizes.join(" "),
            sim.gas().map_or(0.0, |g| g.ledger.residual()),
            sim.active_fraction().map_or(String::new(), |f| format!("{f:.6e}")),
            sim.gas().and_then(|g| g.last_iterations()).map_or(String::new(), |n| n.to_string()),
        )?;
        self.state = SeriesState {
            rows: last.rows + 1,
            collisions_at_last_row: sim.history().collisions,
            tagged_at_last_row: tagged,
        };
        Ok(())
    }

    /// Flushes buffered rows to the operating system.
    pub fn flush(&mut self) -> std::io::Result<()> {
        self.file.flush()
    }

    /// Flushes and syncs to disk, so a checkpoint written next never refers to rows
    /// that a crash could lose.
    pub fn sync(&mut self) -> std::io::Result<()> {
        self.file.flush()?;
        self.file.get_ref().sync_data()
    }
}
