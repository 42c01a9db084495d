//! AVX-512 kernel (F, BW, DQ, VL): 16 samples per step, lane masks in mask
//! registers. The same steps as `avx2.rs`, which documents them.
// Channel loops index several per-channel arrays in step.
#![allow(clippy::needless_range_loop)]

use super::{Counts, LodSrc, Plan};
use crate::filter::MipMode;
use crate::lod::LevelChoice;
use crate::types::{CostProfile, Stats, MAX_PROBES};
use crate::codec as srgb;
use crate::wrap::Wrap;
use std::arch::x86_64::*;

const L: usize = 16;

pub(super) fn supported() -> bool {
    is_x86_feature_detected!("avx512f")
        && is_x86_feature_detected!("avx512bw")
        && is_x86_feature_detected!("avx512dq")
        && is_x86_feature_detected!("avx512vl")
        && is_x86_feature_detected!("avx2")
        && is_x86_feature_detected!("fma")
}

#[derive(Clone, Copy)]
struct Lv {
    w: __m512i,
    h: __m512i,
    wf: __m512,
    hf: __m512,
    off: __m512i,
}

struct K {
    data: *const i32,
    lut: *const f32,
    /// First texel of levels 0..16 and 16..32 (a level index selects by permute).
    offs: [__m512i; 2],
    /// Both sides are powers of two (so are all level sides): repeat is a mask.
    pow2: bool,
    w0: __m512i,
    h0: __m512i,
    w0f: __m512,
    h0f: __m512,
    q: i32,
    wu: Wrap,
    wv: Wrap,
    border_on: bool,
    /// Index of the last texel of level 0 (the 3-byte fetch of `texel`).
    last: __m512i,
    /// The border colour in the units texels are filtered in.
    border: [__m512; 4],
    /// Texels are filtered as integer codes 0..255 where they are not sRGB
    /// (the 1/255 is applied once, to the result) and as linear values where
    /// they are: the factor per channel that brings a result to linear.
    scale: [f32; 4],
    /// DEC_SRGB_VBMI: byte plane b of the fixed-point table, entries 64 q .. 64 q + 64, at 4 b + q.
    planes: [__m512i; 12],
    /// DEC_SRGB_VBMI: per colour channel, the byte indices that gather its
    /// three looked-up bytes into one little-endian word (two permutes);
    /// 16-bit textures: per channel, the word indices of `texel16`.
    pick: [__m512i; 6],
    bias: __m512,
    min_lod: __m512,
    max_lod: __m512,
    mode: MipMode,
}

struct Consts {
    a: Lv,
    b: Lv,
    frac: __m512,
    two: __mmask16,
    derivs: bool,
}

const fn nch(alpha: bool) -> usize {
    if alpha {
        4
    } else {
        3
    }
}

macro_rules! f {
    ($x:expr) => {
        _mm512_set1_ps($x)
    };
}
macro_rules! i {
    ($x:expr) => {
        _mm512_set1_epi32($x)
    };
}

