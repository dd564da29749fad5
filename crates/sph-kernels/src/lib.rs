//! SPH smoothing kernels: the weight W(r, h), its radial derivative dW/dr, its gradient ∇W,
//! support radius and normalisation, for the cubic spline, the quintic spline and the Wendland
//! C2 and C4 functions.
//!
//! This crate owns nothing but kernel mathematics. It knows nothing of particles, neighbour lists
//! or fluids, so anyone who needs a tested SPH kernel can depend on it alone. Each kernel is split
//! into a dimension-free shape f(q), q = r/h, and a normalisation σ_d, so that
//! W(r, h) = σ_d / h^d · f(r/h). The shapes are written once; the normalisations for one, two and
//! three dimensions sit in one table ([`KernelKind::normalisation`]). tripsph itself is 2-D.
//!
//! ```
//! use tripsph_sph_kernels::{Kernel, KernelKind};
//! let k = Kernel::new(KernelKind::QuinticSpline, 0.013).unwrap();
//! assert!((k.support_radius() - 0.039).abs() < 1e-15);
//! let g = k.grad_w([0.01, 0.0]); // ∇_i W_ij for r_ij = r_i − r_j
//! assert!(g[0] < 0.0 && g[1] == 0.0);
//! ```

#![forbid(unsafe_code)]

pub mod quadrature;

use std::f64::consts::PI;

/// The kernel functions tripsph offers.
///
/// The support radius is `support_factor() · h`: 2h for the cubic spline and both Wendland
/// functions, 3h for the quintic spline.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum KernelKind {
    /// M4 cubic B-spline (Monaghan & Lattanzio 1985): f = 1 − 3/2 q² + 3/4 q³ on [0, 1),
    /// ¼ (2 − q)³ on [1, 2).
    CubicSpline,
    /// M6 quintic B-spline (Morris, Fox & Zhu 1997): f = (3 − q)⁵ − 6 (2 − q)⁵ + 15 (1 − q)⁵,
    /// each term only where its base is positive; support 3h.
    QuinticSpline,
    /// Wendland (1995) C2 function in the q ∈ [0, 2) convention (Dehnen & Aly 2012):
    /// f = (1 − q/2)⁴ (2q + 1).
    WendlandC2,
    /// Wendland (1995) C4 function in the q ∈ [0, 2) convention:
    /// f = (1 − q/2)⁶ (35/12 q² + 3q + 1).
    WendlandC4,
}

/// All kernels, in a fixed order (handy for tests, sweeps and benchmarks).
pub const ALL_KERNELS: [KernelKind; 4] =
    [KernelKind::CubicSpline, KernelKind::QuinticSpline, KernelKind::WendlandC2, KernelKind::WendlandC4];

/// Spatial dimension of the normalisation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Dimension {
    /// Line: ∫ W dx = 1.
    One,
    /// Plane: ∫ W dA = 1 (tripsph's case).
    Two,
    /// Space: ∫ W dV = 1.
    Three,
}

impl Dimension {
    /// The number of coordinates, d.
    pub fn count(self) -> i32 {
        match self {
            Dimension::One => 1,
            Dimension::Two => 2,
            Dimension::Three => 3,
        }
    }
}

impl KernelKind {
    /// Support radius in units of h: W vanishes for r ≥ `support_factor() · h`.
    pub fn support_factor(self) -> f64 {
        match self {
            KernelKind::QuinticSpline => 3.0,
            KernelKind::CubicSpline | KernelKind::WendlandC2 | KernelKind::WendlandC4 => 2.0,
        }
    }

