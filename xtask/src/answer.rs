//! `cargo xtask time-to-answer`: the wall time per simulated time unit of every scene in
//! `cases/`, at its own resolution and at half of it, optionally beside a baseline build, written
//! to `docs/time-to-answer.md` from the stored rows in `docs/time-to-answer.json`.
//!
//! Each scene runs with the release `tripsph` over t ∈ [0, min(end_time, 0.25)] on two threads
//! with VTU and PNG output off, so the figure is the stepping cost. The two builds run one
//! after the other for each row, so a row's ratio comes from the same minutes of the same
//! machine. Scenes that start from another run's state (`initial: run`) are left out.

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};
use std::fmt::Write;
use std::path::{Path, PathBuf};
use std::process::Command;

/// The simulated window each scene runs.
const WINDOW: f64 = 0.25;

/// The options after `time-to-answer`.
struct Options {
    /// A baseline `tripsph` binary and the scene folder it reads (its own version of `cases/`).
    baseline: Option<(PathBuf, PathBuf)>,
    /// Only the scenes whose file stem contains one of these.
    only: Vec<String>,
}

fn parse(args: &[String]) -> Result<Options> {
    let mut baseline_bin = None;
    let mut baseline_cases = None;
    let mut only = Vec::new();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--baseline" => baseline_bin = it.next().map(PathBuf::from),
            "--baseline-cases" => baseline_cases = it.next().map(PathBuf::from),
            other if other.starts_with("--") => bail!("unknown option `{other}`"),
            other => only.push(other.to_string()),
        }
    }
    let baseline = match (baseline_bin, baseline_cases) {
        (Some(b), Some(c)) => Some((b, c)),
        (None, None) => None,
        _ => bail!("--baseline BIN and --baseline-cases DIR go together"),
    };
    Ok(Options { baseline, only })
}

/// Runs the table and writes the docs.
pub fn run(root: &Path, args: &[String]) -> Result<()> {
    let options = parse(args)?;
    crate::cargo(root, &["build", "--release", "--quiet", "-p", "tripsph-cli"])?;
    let binary = root.join("target").join("release").join("tripsph");
    let out_dir = root.join("target").join("time-to-answer");
    let mut scenes: Vec<PathBuf> = std::fs::read_dir(root.join("cases"))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "ron"))
        .collect();
    scenes.sort();
    let docs = root.join("docs");
    std::fs::create_dir_all(&docs)?;
    let stored_path = docs.join("time-to-answer.json");
    // Rows of scenes not run now are kept, so a table can be completed scene by scene.
    let earlier: Option<Value> =
        std::fs::read_to_string(&stored_path).ok().and_then(|t| serde_json::from_str::<Value>(&t).ok());
    let mut rows: Vec<Value> =
        earlier.as_ref().and_then(|v| v["rows"].as_array().cloned()).unwrap_or_default();
    let baseline_name = options
        .baseline
        .as_ref()
        .map(|b| {
            b.0.file_name().map_or_else(|| b.0.display().to_string(), |f| f.to_string_lossy().into_owned())
        })
        .or_else(|| earlier.as_ref().and_then(|v| v["baseline"].as_str().map(String::from)));
    for scene in scenes {
        let stem = scene.file_stem().and_then(|s| s.to_str()).unwrap_or_default().to_string();
        if !options.only.is_empty() && !options.only.iter().any(|o| stem.contains(o.as_str())) {
            continue;
        }
        let text = std::fs::read_to_string(&scene)?;
        if text.contains("initial: run(") {
            println!("{stem}: starts from another run's state, left out");
            continue;
        }
        let resolution =
            number_after(&text, "resolution:").context("every scene in cases/ sets its resolution")?;
        let end = number_after(&text, "end_time:").context("every scene sets end_time")?;
        let window = end.min(WINDOW);
        rows.retain(|r| r["scene"].as_str() != Some(stem.as_str()));
        for n in [resolution, (resolution / 2.0).round()] {
            let row = match measure(&binary, &scene, n, window, &out_dir.join(format!("{stem}-{n}"))) {
                Err(e) => {
                    json!({ "scene": stem, "resolution": n, "window": window, "refused": format!("{e:#}") })
                }
                Ok(new) => {
                    let base = match &options.baseline {
                        Some((bin, cases)) => {
                            let out = out_dir.join(format!("{stem}-{n}-baseline"));
                            measure(bin, &cases.join(format!("{stem}.ron")), n, window, &out).ok()
                        }
                        None => None,
                    };
                    json!({
                        "scene": stem, "resolution": n, "window": window,
                        "steps": new.0, "wall_seconds": new.1,
                        "baseline_steps": base.map(|b| b.0), "baseline_wall_seconds": base.map(|b| b.1),
                    })
                }
            };
            println!("{row}");
            rows.push(row);
            // Written after every row: an interrupted table keeps what it measured.
            let stored = json!({ "commit": git_commit(root), "baseline": baseline_name, "rows": rows });
            std::fs::write(&stored_path, serde_json::to_string_pretty(&stored)? + "\n")?;
        }
    }
    let stored = json!({ "commit": git_commit(root), "baseline": baseline_name, "rows": rows });
    let table = render(&stored);
    std::fs::write(docs.join("time-to-answer.md"), &table)?;
    print!("{table}");
    Ok(())
}

