//! [`MeasuredError`]: every error of the readers and writers. Each variant names the file (and,
//! inside an archive, the entry), the byte offset or entry where that applies, what was found
//! and what was expected.

use std::path::PathBuf;

/// Boxed error of an underlying library (image decoder, ZIP reader, file system).
pub type BoxError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// An error of a measured-BTF reader or writer.
#[derive(Debug, thiserror::Error)]
pub enum MeasuredError {
    /// Opening, reading, writing or renaming a file failed.
    #[error("{}: cannot {action}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// What was being done ("open", "read", "write", "rename into place", ...).
        action: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The file ends before a field.
    #[error(
        "{}: truncated at byte {offset} while reading {what} ({needed} bytes needed, {available} left)",
        path.display()
    )]
    Truncated {
        /// The file.
        path: PathBuf,
        /// Byte offset of the field.
        offset: u64,
        /// The field.
        what: String,
        /// Bytes the field needs.
        needed: u64,
        /// Bytes left in the file.
        available: u64,
    },
    /// A field holds an impossible value.
    #[error("{}: {what} at byte {offset} = {found} (expected {expected})", path.display())]
    Corrupt {
        /// The file.
        path: PathBuf,
        /// Byte offset of the field.
        offset: u64,
        /// The field.
        what: String,
        /// The value read.
        found: String,
        /// What a valid file holds.
        expected: String,
    },
    /// An image set (UBO2003 ZIP or folder, UTIA folder) is inconsistent: a missing or
    /// duplicated direction, an unparsable name, images of different sizes.
    #[error("{}: entry {entry}: {found} (expected {expected})", path.display())]
    Entry {
        /// The archive or folder.
        path: PathBuf,
        /// The entry (file name inside the archive or folder).
        entry: String,
        /// What is wrong.
        found: String,
        /// What was expected.
        expected: String,
    },
    /// An image or archive could not be decoded.
    #[error("{}: entry {entry}: cannot decode {kind}: {source}", path.display())]
    Decode {
        /// The archive, folder or file.
        path: PathBuf,
        /// The entry (or the file name).
        entry: String,
        /// "JPEG", "PNG", "EXR", "ZIP".
        kind: &'static str,
        /// The library's error.
        #[source]
        source: BoxError,
    },
    /// A load option or a writer argument is out of range.
    #[error("invalid {what}: {found} (expected {expected})")]
    Invalid {
        /// The option or argument.
        what: &'static str,
        /// The value given.
        found: String,
        /// The accepted range.
        expected: String,
    },
    /// A plan needs more memory than the caller allows.
    #[error(
        "plan needs {needed} bytes ({}) of memory (expected at most {limit} bytes; crop, subsample or select fewer directions)",
        human_bytes(*needed)
    )]
    TooLarge {
        /// Bytes the plan needs.
        needed: u64,
        /// The limit.
        limit: u64,
    },
    /// An image read or write of btf-core failed (names the file).
    #[error(transparent)]
    Image(#[from] btf_core::IoError),
    /// A factorization failed in the writer.
    #[error("factorizing {what}: {source}")]
    Factorization {
        /// Which matrix.
        what: String,
        /// The cause.
        #[source]
        source: codec_pca_view::linalg::LinalgError,
    },
}

/// Result alias of the crate.
pub type Result<T, E = MeasuredError> = std::result::Result<T, E>;

/// `n` bytes as a short human-readable text (`"1.50 GiB"`).
pub fn human_bytes(n: u64) -> String {
    const UNITS: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut x = n as f64;
    let mut u = 0;
    while x >= 1024.0 && u + 1 < UNITS.len() {
        x /= 1024.0;
        u += 1;
    }
    format!("{x:.2} {}", UNITS[u])
}

impl MeasuredError {
    /// An [`MeasuredError::Io`] on `path`.
    pub fn io(path: impl Into<PathBuf>, action: impl Into<String>, source: std::io::Error) -> Self {
        MeasuredError::Io {
            path: path.into(),
            action: action.into(),
            source,
        }
    }

    /// An [`MeasuredError::Entry`].
    pub fn entry(
        path: impl Into<PathBuf>,
        entry: impl Into<String>,
        found: impl Into<String>,
        expected: impl Into<String>,
    ) -> Self {
        MeasuredError::Entry {
            path: path.into(),
            entry: entry.into(),
            found: found.into(),
            expected: expected.into(),
        }
    }

    /// An [`MeasuredError::Invalid`].
    pub fn invalid(what: &'static str, found: impl ToString, expected: impl ToString) -> Self {
        MeasuredError::Invalid {
            what,
            found: found.to_string(),
            expected: expected.to_string(),
        }
    }
}
