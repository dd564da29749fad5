//! The files a particle simulation writes, apart from the simulation: atomic file replacement
//! ([`write_atomic`]), format-neutral [`Snapshot`]s of points with named fields, VTU files and
//! PVD collections for ParaView ([`VtuSeries`]), CSV time series ([`CsvWriter`]) and PNG
//! pictures of particles and of time series ([`picture`]).
//!
//! It knows nothing of SPH: a snapshot is positions and arrays, a CSV is named columns of
//! numbers. Every file is replaced atomically (written beside, synced, renamed), so a process
//! stopped at any moment leaves either the old file or the new one, and no writer follows a
//! symbolic link planted at its file's name.
//!
//! ```
//! use tripsph_formats::{CsvWriter, Encoding, Field, Snapshot, VtuSeries};
//! # fn main() -> Result<(), tripsph_formats::Error> {
//! # let dir = std::env::temp_dir().join(format!("tripsph-formats-doc-{}", std::process::id()));
//! let mut series = VtuSeries::create(&dir, "drop", Encoding::Binary)?; // dir/drop.pvd
//! let mut rows = CsvWriter::create(dir.join("energy.csv"), &["time", "kinetic_energy"])?;
//! let snapshot = Snapshot::new(0.5, 10, vec![[0.0, 0.0], [0.1, 0.0]], vec![])?
//!     .with(Field::scalar("pressure", vec![1.0, 2.0]))?;
//! series.write(&snapshot)?; // dir/drop_00000010.vtu, then dir/drop.pvd rewritten
//! rows.write_row(&[0.5, 1.25e-3])?;
//! # std::fs::remove_dir_all(&dir).ok();
//! # Ok(())
//! # }
//! ```

#![forbid(unsafe_code)]

pub mod atomic;
pub mod csv;
mod error;
pub mod picture;
pub mod snapshot;
pub mod vtk;

pub use atomic::{write_atomic, write_atomic_with};
pub use csv::CsvWriter;
pub use error::{Error, Result};
pub use snapshot::{Field, FieldValues, Snapshot};
pub use vtk::{Encoding, Pvd, PvdEntry, VtuSeries, write_vtu, write_vtu_to};
