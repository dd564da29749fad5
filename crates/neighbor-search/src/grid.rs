//! The uniform cell grid: how cells are sized, and the counting sort that files points into them.
//!
//! Cells are (at least) one search radius wide, so every neighbour of a point lies in the 3×3
//! block around its cell. Cells are numbered row-major, so the three cells of one block row are
//! adjacent in the cell-sorted arrays: one contiguous range, from which `strips` builds the
//! per-cell candidate lists that the search actually reads.
//!
//! The sort is a counting sort (histogram, prefix sum, stable scatter): linear time, stable, so
//! within a cell the points keep ascending input order, and fully reusable between calls.

use std::ops::Range;

use crate::{Domain, MAX_POINTS, SearchError, par};

/// Points per task in the parallel passes over the input.
const PASS_CHUNK: usize = 4096;

/// Relative slack per cell of grid span by which cells are made wider than the radius.
///
/// The cell index `floor((x - origin) / width)` is computed in floating point; over a span of `n`
/// cells its error is a few ulps of `n`. Two points closer than the radius must never be filed
/// two cells apart, so the width gets a margin of about `n` ulps, far below anything measurable.
const WIDTH_SLACK_PER_CELL: f64 = 4e-15;

/// Geometry of the grid: where it starts, how wide its cells are, how many there are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct GridPlan {
    /// Coordinates of the lower corner of cell (0, 0).
    pub(crate) origin: [f64; 2],
    /// Reciprocal cell width per axis; 0 when all points share one cell along an axis.
    pub(crate) inv_width: [f64; 2],
    /// Number of cells per axis; at least 3 along a periodic axis.
    pub(crate) dims: [usize; 2],
}

impl GridPlan {
    /// Sizes the grid for `count` points with bounding box `lo..hi` (used on non-periodic axes).
    ///
    /// The total number of cells is capped near four per point (a few sparse points spread far
    /// apart would otherwise ask for a huge, empty grid); the cap only ever widens cells.
    pub(crate) fn new(domain: &Domain, radius: f64, lo: [f64; 2], hi: [f64; 2], count: usize) -> Self {
        let cap = count.saturating_mul(4).clamp(16, u32::MAX as usize);
        let mut origin = [0.0; 2];
        let mut span = [0.0; 2];
        let mut width = [0.0; 2];
        let mut dims = [1usize; 2];
        let mut min_dims = [1usize; 2];
        for axis in 0..2 {
            let periodic = domain.periodic[axis];
            (origin[axis], span[axis]) = if periodic {
                (domain.min[axis], domain.max[axis] - domain.min[axis])
            } else {
                (lo[axis], hi[axis] - lo[axis])
            };
            width[axis] = radius * (1.0 + WIDTH_SLACK_PER_CELL * (span[axis] / radius + 4.0));
            let cells = (span[axis] / width[axis]).floor();
            dims[axis] = if periodic {
                min_dims[axis] = 3;
                // A period of 3 radii or a bit more still gets 3 cells: with 3 cells every cell is
                // adjacent to every other, so exact adjacency does not depend on the margin.
                clamp_cells(cells, cap).max(3)
            } else {
                clamp_cells(cells + 1.0, cap)
            };
        }
        while dims[0].saturating_mul(dims[1]) > cap {
            let axis = if dims[0] >= dims[1] { 0 } else { 1 };
            let other = 1 - axis;
            let reducible = |a: usize| dims[a] > min_dims[a];
            let a = if reducible(axis) {
                axis
            } else if reducible(other) {
                other
            } else {
                break;
            };
            dims[a] = (dims[a] / 2).max(min_dims[a]);
        }
        let mut inv_width = [0.0; 2];
        for axis in 0..2 {
            let n = dims[axis] as f64;
            let w = if domain.periodic[axis] { span[axis] / n } else { width[axis].max(span[axis] / n) };
            // An infinite width (absurd spans or radii) means one cell in effect: index 0 always.
            inv_width[axis] = if w.is_finite() { 1.0 / w } else { 0.0 };
        }
        Self { origin, inv_width, dims }
    }

    /// Number of cells in the grid.
    pub(crate) fn num_cells(&self) -> usize {
        self.dims[0] * self.dims[1]
    }

