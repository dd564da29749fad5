//! Aggregation-based algebraic multigrid (AMG) as a preconditioner for the Krylov methods.
//!
//! Why: with ILU(0) or Jacobi the iteration count of the pressure equation grows with the
//! resolution (about 46 → 86 CG + ILU(0) iterations from 10⁴ to 4·10⁴ particles), so the cost
//! per particle grows too. A multigrid cycle removes the smooth error on coarser levels and
//! keeps the count nearly independent of the resolution.
//!
//! How (after Notay 2010, *An aggregation-based algebraic multigrid method*, ETNA 37):
//! - Aggregates of about four unknowns from two passes of pairwise matching: each unknown, in
//!   index order, is paired with its most strongly coupled unpaired neighbour (−a_ij ≥ ¼ of
//!   the row's strongest coupling). Particles are stored in spatial cell order, so index order
//!   gives compact aggregates. Rows that are already strongly diagonally dominant
//!   (a_ii ≥ 5 Σ|a_ij|, e.g. identity rows of Dirichlet particles) are left to the smoother.
//! - Piecewise-constant prolongation P and the Galerkin coarse matrix A_c = Pᵀ A P, which for
//!   such a P is the sum of A's entries over pairs of aggregates: O(nnz) and no fill growth.
//! - A W-cycle (two coarse iterations per level; Notay's K-cycle replaces them by a Krylov
//!   step, which makes the preconditioner non-linear and would need a flexible outer method)
//!   with one damped-Jacobi sweep before and after the coarse correction, and a dense LU on
//!   the coarsest level. With the same sweep before and after, the cycle is a symmetric
//!   operator for a symmetric A, so it is a valid preconditioner for CG.
//!
//! Setup is deterministic: the matching runs in index order, the row-wise parts (strongest
//! couplings, Galerkin rows) in parallel with one task per row; the cycle uses the row-parallel SpMV and
//! element-wise updates only (no reductions), so it is bit-identical for any thread count.

use rayon::prelude::*;

use super::parallel::{CHUNK, Column, CsrView, residual_view};
use super::precond::{SetupError, jacobi_setup, jacobi_setup_unsorted};

/// A coupling −a_ij counts as strong when it is at least this fraction of the row's strongest.
const STRENGTH: f64 = 0.25;
/// Rows with a_ii ≥ DOMINANCE · Σ_j≠i |a_ij| are solved well enough by the smoother alone.
const DOMINANCE: f64 = 5.0;
/// The coarsest level is factored densely once it has at most this many unknowns.
const COARSEST: usize = 120;
/// A level that shrinks by less than this factor ends the hierarchy (coarsening has stalled).
const MIN_REDUCTION: f64 = 1.5;
/// Damping of the Jacobi smoother. For these diagonally dominant matrices λ(D⁻¹A) < 2, so any
/// ω < 1 is stable; measured on the Taylor–Green PPE at 10⁴ particles: 17.2 W-cycle CG
/// iterations with the classical 2/3, 15.9 with 0.8, 15.9 with 0.9.
const JACOBI_WEIGHT: f64 = 0.8;
/// Coarse iterations per level: 1 is a V-cycle, 2 a W-cycle. Measured (Taylor–Green PPE,
/// 10⁴ particles, CG to 1e-8, ω = 0.8): 32.6 iterations with V, 15.9 with W, for about 1.3×
/// the work per cycle.
const COARSE_ITERATIONS: usize = 2;
/// Marks an unknown that has no aggregate (left to the smoother) or is not yet assigned.
const NONE: usize = usize::MAX;

/// An owned square CSR matrix: a coarse level in `f64`, or, with `u32` columns and `f32`
/// values ([`CompactCsr`]), a level as the cycle reads it.
#[derive(Debug)]
struct Csr<C = usize, V = f64> {
    n: usize,
    indptr: Vec<usize>,
    indices: Vec<C>,
    data: Vec<V>,
}

impl<C, V> Default for Csr<C, V> {
    fn default() -> Self {
        Self { n: 0, indptr: Vec::new(), indices: Vec::new(), data: Vec::new() }
    }
}

