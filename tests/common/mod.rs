// Shared helpers for the integration tests (included with `mod common;`).
#![allow(dead_code)]

use riser::scene::{CohesionSpec, NormalLawSpec, Scene};
use riser::sim::rng::Rng;
use riser_kernels::Particles;

/// The paper's material and box from the built-in default scene.
pub fn paper_scene() -> Scene {
    Scene::parse(riser::COOLING_SCENE).expect("the built-in scene is valid")
}

/// The paper's material with restitution `e`, cohesion `fc` and a time step of
/// t_c(1 m/s) / `steps_per_collision`; `linear` swaps in a linear spring with the same
/// collision time at 1 m/s.
pub fn material(e: f64, fc: Option<f64>, linear: bool, steps_per_collision: f64) -> Scene {
    let mut s = paper_scene();
    s.restitution = e;
    s.cohesion = fc.map(|force| CohesionSpec::SquareForce { force });
    if linear {
        s.normal_law = NormalLawSpec::Linear { stiffness: s.linear_stiffness_matching(1.0, 1.0) };
    }
    s.dt = s.collision_time(1.0) / steps_per_collision;
    s
}

/// Runs the `riser` binary: (success, stdout, stderr).
pub fn riser(args: &[&str]) -> (bool, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_riser")).args(args).output().expect("riser runs");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// A fresh, empty scratch folder for this test process.
pub fn scratch_dir(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("riser-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The particles of `sim` by id: (id, [x, y, z, vx, vy, vz, diameter]).
pub fn columns_by_id(sim: &riser::Simulation) -> Vec<(u64, [f64; 7])> {
    let p = sim.particles();
    let mut rows: Vec<(u64, [f64; 7])> = (0..p.len())
        .map(|k| (p.id[k], [p.x[k], p.y[k], p.z[k], p.vx[k], p.vy[k], p.vz[k], 2.0 * p.radius[k]]))
        .collect();
    rows.sort_by_key(|r| r.0);
    rows
}

/// `n` particles in a cube of edge `length` [m], a tenth of them within one diameter of
/// a face (so pairs straddle the seam), overlaps up to 5% of the pair's mean diameter
/// allowed, with Gaussian velocities of `sigma` per component; each particle's diameter
/// from `diameter` and its mass from `density`.
pub fn configuration(
    seed: u64,
    n: usize,
    length: f64,
    diameter: &dyn Fn(&mut Rng) -> f64,
    density: f64,
    sigma: f64,
) -> Particles {
    let mut rng = Rng::new(seed);
    let mut p = Particles::with_capacity(n);
    let mut attempts = 0;
    while p.len() < n && attempts < 200 * n {
        attempts += 1;
        let d = diameter(&mut rng);
        let mut x = [0, 1, 2].map(|_| rng.uniform() * length);
        if p.len() % 10 == 0 {
            x[p.len() / 10 % 3] = (rng.uniform() - 0.5) * d;
            x[p.len() / 10 % 3] = x[p.len() / 10 % 3].rem_euclid(length);
        }
        let clear = (0..p.len()).all(|k| {
            let o = [p.x[k], p.y[k], p.z[k]];
            let s2: f64 = (0..3)
                .map(|a| {
                    let dd = (x[a] - o[a]).abs();
                    dd.min(length - dd).powi(2)
                })
                .sum();
            s2 > (0.95 * (0.5 * d + p.radius[k])).powi(2)
        });
        if clear {
            let v = [0, 1, 2].map(|_| sigma * rng.normal());
            let mass = density * std::f64::consts::PI / 6.0 * d.powi(3);
            p.push(p.len() as u64, x, v, 0.5 * d, mass);
        }
    }
    p
}

/// Runs the LAMMPS client `script` (a file in tests/clients/) on the cases `spec` (JSON,
/// written into `dir`) and parses the JSON it prints. `None`, said on stderr, when
/// LAMMPS's Python module is absent; `RISER_CLIENTS=required` (`.ci/run`) makes that a
/// failure.
pub fn lammps_client<T: serde::de::DeserializeOwned>(script: &str, dir: &std::path::Path, spec: &str) -> Option<T> {
    let path = dir.join("cases.json");
    std::fs::write(&path, spec).unwrap();
    let script = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/clients").join(script);
    let out = std::process::Command::new("python3").arg(&script).arg(&path).output();
    let required = std::env::var("RISER_CLIENTS").is_ok_and(|v| v == "required");
    match out {
        Ok(o) if o.status.success() => Some(serde_json::from_slice(&o.stdout).expect("the script's JSON")),
        other => {
            let why = other.map_or_else(|e| e.to_string(), |o| String::from_utf8_lossy(&o.stderr).into_owned());
            assert!(!required, "RISER_CLIENTS=required but {} did not run: {why}", script.display());
            eprintln!("skipped: LAMMPS's Python module not found (pip install lammps mpich): {why}");
            None
        }
    }
}

/// Runs `scene` straight on `threads[0]` threads into `dir/straight-NAME`, and into
/// `dir/split-NAME` on `threads[1]` threads to `until` [s] (where a contact must be open)
/// then resumed on `threads[0]`; asserts the two runs' last checkpoints and time series
/// are the same bytes. Returns (straight, split).
pub fn assert_restart_is_bitwise(
    scene: &str,
    dir: &std::path::Path,
    name: &str,
    threads: [&str; 2],
    until: &str,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let straight = dir.join(format!("straight-{name}"));
    let (ok, _, err) = riser(&["--threads", threads[0], "run", scene, "--out", straight.to_str().unwrap()]);
    assert!(ok, "{err}");
    let split = dir.join(format!("split-{name}"));
    let (ok, _, err) =
        riser(&["--threads", threads[1], "run", scene, "--out", split.to_str().unwrap(), "--until", until]);
    assert!(ok, "{err}");
    let newest =
        |run: &std::path::Path| riser_checkpoints::list(&run.join("checkpoints")).unwrap().pop().expect("a checkpoint");
    let (ok, report, _) = riser(&["inspect", newest(&split).to_str().unwrap()]);
    assert!(ok);
    assert!(!report.contains("contacts     0"), "{name}: the restart should cut through open contacts:\n{report}");
    let (ok, _, err) = riser(&["--threads", threads[0], "resume", split.to_str().unwrap()]);
    assert!(ok, "{err}");
    let same = std::fs::read(newest(&split)).unwrap() == std::fs::read(newest(&straight)).unwrap();
    assert!(same, "{name}: the resumed run's last checkpoint differs from the straight run's");
    assert_eq!(
        std::fs::read_to_string(split.join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(straight.join("timeseries.csv")).unwrap(),
        "{name}: time series"
    );
    (straight, split)
}
