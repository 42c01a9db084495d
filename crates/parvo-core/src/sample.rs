//! The sampler: one kernel per reconstruction, the GL level choice, the
//! footprint filters (`crate::footprint`, `crate::sat`), exact cost counters
//! with per-sample profiles, and the parallel batch API.
//!
//! Most work one sample can do (stated bounds, whatever the derivatives):
//! aniso and aniso-ellipse [`MAX_PROBES`] = 256 probes (2048 texel reads);
//! ewa 2 x [`MAX_EWA_TEXELS_PER_LEVEL`] = 4096 texel reads; sat 64 table
//! entries; supersample 4 x spp <= 16384 texel reads; every other filter 16.

use crate::error::{Error, Result};
use crate::filter::{Filter, Footprint, MipMode, Reconstruction};
use crate::lod::{choose_levels, floor_f32, lambda_base, LevelChoice, LodParams};
use crate::simd::{LodSrc, Plan};
use crate::srgb;
use crate::texture::{colour_channels, Texels, Texture};
use crate::wrap::Wrap;
use rayon::prelude::*;

/// Largest accepted `max_aniso` (the axis-ratio clamp of aniso, aniso-ellipse and ewa).
pub const MAX_ANISO: u32 = 64;
/// Largest accepted `spp` (subsamples per sample of `supersample`): 64 x 64.
pub const MAX_SPP: u32 = 4096;
/// Accepted range of `probe_density` (aniso, aniso-ellipse).
pub const PROBE_DENSITY_RANGE: (f32, f32) = (1.0, 4.0);
/// Most probes one sample of aniso or aniso-ellipse takes (64 x density 4).
pub const MAX_PROBES: u32 = 256;
/// Most texels one level of an ewa sample reads (two levels: twice this).
pub const MAX_EWA_TEXELS_PER_LEVEL: u32 = 2048;

/// Sampler state: filter, wrap per axis, border colour, LOD bias and clamps
/// (the GL / Vulkan sampler object), and the parameters of the footprint filters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sampler {
    pub filter: Filter,
    pub wrap_u: Wrap,
    pub wrap_v: Wrap,
    /// Linear RGBA returned for texels outside the image under `ClampToBorder`.
    pub border: [f32; 4],
    pub lod: LodParams,
    /// aniso, aniso-ellipse, ewa: the largest footprint axis ratio filtered
    /// as such (GL's maxAnisotropy), 1..=[`MAX_ANISO`], default 16. Beyond it
    /// the footprint is widened (ewa, aniso-ellipse) or the probes coarsened (aniso).
    pub max_aniso: u32,
    /// supersample: subsamples per sample, 1..=[`MAX_SPP`], default 16, laid
    /// out as nx x ny strata with nx * ny = spp and nx <= ny as close as
    /// possible (a square n x n when spp = n^2; 256 is 16 x 16).
    pub spp: u32,
    /// aniso, aniso-ellipse: probes per probe width along the major axis, the
    /// one knob that trades cost for quality, in [`PROBE_DENSITY_RANGE`],
    /// default 1 (the EXT_texture_filter_anisotropic spacing for aniso).
    pub probe_density: f32,
}

impl Default for Sampler {
    fn default() -> Self {
        Sampler {
            filter: Filter::Trilinear,
            wrap_u: Wrap::Repeat,
            wrap_v: Wrap::Repeat,
            border: [0.0; 4],
            lod: LodParams::default(),
            max_aniso: 16,
            spp: 16,
            probe_density: 1.0,
        }
    }
}

impl Sampler {
    pub fn new(filter: Filter, wrap: Wrap) -> Self {
        Sampler { filter, wrap_u: wrap, wrap_v: wrap, ..Default::default() }
    }

    /// Check the numeric parameters (NaN bias or clamps, min_lod > max_lod).
    pub fn validate(&self) -> Result<()> {
        if !self.lod.lod_bias.is_finite() {
            return Err(Error::arg("lod_bias", format!("must be finite, got {}", self.lod.lod_bias)));
        }
        if self.lod.min_lod.is_nan() || self.lod.max_lod.is_nan() {
            return Err(Error::arg("min_lod/max_lod", "must not be NaN"));
        }
        if self.lod.min_lod > self.lod.max_lod {
            return Err(Error::arg(
                "min_lod",
                format!("min_lod ({}) is above max_lod ({})", self.lod.min_lod, self.lod.max_lod),
            ));
        }
        if self.border.iter().any(|b| !b.is_finite()) {
            return Err(Error::arg("border", "border colour must be finite"));
        }
        if !(1..=MAX_ANISO).contains(&self.max_aniso) {
            return Err(Error::arg("max_aniso", format!("{}; accepted 1..={MAX_ANISO}", self.max_aniso)));
        }
        if !(1..=MAX_SPP).contains(&self.spp) {
            return Err(Error::arg("spp", format!("{}; accepted 1..={MAX_SPP}", self.spp)));
        }
        let (lo, hi) = PROBE_DENSITY_RANGE;
        if !(self.probe_density >= lo && self.probe_density <= hi) {
            return Err(Error::arg("probe_density", format!("{}; accepted {lo}..={hi}", self.probe_density)));
        }
        Ok(())
    }
}

