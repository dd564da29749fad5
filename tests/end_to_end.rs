//! Runs end to end through the library: a folder of valid results (VTU read back with vtkio, the
//! PVD listing every snapshot, the CSV, PNGs, manifest), a run stopped mid-way and resumed ending
//! bit-identical to an uninterrupted one, an existing run not overwritten without `force`, and
//! one writer per folder (a lock) beside read-only views.

use std::path::Path;
use tripsph_io::run::{BuildInfo, RunError, Runner};
use tripsph_io::scene::{Scene, Source};
use tripsph_tests::Quiet;
use vtkio::model::{Attribute, DataSet, Piece};

/// The lens these tests run.
fn lens_text() -> String {
    tripsph_tests::lens(24, 0.06, 0.02, 0.01)
}

fn start(dir: &Path, force: bool) -> Result<Runner, RunError> {
    let scene = Scene::parse("lens.ron", &lens_text()).unwrap();
    let setup = scene.build(Some(&Source { file: "lens.ron".into(), text: lens_text() })).unwrap();
    Runner::start(setup, "lens.ron", dir, force, BuildInfo::default())
}

#[test]
fn a_run_leaves_a_folder_of_valid_results() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("lens");
    let summary = start(&dir, false).unwrap().run(&mut Quiet { stop_after: None, steps: 0 }).unwrap();
    assert!(summary.steps > 10);
    assert_eq!(summary.comparisons.len(), 1, "the lens diameter is compared with theory");

    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
    let files: Vec<&str> = pvd.split("file=\"").skip(1).map(|s| s.split('"').next().unwrap()).collect();
    assert_eq!(files.len(), 4, "t = 0, 0.02, 0.04, 0.06: {pvd}");
    let times: Vec<&str> = pvd.split("timestep=\"").skip(1).map(|s| s.split('"').next().unwrap()).collect();
    assert_eq!(times, ["0.0", "0.02", "0.04", "0.06"], "times without float noise: {pvd}");
    // Every snapshot has the same arrays, the first (before any step) included.
    // The point arrays' names and the number of points of a snapshot.
    let arrays = |file: &str| -> (Vec<String>, usize) {
        let vtk = vtkio::Vtk::import(dir.join(file)).unwrap();
        let DataSet::UnstructuredGrid { pieces, .. } = vtk.data else { panic!("not an unstructured grid") };
        let Piece::Inline(piece) = &pieces[0] else { panic!("not inline") };
        let names = piece
            .data
            .point
            .iter()
            .filter_map(|a| match a {
                Attribute::DataArray(d) => Some(d.name.clone()),
                _ => None,
            })
            .collect();
        (names, piece.num_points())
    };
    let first = arrays(files[0]).0;
    for f in &files[1..] {
        assert_eq!(arrays(f).0, first, "{f} has other arrays than {}", files[0]);
    }
    for want in ["tension_force", "colour_lens", "curvature", "density", "mass"] {
        assert!(first.iter().any(|n| n == want), "{want} missing at t = 0: {first:?}");
    }
    let (names, n_points) = arrays(files[3]);
    for want in
        ["velocity", "pressure", "phase", "number_density", "tension_force", "curvature", "colour_lens"]
    {
        assert!(names.iter().any(|n| n == want), "field {want} missing from {names:?}");
    }
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("state.json")).unwrap()).unwrap();
    assert_eq!(n_points, state["state"]["position"].as_array().unwrap().len());

    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    for want in
        ["time", "dt", "kinetic_energy", "max_speed", "pressure_iterations", "lens_diameter", "area_lens"]
    {
        assert!(header.contains(&want), "{want} not in {header:?}");
    }
    assert!(csv.lines().count() >= 7, "diagnostics every 0.004 by default");
    // A fresh lattice has no hole larger than its own cells (0.71 Δx for a square one).
    let k = header.iter().position(|c| *c == "max_void").expect("a max_void column");
    let first: f64 = csv.lines().nth(1).unwrap().split(',').nth(k).unwrap().parse().unwrap();
    assert!((0.5..=0.75).contains(&first), "max_void at t = 0: {first}");
    // The phases' dilatation is measured from the first step on, and a lens keeps its area.
    let k = header.iter().position(|c| *c == "max_dilatation").expect("a max_dilatation column");
    let dil: Vec<f64> = csv.lines().skip(1).map(|l| l.split(',').nth(k).unwrap().parse().unwrap()).collect();
    assert!(dil[0].is_nan(), "no dilatation before the first step: {}", dil[0]);
    assert!(dil[1..].iter().all(|d| d.abs() < 0.02), "dilatation {dil:?}");
    for png in ["particles_00000000.png", "energy.png", "lens_diameter.png"] {
        let bytes = std::fs::read(dir.join("png").join(png)).unwrap_or_else(|e| panic!("{png}: {e}"));
        assert_eq!(&bytes[1..4], b"PNG");
    }
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(manifest["status"], "finished");
    assert!(manifest["wall_seconds_by_part"].as_array().unwrap().len() >= 7);

    // A second run into the same folder is refused, then allowed with force.
    assert!(matches!(start(&dir, false), Err(RunError::Exists { .. })));
    std::fs::write(dir.join("particles_99999999.vtu"), "stale").unwrap();
    assert!(start(&dir, true).is_ok());
    assert!(!dir.join("particles_99999999.vtu").exists(), "a forced run clears the earlier snapshots");
    assert!(!dir.join("png").join("energy.png").exists(), "and its pictures");
}

