//! Crash safety: a run killed with SIGKILL at random moments, many times over, always
//! leaves a newest checkpoint that verifies and resumes, and the run it resumes into
//! ends exactly where an uninterrupted run ends.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

fn riser() -> Command {
    Command::new(env!("CARGO_BIN_EXE_riser"))
}

fn newest(run: &Path) -> Option<PathBuf> {
    riser_checkpoints::list(&run.join("checkpoints")).unwrap().pop()
}

#[test]
fn sigkill_at_random_moments_never_leaves_a_bad_checkpoint() {
    let dir = std::env::temp_dir().join(format!("riser-crash-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    // Long enough (500k steps) that 40 rounds of at most 170 ms never finish the run.
    std::fs::write(&scene, riser::COOLING_SCENE.replace("duration = 0.25", "duration = 0.05")).unwrap();
    let (run, straight) = (dir.join("run"), dir.join("straight"));
    let status = riser()
        .args(["run", scene.to_str().unwrap(), "--out", straight.to_str().unwrap()])
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success());

    let mut rng = riser::sim::rng::Rng::new(42);
    let mut kills = 0;
    for round in 0..40 {
        let mut cmd = riser();
        if round == 0 || newest(&run).is_none() {
            cmd.args(["run", scene.to_str().unwrap(), "--out", run.to_str().unwrap()]);
        } else {
            cmd.args(["resume", run.to_str().unwrap()]);
        }
        let mut child = cmd
            .args(["--checkpoint-every", "300", "--keep", "2"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_micros(20_000 + (rng.uniform() * 150_000.0) as u64));
        if child.try_wait().unwrap().is_none() {
            child.kill().unwrap();
            kills += 1;
        }
        child.wait().unwrap();
        if let Some(path) = newest(&run) {
            let opened = riser_checkpoints::Checkpoint::open(&path);
            let c = opened.unwrap_or_else(|e| panic!("after kill {kills}: {e}"));
            c.access::<riser::run::state::ArchivedSimState>(riser::run::state::STATE_SCHEMA).unwrap();
        }
    }
    assert!(kills >= 30, "only {kills} kills landed");
    let out = riser().args(["resume", run.to_str().unwrap()]).output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read(newest(&run).unwrap()).unwrap(), std::fs::read(newest(&straight).unwrap()).unwrap());
    assert_eq!(
        std::fs::read_to_string(run.join("timeseries.csv")).unwrap(),
        std::fs::read_to_string(straight.join("timeseries.csv")).unwrap()
    );
}

/// SIGINT (and SIGTERM alike) finishes the step, writes a checkpoint and exits with
/// status 130 and a message saying how to resume.
#[test]
fn sigint_writes_a_checkpoint_and_says_how_to_resume() {
    let dir = std::env::temp_dir().join(format!("riser-sigint-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, riser::COOLING_SCENE.replace("duration = 0.25", "duration = 1.0")).unwrap();
    let run = dir.join("run");
    let child = riser()
        .args(["run", scene.to_str().unwrap(), "--out", run.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(700));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(130));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains(&format!("riser resume {}", run.display())), "{stdout}");
    let c = riser_checkpoints::Checkpoint::open(&newest(&run).unwrap()).unwrap();
    assert!(c.meta().step > 0 && c.meta().time < 1.0);
}

/// `riser tradeoff` writes its table after every setting and stops cleanly on SIGINT:
/// exit 130, the finished settings kept in tradeoff.csv and recommendation.txt.
#[test]
fn sigint_stops_a_tradeoff_with_the_settings_it_finished() {
    let dir = std::env::temp_dir().join(format!("riser-tradeoff-sigint-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, riser::COOLING_SCENE).unwrap();
    let out = dir.join("study");
    let child = riser()
        .args(["--threads", "1", "tradeoff", scene.to_str().unwrap(), "--knob", "skin", "--window", "0.05"])
        .args(["--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let csv = out.join("tradeoff.csv");
    let start = std::time::Instant::now();
    while !csv.exists() {
        assert!(start.elapsed() < Duration::from_secs(120), "no setting finished");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let output = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&output.stderr);
    assert_eq!(output.status.code(), Some(130), "{stderr}");
    assert!(stderr.contains("tradeoff [1/") && stderr.contains("stopped by a signal"), "{stderr}");
    let rows = std::fs::read_to_string(&csv).unwrap();
    let settings: std::collections::BTreeSet<&str> =
        rows.lines().skip(1).map(|l| l.split(',').nth(1).unwrap()).collect();
    assert!(!settings.is_empty() && settings.len() < 4, "{rows}");
    assert!(std::fs::read_to_string(out.join("recommendation.txt")).unwrap().contains("skin"));
}
