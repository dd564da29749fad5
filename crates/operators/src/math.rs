//! The scalar and small-vector types every operator uses, fixed in one place (as dimforge's crates
//! do) so that a change of precision or of the linear-algebra crate touches one file.

/// Floating-point type of every field: tripsph computes in double precision throughout.
pub type Real = f64;
/// A 2-D vector (positions, velocities, gradients).
pub type Vec2 = nalgebra::Vector2<Real>;
/// A 2×2 matrix (gradient tensors, correction tensors).
pub type Mat2 = nalgebra::Matrix2<Real>;
