//! Deterministic parallel kernels: sparse matrix–vector product, dot products, norms and the
//! vector updates the Krylov methods are made of.
//!
//! Element-wise updates and SpMV rows are independent, so rayon may schedule them however it
//! likes. Reductions are where thread count could leak into the result, because floating-point
//! addition is not associative. They therefore split the vectors at fixed chunk boundaries
//! ([`CHUNK`] entries) and combine the chunk sums in a binary tree whose shape depends only on
//! the vector length: each chunk is summed sequentially (with four fixed lanes so the compiler
//! can vectorise), and the tree is walked with `rayon::join`. The result is bit-identical for
//! any number of threads, and pairwise combination is also more accurate than one long running
//! sum.

use std::borrow::Cow;
use std::ops::Range;

use rayon::prelude::*;
use sprs::CsMat;

/// Length of the fixed chunks that reductions are split into; chosen so a chunk of two vectors
/// (64 KiB) stays in L2 cache and the tree has few levels.
pub(crate) const CHUNK: usize = 4096;

/// Rows per rayon task in SpMV: enough that task overhead is negligible at 5–50 nonzeros a row.
const SPMV_ROWS: usize = 512;

/// A column index as stored: `usize` in the caller's matrices, `u32` in the compact copies the
/// multigrid cycle reads (a third fewer bytes per entry).
pub(crate) trait Column: Copy + Send + Sync {
    /// The index as a `usize`.
    fn at(self) -> usize;
}

impl Column for usize {
    #[inline]
    fn at(self) -> usize {
        self
    }
}

impl Column for u32 {
    #[inline]
    fn at(self) -> usize {
        self as usize
    }
}

/// A stored matrix value: `f64`, or `f32` in the multigrid cycle's compact copies; every sum is
/// formed in `f64`.
pub(crate) trait Value: Copy + Send + Sync {
    /// The value as an `f64`.
    fn get(self) -> f64;
}

impl Value for f64 {
    #[inline]
    fn get(self) -> f64 {
        self
    }
}

impl Value for f32 {
    #[inline]
    fn get(self) -> f64 {
        f64::from(self)
    }
}

/// A CSR matrix as borrowed arrays, with the row pointer rebased to start at zero.
#[derive(Debug)]
pub(crate) struct CsrView<'a, C = usize, V = f64> {
    /// Number of rows.
    pub n_rows: usize,
    /// Number of columns.
    pub n_cols: usize,
    /// Row pointer, `n_rows + 1` entries, `indptr[0] == 0`.
    pub indptr: &'a [usize],
    /// Column index of each stored entry, sorted within a row.
    pub indices: &'a [C],
    /// Value of each stored entry.
    pub data: &'a [V],
}

impl<C, V> Clone for CsrView<'_, C, V> {
    fn clone(&self) -> Self {
        *self
    }
}

impl<C, V> Copy for CsrView<'_, C, V> {}

impl<C, V> CsrView<'_, C, V> {
    /// Entry range of row `i` in `indices` and `data`.
    #[inline]
    pub fn row_range(&self, i: usize) -> Range<usize> {
        self.indptr[i]..self.indptr[i + 1]
    }
}

/// The rebased row pointer and entry arrays of a CSR matrix.
///
/// sprs may store the row pointer with an offset (for example after slicing outer dimensions);
/// the kernels want it to start at zero, which costs a copy only in that rare case.
pub(crate) fn csr_parts(a: &CsMat<f64>) -> (Cow<'_, [usize]>, &[usize], &[f64]) {
    let raw: &[usize] = a.indptr().into_raw_storage();
    let start = raw.first().copied().unwrap_or(0);
    let end = raw.last().copied().unwrap_or(0);
    let indptr =
        if start == 0 { Cow::Borrowed(raw) } else { Cow::Owned(raw.iter().map(|&p| p - start).collect()) };
    (indptr, &a.indices()[start..end], &a.data()[start..end])
}

