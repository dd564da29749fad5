//! One full projection step (Taylor–Green vortex, periodic box, implicit viscosity, Xu shifting)
//! at 10⁴, 4·10⁴ and 1.6·10⁵ particles, with the pressure solved by CG + AMG (the default),
//! CG + ILU(0), BiCGSTAB + ILU(0), CG + Jacobi and the direct sparse LU. Besides criterion's medians, the
//! split of the step time into its parts and the solver iteration counts are printed once per
//! configuration (stderr), from the same run, so the table in a note comes from one place.
//!
//! `step_threads` times the default configuration at 10⁴ particles on one and on two threads,
//! and then in alternating rounds, whose median ratio is the speed-up (see [`interleaved`]).
//!
//! Every sample times the same steps: a simulation is started from a state that has run
//! [`DEVELOPED`] steps (the lattice has given way to the disorder shifting keeps, and the solver
//! counts have settled), takes one untimed step (first-step sizing, preconditioner build), and
//! then [`TIMED`] steps, one rebuild period of the preconditioners, are timed. Stepping one
//! simulation on and on instead would time later and later states, whose cost grows with the
//! disorder, by as many steps as criterion happens to take.
//!
//! The steps run inside a rayon pool, as `tripsph run` runs them: a parallel loop started from
//! outside a pool is injected into the global one and its caller blocks on a latch, which cost
//! about a fifth of the step at 10⁴ particles (hundreds of small parallel loops a step, each
//! a futex wake-up).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use tripsph_projection::cases::taylor_green;
use tripsph_projection::{Numerics, ParticleState, Physics, Simulation, StepTimings};
use tripsph_sparse::{Method, Preconditioner};

/// Steps run before the timed ones start.
const DEVELOPED: usize = 20;
/// Steps timed per sample: one rebuild period of the preconditioners (the default of five).
const TIMED: u32 = 5;

fn configs() -> [(&'static str, Method, Preconditioner); 5] {
    [
        ("cg_amg", Method::ConjugateGradient, Preconditioner::Amg),
        ("cg_ilu0", Method::ConjugateGradient, Preconditioner::Ilu0),
        ("bicgstab_ilu0", Method::BiCgStab, Preconditioner::Ilu0),
        ("cg_jacobi", Method::ConjugateGradient, Preconditioner::Jacobi),
        ("direct", Method::Direct, Preconditioner::None),
    ]
}

/// The Taylor–Green set-up with `n`² particles after [`DEVELOPED`] steps.
fn developed(n: usize, method: Method, pre: Preconditioner) -> (Physics, Numerics, ParticleState) {
    let (physics, mut numerics, state) = taylor_green(n, 100.0);
    numerics.pressure.solver.method = method;
    numerics.pressure.solver.preconditioner = pre;
    let mut sim = Simulation::new(physics.clone(), numerics.clone(), state).expect("valid case");
    for _ in 0..DEVELOPED {
        sim.step().expect("stable");
    }
    (physics, numerics, sim.state().clone())
}

/// A simulation started from `case` that has taken its untimed first step.
fn started(case: &(Physics, Numerics, ParticleState)) -> Simulation {
    let (physics, numerics, state) = case.clone();
    let mut sim = Simulation::new(physics, numerics, state).expect("valid case");
    sim.step().expect("stable");
    sim
}

/// Criterion's routine: each iteration starts afresh from `case` and times [`TIMED`] steps,
/// counted as one step each (the mean).
fn time_steps(
    b: &mut criterion::Bencher<'_>,
    pool: &rayon::ThreadPool,
    case: &(Physics, Numerics, ParticleState),
) {
    time_rounds(b, || {
        let mut sim = pool.install(|| started(case));
        let t = std::time::Instant::now();
        for _ in 0..TIMED {
            pool.install(|| sim.step().expect("stable"));
        }
        t.elapsed()
    })
}

/// Runs `round` (which times [`TIMED`] steps and returns their wall time) as often as
/// criterion's iteration count asks, counting each step as one iteration.
fn time_rounds(b: &mut criterion::Bencher<'_>, mut round: impl FnMut() -> std::time::Duration) {
    b.iter_custom(|iterations| {
        let rounds = iterations.div_ceil(u64::from(TIMED));
        let total: std::time::Duration = (0..rounds).map(|_| round()).sum();
        // Whole rounds were run; scale to the iterations asked for.
        total.mul_f64(iterations as f64 / (rounds * u64::from(TIMED)) as f64)
    })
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
            // Criterion's filter is a regular expression; its alternatives are enough here to
            // skip building the cases it will not time.
            let id = format!("step/{name}/{particles}");
            if filter.as_ref().is_some_and(|f| !f.split('|').any(|alt| id.contains(alt))) {
                continue;
            }
            let case = pool.install(|| developed(n, method, pre));
            split(&format!("step/{name}/{particles}"), &pool, &case);
            group.bench_function(BenchmarkId::new(name, particles), |b| time_steps(b, &pool, &case));
        }
    }
    group.finish();
}

