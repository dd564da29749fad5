//! The viscous term (1/ρ)∇·(μ∇v) in Morris, Fox & Zhu's (1997) form with the harmonic mean
//! μ_ij = 2μ_iμ_j/(μ_i + μ_j) across phases, explicit or implicit (backward Euler).
//!
//! Written as m_i a_i = Σ_j c_ij (v_j − v_i) with c_ij = −2 V_i V_j F_ij μ_ij, symmetric in i and
//! j, so the pairwise forces cancel and momentum is conserved, and the implicit matrix
//! K = diag(m/Δt) + (Σ_j c_ij on the diagonal, −c_ij off it) is symmetric positive definite.
//! m_i = ρ_i V0_i. Wall particles enter with the velocity their slip condition gave them at the
//! start of the step (lagged in the implicit solve: first order in time, like the step itself).

use crate::assembly::{CsrStorage, fluid_matrix_into};
use crate::walls::SlipCondition;
use rayon::prelude::*;
use tripsph_operators::{Discretisation, Vec2, reserve_headroom, split_rows_mut};
use tripsph_sparse::CsMat;

/// Harmonic mean of two viscosities (zero if either is zero).
#[inline]
pub fn harmonic_mean(a: f64, b: f64) -> f64 {
    if a + b > 0.0 { 2.0 * a * b / (a + b) } else { 0.0 }
}

/// c_ij for every CSR entry of the fluid rows. `viscosity` covers all particles (walls carry the
/// viscosity of the fluid next to them, so that μ_iw = μ_i).
pub fn coefficients(disc: &Discretisation<'_>, viscosity: &[f64], c: &mut Vec<f64>) {
    let offsets = &disc.neighbors.offsets()[..=disc.n_updated];
    c.clear();
    reserve_headroom(c, offsets[disc.n_updated]);
    c.resize(offsets[disc.n_updated], 0.0);
    split_rows_mut(c, offsets).enumerate().for_each(|(i, row)| {
        let (v_i, mu_i) = (disc.volumes[i], viscosity[i]);
        for ((c, k), &j) in row.iter_mut().zip(disc.row(i)).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            *c = -2.0 * v_i * disc.volumes[j] * disc.pairs.f[k] * harmonic_mean(mu_i, viscosity[j]);
        }
    });
}

/// Explicit viscous acceleration a_i = (1/m_i) Σ_j c_ij (v_j − v_i).
pub fn explicit_acceleration(
    disc: &Discretisation<'_>,
    c: &[f64],
    mass: &[f64],
    velocity: &[Vec2],
    out: &mut Vec<Vec2>,
) {
    disc.map_rows_into(out, |i| {
        let mut acc = Vec2::zeros();
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            acc += (velocity[j as usize] - velocity[i]) * c[k];
        }
        acc / mass[i]
    });
}

/// The implicit matrix K = diag(m/Δt + Σ_j c_ij) − (c_ij off the diagonal) over the fluid
/// unknowns. It does not depend on the velocities, so a step assembles it once for both
/// components and every wall pass.
///
/// With `mirror_walls`, the slip condition of every wall particle, the diagonal also carries
/// c_iw of each no-slip wall (whose velocity is minus the average of the fluid next to it): the
/// mirror's share v_w ≈ −v_i is taken implicitly and only the remainder v_w + v_i lags
/// ([`ImplicitRhs::update_wall_rows`] adds it). The matrix stays symmetric, and the wall passes
/// then contract much faster at large viscous diffusion numbers.
pub(crate) fn implicit_matrix(
    disc: &Discretisation<'_>,
    c: &[f64],
    mass: &[f64],
    dt: f64,
    mirror_walls: Option<&[SlipCondition]>,
    storage: &mut CsrStorage,
    rows: &mut Vec<()>,
) -> CsMat<f64> {
    let n = disc.n_updated;
    let fill = |i: usize, row: &mut crate::assembly::RowWriter<'_>| {
        let mut diag = mass[i] / dt;
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            diag += c[k];
            if j < n {
                row.push(j, -c[k]);
            } else if mirror_walls.is_some_and(|slip| slip[j - n] == SlipCondition::NoSlip) {
                diag += c[k];
            }
        }
        (diag, ())
    };
    fluid_matrix_into(disc, None, fill, storage, rows)
}

/// The right-hand sides of K v* = m/Δt vⁿ + m a + Σ_walls c_iw v_w (x and y components): the
/// wall velocities are known, so they move to the right-hand side. The part without walls is
/// formed once a step and only the rows next to a wall are redone for each wall pass.
#[derive(Clone, Debug, Default)]
pub struct ImplicitRhs {
    /// m/Δt vⁿ + m a of every fluid row.
    base: Vec<Vec2>,
    /// The fluid rows with a wall neighbour.
    wall_rows: Vec<usize>,
    /// The right-hand sides of `wall_rows` while [`ImplicitRhs::update_wall_rows`] forms them.
    wall_values: Vec<Vec2>,
}

impl ImplicitRhs {
    /// Computes the wall-free part for the fluid rows of `disc`, reusing the storage.
    pub fn update(
        &mut self,
        disc: &Discretisation<'_>,
        mass: &[f64],
        dt: f64,
        v_n: &[Vec2],
        acceleration: &[Vec2],
    ) {
        let n = disc.n_updated;
        disc.map_rows_into(&mut self.base, |i| v_n[i] * (mass[i] / dt) + acceleration[i] * mass[i]);
        self.wall_rows.clear();
        self.wall_rows
            .extend((0..n).filter(|&i| disc.neighbors_of(i).last().is_some_and(|&j| j as usize >= n)));
    }

    /// Both components without the walls into `out`: the right-hand sides of the rows away
    /// from them, to be completed by [`ImplicitRhs::update_wall_rows`].
    pub fn wall_free(&self, out: [&mut Vec<f64>; 2]) {
        let [x, y] = out;
        x.clear();
        x.extend(self.base.iter().map(|b| b.x));
        y.clear();
        y.extend(self.base.iter().map(|b| b.y));
    }

    /// Rewrites the rows next to a wall in `out` (from [`ImplicitRhs::wall_free`]) for the wall
    /// velocities in `velocity[n..]`. With `mirrored`, the current iterate of the fluid
    /// velocities and the walls' slip conditions for a matrix built with `mirror_walls`, the
    /// lagged part of a no-slip wall is c_iw (v_w + v_i).
    pub fn update_wall_rows(
        &mut self,
        disc: &Discretisation<'_>,
        c: &[f64],
        velocity: &[Vec2],
        mirrored: Option<([&[f64]; 2], &[SlipCondition])>,
        out: [&mut Vec<f64>; 2],
    ) {
        let n = disc.n_updated;
        let [bx, by] = out;
        let base = &self.base;
        self.wall_values.clear();
        self.wall_values.par_extend(self.wall_rows.par_iter().map(|&i| {
            let mut b = base[i];
            let own = mirrored.map_or(Vec2::zeros(), |([x, y], _)| Vec2::new(x[i], y[i]));
            for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                let j = j as usize;
                if j >= n {
                    let mirror = mirrored.is_some_and(|(_, slip)| slip[j - n] == SlipCondition::NoSlip);
                    b += if mirror { velocity[j] + own } else { velocity[j] } * c[k];
                }
            }
            b
        }));
        for (&i, b) in self.wall_rows.iter().zip(&self.wall_values) {
            bx[i] = b.x;
            by[i] = b.y;
        }
    }
}
