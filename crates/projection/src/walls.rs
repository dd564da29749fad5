//! Solid walls as layers of boundary particles, and the boundary conditions they carry.
//!
//! Walls continue the fluid lattice outward by as many layers as the kernel support needs, so a
//! fluid particle next to a wall sees a full support. Their values are set every step from the
//! fluid, following Adami, Hu & Adams (2012): for the viscous term, the wall velocity from the
//! Shepard average ṽ_w of the fluid velocity (no-slip: 2v_wall − ṽ_w, free-slip: ṽ_w with its
//! normal part reversed), s_wf = W_wf / Σ_f W_wf; for continuity and the corrector, the wall's
//! own velocity (at rest). The pressure conditions are applied pairwise in `pressure`.

use crate::state::ParticleState;
use serde::{Deserialize, Serialize};
use tripsph_neighbor_search::NeighborList;
use tripsph_operators::{PairTable, Vec2};

/// How the wall acts on the tangential velocity.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SlipCondition {
    /// Zero velocity at the wall.
    NoSlip,
    /// Zero normal velocity, zero shear.
    FreeSlip,
}

/// The pressure condition at walls.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PressureCondition {
    /// p = 0 on the wall particles (the paper's choice).
    Dirichlet,
    /// ∂p/∂n = ρ g·n through the Adami extrapolation; a closed box then has a pressure defined
    /// up to a constant, fixed by pinning one particle (see [`crate::PressureSystem`]).
    Neumann,
}

/// The velocity condition of each side of the box (a scene may make the side walls free-slip and
/// the floor and lid no-slip, as the rising-bubble benchmark does).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct WallSlip {
    /// x = x_min
    pub left: SlipCondition,
    /// x = x_max
    pub right: SlipCondition,
    /// y = y_min
    pub bottom: SlipCondition,
    /// y = y_max
    pub top: SlipCondition,
}

impl WallSlip {
    /// The same condition on every side.
    pub const fn uniform(slip: SlipCondition) -> Self {
        Self { left: slip, right: slip, bottom: slip, top: slip }
    }

    /// The condition of a wall particle at `p` outside the box [`min`, `max`]: that of the side
    /// it lies beyond; a corner particle, beyond two sides, is no-slip if either side is.
    pub fn at(&self, p: Vec2, min: [f64; 2], max: [f64; 2]) -> SlipCondition {
        let beyond = [
            (p.x < min[0], self.left),
            (p.x > max[0], self.right),
            (p.y < min[1], self.bottom),
            (p.y > max[1], self.top),
        ];
        let mut sides = beyond.iter().filter(|(out, _)| *out).map(|&(_, c)| c);
        let first = sides.next().unwrap_or(SlipCondition::NoSlip);
        if sides.chain([first]).any(|c| c == SlipCondition::NoSlip) {
            SlipCondition::NoSlip
        } else {
            SlipCondition::FreeSlip
        }
    }
}

impl From<SlipCondition> for WallSlip {
    fn from(slip: SlipCondition) -> Self {
        Self::uniform(slip)
    }
}

/// Which sides of the box carry walls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct WallSides {
    /// x = x_min
    pub left: bool,
    /// x = x_max
    pub right: bool,
    /// y = y_min
    pub bottom: bool,
    /// y = y_max
    pub top: bool,
}

impl WallSides {
    /// All four sides.
    pub const ALL: Self = Self { left: true, right: true, bottom: true, top: true };
    /// Bottom and top only (a channel periodic in x).
    pub const BOTTOM_TOP: Self = Self { left: false, right: false, bottom: true, top: true };
    /// No walls.
    pub const NONE: Self = Self { left: false, right: false, bottom: false, top: false };

    /// True when at least one side has a wall.
    pub fn any(&self) -> bool {
        self.left || self.right || self.bottom || self.top
    }
}

/// Wall particles, ready to be appended after the fluid.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct WallParticles {
    /// Positions.
    pub position: Vec<Vec2>,
    /// Inward unit normal (corners: the diagonal).
    pub normal: Vec<Vec2>,
    /// Lattice spacing they were laid at (along a row, for a staggered lattice).
    pub dx: f64,
    /// Area per particle of that lattice: each wall particle's reference volume.
    pub cell_area: f64,
}

/// Number of wall layers needed for a kernel support radius at spacing `dx`.
pub fn layers_for_support(support_radius: f64, dx: f64) -> usize {
    // A fluid particle half a spacing from the wall needs walls out to one support beyond it.
    ((support_radius - 0.5 * dx) / dx).ceil().max(1.0) as usize
}

