//! Sparse linear solvers for square CSR matrices ([`sprs::CsMat`]), written for the systems a
//! particle method solves every time step: pressure Poisson equations (diagonally dominant,
//! M-matrix-like, sometimes non-symmetric, sometimes with identity rows for Dirichlet unknowns)
//! and implicit diffusion (I − Δt ν L, strongly diagonally dominant). Nothing in it knows about
//! particles; any code with such a system can use it alone.
//!
//! The shape follows faer: [`SolverParams`] say what to do, [`SolveInfo`] reports what was
//! done (iterations, final residual), and every [`SolveError`] carries that report. A
//! [`LinearSolver`] owns its scratch vectors, preconditioner and factor storage, so a
//! time-stepping code keeps one per system and solves every step without reallocating (see
//! [`LinearSolver`] for what that covers).
//!
//! Methods:
//! - [`Method::ConjugateGradient`] for symmetric positive definite matrices, with a symmetric
//!   preconditioner (Jacobi; ILU(0) of a symmetric matrix is L D Lᵀ, incomplete-Cholesky-like).
//! - [`Method::BiCgStab`], right-preconditioned, for anything else.
//! - [`Method::Direct`], faer's sparse LU; the reference the iterative methods are tested
//!   against, and the robust choice for small or awkward systems.
//!
//! Convergence is always judged on the unpreconditioned residual: a solve succeeds when
//! ‖b − A x‖₂ ≤ max(rel_tol ‖b‖₂, abs_tol), and the residual in [`SolveInfo`] is the true
//! relative residual ‖b − A x‖₂ / ‖b‖₂ recomputed from the returned x.
//!
//! Every vector operation and the SpMV run on rayon, and every reduction sums fixed chunks in
//! a fixed order ([`dot`]), so results are bit-identical for any number of threads. ILU(0)
//! triangular solves are sequential.
//!
//! ```
//! use tripsph_sparse::{CsMat, LinearSolver, SolverParams};
//!
//! // 1-D Poisson matrix tridiag(−1, 2, −1) of size 3.
//! let a = CsMat::new(
//!     (3, 3),
//!     vec![0, 2, 5, 7],
//!     vec![0, 1, 0, 1, 2, 1, 2],
//!     vec![2.0, -1.0, -1.0, 2.0, -1.0, -1.0, 2.0],
//! );
//! let b = [1.0, 0.0, 1.0];
//! let mut x = [0.0_f64; 3]; // initial guess; a previous step's solution is a better one
//! let mut solver = LinearSolver::new(SolverParams::default());
//! let info = solver.solve(&a, &b, &mut x)?;
//! assert!(info.converged && info.residual <= 1e-8);
//! assert!(x.iter().all(|xi| (xi - 1.0).abs() < 1e-8));
//! # Ok::<(), tripsph_sparse::SolveError>(())
//! ```

mod amg;
mod direct;
pub mod gallery;
mod krylov;
mod parallel;
mod precond;

use std::fmt;

pub use parallel::{dot, norm2, spmv};
pub use sprs::CsMat;

/// Makes room for `len` elements in `v`. Growth reserves a quarter more than asked, so buffers
/// whose size drifts a little between solves (the coarse levels of a multigrid hierarchy) stop
/// reallocating after the first few.
fn reserve_headroom<T>(v: &mut Vec<T>, len: usize) {
    if v.capacity() < len {
        v.reserve_exact(len + len / 4 - v.len());
    }
}

/// Which algorithm solves the system.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum Method {
    /// Preconditioned conjugate gradients: symmetric positive definite matrices only.
    ConjugateGradient,
    /// Right-preconditioned BiCGSTAB: general square matrices.
    #[cfg_attr(feature = "serde", serde(alias = "bicgstab"))]
    BiCgStab,
    /// Sparse LU (faer) with iterative refinement: any non-singular matrix; ignores the
    /// preconditioner and `max_iter`.
    Direct,
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Method::ConjugateGradient => "conjugate gradient",
            Method::BiCgStab => "BiCGSTAB",
            Method::Direct => "direct sparse LU",
        })
    }
}

