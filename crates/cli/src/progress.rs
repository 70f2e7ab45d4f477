//! Progress bars for long jobs: drawn on a terminal, absent when stderr is piped.
use std::io::IsTerminal;

/// A progress bar, or nothing when stderr is not a terminal.
pub struct Progress(Option<indicatif::ProgressBar>);

impl Progress {
    /// A bar (its length set by the first [`Progress::set`]), with `template` if given.
    pub fn new(template: Option<&str>) -> Self {
        Self(std::io::stderr().is_terminal().then(|| {
            let b = indicatif::ProgressBar::new(0);
            if let Some(t) = template {
                b.set_style(
                    indicatif::ProgressStyle::with_template(t)
                        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
                );
            }
            b
        }))
    }

    /// A bar that shows nothing (work running beside other work).
    pub fn hidden() -> Self {
        Self(None)
    }

    /// `done` of `total` steps.
    pub fn set(&self, done: usize, total: usize) {
        if let Some(b) = &self.0 {
            b.set_length(total as u64);
            b.set_position(done as u64);
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(b) = &self.0 {
            b.finish_and_clear();
        }
    }
}

impl viewsync_pipeline::Progress for Progress {
    fn set(&self, done: u64, total: u64) {
        Progress::set(self, done as usize, total as usize);
    }
}
