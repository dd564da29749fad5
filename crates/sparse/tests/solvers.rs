//! Behaviour of the sparse linear solvers in `tripsph_sparse`, on matrices of the
//! kinds the projection step assembles: the 2-D five-point Poisson matrix (Dirichlet, 50² and
//! 100² unknowns), a non-symmetric convection–diffusion variant, a Poisson matrix with
//! identity (Dirichlet) rows mixed in, and I − c L for implicit diffusion.
//!
//! The direct LU is the oracle. An iterative solution x̂ with residual r̂ = b − A x̂ satisfies
//! ‖x̂ − x‖ / ‖x‖ ≤ κ(A) ‖r̂‖ / ‖b‖ (Golub & Van Loan 2013, §2.6.2), and so does the direct
//! solution with its own residual; by the triangle inequality the two differ by at most
//! κ(A) (ρ_iter + ρ_direct) relative to ‖x‖, where ρ are the reported relative residuals.
//! κ(A) = σ_max / σ_min is estimated by power and inverse-power iteration on AᵀA; the estimate
//! is a lower bound that converges from below, so the bound is doubled.

use tripsph_sparse::{
    CsMat, LinearSolver, Method, Preconditioner, SolveError, SolveInfo, SolverParams, dot, norm2, spmv,
};

// ---------------------------------------------------------------------------------------------
// Test matrices

/// CSR matrix from a function that lists each row's (column, value) pairs in ascending order.
fn csr(n: usize, mut row: impl FnMut(usize, &mut Vec<(usize, f64)>)) -> CsMat<f64> {
    let mut indptr = vec![0];
    let mut indices = Vec::new();
    let mut data = Vec::new();
    let mut entries = Vec::new();
    for i in 0..n {
        entries.clear();
        row(i, &mut entries);
        for &(j, v) in entries.iter() {
            indices.push(j);
            data.push(v);
        }
        indptr.push(indices.len());
    }
    CsMat::new((n, n), indptr, indices, data)
}

/// Five-point stencil on an nx × nx grid with homogeneous Dirichlet boundaries eliminated:
/// centre `c`, west/east/south/north neighbours `w, e, s, nn`.
fn stencil(nx: usize, c: f64, w: f64, e: f64, s: f64, nn: f64) -> CsMat<f64> {
    csr(nx * nx, |i, row| {
        let (ix, iy) = (i % nx, i / nx);
        if iy > 0 {
            row.push((i - nx, s));
        }
        if ix > 0 {
            row.push((i - 1, w));
        }
        row.push((i, c));
        if ix + 1 < nx {
            row.push((i + 1, e));
        }
        if iy + 1 < nx {
            row.push((i + nx, nn));
        }
    })
}

/// −h² Δ_h: the SPD five-point Poisson matrix tridiag(−1, 4, −1) in 2-D.
fn poisson(nx: usize) -> CsMat<f64> {
    stencil(nx, 4.0, -1.0, -1.0, -1.0, -1.0)
}

/// −Δu + β·∇u with central differences at cell Péclet numbers (1.6, 0.8): still an M-matrix
/// (all off-diagonals ≤ 0, weakly diagonally dominant) but far from symmetric.
fn convection_diffusion(nx: usize) -> CsMat<f64> {
    let (px, py) = (1.6, 0.8);
    stencil(nx, 4.0, -1.0 - px / 2.0, -1.0 + px / 2.0, -1.0 - py / 2.0, -1.0 + py / 2.0)
}

/// Poisson matrix in which every 7th unknown is a Dirichlet particle: its row is an identity
/// row, while its neighbours' rows still reference it, so the matrix is non-symmetric.
fn poisson_with_identity_rows(nx: usize) -> CsMat<f64> {
    let a = poisson(nx);
    csr(nx * nx, |i, row| {
        if i % 7 == 3 {
            row.push((i, 1.0));
        } else if let Some(r) = a.outer_view(i) {
            row.extend(r.iter().map(|(j, &v)| (j, v)));
        }
    })
}

/// I − c L_h for implicit diffusion, c = Δt ν / h²: SPD and strongly diagonally dominant.
fn implicit_diffusion(nx: usize, c: f64) -> CsMat<f64> {
    stencil(nx, 1.0 + 4.0 * c, -c, -c, -c, -c)
}

/// A smooth field with some roughness, so every eigencomponent is present.
fn manufactured(n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| {
            let t = i as f64 / n as f64;
            (3.0 * t).sin() + 0.1 * ((i * 37) % 11) as f64
        })
        .collect()
}

fn matvec(a: &CsMat<f64>, x: &[f64]) -> Vec<f64> {
    let mut y = vec![0.0; a.rows()];
    spmv(a, x, &mut y);
    y
}

