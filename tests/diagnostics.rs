//! In-run diagnostics: collision tagging from the bond graph at impact, and the law that
//! watching a run does not change it.

mod common;

use common::scratch_dir;
use riser::analysis::diagnostics::{CollisionKind, Diagnostics};
use riser::run::state::ArchivedSimState;
use riser::run::{start, RunOptions};
use riser::sim::history::{ContactHistory, ContactRecord, EndedContact, StepEvents};
use riser::sim::StepView;
use riser::{Scene, Simulation};
use riser_checkpoints::Checkpoint;

fn record(onset_time: f64, impact_speed: f64) -> ContactRecord {
    ContactRecord { onset_step: 0, onset_time, impact_speed }
}

/// Six particles of the cooling scene (far apart: only the history matters here).
fn six() -> Simulation {
    let text = riser::COOLING_SCENE.replace("solid_fraction = 0.01", "count = 6");
    Simulation::new(Scene::parse(&text).unwrap()).unwrap()
}

#[test]
fn impacts_are_tagged_by_the_bond_graph_at_their_onset() {
    let sim = six();
    // 0–1 touching since t = 0: a bond from 59 µs on.
    let history = ContactHistory::restored([((0, 1), record(0.0, 0.0))], 1);
    let step = StepView { history: &history, ..sim.view() };
    let mut diagnostics = Diagnostics::restored(&step, sim.scene().diagnostics, Default::default());
    assert_eq!(diagnostics.kind(1, 2, 58e-6), CollisionKind::SingletSinglet, "a 58 µs contact is no bond");
    assert_eq!(diagnostics.kind(1, 2, 60e-6), CollisionKind::SingletDoublet, "a 60 µs contact is a bond");
    assert_eq!(diagnostics.kind(3, 0, 1e-3), CollisionKind::SingletDoublet);
    assert_eq!(diagnostics.kind(3, 4, 1e-3), CollisionKind::SingletSinglet);

    // One step's events, given out of order: 1–2 begins at 1 ms (a singlet hits the
    // doublet 0–1); at 1.5 ms 0–1 ends and 0–2 begins. Ends go first at equal times, so
    // 0 is a singlet then, and 2 is in the doublet 1–2 (bonded for 0.5 ms).
    let events = StepEvents {
        began: vec![((1, 2), record(1e-3, 0.02)), ((0, 2), record(1.5e-3, 0.03))],
        ended: vec![EndedContact { pair: (0, 1), record: record(0.0, 0.0), duration: 1.5e-3 }],
    };
    diagnostics.observe(&events);
    let totals = &diagnostics.state.totals;
    assert_eq!(totals.all.count(), 2);
    assert_eq!(totals.singlet_doublet.count(), 2, "both impacts hit a doublet");
    assert_eq!(totals.singlet_singlet.count(), 0);

    // 0 now touches 2 (since 1.5 ms) and 2 touches 1: at 2 ms the chain 0–2–1 is a triplet.
    assert_eq!(diagnostics.kind(3, 2, 2e-3), CollisionKind::Other);
    // The cooling scene's window starts at 1 s, so nothing is in it.
    assert_eq!(diagnostics.state.window.all.count(), 0);
}

#[test]
fn the_window_pools_only_impacts_after_its_start() {
    let sim = six();
    let text =
        riser::COOLING_SCENE.replace("solid_fraction = 0.01", "count = 6") + "\n[diagnostics]\naverage_from = 1e-3\n";
    let spec = Scene::parse(&text).unwrap().diagnostics;
    let mut diagnostics = Diagnostics::new(&sim.view(), spec);
    let began = vec![((0, 1), record(0.9e-3, 0.01)), ((2, 3), record(1.0e-3, 0.05))];
    diagnostics.observe(&StepEvents { began, ended: Vec::new() });
    assert_eq!(diagnostics.state.totals.all.count(), 2);
    assert_eq!(diagnostics.state.window.all.count(), 1);
    assert_eq!(diagnostics.state.window.singlet_singlet.count(), 1);
    assert!((diagnostics.state.window.all.fraction_above(0.04) - 1.0).abs() < 1e-12);
}

