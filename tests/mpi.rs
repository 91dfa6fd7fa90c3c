//! `mpirun -np N riser run` and `resume` (a build with `--features mpi`): the products
//! and checkpoints of 2 and 3 ranks are the single process's bytes, and a checkpoint
//! written under one rank count resumes under another to the same bytes. `.ci/run`
//! installs OpenMPI and runs these; without `mpirun.openmpi` or `mpirun` they fail,
//! naming what to install.
#![cfg(feature = "mpi")]

mod common;

use std::path::Path;
use std::process::Command;

fn mpirun() -> &'static str {
    for name in ["mpirun.openmpi", "mpirun"] {
        if Command::new(name).arg("--version").output().is_ok_and(|o| o.status.success()) {
            return name;
        }
    }
    panic!("no mpirun: install OpenMPI (apt-get install openmpi-bin libopenmpi-dev) to run the MPI tests");
}

/// `riser ARGS` on `ranks` ranks (one thread each), or in one process for 0.
fn riser_on(ranks: usize, args: &[&str]) {
    let bin = env!("CARGO_BIN_EXE_riser");
    let mut command = if ranks == 0 {
        Command::new(bin)
    } else {
        let mut c = Command::new(mpirun());
        c.args(["--allow-run-as-root", "--oversubscribe", "-np", &ranks.to_string(), bin]);
        c
    };
    let out = command.arg("--threads").arg("1").args(args).output().expect("riser starts");
    assert!(out.status.success(), "{ranks} ranks, {args:?}: {}", String::from_utf8_lossy(&out.stderr));
}

fn products(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut files: Vec<_> = ["timeseries.csv", "impacts.csv", "fluctuations.csv"]
        .iter()
        .map(|f| (f.to_string(), std::fs::read(dir.join(f)).unwrap()))
        .collect();
    let mut checkpoints: Vec<_> =
        std::fs::read_dir(dir.join("checkpoints")).unwrap().map(|e| e.unwrap().path()).collect();
    checkpoints.sort();
    files.extend(
        checkpoints.iter().map(|p| (p.file_name().unwrap().to_string_lossy().into_owned(), std::fs::read(p).unwrap())),
    );
    files
}

