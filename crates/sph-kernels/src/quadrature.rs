//! Quadrature over a kernel's support: Gauss–Legendre in r on each polynomial piece and the
//! trapezoid rule in θ. Exact (to round-off) for the piecewise polynomials here, it is how the
//! tests and `cargo xtask validate` check normalisation, and is handy for anyone deriving
//! kernel moments (e.g. ∫ W r² dA for a Laplacian's constant).

use crate::Kernel;
use std::f64::consts::PI;

/// Gauss–Legendre nodes and weights on [-1, 1], by Newton's method on P_n.
pub fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
            for _ in 0..100 {
                let (p, dp) = legendre(n, x);
                let dx = p / dp;
                x -= dx;
                if dx.abs() < 1e-16 {
                    break;
                }
            }
            let (_, dp) = legendre(n, x);
            (x, 2.0 / ((1.0 - x * x) * dp * dp))
        })
        .collect()
}

/// P_n(x) and its derivative, by the three-term recurrence.
fn legendre(n: usize, x: f64) -> (f64, f64) {
    let (mut p0, mut p1) = (1.0, x);
    for k in 2..=n {
        let p2 = ((2 * k - 1) as f64 * x * p1 - (k - 1) as f64 * p0) / k as f64;
        p0 = p1;
        p1 = p2;
    }
    (p1, n as f64 * (x * p1 - p0) / (x * x - 1.0))
}

/// Radial breakpoints: the origin, the joints and the support edge, in physical units.
fn breakpoints(k: &Kernel) -> Vec<f64> {
    let mut b = vec![0.0];
    b.extend(k.kind().joints().iter().map(|q| q * k.h()));
    b.push(k.support_radius());
    b
}

/// ∫_0^R g(r) dr over the support radius R of `k`, with 12-point Gauss–Legendre on each polynomial piece: exact for the
/// piecewise polynomials of degree ≤ 23 that appear here (W·r² is at most degree 10).
pub fn radial_integral(k: &Kernel, g: impl Fn(f64) -> f64) -> f64 {
    let rule = gauss_legendre(12);
    breakpoints(k)
        .windows(2)
        .map(|ab| {
            let (mid, half) = (0.5 * (ab[0] + ab[1]), 0.5 * (ab[1] - ab[0]));
            rule.iter().map(|&(x, w)| w * half * g(mid + half * x)).sum::<f64>()
        })
        .sum()
}

/// ⟨x²⟩ of the kernel along a line through its centre: ∫ x² W(|x|) dx / ∫ W(|x|) dx.
///
/// Why it matters: the level set C̃ = ½ of a kernel-smoothed indicator of a region whose
/// boundary has curvature κ lies ½⟨x²⟩κ inside that boundary (to first order in κ; the curved
/// boundary cuts the tangential line of the kernel by κx²/2), so interface positions read off
/// smoothed colours are biased by that much. The quintic spline gives exactly h²/2, like the
/// Gaussian exp(−r²/h²) it approximates.
pub fn line_second_moment(k: &Kernel) -> f64 {
    radial_integral(k, |r| r * r * k.w(r)) / radial_integral(k, |r| k.w(r))
}

/// ∫∫ g(x) dA over the support disc of `k` (x the separation from its centre), N components at once,
/// in polar coordinates: Gauss–Legendre in r per piece, the trapezoid rule in θ
/// (exact for trigonometric polynomials of degree below the number of angles).
pub fn area_integral<const N: usize>(k: &Kernel, g: impl Fn([f64; 2]) -> [f64; N]) -> [f64; N] {
    const ANGLES: usize = 64;
    let mut total = [0.0; N];
    for a in 0..ANGLES {
        let th = 2.0 * PI * (a as f64 + 0.37) / ANGLES as f64; // offset: no node on the axes
        let (s, c) = th.sin_cos();
        for (n, t) in total.iter_mut().enumerate() {
            *t += radial_integral(k, |r| g([r * c, r * s])[n] * r) * 2.0 * PI / ANGLES as f64;
        }
    }
    total
}
