//! Sliding windows of T frames over each track (stride 1), the unit of training and of the
//! paper's sequence-level evaluation.

use crate::data::Track;
use crate::features::FEATURE_DIM;
use crate::normalize::Normalizer;

/// One window: T normalised feature vectors and their frame labels.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Index of the track in the slice given to [`windows`].
    pub track: usize,
    /// Index of the window's first frame in the track.
    pub start: usize,
    /// Features, T × 58.
    pub features: Vec<[f32; FEATURE_DIM]>,
    /// Frame labels, T.
    pub labels: Vec<u8>,
}

/// All windows of `length` frames over every track (tracks shorter than `length` give none),
/// normalised with `normalizer`.
#[must_use]
pub fn windows(tracks: &[Track], length: usize, normalizer: &Normalizer) -> Vec<Window> {
    let mut out = Vec::new();
    for (t, track) in tracks.iter().enumerate() {
        if length == 0 || track.rows.len() < length {
            continue;
        }
        let normalised: Vec<[f32; FEATURE_DIM]> = track
            .rows
            .iter()
            .map(|r| normalizer.apply(&r.features))
            .collect();
        for start in 0..=track.rows.len() - length {
            out.push(Window {
                track: t,
                start,
                features: normalised[start..start + length].to_vec(),
                labels: track.rows[start..start + length]
                    .iter()
                    .map(|r| r.label)
                    .collect(),
            });
        }
    }
    out
}
