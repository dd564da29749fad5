//! `cargo xtask bench`: runs every crate's criterion benchmarks in one go, then gathers the
//! medians criterion wrote under `target/criterion`, and the per-stage split of the projection
//! step that its benchmark prints, into one Markdown summary, so that numbers quoted in notes
//! come from a single run.
//!
//! With `--before REV` the same benchmarks first run on the source of git revision `REV`
//! (checked out in a temporary worktree under `target/bench-before`, built into its own target
//! directory), so the summary sets every median and every stage of the step beside its value
//! before, measured back to back on the same machine. The summary goes to
//! `target/bench-summary.md` and `docs/benchmarks.md`.

use anyhow::{Context, Result, bail};
use std::collections::BTreeMap;
use std::fmt::Write;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

/// What one run of the suite measured.
#[derive(Debug, Default)]
struct Suite {
    /// Benchmark id → (median in ns, elements per iteration if known).
    medians: BTreeMap<String, (f64, Option<u64>)>,
    /// Step configuration → its split.
    splits: BTreeMap<String, Split>,
    /// The step benchmark's alternating one- and two-thread rounds, as it printed them.
    interleaved: Option<String>,
}

/// The line the step benchmark prints for its alternating thread rounds starts with this.
const INTERLEAVED: &str = "step_threads/interleaved: ";

/// One `step/...` line of the step benchmark: the mean step and its stages in ms, and the
/// solver iterations per step.
#[derive(Debug, Default, PartialEq)]
struct Split {
    total: f64,
    stages: Vec<(String, f64)>,
    iterations: Vec<(String, f64)>,
}

/// Runs the benchmarks (and, with `--before REV`, those of `REV` first) and writes the summary.
pub fn run(root: &Path, args: &[String]) -> Result<()> {
    let (before_rev, extra) = match args.iter().position(|a| a == "--before") {
        Some(k) => {
            let rev = args.get(k + 1).context("--before needs a git revision, e.g. --before main~3")?;
            let mut rest = args[..k].to_vec();
            rest.extend_from_slice(&args[k + 2..]);
            (Some(rev.clone()), rest)
        }
        None => (None, args.to_vec()),
    };
    let before = match &before_rev {
        Some(rev) => Some(run_at_revision(root, rev, &extra)?),
        None => None,
    };
    let after = run_suite(root, &root.join("target"), &extra)?;
    let summary = render(&after, before.as_ref(), before_rev.as_deref(), &extra);
    for out in [root.join("target").join("bench-summary.md"), root.join("docs").join("benchmarks.md")] {
        std::fs::write(&out, &summary).with_context(|| format!("writing {}", out.display()))?;
    }
    print!("{summary}");
    println!("\nwritten to target/bench-summary.md and docs/benchmarks.md");
    Ok(())
}

/// Checks `rev` out in a temporary worktree, runs the suite there and removes the worktree.
fn run_at_revision(root: &Path, rev: &str, extra: &[String]) -> Result<Suite> {
    let base = root.join("target").join("bench-before");
    let src = base.join("src");
    if src.exists() {
        git(root, &["worktree", "remove", "--force", &src.to_string_lossy()])?;
    }
    std::fs::create_dir_all(&base).with_context(|| format!("creating {}", base.display()))?;
    git(root, &["worktree", "add", "--detach", &src.to_string_lossy(), rev])?;
    let suite = run_suite(&src, &base.join("target"), extra);
    git(root, &["worktree", "remove", "--force", &src.to_string_lossy()])?;
    suite
}

fn git(root: &Path, args: &[&str]) -> Result<()> {
    let status = Command::new("git").args(args).current_dir(root).status().context("could not start git")?;
    if !status.success() {
        bail!("`git {}` failed with {status}", args.join(" "));
    }
    Ok(())
}

