//! Camera faults a detector meets on a real robot, injected into a run's frames (`--faults`):
//! dropped frames (single or in bursts), frozen frames (the previous image again), black
//! frames, and exposure flicker (every frame's brightness scaled by a random gain). Seeded by
//! each case's seed, so a run is as repeatable with faults as without; each case's score lists
//! what was injected where ([`InjectedFaults`]).
//!
//! A dropped frame is not published at all (no image, camera info or arm state): the nodes
//! never see it, the runner waits for no answer to it and the arm keeps its last command.
//!
//! In real time two delivery faults join them: jitter (each frame's messages go out after a
//! random delay of up to `jitter` ms, within its frame period) and reordering (a share
//! `reorder` of frames goes out after the next frame's). Lockstep refuses them: there the sim
//! waits for every frame's answers, so nothing can arrive late or out of order.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
pub use crate::reporting::score::InjectedFaults;

/// Rates of each fault, per frame.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FaultSpec {
    /// Share of frames dropped (in bursts of mean length [`Self::burst`]).
    pub drop: f64,
    /// Mean length of a burst of dropped frames (≥ 1).
    pub burst: f64,
    /// Share of frames frozen (the previous image published again).
    pub freeze: f64,
    /// Share of frames black.
    pub black: f64,
    /// Flicker amplitude: each frame's pixels scaled by 1 ± up to this (0: none; < 1).
    pub flicker: f64,
    /// Real time: each frame's delivery delayed by up to this, ms (uniform).
    #[serde(default)]
    pub jitter: f64,
    /// Real time: share of frames delivered after the next one.
    #[serde(default)]
    pub reorder: f64,
}

/// How one frame's messages go out in real time.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Delivery {
    /// Delay before they go out, ms.
    pub delay_ms: f64,
    /// Held back and sent after the next frame's.
    pub after_next: bool,
}

/// What happens to one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FrameFault {
    /// Delivered as rendered.
    Clean,
    /// Not delivered.
    Dropped,
    /// The previous delivered image instead.
    Frozen,
    /// All pixels zero.
    Black,
    /// Pixels scaled by the gain.
    Flicker(f32),
}

