//! The layout of a run directory, in one place:
//!
//! ```text
//! <run>/scene.toml          the scene as given at the start (`riser resume` reads it)
//! <run>/scene.original.toml the same, kept as the physics the checkpoints belong to
//! <run>/timeseries.csv      one row per output interval (run::series)
//! <run>/impacts.csv         the steady window's impact histograms, with each checkpoint
//! <run>/fluctuations.csv    the steady window's velocity-fluctuation histograms, likewise
//! <run>/checkpoints/        checkpoint-<step>.rkyv, the newest `keep` of them
//! <run>/riser.lock          the pid of the process writing the run (locked while it lives)
//! <run>/snapshots/          particles-<step>.vtu, gas-<step>.vti and their collections
//!                            particles.pvd, gas.pvd (`output.snapshot_interval`)
//! ```
//!
//! and the discovery of its newest checkpoint that opens, and the directory's rules: a
//! directory "holds a run" when it has a scene file, a `timeseries.csv` or a
//! `checkpoints/` folder; one process at a time writes it, holding `riser.lock`.

use super::RunError;
use riser_checkpoints::{Checkpoint, CheckpointError};
use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

/// Scene file inside a run directory.
pub const SCENE_FILE: &str = "scene.toml";
/// The scene the run started with, inside a run directory.
pub const ORIGINAL_SCENE_FILE: &str = "scene.original.toml";
/// Time series inside a run directory.
pub const SERIES_FILE: &str = "timeseries.csv";
/// The window's impact histograms inside a run directory.
pub const IMPACTS_FILE: &str = "impacts.csv";
/// The window's velocity-fluctuation histograms inside a run directory.
pub const FLUCTUATIONS_FILE: &str = "fluctuations.csv";
/// Checkpoint folder inside a run directory.
pub const CHECKPOINT_DIR: &str = "checkpoints";
/// VTK snapshot folder inside a run directory (`[output] snapshot_interval`).
pub const SNAPSHOT_DIR: &str = "snapshots";

/// The lock file inside a run directory.
pub const LOCK_FILE: &str = "riser.lock";

/// This process's exclusive hold on a run directory (an advisory lock on `riser.lock`,
/// released when the process ends, however it ends).
#[derive(Debug)]
pub struct RunLock {
    _file: File,
}

/// A run directory: where each of a run's files lives.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RunDir {
    root: PathBuf,
}

/// The newest checkpoint that opens, and the newer ones that did not (newest first).
pub type Newest = (Option<Checkpoint>, Vec<CheckpointError>);

impl RunDir {
    /// The run directory at `root` (nothing is created or read).
    pub fn new(root: impl Into<PathBuf>) -> Self {
        Self { root: root.into() }
    }

    /// The run directory that `path` names or lies in: a folder holding `checkpoints/`,
    /// or the run directory (with its `scene.toml`) of a checkpoint folder or of a
    /// checkpoint file in one. `None` for a loose checkpoint.
    #[must_use]
    pub fn containing(path: &Path) -> Option<Self> {
        let has_scene = |p: &&Path| p.join(SCENE_FILE).is_file();
        if path.is_dir() {
            if path.join(CHECKPOINT_DIR).is_dir() {
                return Some(Self::new(path));
            }
            return path.parent().filter(has_scene).map(Self::new);
        }
        path.parent().and_then(Path::parent).filter(has_scene).map(Self::new)
    }

    /// The checkpoint folder a directory given on the command line stands for: its
    /// `checkpoints/` when it is a run directory, else the folder itself.
    #[must_use]
    pub fn checkpoint_folder_of(dir: &Path) -> PathBuf {
        let inside = dir.join(CHECKPOINT_DIR);
        if inside.is_dir() {
            inside
        } else {
            dir.to_path_buf()
        }
    }

    /// The newest checkpoint in `folder` that opens (checksum and header verified).
    pub fn newest_in(folder: &Path) -> Result<Newest, CheckpointError> {
        riser_checkpoints::newest_valid(folder)
    }

    #[must_use]
    pub fn root(&self) -> &Path {
        &self.root
    }

    #[must_use]
    pub fn scene_file(&self) -> PathBuf {
        self.root.join(SCENE_FILE)
    }

    #[must_use]
    pub fn series_file(&self) -> PathBuf {
        self.root.join(SERIES_FILE)
    }

    #[must_use]
    pub fn impacts_file(&self) -> PathBuf {
        self.root.join(IMPACTS_FILE)
    }

    #[must_use]
    pub fn fluctuations_file(&self) -> PathBuf {
        self.root.join(FLUCTUATIONS_FILE)
    }