/// Runs `f` on a zero-based CSR view of `a`; a CSC matrix is converted first, which allocates.
pub(crate) fn with_csr_view<R>(a: &CsMat<f64>, f: impl FnOnce(CsrView<'_>) -> R) -> R {
    let converted;
    let a = if a.is_csr() {
        a
    } else {
        converted = a.to_csr();
        &converted
    };
    let (indptr, indices, data) = csr_parts(a);
    f(CsrView { n_rows: a.rows(), n_cols: a.cols(), indptr: &indptr, indices, data })
}

/// y = A x for a CSR view, parallel over blocks of rows.
pub(crate) fn spmv_view(a: CsrView<'_>, x: &[f64], y: &mut [f64]) {
    debug_assert_eq!(x.len(), a.n_cols);
    debug_assert_eq!(y.len(), a.n_rows);
    y.par_chunks_mut(SPMV_ROWS).enumerate().for_each(|(block, ys)| {
        let first = block * SPMV_ROWS;
        for (k, yi) in ys.iter_mut().enumerate() {
            *yi = row_dot(a, first + k, x);
        }
    });
}

/// r = b − A x, parallel over blocks of rows.
pub(crate) fn residual_view<C: Column, V: Value>(a: CsrView<'_, C, V>, b: &[f64], x: &[f64], r: &mut [f64]) {
    debug_assert_eq!(b.len(), a.n_rows);
    r.par_chunks_mut(SPMV_ROWS).zip(b.par_chunks(SPMV_ROWS)).enumerate().for_each(|(block, (rs, bs))| {
        let first = block * SPMV_ROWS;
        for (k, (ri, &bi)) in rs.iter_mut().zip(bs).enumerate() {
            *ri = bi - row_dot(a, first + k, x);
        }
    });
}

/// Σ_j a_ij x_j over the stored entries of row `i`: whole groups of four entries go to four
/// lanes, the remainder to a fifth sum, combined in a fixed order.
#[inline]
fn row_dot<C: Column, V: Value>(a: CsrView<'_, C, V>, i: usize, x: &[f64]) -> f64 {
    let [d] = row_dots(a, i, [x]);
    d
}

/// [`row_dot`] for K vectors at once, reading the row's entries once; each vector's sum is
/// formed exactly as `row_dot` forms it.
#[inline]
fn row_dots<C: Column, V: Value, const K: usize>(a: CsrView<'_, C, V>, i: usize, x: [&[f64]; K]) -> [f64; K] {
    row_dots_with(a, i, |j, k| x[k][j])
}

/// Σ_j a_ij x_k(j) for k < K over the stored entries of row `i`, with `x(j, k)` the k-th
/// vector's value at column j: whole groups of four entries go to four lanes per vector, the
/// remainder to a fifth sum, combined in a fixed order, so every way of storing the vectors
/// gives the same sums bit for bit.
#[inline]
fn row_dots_with<C: Column, V: Value, const K: usize>(
    a: CsrView<'_, C, V>,
    i: usize,
    x: impl Fn(usize, usize) -> f64,
) -> [f64; K] {
    let range = a.row_range(i);
    let (indices, data) = (&a.indices[range.clone()], &a.data[range]);
    // Four independent partial sums: one running sum would serialise every row on the
    // floating-point add latency (rows hold about 50 entries in the SPH pressure matrix).
    let mut lanes = [[0.0; 4]; K];
    let mut index_chunks = indices.chunks_exact(4);
    let mut data_chunks = data.chunks_exact(4);
    for (js, vs) in index_chunks.by_ref().zip(data_chunks.by_ref()) {
        for lane in 0..4 {
            let (v, j) = (vs[lane].get(), js[lane].at());
            for (k, lanes) in lanes.iter_mut().enumerate() {
                lanes[lane] += v * x(j, k);
            }
        }
    }
    let (rest_j, rest_v) = (index_chunks.remainder(), data_chunks.remainder());
    std::array::from_fn(|k| {
        let tail: f64 = rest_j.iter().zip(rest_v).map(|(&j, &v)| v.get() * x(j.at(), k)).sum();
        let l = &lanes[k];
        (l[0] + l[1]) + (l[2] + l[3]) + tail
    })
}

/// r = b − A x for K interleaved vectors (entry i holds the K values of row i), parallel over
/// blocks of rows: A's entries are read once for all K, and each vector's residual is formed
/// exactly as [`residual_view`] forms it.
pub(crate) fn residuals_interleaved<C: Column, V: Value, const K: usize>(
    a: CsrView<'_, C, V>,
    b: &[[f64; K]],
    x: &[[f64; K]],
    r: &mut [[f64; K]],
) {
    debug_assert_eq!(b.len(), a.n_rows);
    debug_assert_eq!(x.len(), a.n_cols);
    r.par_chunks_mut(SPMV_ROWS).zip(b.par_chunks(SPMV_ROWS)).enumerate().for_each(|(block, (rs, bs))| {
        let first = block * SPMV_ROWS;
        for (k, (ri, bi)) in rs.iter_mut().zip(bs).enumerate() {
            // The K values a column points at are adjacent: one gather serves them all.
            let dots: [f64; K] = row_dots_with(a, first + k, |j, c| x[j][c]);
            *ri = std::array::from_fn(|c| bi[c] - dots[c]);
        }
    });
}

/// (y₀, y₁) = (A x₀, A x₁) in one pass over A, parallel over blocks of rows; equal bit for bit
/// to two calls of [`spmv_view`].
pub(crate) fn spmv_pair_view(a: CsrView<'_>, x: [&[f64]; 2], y: [&mut [f64]; 2]) {
    let [y0, y1] = y;
    debug_assert!(x.iter().all(|x| x.len() == a.n_cols));
    debug_assert!(y0.len() == a.n_rows && y1.len() == a.n_rows);
    y0.par_chunks_mut(SPMV_ROWS).zip(y1.par_chunks_mut(SPMV_ROWS)).enumerate().for_each(
        |(block, (c0, c1))| {
            let first = block * SPMV_ROWS;
            for (k, (e0, e1)) in c0.iter_mut().zip(c1.iter_mut()).enumerate() {
                [*e0, *e1] = row_dots(a, first + k, x);
            }
        },
    );
}

/// y = A x for a CSR matrix, parallel over rows.
///
/// Each row is summed by one task in four fixed lanes over its storage order, so the result
/// does not depend on the number of threads. A CSC matrix is accepted but converted to CSR first, which allocates.
///
/// # Panics
/// If `x.len() != a.cols()` or `y.len() != a.rows()`.
pub fn spmv(a: &CsMat<f64>, x: &[f64], y: &mut [f64]) {
    assert_eq!(x.len(), a.cols(), "spmv: x has the wrong length");
    assert_eq!(y.len(), a.rows(), "spmv: y has the wrong length");
    with_csr_view(a, |view| spmv_view(view, x, y));
}

/// Deterministic parallel dot product Σ a_i b_i.
///
/// The vectors are cut into chunks of 4096 entries at fixed positions; chunk sums are combined
/// pairwise in a tree that depends only on the length, so the result is bit-identical for any
/// rayon thread count.
///
/// # Panics
/// If the lengths differ.
pub fn dot(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len(), "dot: lengths differ");
    tree_sum((a, b), &|(a, b): (&[f64], &[f64])| local_dot(a, b))
}

