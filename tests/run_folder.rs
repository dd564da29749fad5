//! The run folder as tripsph owns it: `--force` removes only what a run wrote, a folder of
//! another tool's is refused untouched, links planted at output names are never written
//! through, one writer per folder under concurrent starts, a run stopped before its first step
//! resumes, a full disk leaves a manifest that says the run failed, and damaged checkpoints are
//! refused with the field named, never a panic (a structure-aware fuzzer included).

use proptest::prelude::*;

use std::path::{Path, PathBuf};
use std::sync::{Arc, Barrier};
use tripsph_io::run::{BuildInfo, RunError, Runner};
use tripsph_io::scene::{Scene, Source};
use tripsph_tests::Quiet;

fn quiet() -> Quiet {
    Quiet { stop_after: None, steps: 0 }
}

/// The lens these tests run.
fn lens_text() -> String {
    tripsph_tests::lens(16, 0.02, 0.01, 0.005)
}

fn start(dir: &Path, force: bool) -> Result<Runner, RunError> {
    let scene = Scene::parse("lens.ron", &lens_text()).unwrap();
    let setup = scene.build(Some(&Source { file: "lens.ron".into(), text: lens_text() })).unwrap();
    Runner::start(setup, "lens.ron", dir, force, BuildInfo::default())
}

/// Every file under `dir` with its bytes, sorted (links as their target's name).
fn listing(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap().flatten() {
            let meta = std::fs::symlink_metadata(e.path()).unwrap();
            let rel = e.path().strip_prefix(dir).unwrap().to_path_buf();
            if meta.file_type().is_dir() {
                stack.push(e.path());
            } else if meta.file_type().is_symlink() {
                out.push((rel, std::fs::read_link(e.path()).unwrap().into_os_string().into_encoded_bytes()));
            } else {
                out.push((rel, std::fs::read(e.path()).unwrap()));
            }
        }
    }
    out.sort();
    out
}

#[test]
fn force_removes_the_earlier_runs_files_and_nothing_else() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    start(&dir, false).unwrap().run(&mut quiet()).unwrap();
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    let listed: Vec<&str> =
        manifest["files"].as_array().unwrap().iter().map(|f| f.as_str().unwrap()).collect();
    for f in
        ["scene.ron", "diagnostics.csv", "checkpoint.json", "state.json", "particles.pvd", "png/energy.png"]
    {
        assert!(listed.contains(&f), "the manifest lists {f}: {listed:?}");
    }
    assert!(
        listed.iter().any(|f| f.ends_with(".vtu")) && listed.iter().any(|f| f.starts_with("png/particles_"))
    );
    for f in &listed {
        assert!(dir.join(f).exists(), "{f} is listed and exists");
    }
    // The peak memory the matrix reports, where the system tells it.
    if cfg!(target_os = "linux") {
        let peak = manifest["peak_memory_bytes"].as_u64().expect("Linux reports the peak memory");
        assert!(peak > 1 << 20, "a run holds more than a MiB: {peak}");
    }

    // The user's own files beside the run's.
    std::fs::write(dir.join("notes.txt"), "mine").unwrap();
    std::fs::write(dir.join("png").join("sketch.png"), "mine").unwrap();
    std::fs::write(dir.join("reference.vtu"), "mine").unwrap();
    // A snapshot of an earlier, longer run with the same name pattern: tripsph's, so it goes.
    std::fs::write(dir.join("particles_99999999.vtu"), "old").unwrap();

    assert!(matches!(start(&dir, false).err(), Some(RunError::Exists { .. })));
    start(&dir, true).unwrap().run(&mut quiet()).unwrap();
    for (f, text) in [("notes.txt", "mine"), ("png/sketch.png", "mine"), ("reference.vtu", "mine")] {
        assert_eq!(std::fs::read_to_string(dir.join(f)).unwrap(), text, "{f} survives --force");
    }
    assert!(!dir.join("particles_99999999.vtu").exists());
}

