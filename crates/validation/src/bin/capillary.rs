//! The surface-tension validation for `cargo xtask validate capillary`: the scenes of `cases/`
//! run through the same runner as `tripsph run`, each into `target/validation/<study>/` (VTU,
//! CSV, PNGs), and each figure printed beside its analytic value with pass or fail.
//!
//! Studies (name them as arguments to run only some, e.g. `cargo xtask validate capillary --
//! drop lens`; `--fast` halves the resolution and does not enforce the goals):
//! - `drop`: static drop, Laplace's law at R/Δx = 10, 20 and 40 and the observed order, and the
//!   spurious currents at R/Δx = 20 once relaxed, with the settings that relax it (see
//!   [`DROP_RELAXED_END`]);
//! - `density`: the drop at R/Δx = 10 with density ratios 0.1, 10, 0.001 and 1000;
//! - `laplace-number`: the drop at R/Δx = 20 at La = 120, 1 200 and 12 000 (μ down to 0.0058) to
//!   t = 5, with the relaxed drop's settings: spurious capillary number, Laplace jump, holes;
//! - `diamond`: the paper's diamond relaxing to a circle (area and circularity);
//! - `lens`: the lens from the diamond's relaxed circle and from the crude circle (diameter and
//!   junction angles against the corrected eq. 13 and Neumann), the paper's fig. 4 as
//!   `target/validation/fig4_lens_diameter.png`, fig. 3 (|f| at t = 0.015 for both starts);
//!   each lens runs to t = 7 and is measured as the mean over the last half time unit, with a
//!   check that this mean no longer moves (see [`LENS_END`]);
//! - `asymmetric`: the lenses with γ = (1, 0.8, 0.8) and (1, 0.8, 0.6) (top|bottom, top|lens,
//!   bottom|lens; the second is not symmetric about the flat interface), measured alike;
//! - `oscillation`: the mode-2 drop at μ = 0.05 and 0.025, period and damping against the exact
//!   viscous normal mode (Lamb's period in the inviscid limit);
//! - `bubble`: the rising bubble of Hysing et al. (2009), case 1, at 40 and 80 across;
//! - `resolution`: the crude lens at 50², 100² and 200² to t = 7 (the 200² run takes several
//!   hours on two cores), each measured as in `lens`, and the observed order of the diameter
//!   error; `--fast` runs 50² and 100² to t = 2;
//! - `figures`: figs. 3 and 4 again from lens runs made earlier (e.g. with `tripsph run`).
//!
//! `--resume` reuses a finished run whose folder holds the same scene (and, for a scene started
//! from another run's state, one made after that state) and continues an interrupted one from its
//! checkpoint: an interrupted validation picks up where it stopped. Without it every run is made
//! afresh, so that a run by an older build is never reported as this one's.
//!
//! Measurement methods are those of the run diagnostics (tripsph_multiphase_tension::
//! diagnostics): interface points where the smoothed colour crosses ½ along close pairs; the lens
//! diameter is the distance between the intersections of circles fitted to the two caps away
//! from the flat interface (margin 3h), each moved back from the ½ contour to the sharp
//! interface by ½⟨x²⟩/R (the kernel's line moment; 0.10 % of d at 100²); circularity is max/min of a Fourier fit (modes 0, 2..6)
//! of the interface radius; Δp is the mean pressure deeper than 3h inside the drop minus the mean
//! farther than 3h outside; areas are Σ 1/ψ over the phase's particles.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};
use tripsph_io::picture;
use tripsph_io::run::{BuildInfo, Observer, Progress, Runner, files};
use tripsph_io::scene::Initial;
use tripsph_multiphase_tension::diagnostics;
use tripsph_multiphase_tension::theory::{DropMode, DropModeProblem, Fluid, NeumannAngles, lamb_period};
use tripsph_validation::scenes;

struct Quiet;
impl Observer for Quiet {
    fn progress(&mut self, _: &Progress) {}
}

struct Report {
    failed: Vec<String>,
}

impl Report {
    fn check(&mut self, what: &str, measured: String, goal: &str, pass: Option<bool>) {
        let verdict = match pass {
            Some(true) => "pass",
            Some(false) => "FAIL",
            None => "",
        };
        println!("  {what:<52} {measured:<34} {goal:<16} {verdict}");
        if pass == Some(false) {
            self.failed.push(what.to_string());
        }
    }
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// A run's diagnostics table.
struct Table {
    columns: Vec<String>,
    rows: Vec<Vec<f64>>,
}

impl Table {
    fn read(dir: &Path) -> Table {
        let text =
            std::fs::read_to_string(dir.join("diagnostics.csv")).expect("the run wrote its diagnostics");
        let mut lines = text.lines();
        let columns = lines.next().unwrap_or_default().split(',').map(String::from).collect();
        let rows = lines.map(|l| l.split(',').map(|x| x.parse().unwrap_or(f64::NAN)).collect()).collect();
        Table { columns, rows }
    }
    fn col(&self, name: &str) -> Vec<f64> {
        let k = self.columns.iter().position(|c| c == name).unwrap_or_else(|| panic!("no column {name}"));
        self.rows.iter().map(|r| r[k]).collect()
    }
    fn last(&self, name: &str) -> f64 {
        *self.col(name).last().unwrap_or(&f64::NAN)
    }
    /// The largest value of a column over the rows with time in [from, to] (0 when none).
    fn window_max(&self, name: &str, from: f64, to: f64) -> f64 {
        self.col("time")
            .iter()
            .zip(self.col(name))
            .filter(|&(&t, _)| t >= from - 1e-9 && t <= to + 1e-9)
            .map(|(_, v)| v)
            .fold(0.0, f64::max)
    }
    /// The largest value of a column over the whole run.
    fn max(&self, name: &str) -> f64 {
        self.window_max(name, f64::NEG_INFINITY, f64::INFINITY)
    }
}

/// The check every study makes of its runs: no hole above 1 Δx in any row.
fn hole_check(r: &mut Report, label: &str, t: &Table) {
    r.check(
        &format!("{label}: largest hole"),
        format!("{:.2} Δx", t.max("max_void")),
        "≤ 1 Δx",
        Some(t.col("max_void").iter().all(|&v| v <= 1.0)),
    );
}

/// Whether `--resume` was given: finished runs of the same scene are reused and interrupted ones
/// continued from their checkpoints, so that an interrupted validation (the 200² lens runs for
/// hours) loses nothing. Off by default, because a run made by an older build with the same
/// scene would then be reported as this build's.
static RESUME: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// The runs made by this process: a study that needs a run another study made already (the
/// crude lens at 100² is both the lens study's and the resolution study's) reuses it.
static RAN: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());

/// What `run` finds in a run folder from an earlier harness.
enum Earlier {
    /// Nothing usable: start afresh.
    None,
    /// The same scene, finished.
    Finished,
    /// The same scene, with a checkpoint to continue from.
    Interrupted,
}