/// Where each sample's level of detail comes from.
#[derive(Debug, Clone, Copy)]
pub enum Lod<'a> {
    /// No derivatives: level 0 (the magnification filter).
    Base,
    /// Screen-space derivatives of uv per sample, in normalised units per pixel.
    Derivatives { duv_dx: &'a [[f32; 2]], duv_dy: &'a [[f32; 2]] },
    /// An explicit level for every sample, like GLSL textureLod. Bias and
    /// clamps still apply, as in GL.
    Level(f32),
}

/// What the filter did, counted as it did it. A lerp counts once per sample
/// (not per channel), as the lecture counts; `weights` counts the other
/// weighted accumulations (a cubic's 16 multiply-adds, one per ewa texel, one
/// per probe or subsample averaged by aniso, aniso-ellipse and supersample,
/// one per summed-area-table term of sat); `probes` counts the footprint
/// positions a sample looks up (1 for the GL filters, the cubics, ewa and sat;
/// N for aniso and aniso-ellipse; spp for supersample). For sat,
/// `texel_reads` counts entries of the summed-area table read.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    pub samples: u64,
    pub texel_reads: u64,
    pub lerps: u64,
    pub weights: u64,
    pub probes: u64,
}

impl Stats {
    pub(crate) fn add(&mut self, o: &Stats) {
        self.samples += o.samples;
        self.texel_reads += o.texel_reads;
        self.lerps += o.lerps;
        self.weights += o.weights;
        self.probes += o.probes;
    }
    pub fn texel_reads_per_sample(&self) -> f64 {
        self.texel_reads as f64 / self.samples.max(1) as f64
    }
    pub fn lerps_per_sample(&self) -> f64 {
        self.lerps as f64 / self.samples.max(1) as f64
    }
    pub fn weights_per_sample(&self) -> f64 {
        self.weights as f64 / self.samples.max(1) as f64
    }
    pub fn probes_per_sample(&self) -> f64 {
        self.probes as f64 / self.samples.max(1) as f64
    }
}

/// One of the four per-sample cost counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Cost {
    TexelReads,
    Lerps,
    Weights,
    Probes,
}

impl Cost {
    pub const ALL: [Cost; 4] = [Cost::TexelReads, Cost::Lerps, Cost::Weights, Cost::Probes];
    pub fn name(self) -> &'static str {
        match self {
            Cost::TexelReads => "texel_reads",
            Cost::Lerps => "lerps",
            Cost::Weights => "weights",
            Cost::Probes => "probes",
        }
    }
}

/// The distribution of the cost counters over the samples of a call: for
/// each counter, how many samples had each exact count (no binning).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CostProfile {
    hist: [Vec<u64>; 4],
}

impl CostProfile {
    #[inline(always)]
    pub(crate) fn record_n(&mut self, d: [u64; 4], n: u64) {
        if n == 0 {
            return;
        }
        for (h, &v) in self.hist.iter_mut().zip(&d) {
            let v = v as usize;
            if v >= h.len() {
                h.resize(v + 1, 0);
            }
            h[v] += n;
        }
    }

    pub(crate) fn merge(&mut self, o: &CostProfile) {
        for (h, g) in self.hist.iter_mut().zip(&o.hist) {
            if g.len() > h.len() {
                h.resize(g.len(), 0);
            }
            for (a, b) in h.iter_mut().zip(g) {
                *a += b;
            }
        }
    }

    /// Number of samples recorded.
    pub fn samples(&self) -> u64 {
        self.hist[0].iter().sum()
    }

    /// Mean per sample.
    pub fn mean(&self, c: Cost) -> f64 {
        let h = &self.hist[c as usize];
        let n: u64 = h.iter().sum();
        let s: f64 = h.iter().enumerate().map(|(v, k)| v as f64 * *k as f64).sum();
        s / n.max(1) as f64
    }

    /// Largest per-sample count (0 for no samples).
    pub fn max(&self, c: Cost) -> u64 {
        let h = &self.hist[c as usize];
        h.iter().rposition(|&k| k > 0).unwrap_or(0) as u64
    }

    /// The q-quantile (q in [0, 1]) by the nearest-rank rule: the smallest
    /// count v such that at least a fraction q of the samples have a count <= v.
    pub fn quantile(&self, c: Cost, q: f64) -> u64 {
        let h = &self.hist[c as usize];
        let n: u64 = h.iter().sum();
        if n == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * n as f64).ceil() as u64).max(1);
        let mut acc = 0u64;
        for (v, &k) in h.iter().enumerate() {
            acc += k;
            if acc >= rank {
                return v as u64;
            }
        }
        (h.len() - 1) as u64
    }

    /// Counts per sample, indexed by count (samples with exactly v of counter `c` at index v).
    pub fn histogram(&self, c: Cost) -> &[u64] {
        &self.hist[c as usize]
    }
}

