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
    CsrView, axpby_into, axpy, axpy_norm2, bicgstab_direction, copy, dot, residual_view, spmv_pair_view,
    spmv_view, waxpy_norm2, xpby,
};
use super::precond::{PreconditionerStorage, SetupError};
use super::{Method, SolveError, SolveInfo, SolverParams, reserve_headroom};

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

impl<'a> Problem<'a> {
    /// The problem A x = b with ‖b‖ = `b_norm` (non-zero, finite) and the stopping threshold
    /// the parameters give.
    pub(crate) fn new(
        a: CsrView<'a>,
        b: &'a [f64],
        b_norm: f64,
        params: SolverParams,
        reuse_preconditioner: bool,
    ) -> Self {
        Self {
            a,
            b,
            b_norm,
            target: (params.rel_tol * b_norm).max(params.abs_tol),
            params,
            reuse_preconditioner,
        }
    }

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
            SetupError::TooLarge => SolveError::Breakdown {
                info,
                reason: "more than 2³² unknowns for the multigrid preconditioner's 32-bit indices; use jacobi",
            },
        }
    }
}

/// Vectors of [`Workspace`] conjugate gradients uses: r, p, q = A p and z = M⁻¹ r.
const CG_VECTORS: usize = 4;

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
    /// Sizes the vectors conjugate gradients uses for a system of `n` unknowns.
    pub(crate) fn ensure_cg(&mut self, n: usize) {
        self.ensure(n, CG_VECTORS);
    }

    /// Sizes the first `count` vectors to `n` (reallocating only when `n` outgrows the room kept).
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
            reserve_headroom(vector, n);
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
    let mut cg = Cg::new(pb, x, ws);
    if let Some(done) = cg.start(pc)? {
        return Ok(done);
    }
    loop {
        cg.check()?;
        spmv_view(pb.a, &cg.p[..], &mut cg.q[..]);
        if let Some(done) = cg.advance(pc)? {
            return Ok(done);
        }
    }
}

