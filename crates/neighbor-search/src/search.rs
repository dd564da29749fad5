//! [`NeighborSearch`], the reusable cell-grid builder, and the one-shot [`neighbor_list`].
//!
//! Rows are gathered: each point scans the three strips of its 3×3 cell block (see `strips`) and
//! writes only its own row, so chunks of points run in parallel without atomics and every row is
//! a pure function of the input, whatever the thread count. Points are taken in input order, which
//! for a spatially ordered input (as a solver keeps it, see [`spatial_order`](crate::spatial_order))
//! walks the strips with perfect locality. Chunks are processed in waves whose rows sit in small
//! per-chunk buffers and are copied into the list while still in cache; all buffers survive
//! between calls, so a time loop rebuilds without allocating once sizes settle.

use crate::domain::min_image_wrapped;
use crate::grid::{CellGrid, GridPlan};
use crate::strips::Strips;
use crate::{Domain, NeighborList, SearchError, par};

/// Chunks per wave: enough to balance the threads, few enough that a wave's rows (a few MB at
/// most) are still in cache when they are copied into the list.
const WAVE_CHUNKS: usize = 32;

/// Points per parallel task when gathering rows, for `n` points.
fn gather_chunk(n: usize) -> usize {
    // Small inputs fit in two waves of small tasks; large ones use tasks of a thousand points.
    n.div_ceil(2 * WAVE_CHUNKS).clamp(64, 1024)
}

/// Reusable builder: keeps the cell grid and scratch buffers between calls so that a
/// time-stepping code rebuilds every step without reallocating.
#[derive(Clone)]
pub struct NeighborSearch {
    domain: Domain,
    radius: f64,
    grid: CellGrid,
    strips: Strips,
    chunks: Vec<ChunkRows>,
}

/// Rows of one chunk of points, before they are copied into the list.
#[derive(Clone, Debug, Default)]
struct ChunkRows {
    /// Row storage; only `..used` is meaningful, the rest is room kept for later rows.
    buf: Vec<u32>,
    used: usize,
}

/// Read-only state shared by every chunk while rows are gathered.
struct Gather<'a, P> {
    points: &'a [P],
    domain: &'a Domain,
    grid: &'a CellGrid,
    strips: &'a Strips,
    plan: GridPlan,
    r2: f64,
    lengths: [f64; 2],
}

impl std::fmt::Debug for NeighborSearch {
    /// The configuration and buffer sizes only: the buffers hold millions of entries.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("NeighborSearch")
            .field("domain", &self.domain)
            .field("radius", &self.radius)
            .field("points", &self.grid.cell_of.len())
            .field("cells", &self.grid.cell_start.len().saturating_sub(1))
            .field("strip_entries", &self.strips.id.len())
            .finish()
    }
}

impl NeighborSearch {
    /// A builder for neighbours closer than `radius` in `domain`.
    ///
    /// Fails if the radius is not positive and finite, if a periodic axis has non-finite bounds,
    /// or if a periodic axis is shorter than three radii.
    pub fn new(domain: Domain, radius: f64) -> Result<Self, SearchError> {
        if !(radius > 0.0 && radius.is_finite()) {
            return Err(SearchError::InvalidRadius { radius });
        }
        for axis in 0..2 {
            if !domain.periodic[axis] {
                continue;
            }
            let (min, max) = (domain.min[axis], domain.max[axis]);
            let length = domain.lengths()[axis];
            if !(min.is_finite() && max.is_finite() && length.is_finite()) {
                return Err(SearchError::NonFiniteDomain { axis, min, max });
            }
            // Written so that a NaN length also fails.
            let long_enough = length >= 3.0 * radius;
            if !long_enough {
                return Err(SearchError::PeriodicAxisTooShort { axis, length, radius });
            }
        }
        Ok(Self { domain, radius, grid: CellGrid::default(), strips: Strips::default(), chunks: Vec::new() })
    }

