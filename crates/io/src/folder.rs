//! The run folder as tripsph owns it: which files in it a run wrote, the lock that keeps one
//! writer per folder, and opening a file for writing without following a link planted at its
//! name.
//!
//! A run writes only into an empty folder or one of its own runs, recognised by its manifest, and
//! when it replaces a run (`--force`) it removes only the files that run wrote: the ones its
//! manifest lists and the ones with the names tripsph gives (snapshots, pictures, the
//! temporary files of an interrupted atomic write). A folder tripsph did not write is refused,
//! whatever it holds, so nothing of another tool's is ever deleted or overwritten.

use crate::error::{Error, Result};
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Component, Path};

/// The manifest's `format` tag.
pub(crate) const RUN_FORMAT: &str = "tripsph-run";

/// The folder's fixed file names (relative to the folder).
const FIXED: [&str; 7] = [
    super::run::files::SCENE,
    super::run::files::MANIFEST,
    super::run::files::DIAGNOSTICS,
    super::run::files::CHECKPOINT,
    super::run::files::STATE,
    "particles.pvd",
    super::run::files::LOCK,
];

/// The time-series plots a run draws into `png/` (file stems).
pub(crate) const PLOTS: [&str; 5] = ["energy", "lens_diameter", "lens_pressure", "drop", "pressure_solver"];

/// What an output folder holds before a run is started in it.
#[derive(Debug)]
pub(crate) enum Existing {
    /// Nothing, or only the lock file of a run that was being created.
    Empty,
    /// A tripsph run; `files` are the folder-relative paths of the files it wrote.
    Run {
        /// Paths relative to the folder.
        files: Vec<String>,
    },
    /// Something tripsph did not write.
    Foreign {
        /// What was found, for the message.
        reason: String,
    },
}

/// Looks at `dir` (which need not exist) and says whose it is.
pub(crate) fn survey(dir: &Path) -> Result<Existing> {
    let manifest = dir.join(super::run::files::MANIFEST);
    match std::fs::symlink_metadata(&manifest) {
        Ok(meta) if meta.file_type().is_file() => {
            let text =
                std::fs::read(&manifest).map_err(|source| Error::Read { path: manifest.clone(), source })?;
            return Ok(match serde_json::from_slice::<serde_json::Value>(&text) {
                Ok(value) => classify_manifest(dir, &value),
                Err(_) => Existing::Foreign {
                    reason: format!("holds a {} that is not JSON", super::run::files::MANIFEST),
                },
            });
        }
        Ok(_) => {
            return Ok(Existing::Foreign {
                reason: format!("holds a {} that is not a regular file", super::run::files::MANIFEST),
            });
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
        Err(source) => return Err(Error::Read { path: manifest, source }),
    }
    let entries = match std::fs::read_dir(dir) {
        Ok(entries) => entries,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Existing::Empty),
        Err(source) => return Err(Error::Read { path: dir.to_path_buf(), source }),
    };
    let mut others: Vec<String> = entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|name| name != super::run::files::LOCK)
        .collect();
    if others.is_empty() {
        return Ok(Existing::Empty);
    }
    others.sort();
    let shown: Vec<String> = others.iter().take(3).map(|n| format!("`{n}`")).collect();
    let more = if others.len() > 3 { format!(" and {} more", others.len() - 3) } else { String::new() };
    Ok(Existing::Foreign {
        reason: format!(
            "is not empty ({}{more}) and holds no tripsph run (no manifest.json)",
            shown.join(", ")
        ),
    })
}

