//! Level of detail: the lecture's item 7 and the GL 4.6 rule (section 8.14).
//!
//! Derivatives come in normalised units per pixel and are scaled by the
//! level-0 size to texels; rho = max(|(du/dx, dv/dx)|, |(du/dy, dv/dy)|);
//! lambda = log2(rho) + bias, clamped to [min_lod, max_lod].

use crate::filter::MipMode;

/// lambda before bias and clamps: log2 of rho in texels, taken as
/// 0.5 log2(rho^2) so that no square root is needed. rho = 0 gives -inf.
#[inline(always)]
#[must_use]
pub fn lambda_base(duv_dx: [f32; 2], duv_dy: [f32; 2], width: f32, height: f32) -> f32 {
    let (ax, ay) = (duv_dx[0] * width, duv_dx[1] * height);
    let (bx, by) = (duv_dy[0] * width, duv_dy[1] * height);
    let px2 = ax * ax + ay * ay;
    let py2 = bx * bx + by * by;
    // NaN in either derivative must stay NaN (f32::max would drop it).
    let m = if px2.is_nan() || py2.is_nan() { f32::NAN } else { px2.max(py2) };
    0.5 * fast_log2(m)
}

/// Coefficients of 2/ln2 * atanh(s)/s = sum 2/((2k+1) ln 2) s^2k, k = 0..3.
pub(crate) const LOG2_C: [f32; 4] = [
    (2.0 / std::f64::consts::LN_2) as f32,
    (2.0 / (3.0 * std::f64::consts::LN_2)) as f32,
    (2.0 / (5.0 * std::f64::consts::LN_2)) as f32,
    (2.0 / (7.0 * std::f64::consts::LN_2)) as f32,
];

/// log2 for the level of detail, without a libm call: x = 2^e m with m in
/// [sqrt(1/2), sqrt(2)), log2 m = 2/ln2 atanh(s), s = (m-1)/(m+1), |s| <= 0.172,
/// by four terms of the series. Within 2e-7 of the exact log2 for x in [1/2, 4)
/// and within one f32 ulp of the result elsewhere, exact at powers of two; 0 gives -inf, +inf gives +inf, NaN and negatives NaN.
///
/// The SIMD kernels (crate::simd) evaluate exactly these IEEE operations in
/// this order (no fused multiply-add), so both backends choose identical
/// levels and blend weights. Keep the two in step when changing this.
#[inline(always)]
#[must_use]
pub fn fast_log2(x: f32) -> f32 {
    if x.is_nan() || x < 0.0 {
        return f32::NAN;
    }
    if x == 0.0 {
        return f32::NEG_INFINITY;
    }
    if x == f32::INFINITY {
        return f32::INFINITY;
    }
    // Subnormals: scale into the normal range first.
    let (xs, adj) = if x < f32::MIN_POSITIVE { (x * 8388608.0, 23) } else { (x, 0) };
    let bits = xs.to_bits() as i32;
    let e = (bits - 0x3f35_04f3) >> 23;
    let m = f32::from_bits((bits - (e << 23)) as u32);
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    let p = LOG2_C[0] + s2 * (LOG2_C[1] + s2 * (LOG2_C[2] + s2 * LOG2_C[3]));
    (e - adj) as f32 + s * p
}

/// Bias and clamps applied to a base lambda (GL: lambda' = lambda_base + bias,
/// then clamp to [min_lod, max_lod]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LodParams {
    pub lod_bias: f32,
    pub min_lod: f32,
    pub max_lod: f32,
}

impl Default for LodParams {
    fn default() -> Self {
        LodParams { lod_bias: 0.0, min_lod: f32::NEG_INFINITY, max_lod: f32::INFINITY }
    }
}

impl LodParams {
    #[inline(always)]
    pub fn apply(&self, base: f32) -> f32 {
        // max/min (not clamp) so that a NaN base stays NaN and is handled by the caller.
        let l = base + self.lod_bias;
        if l.is_nan() {
            l
        } else {
            l.max(self.min_lod).min(self.max_lod)
        }
    }
}

/// The levels a sample reads, from lambda and the filter's mip mode.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LevelChoice {
    /// lambda <= 0 (or NaN): the magnification filter on level 0.
    Magnify,
    /// One level, minifying.
    One(u32),
    /// Levels d1 and d1 + 1, blended by `frac` in (0, 1).
    Two(u32, f32),
}

