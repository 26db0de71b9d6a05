//! Where long runs (a render, a points file, the report, the stress suite)
//! report how far they are. The library only counts; the CLI draws a bar.

/// Told of the work in all and of each part done.
///
/// ```
/// use std::sync::atomic::{AtomicU64, Ordering};
/// use alhazen::Progress;
/// #[derive(Default)]
/// struct Count(AtomicU64);
/// impl Progress for Count {
///     fn add_total(&self, _: u64) {}
///     fn advance(&self, done: u64) {
///         self.0.fetch_add(done, Ordering::Relaxed);
///     }
/// }
/// let count = Count::default();
/// count.advance(3);
/// assert_eq!(count.0.load(Ordering::Relaxed), 3);
/// ```
pub trait Progress: Send + Sync {
    /// `more` units of work are known (for a render, receivers × lights:
    /// grids at the start, each points set once its file is read).
    fn add_total(&self, more: u64);
    /// `done` more units are done.
    fn advance(&self, done: u64);
    /// The run is over.
    fn finish(&self) {}
}

/// No progress report.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {
    fn add_total(&self, _: u64) {}
    fn advance(&self, _: u64) {}
}
