//! Surface tension for two and three immiscible phases: the continuum surface force of Brackbill,
//! Kothe & Zemach (1992) with the phase-specific tensions of Smith, Solis & Chopp (2002), as in the
//! paper's §2, and the interface diagnostics that check it against theory.
//!
//! This crate owns: the pairwise tension table and its decomposition into phase-specific tensions
//! γ^a, refused when ill-posed ([`TensionTable`]); one colour field per phase that carries tension,
//! smoothed; normals from the corrected gradient; the reliable-normal filter; curvature as the
//! normalised divergence of unit normals; the force f = Σ_a γ^a κ^a ∇C^a ([`Csf`]); interface
//! diagnostics (areas, interface points and fitted shapes, lens diameter and junction angles,
//! pressure jumps, spurious currents, in [`diagnostics`]); and the analytic references (Neumann
//! angles, the lens, Laplace, Lamb, in [`theory`]).
//!
//! It depends only on `tripsph-operators` (and, through it, the kernel and neighbour crates). It
//! must never depend on the projection step, on any file format or on the command line: tension is
//! a force field computed from particle data, nothing more. The projection crate adapts [`Csf`] to
//! its interface-force hook.

#![forbid(unsafe_code)]

mod csf;
pub mod diagnostics;
mod tensions;
pub mod theory;
pub mod wetting;

pub use csf::{
    Csf, CsfParams, CsfWorkspace, CurvatureForm, DensityWeights, InterfaceFields, MAX_WETTING_PHASES,
};
pub use tensions::{TensionTable, WettingRegime, phase_specific_tensions, wetting_regime};
pub use wetting::Wetting;

/// Why a set of tensions cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TensionError {
    /// A pair names a phase index beyond the scene's phases.
    #[error("tension between phases {a} and {b}: the scene has only {n_phases} phases")]
    UnknownPhase {
        /// First phase.
        a: usize,
        /// Second phase.
        b: usize,
        /// Number of phases.
        n_phases: usize,
    },
    /// A phase paired with itself.
    #[error("tension of phase {phase} with itself: a phase has no interface with itself")]
    SelfPair {
        /// The phase.
        phase: usize,
    },
    /// A negative or non-finite pairwise tension.
    #[error(
        "tension between phases {a} and {b} is {gamma}: a pairwise tension must be zero or positive (a negative one makes the interface unstable; a spreading phase comes from the triple, not from a negative pair)"
    )]
    NegativePairTension {
        /// First phase.
        a: usize,
        /// Second phase.
        b: usize,
        /// The value given.
        gamma: f64,
    },
    /// γ^1γ^2 + γ^1γ^3 + γ^2γ^3 ≤ 0.
    #[error(
        "the tension triple γ_12 = {gamma_12}, γ_13 = {gamma_13}, γ_23 = {gamma_23} is ill-posed: γ^1γ^2 + γ^1γ^3 + γ^2γ^3 = {sum} ≤ 0 (Boyer & Lapuerta 2006); one phase would spread without bound. Lower the largest tension below the sum of the other two"
    )]
    IllPosed {
        /// γ_12.
        gamma_12: f64,
        /// γ_13.
        gamma_13: f64,
        /// γ_23.
        gamma_23: f64,
        /// The offending sum.
        sum: f64,
    },
    /// A knob of the force model outside its range ([`CsfParams::validate`]).
    #[error("csf.{field}: {rule}")]
    InvalidParameter {
        /// The field of [`CsfParams`].
        field: &'static str,
        /// What is wrong, with the value.
        rule: String,
    },
    /// Phase-specific tensions exist for two or three phases only.
    #[error(
        "{n_phases} phases with surface tension: phase-specific tensions exist for two or three phases only"
    )]
    TooManyPhases {
        /// Number of phases.
        n_phases: usize,
    },
}