#[test]
fn an_interrupted_run_resumes_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let cut = tmp.path().join("cut");
    start(&whole, false).unwrap().run(&mut Quiet { stop_after: None, steps: 0 }).unwrap();

    // Stop after 13 steps: past a checkpoint, between snapshots and diagnostics rows.
    let err = start(&cut, false).unwrap().run(&mut Quiet { stop_after: Some(13), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { .. }), "{err}");
    let manifest = std::fs::read_to_string(cut.join("manifest.json")).unwrap();
    assert!(manifest.contains("interrupted"));
    Runner::resume(&cut, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();

    assert_same_results(&whole, &cut);
}

/// The final state byte for byte, the diagnostics and the snapshot series of two run folders.
fn assert_same_results(a: &Path, b: &Path) {
    let state = |d: &Path| std::fs::read(d.join("state.json")).unwrap();
    assert!(state(a) == state(b), "final states differ");
    for file in ["diagnostics.csv", "particles.pvd"] {
        let text = |d: &Path| std::fs::read_to_string(d.join(file)).unwrap();
        assert_eq!(text(a), text(b), "{file} differs");
    }
}

#[test]
fn a_finished_run_continues_to_a_later_end_bit_identical() {
    let tmp = tempfile::tempdir().unwrap();
    let long = tmp.path().join("long");
    let short = tmp.path().join("short");
    let scene = Scene::parse("lens.ron", &lens_text()).unwrap().set("end_time=0.08").unwrap();
    let text = scene.to_ron();
    let setup = scene.build(Some(&Source { file: "lens.ron".into(), text })).unwrap();
    // The same output grid as the short run (its default would follow the end time).
    assert_eq!(setup.output_every, 0.02);
    Runner::start(setup, "lens.ron", &long, false, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    start(&short, false).unwrap().run(&mut Quiet { stop_after: None, steps: 0 }).unwrap();

    let err = Runner::resume_to(&short, BuildInfo::default(), 0.06).err().expect("not after t = 0.06");
    assert!(matches!(err, RunError::EndNotAfter { .. }), "{err}");
    assert!(err.to_string().contains("--end-time"), "{err}");
    Runner::resume_to(&short, BuildInfo::default(), 0.08)
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    assert_same_results(&long, &short);
    let scene = std::fs::read_to_string(short.join("scene.ron")).unwrap();
    assert!(scene.contains("end_time: 0.08"), "the folder's scene records the new end:\n{scene}");
}

#[test]
fn the_summary_says_when_a_figure_is_still_moving() {
    let tmp = tempfile::tempdir().unwrap();
    let scene =
        Scene::parse("lens.ron", &lens_text()).unwrap().set("output.diagnostics_every=0.001").unwrap();
    let text = scene.to_ron();
    let setup = scene.build(Some(&Source { file: "lens.ron".into(), text })).unwrap();
    let summary = Runner::start(setup, "lens.ron", &tmp.path().join("lens"), false, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    let lens = &summary.comparisons[0];
    // The circle is opening into a lens at t = 0.06 (its diameter grows by a few per cent per
    // hundredth): the change over the last tenth is of that order, not zero.
    let change = lens.recent_change.expect("six rows a tenth");
    assert!(change > 1e-3, "the opening lens moved by {change:e} over the last tenth");
    assert!(lens.error() < 0.0, "the lens is still short of its equilibrium diameter");
}

#[test]
fn one_writer_per_folder_and_a_read_only_view_that_writes_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("lens");
    let err = start(&dir, false).unwrap().run(&mut Quiet { stop_after: Some(13), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { .. }), "{err}");
    let lock_free = || {
        let f = std::fs::File::open(dir.join("run.lock")).unwrap();
        f.try_lock().is_ok()
    };
    assert!(lock_free(), "the lock goes with the runner");
    let listing = |d: &Path| {
        let mut files: Vec<(String, Vec<u8>)> = std::fs::read_dir(d)
            .unwrap()
            .flatten()
            .filter(|e| e.path().is_file())
            .map(|e| (e.file_name().to_string_lossy().into_owned(), std::fs::read(e.path()).unwrap()))
            .collect();
        files.sort();
        files
    };
    let before = listing(&dir);

    // While one runner holds the folder, a second writer is refused before it touches a file.
    let writer = Runner::resume(&dir, BuildInfo::default()).unwrap();
    let err = Runner::resume(&dir, BuildInfo::default()).err().expect("the folder is in use");
    assert!(matches!(err, RunError::Locked { pid, .. } if pid == Some(std::process::id())), "{err}");
    assert!(err.to_string().contains("run.lock"), "{err}");
    assert!(matches!(start(&dir, true).err(), Some(RunError::Locked { .. })), "--force does not break in");
    // A read-only view works alongside and cannot run.
    let mut view = Runner::inspect(&dir).unwrap();
    assert!(view.simulation().state().step > 0);
    assert!(matches!(view.run(&mut Quiet { stop_after: None, steps: 0 }), Err(RunError::ReadOnly { .. })));
    drop(writer);

    // The folder is as the interrupted run left it, manifest included: neither the refused
    // writers, nor the view, nor the writer dropped without running changed a byte.
    let after = listing(&dir);
    assert_eq!(
        after.iter().map(|f| &f.0).collect::<Vec<_>>(),
        before.iter().map(|f| &f.0).collect::<Vec<_>>()
    );
    assert!(after == before, "files changed without a run");

    // A lock file left by a process that no longer exists holds no lock: the folder is free.
    std::fs::write(dir.join("run.lock"), "4294967294").unwrap();
    Runner::resume(&dir, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    assert!(lock_free());
}

const SETTLING_DROP: &str = r#"(
    domain: (max: (1.0, 1.0)),
    resolution: 20,
    phases: [(name: "outer"), (name: "drop")],
    tension: {"outer": {"drop": 1.0}},
    regions: [(phase: "drop", shape: circle(centre: (0.5, 0.5), radius: 0.3))],
    end_time: 3.0,
    until: settled(diagnostic: "drop_pressure_jump", tolerance: 1e-3, over: 0.1),
    output: (every: 0.5, diagnostics_every: 0.02, checkpoint_every: 0.1, png: false),
    diagnostics: [drop(phase: "drop")],
)"#;

fn start_settling(dir: &Path) -> Runner {
    let scene = Scene::parse("drop.ron", SETTLING_DROP).unwrap();
    let setup = scene.build(Some(&Source { file: "drop.ron".into(), text: SETTLING_DROP.into() })).unwrap();
    Runner::start(setup, "drop.ron", dir, false, BuildInfo::default()).unwrap()
}

/// Means of column `k` over (end − w, end] and the window before it, from the CSV's rows.
fn window_change(rows: &[Vec<f64>], k: usize, end: f64, w: f64) -> f64 {
    let mean = |a: f64, b: f64| {
        let sel: Vec<f64> = rows.iter().filter(|r| r[0] > a && r[0] <= b).map(|r| r[k]).collect();
        sel.iter().sum::<f64>() / sel.len() as f64
    };
    mean(end - w, end) / mean(end - 2.0 * w, end - w) - 1.0
}

#[test]
fn a_run_stops_at_the_first_row_where_its_diagnostic_has_settled() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("drop");
    let summary = start_settling(&dir).run(&mut Quiet { stop_after: None, steps: 0 }).unwrap();
    let settled = summary.settled.expect("the drop's jump settles long before t = 3");
    assert!(settled.time < 1.0, "stopped at t = {}", settled.time);
    assert!(settled.change.abs() <= 1e-3);

    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let mut lines = csv.lines();
    let k = lines.next().unwrap().split(',').position(|c| c == "drop_pressure_jump").unwrap();
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap_or(f64::NAN)).collect()).collect();
    let last = rows.last().unwrap();
    assert_eq!(last[0], settled.time, "the last row is the one that settled");
    let change = window_change(&rows, k, settled.time, 0.1);
    assert!((change - settled.change).abs() < 1e-12, "{change} against {}", settled.change);
    // One row earlier the condition did not hold yet, or the run would have stopped there.
    let before = rows[rows.len() - 2][0];
    if before >= 0.2 - 1e-9 {
        assert!(window_change(&rows[..rows.len() - 1], k, before, 0.1).abs() > 1e-3);
    }
    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
    let last_snapshot: f64 =
        pvd.split("timestep=\"").last().unwrap().split('"').next().unwrap().parse().unwrap();
    assert!((last_snapshot - settled.time).abs() < 1e-9, "the last state is a snapshot: {pvd}");
    let manifest = std::fs::read_to_string(dir.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"status\": \"finished\""));
}

