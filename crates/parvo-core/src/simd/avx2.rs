//! AVX2 + FMA kernel: 8 samples per step.
// Channel loops index several per-channel arrays in step.
#![allow(clippy::needless_range_loop)]

use super::{Counts, LodSrc, Plan};
use crate::filter::MipMode;
use crate::lod::LevelChoice;
use crate::types::{CostProfile, Stats, MAX_PROBES};
use crate::codec as srgb;
use crate::wrap::Wrap;
use std::arch::x86_64::*;

const L: usize = 8;

pub(super) fn supported() -> bool {
    is_x86_feature_detected!("avx2") && is_x86_feature_detected!("fma")
}

/// Per-lane constants of the level a lane reads.
#[derive(Clone, Copy)]
struct Lv {
    w: __m256i,
    h: __m256i,
    wf: __m256,
    hf: __m256,
    off: __m256i,
}

/// Per-call constants.
struct K {
    data: *const i32,
    /// Grey: the byte offset of the buffer's last 32-bit word (see `texel`).
    last: __m256i,
    lut: *const f32,
    offsets: *const i32,
    /// First texel of levels 0..8 and 8..16, where there are at most 16 levels
    /// (then a level index selects by permute, not by gather).
    offs: Option<[__m256i; 2]>,
    /// Both sides are powers of two (so are all level sides): repeat is a mask.
    pow2: bool,
    w0: __m256i,
    h0: __m256i,
    w0f: __m256,
    h0f: __m256,
    q: i32,
    wu: Wrap,
    wv: Wrap,
    border_on: bool,
    /// The border colour in the units texels are filtered in.
    border: [__m256; 4],
    /// Texels are filtered as codes 0..255 where they are not sRGB (the 1/255
    /// is applied once, to the result): the factor per channel that brings a
    /// result to linear.
    scale: [f32; 4],
    bias: __m256,
    min_lod: __m256,
    max_lod: __m256,
    mode: MipMode,
}

/// Channels computed: alpha only where the output has it.
const fn nch(alpha: bool) -> usize {
    if alpha {
        4
    } else {
        3
    }
}

macro_rules! f {
    ($x:expr) => {
        _mm256_set1_ps($x)
    };
}
macro_rules! i {
    ($x:expr) => {
        _mm256_set1_epi32($x)
    };
}

/// `$m!(F)` with the plan's texel format (see [`format`]) as the constant `F`.
macro_rules! by_format {
    ($p:expr, $m:ident) => {
        match format($p) {
            F_GREY8 => $m!(F_GREY8),
            F_RGBA16 => $m!(F_RGBA16),
            F_F32 => $m!(F_F32),
            F_GREY16 => $m!(F_GREY16),
            F_GREYF => $m!(F_GREYF),
            _ => $m!(F_RGBA8),
        }
    };
}

/// Sample one chunk. `uv`, the derivatives in `lod` and `out` cover the same samples.
///
/// # Safety
/// The CPU must have AVX2 and FMA; `p` must describe `p.texels` truthfully.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn chunk(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Stats {
    macro_rules! go {
        ($f:expr) => {
            match (p.bilinear, p.srgb && srgb_codes($f), p.channels == 4) {
                (false, false, false) => chunk_k::<false, false, false, { $f }>(p, uv, lod, out),
                (false, true, false) => chunk_k::<false, true, false, { $f }>(p, uv, lod, out),
                (true, false, false) => chunk_k::<true, false, false, { $f }>(p, uv, lod, out),
                (true, true, false) => chunk_k::<true, true, false, { $f }>(p, uv, lod, out),
                (false, false, true) => chunk_k::<false, false, true, { $f }>(p, uv, lod, out),
                (false, true, true) => chunk_k::<false, true, true, { $f }>(p, uv, lod, out),
                (true, false, true) => chunk_k::<true, false, true, { $f }>(p, uv, lod, out),
                (true, true, true) => chunk_k::<true, true, true, { $f }>(p, uv, lod, out),
            }
        };
    }
    by_format!(p, go)
}

/// How texels are stored: RGBA8 words, grey bytes, RGBA16 (two words) or
/// RGBA float (four words).
const F_RGBA8: u8 = 0;
const F_GREY8: u8 = 1;
const F_RGBA16: u8 = 2;
const F_F32: u8 = 3;
/// Grey 16-bit (2-byte texels) and grey float (one word each).
const F_GREY16: u8 = 4;
const F_GREYF: u8 = 5;

/// Integer texels, which an sRGB texture stores encoded (float ones are kept linear).
const fn srgb_codes(f: u8) -> bool {
    f != F_F32 && f != F_GREYF
}

fn format(p: &Plan<'_>) -> u8 {
    match (p.scalar, p.channels) {
        (super::Scalar::U8, 1) => F_GREY8,
        (super::Scalar::U8, _) => F_RGBA8,
        (super::Scalar::U16, 1) => F_GREY16,
        (super::Scalar::U16, _) => F_RGBA16,
        (super::Scalar::F32, 1) => F_GREYF,
        (super::Scalar::F32, _) => F_F32,
    }
}