/// Runs `scene` at resolution `n` to t = `window`; (steps, wall seconds of stepping and
/// diagnostics) from the run's manifest.
fn measure(binary: &Path, scene: &Path, n: f64, window: f64, out: &Path) -> Result<(u64, f64)> {
    let output = Command::new(binary)
        .arg("run")
        .arg(scene)
        .args(["--set", &format!("resolution={n}"), "--set", &format!("end_time={window}")])
        .args(["--set", "output.vtu=false", "--set", "output.png=false"])
        .args(["--threads", "2", "--quiet", "--force", "--out"])
        .arg(out)
        .output()
        .with_context(|| format!("could not start {}", binary.display()))?;
    if !output.status.success() {
        // The scene's own diagnosis, e.g. a resolution its periodic box cannot take.
        let stderr = String::from_utf8_lossy(&output.stderr);
        let why = stderr.split(": ").skip(1).collect::<Vec<_>>().join(": ");
        let why: String =
            why.split_whitespace().filter(|w| !w.starts_with('│')).collect::<Vec<_>>().join(" ");
        bail!("{}", if why.is_empty() { format!("exit {}", output.status) } else { why });
    }
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json"))?)?;
    let steps = manifest["steps"].as_u64().context("manifest without steps")?;
    let wall = manifest["wall_seconds"].as_f64().context("manifest without wall_seconds")?;
    Ok((steps, wall))
}

/// The first number after `key` in a scene's text (comments skipped).
fn number_after(text: &str, key: &str) -> Option<f64> {
    text.lines().filter(|l| !l.trim_start().starts_with("//")).find_map(|l| {
        let rest = l.split_once(key)?.1;
        let digits: String = rest
            .trim_start()
            .chars()
            .take_while(|c| c.is_ascii_digit() || *c == '.' || *c == 'e' || *c == '-')
            .collect();
        digits.parse().ok()
    })
}

/// The commit the work tree is at (twelve hex digits), if git can tell.
pub(crate) fn git_commit(root: &Path) -> Option<String> {
    let out =
        Command::new("git").args(["rev-parse", "--short=12", "HEAD"]).current_dir(root).output().ok()?;
    out.status.success().then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// A row's resolution as the scene writes it (100, not 100.0).
fn resolution(row: &Value) -> String {
    row["resolution"].as_f64().map_or_else(|| "?".into(), |r| format!("{r}"))
}

/// The Markdown table of the stored rows.
fn render(stored: &Value) -> String {
    let mut out = String::from(
        "# Time to answer\n\nWritten by `cargo xtask time-to-answer` from `docs/time-to-answer.json`; do not edit.\n\n\
         Wall time per simulated time unit of each scene in `cases/` (release build, two threads, VTU\n\
         and PNG off), over t ∈ [0, min(end_time, 0.25)], at the scene's resolution and at half of it.\n",
    );
    if let Some(base) = stored["baseline"].as_str() {
        let _ = writeln!(
            out,
            "\nThe baseline is the build `{base}` with the scene files of its own commit, run right after each row."
        );
    }
    if let Some(commit) = stored["commit"].as_str() {
        let _ = writeln!(out, "Measured at commit `{commit}` (plus the working tree).");
    }
    out.push_str("\n| scene | resolution | steps | s per time unit | baseline steps | baseline s per time unit | speed-up |\n|---|---|---|---|---|---|---|\n");
    for row in stored["rows"].as_array().into_iter().flatten() {
        if let Some(why) = row["refused"].as_str() {
            let first = why.lines().next().unwrap_or(why);
            let _ = writeln!(
                out,
                "| {} | {}² | refused: {first} | | | | |",
                row["scene"].as_str().unwrap_or("?"),
                resolution(row)
            );
            continue;
        }
        let window = row["window"].as_f64().unwrap_or(1.0);
        let per = |k: &str| row[k].as_f64().map(|w| w / window);
        let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:.1}"));
        let speedup = match (per("wall_seconds"), per("baseline_wall_seconds")) {
            (Some(a), Some(b)) if a > 0.0 => format!("{:.1}×", b / a),
            _ => String::new(),
        };
        let _ = writeln!(
            out,
            "| {} | {}² | {} | {} | {} | {} | {} |",
            row["scene"].as_str().unwrap_or("?"),
            resolution(row),
            row["steps"],
            cell(per("wall_seconds")),
            row["baseline_steps"].as_u64().map_or(String::new(), |s| s.to_string()),
            cell(per("baseline_wall_seconds")),
            speedup
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scene_numbers_are_read_past_comments() {
        let text = "// resolution: 7\n(\n    resolution: 100,\n    end_time: 7.0,\n)";
        assert_eq!(number_after(text, "resolution:"), Some(100.0));
        assert_eq!(number_after(text, "end_time:"), Some(7.0));
        assert_eq!(number_after(text, "spacing:"), None);
    }
}
