//! Counter-based hashing: the SplitMix64 finalizer and the uniform draws every seeded model
//! takes from it (sensing noise, message loss, failures, actuation error, `cbf-perturb`), so a
//! draw depends only on its key (seed, step, robot, …), never on thread count or order.

/// SplitMix64 finalizer.
#[inline]
pub(crate) fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A uniform draw in [0, 1) from a counter-based hash of (seed, channel, a, b, c).
pub(crate) fn unit_draw(seed: u64, channel: u64, a: u64, b: u64, c: u64) -> f64 {
    let mut h = splitmix64(seed ^ channel);
    for x in [a, b, c] {
        h = splitmix64(h ^ x);
    }
    (h >> 11) as f64 / (1u64 << 53) as f64
}
