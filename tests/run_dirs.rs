//! Run directories protect themselves (issue 13, items 1-4, 8, 9 and 12): a run never writes
//! into another run's directory, two writers never share one, resuming continues the row
//! schedule from the resumed step, and a checkpoint whose checksums hold but whose content
//! means nothing is refused.

mod common;

use common::{riser, scratch_dir};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// The cooling scene shortened to `duration` seconds, named `name`, written to `dir/file`.
fn scene_file(dir: &Path, file: &str, name: &str, duration: &str) -> PathBuf {
    let text = riser::COOLING_SCENE
        .replace("duration = 0.25", &format!("duration = {duration}"))
        .replace("name = \"cooling_w30\"", &format!("name = \"{name}\""));
    assert!(text.contains(&format!("name = \"{name}\"")), "the cooling scene's name line moved");
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    path
}

fn checkpoints(run: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> =
        std::fs::read_dir(run.join("checkpoints")).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    files
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// Item 1: a second `run` into a directory that holds a run is refused and loses nothing;
/// `--overwrite` clears it first.
#[test]
fn a_second_run_into_a_run_directory_is_refused_unless_overwrite() {
    let dir = scratch_dir("second-run");
    let scene = scene_file(&dir, "a.toml", "a", "0.002");
    let out = dir.join("run");
    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out)]);
    assert!(ok, "{stderr}");
    let series = std::fs::read(out.join("timeseries.csv")).unwrap();
    let before = checkpoints(&out);

    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out)]);
    assert!(!ok, "a second run into a run directory must be refused");
    assert!(stderr.contains("riser resume") && stderr.contains("--overwrite"), "{stderr}");
    assert_eq!(std::fs::read(out.join("timeseries.csv")).unwrap(), series, "the time series was touched");
    assert_eq!(checkpoints(&out), before, "the checkpoints were touched");

    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out), "--overwrite"]);
    assert!(ok, "{stderr}");
    let (ok, _, stderr) = riser(&["resume", s(&out), "--until", "0.003"]);
    assert!(ok, "resume after --overwrite: {stderr}");
}

/// Item 2: two scenes with the same name do not share `runs/<name>`: the second is
/// refused, and the message names both scenes.
#[test]
fn two_scenes_with_one_name_do_not_share_a_directory() {
    let dir = scratch_dir("same-name");
    let first = scene_file(&dir, "first.toml", "twin", "0.001");
    let text = std::fs::read_to_string(&first).unwrap().replace("restitution = 0.97", "restitution = 0.9");
    let second = dir.join("second.toml");
    std::fs::write(&second, text).unwrap();
    let (ok, _, stderr) = Command::new(env!("CARGO_BIN_EXE_riser"))
        .current_dir(&dir)
        .args(["run", "first.toml"])
        .output()
        .map(|o| (o.status.success(), (), String::from_utf8_lossy(&o.stderr).into_owned()))
        .unwrap();
    assert!(ok, "{stderr}");
    let out =
        Command::new(env!("CARGO_BIN_EXE_riser")).current_dir(&dir).args(["run", "second.toml"]).output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "the second scene took over the first's directory");
    assert!(stderr.contains("another scene") && stderr.contains("restitution"), "{stderr}");
    let (ok, _, stderr) = riser(&["resume", s(&dir.join("runs/twin")), "--until", "0.002"]);
    assert!(ok, "the first run must still resume: {stderr}");
}

/// Item 3: a live run holds its directory; a second writer is refused with the holder's
/// pid, and the lock goes with the process.
#[test]
fn a_live_run_locks_its_directory() {
    let dir = scratch_dir("lock");
    let scene = scene_file(&dir, "long.toml", "long", "10.0");
    let out = dir.join("run");
    // Killed when the test ends, pass or fail, so a failure never leaves a run behind.
    struct KillOnDrop(std::process::Child);
    impl Drop for KillOnDrop {
        fn drop(&mut self) {
            let _ = self.0.kill();
            let _ = self.0.wait();
        }
    }
    let child = KillOnDrop(
        Command::new(env!("CARGO_BIN_EXE_riser"))
            .args(["--threads", "1", "run", s(&scene), "--out", s(&out)])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap(),
    );
    let start = Instant::now();
    while !out.join("timeseries.csv").exists() {
        assert!(start.elapsed() < Duration::from_secs(60), "the run never started");
        std::thread::sleep(Duration::from_millis(20));
    }
    let pid = child.0.id().to_string();
    let (ok, _, stderr) = riser(&["resume", s(&out), "--until", "0.001"]);
    assert!(!ok, "resume on a live run must be refused");
    assert!(stderr.contains(&pid), "the refusal should name the holder's pid {pid}: {stderr}");
    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out), "--overwrite"]);
    assert!(!ok && stderr.contains(&pid), "--overwrite must not clear a live run: {stderr}");
    drop(child);
    // Killed without a final checkpoint: the directory holds a run that cannot be resumed
    // (no checkpoint yet) or can; either way the lock is gone.
    let (_, _, stderr) = riser(&["resume", s(&out), "--until", "0.001"]);
    assert!(!stderr.contains(&pid), "the lock outlived its process: {stderr}");
}