    /// Cell coordinates of a (wrapped) point; out-of-range rounding is clamped to the edge cells.
    #[inline(always)]
    pub(crate) fn cell_coords(&self, p: [f64; 2]) -> [usize; 2] {
        // `as usize` saturates and maps NaN to 0, so this never panics whatever the input.
        let cx = ((p[0] - self.origin[0]) * self.inv_width[0]) as usize;
        let cy = ((p[1] - self.origin[1]) * self.inv_width[1]) as usize;
        [cx.min(self.dims[0] - 1), cy.min(self.dims[1] - 1)]
    }

    /// Row-major cell id of a (wrapped) point.
    #[inline(always)]
    pub(crate) fn cell_id(&self, p: [f64; 2]) -> usize {
        let [cx, cy] = self.cell_coords(p);
        cy * self.dims[0] + cx
    }
}

/// Converts a wanted cell count to an integer in `1..=cap`.
fn clamp_cells(cells: f64, cap: usize) -> usize {
    // NaN and negative counts (degenerate spans) become a single cell.
    if cells >= cap as f64 { cap } else { (cells as usize).max(1) }
}

/// Points filed by cell, with all buffers kept between rebuilds.
#[derive(Clone, Debug, Default)]
pub(crate) struct CellGrid {
    /// Cell id of every input point, in input order.
    pub(crate) cell_of: Vec<u32>,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted positions of cell `c`'s points.
    pub(crate) cell_start: Vec<u32>,
    /// Wrapped x coordinates in cell order. Kept apart from y (structure of arrays) so that
    /// distance tests run on whole vector registers.
    pub(crate) sorted_x: Vec<f64>,
    /// Wrapped y coordinates in cell order.
    pub(crate) sorted_y: Vec<f64>,
    /// Input index of each sorted entry; ascending within a cell.
    pub(crate) sorted_id: Vec<u32>,
    /// Scatter cursors, one per cell.
    cursor: Vec<u32>,
}

/// What one pass over a slice of points learnt: the first bad coordinate and the bounding box.
#[derive(Clone, Copy, Debug)]
struct Survey {
    first_bad: Option<(usize, usize, f64)>,
    lo: [f64; 2],
    hi: [f64; 2],
}

impl Survey {
    const EMPTY: Self = Self { first_bad: None, lo: [f64::INFINITY; 2], hi: [f64::NEG_INFINITY; 2] };

    /// Combines two surveys; min/max and "earliest index" do not depend on the combining order.
    fn merge(self, other: Self) -> Self {
        let first_bad = match (self.first_bad, other.first_bad) {
            (Some(a), Some(b)) => Some(if a.0 <= b.0 { a } else { b }),
            (a, b) => a.or(b),
        };
        Self {
            first_bad,
            lo: [self.lo[0].min(other.lo[0]), self.lo[1].min(other.lo[1])],
            hi: [self.hi[0].max(other.hi[0]), self.hi[1].max(other.hi[1])],
        }
    }
}

/// One task's share of the scatter: a range of cells and the sorted slots they own.
struct ScatterPart<'a> {
    cells: Range<usize>,
    cursor: &'a mut [u32],
    x: &'a mut [f64],
    y: &'a mut [f64],
    id: &'a mut [u32],
}

