//! The `tripsph` command line: a thin front that parses arguments, calls the library, shows
//! progress and reports. It holds no physics and no file formats.
//!
//! `tripsph run SCENE`, `tripsph check SCENE`, `tripsph resume DIR`, `tripsph render DIR`; with
//! no arguments it runs the paper's liquid lens (50², embedded scene) and compares the diameter
//! with theory. Errors go to stderr with a non-zero exit (2 for a bad scene or arguments, 1 for
//! a run that failed, 130 for one stopped by Ctrl-C); `--json` prints machine-readable results on
//! stdout and `--quiet` silences progress.

mod check;
mod plan;

use clap::{Args, Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;
use tripsph_io::run::{BuildInfo, Observer, Progress, RunError, Runner, Summary};
use tripsph_io::scene::{Scene, SceneError, Source};

/// The embedded default scene (cases/lens-quick.ron).
const DEFAULT_SCENE: &str = include_str!("../../../cases/lens-quick.ron");

#[derive(Parser)]
#[command(
    name = "tripsph",
    version,
    about = "Two- and three-phase incompressible SPH with surface tension",
    after_help = "With no command, runs the paper's liquid lens (50², embedded scene) into ./tripsph-lens and compares its diameter with theory. Scenes: cases/*.ron; `tripsph check SCENE` shows every default."
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
    #[command(flatten)]
    output: OutputFlags,
}

#[derive(Args, Clone, Copy, Default)]
struct OutputFlags {
    /// No progress bar, no messages; errors still go to stderr.
    #[arg(long, global = true)]
    quiet: bool,
    /// Print results (and errors) as JSON on stdout, for scripts.
    #[arg(long, global = true)]
    json: bool,
}

/// The worker threads of a run.
#[derive(Args, Clone, Copy, Default)]
struct Threads {
    /// Worker threads [default: all cores]; results do not depend on it. More than the machine's
    /// cores only slow the run down, so a larger count is capped at the cores (with a warning)
    /// unless --oversubscribe is given.
    #[arg(long)]
    threads: Option<usize>,
    /// Use the --threads count even when it exceeds the machine's cores.
    #[arg(long)]
    oversubscribe: bool,
}

impl Threads {
    /// The count to use, capped at the cores unless oversubscribing; `None` for the default.
    fn count(self, flags: OutputFlags) -> Result<Option<usize>, Failure> {
        match self.threads {
            None => Ok(None),
            Some(0) => Err(fail(2, "--threads must be at least 1")),
            Some(n) => {
                let cores = std::thread::available_parallelism().map_or(n, std::num::NonZeroUsize::get);
                if n > cores && !self.oversubscribe {
                    if !flags.quiet && !flags.json {
                        eprintln!(
                            "warning: --threads {n} is more than the {cores} cores here; using {cores} (pass --oversubscribe to use {n})"
                        );
                    }
                    return Ok(Some(cores));
                }
                Ok(Some(n))
            }
        }
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene into a folder of results.
    Run {
        /// The scene file (RON).
        scene: PathBuf,
        /// Output folder [default: runs/<scene name>].
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene value, e.g. --set resolution=200 --set tension.top.lens=0.8.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Replace the run this folder holds (its files only; a folder tripsph did not write
        /// is never touched).
        #[arg(long)]
        force: bool,
        #[command(flatten)]
        threads: Threads,
    },
    /// Validate a scene and print what the run will be, every default filled in.
    Check {
        /// The scene file (RON).
        scene: PathBuf,
        /// Override a scene value.
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Propose the cheapest setting the speed–accuracy matrix expects to reach this error,
        /// e.g. `1%` (docs/planner.md).
        #[arg(long, value_name = "PERCENT")]
        target_error: Option<String>,
        /// The matrix the planner reads [default: the one built in, docs/matrix.json].
        #[arg(long, value_name = "FILE", requires = "target_error")]
        matrix: Option<PathBuf>,
        /// The worker threads of the trial steps that time the cost: give the count the run
        /// will use.
        #[command(flatten)]
        threads: Threads,
    },
    /// Continue an interrupted run from its last checkpoint, or a finished one to a later end.
    Resume {
        /// The run's folder.
        dir: PathBuf,
        /// Run on to this time instead of the scene's end (also after a finished run), e.g. for
        /// a relaxation that has not settled; the folder's scene.ron records it.
        #[arg(long)]
        end_time: Option<f64>,
        #[command(flatten)]
        threads: Threads,
    },
    /// Draw the last state of a run coloured by a field, and the plots of its diagnostics.
    Render {
        /// The run's folder.
        dir: PathBuf,
        /// phase, pressure, speed, tension_force or curvature.
        #[arg(long, default_value = "phase")]
        field: String,
    },
}

fn build_info() -> BuildInfo {
    let commit = env!("TRIPSPH_GIT_COMMIT");
    BuildInfo {
        version: env!("CARGO_PKG_VERSION").into(),
        commit: (!commit.is_empty()).then(|| commit.to_string()),
    }
}

/// A failure with its exit code.
struct Failure {
    code: u8,
    report: miette::Report,
}

impl From<SceneError> for Failure {
    fn from(e: SceneError) -> Self {
        Self { code: 2, report: miette::Report::new(e) }
    }
}

impl From<RunError> for Failure {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Scene(s) => Self::from(*s),
            RunError::Interrupted { .. } => Self { code: 130, report: miette::miette!("{e}") },
            RunError::Exists { .. }
            | RunError::EndNotAfter { .. }
            | RunError::NotARun { .. }
            | RunError::UnknownField { .. } => Self { code: 2, report: miette::miette!("{e}") },
            other => Self { code: 1, report: miette::miette!("{other}") },
        }
    }
}