impl<C, V> Csr<C, V> {
    fn view(&self) -> CsrView<'_, C, V> {
        CsrView {
            n_rows: self.n,
            n_cols: self.n,
            indptr: &self.indptr,
            indices: &self.indices,
            data: &self.data,
        }
    }
}

/// A level as the cycle reads it: `u32` columns and `f32` values, half the bytes per entry of
/// the `f64` matrix, since the cycle's residuals are memory-bound sparse products and most of a
/// preconditioned iteration. The cycle is still a fixed symmetric operator (the rounding of
/// a_ij and a_ji is the same), so CG converges to the tolerance as before; only the iterates
/// differ, by about f32's rounding times the tolerance.
type CompactCsr = Csr<u32, f32>;

impl CompactCsr {
    /// Copies `a` into `self`, reusing the storage.
    fn copy_from<C: Column>(&mut self, a: CsrView<'_, C, f64>) -> Result<(), SetupError> {
        if u32::try_from(a.n_cols).is_err() {
            return Err(SetupError::TooLarge);
        }
        self.n = a.n_rows;
        self.indptr.clear();
        self.indptr.extend_from_slice(a.indptr);
        self.indices.clear();
        self.indices.extend(a.indices.iter().map(|&j| j.at() as u32));
        self.data.clear();
        self.data.extend(a.data.iter().map(|&v| v as f32));
        Ok(())
    }
}

/// How a level maps onto the next coarser one, and its smoother.
#[derive(Debug, Default)]
struct Transfer {
    /// ω / a_ii for each row of this level.
    weighted_inverse_diagonal: Vec<f64>,
    /// The coarse unknown of each row, or [`NONE`].
    aggregate: Vec<usize>,
    /// Members of coarse unknown I: `members[member_ptr[I]..member_ptr[I + 1]]`, ascending.
    member_ptr: Vec<usize>,
    members: Vec<usize>,
}

/// Scratch vectors of one level.
#[derive(Debug, Default)]
struct Work {
    /// Right-hand side handed down from the finer level.
    b: Vec<f64>,
    /// Solution of this level's coarse problem.
    x: Vec<f64>,
    /// Residual inside the cycle of this level.
    r: Vec<f64>,
    /// Residual and correction of the second coarse iteration.
    r2: Vec<f64>,
    d: Vec<f64>,
}

/// The multigrid hierarchy of the matrix it was last built from.
#[derive(Debug, Default)]
pub(crate) struct Amg {
    /// Coarse matrices: `coarse[k]` is level k + 1.
    coarse: Vec<Csr>,
    /// Every level, the finest included, as the cycle reads it.
    compact: Vec<CompactCsr>,
    /// `transfer[k]` maps level k to level k + 1 (level 0 is the caller's matrix).
    transfer: Vec<Transfer>,
    /// `work[k]` belongs to level k.
    work: Vec<Work>,
    /// LU of the coarsest level.
    lu: DenseLu,
    /// Scratch for the matching.
    assigned: Vec<bool>,
    /// ω / a_ii of a coarsest level that could not be factored (stalled coarsening).
    coarsest_smoother: Vec<f64>,
}

impl Amg {
    /// Number of levels including the finest (for reports and tests).
    pub(crate) fn levels(&self) -> usize {
        self.transfer.len() + 1
    }

    /// Unknowns per level, finest first.
    #[cfg(test)]
    pub(crate) fn sizes(&self, fine: usize) -> Vec<usize> {
        std::iter::once(fine).chain(self.coarse.iter().map(|c| c.n)).collect()
    }

