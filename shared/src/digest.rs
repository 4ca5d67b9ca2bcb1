//! The assignment digest agents put on the wire ([`crate::msg::Beacon`]'s
//! `assignment_hash`): agents that agree on who holds which attribute carry
//! equal digests, so a neighbour (and the recorder) sees disagreement in
//! one comparison.
//!
//! The algorithm is fixed, so that two builds, two Rust releases or two
//! hosts always agree: 64-bit FNV-1a over the pairs in increasing id order,
//! each pair as the id then the attribute, both `u32` little-endian.

const OFFSET_BASIS: u64 = 0xcbf2_9ce4_8422_2325;
const PRIME: u64 = 0x0100_0000_01b3;

/// The digest of `(id, attribute)` pairs, which must come in increasing id
/// order (a `BTreeMap`'s iteration order).
pub fn assignment(pairs: impl IntoIterator<Item = (u32, u32)>) -> u64 {
    pairs
        .into_iter()
        .flat_map(|(id, attribute)| id.to_le_bytes().into_iter().chain(attribute.to_le_bytes()))
        .fold(OFFSET_BASIS, |h, byte| {
            (h ^ u64::from(byte)).wrapping_mul(PRIME)
        })
}

/// 64-bit FNV-1a of `bytes` (the build id of a binary, see
/// [`crate::run::build_id`]).
pub fn bytes(bytes: &[u8]) -> u64 {
    bytes.iter().fold(OFFSET_BASIS, |h, byte| {
        (h ^ u64::from(*byte)).wrapping_mul(PRIME)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn is_fnv1a_64_of_the_little_endian_pairs() {
        // FNV-1a 64 of the empty input is the offset basis; of the eight
        // bytes 01 00 00 00 02 00 00 00, computed by hand from the
        // definition.
        assert_eq!(assignment([]), OFFSET_BASIS);
        let bytes = [1u8, 0, 0, 0, 2, 0, 0, 0];
        let mut h = OFFSET_BASIS;
        for b in bytes {
            h ^= u64::from(b);
            h = h.wrapping_mul(PRIME);
        }
        assert_eq!(assignment([(1, 2)]), h);
    }

    #[test]
    fn tells_apart_who_holds_which_attribute() {
        assert_ne!(assignment([(0, 1), (1, 2)]), assignment([(0, 2), (1, 1)]));
        assert_eq!(assignment([(0, 1), (1, 2)]), assignment([(0, 1), (1, 2)]));
    }
}
