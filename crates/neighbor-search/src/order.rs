//! Spatial orderings of particles: [`spatial_order`] finds a locality-preserving permutation,
//! [`permute`] applies it to any particle array and [`invert_permutation`] maps results back.
//!
//! Particles that are close in space but far apart in memory make every neighbour sweep miss the
//! cache. Sorting them along cells or a space-filling curve every few steps keeps a particle's
//! neighbours a few cache lines away. The Hilbert curve keeps consecutive cells adjacent (Hilbert,
//! 1891); the Z-order (Morton, 1966) is cheaper to compute but jumps at quadrant seams.

use crate::{Domain, MAX_POINTS, par};

/// Points per task when the bounding box of the points is found.
const BOUNDS_CHUNK: usize = 4096;

/// Orderings for cache locality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Ordering {
    /// Row-major by cell: y cell row first, then x cell column.
    Cell,
    /// Z-order (Morton) curve over cells: interleaved bits of the cell coordinates.
    Morton,
    /// Hilbert curve over cells: consecutive cells always share an edge.
    Hilbert,
}

/// Returns a permutation `perm` (new index k holds old point `perm[k]`) that sorts points by cell
/// (row-major) or along a Z-order / Hilbert curve over a grid of cell size `cell`; stable and
/// deterministic.
///
/// The grid starts at the points' bounding box on non-periodic axes and at the domain's lower
/// bound on periodic ones (where points are wrapped first). Points sharing a cell keep their input
/// order. A `cell` that is not positive and finite puts every point in one cell, giving the
/// identity; points with non-finite coordinates are kept, in some deterministic place.
///
/// # Panics
/// If there are more than `u32::MAX` points.
pub fn spatial_order<P: Copy + Into<[f64; 2]> + Sync>(
    points: &[P],
    domain: &Domain,
    cell: f64,
    ordering: Ordering,
) -> Vec<u32> {
    let mut perm = Vec::new();
    spatial_order_into(points, domain, cell, ordering, &mut OrderScratch::default(), &mut perm);
    perm
}

/// The intermediate arrays of [`spatial_order_into`], kept between calls for their storage.
#[derive(Clone, Debug, Default)]
pub struct OrderScratch {
    wrapped: Vec<[f64; 2]>,
    keys: Vec<(u64, u32)>,
}

impl OrderScratch {
    /// Sizes the storage for `n` points up front.
    pub fn reserve(&mut self, n: usize) {
        self.wrapped.reserve(n);
        self.keys.reserve(n);
    }
}

/// [`spatial_order`] into `perm`, with its intermediate arrays in `scratch`: a solver that
/// reorders every few steps allocates nothing once both have grown to size.
///
/// # Panics
/// If there are more than `u32::MAX` points.
pub fn spatial_order_into<P: Copy + Into<[f64; 2]> + Sync>(
    points: &[P],
    domain: &Domain,
    cell: f64,
    ordering: Ordering,
    scratch: &mut OrderScratch,
    perm: &mut Vec<u32>,
) {
    assert!(points.len() <= MAX_POINTS, "spatial_order: {} points exceed u32 indices", points.len());
    let OrderScratch { wrapped, keys } = scratch;
    par::map_into(points, wrapped, |_, &p| domain.wrap(p.into()));
    let empty = || ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    let (lo, hi) = par::map_reduce_chunks(
        wrapped,
        BOUNDS_CHUNK,
        |_, chunk| {
            chunk.iter().fold(empty(), |(mut lo, mut hi), p| {
                for axis in 0..2 {
                    if p[axis].is_finite() {
                        lo[axis] = lo[axis].min(p[axis]);
                        hi[axis] = hi[axis].max(p[axis]);
                    }
                }
                (lo, hi)
            })
        },
        empty,
        |a, b| ([a.0[0].min(b.0[0]), a.0[1].min(b.0[1])], [a.1[0].max(b.1[0]), a.1[1].max(b.1[1])]),
    );
    let inv_cell = if cell > 0.0 && cell.is_finite() { 1.0 / cell } else { 0.0 };
    let mut origin = [0.0; 2];
    let mut dims = [1u32; 2];
    for axis in 0..2 {
        let (o, span) = if domain.periodic[axis] {
            (domain.min[axis], domain.lengths()[axis])
        } else if lo[axis] <= hi[axis] {
            (lo[axis], hi[axis] - lo[axis])
        } else {
            (0.0, 0.0)
        };
        origin[axis] = o;
        // Saturating casts: absurd spans just collapse into the last representable cell.
        dims[axis] = ((span * inv_cell) as u32).saturating_add(1);
    }
    let bits = 32 - (dims[0].max(dims[1]) - 1).leading_zeros();
    par::map_into(wrapped, keys, |k, p| {
        let cx = (((p[0] - origin[0]) * inv_cell) as u32).min(dims[0] - 1);
        let cy = (((p[1] - origin[1]) * inv_cell) as u32).min(dims[1] - 1);
        let key = match ordering {
            Ordering::Cell => u64::from(cy) * u64::from(dims[0]) + u64::from(cx),
            Ordering::Morton => morton_index(cx, cy),
            Ordering::Hilbert => hilbert_index(bits, cx, cy),
        };
        (key, k as u32)
    });
    // The index breaks ties, so the in-place unstable sort gives the stable order (ties keep
    // input order) and the result does not depend on the thread count.
    par::sort_unstable(keys);
    perm.clear();
    perm.extend(keys.iter().map(|&(_, k)| k));
}

/// Applies such a permutation to any particle array: `out[k] = data[perm[k]]`.
///
/// # Panics
/// If an entry of `perm` is out of bounds for `data`, like slice indexing.
pub fn permute<T: Clone>(data: &[T], perm: &[u32]) -> Vec<T> {
    perm.iter().map(|&k| data[k as usize].clone()).collect()
}

