//! `generate`: whole cases sampled from the behaviour grammar, each a concrete scenario file.

use std::path::PathBuf;

use clap::Args;
use hri_bench::progress;
use hri_bench::tools::generate::{GenerateOptions, generate};

#[derive(Debug, Args)]
pub struct GenerateArgs {
    /// Cases to write.
    #[arg(long, default_value_t = 24)]
    count: usize,
    /// Seed of every draw: the same seed writes the same files.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Folder for the scenario files and generated.json.
    #[arg(long)]
    out: PathBuf,
    /// At most this many people in a case (1–4).
    #[arg(long, default_value_t = 4)]
    max_people: usize,
    /// Camera faults written into every case (`--faults` syntax: drop=0.05,burst=3,...).
    #[arg(long)]
    faults: Option<String>,
}

pub fn run(args: &GenerateArgs) -> anyhow::Result<()> {
    let assets = hri_sim::human::HumanAssets::load(&hri_bench::paths::asset_dir())?;
    let options = GenerateOptions {
        count: args.count,
        seed: args.seed,
        out: args.out.clone(),
        max_people: args.max_people,
        faults: args.faults.clone(),
    };
    let bar = progress::bar(args.count as u64, "generating cases");
    let generated = generate(&options, &assets, |case| {
        let people: Vec<&str> = case.people.iter().map(|p| p.behaviour.as_str()).collect();
        progress::say(
            &bar,
            format!(
                "{}: {}{}",
                case.file.display(),
                people.join(", "),
                if case.rejected > 0 {
                    format!(" ({} draws refused by the binding check)", case.rejected)
                } else {
                    String::new()
                }
            ),
        );
        bar.inc(1);
    });
    bar.finish_and_clear();
    let generated = generated?;
    let cues = &generated.cues;
    println!(
        "{} cases in {}; generated.json lists each one's people and cues",
        generated.cases.len(),
        args.out.display()
    );
    println!(
        "cue                  with intent ({:>3})  without ({:>3})",
        cues.intending, cues.not_intending
    );
    for (i, cue) in ["looks at the robot", "smiles", "waves"].iter().enumerate() {
        println!(
            "{cue:<20} {:>17.2}  {:>13.2}",
            cues.with_intent[i], cues.without_intent[i]
        );
    }
    println!("run them: hri-bench run {}", args.out.display());
    Ok(())
}