fn fail(code: u8, msg: impl std::fmt::Display) -> Failure {
    Failure { code, report: miette::miette!("{msg}") }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let flags = cli.output;
    let result = match cli.command {
        None => default_lens(flags),
        Some(Command::Run { scene, out, set, force, threads }) => threads
            .count(flags)
            .and_then(|n| with_threads(n, || run(&scene, out, &set, force, flags)))
            .and_then(|r| r),
        Some(Command::Check { scene, set, target_error, matrix, threads }) => {
            threads.count(flags).and_then(|n| {
                let target = Target { error: target_error, matrix };
                check(&scene, &set, &target, n, flags)
            })
        }
        Some(Command::Resume { dir, end_time, threads }) => threads
            .count(flags)
            .and_then(|n| with_threads(n, || resume(&dir, end_time, flags)))
            .and_then(|r| r),
        Some(Command::Render { dir, field }) => render(&dir, &field, flags),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(f) => {
            if flags.json {
                println!("{}", serde_json::json!({ "error": format!("{}", f.report), "exit_code": f.code }));
            }
            eprintln!("{:?}", f.report);
            ExitCode::from(f.code)
        }
    }
}

fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T, Failure> {
    match threads {
        None => Ok(f()),
        Some(n) => {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| fail(1, e))?;
            Ok(pool.install(f))
        }
    }
}

fn load(path: &Path, set: &[String]) -> Result<(Scene, Source), Failure> {
    let (mut scene, text) = Scene::read(path)?;
    for s in set {
        scene = scene.set(s)?;
    }
    Ok((scene, Source { file: path.display().to_string(), text }))
}

/// Progress (a bar on a terminal, a plain line every few seconds otherwise, as in a batch
/// job's log), Ctrl-C and messages.
struct Watch {
    bar: Option<ProgressBar>,
    /// When stderr is not a terminal: when the last plain line was printed.
    plain: Option<Instant>,
    stop: Arc<AtomicBool>,
}

/// Seconds between two plain progress lines.
const PLAIN_EVERY: f64 = 10.0;

