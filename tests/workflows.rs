//! The commands built on runs: `analyze` reads back exactly what a run accumulated,
//! `sweep` starts, resumes and skips, and `tradeoff` compares settings honestly.

mod common;

use common::{riser, scratch_dir};
use riser::run::state::ArchivedSimState;
use riser::run::sweep::{sweep, Member, Outcome};
use riser::run::{start, RunOptions};
use riser::studies::tradeoff::{error, ladder, study, Knob, Options};
use riser::Scene;
use riser_checkpoints::Checkpoint;

/// The cohesive cooling scene, 3 ms, its window from 1 ms, rows every 0.1 ms.
fn short_cooling() -> String {
    riser::COOLING_SCENE
        .replace("duration = 0.25", "duration = 0.003")
        .replace("interval = 1.0e-3", "interval = 1.0e-4")
        + "\n[diagnostics]\naverage_from = 0.001\n"
}

#[test]
fn analyze_reads_back_the_runs_own_histograms_and_averages() {
    let dir = scratch_dir("analyze").join("run");
    let text = short_cooling();
    start(&text, Scene::parse(&text).unwrap(), &dir, &RunOptions::default()).unwrap();
    let report = riser::run::report::load_run(&dir).unwrap();

    let (checkpoint, _) = riser_checkpoints::newest_valid(&dir.join("checkpoints")).unwrap();
    let checkpoint: Checkpoint = checkpoint.unwrap();
    let state = checkpoint.access::<ArchivedSimState>(riser::run::state::STATE_SCHEMA).unwrap().diagnostics_state();
    assert_eq!(report.impacts, state.window, "impacts.csv holds the checkpoint's window histograms");
    assert_eq!(report.fluctuations, state.fluctuations);
    assert!(report.impacts.all.count() > 0);

    // The window's rows are those from 1 ms: 21 of the 31 rows (0, 0.1, ... 3 ms).
    assert_eq!(report.samples, 21);
    let a: Vec<f64> =
        (0..report.series.time.len()).filter(|&k| report.series.time[k] >= 1e-3).map(|k| report.series.a[k]).collect();
    let mean = a.iter().sum::<f64>() / a.len() as f64;
    assert!((report.a.mean - mean).abs() <= 1e-15 * mean.abs().max(1e-300), "{} vs {mean}", report.a.mean);
    let model = report.model.expect("cohesion and collisions: Eq. 1 is defined");
    assert!((0.0..=1.0).contains(&model.predicted_a));
    assert_eq!(model.psi_a, report.impacts.all.fraction_below(report.v_a_crit));

    let (ok, table, err) = riser(&["analyze", dir.to_str().unwrap(), "--out", dir.join("fig").to_str().unwrap()]);
    assert!(ok, "{err}");
    for line in ["<D>", "<A>", "<T_y> [m²/s²]", "pdf of c_y", "psi_a", "Eq. 1 <A>", "figure"] {
        assert!(table.contains(line), "analyze prints {line}:\n{table}");
    }
}

#[test]
fn analyze_names_a_broken_file() {
    let dir = scratch_dir("analyze-bad").join("run");
    let text = short_cooling().replace("duration = 0.003", "duration = 0.0003");
    start(&text, Scene::parse(&text).unwrap(), &dir, &RunOptions::default()).unwrap();
    let impacts = dir.join("impacts.csv");
    let broken = std::fs::read_to_string(&impacts).unwrap().replacen(",0,0,0\n", ",x,0,0\n", 1);
    std::fs::write(&impacts, broken).unwrap();
    let err = riser::run::report::load_run(&dir).unwrap_err().to_string();
    assert!(err.contains("impacts.csv") && err.contains("line") && err.contains("\"x\""), "{err}");
}

#[test]
fn sweep_starts_resumes_and_skips() {
    let root = scratch_dir("sweep");
    let text = riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.001");
    let members = vec![
        Member { name: "first".into(), text: text.clone(), folder: None },
        Member { name: "second".into(), text: text.replace("seed = ", "seed = 1"), folder: None },
    ];
    // The first is stopped half way, as by a stopped sweep.
    let half = RunOptions { until: Some(0.0005), ..RunOptions::default() };
    start(&text, Scene::parse(&text).unwrap(), &root.join("first"), &half).unwrap();
    let outcomes = sweep(&members, &root, &RunOptions::default());
    assert!(matches!(outcomes[0].2, Outcome::Finished { resumed: true }), "{:?}", outcomes[0].2);
    assert!(matches!(outcomes[1].2, Outcome::Finished { resumed: false }), "{:?}", outcomes[1].2);
    let again = sweep(&members, &root, &RunOptions::default());
    assert!(again.iter().all(|o| matches!(o.2, Outcome::AlreadyDone)), "{again:?}");
    let broken = vec![Member {
        name: "broken".into(),
        text: text.replace("restitution = 0.97", "restitution = 7"),
        folder: None,
    }];
    let failed = sweep(&broken, &root, &RunOptions::default());
    assert!(matches!(&failed[0].2, Outcome::Failed(e) if e.to_string().contains("contact.restitution")));
}

