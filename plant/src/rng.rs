//! One seeded random stream per component, derived from the run seed and the component's
//! name: adding a sensor never shifts another sensor's noise.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use spacehil_interface::digest::{fnv1a, FNV_START};

/// SplitMix64: a well-mixed 64-bit hash step.
pub fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The random stream of component `name` in a run seeded with `seed`.
pub fn stream(seed: u64, name: &str) -> ChaCha8Rng {
    let h = fnv1a(FNV_START, name.as_bytes());
    ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(h)))
}
