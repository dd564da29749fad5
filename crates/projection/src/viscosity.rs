//! The viscous term (1/ρ)∇·(μ∇v) in Morris, Fox & Zhu's (1997) form with the harmonic mean
//! μ_ij = 2μ_iμ_j/(μ_i + μ_j) across phases, explicit or implicit (backward Euler).
//!
//! Written as m_i a_i = Σ_j c_ij (v_j − v_i) with c_ij = −2 V_i V_j F_ij μ_ij, symmetric in i and
//! j, so the pairwise forces cancel and momentum is conserved, and the implicit matrix
//! K = diag(m/Δt) + (Σ_j c_ij on the diagonal, −c_ij off it) is symmetric positive definite.
//! m_i = ρ_i V0_i. Wall particles enter with the velocity their slip condition gave them at the
//! start of the step (lagged in the implicit solve: first order in time, like the step itself).

use crate::assembly::fluid_matrix;
use crate::linear::CsMat;
use rayon::prelude::*;
use tripsph_operators::{Discretisation, Vec2, split_rows_mut};

/// Harmonic mean of two viscosities (zero if either is zero).
#[inline]
pub fn harmonic_mean(a: f64, b: f64) -> f64 {
    if a + b > 0.0 { 2.0 * a * b / (a + b) } else { 0.0 }
}

/// c_ij for every CSR entry of the fluid rows. `viscosity` covers all particles (walls carry the
/// viscosity of the fluid next to them, so that μ_iw = μ_i).
pub fn coefficients(disc: &Discretisation<'_>, viscosity: &[f64]) -> Vec<f64> {
    let offsets = &disc.neighbors.offsets()[..=disc.n_updated];
    let mut c = vec![0.0; offsets[disc.n_updated]];
    split_rows_mut(&mut c, offsets).into_par_iter().enumerate().for_each(|(i, row)| {
        let (v_i, mu_i) = (disc.volumes[i], viscosity[i]);
        for ((c, k), &j) in row.iter_mut().zip(disc.row(i)).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            *c = -2.0 * v_i * disc.volumes[j] * disc.pairs.f[k] * harmonic_mean(mu_i, viscosity[j]);
        }
    });
    c
}

/// Explicit viscous acceleration a_i = (1/m_i) Σ_j c_ij (v_j − v_i).
pub fn explicit_acceleration(
    disc: &Discretisation<'_>,
    c: &[f64],
    mass: &[f64],
    velocity: &[Vec2],
) -> Vec<Vec2> {
    disc.map_rows(|i| {
        let mut acc = Vec2::zeros();
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            acc += (velocity[j as usize] - velocity[i]) * c[k];
        }
        acc / mass[i]
    })
}

/// The implicit system K v* = m/Δt v^n + m a + Σ_walls c_iw v_w over fluid unknowns, returned as
/// the matrix and the two right-hand sides (x and y components).
pub fn implicit_system(
    disc: &Discretisation<'_>,
    c: &[f64],
    mass: &[f64],
    dt: f64,
    velocity: &[Vec2],
    acceleration: &[Vec2],
) -> (CsMat<f64>, [Vec<f64>; 2]) {
    let n = disc.n_updated;
    let (matrix, rhs) = fluid_matrix(disc, None, |i, row| {
        let m_dt = mass[i] / dt;
        let mut diag = m_dt;
        let mut b = velocity[i] * m_dt + acceleration[i] * mass[i];
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            diag += c[k];
            if j >= n {
                b += velocity[j] * c[k]; // wall, known velocity
            } else {
                row.push(j, -c[k]);
            }
        }
        (diag, [b.x, b.y])
    });
    let (bx, by) = rhs.into_iter().map(|[x, y]| (x, y)).unzip();
    (matrix, [bx, by])
}