/// Sample one chunk. `uv`, the derivatives in `lod` and `out` cover the same samples.
///
/// # Safety
/// The CPU must have the features `supported` checks; `p` must describe `p.texels` truthfully.
pub(super) unsafe fn chunk(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> (Stats, Option<CostProfile>) {
    if p.scalar != super::Scalar::U8 {
        return chunk_wide(p, uv, lod, out);
    }
    let dec = if !p.srgb {
        DEC_LINEAR
    } else if vbmi() {
        DEC_SRGB_VBMI
    } else {
        DEC_SRGB_GATHER
    };
    // Repeat on both axes of a power-of-two texture (the common case) gets
    // its own instance, with wrapping by mask and no wrap-mode dispatch.
    let rp = p.wrap_u == Wrap::Repeat && p.wrap_v == Wrap::Repeat && pow2(p);
    // Grey: one byte per texel, one channel out (`texel`'s 1-byte fetch).
    let grey = p.channels == 1;
    macro_rules! go {
        ($bil:literal, $a:literal, $rp:literal, $bpt:literal) => {
            match dec {
                DEC_LINEAR => chunk_f::<$bil, DEC_LINEAR, $a, $rp, $bpt>(p, uv, lod, out),
                DEC_SRGB_GATHER => chunk_f::<$bil, DEC_SRGB_GATHER, $a, $rp, $bpt>(p, uv, lod, out),
                _ => chunk_vbmi::<$bil, $a, $rp, $bpt>(p, uv, lod, out),
            }
        };
    }
    if p.aniso.is_some() {
        macro_rules! an {
            ($a:literal, $rp:literal, $bpt:literal) => {
                match dec {
                    DEC_LINEAR => aniso_f::<DEC_LINEAR, $a, $rp, $bpt>(p, uv, lod, out),
                    DEC_SRGB_GATHER => aniso_f::<DEC_SRGB_GATHER, $a, $rp, $bpt>(p, uv, lod, out),
                    _ => aniso_vbmi::<$a, $rp, $bpt>(p, uv, lod, out),
                }
            };
        }
        return match (grey, p.channels == 4, rp) {
            (true, _, false) => an!(false, false, 1),
            (true, _, true) => an!(false, true, 1),
            (false, false, false) => an!(false, false, 4),
            (false, false, true) => an!(false, true, 4),
            (false, true, false) => an!(true, false, 4),
            (false, true, true) => an!(true, true, 4),
        };
    }
    let st = match (p.bilinear, grey, p.channels == 4, rp) {
        (false, true, _, false) => go!(false, false, false, 1),
        (false, true, _, true) => go!(false, false, true, 1),
        (true, true, _, false) => go!(true, false, false, 1),
        (true, true, _, true) => go!(true, false, true, 1),
        (false, false, false, false) => go!(false, false, false, 4),
        (false, false, false, true) => go!(false, false, true, 4),
        (false, false, true, false) => go!(false, true, false, 4),
        (false, false, true, true) => go!(false, true, true, 4),
        (true, false, false, false) => go!(true, false, false, 4),
        (true, false, false, true) => go!(true, false, true, 4),
        (true, false, true, false) => go!(true, true, false, 4),
        (true, false, true, true) => go!(true, true, true, 4),
    };
    (st, None)
}

/// [`chunk`] for 16-bit (8-byte texels) and float (16-byte texels) textures
/// stored four channels per texel.
unsafe fn chunk_wide(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> (Stats, Option<CostProfile>) {
    let rp = p.wrap_u == Wrap::Repeat && p.wrap_v == Wrap::Repeat && pow2(p);
    let f32s = p.scalar == super::Scalar::F32;
    // Grey: 2-byte (16-bit) or 4-byte (float) texels, one channel out.
    let grey = p.channels == 1;
    macro_rules! go {
        ($bil:literal, $a:literal, $rp:literal) => {
            match (f32s, p.srgb, grey) {
                (true, _, true) => chunk_f::<$bil, DEC_F32, false, $rp, 4>(p, uv, lod, out),
                (true, _, false) => chunk_f::<$bil, DEC_F32, $a, $rp, 16>(p, uv, lod, out),
                (false, true, true) => chunk_f::<$bil, DEC_SRGB16, false, $rp, 2>(p, uv, lod, out),
                (false, true, false) => chunk_f::<$bil, DEC_SRGB16, $a, $rp, 8>(p, uv, lod, out),
                (false, false, true) => chunk_f::<$bil, DEC_LINEAR16, false, $rp, 2>(p, uv, lod, out),
                (false, false, false) => chunk_f::<$bil, DEC_LINEAR16, $a, $rp, 8>(p, uv, lod, out),
            }
        };
    }
    if p.aniso.is_some() {
        macro_rules! an {
            ($a:literal, $rp:literal) => {
                match (f32s, p.srgb, grey) {
                    (true, _, true) => aniso_f::<DEC_F32, false, $rp, 4>(p, uv, lod, out),
                    (true, _, false) => aniso_f::<DEC_F32, $a, $rp, 16>(p, uv, lod, out),
                    (false, true, true) => aniso_f::<DEC_SRGB16, false, $rp, 2>(p, uv, lod, out),
                    (false, true, false) => aniso_f::<DEC_SRGB16, $a, $rp, 8>(p, uv, lod, out),
                    (false, false, true) => aniso_f::<DEC_LINEAR16, false, $rp, 2>(p, uv, lod, out),
                    (false, false, false) => aniso_f::<DEC_LINEAR16, $a, $rp, 8>(p, uv, lod, out),
                }
            };
        }
        return match (p.channels == 4, rp) {
            (false, false) => an!(false, false),
            (false, true) => an!(false, true),
            (true, false) => an!(true, false),
            (true, true) => an!(true, true),
        };
    }
    let st = match (p.bilinear, p.channels == 4, rp) {
        (false, false, false) => go!(false, false, false),
        (false, false, true) => go!(false, false, true),
        (false, true, false) => go!(false, true, false),
        (false, true, true) => go!(false, true, true),
        (true, false, false) => go!(true, false, false),
        (true, false, true) => go!(true, false, true),
        (true, true, false) => go!(true, true, false),
        (true, true, true) => go!(true, true, true),
    };
    (st, None)
}

fn pow2(p: &Plan<'_>) -> bool {
    (p.w0 as u32).is_power_of_two() && (p.h0 as u32).is_power_of_two()
}

/// How texels become filterable values: codes 0..255 as floats (linear
/// textures), the sRGB table by gathers, or the sRGB table split into three
/// byte planes looked up 64 bytes at a time by VBMI byte permutes.
const DEC_LINEAR: u8 = 0;
const DEC_SRGB_GATHER: u8 = 1;
/// 16-bit textures (8-byte texels): codes 0..65535 as floats, or the colour
/// channels through the 16-bit sRGB table by gathers.
const DEC_LINEAR16: u8 = 3;
const DEC_SRGB16: u8 = 4;
/// Float textures (16-byte texels): the values as they are (sRGB decoded when built).
const DEC_F32: u8 = 5;
const DEC_SRGB_VBMI: u8 = 2;

/// The sRGB table as 23-bit fixed point (1.0 = 2^23), which keeps every entry
/// within 6e-8 of the float table and fits three bytes.
const SRGB_FIX_BITS: i32 = 23;

fn vbmi() -> bool {
    is_x86_feature_detected!("avx512vbmi") && !super::NO_VBMI.load(std::sync::atomic::Ordering::Relaxed)
}

#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx2,fma")]
unsafe fn chunk_f<const BIL: bool, const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> Stats {
    chunk_k::<BIL, DEC, A, RP, BPT>(p, uv, lod, out)
}

#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512vbmi,avx2,fma")]
unsafe fn chunk_vbmi<const BIL: bool, const A: bool, const RP: bool, const BPT: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> Stats {
    chunk_k::<BIL, DEC_SRGB_VBMI, A, RP, BPT>(p, uv, lod, out)
}

#[inline(always)]
unsafe fn chunk_k<const BIL: bool, const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> Stats {
    let n = uv.len();
    let c = p.channels;
    debug_assert_eq!(out.len(), n * c);
    debug_assert!(p.offsets.len() <= 32);
    let k = make_k::<DEC, BPT>(p);
    let mut cnt = Counts::default();
    let (cd, cfrac, ctwo) = match lod {
        LodSrc::Const(LevelChoice::Magnify) => (0, 0.0, false),
        LodSrc::Const(LevelChoice::One(d)) => (d as i32, 0.0, false),
        LodSrc::Const(LevelChoice::Two(d, fr)) => (d as i32, fr, true),
        LodSrc::Derivs { .. } => (0, 0.0, false),
    };
    let cl = Consts {
        a: level(&k, i!(cd)),
        b: level(&k, i!((cd + 1).min(k.q))),
        frac: f!(cfrac),
        two: if ctwo { 0xffff } else { 0 },
        derivs: matches!(lod, LodSrc::Derivs { .. }),
    };
    let (dxs, dys) = match lod {
        LodSrc::Derivs { dx, dy } => (dx, dy),
        LodSrc::Const(_) => (uv, uv),
    };
    let full = n / L * L;
    let mut s = 0;
    while s < full {
        step::<BIL, DEC, A, RP, BPT>(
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
        step::<BIL, DEC, A, RP, BPT>(&k, &cl, tuv.as_ptr(), tdx.as_ptr(), tdy.as_ptr(), tout.as_mut_ptr(), c, &mut cnt);
        out[full * c..].copy_from_slice(&tout[..m * c]);
    }
    cnt.stats(n, BIL)
}

#[inline(always)]
unsafe fn make_k<const DEC: u8, const BPT: u8>(p: &Plan<'_>) -> K {
    debug_assert!(BPT != 1 || p.texels.len() >= 4);
    let fix = 1.0 / (1 << SRGB_FIX_BITS) as f32;
    let scale = match DEC {
        DEC_LINEAR => [1.0 / 255.0; 4],
        DEC_SRGB_GATHER => [1.0, 1.0, 1.0, 1.0 / 255.0],
        DEC_LINEAR16 => [1.0 / 65535.0; 4],
        DEC_SRGB16 => [1.0, 1.0, 1.0, 1.0 / 65535.0],
        DEC_F32 => [1.0; 4],
        _ => [fix, fix, fix, 1.0 / 255.0],
    };
    K {
        data: p.texels.as_ptr() as *const i32,
        lut: if DEC == DEC_SRGB16 { srgb::srgb16_table().as_ptr() } else { srgb::srgb8_table().as_ptr() },
        offs: {
            let mut o = [0i32; 32];
            o[..p.offsets.len()].copy_from_slice(&p.offsets);
            [_mm512_loadu_si512(o.as_ptr() as *const _), _mm512_loadu_si512(o[16..].as_ptr() as *const _)]
        },
        pow2: pow2(p),
        w0: i!(p.w0),
        h0: i!(p.h0),
        w0f: f!(p.w0 as f32),
        h0f: f!(p.h0 as f32),
        q: p.q,
        wu: p.wrap_u,
        wv: p.wrap_v,
        border_on: p.wrap_u == Wrap::ClampToBorder || p.wrap_v == Wrap::ClampToBorder,
        // BPT 1: the byte offset of the buffer's last 32-bit word (see `texel`).
        last: if BPT == 1 || BPT == 2 { i!((p.texels.len() - 4) as i32) } else { i!(p.w0 * p.h0 - 1) },
        border: [0, 1, 2, 3].map(|c| f!(p.border[c] / scale[c])),
        scale,
        planes: if DEC == DEC_SRGB_VBMI { srgb_planes() } else { [_mm512_setzero_si512(); 12] },
        pick: match DEC {
            DEC_SRGB_VBMI => pick_indices(),
            DEC_LINEAR16 | DEC_SRGB16 => pick16_indices(),
            _ => [_mm512_setzero_si512(); 6],
        },
        bias: f!(p.lod.lod_bias),
        min_lod: f!(p.lod.min_lod),
        max_lod: f!(p.lod.max_lod),
        mode: p.mode,
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn step<const BIL: bool, const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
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
        let db = _mm512_min_epi32(_mm512_add_epi32(d, i!(1)), i!(k.q));
        batch::<BIL, DEC, A, RP, BPT>(k, u, v, &a, &a, Some(db), frac, two, cnt)
    } else {
        batch::<BIL, DEC, A, RP, BPT>(k, u, v, &cl.a, &cl.b, None, cl.frac, cl.two, cnt)
    };
    debug_assert_eq!(c, if is_grey(DEC, BPT) { 1 } else { nch(A) });
    store::<DEC, A, BPT>(px, dst)
}

/// Texels of one channel: bytes and 16-bit words by the unaligned fetch, floats.
const fn is_grey(dec: u8, bpt: u8) -> bool {
    bpt == 1 || bpt == 2 || (dec == DEC_F32 && bpt == 4)
}

/// Write 16 samples: grey ([`is_grey`]), RGB or RGBA.
#[inline(always)]
unsafe fn store<const DEC: u8, const A: bool, const BPT: u8>(px: [__m512; 4], dst: *mut f32) {
    if is_grey(DEC, BPT) {
        _mm512_storeu_ps(dst, px[0])
    } else if A {
        store4(px, dst)
    } else {
        store3(px, dst)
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

/// Load 16 [f32; 2] pairs as (x of each, y of each).
#[inline(always)]
unsafe fn load2(p: *const [f32; 2]) -> (__m512, __m512) {
    let f = p as *const f32;
    let a = _mm512_loadu_ps(f);
    let b = _mm512_loadu_ps(f.add(16));
    let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    let odd = _mm512_add_epi32(even, i!(1));
    (_mm512_permutex2var_ps(a, even, b), _mm512_permutex2var_ps(a, odd, b))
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
        let mut rg = [0i32; 16];
        let mut b = [0i32; 16];
        let mut mask = 0u16;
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

/// `lod::fast_log2`, lane by lane, with the same operations.
#[inline(always)]
unsafe fn fast_log2(x: __m512) -> __m512 {
    let tiny = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, f!(f32::MIN_POSITIVE));
    let xs = _mm512_mask_mul_ps(x, tiny, x, f!(8388608.0));
    let adj = _mm512_maskz_mov_epi32(tiny, i!(23));
    let bits = _mm512_castps_si512(xs);
    let e = _mm512_srai_epi32::<23>(_mm512_sub_epi32(bits, i!(0x3f35_04f3)));
    let m = _mm512_castsi512_ps(_mm512_sub_epi32(bits, _mm512_slli_epi32::<23>(e)));
    let one = f!(1.0);
    let s = _mm512_div_ps(_mm512_sub_ps(m, one), _mm512_add_ps(m, one));
    let s2 = _mm512_mul_ps(s, s);
    let c = crate::lod::LOG2_C;
    let p = _mm512_add_ps(f!(c[2]), _mm512_mul_ps(s2, f!(c[3])));
    let p = _mm512_add_ps(f!(c[1]), _mm512_mul_ps(s2, p));
    let p = _mm512_add_ps(f!(c[0]), _mm512_mul_ps(s2, p));
    let r = _mm512_add_ps(_mm512_cvtepi32_ps(_mm512_sub_epi32(e, adj)), _mm512_mul_ps(s, p));
    let zero = _mm512_setzero_ps();
    let r = _mm512_mask_mov_ps(r, _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(x, zero), f!(f32::NEG_INFINITY));
    let r = _mm512_mask_mov_ps(r, _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(x, f!(f32::INFINITY)), f!(f32::INFINITY));
    let bad = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(x, zero) | _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(x, x);
    _mm512_mask_mov_ps(r, bad, f!(f32::NAN))
}

#[inline(always)]
unsafe fn lambda(k: &K, dxu: __m512, dxv: __m512, dyu: __m512, dyv: __m512) -> __m512 {
    let ax = _mm512_mul_ps(dxu, k.w0f);
    let ay = _mm512_mul_ps(dxv, k.h0f);
    let bx = _mm512_mul_ps(dyu, k.w0f);
    let by = _mm512_mul_ps(dyv, k.h0f);
    let px2 = _mm512_add_ps(_mm512_mul_ps(ax, ax), _mm512_mul_ps(ay, ay));
    let py2 = _mm512_add_ps(_mm512_mul_ps(bx, bx), _mm512_mul_ps(by, by));
    let nan = _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(px2, py2);
    let m = _mm512_mask_mov_ps(_mm512_max_ps(px2, py2), nan, f!(f32::NAN));
    let base = _mm512_mul_ps(f!(0.5), fast_log2(m));
    let l = _mm512_add_ps(base, k.bias);
    let clamped = _mm512_min_ps(_mm512_max_ps(l, k.min_lod), k.max_lod);
    _mm512_mask_mov_ps(clamped, _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(l, l), l)
}

#[inline(always)]
unsafe fn choose(k: &K, lambda: __m512) -> (__m512i, __m512, __mmask16) {
    let zero = _mm512_setzero_ps();
    let pos = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(lambda, zero);
    let q = k.q as f32;
    match k.mode {
        MipMode::None => (_mm512_setzero_si512(), zero, 0),
        MipMode::Nearest => {
            let lc = _mm512_min_ps(lambda, f!(q + 1.0));
            let up = _mm512_roundscale_ps::<{ _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC }>(_mm512_add_ps(lc, f!(0.5)));
            let dn = _mm512_cvttps_epi32(_mm512_sub_ps(up, f!(1.0)));
            let low = _mm512_cmp_ps_mask::<_CMP_LE_OQ>(lambda, f!(0.5));
            let high = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(lambda, f!(q + 0.5));
            let d = _mm512_mask_mov_epi32(dn, high, i!(k.q));
            (_mm512_maskz_mov_epi32(pos & !low, d), zero, 0)
        }
        MipMode::Linear => {
            let ge = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(lambda, f!(q));
            let d1 =
                _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(_mm512_min_ps(lambda, f!(q)));
            let frac = _mm512_sub_ps(lambda, d1);
            let d = _mm512_mask_mov_epi32(_mm512_cvttps_epi32(d1), ge, i!(k.q));
            let d = _mm512_maskz_mov_epi32(pos, d);
            let two = pos & !ge & _mm512_cmp_ps_mask::<_CMP_NEQ_OQ>(frac, zero);
            (d, _mm512_maskz_mov_ps(two, frac), two)
        }
    }
}

#[inline(always)]
unsafe fn level(k: &K, d: __m512i) -> Lv {
    let one = i!(1);
    let w = _mm512_max_epi32(_mm512_srlv_epi32(k.w0, d), one);
    let h = _mm512_max_epi32(_mm512_srlv_epi32(k.h0, d), one);
    let off = _mm512_permutex2var_epi32(k.offs[0], d, k.offs[1]);
    Lv { w, h, wf: _mm512_cvtepi32_ps(w), hf: _mm512_cvtepi32_ps(h), off }
}

#[inline(always)]
unsafe fn floor(x: __m512) -> __m512 {
    _mm512_roundscale_ps::<{ _MM_FROUND_TO_NEG_INF | _MM_FROUND_NO_EXC }>(x)
}

#[inline(always)]
unsafe fn reduce(w: Wrap, u: __m512) -> __m512 {
    match w {
        Wrap::Repeat => _mm512_sub_ps(u, floor(u)),
        Wrap::MirroredRepeat => _mm512_sub_ps(u, _mm512_mul_ps(f!(2.0), floor(_mm512_mul_ps(u, f!(0.5))))),
        Wrap::ClampToEdge | Wrap::ClampToBorder => _mm512_min_ps(_mm512_max_ps(u, f!(-1.0)), f!(2.0)),
        Wrap::MirrorClampToEdge => _mm512_min_ps(_mm512_max_ps(u, f!(-2.0)), f!(3.0)),
    }
}

#[inline(always)]
unsafe fn wrap<const RP: bool>(mode: Wrap, pow2: bool, i: __m512i, n: __m512i) -> __m512i {
    let zero = _mm512_setzero_si512();
    let nm1 = _mm512_sub_epi32(n, i!(1));
    if RP {
        return _mm512_and_si512(i, nm1);
    }
    match mode {
        Wrap::Repeat if pow2 => _mm512_and_si512(i, nm1),
        Wrap::Repeat => {
            let i = _mm512_mask_add_epi32(i, _mm512_cmplt_epi32_mask(i, zero), i, n);
            _mm512_mask_sub_epi32(i, _mm512_cmpgt_epi32_mask(i, nm1), i, n)
        }
        Wrap::MirroredRepeat => {
            let n2 = _mm512_add_epi32(n, n);
            let r = _mm512_mask_add_epi32(i, _mm512_cmplt_epi32_mask(i, zero), i, n2);
            let r = _mm512_mask_sub_epi32(r, _mm512_cmpge_epi32_mask(r, n2), r, n2);
            let a = _mm512_sub_epi32(r, n);
            let m = _mm512_xor_si512(a, _mm512_srai_epi32::<31>(a));
            _mm512_sub_epi32(nm1, m)
        }
        Wrap::ClampToEdge => _mm512_min_epi32(_mm512_max_epi32(i, zero), nm1),
        Wrap::ClampToBorder => {
            let out = _mm512_cmplt_epi32_mask(i, zero) | _mm512_cmpgt_epi32_mask(i, nm1);
            _mm512_mask_mov_epi32(i, out, i!(-1))
        }
        Wrap::MirrorClampToEdge => _mm512_min_epi32(_mm512_xor_si512(i, _mm512_srai_epi32::<31>(i)), nm1),
    }
}

/// The 32-bit word at byte `at` of the texels, in lanes `m` (0 elsewhere): an
/// unaligned read; within the buffer's last 3 bytes, the buffer's last word
/// (at byte `k.last`) shifted down, so no read leaves the buffer.
#[inline(always)]
unsafe fn word_at(k: &K, at: __m512i, m: __mmask16) -> __m512i {
    let off = _mm512_min_epi32(at, k.last);
    let sh = _mm512_slli_epi32::<3>(_mm512_sub_epi32(at, off));
    _mm512_srlv_epi32(_mm512_mask_i32gather_epi32::<1>(_mm512_setzero_si512(), m, off, k.data), sh)
}

/// The texels at wrapped column `i` of the row starting at texel `row` (row
/// `j`, negative for the border). `BPT`: bytes per texel where they lie: 4 (a
/// texture's 32-bit words, or grey float), 3 (the direct warp's RGB image), 1
/// (grey 8-bit), 2 (grey 16-bit), 8 (RGBA 16-bit) or 16 (RGBA float).
#[inline(always)]
unsafe fn texel<const DEC: u8, const A: bool, const BPT: u8>(
    k: &K,
    row: __m512i,
    i: __m512i,
    j: __m512i,
    active: __mmask16,
) -> [__m512; 4] {
    let idx = _mm512_add_epi32(row, i);
    let zero = _mm512_setzero_si512();
    let b = if k.border_on { _mm512_cmplt_epi32_mask(_mm512_or_si512(i, j), zero) } else { 0 };
    if active & !b == 0 {
        // Every lane is border (or inactive): no fetch (a gather costs as much masked off).
        return k.border;
    }
    if BPT == 8 || BPT == 16 || BPT == 2 || DEC == DEC_F32 {
        let m = active & !b;
        let mut px = match BPT {
            8 => texel16::<DEC, A>(k, idx, m),
            16 => texelf::<A>(k, idx, m),
            2 => {
                // Grey 16-bit: the texel in the low half of the word at byte 2 idx.
                let code = _mm512_and_si512(word_at(k, _mm512_slli_epi32::<1>(idx), m), i!(0xffff));
                [grey16::<DEC>(k, code), _mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps()]
            }
            // Grey float: the texel is the word.
            _ => {
                let v = _mm512_mask_i32gather_ps::<4>(_mm512_setzero_ps(), m, idx, k.data as *const f32);
                [v, _mm512_setzero_ps(), _mm512_setzero_ps(), _mm512_setzero_ps()]
            }
        };
        if k.border_on {
            for c in 0..nch(A) {
                px[c] = _mm512_mask_mov_ps(px[c], b, k.border[c]);
            }
        }
        return px;
    }
    let t = if BPT == 3 {
        // An unaligned word at 3 idx (its spare byte ignored); the last texel of the
        // image from a byte lower, shifted, so no read leaves the buffer.
        let end = _mm512_cmpeq_epi32_mask(idx, k.last);
        let off = _mm512_add_epi32(idx, _mm512_add_epi32(idx, idx));
        let off = _mm512_mask_sub_epi32(off, end, off, i!(1));
        let t = _mm512_mask_i32gather_epi32::<1>(zero, active & !b, off, k.data);
        _mm512_mask_srli_epi32::<8>(t, end, t)
    } else if BPT == 1 {
        // The texel in the low byte of the word at byte idx (its upper bytes ignored).
        word_at(k, idx, active & !b)
    } else {
        _mm512_mask_i32gather_epi32::<4>(zero, active & !b, idx, k.data)
    };
    let mut px = decode::<DEC, A>(k, t);
    if k.border_on {
        for c in 0..nch(A) {
            px[c] = _mm512_mask_mov_ps(px[c], b, k.border[c]);
        }
    }
    px
}

/// 16-bit grey codes (0..65535 in 32-bit lanes) to filterable values.
#[inline(always)]
unsafe fn grey16<const DEC: u8>(k: &K, code: __m512i) -> __m512 {
    if DEC == DEC_SRGB16 {
        _mm512_i32gather_ps::<4>(code, k.lut)
    } else {
        _mm512_cvtepi32_ps(code)
    }
}

/// 16 texels of a 16-bit texture (four channels, 8 bytes each) by two 64-bit
/// gathers; each channel's 16 words picked by one two-source word permute.
#[inline(always)]
unsafe fn texel16<const DEC: u8, const A: bool>(k: &K, idx: __m512i, m: __mmask16) -> [__m512; 4] {
    let zero = _mm512_setzero_si512();
    let base = k.data as *const i64;
    let g0 = _mm512_mask_i32gather_epi64::<8>(zero, m as u8, _mm512_castsi512_si256(idx), base);
    let g1 = _mm512_mask_i32gather_epi64::<8>(zero, (m >> 8) as u8, _mm512_extracti64x4_epi64::<1>(idx), base);
    let mut px = [_mm512_setzero_ps(); 4];
    for c in 0..nch(A) {
        let w = _mm512_permutex2var_epi16(g0, k.pick[c], g1);
        let code = _mm512_cvtepu16_epi32(_mm512_castsi512_si256(w));
        px[c] = if DEC == DEC_SRGB16 && c < 3 {
            _mm512_i32gather_ps::<4>(code, k.lut)
        } else {
            _mm512_cvtepi32_ps(code)
        };
    }
    px
}

/// 16 texels of a float texture (four channels, 16 bytes each): one gather per channel.
#[inline(always)]
unsafe fn texelf<const A: bool>(k: &K, idx: __m512i, m: __mmask16) -> [__m512; 4] {
    let base = k.data as *const f32;
    let i4 = _mm512_slli_epi32::<2>(idx);
    let mut px = [_mm512_setzero_ps(); 4];
    for (c, p) in px.iter_mut().enumerate().take(nch(A)) {
        *p = _mm512_mask_i32gather_ps::<4>(_mm512_setzero_ps(), m, _mm512_add_epi32(i4, i!(c as i32)), base);
    }
    px
}

#[inline(always)]
unsafe fn decode<const DEC: u8, const A: bool>(k: &K, t: __m512i) -> [__m512; 4] {
    let m = i!(0xff);
    let r = _mm512_and_si512(t, m);
    let g = _mm512_and_si512(_mm512_srli_epi32::<8>(t), m);
    let b = _mm512_and_si512(_mm512_srli_epi32::<16>(t), m);
    let a = if A { _mm512_cvtepi32_ps(_mm512_srli_epi32::<24>(t)) } else { _mm512_setzero_ps() };
    if DEC == DEC_SRGB_VBMI {
        // All 64 bytes of the 16 texels at once: three byte planes of the
        // fixed-point value of every code (alpha's are looked up and unused).
        let hi = _mm512_movepi8_mask(t);
        let mut pl = [_mm512_setzero_si512(); 3];
        for (b, e) in pl.iter_mut().enumerate() {
            let lo = _mm512_permutex2var_epi8(k.planes[4 * b], t, k.planes[4 * b + 1]);
            let up = _mm512_permutex2var_epi8(k.planes[4 * b + 2], t, k.planes[4 * b + 3]);
            *e = _mm512_mask_blend_epi8(hi, lo, up);
        }
        let mut px = [_mm512_setzero_ps(); 4];
        for c in 0..3 {
            let w = _mm512_maskz_permutex2var_epi8(0x3333_3333_3333_3333, pl[0], k.pick[2 * c], pl[1]);
            let w = _mm512_mask_permutexvar_epi8(w, 0x4444_4444_4444_4444, k.pick[2 * c + 1], pl[2]);
            px[c] = _mm512_cvtepi32_ps(w);
        }
        px[3] = a;
        px
    } else if DEC == DEC_SRGB_GATHER {
        [_mm512_i32gather_ps::<4>(r, k.lut), _mm512_i32gather_ps::<4>(g, k.lut), _mm512_i32gather_ps::<4>(b, k.lut), a]
    } else {
        [_mm512_cvtepi32_ps(r), _mm512_cvtepi32_ps(g), _mm512_cvtepi32_ps(b), a]
    }
}

#[inline(always)]
unsafe fn lerp4<const A: bool>(t: __m512, a: [__m512; 4], b: [__m512; 4]) -> [__m512; 4] {
    let mut r = a;
    for c in 0..nch(A) {
        r[c] = _mm512_fmadd_ps(t, _mm512_sub_ps(b[c], a[c]), a[c]);
    }
    r
}

/// Grey texels `i0` and `i1` of the row starting at texel `row` (row `j`): one
/// unaligned word in the lanes of `side` (i1 = i0 + 1, both inside) where the
/// row is inside too, the two texels' own fetches in the other active lanes.
#[inline(always)]
unsafe fn grey_pair<const DEC: u8, const A: bool, const BPT: u8>(
    k: &K,
    row: __m512i,
    i0: __m512i,
    j: __m512i,
    i1: __m512i,
    active: __mmask16,
    side: __mmask16,
) -> ([__m512; 4], [__m512; 4]) {
    let m = active & side & _mm512_cmpge_epi32_mask(j, _mm512_setzero_si512());
    let at = _mm512_add_epi32(row, i0);
    let z = _mm512_setzero_ps();
    let (mut a, mut b) = if BPT == 1 {
        // Bytes 0 and 1 of the word: decode's first two channels.
        let px = decode::<DEC, A>(k, word_at(k, at, m));
        ([px[0], z, z, z], [px[1], z, z, z])
    } else {
        let w = word_at(k, _mm512_slli_epi32::<1>(at), m);
        let (lo, hi) = (_mm512_and_si512(w, i!(0xffff)), _mm512_srli_epi32::<16>(w));
        ([grey16::<DEC>(k, lo), z, z, z], [grey16::<DEC>(k, hi), z, z, z])
    };
    let rest = active & !m;
    if rest != 0 {
        let (x, y) = (texel::<DEC, A, BPT>(k, row, i0, j, rest), texel::<DEC, A, BPT>(k, row, i1, j, rest));
        a[0] = _mm512_mask_mov_ps(a[0], rest, x[0]);
        b[0] = _mm512_mask_mov_ps(b[0], rest, y[0]);
    }
    (a, b)
}

#[inline(always)]
unsafe fn recon<const BIL: bool, const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
    k: &K,
    lv: &Lv,
    u: __m512,
    v: __m512,
    active: __mmask16,
) -> [__m512; 4] {
    if BIL {
        let x = _mm512_sub_ps(_mm512_mul_ps(u, lv.wf), f!(0.5));
        let y = _mm512_sub_ps(_mm512_mul_ps(v, lv.hf), f!(0.5));
        let (xf, yf) = (floor(x), floor(y));
        let (s, t) = (_mm512_sub_ps(x, xf), _mm512_sub_ps(y, yf));
        let (i0, j0) = (_mm512_cvttps_epi32(xf), _mm512_cvttps_epi32(yf));
        let one = i!(1);
        let i0w = wrap::<RP>(k.wu, k.pow2, i0, lv.w);
        let i1w = wrap::<RP>(k.wu, k.pow2, _mm512_add_epi32(i0, one), lv.w);
        let j0w = wrap::<RP>(k.wv, k.pow2, j0, lv.h);
        let j1w = wrap::<RP>(k.wv, k.pow2, _mm512_add_epi32(j0, one), lv.h);
        let r0 = _mm512_add_epi32(lv.off, _mm512_mullo_epi32(j0w, lv.w));
        let r1 = _mm512_add_epi32(lv.off, _mm512_mullo_epi32(j1w, lv.w));
        let (c00, c10, c01, c11) = if BPT == 1 || BPT == 2 {
            // Grey bytes / 16-bit words: where i1 is i0 + 1 (not at a wrap seam, a
            // clamped edge or the border) both texels of a row are in one word.
            let side = _mm512_cmpeq_epi32_mask(i1w, _mm512_add_epi32(i0w, one))
                & _mm512_cmpge_epi32_mask(i0w, _mm512_setzero_si512());
            let (c00, c10) = grey_pair::<DEC, A, BPT>(k, r0, i0w, j0w, i1w, active, side);
            let (c01, c11) = grey_pair::<DEC, A, BPT>(k, r1, i0w, j1w, i1w, active, side);
            (c00, c10, c01, c11)
        } else {
            (
                texel::<DEC, A, BPT>(k, r0, i0w, j0w, active),
                texel::<DEC, A, BPT>(k, r0, i1w, j0w, active),
                texel::<DEC, A, BPT>(k, r1, i0w, j1w, active),
                texel::<DEC, A, BPT>(k, r1, i1w, j1w, active),
            )
        };
        let r0 = lerp4::<A>(s, c00, c10);
        let r1 = lerp4::<A>(s, c01, c11);
        lerp4::<A>(t, r0, r1)
    } else {
        let i = _mm512_cvttps_epi32(floor(_mm512_mul_ps(u, lv.wf)));
        let j = _mm512_cvttps_epi32(floor(_mm512_mul_ps(v, lv.hf)));
        let (iw, jw) = (wrap::<RP>(k.wu, k.pow2, i, lv.w), wrap::<RP>(k.wv, k.pow2, j, lv.h));
        let row = _mm512_add_epi32(lv.off, _mm512_mullo_epi32(jw, lv.w));
        texel::<DEC, A, BPT>(k, row, iw, jw, active)
    }
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn batch<const BIL: bool, const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
    k: &K,
    u: __m512,
    v: __m512,
    la: &Lv,
    lb: &Lv,
    db: Option<__m512i>,
    frac: __m512,
    two: __mmask16,
    cnt: &mut Counts,
) -> [__m512; 4] {
    let inf = f!(f32::INFINITY);
    let fin = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(u), inf)
        & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(v), inf);
    let u = _mm512_maskz_mov_ps(fin, reduce(if RP { Wrap::Repeat } else { k.wu }, u));
    let v = _mm512_maskz_mov_ps(fin, reduce(if RP { Wrap::Repeat } else { k.wv }, v));
    let two = two & fin;
    cnt.l1 += fin.count_ones() as u64;
    cnt.l2 += two.count_ones() as u64;
    let mut px = recon::<BIL, DEC, A, RP, BPT>(k, la, u, v, fin);
    if two != 0 {
        let lb2 = match db {
            Some(d) => level(k, d),
            None => *lb,
        };
        let pb = recon::<BIL, DEC, A, RP, BPT>(k, &lb2, u, v, two);
        let bl = lerp4::<A>(frac, px, pb);
        for c in 0..nch(A) {
            px[c] = _mm512_mask_mov_ps(px[c], two, bl[c]);
        }
    }
    for c in 0..nch(A) {
        let x = if k.scale[c] == 1.0 { px[c] } else { _mm512_mul_ps(px[c], f!(k.scale[c])) };
        px[c] = _mm512_maskz_mov_ps(fin, x);
    }
    px
}

// ----------------------------------------------------------------- aniso

#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx2,fma")]
unsafe fn aniso_f<const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> (Stats, Option<CostProfile>) {
    aniso_k::<DEC, A, RP, BPT>(p, uv, lod, out)
}

#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512vbmi,avx2,fma")]
unsafe fn aniso_vbmi<const A: bool, const RP: bool, const BPT: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> (Stats, Option<CostProfile>) {
    aniso_k::<DEC_SRGB_VBMI, A, RP, BPT>(p, uv, lod, out)
}

/// The aniso filter (`crate::footprint`, `Kernel::aniso`), 16 samples per
/// step: N, M and lambda' per lane with the scalar's operations (so every lane
/// takes the same probes, levels and weights), then the probes in lock step,
/// lanes with fewer probes masked off.
#[inline(always)]
unsafe fn aniso_k<const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> (Stats, Option<CostProfile>) {
    let n = uv.len();
    let c = p.channels;
    debug_assert_eq!(out.len(), n * c);
    debug_assert!(p.offsets.len() <= 32 && p.mode == MipMode::Linear);
    let k = make_k::<DEC, BPT>(p);
    let (amax, dens) = p.aniso.expect("aniso plan");
    let mut cnt = Counts { aniso: true, profile: p.profile.then(CostProfile::default), ..Default::default() };
    let LodSrc::Derivs { dx: dxs, dy: dys } = lod else { unreachable!("aniso runs SIMD with derivatives only") };
    let full = n / L * L;
    let mut s = 0;
    while s < full {
        step_aniso::<DEC, A, RP, BPT>(
            &k,
            amax,
            dens,
            uv.as_ptr().add(s),
            dxs.as_ptr().add(s),
            dys.as_ptr().add(s),
            out.as_mut_ptr().add(s * c),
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
        step_aniso::<DEC, A, RP, BPT>(&k, amax, dens, tuv.as_ptr(), tdx.as_ptr(), tdy.as_ptr(), tout.as_mut_ptr(), m, &mut cnt);
        out[full * c..].copy_from_slice(&tout[..m * c]);
    }
    let st = cnt.stats(n, true);
    (st, cnt.profile.take())
}

#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn step_aniso<const DEC: u8, const A: bool, const RP: bool, const BPT: u8>(
    k: &K,
    amax: u32,
    dens: f32,
    uvp: *const [f32; 2],
    dxp: *const [f32; 2],
    dyp: *const [f32; 2],
    dst: *mut f32,
    valid: usize,
    cnt: &mut Counts,
) {
    let (u0, v0) = load2(uvp);
    let (dxu, dxv) = load2(dxp);
    let (dyu, dyv) = load2(dyp);
    let inf = f!(f32::INFINITY);
    let fin = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(u0), inf)
        & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(v0), inf);
    // lambda_base, as `lod::lambda_base` (no fused multiply-add).
    let ax = _mm512_mul_ps(dxu, k.w0f);
    let ay = _mm512_mul_ps(dxv, k.h0f);
    let bx = _mm512_mul_ps(dyu, k.w0f);
    let by = _mm512_mul_ps(dyv, k.h0f);
    let px2 = _mm512_add_ps(_mm512_mul_ps(ax, ax), _mm512_mul_ps(ay, ay));
    let py2 = _mm512_add_ps(_mm512_mul_ps(bx, bx), _mm512_mul_ps(by, by));
    let nan = _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(px2, py2);
    let m2 = _mm512_mask_mov_ps(_mm512_max_ps(px2, py2), nan, f!(f32::NAN));
    let lam = _mm512_mul_ps(f!(0.5), fast_log2(m2));
    // The major derivative: dx where Px^2 >= Py^2.
    let xm = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(px2, py2);
    let pmax2 = _mm512_mask_mov_ps(py2, xm, px2);
    let pmin2 = _mm512_mask_mov_ps(px2, xm, py2);
    let maju = _mm512_mask_mov_ps(dyu, xm, dxu);
    let majv = _mm512_mask_mov_ps(dyv, xm, dxv);
    // N = min(ceil(Pmax / Pmin), max_aniso); 1 where lambda is not finite.
    let af = f!(amax as f32);
    let one = f!(1.0);
    let r = _mm512_sqrt_ps(_mm512_div_ps(pmax2, pmin2));
    let ceil = _mm512_roundscale_ps::<{ _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC }>(r);
    let nr = _mm512_min_ps(_mm512_max_ps(ceil, one), af);
    let nr = _mm512_mask_mov_ps(nr, _mm512_cmp_ps_mask::<_CMP_GE_OQ>(r, af), af);
    let pos = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(pmin2, _mm512_setzero_ps());
    let nf = _mm512_mask_mov_ps(af, pos, nr);
    let lamfin = _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(lam), inf);
    let nf = _mm512_mask_mov_ps(one, lamfin, nf);
    let n1 = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(nf, one);
    let base = _mm512_mask_sub_ps(lam, !n1, lam, fast_log2(nf));
    // probe_density > 1 (and max_aniso > 1): the dense scheme on the true
    // footprint, `footprint::dense_plan` operation by operation.
    let (mf, base, maju, majv, dense) = if dens > 1.0 && amax > 1 {
        let p = _mm512_add_ps(_mm512_mul_ps(ax, ax), _mm512_mul_ps(bx, bx));
        let q = _mm512_add_ps(_mm512_mul_ps(ax, ay), _mm512_mul_ps(bx, by));
        let r = _mm512_add_ps(_mm512_mul_ps(ay, ay), _mm512_mul_ps(by, by));
        let half = _mm512_mul_ps(f!(0.5), _mm512_sub_ps(p, r));
        let disc = _mm512_sqrt_ps(_mm512_add_ps(_mm512_mul_ps(half, half), _mm512_mul_ps(q, q)));
        let l1 = _mm512_add_ps(_mm512_mul_ps(f!(0.5), _mm512_add_ps(p, r)), disc);
        let ok = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(l1, _mm512_setzero_ps()) & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(l1, inf);
        let dense = ok & lamfin;
        let smax = _mm512_sqrt_ps(l1);
        let det = _mm512_sub_ps(_mm512_mul_ps(ax, by), _mm512_mul_ps(ay, bx));
        let smin = _mm512_min_ps(_mm512_div_ps(_mm512_abs_ps(det), smax), smax);
        let wide = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(_mm512_mul_ps(smin, af), smax);
        let ratio = _mm512_mask_div_ps(af, wide, smax, smin);
        let dm = _mm512_roundscale_ps::<{ _MM_FROUND_TO_POS_INF | _MM_FROUND_NO_EXC }>(_mm512_mul_ps(f!(dens), ratio));
        let dm = _mm512_min_ps(_mm512_max_ps(dm, one), f!(MAX_PROBES as f32));
        let db = _mm512_sub_ps(_mm512_mul_ps(f!(0.5), fast_log2(l1)), fast_log2(ratio));
        let db = _mm512_add_ps(db, f!(crate::footprint::DENSE_LEVEL_BIAS));
        let pr = _mm512_cmp_ps_mask::<_CMP_GE_OQ>(p, r);
        let v0 = _mm512_mask_mov_ps(q, pr, _mm512_sub_ps(l1, r));
        let v1 = _mm512_mask_mov_ps(_mm512_sub_ps(l1, p), pr, q);
        let mv = _mm512_max_ps(_mm512_abs_ps(v0), _mm512_abs_ps(v1));
        let good = _mm512_cmp_ps_mask::<_CMP_GT_OQ>(mv, _mm512_setzero_ps()) & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(mv, inf);
        let s0 = _mm512_div_ps(v0, mv);
        let s1 = _mm512_div_ps(v1, mv);
        let nn = _mm512_sqrt_ps(_mm512_add_ps(_mm512_mul_ps(s0, s0), _mm512_mul_ps(s1, s1)));
        let e0 = _mm512_mask_div_ps(one, good, s0, nn);
        let e1 = _mm512_mask_div_ps(_mm512_setzero_ps(), good, s1, nn);
        let du = _mm512_div_ps(_mm512_mul_ps(e0, smax), k.w0f);
        let dv = _mm512_div_ps(_mm512_mul_ps(e1, smax), k.h0f);
        (
            _mm512_mask_mov_ps(nf, dense, dm),
            _mm512_mask_mov_ps(base, dense, db),
            _mm512_mask_mov_ps(maju, dense, du),
            _mm512_mask_mov_ps(majv, dense, dv),
            dense,
        )
    } else {
        (nf, base, maju, majv, 0)
    };
    let l = _mm512_add_ps(base, k.bias);
    let lp = _mm512_mask_mov_ps(
        _mm512_min_ps(_mm512_max_ps(l, k.min_lod), k.max_lod),
        _mm512_cmp_ps_mask::<_CMP_UNORD_Q>(l, l),
        l,
    );
    let (d, frac, two) = choose(k, lp);
    let la = level(k, d);
    let lb = level(k, _mm512_min_epi32(_mm512_add_epi32(d, i!(1)), i!(k.q)));
    let two = two & fin;
    let inv = _mm512_div_ps(one, _mm512_mask_add_ps(_mm512_add_ps(mf, one), dense, mf, _mm512_setzero_ps()));
    let w = _mm512_div_ps(one, mf);
    let single = _mm512_cmp_ps_mask::<_CMP_EQ_OQ>(mf, one);
    let mi = _mm512_cvttps_epi32(mf);
    let mmax = _mm512_mask_reduce_max_epi32(fin, mi);
    let mut acc = [_mm512_setzero_ps(); 4];
    let wu = if RP { Wrap::Repeat } else { k.wu };
    let wv = if RP { Wrap::Repeat } else { k.wv };
    for i in 1..=mmax {
        let active = fin & _mm512_cmpge_epi32_mask(mi, i!(i));
        let fi = f!(i as f32);
        let t = _mm512_mask_sub_ps(fi, dense, fi, f!(0.5));
        let t = _mm512_sub_ps(_mm512_mul_ps(t, inv), f!(0.5));
        let uu = _mm512_mask_add_ps(u0, !single, u0, _mm512_mul_ps(t, maju));
        let vv = _mm512_mask_add_ps(v0, !single, v0, _mm512_mul_ps(t, majv));
        let uu = _mm512_maskz_mov_ps(active, reduce(wu, uu));
        let vv = _mm512_maskz_mov_ps(active, reduce(wv, vv));
        let mut px = recon::<true, DEC, A, RP, BPT>(k, &la, uu, vv, active);
        let t2 = active & two;
        if t2 != 0 {
            let pb = recon::<true, DEC, A, RP, BPT>(k, &lb, uu, vv, t2);
            let bl = lerp4::<A>(frac, px, pb);
            for c in 0..nch(A) {
                px[c] = _mm512_mask_mov_ps(px[c], t2, bl[c]);
            }
        }
        cnt.l1 += active.count_ones() as u64;
        cnt.l2 += t2.count_ones() as u64;
        for c in 0..nch(A) {
            acc[c] = _mm512_mask_mov_ps(acc[c], active, _mm512_fmadd_ps(w, px[c], acc[c]));
        }
    }
    let mut ms = [0i32; L];
    _mm512_storeu_si512(ms.as_mut_ptr() as *mut _, _mm512_maskz_mov_epi32(fin, mi));
    for (lane, &m) in ms.iter().enumerate() {
        let m = m as u64;
        cnt.probes += m;
        if m > 1 {
            cnt.weights += m;
        }
        if lane < valid {
            if let Some(p) = cnt.profile.as_mut() {
                let tw = ((two >> lane) & 1) as u64;
                let levels = m * (1 + tw);
                p.record_n([4 * levels, 3 * levels + m * tw, if m > 1 { m } else { 0 }, m], 1);
            }
        }
    }
    for c in 0..nch(A) {
        let x = if k.scale[c] == 1.0 { acc[c] } else { _mm512_mul_ps(acc[c], f!(k.scale[c])) };
        acc[c] = _mm512_maskz_mov_ps(fin, x);
    }
    store::<DEC, A, BPT>(acc, dst)
}

