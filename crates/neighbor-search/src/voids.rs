//! The largest hole in a point set: the radius of the largest circle centred inside the box that
//! holds no point, found by sampling the box on a fine grid and taking, at each sample, the
//! distance to its nearest point. Points outside the box (wall particles) bound the holes near
//! the walls. A square lattice of spacing Δx has holes of Δx/√2 ≈ 0.71 Δx; a hole much larger
//! than the spacing is a place the particles have left empty.

use crate::domain::Domain;

/// Coarse samples per spacing along each axis; the best of them are then refined, so the radius
/// is exact (to 1e-3 Δx) for the largest holes.
const SAMPLES_PER_SPACING: f64 = 4.0;

/// The radius of the largest empty circle centred in the box of `domain` among `points`, with
/// `spacing` the particle spacing Δx; radii beyond `cap` are reported as `cap` (a hole that size
/// is already a failure, and the search stays local). Periodic axes wrap.
pub fn largest_void<P: Copy + Into<[f64; 2]>>(points: &[P], domain: &Domain, spacing: f64, cap: f64) -> f64 {
    largest_void_at(points, domain, spacing, cap).radius
}

/// The largest empty circle of a point set: where it is and how large.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Void {
    /// Its radius, at most the search's cap.
    pub radius: f64,
    /// Its centre, inside the box (for an empty point set, the box's centre).
    pub centre: [f64; 2],
}