    /// Builds the hierarchy for `a`, reusing the storage of earlier builds.
    pub(crate) fn setup(&mut self, a: CsrView<'_>) -> Result<(), SetupError> {
        // Storage of the previous hierarchy is recycled level by level.
        let mut old_coarse = std::mem::take(&mut self.coarse).into_iter();
        let mut old_transfer = std::mem::take(&mut self.transfer).into_iter();
        let mut intermediate = Csr::default();
        let mut second = Transfer::default();
        loop {
            let matrix = self.coarse.last().map_or(a, |c| c.view());
            let n = matrix.n_rows;
            if n <= COARSEST {
                break;
            }
            let mut transfer = old_transfer.next().unwrap_or_default();
            if self.coarse.is_empty() {
                jacobi_setup(matrix, JACOBI_WEIGHT, &mut transfer.weighted_inverse_diagonal)?;
            } else {
                jacobi_setup_unsorted(matrix, JACOBI_WEIGHT, &mut transfer.weighted_inverse_diagonal)?;
            }
            // Two passes of pairwise matching: level → pairs → aggregates of about four.
            let first = self.coarse.is_empty();
            let pairs = match_pairs(matrix, first, &mut transfer.aggregate, &mut self.assigned);
            group_members(&transfer.aggregate, pairs, &mut transfer.member_ptr, &mut transfer.members);
            galerkin(matrix, &transfer, pairs, &mut intermediate);
            let n_coarse = match_pairs(intermediate.view(), false, &mut second.aggregate, &mut self.assigned);
            if n_coarse == 0 || (n_coarse as f64) * MIN_REDUCTION > n as f64 {
                break;
            }
            // A_c = P₂ᵀ (P₁ᵀ A P₁) P₂: the second product runs on the smaller pair matrix.
            group_members(&second.aggregate, n_coarse, &mut second.member_ptr, &mut second.members);
            let mut coarse = old_coarse.next().unwrap_or_default();
            galerkin(intermediate.view(), &second, n_coarse, &mut coarse);
            for agg in transfer.aggregate.iter_mut().filter(|agg| **agg != NONE) {
                *agg = second.aggregate[*agg];
            }
            group_members(&transfer.aggregate, n_coarse, &mut transfer.member_ptr, &mut transfer.members);
            self.transfer.push(transfer);
            self.coarse.push(coarse);
        }
        let coarsest = self.coarse.last().map_or(a, |c| c.view());
        if coarsest.n_rows > 4 * COARSEST {
            // Coarsening stalled on a large level: a dense LU would cost too much, so that
            // level is smoothed instead (the cycle still converges, only more slowly).
            self.lu.clear();
            jacobi_setup_unsorted(coarsest, JACOBI_WEIGHT, &mut self.coarsest_smoother)?;
        } else {
            self.lu.factor(coarsest)?;
        }
        let levels = self.levels();
        self.compact.resize_with(levels, CompactCsr::default);
        for (k, compact) in self.compact.iter_mut().enumerate() {
            compact.copy_from(if k == 0 { a } else { self.coarse[k - 1].view() })?;
        }
        self.work.resize_with(levels, Work::default);
        for (k, work) in self.work.iter_mut().enumerate() {
            let n = if k == 0 { a.n_rows } else { self.coarse[k - 1].n };
            for v in [&mut work.b, &mut work.x, &mut work.r, &mut work.r2, &mut work.d] {
                v.resize(n, 0.0);
            }
        }
        Ok(())
    }

    /// z = B r, one W-cycle from z = 0 on the matrix the hierarchy was built from (its compact
    /// copy; `a` only has to be that matrix).
    pub(crate) fn apply(&mut self, a: CsrView<'_>, r: &[f64], z: &mut [f64]) {
        debug_assert_eq!(a.n_rows, self.compact.first().map_or(0, |c| c.n));
        let levels: Vec<CsrView<'_, u32, f32>> = self.compact.iter().map(Csr::view).collect();
        let coarsest = Coarsest { lu: &self.lu, smoother: &self.coarsest_smoother };
        cycle(&levels, &self.transfer, &mut self.work, coarsest, r, z);
    }
}