    /// The domain searched in.
    pub fn domain(&self) -> &Domain {
        &self.domain
    }

    /// The search radius.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// Builds the lists for `points` (parallel with rayon, deterministic).
    ///
    /// Fails on a non-finite coordinate (naming the first such point) or on more than `u32::MAX`
    /// points.
    pub fn build<P: Copy + Into<[f64; 2]> + Sync>(
        &mut self,
        points: &[P],
    ) -> Result<NeighborList, SearchError> {
        let mut out = NeighborList::default();
        self.build_into(points, &mut out)?;
        Ok(out)
    }

    /// Same, but refills an existing list in place (reuse its allocations).
    ///
    /// On error `out` is left as it was.
    pub fn build_into<P: Copy + Into<[f64; 2]> + Sync>(
        &mut self,
        points: &[P],
        out: &mut NeighborList,
    ) -> Result<(), SearchError> {
        // Enter the pool once: each parallel pass below would otherwise be injected into the pool
        // from outside and wait on a wake-up, which dominates small builds. Inside a pool (the
        // caller's `install`, say) this runs in place.
        par::in_pool(|| self.build_in_pool(points, out))
    }

    /// The body of [`Self::build_into`], run on a pool thread.
    fn build_in_pool<P: Copy + Into<[f64; 2]> + Sync>(
        &mut self,
        points: &[P],
        out: &mut NeighborList,
    ) -> Result<(), SearchError> {
        let plan = self.grid.rebuild(points, &self.domain, self.radius)?;
        self.strips.rebuild(&self.grid, &plan, self.domain.periodic[0]);
        let n = points.len();
        out.radius = self.radius;
        // Every entry is overwritten below; resizing only grows, so steady state writes nothing here.
        out.offsets.resize(n + 1, 0);
        out.offsets.truncate(n + 1);
        out.offsets[0] = 0;

        let gather = Gather {
            points,
            domain: &self.domain,
            grid: &self.grid,
            strips: &self.strips,
            plan,
            r2: self.radius * self.radius,
            lengths: self.domain.lengths(),
        };
        let chunk = gather_chunk(n);
        let n_chunks = n.div_ceil(chunk);
        if self.chunks.len() < n_chunks.min(WAVE_CHUNKS) {
            self.chunks.resize_with(n_chunks.min(WAVE_CHUNKS), ChunkRows::default);
        }

        let mut written = 0;
        for wave_start in (0..n_chunks).step_by(WAVE_CHUNKS) {
            let wave = &mut self.chunks[..(n_chunks - wave_start).min(WAVE_CHUNKS)];
            let lo = wave_start * chunk;
            let hi = (lo + wave.len() * chunk).min(n);
            let offsets = &mut out.offsets[1 + lo..1 + hi];
            par::chunks_with_mut(offsets, chunk, wave, |k, offs, rows| {
                gather.rows(lo + k * chunk, offs, rows)
            });

            let wave_total: usize = wave.iter().map(|r| r.used).sum();
            let needed = written + wave_total;
            if out.indices.len() < needed {
                // Project the final size from the share done so far, so the first build of a run
                // allocates about once instead of doubling its way up.
                let projected = (needed as f64 * (n as f64 / hi as f64) * 1.05) as usize;
                if out.indices.capacity() < projected {
                    out.indices.reserve_exact(projected - out.indices.len());
                }
                out.indices.resize(needed, 0);
            }
            copy_rows(wave, offsets, chunk, written, &mut out.indices[written..needed]);
            written = needed;
        }
        out.indices.truncate(written);
        Ok(())
    }
}

/// Convenience one-shot.
///
/// Equivalent to `NeighborSearch::new(*domain, radius)?.build(points)`.
pub fn neighbor_list<P: Copy + Into<[f64; 2]> + Sync>(
    points: &[P],
    radius: f64,
    domain: &Domain,
) -> Result<NeighborList, SearchError> {
    NeighborSearch::new(*domain, radius)?.build(points)
}

