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
    let mut best: Vec<(f64, [f64; 2])> = Vec::new();
    for b in 0..=my {
        for a in 0..=mx {
            let x = [min[0] + a as f64 * step, min[1] + b as f64 * step];
            if x[0] > max[0] || x[1] > max[1] {
                continue;
            }
            let d = nearest2(x);
            if best.len() < REFINED || d > best[best.len() - 1].0 {
                let at = best.partition_point(|(e, _)| *e >= d);
                best.insert(at, (d, x));
                best.truncate(REFINED);
            }
        }
    }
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

/// How many of the best coarse samples are refined.
const REFINED: usize = 32;

#[cfg(test)]
mod tests {
    use super::*;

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
}