/// Pairwise matching: writes each row's pair index into `aggregate` ([`NONE`] for rows left to
/// the smoother when `drop_dominant`) and returns the number of pairs (singletons included).
/// `assigned` is scratch.
fn match_pairs(
    a: CsrView<'_>,
    drop_dominant: bool,
    aggregate: &mut Vec<usize>,
    assigned: &mut Vec<bool>,
) -> usize {
    let n = a.n_rows;
    aggregate.clear();
    aggregate.resize(n, NONE);
    assigned.clear();
    assigned.resize(n, false);
    // Strongest coupling of each row, max_j −a_ij; rows without off-diagonal coupling, or
    // dominant enough for the smoother alone, get no aggregate. Row by row and independent, so
    // parallel; only the matching below has to run in index order.
    let rows: Vec<(f64, bool)> = (0..n)
        .into_par_iter()
        .with_min_len(CHUNK / 8)
        .map(|i| {
            let range = a.row_range(i);
            let (mut diagonal, mut off_sum, mut strongest) = (0.0, 0.0, 0.0_f64);
            for (&j, &v) in a.indices[range.clone()].iter().zip(&a.data[range]) {
                if j == i {
                    diagonal = v;
                } else {
                    off_sum += v.abs();
                    strongest = strongest.max(-v);
                }
            }
            (strongest, off_sum == 0.0 || (drop_dominant && diagonal >= DOMINANCE * off_sum))
        })
        .collect();
    let mut strongest = Vec::with_capacity(n);
    for (i, &(s, skip)) in rows.iter().enumerate() {
        assigned[i] = skip;
        strongest.push(s);
    }
    let mut count = 0;
    for i in 0..n {
        if assigned[i] {
            continue;
        }
        let range = a.row_range(i);
        let threshold = STRENGTH * strongest[i];
        let mut best = NONE;
        let mut best_value = 0.0;
        for (&j, &v) in a.indices[range.clone()].iter().zip(&a.data[range]) {
            if j != i && !assigned[j] && -v >= threshold && v < best_value {
                best = j;
                best_value = v;
            }
        }
        assigned[i] = true;
        aggregate[i] = count;
        if best != NONE {
            assigned[best] = true;
            aggregate[best] = count;
        }
        count += 1;
    }
    count
}

/// Members of each coarse unknown, ascending, as a CSR-like list (counting sort).
fn group_members(aggregate: &[usize], n_coarse: usize, ptr: &mut Vec<usize>, members: &mut Vec<usize>) {
    ptr.clear();
    ptr.resize(n_coarse + 1, 0);
    for &agg in aggregate {
        if agg != NONE {
            ptr[agg + 1] += 1;
        }
    }
    for k in 0..n_coarse {
        ptr[k + 1] += ptr[k];
    }
    members.clear();
    members.resize(ptr[n_coarse], 0);
    let mut next = ptr[..n_coarse].to_vec();
    for (i, &agg) in aggregate.iter().enumerate() {
        if agg != NONE {
            members[next[agg]] = i;
            next[agg] += 1;
        }
    }
}

/// Coarse rows summed by one task in [`galerkin`]: large enough that a task's marker array
/// and buffers are amortised, small enough to balance two threads on a 10⁴-particle level.
const GALERKIN_ROWS: usize = 256;

