//! Every file of a report folder, written together: the reports know their own JSON, Markdown
//! and JUnit, [`crate::reporting::html`] renders them as pages, and this module, above both, puts them
//! into a folder (so that neither the reports nor the pages depend on each other both ways).

use std::path::Path;

use crate::error::{Error, Result};
use crate::reporting::compare::Comparison;
use crate::reporting::report::Report;

/// Writes `report.json`, `report.md`, `junit.xml` and `report.html` into `dir`.
pub fn write_report(report: &Report, dir: &Path) -> Result<()> {
    crate::error::create_dir(dir)?;
    let json = serde_json::to_string_pretty(report)
        .map_err(|e| Error::invalid("report", e.to_string()))?;
    for (name, text) in [
        ("report.json", json),
        ("report.md", report.markdown()),
        ("junit.xml", report.junit()),
        ("report.html", crate::reporting::html::report(report)),
    ] {
        crate::error::write(&dir.join(name), text)?;
    }
    Ok(())
}

/// Writes `compare.json`, `compare.md`, `junit.xml` and `report.html` into `dir`.
pub fn write_comparison(comparison: &Comparison, dir: &Path) -> Result<()> {
    crate::error::create_dir(dir)?;
    let json = serde_json::to_string_pretty(comparison)
        .map_err(|e| Error::invalid("comparison", e.to_string()))?;
    crate::error::write(&dir.join("compare.json"), json)?;
    crate::error::write(&dir.join("compare.md"), comparison.markdown())?;
    crate::error::write(&dir.join("junit.xml"), comparison.junit())?;
    crate::error::write(
        &dir.join("report.html"),
        crate::reporting::html::comparison(comparison),
    )
}
