//! The GL filters (nearest or bilinear in one or two levels), written once
//! over [`Lanes`]: N samples per step in structure-of-arrays registers,
//! following `crate::reference` operation by operation wherever a decision
//! depends on it (see the module doc of `simd`).
// Channel loops index several per-channel arrays in step.
#![allow(clippy::needless_range_loop)]

use super::lanes::{Lanes, Out};
use super::srgb;
use super::{Counts, LodSrc, Plan, Scalar};
use super::{LevelChoice, MipMode, Stats, Wrap};

// The texel format: how a texel lies in `Plan::texels` (RGB is stored padded to RGBA).
pub(crate) const RGBA8: u8 = 0; // one little-endian word
pub(crate) const GREY8: u8 = 1; // one byte
pub(crate) const RGB8: u8 = 2; // three bytes, as in an image (the direct warp only)
pub(crate) const RGBA16: u8 = 3; // four little-endian 16-bit codes
pub(crate) const GREY16: u8 = 4; // one 16-bit code
pub(crate) const RGBAF: u8 = 5; // four f32
pub(crate) const GREYF: u8 = 6; // one f32

// The decode: how codes become filterable values.
pub(crate) const LINEAR: u8 = 0; // codes as floats (scaled once, at the end); floats as they are
pub(crate) const SRGB: u8 = 1; // the colour channels through the 8- or 16-bit sRGB table, by gathers
pub(crate) const SRGB_VBMI: u8 = 2; // 8-bit sRGB by byte permutes of the table in fixed point (`Lanes::srgb_vbmi`)

/// The sRGB table as 23-bit fixed point (1.0 = 2^23), which keeps every entry
/// within 6e-8 of the float table and fits three bytes (`SRGB_VBMI`).
pub(crate) const SRGB_FIX_BITS: i32 = 23;

pub(crate) const fn is_grey(f: u8) -> bool {
    matches!(f, GREY8 | GREY16 | GREYF)
}

/// A kernel instance: texel format `F`, decode `D`, alpha computed `A`
/// (else 3 channels, or grey's 1), bilinear (else nearest) `BIL`, `RP`
/// (repeat on both axes of a power-of-two texture, wrapped by mask) and
/// `ANISO` (the aniso filter, else the GL filters) and, for aniso only, `WIN`
/// (a window texture: see [`windowed`]).
pub(crate) trait Spec {
    const F: u8;
    const D: u8;
    const A: bool;
    const BIL: bool;
    const RP: bool;
    const ANISO: bool;
    const WIN: bool;
}
pub(crate) struct Sp<
    const F: u8,
    const D: u8,
    const A: bool,
    const BIL: bool,
    const RP: bool,
    const AN: bool,
    const WIN: bool = false,
>;
impl<const F_: u8, const D_: u8, const A_: bool, const B_: bool, const R_: bool, const AN: bool, const W_: bool> Spec
    for Sp<F_, D_, A_, B_, R_, AN, W_>
{
    const F: u8 = F_;
    const D: u8 = D_;
    const A: bool = A_;
    const BIL: bool = B_;
    const RP: bool = R_;
    const ANISO: bool = AN;
    const WIN: bool = W_;
}

/// Whether the texture is a window texture, whose reads are clamped to its storage and whose
/// rows have their own stride. The aniso instances fix it at compile time (one instance
/// each way: with the window arithmetic in, its probe loop ran measurably slower on whole
/// textures, see bench/results/ab_windowed.md); the GL filters read the runtime flag.
#[inline(always)]
pub(crate) fn windowed<L: Lanes, S: Spec>(k: &K<L>) -> bool {
    if S::ANISO {
        S::WIN
    } else {
        k.windowed
    }
}

/// Channels computed: alpha only where the output has it (grey: the first).
pub(crate) const fn nch(alpha: bool) -> usize {
    3 + alpha as usize
}

/// Per-lane constants of the level a lane reads.
#[derive(Clone, Copy)]
pub(crate) struct Lv<L: Lanes> {
    pub w: L::I,
    pub h: L::I,
    pub wf: L::F,
    pub hf: L::F,
    /// Texel (i, j) is at off + j stride + i (stride = w but in a window texture).
    pub off: L::I,
    pub stride: L::I,
}

