//! Named random streams derived from one run seed.
//!
//! Every source of randomness in a run (the evaluation matrices, the post-evaluation
//! matrix, the optimizer's samples, the test set) is its own stream, identified by a
//! purpose name and an index (for example `("evm", epoch)` or `("ask", generation)`).
//! A stream is a pure function of `(seed, purpose, index)`, so any part of a run can be
//! recomputed without replaying the others, and adding a stream never shifts another.
//!
//! The generator is xoshiro256++ (Blackman & Vigna 2018) from `rand_xoshiro`, pinned by
//! name; its 256-bit state is filled by SplitMix64 from a 64-bit key that mixes the seed,
//! an FNV-1a hash of the purpose and the index.

use rand::{RngExt as _, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The one random generator type used everywhere in rone.
pub type Rng = Xoshiro256PlusPlus;

/// SplitMix64 (Steele, Lea & Flood 2014): a bijective 64-bit mixer.
fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9E37_79B9_7F4A_7C15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// FNV-1a's starting value (its offset basis).
pub(crate) const FNV1A_START: u64 = 0xCBF2_9CE4_8422_2325;

/// FNV-1a, 64 bit, continued from `hash` over `bytes`: a fixed, documented hash (unlike
/// `std`'s hasher, whose algorithm may change between Rust releases). It names the
/// streams' purposes, and checks that a file rone wrote is whole.
pub(crate) fn fnv1a_extend(hash: u64, bytes: &[u8]) -> u64 {
    bytes.iter().fold(hash, |hash, &byte| {
        (hash ^ u64::from(byte)).wrapping_mul(0x0000_0100_0000_01B3)
    })
}

/// FNV-1a, 64 bit, of `bytes`.
fn fnv1a(bytes: &[u8]) -> u64 {
    fnv1a_extend(FNV1A_START, bytes)
}

/// The random stream for `purpose` number `index` of the run seeded with `seed`.
pub fn stream(seed: u64, purpose: &str, index: u64) -> Rng {
    let mut key = seed;
    let a = splitmix64(&mut key);
    let mut key = a ^ fnv1a(purpose.as_bytes());
    let b = splitmix64(&mut key);
    let mut state = b ^ index.wrapping_mul(0xD6E8_FEB8_6659_FD93);
    let mut bytes = [0u8; 32];
    for chunk in bytes.chunks_exact_mut(8) {
        chunk.copy_from_slice(&splitmix64(&mut state).to_le_bytes());
    }
    Rng::from_seed(bytes)
}

/// Two independent standard normal deviates, by Marsaglia's polar method (Marsaglia &
/// Bray 1964): uniforms u, v of (−1, 1) drawn until 0 < s = u² + v² < 1, then
/// `u·√(−2 ln s / s)` and `v·√(−2 ln s / s)`. Its logarithm is the `libm` crate's, the
/// same code on every processor (the system's libm, behind `f64::ln`, picks its code by
/// processor and rounds differently on some), so the deviates have the same bits
/// everywhere.
pub fn standard_normal_pair(rng: &mut Rng) -> (f64, f64) {
    loop {
        let u = 2.0 * unit_interval(rng) - 1.0;
        let v = 2.0 * unit_interval(rng) - 1.0;
        let s = u * u + v * v;
        if s > 0.0 && s < 1.0 {
            let scale = (-2.0 * libm::log(s) / s).sqrt();
            return (u * scale, v * scale);
        }
    }
}

/// One standard normal deviate: the first of [`standard_normal_pair`].
pub fn standard_normal(rng: &mut Rng) -> f64 {
    standard_normal_pair(rng).0
}

/// `len` standard normal deviates, both of each pair used.
pub fn standard_normals(rng: &mut Rng, len: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(len + 1);
    while out.len() < len {
        let (a, b) = standard_normal_pair(rng);
        out.extend([a, b]);
    }
    out.truncate(len);
    out
}

/// A uniform of [0, 1) on the grid of 2⁻⁵³ (the top 53 bits of a draw).
fn unit_interval(rng: &mut Rng) -> f64 {
    (rng.random::<u64>() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng as _;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let first = |seed, purpose, index| stream(seed, purpose, index).next_u64();
        assert_eq!(first(1, "evm", 0), first(1, "evm", 0));
        assert_ne!(first(1, "evm", 0), first(1, "evm", 1));
        assert_ne!(first(1, "evm", 0), first(1, "pevm", 0));
        assert_ne!(first(1, "evm", 0), first(2, "evm", 0));
    }

    #[test]
    fn stream_values_are_pinned() {
        // Changing the derivation silently would change every published run; this pins it.
        let mut rng = stream(42, "evm", 3);
        assert_eq!(rng.next_u64(), 0x53E5_672E_D40B_268B);
        assert_eq!(rng.next_u64(), 0x0A03_B8D6_78B2_F7C6);
        assert_eq!(fnv1a(b""), 0xCBF2_9CE4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xAF63_DC4C_8601_EC8C);
    }

    #[test]
    fn normal_deviates_have_the_standard_moments_and_pinned_bits() {
        let mut rng = stream(7, "test", 0);
        let n = 400_000;
        let x = standard_normals(&mut rng, n);
        let mean = x.iter().sum::<f64>() / n as f64;
        let var = x.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n as f64;
        let kurtosis = x.iter().map(|v| (v - mean).powi(4)).sum::<f64>() / n as f64 / (var * var);
        // Standard errors: 1/√n = 0.0016 for the mean, √(2/n) = 0.0022 for the variance,
        // √(24/n) = 0.0077 for the kurtosis; five of them each.
        assert!(
            mean.abs() < 0.008 && (var - 1.0).abs() < 0.011,
            "{mean} {var}"
        );
        assert!((kurtosis - 3.0).abs() < 0.04, "{kurtosis}");
        // The share within one standard deviation: 0.6827 (standard error 0.0007).
        let within = x.iter().filter(|v| v.abs() < 1.0).count() as f64 / n as f64;
        assert!((within - 0.682_689).abs() < 0.0037, "{within}");
        // The sampler is part of every run's bits: pinned, as the streams are.
        let mut rng = stream(42, "ask", 0);
        let (a, b) = standard_normal_pair(&mut rng);
        // −0.33982581584146576 and 0.1990866188208865
        assert_eq!(
            [a.to_bits(), b.to_bits()],
            [0xBFD5_BFB4_C758_0A10, 0x3FC9_7BAB_9A74_1623]
        );
    }
}
