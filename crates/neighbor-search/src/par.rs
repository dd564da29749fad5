//! The parallel passes of the search, on rayon with the `rayon` feature (the default) and on
//! the calling thread without it. Every pass is a gather or an exact min/max merge, so the
//! feature changes the speed only, never a result.

#[cfg(feature = "rayon")]
use rayon::prelude::*;

/// Runs `a` and `b`, potentially in parallel, and returns both results.
#[cfg(feature = "rayon")]
pub(crate) fn join<RA: Send, RB: Send>(
    a: impl FnOnce() -> RA + Send,
    b: impl FnOnce() -> RB + Send,
) -> (RA, RB) {
    rayon::join(a, b)
}

/// Runs `a` and then `b` (no `rayon` feature).
#[cfg(not(feature = "rayon"))]
pub(crate) fn join<RA, RB>(a: impl FnOnce() -> RA, b: impl FnOnce() -> RB) -> (RA, RB) {
    (a(), b())
}

/// The number of threads a pass may split its work between.
pub(crate) fn threads() -> usize {
    #[cfg(feature = "rayon")]
    return rayon::current_num_threads();
    #[cfg(not(feature = "rayon"))]
    return 1;
}

/// Runs `f` on a pool thread, entering the pool once for all the passes inside: a parallel
/// pass started from outside a pool is injected into it and waits on a wake-up, which
/// dominates small builds. Inside a pool (a caller's `install`) this runs in place.
pub(crate) fn in_pool<R: Send>(f: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "rayon")]
    return rayon::scope(|_| f());
    #[cfg(not(feature = "rayon"))]
    return f();
}

/// `out` = `f(k, &items[k])` for every k (cleared first, its storage kept).
pub(crate) fn map_into<T: Sync, U: Send>(
    items: &[T],
    out: &mut Vec<U>,
    f: impl Fn(usize, &T) -> U + Sync + Send,
) {
    out.clear();
    #[cfg(feature = "rayon")]
    out.par_extend(items.par_iter().enumerate().map(|(k, t)| f(k, t)));
    #[cfg(not(feature = "rayon"))]
    out.extend(items.iter().enumerate().map(|(k, t)| f(k, t)));
}

/// `f(k)` for k in `0..n`, collected in order.
pub(crate) fn map_range<U: Send>(n: usize, f: impl Fn(usize) -> U + Sync + Send) -> Vec<U> {
    #[cfg(feature = "rayon")]
    return (0..n).into_par_iter().map(f).collect();
    #[cfg(not(feature = "rayon"))]
    return (0..n).map(f).collect();
}

/// Sorts `v` without keeping the order of equal elements (callers make every key unique).
pub(crate) fn sort_unstable<T: Ord + Send>(v: &mut [T]) {
    #[cfg(feature = "rayon")]
    v.par_sort_unstable();
    #[cfg(not(feature = "rayon"))]
    v.sort_unstable();
}

/// `map(c, chunk)` over the `chunk`-sized pieces of `items` (c counts the pieces), combined
/// by `merge` from `empty`; `merge` must not depend on the grouping (a min, a max, a first).
pub(crate) fn map_reduce_chunks<T: Sync, A: Send>(
    items: &[T],
    chunk: usize,
    map: impl Fn(usize, &[T]) -> A + Sync + Send,
    empty: impl Fn() -> A + Sync + Send,
    merge: impl Fn(A, A) -> A + Sync + Send,
) -> A {
    #[cfg(feature = "rayon")]
    return items.par_chunks(chunk).enumerate().map(|(c, s)| map(c, s)).reduce(empty, merge);
    #[cfg(not(feature = "rayon"))]
    return items.chunks(chunk).enumerate().map(|(c, s)| map(c, s)).fold(empty(), merge);
}

/// `f(c, a_piece, b_piece)` over the matching `chunk`-sized pieces of `a` and `b`.
pub(crate) fn zip_chunks_mut<T: Send, U: Sync>(
    a: &mut [T],
    b: &[U],
    chunk: usize,
    f: impl Fn(usize, &mut [T], &[U]) + Sync + Send,
) {
    #[cfg(feature = "rayon")]
    a.par_chunks_mut(chunk).zip(b.par_chunks(chunk)).enumerate().for_each(|(c, (x, y))| f(c, x, y));
    #[cfg(not(feature = "rayon"))]
    a.chunks_mut(chunk).zip(b.chunks(chunk)).enumerate().for_each(|(c, (x, y))| f(c, x, y));
}

/// `f(c, a_piece, &mut b[c])` over the `chunk`-sized pieces of `a`, one element of `b` each.
pub(crate) fn chunks_with_mut<T: Send, U: Send>(
    a: &mut [T],
    chunk: usize,
    b: &mut [U],
    f: impl Fn(usize, &mut [T], &mut U) + Sync + Send,
) {
    #[cfg(feature = "rayon")]
    a.par_chunks_mut(chunk).zip(b.par_iter_mut()).enumerate().for_each(|(c, (x, y))| f(c, x, y));
    #[cfg(not(feature = "rayon"))]
    a.chunks_mut(chunk).zip(b.iter_mut()).enumerate().for_each(|(c, (x, y))| f(c, x, y));
}
