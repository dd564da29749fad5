//! `cargo xtask validate planner`: checks the planner (`tripsph check --target-error`) on
//! scenes the matrix was not built from (other tensions, other sizes, another Reynolds number).
//! For each, it asks the planner for a setting, runs the scene with the proposed `--set`
//! overrides (the release `tripsph run` on one thread, two at a time, as the matrix runs), and
//! measures the error with the case's metric. It records whether the measured error fell in
//! the predicted band and within the target, and whether the wall time fell in the predicted
//! band, in `docs/planner.json`, and writes `docs/planner.md` from those rows.

use anyhow::{Context, Result, bail};
use serde_json::{Value, json};
use std::fmt::Write;
use std::path::Path;
use std::process::Command;
use std::sync::Mutex;

use crate::matrix::{Metric, Table};

/// A scene outside the matrix and the target asked of the planner.
struct Check {
    /// What differs from the matrix's case.
    name: &'static str,
    /// The scene in `cases/`, without `.ron`.
    scene: &'static str,
    /// Overrides that make it a scene the matrix does not hold.
    set: &'static [&'static str],
    metric: Metric,
    /// Target error, percent.
    target: f64,
}

const LENS: Metric = Metric::LensDiameter { over: 0.5 };
const DROP: Metric = Metric::LaplaceJump { over: 0.25 };

const CHECKS: [Check; 10] = [
    Check {
        name: "lens, tensions (1, 0.8, 0.8)",
        scene: "lens-asymmetric",
        set: &[],
        metric: LENS,
        target: 1.0,
    },
    Check {
        name: "lens, radius 0.12",
        scene: "lens-crude",
        set: &["regions.1.shape=circle(centre: (0.5, 0.5), radius: 0.12)"],
        metric: LENS,
        target: 1.0,
    },
    Check {
        name: "lens, every tension 2",
        scene: "lens-crude",
        set: &["tension.top.bottom=2.0", "tension.top.lens=2.0", "tension.bottom.lens=2.0"],
        metric: LENS,
        target: 1.0,
    },
    Check {
        name: "drop, radius 0.3",
        scene: "static-drop",
        set: &["regions.0.shape=circle(centre: (0.5, 0.5), radius: 0.3)"],
        metric: DROP,
        target: 1.0,
    },
    Check {
        name: "drop, radius 0.15",
        scene: "static-drop",
        set: &["regions.0.shape=circle(centre: (0.5, 0.5), radius: 0.15)"],
        metric: DROP,
        target: 10.0,
    },
    Check {
        name: "drop, γ = 10",
        scene: "static-drop",
        set: &["tension.outer.drop=10.0"],
        metric: DROP,
        target: 1.0,
    },
    Check {
        name: "oscillating drop, μ = 0.025",
        scene: "oscillating-drop",
        set: &["phases.0.viscosity=0.025", "phases.1.viscosity=0.025"],
        metric: Metric::OscillationPeriod { nu: 0.025, radius: 0.2 },
        target: 3.0,
    },
    Check {
        name: "oscillating drop, radius 0.25",
        scene: "oscillating-drop",
        set: &[
            "regions.0.shape=circle(centre: (0.5, 0.5), radius: 0.25)",
            "velocity=oscillating_drop(centre: (0.5, 0.5), radius: 0.25, amplitude: 0.3)",
            // The period grows as R^{3/2}: the first full one ends near t = 0.85.
            "end_time=1.0",
        ],
        metric: Metric::OscillationPeriod { nu: 0.05, radius: 0.25 },
        target: 3.0,
    },
    Check {
        name: "Taylor–Green, ν = 0.02",
        scene: "taylor-green",
        set: &["phases.0.viscosity=0.02"],
        metric: Metric::DecayRate { nu: 0.02 },
        target: 1.0,
    },
    Check {
        name: "Taylor–Green, amplitude 0.5",
        scene: "taylor-green",
        set: &["velocity=taylor_green(amplitude: 0.5)"],
        metric: Metric::DecayRate { nu: 0.01 },
        target: 1.0,
    },
];

