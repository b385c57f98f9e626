//! `hri-bench`: the command-line front end of the bench.

mod bus;
mod cli;
mod nodes;
mod onnx_intent;
mod runner;
mod score;
mod topics;
mod trace;
mod tune;
mod world;

use std::process::ExitCode;

use clap::Parser;

/// Keeps freed large blocks in the heap instead of returning them to the kernel. The renderer
/// and perception allocate and free megabyte buffers every frame; with glibc's defaults each
/// comes back as fresh zeroed pages, and those page faults cost about a quarter of a rendered
/// frame on lavapipe (bench render: 45 → 35 ms with 3 people on one core).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
#[allow(unsafe_code)]
fn keep_large_allocations() {
    const THRESHOLD: libc::c_int = 256 << 20;
    // SAFETY: mallopt only sets allocator tuning values; it is called once, first thing in
    // main, before any other thread exists.
    unsafe {
        libc::mallopt(libc::M_MMAP_THRESHOLD, THRESHOLD);
        libc::mallopt(libc::M_TRIM_THRESHOLD, THRESHOLD);
    }
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn keep_large_allocations() {}

fn main() -> ExitCode {
    keep_large_allocations();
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
