//! Spatial orderings: they are permutations, they preserve neighbour sets once mapped back, and
//! they actually improve locality.

use tripsph_neighbor_search::{
    Domain, NeighborList, Ordering, invert_permutation, neighbor_list, permute, spatial_order,
};

use super::{PERIODICITIES, clustered, uniform};

const ORDERINGS: [Ordering; 3] = [Ordering::Cell, Ordering::Morton, Ordering::Hilbert];

fn assert_permutation(perm: &[u32], n: usize) {
    assert_eq!(perm.len(), n);
    let mut seen = vec![false; n];
    for &k in perm {
        assert!(!seen[k as usize], "index {k} twice");
        seen[k as usize] = true;
    }
}

/// Rewrites a list built on permuted points into the original numbering.
fn map_back(list: &NeighborList, perm: &[u32]) -> Vec<Vec<u32>> {
    let mut rows = vec![Vec::new(); list.len()];
    for (k, &old) in perm.iter().enumerate() {
        let mut row: Vec<u32> = list.neighbors(k).iter().map(|&j| perm[j as usize]).collect();
        row.sort_unstable();
        rows[old as usize] = row;
    }
    rows
}

#[test]
fn orderings_are_permutations() {
    let points = uniform(3000, -0.5, 1.5, 11);
    for periodic in PERIODICITIES {
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic(periodic);
        for ordering in ORDERINGS {
            for cell in [0.01, 0.1, 10.0, 0.0, f64::NAN] {
                assert_permutation(&spatial_order(&points, &domain, cell, ordering), points.len());
            }
        }
    }
    let empty: [[f64; 2]; 0] = [];
    assert!(spatial_order(&empty, &Domain::new([0.0; 2], [1.0; 2]), 0.1, Ordering::Hilbert).is_empty());
}

#[test]
fn permuted_points_have_the_same_neighbours() {
    let points = clustered(2500, 4, 0.1, 12);
    for periodic in PERIODICITIES {
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic(periodic);
        let original = neighbor_list(&points, 0.04, &domain).unwrap();
        let want: Vec<Vec<u32>> = (0..points.len()).map(|i| original.neighbors(i).to_vec()).collect();
        for ordering in ORDERINGS {
            let perm = spatial_order(&points, &domain, 0.04, ordering);
            let sorted = permute(&points, &perm);
            let list = neighbor_list(&sorted, 0.04, &domain).unwrap();
            assert_eq!(list.num_pairs(), original.num_pairs());
            assert_eq!(map_back(&list, &perm), want, "{ordering:?}, periodic {periodic:?}");
            // invert_permutation undoes permute.
            assert_eq!(permute(&sorted, &invert_permutation(&perm)), points);
        }
    }
}

#[test]
fn orderings_bring_neighbours_closer_in_memory() {
    let points = uniform(20_000, 0.0, 1.0, 13);
    let domain = Domain::new([0.0, 0.0], [1.0, 1.0]);
    let radius = 0.02;
    let spread = |pts: &[[f64; 2]]| {
        let list = neighbor_list(pts, radius, &domain).unwrap();
        let total: usize = (0..list.len())
            .flat_map(|i| list.neighbors(i).iter().map(move |&j| i.abs_diff(j as usize)))
            .sum();
        total as f64 / list.num_pairs() as f64
    };
    let random = spread(&points);
    for ordering in ORDERINGS {
        let sorted = permute(&points, &spatial_order(&points, &domain, radius, ordering));
        let ordered = spread(&sorted);
        assert!(ordered * 10.0 < random, "{ordering:?}: mean index gap {ordered} vs {random} unsorted");
    }
}

#[test]
fn ties_keep_input_order() {
    // All points in one cell: every ordering is the identity.
    let points = uniform(100, 0.0, 0.01, 14);
    let domain = Domain::new([0.0, 0.0], [1.0, 1.0]);
    let identity: Vec<u32> = (0..100).collect();
    for ordering in ORDERINGS {
        assert_eq!(spatial_order(&points, &domain, 0.5, ordering), identity);
    }
}
