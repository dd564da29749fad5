//! Preconditioners M ≈ A for the Krylov methods: Jacobi (M = diag A), ILU(0) (M = L U with
//! L and U restricted to the sparsity pattern of A) and aggregation AMG ([`super::amg`]).
//!
//! Both keep their storage between solves: a time-stepping code refactors every step on a
//! matrix of about the same size, and the vectors are reused rather than reallocated. The
//! ILU(0) factor shares the pattern of A, so only the values (one per stored entry) and the
//! position of each row's diagonal are stored; the pattern is read from A itself when the
//! factor is applied, and the caller must apply it with the same matrix it was built from.

use rayon::prelude::*;

use super::parallel::{CHUNK, CsrView};
use super::{Preconditioner, reserve_headroom};

/// Why a preconditioner could not be built.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum SetupError {
    /// A zero (or missing) diagonal entry or ILU(0) pivot in this row.
    ZeroPivot,
    /// A NaN or infinite pivot: the matrix holds non-finite values.
    NonFinite,
    /// More unknowns than the multigrid cycle's 32-bit column indices can address.
    TooLarge,
}

/// Storage for whichever preconditioner the parameters ask for.
#[derive(Debug, Default)]
pub(crate) struct PreconditionerStorage {
    /// 1 / a_ii, for Jacobi.
    inverse_diagonal: Vec<f64>,
    /// ILU(0) factor, for `Ilu0`.
    ilu: Ilu0,
    /// Multigrid hierarchy, for `Amg`.
    amg: super::amg::Amg,
    /// What `Auto` chose at the last setup.
    chosen: Option<Preconditioner>,
}

impl PreconditionerStorage {
    /// Builds the preconditioner `kind` for `a`, reusing storage from earlier solves.
    pub(crate) fn setup(&mut self, kind: Preconditioner, a: CsrView<'_>) -> Result<(), SetupError> {
        self.chosen = None;
        match kind {
            Preconditioner::None => Ok(()),
            Preconditioner::Jacobi => jacobi_setup(a, 1.0, &mut self.inverse_diagonal),
            Preconditioner::Ilu0 => self.ilu.factor(a),
            Preconditioner::Amg => self.amg.setup(a),
            Preconditioner::Auto => {
                let choice = if jacobi_condition_bound(a) <= super::AUTO_JACOBI_KAPPA {
                    Preconditioner::Jacobi
                } else {
                    Preconditioner::Amg
                };
                self.setup(choice, a)?;
                self.chosen = Some(choice);
                Ok(())
            }
        }
    }

    /// The preconditioner the last setup built: `kind` itself, or what `Auto` chose.
    pub(crate) fn resolved(&self, kind: Preconditioner) -> Preconditioner {
        match kind {
            Preconditioner::Auto => self.chosen.unwrap_or(Preconditioner::Jacobi),
            other => other,
        }
    }

    /// z = M⁻¹ r for the preconditioner last built by [`setup`](Self::setup) with the same `a`.
    pub(crate) fn apply(&mut self, kind: Preconditioner, a: CsrView<'_>, r: &[f64], z: &mut [f64]) {
        match self.resolved(kind) {
            Preconditioner::None => super::parallel::copy(r, z),
            Preconditioner::Jacobi => {
                z.par_iter_mut()
                    .zip(r.par_iter())
                    .zip(self.inverse_diagonal.par_iter())
                    .with_min_len(CHUNK)
                    .for_each(|((zi, ri), di)| *zi = ri * di);
            }
            Preconditioner::Ilu0 => self.ilu.solve(a, r, z),
            Preconditioner::Amg => self.amg.apply(a, r, z),
            Preconditioner::Auto => unreachable!("`resolved` never returns Auto"),
        }
    }
    /// (z₀, z₁) = (M⁻¹ r₀, M⁻¹ r₁), equal bit for bit to two calls of [`apply`](Self::apply):
    /// multigrid runs one cycle for both, reading each level's matrix once.
    pub(crate) fn apply_pair(
        &mut self,
        kind: Preconditioner,
        a: CsrView<'_>,
        r: [&[f64]; 2],
        z: [&mut [f64]; 2],
    ) {
        let [z0, z1] = z;
        if self.resolved(kind) == Preconditioner::Amg {
            self.amg.apply_pair(a, r, [z0, z1]);
        } else {
            self.apply(kind, a, r[0], z0);
            self.apply(kind, a, r[1], z1);
        }
    }
}

