//! Least-significant-digit radix sort of 64-bit keys (METHOD.md section 2: "keys are sorted
//! with a radix sort (linear time)").
//!
//! What it does: sorts `u64` keys ascending in `⌈bits / 11⌉` stable counting passes of 11-bit
//! digits (a 2048-entry histogram stays in L1), skipping a pass whose digit is the same for
//! every key. Only the low `bits` bits are looked at. Buffers are reused between calls.
//!
//! What it does not do: parallelise. At the particle counts of a flood (≤ a few million) a
//! pass is a fraction of a millisecond per 100 k keys, far below the pair loops.

const DIGIT_BITS: u32 = 11;
const BUCKETS: usize = 1 << DIGIT_BITS;

/// Reused buffers of the sort.
#[derive(Default, Debug, Clone)]
pub struct RadixSorter {
    scratch: Vec<u64>,
    counts: Vec<usize>,
}

impl RadixSorter {
    /// Sorts `keys` ascending by their low `bits` bits (higher bits must be zero).
    pub fn sort(&mut self, keys: &mut Vec<u64>, bits: u32) {
        debug_assert!(bits <= 64);
        let n = keys.len();
        self.scratch.clear();
        self.scratch.resize(n, 0);
        self.counts.resize(BUCKETS, 0);
        let mut shift = 0;
        while shift < bits {
            let counts = &mut self.counts;
            counts.iter_mut().for_each(|c| *c = 0);
            for &key in keys.iter() {
                counts[((key >> shift) as usize) & (BUCKETS - 1)] += 1;
            }
            // A digit shared by every key leaves the order as it is.
            if counts.contains(&n) {
                shift += DIGIT_BITS;
                continue;
            }
            let mut sum = 0;
            for c in counts.iter_mut() {
                let count = *c;
                *c = sum;
                sum += count;
            }
            for &key in keys.iter() {
                let digit = ((key >> shift) as usize) & (BUCKETS - 1);
                self.scratch[counts[digit]] = key;
                counts[digit] += 1;
            }
            std::mem::swap(keys, &mut self.scratch);
            shift += DIGIT_BITS;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sorts_like_the_standard_library() {
        // A small deterministic generator (xorshift) gives keys with every bit pattern.
        let mut state = 0x9E37_79B9_7F4A_7C15u64;
        let mut next = || {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state
        };
        let mut sorter = RadixSorter::default();
        for bits in [1, 11, 12, 37, 64] {
            let mask = if bits == 64 {
                u64::MAX
            } else {
                (1u64 << bits) - 1
            };
            let mut keys: Vec<u64> = (0..5000).map(|_| next() & mask).collect();
            let mut expected = keys.clone();
            expected.sort_unstable();
            sorter.sort(&mut keys, bits);
            assert_eq!(keys, expected, "bits {bits}");
        }
        let mut empty = Vec::new();
        sorter.sort(&mut empty, 40);
        assert!(empty.is_empty());
    }
}
