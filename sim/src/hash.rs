//! Stateless hashing of lattice coordinates: the source of every position-dependent variation (tile
//! choice, road profile), so the world looks and feels the same whichever order it is queried in.

/// SplitMix64 finaliser: a fast, well-mixed 64-bit hash.
#[inline]
pub fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Hash of a seed and a 2D integer cell.
#[inline]
pub fn cell(seed: u64, ix: i64, iy: i64) -> u64 {
    mix(seed ^ mix((ix as u64).wrapping_mul(0x1656_67B1_9E37_79F9) ^ (iy as u64).rotate_left(32)))
}

/// A value in [0, 1) from a hash.
#[inline]
pub fn unit(h: u64) -> f64 {
    (h >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// A stable 64-bit seed from a name (FNV-1a), e.g. a world's name.
pub fn of_str(s: &str) -> u64 {
    s.bytes().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x100_0000_01b3)
    })
}

/// `x.floor() as i64` without a libm call: the baseline x86-64 target has no SSE4.1 `roundsd`, so
/// `f64::floor` is a function call, which dominated the per-pixel cost of rendering.
///
/// Branch-free for |x| < 2²⁴ (shift up, truncate, shift back), exact fallback elsewhere.
#[inline(always)]
pub fn floor_i64(x: f64) -> i64 {
    const OFFSET: f64 = 16_777_216.0;
    if x > -OFFSET && x < OFFSET {
        (x + OFFSET) as i64 - OFFSET as i64
    } else {
        let i = x as i64;
        if (i as f64) > x {
            i - 1
        } else {
            i
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn floor_matches_std() {
        for x in [
            -3.5,
            -3.0,
            -0.2,
            0.0,
            0.7,
            5.0,
            1e9,
            -1e9,
            16_777_215.5,
            -16_777_215.5,
        ] {
            assert_eq!(super::floor_i64(x), x.floor() as i64, "{x}");
        }
    }
}
