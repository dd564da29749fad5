//! The crate's one integration-test binary: behaviour of the public API against the brute-force
//! reference, error reporting, orderings, determinism across thread counts and buffer reuse.
//!
//! Point generators shared by the test modules live here; each module covers one concern.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use tripsph_neighbor_search::{Domain, NeighborList};

mod agreement;
mod determinism;
mod errors;
mod ordering;
mod properties;

/// The four periodicity patterns every geometry is checked with.
const PERIODICITIES: [[bool; 2]; 4] = [[false, false], [true, false], [false, true], [true, true]];

/// `n` points uniform in `[lo, hi)²`.
fn uniform(n: usize, lo: f64, hi: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..n).map(|_| [rng.random_range(lo..hi), rng.random_range(lo..hi)]).collect()
}

/// `n` points in `blobs` Gaussian clusters of width `sigma`, centred uniformly in `[0, 1)²`.
///
/// Dense clusters put many points in few cells, the regime where a grid sized for the mean
/// density does most work.
fn clustered(n: usize, blobs: usize, sigma: f64, seed: u64) -> Vec<[f64; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let centres: Vec<[f64; 2]> = (0..blobs).map(|_| [rng.random(), rng.random()]).collect();
    (0..n)
        .map(|k| {
            let c = centres[k % blobs];
            // Box–Muller: two uniforms to two independent standard normals.
            let u1: f64 = 1.0 - rng.random::<f64>();
            let u2: f64 = rng.random();
            let radius = (-2.0 * u1.ln()).sqrt() * sigma;
            let angle = std::f64::consts::TAU * u2;
            [c[0] + radius * angle.cos(), c[1] + radius * angle.sin()]
        })
        .collect()
}

/// An `nx × ny` square lattice of spacing `dx` starting at `origin`, row by row.
fn lattice(nx: usize, ny: usize, dx: f64, origin: [f64; 2]) -> Vec<[f64; 2]> {
    (0..ny)
        .flat_map(|j| (0..nx).map(move |i| [origin[0] + i as f64 * dx, origin[1] + j as f64 * dx]))
        .collect()
}

/// Checks the structural invariants of a list: sorted rows without self, and symmetry.
fn assert_well_formed(list: &NeighborList) {
    assert_eq!(list.offsets().len(), list.len() + 1);
    assert_eq!(list.offsets()[list.len()], list.num_pairs());
    for i in 0..list.len() {
        let row = list.neighbors(i);
        assert!(row.windows(2).all(|w| w[0] < w[1]), "row {i} not strictly ascending");
        assert!(!row.contains(&(i as u32)), "row {i} contains itself");
        for &j in row {
            assert!(list.neighbors(j as usize).binary_search(&(i as u32)).is_ok(), "{i} -> {j} not mutual");
        }
    }
}

/// Describes the first differing row of two lists, for readable failures.
fn first_difference(got: &NeighborList, want: &NeighborList) -> String {
    if got.len() != want.len() {
        return format!("{} rows vs {}", got.len(), want.len());
    }
    for i in 0..got.len() {
        if got.neighbors(i) != want.neighbors(i) {
            return format!("row {i}: got {:?}, want {:?}", got.neighbors(i), want.neighbors(i));
        }
    }
    "no row differs".to_string()
}

/// Builds with the grid and compares against brute force, row by row.
fn assert_matches_brute_force(points: &[[f64; 2]], radius: f64, domain: &Domain) {
    let got = tripsph_neighbor_search::neighbor_list(points, radius, domain).unwrap();
    let want = tripsph_neighbor_search::brute_force(points, radius, domain);
    assert!(got == want, "domain {domain:?}, radius {radius}: {}", first_difference(&got, &want));
    assert_well_formed(&got);
}
