//! Errors of c3d-io. Every error names the file it is about, so the CLI can
//! print `error: <path>: <reason>` on one line.

use std::fmt;
use std::path::{Path, PathBuf};

use c3d_core::MeshError;

use crate::pointcache::Precision;

/// An error about one file: its path and what is wrong with it.
#[derive(Debug, thiserror::Error)]
#[error("{}: {kind}", path.display())]
pub struct Error {
    pub path: PathBuf,
    // Not a `#[source]`: the message already includes it, and a cause chain
    // would print it twice.
    pub kind: ErrorKind,
}

impl Error {
    pub fn new(path: impl AsRef<Path>, kind: impl Into<ErrorKind>) -> Self {
        Self { path: path.as_ref().to_path_buf(), kind: kind.into() }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Attaches a path to a path-less result.
pub(crate) trait AtPath<T> {
    fn at(self, path: &Path) -> Result<T>;
}

impl<T, E: Into<ErrorKind>> AtPath<T> for std::result::Result<T, E> {
    fn at(self, path: &Path) -> Result<T> {
        self.map_err(|e| Error::new(path, e))
    }
}

/// Shows a 12-byte signature with non-printable bytes escaped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Signature(pub [u8; 12]);

impl fmt::Display for Signature {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "\"{}\"", self.0.escape_ascii())
    }
}

/// What is wrong, without the path.
#[derive(Debug, thiserror::Error)]
pub enum ErrorKind {
    #[error("{0}")]
    Io(#[from] std::io::Error),
    #[error("unknown point-cache extension {0:?}: use .pc2 (f32) or .pc16 (f16)")]
    UnknownExtension(String),
    #[error("truncated header: {len} bytes, but a point cache starts with a 32-byte header")]
    HeaderTooShort { len: u64 },
    #[error("bad signature {found}, expected \"POINTCACHE2\\x00\"")]
    BadSignature { found: Signature },
    #[error("unsupported version {0}, expected 1")]
    UnsupportedVersion(i32),
    #[error("negative {field} count {value} in header")]
    NegativeCount { field: &'static str, value: i32 },
    #[error("non-finite {field} {value} in header")]
    NonFiniteHeader { field: &'static str, value: f32 },
    #[error(
        "truncated payload: {actual} bytes, but {points} points x {samples} samples in {precision} need {expected}"
    )]
    Truncated { actual: u64, expected: u64, points: u32, samples: u32, precision: Precision },
    #[error(
        "size {actual} bytes fits a {other} payload, not {precision} as the extension says (rename it to .{})",
        other.extension()
    )]
    WrongPrecision { actual: u64, precision: Precision, other: Precision },
    #[error(
        "size {actual} bytes matches neither precision: {points} points x {samples} samples need {expected} bytes as {precision}"
    )]
    SizeMismatch { actual: u64, expected: u64, points: u32, samples: u32, precision: Precision },
    #[error("frame {frame} out of range: the cache has {samples} samples (frames 0..{samples})")]
    FrameOutOfRange { frame: usize, samples: usize },
    #[error("frame {frame}, vertex {vertex}: non-finite value {value} cannot be stored")]
    NonFiniteValue { frame: usize, vertex: usize, value: f32 },
    #[error("frame {frame}, vertex {vertex}: {value} is beyond f16's finite range (|v| <= 65504)")]
    F16Overflow { frame: usize, vertex: usize, value: f32 },
    #[error("vertex count mismatch: {got} vertices are not a whole number of {points}-vertex frames")]
    PartialFrame { got: usize, points: usize },
    #[error("vertex count mismatch: {what}")]
    CountMismatch { what: String },
    #[error("too many {what}: {count} (at most {max})")]
    TooLarge { what: &'static str, count: usize, max: usize },
    #[error("line {line}: {msg}")]
    Obj { line: usize, msg: String },
    #[error(transparent)]
    Mesh(#[from] MeshError),
    #[error("{0}")]
    Format(String),
    #[error(transparent)]
    Body(#[from] c3d_core::BodyError),
}