/// Lays wall particles outside the box `[min, max]` on the given sides, continuing the
/// cell-centred fluid lattice of spacing `dx` (fluid at min + (i + ½)Δx), `layers` deep. Corners
/// are filled where two walled sides meet. Returns `None` when the box is not a whole number of
/// spacings across (the wall lattice would not line up with the fluid's).
pub fn box_walls(
    min: [f64; 2],
    max: [f64; 2],
    dx: f64,
    layers: usize,
    sides: WallSides,
) -> Option<WallParticles> {
    let nx = spacings_across(max[0] - min[0], dx)?;
    let ny = spacings_across(max[1] - min[1], dx)?;
    let l = layers as i64;
    let mut walls = WallParticles { dx, cell_area: dx * dx, ..Default::default() };
    for j in -l..ny + l {
        for i in -l..nx + l {
            if let Some(n) = wall_normal(i, j, nx, ny, sides) {
                walls
                    .position
                    .push(Vec2::new(min[0] + (i as f64 + 0.5) * dx, min[1] + (j as f64 + 0.5) * dx));
                walls.normal.push(n);
            }
        }
    }
    Some(walls)
}

/// How many spacings `d` make up `len`, if a whole number of at least one (to 1e-6 of a spacing).
fn spacings_across(len: f64, d: f64) -> Option<i64> {
    let n = (len / d).round();
    ((len / d - n).abs() < 1e-6 && n >= 1.0).then_some(n as i64)
}

/// The inward unit normal of lattice site (i, j) of a box `nx` × `ny` sites wide if the site lies
/// outside the box on a walled side (corners: the diagonal), else `None`.
fn wall_normal(i: i64, j: i64, nx: i64, ny: i64, sides: WallSides) -> Option<Vec2> {
    let (left, right, bottom, top) = (i < 0, i >= nx, j < 0, j >= ny);
    let unwalled =
        (left && !sides.left) || (right && !sides.right) || (bottom && !sides.bottom) || (top && !sides.top);
    if unwalled || !(left || right || bottom || top) {
        return None;
    }
    let n = Vec2::new(
        f64::from(u8::from(left)) - f64::from(u8::from(right)),
        f64::from(u8::from(bottom)) - f64::from(u8::from(top)),
    );
    Some(n.normalize())
}

/// Lays wall particles outside the box `[min, max]` on the given sides, continuing the staggered
/// fluid lattice of the scenes' hexagonal lattice: rows `dy` apart at min + (j + ½)dy, particles
/// `dx` apart at min + (i + ¼)dx on even rows and (i + ¾)dx on odd ones. Walls that continue the
/// fluid's own lattice give the fluid next to them the same kernel sum as in the bulk; square
/// layers would not, and the density invariance would push a fluid at rest there (max|v|
/// 1.5e-3 in a 50² box by t = 0.5). Deep enough for `support_radius` from the fluid particles
/// nearest the walls. Returns `None` when the box is not a whole number of spacings across or
/// the row count is odd (the stagger would not be periodic).
pub fn staggered_box_walls(
    min: [f64; 2],
    max: [f64; 2],
    dx: f64,
    dy: f64,
    support_radius: f64,
    sides: WallSides,
) -> Option<WallParticles> {
    let nx = spacings_across(max[0] - min[0], dx)?;
    let ny = spacings_across(max[1] - min[1], dy)?;
    if ny % 2 != 0 {
        return None;
    }
    // The fluid particles nearest the walls sit ¼dx and ½dy inside.
    let lx = ((support_radius - 0.25 * dx) / dx).ceil().max(1.0) as i64;
    let ly = ((support_radius - 0.5 * dy) / dy).ceil().max(1.0) as i64;
    let mut walls = WallParticles { dx, cell_area: dx * dy, ..Default::default() };
    for j in -ly..ny + ly {
        let shift = if j.rem_euclid(2) == 0 { 0.25 } else { 0.75 };
        for i in -lx..nx + lx {
            if let Some(n) = wall_normal(i, j, nx, ny, sides) {
                walls
                    .position
                    .push(Vec2::new(min[0] + (i as f64 + shift) * dx, min[1] + (j as f64 + 0.5) * dy));
                walls.normal.push(n);
            }
        }
    }
    Some(walls)
}

/// Shepard weights s_wf of the fluid neighbours of each wall particle, computed once per step.
#[derive(Clone, Debug, Default)]
pub struct WallStencils {
    /// CSR offsets per wall particle into `fluid` and `weight`.
    pub offsets: Vec<usize>,
    /// Fluid neighbour indices.
    pub fluid: Vec<u32>,
    /// s_wf = W_wf / Σ_f W_wf.
    pub weight: Vec<f64>,
    /// r_w − r_f, for the hydrostatic wall pressure written to the output.
    pub r_wf: Vec<Vec2>,
}

