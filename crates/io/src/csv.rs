//! Time series of diagnostics (kinetic energy, interface length, solver iterations) as CSV: a
//! header fixed at creation and one row per call.
//!
//! Each row is formatted in full and handed to the operating system in one `write` before the
//! call returns (no user-space buffer), so a crash or a kill loses at most the row being written
//! and a plotting script can follow the file while the run goes on. Rows are not fsynced: that
//! would cost a disk flush per step to guard only against power loss.
//!
//! Numbers use Rust's `{:e}` formatting: the shortest digits that round-trip to the same `f64`
//! (e.g. `1.25e-3`), and `NaN`, `inf`, `-inf` for non-finite values, which Python, NumPy and pandas
//! all parse; a run that is diverging is exactly when the diagnostics matter.

use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// An open CSV time series with a fixed set of columns.
#[derive(Debug)]
pub struct CsvWriter {
    path: PathBuf,
    file: File,
    columns: usize,
    line: String,
}

impl CsvWriter {
    /// Creates (or truncates) `path` and writes the header line.
    ///
    /// Column names must be non-empty, distinct, and free of commas, quotes and line breaks, so
    /// the file needs no quoting and any CSV reader splits it the same way.
    pub fn create(path: impl Into<PathBuf>, columns: &[&str]) -> Result<Self> {
        let path = path.into();
        for (i, name) in columns.iter().enumerate() {
            let bad_char = name.contains([',', '"', '\n', '\r']);
            if name.is_empty() || bad_char || columns[..i].contains(name) {
                return Err(Error::ColumnName { path, name: (*name).to_owned() });
            }
        }
        let mut file = File::create(&path).map_err(|e| Error::io(&path, e))?;
        let header = columns.join(",") + "\n";
        file.write_all(header.as_bytes()).map_err(|e| Error::io(&path, e))?;
        Ok(Self { path, file, columns: columns.len(), line: String::new() })
    }

    /// Appends one row; fails without writing anything if `row` does not have one value per column.
    pub fn write_row(&mut self, row: &[f64]) -> Result<()> {
        if row.len() != self.columns {
            return Err(Error::RowLength {
                path: self.path.clone(),
                expected: self.columns,
                actual: row.len(),
            });
        }
        self.line.clear();
        for (i, x) in row.iter().enumerate() {
            if i > 0 {
                self.line.push(',');
            }
            // Writing into a String cannot fail.
            let _ = std::fmt::Write::write_fmt(&mut self.line, format_args!("{x:e}"));
        }
        self.line.push('\n');
        self.file.write_all(self.line.as_bytes()).map_err(|e| Error::io(&self.path, e))
    }

    /// Number of columns.
    pub fn columns(&self) -> usize {
        self.columns
    }

    /// The file being written.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn shortest_exponent_form_round_trips() {
        for x in [0.1, 1.0 / 3.0, -2.5e-300, 1e300, f64::MIN_POSITIVE, 0.0, -0.0] {
            let s = format!("{x:e}");
            assert_eq!(s.parse::<f64>().map(f64::to_bits), Ok(x.to_bits()), "{s}");
        }
    }
}