    /// Normalisation σ_d such that W = σ_d / h^d · f(q) integrates to one in d dimensions.
    ///
    /// Values: cubic 2/3, 10/(7π), 1/π (Monaghan 1992); quintic 1/120, 7/(478π), 1/(120π)
    /// (Morris et al. 1997, whose 3-D value 3/(359π), often quoted, integrates to 1.0028: the exact
    /// ∫ 4π q² f dq is 120π, which the quadrature test checks); Wendland C2 3/4, 7/(4π), 21/(16π) and C4 27/32, 9/(4π), 495/(256π)
    /// (Dehnen & Aly 2012, rescaled to support 2h).
    pub fn normalisation(self, dim: Dimension) -> f64 {
        use Dimension::*;
        match (self, dim) {
            (KernelKind::CubicSpline, One) => 2.0 / 3.0,
            (KernelKind::CubicSpline, Two) => 10.0 / (7.0 * PI),
            (KernelKind::CubicSpline, Three) => 1.0 / PI,
            (KernelKind::QuinticSpline, One) => 1.0 / 120.0,
            (KernelKind::QuinticSpline, Two) => 7.0 / (478.0 * PI),
            (KernelKind::QuinticSpline, Three) => 1.0 / (120.0 * PI),
            (KernelKind::WendlandC2, One) => 3.0 / 4.0,
            (KernelKind::WendlandC2, Two) => 7.0 / (4.0 * PI),
            (KernelKind::WendlandC2, Three) => 21.0 / (16.0 * PI),
            (KernelKind::WendlandC4, One) => 27.0 / 32.0,
            (KernelKind::WendlandC4, Two) => 9.0 / (4.0 * PI),
            (KernelKind::WendlandC4, Three) => 495.0 / (256.0 * PI),
        }
    }