/// A_c = Pᵀ A P for the piecewise-constant P of `transfer`: (A_c)_IJ = Σ_{i∈I, j∈J} a_ij.
///
/// Blocks of [`GALERKIN_ROWS`] coarse rows are summed in parallel, each row by one task in
/// ascending member and column order, so the result does not depend on the thread count. A
/// row's columns are kept in the order they are first met, not sorted: the setup runs every step,
/// sorting every coarse row was a visible part of it, and nothing downstream needs the order
/// (the diagonal is found by a scan, see `jacobi_setup_unsorted`; the dense LU and the matching do
/// not care).
fn galerkin(a: CsrView<'_>, transfer: &Transfer, n_coarse: usize, out: &mut Csr) {
    let blocks: Vec<(Vec<usize>, Vec<usize>, Vec<f64>)> = (0..n_coarse.div_ceil(GALERKIN_ROWS))
        .into_par_iter()
        .map_init(
            || vec![NONE; n_coarse],
            |marker, block| {
                let rows = block * GALERKIN_ROWS..((block + 1) * GALERKIN_ROWS).min(n_coarse);
                let mut lengths = Vec::with_capacity(rows.len());
                let (mut indices, mut data) = (Vec::new(), Vec::new());
                for coarse_row in rows {
                    let row_start = indices.len();
                    let members = &transfer.members
                        [transfer.member_ptr[coarse_row]..transfer.member_ptr[coarse_row + 1]];
                    for &i in members {
                        let range = a.row_range(i);
                        for (&j, &v) in a.indices[range.clone()].iter().zip(&a.data[range]) {
                            let col = transfer.aggregate[j];
                            if col == NONE {
                                continue;
                            }
                            if marker[col] == NONE {
                                marker[col] = indices.len();
                                indices.push(col);
                                data.push(0.0);
                            }
                            data[marker[col]] += v;
                        }
                    }
                    for &col in &indices[row_start..] {
                        marker[col] = NONE;
                    }
                    lengths.push(indices.len() - row_start);
                }
                (lengths, indices, data)
            },
        )
        .collect();
    out.n = n_coarse;
    out.indptr.clear();
    out.indices.clear();
    out.data.clear();
    out.indptr.push(0);
    for (lengths, indices, data) in blocks {
        let base = out.indices.len();
        out.indptr.extend(lengths.iter().scan(base, |end, len| {
            *end += len;
            Some(*end)
        }));
        out.indices.extend_from_slice(&indices);
        out.data.extend_from_slice(&data);
    }
}

/// The coarsest level's solver: its LU, or a Jacobi smoother when it could not be factored.
#[derive(Clone, Copy)]
struct Coarsest<'a> {
    lu: &'a DenseLu,
    smoother: &'a [f64],
}