#[target_feature(enable = "avx2,fma")]
unsafe fn chunk_k<const BIL: bool, const SRGB: bool, const A: bool, const F: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> Stats {
    let n = uv.len();
    let c = p.channels;
    debug_assert_eq!(out.len(), n * c);
    let k = make_k::<SRGB, F>(p);
    let mut cnt = Counts::default();
    // A constant level choice is decided once, by the scalar rule itself.
    let (cd, cfrac, ctwo) = match lod {
        LodSrc::Const(LevelChoice::Magnify) => (0, 0.0, false),
        LodSrc::Const(LevelChoice::One(d)) => (d as i32, 0.0, false),
        LodSrc::Const(LevelChoice::Two(d, fr)) => (d as i32, fr, true),
        LodSrc::Derivs { .. } => (0, 0.0, false),
    };
    let ca = level(&k, i!(cd));
    let cb = level(&k, i!((cd + 1).min(k.q)));
    let cfrac = f!(cfrac);
    let ctwo = _mm256_castsi256_ps(i!(if ctwo { -1 } else { 0 }));

    let cl = Consts { a: ca, b: cb, frac: cfrac, two: ctwo, derivs: matches!(lod, LodSrc::Derivs { .. }) };
    let (dxs, dys) = match lod {
        LodSrc::Derivs { dx, dy } => (dx, dy),
        LodSrc::Const(_) => (uv, uv),
    };
    let full = n / L * L;
    let mut s = 0;
    while s < full {
        step::<BIL, SRGB, A, F>(
            &k,
            &cl,
            uv.as_ptr().add(s),
            dxs.as_ptr().add(s),
            dys.as_ptr().add(s),
            out.as_mut_ptr().add(s * c),
            c,
            &mut cnt,
        );
        s += L;
    }
    if full < n {
        let m = n - full;
        let mut tuv = [[f32::NAN; 2]; L];
        let mut tdx = [[0.0f32; 2]; L];
        let mut tdy = [[0.0f32; 2]; L];
        tuv[..m].copy_from_slice(&uv[full..]);
        tdx[..m].copy_from_slice(&dxs[full..]);
        tdy[..m].copy_from_slice(&dys[full..]);
        let mut tout = [0.0f32; L * 4];
        step::<BIL, SRGB, A, F>(&k, &cl, tuv.as_ptr(), tdx.as_ptr(), tdy.as_ptr(), tout.as_mut_ptr(), c, &mut cnt);
        out[full * c..].copy_from_slice(&tout[..m * c]);
    }
    cnt.stats(n, BIL)
}

/// The per-call constants of a plan.
#[inline(always)]
unsafe fn make_k<const SRGB: bool, const F: u8>(p: &Plan<'_>) -> K {
    let full = match F {
        F_RGBA16 | F_GREY16 => 65535.0,
        F_F32 | F_GREYF => 1.0,
        _ => 255.0,
    };
    let scale = if SRGB { [1.0, 1.0, 1.0, 1.0 / full] } else { [1.0 / full; 4] };
    K {
        data: p.texels.as_ptr() as *const i32,
        lut: if F == F_RGBA16 || F == F_GREY16 { srgb::srgb16_table().as_ptr() } else { srgb::srgb8_table().as_ptr() },
        last: i!(if F == F_GREY8 || F == F_GREY16 { p.texels.len() as i32 - 4 } else { 0 }),
        offsets: p.offsets.as_ptr(),
        offs: (p.offsets.len() <= 16).then(|| {
            let mut o = [0i32; 16];
            o[..p.offsets.len()].copy_from_slice(&p.offsets);
            [_mm256_loadu_si256(o.as_ptr() as *const _), _mm256_loadu_si256(o[8..].as_ptr() as *const _)]
        }),
        pow2: (p.w0 as u32).is_power_of_two() && (p.h0 as u32).is_power_of_two(),
        w0: i!(p.w0),
        h0: i!(p.h0),
        w0f: f!(p.w0 as f32),
        h0f: f!(p.h0 as f32),
        q: p.q,
        wu: p.wrap_u,
        wv: p.wrap_v,
        border_on: p.wrap_u == Wrap::ClampToBorder || p.wrap_v == Wrap::ClampToBorder,
        border: [0, 1, 2, 3].map(|c| f!(p.border[c] / scale[c])),
        scale,
        bias: f!(p.lod.lod_bias),
        min_lod: f!(p.lod.min_lod),
        max_lod: f!(p.lod.max_lod),
        mode: p.mode,
    }
}

/// The level choice of a constant-lod call.
struct Consts {
    a: Lv,
    b: Lv,
    frac: __m256,
    two: __m256,
    derivs: bool,
}

/// One step of 8 samples: load, level choice, filter, store.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn step<const BIL: bool, const SRGB: bool, const A: bool, const F: u8>(
    k: &K,
    cl: &Consts,
    uvp: *const [f32; 2],
    dxp: *const [f32; 2],
    dyp: *const [f32; 2],
    dst: *mut f32,
    c: usize,
    cnt: &mut Counts,
) {
    let (u, v) = load2(uvp);
    let px = if cl.derivs {
        let (dxu, dxv) = load2(dxp);
        let (dyu, dyv) = load2(dyp);
        let lambda = lambda(k, dxu, dxv, dyu, dyv);
        let (d, frac, two) = choose(k, lambda);
        let a = level(k, d);
        let db = _mm256_min_epi32(_mm256_add_epi32(d, i!(1)), i!(k.q));
        batch::<BIL, SRGB, A, F>(k, u, v, &a, &a, Some(db), frac, two, cnt)
    } else {
        batch::<BIL, SRGB, A, F>(k, u, v, &cl.a, &cl.b, None, cl.frac, cl.two, cnt)
    };
    store(px, dst, c);
}

/// Load 8 [f32; 2] pairs as two vectors (x of each, y of each), in order.
#[inline(always)]
unsafe fn load2(p: *const [f32; 2]) -> (__m256, __m256) {
    let f = p as *const f32;
    let a = _mm256_loadu_ps(f); // x0 y0 x1 y1 | x2 y2 x3 y3
    let b = _mm256_loadu_ps(f.add(8)); // x4 y4 x5 y5 | x6 y6 x7 y7
    let x = _mm256_shuffle_ps::<0b10_00_10_00>(a, b); // x0 x1 x4 x5 | x2 x3 x6 x7
    let y = _mm256_shuffle_ps::<0b11_01_11_01>(a, b);
    let x = _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(x)));
    let y = _mm256_castpd_ps(_mm256_permute4x64_pd::<0b11_01_10_00>(_mm256_castps_pd(y)));
    (x, y)
}

/// Write 8 samples of `c` (1, 3 or 4) channels, exactly 8 c floats.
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