    #[must_use]
    pub fn checkpoint_dir(&self) -> PathBuf {
        self.root.join(CHECKPOINT_DIR)
    }

    /// The checkpoint of `step`.
    #[must_use]
    pub fn checkpoint_file(&self, step: u64) -> PathBuf {
        self.checkpoint_dir().join(riser_checkpoints::file_name(step))
    }

    #[must_use]
    pub fn snapshot_dir(&self) -> PathBuf {
        self.root.join(SNAPSHOT_DIR)
    }

    /// The name of the VTK snapshot of `what` ("particles" or "gas") at `step`, in
    /// [`Self::snapshot_dir`]; `extension` is the VTK XML kind (`vtu`, `vti`).
    #[must_use]
    pub fn snapshot_name(what: &str, step: u64, extension: &str) -> String {
        format!("{what}-{step:012}.{extension}")
    }

    /// The ParaView collection of `what`'s snapshots, each with its simulated time.
    #[must_use]
    pub fn collection_file(&self, what: &str) -> PathBuf {
        self.snapshot_dir().join(format!("{what}.pvd"))
    }

    #[must_use]
    pub fn lock_file(&self) -> PathBuf {
        self.root.join(LOCK_FILE)
    }

    /// The scene the run started with: what an edited `scene.toml` or a `--scene` is
    /// compared with.
    #[must_use]
    pub fn original_scene_file(&self) -> PathBuf {
        self.root.join(ORIGINAL_SCENE_FILE)
    }

    /// The run's own scene: the original copy, or `scene.toml` for runs written before
    /// the copy existed.
    #[must_use]
    pub fn own_scene_file(&self) -> PathBuf {
        let original = self.original_scene_file();
        if original.is_file() {
            original
        } else {
            self.scene_file()
        }
    }

    /// Whether the directory holds a run (a scene, a `timeseries.csv` or a
    /// `checkpoints/` folder; other files, and the lock, do not count).
    #[must_use]
    pub fn holds_run(&self) -> bool {
        [self.scene_file(), self.original_scene_file(), self.series_file(), self.checkpoint_dir()]
            .iter()
            .any(|p| p.exists())
    }

    /// Takes the directory for this process (creating it), or names the process that
    /// holds it.
    pub fn lock(&self) -> Result<RunLock, RunError> {
        let failed = |path: PathBuf| move |error| RunError::Io { path, error };
        std::fs::create_dir_all(&self.root).map_err(failed(self.root.clone()))?;
        let path = self.lock_file();
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&path)
            .map_err(failed(path.clone()))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                return Err(RunError::Locked { dir: self.root.clone(), holder: holder.trim().to_owned() });
            }
            Err(std::fs::TryLockError::Error(error)) => return Err(RunError::Io { path, error }),
        }
        file.set_len(0).map_err(failed(path.clone()))?;
        file.write_all(format!("{}\n", std::process::id()).as_bytes()).map_err(failed(path))?;
        Ok(RunLock { _file: file })
    }

    /// Deletes the run's files (`--overwrite`): the scenes, the time series, the
    /// histograms, `checkpoints/`, `snapshots/` and `figures/`. Other files are left
    /// alone; the caller holds the lock.
    pub fn clear(&self, _lock: &RunLock) -> Result<(), RunError> {
        let files = [
            self.scene_file(),
            self.original_scene_file(),
            self.series_file(),
            self.impacts_file(),
            self.fluctuations_file(),
        ];
        let folders = [self.checkpoint_dir(), self.snapshot_dir(), self.root.join("figures")];
        for path in files {
            match std::fs::remove_file(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(RunError::Io { path, error: e }),
                _ => {}
            }
        }
        for path in folders {
            match std::fs::remove_dir_all(&path) {
                Err(e) if e.kind() != std::io::ErrorKind::NotFound => return Err(RunError::Io { path, error: e }),
                _ => {}
            }
        }
        Ok(())
    }

    /// Creates the directory and its checkpoint folder.
    pub fn create(&self) -> std::io::Result<()> {
        std::fs::create_dir_all(self.checkpoint_dir())
    }

    /// The checkpoint files, newest first (by step in the name; none opened).
    pub fn checkpoints_newest_first(&self) -> Result<Vec<PathBuf>, CheckpointError> {
        let mut files = riser_checkpoints::list(&self.checkpoint_dir())?;
        files.reverse();
        Ok(files)
    }

    /// The newest checkpoint of the run that opens.
    pub fn newest_checkpoint(&self) -> Result<Newest, CheckpointError> {
        Self::newest_in(&self.checkpoint_dir())
    }
}
