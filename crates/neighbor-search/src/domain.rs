//! The axis-aligned [`Domain`]: a nominal box, and which of its axes are periodic.
//!
//! The minimum-image arithmetic lives here, in one place, because the cell-grid search and the
//! brute-force reference must compute every displacement with the very same floating-point
//! operations: only then do pairs at exactly the search radius land on the same side of the strict
//! `<` in both.

/// Axis-aligned domain: nominal box and which axes are periodic.
///
/// Along a periodic axis the box `[min, max)` is one period: points are wrapped into it and
/// distances use the minimum image. Along a non-periodic axis the bounds are only nominal; the
/// search spans wherever the points actually are, so points outside the box are still found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Domain {
    /// Lower corner of the box.
    pub min: [f64; 2],
    /// Upper corner of the box.
    pub max: [f64; 2],
    /// Which axes (x, y) are periodic with period `max - min`.
    pub periodic: [bool; 2],
}

impl Domain {
    /// A box from `min` to `max` with no periodic axes.
    pub fn new(min: [f64; 2], max: [f64; 2]) -> Self {
        Self { min, max, periodic: [false, false] }
    }

    /// The same box with the given axes (x, y) made periodic.
    pub fn with_periodic(self, periodic: [bool; 2]) -> Self {
        Self { periodic, ..self }
    }

    /// Edge lengths `max - min` of the box.
    pub fn lengths(&self) -> [f64; 2] {
        [self.max[0] - self.min[0], self.max[1] - self.min[1]]
    }

    /// Minimum-image displacement a - b (wraps periodic axes only).
    ///
    /// Along a periodic axis of length `L` the result is `d - L·round(d/L)` with `d = a - b`,
    /// applied only when `|d| > L/2`, so it lies in `[-L/2, L/2]` and `displacement(b, a)` is the
    /// exact negation of `displacement(a, b)`.
    #[inline]
    pub fn displacement(&self, a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
        let l = self.lengths();
        let mut d = [a[0] - b[0], a[1] - b[1]];
        for axis in 0..2 {
            if self.periodic[axis] {
                d[axis] = min_image(d[axis], l[axis]);
            }
        }
        d
    }

    /// Wraps a point into the box along periodic axes (others untouched).
    ///
    /// A wrapped coordinate lies in `[min, max)`. Coordinates already inside are returned
    /// unchanged, bit for bit; non-finite coordinates and degenerate axes are left as they are.
    #[inline]
    pub fn wrap(&self, p: [f64; 2]) -> [f64; 2] {
        let mut q = p;
        for axis in 0..2 {
            if self.periodic[axis] {
                q[axis] = wrap_coordinate(p[axis], self.min[axis], self.max[axis]);
            }
        }
        q
    }
}

/// Minimum image of a coordinate difference `d` on a periodic axis of length `l`.
///
/// Shared by [`Domain::displacement`] and the grid's inner loop so that both round identically.
/// For `|d| < l` (the case of two wrapped points) `round(d / l)` is ±1, so this is `d ∓ l`.
#[inline(always)]
pub(crate) fn min_image(d: f64, l: f64) -> f64 {
    if d.abs() > 0.5 * l && l > 0.0 { d - l * (d / l).round() } else { d }
}

/// [`min_image`] for differences of two wrapped coordinates, without the division and rounding.
///
/// Two points in `[min, max)` differ by less than `1.5·l` even after rounding, so `round(d / l)` is
/// 0 or ±1 and `d - l·round(d / l)` is `d` or `d ∓ l` exactly: this returns the same bits, but
/// as a branch-free select that the compiler can vectorise. `half_l` must be `0.5 * l`.
#[inline(always)]
pub(crate) fn min_image_wrapped(d: f64, l: f64, half_l: f64) -> f64 {
    let shift = if d.abs() > half_l { l.copysign(d) } else { 0.0 };
    d - shift
}

/// Brings `x` into `[min, max)` by whole periods.
#[inline]
fn wrap_coordinate(x: f64, min: f64, max: f64) -> f64 {
    if x >= min && x < max {
        return x;
    }
    let l = max - min;
    if !(l > 0.0 && l.is_finite() && x.is_finite()) {
        return x;
    }
    let periods = ((x - min) / l).floor();
    let y = (x - periods * l).max(min);
    // Rounding can land exactly on `max` (e.g. for x just below `min`); that is the image of `min`.
    if y >= max { min } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn displacement_is_antisymmetric_and_minimal() {
        let d = Domain::new([0.0, -1.0], [1.0, 2.0]).with_periodic([true, false]);
        let a = [0.95, 1.5];
        let b = [0.05, -0.5];
        let ab = d.displacement(a, b);
        let ba = d.displacement(b, a);
        assert_eq!(ab, [-ba[0], -ba[1]]);
        assert!((ab[0] - (-0.1)).abs() < 1e-12);
        // The y axis is not periodic, so its full difference is kept.
        assert_eq!(ab[1], 2.0);
    }

    #[test]
    fn displacement_handles_far_images() {
        let d = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, true]);
        let r = d.displacement([10.25, -3.75], [0.0, 0.0]);
        assert!((r[0] - 0.25).abs() < 1e-12 && (r[1] - 0.25).abs() < 1e-12);
    }

    #[test]
    fn wrapped_min_image_matches_the_general_one_bit_for_bit() {
        // Awkward lengths and bounds, points drawn from a cheap deterministic sequence.
        for (min, max) in [(0.0, 1.0), (-0.3, 0.7), (0.1, 0.4), (-1e3, 2.5e3 + 0.1), (5.0, 5.0 + 1e-9)] {
            let d = Domain::new([min, 0.0], [max, 1.0]).with_periodic([true, false]);
            let l = d.lengths()[0];
            let mut state = 0x9e37_79b9_7f4a_7c15u64;
            for _ in 0..20_000 {
                state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                let u = (state >> 11) as f64 / (1u64 << 53) as f64;
                state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                let v = (state >> 11) as f64 / (1u64 << 53) as f64;
                let a = d.wrap([min + u * l, 0.0])[0];
                let b = d.wrap([if v < 0.01 { max } else { min + v * l }, 0.0])[0];
                let diff = a - b;
                assert_eq!(min_image_wrapped(diff, l, 0.5 * l).to_bits(), min_image(diff, l).to_bits());
            }
        }
    }

    #[test]
    fn wrap_lands_in_half_open_box() {
        let d = Domain::new([-1.0, 0.0], [1.0, 3.0]).with_periodic([true, false]);
        for x in [-1.0, -1.0 - 1e-17, 1.0, 2.5, -7.25, 1e6 + 0.5, -f64::EPSILON] {
            let w = d.wrap([x, 17.0]);
            assert!(w[0] >= -1.0 && w[0] < 1.0, "{x} wrapped to {}", w[0]);
            assert_eq!(w[1], 17.0);
        }
        assert_eq!(d.wrap([0.3, 1.0]), [0.3, 1.0]);
        assert_eq!(d.wrap([1.5, 1.0]), [-0.5, 1.0]);
        assert!(d.wrap([f64::NAN, 0.0])[0].is_nan());
    }
}
