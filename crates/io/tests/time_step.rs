//! Capillary time steps beyond the explicit limit: with the incremental projection the static
//! drop in a walled box stays at rest at eight times the capillary step, which needs the
//! implicit viscous solve's wall passes to converge (at three fixed passes the box corners
//! went unstable: max|v| 0.29 at t = 0.5, 70 times the converged run's).

use tripsph_io::run::{BuildInfo, Observer, Progress, Runner};
use tripsph_io::scene::{Scene, Source};

const DROP: &str = r#"(
    domain: (max: (1.0, 1.0)),
    resolution: 50,
    phases: [(name: "outer"), (name: "drop")],
    tension: {"outer": {"drop": 1.0}},
    regions: [(phase: "drop", shape: circle(centre: (0.5, 0.5), radius: 0.2))],
    solver: (incremental_pressure: true, time_step: adaptive(capillary: 8.0)),
    end_time: 0.6,
    output: (every: 0.1, diagnostics_every: 0.1, vtu: false, png: false),
    diagnostics: [drop(phase: "drop")],
)"#;

struct Quiet;

impl Observer for Quiet {
    fn progress(&mut self, _: &Progress) {}
}

#[test]
fn a_walled_drop_at_eight_capillary_steps_stays_at_rest() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = Scene::parse("drop.ron", DROP).unwrap();
    let setup = scene.build(Some(&Source { file: "drop.ron".into(), text: DROP.into() })).unwrap();
    let summary = Runner::start(setup, "drop.ron", &tmp.path().join("drop"), false, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet)
        .unwrap();
    // Eight times the capillary step, 9.0e-3 (8.3e-3 to land on the outputs): 77 steps to
    // t = 0.6, against 551 at the limit.
    assert!(summary.steps < 90, "{} steps", summary.steps);
    let get = |name: &str| summary.last[summary.columns.iter().position(|c| c == name).unwrap()];
    // Converged passes: max|v| 3.3e-3 at t = 0.6 and falling, the jump +2.6 % of γ/R; at the
    // explicit limit with the plain projection 3.0e-3 and +2.0 %.
    assert!(get("max_speed") < 1e-2, "max|v| = {}", get("max_speed"));
    let jump = get("drop_pressure_jump") / get("drop_laplace") - 1.0;
    assert!(jump.abs() < 0.04, "Laplace error {jump}");
}
