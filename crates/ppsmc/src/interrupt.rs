//! SIGINT, SIGTERM and SIGHUP (a closed terminal): a sweep stops cleanly at its next chunk (its saved chunks kept
//! for `--resume`, exit 130 / 143); any other command, or a sweep past its runs, removes
//! its temporary result folder and lock file ([`ppsmc_engine::output::abort_pending`])
//! and exits at once with 128 + the signal. The previous result folder is untouched in
//! both cases.

use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

/// The first signal received (0: none).
static SIGNAL: AtomicI32 = AtomicI32::new(0);
/// Whether a sweep is running chunks and polls [`requested`].
static COOPERATIVE: AtomicBool = AtomicBool::new(false);

/// Starts the thread that handles SIGINT, SIGTERM and SIGHUP (once, at start-up).
#[cfg(unix)]
pub fn install() {
    use signal_hook::consts::{SIGHUP, SIGINT, SIGTERM};
    let Ok(mut signals) = signal_hook::iterator::Signals::new([SIGINT, SIGTERM, SIGHUP]) else {
        return; // the default actions stay: the process ends, temporaries are left
    };
    std::thread::spawn(move || {
        for sig in signals.forever() {
            let first = SIGNAL
                .compare_exchange(0, sig, Ordering::SeqCst, Ordering::SeqCst)
                .is_ok();
            if first && COOPERATIVE.load(Ordering::SeqCst) {
                continue; // the sweep stops at its next chunk
            }
            ppsmc_engine::output::abort_pending();
            eprintln!("\ninterrupted by {}: no result folder written", name(sig));
            std::process::exit(128 + sig);
        }
    });
}

/// No signal handling off Unix.
#[cfg(not(unix))]
pub fn install() {}

/// The signal received, if any.
pub fn requested() -> Option<i32> {
    match SIGNAL.load(Ordering::SeqCst) {
        0 => None,
        s => Some(s),
    }
}

/// While alive, a signal asks the sweep to stop instead of ending the process.
#[derive(Debug)]
pub struct Listening(());

impl Listening {
    /// Starts listening.
    pub fn start() -> Self {
        COOPERATIVE.store(true, Ordering::SeqCst);
        Self(())
    }
}

impl Drop for Listening {
    fn drop(&mut self) {
        COOPERATIVE.store(false, Ordering::SeqCst);
    }
}

/// The signal's name.
pub fn name(sig: i32) -> &'static str {
    match sig {
        1 => "SIGHUP",
        2 => "SIGINT",
        15 => "SIGTERM",
        _ => "a signal",
    }
}

/// A sweep stopped by a signal: the message and the exit code 128 + signal.
#[derive(Debug, thiserror::Error)]
#[error("{message}")]
pub struct Stopped {
    /// 130 (SIGINT), 143 (SIGTERM) or 129 (SIGHUP).
    pub code: u8,
    /// What was saved and how to resume.
    pub message: String,
}

/// `arg` quoted for a POSIX shell when it needs it.
pub fn shell_word(arg: &str) -> String {
    let plain = !arg.is_empty()
        && arg
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || "-_./=:,@+%".contains(c));
    if plain {
        arg.to_string()
    } else {
        format!("'{}'", arg.replace('\'', r"'\''"))
    }
}

/// This process's command line, for the lock file (`ppsmc sweep x.toml --out d`).
pub fn command_line() -> String {
    let mut words: Vec<String> = std::env::args().skip(1).map(|a| shell_word(&a)).collect();
    words.insert(0, "ppsmc".into());
    words.join(" ")
}
