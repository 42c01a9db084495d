//! The lane types: one trait over the vector registers of a backend (8 lanes
//! of AVX2, 16 of AVX-512), so that every kernel in `simd/` is written once
//! (the tiny-skia pattern). Masks are the backend's own (all-ones lanes of a
//! vector for AVX2, a mask register for AVX-512). Every method wraps one or a
//! few intrinsics and is `#[inline(always)]`: a kernel is inlined, whole, into
//! the backend's `#[target_feature]` entry point (`chunk`), which is what
//! compiles it with the backend's instructions.
//!
//! Where the backends differ in more than the width, a method hides it
//! (`level_off`, `rgba16`, `store`) or a constant gates it (`VBMI`: the
//! AVX-512 sRGB decode by byte permutes).

use super::kernel::Spec;
use super::{CostProfile, LodSrc, Plan, Stats};

/// What a chunk returns: its counters, and aniso's per-sample profile.
pub(crate) type Out = (Stats, Option<CostProfile>);

/// Methods of one expression each, one per line: `name(args) -> type = expr;`.
macro_rules! ops {
    ($($name:ident($($a:ident: $t:ty),*) -> $r:ty = $e:expr;)*) => {
        $(#[inline(always)] unsafe fn $name($($a: $t),*) -> $r { $e })*
    };
}

pub(crate) mod avx2;
pub(crate) mod avx512;

/// `name(args) -> type;` declarations, several to a line, for groups of
/// methods of one signature.
macro_rules! sigs {
    ($($($name:ident)* : $args:tt -> $r:ty;)*) => {
        $($(sigs!(@one $name $args $r);)*)*
    };
    (@one $name:ident ($($a:ident: $t:ty),*) $r:ty) => {
        unsafe fn $name($($a: $t),*) -> $r;
    };
}

/// The lanes of one backend. Methods are `unsafe`: the CPU must have the
/// backend's features (checked once by `simd::best`), and pointers must be valid
/// for the lanes a gather or a load reads.
#[allow(clippy::missing_safety_doc)]
pub(crate) trait Lanes: Copy {
    /// Lanes per vector.
    const N: usize;
    /// The sRGB byte-permute decode (`SRGB_VBMI`) exists on this backend.
    const VBMI: bool;
    /// f32 lanes, i32 lanes, a lane mask.
    type F: Copy;
    type I: Copy;
    type M: Copy;
    /// The first texel of each level, held for `level_off`.
    type Offs: Copy;
    /// Per-call constants of the backend's own decoders (see `ext`).
    type Ext: Copy;

    // Arithmetic: `fma` is a b + c rounded once, `muli` the low 32 bits, `cvtt`
    // truncates toward zero; the shifts by a count are immediate shifts (the
    // count is a constant in every kernel), `srlv` shifts lane by lane.
    sigs! {
        add sub mul div min max: (a: Self::F, b: Self::F) -> Self::F;
        sqrt floor ceil abs: (a: Self::F) -> Self::F;
        addi subi muli andi xori ori mini maxi srlv: (a: Self::I, b: Self::I) -> Self::I;
        sll srl sra: (a: Self::I, n: i32) -> Self::I;
        splat: (x: f32) -> Self::F;
        splati: (x: i32) -> Self::I;
        fma: (a: Self::F, b: Self::F, c: Self::F) -> Self::F;
        cvtt to_bits: (a: Self::F) -> Self::I;
        cvt from_bits: (a: Self::I) -> Self::F;
    }
    // Comparisons: ordered (false where either side is NaN) but `unord`
    // (either is NaN). Masks: `andnot` is a and not b, `bits` has bit l set
    // where lane l is. `sel` is b where m, else a; `keep` a where m, else 0.
    sigs! {
        lt le gt ge eq neq unord: (a: Self::F, b: Self::F) -> Self::M;
        lti gti eqi: (a: Self::I, b: Self::I) -> Self::M;
        and or andnot: (a: Self::M, b: Self::M) -> Self::M;
        mask: (all: bool) -> Self::M;
        any: (m: Self::M) -> bool;
        bits: (m: Self::M) -> u32;
        sel: (m: Self::M, a: Self::F, b: Self::F) -> Self::F;
        seli: (m: Self::M, a: Self::I, b: Self::I) -> Self::I;
        keep: (m: Self::M, a: Self::F) -> Self::F;
    }
    // Memory, in the lanes of m (0 elsewhere): `gather_w` the 32-bit words
    // `idx` of `base`, `gather_b` the unaligned words at byte offsets `idx`,
    // `gather_f` the floats `idx`; `lut` looks a table up in every lane.
    sigs! {
        gather_w gather_b: (base: *const i32, idx: Self::I, m: Self::M) -> Self::I;
        gather_f: (base: *const f32, idx: Self::I, m: Self::M) -> Self::F;
        lut: (base: *const f32, idx: Self::I) -> Self::F;
    }

    /// N [f32; 2] pairs as (x of each, y of each).
    unsafe fn load2(p: *const [f32; 2]) -> (Self::F, Self::F);
    /// Write N samples of `c` (1, 3 or 4) channels, exactly N c floats.
    unsafe fn store(px: [Self::F; 4], dst: *mut f32, c: usize);
    /// The lanes as an array (the first N entries).
    unsafe fn lanes(a: Self::I) -> [i32; 16];
    /// The largest lane of m (none: at most 0).
    unsafe fn max_lane(m: Self::M, a: Self::I) -> i32;
    unsafe fn offs(offsets: &[i32]) -> Self::Offs;
    /// `offsets[d]` per lane.
    unsafe fn level_off(o: &Self::Offs, offsets: *const i32, d: Self::I) -> Self::I;
    /// The constants of the backend's decoders for texel format `f`, decode `d`.
    unsafe fn ext(f: u8, d: u8) -> Self::Ext;
    /// RGBA16 texels `idx` (8 bytes each) in the lanes of m: the four 16-bit codes.
    unsafe fn rgba16(e: &Self::Ext, data: *const i32, idx: Self::I, m: Self::M) -> [Self::I; 4];
    /// `SRGB_VBMI`: the colour channels of RGBA8 words as 23-bit fixed point.
    unsafe fn srgb_vbmi(_e: &Self::Ext, _t: Self::I) -> [Self::F; 3] {
        unreachable!("no VBMI decode on this backend")
    }
    /// `kernel::entry::<Self, S>`, compiled with the backend's features.
    unsafe fn chunk<S: Spec>(p: &Plan<'_>, uv: &[[f32; 2]], lod: LodSrc<'_>, out: &mut [f32]) -> Out;
}
