//! `trace check FILE`: what a trace holds, and what was lost if the process writing it died.
//! `trace sheet FILE`: a contact sheet of each case in it.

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
}

pub fn run(command: &TraceCommand) -> anyhow::Result<()> {
    let (file, json) = match command {
        TraceCommand::Check { file, json } => (file, json),
        TraceCommand::Sheet { file, out, case } => return sheet(file, out, case.as_deref()),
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