impl CellGrid {
    /// Re-files `points` into a grid of cells at least `radius` wide.
    ///
    /// Returns the grid's geometry. On error nothing has changed: validation runs before any
    /// buffer is touched.
    pub(crate) fn rebuild<P: Copy + Into<[f64; 2]> + Sync>(
        &mut self,
        points: &[P],
        domain: &Domain,
        radius: f64,
    ) -> Result<GridPlan, SearchError> {
        let n = points.len();
        if n > MAX_POINTS {
            return Err(SearchError::TooManyPoints { count: n, max: MAX_POINTS });
        }
        let survey = par::map_reduce_chunks(
            points,
            PASS_CHUNK,
            |c, chunk| survey(chunk, c * PASS_CHUNK),
            || Survey::EMPTY,
            Survey::merge,
        );
        if let Some((index, axis, value)) = survey.first_bad {
            return Err(SearchError::NonFiniteCoordinate { index, axis, value });
        }
        let plan = GridPlan::new(domain, radius, survey.lo, survey.hi, n);

        self.cell_of.resize(n, 0);
        par::zip_chunks_mut(&mut self.cell_of, points, PASS_CHUNK, |_, ids, pts| {
            for (id, &p) in ids.iter_mut().zip(pts) {
                // Fits: the plan caps the cell count at u32::MAX.
                *id = plan.cell_id(domain.wrap(p.into())) as u32;
            }
        });

        // Histogram into cell_start[c + 1], then prefix-sum so cell_start[c] is where c begins.
        let cells = plan.num_cells();
        self.cell_start.clear();
        self.cell_start.resize(cells + 1, 0);
        for &c in &self.cell_of {
            self.cell_start[c as usize + 1] += 1;
        }
        let mut running = 0u32;
        for s in &mut self.cell_start {
            running += *s;
            *s = running;
        }

        // Stable scatter, split by destination: each task owns a run of cells (and so a run of
        // sorted slots) and files, in input order, the points that fall in it. Reading `cell_of`
        // once per task is cheap next to the random writes it parallelises.
        self.cursor.clear();
        self.cursor.extend_from_slice(&self.cell_start[..cells]);
        self.sorted_x.resize(n, 0.0);
        self.sorted_y.resize(n, 0.0);
        self.sorted_id.resize(n, 0);
        let whole = ScatterPart {
            cells: 0..cells,
            cursor: &mut self.cursor[..],
            x: &mut self.sorted_x[..],
            y: &mut self.sorted_y[..],
            id: &mut self.sorted_id[..],
        };
        let tasks = par::threads().min(n / SCATTER_MIN_POINTS).max(1);
        scatter(points, domain, &self.cell_of, &self.cell_start, whole, tasks);
        Ok(plan)
    }
}

/// Points below which a scatter task is not split further.
const SCATTER_MIN_POINTS: usize = 64 * 1024;

/// Files the points whose cells lie in `part.cells` into `part`'s slots, using `tasks` tasks.
///
/// The split only changes who writes which slots, never their contents, so the result does not
/// depend on the number of tasks.
fn scatter<P: Copy + Into<[f64; 2]> + Sync>(
    points: &[P],
    domain: &Domain,
    cell_of: &[u32],
    cell_start: &[u32],
    part: ScatterPart<'_>,
    tasks: usize,
) {
    if tasks <= 1 || part.cells.len() < 2 {
        let (first, base) = (part.cells.start, cell_start[part.cells.start] as usize);
        let (lo, hi) = (part.cells.start as u32, part.cells.end as u32);
        for (i, (&c, &p)) in cell_of.iter().zip(points).enumerate() {
            if (lo..hi).contains(&c) {
                let slot = &mut part.cursor[c as usize - first];
                let s = *slot as usize - base;
                *slot += 1;
                let [x, y] = domain.wrap(p.into());
                part.x[s] = x;
                part.y[s] = y;
                part.id[s] = i as u32;
            }
        }
        return;
    }
    // Split where the slots divide in proportion to the tasks on each side.
    let (lo, hi) = (cell_start[part.cells.start], cell_start[part.cells.end]);
    let left_tasks = tasks / 2;
    let target = lo + ((u64::from(hi - lo) * left_tasks as u64) / tasks as u64) as u32;
    let mid = (part.cells.start + cell_start[part.cells.clone()].partition_point(|&s| s < target))
        .clamp(part.cells.start + 1, part.cells.end - 1);
    let slots = (cell_start[mid] - lo) as usize;
    let (cursor_l, cursor_r) = part.cursor.split_at_mut(mid - part.cells.start);
    let (x_l, x_r) = part.x.split_at_mut(slots);
    let (y_l, y_r) = part.y.split_at_mut(slots);
    let (id_l, id_r) = part.id.split_at_mut(slots);
    let left = ScatterPart { cells: part.cells.start..mid, cursor: cursor_l, x: x_l, y: y_l, id: id_l };
    let right = ScatterPart { cells: mid..part.cells.end, cursor: cursor_r, x: x_r, y: y_r, id: id_r };
    par::join(
        || scatter(points, domain, cell_of, cell_start, left, left_tasks),
        || scatter(points, domain, cell_of, cell_start, right, tasks - left_tasks),
    );
}

