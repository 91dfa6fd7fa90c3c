//! Every input checked for meaning (issue 13, items 5, 6, 7, 10 and 11): what `check` accepts,
//! `run` survives; what means nothing is refused with the field, the value and the valid
//! range; and a mutation proptest over the ready scenes holds both to that.

mod common;

use common::{riser, scratch_dir};
use proptest::prelude::*;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn write(dir: &Path, file: &str, text: &str) -> PathBuf {
    let path = dir.join(file);
    std::fs::write(&path, text).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `riser ARGS` with a deadline: (exit code, stderr); a panic (101), an abort (a signal)
/// or a hang fails the test.
fn riser_bounded(args: &[&str], deadline: Duration) -> (Option<i32>, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_riser"))
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut stderr = String::new();
            std::io::Read::read_to_string(child.stderr.as_mut().unwrap(), &mut stderr).unwrap();
            assert_ne!(status.code(), Some(101), "riser {args:?} panicked: {stderr}");
            assert!(status.code().is_some(), "riser {args:?} died by a signal ({status:?}): {stderr}");
            return (status.code(), stderr);
        }
        if start.elapsed() > deadline {
            child.kill().unwrap();
            panic!("riser {args:?} still running after {deadline:?}");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// Item 6: counts derived from input are bounded; what cannot fit in memory is refused
/// by `check` (and so by `run`) with the number.
#[test]
fn check_refuses_what_run_cannot_allocate() {
    let dir = scratch_dir("alloc");
    let short = riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.0001");
    for (label, text, field) in [
        ("bin 1e-15 d", format!("{short}\n[diagnostics]\nbin = \"1e-15 d\"\n"), "diagnostics.bin"),
        ("bin 0.01 d", format!("{short}\n[diagnostics]\nbin = \"0.01 d\"\n"), "diagnostics.bin"),
        ("1 m box", short.replace(r#"size = ["30 d", "120 d", "30 d"]"#, r#"size = ["1 m", "1 m", "1 m"]"#), "memory"),
    ] {
        let path = write(&dir, "a.toml", &text);
        let (code, stderr) = riser_bounded(&["check", s(&path)], Duration::from_secs(60));
        assert_ne!(code, Some(0), "{label}: check said ok");
        assert!(stderr.contains(field), "{label}: {stderr}");
        let (code, stderr) = riser_bounded(&["run", s(&path), "--out", s(&dir.join("run"))], Duration::from_secs(60));
        assert_ne!(code, Some(0), "{label}: run started: {stderr}");
    }
}

/// Item 7: an impact speed whose starting gap does not fit the box is refused, not a panic.
#[test]
fn collide_refuses_speeds_the_box_cannot_hold() {
    let (code, stderr) = riser_bounded(&["collide", "--speed", "1e5"], Duration::from_secs(60));
    assert_ne!(code, Some(0));
    assert!(stderr.contains("--speed"), "{stderr}");
}

/// Item 10: physically meaningless values are refused with a named error and the range;
/// the "µm" spelling is a length.
#[test]
fn meaningless_values_are_refused_and_the_micro_sign_is_a_length() {
    let dir = scratch_dir("meaningless");
    for (label, text, field) in [
        (
            "denormal E",
            riser::COOLING_SCENE.replace("youngs_modulus = 1.0e7", "youngs_modulus = 5e-324"),
            "contact.youngs_modulus",
        ),
        (
            "4-entry gravity",
            format!("{}\n[gravity]\nacceleration = [0.0, 0.0, 0.0, 0.0]\n", riser::COOLING_SCENE),
            "gravity.acceleration",
        ),
        (
            "4-entry box",
            riser::COOLING_SCENE
                .replace(r#"size = ["30 d", "120 d", "30 d"]"#, r#"size = ["30 d", "120 d", "30 d", "1 d"]"#),
            "box.size",
        ),
    ] {
        let path = write(&dir, "a.toml", &text);
        let (ok, _, stderr) = riser(&["check", s(&path)]);
        assert!(!ok, "{label}: accepted");
        assert!(stderr.contains(field), "{label}: {stderr}");
    }
    let path = write(&dir, "mu.toml", &riser::COOLING_SCENE.replace("diameter = \"69 um\"", "diameter = \"69 µm\""));
    let (ok, stdout, stderr) = riser(&["check", s(&path)]);
    assert!(ok, "69 µm: {stderr}");
    assert!(stdout.contains("2062"), "69 µm is not 69 um: {stdout}");
}

/// Item 11: `analyze` on a run shorter than the steady window never prints NaN with exit
/// 0: it says the window is empty and how to set it, and Bo is the scene's.
#[test]
fn analyze_of_a_run_shorter_than_the_window_says_so() {
    let dir = scratch_dir("short-window");
    let scene = write(&dir, "a.toml", &riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.002"));
    let out = dir.join("run");
    let (ok, _, stderr) = riser(&["run", s(&scene), "--out", s(&out)]);
    assert!(ok, "{stderr}");
    let (ok, stdout, stderr) = riser(&["analyze", s(&out), "--no-figures"]);
    let all = format!("{stdout}{stderr}");
    assert!(!(ok && all.contains("NaN")), "NaN with exit 0:\n{all}");
    assert!(all.contains("diagnostics.average_from"), "no hint how to set the window:\n{all}");
    // With the window inside the run, analyze gives numbers, and the Bond number check gives.
    let opened = write(
        &dir,
        "b.toml",
        &format!(
            "{}\n[diagnostics]\naverage_from = 0.002\n",
            std::fs::read_to_string(&scene).unwrap().replace("duration = 0.002", "duration = 0.012")
        ),
    );
    let out = dir.join("run-opened");
    let (ok, _, stderr) = riser(&["run", s(&opened), "--out", s(&out)]);
    assert!(ok, "{stderr}");
    let (ok, stdout, stderr) = riser(&["analyze", s(&out), "--no-figures"]);
    assert!(ok && !stdout.contains("NaN"), "{stdout}{stderr}");
    let (_, check, _) = riser(&["check", s(&opened)]);
    assert!(check.contains("Bond number 161.36"), "{check}");
    assert!(stdout.contains("Bo = 161.4"), "analyze's Bo differs from check's 161.36:\n{stdout}");
}

/// Item 5: a scene name is a plain file-name component, never a path.
#[test]
fn scene_names_that_are_paths_are_refused() {
    let dir = scratch_dir("names");
    for name in ["..", ".", "../../x", "/tmp/abs", "a/b", "", "a\\b"] {
        let text = riser::COOLING_SCENE.replace("name = \"cooling_w30\"", &format!("name = {name:?}"));
        let path = dir.join("n.toml");
        std::fs::write(&path, text).unwrap();
        let (ok, _, stderr) = riser(&["check", s(&path)]);
        assert!(!ok, "name {name:?} was accepted");
        assert!(stderr.contains("`name`"), "name {name:?}: {stderr}");
        let out = Command::new(env!("CARGO_BIN_EXE_riser")).current_dir(&dir).args(["run", "n.toml"]).output().unwrap();
        assert!(!out.status.success(), "run with name {name:?} started");
    }
    assert!(!dir.join("timeseries.csv").exists() && !dir.join("checkpoints").exists(), "a run wrote outside runs/");
}

/// The ready scenes, shortened to a few steps.
fn ready_scenes() -> Vec<(&'static str, String)> {
    [
        ("default", riser::DEFAULT_SCENE),
        ("cooling", riser::COOLING_SCENE),
        ("binary", include_str!("../scenes/binary_collision.toml")),
    ]
    .into_iter()
    .map(|(n, t)| (n, t.to_string()))
    .collect()
}

/// One mutation of a scene's text: a key line deleted, or its value replaced.
fn mutate(text: &str, line: usize, value: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let candidates: Vec<usize> = (0..lines.len())
        .filter(|&k| {
            let l = lines[k].trim_start();
            l.contains('=') && !l.starts_with('#') && !l.starts_with("format") && !l.starts_with("name")
        })
        .collect();
    let k = candidates[line % candidates.len()];
    let mut out: Vec<String> = lines.iter().map(|l| l.to_string()).collect();
    if value == "<delete>" {
        out.remove(k);
    } else {
        let key = out[k].split('=').next().unwrap().to_string();
        out[k] = format!("{key}= {value}");
    }
    out.join("\n")
}

fn values() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "<delete>",
        "nan",
        "inf",
        "-inf",
        "-1.0",
        "0",
        "0.0",
        "1e308",
        "-1e308",
        "5e-324",
        "1e-300",
        "1e30",
        "\"banana\"",
        "\"1e-15 d\"",
        "\"0 d\"",
        "\"-3 d\"",
        "\"1e9 d\"",
        "\"3 furlongs\"",
        "\"µm\"",
        "true",
        "[1.0]",
        "[1.0, 2.0, 3.0, 4.0]",
        "[\"1 m\", \"1 m\", \"1 m\"]",
        "[]",
        "{}",
        "18446744073709551615",
        "-9223372036854775808",
        "\"\"",
    ])
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// A mutated scene is either refused by `check` with a named field, or runs a few
    /// steps without a panic, an abort or a hang.
    #[test]
    fn a_mutated_scene_is_refused_by_name_or_runs(scene in 0usize..3, line in 0usize..200, value in values()) {
        let (label, text) = &ready_scenes()[scene];
        let mutated = mutate(text, line, value);
        let dir = scratch_dir("mutated");
        let path = write(&dir, "m.toml", &mutated);
        let (code, stderr) = riser_bounded(&["check", s(&path)], Duration::from_secs(60));
        if code != Some(0) {
            prop_assert!(stderr.contains('`') || stderr.contains("line"), "{label}: refused without naming a field or line: {stderr}\n{mutated}");
        } else {
            let (_, stderr) = riser_bounded(
                &["run", s(&path), "--out", s(&dir.join("run")), "--until", "2e-5"],
                Duration::from_secs(120),
            );
            let _ = stderr;
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

/// Item 6: `check`'s memory estimate covers the peak a run reaches (VmHWM, which falls
/// while its final checkpoint is written), with gas and without.
#[test]
fn the_memory_estimate_covers_the_measured_peak() {
    let dir = scratch_dir("peak");
    let number = |text: &str, label: &str| -> f64 {
        let line = text.lines().find(|l| l.starts_with(label)).unwrap_or_else(|| panic!("no {label}:\n{text}"));
        line[label.len()..].split_whitespace().next().unwrap().parse().unwrap()
    };
    for (label, text) in [
        ("default", riser::DEFAULT_SCENE.replace("duration = 0.06", "duration = 0.00003")),
        ("cooling", riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.0002")),
    ] {
        let path = write(&dir, "p.toml", &text);
        let (ok, check, stderr) = riser(&["check", s(&path)]);
        assert!(ok, "{label}: {stderr}");
        let estimate = number(&check, "memory estimate");
        let out = dir.join(label);
        let (ok, summary, stderr) = riser(&["run", s(&path), "--out", s(&out)]);
        assert!(ok, "{label}: {stderr}");
        let peak = number(&summary, "peak memory");
        assert!(peak > 0.0 && estimate >= peak, "{label}: estimate {estimate} MB below the peak {peak} MB");
    }
}
