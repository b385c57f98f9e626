//! What a search samples: a scenario file's distributions, each a coordinate in [0, 1]
//! (its quantile), and a point of that cube written back as a concrete scenario file.
//!
//! A uniform point of the cube is a draw from the file's own distributions (each coordinate
//! is mapped through its distribution's quantile function), so a failure rate over uniform
//! points is the rate over the scenario as written.
//!
//! A target may also be a generator configuration, a file with a `[generator]` table
//! (`max_people`): then each coordinate is one of the behaviour grammar's draws in order
//! (`draw01`, `draw02`, …; [`GENERATOR_DRAWS`] of them, later draws from the sample's seed),
//! and a point is a whole generated case.

use std::path::{Path, PathBuf};

use hri_scenarios::{Num, Parameter, Scenario};

use crate::error::{Error, Result};
use crate::reporting::stats::gamma_p;

/// The grammar's draws a generator target's points set (the rest come from the sample's
/// seed): enough for a case's people count, behaviours, and the first people's paths and cues.
pub const GENERATOR_DRAWS: usize = 48;

/// A scenario file and its distributions, or a generator configuration and its draws.
#[derive(Debug, Clone)]
pub struct Space {
    /// The file.
    pub path: PathBuf,
    /// Its text.
    pub source: String,
    /// Its name.
    pub name: String,
    /// Its distributions, in draw order (a generator's: its draws, each uniform on [0, 1]).
    pub parameters: Vec<Parameter>,
    /// A generator target's `max_people`.
    pub generator: Option<usize>,
}

/// A generator configuration's `[generator]` table.
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct GeneratorTable {
    #[serde(default = "four")]
    max_people: usize,
}

fn four() -> usize {
    4
}

#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct GeneratorFile {
    generator: GeneratorTable,
}

/// The standard normal CDF: Φ(x) = (1 + sign(x) P(½, x²/2)) / 2.
fn normal_cdf(x: f64) -> f64 {
    0.5 * (1.0 + x.signum() * gamma_p(0.5, 0.5 * x * x))
}

/// The standard normal quantile, by bisection on [`normal_cdf`], within ±4 (the range the
/// scenario loader checks a normal's draws against).
fn normal_quantile(q: f64) -> f64 {
    let (mut low, mut high) = (-4.0, 4.0);
    for _ in 0..60 {
        let mid = 0.5 * (low + high);
        if normal_cdf(mid) < q {
            low = mid;
        } else {
            high = mid;
        }
    }
    0.5 * (low + high)
}

/// The value at quantile `q` ∈ [0, 1] of a distribution.
#[must_use]
pub fn quantile(num: &Num, q: f64) -> f64 {
    let q = q.clamp(0.0, 1.0);
    match *num {
        Num::Fixed(v) => v,
        Num::Uniform { uniform: [a, b] } => a + q * (b - a),
        Num::Normal { normal: [mean, sd] } => mean + sd * normal_quantile(q),
    }
}

/// A number as a scenario file holds it: four decimals, no `-0`.
fn number(value: f64) -> String {
    let text = format!("{value:.4}");
    if text == "-0.0000" {
        "0.0000".to_owned()
    } else {
        text
    }
}

/// Whether a line sets one of the top-level keys a concrete file writes itself.
fn sets_own_key(line: &str) -> bool {
    let trimmed = line.trim_start();
    ["name", "seed", "variants"].iter().any(|key| {
        trimmed
            .strip_prefix(key)
            .is_some_and(|rest| rest.trim_start().starts_with('='))
    })
}

impl Space {
    /// Reads `path`; refuses a file without a distribution (nothing to search).
    pub fn load(path: &Path) -> Result<Self> {
        let bytes = crate::error::read(path)?;
        let source = String::from_utf8(bytes)
            .map_err(|_| Error::bad_file(path, "not UTF-8 text; expected a scenario file"))?;
        if source.lines().any(|l| l.trim() == "[generator]") {
            return Self::generator(path, source);
        }
        let scenario: Scenario = hri_scenarios::load_str(&source, path)?;
        let parameters = scenario.parameters();
        if parameters.is_empty() {
            return Err(Error::bad_file(
                path,
                "no number is a distribution, so there is nothing to search; write the ones to vary as e.g. `speed = { uniform = [0.8, 1.6] }`",
            ));
        }
        Ok(Self {
            path: path.to_path_buf(),
            source,
            name: scenario.name,
            parameters,
            generator: None,
        })
    }

    fn generator(path: &Path, source: String) -> Result<Self> {
        let file: GeneratorFile = toml::from_str(&source).map_err(|e| {
            Error::bad_file(
                path,
                format!(
                    "{}; expected a generator configuration: [generator] max_people = 1–4",
                    e.message().trim()
                ),
            )
        })?;
        let max_people = file.generator.max_people;
        if !(1..=4).contains(&max_people) {
            return Err(Error::bad_file(
                path,
                format!("generator.max_people = {max_people}: expected 1 to 4"),
            ));
        }
        let name = path.file_stem().map_or_else(
            || "generator".to_owned(),
            |s| s.to_string_lossy().into_owned(),
        );
        let parameters = (1..=GENERATOR_DRAWS)
            .map(|k| Parameter {
                name: format!("draw{k:02}"),
                span: 0..0,
                num: Num::Uniform {
                    uniform: [0.0, 1.0],
                },
            })
            .collect();
        Ok(Self {
            path: path.to_path_buf(),
            source,
            name,
            parameters,
            generator: Some(max_people),
        })
    }