/// `lod::fast_log2`, lane by lane, with the same operations.
#[inline(always)]
unsafe fn fast_log2(x: __m256) -> __m256 {
    let tiny = _mm256_cmp_ps::<_CMP_LT_OQ>(x, f!(f32::MIN_POSITIVE));
    let xs = _mm256_blendv_ps(x, _mm256_mul_ps(x, f!(8388608.0)), tiny);
    let adj = _mm256_and_si256(_mm256_castps_si256(tiny), i!(23));
    let bits = _mm256_castps_si256(xs);
    let e = _mm256_srai_epi32::<23>(_mm256_sub_epi32(bits, i!(0x3f35_04f3)));
    let m = _mm256_castsi256_ps(_mm256_sub_epi32(bits, _mm256_slli_epi32::<23>(e)));
    let one = f!(1.0);
    let s = _mm256_div_ps(_mm256_sub_ps(m, one), _mm256_add_ps(m, one));
    let s2 = _mm256_mul_ps(s, s);
    let c = crate::lod::LOG2_C;
    let p = _mm256_add_ps(f!(c[2]), _mm256_mul_ps(s2, f!(c[3])));
    let p = _mm256_add_ps(f!(c[1]), _mm256_mul_ps(s2, p));
    let p = _mm256_add_ps(f!(c[0]), _mm256_mul_ps(s2, p));
    let r = _mm256_add_ps(_mm256_cvtepi32_ps(_mm256_sub_epi32(e, adj)), _mm256_mul_ps(s, p));
    let zero = _mm256_setzero_ps();
    let r = _mm256_blendv_ps(r, f!(f32::NEG_INFINITY), _mm256_cmp_ps::<_CMP_EQ_OQ>(x, zero));
    let r = _mm256_blendv_ps(r, f!(f32::INFINITY), _mm256_cmp_ps::<_CMP_EQ_OQ>(x, f!(f32::INFINITY)));
    let bad = _mm256_or_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(x, zero), _mm256_cmp_ps::<_CMP_UNORD_Q>(x, x));
    _mm256_or_ps(r, bad) // all-ones is a NaN
}

/// `lod::lambda_base` followed by `LodParams::apply`.
#[inline(always)]
unsafe fn lambda(k: &K, dxu: __m256, dxv: __m256, dyu: __m256, dyv: __m256) -> __m256 {
    let ax = _mm256_mul_ps(dxu, k.w0f);
    let ay = _mm256_mul_ps(dxv, k.h0f);
    let bx = _mm256_mul_ps(dyu, k.w0f);
    let by = _mm256_mul_ps(dyv, k.h0f);
    let px2 = _mm256_add_ps(_mm256_mul_ps(ax, ax), _mm256_mul_ps(ay, ay));
    let py2 = _mm256_add_ps(_mm256_mul_ps(bx, bx), _mm256_mul_ps(by, by));
    let nan = _mm256_cmp_ps::<_CMP_UNORD_Q>(px2, py2);
    let m = _mm256_or_ps(_mm256_max_ps(px2, py2), nan);
    let base = _mm256_mul_ps(f!(0.5), fast_log2(m));
    let l = _mm256_add_ps(base, k.bias);
    let clamped = _mm256_min_ps(_mm256_max_ps(l, k.min_lod), k.max_lod);
    _mm256_blendv_ps(clamped, l, _mm256_cmp_ps::<_CMP_UNORD_Q>(l, l))
}

/// `lod::choose_levels`: the first level, the blend weight and the mask of
/// lanes that read a second level.
#[inline(always)]
unsafe fn choose(k: &K, lambda: __m256) -> (__m256i, __m256, __m256) {
    let zero = _mm256_setzero_ps();
    let pos = _mm256_cmp_ps::<_CMP_GT_OQ>(lambda, zero); // false for NaN: magnify
    let q = k.q as f32;
    match k.mode {
        MipMode::None => (_mm256_setzero_si256(), zero, zero),
        MipMode::Nearest => {
            let lc = _mm256_min_ps(lambda, f!(q + 1.0));
            let dn = _mm256_sub_ps(_mm256_ceil_ps(_mm256_add_ps(lc, f!(0.5))), f!(1.0));
            let dn = _mm256_cvttps_epi32(dn);
            let low = _mm256_cmp_ps::<_CMP_LE_OQ>(lambda, f!(0.5));
            let high = _mm256_cmp_ps::<_CMP_GT_OQ>(lambda, f!(q + 0.5));
            let d = _mm256_blendv_epi8(dn, i!(k.q), _mm256_castps_si256(high));
            let d = _mm256_andnot_si256(_mm256_castps_si256(low), d);
            let d = _mm256_and_si256(_mm256_castps_si256(pos), d);
            (d, zero, zero)
        }
        MipMode::Linear => {
            let ge = _mm256_cmp_ps::<_CMP_GE_OQ>(lambda, f!(q));
            let lc = _mm256_min_ps(lambda, f!(q));
            let d1 = _mm256_floor_ps(lc);
            let frac = _mm256_sub_ps(lambda, d1);
            let d = _mm256_blendv_epi8(_mm256_cvttps_epi32(d1), i!(k.q), _mm256_castps_si256(ge));
            let d = _mm256_and_si256(_mm256_castps_si256(pos), d);
            let two = _mm256_andnot_ps(ge, _mm256_and_ps(pos, _mm256_cmp_ps::<_CMP_NEQ_OQ>(frac, zero)));
            (d, _mm256_and_ps(frac, two), two)
        }
    }
}

/// Level constants per lane: size max(1, n >> d) (checked against the
/// texture's levels when the plan is made) and first texel.
#[inline(always)]
unsafe fn level(k: &K, d: __m256i) -> Lv {
    let one = i!(1);
    let w = _mm256_max_epi32(_mm256_srlv_epi32(k.w0, d), one);
    let h = _mm256_max_epi32(_mm256_srlv_epi32(k.h0, d), one);
    let off = match k.offs {
        Some(o) => _mm256_blendv_epi8(
            _mm256_permutevar8x32_epi32(o[0], d),
            _mm256_permutevar8x32_epi32(o[1], d),
            _mm256_cmpgt_epi32(d, i!(7)),
        ),
        None => _mm256_i32gather_epi32::<4>(k.offsets, d),
    };
    Lv { w, h, wf: _mm256_cvtepi32_ps(w), hf: _mm256_cvtepi32_ps(h), off }
}

