//! SIMD sampling kernels: 8 (AVX2) or 16 (AVX-512) samples per step in
//! structure-of-arrays registers, each kernel written once over the lane
//! types of `lanes` (the tiny-skia pattern) and compiled once per backend.
//!
//! The kernels follow the scalar reference in `crate::reference` operation by
//! operation wherever a decision depends on it: wrap reduction, lambda (the
//! same `lod::fast_log2`, no fused multiply-add), level choice, texel indices
//! and wrap rules are bit-identical, so every sample reads the same texels
//! with the same weights. Colours agree to a few ulp, not bit for bit: the
//! blends use fused multiply-add; integer texels are filtered as codes and
//! scaled once at the end; the AVX-512 kernel with VBMI looks the 8-bit sRGB
//! table up as 23-bit fixed point (each entry within 6e-8 of the float table)
//! by byte permutes instead of gathers. The cost counters are counted from
//! the lane masks exactly as the scalar path counts them: a lane that blends
//! two levels has its gathers for the second level enabled by mask, a lane
//! that does not reads nothing there, and a step where no lane needs a second
//! level skips it.
//!
//! Which (filter x texel format x backend) have a kernel (`Texture::
//! resolve_backend` sends these, and only these, to SIMD; grey + alpha, the
//! cubics, the other footprint filters and a CPU without AVX2 and FMA run the
//! scalar reference; the caller chooses the `crate::Backend`):
//!
//! | filter                               | texel format (`kernel`)                   | AVX2 | AVX-512 |
//! |--------------------------------------|-------------------------------------------|------|---------|
//! | GL filters (nearest / bilinear, every mip mode) | RGB8, RGBA8 (linear, sRGB), grey 8 | yes  | yes (sRGB: VBMI permutes where the CPU has them) |
//! | GL filters                           | RGB16, RGBA16, grey 16 (linear, sRGB)     | yes  | yes     |
//! | GL filters                           | RGB, RGBA, grey float                     | yes  | yes     |
//! | aniso (trilinear probes; derivatives) | every format above                       | yes  | yes     |
//! | in-place uint8 bilinear warp (`warp::inplace`) | grey, RGB, RGBA 8-bit where they lie   | no   | VBMI only |

#![cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]

// The crate items the kernels use, imported here once.
pub(crate) use crate::codec as srgb;
pub(crate) use crate::filter::MipMode;
pub(crate) use crate::lod::{LevelChoice, LodParams};
pub(crate) use crate::reference::CHUNK;
pub(crate) use crate::types::{Backend, CostProfile, Stats, MAX_PROBES};
pub(crate) use crate::wrap::Wrap;
pub(crate) use crate::{footprint::DENSE_LEVEL_BIAS, lod::LOG2_C};
use rayon::prelude::*;

#[cfg(target_arch = "x86_64")]
mod aniso;
#[cfg(target_arch = "x86_64")]
pub(crate) mod kernel;
#[cfg(target_arch = "x86_64")]
pub(crate) mod lanes;

/// Tests only: make the AVX-512 kernel decode sRGB by table gathers even
/// where the CPU has VBMI, so that both of its sRGB paths are checked.
pub(crate) static NO_VBMI: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Everything a kernel needs to know about one sample call.
pub(crate) struct Plan<'a> {
    /// The whole pyramid, one little-endian RGBA word per texel (one byte for
    /// grey); four little-endian 16-bit or 32-bit float channels per `scalar`.
    pub texels: &'a [u8],
    /// Storage index of texel (0, 0) of each level.
    pub offsets: Vec<i32>,
    /// A window texture's texels per stored row of each level (None: each
    /// level is whole, its width).
    pub strides: Option<Vec<i32>>,
    /// Texels in storage.
    pub texel_count: i32,
    pub w0: i32,
    pub h0: i32,
    /// Index of the last level.
    pub q: i32,
    pub wrap_u: Wrap,
    pub wrap_v: Wrap,
    pub border: [f32; 4],
    pub lod: LodParams,
    /// The mip mode of the level choice (the explicit-level override applied).
    pub mode: MipMode,
    /// Bilinear (else nearest) reconstruction inside a level.
    pub bilinear: bool,
    /// Channels 0..3 are sRGB-encoded (alpha never is).
    pub srgb: bool,
    /// Output channels per sample: 1 (grey), 3 or 4.
    pub channels: usize,
    /// The channels' scalar type.
    pub scalar: Scalar,
    /// The aniso filter (trilinear probes): max_aniso and probe_density.
    pub aniso: Option<(u32, f32)>,
    /// Record every sample's counters (aniso: per lane; the GL filters derive
    /// theirs from the totals).
    pub profile: bool,
}

/// A texel channel's type in [`Plan::texels`].
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
pub(crate) enum Scalar {
    U8,
    U16,
    F32,
}

/// Where the level choice comes from.
#[derive(Clone, Copy)]
pub(crate) enum LodSrc<'a> {
    /// The same choice for every sample (no derivatives, an explicit level, or a
    /// filter without mipmapping).
    Const(LevelChoice),
    /// Per-sample derivatives, in normalised units per pixel.
    Derivs { dx: &'a [[f32; 2]], dy: &'a [[f32; 2]] },
}

/// The best kernel this CPU runs, detected once.
pub(crate) fn best() -> Backend {
    static BEST: std::sync::OnceLock<Backend> = std::sync::OnceLock::new();
    *BEST.get_or_init(|| {
        #[cfg(target_arch = "x86_64")]
        {
            if lanes::avx512::supported() {
                return Backend::Avx512;
            }
            if lanes::avx2::supported() {
                return Backend::Avx2;
            }
        }
        Backend::Scalar
    })
}