/// What the folder `dir` holds for `scene` (the text `Scene::to_ron` gives). A scene that starts
/// from another run's state counts as the same only if that state is older than the folder's
/// scene file, so a diamond run again makes the relaxed lens run again.
fn earlier(dir: &Path, scene: &str, start_state: Option<&Path>) -> Earlier {
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    let recorded = dir.join(files::SCENE);
    if std::fs::read_to_string(&recorded).ok().as_deref() != Some(scene) {
        return Earlier::None;
    }
    if let Some(state) = start_state {
        match (modified(state), modified(&recorded)) {
            (Some(input), Some(run)) if input <= run => {}
            _ => return Earlier::None,
        }
    }
    if dir.join(files::STATE).exists() {
        Earlier::Finished
    } else if dir.join(files::CHECKPOINT).exists() {
        Earlier::Interrupted
    } else {
        Earlier::None
    }
}

/// Runs `case` (a file in cases/) with overrides into target/validation/`name`.
fn run(case: &str, name: &str, set: &[String]) -> (Table, PathBuf) {
    try_run(case, name, set).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// [`run`], with the scene's refusal or the solver's stop as the answer instead of a panic.
fn try_run(case: &str, name: &str, set: &[String]) -> Result<(Table, PathBuf), String> {
    let (scene, source) = scenes::read(case, set).unwrap_or_else(|e| panic!("{e}"));
    let dir = root().join("target/validation").join(name);
    let start_state = match &scene.initial {
        Initial::Run { path: state, .. } => Some(scenes::cases_dir().join(state)),
        Initial::Lattice => None,
    };
    let start = std::time::Instant::now();
    let build = BuildInfo { version: env!("CARGO_PKG_VERSION").into(), commit: None };
    let setup = scene.build(Some(&source)).map_err(|e| e.to_string())?;
    let ran_here = RAN.lock().expect("not poisoned").iter().any(|n| n == name);
    // The folder records the scene with its defaults resolved, as the setup holds it.
    let found = if ran_here || RESUME.load(std::sync::atomic::Ordering::Relaxed) {
        earlier(&dir, &setup.scene.to_ron(), start_state.as_deref())
    } else {
        Earlier::None
    };
    let mut runner = match found {
        Earlier::Finished => {
            println!("  [{name}: reused the finished run in {}]", dir.display());
            return Ok((Table::read(&dir), dir));
        }
        Earlier::Interrupted => {
            println!("  [{name}: continuing from the checkpoint in {}]", dir.display());
            Runner::resume(&dir, build).map_err(|e| e.to_string())?
        }
        Earlier::None => Runner::start(setup, &source.file, &dir, true, build).map_err(|e| e.to_string())?,
    };
    let summary = runner.run(&mut Quiet).map_err(|e| e.to_string())?;
    RAN.lock().expect("not poisoned").push(name.to_string());
    println!(
        "  [{name}: {} steps, {:.0} s wall, outputs in {}]",
        summary.steps,
        start.elapsed().as_secs_f64(),
        dir.display()
    );
    Ok((Table::read(&dir), dir))
}

/// How long the static drop at R/Δx = 20 runs to measure its currents once relaxed, and with which
/// settings. The scene's defaults level off at Ca ≈ 7.8e-4 (100², t = 3); the incremental
/// projection with the smoothed curvature decays to 1.8e-4 by t = 7.5 and no further; normals from
/// a colour smoothed twice more lower that to about 1e-4, but particles stepping over the
/// reliable-normal filter's edge then kick it to 1.3e-4 now and then, and the curvature extended
/// over the filter's edge removes those kicks (docs/measurements.md, "Normals from a smoother colour").
const DROP_RELAXED_END: f64 = 7.5;

/// The settings of the relaxed drop (see [`DROP_RELAXED_END`]).
const DROP_RELAXED_SETTINGS: [&str; 5] = [
    "solver.incremental_pressure=true",
    "solver.incremental_weight=0.95",
    "csf.smooth_curvature=true",
    "csf.normal_smoothing=2",
    "csf.extend_curvature=true",
];

/// The time at which the Laplace jump is compared across resolutions (the 200² run takes about
/// an hour on two cores to get there).
const DROP_LAPLACE_TIME: f64 = 0.5;

fn drop_study(r: &mut Report, fast: bool) {
    println!("\nStatic drop, Laplace's law (R = 0.2, γ = ρ = μ = 1, Δp at t = {DROP_LAPLACE_TIME})");
    let mut errors = Vec::new();
    // R/Δx = 10, 20, 40.
    for n in if fast { [25, 50, 100] } else { [50, 100, 200] } {
        let ratio = 0.2 * n as f64;
        let goal = (ratio - 20.0).abs() < 1e-9;
        let (t, _) = run(
            "static-drop.ron",
            &format!("drop-{n}"),
            &[format!("resolution={n}"), format!("end_time={DROP_LAPLACE_TIME}")],
        );
        let (dp, lap) = (t.last("drop_pressure_jump"), t.last("drop_laplace"));
        let err = (dp / lap - 1.0) * 100.0;
        r.check(
            &format!("R/Δx = {ratio:.0}: Δp vs γ/R"),
            format!("{dp:.4} vs {lap:.4} ({err:+.2} %)"),
            if goal { "≤ 1 %" } else { "" },
            goal.then_some(err.abs() <= 1.0),
        );
        r.check(
            &format!("R/Δx = {ratio:.0}: spurious Ca at t = {DROP_LAPLACE_TIME}"),
            format!("{:.2e}", t.last("drop_capillary_number")),
            "",
            None,
        );
        if goal {
            relaxed_drop(r, n, fast);
        }
        errors.push(err);
    }
    // An error that changes sign between resolutions has no order to speak of; say so.
    for w in errors.windows(2) {
        if w[0] * w[1] > 0.0 {
            println!("  observed order of the Δp error, R/Δx doubled: {:.2}", (w[0] / w[1]).log2());
        } else {
            println!("  Δp error changes sign ({:+.2} % → {:+.2} %): no order", w[0], w[1]);
        }
    }
}

/// The drop at R/Δx = 20 run on until relaxed, with the settings that relax it.
fn relaxed_drop(r: &mut Report, n: usize, fast: bool) {
    let end = if fast { 1.0 } else { DROP_RELAXED_END };
    let mut set: Vec<String> = DROP_RELAXED_SETTINGS.iter().map(|s| s.to_string()).collect();
    // Snapshots every half unit, as in the command in docs/measurements.md, so that the same steps are taken.
    set.extend([format!("resolution={n}"), format!("end_time={end}"), "output.every=0.5".into()]);
    println!("  relaxed drop: {}", DROP_RELAXED_SETTINGS.join(" "));
    let (t, _) = run("static-drop.ron", &format!("drop-{n}-relaxed"), &set);
    // The worst Ca over the last half time unit, so one quiet output does not pass it.
    let ca = t.window_max("drop_capillary_number", end - 0.5, f64::INFINITY);
    let (dp, lap) = (t.last("drop_pressure_jump"), t.last("drop_laplace"));
    r.check(
        &format!("relaxed: Δp vs γ/R at t = {end}"),
        format!("{dp:.4} vs {lap:.4} ({:+.2} %)", (dp / lap - 1.0) * 100.0),
        "≤ 1 %",
        Some((dp / lap - 1.0).abs() <= 0.01),
    );
    r.check(
        &format!("relaxed: Ca = μ max|v|/γ, worst over t ∈ [{}, {end}]", end - 0.5),
        format!("{ca:.2e}"),
        "≤ 1e-4",
        Some(ca <= 1e-4),
    );
}

fn diamond_study(r: &mut Report, fast: bool) -> PathBuf {
    let n = if fast { 50 } else { 100 };
    println!("\nDiamond relaxing to a circle ({n}², γ_12 = 0, γ_13 = γ_23 = 1, t = 1)");
    let (t, dir) = run("diamond.ron", "diamond", &[format!("resolution={n}")]);
    let vol = t.col("volume_lens");
    let drift = (vol[vol.len() - 1] / vol[0] - 1.0) * 100.0;
    r.check(
        "area Σ1/ψ of the drop, end vs start",
        format!("{:.5} vs {:.5} ({drift:+.2} %)", vol[vol.len() - 1], vol[0]),
        "≤ 0.5 %",
        Some(drift.abs() <= 0.5),
    );
    let radius = t.last("drop_radius");
    let area = t.last("area_lens");
    r.check(
        "fitted circle πR² vs particle area (interface bias)",
        format!("{:.5} vs {area:.5}", PI * radius * radius),
        "",
        None,
    );
    let c = t.last("drop_circularity");
    r.check("circularity max r / min r", format!("{c:.4}"), "≤ 1.01", Some(c <= 1.01));
    let (dp, lap) = (t.last("drop_pressure_jump"), t.last("drop_laplace"));
    r.check(
        "pressure jump vs γ/R",
        format!("{dp:.4} vs {lap:.4} ({:+.2} %)", (dp / lap - 1.0) * 100.0),
        "",
        None,
    );
    dir
}

/// How long the lens scenes run. The last stage of the opening is a slow viscous creep: at 50²
/// the equal-tension lens is 0.8 % short of its plateau at t = 2 and within 0.4 % from t = 4 on;
/// at 100² the lens with γ = (1, 0.8, 0.8) opens by 0.15 % per 0.1 at t = 2.5 and settles by
/// t = 4. So t = 2 measured the transient, not the equilibrium. At 100² with the default
/// density invariance a void opens at the junctions of the equal-tension lens from t ≈ 3.7 on
/// and its diameter swings by ±0.3 % (docs/measurements.md): the settled check below reports that.
/// The relaxed start creeps longer than t = 5: at 100² its half-unit means are −0.62, −0.54,
/// −0.52, −0.48, −0.42 and −0.43 % over [4, 4.5] … [6.5, 7], so it runs to t = 7 (the creep of
/// 0.08 % per half unit at t = 5 passed the settled check and still moved the figure by 0.1 %).
const LENS_END: f64 = 7.0;

/// The window over which a settled lens is averaged: after the creep, particle rearrangements
/// near the junctions move the measured diameter by ±0.2 % from one output to the next.
const SETTLE_WINDOW: f64 = 0.5;

/// A settled run's diameter changes by less than this (per cent, between the means of the last
/// two windows): a fifth of the tightest diameter goal. The settled lens with γ = (1, 0.8, 0.8)
/// at 100² changes by 0.01 % between t ∈ [4, 4.5] and [4.5, 5].
const SETTLED_DRIFT: f64 = 0.1;

/// Mean of `y` over the rows with `t` in [from, to).
fn window_mean(t: &[f64], y: &[f64], from: f64, to: f64) -> f64 {
    let sel: Vec<f64> =
        t.iter().zip(y).filter(|&(&ti, _)| ti >= from - 1e-9 && ti < to - 1e-9).map(|(_, &v)| v).collect();
    sel.iter().sum::<f64>() / sel.len() as f64
}

/// How far a measured angle is from theory; an angle that could not be measured (NaN) misses by
/// infinitely much, since `f64::max` would otherwise drop it and let the check pass.
fn angle_miss(got: f64, theory: f64) -> f64 {
    if got.is_finite() { (got - theory).abs() } else { f64::INFINITY }
}

/// Checks a settled lens against theory and returns its diameter error in per cent.
fn lens_check(r: &mut Report, label: &str, t: &Table, goal: Option<f64>, angles: [f64; 3]) -> f64 {
    let time = t.col("time");
    let end = *time.last().unwrap_or(&f64::NAN);
    let last = |name: &str| window_mean(&time, &t.col(name), end - SETTLE_WINDOW, end + 1.0);
    let before =
        |name: &str| window_mean(&time, &t.col(name), end - 2.0 * SETTLE_WINDOW, end - SETTLE_WINDOW);
    let (d, th) = (last("lens_diameter"), last("lens_theory"));
    let drift = (d / before("lens_diameter") - 1.0) * 100.0;
    r.check(
        &format!("{label}: settled (change of the mean over the last {SETTLE_WINDOW})"),
        format!("{drift:+.3} % at t = {end:.1}"),
        &format!("≤ {SETTLED_DRIFT} %"),
        Some(drift.abs() <= SETTLED_DRIFT),
    );
    let err = (d / th - 1.0) * 100.0;
    r.check(
        &format!("{label}: transverse diameter (mean, last {SETTLE_WINDOW})"),
        format!("{d:.4} vs {th:.4} ({err:+.2} %)"),
        &goal.map_or(String::new(), |g| format!("≤ {g} %")),
        goal.map(|g| err.abs() <= g),
    );
    let got = [last("phi_top"), last("phi_bottom"), last("phi_lens")];
    let worst = got.iter().zip(angles).map(|(g, a)| angle_miss(*g, a)).fold(0.0, f64::max);
    r.check(
        &format!("{label}: angles top/bottom/lens"),
        format!("{:.1}° {:.1}° {:.1}°", got[0], got[1], got[2]),
        &format!("±2° of {:.1}/{:.1}/{:.1}", angles[0], angles[1], angles[2]),
        Some(worst <= 2.0),
    );
    let side = |k: &str| {
        [last(&format!("phi_{k}_top")), last(&format!("phi_{k}_bottom")), last(&format!("phi_{k}_lens"))]
    };
    let (left, right) = (side("left"), side("right"));
    // The caps' circles give the same angles at both junctions by construction; each junction's
    // own tangents can show a lens that is lopsided or not yet circular, so they face the goal too.
    let worst_local = left
        .iter()
        .chain(&right)
        .zip(angles.iter().chain(&angles))
        .map(|(g, a)| angle_miss(*g, *a))
        .fold(0.0, f64::max);
    r.check(
        &format!("{label}: angles at each junction on its own, left; right"),
        format!(
            "{:.1}° {:.1}° {:.1}°; {:.1}° {:.1}° {:.1}°",
            left[0], left[1], left[2], right[0], right[1], right[2]
        ),
        "±2° at both",
        Some(worst_local <= 2.0),
    );
    // Laplace across each cap with its fitted radius, and no jump across the flat interface
    // (no goal: the jumps of a lens are not among the paper's figures).
    let (jt, lt) = (last("lens_jump_top"), last("lens_laplace_top"));
    let (jb, lb) = (last("lens_jump_bottom"), last("lens_laplace_bottom"));
    r.check(
        &format!("{label}: pressure jumps lens|top, lens|bottom vs γ/R_cap; top|bottom"),
        format!(
            "{jt:.4} vs {lt:.4} ({:+.2} %), {jb:.4} vs {lb:.4} ({:+.2} %); {:+.1e}",
            (jt / lt - 1.0) * 100.0,
            (jb / lb - 1.0) * 100.0,
            last("flat_jump")
        ),
        "",
        None,
    );
    err
}

fn lens_study(r: &mut Report, fast: bool, diamond: &Path) {
    let n = if fast { 50 } else { 100 };
    let end = if fast { "end_time=2.0".to_string() } else { format!("end_time={LENS_END}") };
    let equal = NeumannAngles::new(1.0, 1.0, 1.0).expect("triangle").phase_angles().map(f64::to_degrees);
    println!("\nLiquid lens, equal tensions, {n}² (the paper: relaxed 0.3–0.5 %, crude 4.2 %)");
    let state = diamond.join("state.json");
    let (relaxed, _) = run(
        "lens-relaxed.ron",
        "lens-relaxed",
        &[format!("resolution={n}"), end.clone(), format!("initial.run.path=\"{}\"", state.display())],
    );
    lens_check(r, "relaxed start", &relaxed, Some(0.5), equal);
    // Named as in the resolution study, which then reuses it.
    let (crude, _) = run("lens-crude.ron", &format!("lens-crude-{n}"), &[format!("resolution={n}"), end]);
    lens_check(r, "crude start", &crude, Some(2.0), equal);
    figures(&state, n);
}

/// Fig. 4 from the two lens runs' histories (on the shorter run's times), and fig. 3: |f| at
/// t = 0.015 for both starts. Also a study of its own (`figures`), for runs made separately.
fn figures(diamond_state: &Path, n: usize) {
    let dir = root().join("target/validation");
    let relaxed = Table::read(&dir.join("lens-relaxed"));
    let named = format!("lens-crude-{n}");
    let crude_dir =
        if dir.join(&named).join("diagnostics.csv").exists() { named.as_str() } else { "lens-crude" };
    let crude = Table::read(&dir.join(crude_dir));
    let (ta, da, th) = (relaxed.col("time"), relaxed.col("lens_diameter"), relaxed.col("lens_theory"));
    let (tb, db, thb) = (crude.col("time"), crude.col("lens_diameter"), crude.col("lens_theory"));
    let len = ta.len().min(tb.len());
    let same_times = ta[..len].iter().zip(&tb[..len]).all(|(x, y)| (x - y).abs() < 1e-9);
    assert!(same_times, "the two lens runs record diagnostics at different times");
    let out = dir.join("fig4_lens_diameter.png");
    let panel = picture::Panel {
        label: "transverse diameter",
        series: vec![
            ("relaxed", &da[..len]),
            ("crude", &db[..len]),
            ("theory, relaxed A", &th[..len]),
            ("theory, crude A", &thb[..len]),
        ],
    };
    picture::plot_panels(&ta[..len], &[panel], "lens transverse diameter (paper fig. 4)", "time", 900)
        .write(&out)
        .expect("figure written");
    println!("  fig. 4 written to {}", out.display());
    for (case, label, set) in [
        ("lens-crude.ron", "fig3-crude", vec![]),
        (
            "lens-relaxed.ron",
            "fig3-relaxed",
            vec![format!("initial.run.path=\"{}\"", diamond_state.display())],
        ),
    ] {
        let mut set = set;
        set.extend([
            format!("resolution={n}"),
            "end_time=0.015".into(),
            "output.every=0.015".into(),
            "output.png_field=tension_force".into(),
        ]);
        run(case, label, &set);
    }
    println!("  fig. 3 (|f| at t = 0.015): target/validation/fig3-{{crude,relaxed}}/png/");
}

fn asymmetric_study(r: &mut Report, fast: bool) {
    let n = if fast { 50 } else { 100 };
    let end = if fast { 2.0 } else { LENS_END };
    println!("\nLens with γ = (1, 0.8, 0.8), {n}², crude start, t = {end}");
    let (t, _) = run(
        "lens-asymmetric.ron",
        "lens-asymmetric",
        &[format!("resolution={n}"), format!("end_time={end}")],
    );
    let angles = NeumannAngles::new(1.0, 0.8, 0.8).expect("triangle").phase_angles().map(f64::to_degrees);
    lens_check(r, "γ = (1, 0.8, 0.8)", &t, Some(2.0), angles);
    // A triple that is not symmetric about the flat interface: γ_12 : γ_13 : γ_23 = 5 : 4 : 3,
    // a right angle inside the lens and caps of different radii.
    println!("\nLens with γ = (1, 0.8, 0.6), {n}², crude start, t = {end}");
    let (t, _) = run(
        "lens-asymmetric.ron",
        "lens-asymmetric-1-08-06",
        &[format!("resolution={n}"), format!("end_time={end}"), "tension.bottom.lens=0.6".into()],
    );
    let angles = NeumannAngles::new(1.0, 0.8, 0.6).expect("triangle").phase_angles().map(f64::to_degrees);
    lens_check(r, "γ = (1, 0.8, 0.6)", &t, Some(2.0), angles);
}

/// The lens goals by resolution (crude start, per cent): the issue's 2 % at 100² and 0.3 % at
/// 200²; 50² has none (one particle at a tip is 4 % of d there).
fn resolution_goal(n: usize) -> Option<f64> {
    match n {
        100 => Some(2.0),
        200 => Some(0.3),
        _ => None,
    }
}

fn resolution_study(r: &mut Report, fast: bool) {
    let sizes: &[usize] = if fast { &[50, 100] } else { &[50, 100, 200] };
    let end = if fast { 2.0 } else { LENS_END };
    let equal = NeumannAngles::new(1.0, 1.0, 1.0).expect("triangle").phase_angles().map(f64::to_degrees);
    let mut errors = Vec::new();
    for &n in sizes {
        // The 200² run takes about 4 h on two cores: `--resume` continues it if interrupted.
        println!(
            "
Liquid lens, crude start, {n}², t = {end} (the resolution study)"
        );
        let (t, _) = run(
            "lens-crude.ron",
            &format!("lens-crude-{n}"),
            &[format!("resolution={n}"), format!("end_time={end}")],
        );
        let err = lens_check(r, &format!("{n}²"), &t, resolution_goal(n), equal);
        errors.push((n, err));
    }
    // As for the drop: an error that changes sign between resolutions has no order.
    for w in errors.windows(2) {
        let ((n0, e0), (n1, e1)) = (w[0], w[1]);
        if e0 * e1 > 0.0 {
            println!("  observed order of the diameter error, {n0}² → {n1}²: {:.2}", (e0 / e1).log2());
        } else {
            println!("  diameter error changes sign ({e0:+.2} % at {n0}², {e1:+.2} % at {n1}²): no order");
        }
    }
}

fn oscillation_study(r: &mut Report, fast: bool) {
    let n = if fast { 50 } else { 100 };
    // The reference is the exact linear viscous mode of the drop in the outer fluid
    // (theory::DropModeProblem), not Lamb's inviscid period with the free-cylinder damping: with
    // an outer fluid the interface slip layer lengthens the period by 25 % at μ = 0.05 and by
    // 16 % at μ = 0.025 over Lamb's 0.3245 (see its module docs), where the free-cylinder
    // damping alone would explain 3.5 % and 0.8 %. The box is closed by a circle of the same
    // area (R_w = 1/√π); the spread between an unbounded outer fluid and the inscribed circle
    // (R_w = 0.5) is how much the square's shape can matter, about ±1 %. Lower viscosities
    // are where Lamb's period is approached, but there the spurious currents (max|v| ≈ 0.1 at
    // μ = 0.025, 100²) are as large as the mode itself.
    println!("\nOscillating drop, mode 2 (R = 0.2, ρ = γ = 1, radial speed 0.3 at the interface), {n}²");
    for mu in [0.05, 0.025] {
        let name = format!("oscillation-mu{mu}");
        let set = [
            format!("resolution={n}"),
            format!("phases.0.viscosity={mu}"),
            format!("phases.1.viscosity={mu}"),
            "velocity.oscillating_drop.amplitude=0.3".to_string(),
            // The first full period ends at the third crossing, t ≈ 0.6.
            "end_time=0.7".to_string(),
        ];
        let (t, _) = run("oscillating-drop.ron", &name, &set);
        let problem = |wall_radius| DropModeProblem {
            mode: 2,
            radius: 0.2,
            tension: 1.0,
            inner: Fluid { density: 1.0, viscosity: mu },
            outer: Fluid { density: 1.0, viscosity: mu },
            wall_radius,
        };
        let modes: Vec<DropMode> = [Some(1.0 / PI.sqrt()), None, Some(0.5)]
            .into_iter()
            .map(|w| problem(w).solve().expect("the scene's mode is underdamped"))
            .collect();
        let (reference, lo, hi) = (modes[0], modes[1], modes[2]);
        let lamb = lamb_period(2, 1.0, 1.0, 1.0, 0.2);
        match diagnostics::first_period(&t.col("time"), &t.col("drop_mode2")) {
            Some(fit) => {
                let period = fit.period;
                let err = (period / reference.period() - 1.0) * 100.0;
                r.check(
                    &format!("μ = {mu}: period (first full period)"),
                    format!(
                        "{period:.4} vs {:.4} [{:.4}, {:.4}] ({err:+.2} %)",
                        reference.period(),
                        lo.period(),
                        hi.period()
                    ),
                    "≤ 3 %",
                    Some(err.abs() <= 3.0),
                );
                r.check(
                    &format!("μ = {mu}: Lamb's inviscid period, for scale"),
                    format!("{lamb:.4} ({:+.2} %)", (period / lamb - 1.0) * 100.0),
                    "",
                    None,
                );
                if let Some(rate) = fit.damping {
                    let err = (rate / reference.damping() - 1.0) * 100.0;
                    r.check(
                        &format!("μ = {mu}: damping of the |a₂| peaks"),
                        format!(
                            "{rate:.3} vs {:.3} [{:.3}, {:.3}] ({err:+.1} %)",
                            reference.damping(),
                            lo.damping(),
                            hi.damping()
                        ),
                        "(against theory)",
                        None,
                    );
                }
            }
            None => r.check(
                &format!("μ = {mu}: period"),
                "fewer than 3 zero crossings".into(),
                "≤ 3 %",
                Some(false),
            ),
        }
    }
}

/// Hysing et al.'s (2009) reference for test case 1: least circularity, fastest mean rise,
/// centroid at t = 3 (theory.md §3).
const BUBBLE_REFERENCE: [(&str, &str, f64); 3] = [
    ("least circularity", "bubble_circularity", 0.9013),
    ("fastest mean rise velocity", "bubble_rise_velocity", 0.2417),
    ("centroid at t = 3", "bubble_y", 1.0813),
];

/// The rising bubble at two resolutions against the benchmark's reference, the goal 1 % at 80
/// across, and the observed order of each error.
fn bubble_study(r: &mut Report, fast: bool) {
    println!("\nRising bubble, Hysing et al. (2009) test case 1 (cases/rising-bubble.ron)");
    let mut errors: Vec<[f64; 3]> = Vec::new();
    let levels = if fast { [20, 40] } else { [40, 80] };
    for n in levels {
        let (t, _) = run("rising-bubble.ron", &format!("bubble-{n}"), &[format!("resolution={n}")]);
        let mut e = [0.0; 3];
        for (k, (what, column, reference)) in BUBBLE_REFERENCE.iter().enumerate() {
            let values = t.col(column);
            let got = match k {
                0 => values.iter().copied().filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min),
                1 => values.iter().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max),
                _ => t.last(column),
            };
            e[k] = (got / reference - 1.0) * 100.0;
            let goal = n == 80;
            r.check(
                &format!("{n} across: {what}"),
                format!("{got:.4} vs {reference:.4} ({:+.2} %)", e[k]),
                if goal { "≤ 1 %" } else { "" },
                goal.then_some(e[k].abs() <= 1.0),
            );
        }
        hole_check(r, &format!("{n} across"), &t);
        errors.push(e);
    }
    for (k, (what, _, _)) in BUBBLE_REFERENCE.iter().enumerate() {
        let (a, b) = (errors[0][k], errors[1][k]);
        if a * b > 0.0 && b.abs() < a.abs() {
            println!("  {what}: observed order {:.2}", (a / b).log2());
        } else {
            println!("  {what}: error {a:+.2} % → {b:+.2} %, not converging");
        }
    }
}

