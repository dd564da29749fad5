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
    /// fills, which incompressibility should keep constant (empty before the first step).
    pub phase_volume: Vec<f64>,
    /// Each phase's [`dilatation`] at the last step (empty before the first step).
    pub phase_dilatation: Vec<f64>,
}

impl Integrals {
    /// The phase whose area has drifted most and its signed [`dilatation`], if a step was taken.
    pub fn worst_dilatation(&self) -> Option<(usize, f64)> {
        worst_dilatation(&self.phase_dilatation)
    }
}

/// The phase of largest |dilatation| in `per_phase` and its signed value; `None` when empty.
pub fn worst_dilatation(per_phase: &[f64]) -> Option<(usize, f64)> {
    per_phase.iter().copied().enumerate().max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
}

/// How much more area a phase fills than its particles carry: Σ 1/ψ_i over Σ V0_i/(A ψ₀) − 1,
/// with 1/(A ψ₀) the volume a particle has in the unperturbed lattice (`lattice_factor`), so a
/// lattice gives exactly 0. An incompressible phase keeps it near 0 (−0.5 % for the 100² lens,
/// whose particles along the curved interfaces crowd a little); a phase that dilates or is
/// squeezed as a whole has lost incompressibility, which no local measure shows.
pub fn dilatation(volume: f64, area: f64, lattice_factor: f64) -> f64 {
    volume / (area * lattice_factor) - 1.0
}

/// Beyond this |[`dilatation`]| of any phase a run is stopped: 5 %, ten times what the 100²
/// lens shows and half of what the light drop at a density ratio of 0.001 reaches in the
/// stability map, where the run would otherwise end with a drop a tenth too large.
pub const MAX_DILATATION: f64 = 0.05;

/// Computes the integrals; `phase_volume` and `phase_dilatation` are the last step's per-phase
/// Σ 1/ψ and [`dilatation`] (empty before the first step).
pub fn integrals(
    state: &ParticleState,
    phases: &[PhaseProperties],
    phase_volume: &[f64],
    phase_dilatation: &[f64],
) -> Integrals {
    let mut out = Integrals {
        kinetic_energy: 0.0,
        momentum: Vec2::zeros(),
        max_speed: 0.0,
        rms_speed: 0.0,
        phase_area: vec![0.0; phases.len()],
        phase_volume: phase_volume.to_vec(),
        phase_dilatation: phase_dilatation.to_vec(),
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
    }
    if state.n_fluid > 0 {
        out.rms_speed = (out.rms_speed / state.n_fluid as f64).sqrt();
    }
    out
}