/// Runs `cargo bench` in `src` with its build in `target`, echoing its output and keeping the
/// step benchmark's split lines, then reads criterion's medians.
fn run_suite(src: &Path, target: &Path, extra: &[String]) -> Result<Suite> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let mut args = vec!["bench".to_string()];
    // Every package unless the arguments pick some.
    let cargo_args = extra.iter().take_while(|a| *a != "--");
    if !cargo_args.clone().any(|a| a == "-p" || a == "--package" || a.starts_with("--package=")) {
        args.push("--workspace".to_string());
    }
    args.extend(extra.iter().cloned());
    let mut child = Command::new(&cargo)
        .args(&args)
        .current_dir(src)
        .env("CARGO_TARGET_DIR", target)
        .stderr(Stdio::piped())
        .spawn()
        .with_context(|| format!("could not start `{cargo}`"))?;
    // Only the estimates this run writes: a filtered run leaves earlier runs' groups on disk.
    let started = std::time::SystemTime::now();
    let mut suite = Suite::default();
    if let Some(stderr) = child.stderr.take() {
        for line in BufReader::new(stderr).lines() {
            let line = line.context("reading the benchmarks' output")?;
            eprintln!("{line}");
            if let Some((id, split)) = parse_split(&line) {
                suite.splits.insert(id, split);
            }
            if let Some(rest) = line.strip_prefix(INTERLEAVED) {
                suite.interleaved = Some(rest.to_string());
            }
        }
    }
    let status = child.wait().context("waiting for cargo bench")?;
    if !status.success() {
        bail!("`cargo {}` in {} failed with {status}", args.join(" "), src.display());
    }
    let criterion = target.join("criterion");
    let mut rows = Vec::new();
    find_estimates(&criterion, &mut rows);
    rows.retain(|p| std::fs::metadata(p).and_then(|m| m.modified()).is_ok_and(|t| t >= started));
    for path in rows {
        let Some(bench_dir) = path.parent().and_then(Path::parent) else { continue };
        let id = bench_dir.strip_prefix(&criterion).unwrap_or(bench_dir).display().to_string();
        let estimates: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&path)?)
            .with_context(|| format!("parsing {}", path.display()))?;
        let Some(median_ns) = estimates["median"]["point_estimate"].as_f64() else { continue };
        let elements = std::fs::read_to_string(bench_dir.join("new").join("benchmark.json"))
            .ok()
            .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
            .and_then(|b| b["throughput"]["Elements"].as_u64());
        suite.medians.insert(id, (median_ns, elements));
    }
    Ok(suite)
}

/// Parses `step/NAME/N: total T ms = search a + operators b + ...; PPE iterations p, viscous
/// iterations v (x+y) per step`, or the same line of `step_threads/NAME/THREADS`.
fn parse_split(line: &str) -> Option<(String, Split)> {
    let (id, rest) = line.split_once(": total ")?;
    if !(id.starts_with("step/") || id.starts_with("step_threads/")) {
        return None;
    }
    let (total, rest) = rest.split_once(" ms = ")?;
    let (stages, iterations) = rest.split_once(';')?;
    let stages = stages
        .split(" + ")
        .map(|part| {
            let (name, value) = part.trim().rsplit_once(' ')?;
            Some((name.to_string(), value.parse().ok()?))
        })
        .collect::<Option<Vec<_>>>()?;
    let iterations = iterations
        .trim()
        .trim_end_matches(" per step")
        .split(", ")
        .filter_map(|part| {
            let part = part.trim_end_matches(" (x+y)");
            let (name, value) = part.rsplit_once(' ')?;
            Some((name.to_string(), value.parse().ok()?))
        })
        .collect();
    Some((id.to_string(), Split { total: total.parse().ok()?, stages, iterations }))
}

