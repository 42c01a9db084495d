//! AVX-512 lanes (F, BW, DQ, VL): 16 per vector, masks in mask registers. With
//! VBMI, 8-bit sRGB texels are decoded by byte permutes of the sRGB table
//! (`srgb_vbmi`) instead of table gathers.
// Channel loops index several per-channel arrays in step.
#![allow(clippy::needless_range_loop)]

use super::super::kernel::{self, Spec, RGBA16, SRGB_FIX_BITS, SRGB_VBMI};
use super::super::srgb;
use super::super::{LodSrc, Plan};
use super::{Lanes, Out};
use std::arch::x86_64::*;

#[derive(Clone, Copy)]
pub(crate) struct Avx512;

pub(crate) fn supported() -> bool {
    is_x86_feature_detected!("avx512f")
        && is_x86_feature_detected!("avx512bw")
        && is_x86_feature_detected!("avx512dq")
        && is_x86_feature_detected!("avx512vl")
        && is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("fma")
}

#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx2,fma")]
unsafe fn chunk_tf<S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out {
    kernel::entry::<Avx512, S>(p, uv, lod, out)
}
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512vbmi,avx2,fma")]
unsafe fn chunk_vbmi<S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out {
    kernel::entry::<Avx512, S>(p, uv, lod, out)
}

/// The backend's decoder constants.
#[derive(Clone, Copy)]
pub(crate) struct Ext {
    /// SRGB_VBMI: byte plane b of the fixed-point table, entries 64 q .. 64 q + 64, at 4 b + q.
    planes: [__m512i; 12],
    /// SRGB_VBMI: per colour channel, the byte indices that gather its three
    /// looked-up bytes into one little-endian word (two permutes); RGBA16: per
    /// channel, the word indices of `rgba16`.
    pick: [__m512i; 6],
}

impl Lanes for Avx512 {
    const N: usize = 16;
    const VBMI: bool = true;
    type F = __m512;
    type I = __m512i;
    type M = __mmask16;
    /// Levels 0..16 and 16..32 (a level selects by a two-source permute).
    type Offs = [__m512i; 2];
    type Ext = Ext;

