//! The pressure Poisson equation ∇·(∇p/ρ) = ∇·v*/Δt (Cummins & Rudman 1999), assembled as a
//! sparse matrix straight from the neighbour lists, and the pressure gradient of the corrector.
//!
//! Unknowns are the fluid pressures, indexed like the fluid particles. Walls enter pairwise: a
//! fluid particle i sees a wall particle w with its own density ρ_i and
//! - under [`PressureCondition::Dirichlet`] (the paper's choice): p_w = 0, and the wall at rest
//!   in the divergence of v*;
//! - under [`PressureCondition::Neumann`]: the pressure
//!   p_w|_i = p_i + ρ_i g·(r_w − r_i) + (ρ_i/Δt) ((v*_i − gΔt)·n_w) (n_w·(r_w − r_i)),
//!   i.e. the hydrostatic field plus the normal gradient that removes what is left of the
//!   normal velocity (v^{n+1}·n = 0 ⇔ ∂p/∂n = ρ v*·n/Δt), and, consistently, no jump in the
//!   divergence (the wall moves with v*_i as seen from i). The no-penetration condition is then
//!   carried by the pressure alone, and a fluid at rest under gravity is an exact discrete
//!   equilibrium: v* = gΔt has zero divergence, the hydrostatic pressure solves the PPE, and its
//!   corrected gradient is exactly ρg.
//!
//! Either way the wall terms are known, so the matrix couples fluid particles only. Fluid row i
//! is scaled by its volume V_i; with the number-density Laplacian M = −diag(V) L is then
//! symmetric positive (semi-)definite and conjugate gradients apply. Without a Dirichlet wall
//! (Neumann walls, or none) M has the constant vector as its null space on both sides: the
//! right-hand side is made compatible by removing its mean (the discrete statement that the net
//! volume source in a closed box is zero), and one fluid particle (the highest, ties to the
//! lowest x) is pinned to p = 0 with its row and column replaced by the identity, which keeps
//! M symmetric. Because the right-hand side is compatible, the pinned particle's own equation
//! still holds: the pin fixes the constant and nothing else.

use crate::assembly::{CsrStorage, fluid_matrix_into};
use crate::config::PressureGradient;
use crate::walls::PressureCondition;
use tripsph_operators::{Discretisation, GradientCorrection, Vec2};
use tripsph_sparse::CsMat;

/// What a fluid particle sees at a wall particle (see the module docs).
#[derive(Clone, Copy, Debug)]
pub struct WallPressure<'a> {
    /// Dirichlet or Neumann.
    pub condition: PressureCondition,
    /// The body force the walls hold up (its components along non-periodic axes; zero without
    /// gravity).
    pub gravity: Vec2,
    /// v* of the fluid particles.
    pub v_star: &'a [Vec2],
    /// Inward normal of each wall particle (indexed from the first wall particle).
    pub normals: &'a [Vec2],
    /// Number of fluid particles (the first wall particle's index).
    pub n_fluid: usize,
    /// Δt.
    pub dt: f64,
}

impl WallPressure<'_> {
    /// p_w − p_i as seen from fluid particle i for wall particle j, r_ij = r_i − r_j.
    #[inline]
    fn difference(&self, i: usize, j: usize, p_i: f64, rho_i: f64, r_ij: Vec2) -> f64 {
        match self.condition {
            PressureCondition::Dirichlet => -p_i,
            PressureCondition::Neumann => {
                let n = self.normals[j - self.n_fluid];
                let residual = self.v_star[i] - self.gravity * self.dt;
                -rho_i * (self.gravity.dot(&r_ij) + residual.dot(&n) * n.dot(&r_ij) / self.dt)
            }
        }
    }
}