/// Particle columns and contacts of the newest checkpoint of a run directory.
fn final_state(dir: &std::path::Path) -> (Vec<u8>, u64) {
    let (checkpoint, _) = riser_checkpoints::newest_valid(&dir.join("checkpoints")).unwrap();
    let checkpoint: Checkpoint = checkpoint.expect("a valid checkpoint");
    let state = checkpoint.access::<ArchivedSimState>(riser::run::state::STATE_SCHEMA).unwrap();
    let mut bytes = Vec::new();
    let p = state.particles();
    for column in [&p.x, &p.y, &p.z, &p.vx, &p.vy, &p.vz, &p.fx, &p.fy, &p.fz] {
        bytes.extend(column.iter().flat_map(|v| v.to_le_bytes()));
    }
    for ((a, b), r) in state.contacts() {
        bytes.extend([a, b, r.onset_step].iter().flat_map(|v| v.to_le_bytes()));
        bytes.extend([r.onset_time, r.impact_speed].iter().flat_map(|v| v.to_le_bytes()));
    }
    (bytes, state.step.to_native())
}

/// A run sampling its diagnostics every step ends bitwise where one sampling every
/// 1 ms does (the cohesive cooling scene, 3 ms; and the CFD-DEM default, 0.5 ms).
#[test]
fn diagnostics_do_not_change_the_trajectory() {
    let dir = scratch_dir("watching");
    let cases = [
        (riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.003"), "1.0e-7"),
        (riser::DEFAULT_SCENE.replace("duration = 0.06", "duration = 0.0005"), "1.0e-5"),
    ];
    for (k, (text, every_step)) in cases.iter().enumerate() {
        let mut results = Vec::new();
        for interval in ["1.0e-3", every_step] {
            let text = text.replace("interval = 1.0e-3", &format!("interval = {interval}"));
            assert!(text.contains(&format!("interval = {interval}")), "scene {k} has an [output] interval");
            let scene = Scene::parse(&text).unwrap();
            let out = dir.join(format!("{k}-{interval}"));
            start(&text, scene, &out, &RunOptions::default()).unwrap();
            let rows = std::fs::read_to_string(out.join("timeseries.csv")).unwrap().lines().count();
            results.push((final_state(&out), rows));
        }
        assert!(results[1].1 > 10 * results[0].1, "scene {k}: the second run samples far more often");
        assert!(results[0].0 .1 > 0);
        assert_eq!(results[0].0, results[1].0, "scene {k}: sampling changed the trajectory");
    }
}

/// `[output] snapshot_interval` writes VTK XML files of particles and gas on its grid,
/// from the start, each listed in its collection with its time.
#[test]
fn runs_write_vtk_snapshots_on_their_interval() {
    let dir = scratch_dir("snapshots");
    let text = riser::DEFAULT_SCENE
        .replace("duration = 0.06", "duration = 0.0003")
        .replace("interval = 1.0e-3", "interval = 1.0e-4\nsnapshot_interval = 1.0e-4");
    let scene = Scene::parse(&text).unwrap();
    assert_eq!(scene.snapshot_interval, Some(1e-4));
    let out = dir.join("run");
    start(&text, scene, &out, &RunOptions::default()).unwrap();
    let mut names: Vec<String> = std::fs::read_dir(out.join("snapshots"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    let mut expected: Vec<String> = [0u64, 1000, 2000, 3000]
        .iter()
        .flat_map(|s| [format!("gas-{s:012}.vti"), format!("particles-{s:012}.vtu")])
        .chain(["gas.pvd".to_string(), "particles.pvd".to_string()])
        .collect();
    expected.sort();
    assert_eq!(names, expected);
    let file = std::fs::read(out.join("snapshots/particles-000000003000.vtu")).unwrap();
    assert!(file.starts_with(riser::run::vtk::XML_DECLARATION.as_bytes()), "a VTK XML file");
    for what in ["particles", "gas"] {
        let entries = riser::run::vtk::read_collection(&out.join(format!("snapshots/{what}.pvd"))).unwrap();
        let steps: Vec<String> = entries.iter().map(|e| e.file.clone()).collect();
        let extension = if what == "gas" { "vti" } else { "vtu" };
        assert_eq!(steps, [0u64, 1000, 2000, 3000].map(|s| format!("{what}-{s:012}.{extension}")));
        for (e, step) in entries.iter().zip([0.0, 1000.0, 2000.0, 3000.0]) {
            assert!((e.time - step * 1e-7).abs() < 1e-15, "{e:?}");
        }
    }
}
