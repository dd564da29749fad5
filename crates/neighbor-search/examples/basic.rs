//! Minimal use of `tripsph-neighbor-search` on its own: lay out a jittered lattice in a box that
//! is periodic in x, build neighbour lists with a reusable builder, and check them against the
//! brute-force reference.
//!
//! Run with `cargo run -p tripsph-neighbor-search --example basic`.

use tripsph_neighbor_search::{
    Domain, NeighborList, NeighborSearch, Ordering, brute_force, permute, spatial_order,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    // A 100 × 60 lattice of spacing 0.01, nudged off the grid by a cheap deterministic jitter.
    let (nx, ny, dx) = (100, 60, 0.01);
    let mut points = Vec::with_capacity(nx * ny);
    for j in 0..ny {
        for i in 0..nx {
            let jitter = ((i * 7 + j * 13) % 11) as f64 / 11.0 - 0.5;
            points.push([(i as f64 + 0.1 * jitter) * dx, (j as f64 - 0.1 * jitter) * dx]);
        }
    }
    let domain = Domain::new([0.0, 0.0], [nx as f64 * dx, ny as f64 * dx]).with_periodic([true, false]);
    let radius = 3.15 * dx;

    // Reorder once for cache locality, as a solver would every few steps.
    let perm = spatial_order(&points, &domain, radius, Ordering::Hilbert);
    let points = permute(&points, &perm);

    // The builder keeps its buffers; `build_into` refills the list without reallocating.
    let mut search = NeighborSearch::new(domain, radius)?;
    let mut list = NeighborList::default();
    for _step in 0..3 {
        search.build_into(&points, &mut list)?;
    }
    println!(
        "{} points, {} neighbour entries, {:.1} neighbours per point",
        list.len(),
        list.num_pairs(),
        list.num_pairs() as f64 / list.len() as f64
    );
    println!("point 0 has neighbours {:?}", list.neighbors(0));

    assert_eq!(list, brute_force(&points, radius, &domain), "grid search differs from brute force");
    println!("identical to brute force");
    Ok(())
}