// ------------------------------------------------- direct bilinear warp

/// An 8-bit image sampled where it lies (the caller's buffer: no copy, no
/// pyramid) for a bilinear projective warp encoded to 8 bits in the same pass.
pub(crate) struct Direct<'a> {
    /// Row-major, `channels` (1, 3 or 4) bytes per texel; at least 4 bytes for grey.
    pub data: &'a [u8],
    pub width: u32,
    pub height: u32,
    pub channels: usize,
    pub srgb: bool,
    pub wrap_u: Wrap,
    pub wrap_v: Wrap,
    /// Linear values, as `Sampler::border` and `WarpParams::cval`.
    pub border: [f32; 4],
    pub cval: [f32; 4],
}

/// `f::<DEC, A, C, BPT>(args)` for the image `d`: its decode (sRGB or
/// linear) and its layout (grey, RGB, RGBA where they lie).
macro_rules! by_format {
    ($d:expr, $f:ident($($a:expr),*)) => {
        match ($d.srgb, $d.channels) {
            (true, 1) => $f::<DEC_SRGB_VBMI, false, 1, 1>($($a),*),
            (true, 3) => $f::<DEC_SRGB_VBMI, false, 3, 3>($($a),*),
            (true, _) => $f::<DEC_SRGB_VBMI, true, 4, 4>($($a),*),
            (false, 1) => $f::<DEC_LINEAR, false, 1, 1>($($a),*),
            (false, 3) => $f::<DEC_LINEAR, false, 3, 3>($($a),*),
            (false, _) => $f::<DEC_LINEAR, true, 4, 4>($($a),*),
        }
    };
}

