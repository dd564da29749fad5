//! SPH operators over neighbour lists: number density ψ_i = Σ_j W_ij, interpolation (paper
//! eq. 8), the corrective gradient with its tensor a^{ks} (eqs. 9–10), divergence, Laplacians
//! (eqs. 11–12 and a second-order consistent form) and the variable-coefficient Laplacian
//! ∇·(∇p/ρ) of Cummins & Rudman (1999) for the pressure equation.
//!
//! This crate owns the discrete calculus and nothing else. It takes positions, volumes 1/ψ and
//! neighbour lists (from `tripsph-neighbor-search`) and a kernel (from `tripsph-sph-kernels`),
//! and returns fields or stencils. It knows nothing of phases, time stepping, surface tension or
//! files, and must never depend on the crates above it.
//!
//! Invariants every operator keeps:
//! - gather, never scatter: particle i writes only its own output, so loops run in parallel with
//!   no atomics and results are bit-identical for any number of threads;
//! - particles `0..n_updated` are updated, the rest are boundary particles (walls, ghosts) that
//!   contribute to the sums but get no output ([`Discretisation`]);
//! - the kernel is evaluated once per pair ([`PairTable`]); every operator reuses it.
//!
//! ```
//! use tripsph_neighbor_search::{Domain, NeighborSearch};
//! use tripsph_operators::{Discretisation, GradientCorrection, PairTable, Vec2, corrected_gradient, number_density, volumes, volumes_into};
//! use tripsph_sph_kernels::{Kernel, KernelKind};
//!
//! let dx = 0.05;
//! let pts: Vec<Vec2> = (0..400).map(|n| Vec2::new((n % 20) as f64 * dx, (n / 20) as f64 * dx)).collect();
//! let domain = Domain::new([0.0, 0.0], [1.0, 1.0]);
//! let kernel = Kernel::new(KernelKind::QuinticSpline, 1.3 * dx).unwrap();
//! let mut search = NeighborSearch::new(domain, kernel.support_radius()).unwrap();
//! let lists = search.build(&pts).unwrap();
//! let pairs = PairTable::new(&pts, &domain, &lists, &kernel);
//! let vol = volumes(&number_density(&lists, &pairs));
//! let disc = Discretisation::new(&lists, &pairs, &vol);
//! let corr = GradientCorrection::new(&disc);
//! let f: Vec<f64> = pts.iter().map(|p| 3.0 * p.x - 2.0 * p.y).collect();
//! let g = corrected_gradient(&disc, &corr, &f);
//! assert!((g[0] - Vec2::new(3.0, -2.0)).norm() < 1e-10); // exact for linear fields, even at a corner
//! ```

#![forbid(unsafe_code)]

mod density;
mod gradient;
mod laplacian;
pub mod math;
mod pairs;

pub use density::{
    FieldValue, interpolate, interpolate_shepard, interpolate_shepard_into, number_density, shepard_at,
    volumes, volumes_into,
};
pub use gradient::{
    GradientCorrection, SINGULAR_DETERMINANT, corrected_divergence, corrected_gradient,
    corrected_vector_gradient, corrected_vector_gradient_into, correction_tensor, divergence, gradient,
};
pub use laplacian::{
    ALL_LAPLACIAN_FORMS, LaplacianForm, PressureLaplacianForm, Stencil, laplacian_stencil,
    pressure_laplacian_stencil,
};
pub use math::{Mat2, Real, Vec2};
pub use pairs::{Discretisation, PairTable, RowsIter, RowsMut, reserve_headroom, split_rows_mut};