#[test]
fn a_folder_tripsph_did_not_write_is_refused_untouched_even_with_force() {
    let tmp = tempfile::tempdir().unwrap();
    // Another tool's run folder: its own manifest, pictures and a VTU.
    let other = tmp.path().join("other");
    std::fs::create_dir_all(other.join("png")).unwrap();
    std::fs::write(other.join("manifest.json"), r#"{"tool": "someone else", "status": "done"}"#).unwrap();
    std::fs::write(other.join("png").join("a.png"), "picture").unwrap();
    std::fs::write(other.join("result.vtu"), "data").unwrap();
    // A folder with no manifest at all, and one whose manifest is not JSON.
    let plain = tmp.path().join("plain");
    std::fs::create_dir_all(&plain).unwrap();
    std::fs::write(plain.join("data.csv"), "1,2").unwrap();
    let garbled = tmp.path().join("garbled");
    std::fs::create_dir_all(&garbled).unwrap();
    std::fs::write(garbled.join("manifest.json"), "not json").unwrap();

    for dir in [&other, &plain, &garbled] {
        let before = listing(dir);
        for force in [false, true] {
            let err = start(dir, force).err().expect("refused");
            assert!(matches!(err, RunError::NotARun { .. }), "{err}");
            assert!(err.to_string().contains("choose another --out"), "{err}");
        }
        assert_eq!(listing(dir), before, "{} is untouched", dir.display());
    }
    // An empty folder is fine.
    let empty = tmp.path().join("empty");
    std::fs::create_dir_all(&empty).unwrap();
    start(&empty, false).unwrap();
}

#[cfg(unix)]
#[test]
fn links_at_output_names_are_never_written_through() {
    let tmp = tempfile::tempdir().unwrap();
    let target = tmp.path().join("precious.txt");
    std::fs::write(&target, "precious").unwrap();

    // The CSV writer refuses a link outright.
    let link = tmp.path().join("series.csv");
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let err = tripsph_io::CsvWriter::create(&link, &["time"]).unwrap_err();
    assert!(matches!(err, tripsph_io::Error::Link { .. }), "{err}");

    // A run whose diagnostics.csv was replaced by a link: a resume replaces the link with the
    // file and leaves the target alone, and so does a forced new run.
    let dir = tmp.path().join("run");
    let err = start(&dir, false).unwrap().run(&mut Quiet { stop_after: Some(3), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { .. }), "{err}");
    let csv = dir.join("diagnostics.csv");
    std::fs::copy(&csv, tmp.path().join("saved.csv")).unwrap();
    std::fs::remove_file(&csv).unwrap();
    std::os::unix::fs::symlink(&target, &csv).unwrap();
    // The resume reads the rows through the link (they are the target's), so give it the rows.
    std::fs::write(&target, std::fs::read(tmp.path().join("saved.csv")).unwrap()).unwrap();
    let rows = std::fs::read(&target).unwrap();
    Runner::resume(&dir, BuildInfo::default()).unwrap().run(&mut quiet()).unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), rows, "the link's target is unchanged");
    assert!(!std::fs::symlink_metadata(&csv).unwrap().file_type().is_symlink());

    std::fs::remove_file(&csv).unwrap();
    std::os::unix::fs::symlink(&target, &csv).unwrap();
    start(&dir, true).unwrap().run(&mut quiet()).unwrap();
    assert_eq!(std::fs::read(&target).unwrap(), rows, "the link's target is unchanged");

    // A link in place of the run's pictures folder is neither followed to remove the pictures
    // in its target, nor written through: the run stops and says why.
    let elsewhere = tmp.path().join("elsewhere");
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::write(elsewhere.join("particles_00000000.png"), "precious").unwrap();
    std::fs::remove_dir_all(dir.join("png")).unwrap();
    std::os::unix::fs::symlink(&elsewhere, dir.join("png")).unwrap();
    let err = start(&dir, true).and_then(|mut r| r.run(&mut quiet())).expect_err("refused");
    assert!(matches!(&err, RunError::Io(tripsph_io::Error::Link { .. })), "{err}");
    assert_eq!(std::fs::read_to_string(elsewhere.join("particles_00000000.png")).unwrap(), "precious");
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 1);
}