/// Per-call constants.
pub(crate) struct K<L: Lanes> {
    pub data: *const i32,
    /// Grey 8- and 16-bit: the byte offset of the buffer's last 32-bit word
    /// (see `word_at`); RGB8: the index of the last texel.
    pub last: L::I,
    pub lut: *const f32,
    pub offsets: *const i32,
    pub offs: L::Offs,
    /// A window texture's texels per stored row of each level (null otherwise).
    pub strides: *const i32,
    pub sts: L::Offs,
    /// A window texture: every index is clamped to its storage, [0, `last_texel`].
    pub windowed: bool,
    pub last_texel: L::I,
    /// Both sides are powers of two (so are all level sides): repeat is a mask.
    pub pow2: bool,
    pub w0: L::I,
    pub h0: L::I,
    pub w0f: L::F,
    pub h0f: L::F,
    pub q: i32,
    pub wu: Wrap,
    pub wv: Wrap,
    pub border_on: bool,
    /// The border colour in the units texels are filtered in.
    pub border: [L::F; 4],
    /// The factor per channel that brings a filtered value to linear: integer
    /// codes are filtered as codes (the 1 / 255 or 1 / 65535 is applied once,
    /// to the result), sRGB colour channels as linear values.
    pub scale: [f32; 4],
    pub ext: L::Ext,
    pub bias: L::F,
    pub min_lod: L::F,
    pub max_lod: L::F,
    pub mode: MipMode,
}

/// The level choice of a constant-lod call.
struct Consts<L: Lanes> {
    a: Lv<L>,
    b: Lv<L>,
    frac: L::F,
    two: L::M,
    derivs: bool,
}

/// Both sides of level 0 are powers of two.
fn pow2(p: &Plan<'_>) -> bool {
    (p.w0 as u32).is_power_of_two() && (p.h0 as u32).is_power_of_two()
}

/// Run one chunk on backend `L` with the kernel instance for the plan's
/// texel format, decode, alpha, filter and wrap.
pub(crate) unsafe fn run<L: Lanes>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32], vbmi: bool) -> Out {
    // Repeat on both axes of a power-of-two texture (the common case) gets
    // its own instance, with wrapping by mask and no wrap-mode dispatch.
    let rp = p.wrap_u == Wrap::Repeat && p.wrap_v == Wrap::Repeat && pow2(p);
    let win = p.strides.is_some();
    let f = match (p.scalar, p.channels == 1) {
        (Scalar::U8, true) => GREY8,
        (Scalar::U8, false) => RGBA8,
        (Scalar::U16, true) => GREY16,
        (Scalar::U16, false) => RGBA16,
        (Scalar::F32, true) => GREYF,
        (Scalar::F32, false) => RGBAF,
    };
    let d = match (p.scalar, p.srgb) {
        (Scalar::F32, _) | (_, false) => LINEAR,
        (Scalar::U8, true) if vbmi => SRGB_VBMI,
        _ => SRGB,
    };
    macro_rules! go {
        ($f:ident, $d:ident, $a:literal) => {
            match (p.aniso.is_some(), p.bilinear, rp) {
                // A window texture's aniso: one instance, the wrap by mode (a power-of-two
                // repeat wraps the same way, by the generic rule).
                (true, _, _) if win => L::chunk::<Sp<$f, $d, $a, true, false, true, true>>(p, uv, lod, out),
                (true, _, false) => L::chunk::<Sp<$f, $d, $a, true, false, true>>(p, uv, lod, out),
                (true, _, true) => L::chunk::<Sp<$f, $d, $a, true, true, true>>(p, uv, lod, out),
                (_, false, false) => L::chunk::<Sp<$f, $d, $a, false, false, false>>(p, uv, lod, out),
                (_, false, true) => L::chunk::<Sp<$f, $d, $a, false, true, false>>(p, uv, lod, out),
                (_, true, false) => L::chunk::<Sp<$f, $d, $a, true, false, false>>(p, uv, lod, out),
                (_, true, true) => L::chunk::<Sp<$f, $d, $a, true, true, false>>(p, uv, lod, out),
            }
        };
    }
    macro_rules! rgba {
        ($f:ident, $d:ident) => {
            if p.channels == 4 {
                go!($f, $d, true)
            } else {
                go!($f, $d, false)
            }
        };
    }
    match (f, d) {
        (RGBA8, LINEAR) => rgba!(RGBA8, LINEAR),
        (RGBA8, SRGB) => rgba!(RGBA8, SRGB),
        // (a constant guard: no VBMI instances where the backend has none)
        (RGBA8, SRGB_VBMI) if L::VBMI => rgba!(RGBA8, SRGB_VBMI),
        (GREY8, LINEAR) => go!(GREY8, LINEAR, false),
        (GREY8, SRGB) => go!(GREY8, SRGB, false),
        (GREY8, SRGB_VBMI) if L::VBMI => go!(GREY8, SRGB_VBMI, false),
        (RGBA16, LINEAR) => rgba!(RGBA16, LINEAR),
        (RGBA16, SRGB) => rgba!(RGBA16, SRGB),
        (GREY16, LINEAR) => go!(GREY16, LINEAR, false),
        (GREY16, SRGB) => go!(GREY16, SRGB, false),
        (RGBAF, LINEAR) => rgba!(RGBAF, LINEAR),
        (GREYF, LINEAR) => go!(GREYF, LINEAR, false),
        _ => unreachable!("no {:?} decode {d} on this backend", p.scalar),
    }
}

