//! The density a pair of particles sees between them, for the pressure equation and the
//! corrector: 1/ρ̄_ij per CSR entry of the fluid rows.
//!
//! The pairwise flux (p_j − p_i)/ρ̄_ij is exact for a hydrostatic pressure only if ρ̄_ij is the
//! density averaged along the segment from i to j. Within one phase that is ρ; across an
//! interface it is ρ_i f + ρ_j (1 − f), f the part of the segment on i's side. The arithmetic
//! mean (ρ_i + ρ_j)/2 assumes the interface halfway, which on a lattice is wrong for most pairs
//! and leaves spurious currents of order gΔt at a density jump. [`PairDensity::ColourCrossing`]
//! locates the crossing where the smoothed colour of i's phase, interpolated linearly along the
//! segment, passes ½: f = (C_i − ½)/(C_i − C_j), clamped to [0, 1]. The smoothed colour is not
//! linear across the interface (it saturates within the kernel support), so for a particle two
//! rows from a flat interface the crossing is misplaced and a stratified fluid at 1000 : 1 keeps
//! spurious currents of 4e-4 √(gH). [`PairDensity::NearestDistance`] places it from distances
//! instead: i's distance to the interface is its distance to the nearest particle of j's phase
//! less half a spacing (that particle's own distance, on a lattice), φ_i = D_i − Δx/2, and
//! f = φ_i/(φ_i + φ_j). For layers painted on the lattice (a flat interface halfway between two
//! rows, however far the pair reaches across it) this is the exact fraction, near walls too, so
//! such a fluid at rest is an exact discrete equilibrium at any density ratio; on a disordered
//! interface both estimates are first order in Δx. It is symmetric in i and j for any number of
//! phases (the colour crossing is not with three), so the PPE stays symmetric.
//!
//! Walls are seen with the fluid particle's own density.

use crate::state::PhaseId;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use tripsph_operators::{Discretisation, PressureLaplacianForm, split_rows_mut};

/// How the density between two particles of different phases is estimated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PairDensity {
    /// The form of the pressure Laplacian as written (arithmetic mean for the number-density
    /// form, Cummins & Rudman's weighting for the mass form).
    Form,
    /// Segment average with the crossing located from the smoothed colours (see module docs).
    ColourCrossing,
    /// Segment average with the crossing located from the distances to the nearest particle of
    /// the other phase (see module docs): exact for layers painted on the lattice.
    NearestDistance,
}

/// Distance from every fluid particle to the nearest fluid neighbour of each phase, within the
/// kernel support (infinite beyond it, and for the particle's own phase): `out[i * n_phases + a]`.
pub fn nearest_of_each_phase(disc: &Discretisation<'_>, phase: &[PhaseId], n_phases: usize) -> Vec<f64> {
    let mut out = Vec::new();
    nearest_of_each_phase_into(disc, phase, n_phases, &mut out);
    out
}

/// [`nearest_of_each_phase`] into `out`, reusing its storage.
pub fn nearest_of_each_phase_into(
    disc: &Discretisation<'_>,
    phase: &[PhaseId],
    n_phases: usize,
    out: &mut Vec<f64>,
) {
    let n = disc.n_updated;
    out.clear();
    out.resize(n * n_phases, f64::INFINITY);
    out.par_chunks_mut(n_phases).enumerate().for_each(|(i, d)| {
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            if j < n && phase[j] != phase[i] {
                let a = phase[j] as usize;
                d[a] = d[a].min(disc.pairs.r_ij[k].norm());
            }
        }
    });
}

/// Shepard-smoothed colour of every phase at every fluid particle, fluid neighbours only:
/// `out[i * n_phases + a]` = Σ_j V_j W_ij [phase_j = a] / Σ_j V_j W_ij, self included.
pub fn smoothed_colours(disc: &Discretisation<'_>, phase: &[PhaseId], n_phases: usize) -> Vec<f64> {
    let mut out = Vec::new();
    smoothed_colours_into(disc, phase, n_phases, &mut out);
    out
}

/// [`smoothed_colours`] into `out`, reusing its storage.
pub fn smoothed_colours_into(
    disc: &Discretisation<'_>,
    phase: &[PhaseId],
    n_phases: usize,
    out: &mut Vec<f64>,
) {
    let n = disc.n_updated;
    out.clear();
    out.resize(n * n_phases, 0.0);
    out.par_chunks_mut(n_phases).enumerate().for_each(|(i, c)| {
        let w0 = disc.volumes[i] * disc.pairs.w_self;
        c[phase[i] as usize] += w0;
        let mut norm = w0;
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            if j < n {
                let vw = disc.volumes[j] * disc.pairs.w[k];
                c[phase[j] as usize] += vw;
                norm += vw;
            }
        }
        c.iter_mut().for_each(|x| *x /= norm);
    });
}

