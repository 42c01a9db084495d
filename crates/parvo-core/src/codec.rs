//! Texel codecs, one of each: the sRGB transfer functions (IEC 61966-2-1) with
//! their lookup tables and fast encoder, and unorm 8/16-bit encode and decode.

use std::sync::OnceLock;

/// Encoded [0,1] -> linear [0,1].
pub fn srgb_to_linear(c: f32) -> f32 {
    if c <= 0.04045 {
        c / 12.92
    } else {
        ((c + 0.055) / 1.055).powf(2.4)
    }
}

/// Linear [0,1] -> encoded [0,1].
pub fn linear_to_srgb(l: f32) -> f32 {
    let l = l.clamp(0.0, 1.0);
    if l <= 0.0031308 {
        l * 12.92
    } else {
        1.055 * l.powf(1.0 / 2.4) - 0.055
    }
}

/// Decoding table for 8-bit sRGB, computed in f64 so each entry is the correctly rounded f32.
pub fn srgb8_table() -> &'static [f32; 256] {
    static TABLE: OnceLock<[f32; 256]> = OnceLock::new();
    TABLE.get_or_init(|| {
        let mut t = [0.0f32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let c = i as f64 / 255.0;
            *e = if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) } as f32;
        }
        t
    })
}

/// Decoding table for 16-bit sRGB (256 KiB, built on first use).
pub fn srgb16_table() -> &'static [f32] {
    static TABLE: OnceLock<Vec<f32>> = OnceLock::new();
    TABLE.get_or_init(|| {
        (0..65536u32)
            .map(|i| {
                let c = i as f64 / 65535.0;
                (if c <= 0.04045 { c / 12.92 } else { ((c + 0.055) / 1.055).powf(2.4) }) as f32
            })
            .collect()
    })
}

/// Midpoints between consecutive decoded 8-bit codes: code c is nearest to l
/// exactly when mid[c-1] <= l < mid[c].
fn srgb8_midpoints() -> &'static [f32; 255] {
    static MID: OnceLock<[f32; 255]> = OnceLock::new();
    MID.get_or_init(|| {
        let t = srgb8_table();
        let mut m = [0.0f32; 255];
        for (i, e) in m.iter_mut().enumerate() {
            *e = ((t[i] as f64 + t[i + 1] as f64) * 0.5) as f32;
        }
        m
    })
}

/// Count of midpoints <= l: the nearest code, by binary search (used to build the fast table).
fn nearest_code_search(l: f32) -> u8 {
    let m = srgb8_midpoints();
    let mut c = 0usize;
    let mut step = 128usize;
    while step > 0 {
        if c + step - 1 < 255 && m[c + step - 1] <= l {
            c += step;
        }
        step /= 2;
    }
    c as u8
}

/// ENC[i] = nearest code at l = i / 4096. Bins are narrower than the smallest
/// code spacing in linear light (1 / (255 * 12.92) > 1 / 4096), so from the
/// bin's code at most one step up is ever needed.
fn srgb8_encode_table() -> &'static [u8; 4097] {
    static ENC: OnceLock<[u8; 4097]> = OnceLock::new();
    ENC.get_or_init(|| {
        let mut t = [0u8; 4097];
        for (i, e) in t.iter_mut().enumerate() {
            *e = nearest_code_search(i as f32 / 4096.0);
        }
        t
    })
}

/// Linear value -> nearest 8-bit sRGB code (the code whose decoded value is
/// closest), so decode then encode returns every code unchanged. A table
/// lookup and one comparison: exact, and much cheaper than powf.
#[inline]
pub fn linear_to_srgb8(l: f32) -> u8 {
    if !(l > 0.0) {
        return 0;
    }
    if l >= 1.0 {
        return 255;
    }
    let m = srgb8_midpoints();
    let mut c = srgb8_encode_table()[(l * 4096.0) as usize] as usize;
    while c < 255 && m[c] <= l {
        c += 1;
    }
    c as u8
}

