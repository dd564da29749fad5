//! The particle state the step advances, and the fluid properties of each phase.
//!
//! Struct of arrays, fluid particles first and boundary (wall) particles after them, so that the
//! operators' `n_updated` convention applies directly: rows `0..n_fluid` are updated, walls only
//! contribute to sums.

use serde::{Deserialize, Serialize};
use tripsph_neighbor_search::{Domain, OrderScratch, Ordering, permute_in_place, spatial_order_into};
use tripsph_operators::Vec2;

/// Density and dynamic viscosity of one fluid phase.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PhaseProperties {
    /// ρ, mass per unit area (2-D); must be positive.
    pub density: f64,
    /// μ, dynamic viscosity; zero (inviscid) is allowed, negative is not.
    pub viscosity: f64,
}

/// Index of a phase in the scene's phase list.
pub type PhaseId = u8;

/// Every particle's state. Fluid particles occupy `0..n_fluid`; wall particles `n_fluid..`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ParticleState {
    /// Positions r_i (fluid and wall).
    pub position: Vec<Vec2>,
    /// Velocities v_i. For wall particles this is the velocity used in the sums, set each step
    /// from the slip condition.
    pub velocity: Vec<Vec2>,
    /// Pressure p_i from the last projection (walls: the boundary value used).
    pub pressure: Vec<f64>,
    /// Phase of each fluid particle (length `n_fluid`).
    pub phase: Vec<PhaseId>,
    /// Inward unit normal of the wall each wall particle belongs to (length `n_wall`), used by
    /// the free-slip condition.
    pub wall_normal: Vec<Vec2>,
    /// Reference volume V0_i = Δx² of each particle (all particles): with the phase density it
    /// fixes the particle's mass m_i = ρ V0_i, which is what momentum is counted in.
    pub reference_volume: Vec<f64>,
    /// Identity of each fluid particle (its index when the state was made): the solver reorders
    /// particles for cache locality, outputs use this to follow them.
    pub id: Vec<u32>,
    /// Number of fluid particles.
    pub n_fluid: usize,
    /// Simulated time.
    pub time: f64,
    /// Steps taken.
    pub step: u64,
}

impl ParticleState {
    /// Checks what the step relies on and a file read from disk may break: every array as long
    /// as it must be (`phase`, `id` per fluid particle, `wall_normal` per wall particle, the rest
    /// per particle), phases below `n_phases`, ids distinct, and every number finite (volumes
    /// positive, normals of unit length). The error names the first field that fails.
    pub fn check_consistent(&self, n_phases: usize) -> Result<(), String> {
        let n = self.position.len();
        let nf = self.n_fluid;
        if nf > n {
            return Err(format!("n_fluid is {nf}, more than the {n} particles in `position`"));
        }
        let per_particle = "one per entry of `position`";
        let per_fluid = "one per fluid particle (n_fluid)";
        let per_wall = "one per wall particle (`position` less n_fluid)";
        for (field, len, expected, why) in [
            ("velocity", self.velocity.len(), n, per_particle),
            ("pressure", self.pressure.len(), n, per_particle),
            ("reference_volume", self.reference_volume.len(), n, per_particle),
            ("phase", self.phase.len(), nf, per_fluid),
            ("id", self.id.len(), nf, per_fluid),
            ("wall_normal", self.wall_normal.len(), n - nf, per_wall),
        ] {
            if len != expected {
                return Err(format!("`{field}` has {len} entries where {expected} are expected, {why}"));
            }
        }
        if let Some(k) = self.phase.iter().position(|&p| usize::from(p) >= n_phases) {
            return Err(format!("`phase[{k}]` is {}, but there are {n_phases} phases", self.phase[k]));
        }
        let mut ids = self.id.clone();
        ids.sort_unstable();
        if let Some(w) = ids.windows(2).find(|w| w[0] == w[1]) {
            return Err(format!("`id` holds {} twice", w[0]));
        }
        let finite = |v: &Vec2| v.x.is_finite() && v.y.is_finite();
        for (field, values) in [("position", &self.position), ("velocity", &self.velocity)] {
            if let Some(k) = values.iter().position(|v| !finite(v)) {
                return Err(format!("`{field}[{k}]` is not finite"));
            }
        }
        if let Some(k) = self.pressure.iter().position(|p| !p.is_finite()) {
            return Err(format!("`pressure[{k}]` is not finite"));
        }
        if let Some(k) = self.reference_volume.iter().position(|v| !(v.is_finite() && *v > 0.0)) {
            return Err(format!(
                "`reference_volume[{k}]` is {}, not a positive number",
                self.reference_volume[k]
            ));
        }
        if let Some(k) = self.wall_normal.iter().position(|v| !(finite(v) && (v.norm() - 1.0).abs() < 1e-6)) {
            return Err(format!("`wall_normal[{k}]` is not a unit vector"));
        }
        if !(self.time.is_finite() && self.time >= 0.0) {
            return Err(format!("`time` is {}, not a time from the start", self.time));
        }
        Ok(())
    }

