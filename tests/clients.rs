//! A run's files read by the tools users post-process with (pandas, meshio, VTK's Python
//! readers), through tests/clients/read_run.py, which compares what they read with the
//! time series and the scene. The run is resumed from an earlier checkpoint on the way,
//! so the snapshot collections are checked across a resume too.
//!
//! So are `riser analyze --csv` (against its `--json`) and a `riser tradeoff` table, and
//! `riser export` of the last checkpoint: CSV by pandas, VTU by meshio, the
//! LAMMPS data file by LAMMPS itself (its PyPI module).
//!
//! Needs python3 with meshio, vtk and pandas (and lammps with mpich for the data file);
//! `.ci/run` installs them and sets RISER_CLIENTS=required, so there a missing package
//! fails the test. Elsewhere the test says what it skipped and passes.

mod common;

use common::{riser, scratch_dir};
use std::process::Command;

fn clients_available() -> bool {
    let probe = Command::new("python3").args(["-c", "import meshio, vtk, pandas"]).output();
    let available = probe.is_ok_and(|o| o.status.success());
    if !available {
        let required = std::env::var("RISER_CLIENTS").is_ok_and(|v| v == "required");
        assert!(!required, "RISER_CLIENTS=required but python3 cannot import meshio, vtk and pandas");
        eprintln!("skipped: python3 with meshio, vtk and pandas not found (pip install meshio vtk pandas)");
    }
    available
}

#[test]
fn pandas_meshio_and_vtk_read_a_resumed_run_as_riser_wrote_it() {
    if !clients_available() {
        return;
    }
    let dir = scratch_dir("clients");
    let text = riser::DEFAULT_SCENE
        .replace("duration = 0.06", "duration = 0.001")
        .replace("interval = 1.0e-3", "interval = 1.0e-4\nsnapshot_interval = 2.0e-4")
        + "\n[diagnostics]\naverage_from = 4.0e-4\n";
    let scene = riser::Scene::parse(&text).unwrap();
    let path = dir.join("scene.toml");
    std::fs::write(&path, &text).unwrap();
    let run = dir.join("run");
    let (ok, _, stderr) = riser(&[
        "run",
        path.to_str().unwrap(),
        "--out",
        run.to_str().unwrap(),
        "--checkpoint-every",
        "5000",
        "--keep",
        "10",
    ]);
    assert!(ok, "{stderr}");
    // Back to t = 0.5 ms: the resumed run writes the snapshots from 0.6 ms on again, and
    // the collections must list each time once.
    for entry in std::fs::read_dir(run.join("checkpoints")).unwrap() {
        let entry = entry.unwrap().path();
        if !entry.to_string_lossy().ends_with("00000000000000005000.rkyv") {
            std::fs::remove_file(entry).unwrap();
        }
    }
    let (ok, _, stderr) = riser(&["resume", run.to_str().unwrap()]);
    assert!(ok, "{stderr}");

    // The last checkpoint (t = 1 ms, the last row) in the formats other tools read.
    let exported = dir.join("exported");
    std::fs::create_dir_all(&exported).unwrap();
    for name in ["state.csv", "state.vtu", "state.data"] {
        let (ok, _, stderr) = riser(&["export", run.to_str().unwrap(), "--to", exported.join(name).to_str().unwrap()]);
        assert!(ok, "{name}: {stderr}");
    }

    // The tables users script against: analyze's CSV and JSON, a tradeoff's CSV.
    let tables = dir.join("tables");
    std::fs::create_dir_all(&tables).unwrap();
    let family = tables.join("family.csv");
    let (ok, json, stderr) =
        riser(&["analyze", run.to_str().unwrap(), "--no-figures", "--json", "--csv", family.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    std::fs::write(tables.join("analyze.json"), json).unwrap();
    let binary = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/binary_collision.toml");
    let (ok, _, stderr) = riser(&["tradeoff", binary, "--knob", "dt", "--out", tables.to_str().unwrap()]);
    assert!(ok, "{stderr}");

    let [lx, ly, lz] = scene.box_size.map(|l| l.to_string());
    let gas = scene.gas.as_ref().expect("the default scene has gas");
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/clients/read_run.py");
    let output = Command::new("python3")
        .arg(script)
        .arg(&run)
        .args(["--particles", &scene.particle_count.to_string()])
        .args(["--diameter", &scene.diameter.to_string(), "--density", &scene.density.to_string()])
        .args(["--box", &lx, &ly, &lz])
        .args(["--superficial-velocity", &gas.superficial_velocity.expect("U is held").to_string()])
        .arg("--exported")
        .arg(&exported)
        .arg("--tables")
        .arg(&tables)
        .output()
        .unwrap();
    let (stdout, stderr) = (String::from_utf8_lossy(&output.stdout), String::from_utf8_lossy(&output.stderr));
    assert!(output.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("6 particle and 6 gas snapshots"), "{stdout}");
    if std::env::var("RISER_CLIENTS").is_ok_and(|v| v == "required") {
        assert!(stdout.contains("reads riser's data file to the bit"), "LAMMPS's check did not run: {stdout}");
    }
    eprintln!("{stdout}");
}
