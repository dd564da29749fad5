//! Everything tripsph reads and writes: scenes (RON, with spanned diagnostics), snapshots,
//! VTU/PVD collections for ParaView, CSV diagnostics, PNG pictures and atomic checkpoints.
//!
//! It depends on `tripsph-projection` (for the state it serialises) and `tripsph-multiphase-tension`
//! (the tension model a scene names), and below. It holds no physics of its own: it turns files
//! into solver inputs and solver state into files, atomically, and joins the tension model to the
//! projection step's interface-force hook ([`SurfaceTension`]), the one place that knows both.
//!
//! It holds state files, scenes ([`Scene`]) and the run folder with its checkpoints and lock
//! ([`run`]); the file formats themselves (atomic replacement, [`Snapshot`]s, VTU/PVD, CSV, PNG)
//! are `tripsph-formats`, re-exported here, with [`SnapshotOfState`] to picture a particle state.
//!
//! A run's outputs, in short:
//!
//! ```
//! use tripsph_io::{CsvWriter, Encoding, Field, Snapshot, VtuSeries};
//! # fn main() -> Result<(), tripsph_io::Error> {
//! # let dir = std::env::temp_dir().join(format!("tripsph-io-doc-{}", std::process::id()));
//! let mut series = VtuSeries::create(&dir, "lens", Encoding::Binary)?; // dir/lens.pvd
//! let mut diagnostics = CsvWriter::create(dir.join("diagnostics.csv"), &["time", "kinetic_energy"])?;
//! let snapshot = Snapshot::new(0.5, 10, vec![[0.0, 0.0], [0.1, 0.0]], vec![])?
//!     .with(Field::scalar("pressure", vec![1.0, 2.0]))?;
//! series.write(&snapshot)?; // dir/lens_00000010.vtu, then dir/lens.pvd rewritten
//! diagnostics.write_row(&[0.5, 1.25e-3])?;
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok(())
//! # }
//! ```

#![forbid(unsafe_code)]
// A scene error carries the scene's text for its label; it is built once, when a run cannot
// start, so its size costs nothing that matters.
#![allow(clippy::result_large_err)]

mod folder;
mod rows;
pub mod run;
pub mod scene;
pub mod state_file;
mod state_snapshot;
mod tension;

// The file formats live in `tripsph-formats`; they are re-exported under their old paths.
pub use tripsph_formats::{
    CsvWriter, Encoding, Error, Field, FieldValues, Pvd, PvdEntry, Result, Snapshot, VtuSeries, atomic, csv,
    picture, snapshot, vtk, write_atomic, write_atomic_with, write_vtu, write_vtu_to,
};
/// The error type of every file this crate reads or writes (of `tripsph-formats`).
pub(crate) mod error {
    pub use tripsph_formats::{Error, Result};
}
pub use scene::{Scene, SceneError, SceneSetup};
pub use state_file::StateFile;
pub use state_snapshot::SnapshotOfState;
pub use tension::SurfaceTension;
