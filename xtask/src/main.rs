//! Project automation, in the rust-analyzer xtask style: one binary, few dependencies, run as
//! `cargo xtask <command>` through the alias in `.cargo/config.toml`.
//!
//! - `validate`: the long accuracy studies that do not belong in `cargo test` (finer
//!   resolutions), each printing measured against expected.
//! - `bench`: every crate's criterion benchmarks, then a summary table of medians written to
//!   `target/bench-summary.md`.
//! - `tidy`: repository rules that rustfmt and clippy cannot check (every `.rs` file opens with a
//!   `//!` paragraph).

use anyhow::{Context, Result, bail};
use std::path::{Path, PathBuf};
use std::process::Command;

mod bench;
mod tidy;

const USAGE: &str = "\
usage: cargo xtask <command>

commands:
  validate [STUDY...]
             run the long validation studies (release build) and print measured vs expected;
             name studies to run only those (kernels, operators, projection, capillary)
  bench      run all criterion benchmarks and write target/bench-summary.md
             (extra arguments go to criterion, e.g. `cargo xtask bench -- neighbors`)
  tidy       check repository rules (every .rs file opens with a //! paragraph)
";

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let root = workspace_root();
    match args.first().map(String::as_str) {
        Some("validate") => validate(&root, &args[1..]),
        Some("bench") => bench::run(&root, &args[1..]),
        Some("tidy") => tidy::run(&root),
        Some("help" | "--help" | "-h") | None => {
            print!("{USAGE}");
            Ok(())
        }
        Some(other) => bail!("unknown command `{other}`\n\n{USAGE}"),
    }
}

/// The workspace root: xtask lives one level below it.
fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."))
}

/// Runs `cargo` with the given arguments in the workspace root, failing on a non-zero exit.
fn cargo(root: &Path, args: &[&str]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(&cargo)
        .args(args)
        .current_dir(root)
        .status()
        .with_context(|| format!("could not start `{cargo}`"))?;
    if !status.success() {
        bail!("`cargo {}` failed with {status}", args.join(" "));
    }
    Ok(())
}

/// The validation studies, finest resolutions included. Each example prints its own table of
/// measured against expected values and exits non-zero when a goal is missed.
fn validate(root: &Path, only: &[String]) -> Result<()> {
    let studies: [(&str, &str, &str, &str); 4] = [
        ("kernels", "kernel normalisation by quadrature", "tripsph-sph-kernels", "quadrature"),
        (
            "operators",
            "operator convergence on regular and perturbed lattices",
            "tripsph-operators",
            "convergence",
        ),
        (
            "projection",
            "projection step: Taylor–Green, Poiseuille, fluids at rest",
            "tripsph-projection",
            "validation",
        ),
        (
            "capillary",
            "surface tension: static drop, diamond, liquid lens",
            "tripsph-projection",
            "capillary",
        ),
    ];
    if let Some(unknown) = only.iter().find(|o| !studies.iter().any(|s| s.0 == o.as_str())) {
        bail!("unknown study `{unknown}`; the studies are kernels, operators, projection, capillary");
    }
    let mut failed = Vec::new();
    for (key, title, package, example) in studies {
        if !only.is_empty() && !only.iter().any(|o| o == key) {
            continue;
        }
        println!("\n=== {title} ({package}, example `{example}`) ===");
        if cargo(root, &["run", "--release", "--quiet", "-p", package, "--example", example]).is_err() {
            failed.push(title);
        }
    }
    if failed.is_empty() {
        println!("\nvalidation: all studies met their goals");
        Ok(())
    } else {
        bail!(
            "validation: {} stud{} missed a goal: {}",
            failed.len(),
            if failed.len() == 1 { "y" } else { "ies" },
            failed.join(", ")
        )
    }
}
