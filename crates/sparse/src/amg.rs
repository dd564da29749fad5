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
//! Both refill storage that [`Amg`] keeps between builds, so once a first build has sized it, a
//! rebuild for a matrix of about the same size and number of nonzeros allocates nothing, and
//! neither does the cycle.

use std::ops::Range;
use std::sync::{Mutex, PoisonError};

use rayon::prelude::*;

use super::parallel::{CHUNK, Column, CsrView, residuals_interleaved};
use super::precond::{SetupError, jacobi_setup, jacobi_setup_unsorted};
use super::reserve_headroom;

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
        reserve_headroom(&mut self.indptr, a.indptr.len());
        self.indptr.extend_from_slice(a.indptr);
        self.indices.clear();
        reserve_headroom(&mut self.indices, a.indices.len());
        self.indices.extend(a.indices.iter().map(|&j| j.at() as u32));
        self.data.clear();
        reserve_headroom(&mut self.data, a.data.len());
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

/// Scratch vectors of one level for a cycle on K right-hand sides at once, interleaved (entry
/// i holds the K values of unknown i).
#[derive(Debug)]
struct Work<const K: usize> {
    /// Right-hand side handed down from the finer level.
    b: Vec<[f64; K]>,
    /// Solution of this level's coarse problem.
    x: Vec<[f64; K]>,
    /// Residual inside the cycle of this level.
    r: Vec<[f64; K]>,
    /// Residual and correction of the second coarse iteration.
    r2: Vec<[f64; K]>,
    d: Vec<[f64; K]>,
}

impl<const K: usize> Default for Work<K> {
    fn default() -> Self {
        Self { b: Vec::new(), x: Vec::new(), r: Vec::new(), r2: Vec::new(), d: Vec::new() }
    }
}

impl<const K: usize> Work<K> {
    /// Sizes every vector for a level of `n` unknowns, reusing the storage.
    fn size_for(&mut self, n: usize) {
        for v in [&mut self.b, &mut self.x, &mut self.r, &mut self.r2, &mut self.d] {
            reserve_headroom(v, n);
            v.resize(n, [0.0; K]);
        }
    }
}

/// Scratch of the pairwise matching, kept between setups.
#[derive(Debug, Default)]
struct Matching {
    /// Whether each row is paired already (or left out of the matching).
    assigned: Vec<bool>,
    /// The strongest coupling max_j −a_ij of each row.
    strongest: Vec<f64>,
}

/// Scratch of [`galerkin`], kept between setups.
#[derive(Debug, Default)]
struct GalerkinScratch {
    /// Block k of coarse rows sums its entries into `slot_ptr[k]..slot_ptr[k + 1]` of the output
    /// arrays, room for an upper bound of its entries, before the blocks are packed together.
    slot_ptr: Vec<usize>,
    /// One marker array per rayon thread, each taken by the block its thread sums; every entry
    /// is [`NONE`] between rows, so which array a block takes does not change the result.
    markers: Vec<Mutex<Vec<usize>>>,
}

/// The multigrid hierarchy of the matrix it was last built from.
///
/// Every vector is storage kept between builds: a build refills it in place, and the levels of
/// a deeper earlier hierarchy stay allocated past `depth` for the next builds to reuse.
#[derive(Debug, Default)]
pub(crate) struct Amg {
    /// Number of coarse levels of the current hierarchy.
    depth: usize,
    /// Coarse matrices: `coarse[k]` is level k + 1, for k < `depth`.
    coarse: Vec<Csr>,
    /// The first `depth + 1` levels, the finest included, as the cycle reads them.
    compact: Vec<CompactCsr>,
    /// `transfer[k]` maps level k to level k + 1 (level 0 is the caller's matrix), k < `depth`.
    transfer: Vec<Transfer>,
    /// `work[k]` belongs to level k, k ≤ `depth`.
    work: Vec<Work<1>>,
    /// The same for a cycle on two right-hand sides at once ([`Amg::apply_pair`]).
    work_pair: Vec<Work<2>>,
    /// The two right-hand sides and results of [`Amg::apply_pair`], interleaved.
    pair_rhs: Vec<[f64; 2]>,
    pair_result: Vec<[f64; 2]>,
    /// The pair matrix P₁ᵀ A P₁ halfway through coarsening a level; scratch of the setup.
    pair_matrix: Csr,
    /// The matching of the pair matrix's unknowns into aggregates (no smoother); scratch too.
    pair_transfer: Transfer,
    /// Scratch of the matching.
    matching: Matching,
    /// Scratch of the Galerkin products.
    galerkin: GalerkinScratch,
    /// LU of the coarsest level.
    lu: DenseLu,
    /// ω / a_ii of a coarsest level that could not be factored (stalled coarsening).
    coarsest_smoother: Vec<f64>,
}