/// Deterministic parallel Euclidean norm ‖a‖₂ = √(a·a), with the same chunking as [`dot`].
pub fn norm2(a: &[f64]) -> f64 {
    tree_sum(a, &|a: &[f64]| local_dot(a, a)).sqrt()
}

/// Sequential dot product of one chunk, with four interleaved accumulators in a fixed order.
#[inline]
fn local_dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0_f64; 4];
    let mut a4 = a.chunks_exact(4);
    let mut b4 = b.chunks_exact(4);
    for (x, y) in (&mut a4).zip(&mut b4) {
        for lane in 0..4 {
            acc[lane] += x[lane] * y[lane];
        }
    }
    let tail: f64 = a4.remainder().iter().zip(b4.remainder()).map(|(x, y)| x * y).sum();
    ((acc[0] + acc[1]) + (acc[2] + acc[3])) + tail
}

/// Something that can be cut at an index into two independent halves: slices, index ranges and
/// tuples of them (all of the same length).
pub(crate) trait Split: Sized + Send {
    /// Number of entries.
    fn split_len(&self) -> usize;
    /// The first `mid` entries and the rest.
    fn split_at_index(self, mid: usize) -> (Self, Self);
}

impl Split for &[f64] {
    fn split_len(&self) -> usize {
        self.len()
    }
    fn split_at_index(self, mid: usize) -> (Self, Self) {
        self.split_at(mid)
    }
}

