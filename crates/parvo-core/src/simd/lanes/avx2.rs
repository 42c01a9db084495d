//! AVX2 + FMA lanes: 8 per vector; a mask is a vector of all-ones lanes.

use super::super::kernel::{self, Spec};
use super::super::{LodSrc, Plan};
use super::{Lanes, Out};
use std::arch::x86_64::*;

#[derive(Clone, Copy)]
pub(crate) struct Avx2;

pub(crate) fn supported() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

#[target_feature(enable = "avx2,fma")]
unsafe fn chunk_tf<S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out {
    kernel::entry::<Avx2, S>(p, uv, lod, out)
}

#[inline(always)]
unsafe fn m(x: __m256) -> __m256i {
    _mm256_castps_si256(x)
}
#[inline(always)]
unsafe fn f(x: __m256i) -> __m256 {
    _mm256_castsi256_ps(x)
}

impl Lanes for Avx2 {
    const N: usize = 8;
    const VBMI: bool = false;
    type F = __m256;
    type I = __m256i;
    type M = __m256i;
    /// Levels 0..8 and 8..16, where there are at most 16 (then a level selects
    /// by permute, not by gather).
    type Offs = Option<[__m256i; 2]>;
    type Ext = ();

    ops! {
        splat(x: f32) -> __m256 = _mm256_set1_ps(x);
        add(a: __m256, b: __m256) -> __m256 = _mm256_add_ps(a, b);
        sub(a: __m256, b: __m256) -> __m256 = _mm256_sub_ps(a, b);
        mul(a: __m256, b: __m256) -> __m256 = _mm256_mul_ps(a, b);
        div(a: __m256, b: __m256) -> __m256 = _mm256_div_ps(a, b);
        fma(a: __m256, b: __m256, c: __m256) -> __m256 = _mm256_fmadd_ps(a, b, c);
        min(a: __m256, b: __m256) -> __m256 = _mm256_min_ps(a, b);
        max(a: __m256, b: __m256) -> __m256 = _mm256_max_ps(a, b);
        sqrt(a: __m256) -> __m256 = _mm256_sqrt_ps(a);
        floor(a: __m256) -> __m256 = _mm256_floor_ps(a);
        ceil(a: __m256) -> __m256 = _mm256_ceil_ps(a);
        abs(a: __m256) -> __m256 = _mm256_and_ps(a, f(_mm256_set1_epi32(0x7fff_ffff)));
        splati(x: i32) -> __m256i = _mm256_set1_epi32(x);
        addi(a: __m256i, b: __m256i) -> __m256i = _mm256_add_epi32(a, b);
        subi(a: __m256i, b: __m256i) -> __m256i = _mm256_sub_epi32(a, b);
        muli(a: __m256i, b: __m256i) -> __m256i = _mm256_mullo_epi32(a, b);
        andi(a: __m256i, b: __m256i) -> __m256i = _mm256_and_si256(a, b);
        xori(a: __m256i, b: __m256i) -> __m256i = _mm256_xor_si256(a, b);
        ori(a: __m256i, b: __m256i) -> __m256i = _mm256_or_si256(a, b);
        mini(a: __m256i, b: __m256i) -> __m256i = _mm256_min_epi32(a, b);
        maxi(a: __m256i, b: __m256i) -> __m256i = _mm256_max_epi32(a, b);
        sll(a: __m256i, n: i32) -> __m256i = _mm256_sll_epi32(a, _mm_cvtsi32_si128(n));
        srl(a: __m256i, n: i32) -> __m256i = _mm256_srl_epi32(a, _mm_cvtsi32_si128(n));
        sra(a: __m256i, n: i32) -> __m256i = _mm256_sra_epi32(a, _mm_cvtsi32_si128(n));
        srlv(a: __m256i, n: __m256i) -> __m256i = _mm256_srlv_epi32(a, n);
        cvtt(a: __m256) -> __m256i = _mm256_cvttps_epi32(a);
        cvt(a: __m256i) -> __m256 = _mm256_cvtepi32_ps(a);
        to_bits(a: __m256) -> __m256i = m(a);
        from_bits(a: __m256i) -> __m256 = f(a);
        lt(a: __m256, b: __m256) -> __m256i = m(_mm256_cmp_ps::<_CMP_LT_OQ>(a, b));
        le(a: __m256, b: __m256) -> __m256i = m(_mm256_cmp_ps::<_CMP_LE_OQ>(a, b));
        gt(a: __m256, b: __m256) -> __m256i = m(_mm256_cmp_ps::<_CMP_GT_OQ>(a, b));
        ge(a: __m256, b: __m256) -> __m256i = m(_mm256_cmp_ps::<_CMP_GE_OQ>(a, b));
        eq(a: __m256, b: __m256) -> __m256i = m(_mm256_cmp_ps::<_CMP_EQ_OQ>(a, b));
        neq(a: __m256, b: __m256) -> __m256i = m(_mm256_cmp_ps::<_CMP_NEQ_OQ>(a, b));
        unord(a: __m256, b: __m256) -> __m256i = m(_mm256_cmp_ps::<_CMP_UNORD_Q>(a, b));
        lti(a: __m256i, b: __m256i) -> __m256i = _mm256_cmpgt_epi32(b, a);
        gti(a: __m256i, b: __m256i) -> __m256i = _mm256_cmpgt_epi32(a, b);
        eqi(a: __m256i, b: __m256i) -> __m256i = _mm256_cmpeq_epi32(a, b);
        mask(all: bool) -> __m256i = _mm256_set1_epi32(if all { -1 } else { 0 });
        and(a: __m256i, b: __m256i) -> __m256i = _mm256_and_si256(a, b);
        or(a: __m256i, b: __m256i) -> __m256i = _mm256_or_si256(a, b);
        andnot(a: __m256i, b: __m256i) -> __m256i = _mm256_andnot_si256(b, a);
        any(m: __m256i) -> bool = _mm256_testz_si256(m, m) == 0;
        bits(m: __m256i) -> u32 = _mm256_movemask_ps(f(m)) as u32;
        sel(m: __m256i, a: __m256, b: __m256) -> __m256 = _mm256_blendv_ps(a, b, f(m));
        seli(m: __m256i, a: __m256i, b: __m256i) -> __m256i = _mm256_blendv_epi8(a, b, m);
        keep(m: __m256i, a: __m256) -> __m256 = _mm256_and_ps(a, f(m));
        gather_w(base: *const i32, idx: __m256i, m: __m256i) -> __m256i = _mm256_mask_i32gather_epi32::<4>(_mm256_setzero_si256(), base, idx, m);
        gather_b(base: *const i32, off: __m256i, m: __m256i) -> __m256i = _mm256_mask_i32gather_epi32::<1>(_mm256_setzero_si256(), base, off, m);
        gather_f(base: *const f32, idx: __m256i, m: __m256i) -> __m256 = _mm256_mask_i32gather_ps::<4>(_mm256_setzero_ps(), base, idx, f(m));
        lut(base: *const f32, idx: __m256i) -> __m256 = _mm256_i32gather_ps::<4>(base, idx);
        max_lane(m: __m256i, a: __m256i) -> i32 = Self::lanes(_mm256_and_si256(a, m))[..8].iter().copied().max().unwrap_or(0);
    }