/// Prints the split of [`TIMED`] steps from `case` into the step's stages, with the solver
/// iteration counts, as one line that `cargo xtask bench` reads.
fn split(id: &str, pool: &rayon::ThreadPool, case: &(Physics, Numerics, ParticleState)) {
    let mut sim = pool.install(|| started(case));
    let mut total = StepTimings::default();
    let (mut p_iters, mut v_iters) = (0, 0);
    for _ in 0..TIMED {
        let info = pool.install(|| sim.step().expect("stable"));
        total += info.timings;
        p_iters += info.pressure.iterations;
        v_iters += info.viscosity.map_or(0, |v| v[0].iterations + v[1].iterations);
    }
    eprintln!(
        "{id}: total {:.2} ms = search {:.2} + operators {:.2} + interface force {:.2} + viscosity {:.2} + assembly {:.2} + pressure solve {:.2} + corrector {:.2} + shifting {:.2}; PPE iterations {:.1}, viscous iterations {:.1} (x+y) per step",
        ms(total.total, TIMED),
        ms(total.neighbor_search, TIMED),
        ms(total.operators, TIMED),
        ms(total.interface_force, TIMED),
        ms(total.viscosity, TIMED),
        ms(total.assembly, TIMED),
        ms(total.pressure_solve, TIMED),
        ms(total.corrector, TIMED),
        ms(total.shifting, TIMED),
        p_iters as f64 / f64::from(TIMED),
        v_iters as f64 / f64::from(TIMED),
    );
}