    ops! {
        splat(x: f32) -> __m512 = _mm512_set1_ps(x);
        add(a: __m512, b: __m512) -> __m512 = _mm512_add_ps(a, b);
        sub(a: __m512, b: __m512) -> __m512 = _mm512_sub_ps(a, b);
        mul(a: __m512, b: __m512) -> __m512 = _mm512_mul_ps(a, b);
        div(a: __m512, b: __m512) -> __m512 = _mm512_div_ps(a, b);
        fma(a: __m512, b: __m512, c: __m512) -> __m512 = _mm512_fmadd_ps(a, b, c);
        min(a: __m512, b: __m512) -> __m512 = _mm512_min_ps(a, b);
        max(a: __m512, b: __m512) -> __m512 = _mm512_max_ps(a, b);
        sqrt(a: __m512) -> __m512 = _mm512_sqrt_ps(a);
        floor(a: __m512) -> __m512 = _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(a);
        ceil(a: __m512) -> __m512 = _mm512_roundscale_ps::<{ _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC }>(a);
        abs(a: __m512) -> __m512 = _mm512_abs_ps(a);
        splati(x: i32) -> __m512i = _mm512_set1_epi32(x);
        addi(a: __m512i, b: __m512i) -> __m512i = _mm512_add_epi32(a, b);
        subi(a: __m512i, b: __m512i) -> __m512i = _mm512_sub_epi32(a, b);
        muli(a: __m512i, b: __m512i) -> __m512i = _mm512_mullo_epi32(a, b);
        andi(a: __m512i, b: __m512i) -> __m512i = _mm512_and_si512(a, b);
        xori(a: __m512i, b: __m512i) -> __m512i = _mm512_xor_si512(a, b);
        ori(a: __m512i, b: __m512i) -> __m512i = _mm512_or_si512(a, b);
        mini(a: __m512i, b: __m512i) -> __m512i = _mm512_min_epi32(a, b);
        maxi(a: __m512i, b: __m512i) -> __m512i = _mm512_max_epi32(a, b);
        sll(a: __m512i, n: i32) -> __m512i = _mm512_sll_epi32(a, _mm_cvtsi32_si128(n));
        srl(a: __m512i, n: i32) -> __m512i = _mm512_srl_epi32(a, _mm_cvtsi32_si128(n));
        sra(a: __m512i, n: i32) -> __m512i = _mm512_sra_epi32(a, _mm_cvtsi32_si128(n));
        srlv(a: __m512i, n: __m512i) -> __m512i = _mm512_srlv_epi32(a, n);
        cvtt(a: __m512) -> __m512i = _mm512_cvttps_epi32(a);
        cvt(a: __m512i) -> __m512 = _mm512_cvtepi32_ps(a);
        to_bits(a: __m512) -> __m512i = _mm512_castps_si512(a);
        from_bits(a: __m512i) -> __m512 = _mm512_castsi512_ps(a);
        lt(a: __m512, b: __m512) -> __mmask16 = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(a, b);
        le(a: __m512, b: __m512) -> __mmask16 = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(a, b);
        gt(a: __m512, b: __m512) -> __mmask16 = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(a, b);
        ge(a: __m512, b: __m512) -> __mmask16 = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(a, b);
        eq(a: __m512, b: __m512) -> __mmask16 = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(a, b);
        neq(a: __m512, b: __m512) -> __mmask16 = _mm512_cmp_ps_mask::<_CMP_NEQ_OQ>(a, b);
        unord(a: __m512, b: __m512) -> __mmask16 = _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(a, b);
        lti(a: __m512i, b: __m512i) -> __mmask16 = _mm512_cmplt_epi32_mask(a, b);
        gti(a: __m512i, b: __m512i) -> __mmask16 = _mm512_cmpgt_epi32_mask(a, b);
        eqi(a: __m512i, b: __m512i) -> __mmask16 = _mm512_cmpeq_epi32_mask(a, b);
        mask(all: bool) -> __mmask16 = if all { 0xffff } else { 0 };
        and(a: __mmask16, b: __mmask16) -> __mmask16 = a & b;
        or(a: __mmask16, b: __mmask16) -> __mmask16 = a | b;
        andnot(a: __mmask16, b: __mmask16) -> __mmask16 = a & !b;
        any(m: __mmask16) -> bool = m != 0;
        bits(m: __mmask16) -> u32 = m as u32;
        sel(m: __mmask16, a: __m512, b: __m512) -> __m512 = _mm512_mask_mov_ps(a, m, b);
        seli(m: __mmask16, a: __m512i, b: __m512i) -> __m512i = _mm512_mask_mov_epi32(a, m, b);
        keep(m: __mmask16, a: __m512) -> __m512 = _mm512_maskz_mov_ps(m, a);
        gather_w(base: *const i32, idx: __m512i, m: __mmask16) -> __m512i = _mm512_mask_i32gather_epi32::<4>(_mm512_setzero_si512(), m, idx, base);
        gather_b(base: *const i32, off: __m512i, m: __mmask16) -> __m512i = _mm512_mask_i32gather_epi32::<1>(_mm512_setzero_si512(), m, off, base);
        gather_f(base: *const f32, idx: __m512i, m: __mmask16) -> __m512 = _mm512_mask_i32gather_ps::<4>(_mm512_setzero_ps(), m, idx, base);
        lut(base: *const f32, idx: __m512i) -> __m512 = _mm512_i32gather_ps::<4>(idx, base);
        max_lane(m: __mmask16, a: __m512i) -> i32 = _mm512_mask_reduce_max_epi32(m, a);
        level_off(o: &[__m512i; 2], _offsets: *const i32, d: __m512i) -> __m512i = _mm512_permutex2var_epi32(o[0], d, o[1]);
    }

    #[inline(always)]
    unsafe fn load2(p: *const [f32; 2]) -> (__m512, __m512) {
        let p = p as *const f32;
        let (a, b) = (_mm512_loadu_ps(p), _mm512_loadu_ps(p.add(16)));
        let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
        let odd = _mm512_add_epi32(even, _mm512_set1_epi32(1));
        (_mm512_permutex2var_ps(a, even, b), _mm512_permutex2var_ps(a, odd, b))
    }
    #[inline(always)]
    unsafe fn store(px: [__m512; 4], dst: *mut f32, c: usize) {
        match c {
            1 => _mm512_storeu_ps(dst, px[0]),
            4 => store4(px, dst),
            _ => store3(px, dst),
        }
    }
    #[inline(always)]
    unsafe fn lanes(a: __m512i) -> [i32; 16] {
        let mut r = [0i32; 16];
        _mm512_storeu_si512(r.as_mut_ptr() as *mut _, a);
        r
    }