/// [`largest_void`] with the hole's centre, so that a run can say where to look.
pub fn largest_void_at<P: Copy + Into<[f64; 2]>>(
    points: &[P],
    domain: &Domain,
    spacing: f64,
    cap: f64,
) -> Void {
    let (min, max) = (domain.min, domain.max);
    if points.is_empty() || !(spacing > 0.0 && cap > 0.0) {
        let centre = [0.5 * (min[0] + max[0]), 0.5 * (min[1] + max[1])];
        return Void { radius: cap.max(0.0), centre };
    }
    // Cells of one spacing; the nearest point is searched ring by ring, so a sample looks at
    // about nine cells, and at more only inside a hole.
    let cell = spacing;
    let rings = (cap / cell).ceil() as i64 + 1;
    let nx = (((max[0] - min[0]) / cell).ceil() as usize + 2 * rings as usize).max(1);
    let ny = (((max[1] - min[1]) / cell).ceil() as usize + 2 * rings as usize).max(1);
    let margin = rings as f64;
    let cell_of = |p: [f64; 2]| -> Option<(usize, usize)> {
        let p = domain.wrap(p);
        let i = ((p[0] - min[0]) / cell).floor() + margin;
        let j = ((p[1] - min[1]) / cell).floor() + margin;
        (i >= 0.0 && j >= 0.0 && (i as usize) < nx && (j as usize) < ny).then_some((i as usize, j as usize))
    };
    let mut count = vec![0usize; nx * ny + 1];
    for p in points {
        if let Some((i, j)) = cell_of((*p).into()) {
            count[j * nx + i + 1] += 1;
        }
    }
    for k in 1..count.len() {
        count[k] += count[k - 1];
    }
    let mut fill = count.clone();
    let mut sorted = vec![[0.0; 2]; count[nx * ny]];
    for p in points {
        let p: [f64; 2] = (*p).into();
        if let Some((i, j)) = cell_of(p) {
            sorted[fill[j * nx + i]] = domain.wrap(p);
            fill[j * nx + i] += 1;
        }
    }
    let periodic = domain.periodic;
    // The cells of the box proper along each axis, for wrapping periodic neighbours.
    let inner = [nx as i64 - 2 * rings, ny as i64 - 2 * rings];
    let wrapped = |c: i64, n: usize, axis: usize| -> Option<usize> {
        if periodic[axis] && (c < rings || c >= rings + inner[axis]) {
            Some(((c - rings).rem_euclid(inner[axis]) + rings) as usize)
        } else {
            (c >= 0 && c < n as i64).then_some(c as usize)
        }
    };
    // Squared distance from x to its nearest point, at most cap².
    let nearest2 = |x: [f64; 2]| -> f64 {
        let Some((ci, cj)) = cell_of(x) else { return 0.0 };
        let mut best = cap * cap;
        for r in 0..=rings {
            for dj in -r..=r {
                for di in -r..=r {
                    if di.abs().max(dj.abs()) != r {
                        continue;
                    }
                    let (Some(i), Some(j)) = (wrapped(ci as i64 + di, nx, 0), wrapped(cj as i64 + dj, ny, 1))
                    else {
                        continue;
                    };
                    let k = j * nx + i;
                    for q in &sorted[count[k]..count[k + 1]] {
                        let d = domain.displacement(x, *q);
                        best = best.min(d[0] * d[0] + d[1] * d[1]);
                    }
                }
            }
            // Every cell of a later ring is at least r cells away along one axis.
            if best <= (r as f64 * cell).powi(2) {
                break;
            }
        }
        best
    };
    // Coarse samples, then the best of them refined by hill climbing on the distance to the
    // nearest point (the largest empty circle's centre is a local maximum of it).
    let step = spacing / SAMPLES_PER_SPACING;
    let mx = ((max[0] - min[0]) / step).floor() as usize;
    let my = ((max[1] - min[1]) / step).floor() as usize;
    // The samples come in bands of one cell row (SAMPLES_PER_SPACING sample rows), in
    // parallel, and in each band cell by cell: the points of the 3 × 3 cells around a cell are
    // gathered once for its samples, and a sample whose nearest point among them is within one
    // cell has its exact nearest distance (every other point is farther), the rest go through
    // `nearest2`. Each band keeps its REFINED best by (distance, then row-major index), and the
    // bands merged keep the samples one pass in row-major order would keep.
    let per_cell = SAMPLES_PER_SPACING as usize;
    let bands = my / per_cell + 1;
    let per_band = crate::par::map_range(bands, |band| {
        let mut best = Best::default();
        let mut near: Vec<[f64; 2]> = Vec::with_capacity(32);
        let rows = band * per_cell..((band + 1) * per_cell).min(my + 1);
        for column in 0..=mx / per_cell {
            let cols = column * per_cell..((column + 1) * per_cell).min(mx + 1);
            // The cell of the block's first sample, and its neighbours' points.
            let first = [min[0] + cols.start as f64 * step, min[1] + rows.start as f64 * step];
            let home = cell_of(first);
            near.clear();
            if let Some((ci, cj)) = home {
                for dj in -1..=1 {
                    for di in -1..=1 {
                        let (Some(i), Some(j)) =
                            (wrapped(ci as i64 + di, nx, 0), wrapped(cj as i64 + dj, ny, 1))
                        else {
                            continue;
                        };
                        let k = j * nx + i;
                        near.extend_from_slice(&sorted[count[k]..count[k + 1]]);
                    }
                }
            }
            for b in rows.clone() {
                for a in cols.clone() {
                    let x = [min[0] + a as f64 * step, min[1] + b as f64 * step];
                    if x[0] > max[0] || x[1] > max[1] {
                        continue;
                    }
                    let mut d = cap * cap;
                    let at_home = home.is_some() && cell_of(x) == home;
                    if at_home {
                        for q in &near {
                            let e = domain.displacement(x, *q);
                            d = d.min(e[0] * e[0] + e[1] * e[1]);
                        }
                    }
                    if !at_home || d > cell * cell {
                        d = nearest2(x);
                    }
                    best.offer(Candidate { d, index: b * (mx + 1) + a, x });
                }
            }
        }
        best.0
    });
    let mut best = Best::default();
    for candidate in per_band.into_iter().flatten() {
        best.offer(candidate);
    }
    let best: Vec<(f64, [f64; 2])> = best.0.into_iter().map(|c| (c.d, c.x)).collect();
    let clamp = |x: [f64; 2]| [x[0].clamp(min[0], max[0]), x[1].clamp(min[1], max[1])];
    let mut largest = (-1.0, [0.0; 2]);
    for (mut d, mut x) in best {
        let mut h = step / 2.0;
        while h > spacing * 1e-3 {
            let mut moved = false;
            for (sx, sy) in [
                (1.0, 0.0),
                (-1.0, 0.0),
                (0.0, 1.0),
                (0.0, -1.0),
                (1.0, 1.0),
                (1.0, -1.0),
                (-1.0, 1.0),
                (-1.0, -1.0),
            ] {
                let y = clamp([x[0] + sx * h, x[1] + sy * h]);
                let e = nearest2(y);
                if e > d {
                    (d, x, moved) = (e, y, true);
                }
            }
            if !moved {
                h /= 2.0;
            }
        }
        // The first of equal radii wins, so the centre does not depend on rounding order.
        if d > largest.0 {
            largest = (d, x);
        }
    }
    Void { radius: largest.0.max(0.0).sqrt(), centre: largest.1 }
}