/// The Gershgorin bound (1 + r)/(1 − r), r = max_i Σ_{j≠i} |a_ij| / |a_ii|, on the condition
/// number of D⁻¹A for a symmetric A with positive diagonal; infinite unless every row is
/// strictly diagonally dominant. O(nnz), parallel over rows (a maximum does not depend on the
/// order it is taken in).
fn jacobi_condition_bound(a: CsrView<'_>) -> f64 {
    let r_max = (0..a.n_rows)
        .into_par_iter()
        .with_min_len(CHUNK)
        .map(|i| {
            let range = a.row_range(i);
            let (mut diagonal, mut off) = (0.0, 0.0);
            for (&j, &v) in a.indices[range.clone()].iter().zip(&a.data[range]) {
                if j == i {
                    diagonal = v;
                } else {
                    off += v.abs();
                }
            }
            let ratio: f64 = off / f64::abs(diagonal);
            // NaN (an empty row) counts as not dominant; the setup itself reports the pivot.
            if ratio.is_nan() { f64::INFINITY } else { ratio }
        })
        .reduce(|| 0.0, f64::max);
    if r_max < 1.0 { (1.0 + r_max) / (1.0 - r_max) } else { f64::INFINITY }
}

/// Position of the diagonal entry in each row, found by binary search in the sorted columns.
fn find_diagonals(a: CsrView<'_>, diag: &mut Vec<usize>) -> Result<(), SetupError> {
    diag.clear();
    reserve_headroom(diag, a.n_rows);
    for i in 0..a.n_rows {
        let range = a.row_range(i);
        match a.indices[range.clone()].binary_search(&i) {
            Ok(k) => diag.push(range.start + k),
            Err(_) => return Err(SetupError::ZeroPivot),
        }
    }
    Ok(())
}

/// Jacobi: stores weight / a_ii (weight 1 for the preconditioner, the damping ω for the AMG
/// smoother), failing on a zero, missing or non-finite diagonal. Rows must have sorted columns.
pub(crate) fn jacobi_setup(
    a: CsrView<'_>,
    weight: f64,
    inverse_diagonal: &mut Vec<f64>,
) -> Result<(), SetupError> {
    weighted_inverse_diagonal(a, weight, inverse_diagonal, |columns, i| columns.binary_search(&i).ok())
}

/// [`jacobi_setup`] for rows whose columns are in no particular order (the AMG's coarse levels).
pub(crate) fn jacobi_setup_unsorted(
    a: CsrView<'_>,
    weight: f64,
    inverse_diagonal: &mut Vec<f64>,
) -> Result<(), SetupError> {
    weighted_inverse_diagonal(a, weight, inverse_diagonal, |columns, i| columns.iter().position(|&j| j == i))
}

/// weight / a_ii with the diagonal's place in row i found by `find(columns of row i, i)`.
fn weighted_inverse_diagonal(
    a: CsrView<'_>,
    weight: f64,
    out: &mut Vec<f64>,
    find: impl Fn(&[usize], usize) -> Option<usize>,
) -> Result<(), SetupError> {
    out.clear();
    reserve_headroom(out, a.n_rows);
    for i in 0..a.n_rows {
        let range = a.row_range(i);
        let aii = find(&a.indices[range.clone()], i).map_or(0.0, |k| a.data[range.start + k]);
        if !aii.is_finite() {
            return Err(SetupError::NonFinite);
        }
        if aii == 0.0 {
            return Err(SetupError::ZeroPivot);
        }
        out.push(weight / aii);
    }
    Ok(())
}

/// Incomplete LU factorisation with zero fill, ILU(0) (Saad 2003, *Iterative Methods for Sparse
/// Linear Systems*, 2nd ed., Algorithm 10.4, the IKJ variant).
///
/// `values` holds L (unit diagonal, not stored) strictly left of each row's diagonal and U from
/// the diagonal on, entry for entry aligned with A's CSR arrays.
#[derive(Debug, Default)]
struct Ilu0 {
    values: Vec<f64>,
    diag: Vec<usize>,
    inverse_pivot: Vec<f64>,
    /// For the row being factored, the entry position of each column present, else `usize::MAX`.
    marker: Vec<usize>,
}

