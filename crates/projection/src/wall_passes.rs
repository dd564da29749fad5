//! The implicit viscous solve with walls whose velocity follows the fluid's.
//!
//! A wall particle's velocity is a linear function of its fluid neighbours' (the mirrored
//! average of the slip condition), so the backward-Euler system couples the fluid rows through
//! the walls. Coupling them into the matrix would add two-hop fill and break its symmetry;
//! instead the solve is repeated with the walls fixed, each pass warm-started, until the walls a
//! pass saw are those its solution gives (to [`WALL_TOLERANCE`]). At no-slip walls the mirror's
//! own-particle share is implicit (`viscosity::implicit_matrix`'s `mirror_walls`), so only the
//! small remainder lags; free-slip walls lag whole, and Anderson acceleration of depth 1 (Walker &
//! Ni 2011) over the wall velocities speeds their passes up. A fixed count of three passes left
//! the walls unconverged at large viscous diffusion numbers, and at eight times the capillary
//! step the flow in the box corners went unstable (docs/decisions.md).

use crate::assembly::CsrStorage;
use crate::state::ParticleState;
use crate::viscosity;
use crate::walls::{SlipCondition, WallStencils};
use tripsph_operators::{Discretisation, Vec2};
use tripsph_sparse::{LinearSolver, SolveError, SolveInfo};

/// Passes before the walls' change may end the iteration (then one final pass at the full
/// tolerance): the first measured change compares with the walls of the initial guess.
const MIN_INNER_PASSES: usize = 2;

/// The passes end once a pass changes no wall velocity by more than this fraction of the fastest
/// fluid particle.
const WALL_TOLERANCE: f64 = 1e-3;

/// Tolerance of the first inner pass; later inner passes are solved to
/// [`INNER_TOLERANCE_PER_CHANGE`] of the walls' last change, since the next pass supersedes them.
const FIRST_INNER_TOLERANCE: f64 = 1e-2;

/// An inner pass's relative tolerance per unit of the walls' last relative change.
const INNER_TOLERANCE_PER_CHANGE: f64 = 0.1;

/// At most this many passes a step; the last one is solved at the full tolerance regardless.
const MAX_PASSES: usize = 40;

/// One step's backward-Euler viscous system K v = m/Δt vⁿ + m a + Σ_walls c_iw v_w.
pub(crate) struct ImplicitViscosity<'a> {
    /// Lists, pairs and volumes at r*.
    pub disc: &'a Discretisation<'a>,
    /// c_ij of every CSR entry of the fluid rows.
    pub coefficients: &'a [f64],
    /// Fluid particle masses.
    pub mass: &'a [f64],
    /// The step.
    pub dt: f64,
    /// The acceleration the solve acts on (forces and the old pressure gradient).
    pub acceleration: &'a [Vec2],
    /// vⁿ of the fluid particles.
    pub v_n: &'a [Vec2],
    /// The walls' fluid stencils.
    pub walls: &'a WallStencils,
    /// The slip condition of every wall particle.
    pub slip: &'a [SlipCondition],
}

impl ImplicitViscosity<'_> {
    /// Solves for both velocity components; `xy` holds the initial guess on entry and v* on
    /// exit, and the state's wall velocities are those of the last pass. Returns the iterations
    /// summed over the passes, with the last pass's residual. Without `rebuild` the solver keeps
    /// the preconditioner of an earlier step where that is valid.
    pub(crate) fn solve(
        &self,
        solver: &mut LinearSolver,
        state: &mut ParticleState,
        xy: [&mut Vec<f64>; 2],
        rebuild: bool,
        ws: &mut ViscousWorkspace,
    ) -> Result<[SolveInfo; 2], SolveError> {
        let [x, y] = xy;
        let nf = state.n_fluid;
        let n_wall = state.n_wall();
        let final_tolerance = solver.params().rel_tol;
        let mut inner_tolerance = final_tolerance.max(FIRST_INNER_TOLERANCE);
        let ViscousWorkspace { matrix: storage, unit_rows, rhs, b: [bx, by], used, anderson } = ws;
        anderson.reset();
        let mut infos: Option<[SolveInfo; 2]> = None;
        // The matrix is the same for both components and every pass (the walls enter the
        // right-hand side only): one assembly, one preconditioner. At no-slip walls it carries
        // the mirror's own share, and the right-hand side then lags only the remainder.
        let mirrored_walls = self.slip.contains(&SlipCondition::NoSlip);
        let matrix = viscosity::implicit_matrix(
            self.disc,
            self.coefficients,
            self.mass,
            self.dt,
            mirrored_walls.then_some(self.slip),
            storage,
            unit_rows,
        );
        rhs.update(self.disc, self.mass, self.dt, self.v_n, self.acceleration);
        rhs.wall_free([&mut *bx, &mut *by]);
        let mut last = n_wall == 0;
        let mut pass = 0;
        let result = loop {
            for i in 0..nf {
                state.velocity[i] = Vec2::new(x[i], y[i]);
            }
            self.walls.apply_velocity(state, self.slip);
            if pass > 0 && !last {
                let scale = state.velocity[..nf].iter().map(|v| v.norm()).fold(0.0, f64::max);
                let change = state.velocity[nf..]
                    .iter()
                    .zip(used.iter())
                    .map(|(a, b)| (a - b).norm())
                    .fold(0.0, f64::max);
                last =
                    (pass >= MIN_INNER_PASSES && change <= WALL_TOLERANCE * scale) || pass + 1 >= MAX_PASSES;
                let relative = change / scale.max(f64::MIN_POSITIVE);
                inner_tolerance = final_tolerance.max((INNER_TOLERANCE_PER_CHANGE * relative).min(1e-2));
                anderson.extrapolate(&mut state.velocity[nf..], used);
            }
            used.clear();
            used.extend_from_slice(&state.velocity[nf..]);
            let mirrored = mirrored_walls.then_some(([&x[..], &y[..]], self.slip));
            rhs.update_wall_rows(
                self.disc,
                self.coefficients,
                &state.velocity,
                mirrored,
                [&mut *bx, &mut *by],
            );
            solver.params_mut().rel_tol = if last { final_tolerance } else { inner_tolerance };
            // Both components in one lockstep solve, which reads the matrix once an iteration
            // for the two (bit-identical to solving them in turn).
            let solved = if pass == 0 && rebuild {
                solver.solve_pair(&matrix, [bx, by], [&mut x[..], &mut y[..]])
            } else if pass == 0 {
                solver.solve_pair_keeping(&matrix, [bx, by], [&mut x[..], &mut y[..]])
            } else {
                solver.resolve_pair(&matrix, [bx, by], [&mut x[..], &mut y[..]])
            };
            let [ix, iy] = match solved {
                Ok(i) => i,
                Err(e) => break Err(e),
            };
            infos = Some(match infos {
                None => [ix, iy],
                Some([px, py]) => [
                    SolveInfo { iterations: px.iterations + ix.iterations, ..ix },
                    SolveInfo { iterations: py.iterations + iy.iterations, ..iy },
                ],
            });
            if last {
                break Ok(infos.expect("one pass solved"));
            }
            pass += 1;
        };
        solver.params_mut().rel_tol = final_tolerance;
        storage.recycle(matrix);
        result
    }
}

