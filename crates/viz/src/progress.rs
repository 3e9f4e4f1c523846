//! Progress bars on standard error: on a terminal only, never in the way of `--json`.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};
use siamese::train::Progress;

/// A progress bar over `len` runs on a terminal, hidden otherwise or with `--json`.
pub fn progress(len: usize, json: bool) -> ProgressBar {
    if !std::io::stderr().is_terminal() || json {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(len as u64);
    bar.set_style(
        ProgressStyle::with_template("{bar:30} {pos}/{len} {msg} [{elapsed}]")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// A progress bar of steps per epoch and a line per epoch.
pub struct EpochBar(ProgressBar);

impl EpochBar {
    /// A bar at epoch 1.
    pub fn new() -> Self {
        let bar = ProgressBar::new(0);
        bar.set_style(
            ProgressStyle::with_template("epoch {prefix} [{bar:30}] {pos}/{len} steps {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_bar())
                .progress_chars("=> "),
        );
        bar.set_prefix("1");
        EpochBar(bar)
    }

    /// Shows one step or epoch of training.
    pub fn update(&self, progress: Progress) {
        let bar = &self.0;
        match progress {
            Progress::Step(s, n) => {
                bar.set_length(n as u64);
                bar.set_position(s as u64);
            }
            Progress::Epoch(r) => {
                let line = format!(
                    "epoch {:>2}: loss {:.4}, train accuracy {:.3}, validation accuracy {:.3}",
                    r.epoch, r.train_loss, r.train_accuracy, r.validation_accuracy
                );
                if bar.is_hidden() {
                    eprintln!("{line}");
                } else {
                    bar.println(line);
                }
                bar.set_prefix((r.epoch + 1).to_string());
                bar.set_position(0);
            }
        }
    }
}

impl Default for EpochBar {
    fn default() -> Self {
        Self::new()
    }
}

impl Drop for EpochBar {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}

/// A spinner with `message` and the time elapsed, ticking until it is finished.
pub fn spinner(message: String) -> ProgressBar {
    let bar = ProgressBar::new_spinner();
    bar.set_style(
        ProgressStyle::with_template("{spinner} {msg} {elapsed}")
            .unwrap_or_else(|_| ProgressStyle::default_spinner()),
    );
    bar.set_message(message);
    bar.enable_steady_tick(std::time::Duration::from_millis(120));
    bar
}
