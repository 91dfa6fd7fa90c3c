//! `riser inspect`: a checkpoint's vital numbers, read in place from the mapped archive.

use crate::run::state::{ArchivedSimState, STATE_SCHEMA};
use crate::run::RunDir;
use riser_checkpoints::{Checkpoint, CheckpointError};
use std::fmt::Write;
use std::path::Path;

/// The report for a checkpoint file, or for a run directory's newest valid checkpoint.
pub fn report(path: &Path) -> Result<String, CheckpointError> {
    let checkpoint = if path.is_dir() {
        let folder = RunDir::checkpoint_folder_of(path);
        match RunDir::newest_in(&folder)? {
            (Some(c), _) => c,
            (None, mut skipped) if !skipped.is_empty() => return Err(skipped.remove(0)),
            (None, _) => {
                return Err(CheckpointError::Io {
                    path: folder,
                    error: std::io::Error::new(std::io::ErrorKind::NotFound, "no checkpoint in this directory"),
                })
            }
        }
    } else {
        Checkpoint::open(path)?
    };
    let state = checkpoint.access::<ArchivedSimState>(STATE_SCHEMA)?;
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
    Ok(s)
}
