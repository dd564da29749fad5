//! Repository rules that the compiler, rustfmt and clippy do not check.

use anyhow::{Result, bail};
use std::path::{Path, PathBuf};

/// Checks that every Rust source file opens with a `//!` paragraph saying what lives there.
pub fn run(root: &Path) -> Result<()> {
    let mut files = Vec::new();
    for dir in ["crates", "xtask", "tests"] {
        collect_rs(&root.join(dir), &mut files);
    }
    let offenders: Vec<String> = files
        .iter()
        .filter(|f| {
            let text = std::fs::read_to_string(f).unwrap_or_default();
            !text.trim_start().starts_with("//!")
        })
        .map(|f| f.strip_prefix(root).unwrap_or(f).display().to_string())
        .collect();
    if offenders.is_empty() {
        println!("tidy: {} Rust files, each opens with a //! paragraph", files.len());
        Ok(())
    } else {
        bail!(
            "tidy: these files do not open with a //! paragraph saying what lives there:\n  {}",
            offenders.join("\n  ")
        )
    }
}

fn collect_rs(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<_> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n != "target" && n != "fuzz-target") {
                collect_rs(&path, out);
            }
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}