    /// The radii q where the piecewise definition changes (interior joints), in units of h.
    /// Quadrature rules split their intervals here; tests check continuity here.
    pub fn joints(self) -> &'static [f64] {
        match self {
            KernelKind::CubicSpline => &[1.0],
            KernelKind::QuinticSpline => &[1.0, 2.0],
            KernelKind::WendlandC2 | KernelKind::WendlandC4 => &[],
        }
    }

    /// The dimension-free shape f(q); zero outside the support.
    #[inline]
    pub fn shape(self, q: f64) -> f64 {
        match self {
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    1.0 + q * q * (-1.5 + 0.75 * q)
                } else if q < 2.0 {
                    let a = 2.0 - q;
                    0.25 * a * a * a
                } else {
                    0.0
                }
            }
            KernelKind::QuinticSpline => {
                if q < 1.0 {
                    // Expanded form of (3−q)⁵ − 6(2−q)⁵ + 15(1−q)⁵: avoids cancelling terms of size 243.
                    let q2 = q * q;
                    66.0 + q2 * (-60.0 + q2 * (30.0 - 10.0 * q))
                } else if q < 2.0 {
                    let a = 3.0 - q;
                    let b = 2.0 - q;
                    pow5(a) - 6.0 * pow5(b)
                } else if q < 3.0 {
                    pow5(3.0 - q)
                } else {
                    0.0
                }
            }
            KernelKind::WendlandC2 => {
                if q < 2.0 {
                    let a = 1.0 - 0.5 * q;
                    let a2 = a * a;
                    a2 * a2 * (2.0 * q + 1.0)
                } else {
                    0.0
                }
            }
            KernelKind::WendlandC4 => {
                if q < 2.0 {
                    let a = 1.0 - 0.5 * q;
                    let a3 = a * a * a;
                    a3 * a3 * (1.0 + q * (3.0 + q * (35.0 / 12.0)))
                } else {
                    0.0
                }
            }
        }
    }

    /// The shape's derivative f'(q); zero outside the support.
    #[inline]
    pub fn shape_derivative(self, q: f64) -> f64 {
        match self {
            KernelKind::CubicSpline => {
                if q < 1.0 {
                    q * (-3.0 + 2.25 * q)
                } else if q < 2.0 {
                    let a = 2.0 - q;
                    -0.75 * a * a
                } else {
                    0.0
                }
            }
            KernelKind::QuinticSpline => {
                if q < 1.0 {
                    q * self.shape_derivative_over_q_inner(q)
                } else if q < 2.0 {
                    let a = 3.0 - q;
                    let b = 2.0 - q;
                    -5.0 * pow4(a) + 30.0 * pow4(b)
                } else if q < 3.0 {
                    -5.0 * pow4(3.0 - q)
                } else {
                    0.0
                }
            }
            KernelKind::WendlandC2 => {
                if q < 2.0 {
                    let a = 1.0 - 0.5 * q;
                    -5.0 * q * a * a * a
                } else {
                    0.0
                }
            }
            KernelKind::WendlandC4 => {
                if q < 2.0 {
                    let a = 1.0 - 0.5 * q;
                    -(14.0 / 3.0) * q * (1.0 + 2.5 * q) * pow5(a)
                } else {
                    0.0
                }
            }
        }
    }

    /// f'(q)/q, continued to its finite limit f''(0) at q = 0. Every kernel here has f'(0) = 0,
    /// so this is bounded; it is the factor that turns r_ij into ∇W without dividing by r.
    #[inline]
    pub fn shape_derivative_over_q(self, q: f64) -> f64 {
        match self {
            KernelKind::CubicSpline if q < 1.0 => -3.0 + 2.25 * q,
            KernelKind::QuinticSpline if q < 1.0 => self.shape_derivative_over_q_inner(q),
            KernelKind::WendlandC2 if q < 2.0 => {
                let a = 1.0 - 0.5 * q;
                -5.0 * a * a * a
            }
            KernelKind::WendlandC4 if q < 2.0 => {
                let a = 1.0 - 0.5 * q;
                -(14.0 / 3.0) * (1.0 + 2.5 * q) * pow5(a)
            }
            // Away from the origin q ≥ 1 for the splines, so plain division is exact enough.
            _ => self.shape_derivative(q) / q,
        }
    }

    /// Quintic inner piece: f'(q)/q = −120 + 120 q² − 50 q³ on [0, 1) (expanded to avoid cancellation).
    #[inline]
    fn shape_derivative_over_q_inner(self, q: f64) -> f64 {
        -120.0 + q * q * (120.0 - 50.0 * q)
    }

    /// Lower-case name as used in scene files and reports.
    pub fn name(self) -> &'static str {
        match self {
            KernelKind::CubicSpline => "cubic_spline",
            KernelKind::QuinticSpline => "quintic_spline",
            KernelKind::WendlandC2 => "wendland_c2",
            KernelKind::WendlandC4 => "wendland_c4",
        }
    }
}

impl std::fmt::Display for KernelKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[inline]
fn pow4(a: f64) -> f64 {
    let a2 = a * a;
    a2 * a2
}

#[inline]
fn pow5(a: f64) -> f64 {
    pow4(a) * a
}

/// Why a kernel could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum KernelError {
    /// The smoothing length must be a positive finite number.
    #[error("smoothing length h must be positive and finite, got {0}")]
    InvalidSmoothingLength(f64),
}

/// A kernel of fixed kind, smoothing length and dimension, with its constants folded in.
///
/// Evaluation is a branch on the kind and a few multiplications; the solver evaluates each pair
/// once per step, so the dispatch costs nothing measurable (see `cargo bench -p tripsph-sph-kernels`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Kernel {
    kind: KernelKind,
    dim: Dimension,
    h: f64,
    inv_h: f64,
    support_radius: f64,
    /// σ_d / h^d
    w_scale: f64,
    /// σ_d / h^(d+1), the factor of f'(q) in dW/dr
    dw_scale: f64,
    /// σ_d / h^(d+2), the factor of f'(q)/q in (dW/dr)/r
    f_scale: f64,
}

impl Kernel {
    /// A 2-D kernel of the given kind with smoothing length `h`.
    pub fn new(kind: KernelKind, h: f64) -> Result<Self, KernelError> {
        Self::with_dimension(kind, h, Dimension::Two)
    }

