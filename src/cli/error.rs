//! The command line's errors, typed, and the exit status each maps to.

use riser::figures::FigureError;
use riser::run::report::ReportError;
use riser::run::RunError;
use riser::scene::SceneError;
use riser::sim::SimError;
use riser::studies::breakage::BreakageError;
use riser_checkpoints::CheckpointError;
use std::fmt;
use std::path::PathBuf;
use std::process::ExitCode;

/// Why a command did not finish its work.
#[derive(Debug)]
pub enum CliError {
    /// A run stopped cleanly by SIGINT or SIGTERM after writing its checkpoint: exit 130,
    /// as a shell reports an interrupted command, with nothing more to say.
    Interrupted,
    /// Standard output was closed by its reader (`riser inspect DIR | head`): the reader
    /// has what it wanted, so the command ends quietly with exit 0.
    ClosedStdout,
    /// The arguments cannot be used (before any work): exit 2, like clap's own errors.
    Usage(String),
    /// An argument outside its valid range; the message names it and what is valid.
    Argument(String),
    /// A scene that cannot be read or is invalid; `origin` (a path, or "built-in scene")
    /// prefixes the message when the error does not name it itself.
    Scene {
        origin: Option<String>,
        error: SceneError,
    },
    /// The scene's time step is refused before running (`--force` skips this).
    Refused(String),
    Run(RunError),
    Sim(SimError),
    Breakage(BreakageError),
    Checkpoint(CheckpointError),
    Report(ReportError),
    Figure(FigureError),
    Io {
        path: PathBuf,
        error: std::io::Error,
    },
    /// Members of a sweep failed (each was reported on its own line).
    SweepFailed {
        failed: usize,
        total: usize,
    },
}

impl CliError {
    /// The process exit status.
    #[must_use]
    pub fn exit_code(&self) -> ExitCode {
        match self {
            Self::Interrupted | Self::Run(RunError::Interrupted) => ExitCode::from(130),
            Self::ClosedStdout => ExitCode::SUCCESS,
            Self::Usage(_) => ExitCode::from(2),
            _ => ExitCode::FAILURE,
        }
    }

    /// The error of a write to standard output.
    #[must_use]
    pub fn stdout(error: std::io::Error) -> Self {
        if error.kind() == std::io::ErrorKind::BrokenPipe {
            Self::ClosedStdout
        } else {
            Self::Io { path: PathBuf::from("<standard output>"), error }
        }
    }

    /// `riser`'s own error for writing `path`.
    pub fn io(path: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + '_ {
        move |error| Self::Io { path: path.to_path_buf(), error }
    }
}

impl fmt::Display for CliError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Interrupted => write!(f, "interrupted"),
            Self::ClosedStdout => write!(f, "standard output closed"),
            Self::Usage(m) | Self::Argument(m) | Self::Refused(m) => write!(f, "{m}"),
            Self::Scene { origin: Some(origin), error } => write!(f, "{origin}: {error}"),
            Self::Scene { origin: None, error } => write!(f, "{error}"),
            Self::Run(e) => write!(f, "{e}"),
            Self::Sim(e) => write!(f, "{e}"),
            Self::Breakage(e) => write!(f, "{e}"),
            Self::Checkpoint(e) => write!(f, "{e}"),
            Self::Report(e) => write!(f, "{e}"),
            Self::Figure(e) => write!(f, "{e}"),
            Self::Io { path, error } => write!(f, "{}: {error}", path.display()),
            Self::SweepFailed { failed, total } => write!(f, "{failed} of {total} runs failed"),
        }
    }
}

impl std::error::Error for CliError {}

macro_rules! from_error {
    ($($variant:ident($error:ty)),* $(,)?) => {
        $(impl From<$error> for CliError {
            fn from(e: $error) -> Self {
                Self::$variant(e)
            }
        })*
    };
}

from_error!(
    Run(RunError),
    Sim(SimError),
    Breakage(BreakageError),
    Checkpoint(CheckpointError),
    Report(ReportError),
    Figure(FigureError),
);

impl From<SceneError> for CliError {
    fn from(error: SceneError) -> Self {
        Self::Scene { origin: None, error }
    }
}