/// Sample one chunk with the aniso filter or the GL filters.
#[inline(always)]
pub(crate) unsafe fn entry<L: Lanes, S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out {
    if S::ANISO {
        super::aniso::chunk::<L, S>(p, uv, lod, out)
    } else {
        (chunk::<L, S>(p, uv, lod, out), None)
    }
}

/// Sample one chunk: `uv`, the derivatives in `lod` and `out` cover the same samples.
#[inline(always)]
pub(crate) unsafe fn chunk<L: Lanes, S: Spec>(
    p: &Plan<'_>,
    uv: &[[f32; 2]],
    lod: LodSrc<'_>,
    out: &mut [f32],
) -> Stats {
    let k = make_k::<L, S>(p);
    let mut cnt = Counts::default();
    // A constant level choice is decided once, by the scalar rule itself.
    let (cd, cfrac, ctwo) = match lod {
        LodSrc::Const(LevelChoice::One(d)) => (d as i32, 0.0, false),
        LodSrc::Const(LevelChoice::Two(d, fr)) => (d as i32, fr, true),
        _ => (0, 0.0, false),
    };
    let cl = Consts::<L> {
        a: level::<L, S>(&k, L::splati(cd)),
        b: level::<L, S>(&k, L::splati((cd + 1).min(k.q))),
        frac: L::splat(cfrac),
        two: L::mask(ctwo),
        derivs: matches!(lod, LodSrc::Derivs { .. }),
    };
    let (dxs, dys) = match lod {
        LodSrc::Derivs { dx, dy } => (dx, dy),
        LodSrc::Const(_) => (uv, uv),
    };
    by_step!(L, p.channels, uv, dxs, dys, out, step::<L, S>, (&k, &cl, &mut cnt));
    cnt.stats(uv.len(), S::BIL)
}

/// The N samples of one step: where their coordinates, derivatives and
/// output are, and how many of them are real.
pub(crate) struct At {
    pub uv: *const [f32; 2],
    pub dx: *const [f32; 2],
    pub dy: *const [f32; 2],
    pub out: *mut f32,
    pub valid: usize,
}

/// `$f(At, args)` on each N samples of a chunk (`L` lanes, `$c` channels):
/// the last step on copies padded with NaN coordinates (which read nothing).
/// A macro, not a closure: a closure would be a function of its own,
/// compiled without the backend's features.
macro_rules! by_step {
    ($L:ty, $c:expr, $uv:expr, $dx:expr, $dy:expr, $out:expr, $f:path, ($($a:expr),*)) => {{
        let (uv, dx, dy, out, c, n): (&[[f32; 2]], &[[f32; 2]], &[[f32; 2]], &mut [f32], usize, usize) =
            ($uv, $dx, $dy, $out, $c, $uv.len());
        debug_assert_eq!(out.len(), n * c);
        let lanes = <$L as Lanes>::N;
        let full = n / lanes * lanes;
        let mut s = 0;
        while s < full {
            let (uv, dx, dy, out) = (uv.as_ptr().add(s), dx.as_ptr().add(s), dy.as_ptr().add(s), out.as_mut_ptr().add(s * c));
            $f(At { uv, dx, dy, out, valid: lanes }, $($a),*);
            s += lanes;
        }
        if full < n {
            let m = n - full;
            let (mut tuv, mut tdx, mut tdy) = ([[f32::NAN; 2]; 16], [[0.0f32; 2]; 16], [[0.0f32; 2]; 16]);
            tuv[..m].copy_from_slice(&uv[full..]);
            tdx[..m].copy_from_slice(&dx[full..]);
            tdy[..m].copy_from_slice(&dy[full..]);
            let mut tout = [0.0f32; 64];
            $f(At { uv: tuv.as_ptr(), dx: tdx.as_ptr(), dy: tdy.as_ptr(), out: tout.as_mut_ptr(), valid: m }, $($a),*);
            out[full * c..].copy_from_slice(&tout[..m * c]);
        }
    }};
}
pub(crate) use by_step;