/// The Laplace numbers La = γρD/μ² of the low-viscosity sweep (Popinet 2009): μ = √(γρD/La)
/// with D = 0.4, from 0.058 down to 0.0058.
const LAPLACE_NUMBERS: [f64; 3] = [120.0, 1200.0, 12000.0];

/// μ for the Laplace number La = γρD/μ² of the drop of diameter 0.4 with γ = ρ = 1.
fn viscosity_for_laplace(la: f64) -> f64 {
    (0.4 / la).sqrt()
}

/// How long the low-viscosity drops run: about 55 capillary times √(ρR³/γ) at R = 0.2.
const LOW_VISCOSITY_END: f64 = 5.0;

/// The static drop at R/Δx = 20 over the Laplace number: stable to t = 5, the spurious capillary
/// number Ca = μ max|v|/γ at most 1e-3 over the last time unit and no larger than over the
/// second, the Laplace jump within 1 % (the mean over the last time unit), no hole.
fn laplace_number_study(r: &mut Report, fast: bool) {
    let (n, end) = if fast { (50, 1.0) } else { (100, LOW_VISCOSITY_END) };
    println!(
        "\nStatic drop over the Laplace number ({n}², R = 0.2, γ = ρ = 1, to t = {end}; the relaxed drop's settings: {})",
        DROP_RELAXED_SETTINGS.join(", ")
    );
    for la in LAPLACE_NUMBERS {
        let mu = viscosity_for_laplace(la);
        let mut set = vec![
            format!("resolution={n}"),
            format!("end_time={end}"),
            format!("phases.0.viscosity={mu}"),
            format!("phases.1.viscosity={mu}"),
        ];
        // The currents are undamped at low viscosity; the settings that lower the curvature's
        // imbalance are what keeps them small (docs/measurements.md, "Low viscosity").
        set.extend(DROP_RELAXED_SETTINGS.iter().map(|s| s.to_string()));
        let (t, _) = run("static-drop.ron", &format!("laplace-number-{n}-{la}"), &set);
        let time = t.col("time");
        let worst = |from: f64, to: f64| t.window_max("drop_capillary_number", from, to);
        let (second, last) = (worst(1.0, 2.0), worst(end - 1.0, end));
        let goal = !fast;
        r.check(
            &format!("La = {la}: Ca over the last time unit"),
            format!("{last:.2e} (over [1, 2]: {second:.2e})"),
            "≤ 1e-3, not rising",
            goal.then_some(last <= 1e-3 && (end <= 2.0 || last <= second)),
        );
        let (dp, lap) = (t.col("drop_pressure_jump"), t.col("drop_laplace"));
        let ratio: Vec<f64> = dp.iter().zip(&lap).map(|(d, l)| d / l).collect();
        let err = (window_mean(&time, &ratio, end - 1.0, end) - 1.0) * 100.0;
        r.check(
            &format!("La = {la}: Δp vs γ/R, mean over the last time unit"),
            format!("{err:+.2} %"),
            "within 1 %",
            goal.then_some(err.abs() <= 1.0),
        );
        hole_check(r, &format!("La = {la}"), &t);
    }
}