impl Amg {
    /// Number of levels including the finest (for reports and tests).
    pub(crate) fn levels(&self) -> usize {
        self.depth + 1
    }

    /// Unknowns per level, finest first.
    #[cfg(test)]
    pub(crate) fn sizes(&self, fine: usize) -> Vec<usize> {
        std::iter::once(fine).chain(self.coarse[..self.depth].iter().map(|c| c.n)).collect()
    }

    /// Builds the hierarchy for `a`, reusing the storage of earlier builds.
    pub(crate) fn setup(&mut self, a: CsrView<'_>) -> Result<(), SetupError> {
        let Self { depth, coarse, transfer, pair_matrix, pair_transfer, matching, galerkin: scratch, .. } =
            self;
        *depth = 0;
        loop {
            // Storage for the level this pass may add, unless an earlier build left it.
            if coarse.len() == *depth {
                coarse.push(Csr::default());
                transfer.push(Transfer::default());
            }
            let (built, rest) = coarse.split_at_mut(*depth);
            let matrix = built.last().map_or(a, Csr::view);
            let n = matrix.n_rows;
            if n <= COARSEST {
                break;
            }
            let level = &mut transfer[*depth];
            if *depth == 0 {
                jacobi_setup(matrix, JACOBI_WEIGHT, &mut level.weighted_inverse_diagonal)?;
            } else {
                jacobi_setup_unsorted(matrix, JACOBI_WEIGHT, &mut level.weighted_inverse_diagonal)?;
            }
            // Two passes of pairwise matching: level → pairs → aggregates of about four.
            let first = *depth == 0;
            let pairs = match_pairs(matrix, first, &mut level.aggregate, matching);
            group_members(&level.aggregate, pairs, &mut level.member_ptr, &mut level.members);
            galerkin(matrix, level, pairs, pair_matrix, scratch);
            let n_coarse = match_pairs(pair_matrix.view(), false, &mut pair_transfer.aggregate, matching);
            if n_coarse == 0 || (n_coarse as f64) * MIN_REDUCTION > n as f64 {
                break;
            }
            // A_c = P₂ᵀ (P₁ᵀ A P₁) P₂: the second product runs on the smaller pair matrix.
            group_members(
                &pair_transfer.aggregate,
                n_coarse,
                &mut pair_transfer.member_ptr,
                &mut pair_transfer.members,
            );
            galerkin(pair_matrix.view(), pair_transfer, n_coarse, &mut rest[0], scratch);
            for agg in level.aggregate.iter_mut().filter(|agg| **agg != NONE) {
                *agg = pair_transfer.aggregate[*agg];
            }
            group_members(&level.aggregate, n_coarse, &mut level.member_ptr, &mut level.members);
            *depth += 1;
        }
        let depth = self.depth;
        let coarsest = if depth == 0 { a } else { self.coarse[depth - 1].view() };
        if coarsest.n_rows > 4 * COARSEST {
            // Coarsening stalled on a large level: a dense LU would cost too much, so that
            // level is smoothed instead (the cycle still converges, only more slowly).
            self.lu.clear();
            jacobi_setup_unsorted(coarsest, JACOBI_WEIGHT, &mut self.coarsest_smoother)?;
        } else {
            self.lu.factor(coarsest)?;
        }
        let levels = depth + 1;
        if self.compact.len() < levels {
            self.compact.resize_with(levels, CompactCsr::default);
            self.work.resize_with(levels, Work::default);
            self.work_pair.resize_with(levels, Work::default);
        }
        for k in 0..levels {
            let matrix = if k == 0 { a } else { self.coarse[k - 1].view() };
            self.compact[k].copy_from(matrix)?;
            self.work[k].size_for(matrix.n_rows);
            self.work_pair[k].size_for(matrix.n_rows);
        }
        for v in [&mut self.pair_rhs, &mut self.pair_result] {
            reserve_headroom(v, a.n_rows);
            v.resize(a.n_rows, [0.0; 2]);
        }
        Ok(())
    }

