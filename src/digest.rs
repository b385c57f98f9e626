//! FNV-1a, 64 bit: a tiny, dependency-free digest that is stable across platforms and runs,
//! for "same input, same bits" checks and cache keys.

/// A running FNV-1a digest.
pub(crate) struct Digest(u64);

impl Digest {
    /// The empty digest.
    pub(crate) fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }

    /// Adds bytes.
    pub(crate) fn update_bytes(&mut self, bytes: &[u8]) {
        for &byte in bytes {
            self.0 ^= u64::from(byte);
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// Adds the exact bits of each value.
    pub(crate) fn update_f64s(&mut self, values: &[f64]) {
        for value in values {
            self.update_bytes(&value.to_bits().to_le_bytes());
        }
    }

    /// The digest so far.
    pub(crate) fn value(&self) -> u64 {
        self.0
    }
}
