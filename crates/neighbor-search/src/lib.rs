//! Fixed-radius neighbour lists for 2-D point sets: a uniform cell grid filled by counting sort,
//! results in compressed sparse row form, optional periodic axes, and space-filling-curve orderings.
//!
//! This is a leaf crate: it takes points and a radius and knows nothing of kernels or fluids. The
//! contract is exact: row `i` of a [`NeighborList`] holds, in ascending order, every `j != i` with
//! `dx² + dy² < radius²`, where `[dx, dy]` is [`Domain::displacement`] of the points after
//! [`Domain::wrap`]. [`brute_force`] computes the same thing the slow way, with the same
//! arithmetic, so the two agree bit for bit, including pairs at exactly the radius.
//!
//! ```
//! use tripsph_neighbor_search::{Domain, NeighborSearch};
//!
//! let domain = Domain::new([0.0, 0.0], [1.0, 1.0]).with_periodic([true, false]);
//! let points = [[0.05, 0.5], [0.95, 0.5], [0.5, 0.5]];
//! let mut search = NeighborSearch::new(domain, 0.2)?;
//! let list = search.build(&points)?;
//! assert_eq!(list.neighbors(0), &[1]); // across the periodic x boundary
//! assert!(list.neighbors(2).is_empty());
//! # Ok::<(), tripsph_neighbor_search::SearchError>(())
//! ```
//!
//! Map of the crate:
//! - `domain`: the box, wrapping and the minimum image, shared by every distance computed here;
//! - `grid`: cell sizing and the counting sort of points into cells;
//! - `strips`: per cell, its three-cell row block merged into input order, so rows come out
//!   (nearly) sorted;
//! - `search`: the reusable [`NeighborSearch`] builder and the parallel row gathering;
//! - `brute`: the O(N²) reference;
//! - `order`: [`spatial_order`], [`permute`] and [`invert_permutation`] for cache locality;
//! - `voids`: [`largest_void`], the radius of the largest hole in a point set, and
//!   [`empty_circle_through`], the largest empty circle through one point from its neighbours;
//! - `list`, `error`: the result and error types.
//!
//! Results never depend on the number of rayon threads: each row is computed by one task from
//! read-only data, and rows are concatenated in point order.
//!
//! Points are processed in input order, so the search is fastest when the input is spatially
//! coherent: a lattice numbered row by row, or particles reordered every few steps with
//! [`spatial_order`] and [`permute`]. A randomly shuffled input still gives the same lists, several
//! times more slowly, because every point then reads its candidates from a cold part of memory.

#![forbid(unsafe_code)]

mod brute;
mod domain;
mod error;
mod grid;
mod list;
mod order;
mod par;
mod search;
mod strips;
mod voids;

pub use brute::brute_force;
pub use domain::Domain;
pub use error::SearchError;
pub use list::NeighborList;
pub use order::{
    OrderScratch, Ordering, invert_permutation, permute, permute_in_place, spatial_order, spatial_order_into,
};
pub use search::{NeighborSearch, neighbor_list};
pub use voids::{Void, empty_circle_through, largest_void, largest_void_at};

/// Most points a search accepts: neighbour indices and per-cell counts are stored as `u32`.
pub(crate) const MAX_POINTS: usize = u32::MAX as usize;
