//! The `tripsph` binary as a user meets it: `check` reports, a broken scene gets a located error
//! with a hint and exit code 2, a run writes its folder and refuses to overwrite it, `render`
//! draws a finished run, `resume --end-time` continues it, `--json` is machine-readable.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn tripsph(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tripsph")).args(args).current_dir(cwd).output().expect("the binary runs")
}

fn case(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases").join(name)
}

fn text(o: &[u8]) -> String {
    String::from_utf8_lossy(o).into_owned()
}

#[test]
fn check_reports_limits_tensions_and_the_lens_prediction() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tripsph(&["check", case("lens-crude.ron").to_str().unwrap()], tmp.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    for want in [
        "capillary",
        "← binds",
        "γ^lens = 0.5000",
        "partial wetting",
        "Neumann angles 120.0°",
        "Oh",
        "memory",
        "h_over_dx",
        "2240 steps at the binding limit",
        "ms a step (steps 2–6 timed here",
        "terms each step computes",
        "CSF, 3 colour fields (top, bottom, lens)",
        "body force       none (no gravity)",
        "incremental projection: conjugate gradient + AMG",
    ] {
        assert!(s.contains(want), "`{want}` missing from:\n{s}");
    }
    let json = tripsph(&["check", case("static-drop.ron").to_str().unwrap(), "--json"], tmp.path());
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("valid JSON");
    assert_eq!(v["binding_limit"], "capillary");
    assert_eq!(v["terms"]["interface force"], "CSF, 1 colour field (outer)");
    assert_eq!(v["terms"]["shifting"], "Xu, β = 0.04, tangential only next to interfaces");
    let (per_step, total) =
        (v["seconds_per_step"].as_f64().unwrap(), v["estimated_seconds"].as_f64().unwrap());
    let output = v["estimated_output_seconds"].as_f64().unwrap();
    let steps = v["estimated_steps"].as_f64().unwrap();
    assert!(per_step > 0.0 && output > 0.0 && ((total - output) / per_step - steps).abs() < 1e-6 * steps);
}

#[test]
fn check_times_trial_steps_and_reports_one_that_fails() {
    // Sixty times the capillary step with the plain projection blows the drop apart within a
    // few steps: check says so instead of estimating a cost.
    let tmp = tempfile::tempdir().unwrap();
    let scene = case("static-drop.ron");
    let args = [
        "check",
        scene.to_str().unwrap(),
        "--set",
        "resolution=30",
        "--set",
        "solver.time_step=adaptive(capillary: 60.0)",
        "--threads",
        "1",
    ];
    let out = tripsph(&args, tmp.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let s = text(&out.stdout);
    assert!(s.contains("warning: the trial steps failed") && s.contains("diverged"), "{s}");
    assert!(!s.contains("ms a step"), "no cost from a failed trial:\n{s}");
}

#[test]
fn a_broken_scene_gets_file_line_column_and_a_hint() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = std::fs::read_to_string(case("static-drop.ron")).unwrap().replace("end_time:", "end_tim:");
    let path = tmp.path().join("broken.ron");
    std::fs::write(&path, scene).unwrap();
    let out = tripsph(&["check", "broken.ron"], tmp.path());
    assert_eq!(out.status.code(), Some(2));
    let err = text(&out.stderr);
    assert!(err.contains("broken.ron:"), "{err}");
    assert!(err.contains("end_time"), "the nearest field is suggested: {err}");

    let bad_value = tripsph(
        &["check", case("static-drop.ron").to_str().unwrap(), "--set", "phases.1.density=-1"],
        tmp.path(),
    );
    assert_eq!(bad_value.status.code(), Some(2));
    assert!(text(&bad_value.stderr).contains("density must be positive"));
}