impl Watch {
    fn new(flags: OutputFlags, end_time: f64) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        // A second handler cannot be installed (resume after run in one process): keep the first.
        let _ = ctrlc::set_handler(move || flag.store(true, Ordering::SeqCst));
        let shown = !flags.quiet && !flags.json;
        let terminal = std::io::stderr().is_terminal();
        // The first line comes with the first step, then one every PLAIN_EVERY seconds.
        let plain = (shown && !terminal)
            .then(|| Instant::now().checked_sub(std::time::Duration::from_secs_f64(PLAIN_EVERY)))
            .flatten();
        let bar = (shown && terminal).then(|| {
            let bar = ProgressBar::new(1000);
            bar.set_style(
                ProgressStyle::with_template("{bar:40.cyan/blue} {msg}  ETA {eta}")
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_message(format!("t = 0 / {end_time}"));
            bar
        });
        Self { bar, plain, stop }
    }
}

impl Observer for Watch {
    fn progress(&mut self, p: &Progress) {
        if let Some(last) = &mut self.plain
            && last.elapsed().as_secs_f64() >= PLAIN_EVERY
        {
            *last = Instant::now();
            let left =
                (p.end_time - p.time).max(0.0) / p.dt.max(f64::MIN_POSITIVE) / p.steps_per_second.max(1e-9);
            eprintln!(
                "t = {:.4} / {}  step {}  Δt {:.2e}  {:.1} steps/s  about {:.0} s left",
                p.time, p.end_time, p.step, p.dt, p.steps_per_second, left
            );
        }
        if let Some(bar) = &self.bar {
            bar.set_position((p.time / p.end_time * 1000.0).round() as u64);
            bar.set_message(format!(
                "t = {:.4} / {}  step {}  Δt {:.2e}  {:.1} steps/s",
                p.time, p.end_time, p.step, p.dt, p.steps_per_second
            ));
        }
    }

    fn stop_requested(&self) -> bool {
        self.stop.load(Ordering::SeqCst)
    }

    fn message(&mut self, text: &str) {
        if let Some(bar) = &self.bar {
            bar.set_message(text.to_string());
        }
    }
}