/// A coarse sample: its squared distance to the nearest point, its row-major index and where.
#[derive(Clone, Copy, Debug)]
struct Candidate {
    d: f64,
    index: usize,
    x: [f64; 2],
}

/// The [`REFINED`] best samples offered, best first: farther from the nearest point first, the
/// smaller index first among equals.
#[derive(Debug, Default)]
struct Best(Vec<Candidate>);

impl Best {
    fn offer(&mut self, c: Candidate) {
        if self.0.len() == REFINED && c.d < self.0[REFINED - 1].d {
            return;
        }
        let ahead = |e: &Candidate| e.d > c.d || (e.d == c.d && e.index < c.index);
        let at = self.0.partition_point(ahead);
        if at < REFINED {
            self.0.insert(at, c);
            self.0.truncate(REFINED);
        }
    }
}

/// How many of the best coarse samples are refined.
const REFINED: usize = 32;

/// The radius of the largest empty circle through one point, given the offsets to its
/// neighbours, capped at `cap`: the size of the hole the point sits on the edge of.
///
/// Exact, by inversion about the point: the circle through it with centre c holds the
/// neighbour d exactly when 2 c·d > |d|², that is when c·y > 1/2 for the inverted point
/// y = d/|d|². The centres of empty circles form the polygon {c : c·y_j ≤ 1/2 for all j}, the
/// polar of the inverted points' convex hull, and the largest |c| is one of its corners: the
/// circumcentre of the point and two neighbours adjacent on that hull. Where the neighbours lie
/// all to one side (the point is on a free surface) the circles are unbounded and `cap` is
/// returned. Only offsets within 2 `cap` can bound a circle of radius `cap`, so only those are
/// read; a point of a square lattice gets Δx/√2. The offsets may be taken either way round
/// (x_j − x_i or x_i − x_j), and a neighbourhood mirrored in either axis gets the same radius
/// bit for bit.
pub fn empty_circle_through<P: Copy + Into<[f64; 2]>>(offsets: &[P], cap: f64) -> f64 {
    const STACK: usize = 64;
    let reach2 = 4.0 * cap * cap;
    // One pass over the offsets: those that can bound the circle, with their inverses, on the
    // stack; past 64 of them (more than a compressed fluid has) the rest go to the heap.
    let mut points = [([0.0; 2], [0.0; 2]); STACK];
    let mut count = 0;
    let mut spilled: Vec<([f64; 2], [f64; 2])> = Vec::new();
    for d in offsets {
        let d: [f64; 2] = (*d).into();
        let d2 = d[0] * d[0] + d[1] * d[1];
        if d2 > 0.0 && d2 < reach2 {
            let entry = ([d[0] / d2, d[1] / d2], d);
            if count < STACK {
                points[count] = entry;
            } else {
                if spilled.is_empty() {
                    spilled.extend_from_slice(&points);
                }
                spilled.push(entry);
            }
            count += 1;
        }
    }
    if count <= STACK {
        let mut hull = [0usize; 2 * STACK + 1];
        largest_through(&mut points[..count], &mut hull, cap)
    } else {
        let mut hull = vec![0usize; 2 * count + 1];
        largest_through(&mut spilled, &mut hull, cap)
    }
}