/// What a run at the extremes came to (the stability map's classes).
#[derive(Clone, Debug)]
enum Verdict {
    /// Within the case's tolerance.
    Accurate,
    /// Ran to the end, flagged no garbage, but missed the tolerance by what is stated.
    Inaccurate,
    /// The scene was refused or the solver stopped, and said why.
    Stopped(String),
    /// Ran to the end with holes, lost area, non-physical speeds or a diverged measure, and
    /// did not stop: every such cell is a detector missing.
    Garbage(String),
}

impl Verdict {
    /// A run that was refused or stopped: the first line of its error.
    fn stopped(error: &str) -> Self {
        Verdict::Stopped(error.lines().next().unwrap_or_default().to_string())
    }
    fn name(&self) -> &'static str {
        match self {
            Verdict::Accurate => "accurate",
            Verdict::Inaccurate => "inaccurate",
            Verdict::Stopped(_) => "stopped",
            Verdict::Garbage(_) => "GARBAGE",
        }
    }
    fn colour(&self) -> [u8; 3] {
        match self {
            Verdict::Accurate => [0, 158, 115],
            Verdict::Inaccurate => [240, 228, 66],
            Verdict::Stopped(_) => [86, 180, 233],
            Verdict::Garbage(_) => [213, 94, 0],
        }
    }
}

