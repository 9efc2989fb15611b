//! The `flexlink` binary: parse arguments, load the scenario, call the library, map errors to
//! exit codes (SPEC.md "Exit codes": 0 success, 2 bad command line or scenario, 1 failure while
//! running).

mod cli;
mod commands;

use std::io::Write;
use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    let cli = match cli::Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let _ = e.print();
            return if e.use_stderr() {
                ExitCode::from(2)
            } else {
                ExitCode::SUCCESS
            };
        }
    };
    // SIGINT / SIGTERM: remove the temporaries being written, say so, exit 1 (SPEC.md:
    // failure while running); every output holds its old or its new complete content.
    // The bars are cleared first: the message starts on its own line, not on a bar's.
    let _ = ctrlc::set_handler(|| {
        flexlink::progress::clear_all();
        flexlink::output::interrupt_and_exit()
    });
    // `ulimit -f`: without this SIGXFSZ kills the process with no message; ignored, the write
    // fails with EFBIG and the run ends as for a full disk (exit 1, the message, no temporary).
    // SAFETY: setting a signal's disposition to SIG_IGN, before any other thread starts.
    unsafe {
        libc::signal(libc::SIGXFSZ, libc::SIG_IGN);
    }
    match commands::run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            // a closed stderr is no reason to panic
            let _ = writeln!(std::io::stderr(), "error: {}", message(&e));
            ExitCode::from(exit_code(&e))
        }
    }
}

/// The error and its chain of sources, `outer: inner: ...`.
fn message(e: &commands::CommandError) -> String {
    let mut text = e.to_string();
    let mut source = std::error::Error::source(e);
    while let Some(s) = source {
        text.push_str(": ");
        text.push_str(&s.to_string());
        source = s.source();
    }
    text
}

/// SPEC.md "Exit codes": 2 for the user's input (the scenario, the flags), 1 for a failure
/// while running.
fn exit_code(e: &commands::CommandError) -> u8 {
    if e.is_usage() {
        2
    } else {
        1
    }
}