fn report(summary: &Summary, dir: &Path, flags: OutputFlags) {
    if flags.json {
        let last: serde_json::Map<String, serde_json::Value> =
            summary.columns.iter().cloned().zip(summary.last.iter().map(|&x| serde_json::json!(x))).collect();
        let comparisons: Vec<_> = summary
            .comparisons
            .iter()
            .map(|c| {
                serde_json::json!({"what": c.what, "measured": c.measured, "analytic": c.analytic,
                    "error": c.error(), "recent_change": c.recent_change})
            })
            .collect();
        println!(
            "{}",
            serde_json::json!({"dir": dir, "steps": summary.steps, "wall_seconds": summary.wall_seconds, "last": last, "comparisons": comparisons,
                "largest_void": summary.largest_void.map(|h| serde_json::json!({"radius_dx": h.radius_dx, "time": h.time, "centre": h.centre})),
                "largest_dilatation": summary.largest_dilatation.map(|(d, t)| serde_json::json!({"value": d, "time": t})),
                "bubble": summary.bubble.map(|b| serde_json::json!({
                    "min_circularity": {"value": b.min_circularity.0, "time": b.min_circularity.1},
                    "max_rise_velocity": {"value": b.max_rise_velocity.0, "time": b.max_rise_velocity.1},
                    "final_centroid_y": {"value": b.final_centroid_y.0, "time": b.final_centroid_y.1}})),
                "settled": summary.settled.as_ref().map(|s| serde_json::json!({"diagnostic": s.diagnostic, "time": s.time, "change": s.change}))})
        );
        return;
    }
    println!(
        "finished: {} steps in {:.1} s; results in {}",
        summary.steps,
        summary.wall_seconds,
        dir.display()
    );
    if let Some(s) = &summary.settled {
        println!(
            "  settled: {} moved {:+.3} % between its means over the last {} and the {} before (tolerance {} %); stopped at t = {:.6}",
            s.diagnostic,
            s.change * 100.0,
            s.over,
            s.over,
            s.tolerance * 100.0,
            s.time
        );
    }
    if let Some(hole) = summary.largest_void
        && hole.radius_dx > tripsph_io::run::MAX_VOID_WARNING
    {
        let [x, y] = hole.centre;
        let at = if x.is_finite() && y.is_finite() { format!(" at ({x:.4}, {y:.4})") } else { String::new() };
        println!(
            "  warning: a hole of {:.2} Δx opened in the fluid{at} (t = {:.4}; a lattice has 0.71, the limit is {}): \
             the particles have left a gap there, see max_void in diagnostics.csv",
            hole.radius_dx,
            hole.time,
            tripsph_io::run::MAX_VOID_WARNING
        );
    }
    if let Some((d, time)) = summary.largest_dilatation
        && d.abs() > tripsph_io::run::DILATATION_WARNING
    {
        println!(
            "  warning: a phase fills {:.2} % {} area than its particles carry (t = {time:.4}; the limit is {} %): \
             it has not stayed incompressible, so areas and shapes measured from it are off by as much, see max_dilatation in diagnostics.csv",
            d.abs() * 100.0,
            if d > 0.0 { "more" } else { "less" },
            tripsph_io::run::DILATATION_WARNING * 100.0
        );
    }
    if let Some(b) = &summary.bubble {
        println!(
            "  bubble: least circularity {:.4} at t = {:.3}, fastest mean rise {:.4} at t = {:.3}, centroid at y = {:.4} at t = {:.3}",
            b.min_circularity.0,
            b.min_circularity.1,
            b.max_rise_velocity.0,
            b.max_rise_velocity.1,
            b.final_centroid_y.0,
            b.final_centroid_y.1
        );
    }
    for c in &summary.comparisons {
        if !c.measured.is_finite() {
            println!(
                "  {}: not measurable in the last state (analytic {:.5}): the interface is too coarse \
                 or not yet formed for the fit (a lens needs about 40 particles across the box)",
                c.what, c.analytic
            );
            continue;
        }
        println!(
            "  {}: measured {:.5}, analytic {:.5}, error {:+.2} %",
            c.what,
            c.measured,
            c.analytic,
            c.error() * 100.0
        );
        // Still moving by more than a twentieth of its error over the last tenth of the run: the
        // figure is a transient, not the equilibrium the analytic value describes (a settled
        // 50² lens moves by under 1 % of its error, the same lens at t = 2 by 20 %).
        if let Some(change) = c.recent_change
            && summary.settled.is_none()
            && change.abs() > 0.05 * c.error().abs()
            && change.abs() > 1e-4
        {
            println!(
                "    still changing ({:+.2} % over the last tenth of the run): not settled; \
                 `tripsph resume {} --end-time T` runs on",
                change * 100.0,
                dir.display()
            );
        }
    }
    if !flags.quiet {
        println!(
            "  open {} in ParaView; pictures in {}",
            dir.join("particles.pvd").display(),
            dir.join("png").display()
        );
    }
}

fn execute(mut runner: Runner, dir: &Path, flags: OutputFlags) -> Result<(), Failure> {
    let end = runner.setup().scene.end_time;
    if !flags.quiet && !flags.json {
        for w in &runner.setup().warnings {
            eprintln!("warning: {w}");
        }
    }
    let mut watch = Watch::new(flags, end);
    let result = runner.run(&mut watch);
    if let Some(bar) = &watch.bar {
        bar.finish_and_clear();
    }
    let summary = result?;
    report(&summary, dir, flags);
    Ok(())
}

fn run(
    scene: &Path,
    out: Option<PathBuf>,
    set: &[String],
    force: bool,
    flags: OutputFlags,
) -> Result<(), Failure> {
    let (scene_v, source) = load(scene, set)?;
    let setup = scene_v.build(Some(&source))?;
    let dir = out.unwrap_or_else(|| {
        PathBuf::from("runs")
            .join(scene.file_stem().map_or_else(|| "run".into(), |s| s.to_string_lossy().into_owned()))
    });
    let runner = Runner::start(setup, &source.file, &dir, force, build_info())?;
    execute(runner, &dir, flags)
}