fn relative_residual(a: &CsMat<f64>, b: &[f64], x: &[f64]) -> f64 {
    let ax = matvec(a, x);
    let r: Vec<f64> = b.iter().zip(&ax).map(|(b, ax)| b - ax).collect();
    norm2(&r) / norm2(b)
}

fn relative_difference(x: &[f64], y: &[f64]) -> f64 {
    let d: Vec<f64> = x.iter().zip(y).map(|(x, y)| x - y).collect();
    norm2(&d) / norm2(y)
}

fn params(method: Method, preconditioner: Preconditioner, rel_tol: f64) -> SolverParams {
    SolverParams { method, preconditioner, rel_tol, abs_tol: 0.0, max_iter: 5000 }
}

fn solve(a: &CsMat<f64>, b: &[f64], p: SolverParams) -> Result<(Vec<f64>, SolveInfo), SolveError> {
    let mut x = vec![0.0; b.len()];
    let info = LinearSolver::new(p).solve(a, b, &mut x)?;
    Ok((x, info))
}

fn direct(a: &CsMat<f64>, b: &[f64]) -> (Vec<f64>, SolveInfo) {
    match solve(a, b, params(Method::Direct, Preconditioner::None, 1e-13)) {
        Ok(done) => done,
        Err(e) => panic!("direct solve failed: {e}"),
    }
}

/// κ₂(A) = σ_max / σ_min from 60 steps each of power iteration on AᵀA and inverse power
/// iteration with the direct solver (A⁻¹ then A⁻ᵀ).
fn condition_estimate(a: &CsMat<f64>) -> f64 {
    let n = a.rows();
    let at: CsMat<f64> = a.transpose_view().to_csr();
    let start: Vec<f64> = (0..n).map(|i| 1.0 + ((i * 13) % 7) as f64 / 7.0).collect();
    let normalise = |v: &mut Vec<f64>| {
        let s = norm2(v);
        v.iter_mut().for_each(|x| *x /= s);
    };
    let mut v = start.clone();
    normalise(&mut v);
    let mut sigma_max_sq = 0.0;
    for _ in 0..60 {
        let w = matvec(&at, &matvec(a, &v));
        sigma_max_sq = dot(&v, &w);
        v = w;
        normalise(&mut v);
    }
    // Inverse iteration drives v towards the smallest singular vector, where a backward-stable
    // solve can only reach a relative residual of about ε κ: ask for no more than that.
    let loose = params(Method::Direct, Preconditioner::None, 1e-10);
    let mut forward = LinearSolver::new(loose);
    let mut backward = LinearSolver::new(loose);
    let mut v = start;
    normalise(&mut v);
    let mut inv_sigma_min_sq = 0.0;
    for _ in 0..60 {
        let mut y = vec![0.0; n];
        let mut w = vec![0.0; n];
        if let Err(e) = forward.solve(&at, &v, &mut y) {
            panic!("condition estimate, Aᵀ solve: {e}");
        }
        if let Err(e) = backward.solve(a, &y, &mut w) {
            panic!("condition estimate, A solve: {e}");
        }
        inv_sigma_min_sq = dot(&v, &w);
        v = w;
        normalise(&mut v);
    }
    (sigma_max_sq * inv_sigma_min_sq).sqrt()
}

struct Case {
    name: &'static str,
    a: CsMat<f64>,
    symmetric: bool,
}

fn cases() -> Vec<Case> {
    vec![
        Case { name: "poisson 50²", a: poisson(50), symmetric: true },
        Case { name: "poisson 100²", a: poisson(100), symmetric: true },
        Case { name: "implicit diffusion 100², c = 2", a: implicit_diffusion(100, 2.0), symmetric: true },
        Case { name: "convection–diffusion 50²", a: convection_diffusion(50), symmetric: false },
        Case { name: "poisson 50² with identity rows", a: poisson_with_identity_rows(50), symmetric: false },
    ]
}

const PRECONDITIONERS: [Preconditioner; 5] = [
    Preconditioner::None,
    Preconditioner::Jacobi,
    Preconditioner::Ilu0,
    Preconditioner::Amg,
    Preconditioner::Auto,
];

// ---------------------------------------------------------------------------------------------
// Accuracy

#[test]
fn direct_solve_recovers_a_manufactured_solution() {
    for case in cases() {
        let n = case.a.rows();
        let x_true = manufactured(n);
        let b = matvec(&case.a, &x_true);
        let (x, info) = direct(&case.a, &b);
        assert!(info.converged && info.iterations >= 1, "{}: {info:?}", case.name);
        assert!(info.residual <= 1e-13, "{}: {info:?}", case.name);
        let kappa = condition_estimate(&case.a);
        let bound = 2.0 * kappa * info.residual + 1e-15;
        let error = relative_difference(&x, &x_true);
        assert!(error <= bound, "{}: error {error:e} > {bound:e}", case.name);
    }
}