/// Which preconditioner M ≈ A the Krylov methods apply (ignored by [`Method::Direct`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum Preconditioner {
    /// M = I.
    None,
    /// M = diag(A): cheap, parallel, symmetric.
    Jacobi,
    /// Incomplete LU with zero fill on A's own pattern (Saad 2003, Alg. 10.4): far fewer
    /// iterations than Jacobi on Poisson matrices, but its triangular solves are sequential.
    Ilu0,
    /// Aggregation-based algebraic multigrid, one W-cycle per application (Notay 2010): an
    /// iteration count nearly independent of the resolution, parallel cycle, O(nnz) setup.
    /// Symmetric for a symmetric matrix, so valid with CG.
    Amg,
    /// Jacobi for a strongly diagonally dominant matrix, AMG otherwise, decided from each
    /// matrix as it is set up (see [`AUTO_JACOBI_KAPPA`]). Meant for the implicit viscous
    /// matrix m/Δt + K_ν, whose dominance is the viscous diffusion number of the step: Jacobi's
    /// cheap parallel iterations win while it is small, multigrid's resolution-independent
    /// count once it is large. ILU(0) won in none of the measured cases (see the constant).
    Auto,
}

impl fmt::Display for Preconditioner {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Preconditioner::None => "no preconditioner",
            Preconditioner::Jacobi => "Jacobi",
            Preconditioner::Ilu0 => "ILU(0)",
            Preconditioner::Amg => "AMG",
            Preconditioner::Auto => "Jacobi or AMG by the matrix's dominance",
        })
    }
}

/// [`Preconditioner::Auto`] takes Jacobi when the Gershgorin bound on the condition number
/// of D⁻¹A, κ ≤ (1 + r)/(1 − r) with r = max_i Σ_{j≠i} |a_ij| / a_ii, is at most this, and
/// AMG otherwise.
///
/// Why this value: CG + Jacobi needs about ½√κ ln(2/tol) iterations, AMG a nearly constant
/// count at about five times the work each (setup included). Measured on the implicit viscous
/// solve of the lens (3 wall passes, x and y, tol 1e-10, 2 threads; time of the forces and
/// viscous part of one step, Jacobi / ILU(0) / AMG):
///
/// | case | κ bound | Jacobi | ILU(0) | AMG |
/// |---|---|---|---|---|
/// | 100², μ = 0.01 | 1.15 | 30 ms | 55 ms | 41 ms |
/// | 50², μ = 1 | 11.8 | 16 ms | 18 ms | 24 ms |
/// | 100², μ = 1 | 16.2 | 80 ms | 81 ms | 108 ms |
/// | 200², μ = 1 | 22.5 | 365 ms | 523 ms | 498 ms |
/// | 100², μ = 10 | 153 | 145 ms | 139 ms | 122 ms |
/// | 200², μ = 10 | 215 | 746 ms | 976 ms | 563 ms |
///
/// The crossover lies between 22.5 and 153; the iteration counts (Jacobi 5.3√κ a solve,
/// AMG 7 to 11) put it near 60.
pub const AUTO_JACOBI_KAPPA: f64 = 60.0;

/// What a [`LinearSolver`] is asked to do.
///
/// Missing fields take their [`Default`] values when deserialised, so a scene may name only
/// what it changes.
#[derive(Clone, Copy, Debug, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(default))]
pub struct SolverParams {
    /// The algorithm.
    pub method: Method,
    /// The preconditioner for the Krylov methods.
    pub preconditioner: Preconditioner,
    /// Relative tolerance: stop when ‖b − A x‖ ≤ rel_tol ‖b‖ (or the absolute test passes).
    pub rel_tol: f64,
    /// Absolute tolerance: stop when ‖b − A x‖ ≤ abs_tol, whatever ‖b‖ is; keeps a nearly
    /// zero right-hand side (a fluid at rest) from demanding digits rounding cannot give.
    pub abs_tol: f64,
    /// Iteration limit of the Krylov methods; a BiCGSTAB iteration costs two SpMVs.
    pub max_iter: usize,
}

impl Default for SolverParams {
    /// BiCGSTAB with ILU(0), rel_tol 1e-8, abs_tol 1e-14, max_iter 1000: safe for every
    /// matrix the projection step assembles.
    fn default() -> Self {
        Self {
            method: Method::BiCgStab,
            preconditioner: Preconditioner::Ilu0,
            rel_tol: 1e-8,
            abs_tol: 1e-14,
            max_iter: 1000,
        }
    }
}

/// What a solve did, returned on success and carried by every error but
/// [`SolveError::DimensionMismatch`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolveInfo {
    /// The method that ran.
    pub method: Method,
    /// Krylov iterations done (for [`Method::Direct`], triangular-solve passes: 1, or more
    /// with iterative refinement; 0 when the initial guess already met the tolerance).
    pub iterations: usize,
    /// Final true relative residual ‖b − A x‖₂ / ‖b‖₂ of the returned x (0 if b = 0).
    pub residual: f64,
    /// Whether `residual` meets the tolerance.
    pub converged: bool,
    /// The relative residual that had to be reached: max(rel_tol, abs_tol / ‖b‖₂).
    pub tolerance: f64,
}

