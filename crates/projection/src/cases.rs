//! Canonical validation set-ups with analytic references (../shared/reference/NOTES.md §3):
//! Taylor–Green vortex, body-force-driven Poiseuille flow, and a stably stratified two-layer
//! fluid at rest. Shared by the tests, `cargo xtask validate` and the benchmarks, so all three
//! run the same case.

use crate::config::{Numerics, Physics};
use crate::state::{ParticleState, PhaseProperties};
use crate::walls::{PressureCondition, SlipCondition, WallSides};
use std::f64::consts::PI;
use tripsph_neighbor_search::Domain;
use tripsph_operators::Vec2;

/// Cell-centred square lattice filling `[min, max]` at spacing `dx` (n_x × n_y points, row by row).
pub fn square_lattice(min: [f64; 2], max: [f64; 2], dx: f64) -> Vec<Vec2> {
    let nx = ((max[0] - min[0]) / dx).round() as usize;
    let ny = ((max[1] - min[1]) / dx).round() as usize;
    (0..nx * ny)
        .map(|k| Vec2::new(min[0] + ((k % nx) as f64 + 0.5) * dx, min[1] + ((k / nx) as f64 + 0.5) * dx))
        .collect()
}

/// Taylor–Green vortex on the periodic unit square: u = −U cos 2πx sin 2πy, v = U sin 2πx cos 2πy,
/// kinetic energy decaying as e^{−16π²νt}. `n` particles per side, Reynolds number Re = U L/ν.
pub fn taylor_green(n: usize, reynolds: f64) -> (Physics, Numerics, ParticleState) {
    let dx = 1.0 / n as f64;
    let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, true]);
    let nu = 1.0 / reynolds;
    let physics = Physics {
        domain,
        phases: vec![PhaseProperties { density: 1.0, viscosity: nu }],
        gravity: None,
        walls: WallSides::NONE,
        slip: SlipCondition::NoSlip,
        wall_pressure: PressureCondition::Dirichlet,
    };
    let pos = square_lattice([0.0, 0.0], [1.0, 1.0], dx);
    let vel = pos.iter().map(|p| taylor_green_velocity(*p, 0.0, nu)).collect();
    let phase = vec![0; pos.len()];
    (physics, Numerics::with_spacing(dx), ParticleState::fluid(pos, vel, phase, dx))
}

/// The Taylor–Green velocity (U = 1) at time t for kinematic viscosity ν.
pub fn taylor_green_velocity(p: Vec2, t: f64, nu: f64) -> Vec2 {
    let k = 2.0 * PI;
    let decay = (-2.0 * k * k * nu * t).exp();
    Vec2::new(-(k * p.x).cos() * (k * p.y).sin(), (k * p.x).sin() * (k * p.y).cos()) * decay
}

/// Poiseuille flow between no-slip plates y = 0 and y = 1, periodic in x over `length`, driven by
/// a body force giving u_max = 1 (ρ = μ = 1, so g = 8). `n` particles across the channel.
pub fn poiseuille(n: usize, length: f64) -> (Physics, Numerics, ParticleState) {
    let dx = 1.0 / n as f64;
    let domain = Domain::new([0.0, 0.0], [length, 1.0]).with_periodic([true, false]);
    let physics = Physics {
        domain,
        phases: vec![PhaseProperties { density: 1.0, viscosity: 1.0 }],
        gravity: Some(Vec2::new(8.0, 0.0)),
        walls: WallSides::BOTTOM_TOP,
        slip: SlipCondition::NoSlip,
        wall_pressure: PressureCondition::Neumann,
    };
    let pos = square_lattice([0.0, 0.0], [length, 1.0], dx);
    let vel = vec![Vec2::zeros(); pos.len()];
    let phase = vec![0; pos.len()];
    (physics, Numerics::with_spacing(dx), ParticleState::fluid(pos, vel, phase, dx))
}

/// The Poiseuille transient from rest (Morris, Fox & Zhu 1997), u_max = 1, L = 1, ν = 1:
/// u(y, t) = 4y(1 − y) − Σ_{n odd} 32/(π³n³) sin(nπy) e^{−n²π²t}.
pub fn poiseuille_velocity(y: f64, t: f64) -> f64 {
    let mut u = 4.0 * y * (1.0 - y);
    for m in 0..200 {
        let n = (2 * m + 1) as f64;
        let term = 32.0 / (PI.powi(3) * n.powi(3)) * (n * PI * y).sin() * (-n * n * PI * PI * t).exp();
        u -= term;
        if term.abs() < 1e-17 {
            break;
        }
    }
    u
}

/// Two layers at rest in the closed unit box under gravity (0, −1): density `heavy` below
/// y = 0.5 and 1 above, kinematic viscosity `nu` in both, Neumann walls. `n` particles per side.
pub fn stratified(n: usize, heavy: f64, nu: f64) -> (Physics, Numerics, ParticleState) {
    let dx = 1.0 / n as f64;
    let domain = Domain::new([0.0, 0.0], [1.0, 1.0]);
    let physics = Physics {
        domain,
        phases: vec![
            PhaseProperties { density: heavy, viscosity: heavy * nu },
            PhaseProperties { density: 1.0, viscosity: nu },
        ],
        gravity: Some(Vec2::new(0.0, -1.0)),
        walls: WallSides::ALL,
        slip: SlipCondition::NoSlip,
        wall_pressure: PressureCondition::Neumann,
    };
    let pos = square_lattice([0.0, 0.0], [1.0, 1.0], dx);
    let vel = vec![Vec2::zeros(); pos.len()];
    let phase = pos.iter().map(|p| if p.y < 0.5 { 0 } else { 1 }).collect();
    (physics, Numerics::with_spacing(dx), ParticleState::fluid(pos, vel, phase, dx))
}

/// Hydrostatic pressure of [`stratified`] relative to the top of the box: p(y) = ∫_y^1 ρ g dy.
pub fn stratified_pressure(y: f64, heavy: f64) -> f64 {
    if y >= 0.5 { 1.0 - y } else { 0.5 + heavy * (0.5 - y) }
}