/// A manifest with tripsph's format tag lists its files; one written before the tag existed is
/// recognised by its keys, and its files by their names.
fn classify_manifest(dir: &Path, value: &serde_json::Value) -> Existing {
    let Some(object) = value.as_object() else {
        return Existing::Foreign { reason: "holds a manifest.json that tripsph did not write".into() };
    };
    let tagged = object.get("format").and_then(|f| f.as_str()) == Some(RUN_FORMAT);
    let legacy =
        ["tripsph", "scene_file", "status", "wall_seconds_by_part"].iter().all(|k| object.contains_key(*k));
    if !tagged && !legacy {
        return Existing::Foreign { reason: "holds a manifest.json that tripsph did not write".into() };
    }
    let mut files: Vec<String> = object
        .get("files")
        .and_then(|f| f.as_array())
        .map(|list| {
            list.iter()
                .filter_map(|f| f.as_str())
                .filter(|f| is_plain_relative(f))
                .map(String::from)
                .collect()
        })
        .unwrap_or_default();
    files.extend(named_like_ours(dir));
    files.sort();
    files.dedup();
    Existing::Run { files }
}

/// A path of one or two normal components (`name` or `png/name`): never absolute, never `..`,
/// so a listed file cannot point outside the folder.
fn is_plain_relative(path: &str) -> bool {
    let p = Path::new(path);
    let components: Vec<Component<'_>> = p.components().collect();
    !components.is_empty()
        && components.len() <= 2
        && components.iter().all(|c| matches!(c, Component::Normal(_)))
}

/// The files in `dir` that carry the names tripsph gives: the fixed ones, `particles_NNNNNNNN.vtu`,
/// `png/particles_NNNNNNNN.png`, `png/render_FIELD_NNNNNNNN.png`, the plots, and the temporary
/// files `.NAME.tmp-PID-K` an interrupted atomic write leaves.
fn named_like_ours(dir: &Path) -> Vec<String> {
    let mut found = Vec::new();
    let mut scan = |sub: &str, accept: &dyn Fn(&str) -> bool| {
        let folder = if sub.is_empty() { dir.to_path_buf() } else { dir.join(sub) };
        if !sub.is_empty() && !is_real_folder(&folder) {
            return; // a link in place of png/ leads out of the run folder
        }
        let Ok(entries) = std::fs::read_dir(&folder) else { return };
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().into_owned();
            let plain = temp_target(&name).unwrap_or(&name);
            if accept(plain) {
                found.push(if sub.is_empty() { name } else { format!("{sub}/{name}") });
            }
        }
    };
    scan("", &|name| FIXED.contains(&name) || numbered(name, "particles_", ".vtu"));
    scan(super::run::files::PNG, &|name| {
        numbered(name, "particles_", ".png")
            || PLOTS.iter().any(|p| name.strip_suffix(".png") == Some(p))
            || name.strip_prefix("render_").is_some_and(|rest| {
                rest.rsplit_once('_')
                    .is_some_and(|(field, tail)| !field.is_empty() && numbered(tail, "", ".png"))
            })
    });
    found
}

/// A snapshot file name of the run's series: `particles_NNNNNNNN.vtu`, nothing with a folder.
pub(crate) fn is_own_snapshot(name: &str) -> bool {
    numbered(name, "particles_", ".vtu")
}

/// `prefix` + eight or more digits (a step number, as `{:08}` prints it) + `suffix`.
fn numbered(name: &str, prefix: &str, suffix: &str) -> bool {
    name.strip_prefix(prefix)
        .and_then(|rest| rest.strip_suffix(suffix))
        .is_some_and(|digits| digits.len() >= 8 && digits.bytes().all(|b| b.is_ascii_digit()))
}

/// The target name of an atomic write's temporary file `.NAME.tmp-PID-K`.
fn temp_target(name: &str) -> Option<&str> {
    let rest = name.strip_prefix('.')?;
    let (target, tail) = rest.rsplit_once(".tmp-")?;
    let (pid, k) = tail.split_once('-')?;
    let digits = |s: &str| !s.is_empty() && s.bytes().all(|b| b.is_ascii_digit());
    (digits(pid) && digits(k)).then_some(target)
}

