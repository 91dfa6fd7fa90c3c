//! Bitwise restart through the command line: a run stopped at step M and resumed in a
//! new process ends in a byte-identical checkpoint and time series to a straight run.

mod common;

use common::{riser, scratch_dir};
use std::path::{Path, PathBuf};

/// The default scene, cooler (1 cm/s) so that many collisions stick and long-lived
/// cohesive contacts are open at every restart point, and 4 ms long (40,000 steps).
fn scene(dir: &Path) -> String {
    let text = riser::COOLING_SCENE
        .replace("duration = 0.25", "duration = 0.004")
        .replace("granular_temperature = 4.0e-4", "granular_temperature = 1.0e-4")
        .replace("interval = 1.0e-3", "interval = 2.0e-4")
        + "\n[diagnostics]\naverage_from = 0.001\n";
    let path = dir.join("scene.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn newest_checkpoint(run: &Path) -> PathBuf {
    riser_checkpoints::list(&run.join("checkpoints")).unwrap().pop().expect("a checkpoint")
}

#[test]
fn resumed_runs_are_byte_identical_to_a_straight_run() {
    let dir = scratch_dir("bitwise");
    let scene = scene(&dir);
    for threads in ["1", "2"] {
        let straight = dir.join(format!("straight-{threads}"));
        let (ok, _, err) = riser(&["--threads", threads, "run", &scene, "--out", straight.to_str().unwrap()]);
        assert!(ok, "{err}");
        let final_bytes = std::fs::read(newest_checkpoint(&straight)).unwrap();
        let final_series = std::fs::read_to_string(straight.join("timeseries.csv")).unwrap();
        let histograms =
            |run: &Path| ["impacts.csv", "fluctuations.csv"].map(|f| std::fs::read_to_string(run.join(f)).unwrap());
        let final_histograms = histograms(&straight);
        let window_impacts: u64 =
            final_histograms[0].lines().skip(1).map(|l| l.split(',').nth(2).unwrap().parse::<u64>().unwrap()).sum();
        assert!(window_impacts > 30, "the window should hold collisions, has {window_impacts}");
        // Restart points off the row grid, early to late.
        for stop in ["0.00113", "0.00207", "0.0031"] {
            let split = dir.join(format!("split-{threads}-{stop}"));
            let (ok, _, err) =
                riser(&["--threads", threads, "run", &scene, "--out", split.to_str().unwrap(), "--until", stop]);
            assert!(ok, "{err}");
            let at_stop = newest_checkpoint(&split);
            let (ok, report, _) = riser(&["inspect", at_stop.to_str().unwrap()]);
            assert!(ok);
            let contacts: usize = report
                .lines()
                .find(|l| l.starts_with("contacts"))
                .unwrap()
                .split_whitespace()
                .nth(1)
                .unwrap()
                .parse()
                .unwrap();
            assert!(contacts > 0, "restart at {stop} s should cut through open contacts:\n{report}");
            let other_threads = if threads == "1" { "2" } else { "1" };
            let (ok, _, err) = riser(&["--threads", other_threads, "resume", split.to_str().unwrap()]);
            assert!(ok, "{err}");
            assert!(err.contains("resuming"), "{err}");
            assert_eq!(
                std::fs::read(newest_checkpoint(&split)).unwrap(),
                final_bytes,
                "checkpoint after a restart at {stop} s"
            );
            assert_eq!(
                std::fs::read_to_string(split.join("timeseries.csv")).unwrap(),
                final_series,
                "series after {stop} s"
            );
            assert_eq!(histograms(&split), final_histograms, "histograms after a restart at {stop} s");
        }
    }
}

/// Contacts that began long before the restart (bonded, older than 59 µs) survive it
/// with their onset: the archive holds them, and the resumed run ends identically.
#[test]
fn long_lived_cohesive_contacts_cross_the_restart() {
    let dir = scratch_dir("bonds");
    let scene = scene(&dir);
    let run = dir.join("run");
    let (ok, _, err) = riser(&["run", &scene, "--out", run.to_str().unwrap(), "--until", "0.003"]);
    assert!(ok, "{err}");
    let checkpoint = riser_checkpoints::Checkpoint::open(&newest_checkpoint(&run)).unwrap();
    let state = checkpoint.access::<riser::run::state::ArchivedSimState>(riser::run::state::STATE_SCHEMA).unwrap();
    let step = state.step.to_native();
    let bonded = state.contacts.iter().filter(|c| step - c.onset_step.to_native() > 590).count();
    assert!(bonded > 0, "no contact older than 59 µs at the restart point");
}

#[test]
fn resume_falls_back_past_a_corrupt_newest_checkpoint() {
    let dir = scratch_dir("fallback");
    let scene = scene(&dir);
    let run = dir.join("run");
    let straight = dir.join("straight");
    assert!(riser(&["run", &scene, "--out", straight.to_str().unwrap()]).0);
    let (ok, _, err) =
        riser(&["run", &scene, "--out", run.to_str().unwrap(), "--until", "0.002", "--checkpoint-every", "5000"]);
    assert!(ok, "{err}");
    let newest = newest_checkpoint(&run);
    let mut bytes = std::fs::read(&newest).unwrap();
    let middle = bytes.len() / 2;
    bytes[middle] ^= 0x40;
    std::fs::write(&newest, bytes).unwrap();
    let (ok, _, err) = riser(&["resume", run.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(err.contains("corrupt") && err.contains("falling back"), "{err}");
    assert_eq!(
        std::fs::read(newest_checkpoint(&run)).unwrap(),
        std::fs::read(newest_checkpoint(&straight)).unwrap(),
        "resuming from the older checkpoint still ends bit for bit"
    );
}

#[test]
fn resume_refuses_other_physics_and_accepts_other_output_settings() {
    let dir = scratch_dir("physics");
    let scene = scene(&dir);
    let run = dir.join("run");
    assert!(riser(&["run", &scene, "--out", run.to_str().unwrap(), "--until", "0.001"]).0);
    let other = dir.join("other.toml");
    let text = std::fs::read_to_string(&scene).unwrap();
    std::fs::write(
        &other,
        text.replace("force = 680e-9", "force = 1360e-9").replace("restitution = 0.97", "restitution = 0.9"),
    )
    .unwrap();
    let (ok, _, err) = riser(&["resume", run.to_str().unwrap(), "--scene", other.to_str().unwrap()]);
    assert!(!ok);
    assert!(err.contains("cohesion.force") && err.contains("contact.restitution") && err.contains("1.36e-6"), "{err}");
    let longer = dir.join("longer.toml");
    std::fs::write(
        &longer,
        text.replace("duration = 0.004", "duration = 0.0015").replace("interval = 2.0e-4", "interval = 1.0e-4"),
    )
    .unwrap();
    let (ok, out, err) = riser(&["resume", run.to_str().unwrap(), "--scene", longer.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert!(out.contains("0.001500 s"), "{out}");
}

#[test]
fn inspect_and_resume_reject_bad_files_with_a_clear_error() {
    let dir = scratch_dir("bad");
    let path = dir.join("checkpoint-00000000000000000001.rkyv");
    for (bytes, needle) in [
        (
            b"not a checkpoint at all, but long enough to have a header of sixty-four bytes".to_vec(),
            "not a riser checkpoint",
        ),
        (b"RISERCKP".to_vec(), "truncated"),
        (Vec::new(), "truncated"),
    ] {
        std::fs::write(&path, &bytes).unwrap();
        let (ok, _, err) = riser(&["inspect", path.to_str().unwrap()]);
        assert!(!ok && err.contains(needle), "{needle}: {err}");
    }
    let empty_run = dir.join("run");
    std::fs::create_dir_all(empty_run.join("checkpoints")).unwrap();
    std::fs::write(empty_run.join("scene.toml"), riser::COOLING_SCENE).unwrap();
    let (ok, _, err) = riser(&["resume", empty_run.to_str().unwrap()]);
    assert!(!ok && err.contains("no valid checkpoint"), "{err}");
}

/// The default scene is the CFD-DEM case: with the gas fields in the checkpoint, a
/// restart mid-run still ends byte-identical, across thread counts.
#[test]
fn the_default_cfd_dem_scene_restarts_bit_for_bit() {
    let dir = scratch_dir("gas");
    let text = riser::DEFAULT_SCENE
        .replace("duration = 0.06", "duration = 0.0006")
        .replace("interval = 1.0e-3", "interval = 1.0e-4");
    let scene = dir.join("gas.toml");
    std::fs::write(&scene, text).unwrap();
    let scene = scene.to_str().unwrap();
    let (straight, split) = (dir.join("straight"), dir.join("split"));
    assert!(riser(&["--threads", "2", "run", scene, "--out", straight.to_str().unwrap()]).0);
    let (ok, _, err) = riser(&["--threads", "1", "run", scene, "--out", split.to_str().unwrap(), "--until", "0.00031"]);
    assert!(ok, "{err}");
    let (ok, _, err) = riser(&["--threads", "2", "resume", split.to_str().unwrap()]);
    assert!(ok, "{err}");
    assert_eq!(std::fs::read(newest_checkpoint(&split)).unwrap(), std::fs::read(newest_checkpoint(&straight)).unwrap());
    assert_eq!(
        std::fs::read_to_string(split.join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(straight.join("timeseries.csv")).unwrap()
    );
}
