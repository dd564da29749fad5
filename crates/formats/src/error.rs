//! The crate's one error type. Every variant names the file involved (when there is one) and
//! says what the user can do about it, because these errors end up in front of someone whose run
//! just stopped, not in front of the programmer who wrote the call.

use std::path::PathBuf;

/// Result of every fallible operation in this crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Everything that can go wrong while writing outputs.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// The operating system refused a read, write, fsync or rename.
    #[error(
        "cannot write {}: {source}; check that the directory exists, is writable and that the disk is not full",
        path.display()
    )]
    Io {
        /// The file being written (the final target, not the temporary file).
        path: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },

    /// A file could not be read.
    #[error("cannot read {}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// What the operating system reported.
        #[source]
        source: std::io::Error,
    },

    /// A symbolic link sits where an output file goes; writing through it would overwrite a file
    /// elsewhere that tripsph did not write.
    #[error(
        "{} is a symbolic link; tripsph does not write through links: remove the link, or choose another --out",
        path.display()
    )]
    Link {
        /// The link.
        path: PathBuf,
    },

    /// A file's contents are not what they should be.
    #[error("{0}")]
    Format(String),

    /// The path cannot name a file (empty, or ends in `..` or `/`).
    #[error("{} does not name a file; give a path that ends in a file name", path.display())]
    NotAFilePath {
        /// The path as given.
        path: PathBuf,
    },

    /// A snapshot field does not have one value per point.
    #[error(
        "snapshot field `{name}` has {actual} values but the snapshot has {expected} points; give exactly one value per point"
    )]
    FieldLength {
        /// Name of the offending field.
        name: String,
        /// Number of points.
        expected: usize,
        /// Number of values given.
        actual: usize,
    },

    /// Two snapshot fields share a name, or a name is empty; ParaView would show only one of them.
    #[error(
        "snapshot field name `{name}` is empty or used twice; give every field a distinct, non-empty name"
    )]
    FieldName {
        /// The offending name.
        name: String,
    },

    /// A particle state's arrays disagree with each other (e.g. `phase.len() != n_fluid`).
    #[error("particle state is inconsistent: {what}; this is a bug in whatever built the state")]
    InconsistentState {
        /// Which arrays disagree and how.
        what: String,
    },

    /// A CSV column name would break the file's structure.
    #[error(
        "{}: column name `{name}` is empty, repeated, or contains a comma, quote or line break; choose a plain name",
        path.display()
    )]
    ColumnName {
        /// The CSV file.
        path: PathBuf,
        /// The offending name.
        name: String,
    },

    /// A CSV row does not match the header.
    #[error(
        "{}: row has {actual} values but the header has {expected} columns; pass one value per column",
        path.display()
    )]
    RowLength {
        /// The CSV file.
        path: PathBuf,
        /// Number of columns in the header.
        expected: usize,
        /// Number of values in the rejected row.
        actual: usize,
    },
}

impl Error {
    /// Wraps an I/O error with the file it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }
}
