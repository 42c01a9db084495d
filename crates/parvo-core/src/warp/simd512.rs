//! AVX-512 pieces of the projective warp (`crate::warp`): the per-pixel source
//! point and Jacobian of one output row, eight pixels per step in f64.
//! Same operations as the scalar `NormMap::row` (no fused multiply-add), so
//! both give the same bits.
#![cfg(target_arch = "x86_64")]

use crate::codec::Srgb8Encoder;
use std::arch::x86_64::*;

/// Whether [`row_coords`] may run on this CPU.
pub(crate) fn supported() -> bool {
    static S: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *S.get_or_init(|| is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512dq"))
}

/// Interleave 8 u and 8 v into 16 floats u0 v0 u1 v1 ...
#[inline(always)]
unsafe fn interleave(u: __m256, v: __m256) -> __m512 {
    let t = _mm512_insertf32x8::<1>(_mm512_castps256_ps512(u), v);
    let idx = _mm512_setr_epi32(0, 8, 1, 9, 2, 10, 3, 11, 4, 12, 5, 13, 6, 14, 7, 15);
    _mm512_permutexvar_ps(idx, t)
}

/// Pixels `col0 .. col0 + uv.len()` of output row `row` under the normalised map
/// `n` (rows: u w, v w, w): uv, and the derivatives when `dx` is not empty;
/// pixels without a source point (`w * side <= 0`, or anything non-finite) get
/// NaN uv and zero derivatives. Returns how many those are. Handles whole
/// steps of 8 pixels; returns (bad, done) so the caller finishes the tail.
///
/// # Safety
/// [`supported`] must be true.
#[target_feature(enable = "avx512f,avx512dq")]
pub(crate) unsafe fn row_coords(
    n: &[[f64; 3]; 3],
    side: f64,
    row: f64,
    col0: usize,
    uv: &mut [[f32; 2]],
    dx: &mut [[f32; 2]],
    dy: &mut [[f32; 2]],
) -> (usize, usize) {
    let m = uv.len();
    let derivs = !dx.is_empty();
    debug_assert!(!derivs || (dx.len() >= m && dy.len() >= m));
    let abc = row_abc(n, row);
    let s = _mm512_set1_pd;
    let (n00, n10, n20, n01, n11, n21) = (s(n[0][0]), s(n[1][0]), s(n[2][0]), s(n[0][1]), s(n[1][1]), s(n[2][1]));
    let nan = _mm512_set1_ps(f32::NAN);
    let mut bad = 0usize;
    let mut k = 0usize;
    while k + 8 <= m {
        let p = point8(n, side, abc, (col0 + k) as f64);
        let q = interleave(p.uf, p.vf);
        let mut sum = _mm256_add_ps(p.uf, p.vf);
        if derivs {
            let (dxu, dxv) = (deriv(n00, p.u, n20, p.iw), deriv(n10, p.v, n20, p.iw));
            let (dyu, dyv) = (deriv(n01, p.u, n21, p.iw), deriv(n11, p.v, n21, p.iw));
            sum = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_add_ps(sum, dxu), dxv), dyu), dyv);
            let keep = (p.front & finite8(sum)) as u16;
            let k2 = keep_pairs(keep);
            _mm512_storeu_ps(dx.as_mut_ptr().add(k) as *mut f32, _mm512_maskz_mov_ps(k2, interleave(dxu, dxv)));
            _mm512_storeu_ps(dy.as_mut_ptr().add(k) as *mut f32, _mm512_maskz_mov_ps(k2, interleave(dyu, dyv)));
            _mm512_storeu_ps(uv.as_mut_ptr().add(k) as *mut f32, _mm512_mask_mov_ps(nan, k2, q));
            bad += 8 - keep.count_ones() as usize;
        } else {
            let keep = (p.front & finite8(sum)) as u16;
            _mm512_storeu_ps(uv.as_mut_ptr().add(k) as *mut f32, _mm512_mask_mov_ps(nan, keep_pairs(keep), q));
            bad += 8 - keep.count_ones() as usize;
        }
        k += 8;
    }
    (bad, k)
}

/// The source points of 8 pixels `col .. col + 8` of a row (`abc` from [`row_abc`]).
struct Point8 {
    iw: __m512d,
    u: __m512d,
    v: __m512d,
    uf: __m256,
    vf: __m256,
    /// On the image's side of the horizon.
    front: __mmask8,
}

