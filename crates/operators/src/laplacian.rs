//! Second derivatives as stencils: ∇²f_i ≈ Σ_j w_ij (f_j − f_i), one weight per CSR entry.
//!
//! Keeping the weights (rather than only applying them) lets the projection step assemble its
//! sparse pressure and viscosity matrices straight from the neighbour lists, and lets every form
//! be applied, compared and benchmarked the same way.
//!
//! Forms, with x_ji = x_j − x_i = −r_ij, F_ij = (dW/dr)/r ≤ 0 and V_j = 1/ψ_j:
//! - [`LaplacianForm::Standard`]: Morris et al. (1997), ∇²f_i = 2 Σ_j V_j (f_i − f_j) F_ij. It is
//!   the trace of the paper's eq. 11 with a^{pm} = δ^{pm}; as printed, eq. 11's factor 8 is twice
//!   what a full lattice gives in 2-D (the trace of δ is 2), so we use the form that is exact for
//!   quadratics on a full lattice.
//! - [`LaplacianForm::TraceCorrected`]: the paper's eq. 12,
//!   ∇²f_i (2 + a_i^{ss}) = 8 Σ_j V_j (f_i − f_j) F_ij (the volumes V_j, left out in print,
//!   restored). It rescales by the particle's own second moment, which fixes truncated supports
//!   near walls for isotropic fields.
//! - [`LaplacianForm::Consistent`]: second-order consistent: gradient and Hessian are fitted
//!   together from the kernel-weighted Taylor moments (a moving-least-squares fit of a quadratic,
//!   as in the consistent SPH operators of Fatehi & Manzari 2011 and Zhang & Batra 2004), so the
//!   Laplacian of every quadratic is exact on any non-degenerate arrangement. The price: one 5×5
//!   solve per particle and a non-symmetric stencil. Removing only the first-order term with the
//!   corrected gradient is not enough: that gradient is itself O(h) wrong for a quadratic, and the
//!   third moments turn its error into an O(ε²) floor on disordered particles.
//!
//! The standard and trace-corrected forms leave the first moment Σ_j V_j F_ij x_ji in the error;
//! on a disordered arrangement with h/Δx fixed it does not shrink with refinement, so these forms
//! do not converge there (the test tables show it). On a regular lattice all three converge.

use crate::density::FieldValue;
use crate::gradient::correction_tensor;
use crate::math::{Real, Vec2};
use crate::pairs::{Discretisation, split_rows_mut};
use nalgebra::{Matrix5, Vector5};
use rayon::prelude::*;

/// Which discretisation of ∇²f to use.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum LaplacianForm {
    /// Morris et al. (1997): 2 Σ_j V_j (f_i − f_j) F_ij (paper eq. 11 with a = δ).
    Standard,
    /// The paper's eq. 12: 8 Σ_j V_j (f_i − f_j) F_ij / (2 + a_i^{ss}).
    TraceCorrected,
    /// Exact for quadratics on any non-degenerate arrangement (needs the gradient correction).
    Consistent,
}

/// All Laplacian forms, for sweeps and tests.
pub const ALL_LAPLACIAN_FORMS: [LaplacianForm; 3] =
    [LaplacianForm::Standard, LaplacianForm::TraceCorrected, LaplacianForm::Consistent];

impl LaplacianForm {
    /// Lower-case name for reports and scene files.
    pub fn name(self) -> &'static str {
        match self {
            LaplacianForm::Standard => "standard",
            LaplacianForm::TraceCorrected => "trace_corrected",
            LaplacianForm::Consistent => "consistent",
        }
    }
}

/// Weights w_ij aligned with the first `rows` rows of the neighbour lists: (Lf)_i = Σ_j w_ij (f_j − f_i).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Stencil {
    /// One weight per CSR entry of rows `0..rows`.
    pub weights: Vec<Real>,
    /// Number of rows (the discretisation's updated particles).
    pub rows: usize,
    /// Rows where the form's own system was degenerate and a simpler form stood in.
    pub fallbacks: usize,
}

impl Stencil {
    /// Applies the stencil to a field given over all particles (boundary ones included).
    pub fn apply<T: FieldValue>(&self, disc: &Discretisation<'_>, field: &[T]) -> Vec<T> {
        assert_eq!(self.rows, disc.n_updated);
        let offsets = disc.neighbors.offsets();
        disc.map_rows(|i| {
            let mut acc = T::zero();
            for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                acc = acc + (field[j as usize] - field[i]) * self.weights[k - offsets[0]];
            }
            acc
        })
    }

    /// Weights of row i.
    pub fn row<'s>(&'s self, disc: &Discretisation<'_>, i: usize) -> &'s [Real] {
        &self.weights[disc.row(i)]
    }
}

/// Fills one weight per CSR entry of the updated rows, in parallel; `row_fn(i, out)` writes row i
/// and returns whether it had to fall back.
fn build_stencil(disc: &Discretisation<'_>, row_fn: impl Fn(usize, &mut [Real]) -> bool + Sync) -> Stencil {
    let offsets = &disc.neighbors.offsets()[..=disc.n_updated];
    let mut weights = vec![0.0; offsets[disc.n_updated]];
    let fallbacks = split_rows_mut(&mut weights, offsets)
        .into_par_iter()
        .enumerate()
        .map(|(i, out)| usize::from(row_fn(i, out)))
        .sum();
    Stencil { weights, rows: disc.n_updated, fallbacks }
}