fn row_times(run: &Path) -> Vec<f64> {
    let csv = std::fs::read_to_string(run.join("timeseries.csv")).unwrap();
    csv.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect()
}

/// Item 4: a resume with another output interval continues the rows from the resumed
/// step on the new interval, never repeating or skipping a stretch.
#[test]
fn resume_with_another_output_interval_restarts_the_row_schedule() {
    for (new_interval, expected_after) in
        [("2.0e-3", vec![0.004, 0.006]), ("5.0e-4", vec![0.0025, 0.003, 0.0035, 0.004, 0.0045, 0.005, 0.0055, 0.006])]
    {
        let dir = scratch_dir(&format!("interval-{new_interval}"));
        let scene = scene_file(&dir, "a.toml", "a", "0.002");
        let out = dir.join("run");
        let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out)]);
        assert!(ok, "{stderr}");
        let text = std::fs::read_to_string(&scene)
            .unwrap()
            .replace("interval = 1.0e-3", &format!("interval = {new_interval}"))
            .replace("duration = 0.002", "duration = 0.006");
        let changed = dir.join("b.toml");
        std::fs::write(&changed, text).unwrap();
        let (ok, _, stderr) = riser(&["resume", s(&out), "--scene", s(&changed)]);
        assert!(ok, "{stderr}");
        let times = row_times(&out);
        let mut expected = vec![0.0, 0.001, 0.002];
        expected.extend(expected_after);
        assert_eq!(times.len(), expected.len(), "interval {new_interval}: rows at {times:?}");
        for (t, e) in times.iter().zip(&expected) {
            assert!((t - e).abs() < 1e-9, "interval {new_interval}: rows at {times:?}, expected {expected:?}");
        }
    }
}

/// Item 9: `inspect` survives a closed pipe, skips what is not a regular file, and says
/// when the newest checkpoint is corrupt.
#[test]
fn inspect_survives_pipes_fifos_and_corrupt_newest_checkpoints() {
    let dir = scratch_dir("inspect");
    let scene = scene_file(&dir, "a.toml", "a", "0.002");
    let out = dir.join("run");
    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out), "--checkpoint-every", "10000", "--keep", "3"]);
    assert!(ok, "{stderr}");

    // A reader that closes the pipe at once.
    let mut child = Command::new(env!("CARGO_BIN_EXE_riser"))
        .args(["inspect", s(&out)])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let status = child.wait().unwrap();
    assert_ne!(status.code(), Some(101), "inspect panicked on a closed pipe");

    // A FIFO named like the newest checkpoint must not hang inspect or resume. (Its step
    // must fit a u64, or the name is not a checkpoint's and the FIFO is never opened.)
    let fifo = out.join("checkpoints/checkpoint-09999999999999999999.rkyv");
    assert!(Command::new("mkfifo").arg(&fifo).status().unwrap().success());
    for args in [vec!["inspect", s(&out)], vec!["resume", s(&out), "--until", "0.0025"]] {
        let mut child = Command::new(env!("CARGO_BIN_EXE_riser"))
            .args(&args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let start = Instant::now();
        loop {
            if let Some(status) = child.try_wait().unwrap() {
                assert_ne!(status.code(), Some(101), "{args:?} panicked");
                break;
            }
            if start.elapsed() > Duration::from_secs(30) {
                child.kill().unwrap();
                panic!("{args:?} hangs on a FIFO named like a checkpoint");
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    std::fs::remove_file(&fifo).unwrap();

    // A corrupt newest checkpoint: inspect shows an older one and says so.
    let newest = checkpoints(&out).pop().unwrap();
    let mut bytes = std::fs::read(&newest).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x55;
    std::fs::write(&newest, bytes).unwrap();
    let (ok, stdout, stderr) = riser(&["inspect", s(&out)]);
    let name = newest.file_name().unwrap().to_str().unwrap();
    assert!(ok, "{stderr}");
    assert!(format!("{stdout}{stderr}").contains(name), "inspect did not say {name} is corrupt:\n{stdout}\n{stderr}");
}

/// Item 9: a file riser cannot write is named in the error.
#[test]
fn a_failed_output_write_names_the_file() {
    let dir = scratch_dir("enospc");
    let scene = scene_file(&dir, "a.toml", "a", "0.002");
    let out = dir.join("run");
    std::fs::create_dir_all(out.join("impacts.csv")).unwrap();
    std::fs::write(out.join("impacts.csv").join("x"), "in the way").unwrap();
    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out)]);
    assert!(!ok);
    assert!(stderr.contains("impacts.csv"), "{stderr}");
}