/// Tables of the branch-free nearest-code encoder: `code[i]` is the nearest
/// code at l = i / 4096 (i = 0..=4096; 3 bytes of padding so that SIMD code may
/// gather a 32-bit word at any index), `mid[c]` the midpoint between codes c
/// and c + 1 (NaN after the last, so the compare there is never true). Bins are
/// narrower than any code step in linear light, so the nearest code of l is
/// `code[bin] + (mid[code[bin]] <= l)`: one lookup and one compare, equal to
/// [`linear_to_srgb8`] (tested on 2^24 values and every midpoint).
///
/// `packed` folds both lookups into one word per bin for SIMD code (one gather
/// instead of two dependent ones): for bin i >= 1 every l in the bin has the
/// same exponent (the bin lies inside one binade), so the one midpoint that can
/// lie inside it compares as its 23-bit mantissa. `packed[i]` = code << 24 |
/// that mantissa, or 1 << 23 (above every mantissa: never crossed) where the
/// next midpoint lies beyond the bin. Bin 0 spans many binades; there the code
/// is `l >= mid[0]` (its only midpoint, checked when the table is built).
pub(crate) struct Srgb8Encoder {
    pub(crate) code: [u8; 4100],
    pub(crate) mid: [f32; 256],
    pub(crate) packed: [u32; 4097],
}

pub(crate) fn srgb8_encoder() -> &'static Srgb8Encoder {
    static T: OnceLock<Srgb8Encoder> = OnceLock::new();
    T.get_or_init(|| {
        let mut mid = [f32::NAN; 256];
        mid[..255].copy_from_slice(srgb8_midpoints());
        let mut code = [255u8; 4100];
        code[..4097].copy_from_slice(srgb8_encode_table());
        let mut packed = [0u32; 4097];
        for (i, p) in packed.iter_mut().enumerate() {
            let c = code[i] as usize;
            let (lo, hi) = (i as f32 / 4096.0, (i + 1) as f32 / 4096.0);
            // One midpoint per bin at most (bins are narrower than any code step).
            assert!(c >= 255 || c == 0 || mid[c - 1] <= lo);
            assert!(c + 1 >= 255 || mid[c + 1] >= hi, "two midpoints in bin {i}");
            let m = if c < 255 && mid[c] < hi {
                assert!(i == 0 || mid[c].to_bits() >> 23 == lo.to_bits() >> 23, "bin {i} spans two binades");
                mid[c].to_bits() & 0x7f_ffff
            } else {
                1 << 23
            };
            *p = (c as u32) << 24 | m;
        }
        assert!(mid[0] < 1.0 / 4096.0 && mid[1] >= 1.0 / 4096.0 && code[0] == 0);
        Srgb8Encoder { code, mid, packed }
    })
}

impl Srgb8Encoder {
    /// Nearest 8-bit sRGB code of a linear value; NaN and l <= 0 give 0, l >= 1 gives 255.
    #[inline(always)]
    #[allow(clippy::manual_clamp)] // clamp keeps NaN; max/min here must drop it
    pub(crate) fn encode(&self, l: f32) -> u8 {
        // max/min drop NaN (to 0), so x is in 0..=4096 and the unchecked cast is sound;
        // NaN then fails the compare, and l >= 1 lands on bin 4096 (code 255, mid NaN).
        let x = (l * 4096.0).max(0.0).min(4096.0);
        // SAFETY: x is finite and in 0..=4096 (see above).
        let c = self.code[unsafe { x.to_int_unchecked::<u32>() } as usize];
        c + (self.mid[c as usize] <= l) as u8
    }
}

/// Linear value -> nearest 16-bit sRGB code.
pub fn linear_to_srgb16(l: f32) -> u16 {
    (linear_to_srgb(l) as f64 * 65535.0 + 0.5).clamp(0.0, 65535.0) as u16
}

/// Linear [0,1] -> 8-bit unorm code: round half up of x * 255, clipped;
/// NaN -> 0.
#[inline(always)]
pub(crate) fn unorm8(x: f32) -> u8 {
    // f32::max drops NaN, so y is in 0..=255 and the unchecked cast is sound
    // (the checked one does not vectorise).
    let y = (x * 255.0 + 0.5).max(0.0).min(255.0);
    unsafe { y.to_int_unchecked::<i32>() as u8 }
}