/// The Laplacian stencil of the chosen form; `h` is the smoothing length (it scales the
/// consistent form's moment system and is unused by the others).
pub fn laplacian_stencil(disc: &Discretisation<'_>, form: LaplacianForm, h: Real) -> Stencil {
    match form {
        LaplacianForm::Standard => build_stencil(disc, |i, out| {
            for ((w, k), &j) in out.iter_mut().zip(disc.row(i)).zip(disc.neighbors_of(i)) {
                *w = -2.0 * disc.volumes[j as usize] * disc.pairs.f[k];
            }
            false
        }),
        LaplacianForm::TraceCorrected => {
            let a = correction_tensor(disc);
            build_stencil(disc, |i, out| trace_corrected_row(disc, i, a[i].trace(), out))
        }
        LaplacianForm::Consistent => {
            let a = correction_tensor(disc);
            build_stencil(disc, |i, out| {
                if consistent_row(disc, h, i, out) {
                    false
                } else {
                    trace_corrected_row(disc, i, a[i].trace(), out);
                    true
                }
            })
        }
    }
}

fn trace_corrected_row(disc: &Discretisation<'_>, i: usize, a_trace: Real, out: &mut [Real]) -> bool {
    let scale = -8.0 / (2.0 + a_trace);
    for ((w, k), &j) in out.iter_mut().zip(disc.row(i)).zip(disc.neighbors_of(i)) {
        *w = scale * disc.volumes[j as usize] * disc.pairs.f[k];
    }
    false
}

/// Second-order consistent weights for row i; false when the moment matrix is degenerate.
///
/// Taylor: f_j − f_i = g·x + ½ xᵀHx + O(|x|³) with x = x_ji. Testing against the monomials
/// P(ξ) = (ξ1, ξ2, ξ1², ξ2², ξ1ξ2), ξ = x/h (scaled so the system is well conditioned for any h),
/// with weights ω_j = V_j W_ij:
///   Σ_j ω_j P(ξ_j) (f_j − f_i) = M u,   M = Σ_j ω_j P(ξ_j) ⊗ (ξ1, ξ2, ½ξ1², ½ξ2², ξ1ξ2),
/// for u = (h g1, h g2, h² H11, h² H22, h² H12). Gradient and Hessian are fitted together, so the
/// result is exact for every quadratic. With z = M^{-T} (0, 0, 1, 1, 0) the Laplacian
/// H11 + H22 = Σ_j w_j (f_j − f_i) with w_j = ω_j z·P(ξ_j) / h².
fn consistent_row(disc: &Discretisation<'_>, h: Real, i: usize, out: &mut [Real]) -> bool {
    let inv_h = 1.0 / h;
    let monomials = |x: Vec2| {
        let xi = x * inv_h;
        Vector5::new(xi.x, xi.y, xi.x * xi.x, xi.y * xi.y, xi.x * xi.y)
    };
    let mut m = Matrix5::<Real>::zeros();
    for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
        let p = monomials(-disc.pairs.r_ij[k]);
        let taylor = Vector5::new(p[0], p[1], 0.5 * p[2], 0.5 * p[3], p[4]);
        m += (p * taylor.transpose()) * (disc.volumes[j as usize] * disc.pairs.w[k]);
    }
    // A full support gives M of order one (ξ ~ 1, Σ ω ≈ 1); far smaller pivots mean the
    // neighbours cannot see a quadratic (too few, or all on one line).
    let Some(lu) = Some(m.transpose().lu()).filter(|lu| lu.determinant().abs() > 1e-12) else {
        return false;
    };
    let Some(z) = lu.solve(&Vector5::new(0.0, 0.0, 1.0, 1.0, 0.0)) else { return false };
    let scale = inv_h * inv_h;
    for ((w, k), &j) in out.iter_mut().zip(disc.row(i)).zip(disc.neighbors_of(i)) {
        let omega = disc.volumes[j as usize] * disc.pairs.w[k];
        *w = omega * z.dot(&monomials(-disc.pairs.r_ij[k])) * scale;
    }
    z.iter().all(|v| v.is_finite())
}

/// How ∇·(∇p/ρ) weighs a pair of densities (Cummins & Rudman 1999; docs/theory.md §5).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize), serde(rename_all = "snake_case"))]
pub enum PressureLaplacianForm {
    /// Σ_j 8 m_j/(ρ_i + ρ_j)² (p_i − p_j) (r_ij·∇_iW_ij)/(r_ij² + η²), m_j = ρ_j V_j: the form of
    /// Cummins & Rudman's paper.
    MassWeighted,
    /// Σ_j 4 V_j/(ρ_i + ρ_j) (p_i − p_j) (r_ij·∇_iW_ij)/(r_ij² + η²): the number-density form;
    /// multiplied by V_i it is symmetric, so conjugate gradients apply.
    NumberDensity,
}

/// The variable-coefficient stencil for ∇·(∇p/ρ), with η² regularising r → 0 (η ≈ 0.1h is usual;
/// zero is allowed since F_ij is finite at the origin).
pub fn pressure_laplacian_stencil(
    disc: &Discretisation<'_>,
    density: &[Real],
    form: PressureLaplacianForm,
    eta_sq: Real,
) -> Stencil {
    assert_eq!(density.len(), disc.volumes.len());
    build_stencil(disc, |i, out| {
        let rho_i = density[i];
        for ((w, k), &j) in out.iter_mut().zip(disc.row(i)).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            let r2 = disc.pairs.r_ij[k].norm_squared();
            // (r_ij·∇W)/(r² + η²) = F r²/(r² + η²)
            let shape = disc.pairs.f[k] * r2 / (r2 + eta_sq);
            let sum = rho_i + density[j];
            *w = match form {
                PressureLaplacianForm::MassWeighted => {
                    -8.0 * density[j] * disc.volumes[j] * shape / (sum * sum)
                }
                PressureLaplacianForm::NumberDensity => -4.0 * disc.volumes[j] * shape / sum,
            };
        }
        false
    })
}
