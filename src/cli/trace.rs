//! `trace check FILE` (or `info`): what a trace holds — its cases and their time ranges — and
//! what was lost if the process writing it died. `trace split FILE --case NAME`: one case as a
//! trace of its own. `trace sheet FILE`: a contact sheet of each case in it.

use std::path::PathBuf;

use anyhow::bail;
use clap::Subcommand;

#[derive(Debug, Subcommand)]
pub enum TraceCommand {
    /// Read a trace as far as it goes: its cases with their time ranges, messages per
    /// channel, frames, and where it was cut if it was; non-zero exit when something was lost.
    #[command(visible_alias = "info")]
    Check {
        /// The MCAP trace.
        file: PathBuf,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Draw a contact sheet of each case in a trace (frames with boxes, track ids and
    /// probabilities; the probability over time with τ, the onset window and the decisions).
    Sheet {
        /// The MCAP trace.
        file: PathBuf,
        /// Output folder: one `contact-sheet-<case>.png` per case.
        #[arg(long)]
        out: PathBuf,
        /// Only the case of this name (`name#variant`).
        #[arg(long)]
        case: Option<String>,
    },
    /// Write one case of a trace to a trace of its own (its messages, times kept).
    Split {
        /// The MCAP trace.
        file: PathBuf,
        /// The case's name (`name#variant`, as `trace info` lists them).
        #[arg(long)]
        case: String,
        /// The MCAP file to write.
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn run(command: &TraceCommand) -> anyhow::Result<()> {
    let (file, json) = match command {
        TraceCommand::Check { file, json } => (file, json),
        TraceCommand::Sheet { file, out, case } => return sheet(file, out, case.as_deref()),
        TraceCommand::Split { file, case, out } => {
            let range = hri_bench::wire::trace::split_case(file, case, out)?;
            println!(
                "{}: {} ({} frames, {:.2} s)",
                out.display(),
                range.name,
                range.frames,
                (range.end_ns - range.start_ns) as f64 / 1e9
            );
            return Ok(());
        }
    };
    let check = hri_bench::wire::trace::check_trace(file)?;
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
        let origin = check.case_ranges.first().map_or(0, |r| r.start_ns);
        for range in &check.case_ranges {
            println!(
                "  case {:<40} {:>9.2} s – {:>9.2} s  {} frames",
                range.name,
                (range.start_ns - origin) as f64 / 1e9,
                (range.end_ns - origin) as f64 / 1e9,
                range.frames
            );
        }
        if origin > 0 {
            println!("  times from the trace's start, {origin} ns after the Unix epoch");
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

fn sheet(file: &std::path::Path, out: &std::path::Path, only: Option<&str>) -> anyhow::Result<()> {
    let cases = hri_bench::wire::trace::read_trace(file)?;
    hri_bench::error::create_dir(out)?;
    let mut drawn = 0;
    for case in cases
        .iter()
        .filter(|c| only.is_none_or(|name| c.case.name == name))
    {
        let name = format!(
            "contact-sheet-{}.png",
            hri_bench::reporting::contact_sheet::file_stem(&case.case.name)
        );
        hri_bench::reporting::contact_sheet::write(case, &out.join(&name))?;
        println!("{}", out.join(&name).display());
        drawn += 1;
    }
    if drawn == 0 {
        bail!(
            "{}: no case named {} in this trace",
            file.display(),
            only.unwrap_or("")
        );
    }
    Ok(())
}
