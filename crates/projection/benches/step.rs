//! One full projection step (Taylor–Green vortex, periodic box, implicit viscosity, Xu shifting)
//! at 10⁴, 4·10⁴ and 1.6·10⁵ particles, with the pressure solved by CG + AMG (the default),
//! CG + ILU(0), BiCGSTAB + ILU(0), CG + Jacobi and the direct sparse LU. Besides criterion's medians, the
//! split of the step time into its parts and the solver iteration counts are printed once per
//! configuration (stderr), from the same run, so the table in a note comes from one place.
//!
//! `step_threads` times the default configuration at 10⁴ particles on one and on two threads.
//!
//! The steps run inside a rayon pool, as `tripsph run` runs them: a parallel loop started from
//! outside a pool is injected into the global one and its caller blocks on a latch, which cost
//! about a fifth of the step at 10⁴ particles (hundreds of small parallel loops a step, each
//! a futex wake-up).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use tripsph_projection::cases::taylor_green;
use tripsph_projection::linear::{Method, Preconditioner};
use tripsph_projection::{Simulation, StepTimings};

fn configs() -> [(&'static str, Method, Preconditioner); 5] {
    [
        ("cg_amg", Method::ConjugateGradient, Preconditioner::Amg),
        ("cg_ilu0", Method::ConjugateGradient, Preconditioner::Ilu0),
        ("bicgstab_ilu0", Method::BiCgStab, Preconditioner::Ilu0),
        ("cg_jacobi", Method::ConjugateGradient, Preconditioner::Jacobi),
        ("direct", Method::Direct, Preconditioner::None),
    ]
}

fn simulation(n: usize, method: Method, pre: Preconditioner) -> Simulation {
    let (physics, mut numerics, state) = taylor_green(n, 100.0);
    numerics.pressure.solver.method = method;
    numerics.pressure.solver.preconditioner = pre;
    let mut sim = Simulation::new(physics, numerics, state).expect("valid case");
    // Two warm-up steps so the pressure warm start and the particle arrangement are typical.
    for _ in 0..2 {
        sim.step().expect("stable");
    }
    sim
}

fn ms(d: std::time::Duration, steps: u32) -> f64 {
    d.as_secs_f64() * 1e3 / f64::from(steps)
}

/// The benchmark filter given on the command line (`cargo bench --bench step -- FILTER`), if any:
/// configurations it does not select skip their split too, which at 1.6·10⁵ particles and with
/// the slow solvers takes minutes.
fn filter() -> Option<String> {
    std::env::args().skip(1).find(|a| !a.starts_with('-'))
}

fn bench_step(c: &mut Criterion) {
    let filter = filter();
    let pool = rayon::ThreadPoolBuilder::new().build().expect("a thread pool");
    let mut group = c.benchmark_group("step");
    group.sample_size(10);
    for n in [100, 200, 400] {
        let particles = n * n;
        group.throughput(Throughput::Elements(particles as u64));
        for (name, method, pre) in configs() {
            if method == Method::Direct && n > 200 {
                continue; // the LU fill at 1.6e5 particles takes seconds per step; see the note
            }
            if filter.as_ref().is_some_and(|f| !format!("step/{name}/{particles}").contains(f.as_str())) {
                continue;
            }
            let mut sim = pool.install(|| simulation(n, method, pre));
            // The split, averaged over a few steps outside criterion's timing loop.
            let steps = 5;
            let mut total = StepTimings::default();
            let (mut p_iters, mut v_iters) = (0, 0);
            for _ in 0..steps {
                let info = pool.install(|| sim.step().expect("stable"));
                total += info.timings;
                p_iters += info.pressure.iterations;
                v_iters += info.viscosity.map_or(0, |v| v[0].iterations + v[1].iterations);
            }
            eprintln!(
                "step/{name}/{particles}: total {:.2} ms = search {:.2} + operators {:.2} + interface force {:.2} + viscosity {:.2} + assembly {:.2} + pressure solve {:.2} + corrector {:.2} + shifting {:.2}; PPE iterations {:.1}, viscous iterations {:.1} (x+y) per step",
                ms(total.total, steps),
                ms(total.neighbor_search, steps),
                ms(total.operators, steps),
                ms(total.interface_force, steps),
                ms(total.viscosity, steps),
                ms(total.assembly, steps),
                ms(total.pressure_solve, steps),
                ms(total.corrector, steps),
                ms(total.shifting, steps),
                p_iters as f64 / f64::from(steps),
                v_iters as f64 / f64::from(steps),
            );
            group.bench_function(BenchmarkId::new(name, particles), |b| {
                b.iter(|| pool.install(|| sim.step().expect("stable")))
            });
        }
    }
    group.finish();
}

/// The default step (CG + AMG) at 10⁴ particles on one and on two worker threads, in the same
/// run, for the parallel speed-up.
fn bench_threads(c: &mut Criterion) {
    let mut group = c.benchmark_group("step_threads");
    group.sample_size(10);
    group.throughput(Throughput::Elements(100 * 100));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool");
        let mut sim = pool.install(|| simulation(100, Method::ConjugateGradient, Preconditioner::Amg));
        group.bench_function(BenchmarkId::new("cg_amg_10000", threads), |b| {
            b.iter(|| pool.install(|| sim.step().expect("stable")))
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step, bench_threads);
criterion_main!(benches);