impl Split for &mut [f64] {
    fn split_len(&self) -> usize {
        self.len()
    }
    fn split_at_index(self, mid: usize) -> (Self, Self) {
        self.split_at_mut(mid)
    }
}

impl Split for Range<usize> {
    fn split_len(&self) -> usize {
        self.end - self.start
    }
    fn split_at_index(self, mid: usize) -> (Self, Self) {
        let cut = self.start + mid;
        (self.start..cut, cut..self.end)
    }
}

impl<A: Split, B: Split> Split for (A, B) {
    fn split_len(&self) -> usize {
        debug_assert_eq!(self.0.split_len(), self.1.split_len());
        self.0.split_len()
    }
    fn split_at_index(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at_index(mid);
        let (b0, b1) = self.1.split_at_index(mid);
        ((a0, b0), (a1, b1))
    }
}

impl<A: Split, B: Split, C: Split> Split for (A, B, C) {
    fn split_len(&self) -> usize {
        debug_assert_eq!(self.0.split_len(), self.1.split_len());
        debug_assert_eq!(self.0.split_len(), self.2.split_len());
        self.0.split_len()
    }
    fn split_at_index(self, mid: usize) -> (Self, Self) {
        let (a0, a1) = self.0.split_at_index(mid);
        let (b0, b1) = self.1.split_at_index(mid);
        let (c0, c1) = self.2.split_at_index(mid);
        ((a0, b0, c0), (a1, b1, c1))
    }
}

/// Applies `chunk_sum` to fixed [`CHUNK`]-sized pieces of `data` and adds the results in a
/// tree fixed by the length alone, in parallel.
pub(crate) fn tree_sum<S, F>(data: S, chunk_sum: &F) -> f64
where
    S: Split,
    F: Fn(S) -> f64 + Sync,
{
    let len = data.split_len();
    if len <= CHUNK {
        return chunk_sum(data);
    }
    // Cut on a chunk boundary, so every leaf is a whole chunk except possibly the last.
    let mid = len.div_ceil(CHUNK) / 2 * CHUNK;
    let (left, right) = data.split_at_index(mid);
    let (l, r) = rayon::join(|| tree_sum(left, chunk_sum), || tree_sum(right, chunk_sum));
    l + r
}

/// Parallel element-wise update over fixed chunks (no reduction, so the order is irrelevant).
pub(crate) fn for_each_chunk<S, F>(data: S, f: &F)
where
    S: Split,
    F: Fn(S) + Sync,
{
    let len = data.split_len();
    if len <= CHUNK {
        f(data);
        return;
    }
    let mid = len.div_ceil(CHUNK) / 2 * CHUNK;
    let (left, right) = data.split_at_index(mid);
    rayon::join(|| for_each_chunk(left, f), || for_each_chunk(right, f));
}

/// y ← y + α x.
pub(crate) fn axpy(alpha: f64, x: &[f64], y: &mut [f64]) {
    for_each_chunk((y, x), &|(y, x): (&mut [f64], &[f64])| {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += alpha * xi;
        }
    });
}

/// y ← x + β y (the CG search-direction update p ← z + β p).
pub(crate) fn xpby(x: &[f64], beta: f64, y: &mut [f64]) {
    for_each_chunk((y, x), &|(y, x): (&mut [f64], &[f64])| {
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi = xi + beta * *yi;
        }
    });
}

