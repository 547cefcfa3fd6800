//! A progress bar on stderr for the searches.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use redplan_core::Progress;

/// Draws the search's progress on stderr (hidden when stderr is not a terminal or when quiet).
#[derive(Debug)]
pub struct Bar {
    bar: ProgressBar,
}

impl Bar {
    /// A bar, drawn only when `visible`.
    pub fn new(visible: bool) -> Self {
        let target = if visible {
            ProgressDrawTarget::stderr()
        } else {
            ProgressDrawTarget::hidden()
        };
        let bar = ProgressBar::with_draw_target(None, target);
        bar.set_style(
            ProgressStyle::with_template("{spinner} {msg} {pos} rollouts [{elapsed_precise}]")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        Bar { bar }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

impl Progress for Bar {
    fn phase(&self, name: &str, _total: u64) {
        self.bar.set_message(name.to_string());
    }

    fn advance(&self, units: u64) {
        self.bar.inc(units);
    }
}