/// Why a solve failed. `x` then holds the last iterate, whose true residual is in the info.
#[derive(Debug, thiserror::Error)]
pub enum SolveError {
    /// The iteration limit was reached first.
    #[error(
        "{} did not converge in {} iterations: relative residual {:.3e} is above the \
         tolerance {:.3e}; {}",
        .0.method, .0.iterations, .0.residual, .0.tolerance, not_converged_hint(.0.method)
    )]
    NotConverged(SolveInfo),
    /// A quantity the recurrence divides by vanished, or an assumption of the method (such as
    /// positive definiteness for CG) was proved false.
    #[error(
        "{} broke down after {} iterations ({reason}); relative residual {:.3e}; try \
         bi_cg_stab for non-symmetric or indefinite matrices, another preconditioner, or the \
         direct solver",
        .info.method, .info.iterations, .info.residual
    )]
    Breakdown {
        /// The report at the breakdown.
        info: SolveInfo,
        /// What vanished or was violated.
        reason: &'static str,
    },
    /// The direct factorisation, Jacobi or ILU(0) met a zero pivot (or a missing diagonal).
    #[error(
        "the matrix is singular or has a zero pivot ({}); check for empty rows, a missing \
         diagonal entry, or a pressure problem with only Neumann conditions and no reference \
         pressure",
        .info.method
    )]
    SingularMatrix {
        /// The report when the pivot was met.
        info: SolveInfo,
    },
    /// A NaN or infinity appeared in the matrix, the right-hand side, the initial guess or
    /// the iteration.
    #[error(
        "a NaN or infinite value appeared ({}, after {} iterations); check the matrix, the \
         right-hand side and the initial guess",
        .info.method, .info.iterations
    )]
    NonFinite {
        /// The report when the value appeared.
        info: SolveInfo,
    },
    /// The matrix is not square, or `b` or `x` does not have as many entries as it has rows.
    #[error(
        "dimension mismatch: the matrix is {rows}×{cols} but a vector has {rhs} entries; the \
         matrix must be square and b and x must each have one entry per row"
    )]
    DimensionMismatch {
        /// Matrix rows.
        rows: usize,
        /// Matrix columns.
        cols: usize,
        /// Length of the offending vector (b if it is wrong, else x).
        rhs: usize,
    },
}

/// What to try when `method` did not reach the tolerance.
fn not_converged_hint(method: Method) -> &'static str {
    match method {
        Method::Direct => "the matrix is too ill-conditioned for that tolerance: loosen rel_tol or abs_tol",
        Method::ConjugateGradient | Method::BiCgStab => {
            "raise max_iter, use the ilu0 preconditioner, use bi_cg_stab if the matrix is not \
             symmetric, or use the direct solver"
        }
    }
}

impl SolveError {
    /// The solve report, for every error that has one.
    pub fn info(&self) -> Option<&SolveInfo> {
        match self {
            SolveError::NotConverged(info)
            | SolveError::Breakdown { info, .. }
            | SolveError::SingularMatrix { info }
            | SolveError::NonFinite { info } => Some(info),
            SolveError::DimensionMismatch { .. } => None,
        }
    }
}

/// What a solve may keep of the preconditioner the previous one built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Reuse {
    /// Nothing: build it for this matrix.
    Rebuild,
    /// All of it: the matrix is the one of the previous solve.
    SameMatrix,
    /// What stays valid for a changed matrix of the same size.
    Earlier,
}

/// Reusable solver: owns its scratch vectors (and, for ILU(0)/direct, factor storage) so a
/// time-stepping code solves every step without reallocating.
///
/// Each call to [`solve`](Self::solve) rebuilds the preconditioner or factors from the matrix
/// it is given (the values change every step); the direct solver additionally keeps its
/// symbolic analysis while the sparsity pattern stays identical.
///
/// Once a first solve has sized the storage, every later solve of a matrix of the same size and
/// about the same number of nonzeros (a few per cent more or fewer) allocates nothing, whichever
/// of the solve methods is called: neither the iterations nor the rebuild of a Jacobi, ILU(0) or
/// multigrid preconditioner. The direct solver allocates when the sparsity pattern changes (a
/// new symbolic analysis). Called from outside a rayon pool, each parallel kernel is queued into
/// the global pool, and rayon's queue allocates now and then; run the solver inside
/// [`rayon::ThreadPool::install`] for no allocation at all.
#[derive(Default)]
pub struct LinearSolver {
    params: SolverParams,
    /// The preconditioner storage holds the one of the matrix of the last solve.
    preconditioner_ready: bool,
    /// Rows of the matrix that preconditioner was built for.
    preconditioner_rows: usize,
    krylov: krylov::Workspace,
    /// The second system's vectors in [`solve_pair`](Self::solve_pair); sized by every
    /// conjugate-gradient solve, so that a solver alternating single and paired solves does not
    /// allocate at its first pair.
    krylov_second: krylov::Workspace,
    preconditioner: precond::PreconditionerStorage,
    direct: direct::DirectSolver,
}

