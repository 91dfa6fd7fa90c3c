//! riser-checkpoints: a durable, validated, zero-copy container for one rkyv archive.
//!
//! It knows nothing about physics. A checkpoint file is
//!
//! ```text
//! offset  size  field
//!      0     8  magic "RISERCKP"
//!      8     4  format version (u32 LE): this container's layout
//!     12     4  schema version (u32 LE): the payload type's layout, set by the caller
//!     16     8  scene hash (u64 LE): identifies the physics the payload belongs to
//!     24     8  step (u64 LE)
//!     32     8  simulated time (f64 LE)
//!     40     8  payload length in bytes (u64 LE)
//!     48     8  xxh3-64 of the payload
//!     56     8  xxh3-64 of bytes 0..56 (the header itself)
//!     64     -  the rkyv payload (16-byte aligned, as rkyv needs)
//! ```
//!
//! Writes go to a temporary file in the same directory, which is synced, renamed over
//! the target and followed by a sync of the directory ([`write_atomically`], which riser
//! uses for every file it writes whole), so a checkpoint on disk is either complete or
//! absent. Opening maps the file and trusts no byte before the
//! magic, versions, both checksums and rkyv's own validation have passed.

use std::fmt;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};

pub use rkyv;

/// First bytes of every checkpoint.
pub const MAGIC: [u8; 8] = *b"RISERCKP";
/// The container layout this crate writes and reads.
pub const FORMAT_VERSION: u32 = 1;
/// Bytes before the payload.
pub const HEADER_LEN: usize = 64;
/// File name extension of checkpoints.
pub const EXTENSION: &str = "rkyv";

/// What the caller says about a payload.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Meta {
    /// Version of the payload type's layout.
    pub schema_version: u32,
    /// Hash of the physics the payload belongs to.
    pub scene_hash: u64,
    pub step: u64,
    pub time: f64,
}

/// Why a checkpoint could not be written or opened. `NotAFile`: a FIFO, a device or a
/// directory, never opened, so never waited on. `Refused`: checksums and archive are
/// valid but the reader refuses the content (what it means is the reader's business;
/// `reason` names the field and the value).
#[derive(Debug)]
pub enum CheckpointError {
    Io { path: PathBuf, error: std::io::Error },
    TooShort { path: PathBuf, len: u64 },
    BadMagic { path: PathBuf },
    FutureFormat { path: PathBuf, found: u32 },
    UnknownFormat { path: PathBuf, found: u32 },
    HeaderChecksum { path: PathBuf },
    Truncated { path: PathBuf, expected: u64, found: u64 },
    PayloadChecksum { path: PathBuf },
    WrongSchema { path: PathBuf, found: u32, expected: u32 },
    Invalid { path: PathBuf, reason: String },
    NotAFile { path: PathBuf },
    Refused { path: PathBuf, reason: String },
}

impl fmt::Display for CheckpointError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Io { path, error } => write!(f, "checkpoint {}: {error}", path.display()),
            Self::TooShort { path, len } => {
                write!(f, "checkpoint {} is {len} bytes, shorter than its {HEADER_LEN}-byte header: truncated", path.display())
            }
            Self::BadMagic { path } => write!(f, "{} is not a riser checkpoint (wrong magic bytes)", path.display()),
            Self::FutureFormat { path, found } => write!(
                f,
                "checkpoint {} has container format {found}, newer than this riser's {FORMAT_VERSION}: use a newer riser",
                path.display()
            ),
            Self::UnknownFormat { path, found } => {
                write!(f, "checkpoint {} has unknown container format {found} (this riser reads {FORMAT_VERSION})", path.display())
            }
            Self::HeaderChecksum { path } => write!(f, "checkpoint {} has a corrupt header (checksum mismatch)", path.display()),
            Self::Truncated { path, expected, found } => write!(
                f,
                "checkpoint {} is truncated or padded: header says {expected} payload bytes, file holds {found}",
                path.display()
            ),
            Self::PayloadChecksum { path } => write!(f, "checkpoint {} is corrupt (payload checksum mismatch)", path.display()),
            Self::WrongSchema { path, found, expected } => write!(
                f,
                "checkpoint {} holds state schema {found}, this riser reads schema {expected}",
                path.display()
            ),
            Self::Invalid { path, reason } => write!(f, "checkpoint {} fails archive validation: {reason}", path.display()),
            Self::NotAFile { path } => write!(f, "{} is not a regular file, so not a checkpoint", path.display()),
            Self::Refused { path, reason } => write!(f, "checkpoint {} holds an impossible state: {reason}", path.display()),
        }
    }
}

impl std::error::Error for CheckpointError {}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> CheckpointError + '_ {
    move |error| CheckpointError::Io { path: path.to_path_buf(), error }
}