/// A DEM scene from `scenes/`, shortened: `cooling_w30` (cohesive) or `rough_chute`
/// (friction, rolling resistance, lined walls along the decomposed axis).
fn scene(dir: &Path, name: &str) -> String {
    let path = dir.join(format!("{name}.toml"));
    std::fs::copy(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes").join(format!("{name}.toml")), &path).unwrap();
    path.display().to_string()
}

fn runs_match(name: &str, until: &str) {
    let dir = common::scratch_dir(&format!("mpi-{name}"));
    let scene = scene(&dir, name);
    let out = |n: usize| dir.join(format!("ranks{n}")).display().to_string();
    riser_on(0, &["run", &scene, "--out", &out(0), "--until", until]);
    let reference = products(Path::new(&out(0)));
    for ranks in [2, 3] {
        riser_on(ranks, &["run", &scene, "--out", &out(ranks), "--until", until]);
        assert!(products(Path::new(&out(ranks))) == reference, "{name}: {ranks} ranks differ from one process");
    }
}

#[test]
fn cohesive_dem_run_is_the_single_process_bytes_on_two_and_three_ranks() {
    runs_match("cooling_w30", "0.003");
}

#[test]
fn frictional_run_on_lined_walls_is_the_single_process_bytes_on_two_and_three_ranks() {
    runs_match("rough_chute", "0.0005");
}

/// Stopped at half time under 2 ranks, resumed under 1; under 1, resumed under 3: the
/// same bytes as a run that never stopped, without gas and with it.
#[test]
fn checkpoints_resume_across_rank_counts() {
    let dir = common::scratch_dir("mpi-resume");
    let coupled = dir.join("coupled.toml");
    std::fs::write(&coupled, riser::DEFAULT_SCENE).unwrap();
    // The DEM scene, and the built-in CFD-DEM one, whose ranks each hold their planes of
    // the gas: the checkpoint between holds the whole gas, gathered.
    let cases = [
        (scene(&dir, "cooling_w30"), "0.0015", "0.003", "15000"),
        (coupled.display().to_string(), "0.0005", "0.001", "5000"),
    ];
    for (scene, middle, end, middle_step) in cases {
        let at = |name: &str| dir.join(format!("{middle}-{name}")).display().to_string();
        riser_on(0, &["run", &scene, "--out", &at("straight"), "--until", end]);
        let reference = products(Path::new(&at("straight")));
        for (before, after, name) in [(2, 0, "two_then_one"), (0, 3, "one_then_three")] {
            riser_on(before, &["run", &scene, "--out", &at(name), "--until", middle]);
            riser_on(after, &["resume", &at(name), "--until", end]);
            let got: Vec<_> =
                products(Path::new(&at(name))).into_iter().filter(|(f, _)| !f.contains(middle_step)).collect();
            assert!(got == reference, "{scene}: {name}");
        }
    }
}

/// The built-in CFD-DEM scene as it is (multi-rate stepping on) and with multi-rate
/// off, on 2 and 3 ranks (the particles' slabs at the gas planes): the gas step and its
/// ledger, and so every product, are the single process's.
#[test]
fn coupled_runs_are_the_single_process_bytes_on_two_and_three_ranks() {
    let dir = common::scratch_dir("mpi-coupled");
    let off = riser::DEFAULT_SCENE.replace("[time]", "[time]\nmultirate = false");
    assert_ne!(off, riser::DEFAULT_SCENE);
    for (name, text) in [("multirate", riser::DEFAULT_SCENE.to_string()), ("plain", off)] {
        let scene = dir.join(format!("{name}.toml"));
        std::fs::write(&scene, text).unwrap();
        let scene = scene.display().to_string();
        let out = |n: usize| dir.join(format!("{name}{n}")).display().to_string();
        riser_on(0, &["run", &scene, "--out", &out(0), "--until", "0.001"]);
        for ranks in [2, 3] {
            riser_on(ranks, &["run", &scene, "--out", &out(ranks), "--until", "0.001"]);
            assert!(products(Path::new(&out(ranks))) == products(Path::new(&out(0))), "{name}: {ranks} ranks differ");
        }
    }
}

/// `riser bench` under mpirun reports the ranks and their communication share.
#[test]
fn bench_reports_the_ranks_and_their_communication() {
    let dir = common::scratch_dir("mpi-bench");
    let scene = scene(&dir, "cooling_w30");
    let out = Command::new(mpirun())
        .args(["--allow-run-as-root", "--oversubscribe", "-np", "2", env!("CARGO_BIN_EXE_riser"), "--threads", "1"])
        .args(["bench", &scene, "--steps", "200", "--warmup", "20"])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("ranks                2 (slabs along y"), "{stdout}");
    assert!(stdout.contains("communication") && stdout.contains("B/step"), "{stdout}");
    assert_eq!(stdout.matches("particle-steps/s").count(), 1, "rank 0 speaks for both: {stdout}");
}

/// SIGINT to mpirun stops every rank at the same step after a checkpoint; resumed in one
/// process, the run ends with the bytes of a run never stopped.
#[test]
fn sigint_to_mpirun_keeps_a_checkpoint_that_resumes_to_the_same_bytes() {
    let dir = common::scratch_dir("mpi-sigint");
    let scene = scene(&dir, "cooling_w30");
    let at = |name: &str| dir.join(name).display().to_string();
    let until = "0.06";
    riser_on(0, &["run", &scene, "--out", &at("straight"), "--until", until]);
    let child = Command::new(mpirun())
        .args(["--allow-run-as-root", "--oversubscribe", "-np", "2", env!("CARGO_BIN_EXE_riser"), "--threads", "1"])
        .args(["run", &scene, "--out", &at("stopped"), "--until", until])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let series = dir.join("stopped").join("timeseries.csv");
    let start = std::time::Instant::now();
    while std::fs::read_to_string(&series).map_or(0, |s| s.lines().count()) < 5 {
        assert!(start.elapsed().as_secs() < 120, "the run did not start");
        std::thread::sleep(std::time::Duration::from_millis(50));
    }
    let interrupted = Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap();
    assert!(interrupted.success());
    let out = child.wait_with_output().unwrap();
    let said = String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(said.contains("interrupted: resume with"), "{said}");
    let kept: Vec<_> = std::fs::read_dir(dir.join("stopped").join("checkpoints")).unwrap().collect();
    assert_eq!(kept.len(), 1, "one checkpoint at the stop");
    riser_on(0, &["resume", &at("stopped"), "--until", until]);
    let last = |run: &str| {
        let files = products(&dir.join(run));
        files
            .into_iter()
            .filter(|(f, _)| !f.starts_with("checkpoint-") || f.ends_with("00600000.rkyv"))
            .collect::<Vec<_>>()
    };
    assert!(last("stopped") == last("straight"), "the resumed run differs from the straight one");
}