    #[inline(always)]
    unsafe fn offs(offsets: &[i32]) -> [__m512i; 2] {
        debug_assert!(offsets.len() <= 32);
        let mut o = [0i32; 32];
        o[..offsets.len()].copy_from_slice(offsets);
        [_mm512_loadu_si512(o.as_ptr() as *const _), _mm512_loadu_si512(o[16..].as_ptr() as *const _)]
    }

    #[inline(always)]
    unsafe fn ext(f: u8, d: u8) -> Ext {
        Ext {
            planes: if d == SRGB_VBMI { srgb_planes() } else { [_mm512_setzero_si512(); 12] },
            pick: match (f, d) {
                (_, SRGB_VBMI) => pick_indices(),
                (RGBA16, _) => pick16_indices(),
                _ => [_mm512_setzero_si512(); 6],
            },
        }
    }
    /// Two 64-bit gathers; each channel's 16 words picked by one two-source word permute.
    #[inline(always)]
    unsafe fn rgba16(e: &Ext, data: *const i32, idx: __m512i, m: __mmask16) -> [__m512i; 4] {
        let (zero, base) = (_mm512_setzero_si512(), data as *const i64);
        let g0 = _mm512_mask_i32gather_epi64::<8>(zero, m as u8, _mm512_castsi512_si256(idx), base);
        let g1 = _mm512_mask_i32gather_epi64::<8>(zero, (m >> 8) as u8, _mm512_extracti64x4_epi64::<1>(idx), base);
        let mut r = [zero; 4];
        for c in 0..4 {
            r[c] = _mm512_cvtepu16_epi32(_mm512_castsi512_si256(_mm512_permutex2var_epi16(g0, e.pick[c], g1)));
        }
        r
    }
    /// All 64 bytes of the 16 texels at once: three byte planes of the
    /// fixed-point value of every code (alpha's are looked up and unused).
    #[inline(always)]
    unsafe fn srgb_vbmi(e: &Ext, t: __m512i) -> [__m512; 3] {
        let hi = _mm512_movepi8_mask(t);
        let mut pl = [_mm512_setzero_si512(); 3];
        for b in 0..3 {
            let lo = _mm512_permutex2var_epi8(e.planes[4 * b], t, e.planes[4 * b + 1]);
            let up = _mm512_permutex2var_epi8(e.planes[4 * b + 2], t, e.planes[4 * b + 3]);
            pl[b] = _mm512_mask_blend_epi8(hi, lo, up);
        }
        let mut px = [_mm512_setzero_ps(); 3];
        for c in 0..3 {
            let w = _mm512_maskz_permutex2var_epi8(0x3333_3333_3333_3333, pl[0], e.pick[2 * c], pl[1]);
            px[c] =
                _mm512_cvtepi32_ps(_mm512_mask_permutexvar_epi8(w, 0x4444_4444_4444_4444, e.pick[2 * c + 1], pl[2]));
        }
        px
    }

    #[inline(always)]
    unsafe fn chunk<S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out {
        match S::D {
            SRGB_VBMI => chunk_vbmi::<S>(p, uv, lod, out),
            _ => chunk_tf::<S>(p, uv, lod, out),
        }
    }
}

/// The 8-bit sRGB table in 23-bit fixed point, as three byte planes of four
/// 64-byte vectors each.
#[inline(always)]
unsafe fn srgb_planes() -> [__m512i; 12] {
    static PLANES: std::sync::OnceLock<[[u8; 256]; 3]> = std::sync::OnceLock::new();
    let bytes = PLANES.get_or_init(|| {
        let mut bytes = [[0u8; 256]; 3];
        for (c, &v) in srgb::srgb8_table().iter().enumerate() {
            let q = (v as f64 * (1u32 << SRGB_FIX_BITS) as f64).round() as u32;
            for (b, plane) in bytes.iter_mut().enumerate() {
                plane[c] = (q >> (8 * b)) as u8;
            }
        }
        bytes
    });
    let mut r = [_mm512_setzero_si512(); 12];
    for b in 0..3 {
        for q in 0..4 {
            r[4 * b + q] = _mm512_loadu_si512(bytes[b][64 * q..].as_ptr() as *const _);
        }
    }
    r
}

/// Word indices (of the two gathers' 64 words) of channel c of texels 0..16
/// in 16-bit texture texels, at c.
#[inline(always)]
unsafe fn pick16_indices() -> [__m512i; 6] {
    let mut r = [_mm512_setzero_si512(); 6];
    for (c, e) in r.iter_mut().take(4).enumerate() {
        let mut w = [0u16; 32];
        for (t, x) in w.iter_mut().take(16).enumerate() {
            *x = (4 * t + c) as u16;
        }
        *e = _mm512_loadu_si512(w.as_ptr() as *const _);
    }
    r
}

