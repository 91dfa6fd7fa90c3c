//! `riser sweep`: a family of scenes run one after another into one folder, each
//! started, resumed from its newest checkpoint, or skipped when it has finished, so a
//! weekend of runs is one command that can be stopped and given again.

use crate::run::{resume, start, Ending, RunDir, RunError, RunOptions};
use crate::Scene;
use std::path::{Path, PathBuf};

/// A scene of a sweep: its name (the run directory's), its text, and the folder its
/// `particles.from` is relative to (its file's; `None`: the working folder).
#[derive(Clone, Debug)]
pub struct Member {
    pub name: String,
    pub text: String,
    pub folder: Option<PathBuf>,
}

/// The paper's system-size family: W = 30 … 110 d at F_c = 680 nN (Figs. 2, 3).
pub const SIZE_FAMILY: [(&str, &str); 6] = [
    ("paper_w30", include_str!("../../scenes/paper_w30.toml")),
    ("paper_w40", include_str!("../../scenes/paper_w40.toml")),
    ("paper_w50", include_str!("../../scenes/paper_w50.toml")),
    ("paper_w60", include_str!("../../scenes/paper_w60.toml")),
    ("paper_w80", include_str!("../../scenes/paper_w80.toml")),
    ("paper_w110", include_str!("../../scenes/paper_w110.toml")),
];

/// The paper's cohesion family at W = 60 d: F_c = 340 … 2720 nN (Fig. 5), with 2040 nN
/// added so the Bo > 400 regime has two points (Bo = 81, 161, 323, 484, 645).
pub const COHESION_FAMILY: [(&str, &str); 5] = [
    ("paper_w60_fc340", include_str!("../../scenes/paper_w60_fc340.toml")),
    ("paper_w60", include_str!("../../scenes/paper_w60.toml")),
    ("paper_w60_fc1360", include_str!("../../scenes/paper_w60_fc1360.toml")),
    ("paper_w60_fc2040", include_str!("../../scenes/paper_w60_fc2040.toml")),
    ("paper_w60_fc2720", include_str!("../../scenes/paper_w60_fc2720.toml")),
];

/// What became of one member.
#[derive(Debug)]
pub enum Outcome {
    /// Ran (or resumed) to its end.
    Finished { resumed: bool },
    /// Had already reached its end.
    AlreadyDone,
    /// Stopped by SIGINT/SIGTERM; the sweep stops here.
    Interrupted,
    /// Failed; the sweep went on with the next member.
    Failed(RunError),
}

/// Members from embedded family scenes.
#[must_use]
pub fn family(members: &[(&str, &str)]) -> Vec<Member> {
    members
        .iter()
        .map(|(name, text)| Member { name: (*name).to_owned(), text: (*text).to_owned(), folder: None })
        .collect()
}

/// The step the newest valid checkpoint in `dir` reached, if any.
fn reached_step(dir: &Path) -> Option<u64> {
    let (checkpoint, _) = RunDir::new(dir).newest_checkpoint().ok()?;
    checkpoint.map(|c| c.meta().step)
}

/// Runs `members` in order into `root/<name>`, telling `notify` what it does with
/// each. Stops after an interrupted member; goes on after a failed one.
pub fn sweep(members: &[Member], root: &Path, options: &RunOptions) -> Vec<(String, PathBuf, Outcome)> {
    let mut outcomes = Vec::new();
    for (k, member) in members.iter().enumerate() {
        let dir = root.join(&member.name);
        (options.notify)(&format!(
            "sweep: member {} of {}: {} -> {}",
            k + 1,
            members.len(),
            member.name,
            dir.display()
        ));
        let outcome = run_member(member, &dir, options);
        let stop = matches!(outcome, Outcome::Interrupted);
        (options.notify)(&format!("sweep: {} -> {}", member.name, describe(&outcome)));
        outcomes.push((member.name.clone(), dir, outcome));
        if stop {
            break;
        }
    }
    outcomes
}

fn run_member(member: &Member, dir: &Path, options: &RunOptions) -> Outcome {
    let scene = match Scene::parse_in(&member.text, member.folder.as_deref()) {
        Ok(mut s) => {
            if s.name.is_empty() {
                s.name.clone_from(&member.name);
            }
            s
        }
        Err(e) => return Outcome::Failed(RunError::Scene(format!("{}: {e}", member.name))),
    };
    let end_step = (options.until.unwrap_or(scene.duration) / scene.dt).round() as u64;
    let result = match reached_step(dir) {
        Some(step) if step >= end_step => return Outcome::AlreadyDone,
        Some(_) => resume(dir, Some(scene), options).map(|s| (s, true)),
        // No checkpoint file at all: whatever the directory holds (a scene, rows of a run
        // stopped before its first checkpoint) cannot be resumed, so the member starts
        // over. Checkpoints that do not open are kept, and `start` refuses.
        None => {
            let nothing_to_keep = RunDir::new(dir).checkpoints_newest_first().is_ok_and(|c| c.is_empty());
            let options = RunOptions { overwrite: options.overwrite || nothing_to_keep, ..options.clone() };
            start(&member.text, scene, dir, &options).map(|s| (s, false))
        }
    };
    match result {
        Err(RunError::Interrupted) => Outcome::Interrupted,
        Ok((summary, _)) if summary.ending == Ending::Interrupted => Outcome::Interrupted,
        Ok((_, resumed)) => Outcome::Finished { resumed },
        Err(e) => Outcome::Failed(e),
    }
}

/// One line about an outcome.
#[must_use]
pub fn describe(outcome: &Outcome) -> String {
    match outcome {
        Outcome::Finished { resumed: false } => "finished".into(),
        Outcome::Finished { resumed: true } => "resumed and finished".into(),
        Outcome::AlreadyDone => "already finished, skipped".into(),
        Outcome::Interrupted => "interrupted (give the same command again to go on)".into(),
        Outcome::Failed(e) => format!("failed: {e}"),
    }
}