#[test]
fn iterative_methods_match_the_direct_solve() {
    let rel_tol = 1e-10;
    for case in cases() {
        let n = case.a.rows();
        let b = matvec(&case.a, &manufactured(n));
        let (x_direct, direct_info) = direct(&case.a, &b);
        let kappa = condition_estimate(&case.a);
        let methods: &[Method] =
            if case.symmetric { &[Method::ConjugateGradient, Method::BiCgStab] } else { &[Method::BiCgStab] };
        for &method in methods {
            for preconditioner in PRECONDITIONERS {
                let label = format!("{} / {method:?} / {preconditioner:?}", case.name);
                let (x, info) = match solve(&case.a, &b, params(method, preconditioner, rel_tol)) {
                    Ok(done) => done,
                    Err(e) => panic!("{label}: {e}"),
                };
                assert!(info.converged && info.residual <= rel_tol, "{label}: {info:?}");
                assert_eq!(info.method, method);
                // The reported residual is the true one, recomputed from x.
                let recomputed = relative_residual(&case.a, &b, &x);
                assert!(
                    (recomputed - info.residual).abs() <= 1e-3 * info.residual + 1e-15,
                    "{label}: reported {} but x has {recomputed}",
                    info.residual
                );
                let bound = 2.0 * kappa * (info.residual + direct_info.residual);
                let difference = relative_difference(&x, &x_direct);
                assert!(
                    difference <= bound,
                    "{label}: differs from direct by {difference:e} > {bound:e} (κ ≈ {kappa:.0})"
                );
            }
        }
    }
}

#[test]
fn identity_rows_pin_their_values_exactly() {
    let a = poisson_with_identity_rows(30);
    let n = a.rows();
    let b: Vec<f64> = (0..n).map(|i| if i % 7 == 3 { 2.5 } else { 0.1 }).collect();
    let (x, _) = match solve(&a, &b, params(Method::BiCgStab, Preconditioner::Ilu0, 1e-12)) {
        Ok(done) => done,
        Err(e) => panic!("{e}"),
    };
    for i in (3..n).step_by(7) {
        assert!((x[i] - 2.5).abs() <= 1e-9, "row {i}: {}", x[i]);
    }
}

// ---------------------------------------------------------------------------------------------
// Failure modes

#[test]
fn cg_on_a_non_symmetric_matrix_fails_sensibly() {
    // CG does not check symmetry. What it promises is never to claim a success it did not
    // have: on this strongly non-symmetric matrix it must end in NotConverged or Breakdown,
    // and the info must describe the iterate it leaves in x.
    let a = convection_diffusion(50);
    let b = matvec(&a, &manufactured(a.rows()));
    for preconditioner in PRECONDITIONERS {
        let mut x = vec![0.0; b.len()];
        let mut solver = LinearSolver::new(SolverParams {
            max_iter: 2000,
            ..params(Method::ConjugateGradient, preconditioner, 1e-10)
        });
        let result = solver.solve(&a, &b, &mut x);
        let info = match &result {
            Err(SolveError::NotConverged(info)) | Err(SolveError::Breakdown { info, .. }) => *info,
            other => panic!("{preconditioner:?}: expected a failure, got {other:?}"),
        };
        assert!(!info.converged && info.residual > 1e-10, "{preconditioner:?}: {info:?}");
        let recomputed = relative_residual(&a, &b, &x);
        assert!(
            (recomputed - info.residual).abs() <= 1e-9 * recomputed,
            "{preconditioner:?}: info says {} but x has {recomputed}",
            info.residual
        );
        // The same system is fine for BiCGSTAB.
        assert!(solve(&a, &b, params(Method::BiCgStab, preconditioner, 1e-10)).is_ok());
    }
}

