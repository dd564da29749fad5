//! Strips: for every cell, the points of its three-cell row block (the cell and its left and
//! right neighbours), merged into ascending input order, with their coordinates alongside.
//!
//! Rows of a [`NeighborList`](crate::NeighborList) must be sorted. Read straight from the
//! cell-sorted arrays, a point's candidates come as nine ascending runs, one per cell, and for
//! inputs numbered row by row (the usual lattice set-up) the three runs of each block row
//! interleave, so every row would need a real sort: measured, that was 40% of the search. A strip
//! merges those three runs once per rebuild; a point then reads three strips (one per block row)
//! whose hits are each ascending, and for such inputs nearly in order one after the other, so the
//! final insertion sort has almost nothing to do. Each point is stored in three strips, which
//! costs three copies of the coordinates and a merge per rebuild, far less than the sorts saved.
//!
//! Each strip is padded to a multiple of [`GROUP`] entries with sentinels that never match, so the
//! search tests candidates in whole vector-friendly groups with no ragged tail loop, whose
//! unpredictable exits were measured at several branch mispredictions per point.

use std::ops::Range;

use crate::grid::{CellGrid, GridPlan};
use crate::par;

/// Strip entries below which a group of cell rows is built by one task.
const ROWS_TASK_ENTRIES: usize = 16 * 1024;

/// Strips hold a whole number of groups of this many entries.
pub(crate) const GROUP: usize = 4;

/// Padding coordinate: its distance to any finite point is infinite, even after the minimum
/// image, so `d² < r²` fails.
const SENTINEL_COORD: f64 = f64::INFINITY;

/// Padding id; never written to a list because its distance test always fails.
const SENTINEL_ID: u32 = u32::MAX;

/// All strips of the current grid, stored back to back in cell order.
#[derive(Clone, Debug, Default)]
pub(crate) struct Strips {
    /// `start[c]..start[c + 1]` is the (padded) strip of cell `c` in `x`, `y` and `id`.
    pub(crate) start: Vec<usize>,
    /// Wrapped x coordinates.
    pub(crate) x: Vec<f64>,
    /// Wrapped y coordinates.
    pub(crate) y: Vec<f64>,
    /// Input indices, ascending within each strip (padding last).
    pub(crate) id: Vec<u32>,
}

/// A group of cell rows' share of the strip arrays, handed to one task.
struct RowsOut<'a> {
    x: &'a mut [f64],
    y: &'a mut [f64],
    id: &'a mut [u32],
}

impl Strips {
    /// Rebuilds every strip from the cell-sorted arrays of `grid`.
    pub(crate) fn rebuild(&mut self, grid: &CellGrid, plan: &GridPlan, periodic_x: bool) {
        let [nx, ny] = plan.dims;
        let cells = nx * ny;
        let count = |c: usize| (grid.cell_start[c + 1] - grid.cell_start[c]) as usize;
        self.start.clear();
        self.start.reserve(cells + 1);
        self.start.push(0);
        let mut total = 0;
        for row in 0..ny {
            for cx in 0..nx {
                let len: usize =
                    window(cx, nx, periodic_x).iter().flatten().map(|&c| count(row * nx + c)).sum();
                total += len.next_multiple_of(GROUP);
                self.start.push(total);
            }
        }
        // The padded total drifts as particles change cells: grow with a quarter to spare, so
        // that the strips stop reallocating after the first builds of a run.
        if self.id.capacity() < total {
            let spare = total + total / 4;
            self.x.reserve(spare - self.x.len());
            self.y.reserve(spare - self.y.len());
            self.id.reserve(spare - self.id.len());
        }
        self.x.resize(total, 0.0);
        self.y.resize(total, 0.0);
        self.id.resize(total, 0);
        let out = RowsOut { x: &mut self.x[..total], y: &mut self.y[..total], id: &mut self.id[..total] };
        let builder = Builder { grid, start: &self.start, nx, periodic_x };
        builder.rows(0..ny, out);
    }
}

/// The cells (columns) of the row block around column `cx`: left, centre, right.
fn window(cx: usize, nx: usize, periodic_x: bool) -> [Option<usize>; 3] {
    if periodic_x {
        // nx >= 3 on a periodic axis, so the three are distinct.
        [Some((cx + nx - 1) % nx), Some(cx), Some((cx + 1) % nx)]
    } else {
        [cx.checked_sub(1), Some(cx), (cx + 1 < nx).then_some(cx + 1)]
    }
}

/// Read-only context of a strip rebuild.
struct Builder<'a> {
    grid: &'a CellGrid,
    start: &'a [usize],
    nx: usize,
    periodic_x: bool,
}

