//! Artificial particle displacement ("shifting"), which keeps the particle arrangement regular
//! enough for the SPH sums to stay accurate, with the interface-normal part removed near an
//! interface so that phases do not mix.
//!
//! Two laws (see [`crate::ShiftingKind`]): Xu, Stansby & Laurence (2009) as used by Shadloo et
//! al. (2011), δr_i = β r̄_i² v_max Δt Σ_j r_ij/|r_ij|³, and Fickian shifting (Lind et al. 2012)
//! scaled as Skillen et al. (2013), δr_i = −A h |v_i| Δt ∇C_i. Both vanish for a fluid at rest.
//! Each shift is capped at 0.2 Δx so that one bad step cannot throw a particle across its
//! neighbours.
//!
//! Both laws scale with the flow's speed, so once a flow slows down they stop mending the
//! arrangement, and a hole opened earlier stays. Hole filling ([`crate::HoleFilling`]) puts a
//! floor under that speed at the particles on the edge of a hole, and only there.

use crate::config::{ShiftingKind, ShiftingSettings};
use crate::state::PhaseId;
use tripsph_neighbor_search::empty_circle_through;
use tripsph_operators::{Discretisation, GradientCorrection, Vec2};

/// Largest shift of one particle in one step, in units of Δx.
pub const MAX_SHIFT_OVER_DX: f64 = 0.2;

/// The shift of every fluid particle. `phase` has one entry per fluid particle; wall particles
/// count as the same phase as their neighbour, so walls are never taken for interfaces.
pub fn displacement(
    disc: &Discretisation<'_>,
    corr: &GradientCorrection,
    settings: &ShiftingSettings,
    phase: &[PhaseId],
    motion: Motion<'_>,
) -> Vec<Vec2> {
    let mut out = Vec::new();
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
    // The hole search's limit: radii beyond `full` weigh the same, and the pairs reach circles
    // of half their radius.
    let largest = settings.fill_holes.map(|fill| (fill.full * dx).min(0.5 * disc.neighbors.radius()));
    disc.map_rows_into(out, |i| {
        // Xu's sum Σ_j r_ij/|r_ij|³ and the mean neighbour distance r̄.
        let (mut sum, mut mean, mut count) = (Vec2::zeros(), 0.0, 0usize);
        if matches!(settings.kind, ShiftingKind::Xu { .. }) {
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
        }
        let r_bar = if count > 0 { mean / count as f64 } else { 0.0 };
        // How much of the hole filling applies here: 0 in a fluid as even as a shifted one, 1 on
        // the edge of a hole.
        let (hole, floor) = match (&settings.fill_holes, largest) {
            (Some(fill), Some(largest)) => {
                let w = fill.weight(empty_circle_through(&disc.pairs.r_ij[disc.row(i)], largest) / dx);
                (w, w * fill.speed * dx / dt)
            }
            _ => (0.0, 0.0),
        };
        let v_max = v_max.max(floor);
        let mut shift = match settings.kind {
            ShiftingKind::Xu { beta } => sum * (beta * r_bar * r_bar * v_max * dt),
            ShiftingKind::Fickian { coefficient } => {
                let mut grad_c = Vec2::zeros();
                for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
                    grad_c += disc.pairs.r_ij[k] * (disc.volumes[j as usize] * disc.pairs.f[k]);
                }
                -grad_c * (coefficient * h * velocity[i].norm().max(floor) * dt)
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
                shift -= n * (shift.dot(&n) * (1.0 - hole));
            }
        }
        let len = shift.norm();
        if len > cap { shift * (cap / len) } else { shift }
    });
}
