//! `riser export`: a checkpoint's particles as CSV and as a LAMMPS data file hold the
//! state's values to the bit, in id order; bad targets are refused with what is valid.
//! (tests/clients.rs has pandas, meshio and LAMMPS read the same files.)

mod common;

use common::{riser, scratch_dir};
use riser::run::export::{export, Format};
use riser::Simulation;

/// A small DEM-only state some steps in, so velocities are not zero.
fn state() -> Simulation {
    let text = riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.001");
    let mut sim = Simulation::new(riser::Scene::parse(&text).unwrap()).unwrap();
    for _ in 0..200 {
        sim.step().unwrap();
    }
    sim
}

#[test]
fn csv_and_lammps_data_hold_the_state_to_the_bit() {
    let dir = scratch_dir("export");
    let sim = state();
    let want = common::columns_by_id(&sim);
    let n = want.len();

    let csv_path = dir.join("state.csv");
    assert_eq!(export(&sim, &csv_path).unwrap(), Format::Csv);
    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let header: Vec<String> = reader.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(header[..4], ["id", "x [m]", "y [m]", "z [m]"]);
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), n);
    for (row, (id, values)) in rows.iter().zip(&want) {
        assert_eq!(row[0].parse::<u64>().unwrap(), *id);
        let read: Vec<f64> = (1..8).map(|c| row[c].parse().unwrap()).collect();
        assert_eq!(read, values, "id {id}");
        assert_eq!(row[8].parse::<f64>().unwrap(), sim.scene().density);
    }

    let data_path = dir.join("state.data");
    assert_eq!(export(&sim, &data_path).unwrap(), Format::LammpsData);
    let text = std::fs::read_to_string(&data_path).unwrap();
    assert!(text.contains(&format!("\n{n} atoms\n1 atom types\n")), "{text:.400}");
    let lengths = sim.scene().box_size;
    for (axis, l) in ["x", "y", "z"].iter().zip(lengths) {
        assert!(text.contains(&format!("\n0 {l:e} {axis}lo {axis}hi\n")), "{axis}: {text:.400}");
    }
    let section = |name: &str| -> Vec<Vec<f64>> {
        let start = text.find(&format!("\n{name}")).unwrap();
        let body = &text[start + 1..];
        body.lines()
            .skip(2)
            .take_while(|l| !l.is_empty())
            .map(|l| l.split_whitespace().map(|f| f.parse().unwrap()).collect())
            .collect()
    };
    let atoms = section("Atoms # sphere");
    let velocities = section("Velocities");
    assert_eq!((atoms.len(), velocities.len()), (n, n));
    for ((atom, velocity), (id, v)) in atoms.iter().zip(&velocities).zip(&want) {
        // id type diameter density x y z; id vx vy vz wx wy wz. LAMMPS ids start at 1.
        assert_eq!(atom[..4], [(*id + 1) as f64, 1.0, v[6], sim.scene().density]);
        assert_eq!(atom[4..], v[..3], "id {id}");
        assert_eq!(velocity[..], [(*id + 1) as f64, v[3], v[4], v[5], 0.0, 0.0, 0.0], "id {id}");
    }
}

#[test]
fn targets_riser_cannot_write_are_refused_with_what_it_can() {
    let dir = scratch_dir("export-refused");
    let sim = state();
    let e = export(&sim, &dir.join("gas.vti")).unwrap_err();
    assert!(e.to_string().contains("no gas to export"), "{e}");
    let e = export(&sim, &dir.join("state.xyz")).unwrap_err();
    assert!(e.to_string().contains(".vtu, .vti, .csv, .data or .lmp"), "{e}");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 0, "a refused export wrote a file");
    // From the command line: the same message before anything is read.
    let (ok, _, stderr) = riser(&["export", dir.to_str().unwrap(), "--to", "state.xyz"]);
    assert!(!ok && stderr.contains("--to state.xyz"), "{stderr}");
}