/// ∇·v* at every fluid particle with the corrected divergence, walls seen as the pressure
/// condition requires (see the module docs): at rest under Dirichlet, moving with v*_i under
/// Neumann (so they drop out of the sum), into `out`. `velocity` covers all particles.
pub fn divergence(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    velocity: &[Vec2],
    condition: PressureCondition,
    out: &mut Vec<f64>,
) {
    let n = disc.n_updated;
    disc.map_rows_into(out, |i| {
        let mut b = tripsph_operators::Mat2::zeros();
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            let v_j = if j < n {
                velocity[j]
            } else {
                match condition {
                    PressureCondition::Dirichlet => Vec2::zeros(),
                    PressureCondition::Neumann => continue,
                }
            };
            b += (v_j - velocity[i]) * (disc.volumes[j] * disc.pairs.f[k]) * disc.pairs.r_ij[k].transpose();
        }
        (b * corr.inverse[i]).trace()
    });
}

/// The assembled pressure system M p = r over the fluid particles.
#[derive(Clone, Debug)]
pub struct PressureSystem {
    /// The matrix, CSR, rows sorted, diagonal present in every row.
    pub matrix: CsMat<f64>,
    /// Right-hand side.
    pub rhs: Vec<f64>,
    /// The particle pinned to p = 0, if any.
    pub pinned: Option<usize>,
}

/// Assembles the PPE with the pair weights w_ij = −2 V_j F_ij / ρ̄_ij (`inv_pair_density` holds
/// 1/ρ̄_ij per CSR entry, see [`crate::pair_density`]), the divergence of v* and Δt.
pub fn assemble(
    disc: &Discretisation<'_>,
    positions: &[Vec2],
    inv_pair_density: &[f64],
    density: &[f64],
    divergence: &[f64],
    dt: f64,
    walls: WallPressure<'_>,
) -> PressureSystem {
    assemble_with(
        disc,
        positions,
        inv_pair_density,
        density,
        divergence,
        dt,
        walls,
        &mut CsrStorage::default(),
        Vec::new(),
    )
}

/// [`assemble`] out of reused storage: the matrix takes `storage`'s vectors and the
/// right-hand side is written into `rhs` (hand both back after the solve).
#[allow(clippy::too_many_arguments)]
pub(crate) fn assemble_with(
    disc: &Discretisation<'_>,
    positions: &[Vec2],
    inv_pair_density: &[f64],
    density: &[f64],
    divergence: &[f64],
    dt: f64,
    walls: WallPressure<'_>,
    storage: &mut CsrStorage,
    mut rhs: Vec<f64>,
) -> PressureSystem {
    let n = disc.n_updated;
    let has_dirichlet =
        walls.condition == PressureCondition::Dirichlet && disc.volumes.len() > n && any_wall_neighbour(disc);
    let pinned = (!has_dirichlet).then(|| highest(&positions[..n]));
    let matrix = fluid_matrix_into(
        disc,
        pinned,
        |i, row| {
            let v_i = disc.volumes[i];
            let rho_i = density[i];
            let mut diag = 0.0;
            let mut known = 0.0; // Σ_w w_iw (p_w − p_i) for the pressure-independent part
            for (&j, k) in disc.neighbors_of(i).iter().zip(disc.row(i)) {
                let j = j as usize;
                let w = -2.0 * disc.volumes[j] * disc.pairs.f[k] * inv_pair_density[k];
                if j >= n {
                    // Wall, seen with the fluid particle's own density (1/ρ̄ = 1/ρ_i).
                    match walls.condition {
                        PressureCondition::Dirichlet => diag += w,
                        PressureCondition::Neumann => {
                            // p_w − p_i does not depend on p_i under Neumann: a known term.
                            known += w * walls.difference(i, j, 0.0, rho_i, disc.pairs.r_ij[k]);
                        }
                    }
                    continue;
                }
                diag += w;
                // A pinned neighbour is known (zero): drop its column to keep M symmetric.
                row.push(j, if Some(j) == pinned { 0.0 } else { -v_i * w });
            }
            (v_i * diag, -v_i * (divergence[i] / dt - known))
        },
        storage,
        &mut rhs,
    );
    if let Some(k) = pinned {
        // Compatibility: the columns of M sum to zero (M is symmetric with zero row sums), so the
        // full right-hand side must sum to zero too. Removing its mean spreads the discrete
        // mismatch uniformly instead of leaving it as a point source; the pinned row's equation
        // is then implied by the others and may be replaced by p_k = 0.
        let mean = rhs.iter().sum::<f64>() / n as f64;
        rhs.iter_mut().for_each(|r| *r -= mean);
        rhs[k] = 0.0;
    }
    PressureSystem { matrix, rhs, pinned }
}