#[test]
fn tiny_max_iter_reports_not_converged_with_its_info() {
    let a = poisson(50);
    let b = matvec(&a, &manufactured(a.rows()));
    for method in [Method::ConjugateGradient, Method::BiCgStab] {
        let mut x = vec![0.0; b.len()];
        let mut solver =
            LinearSolver::new(SolverParams { max_iter: 3, ..params(method, Preconditioner::Jacobi, 1e-8) });
        let err = match solver.solve(&a, &b, &mut x) {
            Err(e) => e,
            Ok(info) => panic!("{method:?} converged in {} iterations?", info.iterations),
        };
        let SolveError::NotConverged(info) = err else {
            panic!("{method:?}: expected NotConverged, got {err:?}");
        };
        assert_eq!(info.method, method);
        assert_eq!(info.iterations, 3);
        assert!(!info.converged);
        assert_eq!(info.tolerance, 1e-8);
        // Three steps made progress but are nowhere near the tolerance.
        assert!(info.residual < 1.0 && info.residual > 1e-4, "{info:?}");
        let recomputed = relative_residual(&a, &b, &x);
        assert!((recomputed - info.residual).abs() <= 1e-12, "{info:?} vs {recomputed}");
        let message = err.to_string();
        assert!(message.contains("3 iterations"), "{message}");
        assert!(message.contains("1.000e-8"), "{message}");
        assert!(message.contains("max_iter"), "{message}");
        assert_eq!(err.info(), Some(&info));
    }
}

#[test]
fn dimension_mismatch_is_reported() {
    let a = poisson(10);
    let n = a.rows();
    let mut solver = LinearSolver::new(SolverParams::default());
    let mut x = vec![0.0; n];
    let short_b = vec![1.0; n - 1];
    assert!(matches!(
        solver.solve(&a, &short_b, &mut x),
        Err(SolveError::DimensionMismatch { rows: 100, cols: 100, rhs: 99 })
    ));
    let b = vec![1.0; n];
    let mut long_x = vec![0.0; n + 2];
    assert!(matches!(
        solver.solve(&a, &b, &mut long_x),
        Err(SolveError::DimensionMismatch { rows: 100, cols: 100, rhs: 102 })
    ));
    let rectangular = CsMat::new((2, 3), vec![0, 1, 2], vec![0, 1], vec![1.0, 1.0]);
    let err = solver.solve(&rectangular, &[1.0, 1.0], &mut [0.0, 0.0]);
    assert!(matches!(err, Err(SolveError::DimensionMismatch { rows: 2, cols: 3, rhs: 2 })), "{err:?}");
    assert!(err.is_err_and(|e| e.to_string().contains("2×3") && e.info().is_none()));
}

#[test]
fn non_finite_input_is_reported() {
    let a = poisson(20);
    let n = a.rows();
    let good_b = vec![1.0; n];
    for method in [Method::ConjugateGradient, Method::BiCgStab, Method::Direct] {
        let mut solver = LinearSolver::new(params(method, Preconditioner::Ilu0, 1e-8));

        let mut bad_b = good_b.clone();
        bad_b[17] = f64::NAN;
        let mut x = vec![0.0; n];
        let result = solver.solve(&a, &bad_b, &mut x);
        assert!(matches!(result, Err(SolveError::NonFinite { .. })), "{method:?} {result:?}");

        let mut x = vec![0.0; n];
        x[5] = f64::INFINITY;
        let result = solver.solve(&a, &good_b, &mut x);
        assert!(matches!(result, Err(SolveError::NonFinite { .. })), "{method:?} {result:?}");

        let mut bad_a = a.clone();
        bad_a.data_mut()[40] = f64::NAN;
        let mut x = vec![0.0; n];
        let result = solver.solve(&bad_a, &good_b, &mut x);
        assert!(matches!(result, Err(SolveError::NonFinite { .. })), "{method:?} {result:?}");
    }
}

#[test]
fn singular_matrices_are_reported() {
    // A pressure matrix whose row 4 is empty but for a zero diagonal (an isolated particle).
    let a = poisson(10);
    let singular = csr(100, |i, row| {
        if i == 4 {
            row.push((4, 0.0));
        } else if let Some(r) = a.outer_view(i) {
            row.extend(r.iter().filter(|&(j, _)| j != 4).map(|(j, &v)| (j, v)));
        }
    });
    let b = vec![1.0; 100];
    for (method, preconditioner) in [
        (Method::Direct, Preconditioner::None),
        (Method::ConjugateGradient, Preconditioner::Jacobi),
        (Method::BiCgStab, Preconditioner::Ilu0),
        (Method::ConjugateGradient, Preconditioner::Amg),
    ] {
        let result = solve(&singular, &b, params(method, preconditioner, 1e-8));
        let Err(SolveError::SingularMatrix { info }) = result else {
            panic!("{method:?}/{preconditioner:?}: expected SingularMatrix, got {result:?}");
        };
        assert_eq!(info.method, method);
        assert!(!info.converged);
    }
    // A missing diagonal entry is a zero pivot for the preconditioners.
    let no_diagonal = CsMat::new((2, 2), vec![0, 1, 3], vec![1, 0, 1], vec![1.0, 1.0, 1.0]);
    let result = solve(&no_diagonal, &[1.0, 2.0], params(Method::BiCgStab, Preconditioner::Ilu0, 1e-8));
    assert!(matches!(result, Err(SolveError::SingularMatrix { .. })), "{result:?}");
    // ... but not for the direct solver, which pivots.
    let result = solve(&no_diagonal, &[1.0, 2.0], params(Method::Direct, Preconditioner::None, 1e-12));
    let Ok((x, _)) = result else {
        panic!("{result:?}");
    };
    assert!((x[0] - 1.0).abs() < 1e-14 && (x[1] - 1.0).abs() < 1e-14, "{x:?}");
}