#[test]
fn tradeoff_ladders_start_at_their_most_accurate_setting() {
    let base = Scene::parse(include_str!("../scenes/paper_w30.toml")).unwrap();
    let dt = ladder(Knob::Dt, &base);
    assert!(dt.windows(2).all(|w| w[0].scene.dt < w[1].scene.dt));
    assert!(dt.iter().all(|s| s.scene.dt <= base.gas.unwrap().dt), "a DEM step never exceeds the fluid step");
    let fluid = ladder(Knob::FluidDt, &base);
    assert!(fluid.windows(2).all(|w| w[0].scene.gas.unwrap().dt < w[1].scene.gas.unwrap().dt));
    let tolerance = ladder(Knob::PressureTolerance, &base);
    assert!(tolerance
        .windows(2)
        .all(|w| w[0].scene.gas.unwrap().pressure_tolerance < w[1].scene.gas.unwrap().pressure_tolerance));
    let mut dem = base.clone();
    dem.gas = None;
    assert!(ladder(Knob::FluidDt, &dem).is_empty(), "gas knobs do not apply without gas");
}

/// The step's error in v_a,crit grows with the step, and the skin, which only decides
/// when the list is rebuilt, changes no bulk measure at all (the errors are exactly 0).
#[test]
fn tradeoff_measures_error_that_grows_with_the_step_and_none_from_the_skin() {
    let binary = Scene::parse(include_str!("../scenes/binary_collision.toml")).unwrap();
    let options = Options { window: 0.0, tolerance: 0.01, stop: None };
    let rows = &study(&binary, &[Knob::Dt], None, &options, &|_| {}, &mut |_| {})[0];
    let v_a_error = |k: usize| {
        let m = rows[k].measures.iter().find(|m| m.name == "v_a_crit").unwrap();
        error(m, rows[0].measures.iter().find(|m| m.name == "v_a_crit")).0
    };
    assert_eq!(v_a_error(0), 0.0);
    assert!(v_a_error(1) < v_a_error(3) && v_a_error(3) < v_a_error(4), "{rows:?}");
    assert!(rows[4].relative_cost < rows[1].relative_cost);

    let text = riser::COOLING_SCENE.replace("interval = 1.0e-3", "interval = 1.0e-4");
    let cooling = Scene::parse(&text).unwrap();
    let options = Options { window: 0.002, tolerance: 0.01, stop: None };
    let rows = &study(&cooling, &[Knob::Skin], None, &options, &|_| {}, &mut |_| {})[0];
    assert!(rows.len() >= 3);
    for row in rows {
        assert!(row.failure.is_none());
        for m in &row.measures {
            let reference = rows[0].measures.iter().find(|r| r.name == m.name).unwrap();
            assert!(
                m.value.to_bits() == reference.value.to_bits(),
                "skin {} changed {}: {} vs {}",
                row.setting.label,
                m.name,
                m.value,
                reference.value
            );
        }
        assert!(row.measures.iter().any(|m| m.name == "<A>"));
    }
}

/// A study hands over its results after every setting, says `[k/N]` as each starts, and
/// a stop (SIGINT in `riser tradeoff`) ends it with the settings already done, a bulk
/// run under way included (dropped, not half-measured).
#[test]
fn a_tradeoff_reports_each_setting_and_stops_when_told() {
    use std::sync::atomic::{AtomicBool, Ordering};
    use std::sync::Arc;
    let binary = Scene::parse(include_str!("../scenes/binary_collision.toml")).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let options = Options { window: 0.0, tolerance: 0.01, stop: Some(stop.clone()) };
    let said = std::cell::RefCell::new(Vec::new());
    let mut seen = Vec::new();
    let total = ladder(Knob::Dt, &binary).len() + ladder(Knob::Law, &binary).len();
    let trials =
        study(&binary, &[Knob::Dt, Knob::Law], None, &options, &|m| said.borrow_mut().push(m.to_string()), &mut |s| {
            seen.push(s.iter().map(Vec::len).sum::<usize>());
            if seen.len() == 2 {
                stop.store(true, Ordering::Relaxed);
            }
        });
    assert_eq!(seen, [1, 2], "one report per finished setting");
    assert_eq!(trials.iter().map(Vec::len).sum::<usize>(), 2, "{trials:?}");
    let said = said.into_inner();
    assert_eq!(said.len(), 2, "{said:?}");
    assert!(said[0].starts_with(&format!("tradeoff [1/{total}]: dt = ")), "{said:?}");
    assert!(said[1].contains("s left)"), "{said:?}");

    // Stopped during a bulk run: the setting under way is not reported.
    let cooling = Scene::parse(riser::COOLING_SCENE).unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let options = Options { window: 0.01, tolerance: 0.01, stop: Some(stop.clone()) };
    let on_start = |_: &str| stop.store(true, Ordering::Relaxed);
    let trials = study(&cooling, &[Knob::Skin], None, &options, &on_start, &mut |_| panic!("nothing finished"));
    assert_eq!(trials.iter().map(Vec::len).sum::<usize>(), 0);
}
