//! The `tripsph` command line: a thin front that parses arguments, calls the library and shows
//! progress. It holds no physics and no file formats.
//!
//! Status: scenes, runs and outputs come with issues 3–5. Until then the binary says plainly what
//! is built and exits with a non-zero code when asked to run a scene.

use std::process::ExitCode;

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
        _ => {
            eprint!("{NOT_BUILT}");
            ExitCode::from(2)
        }
    }
}

const HELP: &str = "\
tripsph: two- and three-phase incompressible SPH with surface tension

usage: tripsph [--help | --version]

Built so far: the SPH kernels, neighbour search and operators (crates/sph-kernels,
crates/neighbor-search, crates/operators). The solver, scenes and the `run`, `check`,
`resume` and `render` commands are not built yet.
";

const NOT_BUILT: &str = "\
tripsph: the solver is not built yet.

What exists: the kernel, neighbour-search and operator crates, with their tests and
benchmarks (`cargo test`, `cargo xtask bench`). The liquid-lens run that this command
will start with no arguments needs the projection solver, the surface-tension model and
the scene reader, which are still to come.
";
