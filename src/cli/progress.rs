//! The command line's progress bars and thread pool.

use anyhow::Result;
use indicatif::{ProgressBar, ProgressStyle};

/// Steps of a bar, from all the power unshot to `eps`. The unshot power falls about
/// geometrically, so its logarithm grows about evenly and the time left is estimated from it.
const STEPS: u64 = 1000;

/// A progress bar on stderr for one solve: how far the unshot power has fallen from 1 towards
/// the stop criterion `eps`, in orders of magnitude, with the iteration. Drawn only where
/// stderr is a terminal (indicatif hides it elsewhere: a pipe, a log, CI), and cleared when the
/// solve ends, where the command prints what it found.
pub(crate) struct Progress {
    bar: ProgressBar,
    eps: f64,
    /// When the message was last formatted: iterations can come far faster than a bar is drawn.
    last: std::time::Instant,
}

impl Progress {
    /// A bar for a solve that stops at `eps`, its line starting with `label`.
    pub(crate) fn new(eps: f64, label: impl Into<String>) -> Progress {
        let style = ProgressStyle::with_template("{prefix}{msg} [{wide_bar}] {elapsed}, about {eta} left")
            .expect("a valid template")
            .progress_chars("=> ");
        let bar = ProgressBar::new(STEPS).with_style(style).with_prefix(label.into());
        Progress { bar, eps, last: std::time::Instant::now() }
    }

    pub(crate) fn update(&mut self, iteration: u32, unshot: f64) {
        if self.bar.is_hidden() || self.last.elapsed().as_millis() < 50 {
            return;
        }
        self.last = std::time::Instant::now();
        let done = if self.eps > 0.0 && unshot > 0.0 { (unshot.ln() / self.eps.ln()).clamp(0.0, 1.0) } else { 0.0 };
        self.bar.set_message(format!(
            "iteration {iteration:>7}  unshot {:>8.4}% (stop at {}%)",
            unshot * 100.0,
            self.eps * 100.0
        ));
        self.bar.set_position((done * STEPS as f64) as u64);
    }

    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A bar on stderr for making a scene ready: the stage and how far it has come, with the time
/// taken. Drawn only on a terminal, and cleared when done.
pub(crate) struct Stages {
    bar: ProgressBar,
}

impl Stages {
    pub(crate) fn new(spec: &str) -> Stages {
        let style = ProgressStyle::with_template("{prefix} {elapsed:>4} {msg} [{wide_bar}]")
            .expect("a valid template")
            .progress_chars("=> ");
        let bar = ProgressBar::new(STEPS).with_style(style).with_prefix(format!("preparing {spec}:"));
        bar.enable_steady_tick(std::time::Duration::from_millis(200));
        Stages { bar }
    }

    /// Called from any thread, as often as it likes.
    pub(crate) fn show(&self, stage: &str, done: f64) {
        if self.bar.is_hidden() {
            return;
        }
        self.bar.set_message(stage.to_string());
        self.bar.set_position((done.clamp(0.0, 1.0) * STEPS as f64) as u64);
    }

    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
    }
}

/// A bar on stderr for work that goes at an even pace (a reference's gathering, patch by
/// patch): the fraction done, the time taken and the time left estimated from the pace. Drawn
/// only on a terminal, shown once the work starts, and cleared when done.
pub(crate) struct Fraction {
    bar: ProgressBar,
}

impl Fraction {
    pub(crate) fn new(label: &str) -> Fraction {
        let style = ProgressStyle::with_template("{prefix} [{wide_bar}] {percent:>3}%  {elapsed}, about {eta} left")
            .expect("a valid template")
            .progress_chars("=> ");
        let bar = ProgressBar::hidden().with_style(style).with_prefix(label.to_string());
        bar.set_length(STEPS);
        Fraction { bar }
    }

    /// Called from any thread, as often as it likes.
    pub(crate) fn show(&self, done: f64) {
        if self.bar.position() == 0 && done > 0.0 {
            self.bar.set_draw_target(indicatif::ProgressDrawTarget::stderr());
        }
        self.bar.set_position((done.clamp(0.0, 1.0) * STEPS as f64) as u64);
    }

    pub(crate) fn finish(&self) {
        self.bar.finish_and_clear();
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
