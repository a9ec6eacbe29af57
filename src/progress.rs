//! Progress on stderr for long work: a bar when stderr is a terminal, nothing otherwise, and the
//! one-line summary every stage ends with.
//!
//! Why it exists: batch users run the binaries from Make, where a redrawn bar would fill logs,
//! while interactive users want to see a long simulation advance. indicatif draws the bar and
//! hides itself when stderr is not a terminal; `--quiet` hides it always.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::time::{Duration, Instant};

/// A progress bar over `total` units of work, hidden when quiet or when stderr is not a tty.
pub struct Progress {
    bar: ProgressBar,
    started: Instant,
    quiet: bool,
}

impl Progress {
    pub fn new(total: u64, unit: &str, quiet: bool) -> Self {
        let visible = !quiet && std::io::stderr().is_terminal();
        let bar = if visible {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr());
            let template = format!(
                "{{elapsed_precise}} [{{bar:40}}] {{pos}}/{{len}} {unit} {{msg}} (eta {{eta}})"
            );
            if let Ok(style) = ProgressStyle::with_template(&template) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.enable_steady_tick(Duration::from_millis(200));
            bar
        } else {
            ProgressBar::hidden()
        };
        Progress {
            bar,
            started: Instant::now(),
            quiet,
        }
    }

    pub fn set_position(&self, done: u64) {
        self.bar.set_position(done);
    }

    pub fn inc(&self, done: u64) {
        self.bar.inc(done);
    }

    pub fn set_message(&self, message: impl Into<String>) {
        self.bar.set_message(message.into());
    }

    /// Wall time since the bar was created.
    pub fn elapsed(&self) -> Duration {
        self.started.elapsed()
    }

    /// Clears the bar and prints the one-line summary (unless quiet).
    pub fn finish(self, summary: impl AsRef<str>) {
        self.bar.finish_and_clear();
        if !self.quiet {
            eprintln!("{}", summary.as_ref());
        }
    }
}