/// Tolerances of the static drop's cells: the Laplace jump (the mean over the last fifth of
/// the run) within 2.5 %, the painted drop's area kept within 1 %, no hole above 1 Δx. The
/// scene's defaults err by +2.0 … +2.1 % at R/Δx = 10, the map's resolution (the `drop` study and
/// the map's reference cell), so a cell is accurate when it does no worse than half a point
/// beyond that; at R/Δx = 20 the same defaults are within 0.1 %.
const EXTREME_LAPLACE_TOLERANCE: f64 = 2.5;
const EXTREME_AREA_TOLERANCE: f64 = 1.0;
/// Beyond these a run that went on is garbage: a tenth of the area gone, holes of 1.5 Δx (a
/// particle missing from a lattice leaves 1.1 Δx), or a speed above the capillary speed
/// √(γ/(ρR)) of a drop that should be at rest. A wrong Laplace jump is an inaccuracy, not
/// garbage: at R/Δx = 5 the scene's defaults err by +13 % with nothing else wrong.
const GARBAGE_AREA: f64 = 10.0;
const GARBAGE_VOID: f64 = 1.5;

/// One cell of a sweep: its label, verdict and figures.
struct Cell {
    label: String,
    verdict: Verdict,
    figures: String,
}

/// A static drop (cases/static-drop.ron, R = 0.2) run for five capillary times √(ρ̄R³/γ) with
/// `set`, measured against Laplace's law and classified.
fn drop_cell(name: &str, n: usize, density: [f64; 2], gamma: f64, set: &[String]) -> (Verdict, String) {
    let radius = 0.2;
    let mean_density = 0.5 * (density[0] + density[1]);
    let end = 5.0 * (mean_density * radius * radius * radius / gamma).sqrt();
    let mut all = vec![
        format!("resolution={n}"),
        format!("end_time={end}"),
        format!("output.every={}", end / 5.0),
        // Coarse enough that no factor of the step sweep is capped by the rows' cadence.
        format!("output.diagnostics_every={}", end / 20.0),
        format!("output.checkpoint_every={end}"),
        "output.png=false".into(),
        format!("phases.0.density={}", density[0]),
        format!("phases.1.density={}", density[1]),
        format!("tension.outer.drop={gamma}"),
    ];
    all.extend(set.iter().cloned());
    let t = match try_run("static-drop.ron", &format!("extremes/{name}"), &all) {
        Ok((t, _)) => t,
        Err(e) => return (Verdict::stopped(&e), String::new()),
    };
    let time = t.col("time");
    let from = 0.8 * end;
    let late = |c: &str| -> Vec<f64> {
        time.iter().zip(t.col(c)).filter(|(t, _)| **t >= from - 1e-12).map(|(_, v)| v).collect()
    };
    // A row whose drop could not be measured (too few particles across it) is left out; the
    // solver's own state is what must never be NaN.
    let (dp, lap) = (late("drop_pressure_jump"), late("drop_laplace"));
    let jumps: Vec<f64> = dp.iter().zip(&lap).map(|(d, l)| d / l).filter(|j| j.is_finite()).collect();
    let err = (jumps.iter().sum::<f64>() / jumps.len() as f64 - 1.0) * 100.0;
    let radii = t.col("drop_radius");
    let area = ((radii.last().copied().unwrap_or(f64::NAN) / radii[0]).powi(2) - 1.0) * 100.0;
    let void = t.max("max_void");
    let speed = t.max("max_speed");
    let capillary_speed = (gamma / (density[0].min(density[1]) * radius)).sqrt();
    let ca = t.window_max("drop_capillary_number", from, end);
    // The phase that drifted most in Σ 1/ψ against the area its particles carry, signed.
    let dilatation = t
        .col("max_dilatation")
        .into_iter()
        .filter(|d| d.is_finite())
        .max_by(|a, b| a.abs().total_cmp(&b.abs()))
        .unwrap_or(f64::NAN);
    let figures = format!(
        "Δp {err:+.1} %, area {area:+.2} %, dilatation {:+.2} %, hole {void:.2} Δx, max|v| {:.2} of √(γ/ρR), Ca {ca:.1e}",
        dilatation * 100.0,
        speed / capillary_speed
    );
    let state_diverged = t.col("max_speed").iter().chain(&t.col("kinetic_energy")).any(|v| !v.is_finite());
    let verdict = if state_diverged {
        Verdict::Garbage("the velocity diverged (NaN)".into())
    } else if void > GARBAGE_VOID {
        Verdict::Garbage(format!("holes of {void:.2} Δx"))
    } else if area.abs() > GARBAGE_AREA {
        Verdict::Garbage(format!("{area:+.1} % of the drop's area"))
    } else if speed > capillary_speed {
        Verdict::Garbage(format!("speeds of {:.1} √(γ/ρR) in a drop at rest", speed / capillary_speed))
    } else if err.abs() <= EXTREME_LAPLACE_TOLERANCE && area.abs() <= EXTREME_AREA_TOLERANCE && void <= 1.0 {
        Verdict::Accurate
    } else {
        Verdict::Inaccurate
    };
    (verdict, figures)
}

