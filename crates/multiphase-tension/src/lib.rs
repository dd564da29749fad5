//! Surface tension for two and three immiscible phases (the continuum surface force of
//! Brackbill, Kothe & Zemach 1992, with the phase-specific tensions of Smith, Solis & Chopp 2002).
//!
//! This crate will own: one colour field per phase and its smoothing, the phase-specific tensions
//! γ^a derived once per scene from the pairwise matrix γ_ab, interface normals from the corrected
//! gradient, the reliable-normal filter, curvature as the normalised divergence of unit normals,
//! the force f = Σ_a γ^a κ^a ∇C^a handed to the projection step, and interface diagnostics
//! (areas, lens diameter, junction angles, pressure jumps, spurious currents).
//!
//! It depends only on `tripsph-operators` (and, through it, the kernel and neighbour crates).
//! It must never depend on the projection step, on any file format or on the command line:
//! tension is a force field computed from particle data, nothing more.
//!
//! Status: the model is built in issue 5; only the tension decomposition is here so far.

#![forbid(unsafe_code)]

/// Phase-specific tensions γ^a from the pairwise tensions of three phases
/// (Smith, Solis & Chopp 2002; ../shared/reference/NOTES.md §1):
/// γ^1 = ½(γ_12 + γ_13 − γ_23), γ^2 = ½(γ_12 − γ_13 + γ_23), γ^3 = ½(−γ_12 + γ_13 + γ_23).
///
/// They satisfy γ_ab = γ^a + γ^b for every pair.
pub fn phase_specific_tensions(gamma_12: f64, gamma_13: f64, gamma_23: f64) -> [f64; 3] {
    [
        0.5 * (gamma_12 + gamma_13 - gamma_23),
        0.5 * (gamma_12 - gamma_13 + gamma_23),
        0.5 * (-gamma_12 + gamma_13 + gamma_23),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decomposition_recovers_every_pair() {
        let (g12, g13, g23) = (1.0, 0.8, 0.7);
        let g = phase_specific_tensions(g12, g13, g23);
        assert!((g[0] + g[1] - g12).abs() < 1e-15);
        assert!((g[0] + g[2] - g13).abs() < 1e-15);
        assert!((g[1] + g[2] - g23).abs() < 1e-15);
    }

    #[test]
    fn paper_diamond_case_leaves_only_phase_three_active() {
        // γ_12 = 0, γ_13 = γ_23 = 1: fluids 1 and 2 behave as one (NOTES.md §1).
        assert_eq!(phase_specific_tensions(0.0, 1.0, 1.0), [0.0, 0.0, 1.0]);
    }
}