#[test]
fn a_resumed_run_settles_where_a_continuous_one_does() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    let cut = tmp.path().join("cut");
    start_settling(&whole).run(&mut Quiet { stop_after: None, steps: 0 }).unwrap();
    let err = start_settling(&cut).run(&mut Quiet { stop_after: Some(40), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { .. }), "{err}");
    let summary = Runner::resume(&cut, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    assert!(summary.settled.is_some());
    assert_same_results(&whole, &cut);
}

#[test]
fn an_end_condition_on_a_column_the_scene_does_not_record_is_refused() {
    let text = SETTLING_DROP.replace("\"drop_pressure_jump\"", "\"drop_presure_jump\"");
    let scene = Scene::parse("drop.ron", &text).unwrap();
    let err = scene.build(Some(&Source { file: "drop.ron".into(), text: text.clone() })).err().unwrap();
    let msg = format!("{err:?}");
    assert!(msg.contains("until.diagnostic") && msg.contains("drop_pressure_jump"), "{msg}");
    let short = SETTLING_DROP.replace("over: 0.1", "over: 0.03");
    let scene = Scene::parse("drop.ron", &short).unwrap();
    let err = scene.build(Some(&Source { file: "drop.ron".into(), text: short.clone() })).err().unwrap();
    assert!(format!("{err:?}").contains("until.over"), "{err:?}");
}