/// The per-call constants of a plan.
#[inline(always)]
pub(crate) unsafe fn make_k<L: Lanes, S: Spec>(p: &Plan<'_>) -> K<L> {
    let full = match S::F {
        RGBA16 | GREY16 => 65535.0,
        RGBAF | GREYF => 1.0,
        _ => 255.0,
    };
    let fix = 1.0 / (1 << SRGB_FIX_BITS) as f32;
    let scale = match S::D {
        LINEAR => [1.0 / full; 4],
        SRGB => [1.0, 1.0, 1.0, 1.0 / full],
        _ => [fix, fix, fix, 1.0 / 255.0],
    };
    K {
        data: p.texels.as_ptr() as *const i32,
        last: L::splati(match S::F {
            GREY8 | GREY16 => p.texels.len() as i32 - 4,
            RGB8 => p.w0 * p.h0 - 1,
            _ => 0,
        }),
        lut: if S::F == RGBA16 || S::F == GREY16 {
            srgb::srgb16_table().as_ptr()
        } else {
            srgb::srgb8_table().as_ptr()
        },
        offsets: p.offsets.as_ptr(),
        offs: L::offs(&p.offsets),
        strides: p.strides.as_ref().map_or(std::ptr::null(), |v| v.as_ptr()),
        sts: L::offs(p.strides.as_deref().unwrap_or(&p.offsets)),
        windowed: p.strides.is_some(),
        last_texel: L::splati(p.texel_count - 1),
        pow2: pow2(p),
        w0: L::splati(p.w0),
        h0: L::splati(p.h0),
        w0f: L::splat(p.w0 as f32),
        h0f: L::splat(p.h0 as f32),
        q: p.q,
        wu: p.wrap_u,
        wv: p.wrap_v,
        border_on: p.wrap_u == Wrap::ClampToBorder || p.wrap_v == Wrap::ClampToBorder,
        border: {
            let mut b = [L::splat(0.0); 4];
            for c in 0..4 {
                b[c] = L::splat(p.border[c] / scale[c]);
            }
            b
        },
        scale,
        ext: L::ext(S::F, S::D),
        bias: L::splat(p.lod.lod_bias),
        min_lod: L::splat(p.lod.min_lod),
        max_lod: L::splat(p.lod.max_lod),
        mode: p.mode,
    }
}

/// One step of N samples: load, level choice, filter, store.
#[inline(always)]
unsafe fn step<L: Lanes, S: Spec>(at: At, k: &K<L>, cl: &Consts<L>, cnt: &mut Counts) {
    let (u, v) = L::load2(at.uv);
    let px = if cl.derivs {
        let (dxu, dxv) = L::load2(at.dx);
        let (dyu, dyv) = L::load2(at.dy);
        let (m2, _, _) = footprint2::<L>(k, dxu, dxv, dyu, dyv);
        let lambda = apply_lod::<L>(k, L::mul(L::splat(0.5), fast_log2::<L>(m2)));
        let (d, frac, two) = choose(k, lambda);
        let a = level::<L, S>(k, d);
        let db = L::mini(L::addi(d, L::splati(1)), L::splati(k.q));
        batch::<L, S>(k, u, v, &a, &a, Some(db), frac, two, cnt)
    } else {
        batch::<L, S>(k, u, v, &cl.a, &cl.b, None, cl.frac, cl.two, cnt)
    };
    L::store(px, at.out, if is_grey(S::F) { 1 } else { nch(S::A) });
}

/// `lod::fast_log2`, lane by lane, with the same operations in the same
/// order (it mirrors that function; `tests::fast_log2_agrees` checks they
/// agree bit for bit). The one SIMD copy, for both backends.
#[inline(always)]
pub(crate) unsafe fn fast_log2<L: Lanes>(x: L::F) -> L::F {
    let tiny = L::lt(x, L::splat(f32::MIN_POSITIVE));
    let xs = L::sel(tiny, x, L::mul(x, L::splat(8388608.0)));
    let adj = L::seli(tiny, L::splati(0), L::splati(23));
    let bits = L::to_bits(xs);
    let e = L::sra(L::subi(bits, L::splati(0x3f35_04f3)), 23);
    let m = L::from_bits(L::subi(bits, L::sll(e, 23)));
    let one = L::splat(1.0);
    let s = L::div(L::sub(m, one), L::add(m, one));
    let s2 = L::mul(s, s);
    let c = super::LOG2_C;
    let p = L::add(L::splat(c[2]), L::mul(s2, L::splat(c[3])));
    let p = L::add(L::splat(c[1]), L::mul(s2, p));
    let p = L::add(L::splat(c[0]), L::mul(s2, p));
    let r = L::add(L::cvt(L::subi(e, adj)), L::mul(s, p));
    let zero = L::splat(0.0);
    let r = L::sel(L::eq(x, zero), r, L::splat(f32::NEG_INFINITY));
    let r = L::sel(L::eq(x, L::splat(f32::INFINITY)), r, L::splat(f32::INFINITY));
    L::sel(L::or(L::lt(x, zero), L::unord(x, x)), r, L::splat(f32::NAN))
}

/// `lod::lambda_base`'s footprint in texels (no fused multiply-add):
/// (max(Px^2, Py^2), NaN where either is; Px^2; Py^2).
#[inline(always)]
pub(crate) unsafe fn footprint2<L: Lanes>(k: &K<L>, dxu: L::F, dxv: L::F, dyu: L::F, dyv: L::F) -> (L::F, L::F, L::F) {
    let (ax, ay) = (L::mul(dxu, k.w0f), L::mul(dxv, k.h0f));
    let (bx, by) = (L::mul(dyu, k.w0f), L::mul(dyv, k.h0f));
    let px2 = L::add(L::mul(ax, ax), L::mul(ay, ay));
    let py2 = L::add(L::mul(bx, bx), L::mul(by, by));
    (L::sel(L::unord(px2, py2), L::max(px2, py2), L::splat(f32::NAN)), px2, py2)
}

