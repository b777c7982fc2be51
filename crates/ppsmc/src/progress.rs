//! The one progress bar of the commands (indicatif): shown on stderr only when it is a
//! terminal and `--quiet` is not given, so pipes and CI logs stay clean. It implements the
//! engine's [`Progress`], which the engines call from their worker threads.

use ppsmc_engine::Progress;

/// A progress bar counting `unit`s (runs, simulations, ...).
pub struct Bar(indicatif::ProgressBar);

impl Bar {
    /// A bar, hidden when `quiet` or when stderr is not a terminal.
    pub fn new(quiet: bool, unit: &'static str) -> Self {
        use std::io::IsTerminal;
        if quiet || !std::io::stderr().is_terminal() {
            return Self(indicatif::ProgressBar::hidden());
        }
        let pb = indicatif::ProgressBar::new(0);
        let template = format!(
            "{{elapsed_precise}} [{{wide_bar}}] {{human_pos}}/{{human_len}} {unit}, {{rate}}, ETA {{eta}}"
        );
        if let Ok(style) = indicatif::ProgressStyle::with_template(&template) {
            let style = style.progress_chars("=> ").with_key(
                "rate",
                move |s: &indicatif::ProgressState, w: &mut dyn std::fmt::Write| {
                    let _ = write!(w, "{:.0} {unit}/s", s.per_sec());
                },
            );
            pb.set_style(style);
        }
        // Redraw (elapsed time, ETA) even while one long run holds the count still.
        pb.enable_steady_tick(std::time::Duration::from_millis(250));
        Self(pb)
    }
}

impl Progress for Bar {
    fn start(&self, n: u64) {
        self.0.set_length(n);
        self.0.reset();
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}

/// A spinner with the elapsed time for work whose size is not known ahead (a tune
/// search, a check's simulations): terminal only, cleared when dropped.
pub struct Spinner(indicatif::ProgressBar);

impl Spinner {
    /// A spinner showing `what`, hidden when stderr is not a terminal.
    pub fn new(what: &str) -> Self {
        use std::io::IsTerminal;
        if !std::io::stderr().is_terminal() {
            return Self(indicatif::ProgressBar::hidden());
        }
        let pb = indicatif::ProgressBar::new_spinner();
        if let Ok(style) = indicatif::ProgressStyle::with_template("{spinner} {msg} ({elapsed})") {
            pb.set_style(style);
        }
        pb.set_message(what.to_string());
        pb.enable_steady_tick(std::time::Duration::from_millis(120));
        Self(pb)
    }
}

impl Drop for Spinner {
    fn drop(&mut self) {
        self.0.finish_and_clear();
    }
}
