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
    /// The file opened for appending; `None` after [`CsvWriter::resume`] until the first row.
    file: Option<File>,
    /// What a resumed series replaces the file with when its first row comes (header and kept
    /// rows), so that a resume that fails before it writes anything leaves the file as it was.
    pending: Option<String>,
    columns: usize,
    line: String,
}

impl CsvWriter {
    /// Creates (or truncates) `path` and writes the header line. A symbolic link at `path` is
    /// refused ([`Error::Link`]), never followed.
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
        // A link at the file's name is refused, not followed: it would overwrite its target.
        let mut file = crate::atomic::open_for_writing(
            std::fs::OpenOptions::new().write(true).create(true).truncate(true),
            &path,
        )?;
        let header = columns.join(",") + "\n";
        file.write_all(header.as_bytes()).map_err(|e| Error::io(&path, e))?;
        Ok(Self { path, file: Some(file), pending: None, columns: columns.len(), line: String::new() })
    }

    /// Continues the series at `path` after an interruption: keeps the first `keep` rows, drops
    /// anything after them (rows the interrupted run wrote past its last checkpoint, and a
    /// half-written last line), and appends from there. Returns the writer and the kept rows,
    /// laid out in `columns`. The file is replaced (atomically, with the first new row) only
    /// when that row is written: until then it stays as the interrupted run left it.
    ///
    /// A header that names a subset of `columns` (a run written by an earlier version, before
    /// some diagnostics existed) is upgraded: the file is rewritten with the new header and the
    /// kept rows get NaN in the new columns, so a long run can be continued by a newer build. A
    /// header with a column that `columns` lacks is refused (the series would lose data).
    pub fn resume(path: impl Into<PathBuf>, columns: &[&str], keep: usize) -> Result<(Self, Vec<Vec<f64>>)> {
        let path = path.into();
        let text =
            std::fs::read_to_string(&path).map_err(|source| Error::Read { path: path.clone(), source })?;
        let mut lines = text.lines();
        let header = columns.join(",");
        let old_header = lines.next().unwrap_or("");
        // Where each of the file's columns goes in `columns`.
        let placement: Option<Vec<usize>> =
            old_header.split(',').map(|name| columns.iter().position(|c| *c == name)).collect();
        let Some(placement) = placement.filter(|p| {
            let distinct = p.iter().enumerate().all(|(k, c)| !p[..k].contains(c));
            !old_header.is_empty() && distinct
        }) else {
            return Err(Error::Format(format!(
                "{}: the header `{old_header}` has columns that this version does not write (`{header}`)",
                path.display()
            )));
        };
        // `keep` comes from the checkpoint, which may be damaged: the file's own lines bound it.
        let mut rows = Vec::with_capacity(keep.min(text.lines().count()));
        let mut kept = header.clone() + "\n";
        for line in lines.take(keep) {
            let row: std::result::Result<Vec<f64>, _> = line.split(',').map(str::parse::<f64>).collect();
            match row {
                Ok(r) if r.len() == placement.len() => {
                    let mut full = vec![f64::NAN; columns.len()];
                    for (value, &c) in r.iter().zip(&placement) {
                        full[c] = *value;
                    }
                    if old_header == header {
                        // Unchanged columns: the line stays byte for byte.
                        kept.push_str(line);
                        kept.push('\n');
                    } else {
                        push_row(&mut kept, &full);
                    }
                    rows.push(full);
                }
                _ => {
                    return Err(Error::Format(format!(
                        "{}: row {} is damaged",
                        path.display(),
                        rows.len() + 1
                    )));
                }
            }
        }
        if rows.len() < keep {
            return Err(Error::Format(format!(
                "{}: {} rows, the checkpoint expects {keep}",
                path.display(),
                rows.len()
            )));
        }
        Ok((
            Self { path, file: None, pending: Some(kept), columns: columns.len(), line: String::new() },
            rows,
        ))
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
        push_row(&mut self.line, row);
        if let Some(file) = &mut self.file {
            return file.write_all(self.line.as_bytes()).map_err(|e| Error::io(&self.path, e));
        }
        // The resumed series' first row: the kept rows and this one replace the file in one
        // atomic write.
        let text = self.pending.as_deref().unwrap_or_default().to_owned() + &self.line;
        crate::write_atomic(&self.path, text.as_bytes())?;
        let file = crate::atomic::open_for_writing(std::fs::OpenOptions::new().append(true), &self.path)?;
        self.file = Some(file);
        self.pending = None;
        Ok(())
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

/// Appends one CSV line of `row` (shortest round-trip `{:e}` numbers) to `line`.
fn push_row(line: &mut String, row: &[f64]) {
    for (i, x) in row.iter().enumerate() {
        if i > 0 {
            line.push(',');
        }
        // Writing into a String cannot fail.
        let _ = std::fmt::Write::write_fmt(line, format_args!("{x:e}"));
    }
    line.push('\n');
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