impl Builder<'_> {
    /// Builds the strips of cell rows `rows` into `out`, halving the range across tasks.
    fn rows(&self, rows: Range<usize>, out: RowsOut<'_>) {
        let nx = self.nx;
        let entries = self.start[rows.end * nx] - self.start[rows.start * nx];
        if rows.len() <= 1 || entries <= ROWS_TASK_ENTRIES {
            let base = self.start[rows.start * nx];
            for cell in rows.start * nx..rows.end * nx {
                let (lo, hi) = (self.start[cell] - base, self.start[cell + 1] - base);
                self.strip(cell, &mut out.x[lo..hi], &mut out.y[lo..hi], &mut out.id[lo..hi]);
            }
            return;
        }
        let mid = rows.start + rows.len() / 2;
        let split = self.start[mid * nx] - self.start[rows.start * nx];
        let (x_lo, x_hi) = out.x.split_at_mut(split);
        let (y_lo, y_hi) = out.y.split_at_mut(split);
        let (id_lo, id_hi) = out.id.split_at_mut(split);
        par::join(
            || self.rows(rows.start..mid, RowsOut { x: x_lo, y: y_lo, id: id_lo }),
            || self.rows(mid..rows.end, RowsOut { x: x_hi, y: y_hi, id: id_hi }),
        );
    }

    /// Fills the strip of `cell` (already sliced out of the strip arrays, padding included).
    fn strip(&self, cell: usize, x: &mut [f64], y: &mut [f64], id: &mut [u32]) {
        let g = self.grid;
        let nx = self.nx;
        let (row, cx) = (cell / nx, cell % nx);
        let range = |c: Option<usize>| match c {
            Some(c) => g.cell_start[row * nx + c] as usize..g.cell_start[row * nx + c + 1] as usize,
            None => 0..0,
        };
        let sources = window(cx, nx, self.periodic_x).map(range);
        let len: usize = sources.iter().map(|s| s.len()).sum();
        x[len..].fill(SENTINEL_COORD);
        y[len..].fill(SENTINEL_COORD);
        id[len..].fill(SENTINEL_ID);
        let (x, y, id) = (&mut x[..len], &mut y[..len], &mut id[..len]);

        // Inputs numbered cell by cell (e.g. after `spatial_order`) give disjoint runs: copy them.
        let first = |k: usize| if sources[k].is_empty() { u32::MAX } else { g.sorted_id[sources[k].start] };
        let mut order = [0usize, 1, 2];
        order.sort_by_key(|&k| first(k));
        let disjoint = order.windows(2).all(|w| {
            let (a, b) = (&sources[w[0]], &sources[w[1]]);
            a.is_empty() || b.is_empty() || g.sorted_id[a.end - 1] < g.sorted_id[b.start]
        });
        if disjoint {
            let mut k = 0;
            for &s in &order {
                let src = sources[s].clone();
                let end = k + src.len();
                x[k..end].copy_from_slice(&g.sorted_x[src.clone()]);
                y[k..end].copy_from_slice(&g.sorted_y[src.clone()]);
                id[k..end].copy_from_slice(&g.sorted_id[src]);
                k = end;
            }
            return;
        }

        // Three-way merge by input index; exhausted runs read as u32::MAX.
        let ends = [sources[0].end, sources[1].end, sources[2].end];
        let mut pos = [sources[0].start, sources[1].start, sources[2].start];
        let head = |k: usize, p: usize| if p < ends[k] { g.sorted_id[p] } else { u32::MAX };
        let mut heads = [head(0, pos[0]), head(1, pos[1]), head(2, pos[2])];
        for ((x, y), id) in x.iter_mut().zip(y.iter_mut()).zip(id.iter_mut()) {
            let s01 = usize::from(heads[1] < heads[0]);
            let s = if heads[2] < heads[s01] { 2 } else { s01 };
            let p = pos[s];
            *x = g.sorted_x[p];
            *y = g.sorted_y[p];
            *id = heads[s];
            pos[s] = p + 1;
            heads[s] = head(s, p + 1);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Domain;

    fn check(points: &[[f64; 2]], domain: Domain, radius: f64) {
        let mut grid = CellGrid::default();
        let plan = grid.rebuild(points, &domain, radius).unwrap();
        let mut strips = Strips::default();
        strips.rebuild(&grid, &plan, domain.periodic[0]);
        let [nx, ny] = plan.dims;
        for row in 0..ny {
            for cx in 0..nx {
                let c = row * nx + cx;
                let padded = &strips.id[strips.start[c]..strips.start[c + 1]];
                assert_eq!(padded.len() % GROUP, 0);
                let real = padded.iter().take_while(|&&i| i != SENTINEL_ID).count();
                assert!(real + GROUP > padded.len() && padded[real..].iter().all(|&i| i == SENTINEL_ID));
                let ids = &padded[..real];
                assert!(ids.windows(2).all(|w| w[0] < w[1]), "strip {c} not ascending");
                let mut want: Vec<u32> = window(cx, nx, domain.periodic[0])
                    .iter()
                    .flatten()
                    .flat_map(|&col| {
                        let cell = row * nx + col;
                        grid.sorted_id[grid.cell_start[cell] as usize..grid.cell_start[cell + 1] as usize]
                            .to_vec()
                    })
                    .collect();
                want.sort_unstable();
                assert_eq!(ids, want.as_slice());
                for k in strips.start[c]..strips.start[c] + real {
                    assert_eq!([strips.x[k], strips.y[k]], domain.wrap(points[strips.id[k] as usize]));
                }
                for k in strips.start[c] + real..strips.start[c + 1] {
                    assert_eq!([strips.x[k], strips.y[k]], [SENTINEL_COORD; 2]);
                }
            }
        }
    }

    #[test]
    fn strips_merge_three_cells_in_input_order() {
        // A scrambled lattice: every strip needs a real merge.
        let pts: Vec<[f64; 2]> =
            (0..2000).map(|i| [((i * 7919) % 2000) as f64 / 40.0, (i % 50) as f64]).collect();
        for periodic in [[false, false], [true, false], [false, true], [true, true]] {
            let d = Domain::new([0.0, 0.0], [50.0, 50.0]).with_periodic(periodic);
            check(&pts, d, 1.7);
            check(&pts, d, 16.0);
        }
    }

    #[test]
    fn strips_of_cell_ordered_points_are_copied() {
        let pts: Vec<[f64; 2]> = (0..400).map(|i| [(i / 20) as f64, (i % 20) as f64]).collect();
        check(&pts, Domain::new([0.0, 0.0], [20.0, 20.0]), 3.0);
        check(&[], Domain::new([0.0, 0.0], [1.0, 1.0]), 0.1);
        check(&[[0.5, 0.5]], Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, true]), 0.1);
    }
}