// ---------------------------------------------------------------------------------------------
// Iteration counts

#[test]
fn zero_rhs_returns_zero_immediately() {
    let a = poisson(20);
    for method in [Method::ConjugateGradient, Method::BiCgStab, Method::Direct] {
        let mut x = vec![3.0; a.rows()];
        let b = vec![0.0; a.rows()];
        let info = match LinearSolver::new(params(method, Preconditioner::Ilu0, 1e-8)).solve(&a, &b, &mut x) {
            Ok(info) => info,
            Err(e) => panic!("{method:?}: {e}"),
        };
        assert_eq!((info.iterations, info.residual, info.converged), (0, 0.0, true));
        assert!(x.iter().all(|&v| v == 0.0));
    }
}

#[test]
fn warm_start_reduces_iterations() {
    // Two consecutive implicit-viscosity steps: the right-hand side changes by ~1 %, and the
    // previous solution is the natural initial guess. Poisson likewise.
    for (name, a) in [("implicit diffusion", implicit_diffusion(100, 2.0)), ("poisson", poisson(100))] {
        let n = a.rows();
        let b1 = matvec(&a, &manufactured(n));
        let b2: Vec<f64> =
            b1.iter().enumerate().map(|(i, b)| b * (1.0 + 0.01 * (i as f64 * 0.01).sin())).collect();
        for (method, preconditioner) in [
            (Method::ConjugateGradient, Preconditioner::Jacobi),
            (Method::ConjugateGradient, Preconditioner::Ilu0),
            (Method::BiCgStab, Preconditioner::Jacobi),
            (Method::BiCgStab, Preconditioner::Ilu0),
        ] {
            let mut solver = LinearSolver::new(params(method, preconditioner, 1e-10));
            let mut x = vec![0.0; n];
            let first = solver.solve(&a, &b1, &mut x);
            assert!(first.is_ok(), "{first:?}");
            let mut cold = vec![0.0; n];
            let cold_info = solver.solve(&a, &b2, &mut cold);
            let warm_info = solver.solve(&a, &b2, &mut x);
            let (Ok(cold_info), Ok(warm_info)) = (cold_info, warm_info) else {
                panic!("{name} {method:?} {preconditioner:?}: a solve failed");
            };
            // The initial residual is ~1 % of the cold one, which saves the iterations that
            // would have reduced the residual by 100×: at least 10 % of them here.
            assert!(
                10 * warm_info.iterations <= 9 * cold_info.iterations,
                "{name} {method:?}/{preconditioner:?}: warm {} vs cold {}",
                warm_info.iterations,
                cold_info.iterations
            );
            // An initial guess that already meets the tolerance costs nothing.
            let again = solver.solve(&a, &b2, &mut x);
            assert!(again.is_ok_and(|info| info.iterations == 0 && info.converged));
        }
    }
}

#[test]
fn auto_takes_jacobi_for_a_dominant_matrix_and_amg_otherwise() {
    // I − cL with the five-point L: r = 4c/(1 + 4c), so the Gershgorin bound on κ(D⁻¹A) is
    // 1 + 8c: 17 for c = 2 (Jacobi), 161 for c = 20 and ∞ for the Poisson matrix (AMG).
    use tripsph_sparse::AUTO_JACOBI_KAPPA;
    const { assert!(1.0 + 8.0 * 2.0 <= AUTO_JACOBI_KAPPA && 1.0 + 8.0 * 20.0 > AUTO_JACOBI_KAPPA) };
    let expected = [
        (implicit_diffusion(60, 2.0), Preconditioner::Jacobi),
        (implicit_diffusion(60, 20.0), Preconditioner::Amg),
        (poisson(60), Preconditioner::Amg),
    ];
    for (a, chosen) in expected {
        let b = matvec(&a, &manufactured(a.rows()));
        let run = |preconditioner| {
            let mut solver = LinearSolver::new(params(Method::ConjugateGradient, preconditioner, 1e-10));
            let mut x = vec![0.0; b.len()];
            let first = solver.solve(&a, &b, &mut x).expect("converges");
            // The second right-hand side reuses what the first setup chose.
            let b2: Vec<f64> = b.iter().map(|v| 2.0 * v + 1.0).collect();
            let mut x2 = vec![0.0; b.len()];
            let second = solver.resolve(&a, &b2, &mut x2).expect("converges");
            (x, x2, first.iterations, second.iterations)
        };
        assert_eq!(run(Preconditioner::Auto), run(chosen), "Auto should have taken {chosen:?}");
    }
}

