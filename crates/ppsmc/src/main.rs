//! The `ppsmc` binary: parse, run, print errors with their context, exit code.

use clap::Parser;
use std::process::ExitCode;

/// Restores the default SIGPIPE action, so that `ppsmc ... | head` ends quietly like
/// other command-line tools instead of panicking on a closed stdout.
#[cfg(unix)]
#[allow(unsafe_code)]
fn reset_sigpipe() {
    // SAFETY: called once at start-up, before any other thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

#[cfg(not(unix))]
fn reset_sigpipe() {}

fn main() -> ExitCode {
    reset_sigpipe();
    ppsmc::interrupt::install();
    let cli = ppsmc::cli::Cli::parse();
    match ppsmc::cli::run(cli) {
        Ok(code) => ExitCode::from(code),
        Err(f) => {
            eprintln!("error: {:#}", f.error);
            ExitCode::from(f.code)
        }
    }
}