/// z ← x + α y, returning ‖z‖² (BiCGSTAB's s = r − α v and r = s − ω t, fused with the norm the
/// convergence test needs).
pub(crate) fn waxpy_norm2(x: &[f64], alpha: f64, y: &[f64], z: &mut [f64]) -> f64 {
    tree_sum((z, x, y), &|(z, x, y): (&mut [f64], &[f64], &[f64])| {
        let mut sum = 0.0;
        for ((zi, xi), yi) in z.iter_mut().zip(x).zip(y) {
            *zi = xi + alpha * yi;
            sum += *zi * *zi;
        }
        sum
    })
}

/// y ← y + α x, returning ‖y‖² (CG's r ← r − α A p fused with the norm of the new residual).
pub(crate) fn axpy_norm2(alpha: f64, x: &[f64], y: &mut [f64]) -> f64 {
    tree_sum((y, x), &|(y, x): (&mut [f64], &[f64])| {
        let mut sum = 0.0;
        for (yi, xi) in y.iter_mut().zip(x) {
            *yi += alpha * xi;
            sum += *yi * *yi;
        }
        sum
    })
}

/// x ← x + α p + ω s (BiCGSTAB's solution update, right-preconditioned directions).
pub(crate) fn axpby_into(alpha: f64, p: &[f64], omega: f64, s: &[f64], x: &mut [f64]) {
    for_each_chunk((x, p, s), &|(x, p, s): (&mut [f64], &[f64], &[f64])| {
        for ((xi, pi), si) in x.iter_mut().zip(p).zip(s) {
            *xi += alpha * pi + omega * si;
        }
    });
}

/// p ← r + β (p − ω v) (BiCGSTAB's search-direction update).
pub(crate) fn bicgstab_direction(r: &[f64], beta: f64, omega: f64, v: &[f64], p: &mut [f64]) {
    for_each_chunk((p, r, v), &|(p, r, v): (&mut [f64], &[f64], &[f64])| {
        for ((pi, ri), vi) in p.iter_mut().zip(r).zip(v) {
            *pi = ri + beta * (*pi - omega * vi);
        }
    });
}

/// Copies `src` into `dst` in parallel.
pub(crate) fn copy(src: &[f64], dst: &mut [f64]) {
    for_each_chunk((dst, src), &|(d, s): (&mut [f64], &[f64])| {
        d.copy_from_slice(s);
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wiggle(n: usize) -> Vec<f64> {
        (0..n).map(|i| ((i * 7919) % 1013) as f64 / 97.0 - 5.0).collect()
    }

    #[test]
    fn tree_sum_matches_a_plain_sum_within_rounding() {
        for n in [0, 1, 5, CHUNK - 1, CHUNK, CHUNK + 1, 3 * CHUNK + 17, 10 * CHUNK] {
            let a = wiggle(n);
            let b: Vec<f64> = a.iter().map(|v| v * 0.5 + 1.0).collect();
            let plain: f64 = a.iter().zip(&b).map(|(x, y)| x * y).sum();
            let scale: f64 = a.iter().zip(&b).map(|(x, y)| (x * y).abs()).sum();
            assert!((dot(&a, &b) - plain).abs() <= 1e-13 * scale.max(1.0), "n = {n}");
        }
    }

    #[test]
    fn range_split_covers_every_index_once() {
        let n = 5 * CHUNK + 3;
        let hits = std::sync::atomic::AtomicUsize::new(0);
        let total = tree_sum(0..n, &|r: Range<usize>| {
            hits.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            r.map(|i| i as f64).sum()
        });
        assert_eq!(total, (n * (n - 1) / 2) as f64);
        assert_eq!(hits.into_inner(), n.div_ceil(CHUNK));
    }

    #[test]
    fn fused_update_returns_the_norm_of_its_output() {
        let x = wiggle(2 * CHUNK + 9);
        let y: Vec<f64> = x.iter().map(|v| v.sin()).collect();
        let mut z = vec![0.0; x.len()];
        let nn = waxpy_norm2(&x, -0.25, &y, &mut z);
        for i in 0..x.len() {
            assert_eq!(z[i], x[i] - 0.25 * y[i]);
        }
        assert!((nn - dot(&z, &z)).abs() <= 1e-12 * nn);
    }
}