impl fmt::Debug for LinearSolver {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("LinearSolver").field("params", &self.params).finish_non_exhaustive()
    }
}

impl LinearSolver {
    /// A solver with these parameters and no storage yet (it grows on the first solve).
    pub fn new(params: SolverParams) -> Self {
        Self { params, ..Self::default() }
    }

    /// The parameters every solve uses.
    pub fn params(&self) -> &SolverParams {
        &self.params
    }

    /// The parameters, to change between solves (e.g. a looser tolerance for an inner
    /// iteration); the preconditioner does not depend on them, so [`resolve`](Self::resolve)
    /// still reuses it.
    pub fn params_mut(&mut self) -> &mut SolverParams {
        &mut self.params
    }

    /// Solves A x = b; `x` holds the initial guess on entry (warm start) and the solution on
    /// exit.
    ///
    /// `a` should be CSR with sorted rows; a CSC matrix is accepted but converted first, which
    /// allocates. If b = 0 the answer x = 0 is returned at once with 0 iterations. If the
    /// initial guess already meets the tolerance it is returned untouched with 0 iterations.
    /// On error, `x` holds the last iterate (see [`SolveError`]).
    pub fn solve(&mut self, a: &CsMat<f64>, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        self.solve_with(a, b, x, Reuse::Rebuild)
    }

    /// Like [`LinearSolver::solve`], but keeps the preconditioner built for an earlier matrix of
    /// the same size where that is still a valid one: Jacobi and multigrid are fixed symmetric
    /// positive definite operators whatever matrix they are applied with, so CG converges to
    /// the same tolerance, in a few more iterations when the matrix has changed (a time step's
    /// system drifting slowly with the particles). ILU(0) reads the matrix's pattern and the
    /// direct solver factors the matrix itself; those are rebuilt.
    pub fn solve_keeping(
        &mut self,
        a: &CsMat<f64>,
        b: &[f64],
        x: &mut [f64],
    ) -> Result<SolveInfo, SolveError> {
        self.solve_with(a, b, x, Reuse::Earlier)
    }

    /// Like [`LinearSolver::solve`] for a matrix equal to the one of the previous call (another
    /// right-hand side, e.g. the second velocity component of an implicit viscous step): the
    /// preconditioner built then is reused instead of rebuilt. The results are those of
    /// `solve`, bit for bit, when `a` is indeed the same.
    pub fn resolve(&mut self, a: &CsMat<f64>, b: &[f64], x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        self.solve_with(a, b, x, Reuse::SameMatrix)
    }

    /// Solves A x₀ = b₀ and A x₁ = b₁ for one matrix (the two velocity components of an
    /// implicit viscous step); each `x` holds its initial guess on entry.
    ///
    /// With conjugate gradients the two systems iterate in lockstep and share each pass over
    /// the matrix, which is most of an iteration's cost; the results are those of
    /// [`solve`](Self::solve) for the first and [`resolve`](Self::resolve) for the second, bit
    /// for bit. Other methods solve one after the other. The first error of either system is
    /// returned, and both `x` then hold their last iterates.
    pub fn solve_pair(
        &mut self,
        a: &CsMat<f64>,
        b: [&[f64]; 2],
        x: [&mut [f64]; 2],
    ) -> Result<[SolveInfo; 2], SolveError> {
        self.solve_pair_with(a, b, x, Reuse::Rebuild)
    }

    /// [`solve_pair`](Self::solve_pair) keeping an earlier matrix's preconditioner where it is
    /// still valid, as [`solve_keeping`](Self::solve_keeping) does.
    pub fn solve_pair_keeping(
        &mut self,
        a: &CsMat<f64>,
        b: [&[f64]; 2],
        x: [&mut [f64]; 2],
    ) -> Result<[SolveInfo; 2], SolveError> {
        self.solve_pair_with(a, b, x, Reuse::Earlier)
    }

    /// [`solve_pair`](Self::solve_pair) for the matrix of the previous call, reusing its
    /// preconditioner as [`resolve`](Self::resolve) does.
    pub fn resolve_pair(
        &mut self,
        a: &CsMat<f64>,
        b: [&[f64]; 2],
        x: [&mut [f64]; 2],
    ) -> Result<[SolveInfo; 2], SolveError> {
        self.solve_pair_with(a, b, x, Reuse::SameMatrix)
    }