    /// A kernel normalised in `dim` dimensions.
    pub fn with_dimension(kind: KernelKind, h: f64, dim: Dimension) -> Result<Self, KernelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(KernelError::InvalidSmoothingLength(h));
        }
        let sigma = kind.normalisation(dim);
        let inv_h = 1.0 / h;
        let w_scale = sigma * inv_h.powi(dim.count());
        Ok(Self {
            kind,
            dim,
            h,
            inv_h,
            support_radius: kind.support_factor() * h,
            w_scale,
            dw_scale: w_scale * inv_h,
            f_scale: w_scale * inv_h * inv_h,
        })
    }

    /// The kernel's kind.
    pub fn kind(&self) -> KernelKind {
        self.kind
    }

    /// The dimension it is normalised in.
    pub fn dimension(&self) -> Dimension {
        self.dim
    }

    /// Smoothing length h.
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Radius beyond which W and all its derivatives vanish (K·h).
    pub fn support_radius(&self) -> f64 {
        self.support_radius
    }

    /// σ_d / h^d, the value of W per unit of shape: W(0) = σ_d f(0) / h^d.
    pub fn normalisation(&self) -> f64 {
        self.w_scale
    }

    /// W(r, h).
    #[inline]
    pub fn w(&self, r: f64) -> f64 {
        self.w_scale * self.kind.shape(r * self.inv_h)
    }

    /// dW/dr at distance r (non-positive for every kernel here).
    #[inline]
    pub fn dw_dr(&self, r: f64) -> f64 {
        self.dw_scale * self.kind.shape_derivative(r * self.inv_h)
    }

    /// F(r) = (dW/dr)/r, finite at r = 0. Then ∇_i W_ij = F(r_ij) · r_ij with r_ij = r_i − r_j.
    #[inline]
    pub fn dw_dr_over_r(&self, r: f64) -> f64 {
        self.f_scale * self.kind.shape_derivative_over_q(r * self.inv_h)
    }

    /// ∇_i W_ij in 2-D for the separation r_ij = r_i − r_j.
    #[inline]
    pub fn grad_w(&self, r_ij: [f64; 2]) -> [f64; 2] {
        let r = r_ij[0].hypot(r_ij[1]);
        let f = self.dw_dr_over_r(r);
        [f * r_ij[0], f * r_ij[1]]
    }

    /// W and F = (dW/dr)/r together, for code that needs both for the same pair.
    #[inline]
    pub fn w_and_f(&self, r: f64) -> (f64, f64) {
        (self.w(r), self.dw_dr_over_r(r))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rejects_bad_smoothing_length() {
        for h in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert!(Kernel::new(KernelKind::CubicSpline, h).is_err(), "h = {h}");
        }
    }

    #[test]
    fn quintic_expanded_inner_piece_matches_definition() {
        let k = KernelKind::QuinticSpline;
        for i in 0..100 {
            let q = i as f64 / 100.0;
            let direct = (3.0 - q).powi(5) - 6.0 * (2.0 - q).powi(5) + 15.0 * (1.0 - q).powi(5);
            assert!((k.shape(q) - direct).abs() < 1e-12 * 66.0, "q = {q}");
            let d_direct = -5.0 * (3.0 - q).powi(4) + 30.0 * (2.0 - q).powi(4) - 75.0 * (1.0 - q).powi(4);
            assert!((k.shape_derivative(q) - d_direct).abs() < 1e-11 * 120.0, "q = {q}");
        }
    }

    #[test]
    fn derivative_over_q_limit_at_origin_is_second_derivative() {
        // f''(0) by central difference of f' across 0 (f' is odd when continued): f'(δ)/δ.
        for kind in ALL_KERNELS {
            let d = 1e-6;
            let fd = kind.shape_derivative(d) / d;
            assert!((kind.shape_derivative_over_q(0.0) - fd).abs() < 1e-4, "{kind}");
        }
    }
}