#[test]
fn a_pair_of_systems_solves_as_the_two_would_one_after_the_other() {
    // The lockstep pair must reproduce solve + resolve bit for bit, also when the two systems
    // converge after different numbers of iterations, when one right-hand side is zero, and
    // through the sequential path of the other methods.
    let a = implicit_diffusion(60, 5.0);
    let n = a.rows();
    let b0 = matvec(&a, &manufactured(n));
    let b1: Vec<f64> = manufactured(n).iter().rev().map(|v| 1e3 * v).collect();
    let zero = vec![0.0; n];
    for preconditioner in [Preconditioner::Jacobi, Preconditioner::Amg, Preconditioner::Auto] {
        for method in [Method::ConjugateGradient, Method::BiCgStab] {
            for (b0, b1) in [(&b0, &b1), (&zero, &b1), (&b1, &zero)] {
                let p = params(method, preconditioner, 1e-10);
                let start0: Vec<f64> = (0..n).map(|i| (i % 5) as f64).collect();
                let start1 = vec![0.5; n];
                let (mut x0, mut x1) = (start0.clone(), start1.clone());
                let mut one_by_one = LinearSolver::new(p);
                let i0 = one_by_one.solve(&a, b0, &mut x0).expect("converges");
                let i1 = one_by_one.resolve(&a, b1, &mut x1).expect("converges");
                let (mut y0, mut y1) = (start0, start1);
                let mut paired = LinearSolver::new(p);
                let [j0, j1] = paired.solve_pair(&a, [b0, b1], [&mut y0, &mut y1]).expect("converges");
                let label = format!("{method:?} / {preconditioner:?}");
                assert_eq!((i0, i1), (j0, j1), "{label}");
                assert!(x0 == y0 && x1 == y1, "{label}: the iterates differ");
                // Again for the same matrix, reusing the preconditioner.
                let [k0, k1] = paired.resolve_pair(&a, [b1, b0], [&mut y0, &mut y1]).expect("converges");
                let k0_alone = one_by_one.resolve(&a, b1, &mut x0).expect("converges");
                let k1_alone = one_by_one.resolve(&a, b0, &mut x1).expect("converges");
                assert_eq!((k0, k1), (k0_alone, k1_alone), "{label}: resolve_pair");
                assert!(x0 == y0 && x1 == y1, "{label}: the iterates of resolve_pair differ");
            }
        }
    }
    // Different iteration counts, so the lockstep really ran one system alone for a while.
    let mut x = [vec![0.0; n], vec![0.0; n]];
    let [x0, x1] = &mut x;
    let [i0, i1] = LinearSolver::new(params(Method::ConjugateGradient, Preconditioner::Jacobi, 1e-10))
        .solve_pair(&a, [&b0, &b1], [x0, x1])
        .expect("converges");
    assert_ne!(i0.iterations, i1.iterations, "the test should exercise a system iterating alone");
}

#[test]
fn ilu0_needs_fewer_iterations_than_jacobi_on_poisson() {
    let a = poisson(100);
    let b = matvec(&a, &manufactured(a.rows()));
    for method in [Method::ConjugateGradient, Method::BiCgStab] {
        let count = |pc| match solve(&a, &b, params(method, pc, 1e-8)) {
            Ok((_, info)) => info.iterations,
            Err(e) => panic!("{method:?}/{pc:?}: {e}"),
        };
        let (none, jacobi, ilu) =
            (count(Preconditioner::None), count(Preconditioner::Jacobi), count(Preconditioner::Ilu0));
        // On the model problem ILU(0) needs about a third of Jacobi's iterations (Jacobi is no
        // better than nothing here, the diagonal being constant).
        assert!(jacobi <= none, "{method:?}: Jacobi {jacobi} vs none {none}");
        assert!(2 * ilu < jacobi, "{method:?}: ILU(0) {ilu} vs Jacobi {jacobi}");
    }
}