impl WallStencils {
    /// Gathers the fluid neighbours of every wall particle from the full neighbour lists.
    pub fn new(state: &ParticleState, lists: &NeighborList, pairs: &PairTable) -> Self {
        let mut s = Self::default();
        s.update(state, lists, pairs);
        s
    }

    /// [`WallStencils::new`] into `self`, reusing its storage.
    pub fn update(&mut self, state: &ParticleState, lists: &NeighborList, pairs: &PairTable) {
        let n_fluid = state.n_fluid;
        let s = self;
        s.offsets.clear();
        s.offsets.push(0);
        s.fluid.clear();
        s.weight.clear();
        s.r_wf.clear();
        for w in n_fluid..state.len() {
            let o = lists.offsets();
            let start = s.fluid.len();
            let mut total = 0.0;
            for (k, &j) in (o[w]..o[w + 1]).zip(lists.neighbors(w)) {
                if (j as usize) < n_fluid {
                    s.fluid.push(j);
                    s.weight.push(pairs.w[k]);
                    s.r_wf.push(pairs.r_ij[k]);
                    total += pairs.w[k];
                }
            }
            if total > 0.0 {
                s.weight[start..].iter_mut().for_each(|x| *x /= total);
            }
            s.offsets.push(s.fluid.len());
        }
    }

    /// Range of wall particle `w` (counted from the first wall particle).
    pub fn row(&self, w: usize) -> std::ops::Range<usize> {
        self.offsets[w]..self.offsets[w + 1]
    }

    /// Sets wall velocities from each wall particle's slip condition (static walls); `slip` has
    /// one entry per wall particle.
    pub fn apply_velocity(&self, state: &mut ParticleState, slip: &[SlipCondition]) {
        let n_fluid = state.n_fluid;
        for (w, &slip) in slip.iter().enumerate().take(state.n_wall()) {
            let mut avg = Vec2::zeros();
            for k in self.row(w) {
                avg += state.velocity[self.fluid[k] as usize] * self.weight[k];
            }
            let n = state.wall_normal[w];
            state.velocity[n_fluid + w] = match slip {
                SlipCondition::NoSlip => -avg,
                SlipCondition::FreeSlip => avg - n * (2.0 * avg.dot(&n)),
            };
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_walls_count_and_normals() {
        let w = box_walls([0.0, 0.0], [1.0, 1.0], 0.1, 3, WallSides::ALL).unwrap();
        // (10 + 6)² − 10² cells around the box
        assert_eq!(w.position.len(), 16 * 16 - 100);
        for (p, n) in w.position.iter().zip(&w.normal) {
            assert!((n.norm() - 1.0).abs() < 1e-15);
            // The normal points back into the box.
            let inside = p + n * 0.5;
            assert!((inside - Vec2::new(0.5, 0.5)).norm() < (p - Vec2::new(0.5, 0.5)).norm());
        }
        let channel = box_walls([0.0, 0.0], [1.0, 0.5], 0.1, 2, WallSides::BOTTOM_TOP).unwrap();
        assert_eq!(channel.position.len(), 2 * 2 * 10);
        assert!(box_walls([0.0, 0.0], [1.05, 1.0], 0.1, 2, WallSides::ALL).is_none());
    }

    #[test]
    fn a_wall_particle_takes_its_sides_condition_and_a_corner_the_stricter() {
        use SlipCondition::{FreeSlip, NoSlip};
        let slip = WallSlip { left: FreeSlip, right: FreeSlip, bottom: NoSlip, top: FreeSlip };
        let (min, max) = ([0.0, 0.0], [1.0, 2.0]);
        assert_eq!(slip.at(Vec2::new(-0.05, 1.0), min, max), FreeSlip);
        assert_eq!(slip.at(Vec2::new(1.05, 1.0), min, max), FreeSlip);
        assert_eq!(slip.at(Vec2::new(0.5, -0.05), min, max), NoSlip);
        assert_eq!(slip.at(Vec2::new(0.5, 2.05), min, max), FreeSlip);
        assert_eq!(slip.at(Vec2::new(-0.05, -0.05), min, max), NoSlip);
        assert_eq!(slip.at(Vec2::new(1.05, 2.05), min, max), FreeSlip);
        assert_eq!(WallSlip::from(NoSlip).at(Vec2::new(1.05, 2.05), min, max), NoSlip);
    }

    #[test]
    fn layers_cover_the_support() {
        assert_eq!(layers_for_support(3.0 * 0.013, 0.01), 4);
        assert_eq!(layers_for_support(0.02, 0.01), 2);
    }
}
