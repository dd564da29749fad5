//! A [`LinearSolver`] kept across the steps of a time-stepping code allocates nothing once its
//! first solve has sized its storage: neither in the Krylov iterations nor when the
//! preconditioner is rebuilt for a matrix of the same size with slightly different values or a
//! few per cent more or fewer nonzeros.
//!
//! The global allocator counts every allocation of the process, rayon's threads included, so
//! this file holds a single test: another test running beside it would be counted too. The
//! solves run inside a rayon pool, as a simulation's steps do: a parallel call from outside one
//! is queued by rayon, whose queue allocates now and then.

use stats_alloc::{INSTRUMENTED_SYSTEM, Region, StatsAlloc};
use tripsph_sparse::{CsMat, LinearSolver, Method, Preconditioner, SolveInfo, SolverParams};

#[global_allocator]
static GLOBAL: &StatsAlloc<std::alloc::System> = &INSTRUMENTED_SYSTEM;

/// Grid points per side: 64² unknowns coarsen to about 1024, 256 and 64, so the multigrid
/// hierarchy has four levels and its first Galerkin product several blocks.
const NX: usize = 64;

/// Whether the diagonal coupling (i, i + NX + 1) is present: for about one unknown in 13, which
/// adds about 3 % to the five-point matrix's nonzeros.
fn has_diagonal_coupling(i: usize) -> bool {
    i % 13 == 5 && i % NX + 1 < NX && i / NX + 1 < NX
}

/// An SPD Poisson-like matrix on the NX × NX grid: the five-point Laplacian with edge weights
/// that vary with `phase`, plus a small diagonal shift; with `extra`, the diagonal couplings
/// of [`has_diagonal_coupling`] as well. Rows are sorted, and the pattern depends on `extra`
/// alone.
fn matrix(phase: f64, extra: bool) -> CsMat<f64> {
    let n = NX * NX;
    let weight = |i: usize, j: usize| 1.0 + 0.3 * (phase + 0.05 * i.min(j) as f64).sin();
    let (mut indptr, mut indices, mut data) = (vec![0], Vec::new(), Vec::new());
    for i in 0..n {
        let (ix, iy) = (i % NX, i / NX);
        let mut neighbours = Vec::new();
        if extra && i > NX && has_diagonal_coupling(i - NX - 1) {
            neighbours.push((i - NX - 1, 0.3));
        }
        if iy > 0 {
            neighbours.push((i - NX, 1.0));
        }
        if ix > 0 {
            neighbours.push((i - 1, 1.0));
        }
        neighbours.push((i, 0.0));
        if ix + 1 < NX {
            neighbours.push((i + 1, 1.0));
        }
        if iy + 1 < NX {
            neighbours.push((i + NX, 1.0));
        }
        if extra && has_diagonal_coupling(i) {
            neighbours.push((i + NX + 1, 0.3));
        }
        let off: f64 = neighbours.iter().filter(|(j, _)| *j != i).map(|&(j, s)| s * weight(i, j)).sum();
        for (j, scale) in neighbours {
            indices.push(j);
            data.push(if j == i { off + 1e-3 } else { -scale * weight(i, j) });
        }
        indptr.push(indices.len());
    }
    CsMat::new((n, n), indptr, indices, data)
}

/// A right-hand side with every eigencomponent present.
fn rhs(n: usize, phase: f64) -> Vec<f64> {
    (0..n).map(|i| (0.37 * i as f64 + phase).sin() + 0.1 * ((i * 37) % 11) as f64).collect()
}

/// Allocations and reallocations, on any thread, while `call` runs.
fn allocations<R>(call: impl FnOnce() -> R) -> (usize, R) {
    let region = Region::new(GLOBAL);
    let result = call();
    let change = region.change();
    (change.allocations + change.reallocations, result)
}

/// What a call reports: one entry per system, the second `None` for a single solve.
type Reports = [Option<SolveInfo>; 2];

/// One call of the sequence on the solver and the two solution vectors.
type Call<'a> = &'a dyn Fn(&mut LinearSolver, &mut [f64], &mut [f64]) -> Reports;

/// A first solve, then every kind of solve on matrices of the same size, each of which must
/// converge without allocating.
fn check(params: SolverParams) {
    let (a0, a1, a2, a3) = (matrix(0.0, false), matrix(0.7, false), matrix(1.3, true), matrix(2.1, false));
    assert!(a2.nnz() > a1.nnz() + a1.nnz() / 50, "the extra couplings should add a few per cent");
    let n = a0.rows();
    let (b0, b1) = (rhs(n, 0.0), rhs(n, 1.0));
    let (mut x0, mut x1) = (vec![0.0; n], vec![0.0; n]);
    let mut solver = LinearSolver::new(params);
    solver.solve(&a0, &b0, &mut x0).expect("the first solve converges");
    let one = |info: SolveInfo| [Some(info), None];
    let two = |[first, second]: [SolveInfo; 2]| [Some(first), Some(second)];
    let calls: [(&str, Call<'_>); 8] = [
        ("solve, new values", &|s, x, _| one(s.solve(&a1, &b1, x).expect("solve"))),
        ("resolve", &|s, x, _| one(s.resolve(&a1, &b0, x).expect("resolve"))),
        ("solve_keeping, 3 % more nonzeros", &|s, x, _| {
            one(s.solve_keeping(&a2, &b1, x).expect("solve_keeping"))
        }),
        ("solve, 3 % more nonzeros", &|s, x, _| one(s.solve(&a2, &b0, x).expect("solve"))),
        ("solve_pair, 3 % fewer nonzeros", &|s, x, y| {
            two(s.solve_pair(&a3, [&b0, &b1], [x, y]).expect("solve_pair"))
        }),
        ("resolve_pair", &|s, x, y| two(s.resolve_pair(&a3, [&b1, &b0], [x, y]).expect("resolve_pair"))),
        ("solve_pair_keeping", &|s, x, y| {
            two(s.solve_pair_keeping(&a0, [&b0, &b1], [x, y]).expect("solve_pair_keeping"))
        }),
        ("solve, the first matrix again", &|s, x, _| one(s.solve(&a0, &b1, x).expect("solve"))),
    ];
    for (label, call) in calls {
        let (count, reports) = allocations(|| call(&mut solver, &mut x0, &mut x1));
        let [first, second] = reports;
        let iterated = |info: Option<SolveInfo>| info.is_some_and(|i| i.converged && i.iterations > 0);
        assert!(
            iterated(first) && (second.is_none() || iterated(second)),
            "{params:?}, {label}: {reports:?}"
        );
        assert_eq!(count, 0, "{params:?}, {label}: allocated");
    }
}

#[test]
fn solves_after_the_first_allocate_nothing() {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().expect("a thread pool");
    pool.install(|| {
        let cg = |preconditioner| SolverParams {
            method: Method::ConjugateGradient,
            preconditioner,
            ..SolverParams::default()
        };
        check(cg(Preconditioner::Amg));
        check(cg(Preconditioner::Jacobi));
        check(SolverParams { method: Method::BiCgStab, ..cg(Preconditioner::Amg) });
        // BiCGSTAB with ILU(0).
        check(SolverParams::default());
    });
}
