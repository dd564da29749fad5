//! Krylov iterations: preconditioned conjugate gradients for symmetric positive definite
//! matrices and right-preconditioned BiCGSTAB for general (non-symmetric) ones.
//!
//! Both test convergence on the residual of the *unpreconditioned* system, ‖b − A x‖ ≤
//! max(rel_tol ‖b‖, abs_tol). CG's and right-preconditioned BiCGSTAB's recurrences carry that
//! residual directly; when the recurrence says "converged", the true residual is recomputed
//! from x, and if rounding has made the two drift apart the iteration restarts from the true
//! residual instead of reporting a false success. The residual reported in [`SolveInfo`] is
//! always the recomputed true one.

use super::parallel::{
    CsrView, axpby_into, axpy, axpy_norm2, bicgstab_direction, copy, dot, residual_view, spmv_view,
    waxpy_norm2, xpby,
};
use super::precond::{PreconditionerStorage, SetupError};
use super::{Method, SolveError, SolveInfo, SolverParams};

/// A breakdown is declared when |u·w| ≤ ε ‖u‖ ‖w‖, i.e. the two vectors are orthogonal to
/// working precision and the quotient that needs u·w carries no information.
const BREAKDOWN_COSINE: f64 = f64::EPSILON;

/// One linear system with its right-hand-side norm and absolute stopping threshold.
pub(crate) struct Problem<'a> {
    /// The matrix.
    pub a: CsrView<'a>,
    /// The right-hand side.
    pub b: &'a [f64],
    /// ‖b‖₂, non-zero and finite.
    pub b_norm: f64,
    /// Absolute residual threshold max(rel_tol ‖b‖, abs_tol).
    pub target: f64,
    /// The parameters asked for.
    pub params: SolverParams,
    /// The preconditioner storage already holds the one for `a`: do not rebuild it.
    pub reuse_preconditioner: bool,
}

impl Problem<'_> {
    /// The report for `iterations` iterations with absolute residual norm `r_norm`.
    pub(crate) fn info(&self, method: Method, iterations: usize, r_norm: f64, converged: bool) -> SolveInfo {
        SolveInfo {
            method,
            iterations,
            residual: r_norm / self.b_norm,
            converged,
            tolerance: self.target / self.b_norm,
        }
    }

    /// r = b − A x, returning ‖r‖.
    pub(crate) fn true_residual(&self, x: &[f64], r: &mut [f64]) -> f64 {
        residual_view(self.a, self.b, x, r);
        super::norm2(r)
    }

    /// Ends an unsuccessful solve: recomputes the true residual of the iterate left in `x` and
    /// wraps the report in the error `make` builds.
    fn fail(
        &self,
        method: Method,
        iterations: usize,
        x: &[f64],
        r: &mut [f64],
        make: impl FnOnce(SolveInfo) -> SolveError,
    ) -> SolveError {
        let r_norm = self.true_residual(x, r);
        make(self.info(method, iterations, r_norm, false))
    }

    /// The error for a preconditioner that could not be built.
    fn setup_failed(&self, method: Method, r_norm: f64, error: SetupError) -> SolveError {
        let info = self.info(method, 0, r_norm, false);
        match error {
            SetupError::ZeroPivot => SolveError::SingularMatrix { info },
            SetupError::NonFinite => SolveError::NonFinite { info },
        }
    }
}

/// Scratch vectors for the iterations, kept between solves.
#[derive(Debug, Default)]
pub(crate) struct Workspace {
    r: Vec<f64>,
    r_hat: Vec<f64>,
    p: Vec<f64>,
    v: Vec<f64>,
    p_hat: Vec<f64>,
    s: Vec<f64>,
    s_hat: Vec<f64>,
    t: Vec<f64>,
}

impl Workspace {
    /// Sizes the first `count` vectors to `n` (reallocating only when `n` grows).
    fn ensure(&mut self, n: usize, count: usize) {
        let all = [
            &mut self.r,
            &mut self.p,
            &mut self.v,
            &mut self.p_hat,
            &mut self.r_hat,
            &mut self.s,
            &mut self.s_hat,
            &mut self.t,
        ];
        for vector in all.into_iter().take(count) {
            vector.resize(n, 0.0);
        }
    }
}

