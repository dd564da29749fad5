//! Per-pair kernel data aligned with the neighbour lists' CSR entries, and the view that the
//! operators sum over.
//!
//! Every operator needs, for each pair (i, j), the separation r_ij = r_i − r_j (minimum image on
//! periodic axes), W_ij and F_ij = (dW/dr)/r so that ∇_i W_ij = F_ij r_ij. Evaluating the kernel
//! once per pair per step and storing these beside the lists costs 32 bytes a pair and saves every
//! later operator the distance computation, the periodic wrap and the kernel branch.

use crate::math::{Real, Vec2};
use rayon::iter::plumbing::{Consumer, Producer, ProducerCallback, UnindexedConsumer, bridge};
use rayon::prelude::*;
use tripsph_neighbor_search::{Domain, NeighborList};
use tripsph_sph_kernels::Kernel;

/// r_ij, W_ij and F_ij for every CSR entry of a neighbour list, in the same order.
#[derive(Clone, Debug, Default)]
pub struct PairTable {
    /// r_ij = r_i − r_j, minimum image on periodic axes.
    pub r_ij: Vec<Vec2>,
    /// W(|r_ij|, h).
    pub w: Vec<Real>,
    /// F_ij = (dW/dr)/r at |r_ij|, so that ∇_i W_ij = F_ij · r_ij; non-positive.
    pub f: Vec<Real>,
    /// W(0, h): the self-contribution, which the lists (which exclude i itself) do not hold.
    pub w_self: Real,
}

impl PairTable {
    /// Evaluates the kernel on every pair of `neighbors` (parallel over rows, deterministic).
    pub fn new(positions: &[Vec2], domain: &Domain, neighbors: &NeighborList, kernel: &Kernel) -> Self {
        let mut table = Self::default();
        table.update(positions, domain, neighbors, kernel);
        table
    }

    /// Refills the table for new positions or lists, reusing its allocations.
    pub fn update(&mut self, positions: &[Vec2], domain: &Domain, neighbors: &NeighborList, kernel: &Kernel) {
        assert_eq!(positions.len(), neighbors.len(), "one neighbour row per particle");
        let nnz = neighbors.num_pairs();
        for v in [&mut self.w, &mut self.f] {
            reserve_headroom(v, nnz);
        }
        reserve_headroom(&mut self.r_ij, nnz);
        self.r_ij.resize(nnz, Vec2::zeros());
        self.w.resize(nnz, 0.0);
        self.f.resize(nnz, 0.0);
        self.w_self = kernel.w(0.0);
        let offsets = neighbors.offsets();
        let r_rows = split_rows_mut(&mut self.r_ij, offsets);
        let w_rows = split_rows_mut(&mut self.w, offsets);
        let f_rows = split_rows_mut(&mut self.f, offsets);
        r_rows.into_par_iter().zip(w_rows).zip(f_rows).enumerate().for_each(
            |(i, ((r_row, w_row), f_row))| {
                let xi: [Real; 2] = positions[i].into();
                for (k, &j) in neighbors.neighbors(i).iter().enumerate() {
                    let d = domain.displacement(xi, positions[j as usize].into());
                    let r_vec = Vec2::new(d[0], d[1]);
                    let r = r_vec.norm();
                    r_row[k] = r_vec;
                    w_row[k] = kernel.w(r);
                    f_row[k] = kernel.dw_dr_over_r(r);
                }
            },
        );
    }

    /// Number of pairs (CSR entries).
    pub fn len(&self) -> usize {
        self.w.len()
    }

    /// True when there are no pairs.
    pub fn is_empty(&self) -> bool {
        self.w.is_empty()
    }
}

/// Makes room for `len` elements in `v`. Growth reserves a quarter more than asked, so that
/// buffers whose size drifts a little from step to step (those sized by the pair count, the
/// coarse levels of a multigrid hierarchy) stop reallocating after the first steps of a run.
pub fn reserve_headroom<T>(v: &mut Vec<T>, len: usize) {
    if v.capacity() < len {
        v.reserve_exact(len + len / 4 - v.len());
    }
}

/// Splits `data` into one mutable slice per CSR row, so rows can be filled in parallel without
/// sharing: each row is written by exactly one task (gather, never scatter). `data` holds the
/// entries `offsets[0]..offsets[last]`. The split is lazy (rayon splits the rows between tasks
/// as it goes), so it costs no allocation.
pub fn split_rows_mut<'a, T: Send>(data: &'a mut [T], offsets: &'a [usize]) -> RowsMut<'a, T> {
    assert!(!offsets.is_empty(), "CSR offsets hold one more entry than rows");
    assert_eq!(data.len(), offsets[offsets.len() - 1] - offsets[0], "one entry per CSR slot");
    RowsMut { data, offsets }
}

/// The rows of a CSR array as an indexed parallel iterator of mutable slices (see
/// [`split_rows_mut`]).
#[derive(Debug)]
pub struct RowsMut<'a, T> {
    data: &'a mut [T],
    offsets: &'a [usize],
}

impl<'a, T> RowsMut<'a, T> {
    /// Splits before row `index`: data and offsets of rows `..index` and `index..`.
    fn split(self, index: usize) -> (Self, Self) {
        let (left, right) = self.data.split_at_mut(self.offsets[index] - self.offsets[0]);
        (
            Self { data: left, offsets: &self.offsets[..=index] },
            Self { data: right, offsets: &self.offsets[index..] },
        )
    }
}