/// Applies such a permutation in place to the first `perm.len()` entries of `data`, through
/// `scratch` (reused storage): `data[k] = old data[perm[k]]`.
///
/// # Panics
/// If an entry of `perm` is out of bounds for `data`, like slice indexing.
pub fn permute_in_place<T: Clone>(data: &mut [T], perm: &[u32], scratch: &mut Vec<T>) {
    scratch.clear();
    scratch.extend(perm.iter().map(|&k| data[k as usize].clone()));
    data[..perm.len()].clone_from_slice(scratch);
}

/// The inverse permutation `inv`, with `inv[perm[k]] = k`: where each old index went.
///
/// Maps indices in a permuted neighbour list back to the original numbering.
///
/// # Panics
/// If `perm` is not a permutation of `0..perm.len()`.
pub fn invert_permutation(perm: &[u32]) -> Vec<u32> {
    let mut inv = vec![u32::MAX; perm.len()];
    for (k, &old) in perm.iter().enumerate() {
        let slot = &mut inv[old as usize];
        assert!(*slot == u32::MAX, "invert_permutation: index {old} appears twice");
        *slot = k as u32;
    }
    inv
}

/// Z-order index of cell `(x, y)`: the bits of `x` and `y` interleaved, x in the even bits.
pub(crate) fn morton_index(x: u32, y: u32) -> u64 {
    spread_bits(x) | (spread_bits(y) << 1)
}

/// Moves bit `b` of `v` to bit `2b`, by halving the stride of bit groups at each step.
fn spread_bits(v: u32) -> u64 {
    let mut v = u64::from(v);
    v = (v | (v << 16)) & 0x0000_FFFF_0000_FFFF;
    v = (v | (v << 8)) & 0x00FF_00FF_00FF_00FF;
    v = (v | (v << 4)) & 0x0F0F_0F0F_0F0F_0F0F;
    v = (v | (v << 2)) & 0x3333_3333_3333_3333;
    v = (v | (v << 1)) & 0x5555_5555_5555_5555;
    v
}

/// Distance along the Hilbert curve of order `bits` (a `2^bits` square) of cell `(x, y)`.
///
/// Walks from the coarsest quadrant down: each level picks one of four quadrants, visited in the
/// order (0,0), (0,1), (1,1), (1,0), then re-orients the coordinates inside it so the sub-curve
/// has the same shape: the first quadrant is mirrored in the diagonal, the last in the
/// anti-diagonal.
pub(crate) fn hilbert_index(bits: u32, x: u32, y: u32) -> u64 {
    let mut d = 0u64;
    let (mut x, mut y) = (x, y);
    let mut level = bits;
    while level > 0 {
        level -= 1;
        let s = 1u32 << level;
        let rx = x & s != 0;
        let ry = y & s != 0;
        let quadrant: u64 = match (rx, ry) {
            (false, false) => 0,
            (false, true) => 1,
            (true, true) => 2,
            (true, false) => 3,
        };
        d += u64::from(s) * u64::from(s) * quadrant;
        let mask = s - 1;
        x &= mask;
        y &= mask;
        if !ry {
            if rx {
                x = mask - x;
                y = mask - y;
            }
            std::mem::swap(&mut x, &mut y);
        }
    }
    d
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn morton_interleaves_bits() {
        for (x, y) in [(0u32, 0u32), (1, 0), (0, 1), (3, 5), (u32::MAX, 0), (12345, 67890)] {
            let mut want = 0u64;
            for b in 0..32 {
                want |= u64::from((x >> b) & 1) << (2 * b);
                want |= u64::from((y >> b) & 1) << (2 * b + 1);
            }
            assert_eq!(morton_index(x, y), want);
        }
    }

    #[test]
    fn hilbert_is_a_walk_through_adjacent_cells() {
        for bits in 0..6 {
            let side = 1u32 << bits;
            let mut at = vec![None; (side * side) as usize];
            for x in 0..side {
                for y in 0..side {
                    let d = hilbert_index(bits, x, y) as usize;
                    assert!(at[d].is_none(), "index {d} used twice");
                    at[d] = Some((x, y));
                }
            }
            let walk: Vec<(u32, u32)> = at.into_iter().map(|c| c.unwrap()).collect();
            assert_eq!(walk[0], (0, 0));
            for w in walk.windows(2) {
                let step = w[0].0.abs_diff(w[1].0) + w[0].1.abs_diff(w[1].1);
                assert_eq!(step, 1, "{:?} -> {:?} at order {bits}", w[0], w[1]);
            }
        }
        // The top level still fits in 64 bits.
        assert_eq!(hilbert_index(32, u32::MAX, 0), u64::MAX);
    }

    #[test]
    fn cell_order_is_row_major_and_stable() {
        let d = Domain::new([0.0, 0.0], [2.0, 2.0]);
        let pts = [[1.5, 1.5], [0.5, 0.5], [1.5, 0.5], [0.5, 1.5], [0.6, 0.4]];
        assert_eq!(spatial_order(&pts, &d, 1.0, Ordering::Cell), [1, 4, 2, 3, 0]);
        assert_eq!(spatial_order(&pts, &d, f64::NAN, Ordering::Hilbert), [0, 1, 2, 3, 4]);
    }

    #[test]
    fn permute_and_invert() {
        let perm = [2, 0, 3, 1];
        assert_eq!(permute(&["a", "b", "c", "d"], &perm), ["c", "a", "d", "b"]);
        let inv = invert_permutation(&perm);
        assert_eq!(inv, [1, 3, 0, 2]);
        assert_eq!(permute(&permute(&[10, 11, 12, 13], &perm), &inv), [10, 11, 12, 13]);
    }
}
