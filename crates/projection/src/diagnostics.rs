//! Integral quantities of a state: kinetic energy, momentum, extreme speed, per-phase area.
//! Sums run sequentially in index order, so they are bit-identical whatever the thread count.

use crate::state::{ParticleState, PhaseProperties};
use tripsph_operators::Vec2;

/// Integral diagnostics of the fluid particles.
#[derive(Clone, Debug, PartialEq)]
pub struct Integrals {
    /// ½ Σ m_i |v_i|², m_i = ρ_i V0_i.
    pub kinetic_energy: f64,
    /// Σ m_i v_i.
    pub momentum: Vec2,
    /// max |v_i|.
    pub max_speed: f64,
    /// √(Σ|v_i|²/N) over the N fluid particles: with `max_speed`, the size of the spurious
    /// currents of a fluid at rest (the maximum picks out a single particle, the RMS the bulk).
    pub rms_speed: f64,
    /// Σ V0_i per phase (particle count × Δx²): constant by construction, reported as a check
    /// that no particle was lost.
    pub phase_area: Vec<f64>,
    /// Σ 1/ψ_i per phase from the last step's number density: the area each phase actually
    /// fills, which incompressibility should keep constant.
    pub phase_volume: Vec<f64>,
}

/// Computes the integrals; `volumes` are the last step's 1/ψ (fluid part used).
pub fn integrals(state: &ParticleState, phases: &[PhaseProperties], volumes: &[f64]) -> Integrals {
    let mut out = Integrals {
        kinetic_energy: 0.0,
        momentum: Vec2::zeros(),
        max_speed: 0.0,
        rms_speed: 0.0,
        phase_area: vec![0.0; phases.len()],
        phase_volume: vec![0.0; phases.len()],
    };
    for i in 0..state.n_fluid {
        let p = state.phase[i] as usize;
        let m = phases[p].density * state.reference_volume[i];
        let v = state.velocity[i];
        out.kinetic_energy += 0.5 * m * v.norm_squared();
        out.momentum += v * m;
        out.max_speed = out.max_speed.max(v.norm());
        out.rms_speed += v.norm_squared();
        out.phase_area[p] += state.reference_volume[i];
        if let Some(vol) = volumes.get(i) {
            out.phase_volume[p] += vol;
        }
    }
    if state.n_fluid > 0 {
        out.rms_speed = (out.rms_speed / state.n_fluid as f64).sqrt();
    }
    out
}
