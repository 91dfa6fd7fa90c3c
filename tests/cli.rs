//! The command line as a user meets it: run, check, collide, threshold, bench.

mod common;

use common::{riser, scratch_dir};
use std::path::Path;

fn short_scene(dir: &Path, dt: &str) -> String {
    let text = riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.002").replace("dt = 1.0e-7", dt);
    let path = dir.join("short.toml");
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

#[test]
fn run_writes_a_time_series_and_a_summary() {
    let dir = scratch_dir("run");
    let scene = short_scene(&dir, "dt = 1.0e-7");
    let out = dir.join("out");
    let (ok, stdout, stderr) = riser(&["run", &scene, "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stdout.contains("collisions") && stdout.contains("particle-steps/s"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("timeseries.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(riser::run::series::time_series_header().as_str()));
    // Rows at t = 0, 1 ms and 2 ms.
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 3, "{csv}");
    assert!(rows[2].starts_with("2.000000000e-3,20000,"), "{}", rows[2]);
}

#[test]
fn a_coarse_time_step_is_refused_unless_forced() {
    let dir = scratch_dir("coarse");
    let scene = short_scene(&dir, "dt = 2.0e-6");
    let (ok, _, stderr) = riser(&["check", &scene]);
    assert!(!ok);
    assert!(
        stderr.contains("time.dt = 2e-6 s") && stderr.contains("fewer than 10") && stderr.contains("--force"),
        "{stderr}"
    );
    let (ok, _, stderr) = riser(&["run", &scene, "--out", dir.join("o").to_str().unwrap()]);
    assert!(!ok && stderr.contains("--force"), "{stderr}");
    let (ok, stdout, _) = riser(&["check", &scene, "--force"]);
    assert!(ok && stdout.contains("steps per collision"), "{stdout}");
}

#[test]
fn check_prints_the_derived_numbers() {
    let (ok, stdout, stderr) = riser(&["check"]);
    assert!(ok, "{stderr}");
    for needle in [
        "2062",
        "K_h                   2.90970e4",
        "v_a,crit (formula)    0.59445 cm/s (c = 1.0421)",
        "collision time    5 cm/s  1.3039e-5 s",
        "memory estimate",
    ] {
        assert!(stdout.contains(needle), "missing {needle:?} in\n{stdout}");
    }
}

#[test]
fn a_bad_scene_names_the_field() {
    let dir = scratch_dir("bad");
    let path = dir.join("bad.toml");
    std::fs::write(&path, riser::COOLING_SCENE.replace("restitution = 0.97", "restitution = 1.5")).unwrap();
    let (ok, _, stderr) = riser(&["run", path.to_str().unwrap()]);
    assert!(!ok);
    assert!(stderr.contains("`contact.restitution` = 1.5") && stderr.contains("(0, 1]"), "{stderr}");
}

#[test]
fn collide_and_threshold_report_the_outcome() {
    let (ok, stdout, _) = riser(&["collide", "--speed", "0.004"]);
    assert!(ok && stdout.contains("stuck"), "{stdout}");
    let (ok, stdout, _) = riser(&["collide", "--speed", "0.05", "--fc", "0", "--e", "0.9"]);
    assert!(ok && stdout.contains("rebound") && stdout.contains("restitution          0.899"), "{stdout}");
    let (ok, stdout, _) = riser(&["threshold", "--tolerance", "1e-3"]);
    assert!(
        ok && stdout.contains("v_a,crit (engine)    0.59") && stdout.contains("c(e) implied         1.04"),
        "{stdout}"
    );
    let (ok, _, stderr) = riser(&["threshold", "--fc", "0"]);
    assert!(!ok && stderr.contains("no cohesion"), "{stderr}");
}

#[test]
fn bench_prints_the_stage_breakdown() {
    let dir = scratch_dir("bench");
    let scene = short_scene(&dir, "dt = 1.0e-7");
    let (ok, stdout, stderr) = riser(&["--threads", "1", "bench", &scene, "--steps", "200", "--warmup", "10"]);
    assert!(ok, "{stderr}");
    for needle in ["particle-steps/s", "cell rebuild", "pair forces", "integration", "bytes per particle"] {
        assert!(stdout.contains(needle), "missing {needle:?} in\n{stdout}");
    }
}

/// `riser bench RUN_DIR|CHECKPOINT` times a saved state (a developed one, in use) and,
/// with gas, breaks the fluid step into its stages with the pressure iterations; a
/// checkpoint outside a run directory needs `--scene`, and the error says so.
#[test]
fn bench_times_a_saved_state_with_its_gas_stages() {
    let dir = scratch_dir("bench_saved");
    let text = riser::DEFAULT_SCENE.replace("duration = 0.06", "duration = 0.0003");
    let scene = dir.join("short.toml");
    std::fs::write(&scene, text).unwrap();
    let out = dir.join("run");
    let (ok, _, stderr) = riser(&["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    let checkpoint = std::fs::read_dir(out.join("checkpoints")).unwrap().next().unwrap().unwrap().path();
    for target in [out.clone(), checkpoint.clone()] {
        let (ok, stdout, stderr) =
            riser(&["--threads", "1", "bench", target.to_str().unwrap(), "--steps", "3", "--warmup", "1"]);
        assert!(ok, "{stderr}");
        for needle in
            ["from ", "t = 0.0003", "gas, per fluid step", "ns per cell", "pressure iterations", "predictor", "deposit"]
        {
            assert!(stdout.contains(needle), "bench {}: missing {needle:?} in\n{stdout}", target.display());
        }
    }
    let loose = dir.join("loose.rkyv");
    std::fs::copy(&checkpoint, &loose).unwrap();
    let (ok, _, stderr) = riser(&["bench", loose.to_str().unwrap(), "--steps", "1"]);
    assert!(!ok && stderr.contains("--scene"), "{stderr}");
    let (ok, stdout, stderr) = riser(&[
        "--threads",
        "1",
        "bench",
        loose.to_str().unwrap(),
        "--scene",
        scene.to_str().unwrap(),
        "--steps",
        "1",
        "--warmup",
        "0",
    ]);
    assert!(ok && stdout.contains("from "), "{stderr}");
}

/// Parses a command's stdout as JSON: under `--json` it is the whole of stdout.
fn json(args: &[&str]) -> serde_json::Value {
    let (ok, stdout, stderr) = riser(args);
    assert!(ok, "{args:?}: {stderr}");
    serde_json::from_str(&stdout).unwrap_or_else(|e| panic!("{args:?}: not JSON ({e}): {stdout}"))
}

/// `--json` of every command users script: one JSON document on stdout, holding the
/// numbers the library computes (read back to the same bits), and errors still as text
/// on stderr with a non-zero exit.
#[test]
fn json_output_holds_the_library_values() {
    let dir = scratch_dir("json");
    let scene_path = short_scene(&dir, "dt = 1.0e-7");
    let scene = riser::Scene::load(Path::new(&scene_path)).unwrap();

    let check = json(&["check", &scene_path, "--json"]);
    assert_eq!(check["particles"], scene.particle_count);
    assert_eq!(check["steps_per_collision_at_1_m_s"], scene.steps_per_fast_collision());
    assert_eq!(check["cohesion"]["bond_number"], scene.bond_number().unwrap());
    assert_eq!(check["gas"], serde_json::Value::Null, "the cooling scene has no gas");
    let coarse_dir = dir.join("coarse");
    std::fs::create_dir_all(&coarse_dir).unwrap();
    let coarse = short_scene(&coarse_dir, "dt = 2.0e-6");
    let (ok, stdout, stderr) = riser(&["check", &coarse, "--json"]);
    assert!(!ok && stdout.is_empty() && stderr.contains("time.dt"), "{stdout}\n{stderr}");

    let collide = json(&["collide", "--speed", "0.01", "--json"]);
    let default = riser::Scene::parse(riser::DEFAULT_SCENE).unwrap();
    let c = riser::studies::collision::binary_collision(&default, 0.01, [1.0, 0.0, 0.0], 0.5).unwrap();
    let riser::studies::collision::Outcome::Rebound { restitution, .. } = c.outcome else { panic!("stuck at 1 cm/s") };
    assert_eq!(collide["outcome"], "rebound");
    assert_eq!(collide["restitution"], restitution);
    assert_eq!(collide["max_overlap_m"], c.max_overlap);

    let threshold = json(&["threshold", "--tolerance", "0.01", "--json"]);
    let v = riser::studies::collision::capture_speed(&default, 0.01).unwrap();
    assert_eq!(threshold["capture_speed_m_s"], v);
    assert!(threshold["formula_c"].as_f64().unwrap() > 1.0, "{threshold}");

    let out = dir.join("out");
    let (ok, _, stderr) = riser(&["run", &scene_path, "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    let inspect = json(&["inspect", out.to_str().unwrap(), "--json"]);
    assert_eq!(inspect["step"], 20000);
    assert_eq!(inspect["particles"], scene.particle_count);
    assert_eq!(inspect["skipped"], serde_json::json!([]));
    assert_eq!(inspect["physics_hash"], format!("{:016x}", scene.physics_hash()));
    assert_eq!(inspect["rotational_energy"], serde_json::Value::Null, "no spin without friction");

    let bench = json(&["bench", &scene_path, "--steps", "20", "--warmup", "0", "--json"]);
    assert_eq!(bench["steps"], 20);
    assert!(bench["particle_steps_per_s"].as_f64().unwrap() > 0.0, "{bench}");
    assert_eq!(bench["gas"], serde_json::Value::Null);

    // A committed run: every mean with its standard error, as `load_run` has them.
    let run = concat!(env!("CARGO_MANIFEST_DIR"), "/results/paper/size/paper_w30");
    let analyze = json(&["analyze", run, "--no-figures", "--json"]);
    let report = riser::run::report::load_run(Path::new(run)).unwrap();
    let r = &analyze["runs"][0];
    assert_eq!(r["A"]["mean"], report.a.mean);
    assert_eq!(r["A"]["stderr"], report.a.stderr);
    assert_eq!(r["granular_temperature_m2_s2"]["y"]["mean"], report.temperature[1].mean);
    assert_eq!(r["collisions"]["all"], report.impacts.all.count());
    assert!(r["model"]["predicted_A"]["stderr"].as_f64().unwrap() > 0.0, "{r}");
}

/// `riser sweep` names each member as it starts, k of N.
#[test]
fn sweep_names_each_member_k_of_n() {
    let dir = scratch_dir("sweep-progress");
    let text = riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.0005");
    let (a, b) = (dir.join("a.toml"), dir.join("b.toml"));
    std::fs::write(&a, text.replace("name = \"cooling_w30\"", "name = \"first\"")).unwrap();
    std::fs::write(&b, text.replace("name = \"cooling_w30\"", "name = \"second\"")).unwrap();
    let out = dir.join("runs");
    let (ok, _, stderr) = riser(&["sweep", a.to_str().unwrap(), b.to_str().unwrap(), "--out", out.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert!(stderr.contains("member 1 of 2: first") && stderr.contains("member 2 of 2: second"), "{stderr}");
}