/// The kernel that runs for a request, on this CPU (texture support is checked
/// by the caller): the one asked for, or the best below it that the CPU has.
pub(crate) fn cpu_backend(req: Backend) -> Backend {
    let b = best();
    match req {
        Backend::Auto | Backend::Avx512 => b,
        Backend::Avx2 if b != Backend::Scalar => Backend::Avx2,
        Backend::Avx2 | Backend::Scalar => Backend::Scalar,
    }
}

/// Run a plan on the rayon pool with the given kernel (Avx2 or Avx512, as
/// returned by `cpu_backend`).
pub(crate) fn run(
    be: Backend,
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> (Stats, Option<CostProfile>) {
    let c = p.channels;
    out.par_chunks_mut(CHUNK * c)
        .enumerate()
        .map(|(ci, o)| {
            let b = ci * CHUNK;
            let n = o.len() / c;
            let l = match lod {
                LodSrc::Const(x) => LodSrc::Const(x),
                LodSrc::Derivs { dx, dy } => LodSrc::Derivs { dx: &dx[b..b + n], dy: &dy[b..b + n] },
            };
            chunk(be, p, &uv[b..b + n], l, o)
        })
        .reduce(
            || (Stats::default(), None),
            |mut a, b| {
                a.0 += b.0;
                a.1 = match (a.1, b.1) {
                    (Some(mut x), Some(y)) => {
                        x.merge(&y);
                        Some(x)
                    }
                    (x, y) => x.or(y),
                };
                a
            },
        )
}

/// The AVX-512 kernel decodes 8-bit sRGB by VBMI byte permutes.
#[cfg(target_arch = "x86_64")]
pub(crate) fn vbmi() -> bool {
    is_x86_feature_detected!("avx512vbmi") && !NO_VBMI.load(std::sync::atomic::Ordering::Relaxed)
}

#[allow(unused_variables)]
fn chunk(be: Backend, p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> (Stats, Option<CostProfile>) {
    #[cfg(target_arch = "x86_64")]
    {
        // SAFETY: `cpu_backend` only returns a kernel whose CPU features were detected.
        match be {
            Backend::Avx512 => return unsafe { kernel::run::<lanes::avx512::Avx512>(p, uv, lod, out, vbmi()) },
            Backend::Avx2 => return unsafe { kernel::run::<lanes::avx2::Avx2>(p, uv, lod, out, false) },
            _ => {}
        }
    }
    unreachable!("SIMD kernel {be:?} requested on a CPU without it")
}

/// Counters gathered from lane masks: `l1` lanes (probes) read one level,
/// `l2` of them also a second; aniso also counts its probes and weights.
#[derive(Default)]
pub(crate) struct Counts {
    pub l1: u64,
    pub l2: u64,
    pub probes: u64,
    pub weights: u64,
    pub aniso: bool,
    pub profile: Option<CostProfile>,
}

impl Counts {
    pub fn stats(&self, samples: usize, bilinear: bool) -> Stats {
        let (reads, lerps) = if bilinear { (4, 3) } else { (1, 0) };
        let levels = self.l1 + self.l2;
        Stats {
            samples: samples as u64,
            texel_reads: levels * reads,
            lerps: levels * lerps + self.l2,
            weights: self.weights,
            probes: if self.aniso { self.probes } else { self.l1 },
        }
    }
}

#[cfg(test)]
mod tests {
    use crate::{Backend, Filter, Lod, Sampler, Texture, TextureOptions, Wrap};
    use std::sync::atomic::Ordering;

    /// The AVX-512 kernel's two sRGB decoders (VBMI byte permutes, table
    /// gathers) against the scalar reference. The only test that sets NO_VBMI.
    #[test]
    fn avx512_srgb_decoders_agree() {
        let (w, h) = (61u32, 40u32);
        let mut s = 12345u32;
        let mut next = || {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            s
        };
        let data: Vec<u8> = (0..w * h * 4).map(|_| next() as u8).collect();
        let n = 5000;
        let uv: Vec<[f32; 2]> =
            (0..n).map(|_| [(next() % 4000) as f32 / 1000.0 - 1.5, (next() % 4000) as f32 / 1000.0 - 1.5]).collect();
        let d: Vec<[f32; 2]> = (0..n).map(|_| [(next() % 1000) as f32 / 4000.0, 0.0]).collect();
        let z = vec![[0.0f32; 2]; n];
        for channels in [3u32, 4] {
            let src: Vec<u8> = data.chunks(4).flat_map(|t| t[..channels as usize].to_vec()).collect();
            let tex =
                Texture::from_u8(&src, w, h, channels, TextureOptions { srgb: true, ..Default::default() }).unwrap();
            for f in [Filter::Nearest, Filter::Trilinear] {
                let smp = Sampler { border: [0.2, 0.4, 0.6, 0.8], ..Sampler::new(f, Wrap::ClampToBorder) };
                if tex.resolve_backend(&smp, Backend::Avx512) != Backend::Avx512 {
                    return;
                }
                let c = channels as usize;
                let lod = Lod::Derivatives { duv_dx: &d, duv_dy: &z };
                let mut want = vec![0.0; n * c];
                let st0 = tex.sample_with(&smp, &uv, lod, &mut want, Backend::Scalar).unwrap();
                for no_vbmi in [false, true] {
                    super::NO_VBMI.store(no_vbmi, Ordering::Relaxed);
                    let mut got = vec![0.0; n * c];
                    let st = tex.sample_with(&smp, &uv, lod, &mut got, Backend::Avx512).unwrap();
                    super::NO_VBMI.store(false, Ordering::Relaxed);
                    assert_eq!(st, st0);
                    for (a, b) in want.iter().zip(&got) {
                        assert!((a - b).abs() <= 1e-5, "{f} no_vbmi={no_vbmi}: {a} vs {b}");
                    }
                }
            }
        }
    }
}
