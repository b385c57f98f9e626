//! Numbers that may be distributions: `1.2`, `{ uniform = [1.0, 1.4] }`, `{ normal = [1.2, 0.1] }`.

use rand::Rng;
use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize};

/// A fixed number or a distribution drawn once per variant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
#[serde(untagged)]
pub enum Num {
    /// A fixed value.
    Fixed(f64),
    /// Uniform on `[low, high]`.
    Uniform {
        /// `[low, high]`.
        uniform: [f64; 2],
    },
    /// Normal with `[mean, standard deviation]`.
    Normal {
        /// `[mean, sd]`.
        normal: [f64; 2],
    },
}

impl Num {
    /// Draws a value (a fixed number consumes no randomness, so adding a distribution to one
    /// field does not change the draws of the others that come before it).
    pub fn draw(&self, rng: &mut impl Rng) -> f64 {
        match *self {
            Num::Fixed(v) => v,
            Num::Uniform { uniform: [a, b] } => {
                if a == b {
                    a
                } else {
                    rng.random_range(a..=b)
                }
            }
            Num::Normal { normal: [mean, sd] } => {
                // Box–Muller: two uniforms → one standard normal.
                let u1: f64 = rng.random_range(f64::EPSILON..1.0);
                let u2: f64 = rng.random();
                mean + sd * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
            }
        }
    }

    /// The range every draw falls in (normal: ±4 sd), for validation.
    #[must_use]
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Num::Fixed(v) => (v, v),
            Num::Uniform { uniform: [a, b] } => (a, b),
            Num::Normal { normal: [m, s] } => (m - 4.0 * s, m + 4.0 * s),
        }
    }

    /// Why the distribution itself is malformed, if it is.
    #[must_use]
    pub fn problem(&self) -> Option<String> {
        match *self {
            Num::Fixed(v) if !v.is_finite() => Some(format!("{v} is not a finite number")),
            Num::Uniform { uniform: [a, b] } if !(a.is_finite() && b.is_finite() && a <= b) => {
                Some(format!("uniform = [{a}, {b}]: expected finite low <= high"))
            }
            Num::Normal { normal: [m, s] } if !(m.is_finite() && s.is_finite() && s >= 0.0) => {
                Some(format!(
                    "normal = [{m}, {s}]: expected a finite mean and sd >= 0"
                ))
            }
            _ => None,
        }
    }
}

impl From<f64> for Num {
    fn from(v: f64) -> Self {
        Num::Fixed(v)
    }
}

// By hand rather than `untagged`: a wrong value gets an error that says what is expected
// ("untagged enum Num" would mean nothing to someone writing a scenario file).
impl<'de> Deserialize<'de> for Num {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> Result<Self, D::Error> {
        deserializer.deserialize_any(NumVisitor)
    }
}

struct NumVisitor;

impl<'de> Visitor<'de> for NumVisitor {
    type Value = Num;

    fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("a number, { uniform = [low, high] } or { normal = [mean, sd] }")
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Num, E> {
        Ok(Num::Fixed(v))
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Num, E> {
        Ok(Num::Fixed(v as f64))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Num, E> {
        Ok(Num::Fixed(v as f64))
    }

    fn visit_map<A: MapAccess<'de>>(self, mut map: A) -> Result<Num, A::Error> {
        let Some(key) = map.next_key::<String>()? else {
            return Err(de::Error::custom(
                "an empty table: expected { uniform = [low, high] } or { normal = [mean, sd] }",
            ));
        };
        let pair: [f64; 2] = map.next_value()?;
        let num = match key.as_str() {
            "uniform" => Num::Uniform { uniform: pair },
            "normal" => Num::Normal { normal: pair },
            other => return Err(de::Error::unknown_field(other, &["uniform", "normal"])),
        };
        if let Some(extra) = map.next_key::<String>()? {
            return Err(de::Error::custom(format!(
                "`{extra}` after `{key}`: expected one distribution per value"
            )));
        }
        Ok(num)
    }
}