    /// Total number of particles, fluid and wall.
    pub fn len(&self) -> usize {
        self.position.len()
    }

    /// True when there are no particles at all.
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Number of wall particles.
    pub fn n_wall(&self) -> usize {
        self.position.len() - self.n_fluid
    }

    /// Fluid particles from positions, velocities and phases, each with reference volume `dx²`.
    pub fn fluid(position: Vec<Vec2>, velocity: Vec<Vec2>, phase: Vec<PhaseId>, dx: f64) -> Self {
        let n = position.len();
        assert_eq!(velocity.len(), n);
        assert_eq!(phase.len(), n);
        Self {
            position,
            velocity,
            pressure: vec![0.0; n],
            phase,
            wall_normal: Vec::new(),
            reference_volume: vec![dx * dx; n],
            id: (0..n as u32).collect(),
            n_fluid: n,
            time: 0.0,
            step: 0,
        }
    }

    /// Reorders the fluid particles by cell (row-major cells of size `cell`), so that particles
    /// close in space are close in memory (neighbour search, sums and the sparse solves all read
    /// neighbours). Row-major cells rather than a Hilbert curve: ILU(0) of the pressure matrix is
    /// a better preconditioner in that order (45 against 55 CG iterations on the Taylor–Green
    /// vortex at 10⁴ particles). Walls stay as they are; `id` follows the particles.
    pub fn reorder_fluid(&mut self, domain: &Domain, cell: f64) {
        self.reorder_fluid_with(domain, cell, &mut ReorderScratch::default());
    }

    /// [`ParticleState::reorder_fluid`] through reused storage.
    pub fn reorder_fluid_with(&mut self, domain: &Domain, cell: f64, scratch: &mut ReorderScratch) {
        let nf = self.n_fluid;
        let ReorderScratch { order, perm, vectors, reals, phases, ids } = scratch;
        spatial_order_into(&self.position[..nf], domain, cell, Ordering::Cell, order, perm);
        permute_in_place(&mut self.position, perm, vectors);
        permute_in_place(&mut self.velocity, perm, vectors);
        permute_in_place(&mut self.pressure, perm, reals);
        permute_in_place(&mut self.phase, perm, phases);
        permute_in_place(&mut self.reference_volume, perm, reals);
        if self.id.len() == nf {
            permute_in_place(&mut self.id, perm, ids);
        }
    }

    /// Appends wall particles (after every fluid particle).
    pub fn push_walls(&mut self, walls: &crate::walls::WallParticles) {
        self.position.extend_from_slice(&walls.position);
        self.velocity.extend(std::iter::repeat_n(Vec2::zeros(), walls.position.len()));
        self.pressure.extend(std::iter::repeat_n(0.0, walls.position.len()));
        self.wall_normal.extend_from_slice(&walls.normal);
        self.reference_volume.extend(std::iter::repeat_n(walls.cell_area, walls.position.len()));
    }
}

/// The storage [`ParticleState::reorder_fluid_with`] works in, kept between reorders.
#[derive(Clone, Debug, Default)]
pub struct ReorderScratch {
    order: OrderScratch,
    perm: Vec<u32>,
    vectors: Vec<Vec2>,
    reals: Vec<f64>,
    phases: Vec<PhaseId>,
    ids: Vec<u32>,
}

impl ReorderScratch {
    /// Sizes the storage for `n` fluid particles up front, so that the first reorder of a run
    /// allocates nothing either.
    pub fn reserve(&mut self, n: usize) {
        self.order.reserve(n);
        for v in [&mut self.perm, &mut self.ids] {
            v.reserve(n);
        }
        self.vectors.reserve(n);
        self.reals.reserve(n);
        self.phases.reserve(n);
    }
}
