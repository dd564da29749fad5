//! Particle arrangements shared by the operator study and the operator crate's tests and
//! benchmark: square lattices, optionally perturbed, with everything an operator needs built
//! from them.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tripsph_neighbor_search::{Domain, NeighborList, NeighborSearch};
use tripsph_operators::{PairTable, Vec2, number_density, volumes};
use tripsph_sph_kernels::{Kernel, KernelKind};

/// h/Δx used throughout the operator tests: quintic support 3h = 3.9Δx, about 47 neighbours.
pub const H_OVER_DX: f64 = 1.3;

/// A lattice of n × n particles on the unit square with its SPH data.
pub struct Setup {
    /// Lattice spacing Δx = 1/n.
    pub dx: f64,
    /// Particle positions, row by row.
    pub positions: Vec<Vec2>,
    /// The unit square, periodic or not.
    pub domain: Domain,
    /// Quintic spline at h = [`H_OVER_DX`]·Δx unless rebuilt with another.
    pub kernel: Kernel,
    /// Neighbour lists within the kernel's support.
    pub lists: NeighborList,
    /// Kernel values per pair.
    pub pairs: PairTable,
    /// Particle volumes 1/ψ.
    pub volumes: Vec<f64>,
}

impl Setup {
    /// Cell-centred lattice, each particle moved by a uniform random offset of up to
    /// `perturbation`·Δx per axis (seeded, so the tables are reproducible).
    pub fn lattice(n: usize, perturbation: f64, periodic: bool, seed: u64) -> Self {
        let dx = 1.0 / n as f64;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([periodic, periodic]);
        let positions: Vec<Vec2> = (0..n * n)
            .map(|k| {
                let (i, j) = (k % n, k / n);
                let mut p = Vec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
                if perturbation > 0.0 {
                    p.x += perturbation * dx * rng.random_range(-1.0..1.0);
                    p.y += perturbation * dx * rng.random_range(-1.0..1.0);
                }
                let w = domain.wrap(p.into());
                Vec2::new(w[0], w[1])
            })
            .collect();
        let kernel = Kernel::new(KernelKind::QuinticSpline, H_OVER_DX * dx).unwrap();
        let mut search = NeighborSearch::new(domain, kernel.support_radius()).unwrap();
        let lists = search.build(&positions).unwrap();
        let pairs = PairTable::new(&positions, &domain, &lists, &kernel);
        let volumes = volumes(&number_density(&lists, &pairs));
        Self { dx, positions, domain, kernel, lists, pairs, volumes }
    }

    /// Replaces the kernel (and so the search radius) and rebuilds lists, pairs and volumes.
    pub fn rebuild_with_kernel(&mut self, kernel: Kernel) {
        let mut search = NeighborSearch::new(self.domain, kernel.support_radius()).unwrap();
        self.lists = search.build(&self.positions).unwrap();
        self.pairs = PairTable::new(&self.positions, &self.domain, &self.lists, &kernel);
        self.volumes = volumes(&number_density(&self.lists, &self.pairs));
        self.kernel = kernel;
    }

    /// Indices of particles at least `supports` kernel supports away from the box edges.
    pub fn interior(&self, supports: f64) -> Vec<usize> {
        let s = supports * self.kernel.support_radius();
        (0..self.positions.len())
            .filter(|&i| {
                let p = self.positions[i];
                p.x > s && p.x < 1.0 - s && p.y > s && p.y < 1.0 - s
            })
            .collect()
    }
}

/// Observed order of convergence between successive resolutions that halve Δx.
pub fn orders(errors: &[f64]) -> Vec<f64> {
    errors.windows(2).map(|e| (e[0] / e[1]).log2()).collect()
}

/// Three significant digits, for snapshot tables that should change only when accuracy does.
/// Values at round-off level are shown as a bound: their digits depend on the order of
/// floating-point operations, not on the accuracy of the method.
pub fn sig3(x: f64) -> String {
    if x < 1e-11 { "<1e-11".to_string() } else { format!("{x:.2e}") }
}
