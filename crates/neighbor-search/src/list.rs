//! [`NeighborList`]: the result of a search, stored in compressed sparse row (CSR) form.
//!
//! One flat index array plus row offsets, rather than a `Vec` per point, because operators sweep
//! all rows every step: a flat layout is read sequentially, costs one allocation that a time loop
//! can keep, and maps directly onto sparse-matrix assembly.

/// Neighbour lists in compressed sparse row form; row i holds the indices j != i with
/// |r_i - r_j| < radius (minimum image on periodic axes), sorted ascending. Self is NOT included.
///
/// Every unordered pair appears twice, once in each row, so a gather over row `i` sees all of
/// particle `i`'s neighbours without any scatter.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct NeighborList {
    /// `offsets[i]..offsets[i + 1]` is row `i` in `indices`; `len == points + 1` once built.
    pub(crate) offsets: Vec<usize>,
    /// Concatenated rows.
    pub(crate) indices: Vec<u32>,
    /// The search radius the list was built for.
    pub(crate) radius: f64,
}

impl NeighborList {
    /// Number of points (rows).
    pub fn len(&self) -> usize {
        self.offsets.len().saturating_sub(1)
    }

    /// Whether the list has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Neighbours of point `i`, sorted ascending.
    ///
    /// # Panics
    /// If `i >= self.len()`, like slice indexing.
    pub fn neighbors(&self, i: usize) -> &[u32] {
        &self.indices[self.offsets[i]..self.offsets[i + 1]]
    }

    /// Row offsets: row `i` is `indices()[offsets()[i]..offsets()[i + 1]]`. Has `len() + 1`
    /// entries (none for a default, never-built list).
    pub fn offsets(&self) -> &[usize] {
        &self.offsets
    }

    /// All rows concatenated.
    pub fn indices(&self) -> &[u32] {
        &self.indices
    }

    /// Total number of entries; each unordered pair is counted twice.
    pub fn num_pairs(&self) -> usize {
        self.indices.len()
    }

    /// The search radius the list was built with.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Builds a list from per-point rows (each already sorted); used by the brute-force reference.
    pub(crate) fn from_rows(rows: Vec<Vec<u32>>, radius: f64) -> Self {
        let mut offsets = Vec::with_capacity(rows.len() + 1);
        offsets.push(0);
        let mut total = 0;
        for row in &rows {
            total += row.len();
            offsets.push(total);
        }
        let mut indices = Vec::with_capacity(total);
        for row in rows {
            indices.extend_from_slice(&row);
        }
        Self { offsets, indices, radius }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_list_is_empty() {
        let l = NeighborList::default();
        assert!(l.is_empty());
        assert_eq!(l.len(), 0);
        assert_eq!(l.num_pairs(), 0);
    }

    #[test]
    fn rows_round_trip() {
        let l = NeighborList::from_rows(vec![vec![1, 2], vec![], vec![0]], 0.5);
        assert_eq!(l.len(), 3);
        assert_eq!(l.neighbors(0), &[1, 2]);
        assert!(l.neighbors(1).is_empty());
        assert_eq!(l.neighbors(2), &[0]);
        assert_eq!(l.offsets(), &[0, 2, 2, 3]);
        assert_eq!(l.num_pairs(), 3);
        assert_eq!(l.radius(), 0.5);
    }
}
