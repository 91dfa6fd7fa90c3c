//! `[particles] from`: a scene starts from a LAMMPS data file or a CSV. The particles
//! read are the file's to the bit, a contact-free state exported by `riser export` and
//! read back continues exactly as the original does, and a file riser cannot use is
//! refused, naming the particle and what would be valid, before anything runs.

mod common;

use common::{riser, scratch_dir};
use riser::run::export::export;
use riser::{Scene, Simulation};
use std::path::Path;

/// The cooling scene (cohesive, Gaussian velocities) after `steps` steps.
fn stepped(steps: usize) -> Simulation {
    let mut sim = Simulation::new(Scene::parse(riser::COOLING_SCENE).unwrap()).unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    sim
}

/// A state holding contacts.
fn developed() -> Simulation {
    let sim = stepped(3000);
    assert!(sim.history().active_count() > 0, "the state should hold contacts");
    sim
}

/// The cooling scene reading its particles from `file` (in `dir`).
fn scene_from(dir: &Path, file: &str) -> String {
    let text = riser::COOLING_SCENE
        .replace("solid_fraction = 0.01", &format!("from = \"{file}\""))
        .replace("granular_temperature = 4.0e-4     # (2 cm/s)^2 per component", "");
    assert!(text.contains("from = "), "the cooling scene changed: {text}");
    let path = dir.join(format!("{file}.toml"));
    std::fs::write(&path, &text).unwrap();
    path.display().to_string()
}

#[test]
fn an_exported_state_read_back_continues_as_the_original() {
    let dir = scratch_dir("import-round-trip");
    let original = developed();
    let want = common::columns_by_id(&original);
    let mut hashes = Vec::new();
    for file in ["state.data", "state.csv"] {
        export(&original, &dir.join(file)).unwrap();
        let scene = Scene::load(Path::new(&scene_from(&dir, file))).unwrap();
        assert_eq!(scene.particle_count, want.len());
        hashes.push(scene.physics_hash());
        let imported = Simulation::new(scene).unwrap();
        assert_eq!(common::columns_by_id(&imported), want, "{file}: the particles are not the exported ones");
    }
    assert_ne!(hashes[0], hashes[1], "the file's bytes are part of the physics hash");
    assert_ne!(hashes[0], Scene::parse(riser::COOLING_SCENE).unwrap().physics_hash());

    // A state without contacts is its positions and velocities: read back, it steps
    // exactly as the original, through the contacts that form later. (A state with
    // contacts also carries their last force, which the dashpot's velocity predictor
    // uses and no LAMMPS data file holds: from such a file the first step of each
    // contact differs at round-off, and the trajectory then goes its own way.)
    let mut original = stepped(10);
    assert_eq!(original.history().active_count(), 0);
    export(&original, &dir.join("fresh.data")).unwrap();
    let scene = Scene::load(Path::new(&scene_from(&dir, "fresh.data"))).unwrap();
    let mut imported = Simulation::new(scene).unwrap();
    for _ in 0..2000 {
        original.step().unwrap();
        imported.step().unwrap();
    }
    assert!(original.history().collisions > 0, "contacts should form on the way");
    assert!(
        common::columns_by_id(&imported) == common::columns_by_id(&original),
        "the imported state left the original's trajectory"
    );
}

#[test]
fn a_run_from_a_file_keeps_it_and_resumes_anywhere() {
    let dir = scratch_dir("import-run");
    export(&developed(), &dir.join("state.data")).unwrap();
    let scene = scene_from(&dir, "state.data").replace(".toml", "");
    let text =
        std::fs::read_to_string(format!("{scene}.toml")).unwrap().replace("duration = 0.25", "duration = 0.0005");
    std::fs::write(format!("{scene}.toml"), text).unwrap();
    let run = dir.join("run");
    let (ok, _, stderr) = riser(&["run", &format!("{scene}.toml"), "--out", run.to_str().unwrap()]);
    assert!(ok, "{stderr}");
    assert_eq!(std::fs::read(run.join("state.data")).unwrap(), std::fs::read(dir.join("state.data")).unwrap());
    // Moved away from the original file, the run still resumes (from its own copy).
    let moved = dir.join("moved");
    std::fs::rename(&run, &moved).unwrap();
    std::fs::remove_file(dir.join("state.data")).unwrap();
    let (ok, stdout, stderr) = riser(&["resume", moved.to_str().unwrap(), "--until", "0.0007"]);
    assert!(ok, "{stdout}\n{stderr}");
}

/// A two-particle LAMMPS data file in the cooling scene's 30 d box, with the rows given.
fn lammps(atoms: &str) -> String {
    let l = 30.0 * 69e-6;
    format!(
        "test\n\n2 atoms\n1 atom types\n\n0 {l:e} xlo xhi\n0 {:e} ylo yhi\n0 {l:e} zlo zhi\n\nAtoms # sphere\n\n{atoms}\n",
        4.0 * l
    )
}

