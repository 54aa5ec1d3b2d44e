//! Per-sequence seeds: sequence `i` of a campaign with seed `S` gets the `(i+1)`-th
//! output of a SplitMix64 generator started at `S` (Steele, Lea & Flood 2014):
//!
//! ```text
//! z = S + (i + 1) · 0x9E3779B97F4A7C15   (wrapping)
//! z = (z ^ (z >> 30)) · 0xBF58476D1CE4E5B9
//! z = (z ^ (z >> 27)) · 0x94D049BB133111EB
//! seed_i = z ^ (z >> 31)
//! ```
//!
//! The seed depends on `(S, i)` only, so a sequence's numbers do not depend on how
//! many threads ran the campaign or how it was split into shards; and it is an
//! ordinary `u64`, so `dfc campaign --replay i` (or the world and the
//! `Simulation` opened with it by hand) reproduces the sequence. Neighbouring
//! indices get unrelated seeds (SplitMix64's finaliser mixes every bit).

/// SplitMix64's golden-ratio increment.
const GAMMA: u64 = 0x9E37_79B9_7F4A_7C15;

/// SplitMix64's output function (the finaliser of MurmurHash3's variant 13).
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of sequence `index` in a campaign seeded `seed`.
pub fn sequence_seed(seed: u64, index: u64) -> u64 {
    mix64(seed.wrapping_add(index.wrapping_add(1).wrapping_mul(GAMMA)))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_reference_splitmix64() {
        // The first outputs of SplitMix64 seeded with 0 (reference implementation).
        assert_eq!(sequence_seed(0, 0), 0xE220_A839_7B1D_CDAF);
        assert_eq!(sequence_seed(0, 1), 0x6E78_9E6A_A1B9_65F4);
        assert_eq!(sequence_seed(0, 2), 0x06C4_5D18_8009_454F);
    }

    #[test]
    fn seeds_differ_between_indices_and_campaigns() {
        let a: std::collections::BTreeSet<u64> = (0..1000).map(|i| sequence_seed(1, i)).collect();
        assert_eq!(a.len(), 1000);
        assert_ne!(sequence_seed(1, 0), sequence_seed(2, 0));
    }
}