#[test]
fn run_writes_a_folder_refuses_to_overwrite_and_renders() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = case("static-drop.ron");
    let args = [
        "run",
        scene.to_str().unwrap(),
        "--set",
        "resolution=20",
        "--set",
        "end_time=0.02",
        "--out",
        "drop",
        "--quiet",
    ];
    let out = tripsph(&args, tmp.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    assert!(text(&out.stdout).contains("Laplace"), "{}", text(&out.stdout));
    for f in
        ["manifest.json", "scene.ron", "diagnostics.csv", "particles.pvd", "state.json", "checkpoint.json"]
    {
        assert!(tmp.path().join("drop").join(f).exists(), "{f}");
    }
    let again = tripsph(&args, tmp.path());
    assert_eq!(again.status.code(), Some(2));
    assert!(text(&again.stderr).contains("--force"));
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(tripsph(&forced, tmp.path()).status.success());

    let render = tripsph(&["render", "drop", "--field", "pressure", "--json"], tmp.path());
    assert!(render.status.success(), "{}", text(&render.stderr));
    let v: serde_json::Value = serde_json::from_slice(&render.stdout).unwrap();
    let first = v["written"][0].as_str().unwrap();
    assert!(first.contains("render_pressure"), "{first}");
    let bad = tripsph(&["render", "drop", "--field", "presure"], tmp.path());
    assert_eq!(bad.status.code(), Some(2), "a bad argument");
    assert!(text(&bad.stderr).contains("pressure"));

    // A folder of someone else's is refused, --force or not, with exit 2 and nothing touched.
    std::fs::create_dir_all(tmp.path().join("mine")).unwrap();
    std::fs::write(tmp.path().join("mine/notes.txt"), "mine").unwrap();
    let mut elsewhere = forced.clone();
    elsewhere[7] = "mine";
    let refused = tripsph(&elsewhere, tmp.path());
    assert_eq!(refused.status.code(), Some(2), "{}", text(&refused.stderr));
    assert!(text(&refused.stderr).contains("choose another --out"), "{}", text(&refused.stderr));
    assert_eq!(std::fs::read_dir(tmp.path().join("mine")).unwrap().count(), 1);

    // A finished run goes on to a later end; an end it has reached is refused with the fix.
    let early = tripsph(&["resume", "drop", "--end-time", "0.01", "--quiet"], tmp.path());
    assert_eq!(early.status.code(), Some(2));
    assert!(text(&early.stderr).contains("--end-time"), "{}", text(&early.stderr));
    let on = tripsph(&["resume", "drop", "--end-time", "0.03", "--json"], tmp.path());
    assert!(on.status.success(), "{}", text(&on.stderr));
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("drop/checkpoint.json")).unwrap()).unwrap();
    let t = state["state"]["state"]["time"].as_f64().unwrap();
    assert!((t - 0.03).abs() < 1e-12, "the run went on to t = 0.03, not {t}");
}