#[test]
fn amg_iterations_barely_grow_with_the_resolution() {
    // Unpreconditioned, Jacobi- or ILU(0)-preconditioned CG needs O(1/h) iterations on the
    // Poisson matrix (4× more from 32² to 128²); a multigrid cycle removes the smooth error on
    // coarse levels, so its count should stay nearly flat.
    let count = |nx: usize, pc| {
        let a = poisson(nx);
        let b = matvec(&a, &manufactured(a.rows()));
        match solve(&a, &b, params(Method::ConjugateGradient, pc, 1e-8)) {
            Ok((_, info)) => info.iterations,
            Err(e) => panic!("{nx}²/{pc:?}: {e}"),
        }
    };
    let amg: Vec<usize> = [32, 64, 128].iter().map(|&nx| count(nx, Preconditioner::Amg)).collect();
    let ilu: Vec<usize> = [32, 128].iter().map(|&nx| count(nx, Preconditioner::Ilu0)).collect();
    // Measured: AMG 12, 14, 15; ILU(0) 32, 98. The bound 1.5× leaves room for the two or three
    // extra iterations per doubling that aggregation multigrid typically shows.
    eprintln!("CG iterations, 32², 64², 128²: AMG {amg:?}; ILU(0) 32², 128²: {ilu:?}");
    assert!(amg[2] as f64 <= 1.5 * amg[0] as f64, "AMG: {amg:?}");
    assert!(2 * amg[2] < ilu[1], "AMG {amg:?} vs ILU(0) {ilu:?}");
}

// ---------------------------------------------------------------------------------------------
// Determinism and reuse

#[test]
fn results_are_bit_identical_for_1_2_and_4_threads() {
    let a = convection_diffusion(120); // 14 400 unknowns: several reduction chunks
    let spd = poisson(120);
    let b = manufactured(a.rows());
    let run = |threads: usize| {
        let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads).build() {
            Ok(pool) => pool,
            Err(e) => panic!("thread pool: {e}"),
        };
        pool.install(|| {
            let mut out: Vec<Vec<u64>> = Vec::new();
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<u64>>();
            out.push(vec![dot(&b, &b).to_bits(), norm2(&b).to_bits()]);
            out.push(bits(&matvec(&a, &b)));
            for (matrix, method, preconditioner) in [
                (&spd, Method::ConjugateGradient, Preconditioner::Jacobi),
                (&spd, Method::ConjugateGradient, Preconditioner::Ilu0),
                (&spd, Method::ConjugateGradient, Preconditioner::Amg),
                (&a, Method::BiCgStab, Preconditioner::Amg),
                (&a, Method::BiCgStab, Preconditioner::None),
                (&a, Method::BiCgStab, Preconditioner::Jacobi),
                (&a, Method::BiCgStab, Preconditioner::Ilu0),
                (&a, Method::Direct, Preconditioner::None),
            ] {
                match solve(matrix, &b, params(method, preconditioner, 1e-10)) {
                    Ok((x, info)) => {
                        out.push(bits(&x));
                        out.push(vec![info.iterations as u64, info.residual.to_bits()]);
                    }
                    Err(e) => panic!("{method:?}/{preconditioner:?}: {e}"),
                }
            }
            out
        })
    };
    let one = run(1);
    assert!(run(2) == one, "2 threads differ from 1");
    assert!(run(4) == one, "4 threads differ from 1");
}

#[test]
fn one_solver_serves_systems_of_changing_size_and_pattern() {
    for method in [Method::ConjugateGradient, Method::BiCgStab, Method::Direct] {
        let mut solver = LinearSolver::new(params(method, Preconditioner::Ilu0, 1e-10));
        // Same pattern with new values (exercises the direct solver's symbolic reuse), then
        // other sizes and patterns.
        let systems = [
            implicit_diffusion(30, 0.5),
            implicit_diffusion(30, 4.0),
            poisson(12),
            poisson(40),
            implicit_diffusion(30, 0.5),
        ];
        for a in &systems {
            let x_true = manufactured(a.rows());
            let b = matvec(a, &x_true);
            let mut x = vec![0.0; a.rows()];
            let info = solver.solve(a, &b, &mut x);
            assert!(info.is_ok(), "{method:?}: {info:?}");
            assert!(relative_difference(&x, &x_true) < 1e-6, "{method:?}");
        }
    }
}

#[test]
fn csc_input_gives_the_csr_answer() {
    let a = convection_diffusion(20);
    let csc = a.to_csc();
    let b = manufactured(a.rows());
    for method in [Method::BiCgStab, Method::Direct] {
        let p = params(method, Preconditioner::Ilu0, 1e-10);
        let (Ok((x_csr, _)), Ok((x_csc, _))) = (solve(&a, &b, p), solve(&csc, &b, p)) else {
            panic!("{method:?}: a solve failed");
        };
        assert_eq!(x_csr, x_csc, "{method:?}");
    }
    assert_eq!(matvec(&a, &b), matvec(&csc, &b));
}

