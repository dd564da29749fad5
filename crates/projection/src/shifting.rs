//! Artificial particle displacement ("shifting"), which keeps the particle arrangement regular
//! enough for the SPH sums to stay accurate, with the interface-normal part removed near an
//! interface so that phases do not mix.
//!
//! Two laws (see [`crate::ShiftingKind`]): Xu, Stansby & Laurence (2009) as used by Shadloo et
//! al. (2011), δr_i = β r̄_i² v_max Δt Σ_j r_ij/|r_ij|³, and Fickian shifting (Lind et al. 2012)
//! scaled as Skillen et al. (2013), δr_i = −A h |v_i| Δt ∇C_i. Both vanish for a fluid at rest.
//! Each shift is capped at 0.2 Δx so that one bad step cannot throw a particle across its
//! neighbours.

use crate::config::{ShiftingKind, ShiftingSettings};
use crate::state::PhaseId;
use tripsph_operators::{Discretisation, GradientCorrection, Vec2};

/// Largest shift of one particle in one step, in units of Δx.
pub const MAX_SHIFT_OVER_DX: f64 = 0.2;

/// The shift of every fluid particle. `phase` has one entry per fluid particle; wall particles
/// count as the same phase as their neighbour, so walls are never taken for interfaces.
#[allow(clippy::too_many_arguments)]
pub fn displacement(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    settings: &ShiftingSettings,
    phase: &[PhaseId],
    velocity: &[Vec2],
    v_max: f64,
    dt: f64,
    h: f64,
    dx: f64,
) -> Vec<Vec2> {
    let mut out = Vec::new();
    let motion = Motion { velocity, v_max, dt, h, dx };
    displacement_into(disc, corr, settings, phase, motion, &mut out);
    out
}

/// The flow a shift is scaled by: velocities, the fastest speed, Δt, h and Δx.
#[derive(Clone, Copy, Debug)]
pub struct Motion<'a> {
    /// Velocity of every particle.
    pub velocity: &'a [Vec2],
    /// The fastest fluid speed.
    pub v_max: f64,
    /// The step.
    pub dt: f64,
    /// Smoothing length.
    pub h: f64,
    /// Particle spacing.
    pub dx: f64,
}

/// [`displacement`] into `out`, reusing its storage.
pub fn displacement_into(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    settings: &ShiftingSettings,
    phase: &[PhaseId],
    motion: Motion<'_>,
    out: &mut Vec<Vec2>,
) {
    let Motion { velocity, v_max, dt, h, dx } = motion;
    let n_fluid = disc.n_updated;
    let cap = MAX_SHIFT_OVER_DX * dx;
    disc.map_rows_into(out, |i| {
        let mut shift = match settings.kind {
            ShiftingKind::Xu { beta } => {
                let (mut sum, mut mean, mut count) = (Vec2::zeros(), 0.0, 0usize);
                for k in disc.row(i) {
                    let r = disc.pairs.r_ij[k];
                    let d = r.norm();
                    if d > 0.0 {
                        sum += r / (d * d * d);
                        mean += d;
                        count += 1;
                    }
                }
                if count == 0 {
                    return Vec2::zeros();
                }
                let r_bar = mean / count as f64;
                sum * (beta * r_bar * r_bar * v_max * dt)
            }
            ShiftingKind::Fickian { coefficient } => {
                let mut grad_c = Vec2::zeros();
                for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                    grad_c += disc.pairs.r_ij[k] * (disc.volumes[j as usize] * disc.pairs.f[k]);
                }
                -grad_c * (coefficient * h * velocity[i].norm() * dt)
            }
        };
        if settings.tangential_at_interfaces {
            // Normal of the own-phase colour, from the corrected gradient; only particles with a
            // neighbour of another phase have one.
            let own = phase[i];
            let mut grad = Vec2::zeros();
            let mut interface = false;
            for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                let j = j as usize;
                if j < n_fluid && phase[j] != own {
                    interface = true;
                    grad -= disc.pairs.r_ij[k] * (disc.volumes[j] * disc.pairs.f[k]);
                }
            }
            let grad = corr.inverse[i] * grad;
            if interface && grad.norm() > 0.0 {
                let n = grad.normalize();
                shift -= n * shift.dot(&n);
            }
        }
        let len = shift.norm();
        if len > cap { shift * (cap / len) } else { shift }
    });
}
