//! `riser inspect`: a checkpoint's vital numbers, read in place from the mapped archive.

use crate::run::state::open_state;
use crate::run::RunDir;
use crate::scene::Scene;
use riser_checkpoints::{Checkpoint, CheckpointError};
use std::fmt::Write;
use std::path::Path;

/// The report for a checkpoint file, or for a run directory's newest checkpoint that
/// opens and holds a possible state, saying which newer ones it skipped and why. The
/// state is checked against the run's own scene when the path lies in a run directory.
pub fn report(path: &Path) -> Result<String, CheckpointError> {
    let scene = RunDir::containing(path).and_then(|run| Scene::load(&run.own_scene_file()).ok());
    let candidates = if path.is_dir() {
        let folder = RunDir::checkpoint_folder_of(path);
        let mut files = riser_checkpoints::list(&folder)?;
        if files.is_empty() {
            return Err(CheckpointError::Io {
                path: folder,
                error: std::io::Error::new(std::io::ErrorKind::NotFound, "no checkpoint in this directory"),
            });
        }
        files.reverse();
        files
    } else {
        vec![path.to_path_buf()]
    };
    let mut skipped = Vec::new();
    for candidate in candidates {
        match Checkpoint::open(&candidate).and_then(|c| describe(&c, scene.as_ref(), &skipped)) {
            Ok(text) => return Ok(text),
            Err(e) => skipped.push(e),
        }
    }
    Err(skipped.remove(0))
}

/// The report of one opened checkpoint, after the newer ones `skipped`.
fn describe(
    checkpoint: &Checkpoint,
    scene: Option<&Scene>,
    skipped: &[CheckpointError],
) -> Result<String, CheckpointError> {
    let state = open_state(checkpoint, scene)?;
    let meta = checkpoint.meta();
    let (energy, momentum) = state.energy_and_momentum();
    let n = state.particle_count();
    let bytes = checkpoint.payload().len() + riser_checkpoints::HEADER_LEN;
    let mut s = String::new();
    let _ = writeln!(s, "checkpoint           {}", checkpoint.path().display());
    let _ = writeln!(s, "step                 {}", meta.step);
    let _ = writeln!(s, "time                 {:.9e} s", meta.time);
    let _ = writeln!(s, "particles            {n}");
    let _ = writeln!(
        s,
        "kinetic energy       {:.9e} J  ([{:.4e}, {:.4e}, {:.4e}])",
        energy.iter().sum::<f64>(),
        energy[0],
        energy[1],
        energy[2]
    );
    let _ = writeln!(s, "total momentum       [{:.6e}, {:.6e}, {:.6e}] kg m/s", momentum[0], momentum[1], momentum[2]);
    let _ = writeln!(s, "contacts             {}", state.contacts.len());
    let _ = writeln!(s, "collisions so far    {}", state.collisions.to_native());
    let _ = writeln!(s, "scene physics hash   {:016x}", meta.scene_hash);
    let _ = write!(s, "size                 {bytes} bytes ({:.1} per particle)", bytes as f64 / n.max(1) as f64);
    for e in skipped {
        let _ = write!(s, "\nskipped (newer)      {e}");
    }
    Ok(s)
}
