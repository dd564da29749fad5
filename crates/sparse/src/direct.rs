//! Direct sparse solve by faer's sparse LU with partial pivoting and a COLAMD fill-reducing
//! column order, followed by a few steps of iterative refinement.
//!
//! A CSR matrix's arrays are exactly the CSC arrays of its transpose, so Aᵀ is handed to faer
//! without copying and the system is solved with the transposed factors: Aᵀ = P L U Q gives
//! A x = b through `solve_transpose`. faer runs with `Par::Seq` here, whatever its global
//! setting, so the result is the same for any thread count. The symbolic analysis (ordering
//! and elimination structure) is kept and reused while the pattern stays identical, which is
//! the case for fixed-connectivity matrices such as implicit viscosity on a lattice.

use faer::dyn_stack::{MemBuffer, MemStack, StackReq};
use faer::sparse::linalg::LuError;
use faer::sparse::linalg::lu::{LuRef, LuSymbolicParams, NumericLu, SymbolicLu, factorize_symbolic_lu};
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use faer::{Conj, MatMut, Par};

use super::krylov::Problem;
use super::parallel::axpy;
use super::{Method, SolveError, SolveInfo};

/// Refinement steps after the first solve: one normally suffices for these well-scaled
/// matrices; more than three that do not reach the tolerance mean the factors are too
/// inaccurate for refinement to help.
const MAX_REFINEMENTS: usize = 3;

/// Factor storage and scratch for the direct solve, kept between solves.
#[derive(Default)]
pub(crate) struct DirectSolver {
    /// Pattern (row pointer and column indices) the symbolic factorisation was built for.
    pattern: Option<(Vec<usize>, Vec<usize>)>,
    symbolic: Option<SymbolicLu<usize>>,
    numeric: NumericLu<usize, f64>,
    scratch: Option<MemBuffer>,
    scratch_req: Option<StackReq>,
    r: Vec<f64>,
    correction: Vec<f64>,
}

impl core::fmt::Debug for DirectSolver {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("DirectSolver").field("has_symbolic", &self.symbolic.is_some()).finish_non_exhaustive()
    }
}

impl DirectSolver {
    /// Solves A x = b to the tolerance of `pb`: x ← x + (LU)⁻¹(b − A x), repeated while the
    /// residual is above the tolerance (iterative refinement, Wilkinson 1963). The reported
    /// iteration count is the number of triangular-solve passes.
    pub(crate) fn solve(&mut self, pb: &Problem<'_>, x: &mut [f64]) -> Result<SolveInfo, SolveError> {
        let method = Method::Direct;
        let n = pb.a.n_rows;
        self.r.resize(n, 0.0);
        self.correction.resize(n, 0.0);

        let mut r_norm = pb.true_residual(x, &mut self.r);
        if !r_norm.is_finite() {
            return Err(SolveError::NonFinite { info: pb.info(method, 0, r_norm, false) });
        }
        if r_norm <= pb.target {
            return Ok(pb.info(method, 0, r_norm, true));
        }
        self.factor(pb).map_err(|reason| reason.into_error(pb.info(method, 0, r_norm, false)))?;

        let mut passes = 0;
        for pass in 1..=MAX_REFINEMENTS + 1 {
            passes = pass;
            self.correction.copy_from_slice(&self.r);
            self.solve_in_place();
            axpy(1.0, &self.correction, x);
            let previous = r_norm;
            r_norm = pb.true_residual(x, &mut self.r);
            let info = pb.info(method, pass, r_norm, r_norm <= pb.target);
            if !r_norm.is_finite() {
                // Finite input with a non-finite solution means a zero pivot in the factors.
                return Err(if pb.a.data.iter().all(|v| v.is_finite()) {
                    SolveError::SingularMatrix { info }
                } else {
                    SolveError::NonFinite { info }
                });
            }
            if info.converged {
                return Ok(info);
            }
            if r_norm >= previous {
                break;
            }
        }
        Err(SolveError::NotConverged(pb.info(method, passes, r_norm, false)))
    }

