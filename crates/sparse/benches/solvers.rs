//! Criterion benchmarks of the sparse linear solvers on the 2-D five-point Poisson matrix at
//! 100² and 400² unknowns (10⁴ and 1.6·10⁵), solved from x = 0 to rel_tol 1e-8, beside faer's
//! own sparse Cholesky (`faer_cholesky`: symbolic and numeric factorisation and one solve, the
//! cost of a direct solve of a symmetric system whose pattern is new every time).
//!
//! Each configuration's iteration count and final residual are printed once before it is
//! timed, so the numbers can be quoted next to the medians. A timed solve includes building
//! the preconditioner or factors, as every time step must, with the solver kept between
//! solves; so `direct` redoes only the numeric LU, while `direct_new_pattern` uses a fresh
//! solver (ordering, symbolic and numeric LU: a step whose neighbour lists changed). Sampling
//! is flat with few samples to keep the whole run to a couple of minutes on two cores. The
//! `pair` group times two right-hand sides on one matrix, solved in lockstep or in turn.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, SamplingMode, criterion_group, criterion_main};
use faer::linalg::solvers::SolveCore;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Side};
use tripsph_sparse::gallery::poisson_2d;
use tripsph_sparse::{LinearSolver, Method, Preconditioner, SolverParams, norm2, spmv};

/// The configurations timed, by name.
const CONFIGS: [(&str, Method, Preconditioner); 6] = [
    ("cg_amg", Method::ConjugateGradient, Preconditioner::Amg),
    ("cg_jacobi", Method::ConjugateGradient, Preconditioner::Jacobi),
    ("cg_ilu0", Method::ConjugateGradient, Preconditioner::Ilu0),
    ("bicgstab_jacobi", Method::BiCgStab, Preconditioner::Jacobi),
    ("bicgstab_ilu0", Method::BiCgStab, Preconditioner::Ilu0),
    ("direct", Method::Direct, Preconditioner::None),
];

fn params(method: Method, preconditioner: Preconditioner) -> SolverParams {
    SolverParams { method, preconditioner, rel_tol: 1e-8, abs_tol: 0.0, max_iter: 20_000 }
}

fn bench_poisson(c: &mut Criterion) {
    for nx in [100, 400] {
        let a = poisson_2d(nx);
        let n = a.rows();
        // A right-hand side with every mode in it, not an eigenvector.
        let b: Vec<f64> = (0..n).map(|i| 1.0 + ((i * 7919) % 101) as f64 / 101.0).collect();
        let mut group = c.benchmark_group(format!("poisson_{nx}x{nx}"));
        group.sampling_mode(SamplingMode::Flat);
        group.sample_size(10);
        group.warm_up_time(Duration::from_millis(200));
        group.measurement_time(Duration::from_secs(if nx > 100 { 8 } else { 2 }));

        for (name, method, preconditioner) in CONFIGS {
            let p = params(method, preconditioner);
            let mut solver = LinearSolver::new(p);
            let mut x = vec![0.0; n];
            match solver.solve(&a, &b, &mut x) {
                Ok(info) => eprintln!(
                    "poisson {nx}x{nx} {name}: {} iterations, relative residual {:.2e}",
                    info.iterations, info.residual
                ),
                Err(e) => eprintln!("poisson {nx}x{nx} {name}: failed: {e}"),
            }
            // The solver is kept, as a time-stepping code keeps it: scratch and factor storage
            // are reused (and, for `direct`, the symbolic analysis of the unchanged pattern).
            group.bench_function(BenchmarkId::from_parameter(name), |bench| {
                bench.iter(|| {
                    x.fill(0.0);
                    black_box(solver.solve(black_box(&a), black_box(&b), &mut x).is_ok())
                })
            });
        }

        // A fresh solver per solve: ordering and symbolic analysis are redone, as after a
        // change of neighbour lists.
        let p = params(Method::Direct, Preconditioner::None);
        let mut x = vec![0.0; n];
        group.bench_function(BenchmarkId::from_parameter("direct_new_pattern"), |bench| {
            bench.iter(|| {
                x.fill(0.0);
                let mut solver = LinearSolver::new(p);
                black_box(solver.solve(black_box(&a), black_box(&b), &mut x).is_ok())
            })
        });
        // faer's sparse Cholesky, called directly. The five-point matrix is symmetric, so its CSR
        // arrays are its CSC arrays too.
        let (indptr, indices, data) =
            (a.indptr().raw_storage().to_vec(), a.indices().to_vec(), a.data().to_vec());
        let pattern = SymbolicSparseColMatRef::new_checked(n, n, &indptr, None, &indices);
        let matrix = SparseColMatRef::new(pattern, &data);
        let solve = || -> Option<Vec<f64>> {
            let llt = matrix.sp_cholesky(Side::Lower).ok()?;
            let mut x = b.clone();
            llt.solve_in_place_with_conj(Conj::No, MatMut::from_column_major_slice_mut(&mut x, n, 1));
            Some(x)
        };
        match solve() {
            Some(x) => {
                let mut ax = vec![0.0; n];
                spmv(&a, &x, &mut ax);
                let r = ax.iter().zip(&b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>().sqrt();
                eprintln!("poisson {nx}x{nx} faer_cholesky: relative residual {:.2e}", r / norm2(&b));
            }
            None => eprintln!("poisson {nx}x{nx} faer_cholesky: failed"),
        }
        group.bench_function(BenchmarkId::from_parameter("faer_cholesky"), |bench| {
            bench.iter(|| black_box(solve()))
        });
        group.finish();
    }
}

/// Two right-hand sides on one matrix (the two velocity components of an implicit viscous
/// step), CG + AMG from x = 0: `solve_pair`, which shares each pass over the matrix and each
/// multigrid cycle between them, against `solve` then `resolve` (the same preconditioner, built
/// once, in both).
fn bench_pair(c: &mut Criterion) {
    let nx = 400;
    let a = poisson_2d(nx);
    let n = a.rows();
    let b0: Vec<f64> = (0..n).map(|i| 1.0 + ((i * 7919) % 101) as f64 / 101.0).collect();
    let b1: Vec<f64> = (0..n).map(|i| 1.0 - ((i * 104_729) % 97) as f64 / 97.0).collect();
    let p = params(Method::ConjugateGradient, Preconditioner::Amg);
    let mut group = c.benchmark_group(format!("pair_{nx}x{nx}"));
    group.sampling_mode(SamplingMode::Flat);
    group.sample_size(10);
    group.warm_up_time(Duration::from_millis(200));
    group.measurement_time(Duration::from_secs(8));
    let (mut x0, mut x1) = (vec![0.0; n], vec![0.0; n]);
    let mut solver = LinearSolver::new(p);
    group.bench_function(BenchmarkId::from_parameter("one_after_the_other"), |bench| {
        bench.iter(|| {
            x0.fill(0.0);
            x1.fill(0.0);
            let first = solver.solve(black_box(&a), black_box(&b0), &mut x0).is_ok();
            black_box(first && solver.resolve(black_box(&a), black_box(&b1), &mut x1).is_ok())
        })
    });
    group.bench_function(BenchmarkId::from_parameter("solve_pair"), |bench| {
        bench.iter(|| {
            x0.fill(0.0);
            x1.fill(0.0);
            black_box(solver.solve_pair(black_box(&a), [&b0, &b1], [&mut x0, &mut x1]).is_ok())
        })
    });
    group.finish();
}

criterion_group!(benches, bench_poisson, bench_pair);
criterion_main!(benches);