/// Byte indices for assembling channel c's word in texel t: bytes 0 and 1 from
/// planes 0 and 1 (byte 4 t + c of each; plane 1 is the second source, + 64),
/// byte 2 from plane 2.
#[inline(always)]
unsafe fn pick_indices() -> [__m512i; 6] {
    let mut r = [_mm512_setzero_si512(); 6];
    for c in 0..3 {
        let mut a = [0u8; 64];
        let mut b = [0u8; 64];
        for t in 0..16 {
            a[4 * t] = (4 * t + c) as u8;
            a[4 * t + 1] = (64 + 4 * t + c) as u8;
            b[4 * t + 2] = (4 * t + c) as u8;
        }
        r[2 * c] = _mm512_loadu_si512(a.as_ptr() as *const _);
        r[2 * c + 1] = _mm512_loadu_si512(b.as_ptr() as *const _);
    }
    r
}

/// Write 16 RGBA samples (64 floats).
#[inline(always)]
unsafe fn store4(px: [__m512; 4], dst: *mut f32) {
    let t0 = _mm512_unpacklo_ps(px[0], px[1]);
    let t1 = _mm512_unpackhi_ps(px[0], px[1]);
    let t2 = _mm512_unpacklo_ps(px[2], px[3]);
    let t3 = _mm512_unpackhi_ps(px[2], px[3]);
    let q0 = _mm512_shuffle_ps::<0x44>(t0, t2); // s0 s4 s8 s12
    let q1 = _mm512_shuffle_ps::<0xEE>(t0, t2); // s1 s5 s9 s13
    let q2 = _mm512_shuffle_ps::<0x44>(t1, t3); // s2 s6 s10 s14
    let q3 = _mm512_shuffle_ps::<0xEE>(t1, t3); // s3 s7 s11 s15
    let a = _mm512_shuffle_f32x4::<0b01_00_01_00>(q0, q1); // s0 s4 s1 s5
    let b = _mm512_shuffle_f32x4::<0b01_00_01_00>(q2, q3); // s2 s6 s3 s7
    let c = _mm512_shuffle_f32x4::<0b11_10_11_10>(q0, q1); // s8 s12 s9 s13
    let d = _mm512_shuffle_f32x4::<0b11_10_11_10>(q2, q3); // s10 s14 s11 s15
    _mm512_storeu_ps(dst, _mm512_shuffle_f32x4::<0b10_00_10_00>(a, b));
    _mm512_storeu_ps(dst.add(16), _mm512_shuffle_f32x4::<0b11_01_11_01>(a, b));
    _mm512_storeu_ps(dst.add(32), _mm512_shuffle_f32x4::<0b10_00_10_00>(c, d));
    _mm512_storeu_ps(dst.add(48), _mm512_shuffle_f32x4::<0b11_01_11_01>(c, d));
}

/// Write 16 RGB samples (48 floats): each output vector takes red and green
/// by one two-source permute and blue by a masked permute.
#[inline(always)]
unsafe fn store3(px: [__m512; 4], dst: *mut f32) {
    // Element e of output vector m is sample (16 m + e) / 3, channel (16 m + e) % 3.
    const fn idx(m: usize) -> ([i32; 16], [i32; 16], u16) {
        let (mut rg, mut b, mut mask) = ([0i32; 16], [0i32; 16], 0u16);
        let mut e = 0;
        while e < 16 {
            let g = 16 * m + e;
            let (s, ch) = ((g / 3) as i32, g % 3);
            match ch {
                0 => rg[e] = s,
                1 => rg[e] = 16 + s,
                _ => {
                    b[e] = s;
                    mask |= 1 << e;
                }
            }
            e += 1;
        }
        (rg, b, mask)
    }
    const I: [([i32; 16], [i32; 16], u16); 3] = [idx(0), idx(1), idx(2)];
    for (m, (rg, b, mask)) in I.iter().enumerate() {
        let rg = _mm512_loadu_si512(rg.as_ptr() as *const _);
        let b = _mm512_loadu_si512(b.as_ptr() as *const _);
        let t = _mm512_permutex2var_ps(px[0], rg, px[1]);
        let o = _mm512_mask_permutexvar_ps(t, *mask, b, px[2]);
        _mm512_storeu_ps(dst.add(16 * m), o);
    }
}