/// 1/ρ̄_ij for every CSR entry of the fluid rows (walls: 1/ρ_i). `density` covers the fluid.
pub fn inverse_pair_density(
    disc: &Discretisation<'_>,
    phase: &[PhaseId],
    density: &[f64],
    n_phases: usize,
    form: PressureLaplacianForm,
    pair: PairDensity,
    spacing: f64,
) -> Vec<f64> {
    let mut out = Vec::new();
    let settings = PairDensitySettings { n_phases, form, pair, spacing };
    inverse_pair_density_into(disc, phase, density, settings, &mut out, &mut Vec::new());
    out
}

/// What [`inverse_pair_density_into`] needs besides the fields.
#[derive(Clone, Copy, Debug)]
pub struct PairDensitySettings {
    /// Number of phases.
    pub n_phases: usize,
    /// The pressure Laplacian's form.
    pub form: PressureLaplacianForm,
    /// How a pair across an interface is weighed.
    pub pair: PairDensity,
    /// The particle spacing Δx.
    pub spacing: f64,
}

/// [`inverse_pair_density`] into `out`, reusing its storage; `scratch` holds the colours or
/// the nearest distances the pair weighting reads.
pub fn inverse_pair_density_into(
    disc: &Discretisation<'_>,
    phase: &[PhaseId],
    density: &[f64],
    settings: PairDensitySettings,
    out: &mut Vec<f64>,
    scratch: &mut Vec<f64>,
) {
    let PairDensitySettings { n_phases, form, pair, spacing } = settings;
    let n = disc.n_updated;
    match pair {
        PairDensity::ColourCrossing if n_phases > 1 => smoothed_colours_into(disc, phase, n_phases, scratch),
        PairDensity::NearestDistance if n_phases > 1 => {
            nearest_of_each_phase_into(disc, phase, n_phases, scratch)
        }
        _ => {}
    }
    let colours = (pair == PairDensity::ColourCrossing && n_phases > 1).then_some(&scratch[..]);
    let nearest = (pair == PairDensity::NearestDistance && n_phases > 1).then_some(&scratch[..]);
    let offsets = &disc.neighbors.offsets()[..=n];
    out.clear();
    tripsph_operators::reserve_headroom(out, offsets[n]);
    out.resize(offsets[n], 0.0);
    split_rows_mut(out, offsets).enumerate().for_each(|(i, row)| {
        let rho_i = density[i];
        for (out, &j) in row.iter_mut().zip(disc.neighbors_of(i)) {
            let j = j as usize;
            *out = if j >= n || phase[j] == phase[i] {
                if j < n && density[j] != rho_i { form_inverse(form, rho_i, density[j]) } else { 1.0 / rho_i }
            } else if density[j] == rho_i {
                // Different phases of equal density (the paper's lens): nothing to weigh, and
                // the exact 1/ρ keeps the matrix symmetric where the fraction would not be.
                1.0 / rho_i
            } else if let Some(c) = colours {
                let a = phase[i] as usize;
                let (ci, cj) = (c[i * n_phases + a], c[j * n_phases + a]);
                let f = if ci > cj { ((ci - 0.5) / (ci - cj)).clamp(0.0, 1.0) } else { 0.5 };
                1.0 / (rho_i * f + density[j] * (1.0 - f))
            } else if let Some(d) = nearest {
                let phi_i = (d[i * n_phases + phase[j] as usize] - 0.5 * spacing).max(0.0);
                let phi_j = (d[j * n_phases + phase[i] as usize] - 0.5 * spacing).max(0.0);
                // Both within half a spacing of the other phase (a compressed, disordered
                // interface): nothing to tell them apart, take the interface halfway.
                let f = if phi_i + phi_j > 0.0 { phi_i / (phi_i + phi_j) } else { 0.5 };
                1.0 / (rho_i * f + density[j] * (1.0 - f))
            } else {
                form_inverse(form, rho_i, density[j])
            };
        }
    });
}

/// The pair factor of the chosen form: w_ij = −2 V_j F_ij × this.
fn form_inverse(form: PressureLaplacianForm, rho_i: f64, rho_j: f64) -> f64 {
    let sum = rho_i + rho_j;
    match form {
        PressureLaplacianForm::NumberDensity => 2.0 / sum,
        PressureLaplacianForm::MassWeighted => 4.0 * rho_j / (sum * sum),
    }
}
