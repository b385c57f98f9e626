//! The warm-up of a track, one rule for the whole bench.
//!
//! A frame's intent probability is the model's output for the window of the T frames ending at
//! it (the paper's 15-frame windows, §IV-A). A track's first T − 1 frames have no full window,
//! so they have **no probability**: the intent node sends `null` for them, no k_run decision
//! counts them, and no metric scores them (reports give the share of such frames as coverage).
//! The intent node, `intent eval`, the paper protocol, `tune --oracle` and `replay` all apply
//! this rule, through [`has_full_window`] or [`mask`].

/// Whether a track that has had `frames_seen` frames, this one included, has a full window of
/// `window` frames now.
#[must_use]
pub fn has_full_window(frames_seen: usize, window: usize) -> bool {
    frames_seen >= window.max(1)
}

/// Per-frame model outputs of one track (frame 0 first) → its probabilities: `None` for the
/// first `window − 1` frames.
#[must_use]
pub fn mask(outputs: &[f64], window: usize) -> Vec<Option<f64>> {
    outputs
        .iter()
        .enumerate()
        .map(|(i, &p)| has_full_window(i + 1, window).then_some(p))
        .collect()
}

/// The frames of a track that have a probability: `(labels, probabilities)` without the
/// warm-up frames, for metrics over what the detector could judge.
#[must_use]
pub fn scored(labels: &[u8], probabilities: &[Option<f64>]) -> (Vec<u8>, Vec<f64>) {
    labels
        .iter()
        .zip(probabilities)
        .filter_map(|(&l, p)| p.map(|p| (l, p)))
        .unzip()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_first_window_minus_one_frames_have_no_probability() {
        let outputs: Vec<f64> = (0..20).map(|i| f64::from(i) / 20.0).collect();
        let masked = mask(&outputs, 15);
        assert_eq!(masked.iter().filter(|p| p.is_none()).count(), 14);
        assert_eq!(masked[13], None);
        assert_eq!(masked[14], Some(0.7));
        assert!(!has_full_window(14, 15) && has_full_window(15, 15));
        let labels: Vec<u8> = (0..20).map(|i| u8::from(i >= 10)).collect();
        let (l, p) = scored(&labels, &masked);
        assert_eq!((l.len(), p.len()), (6, 6));
        assert!(l.iter().all(|&v| v == 1));
    }
}
