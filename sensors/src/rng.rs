//! Random streams: one independent, reproducible stream per sensor (and per fault), derived
//! from the scenario seed and a name, so one sensor's sampling rate never changes another
//! sensor's noise.

use rand::SeedableRng;

/// The PRNG of every sensor model: xoshiro256++ (Blackman & Vigna), whose output sequence
/// for a given state is fixed by its published reference algorithm, on every platform and
/// in every `rand` version (unlike `SmallRng`/`StdRng`, whose algorithm may change).
pub type SensorRng = rand::rngs::Xoshiro256PlusPlus;

/// 64-bit FNV-1a hash of a name (stable across platforms and Rust versions, unlike
/// `std::hash`).
fn fnv1a(name: &str) -> u64 {
    name.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// SplitMix64 finaliser: decorrelates nearby seeds before they are combined with the name.
fn splitmix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The stream named `name` (e.g. `"imu"`, `"uwb"`, `"radar"`, `"fault:2"`) of the scenario
/// seed `seed`.
pub fn stream(seed: u64, name: &str) -> SensorRng {
    SensorRng::seed_from_u64(splitmix64(seed) ^ fnv1a(name))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let first = |seed, name| stream(seed, name).next_u64();
        assert_eq!(first(1, "imu"), first(1, "imu"));
        assert_ne!(first(1, "imu"), first(1, "uwb"));
        assert_ne!(first(1, "imu"), first(2, "imu"));
    }

    #[test]
    fn fnv1a_matches_reference_vector() {
        // Published FNV-1a 64 test vector: "a" → 0xaf63dc4c8601ec8c.
        assert_eq!(fnv1a("a"), 0xaf63_dc4c_8601_ec8c);
    }
}