/// `Wrap::reduce`.
#[inline(always)]
unsafe fn reduce(w: Wrap, u: __m256) -> __m256 {
    match w {
        Wrap::Repeat => _mm256_sub_ps(u, _mm256_floor_ps(u)),
        Wrap::MirroredRepeat => _mm256_sub_ps(u, _mm256_mul_ps(f!(2.0), _mm256_floor_ps(_mm256_mul_ps(u, f!(0.5))))),
        Wrap::ClampToEdge | Wrap::ClampToBorder => _mm256_min_ps(_mm256_max_ps(u, f!(-1.0)), f!(2.0)),
        Wrap::MirrorClampToEdge => _mm256_min_ps(_mm256_max_ps(u, f!(-2.0)), f!(3.0)),
    }
}

/// `Wrap::index` for the indices a reduced coordinate can produce: in [-1, n]
/// for repeat, [-1, 2n] for mirrored repeat (so one conditional add or
/// subtract is the Euclidean remainder); the clamps take any index.
#[inline(always)]
unsafe fn wrap(mode: Wrap, pow2: bool, i: __m256i, n: __m256i) -> __m256i {
    let zero = _mm256_setzero_si256();
    let nm1 = _mm256_sub_epi32(n, i!(1));
    match mode {
        Wrap::Repeat if pow2 => _mm256_and_si256(i, nm1),
        Wrap::Repeat => {
            let neg = _mm256_cmpgt_epi32(zero, i);
            let over = _mm256_cmpgt_epi32(i, nm1);
            _mm256_add_epi32(i, _mm256_sub_epi32(_mm256_and_si256(neg, n), _mm256_and_si256(over, n)))
        }
        Wrap::MirroredRepeat => {
            let n2 = _mm256_add_epi32(n, n);
            let neg = _mm256_cmpgt_epi32(zero, i);
            let over = _mm256_cmpgt_epi32(i, _mm256_sub_epi32(n2, i!(1)));
            let r = _mm256_add_epi32(i, _mm256_sub_epi32(_mm256_and_si256(neg, n2), _mm256_and_si256(over, n2)));
            let a = _mm256_sub_epi32(r, n);
            let m = _mm256_xor_si256(a, _mm256_srai_epi32::<31>(a)); // mirror(a): a >= 0 ? a : -(1 + a)
            _mm256_sub_epi32(nm1, m)
        }
        Wrap::ClampToEdge => _mm256_min_epi32(_mm256_max_epi32(i, zero), nm1),
        Wrap::ClampToBorder => {
            let out = _mm256_or_si256(_mm256_cmpgt_epi32(zero, i), _mm256_cmpgt_epi32(i, nm1));
            _mm256_or_si256(i, out) // -1 = BORDER
        }
        Wrap::MirrorClampToEdge => _mm256_min_epi32(_mm256_xor_si256(i, _mm256_srai_epi32::<31>(i)), nm1),
    }
}

/// The 32-bit word at byte `at` of the texels, in lanes `m` (0 elsewhere): an
/// unaligned read; within the buffer's last 3 bytes, the buffer's last word
/// (at byte `k.last`) shifted down, so no read leaves the buffer.
#[inline(always)]
unsafe fn word_at(k: &K, at: __m256i, m: __m256i) -> __m256i {
    let off = _mm256_min_epi32(at, k.last);
    let sh = _mm256_slli_epi32::<3>(_mm256_sub_epi32(at, off));
    _mm256_srlv_epi32(_mm256_mask_i32gather_epi32::<1>(_mm256_setzero_si256(), k.data, off, m), sh)
}

/// Gather and decode the texels at wrapped column `i` of the row that starts
/// at texel `row` (row `j`, negative for the border), lanes in `active`.
#[inline(always)]
unsafe fn texel<const SRGB: bool, const A: bool, const F: u8>(
    k: &K,
    row: __m256i,
    i: __m256i,
    j: __m256i,
    active: __m256i,
) -> [__m256; 4] {
    let idx = _mm256_add_epi32(row, i);
    let zero = _mm256_setzero_si256();
    let b = if k.border_on { _mm256_srai_epi32::<31>(_mm256_or_si256(i, j)) } else { zero };
    let m = _mm256_andnot_si256(b, active);
    if _mm256_testz_si256(m, m) == 1 {
        // Every lane is border (or inactive): no fetch (a gather costs as much masked off).
        return k.border;
    }
    let mut px = match F {
        // The texel in the low byte of the word at byte idx (its upper bytes ignored).
        F_GREY8 => decode::<SRGB, A>(k, word_at(k, idx, m)),
        F_RGBA16 => {
            // Words 2 idx (red, green) and 2 idx + 1 (blue, alpha).
            let i2 = _mm256_slli_epi32::<1>(idx);
            let rg = _mm256_mask_i32gather_epi32::<4>(zero, k.data, i2, m);
            let ba = _mm256_mask_i32gather_epi32::<4>(zero, k.data, _mm256_add_epi32(i2, i!(1)), m);
            let lo = i!(0xffff);
            let ch = [_mm256_and_si256(rg, lo), _mm256_srli_epi32::<16>(rg), _mm256_and_si256(ba, lo), _mm256_srli_epi32::<16>(ba)];
            let mut px = [_mm256_setzero_ps(); 4];
            for c in 0..nch(A) {
                px[c] = if SRGB && c < 3 { _mm256_i32gather_ps::<4>(k.lut, ch[c]) } else { _mm256_cvtepi32_ps(ch[c]) };
            }
            px
        }
        F_GREY16 => {
            // The texel in the low half of the word at byte 2 idx.
            let code = _mm256_and_si256(word_at(k, _mm256_slli_epi32::<1>(idx), m), i!(0xffff));
            [grey16::<SRGB>(k, code), _mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps()]
        }
        F_GREYF => {
            let v = _mm256_mask_i32gather_ps::<4>(_mm256_setzero_ps(), k.data as *const f32, idx, _mm256_castsi256_ps(m));
            [v, _mm256_setzero_ps(), _mm256_setzero_ps(), _mm256_setzero_ps()]
        }
        F_F32 => {
            let i4 = _mm256_slli_epi32::<2>(idx);
            let (base, mf) = (k.data as *const f32, _mm256_castsi256_ps(m));
            let mut px = [_mm256_setzero_ps(); 4];
            for (c, p) in px.iter_mut().enumerate().take(nch(A)) {
                *p = _mm256_mask_i32gather_ps::<4>(_mm256_setzero_ps(), base, _mm256_add_epi32(i4, i!(c as i32)), mf);
            }
            px
        }
        _ => decode::<SRGB, A>(k, _mm256_mask_i32gather_epi32::<4>(zero, k.data, idx, m)),
    };
    if k.border_on {
        let bf = _mm256_castsi256_ps(b);
        for c in 0..nch(A) {
            px[c] = _mm256_blendv_ps(px[c], k.border[c], bf);
        }
    }
    px
}