/// Removes the files of the run in `dir` listed in `files`, but not the lock (held by the new
/// run), and the `png/` folder only if nothing else is left in it. Links are removed, never
/// followed; folders are never removed recursively.
pub(crate) fn remove_run_files(dir: &Path, files: &[String]) -> Result<()> {
    for f in files {
        if f == super::run::files::LOCK || !is_plain_relative(f) {
            continue;
        }
        let path = dir.join(f);
        if path.parent().is_some_and(|p| p != dir && !is_real_folder(p)) {
            continue;
        }
        match std::fs::symlink_metadata(&path) {
            Ok(meta) if !meta.file_type().is_dir() => {
                std::fs::remove_file(&path).map_err(|e| Error::io(&path, e))?;
            }
            _ => {}
        }
    }
    for sub in [super::run::files::PNG, super::run::files::PROBES] {
        let folder = dir.join(sub);
        if is_real_folder(&folder) {
            // Fails, as it should, when another tool's files are still in it.
            let _ = std::fs::remove_dir(&folder);
        }
    }
    Ok(())
}

/// A folder, not a link to one.
fn is_real_folder(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok_and(|m| m.file_type().is_dir())
}

pub(crate) use tripsph_formats::atomic::open_for_writing;

/// Creates `dir` (and its parents) unless it exists; a link at that name is refused, so a planted
/// link cannot send the run's pictures into another folder.
pub(crate) fn create_folder(dir: &Path) -> Result<()> {
    if std::fs::symlink_metadata(dir).is_ok_and(|m| m.file_type().is_symlink()) {
        return Err(Error::Link { path: dir.to_path_buf() });
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

/// Exclusive use of a run folder by one writing process.
///
/// Why: two processes writing one folder (a `tripsph resume` started while the run still goes
/// on) would truncate each other's `diagnostics.csv` and checkpoint. The lock is the operating
/// system's advisory lock on `run.lock` (`flock` on Unix), held for as long as the runner lives
/// and released by the system when the process ends, however it ends, so there is no stale lock
/// to take over and no window in which two processes both believe they hold it. The file stays
/// in the folder (deleting it would let a second process lock a new file of the same name); it
/// holds the holder's process id, for messages only.
#[derive(Debug)]
pub(crate) struct RunLock {
    _file: File,
}

/// Why a lock could not be taken.
pub(crate) enum LockError {
    /// Another process holds it; its process id, if the file says.
    Held(Option<u32>),
    /// The file could not be opened or locked.
    Io(Error),
}

impl RunLock {
    /// Takes the lock of `dir`, or says who holds it.
    pub(crate) fn acquire(dir: &Path) -> std::result::Result<Self, LockError> {
        let path = dir.join(super::run::files::LOCK);
        let mut options = OpenOptions::new();
        options.read(true).write(true).create(true).truncate(false);
        let mut file = open_for_writing(&mut options, &path).map_err(LockError::Io)?;
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let pid = std::fs::read_to_string(&path).ok().and_then(|t| t.trim().parse::<u32>().ok());
                return Err(LockError::Held(pid));
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(LockError::Io(Error::io(&path, e))),
        }
        file.set_len(0)
            .and_then(|()| file.write_all(std::process::id().to_string().as_bytes()))
            .map_err(|e| LockError::Io(Error::io(&path, e)))?;
        Ok(Self { _file: file })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn listed_paths_stay_inside_the_folder() {
        for ok in ["scene.ron", "png/energy.png"] {
            assert!(is_plain_relative(ok), "{ok}");
        }
        for bad in ["", "/etc/passwd", "../x", "png/../../x", "a/b/c", "./x"] {
            assert!(!is_plain_relative(bad), "{bad}");
        }
    }

    #[test]
    fn tripsph_names_are_told_from_others() {
        assert!(numbered("particles_00000012.vtu", "particles_", ".vtu"));
        assert!(numbered("particles_123456789.vtu", "particles_", ".vtu"));
        assert!(!numbered("particles_12.vtu", "particles_", ".vtu"));
        assert!(!numbered("particles_0000001x.vtu", "particles_", ".vtu"));
        assert_eq!(temp_target(".checkpoint.json.tmp-123-4"), Some("checkpoint.json"));
        assert_eq!(temp_target(".checkpoint.json.tmp-123"), None);
        assert_eq!(temp_target("checkpoint.json.tmp-1-2"), None);
    }
}
