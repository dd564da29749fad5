//! A particle state as a [`Snapshot`]: the bridge between the solver's state and the
//! format-neutral pictures the writers of `tripsph-formats` take.

use tripsph_formats::snapshot::{KIND_FLUID, KIND_WALL, WALL_PHASE};
use tripsph_formats::{Error, Field, Result, Snapshot};
use tripsph_projection::ParticleState;

/// Builds a [`Snapshot`] of a particle state (`Snapshot::from_state(&state)` with this trait in
/// scope).
pub trait SnapshotOfState {
    /// The particles of `state`, with fields `velocity`, `pressure`, `phase` (walls −1) and
    /// `kind` (0 fluid, 1 wall).
    fn from_state(state: &ParticleState) -> Result<Snapshot> {
        let n = state.position.len();
        if state.n_fluid > n {
            return Err(Error::InconsistentState {
                what: format!("n_fluid = {} exceeds the {n} particles", state.n_fluid),
            });
        }
        if state.phase.len() != state.n_fluid {
            return Err(Error::InconsistentState {
                what: format!("{} phases for {} fluid particles", state.phase.len(), state.n_fluid),
            });
        }
        let n_wall = n - state.n_fluid;
        let phase = state
            .phase
            .iter()
            .map(|&p| i32::from(p))
            .chain(std::iter::repeat_n(WALL_PHASE, n_wall))
            .collect();
        let kind = std::iter::repeat_n(KIND_FLUID, state.n_fluid)
            .chain(std::iter::repeat_n(KIND_WALL, n_wall))
            .collect();
        Snapshot::new(
            state.time,
            state.step,
            state.position.iter().map(|r| [r.x, r.y]).collect(),
            vec![
                Field::vector("velocity", state.velocity.iter().map(|v| [v.x, v.y]).collect()),
                Field::scalar("pressure", state.pressure.clone()),
                Field::integer("phase", phase),
                Field::integer("kind", kind),
            ],
        )
    }
}

impl SnapshotOfState for Snapshot {}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_inconsistent_state_is_an_error_not_a_panic() {
        let state = ParticleState { n_fluid: 2, ..ParticleState::default() };
        assert!(matches!(Snapshot::from_state(&state), Err(Error::InconsistentState { .. })));
    }
}