#[test]
fn a_phase_that_does_not_keep_its_area_is_warned_about_at_the_end() {
    // The crude lens at 30² (about 45 particles across the lens) squeezes its lens phase by
    // 3.8 % by t = 1.5; at 50² it stays within 1.4 %, below the warning's 2 % (and at 20² the
    // scene's eight times the capillary step takes it past the 5 % stop).
    let tmp = tempfile::tempdir().unwrap();
    let scene = case("lens-crude.ron");
    let mut args = vec!["run", scene.to_str().unwrap(), "--out", "lens", "--quiet"];
    for set in ["resolution=30", "end_time=1.5", "output.vtu=false", "output.png=false"] {
        args.extend(["--set", set]);
    }
    let out = tripsph(&args, tmp.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(stdout.contains("less area than its particles carry"), "{stdout}");
    assert!(stdout.contains("max_dilatation"), "{stdout}");
    args[3] = "lens-json";
    args[4] = "--json";
    let out = tripsph(&args, tmp.path());
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let d = v["largest_dilatation"]["value"].as_f64().unwrap();
    assert!((-0.05..-0.02).contains(&d), "the lens phase's dilatation {d}");
}

#[test]
fn threads_beyond_the_cores_are_capped_and_a_batch_job_sees_progress_lines() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = case("static-drop.ron");
    let base = ["run", scene.to_str().unwrap(), "--set", "resolution=20", "--set", "end_time=0.02"];
    let cores = std::thread::available_parallelism().unwrap().get();
    let many = (cores + 3).to_string();
    let mut args = base.to_vec();
    args.extend(["--out", "capped", "--threads", &many]);
    let out = tripsph(&args, tmp.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let err = text(&out.stderr);
    assert!(err.contains(&format!("using {cores}")) && err.contains("--oversubscribe"), "{err}");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("capped/manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["threads"].as_u64(), Some(cores as u64));
    // stderr is a pipe here, as in a batch job: plain progress lines instead of a bar.
    assert!(err.lines().any(|l| l.starts_with("t = ") && l.contains("steps/s")), "{err}");

    let mut args = base.to_vec();
    args.extend(["--out", "over", "--threads", &many, "--oversubscribe", "--quiet"]);
    let out = tripsph(&args, tmp.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(tmp.path().join("over/manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["threads"].as_u64(), Some(cores as u64 + 3));
}

/// `tripsph check` says when a scene lies outside what the stability map has shown accurate,
/// naming the axis, and is silent inside it.
#[test]
fn check_warns_outside_the_stability_map() {
    let tmp = tempfile::tempdir().unwrap();
    let drop = case("static-drop.ron");
    let warnings = |set: &[&str]| {
        let mut args =
            vec!["check", drop.to_str().unwrap(), "--json", "--threads", "1", "--set", "resolution=20"];
        for s in set {
            args.extend(["--set", s]);
        }
        let out = tripsph(&args, tmp.path());
        assert!(out.status.success(), "{}", text(&out.stderr));
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
        v["warnings"].as_array().unwrap().iter().map(|w| w.as_str().unwrap().to_string()).collect::<Vec<_>>()
    };
    assert!(warnings(&[]).is_empty(), "the paper's regime is inside the map");
    let low = ["phases.0.viscosity=0.01", "phases.1.viscosity=0.01"];
    assert!(warnings(&low).iter().any(|w| w.starts_with("Oh = 0.022")), "{:?}", warnings(&low));
    let settled = [low[0], low[1], "solver.incremental_pressure=true", "csf.smooth_curvature=true"];
    assert!(warnings(&settled).iter().all(|w| !w.starts_with("Oh")), "{:?}", warnings(&settled));
    let heavy = warnings(&["phases.1.density=1000"]);
    assert!(heavy.iter().any(|w| w.starts_with("density ratio")), "{heavy:?}");
    let viscous = warnings(&["phases.1.viscosity=100"]);
    assert!(viscous.iter().any(|w| w.starts_with("viscosity ratio")), "{viscous:?}");
}

/// The planner proposes a setting from the built-in matrix with the overrides that apply it,
/// and the overrides are valid; a target not written as a percentage is refused, and a matrix
/// that is not one is refused with its file named.
#[test]
fn check_plans_for_a_target_error_and_refuses_a_bad_target() {
    let tmp = tempfile::tempdir().unwrap();
    let scene = case("static-drop.ron");
    let scene = scene.to_str().unwrap();
    let out =
        tripsph(&["check", scene, "--set", "resolution=30", "--target-error", "10%", "--json"], tmp.path());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("valid JSON");
    let pick = &v["plan"]["pick"];
    let band = pick["error_percent_band"].as_array().expect("an error band");
    assert!(band.iter().all(|e| e.as_f64().is_some_and(|e| e.abs() <= 10.0)), "{pick}");
    let set: Vec<&str> =
        pick["set"].as_array().expect("overrides").iter().filter_map(|s| s.as_str()).collect();
    assert!(set[0].starts_with("resolution="), "{set:?}");
    // The overrides are valid --set arguments of this scene.
    let mut args = vec!["check", scene];
    for s in &set {
        args.extend(["--set", s]);
    }
    args.extend(["--threads", "1"]);
    let applied = tripsph(&args, tmp.path());
    assert!(applied.status.success(), "{:?}: {}", set, text(&applied.stderr));

    let bad = tripsph(&["check", scene, "--target-error", "1"], tmp.path());
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("percentage"), "{}", text(&bad.stderr));
    let not_a_matrix = tmp.path().join("rows.json");
    std::fs::write(&not_a_matrix, "[1, 2]").unwrap();
    let bad = tripsph(
        &["check", scene, "--target-error", "1%", "--matrix", not_a_matrix.to_str().unwrap()],
        tmp.path(),
    );
    assert_eq!(bad.status.code(), Some(2));
    assert!(text(&bad.stderr).contains("rows.json"), "{}", text(&bad.stderr));
}
