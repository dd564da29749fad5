//! Behaviour of every kernel: normalisation and vanishing mean gradient by quadrature, positivity,
//! monotonicity, the derivative against finite differences, continuity at the joints, and the
//! scaling in h (property tests).

use proptest::prelude::*;
use std::f64::consts::PI;
use tripsph_sph_kernels::quadrature::{area_integral, gauss_legendre, line_second_moment, radial_integral};
use tripsph_sph_kernels::{ALL_KERNELS, Dimension, Kernel, KernelKind};

#[test]
fn gauss_legendre_is_exact_for_polynomials_up_to_degree_2n_minus_1() {
    let rule = gauss_legendre(12);
    for p in 0..24 {
        let q: f64 = rule.iter().map(|&(x, w)| w * x.powi(p)).sum();
        let exact = if p % 2 == 1 { 0.0 } else { 2.0 / (p as f64 + 1.0) };
        assert!((q - exact).abs() < 1e-14, "x^{p}: {q} vs {exact}");
    }
}

#[test]
fn unit_integral_in_every_dimension() {
    for kind in ALL_KERNELS {
        let h = 0.7;
        let k1 = Kernel::with_dimension(kind, h, Dimension::One).unwrap();
        let k2 = Kernel::with_dimension(kind, h, Dimension::Two).unwrap();
        let k3 = Kernel::with_dimension(kind, h, Dimension::Three).unwrap();
        let i1 = 2.0 * radial_integral(&k1, |r| k1.w(r));
        let i2 = 2.0 * PI * radial_integral(&k2, |r| k2.w(r) * r);
        let i3 = 4.0 * PI * radial_integral(&k3, |r| k3.w(r) * r * r);
        for (d, i) in [(1, i1), (2, i2), (3, i3)] {
            assert!((i - 1.0).abs() < 1e-12, "{kind} {d}-D: ∫W = {i:.15}");
        }
    }
}

#[test]
fn area_quadrature_of_w_and_grad_w() {
    for kind in ALL_KERNELS {
        let k = Kernel::new(kind, 0.013).unwrap();
        let [iw] = area_integral(&k, |x| [k.w(x[0].hypot(x[1]))]);
        let [gx, gy] = area_integral(&k, |x| k.grad_w(x));
        // ∫ x ⊗ ∇W dA = −I (integration by parts): checks the gradient's size, not just its symmetry.
        let [xx, xy, yx, yy] = area_integral(&k, |x| {
            let g = k.grad_w(x);
            [x[0] * g[0], x[0] * g[1], x[1] * g[0], x[1] * g[1]]
        });
        let scale = k.h(); // ∇W ~ 1/h³ over an area ~ h²
        assert!((iw - 1.0).abs() < 1e-8, "{kind}: ∫W dA = {iw}");
        assert!(gx.abs() * scale < 1e-8 && gy.abs() * scale < 1e-8, "{kind}: ∫∇W dA = ({gx}, {gy})");
        assert!((xx + 1.0).abs() < 1e-8 && (yy + 1.0).abs() < 1e-8, "{kind}: diag {xx} {yy}");
        assert!(xy.abs() < 1e-8 && yx.abs() < 1e-8, "{kind}: off-diagonal {xy} {yx}");
    }
}

#[test]
fn line_second_moment_of_the_b_spline_kernels_is_their_variance() {
    // Along a line through the centre the cubic and quintic splines are the B-splines of order
    // 4 and 6 on unit knots (in q), convolutions of 4 and 6 unit boxes, whose variances are 4/12
    // and 6/12: ⟨x²⟩ = h²/3 and h²/2 whatever the dimension's normalisation.
    for (kind, variance) in [(KernelKind::CubicSpline, 1.0 / 3.0), (KernelKind::QuinticSpline, 0.5)] {
        for h in [0.013, 1.0, 2.5] {
            let k = Kernel::new(kind, h).unwrap();
            let m = line_second_moment(&k);
            assert!((m / (variance * h * h) - 1.0).abs() < 1e-12, "{kind}: {m} vs {}", variance * h * h);
        }
    }
    // The Wendland kernels against a plain midpoint sum on a fine grid.
    for kind in [KernelKind::WendlandC2, KernelKind::WendlandC4] {
        let k = Kernel::new(kind, 0.7).unwrap();
        let (support, n) = (k.support_radius(), 200_000);
        let dx = 2.0 * support / n as f64;
        let (mut m0, mut m2) = (0.0, 0.0);
        for i in 0..n {
            let x = -support + (i as f64 + 0.5) * dx;
            m0 += k.w(x.abs());
            m2 += x * x * k.w(x.abs());
        }
        let m = line_second_moment(&k);
        assert!((m / (m2 / m0) - 1.0).abs() < 1e-8, "{kind}: {m} vs {}", m2 / m0);
    }
}

