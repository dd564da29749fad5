//! The oscillating drop of `cases/oscillating-drop.ron` at a coarse resolution, through the same
//! runner as `tripsph run`: its first period against the exact viscous normal mode of a drop in
//! another fluid (the finer runs are in `cargo xtask validate capillary`).

use std::f64::consts::PI;
use std::path::Path;
use tripsph_io::run::{BuildInfo, Observer, Progress, Runner};
use tripsph_io::scene::{Scene, Source};
use tripsph_multiphase_tension::diagnostics::first_period;
use tripsph_multiphase_tension::theory::{DropModeProblem, Fluid, lamb_period};

struct Quiet;
impl Observer for Quiet {
    fn progress(&mut self, _: &Progress) {}
}

#[test]
fn drop_oscillates_with_the_period_of_its_viscous_normal_mode() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/oscillating-drop.ron");
    let (mut scene, text) = Scene::read(&path).unwrap();
    // At 50² the plain projection's third crossing lies in the spurious currents and moves with
    // the step (0.600 at Δt = 8.3e-4, none by t = 0.7 at 1e-3); the incremental one holds it.
    for s in [
        "resolution=50",
        "velocity.oscillating_drop.amplitude=0.3",
        "end_time=0.7",
        "output.every=0.7",
        "solver.incremental_pressure=true",
        "solver.pressure_corrections=0",
    ] {
        scene = scene.set(s).unwrap();
    }
    let source = Source { file: path.display().to_string(), text };
    let setup = scene.build(Some(&source)).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("drop");
    Runner::start(setup, &source.file, &dir, false, BuildInfo::default()).unwrap().run(&mut Quiet).unwrap();

    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let (kt, ka) = (col("time"), col("drop_mode2"));
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect()).collect();
    let time: Vec<f64> = rows.iter().map(|r| r[kt]).collect();
    let a2: Vec<f64> = rows.iter().map(|r| r[ka]).collect();
    let fit = first_period(&time, &a2).expect("a full period by t = 0.7");

    // The scene: R = 0.2, ρ = γ = 1, μ = 0.05 on both sides, in the unit box (closed here by a
    // circle of the same area).
    let mode = DropModeProblem {
        mode: 2,
        radius: 0.2,
        tension: 1.0,
        inner: Fluid { density: 1.0, viscosity: 0.05 },
        outer: Fluid { density: 1.0, viscosity: 0.05 },
        wall_radius: Some(1.0 / PI.sqrt()),
    }
    .solve()
    .unwrap();
    let err = fit.period / mode.period() - 1.0;
    let damping = fit.damping.unwrap();
    eprintln!(
        "50²: period {:.4} vs {:.4} ({:+.2} %), damping {damping:.3} vs {:.3}",
        fit.period,
        mode.period(),
        err * 100.0,
        mode.damping()
    );
    // Measured: +0.5 % at 50² (R/Δx = 10) with the incremental projection (−1.6 % with
    // the plain one). The bound 5 % is three times the plain projection's 50² error; it rules out: Lamb's inviscid period (0.3245) is 20 % short of the
    // reference, and a tension 10 % off moves the period by 5 %.
    assert!(err.abs() < 0.05, "period error {:.2} %", err * 100.0);
    assert!((fit.period / lamb_period(2, 1.0, 1.0, 1.0, 0.2) - 1.0) > 0.15);
    // Damping: measured −3.6 % at 50² (−2.6 % with the plain projection; three peaks only, the last one near the
    // particle noise). 25 % still tells it from no damping and from viscous potential flow
    // (2n²ν/R² = 10, twice the exact 5.1).
    assert!((damping / mode.damping() - 1.0).abs() < 0.25, "damping {damping} vs {}", mode.damping());
}