#[test]
fn concurrent_writers_of_one_folder_never_run_together() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let err = start(&dir, false).unwrap().run(&mut Quiet { stop_after: Some(2), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { .. }), "{err}");
    // A stale lock file (its process long gone) with garbage in it: no lock is held.
    std::fs::write(dir.join("run.lock"), "not a pid").unwrap();
    let writers = 8;
    for _ in 0..5 {
        let barrier = Arc::new(Barrier::new(writers));
        let held: Vec<bool> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..writers)
                .map(|_| {
                    let barrier = Arc::clone(&barrier);
                    let dir = dir.clone();
                    s.spawn(move || {
                        barrier.wait();
                        let runner = Runner::resume(&dir, BuildInfo::default());
                        // Every attempt is made while the winner still holds its runner.
                        barrier.wait();
                        match runner {
                            Ok(_) => true,
                            Err(RunError::Locked { .. }) => false,
                            Err(e) => panic!("{e}"),
                        }
                    })
                })
                .collect();
            handles.into_iter().map(|h| h.join().unwrap()).collect()
        });
        assert_eq!(held.iter().filter(|h| **h).count(), 1, "exactly one writer: {held:?}");
    }
}

#[test]
fn a_run_stopped_before_its_first_step_resumes_to_the_same_results() {
    let tmp = tempfile::tempdir().unwrap();
    let whole = tmp.path().join("whole");
    start(&whole, false).unwrap().run(&mut quiet()).unwrap();
    let cut = tmp.path().join("cut");
    let err = start(&cut, false).unwrap().run(&mut Quiet { stop_after: Some(0), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { step: 0, .. }), "{err}");
    let manifest = std::fs::read_to_string(cut.join("manifest.json")).unwrap();
    assert!(manifest.contains("\"interrupted\""), "{manifest}");
    Runner::resume(&cut, BuildInfo::default()).unwrap().run(&mut quiet()).unwrap();
    for file in ["state.json", "diagnostics.csv", "particles.pvd"] {
        let bytes = |d: &Path| std::fs::read(d.join(file)).unwrap();
        assert!(bytes(&whole) == bytes(&cut), "{file} differs");
    }
}

/// The checkpoint of a run stopped after two steps, as JSON.
fn checkpoint_of_a_stopped_run(dir: &Path) -> serde_json::Value {
    let err = start(dir, false).unwrap().run(&mut Quiet { stop_after: Some(2), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { .. }), "{err}");
    serde_json::from_slice(&std::fs::read(dir.join("checkpoint.json")).unwrap()).unwrap()
}

#[test]
fn damaged_checkpoints_are_refused_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let good = checkpoint_of_a_stopped_run(&dir);
    type Damage = fn(&mut serde_json::Value);
    let cases: [(&str, Damage); 5] = [
        ("velocity", |cp| {
            cp["state"]["state"]["velocity"].as_array_mut().unwrap().pop();
        }),
        ("n_fluid", |cp| {
            let n = cp["state"]["state"]["n_fluid"].as_u64().unwrap();
            cp["state"]["state"]["n_fluid"] = (n + 5).into();
        }),
        ("phase[", |cp| {
            cp["state"]["state"]["phase"][0] = 7.into();
        }),
        ("reference_volume[", |cp| {
            cp["state"]["state"]["reference_volume"][3] = (-1.0).into();
        }),
        ("snapshots[", |cp| {
            cp["schedule"]["snapshots"][0]["file"] = "../../etc/passwd".into();
        }),
    ];
    for (field, damage) in cases {
        let mut cp = good.clone();
        damage(&mut cp);
        std::fs::write(dir.join("checkpoint.json"), serde_json::to_vec(&cp).unwrap()).unwrap();
        let err = Runner::resume(&dir, BuildInfo::default()).err().expect("refused");
        assert!(matches!(err, RunError::NoCheckpoint { .. }), "{field}: {err}");
        assert!(err.to_string().contains(field), "{field}: {err}");
    }
}

