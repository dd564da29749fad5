//! `cargo xtask bench`: runs every crate's criterion benchmarks in one go, then gathers the
//! medians criterion wrote under `target/criterion` into one Markdown table, so that numbers
//! quoted in notes come from a single run.

use anyhow::{Context, Result};
use std::fmt::Write;
use std::path::{Path, PathBuf};

/// Runs the benchmarks and writes `target/bench-summary.md`.
pub fn run(root: &Path, extra: &[String]) -> Result<()> {
    let mut args = vec!["bench", "--workspace"];
    args.extend(extra.iter().map(String::as_str));
    crate::cargo(root, &args)?;
    let summary = summarise(&root.join("target").join("criterion"))?;
    let out = root.join("target").join("bench-summary.md");
    std::fs::write(&out, &summary).with_context(|| format!("writing {}", out.display()))?;
    print!("{summary}");
    println!("\nwritten to {}", out.display());
    Ok(())
}

/// One row per benchmark: its id, the median and, where criterion knows the throughput, the
/// median time per element.
fn summarise(criterion_dir: &Path) -> Result<String> {
    let mut rows = Vec::new();
    find_estimates(criterion_dir, &mut rows);
    rows.sort();
    let mut out = String::from("| benchmark | median | per element |\n|---|---|---|\n");
    for path in rows {
        let Some(bench_dir) = path.parent().and_then(Path::parent) else { continue };
        let id = bench_dir.strip_prefix(criterion_dir).unwrap_or(bench_dir).display().to_string();
        let estimates: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path)?)
            .with_context(|| format!("parsing {}", path.display()))?;
        let Some(median_ns) = estimates["median"]["point_estimate"].as_f64() else { continue };
        let elements = std::fs::read_to_string(bench_dir.join("new").join("benchmark.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|b| b["throughput"]["Elements"].as_u64());
        let per = elements.map(|n| format_ns(median_ns / n as f64)).unwrap_or_default();
        let _ = writeln!(out, "| {id} | {} | {per} |", format_ns(median_ns));
    }
    Ok(out)
}

fn find_estimates(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for path in entries.flatten().map(|e| e.path()) {
        if path.is_dir() {
            if path.file_name().is_some_and(|n| n == "new") {
                let est = path.join("estimates.json");
                if est.exists() {
                    out.push(est);
                }
            } else if path.file_name().is_some_and(|n| n != "report" && n != "base") {
                find_estimates(&path, out);
            }
        }
    }
}

fn format_ns(ns: f64) -> String {
    if ns >= 1e9 {
        format!("{:.3} s", ns / 1e9)
    } else if ns >= 1e6 {
        format!("{:.3} ms", ns / 1e6)
    } else if ns >= 1e3 {
        format!("{:.3} µs", ns / 1e3)
    } else {
        format!("{ns:.2} ns")
    }
}