    #[inline(always)]
    unsafe fn load2(p: *const [f32; 2]) -> (__m256, __m256) {
        let p = p as *const f32;
        let a = _mm256_loadu_ps(p); // x0 y0 x1 y1 | x2 y2 x3 y3
        let b = _mm256_loadu_ps(p.add(8)); // x4 y4 x5 y5 | x6 y6 x7 y7
        let x = _mm256_shuffle_ps::<0b10_00_10_00>(a, b); // x0 x1 x4 x5 | x2 x3 x6 x7
        let y = _mm256_shuffle_ps::<0b11_01_11_01>(a, b);
        let x = _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(x)));
        let y = _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(y)));
        (x, y)
    }
    #[inline(always)]
    unsafe fn store(px: [__m256; 4], dst: *mut f32, c: usize) {
        if c == 1 {
            return _mm256_storeu_ps(dst, px[0]);
        }
        let t0 = _mm256_unpacklo_ps(px[0], px[1]); // r0 g0 r1 g1 | r4 g4 r5 g5
        let t1 = _mm256_unpackhi_ps(px[0], px[1]); // r2 g2 r3 g3 | r6 g6 r7 g7
        let t2 = _mm256_unpacklo_ps(px[2], px[3]);
        let t3 = _mm256_unpackhi_ps(px[2], px[3]);
        let q0 = _mm256_shuffle_ps::<0x44>(t0, t2); // s0 | s4
        let q1 = _mm256_shuffle_ps::<0xEE>(t0, t2); // s1 | s5
        let q2 = _mm256_shuffle_ps::<0x44>(t1, t3); // s2 | s6
        let q3 = _mm256_shuffle_ps::<0xEE>(t1, t3); // s3 | s7
        if c == 4 {
            _mm256_storeu_ps(dst, _mm256_permute2f128_ps::<0x20>(q0, q1));
            _mm256_storeu_ps(dst.add(8), _mm256_permute2f128_ps::<0x20>(q2, q3));
            _mm256_storeu_ps(dst.add(16), _mm256_permute2f128_ps::<0x31>(q0, q1));
            _mm256_storeu_ps(dst.add(24), _mm256_permute2f128_ps::<0x31>(q2, q3));
        } else {
            // Overlapping 4-float stores in increasing order; the last writes 3 floats.
            _mm_storeu_ps(dst, _mm256_castps256_ps128(q0));
            _mm_storeu_ps(dst.add(3), _mm256_castps256_ps128(q1));
            _mm_storeu_ps(dst.add(6), _mm256_castps256_ps128(q2));
            _mm_storeu_ps(dst.add(9), _mm256_castps256_ps128(q3));
            _mm_storeu_ps(dst.add(12), _mm256_extractf128_ps::<1>(q0));
            _mm_storeu_ps(dst.add(15), _mm256_extractf128_ps::<1>(q1));
            _mm_storeu_ps(dst.add(18), _mm256_extractf128_ps::<1>(q2));
            let s7 = _mm256_extractf128_ps::<1>(q3);
            _mm_storel_epi64(dst.add(21) as *mut __m128i, _mm_castps_si128(s7));
            _mm_store_ss(dst.add(23), _mm_movehl_ps(s7, s7));
        }
    }
    #[inline(always)]
    unsafe fn lanes(a: __m256i) -> [i32; 16] {
        let mut r = [0i32; 16];
        _mm256_storeu_si256(r.as_mut_ptr() as *mut _, a);
        r
    }

    #[inline(always)]
    unsafe fn offs(offsets: &[i32]) -> Self::Offs {
        (offsets.len() <= 16).then(|| {
            let mut o = [0i32; 16];
            o[..offsets.len()].copy_from_slice(offsets);
            [_mm256_loadu_si256(o.as_ptr() as *const _), _mm256_loadu_si256(o[8..].as_ptr() as *const _)]
        })
    }
    #[inline(always)]
    unsafe fn level_off(o: &Self::Offs, offsets: *const i32, d: __m256i) -> __m256i {
        match o {
            Some(o) => _mm256_blendv_epi8(
                _mm256_permutevar8x32_epi32(o[0], d),
                _mm256_permutevar8x32_epi32(o[1], d),
                _mm256_cmpgt_epi32(d, _mm256_set1_epi32(7)),
            ),
            None => _mm256_i32gather_epi32::<4>(offsets, d),
        }
    }

    #[inline(always)]
    unsafe fn ext(_f: u8, _d: u8) {}
    /// Words 2 idx (red, green) and 2 idx + 1 (blue, alpha).
    #[inline(always)]
    unsafe fn rgba16(_e: &(), data: *const i32, idx: __m256i, m: __m256i) -> [__m256i; 4] {
        let i2 = _mm256_slli_epi32::<1>(idx);
        let rg = Self::gather_w(data, i2, m);
        let ba = Self::gather_w(data, _mm256_add_epi32(i2, _mm256_set1_epi32(1)), m);
        let lo = _mm256_set1_epi32(0xffff);
        [_mm256_and_si256(rg, lo), _mm256_srli_epi32::<16>(rg), _mm256_and_si256(ba, lo), _mm256_srli_epi32::<16>(ba)]
    }

    #[inline(always)]
    unsafe fn chunk<S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out {
        chunk_tf::<S>(p, uv, lod, out)
    }
}