/// `LodParams::apply`: bias, then clamp (NaN stays NaN).
#[inline(always)]
pub(crate) unsafe fn apply_lod<L: Lanes>(k: &K<L>, base: L::F) -> L::F {
    let l = L::add(base, k.bias);
    L::sel(L::unord(l, l), L::min(L::max(l, k.min_lod), k.max_lod), l)
}

/// `lod::choose_levels`: the first level, the blend weight and the mask of
/// lanes that read a second level.
#[inline(always)]
pub(crate) unsafe fn choose<L: Lanes>(k: &K<L>, lambda: L::F) -> (L::I, L::F, L::M) {
    let zero = L::splat(0.0);
    let pos = L::gt(lambda, zero); // false for NaN: magnify
    let q = k.q as f32;
    match k.mode {
        MipMode::None => (L::splati(0), zero, L::mask(false)),
        MipMode::Nearest => {
            let lc = L::min(lambda, L::splat(q + 1.0));
            let dn = L::cvtt(L::sub(L::ceil(L::add(lc, L::splat(0.5))), L::splat(1.0)));
            let low = L::le(lambda, L::splat(0.5));
            let high = L::gt(lambda, L::splat(q + 0.5));
            let d = L::seli(high, dn, L::splati(k.q));
            (L::seli(L::andnot(pos, low), L::splati(0), d), zero, L::mask(false))
        }
        MipMode::Linear => {
            let ge = L::ge(lambda, L::splat(q));
            let d1 = L::floor(L::min(lambda, L::splat(q)));
            let frac = L::sub(lambda, d1);
            let d = L::seli(ge, L::cvtt(d1), L::splati(k.q));
            let d = L::seli(pos, L::splati(0), d);
            let two = L::andnot(L::and(pos, L::neq(frac, zero)), ge);
            (d, L::keep(two, frac), two)
        }
    }
}

/// Level constants per lane: size max(1, n >> d) (checked against the
/// texture's levels when the plan is made) and first texel.
#[inline(always)]
pub(crate) unsafe fn level<L: Lanes, S: Spec>(k: &K<L>, d: L::I) -> Lv<L> {
    let one = L::splati(1);
    let w = L::maxi(L::srlv(k.w0, d), one);
    let h = L::maxi(L::srlv(k.h0, d), one);
    let stride = if windowed::<L, S>(k) { L::level_off(&k.sts, k.strides, d) } else { w };
    Lv { w, h, wf: L::cvt(w), hf: L::cvt(h), off: L::level_off(&k.offs, k.offsets, d), stride }
}

/// `Wrap::reduce`.
#[inline(always)]
pub(crate) unsafe fn reduce<L: Lanes>(w: Wrap, u: L::F) -> L::F {
    match w {
        Wrap::Repeat => L::sub(u, L::floor(u)),
        Wrap::MirroredRepeat => L::sub(u, L::mul(L::splat(2.0), L::floor(L::mul(u, L::splat(0.5))))),
        Wrap::ClampToEdge | Wrap::ClampToBorder => L::min(L::max(u, L::splat(-1.0)), L::splat(2.0)),
        Wrap::MirrorClampToEdge => L::min(L::max(u, L::splat(-2.0)), L::splat(3.0)),
    }
}

/// `Wrap::index` for the indices a reduced coordinate can produce: in [-1, n]
/// for repeat, [-1, 2n] for mirrored repeat (so one conditional add or
/// subtract is the Euclidean remainder); the clamps take any index. -1 is
/// the border.
#[inline(always)]
unsafe fn wrap<L: Lanes, S: Spec>(mode: Wrap, pow2: bool, i: L::I, n: L::I) -> L::I {
    let zero = L::splati(0);
    let nm1 = L::subi(n, L::splati(1));
    if S::RP {
        return L::andi(i, nm1);
    }
    match mode {
        Wrap::Repeat if pow2 => L::andi(i, nm1),
        Wrap::Repeat => {
            let i = L::seli(L::lti(i, zero), i, L::addi(i, n));
            L::seli(L::gti(i, nm1), i, L::subi(i, n))
        }
        Wrap::MirroredRepeat => {
            let n2 = L::addi(n, n);
            let r = L::seli(L::lti(i, zero), i, L::addi(i, n2));
            let r = L::seli(L::gti(r, L::subi(n2, L::splati(1))), r, L::subi(r, n2));
            L::subi(nm1, mirror::<L>(L::subi(r, n)))
        }
        Wrap::ClampToEdge => L::mini(L::maxi(i, zero), nm1),
        Wrap::ClampToBorder => L::seli(L::or(L::lti(i, zero), L::gti(i, nm1)), i, L::splati(-1)),
        Wrap::MirrorClampToEdge => L::mini(mirror::<L>(i), nm1),
    }
}

/// a >= 0 ? a : -(1 + a)
#[inline(always)]
unsafe fn mirror<L: Lanes>(a: L::I) -> L::I {
    L::xori(a, L::sra(a, 31))
}