    /// z = B r, one W-cycle from z = 0 on the matrix the hierarchy was built from (its compact
    /// copy; `a` only has to be that matrix).
    pub(crate) fn apply(&mut self, a: CsrView<'_>, r: &[f64], z: &mut [f64]) {
        debug_assert_eq!(a.n_rows, self.compact.first().map_or(0, |c| c.n));
        let levels = self.levels();
        let coarsest = Coarsest { lu: &self.lu, smoother: &self.coarsest_smoother };
        cycle(
            &self.compact[..levels],
            &self.transfer[..self.depth],
            &mut self.work[..levels],
            coarsest,
            r.as_chunks().0,
            z.as_chunks_mut().0,
        );
    }

    /// (z₀, z₁) = (B r₀, B r₁): [`apply`](Self::apply) on two right-hand sides in one cycle,
    /// which reads each level's matrix once for both (the cycle is bound by that traffic).
    /// Equal bit for bit to two calls of `apply`.
    pub(crate) fn apply_pair(&mut self, a: CsrView<'_>, r: [&[f64]; 2], z: [&mut [f64]; 2]) {
        debug_assert_eq!(a.n_rows, self.compact.first().map_or(0, |c| c.n));
        let levels = self.levels();
        let coarsest = Coarsest { lu: &self.lu, smoother: &self.coarsest_smoother };
        let (rhs, result) = (&mut self.pair_rhs, &mut self.pair_result);
        rhs.par_iter_mut()
            .zip(r[0].par_iter().zip(r[1].par_iter()))
            .with_min_len(CHUNK)
            .for_each(|(pair, (r0, r1))| *pair = [*r0, *r1]);
        cycle(
            &self.compact[..levels],
            &self.transfer[..self.depth],
            &mut self.work_pair[..levels],
            coarsest,
            rhs,
            result,
        );
        let [z0, z1] = z;
        z0.par_iter_mut()
            .zip(z1.par_iter_mut())
            .zip(result.par_iter())
            .with_min_len(CHUNK)
            .for_each(|((z0, z1), pair)| [*z0, *z1] = *pair);
    }
}

/// Pairwise matching: writes each row's pair index into `aggregate` ([`NONE`] for rows left to
/// the smoother when `drop_dominant`) and returns the number of pairs (singletons included).
fn match_pairs(
    a: CsrView<'_>,
    drop_dominant: bool,
    aggregate: &mut Vec<usize>,
    scratch: &mut Matching,
) -> usize {
    let n = a.n_rows;
    let Matching { assigned, strongest } = scratch;
    aggregate.clear();
    reserve_headroom(aggregate, n);
    aggregate.resize(n, NONE);
    // Every entry of these two is written below.
    reserve_headroom(assigned, n);
    assigned.resize(n, false);
    reserve_headroom(strongest, n);
    strongest.resize(n, 0.0);
    // Strongest coupling of each row, max_j −a_ij; rows without off-diagonal coupling, or
    // dominant enough for the smoother alone, get no aggregate. Row by row and independent, so
    // parallel; only the matching below has to run in index order.
    strongest.par_iter_mut().zip(assigned.par_iter_mut()).enumerate().with_min_len(CHUNK / 8).for_each(
        |(i, (strongest, skip))| {
            let range = a.row_range(i);
            let (mut diagonal, mut off_sum, mut max) = (0.0, 0.0, 0.0_f64);
            for (&j, &v) in a.indices[range.clone()].iter().zip(&a.data[range]) {
                if j == i {
                    diagonal = v;
                } else {
                    off_sum += v.abs();
                    max = max.max(-v);
                }
            }
            *strongest = max;
            *skip = off_sum == 0.0 || (drop_dominant && diagonal >= DOMINANCE * off_sum);
        },
    );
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
    reserve_headroom(ptr, n_coarse + 1);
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
    reserve_headroom(members, ptr[n_coarse]);
    members.resize(ptr[n_coarse], 0);
    // ptr[I] is the fill position of unknown I, which leaves it at the start of I + 1; shifting
    // the pointers up by one afterwards restores the starts.
    for (i, &agg) in aggregate.iter().enumerate() {
        if agg != NONE {
            members[ptr[agg]] = i;
            ptr[agg] += 1;
        }
    }
    ptr.copy_within(0..n_coarse, 1);
    ptr[0] = 0;
}