#[test]
fn files_riser_cannot_use_are_refused_before_a_run() {
    let dir = scratch_dir("import-refused");
    let d = 69e-6;
    let ok_row = |id: u32, x: f64| format!("{id} 1 {d:e} 2500 {x:e} 1e-3 1e-3");
    let cases: Vec<(&str, String, &str)> = vec![
        (
            "wide.data",
            lammps(&format!("{}\n2 1 1.5e-3 2500 1e-3 4e-3 1e-3", ok_row(1, 1e-4))),
            "the largest may be at most 20 times the smallest",
        ),
        (
            "negative.data",
            lammps(&format!("{}\n2 1 -7e-5 2500 5e-4 1e-3 1e-3", ok_row(1, 1e-4))),
            "a diameter must lie in",
        ),
        ("dense.data", lammps(&format!("{}\n2 1 {d:e} 2600 5e-4 1e-3 1e-3", ok_row(1, 1e-4))), "one material"),
        (
            "overlap.data",
            lammps(&format!("{}\n{}", ok_row(1, 1e-4), ok_row(2, 1e-4 + 0.5 * d))),
            "overlap by 0.500 of their mean diameter",
        ),
        // Across the periodic seam: x = 1e-5 and x = L - 1e-5 are 2e-5 m apart.
        (
            "seam.data",
            lammps(&format!("{}\n{}", ok_row(1, 1e-5), ok_row(2, 30.0 * d - 1e-5))),
            "particles 1 and 2 overlap",
        ),
        (
            "outside.data",
            lammps(&format!("{}\n{}", ok_row(1, 1e-4), ok_row(2, 3e-3))),
            "particle 2 lies outside the box",
        ),
        ("twice.data", lammps(&format!("{}\n{}", ok_row(1, 1e-4), ok_row(1, 1e-3))), "particle id 1 appears twice"),
        (
            "atomic.data",
            lammps("1 1 1e-4 1e-3 1e-3\n2 1 1e-3 1e-3 1e-3").replace("# sphere", "# atomic"),
            "atom_style sphere",
        ),
        ("short.data", lammps(&ok_row(1, 1e-4)), "Atoms holds 1 rows, the header says 2 atoms"),
        (
            "box.data",
            lammps(&format!("{}\n{}", ok_row(1, 1e-4), ok_row(2, 1e-3))).replace("0 2.07e-3 xlo", "0 3e-3 xlo"),
            "the file's box is 3e-3 m along x",
        ),
        ("nox.csv", "id,y,z,diameter,density\n0,1e-3,1e-3,6.9e-5,2500\n".into(), "no `x` column"),
        ("bad.csv", "id,x,y,z,diameter,density\n0,1e-3,oops,1e-3,6.9e-5,2500\n".into(), "y \"oops\" is not a number"),
        ("state.xyz", "2\n".into(), "LAMMPS data file (.data, .lmp) or a CSV"),
    ];
    for (file, content, expected) in &cases {
        std::fs::write(dir.join(file), content).unwrap();
        let scene = scene_from(&dir, file);
        let e = Scene::load(Path::new(&scene)).unwrap_err().to_string();
        assert!(e.contains("particles.from") && e.contains(expected), "{file}: {e}");
        // From the command line: refused before a run directory exists.
        let out = dir.join(format!("run-{file}"));
        let (ok, _, stderr) = riser(&["run", &scene, "--out", out.to_str().unwrap()]);
        assert!(!ok && stderr.contains(expected) && !out.exists(), "{file}: {stderr}");
    }
    let e = Scene::load(Path::new(&scene_from(&dir, "missing.data"))).unwrap_err().to_string();
    assert!(e.contains("cannot read") && e.contains("missing.data"), "{e}");
    // Random placement's keys do not go with a file.
    let scene = scene_from(&dir, "seam.data");
    let text = std::fs::read_to_string(&scene).unwrap().replace("from = ", "count = 2\nfrom = ");
    std::fs::write(&scene, text).unwrap();
    let e = Scene::load(Path::new(&scene)).unwrap_err().to_string();
    assert!(e.contains("particles.count") && e.contains("remove it"), "{e}");
    // Overlaps up to MAX_IMPORT_OVERLAP are contacts, and are accepted.
    let touching = 1e-4 + d * (1.0 - 0.5 * riser::scene::MAX_IMPORT_OVERLAP);
    std::fs::write(dir.join("touching.data"), lammps(&format!("{}\n{}", ok_row(1, 1e-4), ok_row(2, touching))))
        .unwrap();
    let scene = Scene::load(Path::new(&scene_from(&dir, "touching.data"))).unwrap();
    assert_eq!(scene.particle_count, 2);
}
