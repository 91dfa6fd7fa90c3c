//! `riser inspect`: a checkpoint's vital numbers, read in place from the mapped archive.

use crate::run::state::open_state;
use crate::run::RunDir;
use crate::scene::Scene;
use riser_checkpoints::{Checkpoint, CheckpointError};
use std::path::Path;

/// A checkpoint's vital numbers (SI units), as `riser inspect` prints them.
#[derive(Clone, Debug, serde::Serialize)]
pub struct Inspection {
    pub checkpoint: std::path::PathBuf,
    pub step: u64,
    /// Simulated time [s].
    pub time: f64,
    pub particles: usize,
    /// Kinetic energy per direction [J].
    pub kinetic_energy: [f64; 3],
    /// Total momentum of the particles [kg m/s].
    pub momentum: [f64; 3],
    /// With friction: the rotational kinetic energy [J] and the grains' spin angular
    /// momentum Σ I ω [kg m²/s]; null without.
    pub rotational_energy: Option<f64>,
    pub spin_momentum: Option<[f64; 3]>,
    pub contacts: usize,
    pub collisions: u64,
    /// The scene's physics hash, 16 hex digits.
    pub physics_hash: String,
    /// The file's size [bytes].
    pub bytes: usize,
    /// Why each newer checkpoint of the run directory was skipped, newest first.
    pub skipped: Vec<String>,
}

/// The inspection of a checkpoint file, or of a run directory's newest checkpoint that
/// opens and holds a possible state, saying which newer ones it skipped and why. The
/// state is checked against the run's own scene when the path lies in a run directory.
pub fn inspect(path: &Path) -> Result<Inspection, CheckpointError> {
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
        match Checkpoint::open(&candidate).and_then(|c| describe(&c, scene.as_ref())) {
            Ok(mut found) => {
                found.skipped = skipped.iter().map(ToString::to_string).collect();
                return Ok(found);
            }
            Err(e) => skipped.push(e),
        }
    }
    Err(skipped.remove(0))
}

/// The inspection of one opened checkpoint.
fn describe(checkpoint: &Checkpoint, scene: Option<&Scene>) -> Result<Inspection, CheckpointError> {
    let mut converted = None;
    let state = open_state(checkpoint, &mut converted, scene)?;
    let meta = checkpoint.meta();
    let (kinetic_energy, momentum) = state.energy_and_momentum();
    let spin = state.spin_energy_and_momentum();
    Ok(Inspection {
        checkpoint: checkpoint.path().to_path_buf(),
        step: meta.step,
        time: meta.time,
        particles: state.particle_count(),
        kinetic_energy,
        momentum,
        rotational_energy: spin.map(|s| s.0),
        spin_momentum: spin.map(|s| s.1),
        contacts: state.contacts.len(),
        collisions: state.collisions.to_native(),
        physics_hash: format!("{:016x}", meta.scene_hash),
        bytes: checkpoint.payload().len() + riser_checkpoints::HEADER_LEN,
        skipped: Vec::new(),
    })
}

impl std::fmt::Display for Inspection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let [ex, ey, ez] = self.kinetic_energy;
        let [px, py, pz] = self.momentum;
        writeln!(f, "checkpoint           {}", self.checkpoint.display())?;
        writeln!(f, "step                 {}", self.step)?;
        writeln!(f, "time                 {:.9e} s", self.time)?;
        writeln!(f, "particles            {}", self.particles)?;
        writeln!(f, "kinetic energy       {:.9e} J  ([{ex:.4e}, {ey:.4e}, {ez:.4e}])", ex + ey + ez)?;
        writeln!(f, "total momentum       [{px:.6e}, {py:.6e}, {pz:.6e}] kg m/s")?;
        if let (Some(e), Some([lx, ly, lz])) = (self.rotational_energy, self.spin_momentum) {
            writeln!(f, "rotational energy    {e:.9e} J")?;
            writeln!(f, "spin momentum        [{lx:.6e}, {ly:.6e}, {lz:.6e}] kg m^2/s")?;
        }
        writeln!(f, "contacts             {}", self.contacts)?;
        writeln!(f, "collisions so far    {}", self.collisions)?;
        writeln!(f, "scene physics hash   {}", self.physics_hash)?;
        write!(
            f,
            "size                 {} bytes ({:.1} per particle)",
            self.bytes,
            self.bytes as f64 / self.particles.max(1) as f64
        )?;
        for e in &self.skipped {
            write!(f, "\nskipped (newer)      {e}")?;
        }
        Ok(())
    }
}