/// Coarse rows summed by one task in [`galerkin`]: large enough that a task's overhead is
/// amortised, small enough to balance two threads on a 10⁴-particle level.
const GALERKIN_ROWS: usize = 256;

/// A_c = Pᵀ A P for the piecewise-constant P of `transfer`: (A_c)_IJ = Σ_{i∈I, j∈J} a_ij.
///
/// Blocks of [`GALERKIN_ROWS`] coarse rows are summed in parallel, each row by one task in
/// ascending member and column order, so the result does not depend on the thread count. A
/// row's columns are kept in the order they are first met, not sorted: the setup runs every step,
/// sorting every coarse row was a visible part of it, and nothing downstream needs the order
/// (the diagonal is found by a scan, see `jacobi_setup_unsorted`; the dense LU and the matching do
/// not care).
///
/// Each block writes into its own slot of `out`'s arrays, sized by an upper bound of its entries
/// (a coarse row has at most as many as its members' rows together, and at most `n_coarse`), and
/// the slots are then packed in order; so `out` and `scratch` are refilled in place, in parallel,
/// and `out` keeps room for that bound (about nnz(A) entries for the finest level's pairs).
fn galerkin(
    a: CsrView<'_>,
    transfer: &Transfer,
    n_coarse: usize,
    out: &mut Csr,
    scratch: &mut GalerkinScratch,
) {
    let n_blocks = n_coarse.div_ceil(GALERKIN_ROWS);
    let GalerkinScratch { slot_ptr, markers } = scratch;
    slot_ptr.clear();
    reserve_headroom(slot_ptr, n_blocks + 1);
    slot_ptr.resize(n_blocks + 1, 0);
    slot_ptr[1..].par_iter_mut().enumerate().for_each(|(block, room)| {
        *room = block_rows(block, n_coarse)
            .map(|row| {
                let members = &transfer.members[transfer.member_ptr[row]..transfer.member_ptr[row + 1]];
                members.iter().map(|&i| a.row_range(i).len()).sum::<usize>().min(n_coarse)
            })
            .sum();
    });
    for k in 0..n_blocks {
        slot_ptr[k + 1] += slot_ptr[k];
    }
    let room = slot_ptr[n_blocks];
    // Markers all NONE, long enough for this product: entries past `n_coarse` are never set.
    let threads = rayon::current_num_threads();
    if markers.len() < threads {
        markers.resize_with(threads, Mutex::default);
    }
    for marker in markers.iter_mut() {
        let marker = marker.get_mut().unwrap_or_else(PoisonError::into_inner);
        if marker.len() < n_coarse {
            reserve_headroom(marker, n_coarse);
            marker.resize(n_coarse, NONE);
        }
    }
    out.n = n_coarse;
    out.indptr.clear();
    reserve_headroom(&mut out.indptr, n_coarse + 1);
    out.indptr.resize(n_coarse + 1, 0);
    reserve_headroom(&mut out.indices, room);
    out.indices.resize(room, 0);
    reserve_headroom(&mut out.data, room);
    out.data.resize(room, 0.0);
    if n_blocks > 0 {
        let product = Product { a, transfer, n_coarse, slot_ptr, markers };
        sum_blocks(&product, 0..n_blocks, &mut out.indptr[1..], &mut out.indices, &mut out.data);
    }
    // Pack the slots in block order; `indptr[row + 1]` holds the row's length until then.
    let mut end = 0;
    for (block, &start) in slot_ptr[..n_blocks].iter().enumerate() {
        let mut len = 0;
        for row in block_rows(block, n_coarse) {
            len += out.indptr[row + 1];
            out.indptr[row + 1] = end + len;
        }
        out.indices.copy_within(start..start + len, end);
        out.data.copy_within(start..start + len, end);
        end += len;
    }
    out.indices.truncate(end);
    out.data.truncate(end);
}