/// The 32-bit word at byte `at` of the texels, in lanes `m` (0 elsewhere): an
/// unaligned read; within the buffer's last 3 bytes, the buffer's last word
/// (at byte `k.last`) shifted down, so no read leaves the buffer.
#[inline(always)]
unsafe fn word_at<L: Lanes>(k: &K<L>, at: L::I, m: L::M) -> L::I {
    let off = L::mini(at, k.last);
    L::srlv(L::gather_b(k.data, off, m), L::sll(L::subi(at, off), 3))
}

/// 16-bit codes (0..65535 in 32-bit lanes) to filterable values.
#[inline(always)]
unsafe fn code16<L: Lanes, S: Spec>(k: &K<L>, code: L::I) -> L::F {
    if S::D == SRGB {
        L::lut(k.lut, code)
    } else {
        L::cvt(code)
    }
}

/// Gather and decode the texels at wrapped column `i` of the row that starts
/// at texel `row` (row `j`, negative for the border), lanes in `active`.
#[inline(always)]
unsafe fn texel<L: Lanes, S: Spec>(k: &K<L>, row: L::I, i: L::I, j: L::I, active: L::M) -> [L::F; 4] {
    let idx = L::addi(row, i);
    // A window texture: a texel outside the windows reads a wrong value, never outside storage.
    let idx = if windowed::<L, S>(k) { L::mini(L::maxi(idx, L::splati(0)), k.last_texel) } else { idx };
    let b = if k.border_on { L::lti(L::ori(i, j), L::splati(0)) } else { L::mask(false) };
    let m = L::andnot(active, b);
    if !L::any(m) {
        // Every lane is border (or inactive): no fetch (a gather costs as much masked off).
        return k.border;
    }
    let z = L::splat(0.0);
    let mut px = match S::F {
        // The texel in the low byte of the word at byte idx (its upper bytes ignored).
        GREY8 => decode::<L, S>(k, word_at(k, idx, m)),
        RGB8 => {
            // An unaligned word at 3 idx (its spare byte ignored); the last texel of the
            // image from a byte lower, shifted, so no read leaves the buffer.
            let end = L::eqi(idx, k.last);
            let off = L::addi(idx, L::addi(idx, idx));
            let t = L::gather_b(k.data, L::seli(end, off, L::subi(off, L::splati(1))), m);
            decode::<L, S>(k, L::seli(end, t, L::srl(t, 8)))
        }
        RGBA16 => {
            let ch = L::rgba16(&k.ext, k.data, idx, m);
            let mut px = [z; 4];
            for c in 0..nch(S::A) {
                px[c] = if S::D == SRGB && c < 3 { L::lut(k.lut, ch[c]) } else { L::cvt(ch[c]) };
            }
            px
        }
        // The texel in the low half of the word at byte 2 idx.
        GREY16 => [code16::<L, S>(k, L::andi(word_at(k, L::sll(idx, 1), m), L::splati(0xffff))), z, z, z],
        GREYF => [L::gather_f(k.data as *const f32, idx, m), z, z, z],
        RGBAF => {
            let i4 = L::sll(idx, 2);
            let mut px = [z; 4];
            for c in 0..nch(S::A) {
                px[c] = L::gather_f(k.data as *const f32, L::addi(i4, L::splati(c as i32)), m);
            }
            px
        }
        _ => decode::<L, S>(k, L::gather_w(k.data, idx, m)),
    };
    if k.border_on {
        for c in 0..nch(S::A) {
            px[c] = L::sel(b, px[c], k.border[c]);
        }
    }
    px
}

/// RGBA8 words to filterable values.
#[inline(always)]
unsafe fn decode<L: Lanes, S: Spec>(k: &K<L>, t: L::I) -> [L::F; 4] {
    let m = L::splati(0xff);
    let r = L::andi(t, m);
    let g = L::andi(L::srl(t, 8), m);
    let b = L::andi(L::srl(t, 16), m);
    let a = if S::A { L::cvt(L::srl(t, 24)) } else { L::splat(0.0) };
    match S::D {
        SRGB_VBMI => {
            let [r, g, b] = L::srgb_vbmi(&k.ext, t);
            [r, g, b, a]
        }
        SRGB => [L::lut(k.lut, r), L::lut(k.lut, g), L::lut(k.lut, b), a],
        _ => [L::cvt(r), L::cvt(g), L::cvt(b), a],
    }
}

/// a + t (b - a) per channel, rounded once.
#[inline(always)]
pub(crate) unsafe fn lerp4<L: Lanes, S: Spec>(t: L::F, a: [L::F; 4], b: [L::F; 4]) -> [L::F; 4] {
    let mut r = a;
    for c in 0..nch(S::A) {
        r[c] = L::fma(t, L::sub(b[c], a[c]), a[c]);
    }
    r
}