/// Every path to a value inside `v` (object keys and array indices).
fn paths(v: &serde_json::Value, here: &mut Vec<String>, out: &mut Vec<Vec<String>>) {
    out.push(here.clone());
    match v {
        serde_json::Value::Object(m) => {
            for (k, x) in m {
                here.push(k.clone());
                paths(x, here, out);
                here.pop();
            }
        }
        // Arrays of particles are long: a few of their entries stand for all.
        serde_json::Value::Array(a) => {
            for i in [0, 1, a.len() / 2, a.len().saturating_sub(1)] {
                if i < a.len() {
                    here.push(i.to_string());
                    paths(&a[i], here, out);
                    here.pop();
                }
            }
        }
        _ => {}
    }
}

fn at<'a>(v: &'a mut serde_json::Value, path: &[String]) -> &'a mut serde_json::Value {
    path.iter().fold(v, |v, k| match v {
        serde_json::Value::Array(a) => &mut a[k.parse::<usize>().unwrap()],
        other => &mut other[k.as_str()],
    })
}

/// One kind of damage, by number: an array cut or grown, a number made huge, negative, zero or
/// tiny, a value replaced by null, a string, an object or a large integer.
fn damage(v: &mut serde_json::Value, how: usize) {
    match how {
        0 => match v.as_array_mut() {
            Some(a) => drop(a.pop()),
            None => *v = serde_json::Value::Null,
        },
        1 => match v.as_array_mut() {
            Some(a) => {
                if let Some(x) = a.last().cloned() {
                    a.push(x);
                }
            }
            None => *v = 1e300.into(),
        },
        2 => *v = (-1.0e300).into(),
        3 => *v = 0.into(),
        4 => *v = 1e-300.into(),
        5 => *v = (-3).into(),
        6 => *v = "x".into(),
        7 => *v = serde_json::json!({}),
        _ => *v = 4_000_000_000u64.into(),
    }
}

/// A checkpoint that claims billions of diagnostics rows (a case the fuzzer found, which once
/// aborted on the allocation) is resumed from the rows the file has, without reserving the claim.
#[test]
fn a_checkpoint_claiming_more_rows_than_the_file_has_allocates_only_what_is_there() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let mut cp = checkpoint_of_a_stopped_run(&dir);
    let rows = cp.pointer_mut("/schedule/diagnostics_rows").expect("the checkpoint counts its rows");
    *rows = serde_json::json!(4_000_000_000u64);
    std::fs::write(dir.join("checkpoint.json"), serde_json::to_vec(&cp).unwrap()).unwrap();
    if let Ok(mut runner) = Runner::resume(&dir, BuildInfo::default()) {
        let _ = runner.run(&mut quiet());
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, .. ProptestConfig::default() })]

    /// Structure-aware damage to a checkpoint (an array cut or grown, a number made huge,
    /// negative, zero or tiny, a value replaced by null, a string or an object): the resume is
    /// refused with an error or runs, and never panics.
    #[test]
    fn damaged_checkpoints_never_panic(which in any::<prop::sample::Index>(), how in 0usize..9) {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        let good = checkpoint_of_a_stopped_run(&dir);
        let mut all = Vec::new();
        paths(&good, &mut Vec::new(), &mut all);
        let path = which.get(&all).clone();
        let mut cp = good.clone();
        let v = at(&mut cp, &path);
        damage(v, how);
        std::fs::write(dir.join("checkpoint.json"), serde_json::to_vec(&cp).unwrap()).unwrap();
        if let Ok(mut runner) = Runner::resume(&dir, BuildInfo::default()) {
            let _ = runner.run(&mut quiet());
        }
    }
}

