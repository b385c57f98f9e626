//! Rerunnable speed measurements, each beside a peer where one exists: physics steps/s
//! ([`physics`]), render frames/s vs pyrender ([`render`]), intent training and streaming vs
//! PyTorch (`intent`, in a build with the `reference-engines` feature), perception stages vs Python's onnxruntime ([`perception`]), and the
//! closed loop's real-time factors, bus latency and memory ([`scenario`]), and memory over a long
//! soak ([`soak`]); and how the emotion network reads the rendered faces ([`emotion`]). Ratios come from one
//! run; nothing here asserts a time.

pub mod emotion;
#[cfg(feature = "reference-engines")]
pub mod intent;
pub mod perception;
pub mod physics;
pub mod render;
pub mod robot;
pub mod scenario;
pub mod soak;

use std::ffi::OsStr;
use std::path::Path;
use std::process::Command;

use crate::error::{Error, Result};

/// The median (upper middle) of `values`; NaN when empty.
#[must_use]
pub fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    values.get(values.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Runs a peer's Python script of the repository with `python` and returns the JSON it prints.
pub(crate) fn run_peer_script(
    python: &Path,
    script: &str,
    args: &[&OsStr],
    env: &[(&str, &str)],
) -> Result<serde_json::Value> {
    let script = crate::paths::repository_file(script);
    let mut command = Command::new(python);
    command.arg(&script).args(args);
    for (key, value) in env {
        command.env(key, value);
    }
    let output = command
        .output()
        .map_err(|e| Error::io(python, "cannot run the peer (run scripts/setup)", e))?;
    if !output.status.success() {
        return Err(Error::invalid(
            script.display().to_string(),
            format!(
                "the peer failed: {}",
                String::from_utf8_lossy(&output.stderr)
                    .lines()
                    .last()
                    .unwrap_or("no output")
            ),
        ));
    }
    serde_json::from_slice(&output.stdout).map_err(|e| {
        Error::invalid(
            script.display().to_string(),
            format!("the peer printed no JSON: {e}"),
        )
    })
}

/// A fixed camera looking at `people` standing side by side 3 m away, looking at it (1 s).
pub(crate) fn standing(people: usize) -> Result<hri_scenarios::Case> {
    let mut text = String::from(
        "name = \"bench\"\nduration = 1.0\n[camera]\nmount = \"fixed\"\nposition = [0.0, 0.0, 0.5]\nlook_at = [3.0, 0.0, 0.45]\n",
    );
    for i in 0..people {
        let y = (i as f64 - (people as f64 - 1.0) / 2.0) * 0.8;
        text.push_str(&format!(
            "[[person]]\nbody = {{ gender = {}, shirt = {i}, skin = {i} }}\nstart = {{ x = 3.0, y = {y}, heading = 180 }}\n[[person.action]]\nlook = {{ at = \"robot\" }}\n",
            if i % 2 == 0 { 0.8 } else { 0.2 }
        ));
    }
    Ok(hri_scenarios::load_str(&text, std::path::Path::new("bench.toml"))?.case(0))
}
