//! The crate's one error type, [`SearchError`].
//!
//! Every failure a caller can provoke (a bad radius, a periodic box too small for the radius, a
//! non-finite coordinate, more points than a `u32` can index) is reported here instead of panicking,
//! so that a solver can turn it into a diagnostic that names the offending particle.

/// Why a neighbour search could not be set up or run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SearchError {
    /// A point has a NaN or infinite coordinate; it cannot be placed in any cell.
    #[error("point {index} has the non-finite coordinate {value} on axis {axis}")]
    NonFiniteCoordinate {
        /// Index of the first offending point in the input slice.
        index: usize,
        /// Axis of the offending coordinate (0 = x, 1 = y).
        axis: usize,
        /// The offending value.
        value: f64,
    },
    /// The search radius is zero, negative, NaN or infinite.
    #[error("the search radius must be positive and finite, got {radius}")]
    InvalidRadius {
        /// The rejected radius.
        radius: f64,
    },
    /// A periodic axis has non-finite bounds, so points cannot be wrapped onto it.
    #[error("periodic axis {axis} needs finite bounds with a finite length, got [{min}, {max}]")]
    NonFiniteDomain {
        /// The offending axis (0 = x, 1 = y).
        axis: usize,
        /// Lower bound of the domain on that axis.
        min: f64,
        /// Upper bound of the domain on that axis.
        max: f64,
    },
    /// A periodic axis is shorter than three search radii. With fewer than three cells around the
    /// period, the cell block of a point would meet the same cell twice and find neighbours twice.
    #[error("periodic axis {axis} has length {length}, shorter than 3 × radius (radius {radius})")]
    PeriodicAxisTooShort {
        /// The offending axis (0 = x, 1 = y).
        axis: usize,
        /// Length of the domain along that axis.
        length: f64,
        /// The search radius.
        radius: f64,
    },
    /// Neighbour indices are stored as `u32`; the input has more points than that can address.
    #[error("{count} points exceed the limit of {max} points that u32 indices can address")]
    TooManyPoints {
        /// Number of points given.
        count: usize,
        /// The largest supported number of points.
        max: usize,
    },
}