/// Whether [`warp_bilinear_direct`] runs on this CPU (it decodes sRGB by VBMI byte permutes).
pub(crate) fn direct_supported() -> bool {
    supported() && vbmi() && is_x86_feature_detected!("avx512vbmi")
}

/// Output pixels `base .. base + out.len() / channels` of a `cols`-wide frame
/// under the normalised map `n` (see `crate::warp`): the same source points,
/// texels, weights, blends and encoding as the texture path (`chunk` on a
/// level-0-only RGBA copy, then the warp's 8-bit encoder), without the copy or
/// the intermediate arrays. RGB texels are gathered as unaligned 32-bit words
/// at 3 bytes per texel (the spare byte is ignored); the last texel of the
/// image is read one byte lower and shifted, so no read leaves the buffer.
/// Returns how many pixels had a source point.
///
/// # Safety
/// [`direct_supported`] must be true; `d.data` must hold width * height * channels bytes.
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512vbmi,avx2,fma")]
pub(crate) unsafe fn warp_bilinear_direct(
    d: &Direct<'_>,
    n: &[[f64; 3]; 3],
    side: f64,
    cols: usize,
    base: usize,
    out: &mut [u8],
) -> u64 {
    by_format!(d, direct_k(d, n, side, cols, base, out))
}

/// Output pixels `base .. base + out.len() / channels` of a remap whose
/// normalised coordinates are `uv` (one pair per output pixel of the chunk):
/// as [`warp_bilinear_direct`], with the source points given. Pixels whose uv
/// is not finite get `cval`. Returns how many had a source point.
///
/// # Safety
/// [`direct_supported`] must be true; `d.data` must hold width * height * channels
/// bytes; `uv.len() * channels == out.len()`.
#[target_feature(enable = "avx512f,avx512bw,avx512dq,avx512vl,avx512vbmi,avx2,fma")]
pub(crate) unsafe fn remap_bilinear_direct(d: &Direct<'_>, uv: &[[f32; 2]], out: &mut [u8]) -> u64 {
    by_format!(d, direct_uv(d, uv, out))
}