/// 16-bit grey codes (0..65535 in 32-bit lanes) to filterable values.
#[inline(always)]
unsafe fn grey16<const SRGB: bool>(k: &K, code: __m256i) -> __m256 {
    if SRGB {
        _mm256_i32gather_ps::<4>(k.lut, code)
    } else {
        _mm256_cvtepi32_ps(code)
    }
}

/// RGBA8 words to linear floats.
#[inline(always)]
unsafe fn decode<const SRGB: bool, const A: bool>(k: &K, t: __m256i) -> [__m256; 4] {
    let m = i!(0xff);
    let r = _mm256_and_si256(t, m);
    let g = _mm256_and_si256(_mm256_srli_epi32::<8>(t), m);
    let b = _mm256_and_si256(_mm256_srli_epi32::<16>(t), m);
    let a = if A { _mm256_cvtepi32_ps(_mm256_srli_epi32::<24>(t)) } else { _mm256_setzero_ps() };
    if SRGB {
        [_mm256_i32gather_ps::<4>(k.lut, r), _mm256_i32gather_ps::<4>(k.lut, g), _mm256_i32gather_ps::<4>(k.lut, b), a]
    } else {
        [_mm256_cvtepi32_ps(r), _mm256_cvtepi32_ps(g), _mm256_cvtepi32_ps(b), a]
    }
}

#[inline(always)]
unsafe fn lerp4<const A: bool>(t: __m256, a: [__m256; 4], b: [__m256; 4]) -> [__m256; 4] {
    let mut r = a;
    for c in 0..nch(A) {
        r[c] = _mm256_fmadd_ps(t, _mm256_sub_ps(b[c], a[c]), a[c]);
    }
    r
}

/// Grey texels `i0` and `i1` of the row starting at texel `row` (row `j`): one
/// unaligned word in the lanes of `side` (i1 = i0 + 1, both inside) where the
/// row is inside too, the two texels' own fetches in the other active lanes.
#[inline(always)]
unsafe fn grey_pair<const SRGB: bool, const A: bool, const F: u8>(
    k: &K,
    row: __m256i,
    i0: __m256i,
    j: __m256i,
    i1: __m256i,
    active: __m256i,
    side: __m256i,
) -> ([__m256; 4], [__m256; 4]) {
    let m = _mm256_andnot_si256(_mm256_srai_epi32::<31>(j), _mm256_and_si256(active, side));
    let at = _mm256_add_epi32(row, i0);
    let z = _mm256_setzero_ps();
    let (mut a, mut b) = if F == F_GREY8 {
        // Bytes 0 and 1 of the word: decode's first two channels.
        let px = decode::<SRGB, A>(k, word_at(k, at, m));
        ([px[0], z, z, z], [px[1], z, z, z])
    } else {
        let w = word_at(k, _mm256_slli_epi32::<1>(at), m);
        let (lo, hi) = (_mm256_and_si256(w, i!(0xffff)), _mm256_srli_epi32::<16>(w));
        ([grey16::<SRGB>(k, lo), z, z, z], [grey16::<SRGB>(k, hi), z, z, z])
    };
    let rest = _mm256_andnot_si256(m, active);
    if _mm256_testz_si256(rest, rest) == 0 {
        let (x, y) = (texel::<SRGB, A, F>(k, row, i0, j, rest), texel::<SRGB, A, F>(k, row, i1, j, rest));
        let rf = _mm256_castsi256_ps(rest);
        a[0] = _mm256_blendv_ps(a[0], x[0], rf);
        b[0] = _mm256_blendv_ps(b[0], y[0], rf);
    }
    (a, b)
}

