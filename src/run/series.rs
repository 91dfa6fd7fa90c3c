//! Run output: the time-series CSV.

use crate::analysis::diagnostics::Diagnostics;
use crate::run::state::SeriesState;
use crate::sim::Simulation;
use std::fs::{File, OpenOptions};
use std::io::{BufRead, BufReader, Seek, SeekFrom};
use std::path::Path;

/// Columns of `timeseries.csv`, each with its SI unit ("" for counts and ratios); the
/// header names them `name [unit]`. Energies in J, momenta in kg m/s (particles), the
/// gas's mean pressure gradient G in Pa/m (0 without gas), then the paper's
/// instantaneous diagnostics (physics.md §10): heterogeneity index D over 10 d bins
/// (empty when the box is not a whole number of bins), fraction of particles in
/// agglomerates A and their mean size a (bonds older than 59 µs), granular temperatures
/// T_i [m²/s²] about the domain-mean velocity v_i [m/s]; then the row's new
/// singlet–singlet and singlet–doublet collisions and the agglomerate size distribution
/// as space-separated `size:count` (e.g. `2:14 3:2 7:1`); then the gas-particle
/// momentum ledger's residual of the latest fluid step relative to the momentum scale
/// (`Ledger::residual`: round-off when the exchange balances; 0 without gas); then the
/// fraction of particles sub-stepped in the last multi-rate interval (empty when
/// `time.multirate` is off); last, the pressure-solve iterations of the latest fluid
/// step (PCG, both solves of the exact projection; 0 for the split projection's direct
/// FFT solve; empty without gas).
pub const TIME_SERIES_COLUMNS: [(&str, &str); 26] = [
    ("time", "s"),
    ("step", ""),
    ("ke_x", "J"),
    ("ke_y", "J"),
    ("ke_z", "J"),
    ("px", "kg m/s"),
    ("py", "kg m/s"),
    ("pz", "kg m/s"),
    ("contacts", ""),
    ("new_collisions", ""),
    ("mean_pressure_gradient", "Pa/m"),
    ("D", ""),
    ("A", ""),
    ("a", ""),
    ("T_x", "m2/s2"),
    ("T_y", "m2/s2"),
    ("T_z", "m2/s2"),
    ("v_x", "m/s"),
    ("v_y", "m/s"),
    ("v_z", "m/s"),
    ("new_singlet_singlet", ""),
    ("new_singlet_doublet", ""),
    ("agglomerate_sizes", ""),
    ("ledger_residual", ""),
    ("active_fraction", ""),
    ("pressure_iterations", ""),
];

/// A column's header: `name [unit]`, or the bare name when it has no unit.
#[must_use]
pub fn column_header(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_owned()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The column's name without its unit: what a reader looks columns up by, so files
/// written before the units were added read too.
#[must_use]
pub fn bare_name(header: &str) -> &str {
    header.split_once(" [").map_or(header, |(name, _)| name)
}

/// The header line of `timeseries.csv` (without its newline).
#[must_use]
pub fn time_series_header() -> String {
    TIME_SERIES_COLUMNS.iter().map(|(name, unit)| column_header(name, unit)).collect::<Vec<_>>().join(",")
}

/// A CSV writer with the csv crate's quoting (its own buffer: no `BufWriter` under it).
fn writer(file: File) -> csv::Writer<File> {
    csv::WriterBuilder::new().from_writer(file)
}

/// Writes one row per output interval.
pub struct TimeSeries {
    file: csv::Writer<File>,
    state: SeriesState,
}

impl TimeSeries {
    /// Creates `path` with its header.
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut file = writer(File::create(path)?);
        file.write_record(TIME_SERIES_COLUMNS.iter().map(|(name, unit)| column_header(name, unit)))?;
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
        Ok(Self { file: writer(file), state })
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
        let scientific = |x: f64| format!("{x:.9e}");
        self.file.write_record([
            scientific(sim.clock().time),
            sim.clock().step.to_string(),
            scientific(ke[0]),
            scientific(ke[1]),
            scientific(ke[2]),
            scientific(p[0]),
            scientific(p[1]),
            scientific(p[2]),
            sim.history().active_count().to_string(),
            (sim.history().collisions - last.collisions_at_last_row).to_string(),
            scientific(sim.gas().map_or(0.0, |g| g.state.mean_gradient)),
            heterogeneity,
            scientific(agglomerates.fraction_in_agglomerates),
            scientific(agglomerates.mean_size),
            scientific(moments.temperature[0]),
            scientific(moments.temperature[1]),
            scientific(moments.temperature[2]),
            scientific(moments.mean[0]),
            scientific(moments.mean[1]),
            scientific(moments.mean[2]),
            (tagged[0] - last.tagged_at_last_row[0]).to_string(),
            (tagged[1] - last.tagged_at_last_row[1]).to_string(),
            sizes.join(" "),
            format!("{:.3e}", sim.gas().map_or(0.0, |g| g.ledger.residual())),
            sim.active_fraction().map_or(String::new(), |f| format!("{f:.6e}")),
            sim.gas().and_then(|g| g.last_iterations()).map_or(String::new(), |n| n.to_string()),
        ])?;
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