/// The times of a run folder's diagnostics rows and its final state.
fn rows_and_state(dir: &Path, text: &str) -> (Vec<f64>, Vec<u8>) {
    let scene = Scene::parse("lens.ron", text).unwrap();
    let setup = scene.build(Some(&Source { file: "lens.ron".into(), text: text.to_string() })).unwrap();
    Runner::start(setup, "lens.ron", dir, false, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let times = csv.lines().skip(1).map(|l| l.split(',').next().unwrap().parse().unwrap()).collect();
    (times, std::fs::read(dir.join("state.json")).unwrap())
}

#[test]
fn rows_are_taken_at_the_first_step_that_reaches_them_and_never_shorten_a_step() {
    // A row cadence finer than any step records every step; the default cadence (0.004) must
    // then give the same steps and the same final state, with each row at the first step at or
    // after its time.
    let tmp = tempfile::tempdir().unwrap();
    let with =
        |every: &str| lens_text().replace("output: (", &format!("output: (diagnostics_every: {every}, "));
    let (steps, fine_state) = rows_and_state(&tmp.path().join("fine"), &with("1e-5"));
    let (rows, state) = rows_and_state(&tmp.path().join("coarse"), &with("0.004"));
    assert!(fine_state == state, "the row cadence changed the solution");
    assert!(
        rows.len() < steps.len(),
        "{} rows for {} states: some steps span no row time",
        rows.len(),
        steps.len()
    );
    let end = 0.06;
    let mut expected = vec![0.0];
    for k in 1..15 {
        let mark = k as f64 * 0.004;
        let first = *steps.iter().find(|&&t| t >= mark - 1e-12).unwrap();
        if expected.last() != Some(&first) {
            expected.push(first);
        }
    }
    if expected.last() != Some(&end) {
        expected.push(*steps.last().unwrap());
    }
    assert_eq!(rows, expected, "rows at the first step reaching each multiple of 0.004");
}

#[test]
fn the_last_state_is_in_the_outputs_when_the_end_is_off_the_output_grid() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("lens");
    let text = lens_text().replace("end_time: 0.06,", "end_time: 0.05,");
    let scene = Scene::parse("lens.ron", &text).unwrap();
    let setup = scene.build(Some(&Source { file: "lens.ron".into(), text: text.clone() })).unwrap();
    Runner::start(setup, "lens.ron", &dir, false, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    let pvd = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
    assert!(pvd.contains("timestep=\"0.05\""), "a snapshot at the end, t = 0.05: {pvd}");
    let csv = std::fs::read_to_string(dir.join("diagnostics.csv")).unwrap();
    let last: f64 = csv.lines().last().unwrap().split(',').next().unwrap().parse().unwrap();
    assert!((last - 0.05).abs() < 1e-12, "the last row is at the end: {last}");
    let state: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("state.json")).unwrap()).unwrap();
    let step = state["state"]["step"].as_u64().unwrap();
    assert!(dir.join("png").join(format!("particles_{step:08}.png")).exists(), "and its picture");
}