/// Item 9: SIGTERM during scene set-up exits 130, as the README documents for a stop.
#[test]
fn sigterm_during_set_up_exits_130() {
    let dir = scratch_dir("sigterm-setup");
    let text = riser::COOLING_SCENE
        .replace("solid_fraction = 0.01", "count = 2000000")
        .replace(r#"size = ["30 d", "120 d", "30 d"]"#, r#"size = ["600 d", "600 d", "600 d"]"#);
    let path = dir.join("big.toml");
    std::fs::write(&path, text).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_riser"))
        .args(["run", s(&path), "--out", s(&dir.join("run"))])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(150));
    assert!(Command::new("kill").args(["-TERM", &child.id().to_string()]).status().unwrap().success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{status:?}");
}

/// Item 12: physics edited in DIR/scene.toml is refused with the changed fields listed,
/// and `resume --scene ORIGINAL` is accepted.
#[test]
fn an_edited_run_scene_lists_the_changed_fields_and_the_original_resumes() {
    let dir = scratch_dir("edited");
    let scene = scene_file(&dir, "a.toml", "a", "0.002");
    let out = dir.join("run");
    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out)]);
    assert!(ok, "{stderr}");
    let copy = out.join("scene.toml");
    let text = std::fs::read_to_string(&copy).unwrap().replace("restitution = 0.97", "restitution = 0.5");
    std::fs::write(&copy, text).unwrap();
    let (ok, _, stderr) = riser(&["resume", s(&out), "--until", "0.003"]);
    assert!(!ok);
    assert!(stderr.contains("contact.restitution"), "the changed field is not named: {stderr}");
    let (ok, _, stderr) = riser(&["resume", s(&out), "--scene", s(&scene), "--until", "0.003"]);
    assert!(ok, "resume --scene ORIGINAL: {stderr}");
}

/// A copy of the run directory `run`'s files (not its checkpoints) at `to`, with an empty
/// checkpoint folder.
fn copy_without_checkpoints(run: &Path, to: &Path) {
    std::fs::create_dir_all(to.join("checkpoints")).unwrap();
    for entry in std::fs::read_dir(run).unwrap() {
        let path = entry.unwrap().path();
        if path.is_file() {
            std::fs::copy(&path, to.join(path.file_name().unwrap())).unwrap();
        }
    }
}