/// Linear [0,1] -> 16-bit unorm code (as [`unorm8`]).
#[inline(always)]
pub(crate) fn unorm16(x: f32) -> u16 {
    let y = (x * 65535.0 + 0.5).max(0.0).min(65535.0);
    // In 0..=65535, never NaN (as unorm8).
    unsafe { y.to_int_unchecked::<i32>() as u16 }
}

/// 8-bit unorm decode, the one table every path uses (so all agree to the bit).
pub(crate) fn linear8_lut() -> &'static [f32; 256] {
    static T: std::sync::OnceLock<[f32; 256]> = std::sync::OnceLock::new();
    T.get_or_init(|| {
        let mut t = [0.0; 256];
        for (i, e) in t.iter_mut().enumerate() {
            *e = i as f32 / 255.0;
        }
        t
    })
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    #[test]
    fn every_8bit_code_round_trips() {
        for c in 0..=255u8 {
            let l = srgb8_table()[c as usize];
            assert_eq!(linear_to_srgb8(l), c);
        }
    }

    #[test]
    fn fast_encode_equals_binary_search() {
        for k in 0..=200_000u32 {
            let l = k as f32 / 200_000.0;
            assert_eq!(linear_to_srgb8(l), nearest_code_search(l), "{l}");
        }
        let m = srgb8_midpoints();
        for &x in m.iter() {
            for l in [x, f32::from_bits(x.to_bits() - 1), f32::from_bits(x.to_bits() + 1)] {
                assert_eq!(linear_to_srgb8(l), nearest_code_search(l), "{l}");
            }
        }
        assert_eq!(linear_to_srgb8(f32::NAN), 0);
        assert_eq!(linear_to_srgb8(-1.0), 0);
        assert_eq!(linear_to_srgb8(7.0), 255);
    }

    /// Values the nearest-code encoders are checked on: 2^24 evenly spaced
    /// in [0, 1), every decoded code and every midpoint with their neighbouring
    /// floats, and the out-of-range and non-finite cases.
    pub(crate) fn encoder_probe_values() -> Vec<f32> {
        let mut v: Vec<f32> = (0..1u32 << 24).map(|k| k as f32 / (1u32 << 24) as f32).collect();
        for &x in srgb8_table().iter().chain(srgb8_midpoints().iter()) {
            v.extend([x, f32::from_bits(x.to_bits().saturating_sub(1)), f32::from_bits(x.to_bits() + 1)]);
        }
        let odd = [f32::NAN, -f32::NAN, -0.0, -1e-30, -0.5, -1.0, f32::NEG_INFINITY, f32::INFINITY, 1.0, 1.0000001];
        v.extend(odd);
        v.extend([1.5, 7.0, 4096.0, 1e30, f32::MAX, f32::MIN_POSITIVE, 1e-40, 0.99999994, 0.9999]);
        v
    }

    #[test]
    fn table_encoder_equals_reference() {
        let e = srgb8_encoder();
        for l in encoder_probe_values() {
            assert_eq!(e.encode(l), linear_to_srgb8(l), "{l:e} ({:#x})", l.to_bits());
        }
        // The reference itself on the edge cases, independently of the tables.
        assert_eq!(linear_to_srgb8(f32::NAN), 0);
        assert_eq!(linear_to_srgb8(-0.5), 0);
        assert_eq!(linear_to_srgb8(1.5), 255);
        assert_eq!(linear_to_srgb8(f32::INFINITY), 255);
    }

    #[test]
    fn table_matches_spec_formula_and_known_values() {
        let t = srgb8_table();
        assert_eq!(t[0], 0.0);
        assert_eq!(t[255], 1.0);
        // 0.5 linear encodes to ~0.7354 (188/255 = 0.73725 decodes to 0.5029)
        assert!((t[188] - 0.502886).abs() < 1e-5);
        assert!((srgb_to_linear(0.5) - 0.214041).abs() < 1e-5);
        assert!((linear_to_srgb(srgb_to_linear(0.3)) - 0.3).abs() < 1e-6);
        for (i, v) in t.iter().enumerate() {
            assert!((v - srgb_to_linear(i as f32 / 255.0)).abs() < 1e-6);
        }
    }
}
