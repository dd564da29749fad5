//! First derivatives: the corrective gradient of Shadloo et al. (2011) (paper eqs. 9–10), the
//! plain SPH gradient, and the divergence built from them.
//!
//! With x_ji = x_j − x_i = −r_ij and ∇_i W_ij = F_ij r_ij, the correction tensor of eq. 10 is
//! a_i^{ks} = Σ_j V_j x_ji^k ∂W_ij/∂x_i^s = −Σ_j V_j F_ij r_ij^k r_ij^s, symmetric and ≈ δ^{ks}
//! in the continuum. Eq. 9 then reads g_i^k a_i^{ks} = b_i^s with b_i^s = Σ_j V_j (f_j − f_i)
//! ∂W_ij/∂x_i^s, so g_i = a_i^{-1} b_i: exact for every linear field, whatever the particle
//! arrangement, as long as a_i is invertible (tested to 1e-10 on perturbed lattices).

use crate::math::{Mat2, Real, Vec2};
use crate::pairs::Discretisation;

/// The determinant below which a_i counts as singular (its ideal value is 1). A particle with
/// too few or collinear neighbours then falls back to the uncorrected gradient rather than
/// dividing by almost nothing.
pub const SINGULAR_DETERMINANT: Real = 1e-8;

/// The correction tensor a_i (eq. 10) for every updated particle.
pub fn correction_tensor(disc: &Discretisation<'_>) -> Vec<Mat2> {
    disc.map_rows(|i| {
        let mut a = Mat2::zeros();
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let r = disc.pairs.r_ij[k];
            a -= (r * r.transpose()) * (disc.volumes[j as usize] * disc.pairs.f[k]);
        }
        a
    })
}

/// The inverses of the correction tensors, computed once per step and reused by every
/// corrected gradient, divergence and normal of that step.
#[derive(Clone, Debug, Default)]
pub struct GradientCorrection {
    /// a_i^{-1}, or the identity where a_i is singular.
    pub inverse: Vec<Mat2>,
    /// How many particles fell back to the identity (a diagnostic worth reporting: it is
    /// non-zero only for isolated or nearly isolated particles).
    pub singular: usize,
}

impl GradientCorrection {
    /// Inverts a_i for every updated particle.
    pub fn new(disc: &Discretisation<'_>) -> Self {
        let mut corr = Self::default();
        corr.update(disc);
        corr
    }

    /// Recomputes the inverses for `disc`, reusing the storage.
    pub fn update(&mut self, disc: &Discretisation<'_>) {
        disc.map_rows_into(&mut self.inverse, |i| {
            let mut a = Mat2::zeros();
            for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                let r = disc.pairs.r_ij[k];
                a -= (r * r.transpose()) * (disc.volumes[j as usize] * disc.pairs.f[k]);
            }
            let det = a.determinant();
            let inverse = if det.is_finite() && det > SINGULAR_DETERMINANT { a.try_inverse() } else { None };
            // NaN marks a singular tensor until it is counted below.
            inverse.unwrap_or_else(|| Mat2::from_element(Real::NAN))
        });
        self.singular = 0;
        for m in &mut self.inverse {
            if m[(0, 0)].is_nan() {
                *m = Mat2::identity();
                self.singular += 1;
            }
        }
    }
}

/// b_i = Σ_j V_j (f_j − f_i) ∇_i W_ij, the right-hand side of eq. 9.
#[inline]
fn gradient_sum(disc: &Discretisation<'_>, i: usize, field: &[Real]) -> Vec2 {
    let mut b = Vec2::zeros();
    for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
        let j = j as usize;
        b += disc.pairs.r_ij[k] * (disc.volumes[j] * (field[j] - field[i]) * disc.pairs.f[k]);
    }
    b
}

/// Σ_j V_j (v_j − v_i) ⊗ ∇_i W_ij, with entry (k, s) = Σ_j V_j (v_j^k − v_i^k) ∂_s W_ij.
#[inline]
fn vector_gradient_sum(disc: &Discretisation<'_>, i: usize, field: &[Vec2]) -> Mat2 {
    let mut b = Mat2::zeros();
    for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
        let j = j as usize;
        let dv = (field[j] - field[i]) * (disc.volumes[j] * disc.pairs.f[k]);
        b += dv * disc.pairs.r_ij[k].transpose();
    }
    b
}

/// Plain SPH gradient Σ_j V_j (f_j − f_i) ∇_i W_ij (eq. 9 with a = δ).
pub fn gradient(disc: &Discretisation<'_>, field: &[Real]) -> Vec<Vec2> {
    disc.map_rows(|i| gradient_sum(disc, i, field))
}

/// Corrective SPH gradient (eqs. 9–10): g_i = a_i^{-1} Σ_j V_j (f_j − f_i) ∇_i W_ij.
pub fn corrected_gradient(disc: &Discretisation<'_>, corr: &GradientCorrection, field: &[Real]) -> Vec<Vec2> {
    disc.map_rows(|i| corr.inverse[i] * gradient_sum(disc, i, field))
}

/// Corrected gradient tensor of a vector field: entry (k, s) is ∂v^k/∂x^s.
pub fn corrected_vector_gradient(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    field: &[Vec2],
) -> Vec<Mat2> {
    let mut out = Vec::new();
    corrected_vector_gradient_into(disc, corr, field, &mut out);
    out
}

/// [`corrected_vector_gradient`] into `out`, reusing its storage.
pub fn corrected_vector_gradient_into(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    field: &[Vec2],
    out: &mut Vec<Mat2>,
) {
    // g a = b row by row, with a symmetric: G = B a^{-1}.
    disc.map_rows_into(out, |i| vector_gradient_sum(disc, i, field) * corr.inverse[i]);
}

/// Plain SPH divergence Σ_j V_j (v_j − v_i) · ∇_i W_ij.
pub fn divergence(disc: &Discretisation<'_>, field: &[Vec2]) -> Vec<Real> {
    disc.map_rows(|i| vector_gradient_sum(disc, i, field).trace())
}

/// Corrected divergence: the trace of the corrected gradient tensor; exact for linear fields.
pub fn corrected_divergence(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    field: &[Vec2],
) -> Vec<Real> {
    disc.map_rows(|i| (vector_gradient_sum(disc, i, field) * corr.inverse[i]).trace())
}