impl<'a, T: Send> ParallelIterator for RowsMut<'a, T> {
    type Item = &'a mut [T];

    fn drive_unindexed<C: UnindexedConsumer<Self::Item>>(self, consumer: C) -> C::Result {
        bridge(self, consumer)
    }

    fn opt_len(&self) -> Option<usize> {
        Some(self.offsets.len() - 1)
    }
}

impl<T: Send> IndexedParallelIterator for RowsMut<'_, T> {
    fn len(&self) -> usize {
        self.offsets.len() - 1
    }

    fn drive<C: Consumer<Self::Item>>(self, consumer: C) -> C::Result {
        bridge(self, consumer)
    }

    fn with_producer<CB: ProducerCallback<Self::Item>>(self, callback: CB) -> CB::Output {
        callback.callback(self)
    }
}

impl<'a, T: Send> Producer for RowsMut<'a, T> {
    type Item = &'a mut [T];
    type IntoIter = RowsIter<'a, T>;

    fn into_iter(self) -> RowsIter<'a, T> {
        RowsIter { data: self.data, offsets: self.offsets }
    }

    fn split_at(self, index: usize) -> (Self, Self) {
        self.split(index)
    }
}

/// The sequential side of [`RowsMut`]: one task's rows, in order.
#[derive(Debug)]
pub struct RowsIter<'a, T> {
    data: &'a mut [T],
    offsets: &'a [usize],
}

impl<'a, T> Iterator for RowsIter<'a, T> {
    type Item = &'a mut [T];

    fn next(&mut self) -> Option<Self::Item> {
        if self.offsets.len() < 2 {
            return None;
        }
        let data = std::mem::take(&mut self.data);
        let (row, rest) = data.split_at_mut(self.offsets[1] - self.offsets[0]);
        self.data = rest;
        self.offsets = &self.offsets[1..];
        Some(row)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let n = self.offsets.len() - 1;
        (n, Some(n))
    }
}

impl<T> DoubleEndedIterator for RowsIter<'_, T> {
    fn next_back(&mut self) -> Option<Self::Item> {
        let n = self.offsets.len();
        if n < 2 {
            return None;
        }
        let data = std::mem::take(&mut self.data);
        let (rest, row) = data.split_at_mut(data.len() - (self.offsets[n - 1] - self.offsets[n - 2]));
        self.data = rest;
        self.offsets = &self.offsets[..n - 1];
        Some(row)
    }
}

impl<T> ExactSizeIterator for RowsIter<'_, T> {}

/// What the operators sum over: the neighbour lists, the pair table, the particle volumes
/// 1/ψ_j, and how many particles are updated.
///
/// Particles `0..n_updated` are updated (fluid); particles `n_updated..` are boundary particles
/// (walls, ghosts): they take part in every sum as neighbours but get no output row. Operators
/// return vectors of length `n_updated`.
#[derive(Clone, Copy, Debug)]
pub struct Discretisation<'a> {
    /// Neighbour lists over all particles, fluid and boundary.
    pub neighbors: &'a NeighborList,
    /// Kernel values aligned with `neighbors`.
    pub pairs: &'a PairTable,
    /// Volume of each particle, 1/ψ_j (paper eq. 8), over all particles.
    pub volumes: &'a [Real],
    /// Rows `0..n_updated` get outputs; the rest are boundary particles.
    pub n_updated: usize,
}

impl<'a> Discretisation<'a> {
    /// A discretisation in which every particle is updated.
    pub fn new(neighbors: &'a NeighborList, pairs: &'a PairTable, volumes: &'a [Real]) -> Self {
        Self::with_boundary(neighbors, pairs, volumes, neighbors.len())
    }

    /// A discretisation whose particles from `n_updated` on are boundary particles.
    pub fn with_boundary(
        neighbors: &'a NeighborList,
        pairs: &'a PairTable,
        volumes: &'a [Real],
        n_updated: usize,
    ) -> Self {
        assert_eq!(pairs.len(), neighbors.num_pairs(), "pair table built for these lists");
        assert_eq!(volumes.len(), neighbors.len(), "one volume per particle");
        assert!(n_updated <= neighbors.len());
        Self { neighbors, pairs, volumes, n_updated }
    }

    /// CSR range of row i in the pair arrays.
    #[inline]
    pub fn row(&self, i: usize) -> std::ops::Range<usize> {
        let o = self.neighbors.offsets();
        o[i]..o[i + 1]
    }

    /// Neighbour indices of row i.
    #[inline]
    pub fn neighbors_of(&self, i: usize) -> &'a [u32] {
        self.neighbors.neighbors(i)
    }

    /// Evaluates `f(i)` for every updated particle in parallel, in index order.
    pub fn map_rows<T: Send>(&self, f: impl Fn(usize) -> T + Sync + Send) -> Vec<T> {
        (0..self.n_updated).into_par_iter().map(f).collect()
    }

    /// [`Discretisation::map_rows`] into `out`, reusing its storage: a step that keeps its
    /// buffers allocates nothing once they have grown to size.
    pub fn map_rows_into<T: Send>(&self, out: &mut Vec<T>, f: impl Fn(usize) -> T + Sync + Send) {
        out.clear();
        out.par_extend((0..self.n_updated).into_par_iter().map(f));
    }
}