/// A run that fills its disk stops with an error, and its manifest says it failed (not
/// "running"); it resumes once there is room. Needs a small file system of its own: mounted as
/// tmpfs where the test may mount (root on Linux), otherwise reported and skipped.
#[cfg(target_os = "linux")]
#[test]
fn a_full_disk_leaves_a_manifest_that_says_the_run_failed() {
    let tmp = tempfile::tempdir().unwrap();
    let mnt = tmp.path().join("small");
    std::fs::create_dir_all(&mnt).unwrap();
    let mounted = std::process::Command::new("mount")
        .args(["-t", "tmpfs", "-o", "size=400k", "tmpfs"])
        .arg(&mnt)
        .stderr(std::process::Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    if !mounted {
        eprintln!("skipped: cannot mount a small tmpfs here (needs root)");
        return;
    }
    struct Unmount(PathBuf);
    impl Drop for Unmount {
        fn drop(&mut self) {
            let _ = std::process::Command::new("umount").arg(&self.0).status();
        }
    }
    let _guard = Unmount(mnt.clone());
    let dir = mnt.join("run");
    // Long enough to fill 400 kB with snapshots.
    let scene_text =
        lens_text().replace("end_time: 0.02", "end_time: 1.0").replace("every: 0.01", "every: 0.002");
    let scene = Scene::parse("lens.ron", &scene_text).unwrap();
    let setup = scene.build(Some(&Source { file: "lens.ron".into(), text: scene_text.clone() })).unwrap();
    let err = Runner::start(setup, "lens.ron", &dir, false, BuildInfo::default())
        .and_then(|mut r| r.run(&mut quiet()))
        .expect_err("the disk fills up");
    assert!(err.to_string().contains("No space left"), "{err}");
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).expect("a valid manifest");
    let status = manifest["status"].as_str().unwrap();
    assert!(status.starts_with("failed: ") && status.contains("No space left"), "{status}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 32, .. ProptestConfig::default() })]

    /// The same structure-aware damage to a state file that a later scene starts from
    /// (`initial: run(...)`): the scene is refused or runs, and nothing panics.
    #[test]
    fn damaged_state_files_never_panic(which in any::<prop::sample::Index>(), how in 0usize..9) {
        let tmp = tempfile::tempdir().unwrap();
        let dir = tmp.path().join("run");
        start(&dir, false).unwrap().run(&mut quiet()).unwrap();
        let good: serde_json::Value =
            serde_json::from_slice(&std::fs::read(dir.join("state.json")).unwrap()).unwrap();
        let mut all = Vec::new();
        paths(&good, &mut Vec::new(), &mut all);
        let path = which.get(&all).clone();
        let mut state = good.clone();
        let v = at(&mut state, &path);
        damage(v, how);
        std::fs::write(tmp.path().join("damaged.json"), serde_json::to_vec(&good).unwrap()).unwrap();
        let text = lens_text().replace(
            "regions: [",
            "initial: run(path: \"damaged.json\", keep: [\"lens\"]),\n    regions: [",
        )
        .replace("        (phase: \"lens\", shape: circle(centre: (0.5, 0.5), radius: 0.2)),\n", "");
        let file = tmp.path().join("from-state.ron");
        std::fs::write(&file, &text).unwrap();
        let Ok(scene) = Scene::parse(&file.display().to_string(), &text) else { panic!("the scene itself parses") };
        let source = Source { file: file.display().to_string(), text: text.clone() };
        // The undamaged file is a valid start, so the damage is what the build meets.
        scene.build(Some(&source)).expect("the undamaged state starts a scene");
        std::fs::write(tmp.path().join("damaged.json"), serde_json::to_vec(&state).unwrap()).unwrap();
        if let Ok(setup) = scene.build(Some(&source)) {
            let out = tmp.path().join("next");
            if let Ok(mut runner) = Runner::start(setup, "from-state.ron", &out, false, BuildInfo::default()) {
                let _ = runner.run(&mut Quiet { stop_after: Some(3), steps: 0 });
            }
        }
    }
}

#[test]
fn a_run_resumed_by_another_version_says_so() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path().join("run");
    let err = start(&dir, false).unwrap().run(&mut Quiet { stop_after: Some(3), steps: 0 }).unwrap_err();
    assert!(matches!(err, RunError::Interrupted { .. }), "{err}");
    let same = Runner::resume(&dir, BuildInfo::default()).unwrap();
    assert!(same.setup().warnings.iter().all(|w| !w.contains("started by")), "{:?}", same.setup().warnings);
    drop(same);
    let newer = BuildInfo { version: "9.9.9".into(), commit: Some("abcdef".into()) };
    let other = Runner::resume(&dir, newer).unwrap();
    let warned = other.setup().warnings.iter().find(|w| w.contains("started by")).expect("a warning");
    assert!(warned.contains("9.9.9 (abcdef)") && warned.contains("default"), "{warned}");
}