/// Preconditioned conjugate gradients (Hestenes & Stiefel 1952; preconditioned form as in
/// Saad 2003, Algorithm 9.1).
///
/// α = (r·z)/(p·Ap), x ← x + α p, r ← r − α A p, z = M⁻¹ r, β = (r·z)ₖ₊₁/(r·z)ₖ, p ← z + β p.
/// Valid for symmetric positive definite A and M; the method does not check symmetry (that
/// would cost a transpose), but it stops with [`SolveError::Breakdown`] when p·Ap ≤ 0 or
/// r·M⁻¹r ≤ 0 proves an assumption false, and a non-symmetric A otherwise shows as slow or
/// no convergence ([`SolveError::NotConverged`]), never as a false success.
pub(crate) fn conjugate_gradient(
    pb: &Problem<'_>,
    x: &mut [f64],
    pc: &mut PreconditionerStorage,
    ws: &mut Workspace,
) -> Result<SolveInfo, SolveError> {
    let method = Method::ConjugateGradient;
    let kind = pb.params.preconditioner;
    let a = pb.a;
    ws.ensure(a.n_rows, 4);
    let Workspace { r, p, v: q, p_hat: z, .. } = ws;

    let mut r_norm = pb.true_residual(x, r);
    if !r_norm.is_finite() {
        return Err(SolveError::NonFinite { info: pb.info(method, 0, r_norm, false) });
    }
    // Built before the early exit, so that a solver reused for the same matrix always finds it.
    if !pb.reuse_preconditioner {
        pc.setup(kind, a).map_err(|e| pb.setup_failed(method, r_norm, e))?;
    }
    if r_norm <= pb.target {
        return Ok(pb.info(method, 0, r_norm, true));
    }

    pc.apply(kind, a, r, z);
    let mut rz = dot(r, z);
    copy(z, p);
    let mut iterations = 0;
    loop {
        if !rz.is_finite() {
            return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
        }
        if rz <= 0.0 {
            return Err(pb.fail(method, iterations, x, r, |info| SolveError::Breakdown {
                info,
                reason: "r·M⁻¹r ≤ 0: the preconditioner is not positive definite for this \
                         matrix",
            }));
        }
        if iterations >= pb.params.max_iter {
            return Err(pb.fail(method, iterations, x, r, SolveError::NotConverged));
        }
        spmv_view(a, p, q);
        let pq = dot(p, q);
        if !pq.is_finite() {
            return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
        }
        if pq <= 0.0 {
            return Err(pb.fail(method, iterations, x, r, |info| SolveError::Breakdown {
                info,
                reason: "pᵀAp ≤ 0: the matrix is not symmetric positive definite",
            }));
        }
        let alpha = rz / pq;
        axpy(alpha, p, x);
        r_norm = axpy_norm2(-alpha, q, r).sqrt();
        iterations += 1;
        if !r_norm.is_finite() {
            return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
        }
        if r_norm <= pb.target {
            r_norm = pb.true_residual(x, r);
            if r_norm <= pb.target {
                return Ok(pb.info(method, iterations, r_norm, true));
            }
            // The recurrence drifted from the true residual: restart the directions from it.
            pc.apply(kind, a, r, z);
            rz = dot(r, z);
            copy(z, p);
            continue;
        }
        pc.apply(kind, a, r, z);
        let rz_next = dot(r, z);
        let beta = rz_next / rz;
        rz = rz_next;
        xpby(z, beta, p);
    }
}