impl Ilu0 {
    /// Factors A: for each row i and each k < i in row i, l_ik = a_ik / u_kk and
    /// a_ij −= l_ik u_kj for every j > k that is in row i's pattern.
    fn factor(&mut self, a: CsrView<'_>) -> Result<(), SetupError> {
        let n = a.n_rows;
        find_diagonals(a, &mut self.diag)?;
        self.values.clear();
        reserve_headroom(&mut self.values, a.data.len());
        self.values.extend_from_slice(a.data);
        self.inverse_pivot.clear();
        reserve_headroom(&mut self.inverse_pivot, n);
        self.inverse_pivot.resize(n, 0.0);
        self.marker.clear();
        reserve_headroom(&mut self.marker, a.n_cols);
        self.marker.resize(a.n_cols, usize::MAX);

        let values = &mut self.values;
        let marker = &mut self.marker;
        for i in 0..n {
            let row = a.row_range(i);
            for p in row.clone() {
                marker[a.indices[p]] = p;
            }
            for p in row.start..self.diag[i] {
                let k = a.indices[p];
                let l_ik = values[p] * self.inverse_pivot[k];
                values[p] = l_ik;
                // Row k's U part (columns > k) updates row i wherever the pattern allows.
                for q in self.diag[k] + 1..a.indptr[k + 1] {
                    let target = marker[a.indices[q]];
                    if target != usize::MAX {
                        values[target] -= l_ik * values[q];
                    }
                }
            }
            let pivot = values[self.diag[i]];
            if !pivot.is_finite() {
                return Err(SetupError::NonFinite);
            }
            if pivot == 0.0 {
                return Err(SetupError::ZeroPivot);
            }
            self.inverse_pivot[i] = 1.0 / pivot;
            for p in row {
                marker[a.indices[p]] = usize::MAX;
            }
        }
        Ok(())
    }

    /// z = U⁻¹ L⁻¹ r by forward then backward substitution (sequential by nature).
    fn solve(&self, a: CsrView<'_>, r: &[f64], z: &mut [f64]) {
        let n = a.n_rows;
        for i in 0..n {
            let start = a.indptr[i];
            let d = self.diag[i];
            let mut sum = r[i];
            for (&j, &l) in a.indices[start..d].iter().zip(&self.values[start..d]) {
                sum -= l * z[j];
            }
            z[i] = sum;
        }
        for i in (0..n).rev() {
            let d = self.diag[i];
            let end = a.indptr[i + 1];
            let mut sum = z[i];
            for (&j, &u) in a.indices[d + 1..end].iter().zip(&self.values[d + 1..end]) {
                sum -= u * z[j];
            }
            z[i] = sum * self.inverse_pivot[i];
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Tridiagonal [-1 2 -1]: ILU(0) has no fill to drop, so it is the exact LU.
    fn tridiagonal(n: usize) -> (Vec<usize>, Vec<usize>, Vec<f64>) {
        let mut indptr = vec![0];
        let mut indices = Vec::new();
        let mut data = Vec::new();
        for i in 0..n {
            if i > 0 {
                indices.push(i - 1);
                data.push(-1.0);
            }
            indices.push(i);
            data.push(2.0);
            if i + 1 < n {
                indices.push(i + 1);
                data.push(-1.0);
            }
            indptr.push(indices.len());
        }
        (indptr, indices, data)
    }

    #[test]
    fn ilu0_of_a_tridiagonal_matrix_is_its_exact_inverse() {
        let n = 20;
        let (indptr, indices, data) = tridiagonal(n);
        let a = CsrView { n_rows: n, n_cols: n, indptr: &indptr, indices: &indices, data: &data };
        let mut storage = PreconditionerStorage::default();
        assert_eq!(storage.setup(Preconditioner::Ilu0, a), Ok(()));
        let x: Vec<f64> = (0..n).map(|i| (i as f64 * 0.3).cos()).collect();
        let mut b = vec![0.0; n];
        super::super::parallel::spmv_view(a, &x, &mut b);
        let mut z = vec![0.0; n];
        storage.apply(Preconditioner::Ilu0, a, &b, &mut z);
        for i in 0..n {
            assert!((z[i] - x[i]).abs() < 1e-12, "row {i}: {} vs {}", z[i], x[i]);
        }
    }

    #[test]
    fn missing_diagonal_is_a_zero_pivot() {
        let indptr = [0, 1, 2];
        let indices = [1, 0];
        let data = [1.0, 1.0];
        let a = CsrView { n_rows: 2, n_cols: 2, indptr: &indptr, indices: &indices, data: &data };
        let mut storage = PreconditionerStorage::default();
        assert_eq!(storage.setup(Preconditioner::Ilu0, a), Err(SetupError::ZeroPivot));
        assert_eq!(storage.setup(Preconditioner::Jacobi, a), Err(SetupError::ZeroPivot));
    }
}
