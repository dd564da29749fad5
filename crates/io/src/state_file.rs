//! The particle state of a run as a file: what a later scene starts from (`initial: run(...)`)
//! and the core of a checkpoint. JSON, because Rust prints every f64 with the shortest digits
//! that read back to the same bits (and serde_json, with its `float_roundtrip` feature, parses
//! them back exactly), so a reread state is bit-identical to the one written.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};
use std::path::Path;
use tripsph_projection::ParticleState;

/// Format tag of state files.
pub const STATE_FORMAT: &str = "tripsph-state";

/// A run's particles with the names of its phases.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateFile {
    /// Always [`STATE_FORMAT`].
    pub format: String,
    /// Format version (1).
    pub version: u32,
    /// Phase names, by index.
    pub phase_names: Vec<String>,
    /// The particles, walls included.
    pub state: ParticleState,
}

impl StateFile {
    /// A state file for `state` with these phase names.
    pub fn new(phase_names: Vec<String>, state: ParticleState) -> Self {
        Self { format: STATE_FORMAT.into(), version: 1, phase_names, state }
    }

    /// Writes atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let bytes = serde_json::to_vec(self).map_err(|e| Error::Format(e.to_string()))?;
        crate::write_atomic(path, &bytes)
    }

    /// Checks the particles against each other and against the phase names
    /// ([`ParticleState::check_consistent`]); `path` is named in the error.
    pub fn check(&self, path: &Path) -> Result<()> {
        self.state.check_consistent(self.phase_names.len()).map_err(|what| {
            Error::Format(format!(
                "{}: {what}, so the file is damaged or was not written by tripsph; use another file, or rerun the scene that wrote it",
                path.display()
            ))
        })
    }

    /// Reads and checks the format tag and the particles ([`StateFile::check`]).
    pub fn read(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|source| Error::Read { path: path.to_path_buf(), source })?;
        let file: Self = serde_json::from_slice(&bytes)
            .map_err(|e| Error::Format(format!("{} is not a tripsph state file: {e}", path.display())))?;
        if file.format != STATE_FORMAT {
            return Err(Error::Format(format!(
                "{} has format `{}`, not `{STATE_FORMAT}`",
                path.display(),
                file.format
            )));
        }
        file.check(path)?;
        Ok(file)
    }
}
