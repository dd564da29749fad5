//! Sparse matrices over the fluid particles, assembled straight from the neighbour lists: the
//! pattern of row i is its fluid neighbours plus the diagonal, in ascending column order, so the
//! pressure and the implicit viscous systems share one assembler and differ only in their
//! weights. Rows are filled in parallel, each by one task, so the result does not depend on the
//! thread count.

use rayon::prelude::*;
use tripsph_operators::{Discretisation, reserve_headroom, split_rows_mut};
use tripsph_sparse::CsMat;

/// Writes the off-diagonal entries of one row in neighbour order and puts the diagonal in its
/// sorted place. A pinned row keeps only its diagonal: its pushes are dropped.
pub(crate) struct RowWriter<'a> {
    row: usize,
    indices: &'a mut [usize],
    values: &'a mut [f64],
    out: usize,
    diagonal_slot: Option<usize>,
    pinned: bool,
}

impl RowWriter<'_> {
    /// Adds entry (row, j) with a value; `j` must ascend across calls and be a fluid index.
    #[inline]
    pub(crate) fn push(&mut self, j: usize, value: f64) {
        if self.pinned {
            return;
        }
        if self.diagonal_slot.is_none() && j > self.row {
            self.diagonal_slot = Some(self.out);
            self.out += 1;
        }
        self.indices[self.out] = j;
        self.values[self.out] = value;
        self.out += 1;
    }

    fn finish(self, diagonal: f64) {
        let d = if self.pinned { 0 } else { self.diagonal_slot.unwrap_or(self.out) };
        self.indices[d] = self.row;
        self.values[d] = if self.pinned { 1.0 } else { diagonal };
    }
}

/// The storage of an assembled matrix, kept between steps: [`fluid_matrix_into`] builds the
/// matrix out of it and [`CsrStorage::recycle`] takes it back once the solve is done.
#[derive(Debug, Default)]
pub(crate) struct CsrStorage {
    indptr: Vec<usize>,
    indices: Vec<usize>,
    values: Vec<f64>,
}

impl CsrStorage {
    /// Takes back the storage of a matrix built by [`fluid_matrix_into`].
    pub(crate) fn recycle(&mut self, matrix: CsMat<f64>) {
        let (indptr, indices, values) = matrix.into_raw_storage();
        *self = Self { indptr, indices, values };
    }
}

/// Assembles the n_fluid × n_fluid matrix out of `storage` and one right-hand-side value of
/// type `R` per row into `rhs`, reusing both: the matrix takes the storage's vectors (give them
/// back with [`CsrStorage::recycle`]). `fill(i, writer)` pushes the fluid off-diagonals of row
/// i and returns (diagonal, rhs); the `pinned` row becomes the identity (its `fill` still runs,
/// so its right-hand side is computed).
pub(crate) fn fluid_matrix_into<R: Send + Default + Clone>(
    disc: &Discretisation<'_>,
    pinned: Option<usize>,
    fill: impl Fn(usize, &mut RowWriter<'_>) -> (f64, R) + Sync,
    storage: &mut CsrStorage,
    rhs: &mut Vec<R>,
) -> CsMat<f64> {
    let n = disc.n_updated;
    let lists = disc.neighbors;
    let CsrStorage { indptr, indices, values } = storage;
    let (mut indptr, mut indices, mut values) =
        (std::mem::take(indptr), std::mem::take(indices), std::mem::take(values));
    indptr.clear();
    indptr.reserve(n + 1);
    indptr.push(0usize);
    for i in 0..n {
        let fluid = lists.neighbors(i).partition_point(|&j| (j as usize) < n);
        indptr.push(indptr[i] + if Some(i) == pinned { 1 } else { fluid + 1 });
    }
    let nnz = indptr[n];
    reserve_headroom(&mut indices, nnz);
    reserve_headroom(&mut values, nnz);
    indices.resize(nnz, 0);
    values.resize(nnz, 0.0);
    rhs.clear();
    rhs.resize(n, R::default());
    split_rows_mut(&mut indices, &indptr)
        .zip(split_rows_mut(&mut values, &indptr))
        .zip(rhs.par_iter_mut())
        .enumerate()
        .for_each(|(i, ((indices, values), r))| {
            let mut writer =
                RowWriter { row: i, indices, values, out: 0, diagonal_slot: None, pinned: Some(i) == pinned };
            let (diagonal, value) = fill(i, &mut writer);
            writer.finish(diagonal);
            *r = value;
        });
    CsMat::new((n, n), indptr, indices, values)
}
