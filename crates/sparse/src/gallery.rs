//! Test matrices with known structure, for examples, benchmarks and checks of a solver set-up.

use sprs::CsMat;

/// The five-point −h²Δ_h on an `m` × `m` grid of unknowns with Dirichlet boundaries: 4 on the
/// diagonal, −1 for each neighbour, rows in grid order (x fastest). Symmetric positive
/// definite, with condition number growing as m²: the classic test of a preconditioner.
///
/// ```
/// let a = tripsph_sparse::gallery::poisson_2d(3);
/// assert_eq!((a.rows(), a.nnz()), (9, 33));
/// ```
pub fn poisson_2d(m: usize) -> CsMat<f64> {
    let n = m * m;
    let mut indptr = Vec::with_capacity(n + 1);
    let mut indices = Vec::with_capacity(5 * n);
    let mut data = Vec::with_capacity(5 * n);
    indptr.push(0);
    for i in 0..n {
        let (ix, iy) = (i % m, i / m);
        let mut push = |j: usize, v: f64| {
            indices.push(j);
            data.push(v);
        };
        if iy > 0 {
            push(i - m, -1.0);
        }
        if ix > 0 {
            push(i - 1, -1.0);
        }
        push(i, 4.0);
        if ix + 1 < m {
            push(i + 1, -1.0);
        }
        if iy + 1 < m {
            push(i + m, -1.0);
        }
        indptr.push(indices.len());
    }
    CsMat::new((n, n), indptr, indices, data)
}