/// Per-sample recording of the counters: nothing (`()`), or a [`CostProfile`].
pub(crate) trait Recorder: Default + Send {
    const ON: bool;
    fn rec(&mut self, before: &Stats, after: &Stats);
    fn merge_from(&mut self, o: Self);
    /// The recorder for counts known in bulk (the SIMD kernels).
    fn from_profile(p: CostProfile) -> Self;
}

impl Recorder for () {
    const ON: bool = false;
    #[inline(always)]
    fn rec(&mut self, _: &Stats, _: &Stats) {}
    #[inline(always)]
    fn merge_from(&mut self, _: Self) {}
    fn from_profile(_: CostProfile) -> Self {}
}

impl Recorder for CostProfile {
    const ON: bool = true;
    #[inline(always)]
    fn rec(&mut self, b: &Stats, a: &Stats) {
        self.record_n(
            [a.texel_reads - b.texel_reads, a.lerps - b.lerps, a.weights - b.weights, a.probes - b.probes],
            1,
        );
    }
    fn merge_from(&mut self, o: Self) {
        self.merge(&o);
    }
    fn from_profile(p: CostProfile) -> Self {
        p
    }
}

/// Which implementation runs a sample call. Every backend gives the same
/// results (colours within a few ulp, identical counters); the scalar one is
/// the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Backend {
    /// The fastest kernel this CPU has for the texture and filter, unless the
    /// environment variable `PARVO_BACKEND` names another (`scalar`, `avx2`,
    /// `avx512`; read at every call, so a test can switch it).
    #[default]
    Auto,
    /// The portable scalar reference.
    Scalar,
    /// The AVX2 + FMA kernel (8 samples per step) where the CPU has it,
    /// otherwise scalar.
    Avx2,
    /// The AVX-512 kernel (16 samples per step) where the CPU has it,
    /// otherwise the best one below it.
    Avx512,
}

impl Backend {
    pub const ALL: [Backend; 4] = [Backend::Auto, Backend::Scalar, Backend::Avx2, Backend::Avx512];

    pub fn name(self) -> &'static str {
        match self {
            Backend::Auto => "auto",
            Backend::Scalar => "scalar",
            Backend::Avx2 => "avx2",
            Backend::Avx512 => "avx512",
        }
    }

    /// The backend named by `PARVO_BACKEND`, if it is set to a known name.
    pub fn from_env() -> Option<Backend> {
        let v = std::env::var("PARVO_BACKEND").ok()?;
        v.trim().to_ascii_lowercase().parse().ok()
    }
}

impl std::fmt::Display for Backend {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Backend {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        Self::ALL.iter().copied().find(|b| b.name() == s).ok_or_else(|| Error::UnknownName {
            kind: "backend",
            name: s.to_string(),
            accepted: Self::ALL.iter().map(|b| b.name()).collect(),
        })
    }
}

/// Decoding of one stored texel to linear RGBA; monomorphised per storage
/// format so that the per-texel path has no dynamic dispatch.
pub(crate) trait Fetch: Sync {
    fn fetch(&self, idx: usize) -> [f32; 4];
}

struct FetchU8<'a, const SC: usize> {
    d: &'a [u8],
    lut: [&'a [f32; 256]; 4],
}

impl<const SC: usize> Fetch for FetchU8<'_, SC> {
    #[inline(always)]
    fn fetch(&self, idx: usize) -> [f32; 4] {
        let mut p = [0.0, 0.0, 0.0, 1.0];
        let t = &self.d[idx * SC..idx * SC + SC];
        for c in 0..SC {
            p[c] = self.lut[c][t[c] as usize];
        }
        p
    }
}

struct FetchU16<'a, const SC: usize> {
    d: &'a [u16],
    srgb: [bool; 4],
}

impl<const SC: usize> Fetch for FetchU16<'_, SC> {
    #[inline(always)]
    fn fetch(&self, idx: usize) -> [f32; 4] {
        let mut p = [0.0, 0.0, 0.0, 1.0];
        let t = &self.d[idx * SC..idx * SC + SC];
        for c in 0..SC {
            p[c] = if self.srgb[c] { srgb::srgb16_table()[t[c] as usize] } else { t[c] as f32 * (1.0 / 65535.0) };
        }
        p
    }
}

struct FetchF32<'a, const SC: usize> {
    d: &'a [f32],
}

impl<const SC: usize> Fetch for FetchF32<'_, SC> {
    #[inline(always)]
    fn fetch(&self, idx: usize) -> [f32; 4] {
        let mut p = [0.0, 0.0, 0.0, 1.0];
        p[..SC].copy_from_slice(&self.d[idx * SC..idx * SC + SC]);
        p
    }
}

