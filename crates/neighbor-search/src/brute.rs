//! [`brute_force`]: the O(N²) all-pairs reference that defines what a correct search returns.
//!
//! It is deliberately naive, sharing only the wrapping and minimum-image code with the grid search,
//! so that agreement between the two is evidence rather than tautology. It is public so users can
//! check the fast search on their own configurations.

use crate::{Domain, MAX_POINTS, NeighborList, par};

/// Brute-force O(N^2) reference with the same semantics (for tests and small N; public so users
/// can check).
///
/// Points are first wrapped with [`Domain::wrap`]; `j` is a neighbour of `i` when `j != i` and
/// `dx² + dy² < radius²` for `[dx, dy] = domain.displacement(r_i, r_j)`. A radius that is not
/// positive, and points with NaN coordinates, give no neighbours. Unlike the grid search this never
/// errors: periodic axes of any length use the single minimum image.
///
/// # Panics
/// If there are more than `u32::MAX` points (their indices would not fit the list).
pub fn brute_force<P: Copy + Into<[f64; 2]> + Sync>(
    points: &[P],
    radius: f64,
    domain: &Domain,
) -> NeighborList {
    assert!(points.len() <= MAX_POINTS, "brute_force: {} points exceed u32 indices", points.len());
    let mut wrapped: Vec<[f64; 2]> = Vec::with_capacity(points.len());
    par::map_into(points, &mut wrapped, |_, &p| domain.wrap(p.into()));
    let r2 = radius * radius;
    // NaN fails the comparison, so a NaN radius already finds nothing; a negative one would not.
    let searching = radius > 0.0;
    let rows: Vec<Vec<u32>> = par::map_range(wrapped.len(), |i| {
        if !searching {
            return Vec::new();
        }
        let a = wrapped[i];
        (0..wrapped.len())
            .filter(|&j| {
                let d = domain.displacement(a, wrapped[j]);
                j != i && d[0] * d[0] + d[1] * d[1] < r2
            })
            .map(|j| j as u32)
            .collect()
    });
    NeighborList::from_rows(rows, radius)
}