/// One level's reconstruction at reduced (u, v).
#[inline(always)]
unsafe fn recon<const BIL: bool, const SRGB: bool, const A: bool, const F: u8>(
    k: &K,
    lv: &Lv,
    u: __m256,
    v: __m256,
    active: __m256i,
) -> [__m256; 4] {
    if BIL {
        let x = _mm256_sub_ps(_mm256_mul_ps(u, lv.wf), f!(0.5));
        let y = _mm256_sub_ps(_mm256_mul_ps(v, lv.hf), f!(0.5));
        let (xf, yf) = (_mm256_floor_ps(x), _mm256_floor_ps(y));
        let (s, t) = (_mm256_sub_ps(x, xf), _mm256_sub_ps(y, yf));
        let (i0, j0) = (_mm256_cvttps_epi32(xf), _mm256_cvttps_epi32(yf));
        let one = i!(1);
        let i0w = wrap(k.wu, k.pow2, i0, lv.w);
        let i1w = wrap(k.wu, k.pow2, _mm256_add_epi32(i0, one), lv.w);
        let j0w = wrap(k.wv, k.pow2, j0, lv.h);
        let j1w = wrap(k.wv, k.pow2, _mm256_add_epi32(j0, one), lv.h);
        let r0 = _mm256_add_epi32(lv.off, _mm256_mullo_epi32(j0w, lv.w));
        let r1 = _mm256_add_epi32(lv.off, _mm256_mullo_epi32(j1w, lv.w));
        let (c00, c10, c01, c11) = if F == F_GREY8 || F == F_GREY16 {
            // Grey bytes / 16-bit words: where i1 is i0 + 1 (not at a wrap seam, a
            // clamped edge or the border) both texels of a row are in one word.
            let side = _mm256_andnot_si256(
                _mm256_srai_epi32::<31>(i0w),
                _mm256_cmpeq_epi32(i1w, _mm256_add_epi32(i0w, one)),
            );
            let (c00, c10) = grey_pair::<SRGB, A, F>(k, r0, i0w, j0w, i1w, active, side);
            let (c01, c11) = grey_pair::<SRGB, A, F>(k, r1, i0w, j1w, i1w, active, side);
            (c00, c10, c01, c11)
        } else {
            (
                texel::<SRGB, A, F>(k, r0, i0w, j0w, active),
                texel::<SRGB, A, F>(k, r0, i1w, j0w, active),
                texel::<SRGB, A, F>(k, r1, i0w, j1w, active),
                texel::<SRGB, A, F>(k, r1, i1w, j1w, active),
            )
        };
        let r0 = lerp4::<A>(s, c00, c10);
        let r1 = lerp4::<A>(s, c01, c11);
        lerp4::<A>(t, r0, r1)
    } else {
        let i = _mm256_cvttps_epi32(_mm256_floor_ps(_mm256_mul_ps(u, lv.wf)));
        let j = _mm256_cvttps_epi32(_mm256_floor_ps(_mm256_mul_ps(v, lv.hf)));
        let (iw, jw) = (wrap(k.wu, k.pow2, i, lv.w), wrap(k.wv, k.pow2, j, lv.h));
        let row = _mm256_add_epi32(lv.off, _mm256_mullo_epi32(jw, lv.w));
        texel::<SRGB, A, F>(k, row, iw, jw, active)
    }
}

/// Eight samples: finite test, wrap reduction, one or two levels, blend.
/// `lb` (or, if `db` is given, the level `db`) is the second level.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn batch<const BIL: bool, const SRGB: bool, const A: bool, const F: u8>(
    k: &K,
    u: __m256,
    v: __m256,
    la: &Lv,
    lb: &Lv,
    db: Option<__m256i>,
    frac: __m256,
    two: __m256,
    cnt: &mut Counts,
) -> [__m256; 4] {
    let absm = _mm256_castsi256_ps(i!(0x7fff_ffff));
    let inf = f!(f32::INFINITY);
    let fin = _mm256_and_ps(
        _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(u, absm), inf),
        _mm256_cmp_ps::<_CMP_LT_OQ>(_mm256_and_ps(v, absm), inf),
    );
    // Non-finite lanes read nothing and return 0; give them harmless coordinates.
    let u = _mm256_and_ps(reduce(k.wu, u), fin);
    let v = _mm256_and_ps(reduce(k.wv, v), fin);
    let two = _mm256_and_ps(two, fin);
    let fbits = _mm256_movemask_ps(fin);
    let tbits = _mm256_movemask_ps(two);
    cnt.l1 += fbits.count_ones() as u64;
    cnt.l2 += tbits.count_ones() as u64;
    let mut px = recon::<BIL, SRGB, A, F>(k, la, u, v, _mm256_castps_si256(fin));
    if tbits != 0 {
        let lb2 = match db {
            Some(d) => level(k, d),
            None => *lb,
        };
        let pb = recon::<BIL, SRGB, A, F>(k, &lb2, u, v, _mm256_castps_si256(two));
        let bl = lerp4::<A>(frac, px, pb);
        for c in 0..nch(A) {
            px[c] = _mm256_blendv_ps(px[c], bl[c], two);
        }
    }
    for c in 0..nch(A) {
        let x = if k.scale[c] == 1.0 { px[c] } else { _mm256_mul_ps(px[c], f!(k.scale[c])) };
        px[c] = _mm256_and_ps(x, fin);
    }
    px
}

// ----------------------------------------------------------------- aniso

