//! The accuracy studies that `cargo xtask validate` runs, one binary each: `operators`
//! (convergence of the SPH operators on regular and perturbed lattices), `projection`
//! (Taylor–Green, Poiseuille, fluids at rest, the speed–accuracy trade-offs) and `capillary`
//! (static drop, diamond, lens, oscillating drop, the stability map). Each prints its measured
//! values against the expected ones and exits non-zero when a goal is missed. They live here,
//! not in the library crates, so no library carries a harness.
//!
//! The library part holds what the studies and the operator tests share: particle lattices with
//! their SPH data ([`lattice`]), and the scenes of `cases/` built with overrides ([`scenes`]).
//!
//! ```
//! use tripsph_validation::lattice::{Setup, orders};
//! let s = Setup::lattice(20, 0.1, true, 7); // 20 × 20, perturbed by 0.1 Δx, periodic
//! assert_eq!(s.positions.len(), 400);
//! assert!((orders(&[4e-2, 1e-2])[0] - 2.0).abs() < 1e-12); // error ∝ Δx² over one halving
//! ```

#![forbid(unsafe_code)]

pub mod lattice;
pub mod scenes;