/// Copies the wave's rows into `dst` and shifts their chunk-local offsets by `base`, in parallel.
///
/// Splitting in halves gives every task its own disjoint part of `dst` and `offsets`.
fn copy_rows(rows: &[ChunkRows], offsets: &mut [usize], chunk: usize, base: usize, dst: &mut [u32]) {
    if let [only] = rows {
        dst.copy_from_slice(&only.buf[..only.used]);
        for o in offsets {
            *o += base;
        }
        return;
    }
    let mid = rows.len() / 2;
    let left: usize = rows[..mid].iter().map(|r| r.used).sum();
    let (rows_l, rows_r) = rows.split_at(mid);
    let (offs_l, offs_r) = offsets.split_at_mut(mid * chunk);
    let (dst_l, dst_r) = dst.split_at_mut(left);
    par::join(
        || copy_rows(rows_l, offs_l, chunk, base, dst_l),
        || copy_rows(rows_r, offs_r, chunk, base + left, dst_r),
    );
}

impl<P: Copy + Into<[f64; 2]> + Sync> Gather<'_, P> {
    /// Gathers the rows of points `lo..lo + offsets.len()` into `rows`, writing each row's
    /// chunk-local end into `offsets`.
    fn rows(&self, lo: usize, offsets: &mut [usize], rows: &mut ChunkRows) {
        // Dispatch once per chunk so the inner loop is compiled without per-axis branches.
        match self.domain.periodic {
            [false, false] => self.rows_with::<false, false>(lo, offsets, rows),
            [true, false] => self.rows_with::<true, false>(lo, offsets, rows),
            [false, true] => self.rows_with::<false, true>(lo, offsets, rows),
            [true, true] => self.rows_with::<true, true>(lo, offsets, rows),
        }
    }

    fn rows_with<const PX: bool, const PY: bool>(
        &self,
        lo: usize,
        offsets: &mut [usize],
        rows: &mut ChunkRows,
    ) {
        let [nx, ny] = self.plan.dims;
        let (grid, strips) = (self.grid, self.strips);
        let metric = Metric::new(self.r2, self.lengths);
        rows.used = 0;
        for (k, end) in offsets.iter_mut().enumerate() {
            let i = lo + k;
            // Wrapping again gives the very bits stored in the strips.
            let p = self.domain.wrap(self.points[i].into());
            let cell = grid.cell_of[i] as usize;
            let (cx, cy) = (cell % nx, cell / nx);
            let (block_rows, n_rows) = block_rows::<PY>(cy, ny);

            // One strip per block row, each a whole number of groups of four.
            let mut total = 0;
            for &row in &block_rows[..n_rows] {
                let c = row * nx + cx;
                total += strips.start[c + 1] - strips.start[c];
            }

            // Every candidate gets a slot first; the scan then keeps the hits in place.
            if rows.buf.len() < rows.used + total {
                let grown = (rows.used + total).max(2 * rows.buf.len());
                rows.buf.resize(grown, 0);
            }
            let dst = &mut rows.buf[rows.used..rows.used + total];
            let mut found = 0;
            for &row in &block_rows[..n_rows] {
                let c = row * nx + cx;
                let (a, b) = (strips.start[c], strips.start[c + 1]);
                let (xs, ys, ids) = (&strips.x[a..b], &strips.y[a..b], &strips.id[a..b]);
                let out = &mut dst[found..];
                // Only the point's own strip contains it, so only there is self tested for.
                found += if row == cy {
                    metric.scan::<PX, PY, true>(p, i as u32, xs, ys, ids, out)
                } else {
                    metric.scan::<PX, PY, false>(p, i as u32, xs, ys, ids, out)
                };
            }
            // Each strip's hits are ascending; strips follow each other nearly in order.
            insertion_sort(&mut dst[..found]);
            rows.used += found;
            *end = rows.used;
        }
    }
}

