//! Number density and interpolation (paper eq. 8).

use crate::math::{Real, Vec2};
use crate::pairs::{Discretisation, PairTable};
use rayon::prelude::*;
use std::ops::{Add, Mul, Sub};
use tripsph_neighbor_search::NeighborList;

/// Values an SPH sum can carry: scalars and 2-D vectors.
pub trait FieldValue:
    Copy + Send + Sync + Add<Output = Self> + Sub<Output = Self> + Mul<Real, Output = Self>
{
    /// The additive identity.
    fn zero() -> Self;
}

impl FieldValue for Real {
    fn zero() -> Self {
        0.0
    }
}

impl FieldValue for Vec2 {
    fn zero() -> Self {
        Vec2::zeros()
    }
}

/// Number density ψ_i = Σ_j W_ij, the self term W(0) included, for every particle (fluid and
/// boundary alike, since boundary volumes enter the sums too).
pub fn number_density(neighbors: &NeighborList, pairs: &PairTable) -> Vec<Real> {
    let offsets = neighbors.offsets();
    (0..neighbors.len())
        .into_par_iter()
        .map(|i| pairs.w_self + pairs.w[offsets[i]..offsets[i + 1]].iter().sum::<Real>())
        .collect()
}

/// Particle volumes 1/ψ_i straight from the pairs (the number density is not kept), into
/// `out`, reusing its storage: `volumes(&number_density(..))` without the two vectors.
pub fn volumes_into(neighbors: &NeighborList, pairs: &PairTable, out: &mut Vec<Real>) {
    let offsets = neighbors.offsets();
    out.clear();
    out.par_extend(
        (0..neighbors.len())
            .into_par_iter()
            .map(|i| 1.0 / (pairs.w_self + pairs.w[offsets[i]..offsets[i + 1]].iter().sum::<Real>())),
    );
}

/// Particle volumes 1/ψ_i from number densities.
pub fn volumes(number_density: &[Real]) -> Vec<Real> {
    number_density.par_iter().map(|psi| 1.0 / psi).collect()
}

/// SPH interpolation f_i = Σ_j f_j W_ij / ψ_j, self term included (paper eq. 8).
pub fn interpolate<T: FieldValue>(disc: &Discretisation<'_>, field: &[T]) -> Vec<T> {
    assert_eq!(field.len(), disc.volumes.len());
    disc.map_rows(|i| {
        let mut acc = field[i] * (disc.volumes[i] * disc.pairs.w_self);
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let j = j as usize;
            acc = acc + field[j] * (disc.volumes[j] * disc.pairs.w[k]);
        }
        acc
    })
}

/// Shepard interpolation at a point that is not a particle (a probe): Σ_j f_j W(r_j) V_j /
/// Σ_j W(r_j) V_j over `samples` of (distance r_j from the point, volume V_j, value f_j), or
/// `None` when no sample lies within the kernel's support (the point is in a void or a wall).
pub fn shepard_at<T: FieldValue>(
    kernel: &tripsph_sph_kernels::Kernel,
    samples: impl IntoIterator<Item = (Real, Real, T)>,
) -> Option<T> {
    let support = kernel.support_radius();
    let (mut acc, mut norm) = (T::zero(), 0.0);
    for (r, v, f) in samples {
        if r < support {
            let vw = v * kernel.w(r);
            acc = acc + f * vw;
            norm += vw;
        }
    }
    (norm > 0.0).then(|| acc * (1.0 / norm))
}

/// Shepard-normalised interpolation Σ_j f_j W_ij V_j / Σ_j W_ij V_j: exact for constants even
/// where the kernel support is truncated (free surfaces, walls without ghosts).
pub fn interpolate_shepard<T: FieldValue>(disc: &Discretisation<'_>, field: &[T]) -> Vec<T> {
    let mut out = Vec::new();
    interpolate_shepard_into(disc, field, &mut out);
    out
}

/// [`interpolate_shepard`] into `out`, reusing its storage.
pub fn interpolate_shepard_into<T: FieldValue>(disc: &Discretisation<'_>, field: &[T], out: &mut Vec<T>) {
    assert_eq!(field.len(), disc.volumes.len());
    disc.map_rows_into(out, |i| {
        let w0 = disc.volumes[i] * disc.pairs.w_self;
        let (mut acc, mut norm) = (field[i] * w0, w0);
        for (k, &j) in disc.row(i).zip(disc.neighbors_of(i)) {
            let vw = disc.volumes[j as usize] * disc.pairs.w[k];
            acc = acc + field[j as usize] * vw;
            norm += vw;
        }
        acc * (1.0 / norm)
    });
}

#[cfg(test)]
mod probe_tests {
    use super::*;
    use tripsph_sph_kernels::{Kernel, KernelKind};

    #[test]
    fn shepard_at_a_point_is_exact_for_linear_fields_on_a_symmetric_stencil_and_none_in_a_void() {
        let kernel = Kernel::new(KernelKind::QuinticSpline, 0.13).unwrap();
        let f = |x: f64, y: f64| 2.0 + 3.0 * x - y;
        let mut samples = Vec::new();
        for i in -6..=6 {
            for j in -6..=6 {
                let (x, y) = (f64::from(i) * 0.1, f64::from(j) * 0.1);
                samples.push((x.hypot(y), 0.01, f(x, y)));
            }
        }
        let at = shepard_at(&kernel, samples.iter().copied()).unwrap();
        assert!((at - f(0.0, 0.0)).abs() < 1e-12, "{at}");
        assert_eq!(shepard_at(&kernel, [(1.0, 0.01, 5.0)]), None);
    }
}