/// What every 16 pixels of the direct warp share: the level-0 kernel state and the encoder's.
struct DirectK {
    k: K,
    lv: Lv,
    enc: &'static crate::codec::Srgb8Encoder,
    /// Which channels are encoded as unorm (all of a linear image, alpha of any).
    unorm: [__mmask16; 4],
    /// Byte e of 16 interleaved pixels comes from channel e % c, pixel e / c.
    pick: __m512i,
    cval: [f32; 4],
}

/// `C` output channels (1, 3 or 4), filtered as `nch(A)` (a grey image's two
/// extra lanes are filtered and dropped), read `BPT` bytes per texel.
#[inline(always)]
unsafe fn direct_setup<const DEC: u8, const A: bool, const C: usize, const BPT: u8>(d: &Direct<'_>) -> DirectK {
    debug_assert_eq!(d.channels, C);
    debug_assert_eq!(d.data.len(), d.width as usize * d.height as usize * C);
    debug_assert!(BPT != 1 || d.data.len() >= 4);
    let c = C;
    let plan = Plan {
        texels: d.data,
        offsets: vec![0],
        w0: d.width as i32,
        h0: d.height as i32,
        q: 0,
        wrap_u: d.wrap_u,
        wrap_v: d.wrap_v,
        border: d.border,
        lod: crate::lod::LodParams::default(),
        mode: MipMode::None,
        bilinear: true,
        srgb: d.srgb,
        channels: nch(A),
        scalar: super::Scalar::U8,
        aniso: None,
        profile: false,
    };
    let k = make_k::<DEC, BPT>(&plan);
    let lv = level(&k, _mm512_setzero_si512());
    let mut pick = [0u8; 64];
    for (e, p) in pick.iter_mut().enumerate() {
        *p = ((e % c) * 16 + e / c) as u8;
    }
    DirectK {
        k,
        lv,
        enc: crate::codec::srgb8_encoder(),
        unorm: [0, 1, 2, 3].map(|ch| if !d.srgb || ch == 3 { 0xffff } else { 0 }),
        pick: _mm512_loadu_si512(pick.as_ptr() as *const _),
        cval: d.cval,
    }
}