/// Runs every check and writes docs/planner.json and docs/planner.md.
pub fn run(root: &Path, args: &[String]) -> Result<()> {
    if let Some(extra) = args.first() {
        bail!("`validate planner` takes no arguments (got `{extra}`)");
    }
    crate::cargo(root, &["build", "--release", "--quiet", "-p", "tripsph-cli"])?;
    let binary = root.join("target").join("release").join("tripsph");
    let out_dir = root.join("target").join("planner");
    std::fs::create_dir_all(&out_dir)?;
    let queue = Mutex::new(CHECKS.iter().enumerate());
    let rows = Mutex::new(Vec::new());
    std::thread::scope(|scope| {
        for _ in 0..2 {
            scope.spawn(|| {
                while let Some((k, check)) = queue.lock().unwrap_or_else(std::sync::PoisonError::into_inner).next() {
                    let row = measure(&binary, root, &out_dir.join(format!("check-{k}")), check)
                        .unwrap_or_else(|e| json!({ "name": check.name, "status": "failed", "diagnosis": format!("{e:#}") }));
                    println!("{}: {}", check.name, line(&row));
                    rows.lock().unwrap_or_else(std::sync::PoisonError::into_inner).push((k, row));
                }
            });
        }
    });
    let mut rows = rows.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
    rows.sort_by_key(|(k, _)| *k);
    let rows: Vec<Value> = rows.into_iter().map(|(_, r)| r).collect();
    let docs = root.join("docs");
    let commit = crate::answer::git_commit(root);
    std::fs::write(
        docs.join("planner.json"),
        serde_json::to_string_pretty(&json!({ "commit": commit, "rows": rows }))? + "\n",
    )?;
    std::fs::write(docs.join("planner.md"), render(&rows))?;
    println!("wrote docs/planner.json and docs/planner.md");
    let failed: Vec<&str> =
        rows.iter().filter(|r| r["status"] != "finished").filter_map(|r| r["name"].as_str()).collect();
    if !failed.is_empty() {
        bail!("planner check: no measurement for {}", failed.join(", "));
    }
    Ok(())
}

/// Asks the planner, runs its pick, measures.
fn measure(binary: &Path, root: &Path, out: &Path, check: &Check) -> Result<Value> {
    let scene = root.join("cases").join(format!("{}.ron", check.scene));
    let mut ask = Command::new(binary);
    ask.arg("check").arg(&scene);
    for s in check.set {
        ask.args(["--set", s]);
    }
    ask.args(["--target-error", &format!("{}%", check.target), "--json", "--threads", "1"]);
    let answer = ask.output().context("running tripsph check")?;
    if !answer.status.success() {
        bail!("tripsph check failed: {}", String::from_utf8_lossy(&answer.stderr).trim());
    }
    let answer: Value = serde_json::from_slice(&answer.stdout).context("tripsph check --json")?;
    let plan = &answer["plan"];
    let base =
        json!({ "name": check.name, "scene": check.scene, "set": check.set, "target_percent": check.target });
    let pick = &plan["pick"];
    if pick.is_null() {
        let mut row = base;
        row["status"] = json!("finished");
        row["outside"] = plan["outside"].clone();
        return Ok(row);
    }
    let mut run = Command::new(binary);
    run.arg("run").arg(&scene);
    for s in check
        .set
        .iter()
        .copied()
        .chain(pick["set"].as_array().into_iter().flatten().filter_map(Value::as_str))
    {
        run.args(["--set", s]);
    }
    run.args(["--set", "output.vtu=false", "--set", "output.png=false"]);
    run.args(["--threads", "1", "--quiet", "--force", "--out"]).arg(out);
    let ran = run.output().context("running tripsph run")?;
    if !ran.status.success() {
        bail!("the picked run stopped: {}", String::from_utf8_lossy(&ran.stderr).trim());
    }
    let manifest: Value = serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json"))?)?;
    let table = Table::read(&out.join("diagnostics.csv"))?;
    let error = check.metric.error(&table, out)?;
    let max_void = table.column("max_void")?.into_iter().filter(|v| v.is_finite()).fold(0.0, f64::max);
    let wall = manifest["wall_seconds"].as_f64().context("manifest without wall_seconds")?;
    let within = |x: f64, band: &Value| {
        let (lo, hi) = (band[0].as_f64().unwrap_or(f64::NAN), band[1].as_f64().unwrap_or(f64::NAN));
        x >= lo && x <= hi
    };
    let mut row = base;
    row["status"] = json!("finished");
    row["pick"] = pick.clone();
    row["differs"] = plan["differs_from_case"].clone();
    row["error_percent"] = json!(error);
    row["wall_seconds"] = json!(wall);
    row["max_void"] = json!(max_void);
    row["error_in_band"] = json!(within(error, &pick["error_percent_band"]));
    row["within_target"] = json!(error.abs() <= check.target);
    row["time_in_band"] = json!(within(wall, &pick["seconds_band"]));
    Ok(row)
}

fn line(row: &Value) -> String {
    if row["status"] != "finished" {
        return format!("failed: {}", row["diagnosis"].as_str().unwrap_or(""));
    }
    if let Some(why) = row["outside"].as_str() {
        return format!("no pick ({why})");
    }
    format!(
        "{} at {}: error {:+.3} % (band {}), {:.1} s (band {})",
        row["pick"]["setting"].as_str().unwrap_or(""),
        row["pick"]["resolution"],
        row["error_percent"].as_f64().unwrap_or(f64::NAN),
        band(&row["pick"]["error_percent_band"], 3),
        row["wall_seconds"].as_f64().unwrap_or(f64::NAN),
        band(&row["pick"]["seconds_band"], 1),
    )
}

fn band(b: &Value, decimals: usize) -> String {
    format!(
        "{:+.d$} … {:+.d$}",
        b[0].as_f64().unwrap_or(f64::NAN),
        b[1].as_f64().unwrap_or(f64::NAN),
        d = decimals
    )
    .replace('+', if decimals == 1 { "" } else { "+" })
}