fn linear8_table() -> &'static [f32; 256] {
    crate::texture::linear8_lut()
}

/// Per-level constants the inner loop loads once.
#[derive(Clone, Copy)]
pub(crate) struct LevelView {
    pub w: i32,
    pub h: i32,
    pub wf: f32,
    pub hf: f32,
    pub offset: usize,
}

#[inline(always)]
pub(crate) fn lerp4(x: f32, a: [f32; 4], b: [f32; 4]) -> [f32; 4] {
    [a[0] + x * (b[0] - a[0]), a[1] + x * (b[1] - a[1]), a[2] + x * (b[2] - a[2]), a[3] + x * (b[3] - a[3])]
}

/// Catmull-Rom weights for the four taps around fractional offset t (Vulkan CUBIC_EXT,
/// B = 0, C = 1/2 in Mitchell-Netravali terms).
#[inline(always)]
pub fn catmull_rom_weights(t: f32) -> [f32; 4] {
    let t2 = t * t;
    let t3 = t2 * t;
    [
        0.5 * (-t3 + 2.0 * t2 - t),
        0.5 * (3.0 * t3 - 5.0 * t2 + 2.0),
        0.5 * (-3.0 * t3 + 4.0 * t2 + t),
        0.5 * (t3 - t2),
    ]
}

/// Mitchell-Netravali (1988) cubic weights for the four taps at distances
/// 1 + t, t, 1 - t, 2 - t from the sample. Every (B, C) sums to 1;
/// B = 1, C = 0 is the uniform cubic B-spline, B = C = 1/3 Mitchell's choice,
/// B = 0, C = 1/2 Catmull-Rom.
#[inline(always)]
pub fn mitchell_netravali_weights(b: f32, c: f32, t: f32) -> [f32; 4] {
    #[inline(always)]
    fn k(b: f32, c: f32, x: f32) -> f32 {
        let x2 = x * x;
        let x3 = x2 * x;
        if x < 1.0 {
            ((12.0 - 9.0 * b - 6.0 * c) * x3 + (-18.0 + 12.0 * b + 6.0 * c) * x2 + (6.0 - 2.0 * b)) * (1.0 / 6.0)
        } else if x < 2.0 {
            ((-b - 6.0 * c) * x3 + (6.0 * b + 30.0 * c) * x2 + (-12.0 * b - 48.0 * c) * x + (8.0 * b + 24.0 * c))
                * (1.0 / 6.0)
        } else {
            0.0
        }
    }
    [k(b, c, 1.0 + t), k(b, c, t), k(b, c, 1.0 - t), k(b, c, 2.0 - t)]
}

/// Uniform cubic B-spline weights (B = 1, C = 0), in the closed form.
#[inline(always)]
pub fn bspline_weights(t: f32) -> [f32; 4] {
    let s = 1.0 - t;
    let t2 = t * t;
    let t3 = t2 * t;
    [s * s * s * (1.0 / 6.0), (3.0 * t3 - 6.0 * t2 + 4.0) * (1.0 / 6.0), (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) * (1.0 / 6.0), t3 * (1.0 / 6.0)]
}

#[inline(always)]
fn cubic_weights(recon: Reconstruction, t: f32) -> [f32; 4] {
    match recon {
        Reconstruction::Bspline => bspline_weights(t),
        Reconstruction::Mitchell => mitchell_netravali_weights(1.0 / 3.0, 1.0 / 3.0, t),
        _ => catmull_rom_weights(t),
    }
}

pub(crate) struct Kernel<'a, F: Fetch> {
    pub f: F,
    pub levels: Vec<LevelView>,
    pub s: &'a Sampler,
    /// Level-0 summed-area table (sat only).
    pub sat: Option<&'a crate::sat::SatTable>,
}

