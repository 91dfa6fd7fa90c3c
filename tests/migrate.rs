//! A run started by an older riser continues under this one: a committed run directory
//! whose checkpoint has the state layout of schema 3 (written by riser at commit
//! 4293cc5, before the fluctuation histogram split its tails), resumed here, writes the same time-series rows and histograms, byte for
//! byte, as the same scene run from its start by this riser.

mod common;

use common::{riser, scratch_dir};
use std::path::{Path, PathBuf};

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), target).unwrap();
        }
    }
}

/// The time series without its header (whose column names gained units since) and
/// without the momentum ledger's residual: that column is round-off (1e-16) whose bits
/// follow the order the ledger sums the gas momentum in, which changed since (summed in
/// the projection's pass); the state it measures is what must continue bit for bit.
fn rows(run: &Path) -> String {
    let text = std::fs::read_to_string(run.join("timeseries.csv")).unwrap();
    let (header, rows) = text.split_once('\n').unwrap();
    let ledger = header.split(',').position(|name| name == "ledger_residual").expect("a ledger column");
    rows.lines()
        .map(|row| {
            row.split(',').enumerate().filter(|&(i, _)| i != ledger).map(|(_, v)| v).collect::<Vec<_>>().join(",")
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The committed run directory `tests/fixtures/NAME` copied into `dir/old`, and its
/// checkpoint at `step`, checked to be of state schema `schema`.
fn fixture_run(dir: &Path, name: &str, step: u64, schema: u32) -> (PathBuf, PathBuf) {
    let old = dir.join("old");
    copy_dir(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures").join(name), &old);
    let checkpoint = old.join(format!("checkpoints/checkpoint-{step:020}.rkyv"));
    assert_eq!(riser_checkpoints::Checkpoint::open(&checkpoint).unwrap().meta().schema_version, schema);
    (old, checkpoint)
}

#[test]
fn a_schema_3_run_resumes_to_the_bytes_of_a_fresh_one() {
    let dir = scratch_dir("migrate");
    let (old, checkpoint) = fixture_run(&dir, "schema3_run", 20_000, 3);

    let (ok, stdout, stderr) = riser(&["inspect", checkpoint.to_str().unwrap()]);
    assert!(ok && stdout.contains("step                 20000"), "{stdout}\n{stderr}");
    let (ok, _, stderr) = riser(&["resume", old.to_str().unwrap()]);
    assert!(ok, "{stderr}");

    let fresh = dir.join("fresh");
    let (ok, _, stderr) =
        riser(&["run", old.join("scene.original.toml").to_str().unwrap(), "--out", fresh.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert_eq!(rows(&old), rows(&fresh), "the resumed rows differ from a fresh run's");
    for file in ["impacts.csv", "fluctuations.csv"] {
        assert_eq!(std::fs::read(old.join(file)).unwrap(), std::fs::read(fresh.join(file)).unwrap(), "{file}");
    }
    assert!(rows(&fresh).lines().count() > 2, "the run should write rows after the checkpoint");
}

/// A frictional run of schema 5 (riser 9cf63dc kept each contact's tangential
/// displacement as the pair list's i's, a side its file does not record): it resumes here
/// with its open contacts unstrained, their onset and the grains' spins as saved, and runs
/// to its end.
#[test]
fn a_schema_5_frictional_run_resumes_with_its_contacts_unstrained() {
    let dir = scratch_dir("migrate-5");
    let (old, checkpoint) = fixture_run(&dir, "schema5_friction_run", 30_000, 5);
    let (_, sim) = riser::run::restore(&checkpoint, None, |_| {}).unwrap();
    let history = sim.history_as_it_stands();
    assert_eq!(history.active_count(), 9, "the saved contacts are open");
    for (&pair, _) in history.iter() {
        assert_eq!(history.strain(pair).shear, [0.0; 3], "{pair:?} restarts unstrained");
    }
    let p = sim.particles();
    assert!(p.wx.iter().chain(&p.wy).chain(&p.wz).any(|&w| w != 0.0), "the spins are kept");
    let (ok, _, stderr) = riser(&["resume", old.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    let (ok, report, _) = riser(&["inspect", old.to_str().unwrap()]);
    assert!(ok && report.contains("time                 6.000000000e-3 s"), "{report}");
}
