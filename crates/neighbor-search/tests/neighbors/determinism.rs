//! Results are bit-identical whatever the thread count, and a reused builder and list give the
//! same answer as fresh ones.

use rayon::ThreadPoolBuilder;
use tripsph_neighbor_search::{Domain, NeighborList, NeighborSearch, Ordering, neighbor_list, spatial_order};

use super::{PERIODICITIES, clustered, uniform};

fn in_pool<R: Send>(threads: usize, f: impl FnOnce() -> R + Send) -> R {
    ThreadPoolBuilder::new().num_threads(threads).build().unwrap().install(f)
}

#[test]
fn lists_do_not_depend_on_thread_count() {
    // Large enough for many chunks, several waves and a scatter split across tasks.
    let points = clustered(200_000, 7, 0.2, 21);
    for periodic in PERIODICITIES {
        let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic(periodic);
        let lists: Vec<NeighborList> = [1, 2, 4]
            .into_iter()
            .map(|t| in_pool(t, || neighbor_list(&points, 0.005, &domain).unwrap()))
            .collect();
        assert!(lists[0].num_pairs() > 0);
        assert!(lists[1] == lists[0] && lists[2] == lists[0], "periodic {periodic:?}");
        assert_eq!(lists[0].offsets(), lists[2].offsets());
        assert_eq!(lists[0].indices(), lists[2].indices());
    }
}

#[test]
fn orderings_do_not_depend_on_thread_count() {
    let points = uniform(50_000, 0.0, 1.0, 22);
    let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, false]);
    for ordering in [Ordering::Cell, Ordering::Morton, Ordering::Hilbert] {
        let perms: Vec<Vec<u32>> = [1, 2, 4]
            .into_iter()
            .map(|t| in_pool(t, || spatial_order(&points, &domain, 0.01, ordering)))
            .collect();
        assert!(perms[1] == perms[0] && perms[2] == perms[0], "{ordering:?}");
    }
}

#[test]
fn build_into_reuse_matches_fresh_builds() {
    let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, true]);
    let mut search = NeighborSearch::new(domain, 0.02).unwrap();
    let mut list = NeighborList::default();
    // Grow, shrink, change density and extent: the reused buffers must never leak old data.
    let inputs = [
        uniform(5_000, 0.0, 1.0, 23),
        uniform(40_000, 0.0, 1.0, 24),
        clustered(30_000, 3, 0.15, 25),
        uniform(300, 0.0, 1.0, 26),
        Vec::new(),
        uniform(20_000, -3.0, 4.0, 27),
    ];
    for points in &inputs {
        search.build_into(points, &mut list).unwrap();
        let fresh = NeighborSearch::new(domain, 0.02).unwrap().build(points).unwrap();
        assert!(list == fresh, "{} points", points.len());
        assert_eq!(search.build(points).unwrap(), fresh);
    }
}