/// The distance test, with everything it needs precomputed once per chunk.
#[derive(Clone, Copy, Debug)]
struct Metric {
    r2: f64,
    lengths: [f64; 2],
    half_lengths: [f64; 2],
}

impl Metric {
    fn new(r2: f64, lengths: [f64; 2]) -> Self {
        Self { r2, lengths, half_lengths: [0.5 * lengths[0], 0.5 * lengths[1]] }
    }

    /// Whether the point `q` is within the radius of `p`.
    ///
    /// The arithmetic matches [`Domain::displacement`] operation for operation (see
    /// `min_image_wrapped`), so results agree with brute force exactly, ties included.
    #[inline(always)]
    fn inside<const PX: bool, const PY: bool>(&self, p: [f64; 2], qx: f64, qy: f64) -> bool {
        let dx = self.wrap_x::<PX>(p[0] - qx);
        let dy = self.wrap_y::<PY>(p[1] - qy);
        dx * dx + dy * dy < self.r2
    }

    /// Minimum image of an x difference when x is periodic.
    #[inline(always)]
    fn wrap_x<const PERIODIC: bool>(&self, dx: f64) -> f64 {
        if PERIODIC { min_image_wrapped(dx, self.lengths[0], self.half_lengths[0]) } else { dx }
    }

    /// Minimum image of a y difference when y is periodic.
    #[inline(always)]
    fn wrap_y<const PERIODIC: bool>(&self, dy: f64) -> f64 {
        if PERIODIC { min_image_wrapped(dy, self.lengths[1], self.half_lengths[1]) } else { dy }
    }

    /// Writes the ids of the candidates within the radius of `p` (other than `me` when
    /// `SKIP_SELF`) to the front of `out` and returns how many there are.
    ///
    /// Candidates come in groups of four (strips are padded to that): the four distance tests
    /// are vectorised into a bit mask, then a branch-free compaction writes every id and advances
    /// only on a hit, because hits are too irregular for a branch predictor.
    #[inline(always)]
    fn scan<const PX: bool, const PY: bool, const SKIP_SELF: bool>(
        &self,
        p: [f64; 2],
        me: u32,
        xs: &[f64],
        ys: &[f64],
        ids: &[u32],
        out: &mut [u32],
    ) -> usize {
        let n = xs.len();
        let (ys, ids, out) = (&ys[..n], &ids[..n], &mut out[..n]);
        let mut found = 0;
        for ((x, y), j) in xs.chunks_exact(4).zip(ys.chunks_exact(4)).zip(ids.chunks_exact(4)) {
            let mut mask = 0u32;
            for l in 0..4 {
                mask |= u32::from(self.inside::<PX, PY>(p, x[l], y[l])) << l;
            }
            for (l, &id) in j.iter().enumerate() {
                let hit = (mask >> l) & 1;
                let keep = if SKIP_SELF { hit & u32::from(id != me) } else { hit };
                out[found] = id;
                found += keep as usize;
            }
        }
        found
    }
}

/// The distinct rows of the 3-high block around row `cy`, in ascending order.
///
/// Ascending even across a periodic seam, so that for inputs numbered row by row the strips' hits
/// arrive in nearly sorted order.
#[inline(always)]
fn block_rows<const PERIODIC: bool>(cy: usize, ny: usize) -> ([usize; 3], usize) {
    if PERIODIC {
        // ny >= 3, so these three rows are distinct.
        if cy == 0 {
            ([0, 1, ny - 1], 3)
        } else if cy == ny - 1 {
            ([0, ny - 2, ny - 1], 3)
        } else {
            ([cy - 1, cy, cy + 1], 3)
        }
    } else {
        let first = cy.saturating_sub(1);
        let last = (cy + 1).min(ny - 1);
        let mut rows = [0; 3];
        for (slot, row) in rows.iter_mut().zip(first..=last) {
            *slot = row;
        }
        (rows, last - first + 1)
    }
}

