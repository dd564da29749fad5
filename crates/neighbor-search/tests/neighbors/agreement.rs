//! Fixed geometries on which the grid search must equal brute force exactly, each with every
//! periodicity pattern: uniform, clustered, lattices full of exact ties, points outside the box,
//! and degenerate inputs.

use tripsph_neighbor_search::{Domain, NeighborSearch, brute_force};

use super::{PERIODICITIES, assert_matches_brute_force, clustered, lattice, uniform};

fn unit_square(periodic: [bool; 2]) -> Domain {
    Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic(periodic)
}

#[test]
fn uniform_points() {
    let points = uniform(1500, 0.0, 1.0, 1);
    for periodic in PERIODICITIES {
        for radius in [0.013, 0.05, 0.2, 1.0 / 3.0] {
            assert_matches_brute_force(&points, radius, &unit_square(periodic));
        }
    }
}

#[test]
fn clustered_points() {
    // Tight blobs: thousands of points share a few cells, some spill outside the unit box.
    let points = clustered(2000, 5, 0.03, 2);
    for periodic in PERIODICITIES {
        for radius in [0.004, 0.02, 0.1] {
            assert_matches_brute_force(&points, radius, &unit_square(periodic));
        }
    }
}

#[test]
fn dyadic_lattice_with_exact_ties_on_cell_boundaries() {
    // Spacing 1/4 and radii that are multiples of it: all coordinates and squared distances are
    // exact, so many pairs sit at exactly the radius (and must be excluded) and many points sit
    // on multiples of the radius, i.e. on cell boundaries.
    let dx = 0.25;
    let points = lattice(40, 36, dx, [0.0, 0.0]);
    let domain = Domain::new([0.0, 0.0], [40.0 * dx, 36.0 * dx]);
    for periodic in PERIODICITIES {
        for radius in [dx, 2.0 * dx, 3.0 * dx, 4.0 * dx, dx * 2f64.sqrt(), dx * 5f64.sqrt()] {
            assert_matches_brute_force(&points, radius, &domain.with_periodic(periodic));
        }
    }
    // Exactly at the radius is out: with radius 2·dx an interior point has 8 neighbours
    // (4 at distance dx, 4 at dx·√2), not the 12 that `<=` would give.
    let list = NeighborSearch::new(domain, 2.0 * dx).unwrap().build(&points).unwrap();
    assert_eq!(list.neighbors(20 * 40 + 20).len(), 8);
}

#[test]
fn decimal_lattice_with_rounded_ties() {
    // Spacing 0.1 is not representable: "equal" distances differ in the last bits, and the grid
    // must round the same way as brute force does.
    let points = lattice(30, 30, 0.1, [-1.0, 0.5]);
    let domain = Domain::new([-1.0, 0.5], [2.0, 3.5]);
    for periodic in PERIODICITIES {
        for radius in [0.1, 0.2, 0.3, 0.1 * 2f64.sqrt(), 0.5] {
            assert_matches_brute_force(&points, radius, &domain.with_periodic(periodic));
        }
    }
}

#[test]
fn points_outside_the_nominal_box() {
    // Non-periodic axes must not drop them; periodic axes wrap them back in.
    let points = uniform(1200, -1.0, 2.0, 3);
    for periodic in PERIODICITIES {
        for radius in [0.03, 0.1] {
            assert_matches_brute_force(&points, radius, &unit_square(periodic));
        }
    }
}

#[test]
fn points_exactly_on_periodic_bounds() {
    // 0 and 1 are the same place on a unit periodic axis; neighbours straddle the seam.
    let mut points = lattice(11, 11, 0.1, [0.0, 0.0]);
    points.extend([[1.0, 0.5], [0.5, 1.0], [1.0, 1.0], [-0.0, 0.999_999_999_999_999_9], [2.0, -1.0]]);
    for periodic in PERIODICITIES {
        for radius in [0.1, 0.15, 0.25] {
            assert_matches_brute_force(&points, radius, &unit_square(periodic));
        }
    }
}

#[test]
fn degenerate_inputs() {
    let domain = unit_square([false, false]);
    let empty: Vec<[f64; 2]> = Vec::new();
    for periodic in PERIODICITIES {
        let d = unit_square(periodic);
        assert_matches_brute_force(&empty, 0.1, &d);
        assert_matches_brute_force(&[[0.5, 0.5]], 0.1, &d);
        // Coincident points are all mutual neighbours (distance 0 < radius).
        assert_matches_brute_force(&[[0.25, 0.75]; 40], 0.1, &d);
        // All on one line: a one-cell-high grid on the non-periodic axis.
        let line: Vec<[f64; 2]> = (0..300).map(|i| [i as f64 / 300.0, 0.5]).collect();
        assert_matches_brute_force(&line, 0.01, &d);
    }
    let list = NeighborSearch::new(domain, 0.1).unwrap().build(&empty).unwrap();
    assert!(list.is_empty());
    assert_eq!(list.offsets(), &[0]);
}

#[test]
fn sparse_points_spread_far_apart() {
    // Two clusters 1e9 apart with a tiny radius would want ~1e22 cells; the cap must widen cells
    // without losing pairs.
    let mut points = uniform(300, 0.0, 1.0, 4);
    points.extend(uniform(300, 0.0, 1.0, 5).into_iter().map(|p| [p[0] + 1e9, p[1] - 1e9]));
    let domain = unit_square([false, false]);
    assert_matches_brute_force(&points, 0.05, &domain);
    // And at the far end of the representable range.
    let extreme = [[-1e307, 0.0], [1e307, 0.0], [1e307, 0.5], [0.0, f64::MAX], [0.0, -f64::MAX]];
    assert_matches_brute_force(&extreme, 1.0, &domain);
}

#[test]
fn custom_point_types_are_accepted() {
    #[derive(Clone, Copy)]
    struct Particle {
        x: f64,
        y: f64,
    }
    impl From<Particle> for [f64; 2] {
        fn from(p: Particle) -> Self {
            [p.x, p.y]
        }
    }
    let raw = uniform(500, 0.0, 1.0, 6);
    let particles: Vec<Particle> = raw.iter().map(|p| Particle { x: p[0], y: p[1] }).collect();
    let domain = unit_square([true, false]);
    let mut search = NeighborSearch::new(domain, 0.07).unwrap();
    assert_eq!(search.build(&particles).unwrap(), brute_force(&raw, 0.07, &domain));
    assert_eq!(search.radius(), 0.07);
    assert_eq!(search.domain(), &domain);
}