impl<F: Fetch> Kernel<'_, F> {
    #[inline(always)]
    pub(crate) fn texel(&self, lv: &LevelView, i: i32, j: i32) -> [f32; 4] {
        if i < 0 || j < 0 {
            self.s.border
        } else {
            self.f.fetch(lv.offset + j as usize * lv.w as usize + i as usize)
        }
    }

    /// Reconstruct level `k` at reduced coordinates (u, v).
    #[inline(always)]
    pub(crate) fn level(&self, k: usize, recon: Reconstruction, u: f32, v: f32, st: &mut Stats) -> [f32; 4] {
        let lv = &self.levels[k];
        let (wu, wv) = (self.s.wrap_u, self.s.wrap_v);
        match recon {
            Reconstruction::Nearest => {
                // Vulkan: i = floor(u * width).
                let i = wu.index(floor_f32(u * lv.wf) as i32, lv.w);
                let j = wv.index(floor_f32(v * lv.hf) as i32, lv.h);
                st.texel_reads += 1;
                self.texel(lv, i, j)
            }
            Reconstruction::Bilinear => {
                // i0 = floor(u W - 0.5), s = frac(u W - 0.5): the lecture's three lerps.
                let x = u * lv.wf - 0.5;
                let y = v * lv.hf - 0.5;
                let (xf, yf) = (floor_f32(x), floor_f32(y));
                let (s, t) = (x - xf, y - yf);
                let (i0, j0) = (xf as i32, yf as i32);
                let (i0w, i1w) = (wu.index(i0, lv.w), wu.index(i0 + 1, lv.w));
                let (j0w, j1w) = (wv.index(j0, lv.h), wv.index(j0 + 1, lv.h));
                let u00 = self.texel(lv, i0w, j0w);
                let u10 = self.texel(lv, i1w, j0w);
                let u01 = self.texel(lv, i0w, j1w);
                let u11 = self.texel(lv, i1w, j1w);
                st.texel_reads += 4;
                st.lerps += 3;
                let u0 = lerp4(s, u00, u10);
                let u1 = lerp4(s, u01, u11);
                lerp4(t, u0, u1)
            }
            Reconstruction::Bicubic | Reconstruction::Bspline | Reconstruction::Mitchell => {
                let x = u * lv.wf - 0.5;
                let y = v * lv.hf - 0.5;
                let (xf, yf) = (floor_f32(x), floor_f32(y));
                let wx = cubic_weights(recon, x - xf);
                let wy = cubic_weights(recon, y - yf);
                let (i0, j0) = (xf as i32 - 1, yf as i32 - 1);
                let mut ii = [0i32; 4];
                for (a, e) in ii.iter_mut().enumerate() {
                    *e = wu.index(i0 + a as i32, lv.w);
                }
                let mut acc = [0.0f32; 4];
                for (b, wyb) in wy.iter().enumerate() {
                    let j = wv.index(j0 + b as i32, lv.h);
                    for (a, wxa) in wx.iter().enumerate() {
                        let p = self.texel(lv, ii[a], j);
                        let w = wxa * wyb;
                        for c in 0..4 {
                            acc[c] += w * p[c];
                        }
                    }
                }
                st.texel_reads += 16;
                st.weights += 16;
                acc
            }
        }
    }

    /// One or two levels of `recon` at reduced (u, v), as `choice` says.
    #[inline(always)]
    pub(crate) fn levels_at(&self, choice: LevelChoice, recon: Reconstruction, u: f32, v: f32, st: &mut Stats) -> [f32; 4] {
        match choice {
            LevelChoice::Magnify => self.level(0, recon, u, v, st),
            LevelChoice::One(d) => self.level(d as usize, recon, u, v, st),
            LevelChoice::Two(d, frac) => {
                let a = self.level(d as usize, recon, u, v, st);
                let b = self.level(d as usize + 1, recon, u, v, st);
                st.lerps += 1;
                lerp4(frac, a, b)
            }
        }
    }

    /// One sample: level choice, then one or two level reconstructions.
    #[inline(always)]
    fn sample(&self, uv: [f32; 2], lambda: f32, mode: MipMode, st: &mut Stats) -> [f32; 4] {
        st.samples += 1;
        if !(uv[0].is_finite() && uv[1].is_finite()) {
            // Documented fallback: a non-finite coordinate samples to 0 and reads nothing.
            return [0.0; 4];
        }
        st.probes += 1;
        let u = self.s.wrap_u.reduce(uv[0]);
        let v = self.s.wrap_v.reduce(uv[1]);
        let recon = self.s.filter.reconstruction();
        let q = (self.levels.len() - 1) as u32;
        self.levels_at(choose_levels(lambda, mode, q), recon, u, v, st)
    }
}

/// Turn an explicit level into the lambda that choose_levels expects. Non-mipmapped
/// filters read level 0 under GL; with an explicit level they read the nearest level.
fn explicit_mode(filter: Filter) -> MipMode {
    match filter.mip_mode() {
        MipMode::None => MipMode::Nearest,
        m => m,
    }
}

impl Texture {
    fn level_views(&self) -> Vec<LevelView> {
        self.levels()
            .iter()
            .map(|l| LevelView {
                w: l.width as i32,
                h: l.height as i32,
                wf: l.width as f32,
                hf: l.height as f32,
                offset: l.offset,
            })
            .collect()
    }