/// The default step (CG + AMG) at 10⁴ particles on one and on two worker threads, in the same
/// run, for the parallel speed-up.
fn bench_threads(c: &mut Criterion) {
    let mut group = c.benchmark_group("step_threads");
    group.sample_size(10);
    group.throughput(Throughput::Elements(100 * 100));
    let case = developed(100, Method::ConjugateGradient, Preconditioner::Amg);
    let pools: Vec<rayon::ThreadPool> = [1, 2]
        .into_iter()
        .map(|threads| rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a thread pool"))
        .collect();
    for (pool, threads) in pools.iter().zip([1, 2]) {
        split(&format!("step_threads/cg_amg_10000/{threads}"), pool, &case);
        group.bench_function(BenchmarkId::new("cg_amg_10000", threads), |b| time_steps(b, pool, &case));
    }
    group.finish();
    if filter().is_none_or(|f| f.split('|').any(|alt| "step_threads/interleaved".contains(alt))) {
        interleaved(&pools, &case);
    }
}

/// Rounds of [`TIMED`] steps measured on one and on two threads in turn (the order swapped
/// every round), printed as the medians of each and the median of the rounds' ratios. Criterion
/// times the two thread counts one after the other, seconds apart, and a shared host's speed
/// drifts by tens of percent over that time; rounds a fraction of a second apart see the same
/// host, so their ratio is the speed-up.
fn interleaved(pools: &[rayon::ThreadPool], case: &(Physics, Numerics, ParticleState)) {
    const ROUNDS: usize = 21;
    let round = |pool: &rayon::ThreadPool| {
        let mut sim = pool.install(|| started(case));
        let t = std::time::Instant::now();
        for _ in 0..TIMED {
            pool.install(|| sim.step().expect("stable"));
        }
        ms(t.elapsed(), TIMED)
    };
    let (mut one, mut two, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for k in 0..ROUNDS {
        let (a, b) = if k % 2 == 0 {
            let a = round(&pools[0]);
            (a, round(&pools[1]))
        } else {
            let b = round(&pools[1]);
            (round(&pools[0]), b)
        };
        one.push(a);
        two.push(b);
        ratio.push(a / b);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (lo, hi) = {
        let mut r = ratio.clone();
        r.sort_by(f64::total_cmp);
        (r[ROUNDS / 4], r[3 * ROUNDS / 4])
    };
    eprintln!(
        "step_threads/interleaved: one thread {:.2} ms, two threads {:.2} ms a step (medians of {ROUNDS} alternating rounds of {TIMED} steps); speed-up {:.2} (median of the rounds' ratios; quartiles {lo:.2} … {hi:.2})",
        median(&mut one),
        median(&mut two),
        median(&mut ratio),
    );
}

/// What a scene that uses less physics costs: the Taylor–Green step at 10⁴ particles as one
/// phase, as two phases of the same fluid (half the particles relabelled), and as those two
/// phases with a tension model whose table is all zero handed in. The plan of terms should make
/// the three cost the same: no colour, no interface force, no density weighting.
fn bench_terms(c: &mut Criterion) {
    use tripsph_io::SurfaceTension;
    use tripsph_multiphase_tension::{CsfParams, TensionTable};
    use tripsph_projection::InterfaceForce;
    let mut group = c.benchmark_group("step_terms");
    group.sample_size(10);
    group.throughput(Throughput::Elements(100 * 100));
    let pool = rayon::ThreadPoolBuilder::new().build().expect("a thread pool");
    let one = pool.install(|| developed(100, Method::ConjugateGradient, Preconditioner::Amg));
    let mut two = one.clone();
    let fluid = two.0.phases[0];
    two.0.phases = vec![fluid, fluid];
    for (p, phase) in two.2.position.iter().zip(two.2.phase.iter_mut()) {
        *phase = u8::from(p.x > 0.5);
    }
    let tension = || {
        SurfaceTension::new(TensionTable::new(2), CsfParams::default(), &[fluid.density; 2], two.1.dx)
            .expect("an all-zero table is well posed")
    };
    for (name, case, with_model) in
        [("one_phase", &one, false), ("two_phases", &two, false), ("two_phases_zero_tension", &two, true)]
    {
        group.bench_function(name, |b| {
            time_rounds(b, || {
                let mut model = with_model.then(tension);
                let mut sim = pool.install(|| started(case));
                let t = std::time::Instant::now();
                pool.install(|| {
                    for _ in 0..TIMED {
                        let force = model.as_mut().map(|m| m as &mut dyn InterfaceForce);
                        sim.step_with(force).expect("stable");
                    }
                });
                t.elapsed()
            })
        });
    }
    group.finish();
}

/// What hole filling costs where there is no hole: the default Taylor–Green step at 10⁴
/// particles with it (the default) and without it, in the same run. The search for the largest
/// empty circle through each particle is its whole cost.
fn bench_hole_filling(c: &mut Criterion) {
    let mut group = c.benchmark_group("step_hole_filling");
    group.sample_size(10);
    group.throughput(Throughput::Elements(100 * 100));
    let pool = rayon::ThreadPoolBuilder::new().build().expect("a thread pool");
    let on = pool.install(|| developed(100, Method::ConjugateGradient, Preconditioner::Amg));
    let mut off = on.clone();
    off.1.shifting.as_mut().expect("the case shifts").fill_holes = None;
    assert!(on.1.shifting.as_ref().and_then(|s| s.fill_holes).is_some(), "filling is on by default");
    for (name, case) in [("on", &on), ("off", &off)] {
        split(&format!("step_hole_filling/{name}"), &pool, case);
        group.bench_function(name, |b| time_steps(b, &pool, case));
    }
    group.finish();
}

criterion_group!(benches, bench_step, bench_threads, bench_terms, bench_hole_filling);
criterion_main!(benches);