/// Conjugate gradients on two systems with the same matrix (the x and y components of an
/// implicit viscous step), iterated in lockstep so that each iteration reads the matrix once
/// for both: the SpMV is most of an iteration's cost, and it is bound by memory traffic.
///
/// Each system follows exactly the arithmetic of [`conjugate_gradient`], so the results equal
/// two separate solves bit for bit; a system that has converged stops iterating while the
/// other goes on. The preconditioner is set up once (by the first system, unless its problem
/// reuses it) and serves both. The first error of either system ends both solves.
pub(crate) fn conjugate_gradient_pair(
    pbs: [&Problem<'_>; 2],
    xs: [&mut [f64]; 2],
    pc: &mut PreconditionerStorage,
    ws: [&mut Workspace; 2],
) -> Result<[SolveInfo; 2], SolveError> {
    let a = pbs[0].a;
    let [x0, x1] = xs;
    let [w0, w1] = ws;
    let mut cgs = [Cg::new(pbs[0], x0, w0), Cg::new(pbs[1], x1, w1)];
    let mut done: [Option<SolveInfo>; 2] = [None, None];
    let mut next = [Next::Idle, Next::Idle];
    for ((cg, done), next) in cgs.iter_mut().zip(&mut done).zip(&mut next) {
        *next = cg.start_residual(pc)?;
        if let Next::Done(info) = *next {
            *done = Some(info);
        }
    }
    precondition_pair(&mut cgs, next, pc);
    loop {
        match done {
            [Some(i0), Some(i1)] => return Ok([i0, i1]),
            [None, None] => {
                cgs[0].check()?;
                cgs[1].check()?;
                let [c0, c1] = &mut cgs;
                spmv_pair_view(a, [&c0.p[..], &c1.p[..]], [&mut c0.q[..], &mut c1.q[..]]);
            }
            _ => {
                let k = usize::from(done[0].is_some());
                cgs[k].check()?;
                let cg = &mut cgs[k];
                spmv_view(a, &cg.p[..], &mut cg.q[..]);
            }
        }
        let mut next = [Next::Idle, Next::Idle];
        for ((cg, done), next) in cgs.iter_mut().zip(&mut done).zip(&mut next) {
            if done.is_none() {
                *next = cg.update()?;
                if let Next::Done(info) = *next {
                    *done = Some(info);
                }
            }
        }
        precondition_pair(&mut cgs, next, pc);
    }
}

/// z = M⁻¹ r for the systems of a lockstep pair that asked for it, both in one application
/// when both did, and the directions that follow.
fn precondition_pair(cgs: &mut [Cg<'_, '_, '_>; 2], next: [Next; 2], pc: &mut PreconditionerStorage) {
    let [c0, c1] = cgs;
    match next {
        [Next::Precondition { restart: s0 }, Next::Precondition { restart: s1 }] => {
            pc.apply_pair(
                c0.pb.params.preconditioner,
                c0.pb.a,
                [&c0.r[..], &c1.r[..]],
                [&mut c0.z[..], &mut c1.z[..]],
            );
            c0.new_directions(s0);
            c1.new_directions(s1);
        }
        _ => {
            for (cg, next) in [c0, c1].into_iter().zip(next) {
                if let Next::Precondition { restart } = next {
                    pc.apply(cg.pb.params.preconditioner, cg.pb.a, cg.r, cg.z);
                    cg.new_directions(restart);
                }
            }
        }
    }
}

/// What a conjugate-gradient system needs after its residual has been updated.
#[derive(Clone, Copy, Debug)]
enum Next {
    /// Converged now: the report.
    Done(SolveInfo),
    /// Nothing to do (a system that converged earlier).
    Idle,
    /// z = M⁻¹ r, then new directions: restarted from z (`restart`) or the usual update.
    Precondition { restart: bool },
}

/// One system's conjugate-gradient state: the iterate, its vectors and r·z.
struct Cg<'p, 'a, 'x> {
    pb: &'p Problem<'a>,
    x: &'x mut [f64],
    r: &'x mut Vec<f64>,
    p: &'x mut Vec<f64>,
    q: &'x mut Vec<f64>,
    z: &'x mut Vec<f64>,
    rz: f64,
    iterations: usize,
}

impl<'p, 'a, 'x> Cg<'p, 'a, 'x> {
    const METHOD: Method = Method::ConjugateGradient;

    fn new(pb: &'p Problem<'a>, x: &'x mut [f64], ws: &'x mut Workspace) -> Self {
        ws.ensure_cg(pb.a.n_rows);
        let Workspace { r, p, v: q, p_hat: z, .. } = ws;
        Self { pb, x, r, p, q, z, rz: 0.0, iterations: 0 }
    }

    fn fail(&mut self, make: impl FnOnce(SolveInfo) -> SolveError) -> SolveError {
        self.pb.fail(Self::METHOD, self.iterations, self.x, self.r, make)
    }

    /// r = b − A x, the preconditioner (unless reused), then z = M⁻¹ r and p = z; the report
    /// at once if the initial guess already meets the tolerance.
    fn start(&mut self, pc: &mut PreconditionerStorage) -> Result<Option<SolveInfo>, SolveError> {
        let next = self.start_residual(pc)?;
        Ok(self.finish(next, pc))
    }

    /// Applies the preconditioner if `next` asks for it: the report if converged.
    fn finish(&mut self, next: Next, pc: &mut PreconditionerStorage) -> Option<SolveInfo> {
        match next {
            Next::Done(info) => Some(info),
            Next::Idle => None,
            Next::Precondition { restart } => {
                pc.apply(self.pb.params.preconditioner, self.pb.a, self.r, self.z);
                self.new_directions(restart);
                None
            }
        }
    }

    /// [`start`](Self::start) up to the preconditioner's application.
    fn start_residual(&mut self, pc: &mut PreconditionerStorage) -> Result<Next, SolveError> {
        let pb = self.pb;
        let r_norm = pb.true_residual(self.x, self.r);
        if !r_norm.is_finite() {
            return Err(SolveError::NonFinite { info: pb.info(Self::METHOD, 0, r_norm, false) });
        }
        // Built before the early exit, so that a solver reused for the same matrix always finds it.
        if !pb.reuse_preconditioner {
            pc.setup(pb.params.preconditioner, pb.a).map_err(|e| pb.setup_failed(Self::METHOD, r_norm, e))?;
        }
        if r_norm <= pb.target {
            return Ok(Next::Done(pb.info(Self::METHOD, 0, r_norm, true)));
        }
        Ok(Next::Precondition { restart: true })
    }

    /// The directions once z = M⁻¹ r is known: p = z (`restart`), or p = z + β p with
    /// β = r·z / (r·z)₋₁.
    fn new_directions(&mut self, restart: bool) {
        let rz_next = dot(self.r, self.z);
        if restart {
            self.rz = rz_next;
            copy(self.z, self.p);
        } else {
            let beta = rz_next / self.rz;
            self.rz = rz_next;
            xpby(self.z, beta, self.p);
        }
    }

    /// The checks before an iteration's SpMV: r·z finite and positive, iterations left.
    fn check(&mut self) -> Result<(), SolveError> {
        if !self.rz.is_finite() {
            return Err(self.fail(|info| SolveError::NonFinite { info }));
        }
        if self.rz <= 0.0 {
            return Err(self.fail(|info| SolveError::Breakdown {
                info,
                reason: "r·M⁻¹r ≤ 0: the preconditioner is not positive definite for this matrix",
            }));
        }
        if self.iterations >= self.pb.params.max_iter {
            return Err(self.fail(SolveError::NotConverged));
        }
        Ok(())
    }

    /// The rest of an iteration once q = A p is known; the report when it has converged.
    fn advance(&mut self, pc: &mut PreconditionerStorage) -> Result<Option<SolveInfo>, SolveError> {
        let next = self.update()?;
        Ok(self.finish(next, pc))
    }

    /// [`advance`](Self::advance) up to the preconditioner's application: x and r updated, and
    /// the report when converged.
    fn update(&mut self) -> Result<Next, SolveError> {
        let pq = dot(self.p, self.q);
        if !pq.is_finite() {
            return Err(self.fail(|info| SolveError::NonFinite { info }));
        }
        if pq <= 0.0 {
            return Err(self.fail(|info| SolveError::Breakdown {
                info,
                reason: "pᵀAp ≤ 0: the matrix is not symmetric positive definite",
            }));
        }
        let alpha = self.rz / pq;
        axpy(alpha, self.p, self.x);
        let mut r_norm = axpy_norm2(-alpha, self.q, self.r).sqrt();
        self.iterations += 1;
        if !r_norm.is_finite() {
            return Err(self.fail(|info| SolveError::NonFinite { info }));
        }
        if r_norm <= self.pb.target {
            r_norm = self.pb.true_residual(self.x, self.r);
            if r_norm <= self.pb.target {
                return Ok(Next::Done(self.pb.info(Self::METHOD, self.iterations, r_norm, true)));
            }
            // The recurrence drifted from the true residual: restart the directions from it.
            return Ok(Next::Precondition { restart: true });
        }
        Ok(Next::Precondition { restart: false })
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
