//! The crate's criterion benchmark: building full neighbour lists ("build+query") with the
//! reusable cell-grid builder, with a kiddo k-d tree, and (small N only) by brute force.
//!
//! The workload is the one a 2-D SPH step sees: a square lattice of spacing `dx` perturbed by up
//! to ±0.1·dx, with the radius chosen so each particle has about 30 neighbours
//! (π r² / dx² ≈ 31, r = 3.15 dx). Both fast methods produce the same information, sorted CSR
//! rows without self, which is checked once per size before timing.
//!
//! `largest_void` times the hole measure a run writes with every diagnostics row, on the same
//! perturbed lattice (40² and 100² points), on one thread and on two.

use std::hint::black_box;
use std::time::Duration;

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use kiddo::{ImmutableKdTree, SquaredEuclidean};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use tripsph_neighbor_search::{Domain, NeighborList, NeighborSearch, brute_force, largest_void_at};

/// Lattice spacing.
const DX: f64 = 1.0;
/// Search radius, giving about 31 neighbours per particle.
const RADIUS: f64 = 3.15 * DX;
/// Points per rayon task when querying kiddo.
const KIDDO_CHUNK: usize = 1024;

/// `n` particles on a perturbed lattice (as square as `n` allows), and their bounding domain.
fn perturbed_lattice(n: usize, seed: u64) -> (Vec<[f64; 2]>, Domain) {
    let mut nx = (n as f64).sqrt().round() as usize;
    while !n.is_multiple_of(nx) {
        nx += 1;
    }
    let ny = n / nx;
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut points = Vec::with_capacity(n);
    for j in 0..ny {
        for i in 0..nx {
            let jitter = [rng.random_range(-0.1..0.1), rng.random_range(-0.1..0.1)];
            points.push([(i as f64 + jitter[0]) * DX, (j as f64 + jitter[1]) * DX]);
        }
    }
    (points, Domain::new([-DX, -DX], [nx as f64 * DX, ny as f64 * DX]))
}

/// Neighbour rows from kiddo in CSR form, reusing the caller's vectors.
struct KiddoCsr {
    offsets: Vec<usize>,
    indices: Vec<u32>,
}

/// Builds an immutable k-d tree and queries every point's radius in parallel, collecting sorted
/// rows without self: the same information as a [`NeighborList`].
fn kiddo_lists(points: &[[f64; 2]], radius: f64, out: &mut KiddoCsr) {
    let tree: ImmutableKdTree<f64, 2> = match ImmutableKdTree::new_from_slice(points) {
        Ok(tree) => tree,
        Err(e) => panic!("kiddo construction failed: {e:?}"),
    };
    let r2 = radius * radius;
    let chunks: Vec<(Vec<usize>, Vec<u32>)> = points
        .par_chunks(KIDDO_CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let mut ends = Vec::with_capacity(chunk.len());
            let mut idx = Vec::with_capacity(chunk.len() * 32);
            for (k, p) in chunk.iter().enumerate() {
                let i = (c * KIDDO_CHUNK + k) as u32;
                let start = idx.len();
                tree.query(p).within::<SquaredEuclidean<f64>>(r2).unsorted().exclusive_boundaries().visit(
                    |hit| {
                        if hit.item != i {
                            idx.push(hit.item);
                        }
                    },
                );
                idx[start..].sort_unstable();
                ends.push(idx.len());
            }
            (ends, idx)
        })
        .collect();
    out.offsets.clear();
    out.indices.clear();
    out.offsets.push(0);
    for (ends, idx) in &chunks {
        let base = out.indices.len();
        out.offsets.extend(ends.iter().map(|e| e + base));
        out.indices.extend_from_slice(idx);
    }
}

fn build_and_query(c: &mut Criterion) {
    let mut group = c.benchmark_group("build+query");
    group.sample_size(10);
    for n in [10_000usize, 100_000, 1_000_000] {
        let (points, domain) = perturbed_lattice(n, 0x5eed + n as u64);
        group.throughput(Throughput::Elements(n as u64));
        group.warm_up_time(Duration::from_secs(if n >= 1_000_000 { 3 } else { 1 }));
        group.measurement_time(Duration::from_secs(if n >= 1_000_000 { 10 } else { 4 }));

        let mut search = NeighborSearch::new(domain, RADIUS).expect("valid benchmark domain");
        let mut list = NeighborList::default();
        let mut kiddo = KiddoCsr { offsets: Vec::new(), indices: Vec::new() };

        // Same information from both before anything is timed.
        search.build_into(&points, &mut list).expect("finite points");
        kiddo_lists(&points, RADIUS, &mut kiddo);
        assert_eq!(list.offsets(), kiddo.offsets.as_slice(), "kiddo and grid disagree at N = {n}");
        assert_eq!(list.indices(), kiddo.indices.as_slice(), "kiddo and grid disagree at N = {n}");
        let mean = list.num_pairs() as f64 / n as f64;
        println!("N = {n}: {mean:.2} neighbours per particle");

        group.bench_with_input(BenchmarkId::new("grid", n), &points, |b, pts| {
            b.iter(|| {
                search.build_into(black_box(pts), &mut list).expect("finite points");
                black_box(list.num_pairs())
            })
        });
        group.bench_with_input(BenchmarkId::new("kiddo", n), &points, |b, pts| {
            b.iter(|| {
                kiddo_lists(black_box(pts), RADIUS, &mut kiddo);
                black_box(kiddo.indices.len())
            })
        });
        if n <= 10_000 {
            assert_eq!(brute_force(&points, RADIUS, &domain), list);
            group.bench_with_input(BenchmarkId::new("brute", n), &points, |b, pts| {
                b.iter(|| black_box(brute_force(black_box(pts), RADIUS, &domain).num_pairs()))
            });
        }
    }
    group.finish();
}

/// The largest hole of a perturbed lattice, as a diagnostics row measures it.
fn largest_void(c: &mut Criterion) {
    let mut group = c.benchmark_group("largest_void");
    group.sample_size(20).measurement_time(Duration::from_secs(3));
    for n in [1600, 10_000] {
        let (points, domain) = perturbed_lattice(n, 3);
        group.throughput(Throughput::Elements(n as u64));
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().expect("a pool");
            group.bench_with_input(BenchmarkId::new(format!("{n}"), threads), &points, |b, points| {
                b.iter(|| pool.install(|| black_box(largest_void_at(points, &domain, DX, 4.0 * DX))))
            });
        }
    }
    group.finish();
}

criterion_group!(benches, build_and_query, largest_void);
criterion_main!(benches);