impl FaultSpec {
    /// Parses `drop=0.05,burst=3,freeze=0.02,black=0.01,flicker=0.3` (any subset; `none` for
    /// no faults), naming a bad key or value.
    pub fn parse(text: &str) -> Result<Self> {
        let mut spec = Self {
            burst: 1.0,
            ..Self::default()
        };
        if text.trim() == "none" {
            return Ok(spec);
        }
        for part in text.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let bad = |reason: &str| Error::invalid(format!("--faults {part}"), reason.to_owned());
            let (key, value) = part
                .split_once('=')
                .ok_or_else(|| bad("expected KEY=VALUE"))?;
            let value: f64 = value
                .trim()
                .parse()
                .map_err(|_| bad("expected a number after ="))?;
            let (slot, valid) = match key.trim() {
                "drop" => (&mut spec.drop, (0.0..1.0).contains(&value)),
                "freeze" => (&mut spec.freeze, (0.0..1.0).contains(&value)),
                "black" => (&mut spec.black, (0.0..1.0).contains(&value)),
                "flicker" => (&mut spec.flicker, (0.0..1.0).contains(&value)),
                "reorder" => (&mut spec.reorder, (0.0..1.0).contains(&value)),
                "jitter" => (&mut spec.jitter, (0.0..=1000.0).contains(&value)),
                "burst" => (&mut spec.burst, value >= 1.0 && value.is_finite()),
                _ => {
                    return Err(bad(
                        "unknown fault; expected drop, burst, freeze, black, flicker, jitter or reorder",
                    ));
                }
            };
            if !valid {
                return Err(bad(if key.trim() == "burst" {
                    "expected a mean burst length of at least 1 frame"
                } else if key.trim() == "jitter" {
                    "expected a delay from 0 to 1000 ms"
                } else {
                    "expected a share from 0 up to (not including) 1"
                }));
            }
            *slot = value;
        }
        if spec.drop + spec.freeze + spec.black >= 1.0 {
            return Err(Error::invalid(
                format!("--faults {text}"),
                "drop + freeze + black must stay below 1: some frames must arrive",
            ));
        }
        Ok(spec)
    }

    /// Whether it injects anything.
    #[must_use]
    pub fn is_none(&self) -> bool {
        self.drop == 0.0
            && self.freeze == 0.0
            && self.black == 0.0
            && self.flicker == 0.0
            && !self.delivers_late()
    }

    /// Whether it delays or reorders deliveries (real time only).
    #[must_use]
    pub fn delivers_late(&self) -> bool {
        self.jitter > 0.0 || self.reorder > 0.0
    }

    /// How each of `frames` frames goes out, drawn from `seed` on a stream of its own; a
    /// delay stays inside the frame period (`period_ms`), and the last frame is never held.
    #[must_use]
    pub fn delivery(&self, seed: u64, frames: u64, period_ms: f64) -> Vec<Delivery> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        rng.set_stream(0xDE11);
        (0..frames)
            .map(|k| {
                let delay: f64 = rng.random();
                let held: f64 = rng.random();
                Delivery {
                    delay_ms: (delay * self.jitter).min(0.9 * period_ms),
                    after_next: held < self.reorder && k + 1 < frames,
                }
            })
            .collect()
    }

    /// The spec as `--faults` takes it.
    #[must_use]
    pub fn label(&self) -> String {
        let mut label = format!(
            "drop={},burst={},freeze={},black={},flicker={}",
            self.drop, self.burst, self.freeze, self.black, self.flicker
        );
        if self.delivers_late() {
            label.push_str(&format!(",jitter={},reorder={}", self.jitter, self.reorder));
        }
        label
    }

    /// Each of `frames` frames' fault, drawn from `seed` (a case's seed): bursts of drops start
    /// at a rate that makes `drop` the long-run share, with geometric lengths of mean `burst`.
    #[must_use]
    pub fn schedule(&self, seed: u64, frames: u64) -> Vec<FrameFault> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        // A stream of its own: the faults never shift the case's other draws.
        rng.set_stream(0xFA17);
        let start = if self.drop > 0.0 {
            // Share d of frames in bursts of mean b: a burst starts on a clean frame with
            // probability d / (b (1 − d) + d).
            self.drop / (self.burst * (1.0 - self.drop) + self.drop)
        } else {
            0.0
        };
        let mut left_in_burst = 0u64;
        (0..frames)
            .map(|_| {
                if left_in_burst == 0 && start > 0.0 && rng.random_bool(start.min(1.0)) {
                    left_in_burst = geometric(&mut rng, self.burst);
                }
                let fault = if left_in_burst > 0 {
                    left_in_burst -= 1;
                    FrameFault::Dropped
                } else {
                    let u: f64 = rng.random();
                    if u < self.freeze {
                        FrameFault::Frozen
                    } else if u < self.freeze + self.black {
                        FrameFault::Black
                    } else {
                        FrameFault::Clean
                    }
                };
                let gain: f64 = rng.random_range(-1.0..1.0);
                match fault {
                    FrameFault::Clean if self.flicker > 0.0 => {
                        #[allow(clippy::cast_possible_truncation)] // a gain near 1
                        FrameFault::Flicker((1.0 + self.flicker * gain) as f32)
                    }
                    other => other,
                }
            })
            .collect()
    }
}

/// A geometric length ≥ 1 with mean `mean`.
fn geometric(rng: &mut ChaCha8Rng, mean: f64) -> u64 {
    let stop = 1.0 / mean.max(1.0);
    let mut length = 1;
    while length < 10_000 && !rng.random_bool(stop) {
        length += 1;
    }
    length
}

/// The image frame `fault` turns `rgb` into (`previous`: the last image delivered); `None`
/// for a dropped frame.
#[must_use]
pub fn apply(fault: FrameFault, rgb: &[u8], previous: Option<&[u8]>) -> Option<Vec<u8>> {
    match fault {
        FrameFault::Clean => Some(rgb.to_vec()),
        FrameFault::Dropped => None,
        FrameFault::Frozen => Some(previous.unwrap_or(rgb).to_vec()),
        FrameFault::Black => Some(vec![0; rgb.len()]),
        FrameFault::Flicker(gain) => Some(
            rgb.iter()
                .map(|&v| {
                    #[allow(clippy::cast_possible_truncation, clippy::cast_sign_loss)]
                    let scaled = (f32::from(v) * gain).round().clamp(0.0, 255.0) as u8;
                    scaled
                })
                .collect(),
        ),
    }
}