/// The coarse rows of block `block` of a product with `n_coarse` rows.
fn block_rows(block: usize, n_coarse: usize) -> Range<usize> {
    block * GALERKIN_ROWS..((block + 1) * GALERKIN_ROWS).min(n_coarse)
}

/// What every block of a [`galerkin`] product reads.
struct Product<'a> {
    /// The fine matrix.
    a: CsrView<'a>,
    /// Its aggregates.
    transfer: &'a Transfer,
    /// Rows of the product.
    n_coarse: usize,
    /// Where each block's slot starts.
    slot_ptr: &'a [usize],
    /// The marker arrays, one per thread.
    markers: &'a [Mutex<Vec<usize>>],
}

/// Sums the blocks `blocks` into their slots `indices` and `data` (starting at the first block's
/// slot) and their rows' lengths into `lengths`, halving the range with `rayon::join`.
fn sum_blocks(
    p: &Product<'_>,
    blocks: Range<usize>,
    lengths: &mut [usize],
    indices: &mut [usize],
    data: &mut [f64],
) {
    if blocks.len() == 1 {
        sum_block(p, blocks.start, lengths, indices, data);
        return;
    }
    let mid = blocks.start + blocks.len() / 2;
    let (lengths_left, lengths_right) = lengths.split_at_mut((mid - blocks.start) * GALERKIN_ROWS);
    let cut = p.slot_ptr[mid] - p.slot_ptr[blocks.start];
    let (indices_left, indices_right) = indices.split_at_mut(cut);
    let (data_left, data_right) = data.split_at_mut(cut);
    rayon::join(
        || sum_blocks(p, blocks.start..mid, lengths_left, indices_left, data_left),
        || sum_blocks(p, mid..blocks.end, lengths_right, indices_right, data_right),
    );
}

/// Sums the coarse rows of one block into its slot, with the marker array of the running thread.
fn sum_block(p: &Product<'_>, block: usize, lengths: &mut [usize], indices: &mut [usize], data: &mut [f64]) {
    let (a, transfer) = (p.a, p.transfer);
    let slot = rayon::current_thread_index().unwrap_or(0) % p.markers.len();
    let mut marker = p.markers[slot].lock().unwrap_or_else(PoisonError::into_inner);
    let mut len = 0;
    for (coarse_row, length) in block_rows(block, p.n_coarse).zip(lengths) {
        let row_start = len;
        let members = &transfer.members[transfer.member_ptr[coarse_row]..transfer.member_ptr[coarse_row + 1]];
        for &i in members {
            let range = a.row_range(i);
            for (&j, &v) in a.indices[range.clone()].iter().zip(&a.data[range]) {
                let col = transfer.aggregate[j];
                if col == NONE {
                    continue;
                }
                if marker[col] == NONE {
                    marker[col] = len;
                    indices[len] = col;
                    data[len] = 0.0;
                    len += 1;
                }
                data[marker[col]] += v;
            }
        }
        for &col in &indices[row_start..len] {
            marker[col] = NONE;
        }
        *length = len - row_start;
    }
}

/// The coarsest level's solver: its LU, or a Jacobi smoother when it could not be factored.
#[derive(Clone, Copy)]
struct Coarsest<'a> {
    lu: &'a DenseLu,
    smoother: &'a [f64],
}

