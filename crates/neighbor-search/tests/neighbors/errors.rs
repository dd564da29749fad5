//! Every input a caller can get wrong yields the matching [`SearchError`], never a panic, and a
//! failed `build_into` leaves the caller's list untouched.

use tripsph_neighbor_search::{Domain, NeighborList, NeighborSearch, SearchError, neighbor_list};

fn unit() -> Domain {
    Domain::new([0.0, 0.0], [1.0, 1.0])
}

#[test]
fn non_finite_coordinates_name_the_first_offender() {
    let mut points = vec![[0.5, 0.5]; 10_000];
    points[7_777] = [0.1, f64::INFINITY];
    points[4_321] = [f64::NAN, 0.2];
    let err = neighbor_list(&points, 0.1, &unit()).unwrap_err();
    match err {
        SearchError::NonFiniteCoordinate { index, axis, value } => {
            assert_eq!((index, axis), (4_321, 0));
            assert!(value.is_nan());
        }
        other => panic!("unexpected {other:?}"),
    }
    points[4_321] = [0.0, 0.0];
    assert_eq!(
        neighbor_list(&points, 0.1, &unit()).unwrap_err(),
        SearchError::NonFiniteCoordinate { index: 7_777, axis: 1, value: f64::INFINITY }
    );
    assert!(err.to_string().contains("4321"), "message names the point: {err}");
}

#[test]
fn failed_build_leaves_the_list_as_it_was() {
    let mut search = NeighborSearch::new(unit(), 0.3).unwrap();
    let mut list = NeighborList::default();
    search.build_into(&[[0.1, 0.1], [0.2, 0.2]], &mut list).unwrap();
    let before = list.clone();
    let bad = [[0.1, 0.1], [f64::NEG_INFINITY, 0.0]];
    assert!(search.build_into(&bad, &mut list).is_err());
    assert_eq!(list, before);
}

#[test]
fn bad_radii_are_rejected() {
    for radius in [0.0, -0.1, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        match NeighborSearch::new(unit(), radius) {
            Err(SearchError::InvalidRadius { radius: r }) => assert!(r.to_bits() == radius.to_bits()),
            other => panic!("radius {radius}: unexpected {other:?}"),
        }
        assert!(matches!(
            neighbor_list(&[[0.0, 0.0]], radius, &unit()),
            Err(SearchError::InvalidRadius { .. })
        ));
    }
}

#[test]
fn short_periodic_axes_are_rejected() {
    let d = Domain::new([0.0, -1.0], [1.0, 1.0]);
    // Length 1 along x needs radius <= 1/3; y has length 2.
    assert_eq!(
        NeighborSearch::new(d.with_periodic([true, false]), 0.4).unwrap_err(),
        SearchError::PeriodicAxisTooShort { axis: 0, length: 1.0, radius: 0.4 }
    );
    assert!(NeighborSearch::new(d.with_periodic([false, true]), 0.4).is_ok());
    assert_eq!(
        NeighborSearch::new(d.with_periodic([true, true]), 0.7).unwrap_err(),
        SearchError::PeriodicAxisTooShort { axis: 0, length: 1.0, radius: 0.7 }
    );
    // The bound is inclusive: exactly three radii is enough.
    assert!(NeighborSearch::new(d.with_periodic([true, true]), 1.0 / 3.0).is_ok());
    // An inverted or empty periodic axis is "too short" as well.
    let inverted = Domain::new([1.0, 0.0], [0.0, 1.0]).with_periodic([true, false]);
    assert!(matches!(
        NeighborSearch::new(inverted, 0.1),
        Err(SearchError::PeriodicAxisTooShort { axis: 0, .. })
    ));
    let err = NeighborSearch::new(d.with_periodic([true, false]), 0.4).unwrap_err();
    assert!(err.to_string().contains("axis 0"), "{err}");
}

#[test]
fn non_finite_periodic_bounds_are_rejected() {
    let d = Domain::new([0.0, f64::NEG_INFINITY], [1.0, 1.0]).with_periodic([false, true]);
    assert!(matches!(NeighborSearch::new(d, 0.1), Err(SearchError::NonFiniteDomain { axis: 1, .. })));
    let overflowing = Domain::new([-f64::MAX, 0.0], [f64::MAX, 1.0]).with_periodic([true, false]);
    assert!(matches!(
        NeighborSearch::new(overflowing, 0.1),
        Err(SearchError::NonFiniteDomain { axis: 0, .. })
    ));
    // Non-periodic bounds are nominal only and are not checked.
    let nominal = Domain::new([f64::NAN, 0.0], [f64::INFINITY, 1.0]);
    assert!(neighbor_list(&[[0.0, 0.0], [0.05, 0.0]], 0.1, &nominal).is_ok());
}

#[test]
fn too_many_points_are_rejected_before_any_work() {
    // A zero-sized point type makes a slice longer than u32 indices can address cost nothing.
    #[derive(Clone, Copy)]
    struct Origin;
    impl From<Origin> for [f64; 2] {
        fn from(_: Origin) -> Self {
            [0.0, 0.0]
        }
    }
    let count = u32::MAX as usize + 1;
    let points = vec![Origin; count];
    assert_eq!(
        neighbor_list(&points, 0.1, &unit()).unwrap_err(),
        SearchError::TooManyPoints { count, max: u32::MAX as usize }
    );
}