/// [`empty_circle_through`] on (inverted, original) offset pairs, with `hull` room for
/// 2 n + 1 indices.
fn largest_through(points: &mut [([f64; 2], [f64; 2])], hull: &mut [usize], cap: f64) -> f64 {
    let n = points.len();
    if n < 3 {
        return cap;
    }
    points.sort_unstable_by(|p, q| p.0[0].total_cmp(&q.0[0]).then(p.0[1].total_cmp(&q.0[1])));
    let y = |k: usize| points[k].0;
    let cross =
        |o: [f64; 2], a: [f64; 2], b: [f64; 2]| (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0]);
    // Andrew's monotone chain, counter-clockwise, points on an edge left out.
    let mut k = 0;
    for i in 0..n {
        while k >= 2 && cross(y(hull[k - 2]), y(hull[k - 1]), y(i)) <= 0.0 {
            k -= 1;
        }
        hull[k] = i;
        k += 1;
    }
    let lower = k + 1;
    for i in (0..n - 1).rev() {
        while k >= lower && cross(y(hull[k - 2]), y(hull[k - 1]), y(i)) <= 0.0 {
            k -= 1;
        }
        hull[k] = i;
        k += 1;
    }
    // hull[..k] closes on itself: hull[k − 1] is hull[0].
    if k < 4 {
        return cap;
    }
    let mut largest: f64 = 0.0;
    for e in hull[..k].windows(2) {
        let (a, b) = (points[e[0]], points[e[1]]);
        // The point must lie strictly inside the hull, or the empty circles are unbounded.
        if cross(a.0, b.0, [0.0, 0.0]) <= 0.0 {
            return cap;
        }
        let (a, b) = (a.1, b.1);
        let (a2, b2) = (a[0] * a[0] + a[1] * a[1], b[0] * b[0] + b[1] * b[1]);
        let det = 2.0 * (a[0] * b[1] - a[1] * b[0]);
        let centre = [(b[1] * a2 - a[1] * b2) / det, (a[0] * b2 - b[0] * a2) / det];
        largest = largest.max(centre[0].hypot(centre[1]));
    }
    largest.min(cap)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Numbers uniform in [0, 1) from a fixed linear congruential sequence.
    fn uniform_sequence(mut seed: u64) -> impl FnMut() -> f64 {
        move || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    fn lattice(n: usize, dx: f64) -> Vec<[f64; 2]> {
        (0..n * n).map(|k| [((k % n) as f64 + 0.5) * dx, ((k / n) as f64 + 0.5) * dx]).collect()
    }

    #[test]
    fn a_lattice_has_holes_of_half_a_diagonal_and_a_removed_block_is_found() {
        let dx = 0.05;
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, true]);
        let full = lattice(20, dx);
        let r = largest_void(&full, &domain, dx, 4.0 * dx) / dx;
        assert!((r - 0.5f64.sqrt()).abs() < 1e-3, "{r}");
        // Take out a 3 × 3 block: its centre is 2 spacings from the nearest points left.
        let holed: Vec<[f64; 2]> = full
            .iter()
            .copied()
            .filter(|p| !((0.4..0.55).contains(&p[0]) && (0.4..0.55).contains(&p[1])))
            .collect();
        assert_eq!(holed.len(), 400 - 9);
        let hole = largest_void_at(&holed, &domain, dx, 4.0 * dx);
        assert!((hole.radius / dx - 2.0).abs() < 1e-3, "{hole:?}");
        // The block's points sat at 0.425 … 0.525 on each axis; its centre is the hole's.
        for c in hole.centre {
            assert!((c - 0.475).abs() < 1e-3 * dx, "{hole:?}");
        }
    }

    #[test]
    fn the_empty_circle_through_a_point_is_half_a_diagonal_on_a_lattice_and_the_hole_beside_it() {
        let dx = 0.1;
        // The offsets from a lattice point to its neighbours within 3 Δx.
        let mut offsets = Vec::new();
        for j in -3i32..=3 {
            for i in -3i32..=3 {
                if (i, j) != (0, 0) {
                    offsets.push([f64::from(i) * dx, f64::from(j) * dx]);
                }
            }
        }
        let r = empty_circle_through(&offsets, 1.5 * dx) / dx;
        assert!((r - 0.5f64.sqrt()).abs() < 1e-3, "{r}");
        // The same lattice read to 8 Δx with a cap of 3 Δx: 112 offsets within reach, more than
        // the stack holds.
        let mut wide = Vec::new();
        for j in -8i32..=8 {
            for i in -8i32..=8 {
                if (i, j) != (0, 0) {
                    wide.push([f64::from(i) * dx, f64::from(j) * dx]);
                }
            }
        }
        let within = wide.iter().filter(|d| d[0] * d[0] + d[1] * d[1] < 36.0 * dx * dx).count();
        assert!(within > 64, "{within}");
        let r = empty_circle_through(&wide, 3.0 * dx) / dx;
        assert!((r - 0.5f64.sqrt()).abs() < 1e-3, "{r}");
        // Take out the 2 × 2 block beside the point: the largest hole, as the grid search finds
        // it on the same points, is a circle through the point of radius |(1.5, 0.5)| Δx.
        let holed: Vec<[f64; 2]> = offsets
            .iter()
            .copied()
            .filter(|d| !((0.05..0.25).contains(&d[0]) && (-0.05..0.15).contains(&d[1])))
            .collect();
        assert_eq!(holed.len(), offsets.len() - 4);
        let r = empty_circle_through(&holed, 3.0 * dx);
        let mut points = holed.clone();
        points.push([0.0, 0.0]);
        let domain = Domain::new([-0.35, -0.35], [0.35, 0.35]);
        let grid = largest_void(&points, &domain, dx, 3.0 * dx);
        assert!((r - grid).abs() < 2e-3 * dx, "through the point {r}, grid {grid}");
        assert!((r / dx - 2.5f64.sqrt()).abs() < 1e-9, "{r}");
        // Capped, and the same with the offsets taken the other way round.
        let reversed: Vec<[f64; 2]> = holed.iter().map(|d| [-d[0], -d[1]]).collect();
        assert_eq!(empty_circle_through(&reversed, 0.9 * dx), 0.9 * dx);
        assert!((empty_circle_through(&reversed, 3.0 * dx) - r).abs() < 1e-12);
    }

    #[test]
    fn a_mirrored_neighbourhood_gets_the_same_empty_circle_bit_for_bit() {
        // A disordered neighbourhood, with a vacancy, from a fixed linear congruential sequence.
        let dx = 0.1;
        let mut uniform = uniform_sequence(12345);
        let mut jitter = || (uniform() - 0.5) * 0.3 * dx;
        let mut offsets = Vec::new();
        for j in -2i32..=2 {
            for i in -2i32..=2 {
                if (i, j) != (0, 0) && (i, j) != (1, 0) {
                    offsets.push([f64::from(i) * dx + jitter(), f64::from(j) * dx + jitter()]);
                }
            }
        }
        let r = empty_circle_through(&offsets, 2.0 * dx);
        assert!(r > 0.8 * dx, "the vacancy is a hole: {r}");
        for mirror in [[1.0, -1.0], [-1.0, 1.0]] {
            let m: Vec<[f64; 2]> = offsets.iter().map(|d| [mirror[0] * d[0], mirror[1] * d[1]]).collect();
            assert_eq!(empty_circle_through(&m, 2.0 * dx).to_bits(), r.to_bits(), "{mirror:?}");
        }
    }

    #[test]
    fn the_empty_circle_through_a_point_matches_a_dense_search_and_a_free_surface_is_capped() {
        // The radius along one direction n is min |d|²/(2 d·n) over d·n > 0; the largest over
        // 20 000 directions approaches the exact answer from below, to within its angular
        // resolution.
        let dense = |offsets: &[[f64; 2]], cap: f64| -> f64 {
            (0..20_000)
                .map(|k| {
                    let a = f64::from(k) * std::f64::consts::TAU / 20_000.0;
                    let n = [a.cos(), a.sin()];
                    offsets
                        .iter()
                        .filter(|d| d[0] * n[0] + d[1] * n[1] > 0.0)
                        .map(|d| (d[0] * d[0] + d[1] * d[1]) / (2.0 * (d[0] * n[0] + d[1] * n[1])))
                        .fold(cap, f64::min)
                })
                .fold(0.0, f64::max)
        };
        let dx = 0.1;
        let mut seed = 99u64;
        let mut uniform = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..20 {
            let mut offsets = Vec::new();
            for j in -3i32..=3 {
                for i in -3i32..=3 {
                    // A lattice with a third of its points taken out and the rest moved by up to
                    // 0.2 Δx each way: holes of all sizes.
                    let (jx, jy, keep) = (uniform(), uniform(), uniform());
                    if (i, j) != (0, 0) && keep > 0.33 {
                        offsets.push([
                            (f64::from(i) + 0.4 * (jx - 0.5)) * dx,
                            (f64::from(j) + 0.4 * (jy - 0.5)) * dx,
                        ]);
                    }
                }
            }
            let exact = empty_circle_through(&offsets, 2.0 * dx);
            let sampled = dense(&offsets, 2.0 * dx);
            assert!(
                exact >= sampled - 1e-12 && exact - sampled < 1e-3 * dx,
                "exact {exact}, sampled {sampled}"
            );
        }
        // All neighbours on one side: a free surface, whose empty circles have no bound.
        let half: Vec<[f64; 2]> =
            (0..10).map(|k| [f64::from(k - 5) * dx, -(1.0 + f64::from(k % 3)) * dx]).collect();
        assert_eq!(empty_circle_through(&half, 1.5 * dx), 1.5 * dx);
    }

    #[test]
    fn points_outside_the_box_bound_the_holes_at_walls_and_big_holes_are_capped() {
        let dx = 0.1;
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]);
        // The lattice and a ring of wall points around it.
        let mut points = lattice(10, dx);
        for k in -1..=10 {
            let c = (f64::from(k) + 0.5) * dx;
            points.extend([[c, -0.05], [c, 1.05], [-0.05, c], [1.05, c]]);
        }
        let r = largest_void(&points, &domain, dx, 4.0 * dx) / dx;
        assert!(r <= 0.5f64.sqrt() + 1e-9, "{r}");
        let r = largest_void(&[[0.05, 0.05]], &domain, dx, 3.0 * dx) / dx;
        assert!((r - 3.0).abs() < 1e-12, "capped: {r}");
    }

    #[test]
    fn the_largest_void_is_the_largest_nearest_distance_of_a_dense_brute_force_search() {
        // Perturbed lattices with a few particles removed, in a periodic box and in a walled
        // one: no point of a grid eight times finer than the lattice is farther from its nearest
        // particle than the radius found, and the best of them is within the grid's resolution.
        let dx = 0.1;
        let mut uniform = uniform_sequence(7);
        for periodic in [true, false] {
            let mut domain = Domain::new([0.0, 0.0], [1.2, 0.9]);
            if periodic {
                domain = domain.with_periodic([true, true]);
            }
            let mut points = Vec::new();
            for j in 0..9 {
                for i in 0..12 {
                    if (i, j) == (3, 4) || (i, j) == (4, 4) || (i, j) == (9, 1) {
                        continue;
                    }
                    let jitter = [0.3 * (uniform() - 0.5) * dx, 0.3 * (uniform() - 0.5) * dx];
                    points.push([(i as f64 + 0.5) * dx + jitter[0], (j as f64 + 0.5) * dx + jitter[1]]);
                }
            }
            if !periodic {
                for k in -1..=12 {
                    let c = (f64::from(k) + 0.5) * dx;
                    points.extend([[c, -0.05], [c, 0.95]]);
                }
                for k in -1..=9 {
                    let c = (f64::from(k) + 0.5) * dx;
                    points.extend([[-0.05, c], [1.25, c]]);
                }
            }
            let found = largest_void_at(&points, &domain, dx, 4.0 * dx);
            let fine = dx / 8.0;
            let mut brute: f64 = 0.0;
            for b in 0..=(0.9 / fine).round() as usize {
                for a in 0..=(1.2 / fine).round() as usize {
                    let x = [a as f64 * fine, b as f64 * fine];
                    let d = points
                        .iter()
                        .map(|q| {
                            let e = domain.displacement(x, *q);
                            e[0].hypot(e[1])
                        })
                        .fold(f64::INFINITY, f64::min);
                    brute = brute.max(d);
                }
            }
            assert!(found.radius >= brute - 1e-9, "periodic {periodic}: {} < {brute}", found.radius);
            assert!(found.radius <= brute + fine, "periodic {periodic}: {} ≫ {brute}", found.radius);
            assert!(
                found.radius > 0.9 * dx,
                "the removed pair is a hole (a lattice has 0.71): {}",
                found.radius
            );
        }
    }
}