/// x = B_k b for level k (`levels[0]`), recursing to the coarser levels, for K interleaved
/// right-hand sides; each one follows exactly the arithmetic of a cycle on it alone.
fn cycle<const K: usize>(
    levels: &[CompactCsr],
    transfer: &[Transfer],
    work: &mut [Work<K>],
    coarsest: Coarsest<'_>,
    b: &[[f64; K]],
    x: &mut [[f64; K]],
) {
    let a = levels[0].view();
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
        *xi = bi.map(|bi| wi * bi);
    });
    residuals_interleaved(a, b, x, &mut here.r);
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
        residuals_interleaved(levels[1].view(), &bc, &xc, &mut r2);
        cycle(&levels[1..], coarser, below, coarsest, &r2, &mut d);
        xc.par_iter_mut().zip(d.par_iter()).with_min_len(CHUNK).for_each(|(xi, di)| {
            for (xi, di) in xi.iter_mut().zip(di) {
                *xi += di;
            }
        });
        let next = &mut below[0];
        next.r2 = r2;
        next.d = d;
    }
    // Prolongation: x += P x_c.
    x.par_iter_mut().zip(this.aggregate.par_iter()).with_min_len(CHUNK).for_each(|(xi, &agg)| {
        if agg != NONE {
            for (xi, xc) in xi.iter_mut().zip(&xc[agg]) {
                *xi += xc;
            }
        }
    });
    let next = &mut below[0];
    next.b = bc;
    next.x = xc;
    // Post-smoothing: x += ω D⁻¹ (b − A x).
    residuals_interleaved(a, b, x, &mut here.r);
    x.par_iter_mut().zip(here.r.par_iter()).zip(w.par_iter()).with_min_len(CHUNK).for_each(
        |((xi, ri), wi)| {
            for (xi, ri) in xi.iter_mut().zip(ri) {
                *xi += wi * ri;
            }
        },
    );
}

/// b_c = Pᵀ r: the sum of r over each aggregate's members.
fn restrict<const K: usize>(transfer: &Transfer, r: &[[f64; K]], bc: &mut [[f64; K]]) {
    bc.par_iter_mut().enumerate().with_min_len(CHUNK / 4).for_each(|(k, bk)| {
        let members = &transfer.members[transfer.member_ptr[k]..transfer.member_ptr[k + 1]];
        *bk = std::array::from_fn(|c| members.iter().map(|&i| r[i][c]).sum());
    });
}

/// `sweeps` damped-Jacobi sweeps on A x = b from x = 0.
fn smooth_from_zero<const K: usize>(
    w: &[f64],
    a: CsrView<'_, u32, f32>,
    b: &[[f64; K]],
    x: &mut [[f64; K]],
    r: &mut [[f64; K]],
    sweeps: usize,
) {
    x.fill([0.0; K]);
    for _ in 0..sweeps {
        residuals_interleaved(a, b, x, r);
        for ((xi, ri), wi) in x.iter_mut().zip(r.iter()).zip(w) {
            for (xi, ri) in xi.iter_mut().zip(ri) {
                *xi += wi * ri;
            }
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
        reserve_headroom(&mut self.lu, n * n);
        self.lu.resize(n * n, 0.0);
        for i in 0..n {
            for p in a.row_range(i) {
                self.lu[i * n + a.indices[p]] = a.data[p];
            }
        }
        self.perm.clear();
        reserve_headroom(&mut self.perm, n);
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

    /// Solves for K interleaved right-hand sides, each exactly as it would be alone.
    fn solve<const K: usize>(&self, b: &[[f64; K]], x: &mut [[f64; K]]) {
        let n = self.n;
        for k in 0..n {
            let row = &self.lu[k * n..k * n + k];
            x[k] = std::array::from_fn(|c| {
                b[self.perm[k]][c] - row.iter().zip(&x[..k]).map(|(l, xc)| l * xc[c]).sum::<f64>()
            });
        }
        for k in (0..n).rev() {
            let row = &self.lu[k * n + k + 1..(k + 1) * n];
            x[k] = std::array::from_fn(|c| {
                let sum: f64 = row.iter().zip(&x[k + 1..]).map(|(u, xc)| u * xc[c]).sum();
                (x[k][c] - sum) / self.lu[k * n + k]
            });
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
        let pairs = match_pairs(a, true, &mut transfer.aggregate, &mut Matching::default());
        assert!(pairs > GALERKIN_ROWS, "{pairs} pairs fit one block");
        group_members(&transfer.aggregate, pairs, &mut transfer.member_ptr, &mut transfer.members);
        let mut coarse = Csr::default();
        galerkin(a, &transfer, pairs, &mut coarse, &mut GalerkinScratch::default());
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
        let mut x = [[0.0; 1]; 3];
        lu.solve(b.as_chunks().0, &mut x);
        for k in 0..3 {
            assert!((x[k][0] - x_true[k]).abs() < 1e-14, "{x:?}");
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