#[inline(always)]
unsafe fn point8(n: &[[f64; 3]; 3], side: f64, abc: [f64; 3], col: f64) -> Point8 {
    let s = _mm512_set1_pd;
    let col = _mm512_add_pd(s(col), _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0));
    let w = _mm512_add_pd(_mm512_mul_pd(s(n[2][0]), col), s(abc[0]));
    let iw = _mm512_div_pd(s(1.0), w);
    let u = _mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(s(n[0][0]), col), s(abc[1])), iw);
    let v = _mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(s(n[1][0]), col), s(abc[2])), iw);
    let front = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(_mm512_mul_pd(w, s(side)), _mm512_setzero_pd());
    Point8 { iw, u, v, uf: _mm512_cvtpd_ps(u), vf: _mm512_cvtpd_ps(v), front }
}

/// Lanes whose value is finite (|x| < inf; NaN is not).
#[inline(always)]
unsafe fn finite8(x: __m256) -> __mmask8 {
    _mm256_cmp_ps_mask::<_CMP_LT_OQ>(_mm256_andnot_ps(_mm256_set1_ps(-0.0), x), _mm256_set1_ps(f32::INFINITY))
}

/// (p - x r) / w as f32: one entry of the Jacobian.
#[inline(always)]
unsafe fn deriv(p: __m512d, x: __m512d, r: __m512d, iw: __m512d) -> __m256 {
    _mm512_cvtpd_ps(_mm512_mul_pd(_mm512_sub_pd(p, _mm512_mul_pd(x, r)), iw))
}

/// Source points of 16 pixels `col .. col + 16` of a row (`abc` from
/// [`row_abc`]): u and v as f32, and which pixels have one, as [`row_coords`].
#[inline(always)]
pub(crate) unsafe fn uv16(n: &[[f64; 3]; 3], side: f64, abc: [f64; 3], col: f64) -> (__m512, __m512, __mmask16) {
    let (p, q) = (point8(n, side, abc, col), point8(n, side, abc, col + 8.0));
    let (kp, kq) = (p.front & finite8(_mm256_add_ps(p.uf, p.vf)), q.front & finite8(_mm256_add_ps(q.uf, q.vf)));
    let u = _mm512_insertf32x8::<1>(_mm512_castps256_ps512(p.uf), q.uf);
    let v = _mm512_insertf32x8::<1>(_mm512_castps256_ps512(p.vf), q.vf);
    (u, v, kp as u16 | (kq as u16) << 8)
}

/// The constants of output row `row` for [`point8`]: the w, u w and v w rows at column 0.
pub(crate) fn row_abc(n: &[[f64; 3]; 3], row: f64) -> [f64; 3] {
    [n[2][1] * row + n[2][2], n[0][1] * row + n[0][2], n[1][1] * row + n[1][2]]
}

/// Each bit of an 8-pixel mask doubled (one per float of a (u, v) pair).
#[inline(always)]
fn keep_pairs(m: u16) -> u16 {
    let mut r = 0u16;
    for i in 0..8 {
        r |= ((m >> i) & 1) * (3 << (2 * i));
    }
    r
}

/// Whether [`encode_u8`] may run on this CPU.
pub(crate) fn encode_supported() -> bool {
    static S: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *S.get_or_init(|| is_x86_feature_detected!("avx512f") && is_x86_feature_detected!("avx512bw"))
}

/// 16 linear values to 8-bit codes: the nearest sRGB code (`srgb::Srgb8Encoder`)
/// where `alpha` has a 0 bit, unorm8 (round half up, clipped) where it has a 1;
/// NaN gives 0 either way.
#[inline(always)]
pub(crate) unsafe fn encode16(l: __m512, alpha: __mmask16, t: &Srgb8Encoder) -> __m128i {
    let unorm = crate::texture::pyramid_simd::x86::enc_unorm_512(l);
    if alpha == 0xffff {
        return _mm512_cvtepi32_epi8(unorm);
    }
    let srgb = crate::texture::pyramid_simd::x86::enc_srgb_512(l, t);
    _mm512_cvtepi32_epi8(_mm512_mask_mov_epi32(srgb, alpha, unorm))
}

/// Encode `lin` (a multiple of 16 values, `alpha` repeating every 16) into `o`.
///
/// # Safety
/// [`encode_supported`] must be true.
#[target_feature(enable = "avx512f,avx512bw")]
pub(crate) unsafe fn encode_u8(o: &mut [u8], lin: &[f32], alpha: u16, t: &Srgb8Encoder) {
    assert!(o.len() == lin.len() && lin.len().is_multiple_of(16));
    for (d, l) in o.chunks_exact_mut(16).zip(lin.chunks_exact(16)) {
        let e = encode16(_mm512_loadu_ps(l.as_ptr()), alpha, t);
        _mm_storeu_si128(d.as_mut_ptr() as *mut __m128i, e);
    }
}