/// Grey texels `i0` and `i1` of the row starting at texel `row` (row `j`): one
/// unaligned word in the lanes of `side` (i1 = i0 + 1, both inside) where the
/// row is inside too, the two texels' own fetches in the other active lanes.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn grey_pair<L: Lanes, S: Spec>(
    k: &K<L>,
    row: L::I,
    i0: L::I,
    j: L::I,
    i1: L::I,
    active: L::M,
    side: L::M,
) -> ([L::F; 4], [L::F; 4]) {
    let at = L::addi(row, i0);
    // A window texture: the word only where both texels are in its storage (a read outside
    // the windows is then each texel's own clamped fetch, as in `texel`, never past the data).
    let side = if windowed::<L, S>(k) {
        L::and(side, L::andnot(L::lti(at, k.last_texel), L::lti(at, L::splati(0))))
    } else {
        side
    };
    let m = L::andnot(L::and(active, side), L::lti(j, L::splati(0)));
    let z = L::splat(0.0);
    let (mut a, mut b) = if S::F == GREY8 {
        // Bytes 0 and 1 of the word: decode's first two channels.
        let px = decode::<L, S>(k, word_at(k, at, m));
        ([px[0], z, z, z], [px[1], z, z, z])
    } else {
        let w = word_at(k, L::sll(at, 1), m);
        let (lo, hi) = (L::andi(w, L::splati(0xffff)), L::srl(w, 16));
        ([code16::<L, S>(k, lo), z, z, z], [code16::<L, S>(k, hi), z, z, z])
    };
    let rest = L::andnot(active, m);
    if L::any(rest) {
        let (x, y) = (texel::<L, S>(k, row, i0, j, rest), texel::<L, S>(k, row, i1, j, rest));
        a[0] = L::sel(rest, a[0], x[0]);
        b[0] = L::sel(rest, b[0], y[0]);
    }
    (a, b)
}

/// One level's reconstruction at reduced (u, v).
#[inline(always)]
pub(crate) unsafe fn recon<L: Lanes, S: Spec>(k: &K<L>, lv: &Lv<L>, u: L::F, v: L::F, active: L::M) -> [L::F; 4] {
    if S::BIL {
        let x = L::sub(L::mul(u, lv.wf), L::splat(0.5));
        let y = L::sub(L::mul(v, lv.hf), L::splat(0.5));
        let (xf, yf) = (L::floor(x), L::floor(y));
        let (s, t) = (L::sub(x, xf), L::sub(y, yf));
        let (i0, j0) = (L::cvtt(xf), L::cvtt(yf));
        let one = L::splati(1);
        let i0w = wrap::<L, S>(k.wu, k.pow2, i0, lv.w);
        let i1w = wrap::<L, S>(k.wu, k.pow2, L::addi(i0, one), lv.w);
        let j0w = wrap::<L, S>(k.wv, k.pow2, j0, lv.h);
        let j1w = wrap::<L, S>(k.wv, k.pow2, L::addi(j0, one), lv.h);
        let r0 = L::addi(lv.off, L::muli(j0w, lv.stride));
        let r1 = L::addi(lv.off, L::muli(j1w, lv.stride));
        let (c00, c10, c01, c11) = if S::F == GREY8 || S::F == GREY16 {
            // Grey bytes / 16-bit words: where i1 is i0 + 1 (not at a wrap seam, a
            // clamped edge or the border) both texels of a row are in one word.
            let side = L::andnot(L::eqi(i1w, L::addi(i0w, one)), L::lti(i0w, L::splati(0)));
            let (c00, c10) = grey_pair::<L, S>(k, r0, i0w, j0w, i1w, active, side);
            let (c01, c11) = grey_pair::<L, S>(k, r1, i0w, j1w, i1w, active, side);
            (c00, c10, c01, c11)
        } else {
            (
                texel::<L, S>(k, r0, i0w, j0w, active),
                texel::<L, S>(k, r0, i1w, j0w, active),
                texel::<L, S>(k, r1, i0w, j1w, active),
                texel::<L, S>(k, r1, i1w, j1w, active),
            )
        };
        let r0 = lerp4::<L, S>(s, c00, c10);
        let r1 = lerp4::<L, S>(s, c01, c11);
        lerp4::<L, S>(t, r0, r1)
    } else {
        let i = L::cvtt(L::floor(L::mul(u, lv.wf)));
        let j = L::cvtt(L::floor(L::mul(v, lv.hf)));
        let (iw, jw) = (wrap::<L, S>(k.wu, k.pow2, i, lv.w), wrap::<L, S>(k.wv, k.pow2, j, lv.h));
        texel::<L, S>(k, L::addi(lv.off, L::muli(jw, lv.stride)), iw, jw, active)
    }
}

/// Lanes whose (u, v) are both finite.
#[inline(always)]
pub(crate) unsafe fn finite<L: Lanes>(u: L::F, v: L::F) -> L::M {
    let inf = L::splat(f32::INFINITY);
    L::and(L::lt(L::abs(u), inf), L::lt(L::abs(v), inf))
}