#[test]
fn probes_sample_points_and_lines_and_resume_bit_identical() {
    let text = lens_text().replace(
        "diagnostics: [",
        "probes: [point(name: \"centre\", at: (0.5, 0.5)), line(name: \"axis\", from: (0.5, 0.1), to: (0.5, 0.9), points: 9)],\n    diagnostics: [",
    );
    let run = |dir: &Path, stop: Option<u64>| {
        let scene = Scene::parse("lens.ron", &text).unwrap();
        let setup = scene.build(Some(&Source { file: "lens.ron".into(), text: text.clone() })).unwrap();
        Runner::start(setup, "lens.ron", dir, false, BuildInfo::default())
            .unwrap()
            .run(&mut Quiet { stop_after: stop, steps: 0 })
    };
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    run(&whole, None).unwrap();
    let read = |d: &Path, f: &str| std::fs::read_to_string(d.join("probes").join(f)).unwrap();
    let centre = read(&whole, "centre.csv");
    let header: Vec<&str> = centre.lines().next().unwrap().split(',').collect();
    assert_eq!(
        header,
        ["time", "x", "y", "pressure", "u", "v", "fraction_top", "fraction_bottom", "fraction_lens"]
    );
    let rows: Vec<Vec<f64>> =
        centre.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    // Every diagnostics interval (0.004) from 0 to 0.06, the end included.
    assert_eq!(rows.len(), 16, "{centre}");
    for r in &rows {
        assert!(r[3].is_finite() && r[4].is_finite() && r[5].is_finite(), "{r:?}");
        let fractions: f64 = r[6..].iter().sum();
        assert!((fractions - 1.0).abs() < 1e-12, "the fractions sum to one: {r:?}");
        assert!(r[8] > 0.99, "the centre is inside the lens: {r:?}");
    }
    // The lens's Laplace pressure: the centre is above the far field.
    let axis = read(&whole, "axis.csv");
    let axis_rows: Vec<Vec<f64>> =
        axis.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    assert_eq!(axis_rows.len(), 16 * 9);
    let last = &axis_rows[axis_rows.len() - 9..];
    assert!((last[8][1] - 0.8).abs() < 1e-12, "s runs along the line: {:?}", last[8]);
    assert!(last[4][4] > last[0][4] + 0.5, "pressure inside the lens above the top layer's: {last:?}");

    let cut = tmp.path().join("cut");
    assert!(matches!(run(&cut, Some(13)), Err(RunError::Interrupted { .. })));
    Runner::resume(&cut, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    for f in ["centre.csv", "axis.csv"] {
        assert_eq!(read(&whole, f), read(&cut, f), "{f} after a resume");
    }
    let manifest = std::fs::read_to_string(whole.join("manifest.json")).unwrap();
    assert!(manifest.contains("probes/axis.csv"), "the manifest lists the probes");
}

#[test]
fn a_rising_bubble_reports_its_benchmark_quantities() {
    // The rising-bubble case at 20 particles across (R/Δx = 5), to t = 0.3: the bubble starts
    // round (the colour's perimeter falls short of the circle's by O((h/R)²): measured 3.4 % at
    // R/Δx = 5 and 0.6 % at 10, so the circularity starts at 1.034 and 1.006), stays on
    // the axis by symmetry, and rises ever faster from rest under buoyancy, as Hysing et al.'s
    // does until t ≈ 0.9; the summary carries the extremes of the rows.
    let text =
        std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../cases/rising-bubble.ron"))
            .unwrap();
    let scene = Scene::parse("rising-bubble.ron", &text).unwrap();
    let scene = scene.set("resolution=20").unwrap().set("end_time=0.3").unwrap();
    let setup = scene.build(None).unwrap();
    let tmp = tempfile::tempdir().unwrap();
    let summary = Runner::start(setup, "rising-bubble.ron", tmp.path(), false, BuildInfo::default())
        .unwrap()
        .run(&mut Quiet { stop_after: None, steps: 0 })
        .unwrap();
    let csv = std::fs::read_to_string(tmp.path().join("diagnostics.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|c| *c == name).unwrap();
    let rows: Vec<Vec<f64>> =
        csv.lines().skip(1).map(|l| l.split(',').map(|x| x.parse().unwrap()).collect()).collect();
    let (x, y, u, c) =
        (col("bubble_x"), col("bubble_y"), col("bubble_rise_velocity"), col("bubble_circularity"));
    assert!((rows[0][c] - 1.0).abs() < 0.05, "circularity at the start {}", rows[0][c]);
    assert!((rows[0][y] - 0.5).abs() < 1e-3, "centroid at the start {}", rows[0][y]);
    for w in rows.windows(2) {
        assert!((w[1][x] - 0.5).abs() < 1e-6, "the bubble left the axis: x = {}", w[1][x]);
        assert!(w[1][y] > w[0][y] && w[1][u] > w[0][u], "not rising ever faster: {:?} then {:?}", w[0], w[1]);
    }
    let b = summary.bubble.expect("a bubble diagnostic gives a bubble summary");
    let last = rows.last().unwrap();
    assert_eq!(b.max_rise_velocity, (last[u], last[0]));
    assert_eq!(b.final_centroid_y, (last[y], last[0]));
}