    /// Coordinates of a point.
    #[must_use]
    pub fn dim(&self) -> usize {
        self.parameters.len()
    }

    /// The index of the parameter called `name`, or an error listing them.
    pub fn axis(&self, name: &str) -> Result<usize> {
        self.parameters
            .iter()
            .position(|p| p.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = self.parameters.iter().map(|p| p.name.as_str()).collect();
                Error::invalid(
                    format!("--axes {name}"),
                    format!(
                        "{} has no distribution there; expected one of: {}",
                        self.path.display(),
                        names.join(", ")
                    ),
                )
            })
    }

    /// The parameters' values at point `u` of the cube.
    #[must_use]
    pub fn values(&self, u: &[f64]) -> Vec<f64> {
        self.parameters
            .iter()
            .zip(u)
            .map(|(p, q)| quantile(&p.num, *q))
            .collect()
    }

    /// The file with every distribution replaced by its value, one variant, `name` and `seed`
    /// its own, `header` (comment lines) on top; the rest (comments, criteria) as written.
    #[must_use]
    pub fn concrete(&self, values: &[f64], name: &str, seed: u64, header: &str) -> String {
        if let Some(max_people) = self.generator {
            return crate::tools::generate::case_at_point(values, name, seed, max_people, header);
        }
        let mut text = self.source.clone();
        let mut spans: Vec<(&Parameter, f64)> =
            self.parameters.iter().zip(values.iter().copied()).collect();
        spans.sort_by_key(|(p, _)| std::cmp::Reverse(p.span.start));
        for (parameter, value) in spans {
            text.replace_range(parameter.span.clone(), &number(value));
        }
        let mut out = String::new();
        for line in header.lines() {
            out.push_str("# ");
            out.push_str(line);
            out.push('\n');
        }
        out.push_str(&format!("name = \"{name}\"\nseed = {seed}\nvariants = 1\n"));
        let mut in_table = false;
        for line in text.lines() {
            in_table |= line.trim_start().starts_with('[');
            if !in_table && sets_own_key(line) {
                continue;
            }
            out.push_str(line);
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const TARGET: &str = r#"# An approach.
name = "approach"
seed = 4
variants = 12
duration = { uniform = [9.0, 11.0] }

[[person]]
start = { x = 5.0, y = { uniform = [-1.0, 1.0] }, heading = 180 }
intent_from = 1

[[person.action]]
walk = { to = [[1.5, 0.0]], speed = { normal = [1.1, 0.1] } }
"#;

    fn space() -> Space {
        let dir = std::env::temp_dir().join(format!("hri-space-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let path = dir.join("approach.toml");
        std::fs::write(&path, TARGET).unwrap_or_else(|e| panic!("{e}"));
        Space::load(&path).unwrap_or_else(|e| panic!("{e}"))
    }

    #[test]
    fn quantiles_match_the_distributions() {
        let uniform = Num::Uniform {
            uniform: [2.0, 4.0],
        };
        assert!((quantile(&uniform, 0.25) - 2.5).abs() < 1e-12);
        let normal = Num::Normal { normal: [1.0, 2.0] };
        assert!((quantile(&normal, 0.5) - 1.0).abs() < 1e-9);
        // Φ⁻¹(0.975) = 1.959964.
        assert!((quantile(&normal, 0.975) - (1.0 + 2.0 * 1.959_964)).abs() < 1e-5);
        assert!((normal_cdf(-1.0) - 0.158_655_25).abs() < 1e-7);
    }

    #[test]
    fn a_point_becomes_a_concrete_file_that_loads_to_those_values() {
        let space = space();
        let names: Vec<&str> = space.parameters.iter().map(|p| p.name.as_str()).collect();
        assert_eq!(
            names,
            ["person1.start.y", "person1.action1.speed", "duration"]
        );
        let values = space.values(&[0.75, 0.5, 0.0]);
        assert!((values[0] - 0.5).abs() < 1e-12 && (values[2] - 9.0).abs() < 1e-12);
        let text = space.concrete(&values, "approach-s0003", 77, "found by a test");
        assert!(text.starts_with("# found by a test\nname = \"approach-s0003\"\nseed = 77\n"));
        assert_eq!(text.matches("variants").count(), 1, "{text}");
        assert!(
            !text.contains("uniform") && !text.contains("normal"),
            "{text}"
        );
        let scenario = hri_scenarios::load_str(&text, Path::new("concrete.toml"))
            .unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert!(scenario.parameters().is_empty());
        let case = scenario.case(0);
        assert_eq!(case.name, "approach-s0003");
        assert!((case.people[0].start[1] - 0.5).abs() < 1e-9);
        assert!((case.duration - 9.0).abs() < 1e-9);
    }

    #[test]
    fn a_file_without_distributions_is_refused_by_name() {
        let dir = std::env::temp_dir().join(format!("hri-space-fixed-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap_or_else(|e| panic!("{e}"));
        let path = dir.join("fixed.toml");
        std::fs::write(&path, "name = \"f\"\nduration = 5.0\n").unwrap_or_else(|e| panic!("{e}"));
        let message = Space::load(&path).unwrap_err().to_string();
        assert!(
            message.contains("fixed.toml") && message.contains("nothing to search"),
            "{message}"
        );
    }
}
