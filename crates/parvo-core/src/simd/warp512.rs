//! AVX-512 pieces of the projective warp (`crate::warp`): the per-pixel source
//! point and Jacobian of one output row, eight pixels per step in f64.
//! Same operations as the scalar `NormMap::row` (no fused multiply-add), so
//! both give the same bits.
#![cfg(target_arch = "x86_64")]

use crate::srgb::Srgb8Encoder;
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
    let s = _mm512_set1_pd;
    let (a, b, c) = (s(n[2][1] * row + n[2][2]), s(n[0][1] * row + n[0][2]), s(n[1][1] * row + n[1][2]));
    let (n00, n10, n20, n01, n11, n21) = (s(n[0][0]), s(n[1][0]), s(n[2][0]), s(n[0][1]), s(n[1][1]), s(n[2][1]));
    let sidev = s(side);
    let one = s(1.0);
    let lanes = _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let inf = _mm256_set1_ps(f32::INFINITY);
    let nan = _mm512_set1_ps(f32::NAN);
    let mut bad = 0usize;
    let mut k = 0usize;
    while k + 8 <= m {
        let col = _mm512_add_pd(s((col0 + k) as f64), lanes);
        let w = _mm512_add_pd(_mm512_mul_pd(n20, col), a);
        let iw = _mm512_div_pd(one, w);
        let u = _mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(n00, col), b), iw);
        let v = _mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(n10, col), c), iw);
        let (uf, vf) = (_mm512_cvtpd_ps(u), _mm512_cvtpd_ps(v));
        let front = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(_mm512_mul_pd(w, sidev), _mm512_setzero_pd());
        let mut sum = _mm256_add_ps(uf, vf);
        let q = interleave(uf, vf);
        if derivs {
            let (dxu, dxv) = (deriv(n00, u, n20, iw), deriv(n10, v, n20, iw));
            let (dyu, dyv) = (deriv(n01, u, n21, iw), deriv(n11, v, n21, iw));
            sum = _mm256_add_ps(_mm256_add_ps(_mm256_add_ps(_mm256_add_ps(sum, dxu), dxv), dyu), dyv);
            let fin = _mm256_cmp_ps_mask::<_CMP_LT_OQ>(_mm256_andnot_ps(_mm256_set1_ps(-0.0), sum), inf);
            let keep = (front & fin) as u16;
            let k2 = keep_pairs(keep);
            _mm512_storeu_ps(dx.as_mut_ptr().add(k) as *mut f32, _mm512_maskz_mov_ps(k2, interleave(dxu, dxv)));
            _mm512_storeu_ps(dy.as_mut_ptr().add(k) as *mut f32, _mm512_maskz_mov_ps(k2, interleave(dyu, dyv)));
            _mm512_storeu_ps(uv.as_mut_ptr().add(k) as *mut f32, _mm512_mask_mov_ps(nan, k2, q));
            bad += 8 - keep.count_ones() as usize;
        } else {
            let fin = _mm256_cmp_ps_mask::<_CMP_LT_OQ>(_mm256_andnot_ps(_mm256_set1_ps(-0.0), sum), inf);
            let keep = (front & fin) as u16;
            _mm512_storeu_ps(uv.as_mut_ptr().add(k) as *mut f32, _mm512_mask_mov_ps(nan, keep_pairs(keep), q));
            bad += 8 - keep.count_ones() as usize;
        }
        k += 8;
    }
    (bad, k)
}

/// (p - x r) / w as f32: one entry of the Jacobian.
#[inline(always)]
unsafe fn deriv(p: __m512d, x: __m512d, r: __m512d, iw: __m512d) -> __m256 {
    _mm512_cvtpd_ps(_mm512_mul_pd(_mm512_sub_pd(p, _mm512_mul_pd(x, r)), iw))
}

/// Source points of 16 pixels `col .. col + 16` of a row (the row's constants
/// `a, b, c` as in [`row_coords`]): u and v as f32, and which pixels have one.
/// The same operations as [`row_coords`].
#[inline(always)]
pub(crate) unsafe fn uv16(n: &[[f64; 3]; 3], side: f64, abc: [f64; 3], col: f64) -> (__m512, __m512, __mmask16) {
    let s = _mm512_set1_pd;
    let lanes = _mm512_setr_pd(0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0);
    let inf = _mm256_set1_ps(f32::INFINITY);
    let mut u = [_mm256_setzero_ps(); 2];
    let mut v = [_mm256_setzero_ps(); 2];
    let mut keep = 0u16;
    for h in 0..2 {
        let col = _mm512_add_pd(s(col + 8.0 * h as f64), lanes);
        let w = _mm512_add_pd(_mm512_mul_pd(s(n[2][0]), col), s(abc[0]));
        let iw = _mm512_div_pd(s(1.0), w);
        u[h] = _mm512_cvtpd_ps(_mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(s(n[0][0]), col), s(abc[1])), iw));
        v[h] = _mm512_cvtpd_ps(_mm512_mul_pd(_mm512_add_pd(_mm512_mul_pd(s(n[1][0]), col), s(abc[2])), iw));
        let front = _mm512_cmp_pd_mask::<_CMP_GT_OQ>(_mm512_mul_pd(w, s(side)), _mm512_setzero_pd());
        let sum = _mm256_add_ps(u[h], v[h]);
        let fin = _mm256_cmp_ps_mask::<_CMP_LT_OQ>(_mm256_andnot_ps(_mm256_set1_ps(-0.0), sum), inf);
        keep |= ((front & fin) as u16) << (8 * h);
    }
    let uj = _mm512_insertf32x8::<1>(_mm512_castps256_ps512(u[0]), u[1]);
    let vj = _mm512_insertf32x8::<1>(_mm512_castps256_ps512(v[0]), v[1]);
    (uj, vj, keep)
}

/// The constants of output row `row` for [`uv16`].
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
    let a = _mm512_mul_ps(l, _mm512_set1_ps(255.0));
    let a = _mm512_min_ps(_mm512_max_ps(_mm512_add_ps(a, _mm512_set1_ps(0.5)), _mm512_setzero_ps()), _mm512_set1_ps(255.0));
    let unorm = _mm512_cvttps_epi32(a);
    if alpha == 0xffff {
        return _mm512_cvtepi32_epi8(unorm);
    }
    let srgb = super::pyramid::x86::enc_srgb_512(l, t);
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