fn resume(dir: &Path, end_time: Option<f64>, flags: OutputFlags) -> Result<(), Failure> {
    let runner = match end_time {
        Some(end) => Runner::resume_to(dir, build_info(), end)?,
        None => Runner::resume(dir, build_info())?,
    };
    if !flags.quiet && !flags.json {
        let s = runner.simulation().state();
        println!("resuming {} at t = {:.6} (step {})", dir.display(), s.time, s.step);
    }
    execute(runner, dir, flags)
}

/// What `check --target-error` asks of the planner.
struct Target {
    /// The target, as written (`1%`).
    error: Option<String>,
    /// Another matrix file than the built-in one.
    matrix: Option<PathBuf>,
}

fn check(
    scene: &Path,
    set: &[String],
    target: &Target,
    threads: Option<usize>,
    flags: OutputFlags,
) -> Result<(), Failure> {
    let (scene_v, source) = load(scene, set)?;
    // A bad target or matrix is reported before any work.
    let goal = target.error.as_deref().map(plan::parse_target).transpose().map_err(|e| fail(2, e))?;
    let matrix = match &target.matrix {
        Some(path) => Some(std::fs::read_to_string(path).map_err(|e| {
            fail(2, format!("{}: {e}; give a matrix written by `cargo xtask validate`", path.display()))
        })?),
        None => None,
    };
    let setup = scene_v.build(Some(&source))?;
    // The trial steps a copy: the report describes the scene as it starts.
    let mut stepped = scene_v.build(Some(&source))?;
    let trial = check::trial(&mut stepped, threads);
    let planned = match goal {
        Some(goal) => {
            let origin = target.matrix.as_ref().map(|p| p.display().to_string());
            let matrix = matrix.as_deref().zip(origin.as_deref());
            let timed = trial.as_ref().ok().map(|t| (t.seconds_per_step, t.threads));
            Some(plan::plan(&scene_v, &setup, goal, matrix, timed).map_err(|e| fail(2, e))?)
        }
        None => None,
    };
    if flags.json {
        let mut value = check::json(&setup, &trial);
        if let (Some(p), Some(map)) = (&planned, value.as_object_mut()) {
            map.insert("plan".into(), p.json().clone());
        }
        println!("{value}");
    } else {
        print!("{}", check::report(&setup, &source.file, &trial));
        if let Some(p) = &planned {
            print!("{}", p.text());
        }
    }
    Ok(())
}

fn render(dir: &Path, field: &str, flags: OutputFlags) -> Result<(), Failure> {
    let written = tripsph_io::run::render(dir, field).map_err(Failure::from)?;
    if flags.json {
        println!("{}", serde_json::json!({ "written": written }));
    } else if !flags.quiet {
        for p in written {
            println!("wrote {}", p.display());
        }
    }
    Ok(())
}

/// `tripsph` alone: the paper's lens from the embedded scene, at 50², into `tripsph-lens/`.
fn default_lens(flags: OutputFlags) -> Result<(), Failure> {
    let scene = Scene::parse("lens-quick.ron (embedded)", DEFAULT_SCENE)?;
    let source = Source { file: "lens-quick.ron (embedded)".into(), text: DEFAULT_SCENE.into() };
    let setup = scene.build(Some(&source))?;
    let dir = PathBuf::from("tripsph-lens");
    if !flags.quiet && !flags.json {
        println!(
            "tripsph {}: the paper's liquid lens (equal tensions, crude circle start) at 50², t = 0 to {}, into {}/\n(`tripsph run cases/lens-crude.ron` runs the 100² case; `tripsph --help` lists the commands)",
            env!("CARGO_PKG_VERSION"),
            setup.scene.end_time,
            dir.display()
        );
    }
    // The default run belongs to tripsph: replace an earlier default run, nothing else.
    let ours = std::fs::read_to_string(dir.join("manifest.json"))
        .is_ok_and(|m| m.contains("lens-quick.ron (embedded)"));
    let runner = Runner::start(setup, &source.file, &dir, ours, build_info())?;
    execute(runner, &dir, flags)
}
