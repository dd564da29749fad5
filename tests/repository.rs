//! The repository's own rules, checked on every `cargo test`: each Rust file opens with its
//! `//!` paragraph, nothing links outside the repository, every relative link in the Markdown
//! resolves to a file that exists, and no text refers to an issue tracker or dates a measurement.

use std::path::{Path, PathBuf};

/// The workspace root (this package lives in `tests/`).
fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// Every file under `dir` whose name ends in one of `extensions`, skipping build output and
/// hidden folders, sorted.
fn files(dir: &Path, extensions: &[&str], out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    let mut entries: Vec<PathBuf> = entries.flatten().map(|e| e.path()).collect();
    entries.sort();
    for path in entries {
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or("");
        if path.is_dir() {
            if name != "target" && !name.starts_with('.') {
                files(&path, extensions, out);
            }
        } else if extensions.iter().any(|e| name.ends_with(e)) {
            out.push(path);
        }
    }
}

/// The repository's text files of the given kinds, with their contents and paths relative to
/// the root.
fn texts(extensions: &[&str]) -> Vec<(String, String)> {
    let root = root();
    let mut found = Vec::new();
    files(&root, extensions, &mut found);
    found
        .into_iter()
        .map(|p| {
            let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (p.strip_prefix(&root).unwrap_or(&p).display().to_string(), text)
        })
        .collect()
}

/// `path:line: text` for every line of `files` that `bad` flags.
fn offending_lines(files: &[(String, String)], bad: impl Fn(&str) -> bool) -> Vec<String> {
    let mut out = Vec::new();
    for (path, text) in files {
        for (k, line) in text.lines().enumerate() {
            if bad(line) {
                out.push(format!("{path}:{}: {}", k + 1, line.trim()));
            }
        }
    }
    out
}

/// The files these rules read, this one left out (it spells the patterns it looks for).
fn prose_and_code() -> Vec<(String, String)> {
    let own = Path::new(file!()).file_name().and_then(|n| n.to_str()).unwrap_or("").to_string();
    texts(&[".rs", ".md", ".ron"]).into_iter().filter(|(p, _)| !p.ends_with(&own)).collect()
}

#[test]
fn every_rust_file_opens_with_a_paragraph_on_what_lives_there() {
    let offenders: Vec<String> = texts(&[".rs"])
        .into_iter()
        .filter(|(_, text)| !text.trim_start().starts_with("//!"))
        .map(|(p, _)| p)
        .collect();
    assert!(offenders.is_empty(), "files without a //! paragraph:\n{}", offenders.join("\n"));
}

#[test]
fn nothing_links_outside_the_repository() {
    let scheme = ["http", "://"].concat();
    let secure = ["https", "://"].concat();
    let shared = ["..", "/shared"].concat();
    let offenders = offending_lines(&prose_and_code(), |line| {
        line.contains(&scheme) || line.contains(&secure) || line.contains(&shared)
    });
    assert!(
        offenders.is_empty(),
        "links outside the repository (restate it in docs/ and link there):\n{}",
        offenders.join("\n")
    );
}

#[test]
fn every_relative_markdown_link_resolves() {
    let root = root();
    let mut broken = Vec::new();
    for (path, text) in texts(&[".md"]) {
        let dir = root.join(&path).parent().map(Path::to_path_buf).unwrap_or_else(|| root.clone());
        for (k, line) in text.lines().enumerate() {
            let mut rest = line;
            while let Some(start) = rest.find("](") {
                let after = &rest[start + 2..];
                let Some(end) = after.find(')') else { break };
                let target = after[..end].split('#').next().unwrap_or("").trim();
                if !target.is_empty() && !target.contains(':') && !dir.join(target).exists() {
                    broken.push(format!("{path}:{}: {target}", k + 1));
                }
                rest = &after[end..];
            }
        }
    }
    assert!(broken.is_empty(), "links to files that do not exist:\n{}", broken.join("\n"));
}

#[test]
fn no_text_refers_to_an_issue_tracker_or_dates_a_measurement() {
    // "issue 12", "issue #12", "GH-12"; a calendar date; words that date what they describe
    // (relative days and weeks).
    let tracker = |line: &str| {
        let lower = line.to_lowercase();
        let mut rest = lower.as_str();
        while let Some(k) = rest.find("issue") {
            let after = rest[k + 5..].trim_start_matches([' ', '#']);
            if after.starts_with(|c: char| c.is_ascii_digit()) {
                return true;
            }
            rest = &rest[k + 5..];
        }
        lower.contains(&["gh", "-"].concat())
            && lower.split(&["gh", "-"].concat()).skip(1).any(|s| s.starts_with(|c: char| c.is_ascii_digit()))
    };
    let dated = |line: &str| {
        let lower = line.to_lowercase();
        let bytes = lower.as_bytes();
        let date = (0..bytes.len().saturating_sub(9)).any(|i| {
            let w = &bytes[i..i + 10];
            w[0..2] == *b"20"
                && w[2..4].iter().all(u8::is_ascii_digit)
                && w[4] == b'-'
                && w[5..7].iter().all(u8::is_ascii_digit)
                && w[7] == b'-'
                && w[8..10].iter().all(u8::is_ascii_digit)
        });
        let words = [["to", "day"].concat(), ["yester", "day"].concat(), ["this ", "week"].concat()];
        date || words.iter().any(|w| {
            lower.match_indices(w.as_str()).any(|(i, _)| {
                let before = lower[..i].chars().next_back().is_none_or(|c| !c.is_alphanumeric());
                let after = lower[i + w.len()..].chars().next().is_none_or(|c| !c.is_alphanumeric());
                before && after
            })
        })
    };
    let files = prose_and_code();
    let offenders = offending_lines(&files, |line| tracker(line) || dated(line));
    assert!(offenders.is_empty(), "tracker references or dated text:\n{}", offenders.join("\n"));
}