/// The stability map: the static drop at 50² (R/Δx = 10) across the density ratio and the
/// Laplace number, the viscosity ratio, the tension's magnitude, the capillary step factor and
/// the resolution; the lens with a spreading phase. Writes docs/stability.md and
/// docs/stability-density-laplace.png; fails when a cell is silent garbage.
fn extremes_study(r: &mut Report, fast: bool) {
    let n = if fast { 25 } else { 50 };
    println!("\nStability map (static drop R = 0.2 at {n}², five capillary times; the scene's defaults)");
    let mut sweeps: Vec<(String, Vec<Cell>)> = Vec::new();
    let mut map = Vec::new();
    // Density ratio × Laplace number (μ on both sides from La = γρ_outer D/μ²).
    let ratios: [f64; 5] = [0.001, 0.1, 1.0, 10.0, 1000.0];
    let laplace: [f64; 3] = [0.4, 120.0, 12000.0];
    let mut cells = Vec::new();
    for &la in &laplace {
        let mu = viscosity_for_laplace(la);
        for &ratio in &ratios {
            let set = [format!("phases.0.viscosity={mu}"), format!("phases.1.viscosity={mu}")];
            let (verdict, figures) =
                drop_cell(&format!("density-{ratio}-la-{la}"), n, [1.0, ratio], 1.0, &set);
            map.push((la, ratio, verdict.clone()));
            cells.push(Cell { label: format!("ρ_drop/ρ_outer = {ratio}, La = {la}"), verdict, figures });
        }
    }
    sweeps.push(("Density ratio × Laplace number (μ equal on both sides)".into(), cells));
    let mut cells = Vec::new();
    for ratio in [0.01, 100.0] {
        let set = [format!("phases.1.viscosity={ratio}")];
        let (verdict, figures) = drop_cell(&format!("viscosity-{ratio}"), n, [1.0, 1.0], 1.0, &set);
        cells.push(Cell { label: format!("μ_drop/μ_outer = {ratio} (μ_outer = 1)"), verdict, figures });
    }
    sweeps.push(("Viscosity ratio".into(), cells));
    let mut cells = Vec::new();
    for gamma in [1e-3, 1e-1, 1e1, 1e3] {
        let (verdict, figures) = drop_cell(&format!("tension-{gamma}"), n, [1.0, 1.0], gamma, &[]);
        cells.push(Cell { label: format!("γ = {gamma:e} (ρ = μ = 1)"), verdict, figures });
    }
    sweeps.push(("Tension magnitude".into(), cells));
    let mut cells = Vec::new();
    for incremental in [false, true] {
        for factor in [0.5, 2.0, 4.0, 8.0, 16.0] {
            let set = [
                format!("solver.time_step=adaptive(capillary: {factor})"),
                format!("solver.incremental_pressure={incremental}"),
            ];
            let projection = if incremental { "incremental" } else { "plain" };
            let (verdict, figures) =
                drop_cell(&format!("step-{projection}-{factor}"), n, [1.0, 1.0], 1.0, &set);
            cells.push(Cell {
                label: format!("capillary factor {factor}, {projection} projection"),
                verdict,
                figures,
            });
        }
    }
    sweeps.push(("Capillary step factor".into(), cells));
    let mut cells = Vec::new();
    for m in if fast { vec![10, 20] } else { vec![20, 100] } {
        let (verdict, figures) = drop_cell(&format!("resolution-{m}"), m, [1.0, 1.0], 1.0, &[]);
        cells.push(Cell { label: format!("{m}² (R/Δx = {:.0})", 0.2 * m as f64), verdict, figures });
    }
    sweeps.push(("Resolution".into(), cells));
    sweeps.push(("Spreading".into(), vec![spreading_cell(n)]));

    let mut md = String::from(
        "# Stability map\n\nWritten by `cargo xtask validate capillary -- extremes` from its runs (in \
         `target/validation/extremes/`). Each cell is one run, classified as **accurate** (within \
         the case's tolerance), **inaccurate** (ran, no garbage, tolerance missed: the figures say \
         by how much), **stopped** (the scene was refused or the solver stopped, with its reason) \
         or **garbage** (ran to the end with holes, lost area, non-physical speeds or a diverged \
         measure, and did not stop).\n\n",
    );
    md.push_str(&format!(
        "The drop cells: a static drop of radius 0.2 in the unit box with walls, {n}² (R/Δx = {}), \
         γ = ρ = μ = 1 unless the row says otherwise, run for five capillary times √(ρ̄R³/γ) with \
         the scene's defaults. Accurate: the Laplace jump (mean over the last fifth of the run) \
         within {EXTREME_LAPLACE_TOLERANCE} % of γ/R, the drop's area within \
         {EXTREME_AREA_TOLERANCE} %, no hole above 1 Δx. Garbage: a NaN velocity, \
         {GARBAGE_AREA} % of the area gone, holes above {GARBAGE_VOID} Δx, or a speed above the \
         capillary speed √(γ/(ρR)). The figures: the Laplace error, the area's change, the \
         largest phase dilatation (Σ 1/ψ against the area the particles carry; a run is stopped \
         beyond {stop} %), the largest hole, the largest speed over the capillary speed, and the spurious capillary \
         number μ max|v|/γ over the last fifth.\n",
        0.2 * n as f64,
        stop = tripsph_projection::MAX_DILATATION * 100.0
    ));
    let mut garbage = Vec::new();
    for (title, cells) in &sweeps {
        println!("  {title}");
        md.push_str(&format!("\n## {title}\n\n| case | verdict | figures |\n|---|---|---|\n"));
        for c in cells {
            let reason = match &c.verdict {
                Verdict::Stopped(why) | Verdict::Garbage(why) => format!(" ({why})"),
                _ => String::new(),
            };
            println!("    {:<52} {:<10} {}{reason}", c.label, c.verdict.name(), c.figures);
            // The table keeps the diagnosis, not the hint after it; a `|` would end a cell.
            let short = reason.split("; ").next().unwrap_or_default();
            let short = if short.len() < reason.len() { format!("{short})") } else { short.to_string() };
            let cell = |text: &str| text.replace('|', "\\|");
            md.push_str(&format!(
                "| {} | {}{} | {} |\n",
                cell(&c.label),
                c.verdict.name(),
                cell(&short),
                cell(&c.figures)
            ));
            if matches!(c.verdict, Verdict::Garbage(_)) {
                garbage.push(c.label.clone());
            }
        }
    }
    md.push_str("\n![density ratio × Laplace number](stability-density-laplace.png)\n");
    let docs = root().join("docs");
    if !fast {
        std::fs::write(docs.join("stability.md"), &md).expect("docs/stability.md is writable");
        draw_map(&map, &ratios, &laplace)
            .write(docs.join("stability-density-laplace.png"))
            .expect("the map is writable");
    }
    r.check(
        "stability map: cells that ran to the end as garbage",
        if garbage.is_empty() { "none".into() } else { garbage.join("; ") },
        "none",
        Some(garbage.is_empty()),
    );
}

