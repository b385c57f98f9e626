//! `hri-bench`: the command line of the bench. It parses arguments, shows progress and prints;
//! the loop itself is the `hri_bench` library.

// Long functions are split along their steps: one screen a function.
#![warn(clippy::too_many_lines)]

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    hri_bench::process::keep_large_allocations();
    let args = cli::Cli::parse();
    cli::install_logger(args.verbose);
    // Ctrl-C, SIGTERM (a cancelled CI job) and SIGHUP: stop at the next frame, write the report
    // and finish the trace (indexed, valid).
    let _ = ctrlc::set_handler(|| {
        hri_bench::running::runner::INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
    });
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {}", error_chain(&error));
            ExitCode::FAILURE
        }
    }
}

/// The error and its causes on one line, each cause once: the library's errors already print
/// their source (`file: what: source`), which `{:#}` would repeat.
fn error_chain(error: &anyhow::Error) -> String {
    let mut line = String::new();
    for cause in error.chain() {
        let text = cause.to_string();
        if line.contains(&text) {
            continue;
        }
        if !line.is_empty() {
            line.push_str(": ");
        }
        line.push_str(&text);
    }
    line
}