/// `m` (1..=16) pixels at normalised (u, v), those in `keep` with a source
/// point: bilinear at level 0, encoded to 8 bits at `dst` (m * channels bytes).
#[inline(always)]
unsafe fn direct16<const DEC: u8, const A: bool, const C: usize, const BPT: u8>(
    dk: &DirectK,
    u: __m512,
    v: __m512,
    keep: __mmask16,
    m: usize,
    dst: *mut u8,
) {
    use super::warp512::encode16;
    let c = C;
    let k = &dk.k;
    // As `batch` at level 0: lanes without a source point read nothing.
    let u = _mm512_maskz_mov_ps(keep, reduce(k.wu, u));
    let v = _mm512_maskz_mov_ps(keep, reduce(k.wv, v));
    // Read where the texels lie, BPT bytes each.
    let mut px = recon::<true, DEC, A, false, BPT>(k, &dk.lv, u, v, keep);
    let mut e = _mm512_setzero_si512();
    for ch in 0..c {
        let x = if k.scale[ch] == 1.0 { px[ch] } else { _mm512_mul_ps(px[ch], f!(k.scale[ch])) };
        px[ch] = _mm512_mask_mov_ps(f!(dk.cval[ch]), keep, x);
        let b = encode16(px[ch], dk.unorm[ch], dk.enc);
        e = match ch {
            0 => _mm512_castsi128_si512(b),
            1 => _mm512_inserti32x4::<1>(e, b),
            2 => _mm512_inserti32x4::<2>(e, b),
            _ => _mm512_inserti32x4::<3>(e, b),
        };
    }
    let bytes = _mm512_permutexvar_epi8(dk.pick, e);
    let mask: u64 = if m * c == 64 { !0 } else { (1u64 << (m * c)) - 1 };
    _mm512_mask_storeu_epi8(dst as *mut i8, mask, bytes);
}