/// The density × Laplace-number map as a picture: one coloured square a cell, the verdict's
/// colour, labelled by axis.
fn draw_map(map: &[(f64, f64, Verdict)], ratios: &[f64], laplace: &[f64]) -> picture::Canvas {
    let (cell, left, top) = (110i64, 150i64, 60i64);
    let width = left + cell * ratios.len() as i64 + 20;
    let height = top + cell * laplace.len() as i64 + 120;
    let mut c = picture::Canvas::new(width as u32, height as u32);
    c.text(10, 10, "static drop: density ratio x Laplace number", 2, [0, 0, 0]);
    for (la, ratio, verdict) in map {
        let i = ratios.iter().position(|r| r == ratio).unwrap_or(0) as i64;
        let j = laplace.iter().position(|l| l == la).unwrap_or(0) as i64;
        let (x, y) = (left + i * cell, top + (laplace.len() as i64 - 1 - j) * cell);
        c.rect(x + 2, y + 2, x + cell - 2, y + cell - 2, verdict.colour());
        c.text(x + 8, y + cell / 2 - 4, verdict.name(), 1, [0, 0, 0]);
    }
    for (i, r) in ratios.iter().enumerate() {
        c.text(
            left + i as i64 * cell + 8,
            top + cell * laplace.len() as i64 + 8,
            &format!("{r}"),
            2,
            [0, 0, 0],
        );
    }
    c.text(left, top + cell * laplace.len() as i64 + 34, "rho_drop / rho_outer", 2, [0, 0, 0]);
    for (j, la) in laplace.iter().enumerate() {
        c.text(
            10,
            top + (laplace.len() - 1 - j) as i64 * cell + cell / 2 - 8,
            &format!("La {la}"),
            2,
            [0, 0, 0],
        );
    }
    let legend = [
        Verdict::Accurate,
        Verdict::Inaccurate,
        Verdict::Stopped(String::new()),
        Verdict::Garbage(String::new()),
    ];
    for (k, v) in legend.iter().enumerate() {
        let x = 10 + k as i64 * 140;
        let y = height - 40;
        c.rect(x, y, x + 16, y + 16, v.colour());
        c.text(x + 22, y + 4, v.name(), 1, [0, 0, 0]);
    }
    c
}