    /// Numeric LU of Aᵀ, reusing the symbolic analysis when the pattern is unchanged.
    fn factor(&mut self, pb: &Problem<'_>) -> Result<(), FactorError> {
        let a = pb.a;
        let n = a.n_rows;
        if !a.data.iter().all(|v| v.is_finite()) {
            return Err(FactorError::NonFinite);
        }
        let transpose_pattern = SymbolicSparseColMatRef::new_checked(n, n, a.indptr, None, a.indices);
        let same_pattern = matches!(
            &self.pattern,
            Some((indptr, indices)) if indptr[..] == a.indptr[..] && indices[..] == a.indices[..]
        );
        if !same_pattern || self.symbolic.is_none() {
            self.symbolic = None;
            self.pattern = None;
            // faer 0.24 grows but never shrinks the simplicial factor's column pointers when a
            // NumericLu is refactored, so a smaller matrix would trip its shape assertions:
            // start the numeric storage afresh whenever the structure changes.
            self.numeric = NumericLu::new();
            let symbolic = factorize_symbolic_lu(transpose_pattern, LuSymbolicParams::default())
                .map_err(|_| FactorError::OutOfMemory)?;
            self.pattern = Some((a.indptr.to_vec(), a.indices.to_vec()));
            self.symbolic = Some(symbolic);
        }
        let Some(symbolic) = self.symbolic.as_ref() else {
            return Err(FactorError::OutOfMemory);
        };

        let req = StackReq::any_of(&[
            symbolic.factorize_numeric_lu_scratch::<f64>(Par::Seq, Default::default()),
            symbolic.solve_transpose_in_place_scratch::<f64>(1, Par::Seq),
        ]);
        let big_enough = self.scratch_req.is_some_and(|have| {
            have.size_bytes() >= req.size_bytes() && have.align_bytes() >= req.align_bytes()
        });
        if !big_enough || self.scratch.is_none() {
            self.scratch = None;
            self.scratch = Some(MemBuffer::try_new(req).map_err(|_| FactorError::OutOfMemory)?);
            self.scratch_req = Some(req);
        }
        let Some(scratch) = self.scratch.as_mut() else {
            return Err(FactorError::OutOfMemory);
        };

        let matrix = SparseColMatRef::new(transpose_pattern, a.data);
        symbolic
            .factorize_numeric_lu(
                &mut self.numeric,
                matrix,
                Par::Seq,
                MemStack::new(scratch),
                Default::default(),
            )
            .map(|_| ())
            .map_err(|e| match e {
                LuError::SymbolicSingular { .. } => FactorError::Singular,
                LuError::Generic(_) => FactorError::OutOfMemory,
            })
    }

    /// correction ← A⁻¹ correction using the stored factors of Aᵀ.
    fn solve_in_place(&mut self) {
        let (Some(symbolic), Some(scratch)) = (self.symbolic.as_ref(), self.scratch.as_mut()) else {
            return;
        };
        let n = self.correction.len();
        let rhs = MatMut::from_column_major_slice_mut(&mut self.correction, n, 1);
        LuRef::new_unchecked(symbolic, &self.numeric).solve_transpose_in_place_with_conj(
            Conj::No,
            rhs,
            Par::Seq,
            MemStack::new(scratch),
        );
    }
}

/// Why the factorisation failed, before it is dressed with the solve report.
enum FactorError {
    Singular,
    NonFinite,
    OutOfMemory,
}

impl FactorError {
    fn into_error(self, info: SolveInfo) -> SolveError {
        match self {
            FactorError::Singular => SolveError::SingularMatrix { info },
            FactorError::NonFinite => SolveError::NonFinite { info },
            FactorError::OutOfMemory => SolveError::Breakdown {
                info,
                reason: "the sparse LU could not allocate its factors or workspace",
            },
        }
    }
}