/// The 64 header bytes for `meta` and `payload`.
#[must_use]
pub fn header(meta: &Meta, payload: &[u8]) -> [u8; HEADER_LEN] {
    let mut h = [0u8; HEADER_LEN];
    h[0..8].copy_from_slice(&MAGIC);
    h[8..12].copy_from_slice(&FORMAT_VERSION.to_le_bytes());
    h[12..16].copy_from_slice(&meta.schema_version.to_le_bytes());
    h[16..24].copy_from_slice(&meta.scene_hash.to_le_bytes());
    h[24..32].copy_from_slice(&meta.step.to_le_bytes());
    h[32..40].copy_from_slice(&meta.time.to_le_bytes());
    h[40..48].copy_from_slice(&(payload.len() as u64).to_le_bytes());
    h[48..56].copy_from_slice(&xxhash_rust::xxh3::xxh3_64(payload).to_le_bytes());
    let own = xxhash_rust::xxh3::xxh3_64(&h[..56]);
    h[56..64].copy_from_slice(&own.to_le_bytes());
    h
}

/// Writes a checkpoint atomically (see [`write_atomically`]).
pub fn write(path: &Path, meta: &Meta, payload: &[u8]) -> Result<(), CheckpointError> {
    write_atomically(path, |file| {
        file.write_all(&header(meta, payload))?;
        file.write_all(payload)
    })
    .map_err(|e| CheckpointError::Io { path: e.path, error: e.error })
}

/// A file write that failed: the file the failing operation touched (the temporary
/// file, the target or its directory) and the error.
#[derive(Debug)]
pub struct WriteError {
    pub path: PathBuf,
    pub error: std::io::Error,
}

impl fmt::Display for WriteError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.path.display(), self.error)
    }
}

impl std::error::Error for WriteError {}

impl From<WriteError> for std::io::Error {
    /// The error with the file named in its message, its kind kept.
    fn from(e: WriteError) -> Self {
        std::io::Error::new(e.error.kind(), e.to_string())
    }
}

