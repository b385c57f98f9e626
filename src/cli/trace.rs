//! `trace check FILE`: what a trace holds, and what was lost if the process writing it died.

use std::path::PathBuf;

use anyhow::bail;
use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum TraceCommand {
    /// Read a trace as far as it goes: messages per channel, cases, frames, and where it was
    /// cut if it was; non-zero exit when something was lost.
    Check {
        /// The MCAP trace.
        file: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

pub fn run(command: &TraceCommand) -> anyhow::Result<()> {
    let TraceCommand::Check { file, json } = command;
    let check = hri_bench::trace::check_trace(file)?;
    if *json {
        println!("{}", serde_json::to_string_pretty(&check)?);
    } else {
        println!(
            "{}: {} bytes, {} messages, {} cases, {} frames, {}",
            file.display(),
            check.bytes,
            check.messages,
            check.cases,
            check.frames,
            if check.finished {
                "finished and indexed"
            } else {
                "NOT finished"
            }
        );
        match check.format {
            Some(format) => println!("  trace format {format}"),
            None => {
                println!("  no hri-bench trace-format record (another tool, or an older hri-bench)")
            }
        }
        for (channel, count) in &check.channels {
            println!("  {channel:<24} {count}");
        }
    }
    if let Some(lost) = &check.lost {
        bail!("{}: {lost}", file.display());
    }
    Ok(())
}
