//! The command line's progress line and thread pool.

use anyhow::Result;

/// A one-line progress display on stderr, redrawn at most ten times a second, only when
/// stderr is a terminal.
pub(crate) struct Progress {
    enabled: bool,
    last: std::time::Instant,
    eps: f64,
    /// Printed before the bar.
    pub label: String,
}

impl Progress {
    pub(crate) fn new(eps: f64) -> Progress {
        use std::io::IsTerminal;
        Progress {
            enabled: std::io::stderr().is_terminal(),
            last: std::time::Instant::now(),
            eps,
            label: String::new(),
        }
    }

    pub(crate) fn update(&mut self, iteration: u32, unshot: f64) {
        if !self.enabled || self.last.elapsed().as_millis() < 100 {
            return;
        }
        self.last = std::time::Instant::now();
        // Progress in orders of magnitude of unshot power, from 1 down to eps.
        let done = if self.eps > 0.0 && unshot > 0.0 { (unshot.ln() / self.eps.ln()).clamp(0.0, 1.0) } else { 0.0 };
        let width = 30;
        let filled = (done * width as f64) as usize;
        eprint!(
            "\r{}[{}{}] iteration {iteration:>7}  unshot {:>8.4}%  (stop at {}%)",
            self.label,
            "=".repeat(filled),
            " ".repeat(width - filled),
            unshot * 100.0,
            self.eps * 100.0
        );
    }

    pub(crate) fn finish(&self) {
        if self.enabled {
            eprintln!();
        }
    }
}

/// Sizes the worker pool: `threads` workers, or one per core.
pub(crate) fn use_threads(threads: Option<usize>) -> Result<()> {
    if let Some(threads) = threads {
        anyhow::ensure!(threads > 0, "--threads 0: must be at least 1");
        rayon::ThreadPoolBuilder::new().num_threads(threads).build_global()?;
    }
    Ok(())
}