/// The wrap modes a kernel instance reduces by.
#[inline(always)]
pub(crate) fn wraps<L: Lanes, S: Spec>(k: &K<L>) -> (Wrap, Wrap) {
    if S::RP {
        (Wrap::Repeat, Wrap::Repeat)
    } else {
        (k.wu, k.wv)
    }
}

/// One or two levels at (u, v), in the lanes of `fin`, the second (`lb`, or
/// the level `db` if given) in those of `two`, blended by `frac`; counted.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) unsafe fn levels<L: Lanes, S: Spec>(
    k: &K<L>,
    u: L::F,
    v: L::F,
    fin: L::M,
    la: &Lv<L>,
    lb: &Lv<L>,
    db: Option<L::I>,
    frac: L::F,
    two: L::M,
    cnt: &mut Counts,
) -> [L::F; 4] {
    cnt.l1 += L::bits(fin).count_ones() as u64;
    cnt.l2 += L::bits(two).count_ones() as u64;
    let mut px = recon::<L, S>(k, la, u, v, fin);
    if L::any(two) {
        let lb = match db {
            Some(d) => level::<L, S>(k, d),
            None => *lb,
        };
        let pb = recon::<L, S>(k, &lb, u, v, two);
        let bl = lerp4::<L, S>(frac, px, pb);
        for c in 0..nch(S::A) {
            px[c] = L::sel(two, px[c], bl[c]);
        }
    }
    px
}

/// Brings filtered values to linear, 0 outside `fin`.
#[inline(always)]
pub(crate) unsafe fn finish<L: Lanes, S: Spec>(k: &K<L>, px: &mut [L::F; 4], fin: L::M) {
    for c in 0..nch(S::A) {
        let x = if k.scale[c] == 1.0 { px[c] } else { L::mul(px[c], L::splat(k.scale[c])) };
        px[c] = L::keep(fin, x);
    }
}

/// N samples: finite test, wrap reduction, one or two levels, blend.
/// `lb` (or, if `db` is given, the level `db`) is the second level.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
unsafe fn batch<L: Lanes, S: Spec>(
    k: &K<L>,
    u: L::F,
    v: L::F,
    la: &Lv<L>,
    lb: &Lv<L>,
    db: Option<L::I>,
    frac: L::F,
    two: L::M,
    cnt: &mut Counts,
) -> [L::F; 4] {
    let fin = finite::<L>(u, v);
    // Non-finite lanes read nothing and return 0; give them harmless coordinates.
    let (wu, wv) = wraps::<L, S>(k);
    let u = L::keep(fin, reduce::<L>(wu, u));
    let v = L::keep(fin, reduce::<L>(wv, v));
    let mut px = levels::<L, S>(k, u, v, fin, la, lb, db, frac, L::and(two, fin), cnt);
    finish::<L, S>(k, &mut px, fin);
    px
}

#[cfg(test)]
mod tests {
    use super::super::lanes::{avx2, avx512};
    use super::*;

    /// Lane by lane on `xs` (a multiple of 16 long): `fast_log2` against
    /// `lod::fast_log2`, bit for bit (NaN for NaN).
    fn check<L: Lanes>(xs: &[f32]) {
        for c in xs.chunks(L::N) {
            let pairs: Vec<[f32; 2]> = c.iter().map(|&x| [x, x]).collect();
            let mut got = [0.0f32; 16];
            // SAFETY: the caller checked the CPU; `pairs` and `got` hold N values.
            unsafe {
                let r = fast_log2::<L>(L::load2(pairs.as_ptr()).0);
                L::store([r; 4], got.as_mut_ptr(), 1);
            }
            for (&x, &y) in c.iter().zip(&got) {
                let want = crate::lod::fast_log2(x);
                assert!(want.to_bits() == y.to_bits() || (want.is_nan() && y.is_nan()), "{x:e}: {want} vs {y}");
            }
        }
    }

    #[test]
    fn fast_log2_agrees() {
        let mut xs = vec![0.0, -0.0, 1.0, 0.5, 2.0, 3.0, -1.0, f32::MIN_POSITIVE, 1e-45, 1e-40, f32::MAX];
        xs.extend([f32::INFINITY, f32::NEG_INFINITY, f32::NAN, f32::MIN_POSITIVE * 0.999]);
        let mut s = 0x9e37_79b9u32;
        for i in 0..8000 {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            // Any bit pattern, and (half of them) positive normal numbers near 1.
            xs.push(if i % 2 == 0 { f32::from_bits(s) } else { 1.0 + (s >> 8) as f32 / (1 << 22) as f32 });
        }
        xs.resize(xs.len().next_multiple_of(16), 1.0);
        if avx2::supported() {
            check::<avx2::Avx2>(&xs);
        }
        if avx512::supported() {
            check::<avx512::Avx512>(&xs);
        }
    }
}
