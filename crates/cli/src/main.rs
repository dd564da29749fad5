//! The `tripsph` command line: a thin front that parses arguments, calls the library and shows
//! progress. It holds no physics and no file formats.
//!
//! Status: scenes, outputs and the liquid lens come with the scene reader and the tension model.
//! Until then, running `tripsph` with no arguments says so and runs what is built end to end: a
//! Taylor–Green vortex through the projection solver, measured against its analytic decay.

use std::f64::consts::PI;
use std::process::ExitCode;
use std::time::Instant;
use tripsph_projection::cases::taylor_green;
use tripsph_projection::{Simulation, TimeStepFactors, TimeStepMode};

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    match args.first().map(String::as_str) {
        Some("--version" | "-V") => {
            println!("tripsph {}", env!("CARGO_PKG_VERSION"));
            ExitCode::SUCCESS
        }
        Some("--help" | "-h") => {
            print!("{HELP}");
            ExitCode::SUCCESS
        }
        None => {
            print!("{STATUS}");
            match demo() {
                Ok(()) => ExitCode::SUCCESS,
                Err(e) => {
                    eprintln!("tripsph: {e}");
                    ExitCode::FAILURE
                }
            }
        }
        Some(other) => {
            eprintln!(
                "tripsph: `{other}` is not available yet: scenes and the run, check, resume and render commands are still to come.\nRun `tripsph --help` for what exists."
            );
            ExitCode::from(2)
        }
    }
}

/// The Taylor–Green vortex at Re = 100, 40², to t = 0.2: decay rate of the kinetic energy
/// against 16π²ν.
fn demo() -> Result<(), Box<dyn std::error::Error>> {
    let n = 40;
    let (physics, mut numerics, state) = taylor_green(n, 100.0);
    numerics.time_step = TimeStepMode::Adaptive {
        factors: TimeStepFactors { advection: 0.1, ..Default::default() },
        max: f64::INFINITY,
    };
    let mut sim = Simulation::new(physics, numerics, state)?;
    let e0 = sim.integrals().kinetic_energy;
    let t_end = 0.2;
    let start = Instant::now();
    let mut steps = 0;
    let mut pressure_iterations = 0;
    while sim.state().time < t_end - 1e-12 {
        let info = sim.step_capped(None, t_end - sim.state().time)?;
        steps += 1;
        pressure_iterations += info.pressure.iterations;
    }
    let e1 = sim.integrals().kinetic_energy;
    let measured = -(e1 / e0).ln() / t_end;
    let exact = 16.0 * PI * PI / 100.0;
    println!(
        "Taylor–Green vortex, Re = 100, {n}² particles, t = 0 … {t_end}: {steps} steps in {:.2} s, {:.1} pressure iterations per step",
        start.elapsed().as_secs_f64(),
        pressure_iterations as f64 / steps as f64
    );
    println!(
        "  kinetic-energy decay rate: measured {measured:.4}, analytic 16π²ν = {exact:.4}, error {:+.2} %",
        100.0 * (measured - exact) / exact
    );
    Ok(())
}

const HELP: &str = "\
tripsph: two- and three-phase incompressible SPH with surface tension

usage: tripsph [--help | --version]

With no arguments: says what is built, then runs a Taylor–Green vortex through the projection
solver and compares its decay with the analytic rate.

Built: SPH kernels, neighbour search, operators (crates/sph-kernels, crates/neighbor-search,
crates/operators) and the projection solver (crates/projection). Not built yet: surface
tension, scene files and the run, check, resume and render commands.
";

const STATUS: &str = "\
tripsph: the liquid-lens run this command will start needs the surface-tension model and the
scene reader, which are not built yet. What is built runs below: the incompressible projection
solver on a Taylor–Green vortex.

";