/// x = B_k b for level k (`levels[0]`), recursing to the coarser levels.
fn cycle(
    levels: &[CsrView<'_, u32, f32>],
    transfer: &[Transfer],
    work: &mut [Work],
    coarsest: Coarsest<'_>,
    b: &[f64],
    x: &mut [f64],
) {
    let a = levels[0];
    let Some((this, coarser)) = transfer.split_first() else {
        if coarsest.lu.is_empty() {
            // Stalled coarsening: a few Jacobi sweeps stand in for the coarse solve.
            smooth_from_zero(coarsest.smoother, a, b, x, &mut work[0].r, 4);
        } else {
            coarsest.lu.solve(b, x);
        }
        return;
    };
    let (here, below) = work.split_first_mut().expect("one work entry per level");
    let w = &this.weighted_inverse_diagonal;
    // Pre-smoothing from zero: x = ω D⁻¹ b.
    x.par_iter_mut().zip(b.par_iter()).zip(w.par_iter()).with_min_len(CHUNK).for_each(|((xi, bi), wi)| {
        *xi = wi * bi;
    });
    residual_view(a, b, x, &mut here.r);
    let next = &mut below[0];
    let mut bc = std::mem::take(&mut next.b);
    let mut xc = std::mem::take(&mut next.x);
    restrict(this, &here.r, &mut bc);
    cycle(&levels[1..], coarser, below, coarsest, &bc, &mut xc);
    if COARSE_ITERATIONS > 1 && !coarser.is_empty() {
        // Second coarse iteration: x_c += B_{k+1}(b_c − A_{k+1} x_c).
        let next = &mut below[0];
        let mut r2 = std::mem::take(&mut next.r2);
        let mut d = std::mem::take(&mut next.d);
        residual_view(levels[1], &bc, &xc, &mut r2);
        cycle(&levels[1..], coarser, below, coarsest, &r2, &mut d);
        xc.par_iter_mut().zip(d.par_iter()).with_min_len(CHUNK).for_each(|(xi, di)| *xi += di);
        let next = &mut below[0];
        next.r2 = r2;
        next.d = d;
    }
    // Prolongation: x += P x_c.
    x.par_iter_mut().zip(this.aggregate.par_iter()).with_min_len(CHUNK).for_each(|(xi, &agg)| {
        if agg != NONE {
            *xi += xc[agg];
        }
    });
    let next = &mut below[0];
    next.b = bc;
    next.x = xc;
    // Post-smoothing: x += ω D⁻¹ (b − A x).
    residual_view(a, b, x, &mut here.r);
    x.par_iter_mut().zip(here.r.par_iter()).zip(w.par_iter()).with_min_len(CHUNK).for_each(
        |((xi, ri), wi)| {
            *xi += wi * ri;
        },
    );
}

/// b_c = Pᵀ r: the sum of r over each aggregate's members.
fn restrict(transfer: &Transfer, r: &[f64], bc: &mut [f64]) {
    bc.par_iter_mut().enumerate().with_min_len(CHUNK / 4).for_each(|(k, bk)| {
        *bk =
            transfer.members[transfer.member_ptr[k]..transfer.member_ptr[k + 1]].iter().map(|&i| r[i]).sum();
    });
}

/// `sweeps` damped-Jacobi sweeps on A x = b from x = 0.
fn smooth_from_zero(
    w: &[f64],
    a: CsrView<'_, u32, f32>,
    b: &[f64],
    x: &mut [f64],
    r: &mut [f64],
    sweeps: usize,
) {
    x.fill(0.0);
    for _ in 0..sweeps {
        residual_view(a, b, x, r);
        for ((xi, ri), wi) in x.iter_mut().zip(r.iter()).zip(w) {
            *xi += wi * ri;
        }
    }
}

/// Dense LU with partial pivoting of the coarsest level.
#[derive(Debug, Default)]
struct DenseLu {
    n: usize,
    /// Row-major L (unit, below the diagonal) and U.
    lu: Vec<f64>,
    /// Row permutation: row k of the factor is row `perm[k]` of the matrix.
    perm: Vec<usize>,
}

impl DenseLu {
    fn clear(&mut self) {
        self.n = 0;
        self.lu.clear();
        self.perm.clear();
    }

    fn is_empty(&self) -> bool {
        self.n == 0
    }

    fn factor(&mut self, a: CsrView<'_>) -> Result<(), SetupError> {
        let n = a.n_rows;
        self.n = n;
        self.lu.clear();
        self.lu.resize(n * n, 0.0);
        for i in 0..n {
            for p in a.row_range(i) {
                self.lu[i * n + a.indices[p]] = a.data[p];
            }
        }
        self.perm.clear();
        self.perm.extend(0..n);
        let scale = self.lu.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for k in 0..n {
            let (pivot_row, pivot) = (k..n)
                .map(|i| (i, self.lu[i * n + k]))
                .fold((k, 0.0_f64), |best, (i, v)| if v.abs() > best.1.abs() { (i, v) } else { best });
            if !pivot.is_finite() {
                return Err(SetupError::NonFinite);
            }
            if pivot.abs() <= 1e3 * f64::EPSILON * scale * n as f64 {
                return Err(SetupError::ZeroPivot);
            }
            if pivot_row != k {
                for c in 0..n {
                    self.lu.swap(k * n + c, pivot_row * n + c);
                }
                self.perm.swap(k, pivot_row);
            }
            for i in k + 1..n {
                let l = self.lu[i * n + k] / pivot;
                self.lu[i * n + k] = l;
                if l != 0.0 {
                    for c in k + 1..n {
                        self.lu[i * n + c] -= l * self.lu[k * n + c];
                    }
                }
            }
        }
        Ok(())
    }

    fn solve(&self, b: &[f64], x: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            let row = &self.lu[k * n..k * n + k];
            x[k] = b[self.perm[k]] - row.iter().zip(&x[..k]).map(|(l, xc)| l * xc).sum::<f64>();
        }
        for k in (0..n).rev() {
            let row = &self.lu[k * n + k + 1..(k + 1) * n];
            let sum: f64 = row.iter().zip(&x[k + 1..]).map(|(u, xc)| u * xc).sum();
            x[k] = (x[k] - sum) / self.lu[k * n + k];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// 2-D five-point Poisson matrix on an nx × nx grid, with every `identity_every`-th row
    /// replaced by an identity row (a Dirichlet particle) when it is non-zero.
    fn poisson(nx: usize, identity_every: usize) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let n = nx * nx;
        let (mut indptr, mut indices, mut data) = (vec![0], Vec::new(), Vec::new());
        for i in 0..n {
            if identity_every > 0 && i % identity_every == 3 {
                indices.push(i);
                data.push(1.0);
            } else {
                let (ix, iy) = (i % nx, i / nx);
                let mut push = |j: usize, v: f64| {
                    indices.push(j);
                    data.push(v);
                };
                if iy > 0 {
                    push(i - nx, -1.0);
                }
                if ix > 0 {
                    push(i - 1, -1.0);
                }
                push(i, 4.0);
                if ix + 1 < nx {
                    push(i + 1, -1.0);
                }
                if iy + 1 < nx {
                    push(i + nx, -1.0);
                }
            }
            indptr.push(indices.len());
        }
        (indptr, indices, data)
    }

    fn view<'a>(n: usize, m: &'a (Vec<usize>, Vec<usize>, Vec<f64>)) -> CsrView<'a> {
        CsrView { n_rows: n, n_cols: n, indptr: &m.0, indices: &m.1, data: &m.2 }
    }

    fn wiggle(n: usize, phase: f64) -> Vec<f64> {
        (0..n).map(|i| (i as f64 * 0.37 + phase).sin() + 0.1 * (i as f64 * 1.9).cos()).collect()
    }

    #[test]
    fn galerkin_rows_equal_the_dense_triple_product_in_any_column_order() {
        // 40² rows, so several blocks of GALERKIN_ROWS coarse rows, and a few identity rows left
        // without an aggregate: every coarse entry must equal Σ_{i∈I, j∈J} a_ij, each column once.
        let nx = 40;
        let n = nx * nx;
        let m = poisson(nx, 97);
        let a = view(n, &m);
        let mut transfer = Transfer::default();
        let mut assigned = Vec::new();
        let pairs = match_pairs(a, true, &mut transfer.aggregate, &mut assigned);
        assert!(pairs > GALERKIN_ROWS, "{pairs} pairs fit one block");
        group_members(&transfer.aggregate, pairs, &mut transfer.member_ptr, &mut transfer.members);
        let mut coarse = Csr::default();
        galerkin(a, &transfer, pairs, &mut coarse);
        let mut dense = vec![0.0; pairs * pairs];
        for i in 0..n {
            for p in a.row_range(i) {
                let (ci, cj) = (transfer.aggregate[i], transfer.aggregate[a.indices[p]]);
                if ci != NONE && cj != NONE {
                    dense[ci * pairs + cj] += a.data[p];
                }
            }
        }
        let mut seen = vec![false; pairs * pairs];
        for row in 0..pairs {
            for p in coarse.indptr[row]..coarse.indptr[row + 1] {
                let k = row * pairs + coarse.indices[p];
                assert!(!seen[k], "column {} twice in row {row}", coarse.indices[p]);
                seen[k] = true;
                assert!((coarse.data[p] - dense[k]).abs() <= 1e-14, "({row}, {})", coarse.indices[p]);
            }
        }
        // Entries that were never stored are structurally zero in the product as well.
        assert!(dense.iter().zip(&seen).all(|(v, s)| *s || *v == 0.0));
    }

    #[test]
    fn double_pairwise_matching_coarsens_by_about_four_per_level() {
        let nx = 64;
        let m = poisson(nx, 0);
        let mut amg = Amg::default();
        amg.setup(view(nx * nx, &m)).unwrap();
        let sizes = amg.sizes(nx * nx);
        assert!(*sizes.last().unwrap() <= COARSEST, "{sizes:?}");
        for pair in sizes.windows(2) {
            // Two matchings halve twice when every unknown finds a partner; singletons (at
            // most a few per cent on a grid) make the ratio a little smaller.
            let ratio = pair[0] as f64 / pair[1] as f64;
            assert!((3.0..=4.0).contains(&ratio), "{sizes:?}");
        }
    }

    #[test]
    fn identity_rows_are_left_to_the_smoother() {
        let nx = 30;
        let m = poisson(nx, 7);
        let mut amg = Amg::default();
        amg.setup(view(nx * nx, &m)).unwrap();
        for (i, &agg) in amg.transfer[0].aggregate.iter().enumerate() {
            assert_eq!(agg == NONE, i % 7 == 3, "row {i}");
        }
        // Jacobi solves an identity row exactly, so the cycle reproduces it.
        let b = wiggle(nx * nx, 0.0);
        let mut z = vec![0.0; nx * nx];
        amg.apply(view(nx * nx, &m), &b, &mut z);
        for i in (3..nx * nx).step_by(7) {
            // Pre- and post-smoothing with weight ω on an identity row: z = ω b + ω (b − ω b).
            let expected = b[i] * JACOBI_WEIGHT * (2.0 - JACOBI_WEIGHT);
            assert!((z[i] - expected).abs() <= 1e-15, "row {i}: {} vs {expected}", z[i]);
        }
    }

    #[test]
    fn the_cycle_is_symmetric_positive_definite_for_a_symmetric_matrix() {
        // CG needs M⁻¹ symmetric positive definite: uᵀ B v = vᵀ B u and uᵀ B u > 0.
        let nx = 40;
        let m = poisson(nx, 0);
        let a = view(nx * nx, &m);
        let mut amg = Amg::default();
        amg.setup(a).unwrap();
        assert!(amg.levels() >= 3);
        let (u, v) = (wiggle(nx * nx, 0.0), wiggle(nx * nx, 1.3));
        let (mut bu, mut bv) = (vec![0.0; nx * nx], vec![0.0; nx * nx]);
        amg.apply(a, &u, &mut bu);
        amg.apply(a, &v, &mut bv);
        let dot = |x: &[f64], y: &[f64]| x.iter().zip(y).map(|(a, b)| a * b).sum::<f64>();
        let (ubv, vbu) = (dot(&u, &bv), dot(&v, &bu));
        // Rounding in a few dozen SpMVs and the LU: relative 1e-12 is generous.
        assert!((ubv - vbu).abs() <= 1e-12 * ubv.abs().max(vbu.abs()), "{ubv} vs {vbu}");
        assert!(dot(&u, &bu) > 0.0 && dot(&v, &bv) > 0.0);
    }

    #[test]
    fn dense_lu_solves_a_small_non_symmetric_system() {
        // A 3×3 matrix that needs a row exchange (zero leading entry).
        let m = (vec![0, 2, 5, 7], vec![1, 2, 0, 1, 2, 0, 2], vec![2.0, 1.0, 3.0, 1.0, -1.0, 1.0, 4.0]);
        let a = view(3, &m);
        let mut lu = DenseLu::default();
        lu.factor(a).unwrap();
        let x_true = [1.0, -2.0, 0.5];
        let mut b = [0.0; 3];
        super::super::parallel::spmv_view(a, &x_true, &mut b);
        let mut x = [0.0; 3];
        lu.solve(&b, &mut x);
        for k in 0..3 {
            assert!((x[k] - x_true[k]).abs() < 1e-14, "{x:?}");
        }
        // A singular matrix is refused.
        let singular = (vec![0, 2, 4], vec![0, 1, 0, 1], vec![1.0, 2.0, 2.0, 4.0]);
        assert_eq!(DenseLu::default().factor(view(2, &singular)), Err(SetupError::ZeroPivot));
    }

    #[test]
    fn a_zero_diagonal_on_a_smoothed_level_is_a_zero_pivot() {
        // Small matrices go straight to the pivoting dense LU; a level the Jacobi smoother
        // works on needs every diagonal entry.
        let nx = 20;
        let mut m = poisson(nx, 0);
        let row = 5;
        let k = (m.0[row]..m.0[row + 1]).find(|&k| m.1[k] == row).unwrap();
        m.2[k] = 0.0;
        assert_eq!(Amg::default().setup(view(nx * nx, &m)), Err(SetupError::ZeroPivot));
        m.2[k] = f64::NAN;
        assert_eq!(Amg::default().setup(view(nx * nx, &m)), Err(SetupError::NonFinite));
    }
}