#[test]
fn spmv_matches_a_sequential_product() {
    let a = poisson_with_identity_rows(70);
    let x = manufactured(a.rows());
    let y = matvec(&a, &x);
    for (i, row) in a.outer_iterator().enumerate() {
        // Rows are summed in four fixed lanes rather than left to right, so the two agree to
        // rounding: |Δ| ≤ k ε Σ|a_ij x_j| for a row of k entries (Higham 2002, §3.1).
        let expected: f64 = row.iter().map(|(j, &v)| v * x[j]).sum();
        let magnitude: f64 = row.iter().map(|(j, &v)| (v * x[j]).abs()).sum();
        let bound = row.nnz() as f64 * f64::EPSILON * magnitude;
        assert!((y[i] - expected).abs() <= bound, "row {i}: {} vs {expected}", y[i]);
    }
}

// ---------------------------------------------------------------------------------------------
// Parameters

#[test]
fn params_default_to_bicgstab_with_ilu0() {
    let p = SolverParams::default();
    assert_eq!(
        (p.method, p.preconditioner, p.rel_tol, p.abs_tol, p.max_iter),
        (Method::BiCgStab, Preconditioner::Ilu0, 1e-8, 1e-14, 1000)
    );
}

/// With the `serde` feature (the workspace's test run enables it through the projection crate).
#[cfg(feature = "serde")]
#[test]
fn params_round_trip_through_serde() {
    let p = SolverParams::default();
    let json = serde_json::to_string(&p).unwrap_or_default();
    assert_eq!(
        json,
        r#"{"method":"bi_cg_stab","preconditioner":"ilu0","rel_tol":1e-8,"abs_tol":1e-14,"max_iter":1000}"#
    );
    let back: Result<SolverParams, _> = serde_json::from_str(&json);
    assert_eq!(back.ok(), Some(p));
    // A scene may give only what it changes.
    let partial: Result<SolverParams, _> =
        serde_json::from_str(r#"{"method":"conjugate_gradient","preconditioner":"jacobi"}"#);
    assert_eq!(
        partial.ok(),
        Some(SolverParams { method: Method::ConjugateGradient, preconditioner: Preconditioner::Jacobi, ..p })
    );
    let alias: Result<Method, _> = serde_json::from_str(r#""bicgstab""#);
    assert_eq!(alias.ok(), Some(Method::BiCgStab));
}

#[test]
fn abs_tol_stops_a_solve_whose_rhs_is_nearly_zero() {
    let a = poisson(30);
    let b: Vec<f64> = manufactured(a.rows()).iter().map(|v| v * 1e-20).collect();
    let mut x = vec![0.0; a.rows()];
    let mut solver = LinearSolver::new(SolverParams {
        abs_tol: 1e-14,
        ..params(Method::BiCgStab, Preconditioner::Ilu0, 1e-8)
    });
    // ‖b‖ ≈ 1e-18 is already below abs_tol with x = 0.
    let info = solver.solve(&a, &b, &mut x);
    assert!(info.is_ok_and(|i| i.iterations == 0 && i.converged && i.tolerance > 1.0));
}

#[test]
fn resolve_reuses_the_preconditioner_and_matches_solve_bit_for_bit() {
    let a = implicit_diffusion(20, 2.0);
    let b1 = matvec(&a, &manufactured(400));
    let b2: Vec<f64> = b1.iter().map(|v| 0.5 - v).collect();
    for pre in [Preconditioner::Jacobi, Preconditioner::Ilu0] {
        let p = params(Method::ConjugateGradient, pre, 1e-10);
        let mut fresh = LinearSolver::new(p);
        let mut x_fresh = vec![0.0; 400];
        fresh.solve(&a, &b2, &mut x_fresh).unwrap();

        let mut reused = LinearSolver::new(p);
        let mut x1 = vec![0.0; 400];
        reused.solve(&a, &b1, &mut x1).unwrap();
        let mut x2 = vec![0.0; 400];
        reused.resolve(&a, &b2, &mut x2).unwrap();
        assert_eq!(x2, x_fresh, "{pre:?}");

        // A zero right-hand side returns before building anything: the next resolve must
        // build the preconditioner itself rather than use a stale one.
        let mut after_zero = LinearSolver::new(p);
        let other = implicit_diffusion(20, 0.1);
        let mut scratch = vec![0.0; 400];
        after_zero.solve(&other, &b1, &mut scratch).unwrap();
        after_zero.solve(&a, &vec![0.0; 400], &mut scratch).unwrap();
        let mut x3 = vec![0.0; 400];
        after_zero.resolve(&a, &b2, &mut x3).unwrap();
        assert_eq!(x3, x_fresh, "{pre:?} after a zero right-hand side");
    }
}
