//! The incompressible SPH projection step (Cummins & Rudman 1999, as used by Shadloo et al. 2011
//! and Zainali et al.).
//!
//! This crate will own the time integration of any number of fluid phases with their own density
//! and viscosity: predictor, the variable-density pressure Poisson equation assembled from the
//! neighbour lists and solved by preconditioned Krylov or direct sparse methods, the corrector,
//! wall particles with slip and pressure conditions, explicit and implicit viscosity, particle
//! shifting, and the adaptive time step with its named stability limits. Surface tension enters
//! as an external force field supplied by `tripsph-multiphase-tension`.
//!
//! It depends on `tripsph-operators` and `tripsph-multiphase-tension` only. It must never read or
//! write files, parse scenes or print: those belong to `tripsph-io` and the command line.

#![forbid(unsafe_code)]