#[inline(always)]
unsafe fn direct_k<const DEC: u8, const A: bool, const C: usize, const BPT: u8>(
    d: &Direct<'_>,
    n: &[[f64; 3]; 3],
    side: f64,
    cols: usize,
    base: usize,
    out: &mut [u8],
) -> u64 {
    use super::warp512::{row_abc, uv16};
    let c = C;
    let dk = direct_setup::<DEC, A, C, BPT>(d);
    let npx = out.len() / c;
    let mut fin = 0u64;
    let mut i = 0;
    while i < npx {
        let (row, col) = ((base + i) / cols, (base + i) % cols);
        let run = (cols - col).min(npx - i);
        let abc = row_abc(n, row as f64);
        let mut j = 0;
        while j < run {
            let m = (run - j).min(L);
            let (u, v, keep) = uv16(n, side, abc, (col + j) as f64);
            let keep = keep & if m == L { 0xffff } else { (1u16 << m) - 1 };
            direct16::<DEC, A, C, BPT>(&dk, u, v, keep, m, out.as_mut_ptr().add((i + j) * c));
            fin += keep.count_ones() as u64;
            j += m;
        }
        i += run;
    }
    fin
}

#[inline(always)]
unsafe fn direct_uv<const DEC: u8, const A: bool, const C: usize, const BPT: u8>(
    d: &Direct<'_>,
    uv: &[[f32; 2]],
    out: &mut [u8],
) -> u64 {
    let c = C;
    debug_assert_eq!(uv.len() * c, out.len());
    let dk = direct_setup::<DEC, A, C, BPT>(d);
    let inf = f!(f32::INFINITY);
    let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    let odd = _mm512_add_epi32(even, i!(1));
    let n = uv.len();
    let mut fin = 0u64;
    let mut i = 0;
    while i < n {
        let m = (n - i).min(L);
        let lanes: __mmask16 = if m == L { 0xffff } else { (1u16 << m) - 1 };
        // 2 m floats; the tail's loads are masked, so nothing past `uv` is read.
        let f = uv.as_ptr().add(i) as *const f32;
        let lo = (2 * m).min(16);
        let a = _mm512_maskz_loadu_ps(((1u32 << lo) - 1) as u16, f);
        let b = _mm512_maskz_loadu_ps(((1u32 << (2 * m - lo)) - 1) as u16, f.add(16));
        let u = _mm512_permutex2var_ps(a, even, b);
        let v = _mm512_permutex2var_ps(a, odd, b);
        // As `batch`: a sample is read only where both coordinates are finite.
        let keep = lanes
            & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(u), inf)
            & _mm512_cmp_ps_mask::<_CMP_LT_OQ>(_mm512_abs_ps(v), inf);
        direct16::<DEC, A, C, BPT>(&dk, u, v, keep, m, out.as_mut_ptr().add(i * c));
        fin += keep.count_ones() as u64;
        i += m;
    }
    fin
}