fn any_wall_neighbour(disc: &Discretisation<'_>) -> bool {
    let n = disc.n_updated;
    (0..n).any(|i| disc.neighbors_of(i).last().is_some_and(|&j| j as usize >= n))
}

/// Index of the highest point (largest y, then smallest x, then lowest index): a deterministic
/// place to pin the pressure.
fn highest(points: &[Vec2]) -> usize {
    let mut best = 0;
    for (i, p) in points.iter().enumerate() {
        let b = points[best];
        if p.y > b.y || (p.y == b.y && p.x < b.x) {
            best = i;
        }
    }
    best
}

/// ∇p/ρ at every fluid particle, for the corrector v = v* − Δt ∇p/ρ. `density` and `pressure`
/// cover the fluid particles at least; walls are seen as in the PPE; `reference_volume` is V0;
/// `inv_pair_density` is 1/ρ̄_ij per CSR entry (the corrected form uses it, so that the corrector
/// and the PPE agree on every pair).
#[allow(clippy::too_many_arguments)]
pub fn pressure_gradient(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    form: PressureGradient,
    inv_pair_density: &[f64],
    density: &[f64],
    pressure: &[f64],
    reference_volume: &[f64],
    walls: WallPressure<'_>,
) -> Vec<Vec2> {
    let mut out = Vec::new();
    pressure_gradient_into(
        disc,
        corr,
        form,
        inv_pair_density,
        density,
        pressure,
        reference_volume,
        walls,
        &mut out,
    );
    out
}

/// [`pressure_gradient`] into `out`, reusing its storage.
#[allow(clippy::too_many_arguments)]
pub fn pressure_gradient_into(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    form: PressureGradient,
    inv_pair_density: &[f64],
    density: &[f64],
    pressure: &[f64],
    reference_volume: &[f64],
    walls: WallPressure<'_>,
    out: &mut Vec<Vec2>,
) {
    let n = disc.n_updated;
    disc.map_rows_into(out, |i| {
        let (rho_i, p_i) = (density[i], pressure[i]);
        // Pressure and density of neighbour j as particle i sees it.
        let seen = |j: usize, k: usize| -> (f64, f64) {
            if j < n {
                (pressure[j], density[j])
            } else {
                (p_i + walls.difference(i, j, p_i, rho_i, disc.pairs.r_ij[k]), rho_i)
            }
        };
        let mut acc = Vec2::zeros();
        match form {
            PressureGradient::Corrected => {
                for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                    let (p_j, _) = seen(j as usize, k);
                    let c = disc.volumes[j as usize] * (p_j - p_i) * inv_pair_density[k] * disc.pairs.f[k];
                    acc += disc.pairs.r_ij[k] * c;
                }
                corr.inverse[i] * acc
            }
            PressureGradient::Conservative => {
                for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                    let (p_j, rho_j) = seen(j as usize, k);
                    let p_tilde = (rho_j * p_i + rho_i * p_j) / (rho_i + rho_j);
                    acc += disc.pairs.r_ij[k] * (disc.volumes[j as usize] * p_tilde * disc.pairs.f[k]);
                }
                acc * (2.0 * disc.volumes[i] / (rho_i * reference_volume[i]))
            }
        }
    });
}