#[test]
fn continuity_at_joints_and_support_edge() {
    for kind in ALL_KERNELS {
        let mut points: Vec<f64> = kind.joints().to_vec();
        points.push(kind.support_factor());
        let eps = 1e-9;
        for q in points {
            let jump_f = (kind.shape(q - eps) - kind.shape(q + eps)).abs();
            let jump_df = (kind.shape_derivative(q - eps) - kind.shape_derivative(q + eps)).abs();
            // Slopes near the joints are below 100 (quintic f' peaks near 80, f'' near 120 at 0),
            // so a continuous function moves by at most ~240·eps across 2·eps.
            assert!(jump_f < 240.0 * eps, "{kind}: f jumps by {jump_f} at q = {q}");
            assert!(jump_df < 240.0 * eps, "{kind}: f' jumps by {jump_df} at q = {q}");
        }
        assert_eq!(kind.shape(kind.support_factor()), 0.0);
        assert_eq!(kind.shape_derivative(kind.support_factor()), 0.0);
    }
}

#[test]
fn gradient_vanishes_at_the_origin() {
    for kind in ALL_KERNELS {
        let k = Kernel::new(kind, 1.0).unwrap();
        assert_eq!(k.grad_w([0.0, 0.0]), [0.0, 0.0]);
        assert_eq!(k.dw_dr(0.0), 0.0);
    }
}

#[test]
fn names_round_trip_through_display() {
    let names: Vec<String> = ALL_KERNELS.iter().map(|k| k.to_string()).collect();
    assert_eq!(names, ["cubic_spline", "quintic_spline", "wendland_c2", "wendland_c4"]);
}

fn any_kernel() -> impl Strategy<Value = KernelKind> {
    prop::sample::select(ALL_KERNELS.to_vec())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// Normalisation is independent of h: the σ/h² scaling is right for any h.
    #[test]
    fn normalised_for_any_h(kind in any_kernel(), log_h in -6.0f64..6.0) {
        let k = Kernel::new(kind, log_h.exp()).unwrap();
        let i = 2.0 * PI * radial_integral(&k, |r| k.w(r) * r);
        prop_assert!((i - 1.0).abs() < 1e-10, "{} h = {}: {}", kind, k.h(), i);
    }

    #[test]
    fn non_negative_and_non_increasing(kind in any_kernel(), log_h in -6.0f64..6.0,
                                       a in 0.0f64..1.2, b in 0.0f64..1.2) {
        let k = Kernel::new(kind, log_h.exp()).unwrap();
        let (lo, hi) = if a < b { (a, b) } else { (b, a) };
        let (r_lo, r_hi) = (lo * k.support_radius(), hi * k.support_radius());
        prop_assert!(k.w(r_hi) >= 0.0);
        prop_assert!(k.w(r_lo) >= k.w(r_hi));
        prop_assert!(k.dw_dr(r_lo) <= 0.0);
    }

    /// dW/dr against a central difference of W; error budget in shape units: truncation
    /// δ²|f'''|/6 < 1e-9 and round-off 66·ε/δ < 1e-9 for δ = 1e-5 h.
    #[test]
    fn derivative_matches_finite_difference(kind in any_kernel(), log_h in -6.0f64..6.0, s in 0.0f64..1.0) {
        let k = Kernel::new(kind, log_h.exp()).unwrap();
        let h = k.h();
        let d = 1e-5 * h;
        let r = d + s * (k.support_radius() - 2.0 * d);
        let fd = (k.w(r + d) - k.w(r - d)) / (2.0 * d);
        let unit = k.normalisation() / h; // dW/dr per unit of f'
        prop_assert!((fd - k.dw_dr(r)).abs() < 1e-8 * unit, "{} r/h = {}: fd {} vs {}", kind, r / h, fd, k.dw_dr(r));
        // F·r is dW/dr: the two gradient factors agree.
        prop_assert!((k.dw_dr_over_r(r) * r - k.dw_dr(r)).abs() < 1e-12 * unit * 120.0);
    }
}
