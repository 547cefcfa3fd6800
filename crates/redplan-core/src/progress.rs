//! Progress reports from long searches.

/// Receives progress from a running search (the CLI draws a bar with it). Calls come from
/// worker threads.
pub trait Progress: Sync {
    /// A new phase with `total` units of work (0 when unknown).
    fn phase(&self, _name: &str, _total: u64) {}
    /// `units` more units are done.
    fn advance(&self, _units: u64) {}
}

/// Progress that goes nowhere.
#[derive(Debug, Clone, Copy, Default)]
pub struct NoProgress;

impl Progress for NoProgress {}
