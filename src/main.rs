//! `hri-bench`: the command-line front end of the bench.

mod bus;
mod cli;
mod digest;
mod nodes;
mod onnx_intent;
mod process;
mod runner;
mod score;
mod topics;
mod trace;
mod tune;
mod world;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    process::keep_large_allocations();
    let args = cli::Cli::parse();
    env_logger_init(args.verbose);
    // Ctrl-C: stop at the next frame, write the report and finish the trace (indexed, valid).
    let _ = ctrlc::set_handler(|| {
        runner::INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
    });
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}

/// Library warnings (`log::warn!`) go to stderr; `-v` adds info, `-vv` debug.
fn env_logger_init(verbosity: u8) {
    let level = match verbosity {
        0 => log::LevelFilter::Warn,
        1 => log::LevelFilter::Info,
        _ => log::LevelFilter::Debug,
    };
    log::set_max_level(level);
    // A failure here only means a logger was already installed.
    let _ = log::set_logger(&cli::STDERR_LOGGER);
}