/// The summary: medians (beside the earlier revision's), then the step's split per stage.
fn render(after: &Suite, before: Option<&Suite>, rev: Option<&str>, extra: &[String]) -> String {
    let mut out = String::from("# Benchmarks\n\n");
    out.push_str("Written by `cargo xtask bench");
    if let Some(rev) = rev {
        let _ = write!(out, " --before {rev}");
    }
    for arg in extra {
        // Quoted where a shell would need it, so the line can be run as written.
        if arg.contains(['|', ' ', '*']) {
            let _ = write!(out, " '{arg}'");
        } else {
            let _ = write!(out, " {arg}");
        }
    }
    out.push_str(
        "` from one run of the criterion suites on this machine (2 cores); medians of criterion's \
         samples.\n\n## Medians\n\n",
    );
    match before {
        Some(before) => {
            out.push_str("| benchmark | before | after | after / before | per element (after) |\n|---|---|---|---|---|\n");
            for (id, &(median, elements)) in &after.medians {
                let old = before.medians.get(id).map(|m| m.0);
                let _ = writeln!(
                    out,
                    "| {id} | {} | {} | {} | {} |",
                    old.map(format_ns).unwrap_or_else(|| "–".into()),
                    format_ns(median),
                    old.map(|o| format!("{:.2}", median / o)).unwrap_or_default(),
                    per_element(median, elements)
                );
            }
        }
        None => {
            out.push_str("| benchmark | median | per element |\n|---|---|---|\n");
            for (id, &(median, elements)) in &after.medians {
                let _ = writeln!(out, "| {id} | {} | {} |", format_ns(median), per_element(median, elements));
            }
        }
    }
    if let Some(line) = &after.interleaved {
        let _ = write!(
            out,
            "\n## Two threads against one, in alternating rounds\n\nThe default step at 10⁴ particles: {line}.\n"
        );
    }
    if !after.splits.is_empty() {
        out.push_str(
            "\n## The projection step by stage\n\nMean of the five steps every sample times (Taylor–Green \
             vortex, implicit viscosity, Xu shifting; from the state 20 steps in, after one untimed \
             step), ms per step, as the step's \
             own timers report it.\n",
        );
        for (id, split) in &after.splits {
            let old = before.and_then(|b| b.splits.get(id));
            let _ = write!(out, "\n### {id}\n\n");
            match old {
                Some(old) => {
                    out.push_str("| stage | before | after | after / before |\n|---|---|---|---|\n");
                    let row = |out: &mut String, name: &str, a: f64, b: Option<f64>| {
                        let _ = writeln!(
                            out,
                            "| {name} | {} | {a:.2} | {} |",
                            b.map(|b| format!("{b:.2}")).unwrap_or_else(|| "–".into()),
                            b.filter(|&b| b > 0.0).map(|b| format!("{:.2}", a / b)).unwrap_or_default()
                        );
                    };
                    for (name, value) in &split.stages {
                        row(&mut out, name, *value, lookup(&old.stages, name));
                    }
                    row(&mut out, "**total**", split.total, Some(old.total));
                    for (name, value) in &split.iterations {
                        row(&mut out, name, *value, lookup(&old.iterations, name));
                    }
                }
                None => {
                    out.push_str("| stage | ms |\n|---|---|\n");
                    for (name, value) in &split.stages {
                        let _ = writeln!(out, "| {name} | {value:.2} |");
                    }
                    let _ = writeln!(out, "| **total** | {:.2} |", split.total);
                    for (name, value) in &split.iterations {
                        let _ = writeln!(out, "| {name} | {value:.1} |");
                    }
                }
            }
        }
    }
    out
}

fn lookup(list: &[(String, f64)], name: &str) -> Option<f64> {
    list.iter().find(|(n, _)| n == name).map(|&(_, v)| v)
}

fn per_element(median_ns: f64, elements: Option<u64>) -> String {
    elements.map(|n| format_ns(median_ns / n as f64)).unwrap_or_default()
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

#[cfg(test)]
mod tests {
    use super::*;

    /// The line the step benchmark prints parses into its stages and iteration counts.
    #[test]
    fn the_step_benchmark_split_line_parses() {
        let line = "step/cg_amg/10000: total 42.95 ms = search 2.10 + operators 5.00 + interface force 0.00 + viscosity 11.20 + assembly 3.30 + pressure solve 18.10 + corrector 1.20 + shifting 2.05; PPE iterations 18.4, viscous iterations 6.0 (x+y) per step";
        let (id, split) = parse_split(line).expect("parses");
        assert_eq!(id, "step/cg_amg/10000");
        assert_eq!(split.total, 42.95);
        assert_eq!(split.stages.len(), 8);
        assert_eq!(split.stages[2], ("interface force".to_string(), 0.0));
        assert_eq!(split.stages[5], ("pressure solve".to_string(), 18.1));
        assert_eq!(
            split.iterations,
            vec![("PPE iterations".to_string(), 18.4), ("viscous iterations".to_string(), 6.0)]
        );
        assert!(parse_split("Benchmarking step/cg_amg/10000: Warming up").is_none());
        // The thread-count group prints its split too, one line per thread count.
        let threads = line.replacen("step/cg_amg/10000", "step_threads/cg_amg_10000/1", 1);
        assert_eq!(parse_split(&threads).expect("parses").0, "step_threads/cg_amg_10000/1");
        assert!(parse_split(&line.replacen("step/", "stepper/", 1)).is_none());
    }
}
