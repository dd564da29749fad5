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

/// The implicit matrix K = diag(m/Δt + Σ_j c_ij) − (c_ij off the diagonal) over the fluid
/// unknowns. It does not depend on the velocities, so a step assembles it once for both
/// components and every wall pass.
///
/// With `mirror_walls` (no-slip walls, whose velocity is minus the average of the fluid next to
/// them) the diagonal also carries Σ_walls c_iw: the mirror's share v_w ≈ −v_i is taken
/// implicitly and only the remainder v_w + v_i lags ([`ImplicitRhs::update_wall_rows`] adds it). The matrix stays
/// symmetric, and the wall passes then contract much faster at large viscous diffusion numbers.
pub fn implicit_matrix(
    disc: &Discretisation<'_>,
    c: &[f64],
    mass: &[f64],
    dt: f64,
    mirror_walls: bool,
) -> CsMat<f64> {
    let n = disc.n_updated;
    let (matrix, _) = fluid_matrix(disc, None, |i, row| {
        let mut diag = mass[i] / dt;
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            diag += c[k];
            if j < n {
                row.push(j, -c[k]);
            } else if mirror_walls {
                diag += c[k];
            }
        }
        (diag, ())
    });
    matrix
}

/// The right-hand sides of K v* = m/Δt vⁿ + m a + Σ_walls c_iw v_w (x and y components): the
/// wall velocities are known, so they move to the right-hand side. The part without walls is
/// formed once a step and only the rows next to a wall are redone for each wall pass.
pub struct ImplicitRhs {
    /// m/Δt vⁿ + m a of every fluid row.
    base: Vec<Vec2>,
    /// The fluid rows with a wall neighbour.
    wall_rows: Vec<usize>,
}

impl ImplicitRhs {
    /// The wall-free part for the fluid rows of `disc`.
    pub fn new(
        disc: &Discretisation<'_>,
        mass: &[f64],
        dt: f64,
        v_n: &[Vec2],
        acceleration: &[Vec2],
    ) -> Self {
        let n = disc.n_updated;
        let base = disc.map_rows(|i| v_n[i] * (mass[i] / dt) + acceleration[i] * mass[i]);
        let wall_rows =
            (0..n).filter(|&i| disc.neighbors_of(i).last().is_some_and(|&j| j as usize >= n)).collect();
        Self { base, wall_rows }
    }

    /// Both components without the walls: the right-hand sides of the rows away from them, to
    /// be completed by [`ImplicitRhs::update_wall_rows`].
    pub fn wall_free(&self) -> [Vec<f64>; 2] {
        [self.base.iter().map(|b| b.x).collect(), self.base.iter().map(|b| b.y).collect()]
    }

    /// Rewrites the rows next to a wall in `out` (from [`ImplicitRhs::wall_free`]) for the wall
    /// velocities in `velocity[n..]`. With `mirrored`, the current iterate of the fluid
    /// velocities for a matrix built with `mirror_walls`, the lagged part is c_iw (v_w + v_i).
    pub fn update_wall_rows(
        &self,
        disc: &Discretisation<'_>,
        c: &[f64],
        velocity: &[Vec2],
        mirrored: Option<[&[f64]; 2]>,
        out: [&mut Vec<f64>; 2],
    ) {
        let n = disc.n_updated;
        let [bx, by] = out;
        let rows: Vec<(usize, Vec2)> = self
            .wall_rows
            .par_iter()
            .map(|&i| {
                let mut b = self.base[i];
                let own = mirrored.map_or(Vec2::zeros(), |[x, y]| Vec2::new(x[i], y[i]));
                for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                    let j = j as usize;
                    if j >= n {
                        b += (velocity[j] + own) * c[k];
                    }
                }
                (i, b)
            })
            .collect();
        for (i, b) in rows {
            bx[i] = b.x;
            by[i] = b.y;
        }
    }
}