/// The record of `schedule` and `delivery` under `spec`, for the case's score.
#[must_use]
pub fn injected(
    spec: &FaultSpec,
    schedule: &[FrameFault],
    delivery: &[Delivery],
) -> InjectedFaults {
    let frames = |wanted: FrameFault| {
        schedule
            .iter()
            .enumerate()
            .filter(|(_, f)| **f == wanted)
            .map(|(k, _)| k as u64)
            .collect()
    };
    InjectedFaults {
        spec: spec.label(),
        dropped: frames(FrameFault::Dropped),
        frozen: frames(FrameFault::Frozen),
        black: frames(FrameFault::Black),
        flickered: schedule
            .iter()
            .filter(|f| matches!(f, FrameFault::Flicker(_)))
            .count(),
        reordered: delivery
            .iter()
            .enumerate()
            .filter(|(k, d)| d.after_next && schedule.get(*k) != Some(&FrameFault::Dropped))
            .map(|(k, _)| k as u64)
            .collect(),
        max_delay_ms: delivery.iter().map(|d| d.delay_ms).fold(0.0, f64::max),
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    #[test]
    fn specs_parse_and_bad_ones_are_named() {
        let spec = FaultSpec::parse("drop=0.1, burst=3,black=0.02").unwrap();
        assert_eq!((spec.drop, spec.burst, spec.black), (0.1, 3.0, 0.02));
        assert!(FaultSpec::parse("none").unwrap().is_none());
        for (text, expected) in [
            ("drop", "--faults drop: expected KEY=VALUE"),
            ("drop=x", "expected a number"),
            ("drop=1.5", "expected a share"),
            ("burst=0.5", "at least 1 frame"),
            ("smoke=0.1", "unknown fault"),
            ("drop=0.5,freeze=0.3,black=0.3", "must stay below 1"),
        ] {
            let error = FaultSpec::parse(text).err().unwrap().to_string();
            assert!(error.contains(expected), "{text}: {error}");
        }
    }

    /// Delivery faults: delays within the jitter and the frame period, the reordered share as
    /// asked, never the last frame held, seeded.
    #[test]
    fn deliveries_are_seeded_and_keep_their_rates() {
        let spec = FaultSpec::parse("jitter=40,reorder=0.1").unwrap();
        assert!(!spec.is_none() && spec.delivers_late());
        let a = spec.delivery(3, 20_000, 66.7);
        assert_eq!(a, spec.delivery(3, 20_000, 66.7));
        assert!(a.iter().all(|d| (0.0..=40.0).contains(&d.delay_ms)));
        let held = a.iter().filter(|d| d.after_next).count();
        assert!((1_800..2_200).contains(&held), "{held}");
        assert!(!a[a.len() - 1].after_next);
        // A delay never reaches the next frame.
        let short = spec.delivery(3, 100, 30.0);
        assert!(short.iter().all(|d| d.delay_ms <= 27.0 + 1e-9));
        let injected = injected(&spec, &[], &a);
        assert_eq!(injected.reordered.len(), held);
        assert!(injected.max_delay_ms > 39.0);
        assert!(
            FaultSpec::parse("jitter=2000")
                .err()
                .unwrap()
                .to_string()
                .contains("0 to 1000 ms")
        );
    }

    /// The same seed gives the same schedule; the long-run shares are those asked for, and
    /// drops come in bursts of about the mean length.
    #[test]
    fn schedules_are_seeded_and_keep_their_rates() {
        let spec = FaultSpec::parse("drop=0.1,burst=4,freeze=0.05,black=0.02,flicker=0.2").unwrap();
        let a = spec.schedule(7, 40_000);
        assert_eq!(a, spec.schedule(7, 40_000));
        assert_ne!(a, spec.schedule(8, 40_000));
        let injected = injected(&spec, &a, &[]);
        #[allow(clippy::cast_precision_loss)]
        let share = |n: usize| n as f64 / 40_000.0;
        assert!(
            (share(injected.dropped.len()) - 0.1).abs() < 0.01,
            "{}",
            injected.dropped.len()
        );
        // Freeze and black are drawn on the frames not dropped.
        assert!((share(injected.frozen.len()) - 0.045).abs() < 0.006);
        assert!((share(injected.black.len()) - 0.018).abs() < 0.004);
        let bursts = injected
            .dropped
            .windows(2)
            .filter(|w| w[1] != w[0] + 1)
            .count()
            + 1;
        #[allow(clippy::cast_precision_loss)]
        let mean = injected.dropped.len() as f64 / bursts as f64;
        assert!((mean - 4.0).abs() < 0.4, "mean burst {mean}");
        assert!(injected.flickered > 30_000);
    }

    #[test]
    fn each_fault_changes_the_image_as_it_says() {
        let rgb = [10u8, 200, 250];
        let previous = [1u8, 2, 3];
        assert_eq!(apply(FrameFault::Clean, &rgb, None).unwrap(), rgb);
        assert_eq!(apply(FrameFault::Dropped, &rgb, None), None);
        assert_eq!(
            apply(FrameFault::Frozen, &rgb, Some(&previous)).unwrap(),
            previous
        );
        assert_eq!(apply(FrameFault::Black, &rgb, None).unwrap(), [0, 0, 0]);
        assert_eq!(
            apply(FrameFault::Flicker(1.2), &rgb, None).unwrap(),
            [12, 240, 255]
        );
    }
}