/// docs/planner.md from the rows.
fn render(rows: &[Value]) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "# How the planner did on scenes outside the matrix\n");
    out.push_str(
        "Written by `cargo xtask validate planner` from `docs/planner.json`; do not edit by hand.\n\n\
         ## How the planner picks\n\n\
         `tripsph check SCENE --target-error 1%` reads the speed–accuracy matrix\n\
         ([matrix.md](matrix.md), built into the binary; `--matrix FILE` reads another) and proposes\n\
         the cheapest measured setting expected to reach the target:\n\n\
         - The scene's kind picks the matrix cases it may stand on: a lens from a painted circle\n\
           (`lens-crude`, `lens-asymmetric`), a drop at rest without body forces (`static-drop`),\n\
           the mode-2 oscillating drop (`oscillating-drop`), the rising bubble (`rising-bubble`),\n\
           the Taylor–Green vortex (`taylor-green`) or a channel driven by a body force\n\
           (`poiseuille`); of those, the one nearest in dimensionless numbers and Neumann angles.\n\
           Anything else lies outside the matrix, and the planner says so.\n\
         - Errors transfer between sizes through the feature's resolution L/Δx, where L is the\n\
           lens's or the drop's area-equivalent radius (the Taylor–Green wavelength, 1; a\n\
           channel's width).\n\
         - A setting's predicted error band at L/Δx spans its measured errors there and at every\n\
           finer L/Δx the matrix measured; for a lone finest row it reaches half the change from the\n\
           row below on either side. Rows that opened a hole (over 1 Δx) or stopped do not count.\n\
           A setting qualifies where its band lies within ± the target (one measured at a single\n\
           resolution never does: a lucky coarse row would otherwise win), and the cheapest one is\n\
           the pick.\n\
         - The pick's `--set` overrides carry the scene to the measured setting: the resolution that\n\
           gives the same L/Δx (rounded up to a multiple of five), and every numerical setting of the\n\
           case scene with the knob applied. The physics, the regions and the outputs stay the scene's.\n\
         - The wall time is the row's, scaled by particles × planned steps of the scene against the\n\
           case's, and by this machine's speed (the trial steps of `check`) against the matrix's\n\
           one-thread rate, quoted ±30 %.\n\n\
         ## Scenes outside the matrix\n\n\
         Each scene below is a case of the matrix with its physics or size changed. The planner\n\
         picked a setting for the target; the scene then ran with the picked overrides (one thread,\n\
         two runs at a time, as the matrix's rows run), and its error was measured with the case's\n\
         metric.\n\n",
    );
    let _ = writeln!(
        out,
        "| scene | target | pick | predicted error | measured error | in band | within target | predicted wall | measured wall | in band | largest hole | differs from the case in |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let yes = |v: &Value| if v.as_bool() == Some(true) { "yes" } else { "**no**" };
    let (mut picks, mut in_band, mut within, mut timed) = (0, 0, 0, 0);
    for r in rows {
        let name = r["name"].as_str().unwrap_or("");
        let target = r["target_percent"].as_f64().unwrap_or(f64::NAN);
        if r["status"] != "finished" {
            let _ = writeln!(
                out,
                "| {name} | {target} % | run failed: {} | | | | | | | | | |",
                r["diagnosis"].as_str().unwrap_or("")
            );
            continue;
        }
        if let Some(why) = r["outside"].as_str() {
            let _ = writeln!(out, "| {name} | {target} % | none: {why} | | | | | | | | | |");
            continue;
        }
        picks += 1;
        in_band += usize::from(r["error_in_band"].as_bool() == Some(true));
        within += usize::from(r["within_target"].as_bool() == Some(true));
        timed += usize::from(r["time_in_band"].as_bool() == Some(true));
        let _ = writeln!(
            out,
            "| {name} | {target} % | {} at {} | {} % | {:+.3} % | {} | {} | {} s | {:.1} s | {} | {:.2} Δx | {} |",
            r["pick"]["setting"].as_str().unwrap_or(""),
            r["pick"]["resolution"],
            band(&r["pick"]["error_percent_band"], 3),
            r["error_percent"].as_f64().unwrap_or(f64::NAN),
            yes(&r["error_in_band"]),
            yes(&r["within_target"]),
            band(&r["pick"]["seconds_band"], 1),
            r["wall_seconds"].as_f64().unwrap_or(f64::NAN),
            yes(&r["time_in_band"]),
            r["max_void"].as_f64().unwrap_or(f64::NAN),
            r["differs"].as_array().map_or(String::new(), |d| d
                .iter()
                .filter_map(Value::as_str)
                .collect::<Vec<_>>()
                .join("; ")),
        );
    }
    let _ = writeln!(
        out,
        "\nOf {picks} picks: the measured error fell in the predicted band {in_band} times and within the \
         target {within} times; the wall time fell in the predicted band {timed} times."
    );
    out
}