/// The aniso filter (`crate::footprint`, `Kernel::aniso`), 8 samples per step,
/// as the AVX-512 kernel does it: N (or the dense scheme's M), lambda' and the
/// probe line per lane with the scalar's operations, then the probes in lock
/// step, lanes with fewer probes masked off.
///
/// # Safety
/// The CPU must have AVX2 and FMA; `p` must describe `p.texels` truthfully and
/// `lod` must hold per-sample derivatives.
#[target_feature(enable = "avx2,fma")]
pub(super) unsafe fn aniso_chunk(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> (Stats, Option<CostProfile>) {
    macro_rules! an {
        ($f:expr) => {
            match (p.srgb && srgb_codes($f), p.channels == 4) {
                (false, false) => aniso_k::<false, false, { $f }>(p, uv, lod, out),
                (true, false) => aniso_k::<true, false, { $f }>(p, uv, lod, out),
                (false, true) => aniso_k::<false, true, { $f }>(p, uv, lod, out),
                (true, true) => aniso_k::<true, true, { $f }>(p, uv, lod, out),
            }
        };
    }
    by_format!(p, an)
}

#[target_feature(enable = "avx2,fma")]
unsafe fn aniso_k<const SRGB: bool, const A: bool, const F: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> (Stats, Option<CostProfile>) {
    let n = uv.len();
    let c = p.channels;
    debug_assert_eq!(out.len(), n * c);
    debug_assert!(p.mode == MipMode::Linear);
    let k = make_k::<SRGB, F>(p);
    let (amax, dens) = p.aniso.expect("aniso plan");
    let mut cnt = Counts { aniso: true, profile: p.profile.then(CostProfile::default), ..Default::default() };
    let LodSrc::Derivs { dx: dxs, dy: dys } = lod else { unreachable!("aniso runs SIMD with derivatives only") };
    let full = n / L * L;
    let mut s = 0;
    while s < full {
        step_aniso::<SRGB, A, F>(
            &k,
            amax,
            dens,
            uv.as_ptr().add(s),
            dxs.as_ptr().add(s),
            dys.as_ptr().add(s),
            out.as_mut_ptr().add(s * c),
            c,
            L,
            &mut cnt,
        );
        s += L;
    }
    if full < n {
        let m = n - full;
        let mut tuv = [[f32::NAN; 2]; L];
        let mut tdx = [[0.0f32; 2]; L];
        let mut tdy = [[0.0f32; 2]; L];
        tuv[..m].copy_from_slice(&uv[full..]);
        tdx[..m].copy_from_slice(&dxs[full..]);
        tdy[..m].copy_from_slice(&dys[full..]);
        let mut tout = [0.0f32; L * 4];
        step_aniso::<SRGB, A, F>(&k, amax, dens, tuv.as_ptr(), tdx.as_ptr(), tdy.as_ptr(), tout.as_mut_ptr(), c, m, &mut cnt);
        out[full * c..].copy_from_slice(&tout[..m * c]);
    }
    let st = cnt.stats(n, true);
    (st, cnt.profile.take())
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn step_aniso<const SRGB: bool, const A: bool, const F: u8>(
    k: &K,
    amax: u32,
    dens: f32,
    uvp: *const [f32; 2],
    dxp: *const [f32; 2],
    dyp: *const [f32; 2],
    dst: *mut f32,
    c: usize,
    valid: usize,
    cnt: &mut Counts,
) {
    let (u0, v0) = load2(uvp);
    let (dxu, dxv) = load2(dxp);
    let (dyu, dyv) = load2(dyp);
    let absm = _mm256_castsi256_ps(i!(0x7fff_ffff));
    let abs = |x: __m256| _mm256_and_ps(x, absm);
    let zero = _mm256_setzero_ps();
    let inf = f!(f32::INFINITY);
    let fin = _mm256_and_ps(_mm256_cmp_ps::<_CMP_LT_OQ>(abs(u0), inf), _mm256_cmp_ps::<_CMP_LT_OQ>(abs(v0), inf));
    // lambda_base, as `lod::lambda_base` (no fused multiply-add).
    let ax = _mm256_mul_ps(dxu, k.w0f);
    let ay = _mm256_mul_ps(dxv, k.h0f);
    let bx = _mm256_mul_ps(dyu, k.w0f);
    let by = _mm256_mul_ps(dyv, k.h0f);
    let px2 = _mm256_add_ps(_mm256_mul_ps(ax, ax), _mm256_mul_ps(ay, ay));
    let py2 = _mm256_add_ps(_mm256_mul_ps(bx, bx), _mm256_mul_ps(by, by));
    let nan = _mm256_cmp_ps::<_CMP_UNORD_Q>(px2, py2);
    let m2 = _mm256_or_ps(_mm256_max_ps(px2, py2), nan);
    let lam = _mm256_mul_ps(f!(0.5), fast_log2(m2));
    // The major derivative: dx where Px^2 >= Py^2.
    let xm = _mm256_cmp_ps::<_CMP_GE_OQ>(px2, py2);
    let pmax2 = _mm256_blendv_ps(py2, px2, xm);
    let pmin2 = _mm256_blendv_ps(px2, py2, xm);
    let maju = _mm256_blendv_ps(dyu, dxu, xm);
    let majv = _mm256_blendv_ps(dyv, dxv, xm);
    // N = min(ceil(Pmax / Pmin), max_aniso); 1 where lambda is not finite.
    let af = f!(amax as f32);
    let one = f!(1.0);
    let r = _mm256_sqrt_ps(_mm256_div_ps(pmax2, pmin2));
    let nr = _mm256_min_ps(_mm256_max_ps(_mm256_ceil_ps(r), one), af);
    let nr = _mm256_blendv_ps(nr, af, _mm256_cmp_ps::<_CMP_GE_OQ>(r, af));
    let nf = _mm256_blendv_ps(af, nr, _mm256_cmp_ps::<_CMP_GT_OQ>(pmin2, zero));
    let lamfin = _mm256_cmp_ps::<_CMP_LT_OQ>(abs(lam), inf);
    let nf = _mm256_blendv_ps(one, nf, lamfin);
    let n1 = _mm256_cmp_ps::<_CMP_EQ_OQ>(nf, one);
    let base = _mm256_blendv_ps(_mm256_sub_ps(lam, fast_log2(nf)), lam, n1);
    // probe_density > 1 (and max_aniso > 1): the dense scheme on the true
    // footprint, `footprint::dense_plan` operation by operation.
    let (mf, base, maju, majv, dense) = if dens > 1.0 && amax > 1 {
        let p = _mm256_add_ps(_mm256_mul_ps(ax, ax), _mm256_mul_ps(bx, bx));
        let q = _mm256_add_ps(_mm256_mul_ps(ax, ay), _mm256_mul_ps(bx, by));
        let r = _mm256_add_ps(_mm256_mul_ps(ay, ay), _mm256_mul_ps(by, by));
        let half = _mm256_mul_ps(f!(0.5), _mm256_sub_ps(p, r));
        let disc = _mm256_sqrt_ps(_mm256_add_ps(_mm256_mul_ps(half, half), _mm256_mul_ps(q, q)));
        let l1 = _mm256_add_ps(_mm256_mul_ps(f!(0.5), _mm256_add_ps(p, r)), disc);
        let ok = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(l1, zero), _mm256_cmp_ps::<_CMP_LT_OQ>(l1, inf));
        let dense = _mm256_and_ps(ok, lamfin);
        let smax = _mm256_sqrt_ps(l1);
        let det = _mm256_sub_ps(_mm256_mul_ps(ax, by), _mm256_mul_ps(ay, bx));
        let smin = _mm256_min_ps(_mm256_div_ps(abs(det), smax), smax);
        let wide = _mm256_cmp_ps::<_CMP_GT_OQ>(_mm256_mul_ps(smin, af), smax);
        let ratio = _mm256_blendv_ps(af, _mm256_div_ps(smax, smin), wide);
        let dm = _mm256_ceil_ps(_mm256_mul_ps(f!(dens), ratio));
        let dm = _mm256_min_ps(_mm256_max_ps(dm, one), f!(MAX_PROBES as f32));
        let db = _mm256_sub_ps(_mm256_mul_ps(f!(0.5), fast_log2(l1)), fast_log2(ratio));
        let db = _mm256_add_ps(db, f!(crate::footprint::DENSE_LEVEL_BIAS));
        let pr = _mm256_cmp_ps::<_CMP_GE_OQ>(p, r);
        let v0 = _mm256_blendv_ps(q, _mm256_sub_ps(l1, r), pr);
        let v1 = _mm256_blendv_ps(_mm256_sub_ps(l1, p), q, pr);
        let mv = _mm256_max_ps(abs(v0), abs(v1));
        let good = _mm256_and_ps(_mm256_cmp_ps::<_CMP_GT_OQ>(mv, zero), _mm256_cmp_ps::<_CMP_LT_OQ>(mv, inf));
        let s0 = _mm256_div_ps(v0, mv);
        let s1 = _mm256_div_ps(v1, mv);
        let nn = _mm256_sqrt_ps(_mm256_add_ps(_mm256_mul_ps(s0, s0), _mm256_mul_ps(s1, s1)));
        let e0 = _mm256_blendv_ps(one, _mm256_div_ps(s0, nn), good);
        let e1 = _mm256_blendv_ps(zero, _mm256_div_ps(s1, nn), good);
        let du = _mm256_div_ps(_mm256_mul_ps(e0, smax), k.w0f);
        let dv = _mm256_div_ps(_mm256_mul_ps(e1, smax), k.h0f);
        (
            _mm256_blendv_ps(nf, dm, dense),
            _mm256_blendv_ps(base, db, dense),
            _mm256_blendv_ps(maju, du, dense),
            _mm256_blendv_ps(majv, dv, dense),
            dense,
        )
    } else {
        (nf, base, maju, majv, zero)
    };
    let l = _mm256_add_ps(base, k.bias);
    let lp = _mm256_blendv_ps(
        _mm256_min_ps(_mm256_max_ps(l, k.min_lod), k.max_lod),
        l,
        _mm256_cmp_ps::<_CMP_UNORD_Q>(l, l),
    );
    let (d, frac, two) = choose(k, lp);
    let la = level(k, d);
    let lb = level(k, _mm256_min_epi32(_mm256_add_epi32(d, i!(1)), i!(k.q)));
    let two = _mm256_and_ps(two, fin);
    let inv = _mm256_div_ps(one, _mm256_blendv_ps(_mm256_add_ps(mf, one), mf, dense));
    let w = _mm256_div_ps(one, mf);
    let single = _mm256_cmp_ps::<_CMP_EQ_OQ>(mf, one);
    let mi = _mm256_and_si256(_mm256_cvttps_epi32(mf), _mm256_castps_si256(fin));
    let mut ms = [0i32; L];
    _mm256_storeu_si256(ms.as_mut_ptr() as *mut _, mi);
    let mmax = ms.iter().copied().max().unwrap_or(0);
    let mut acc = [_mm256_setzero_ps(); 4];
    for i in 1..=mmax {
        let active = _mm256_castsi256_ps(_mm256_cmpgt_epi32(mi, i!(i - 1)));
        let fi = f!(i as f32);
        let t = _mm256_blendv_ps(fi, _mm256_sub_ps(fi, f!(0.5)), dense);
        let t = _mm256_sub_ps(_mm256_mul_ps(t, inv), f!(0.5));
        let uu = _mm256_blendv_ps(_mm256_add_ps(u0, _mm256_mul_ps(t, maju)), u0, single);
        let vv = _mm256_blendv_ps(_mm256_add_ps(v0, _mm256_mul_ps(t, majv)), v0, single);
        let uu = _mm256_and_ps(reduce(k.wu, uu), active);
        let vv = _mm256_and_ps(reduce(k.wv, vv), active);
        let mut px = recon::<true, SRGB, A, F>(k, &la, uu, vv, _mm256_castps_si256(active));
        let t2 = _mm256_and_ps(active, two);
        let t2bits = _mm256_movemask_ps(t2);
        if t2bits != 0 {
            let pb = recon::<true, SRGB, A, F>(k, &lb, uu, vv, _mm256_castps_si256(t2));
            let bl = lerp4::<A>(frac, px, pb);
            for ch in 0..nch(A) {
                px[ch] = _mm256_blendv_ps(px[ch], bl[ch], t2);
            }
        }
        cnt.l1 += _mm256_movemask_ps(active).count_ones() as u64;
        cnt.l2 += t2bits.count_ones() as u64;
        for ch in 0..nch(A) {
            acc[ch] = _mm256_blendv_ps(acc[ch], _mm256_fmadd_ps(w, px[ch], acc[ch]), active);
        }
    }
    let twobits = _mm256_movemask_ps(two);
    for (lane, &m) in ms.iter().enumerate() {
        let m = m as u64;
        cnt.probes += m;
        if m > 1 {
            cnt.weights += m;
        }
        if lane < valid {
            if let Some(p) = cnt.profile.as_mut() {
                let tw = ((twobits >> lane) & 1) as u64;
                let levels = m * (1 + tw);
                p.record_n([4 * levels, 3 * levels + m * tw, if m > 1 { m } else { 0 }, m], 1);
            }
        }
    }
    for ch in 0..nch(A) {
        let x = if k.scale[ch] == 1.0 { acc[ch] } else { _mm256_mul_ps(acc[ch], f!(k.scale[ch])) };
        acc[ch] = _mm256_and_ps(x, fin);
    }
    store(acc, dst, c);
}
