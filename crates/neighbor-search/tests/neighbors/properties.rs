//! Property tests: on random sizes, radii, seeds, distributions and periodicities the grid search
//! equals brute force and its lists are well formed.

use proptest::prelude::*;
use tripsph_neighbor_search::{Domain, NeighborSearch, brute_force};

use super::{assert_well_formed, clustered, first_difference, lattice, uniform};

/// Which generator a case draws its points from.
#[derive(Clone, Copy, Debug)]
enum Layout {
    Uniform,
    Clustered,
    Lattice,
}

fn points_for(layout: Layout, n: usize, seed: u64) -> Vec<[f64; 2]> {
    match layout {
        Layout::Uniform => uniform(n, -0.2, 1.2, seed),
        Layout::Clustered => clustered(n, 1 + (seed % 5) as usize, 0.05, seed),
        Layout::Lattice => {
            let side = (n as f64).sqrt().ceil() as usize;
            lattice(side, side.max(1), 1.0 / side.max(1) as f64, [0.0, 0.0])
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    #[test]
    fn grid_equals_brute_force(
        n in 0usize..700,
        radius in 0.005f64..0.33,
        seed in any::<u64>(),
        px in any::<bool>(),
        py in any::<bool>(),
        layout in prop_oneof![Just(Layout::Uniform), Just(Layout::Clustered), Just(Layout::Lattice)],
    ) {
        let points = points_for(layout, n, seed);
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([px, py]);
        let got = NeighborSearch::new(domain, radius).unwrap().build(&points).unwrap();
        let want = brute_force(&points, radius, &domain);
        prop_assert!(got == want, "{}", first_difference(&got, &want));
        assert_well_formed(&got);
    }

    #[test]
    fn lattice_radius_at_a_multiple_of_the_spacing(
        side in 3usize..40,
        steps in 1usize..4,
        px in any::<bool>(),
        py in any::<bool>(),
    ) {
        // Radius an exact multiple of the spacing: the worst case for ties on cell boundaries.
        let dx = 1.0 / side as f64;
        let radius = steps as f64 * dx;
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([px, py]);
        prop_assume!(!(px || py) || 3.0 * radius <= 1.0);
        let points = lattice(side, side, dx, [0.0, 0.0]);
        let got = NeighborSearch::new(domain, radius).unwrap().build(&points).unwrap();
        let want = brute_force(&points, radius, &domain);
        prop_assert!(got == want, "{}", first_difference(&got, &want));
    }
}