    fn solve_pair_with(
        &mut self,
        a: &CsMat<f64>,
        b: [&[f64]; 2],
        x: [&mut [f64]; 2],
        reuse: Reuse,
    ) -> Result<[SolveInfo; 2], SolveError> {
        let [x0, x1] = x;
        let norms = b.map(norm2);
        // The lockstep iteration only pays when both systems iterate; everything else (other
        // methods, a zero or non-finite right-hand side, a size mismatch) is the sequential
        // path, whose checks and reports it then shares.
        let rows = a.rows();
        let shapes_fit =
            a.cols() == rows && [b[0].len(), b[1].len(), x0.len(), x1.len()].iter().all(|&n| n == rows);
        let both_iterate = norms.iter().all(|n| n.is_finite() && *n > 0.0);
        if self.params.method != Method::ConjugateGradient || !shapes_fit || !both_iterate {
            let first = self.solve_with(a, b[0], x0, reuse)?;
            let second = self.solve_with(a, b[1], x1, Reuse::SameMatrix)?;
            return Ok([first, second]);
        }
        let reuse_preconditioner = self.may_reuse(reuse, rows);
        self.preconditioner_ready = false;
        let params = self.params;
        let result = parallel::with_csr_view(a, |view| {
            let first = krylov::Problem::new(view, b[0], norms[0], params, reuse_preconditioner);
            let second = krylov::Problem::new(view, b[1], norms[1], params, true);
            krylov::conjugate_gradient_pair(
                [&first, &second],
                [x0, x1],
                &mut self.preconditioner,
                [&mut self.krylov, &mut self.krylov_second],
            )
        });
        self.preconditioner_ready =
            !matches!(result, Err(SolveError::SingularMatrix { .. } | SolveError::NonFinite { .. }));
        self.preconditioner_rows = rows;
        result
    }

    /// Whether a solve asking for `reuse` on a matrix of `rows` rows may skip the setup.
    fn may_reuse(&self, reuse: Reuse, rows: usize) -> bool {
        // Reuse only what a previous solve actually built (it may have returned before building
        // anything, for a zero right-hand side).
        let built = self.preconditioner_ready && self.preconditioner_rows == rows;
        match reuse {
            Reuse::Rebuild => false,
            Reuse::SameMatrix => built,
            Reuse::Earlier => {
                built
                    && self.params.method != Method::Direct
                    && matches!(
                        self.preconditioner.resolved(self.params.preconditioner),
                        Preconditioner::None | Preconditioner::Jacobi | Preconditioner::Amg
                    )
            }
        }
    }

    fn solve_with(
        &mut self,
        a: &CsMat<f64>,
        b: &[f64],
        x: &mut [f64],
        reuse: Reuse,
    ) -> Result<SolveInfo, SolveError> {
        let (rows, cols) = (a.rows(), a.cols());
        let reuse_preconditioner = self.may_reuse(reuse, rows);
        self.preconditioner_ready = false;
        if rows != cols || b.len() != rows || x.len() != rows {
            let rhs = if b.len() == rows { x.len() } else { b.len() };
            return Err(SolveError::DimensionMismatch { rows, cols, rhs });
        }
        let params = self.params;
        let b_norm = norm2(b);
        let trivial = |residual: f64, converged: bool| SolveInfo {
            method: params.method,
            iterations: 0,
            residual,
            converged,
            tolerance: params.rel_tol,
        };
        if !b_norm.is_finite() {
            return Err(SolveError::NonFinite { info: trivial(f64::NAN, false) });
        }
        if b_norm == 0.0 {
            x.fill(0.0);
            return Ok(trivial(0.0, true));
        }
        if params.method == Method::ConjugateGradient {
            self.krylov_second.ensure_cg(rows);
        }
        let result = parallel::with_csr_view(a, |view| {
            let problem = krylov::Problem::new(view, b, b_norm, params, reuse_preconditioner);
            match params.method {
                Method::ConjugateGradient => {
                    krylov::conjugate_gradient(&problem, x, &mut self.preconditioner, &mut self.krylov)
                }
                Method::BiCgStab => krylov::bicgstab(&problem, x, &mut self.preconditioner, &mut self.krylov),
                Method::Direct => self.direct.solve(&problem, x),
            }
        });
        // A Krylov solve that got past its setup leaves the preconditioner of `a` behind.
        self.preconditioner_ready = params.method != Method::Direct
            && !matches!(result, Err(SolveError::SingularMatrix { .. } | SolveError::NonFinite { .. }));
        self.preconditioner_rows = rows;
        result
    }
}
