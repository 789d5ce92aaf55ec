//! The terminal as a run's observer: the map's progress bar (indicatif, on stderr) and its
//! messages as `say!` lines (`ridemap map: …` for a note of `map`'s run, `warning: …` for a
//! warning).

use std::sync::Mutex;

use indicatif::{ProgressBar, ProgressStyle};
use ridemap_app::run::{Message, Observer};

/// A run's progress bar and messages on stderr.
#[derive(Debug)]
pub(crate) struct Terminal {
    /// The bar of the computation under way (hidden before the first).
    bar: Mutex<ProgressBar>,
    /// The command whose notes these are (`ridemap <command>: …`).
    command: &'static str,
}

impl Terminal {
    /// The terminal of `ridemap map` (and `merge`).
    pub(crate) fn new() -> Self {
        Self::named("map")
    }

    /// The terminal of `ridemap <command>`.
    pub(crate) fn named(command: &'static str) -> Self {
        Terminal { bar: Mutex::new(ProgressBar::hidden()), command }
    }

    fn bar(&self) -> ProgressBar {
        self.bar.lock().expect("not poisoned").clone()
    }
}

/// The map's progress bar (on stderr), empty until its length is set.
fn progress_bar() -> ProgressBar {
    let bar = ProgressBar::new(0);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{wide_bar}] {percent:>3}% lane-steps, ETA {eta}",
        )
        .expect("a valid template"),
    );
    bar
}

impl Observer for Terminal {
    fn begin(&self) {
        *self.bar.lock().expect("not poisoned") = progress_bar();
    }

    fn total(&self, lane_steps: u64) {
        self.bar().set_length(lane_steps);
    }

    fn advance(&self, lane_steps: u64) {
        self.bar().inc(lane_steps);
    }

    fn end(&self) {
        self.bar().finish_and_clear();
    }

    fn message(&self, message: Message) {
        match message {
            Message::Note(text) => crate::say!("ridemap {}: {text}", self.command),
            Message::Warning(text) => crate::say!("warning: {text}"),
        }
    }
}