    /// lambda per sample (the lecture's D), with bias and clamps applied.
    pub fn lod(&self, duv_dx: &[[f32; 2]], duv_dy: &[[f32; 2]], params: &LodParams, out: &mut [f32]) -> Result<()> {
        if duv_dx.len() != duv_dy.len() || out.len() != duv_dx.len() {
            return Err(Error::arg("duv_dy", "duv_dx, duv_dy and the output must have the same length"));
        }
        let (w, h) = (self.width() as f32, self.height() as f32);
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, o)| {
            let base = ci * CHUNK;
            for (k, e) in o.iter_mut().enumerate() {
                *e = params.apply(lambda_base(duv_dx[base + k], duv_dy[base + k], w, h));
            }
        });
        Ok(())
    }

    /// The footprint ellipse of every sample: (major, minor) semi-axis
    /// lengths in level-0 texels (the singular values of the Jacobian of
    /// the pixel-to-texel map) and the unit direction of the major axis
    /// in texel space, written as [major, minor, dir_x, dir_y].
    /// See [`crate::footprint::Axes`] for degenerate input.
    pub fn footprint_axes(&self, duv_dx: &[[f32; 2]], duv_dy: &[[f32; 2]], out: &mut [[f32; 4]]) -> Result<()> {
        if duv_dx.len() != duv_dy.len() || out.len() != duv_dx.len() {
            return Err(Error::arg("duv_dy", "duv_dx, duv_dy and the output must have the same length"));
        }
        let (w, h) = (self.width() as f64, self.height() as f64);
        out.par_chunks_mut(CHUNK).enumerate().for_each(|(ci, o)| {
            let base = ci * CHUNK;
            for (k, e) in o.iter_mut().enumerate() {
                let (a, b) = (duv_dx[base + k], duv_dy[base + k]);
                let ax = crate::footprint::Axes::of(
                    [a[0] as f64 * w, a[1] as f64 * h],
                    [b[0] as f64 * w, b[1] as f64 * h],
                );
                *e = [ax.major as f32, ax.minor as f32, ax.dir[0] as f32, ax.dir[1] as f32];
            }
        });
        Ok(())
    }

    /// Sample every point of `uv`, writing `channels` linear floats per sample
    /// into `out`, in parallel over the rayon pool. Returns the cost counters.
    /// Runs the fastest backend ([`Backend::Auto`]); see [`Texture::sample_with`].
    pub fn sample(&self, sampler: &Sampler, uv: &[[f32; 2]], lod: Lod<'_>, out: &mut [f32]) -> Result<Stats> {
        self.sample_with(sampler, uv, lod, out, Backend::Auto)
    }

    /// The backend that [`Texture::sample_with`] runs for this texture, sampler
    /// and request on this CPU: a SIMD kernel for 8-bit textures stored four
    /// channels per texel (RGB8, RGBA8), grey 8-bit, and RGB / RGBA 16-bit and
    /// float, with the GL filters (nearest or
    /// bilinear reconstruction, every mip mode) and aniso (AVX-512 and AVX2; with
    /// per-sample derivatives; without them aniso is trilinear and runs the
    /// scalar reference); the scalar reference otherwise (the cubics and the
    /// other footprint filters).
    pub fn resolve_backend(&self, sampler: &Sampler, backend: Backend) -> Backend {
        let req = match backend {
            Backend::Auto => Backend::from_env().unwrap_or(Backend::Auto),
            b => b,
        };
        let b = crate::simd::cpu_backend(req);
        if b == Backend::Scalar || !self.simd_supported(sampler) {
            Backend::Scalar
        } else {
            b
        }
    }

    fn simd_supported(&self, sampler: &Sampler) -> bool {
        let total = self.levels().last().map(|l| l.offset as u64 + l.width as u64 * l.height as u64).unwrap_or(0);
        let format = match self.texels() {
            // Grey (one byte per texel): the 1-byte fetch reads 32-bit words, so at least one.
            Texels::U8(_) => self.stored_channels() == 4 || (self.stored_channels() == 1 && total >= 4),
            // RGB16 and RGBA16 (8-byte texels; AVX2 gathers their 32-bit halves: indices up to
            // 2 x total) and grey (byte offsets 2 x total; the fetch reads a word: 2 texels or more).
            Texels::U16(_) => match self.stored_channels() {
                4 => total < 1 << 30,
                1 => (2..1 << 30).contains(&total),
                _ => false,
            },
            // Float RGB and RGBA (16-byte texels, gathered per channel: indices up to 4 x total), grey.
            Texels::F32(_) => match self.stored_channels() {
                4 => total < 1 << 29,
                1 => true,
                _ => false,
            },
        };
        format
            && (sampler.filter.footprint() == Footprint::Lambda || sampler.filter == Filter::Aniso)
            && matches!(sampler.filter.reconstruction(), Reconstruction::Nearest | Reconstruction::Bilinear)
            // Integer texel arithmetic in 32-bit lanes: indices up to 3 sides, texel counts below 2^31.
            && self.width() <= 1 << 28
            && self.height() <= 1 << 28
            && total < 1 << 31
            // The kernels derive level sizes as max(1, side >> level).
            && self.levels().iter().enumerate().all(|(k, l)| {
                l.width == (self.width() >> k).max(1) && l.height == (self.height() >> k).max(1)
            })
    }

    /// [`Texture::sample`] on a chosen backend. Where the backend has no kernel
    /// for the texture's format or the filter, the scalar reference runs.
    pub fn sample_with(
        &self,
        sampler: &Sampler,
        uv: &[[f32; 2]],
        lod: Lod<'_>,
        out: &mut [f32],
        backend: Backend,
    ) -> Result<Stats> {
        self.sample_impl::<()>(sampler, uv, lod, out, backend).map(|(s, _)| s)
    }

    /// [`Texture::sample_with`], also recording every sample's counters, so that
    /// the mean, percentiles and maximum per sample can be read off the profile.
    pub fn sample_profiled(
        &self,
        sampler: &Sampler,
        uv: &[[f32; 2]],
        lod: Lod<'_>,
        out: &mut [f32],
        backend: Backend,
    ) -> Result<(Stats, CostProfile)> {
        self.sample_impl::<CostProfile>(sampler, uv, lod, out, backend)
    }

    fn sample_impl<R: Recorder>(
        &self,
        sampler: &Sampler,
        uv: &[[f32; 2]],
        lod: Lod<'_>,
        out: &mut [f32],
        backend: Backend,
    ) -> Result<(Stats, R)> {
        sampler.validate()?;
        let n = uv.len();
        let c = self.channels() as usize;
        if out.len() != n * c {
            return Err(Error::arg("out", format!("has {} values, need {} ({} samples x {} channels)", out.len(), n * c, n, c)));
        }
        match lod {
            Lod::Derivatives { duv_dx, duv_dy } => {
                if duv_dx.len() != n || duv_dy.len() != n {
                    return Err(Error::arg(
                        "duv_dx/duv_dy",
                        format!("{} and {} derivatives for {} samples", duv_dx.len(), duv_dy.len(), n),
                    ));
                }
            }
            Lod::Level(l) => {
                if !(l >= 0.0) || l.is_infinite() {
                    return Err(Error::arg("level", format!("must be a finite number >= 0, got {l}")));
                }
            }
            Lod::Base => {}
        }
        let mut be = self.resolve_backend(sampler, backend);
        let aniso = sampler.filter == Filter::Aniso;
        if aniso && !matches!(lod, Lod::Derivatives { .. }) {
            be = Backend::Scalar;
        }
        if be != Backend::Scalar {
            let bytes = match self.texels() {
                Texels::U8(d) => Some(&d[..]),
                // SAFETY: any u16 slice is a valid byte slice of twice the length.
                Texels::U16(d) => Some(unsafe { std::slice::from_raw_parts(d.as_ptr() as *const u8, d.len() * 2) }),
                // SAFETY: likewise for f32 (four bytes each, any bit pattern is a valid byte).
                Texels::F32(d) => Some(unsafe { std::slice::from_raw_parts(d.as_ptr() as *const u8, d.len() * 4) }),
            };
            if let Some(d) = bytes {
                let q = (self.level_count() - 1) as u32;
                let (mode, src) = match lod {
                    Lod::Base => {
                        let mode = sampler.filter.mip_mode();
                        (mode, LodSrc::Const(choose_levels(sampler.lod.apply(f32::NEG_INFINITY), mode, q)))
                    }
                    Lod::Level(l) => {
                        let mode = explicit_mode(sampler.filter);
                        (mode, LodSrc::Const(choose_levels(sampler.lod.apply(l), mode, q)))
                    }
                    Lod::Derivatives { duv_dx, duv_dy } => match sampler.filter.mip_mode() {
                        // Without mipmapping every sample reads level 0.
                        MipMode::None => (MipMode::None, LodSrc::Const(LevelChoice::Magnify)),
                        m => (m, LodSrc::Derivs { dx: duv_dx, dy: duv_dy }),
                    },
                };
                let mode = if aniso { MipMode::Linear } else { mode };
                let bilinear = sampler.filter.reconstruction() == Reconstruction::Bilinear;
                let plan = Plan {
                    texels: d,
                    offsets: self.levels().iter().map(|l| l.offset as i32).collect(),
                    w0: self.width() as i32,
                    h0: self.height() as i32,
                    q: q as i32,
                    wrap_u: sampler.wrap_u,
                    wrap_v: sampler.wrap_v,
                    border: sampler.border,
                    lod: sampler.lod,
                    mode,
                    bilinear,
                    srgb: self.srgb(),
                    channels: c,
                    scalar: match self.texels() {
                        Texels::U8(_) => crate::simd::Scalar::U8,
                        Texels::U16(_) => crate::simd::Scalar::U16,
                        Texels::F32(_) => crate::simd::Scalar::F32,
                    },
                    aniso: aniso.then_some((sampler.max_aniso, sampler.probe_density)),
                    profile: R::ON,
                };
                let (st, prof) = crate::simd::run(be, &plan, uv, src, out);
                let mut r = R::default();
                if let Some(p) = prof {
                    r = R::from_profile(p);
                } else if R::ON {
                    // Every finite sample reads one level (l1 = probes of them), l2 of them a second.
                    let (reads, lerps) = if bilinear { (4u64, 3u64) } else { (1, 0) };
                    let l1 = st.probes;
                    let l2 = st.texel_reads / reads - l1;
                    let mut p = CostProfile::default();
                    p.record_n([0, 0, 0, 0], st.samples - l1);
                    p.record_n([reads, lerps, 0, 1], l1 - l2);
                    p.record_n([2 * reads, 2 * lerps + 1, 0, 1], l2);
                    r = R::from_profile(p);
                }
                return Ok((st, r));
            }
        }
        let colour = colour_channels(self.channels()) as usize;
        let views = self.level_views();
        let srgb_ch = |ch: usize| self.srgb() && ch < colour;
        let lut8 = |ch: usize| if srgb_ch(ch) { srgb::srgb8_table() } else { linear8_table() };
        let luts = [lut8(0), lut8(1), lut8(2), lut8(3)];
        let srgbs = [srgb_ch(0), srgb_ch(1), srgb_ch(2), srgb_ch(3)];
        let sat = if sampler.filter == Filter::Sat { Some(self.sat_table()?) } else { None };
        macro_rules! go {
            ($f:expr) => {
                run::<_, R>(
                    &Kernel { f: $f, levels: views, s: sampler, sat },
                    uv,
                    lod,
                    c,
                    self.width() as f32,
                    self.height() as f32,
                    out,
                )
            };
        }
        let st = match (self.texels(), self.stored_channels()) {
            (Texels::U8(d), 1) => go!(FetchU8::<1> { d, lut: luts }),
            (Texels::U8(d), 2) => go!(FetchU8::<2> { d, lut: luts }),
            (Texels::U8(d), _) => go!(FetchU8::<4> { d, lut: luts }),
            (Texels::U16(d), 1) => go!(FetchU16::<1> { d, srgb: srgbs }),
            (Texels::U16(d), 2) => go!(FetchU16::<2> { d, srgb: srgbs }),
            (Texels::U16(d), _) => go!(FetchU16::<4> { d, srgb: srgbs }),
            (Texels::F32(d), 1) => go!(FetchF32::<1> { d }),
            (Texels::F32(d), 2) => go!(FetchF32::<2> { d }),
            (Texels::F32(d), _) => go!(FetchF32::<4> { d }),
        };
        Ok(st)
    }
}