/// Sorts a short row in place.
///
/// A row is the concatenation of its strips' hits, each ascending. For spatially ordered or
/// row-by-row numbered inputs the strips barely overlap, so this is one pass of comparisons with
/// a handful of moves; it is a plain (adaptive) insertion sort so that any input stays correct.
#[inline]
fn insertion_sort(row: &mut [u32]) {
    for k in 1..row.len() {
        let v = row[k];
        let mut m = k;
        while m > 0 && row[m - 1] > v {
            row[m] = row[m - 1];
            m -= 1;
        }
        row[m] = v;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn block_rows_are_clamped_or_wrapped() {
        assert_eq!(block_rows::<false>(0, 1), ([0, 0, 0], 1));
        assert_eq!(block_rows::<false>(0, 5), ([0, 1, 0], 2));
        assert_eq!(block_rows::<false>(4, 5), ([3, 4, 0], 2));
        assert_eq!(block_rows::<true>(0, 5), ([0, 1, 4], 3));
        assert_eq!(block_rows::<true>(2, 5), ([1, 2, 3], 3));
        assert_eq!(block_rows::<true>(4, 5), ([0, 3, 4], 3));
        assert_eq!(block_rows::<true>(0, 3), ([0, 1, 2], 3));
    }

    #[test]
    fn insertion_sort_sorts() {
        let mut v = vec![5, 1, 9, 2, 2, 0, 7];
        insertion_sort(&mut v);
        assert_eq!(v, [0, 1, 2, 2, 5, 7, 9]);
    }

    #[test]
    fn points_on_computed_cell_boundaries_match_brute_force() {
        // Put points exactly where the grid's own arithmetic puts cell boundaries, and others one
        // radius (give or take an ulp) away from them: the worst case for cell-index rounding.
        for periodic in [[false, false], [true, false], [false, true], [true, true]] {
            let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic(periodic);
            let radius = 0.1;
            // Enough points that the cell cap is not what sizes the grid, spanning the same box.
            let frame: Vec<[f64; 2]> = (0..121)
                .map(|k| [(k % 11) as f64 * (0.1 - 1e-13), (k / 11) as f64 * (0.1 - 1e-13)])
                .collect();
            let plan = CellGrid::default().rebuild(&frame, &domain, radius).unwrap();
            let mut points = frame;
            let edges = |axis: usize| -> Vec<f64> {
                (0..=plan.dims[axis])
                    .map(|k| plan.origin[axis] + k as f64 / plan.inv_width[axis])
                    .flat_map(|b| {
                        [b, b + radius, b - radius, (b + radius).next_up(), (b - radius).next_down()]
                    })
                    .filter(|c| (0.0..=1.0 - 1e-12).contains(c))
                    .collect()
            };
            let (xs, ys) = (edges(0), edges(1));
            for &x in &xs {
                for &y in ys.iter().step_by(3) {
                    points.push([x, y]);
                }
            }
            let mut search = NeighborSearch::new(domain, radius).unwrap();
            let got = search.build(&points).unwrap();
            assert_eq!(search.grid.cell_start.len() - 1, plan.num_cells(), "grid must not change");
            assert!(got == crate::brute_force(&points, radius, &domain), "periodic {periodic:?}");
        }
    }

    #[test]
    fn constructor_validates() {
        let d = Domain::new([0.0, 0.0], [1.0, 1.0]);
        assert!(matches!(NeighborSearch::new(d, 0.0), Err(SearchError::InvalidRadius { .. })));
        assert!(matches!(NeighborSearch::new(d, f64::INFINITY), Err(SearchError::InvalidRadius { .. })));
        let p = d.with_periodic([false, true]);
        assert!(matches!(
            NeighborSearch::new(p, 0.34),
            Err(SearchError::PeriodicAxisTooShort { axis: 1, .. })
        ));
        assert!(NeighborSearch::new(p, 1.0 / 3.0).is_ok());
    }
}
