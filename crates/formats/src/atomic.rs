//! Atomic file replacement: write a temporary file beside the target, fsync it, rename it over the
//! target, then fsync the directory. A run killed at any moment leaves either the old file or
//! the new one, never a truncated one, which matters for files that ParaView (or a restart) may
//! open while the run is still going, like the PVD collection and checkpoints.
//!
//! The temporary file lives in the target's own directory because `rename` is only atomic within
//! one file system.

use std::fs::{self, File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// Distinguishes temporary files of concurrent writers in one process; the process id separates
/// processes.
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Replaces `path` with `bytes` atomically (see the module documentation).
pub fn write_atomic(path: impl AsRef<Path>, bytes: &[u8]) -> Result<()> {
    write_atomic_with(path, |w| w.write_all(bytes))
}

/// Replaces `path` atomically with whatever `write` produces.
///
/// `write` gets a buffered writer onto the temporary file. If it fails (or panics), the temporary
/// file is removed and the target is left as it was.
pub fn write_atomic_with<F>(path: impl AsRef<Path>, write: F) -> Result<()>
where
    F: FnOnce(&mut BufWriter<File>) -> std::io::Result<()>,
{
    let path = path.as_ref();
    let file_name = path.file_name().ok_or_else(|| Error::NotAFilePath { path: path.to_path_buf() })?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let mut temp_name = std::ffi::OsString::from(".");
    temp_name.push(file_name);
    temp_name.push(format!(".tmp-{}-{}", std::process::id(), TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)));
    let temp = TempFile { path: dir.join(temp_name), armed: true };

    let io = |source| Error::io(path, source);
    let file = OpenOptions::new().write(true).create_new(true).open(&temp.path).map_err(io)?;
    let mut writer = BufWriter::new(file);
    write(&mut writer).map_err(io)?;
    let file = writer.into_inner().map_err(|e| io(e.into_error()))?;
    file.sync_all().map_err(io)?;
    drop(file);
    fs::rename(&temp.path, path).map_err(io)?;
    temp.disarm();
    sync_dir(dir).map_err(io)
}

/// Makes the rename itself durable: without it a power cut can undo the rename on some file
/// systems even though the data was synced.
#[cfg(unix)]
fn sync_dir(dir: &Path) -> std::io::Result<()> {
    File::open(dir)?.sync_all()
}

/// Windows cannot open a directory as a file; NTFS journals the rename itself.
#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> std::io::Result<()> {
    Ok(())
}

/// Removes the temporary file on every early return and on unwinding, so failures leave no
/// stray files behind.
struct TempFile {
    path: PathBuf,
    armed: bool,
}

impl TempFile {
    /// Called once the file has been renamed onto the target and must not be removed.
    fn disarm(mut self) {
        self.armed = false;
    }
}

impl Drop for TempFile {
    fn drop(&mut self) {
        if self.armed {
            // Best effort: the original error is the one worth reporting.
            let _ = fs::remove_file(&self.path);
        }
    }
}

/// Opens `path` for writing with `options`, refusing a symbolic link at that name (on Unix the
/// open itself refuses, so nothing can swap a link in between a check and the open).
pub fn open_for_writing(options: &mut OpenOptions, path: &Path) -> Result<File> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        options.custom_flags(libc::O_NOFOLLOW);
    }
    #[cfg(not(unix))]
    if std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(Error::Link { path: path.to_path_buf() });
    }
    options.open(path).map_err(|e| {
        let is_link = std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_symlink());
        if is_link { Error::Link { path: path.to_path_buf() } } else { Error::io(path, e) }
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bare_directory_is_not_a_file_path() {
        assert!(matches!(write_atomic("..", b"x"), Err(Error::NotAFilePath { .. })));
    }
}