/// Surveys one slice of points whose first element has input index `base`.
fn survey<P: Copy + Into<[f64; 2]>>(points: &[P], base: usize) -> Survey {
    let mut s = Survey::EMPTY;
    for (k, &p) in points.iter().enumerate() {
        let q: [f64; 2] = p.into();
        for (axis, &v) in q.iter().enumerate() {
            if !v.is_finite() {
                s.first_bad = Some((base + k, axis, v));
                return s;
            }
            s.lo[axis] = s.lo[axis].min(v);
            s.hi[axis] = s.hi[axis].max(v);
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plan_uses_radius_wide_cells_over_the_bounding_box() {
        let d = Domain::new([0.0, 0.0], [1.0, 1.0]);
        let plan = GridPlan::new(&d, 0.1, [-0.5, 0.0], [1.5, 1.0], 1000);
        assert_eq!(plan.dims, [20, 10]);
        assert_eq!(plan.origin, [-0.5, 0.0]);
        assert!(1.0 / plan.inv_width[0] >= 0.1);
    }

    #[test]
    fn periodic_axes_tile_the_period_with_at_least_three_cells() {
        let d = Domain::new([0.0, 0.0], [1.0, 0.3]).with_periodic([true, true]);
        let plan = GridPlan::new(&d, 0.1, [0.0; 2], [0.0; 2], 1000);
        assert_eq!(plan.dims[1], 3);
        assert!(plan.dims[0] >= 9 && plan.dims[0] <= 10);
        assert_eq!(plan.origin, [0.0, 0.0]);
    }

    #[test]
    fn sparse_far_points_get_a_capped_grid() {
        let d = Domain::new([0.0, 0.0], [1.0, 1.0]);
        let plan = GridPlan::new(&d, 1e-6, [0.0, 0.0], [1e6, 1e6], 10);
        assert!(plan.num_cells() <= 40);
        let huge = GridPlan::new(&d, 1.0, [-f64::MAX, 0.0], [f64::MAX, 0.0], 10);
        assert_eq!(huge.dims[0], 1);
        assert_eq!(huge.cell_coords([f64::MAX, 0.0]), [0, 0]);
    }

    #[test]
    fn scatter_does_not_depend_on_the_task_split() {
        let d = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, false]);
        let pts: Vec<[f64; 2]> =
            (0..5000).map(|i| [(i * 7919 % 5000) as f64 / 4000.0, (i % 97) as f64 / 97.0]).collect();
        let mut g = CellGrid::default();
        let plan = g.rebuild(&pts, &d, 0.05).unwrap();
        let cells = plan.num_cells();
        for tasks in 1..6 {
            let mut cursor = g.cell_start[..cells].to_vec();
            let (mut x, mut y, mut id) = (vec![0.0; pts.len()], vec![0.0; pts.len()], vec![0; pts.len()]);
            let part =
                ScatterPart { cells: 0..cells, cursor: &mut cursor, x: &mut x, y: &mut y, id: &mut id };
            scatter(&pts, &d, &g.cell_of, &g.cell_start, part, tasks);
            assert_eq!((&x, &y, &id), (&g.sorted_x, &g.sorted_y, &g.sorted_id), "{tasks} tasks");
        }
    }

    #[test]
    fn counting_sort_is_stable_and_complete() {
        let d = Domain::new([0.0, 0.0], [1.0, 1.0]);
        let pts: Vec<[f64; 2]> =
            (0..200).map(|i| [(i * 37 % 100) as f64 / 100.0, (i % 7) as f64 / 7.0]).collect();
        let mut g = CellGrid::default();
        let cells = g.rebuild(&pts, &d, 0.2).unwrap().num_cells();
        assert_eq!(g.cell_start.len(), cells + 1);
        assert_eq!(g.cell_start[cells] as usize, pts.len());
        for c in 0..cells {
            let run = &g.sorted_id[g.cell_start[c] as usize..g.cell_start[c + 1] as usize];
            assert!(run.windows(2).all(|w| w[0] < w[1]), "cell {c} not in input order");
            assert!(run.iter().all(|&i| g.cell_of[i as usize] as usize == c));
        }
        for (s, &i) in g.sorted_id.iter().enumerate() {
            assert_eq!([g.sorted_x[s], g.sorted_y[s]], pts[i as usize]);
        }
        let mut seen = g.sorted_id.clone();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(k, &i)| k as u32 == i));
    }
}
