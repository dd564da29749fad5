//! The surface-tension model of `tripsph-multiphase-tension` plugged into the projection step's
//! [`InterfaceForce`] hook: the CSF force evaluated at r* with the step's own lists, volumes and
//! correction tensors, and the capillary time-step scale of the most restrictive pair. Neither
//! crate knows the other; this adapter, above both, joins them.

use tripsph_multiphase_tension::{
    Csf, CsfParams, CsfWorkspace, DensityWeights, InterfaceFields, TensionError, TensionTable, Wetting,
};
use tripsph_neighbor_search::SearchError;
use tripsph_operators::Vec2;
use tripsph_projection::cases::CapillaryCase;
use tripsph_projection::{ForceContext, InterfaceForce, Simulation};

/// Phase-specific CSF surface tension as an interface force.
#[derive(Clone, Debug)]
pub struct SurfaceTension {
    csf: Csf,
    capillary: f64,
    fields: InterfaceFields,
    /// The colour model's intermediate fields, kept for their storage.
    workspace: CsfWorkspace,
}

impl SurfaceTension {
    /// The model for `table`, with the phases' densities and the particle spacing `dx` (for the
    /// capillary limit √(ρ̄Δx³/(2πγ))). Refuses an ill-posed table.
    pub fn new(
        table: TensionTable,
        params: CsfParams,
        densities: &[f64],
        dx: f64,
    ) -> Result<Self, TensionError> {
        Ok(Self::from_csf(Csf::new(table, params)?, densities, dx))
    }

    /// The model of one of the canned capillary set-ups ([`tripsph_projection::cases`]) with
    /// default CSF settings.
    pub fn for_case(case: &CapillaryCase) -> Result<Self, TensionError> {
        let densities: Vec<f64> = case.physics.phases.iter().map(|p| p.density).collect();
        let table = TensionTable::from_pairs(case.physics.phases.len(), &case.tensions)?;
        Self::new(table, CsfParams::default(), &densities, case.numerics.dx)
    }

    /// A prepared force model (e.g. [`Csf::general`], the literal Σ_a path, for comparisons).
    pub fn from_csf(csf: Csf, densities: &[f64], dx: f64) -> Self {
        let capillary = csf.table().capillary_time_scale(densities, dx);
        Self { csf, capillary, fields: InterfaceFields::default(), workspace: CsfWorkspace::default() }
    }

    /// The model with contact angles at the walls ([`Csf::with_wetting`]).
    pub fn with_wetting(mut self, wetting: Wetting) -> Result<Self, TensionError> {
        self.csf = self.csf.with_wetting(wetting)?;
        Ok(self)
    }

    /// The force model.
    pub fn csf(&self) -> &Csf {
        &self.csf
    }

    /// Colours, curvatures and force of the last step (at its r*), for output.
    pub fn fields(&self) -> &InterfaceFields {
        &self.fields
    }

    /// Colours, curvatures and force of `sim`'s current state, evaluated on copies of the model's
    /// storage so the run itself is untouched: for the outputs before the first step, which has
    /// not evaluated the force yet (every snapshot of a series then has the same arrays).
    pub fn fields_now(&self, sim: &Simulation) -> Result<InterfaceFields, SearchError> {
        let mut fields = InterfaceFields::default();
        let mut workspace = CsfWorkspace::default();
        sim.with_force_context(|ctx| compute(&self.csf, ctx, &mut fields, &mut workspace))?;
        Ok(fields)
    }
}

impl InterfaceForce for SurfaceTension {
    fn force(&mut self, ctx: &ForceContext<'_>, out: &mut [Vec2]) {
        compute(&self.csf, ctx, &mut self.fields, &mut self.workspace);
        out.copy_from_slice(&self.fields.force);
    }

    fn capillary_time_scale(&self) -> f64 {
        self.capillary
    }
}

/// The model's fields in `ctx`, the force weighed pair by pair where the densities differ.
fn compute(csf: &Csf, ctx: &ForceContext<'_>, fields: &mut InterfaceFields, workspace: &mut CsfWorkspace) {
    let weights = ctx
        .inv_pair_density
        .map(|inv_pair_density| DensityWeights { density: ctx.density, inv_pair_density });
    let walls = Some(&ctx.state.wall_normal[..]);
    csf.compute_weighted(
        ctx.disc,
        ctx.corr,
        &ctx.state.phase,
        ctx.kernel.h(),
        weights,
        walls,
        fields,
        workspace,
    );
}
