//! `hri-bench suite add FAILURE.toml SUITE/`: a counterexample (a concrete case, such as the
//! files `search` keeps under `failures/`) becomes a regression script of a suite.
//!
//! The file must be one concrete case (no distribution, one variant) that binds as a shipped
//! script must ([`Strictness::Suite`]), with a name no script of the suite has. It is copied
//! with a header that says in words what passing it takes (its criteria) and, when `search`
//! found it, what failed.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use hri_intent::DetectorConfig;
use hri_scenarios::{Case, Deadline};
use hri_sim::human::HumanAssets;

use crate::error::{Error, Result};
use crate::running::binding::{Strictness, binding_problems};

/// What `suite add` wrote.
#[derive(Debug, Clone)]
pub struct Added {
    /// The new script.
    pub file: PathBuf,
    /// Its name.
    pub name: String,
    /// Its header (what passing it takes).
    pub header: String,
}

fn deadline(deadline: &Deadline) -> String {
    match deadline {
        Deadline::Seconds(s) => format!("{s} s after their onset"),
        Deadline::Arrival(o) if *o == 0.0 => "their arrival".to_owned(),
        Deadline::Arrival(o) if *o > 0.0 => format!("{o} s after their arrival"),
        Deadline::Arrival(o) => format!("{} s before their arrival", -o),
    }
}

/// The criteria of `case` in words.
#[must_use]
pub fn criteria_in_words(case: &Case) -> Vec<String> {
    let criteria = &case.criteria;
    let mut lines = Vec::new();
    for person in &case.people {
        if person.intent_from.is_some() {
            lines.push(format!(
                "person {} intends from action {}: decided no earlier than {} s from that onset and by {}; the arm greeting them by {}",
                person.id + 1,
                person.intent_from.map_or(0, |a| a + 1),
                criteria.onset_window.0,
                deadline(&criteria.onset_window.1),
                deadline(&criteria.response_within),
            ));
        }
    }
    if criteria.allow_false_alarms {
        lines.push("false alarms are allowed".to_owned());
    } else {
        let others: Vec<String> = case
            .people
            .iter()
            .filter(|p| p.intent_from.is_none())
            .map(|p| (p.id + 1).to_string())
            .collect();
        lines.push(if others.is_empty() {
            "no decision before an onset or on nobody".to_owned()
        } else {
            format!(
                "no decision on person {} (no intent), none before an onset, none on nobody",
                others.join(", ")
            )
        });
    }
    lines
}

/// The reasons `search` recorded for `file`'s full-perception failure, if it kept it.
fn search_reasons(file: &Path) -> Option<Vec<String>> {
    let folder = file.parent()?.parent()?;
    let text = std::fs::read_to_string(folder.join("confirmed.jsonl")).ok()?;
    let stem = file.file_stem()?.to_string_lossy().into_owned();
    text.lines()
        .filter_map(|line| serde_json::from_str::<super::search::Confirmation>(line).ok())
        .find(|c| {
            c.file
                .as_deref()
                .is_some_and(|f| f.ends_with(&format!("{stem}.toml")))
        })
        .map(|c| c.full.reasons)
}

/// Adds `failure` to the suite folder `suite` (as `name`, default its own).
pub fn suite_add(failure: &Path, suite: &Path, name: Option<&str>) -> Result<Added> {
    let scenario = hri_scenarios::load(failure)?;
    if !scenario.parameters().is_empty() || *scenario.variants.get_ref() != 1 {
        return Err(Error::bad_file(
            failure,
            "has distributions or several variants; expected one concrete case (a file `search` kept under failures/, or `generate` wrote)",
        ));
    }
    if !suite.is_dir() {
        return Err(Error::invalid(
            suite.display().to_string(),
            "no such folder; expected a suite folder of scenario files",
        ));
    }
    let name = name.unwrap_or(&scenario.name).to_owned();
    for file in hri_scenarios::scenario_files(suite)? {
        let existing = hri_scenarios::load(&file)?;
        if existing.name == name {
            return Err(Error::bad_file(
                &file,
                format!("already has the name `{name}`; give the new script another (--name)"),
            ));
        }
    }
    let mut case = scenario.case(0);
    case.name.clone_from(&name);
    let assets = HumanAssets::load(&crate::paths::asset_dir())?;
    let problems = binding_problems(&case, &assets, DetectorConfig::default(), Strictness::Suite)?;
    if !problems.is_empty() {
        return Err(Error::bad_file(
            failure,
            format!(
                "cannot judge a detector as a suite's script must: {}",
                problems.join("; ")
            ),
        ));
    }
    let mut header = format!(
        "Regression case `{name}`, added from {}.\n",
        failure.display()
    );
    if let Some(reasons) = search_reasons(failure) {
        let _ = writeln!(
            header,
            "Found failing by `hri-bench search`: {}.",
            reasons.join("; ")
        );
    }
    header.push_str("It passes when:\n");
    for line in criteria_in_words(&case) {
        let _ = writeln!(header, "- {line}");
    }
    let source =
        std::fs::read_to_string(failure).map_err(|e| Error::io(failure, "cannot read", e))?;
    let mut text: String = header.lines().map(|l| format!("# {l}\n")).collect();
    let mut renamed_once = false;
    for line in source.lines() {
        let renamed = !renamed_once
            && line
                .trim_start()
                .strip_prefix("name")
                .is_some_and(|rest| rest.trim_start().starts_with('='));
        if renamed {
            renamed_once = true;
            let _ = writeln!(text, "name = \"{name}\"");
        } else {
            text.push_str(line);
            text.push('\n');
        }
    }
    let file = suite.join(format!("{name}.toml"));
    if file.exists() {
        return Err(Error::bad_file(
            &file,
            "exists; give the new script another --name",
        ));
    }
    crate::error::write(&file, text.as_bytes())?;
    // What was written must load as it was checked.
    hri_scenarios::load(&file)?;
    Ok(Added { file, name, header })
}