/// Right-preconditioned BiCGSTAB (van der Vorst 1992; the preconditioned form of Barrett et al.
/// 1994, *Templates*, Fig. 2.10): it iterates on A M⁻¹ y = b with x = M⁻¹ y, so its residual is
/// the true residual b − A x of the original system, not a preconditioned one.
///
/// ρ = r̂·r, β = (ρ/ρ₋₁)(α/ω), p ← r + β (p − ω v), p̂ = M⁻¹p, v = A p̂, α = ρ/(r̂·v),
/// s = r − α v, ŝ = M⁻¹s, t = A ŝ, ω = (t·s)/(t·t), x ← x + α p̂ + ω ŝ, r = s − ω t.
///
/// When ρ vanishes (the shadow residual r̂ became orthogonal to r) the method restarts with
/// r̂ = r, the usual remedy; when ω vanishes (t ⟂ s, the stabilising step makes no progress)
/// it stops with [`SolveError::Breakdown`].
pub(crate) fn bicgstab(
    pb: &Problem<'_>,
    x: &mut [f64],
    pc: &mut PreconditionerStorage,
    ws: &mut Workspace,
) -> Result<SolveInfo, SolveError> {
    let method = Method::BiCgStab;
    let kind = pb.params.preconditioner;
    let a = pb.a;
    ws.ensure(a.n_rows, 8);
    let Workspace { r, r_hat, p, v, p_hat, s, s_hat, t } = ws;

    let mut r_norm = pb.true_residual(x, r);
    if !r_norm.is_finite() {
        return Err(SolveError::NonFinite { info: pb.info(method, 0, r_norm, false) });
    }
    // Built before the early exit, so that a solver reused for the same matrix always finds it.
    if !pb.reuse_preconditioner {
        pc.setup(kind, a).map_err(|e| pb.setup_failed(method, r_norm, e))?;
    }
    if r_norm <= pb.target {
        return Ok(pb.info(method, 0, r_norm, true));
    }

    let mut iterations = 0;
    loop {
        // (Re)start: the shadow residual is the current residual, so ρ = ‖r‖² > 0.
        copy(r, r_hat);
        let r_hat_norm = r_norm;
        let (mut rho_prev, mut alpha, mut omega) = (1.0, 1.0, 1.0);
        let mut first = true;
        loop {
            if iterations >= pb.params.max_iter {
                return Err(pb.fail(method, iterations, x, r, SolveError::NotConverged));
            }
            let rho = dot(r_hat, r);
            if !rho.is_finite() {
                return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
            }
            if rho.abs() <= BREAKDOWN_COSINE * r_hat_norm * r_norm {
                if first {
                    // Right after a restart ρ = ‖r‖², so this is underflow, not geometry.
                    return Err(pb.fail(method, iterations, x, r, |info| SolveError::Breakdown {
                        info,
                        reason: "ρ = r̂·r underflowed: rescale the system",
                    }));
                }
                break;
            }
            if first {
                copy(r, p);
                first = false;
            } else {
                let beta = (rho / rho_prev) * (alpha / omega);
                bicgstab_direction(r, beta, omega, v, p);
            }
            pc.apply(kind, a, p, p_hat);
            spmv_view(a, p_hat, v);
            let r_hat_v = dot(r_hat, v);
            if !r_hat_v.is_finite() {
                return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
            }
            if r_hat_v == 0.0 {
                return Err(pb.fail(method, iterations, x, r, |info| SolveError::Breakdown {
                    info,
                    reason: "r̂·A M⁻¹p = 0: the step length α is undefined",
                }));
            }
            alpha = rho / r_hat_v;
            let s_norm = waxpy_norm2(r, -alpha, v, s).sqrt();
            iterations += 1;
            if !s_norm.is_finite() {
                return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
            }
            if s_norm <= pb.target {
                axpy(alpha, p_hat, x);
                r_norm = pb.true_residual(x, r);
                if r_norm <= pb.target {
                    return Ok(pb.info(method, iterations, r_norm, true));
                }
                break;
            }
            pc.apply(kind, a, s, s_hat);
            spmv_view(a, s_hat, t);
            let tt = dot(t, t);
            let ts = dot(t, s);
            if !(tt.is_finite() && ts.is_finite()) {
                return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
            }
            if ts.abs() <= BREAKDOWN_COSINE * tt.sqrt() * s_norm {
                // Take the half step, which did reduce the residual, before giving up.
                axpy(alpha, p_hat, x);
                return Err(pb.fail(method, iterations, x, r, |info| SolveError::Breakdown {
                    info,
                    reason: "ω ≈ 0: t = A M⁻¹s is orthogonal to s, so BiCGSTAB stagnates",
                }));
            }
            omega = ts / tt;
            axpby_into(alpha, p_hat, omega, s_hat, x);
            r_norm = waxpy_norm2(s, -omega, t, r).sqrt();
            if !r_norm.is_finite() {
                return Err(pb.fail(method, iterations, x, r, |info| SolveError::NonFinite { info }));
            }
            if r_norm <= pb.target {
                r_norm = pb.true_residual(x, r);
                if r_norm <= pb.target {
                    return Ok(pb.info(method, iterations, r_norm, true));
                }
                // Drifted from the true residual, which is now in r: restart from it.
                break;
            }
            rho_prev = rho;
        }
    }
}