/// Samples per parallel task: large enough to amortise scheduling, small enough to balance.
pub(crate) const CHUNK: usize = 4096;

fn run<F: Fetch, R: Recorder>(
    k: &Kernel<'_, F>,
    uv: &[[f32; 2]],
    lod: Lod<'_>,
    c: usize,
    w0: f32,
    h0: f32,
    out: &mut [f32],
) -> (Stats, R) {
    let lp = k.s.lod;
    let filter = k.s.filter;
    let mode = match lod {
        Lod::Level(_) => explicit_mode(filter),
        _ => filter.mip_mode(),
    };
    let jac = filter.footprint() == Footprint::Jacobian;
    out.par_chunks_mut(CHUNK * c)
        .enumerate()
        .map(|(ci, o)| {
            let base = ci * CHUNK;
            let mut st = Stats::default();
            let mut rec = R::default();
            for (s, px) in o.chunks_exact_mut(c).enumerate() {
                let i = base + s;
                let before = st;
                let r = if jac {
                    // The footprint filters: the whole Jacobian, in normalised units per pixel.
                    let (dx, dy, lam) = match lod {
                        // No derivatives: a point footprint (lambda -inf, then the clamps).
                        Lod::Base => ([0.0; 2], [0.0; 2], f32::NEG_INFINITY),
                        Lod::Derivatives { duv_dx, duv_dy } => {
                            (duv_dx[i], duv_dy[i], lambda_base(duv_dx[i], duv_dy[i], w0, h0))
                        }
                        // An explicit level: an isotropic footprint 2^l level-0 texels across.
                        Lod::Level(l) => {
                            let e = l.exp2();
                            ([e / w0, 0.0], [0.0, e / h0], l)
                        }
                    };
                    k.footprint_sample(uv[i], dx, dy, lam, &mut st)
                } else {
                    let lambda = match lod {
                        // No derivatives: lambda = -inf, still subject to the clamps (GL).
                        Lod::Base => lp.apply(f32::NEG_INFINITY),
                        Lod::Derivatives { duv_dx, duv_dy } => lp.apply(lambda_base(duv_dx[i], duv_dy[i], w0, h0)),
                        Lod::Level(l) => lp.apply(l),
                    };
                    k.sample(uv[i], lambda, mode, &mut st)
                };
                rec.rec(&before, &st);
                px.copy_from_slice(&r[..c]);
            }
            (st, rec)
        })
        .reduce(
            || (Stats::default(), R::default()),
            |mut a, b| {
                a.0.add(&b.0);
                a.1.merge_from(b.1);
                a
            },
        )
}