/// The buffers of the implicit viscous solve, kept between steps for their storage.
#[derive(Debug, Default)]
pub(crate) struct ViscousWorkspace {
    /// The matrix's storage.
    matrix: CsrStorage,
    /// The assembler's (empty) per-row right-hand sides.
    unit_rows: Vec<()>,
    /// The wall-free right-hand side and the rows next to walls.
    rhs: viscosity::ImplicitRhs,
    /// The x and y right-hand sides of a pass.
    b: [Vec<f64>; 2],
    /// The wall velocities a pass saw.
    used: Vec<Vec2>,
    /// The wall passes' acceleration.
    anderson: Anderson,
}

/// Anderson acceleration of depth 1 for w = g(w): w_{k+1} = g_k − γ(g_k − g_{k−1}) with
/// γ = f_k·(f_k − f_{k−1}) / |f_k − f_{k−1}|², f = g(w) − w. Sums run in index order, so the
/// result does not depend on the thread count.
#[derive(Debug, Default)]
struct Anderson {
    /// Whether `g_prev` and `f_prev` hold the previous iterate.
    has_previous: bool,
    /// g(w_{k−1}) and f_{k−1}.
    g_prev: Vec<Vec2>,
    f_prev: Vec<Vec2>,
    /// g(w_k) and f_k while the step is formed.
    g_now: Vec<Vec2>,
    f_now: Vec<Vec2>,
}

impl Anderson {
    /// Forgets the previous iterate (a new fixed-point problem starts).
    fn reset(&mut self) {
        self.has_previous = false;
    }

    /// Replaces g = g(w_k) in `g` by w_{k+1}, given the w_k that produced it.
    fn extrapolate(&mut self, g: &mut [Vec2], w: &[Vec2]) {
        self.f_now.clear();
        self.f_now.extend(g.iter().zip(w).map(|(g, w)| g - w));
        self.g_now.clear();
        self.g_now.extend_from_slice(g);
        if self.has_previous {
            let (f, g_prev, f_prev) = (&self.f_now, &self.g_prev, &self.f_prev);
            let (mut num, mut den) = (0.0, 0.0);
            for (fk, fp) in f.iter().zip(f_prev) {
                let df = fk - fp;
                num += fk.dot(&df);
                den += df.dot(&df);
            }
            if den > 0.0 && (num / den).is_finite() {
                let gamma = num / den;
                for (gk, gp) in g.iter_mut().zip(g_prev) {
                    *gk -= (*gk - gp) * gamma;
                }
            }
        }
        std::mem::swap(&mut self.g_prev, &mut self.g_now);
        std::mem::swap(&mut self.f_prev, &mut self.f_now);
        self.has_previous = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anderson_solves_a_linear_fixed_point_in_two_steps() {
        // g(w) = 0.9 w + 1 (fixed point 10) in each component: a plain iteration needs about
        // 130 steps to 1e-6, Anderson depth 1 is exact for a scalar linear map after two.
        let g = |w: &[Vec2]| -> Vec<Vec2> { w.iter().map(|w| w * 0.9 + Vec2::new(1.0, 1.0)).collect() };
        let mut anderson = Anderson::default();
        let mut w = vec![Vec2::zeros(); 3];
        for _ in 0..3 {
            let mut next = g(&w);
            anderson.extrapolate(&mut next, &w);
            w = next;
        }
        for wi in &w {
            assert!((wi - Vec2::new(10.0, 10.0)).norm() < 1e-9, "{wi:?}");
        }
    }
}
