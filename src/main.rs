//! `hri-bench`: the command line of the bench. It parses arguments, shows progress and prints;
//! the loop itself is the `hri_bench` library.

mod cli;

use std::process::ExitCode;

use clap::Parser;

fn main() -> ExitCode {
    hri_bench::process::keep_large_allocations();
    let args = cli::Cli::parse();
    cli::install_logger(args.verbose);
    // Ctrl-C: stop at the next frame, write the report and finish the trace (indexed, valid).
    let _ = ctrlc::set_handler(|| {
        hri_bench::runner::INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
    });
    match cli::run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(error) => {
            eprintln!("error: {error:#}");
            ExitCode::FAILURE
        }
    }
}