/// GL 4.6 section 8.14.3, with level_base = 0 and q = `max_level`:
/// * MIPMAP_NEAREST: d = 0 if lambda <= 1/2, else ceil(lambda + 1/2) - 1, clamped to q;
/// * MIPMAP_LINEAR: d1 = floor(lambda), d2 = d1 + 1, both clamped to q, blended by frac(lambda).
///
/// Magnification is lambda <= 0 (c = 0: every named filter magnifies with its own
/// reconstruction). A blend weight of exactly 0 reads one level only.
#[inline(always)]
#[must_use]
pub fn choose_levels(lambda: f32, mode: MipMode, max_level: u32) -> LevelChoice {
    if !(lambda > 0.0) {
        return LevelChoice::Magnify;
    }
    let q = max_level as f32;
    match mode {
        MipMode::None => LevelChoice::One(0),
        MipMode::Nearest => {
            if lambda <= 0.5 {
                LevelChoice::One(0)
            } else if lambda > q + 0.5 {
                LevelChoice::One(max_level)
            } else {
                LevelChoice::One(((lambda + 0.5).ceil() - 1.0) as u32)
            }
        }
        MipMode::Linear => {
            if lambda >= q {
                LevelChoice::One(max_level)
            } else {
                let d1 = lambda.floor();
                let frac = lambda - d1;
                if frac == 0.0 {
                    LevelChoice::One(d1 as u32)
                } else {
                    LevelChoice::Two(d1 as u32, frac)
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rho_is_the_longer_derivative_in_texels() {
        // 256x128 texture; d/dx = (1/256, 0) -> 1 texel; d/dy = (0, 4/128) -> 4 texels.
        let l = lambda_base([1.0 / 256.0, 0.0], [0.0, 4.0 / 128.0], 256.0, 128.0);
        assert!((l - 2.0).abs() < 1e-6);
        // Lecture's example: du/dx = 3, dv/dx = 4 texels -> L = 5 -> D = log2 5.
        let l = lambda_base([3.0 / 64.0, 4.0 / 64.0], [1.0 / 64.0, 0.0], 64.0, 64.0);
        assert!((l - 5f32.log2()).abs() < 1e-6);
        assert_eq!(lambda_base([0.0; 2], [0.0; 2], 8.0, 8.0), f32::NEG_INFINITY);
        assert!(lambda_base([f32::NAN, 0.0], [0.0; 2], 8.0, 8.0).is_nan());
    }

    #[test]
    fn fast_log2_is_close_to_exact() {
        assert_eq!(fast_log2(0.0), f32::NEG_INFINITY);
        assert_eq!(fast_log2(f32::INFINITY), f32::INFINITY);
        assert!(fast_log2(f32::NAN).is_nan() && fast_log2(-1.0).is_nan());
        for k in -149..128 {
            let x = (2.0f64).powi(k) as f32;
            assert_eq!(fast_log2(x), k as f32, "2^{k}");
        }
        // Every 97th float from the smallest subnormal to the largest finite value:
        // within 1e-6 where |log2 x| <= 16, and beyond that within about one f32
        // ulp of the result (< 1e-5 up to log2 x = 128).
        let (mut worst_lod, mut worst) = (0.0f64, 0.0f64);
        let mut b = 1u32;
        while b < f32::MAX.to_bits() {
            let x = f32::from_bits(b);
            let exact = (x as f64).log2();
            let d = (fast_log2(x) as f64 - exact).abs();
            worst = worst.max(d);
            if exact.abs() <= 16.0 {
                worst_lod = worst_lod.max(d);
            }
            b += 97;
        }
        assert!(worst_lod < 1e-6, "worst error {worst_lod} for |log2 x| <= 16");
        assert!(worst < 1e-5, "worst error {worst}");
    }

    #[test]
    fn bias_and_clamps() {
        let p = LodParams { lod_bias: 0.5, min_lod: 1.0, max_lod: 3.0 };
        assert_eq!(p.apply(0.0), 1.0);
        assert_eq!(p.apply(2.0), 2.5);
        assert_eq!(p.apply(10.0), 3.0);
        assert_eq!(p.apply(f32::NEG_INFINITY), 1.0);
        assert!(p.apply(f32::NAN).is_nan());
        assert_eq!(LodParams { lod_bias: -1.0, ..Default::default() }.apply(1.5), 0.5);
    }

    #[test]
    fn level_choice_follows_gl() {
        use LevelChoice::*;
        let n = MipMode::Nearest;
        assert_eq!(choose_levels(0.0, n, 5), Magnify);
        assert_eq!(choose_levels(-3.0, n, 5), Magnify);
        assert_eq!(choose_levels(f32::NAN, n, 5), Magnify);
        assert_eq!(choose_levels(0.3, n, 5), One(0));
        assert_eq!(choose_levels(0.5, n, 5), One(0));
        assert_eq!(choose_levels(0.51, n, 5), One(1));
        assert_eq!(choose_levels(1.5, n, 5), One(1)); // ceil(2.0) - 1
        assert_eq!(choose_levels(1.51, n, 5), One(2));
        assert_eq!(choose_levels(5.4, n, 5), One(5));
        assert_eq!(choose_levels(9.0, n, 5), One(5));
        let l = MipMode::Linear;
        assert_eq!(choose_levels(0.25, l, 5), Two(0, 0.25));
        assert_eq!(choose_levels(2.0, l, 5), One(2));
        assert_eq!(choose_levels(2.75, l, 5), Two(2, 0.75));
        assert_eq!(choose_levels(4.5, l, 5), Two(4, 0.5));
        assert_eq!(choose_levels(5.0, l, 5), One(5));
        assert_eq!(choose_levels(f32::INFINITY, l, 5), One(5));
        assert_eq!(choose_levels(0.7, l, 0), One(0));
        assert_eq!(choose_levels(3.0, MipMode::None, 5), One(0));
    }
}