/// The lens with a phase of negative phase-specific tension (γ(top, bottom) = 1, γ(top, lens)
/// = γ(bottom, lens) = 0.3, so γ^lens = −0.2): the lens spreads into a film between the layers.
/// Accurate when it stays whole (area within 1 %) and opens no hole.
fn spreading_cell(n: usize) -> Cell {
    let set = [
        format!("resolution={n}"),
        "tension.top.lens=0.3".to_string(),
        "tension.bottom.lens=0.3".to_string(),
        "end_time=1.0".to_string(),
        "output.png=false".into(),
    ];
    let label = "lens, γ^lens = −0.2 (γ = 1, 0.3, 0.3)".to_string();
    let (verdict, figures) = match try_run("lens-quick.ron", "extremes/spreading", &set) {
        Err(e) => (Verdict::stopped(&e), String::new()),
        Ok((t, _)) => {
            let void = t.max("max_void");
            let areas = t.col("lens_area");
            let area = (areas.last().copied().unwrap_or(f64::NAN) / areas[0] - 1.0) * 100.0;
            let speed = t.max("max_speed");
            let figures = format!("area {area:+.2} %, hole {void:.2} Δx, max|v| {speed:.2e}");
            let verdict = if !area.is_finite() || void > GARBAGE_VOID || area.abs() > GARBAGE_AREA {
                Verdict::Garbage(figures.clone())
            } else if void <= 1.0 && area.abs() <= EXTREME_AREA_TOLERANCE {
                Verdict::Accurate
            } else {
                Verdict::Inaccurate
            };
            (verdict, figures)
        }
    };
    Cell { label, verdict, figures }
}

/// The static drop of `drop_study` at R/Δx = 10 with density ratios across the interface.
fn density_study(r: &mut Report, fast: bool) {
    let n = if fast { 25 } else { 50 };
    println!("\nStatic drop across a density jump ({n}², R = 0.2, γ = μ = 1, Δp at t = {DROP_LAPLACE_TIME})");
    for ratio in [0.1, 10.0, 0.001, 1000.0] {
        let (t, _) = run(
            "static-drop.ron",
            &format!("density-{n}-{ratio}"),
            &[
                format!("resolution={n}"),
                format!("phases.1.density={ratio}"),
                format!("end_time={DROP_LAPLACE_TIME}"),
            ],
        );
        let (dp, lap) = (t.last("drop_pressure_jump"), t.last("drop_laplace"));
        let err = (dp / lap - 1.0) * 100.0;
        r.check(
            &format!("drop density / outer = {ratio}: Δp vs γ/R"),
            format!("{dp:.4} vs {lap:.4} ({err:+.2} %)"),
            "",
            None,
        );
        hole_check(r, &format!("drop density / outer = {ratio}"), &t);
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let fast = args.iter().any(|a| a == "--fast");
    let only: Vec<&str> = args.iter().filter(|a| !a.starts_with("--")).map(String::as_str).collect();
    const STUDIES: [&str; 11] = [
        "extremes",
        "drop",
        "density",
        "laplace-number",
        "diamond",
        "lens",
        "asymmetric",
        "oscillation",
        "bubble",
        "resolution",
        "figures",
    ];
    RESUME.store(args.iter().any(|a| a == "--resume"), std::sync::atomic::Ordering::Relaxed);
    if let Some(unknown) = only.iter().find(|s| !STUDIES.contains(s)) {
        eprintln!("unknown capillary study `{unknown}`; the studies are {}", STUDIES.join(", "));
        std::process::exit(2);
    }
    let wants = |s: &str| only.is_empty() || only.contains(&s);
    let mut r = Report { failed: Vec::new() };
    if wants("drop") {
        drop_study(&mut r, fast);
    }
    if wants("density") {
        density_study(&mut r, fast);
    }
    if wants("laplace-number") {
        laplace_number_study(&mut r, fast);
    }
    if only.contains(&"extremes") {
        extremes_study(&mut r, fast);
    }
    let diamond_dir = root().join("target/validation/diamond");
    // The relaxed lens starts from this run's diamond, at the same resolution.
    if wants("diamond") || wants("lens") {
        diamond_study(&mut r, fast);
    }
    if wants("lens") {
        lens_study(&mut r, fast, &diamond_dir);
    }
    if only.contains(&"figures") {
        figures(&diamond_dir.join("state.json"), if fast { 50 } else { 100 });
    }
    if wants("asymmetric") {
        asymmetric_study(&mut r, fast);
    }
    if wants("oscillation") {
        oscillation_study(&mut r, fast);
    }
    if wants("bubble") {
        bubble_study(&mut r, fast);
    }
    if wants("resolution") {
        resolution_study(&mut r, fast);
    }
    if r.failed.is_empty() {
        println!("\ncapillary validation: all goals met");
    } else {
        println!("\ncapillary validation: {} goal(s) missed: {}", r.failed.len(), r.failed.join("; "));
        if !fast {
            std::process::exit(1);
        }
    }
}
