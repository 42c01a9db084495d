//! Helpers for the unit tests.

/// `n` bytes of xorshift32 noise (Marsaglia 2003) from a non-zero seed.
pub(crate) fn noise(n: usize, seed: u32) -> Vec<u8> {
    let mut x = seed;
    (0..n)
        .map(|_| {
            x ^= x << 13;
            x ^= x >> 17;
            x ^= x << 5;
            (x >> 24) as u8
        })
        .collect()
}
