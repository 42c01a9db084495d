//! The in-place uint8 bilinear warp: an 8-bit image sampled where it lies
//! (the caller's buffer: no copy, no pyramid) by the AVX-512 lanes of the
//! sampling kernels, encoded to 8 bits in the same pass.

// Channel loops index several per-channel arrays in step.
#![allow(clippy::needless_range_loop)]

use crate::codec as srgb;
use crate::filter::MipMode;
use crate::lod::LodParams;
use crate::simd::kernel::{self, nch, Lv, Sp, GREY8, K, LINEAR, RGB8, RGBA8, SRGB_VBMI};
use crate::simd::lanes::avx512::{self, Avx512};
use crate::simd::{vbmi, Plan, Scalar};
use crate::wrap::Wrap;
use std::arch::x86_64::*;

const L: usize = 16;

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

/// `f::<F, D, A, C>(args)` for the image `d`: its layout (grey, RGB, RGBA
/// where they lie) and its decode (sRGB or linear).
macro_rules! by_format {
    ($d:expr, $f:ident($($a:expr),*)) => {
        match ($d.srgb, $d.channels) {
            (true, 1) => $f::<GREY8, SRGB_VBMI, false, 1>($($a),*),
            (true, 3) => $f::<RGB8, SRGB_VBMI, false, 3>($($a),*),
            (true, _) => $f::<RGBA8, SRGB_VBMI, true, 4>($($a),*),
            (false, 1) => $f::<GREY8, LINEAR, false, 1>($($a),*),
            (false, 3) => $f::<RGB8, LINEAR, false, 3>($($a),*),
            (false, _) => $f::<RGBA8, LINEAR, true, 4>($($a),*),
        }
    };
}

/// Whether [`warp_bilinear_direct`] runs on this CPU (it decodes sRGB by VBMI byte permutes).
pub(crate) fn direct_supported() -> bool {
    avx512::supported() && vbmi() && is_x86_feature_detected!("avx512vbmi")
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
    k: K<Avx512>,
    lv: Lv<Avx512>,
    enc: &'static srgb::Srgb8Encoder,
    /// Which channels are encoded as unorm (all of a linear image, alpha of any).
    unorm: [__mmask16; 4],
    /// Byte e of 16 interleaved pixels comes from channel e % c, pixel e / c.
    pick: __m512i,
    cval: [f32; 4],
}

/// `C` output channels (1, 3 or 4) of texel format `F`, filtered as `nch(A)`.
#[inline(always)]
unsafe fn direct_setup<const F: u8, const D: u8, const A: bool, const C: usize>(d: &Direct<'_>) -> DirectK {
    debug_assert_eq!(d.channels, C);
    debug_assert_eq!(d.data.len(), d.width as usize * d.height as usize * C);
    debug_assert!(F != GREY8 || d.data.len() >= 4);
    let c = C;
    let plan = Plan {
        texels: d.data,
        offsets: vec![0],
        strides: None,
        texel_count: (d.width as usize * d.height as usize) as i32,
        w0: d.width as i32,
        h0: d.height as i32,
        q: 0,
        wrap_u: d.wrap_u,
        wrap_v: d.wrap_v,
        border: d.border,
        lod: LodParams::default(),
        mode: MipMode::None,
        bilinear: true,
        srgb: d.srgb,
        channels: nch(A),
        scalar: Scalar::U8,
        aniso: None,
        profile: false,
    };
    let k = kernel::make_k::<Avx512, Sp<F, D, A, true, false, false>>(&plan);
    let lv = kernel::level::<Avx512, Sp<F, D, A, true, false, false>>(&k, _mm512_setzero_si512());
    let mut pick = [0u8; 64];
    for (e, p) in pick.iter_mut().enumerate() {
        *p = ((e % c) * 16 + e / c) as u8;
    }
    DirectK {
        k,
        lv,
        enc: srgb::srgb8_encoder(),
        unorm: [0, 1, 2, 3].map(|ch| if !d.srgb || ch == 3 { 0xffff } else { 0 }),
        pick: _mm512_loadu_si512(pick.as_ptr() as *const _),
        cval: d.cval,
    }
}

/// `m` (1..=16) pixels at normalised (u, v), those in `keep` with a source
/// point: bilinear at level 0, encoded to 8 bits at `dst` (m * channels bytes).
#[inline(always)]
unsafe fn direct16<const F: u8, const D: u8, const A: bool, const C: usize>(
    dk: &DirectK,
    u: __m512,
    v: __m512,
    keep: __mmask16,
    m: usize,
    dst: *mut u8,
) {
    use super::simd512::encode16;
    let c = C;
    let k = &dk.k;
    // As `batch` at level 0: lanes without a source point read nothing.
    let u = _mm512_maskz_mov_ps(keep, kernel::reduce::<Avx512>(k.wu, u));
    let v = _mm512_maskz_mov_ps(keep, kernel::reduce::<Avx512>(k.wv, v));
    // Read where the texels lie.
    let mut px = kernel::recon::<Avx512, Sp<F, D, A, true, false, false>>(k, &dk.lv, u, v, keep);
    let mut e = _mm512_setzero_si512();
    for ch in 0..c {
        let x = if k.scale[ch] == 1.0 { px[ch] } else { _mm512_mul_ps(px[ch], _mm512_set1_ps(k.scale[ch])) };
        px[ch] = _mm512_mask_mov_ps(_mm512_set1_ps(dk.cval[ch]), keep, x);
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
unsafe fn direct_k<const F: u8, const D: u8, const A: bool, const C: usize>(
    d: &Direct<'_>,
    n: &[[f64; 3]; 3],
    side: f64,
    cols: usize,
    base: usize,
    out: &mut [u8],
) -> u64 {
    use super::simd512::{row_abc, uv16};
    let c = C;
    let dk = direct_setup::<F, D, A, C>(d);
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
            direct16::<F, D, A, C>(&dk, u, v, keep, m, out.as_mut_ptr().add((i + j) * c));
            fin += keep.count_ones() as u64;
            j += m;
        }
        i += run;
    }
    fin
}

#[inline(always)]
unsafe fn direct_uv<const F: u8, const D: u8, const A: bool, const C: usize>(
    d: &Direct<'_>,
    uv: &[[f32; 2]],
    out: &mut [u8],
) -> u64 {
    let c = C;
    debug_assert_eq!(uv.len() * c, out.len());
    let dk = direct_setup::<F, D, A, C>(d);
    let inf = _mm512_set1_ps(f32::INFINITY);
    let even = _mm512_setr_epi32(0, 2, 4, 6, 8, 10, 12, 14, 16, 18, 20, 22, 24, 26, 28, 30);
    let odd = _mm512_add_epi32(even, _mm512_set1_epi32(1));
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
        direct16::<F, D, A, C>(&dk, u, v, keep, m, out.as_mut_ptr().add(i * c));
        fin += keep.count_ones() as u64;
        i += m;
    }
    fin
}