/// Writes `path` atomically, the one way every file of riser is written whole: `body`
/// writes into a temporary file in the same directory (unique per process and call, so
/// concurrent writers never share one), which is synced, renamed over `path`, and
/// followed by a sync of the directory, so the rename itself survives a crash. A reader
/// (or a crash) only ever sees the whole old file or the whole new one; on failure the
/// temporary file is removed.
pub fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut std::io::BufWriter<File>) -> std::io::Result<()>,
) -> Result<(), WriteError> {
    let failed = |p: &Path| {
        let p = p.to_path_buf();
        move |error| WriteError { path: p, error }
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    let Some(name) = path.file_name().map(|n| n.to_string_lossy().into_owned()) else {
        let error = std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path");
        return Err(WriteError { path: path.to_path_buf(), error });
    };
    static WRITES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let serial = WRITES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp-{}-{serial}", std::process::id()));
    let result = (|| {
        let file = OpenOptions::new().write(true).create(true).truncate(true).open(&tmp).map_err(failed(&tmp))?;
        let mut writer = std::io::BufWriter::new(file);
        body(&mut writer).map_err(failed(&tmp))?;
        let file = writer.into_inner().map_err(|e| failed(&tmp)(e.into_error()))?;
        file.sync_all().map_err(failed(&tmp))?;
        fs::rename(&tmp, path).map_err(failed(path))?;
        File::open(dir).and_then(|d| d.sync_all()).map_err(failed(dir))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

/// An opened, verified checkpoint, mapped read-only.
pub struct Checkpoint {
    path: PathBuf,
    map: memmap2::Mmap,
    meta: Meta,
}

impl fmt::Debug for Checkpoint {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Checkpoint").field("path", &self.path).field("meta", &self.meta).finish_non_exhaustive()
    }
}

fn u32_at(b: &[u8], at: usize) -> u32 {
    u32::from_le_bytes(b[at..at + 4].try_into().expect("4 bytes"))
}

fn u64_at(b: &[u8], at: usize) -> u64 {
    u64::from_le_bytes(b[at..at + 8].try_into().expect("8 bytes"))
}

impl Checkpoint {
    /// Maps `path` and verifies magic, format version, header checksum, length and
    /// payload checksum. The payload's rkyv validation is `access`'s job.
    pub fn open(path: &Path) -> Result<Self, CheckpointError> {
        // Opening a FIFO blocks until a writer comes: look before opening, and look again
        // at what was opened.
        if !fs::metadata(path).map_err(io(path))?.is_file() {
            return Err(CheckpointError::NotAFile { path: path.to_path_buf() });
        }
        let file = File::open(path).map_err(io(path))?;
        if !file.metadata().map_err(io(path))?.is_file() {
            return Err(CheckpointError::NotAFile { path: path.to_path_buf() });
        }
        // SAFETY: the map is read-only and private to this process. riser never
        // modifies a checkpoint in place (it writes a new file and renames it), so the
        // bytes cannot change under the map unless something outside riser truncates
        // or rewrites the file, which the documentation warns against.
        #[allow(unsafe_code)]
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(io(path))?;
        let path = path.to_path_buf();
        let bytes: &[u8] = &map;
        if bytes.len() < HEADER_LEN {
            return Err(CheckpointError::TooShort { path, len: bytes.len() as u64 });
        }
        if bytes[0..8] != MAGIC {
            return Err(CheckpointError::BadMagic { path });
        }
        let format = u32_at(bytes, 8);
        if xxhash_rust::xxh3::xxh3_64(&bytes[..56]) != u64_at(bytes, 56) {
            return Err(CheckpointError::HeaderChecksum { path });
        }
        if format > FORMAT_VERSION {
            return Err(CheckpointError::FutureFormat { path, found: format });
        }
        if format != FORMAT_VERSION {
            return Err(CheckpointError::UnknownFormat { path, found: format });
        }
        let expected = u64_at(bytes, 40);
        let found = (bytes.len() - HEADER_LEN) as u64;
        if expected != found {
            return Err(CheckpointError::Truncated { path, expected, found });
        }
        if xxhash_rust::xxh3::xxh3_64(&bytes[HEADER_LEN..]) != u64_at(bytes, 48) {
            return Err(CheckpointError::PayloadChecksum { path });
        }
        let meta = Meta {
            schema_version: u32_at(bytes, 12),
            scene_hash: u64_at(bytes, 16),
            step: u64_at(bytes, 24),
            time: f64::from_bits(u64_at(bytes, 32)),
        };
        Ok(Self { path, map, meta })
    }

    /// What the header says.
    #[must_use]
    pub fn meta(&self) -> &Meta {
        &self.meta
    }

    /// The file this was opened from.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The payload bytes (checksum verified, not yet validated as an archive).
    #[must_use]
    pub fn payload(&self) -> &[u8] {
        &self.map[HEADER_LEN..]
    }

    /// Checks the schema version, validates the payload as an archived `T` with rkyv's
    /// bytecheck and returns it, zero-copy.
    pub fn access<T>(&self, schema_version: u32) -> Result<&T, CheckpointError>
    where
        T: rkyv::Portable
            + for<'a> rkyv::bytecheck::CheckBytes<rkyv::api::high::HighValidator<'a, rkyv::rancor::Error>>,
    {
        if self.meta.schema_version != schema_version {
            return Err(CheckpointError::WrongSchema {
                path: self.path.clone(),
                found: self.meta.schema_version,
                expected: schema_version,
            });
        }
        rkyv::access::<T, rkyv::rancor::Error>(self.payload())
            .map_err(|e| CheckpointError::Invalid { path: self.path.clone(), reason: e.to_string() })
    }
}

/// The file name of the checkpoint at `step`: zero-padded so names sort by step.
#[must_use]
pub fn file_name(step: u64) -> String {
    format!("checkpoint-{step:020}.{EXTENSION}")
}

/// Checkpoint files in `dir`, oldest first (by the step in their names). Temporary
/// files of interrupted writes are not listed.
pub fn list(dir: &Path) -> Result<Vec<PathBuf>, CheckpointError> {
    let mut found: Vec<(u64, PathBuf)> = Vec::new();
    let entries = match fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(CheckpointError::Io { path: dir.to_path_buf(), error: e }),
    };
    for entry in entries {
        let entry = entry.map_err(io(dir))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let step = name
            .strip_prefix("checkpoint-")
            .and_then(|rest| rest.strip_suffix(&format!(".{EXTENSION}")))
            .and_then(|digits| digits.parse::<u64>().ok());
        if let Some(step) = step {
            found.push((step, entry.path()));
        }
    }
    found.sort();
    Ok(found.into_iter().map(|(_, p)| p).collect())
}

/// Keeps the newest `keep` checkpoints in `dir` (at least one) and deletes the rest,
/// but never deletes the newest one that opens and verifies. Removes leftover
/// temporary files of interrupted writes, except this process's own.
pub fn rotate(dir: &Path, keep: usize) -> Result<(), CheckpointError> {
    let all = list(dir)?;
    let newest_valid = all.iter().rev().find(|p| Checkpoint::open(p).is_ok()).cloned();
    let keep = keep.max(1);
    for path in all.iter().take(all.len().saturating_sub(keep)) {
        if Some(path) != newest_valid.as_ref() {
            fs::remove_file(path).map_err(io(path))?;
        }
    }
    if let Ok(entries) = fs::read_dir(dir) {
        let own = format!(".tmp-{}-", std::process::id());
        for entry in entries.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.starts_with(".checkpoint-") && name.contains(".tmp-") && !name.contains(&own) {
                let _ = fs::remove_file(entry.path());
            }
        }
    }
    Ok(())
}

/// The newest checkpoint in `dir` that opens and verifies, and the errors of the newer
/// ones that did not (newest first), so a caller can say what it skipped.
pub fn newest_valid(dir: &Path) -> Result<(Option<Checkpoint>, Vec<CheckpointError>), CheckpointError> {
    let mut skipped = Vec::new();
    for path in list(dir)?.iter().rev() {
        match Checkpoint::open(path) {
            Ok(c) => return Ok((Some(c), skipped)),
            Err(e) => skipped.push(e),
        }
    }
    Ok((None, skipped))
}