/// Item 8: checkpoints with valid checksums over meaningless content (a writer bug, a
/// flipped bit in memory) are refused by `resume` and `inspect`, naming the field and
/// the value, and never panic. Each forgery is the only checkpoint of its directory.
#[test]
fn forged_checkpoints_with_valid_checksums_are_refused() {
    use riser::run::state::{ArchivedSimState, GasSnapshot, SimState, STATE_SCHEMA};
    let dir = scratch_dir("forged");
    let scene_path = scene_file(&dir, "a.toml", "a", "0.001");
    let run = dir.join("run");
    let (ok, _, stderr) = riser(&["run", s(&scene_path), "--out", s(&run)]);
    assert!(ok, "{stderr}");
    let scene = riser::Scene::load(&run.join("scene.toml")).unwrap();
    let newest = checkpoints(&run).pop().unwrap();
    let opened = riser_checkpoints::Checkpoint::open(&newest).unwrap();
    let archived = opened.access::<ArchivedSimState>(STATE_SCHEMA).unwrap();
    let state: SimState =
        riser_checkpoints::rkyv::deserialize::<SimState, riser_checkpoints::rkyv::rancor::Error>(archived).unwrap();
    let gas = |edit: fn(&mut GasSnapshot)| {
        move |s: &mut SimState| {
            let cells = 8;
            let mut g = GasSnapshot {
                vel_x: vec![0.0; cells],
                vel_y: vec![0.0; cells],
                vel_z: vec![0.0; cells],
                pressure: vec![0.0; cells],
                eps: vec![0.99; cells],
                mean_gradient: 0.0,
                fluid_steps: 0,
            };
            edit(&mut g);
            s.gas = Some(g);
        }
    };
    type Forgery = (&'static str, Box<dyn Fn(&mut SimState)>, &'static str);
    let forgeries: Vec<Forgery> = vec![
        (
            "short column",
            Box::new(|s| {
                s.vx.pop();
            }),
            "length of vx",
        ),
        ("long column", Box::new(|s| s.inv_mass.push(1.0)), "length of inv_mass"),
        ("NaN time", Box::new(|s| s.time = f64::NAN), "time = NaN"),
        ("negative time", Box::new(|s| s.time = -1.0e-3), "time = -0.001"),
        ("step 2^62", Box::new(|s| s.step = 1 << 62), "step = 4611686018427387904"),
        ("step ahead of time", Box::new(|s| s.step += 1000), "step x dt"),
        ("NaN radius", Box::new(|s| s.radius[3] = f64::NAN), "radius[3] = NaN"),
        ("zero radius", Box::new(|s| s.radius[3] = 0.0), "radius[3] = 0"),
        ("negative radius", Box::new(|s| s.radius[3] = -3.45e-5), "radius[3] = -0.0000345"),
        ("zero inverse mass", Box::new(|s| s.inv_mass[5] = 0.0), "inv_mass[5] = 0"),
        ("negative inverse mass", Box::new(|s| s.inv_mass[5] = -1.0e9), "inv_mass[5] = -1000000000"),
        ("far particle", Box::new(|s| s.x[7] = 1.0e10), "x[7] = 10000000000"),
        ("infinite velocity", Box::new(|s| s.vy[2] = f64::INFINITY), "vy[2] = inf"),
        (
            "contact with no particle",
            Box::new(|s| {
                s.contacts.push(riser::run::state::ContactState {
                    lower_id: 0,
                    higher_id: 1 << 40,
                    onset_step: 0,
                    onset_time: 0.0,
                    impact_speed: 0.1,
                    shear: [0.0; 3],
                    roll: [0.0; 3],
                })
            }),
            "contacts[",
        ),
        ("NaN gas velocity", Box::new(gas(|g| g.vel_x[2] = f64::NAN)), "gas.vel_x[2] = NaN"),
        ("infinite gas pressure", Box::new(gas(|g| g.pressure[1] = f64::INFINITY)), "gas.pressure[1] = inf"),
        ("gas fraction above one", Box::new(gas(|g| g.eps[0] = 2.0)), "gas.eps[0] = 2"),
        (
            "short gas column",
            Box::new(gas(|g| {
                g.eps.pop();
            })),
            "length of gas.eps",
        ),
    ];
    for (k, (what, forge, expected)) in forgeries.into_iter().enumerate() {
        let mut forged = state.clone();
        forge(&mut forged);
        let bytes = forged.to_bytes().unwrap();
        let meta = riser_checkpoints::Meta {
            schema_version: STATE_SCHEMA,
            scene_hash: scene.physics_hash(),
            step: forged.step,
            time: forged.time,
        };
        let target = dir.join(format!("forged-{k}"));
        copy_without_checkpoints(&run, &target);
        let file = target.join("checkpoints").join(riser_checkpoints::file_name(forged.step));
        riser_checkpoints::write(&file, &meta, &bytes).unwrap();
        riser_checkpoints::Checkpoint::open(&file).expect("the forgery's checksums are valid");
        for args in [vec!["resume", s(&target), "--until", "0.002"], vec!["inspect", s(&target)]] {
            let out = Command::new(env!("CARGO_BIN_EXE_riser")).args(&args).output().unwrap();
            let stderr = String::from_utf8_lossy(&out.stderr);
            assert_ne!(out.status.code(), Some(101), "{what}: {args:?} panicked: {stderr}");
            assert!(!out.status.success(), "{what}: {args:?} accepted the forgery");
            assert!(stderr.contains(expected), "{what}: {args:?} did not name {expected:?}: {stderr}");
        }
    }
}
