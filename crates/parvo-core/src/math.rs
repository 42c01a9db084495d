//! Numeric primitives shared by every layer: IEEE floor and ceil without
//! libm calls (the baseline x86-64 target has no SSE4.1 `roundss`).

/// IEEE floor for one float type: `$big` is the smallest magnitude at which
/// every value is an integer (2^23 for f32, 2^52 for f64), `$int` an integer
/// type wide enough below it.
macro_rules! ieee_floor {
    ($(#[$doc:meta])* $name:ident, $t:ty, $int:ty, $big:expr) => {
        $(#[$doc])*
        #[inline(always)]
        pub(crate) fn $name(x: $t) -> $t {
            if x.abs() < $big {
                let i = x as $int as $t;
                let r = if i > x { i - 1.0 } else { i };
                if r == 0.0 {
                    r.copysign(x)
                } else {
                    r
                }
            } else {
                // |x| >= $big is an integer already (or NaN / infinite).
                x
            }
        }
    };
}

ieee_floor!(
    /// floor(x) for f32, bit for bit IEEE floor (signed zeros, NaN, infinities
    /// included), without the libm call that the baseline x86-64 target makes
    /// for `f32::floor` (no SSE4.1 `roundss`).
    floor_f32, f32, i32, 8388608.0
);
ieee_floor!(
    /// floor(x) for f64 (see [`floor_f32`]).
    floor_f64, f64, i64, 4503599627370496.0
);

/// ceil(x) for f64 (see [`floor_f32`]).
#[inline(always)]
pub(crate) fn ceil_f64(x: f64) -> f64 {
    -floor_f64(-x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fast_floor_is_ieee_floor() {
        let mut v: Vec<f32> = vec![0.0, -0.0, 0.5, -0.5, 1.0, -1.0, 8388607.5, -8388607.5, 8388608.0, 1e30, -1e30];
        v.extend([f32::INFINITY, f32::NEG_INFINITY, f32::MIN_POSITIVE, -f32::MIN_POSITIVE, 2.9999998, -2.9999998]);
        let mut b = 1u32;
        while b < f32::INFINITY.to_bits() {
            v.push(f32::from_bits(b));
            v.push(-f32::from_bits(b));
            b += 7919;
        }
        for x in v {
            assert_eq!(floor_f32(x).to_bits(), x.floor().to_bits(), "{x}");
            let d = x as f64 * 1.000000119;
            assert_eq!(floor_f64(d).to_bits(), d.floor().to_bits(), "{d}");
            assert_eq!(ceil_f64(d).to_bits(), d.ceil().to_bits(), "{d}");
        }
        assert!(floor_f32(f32::NAN).is_nan() && floor_f64(f64::NAN).is_nan());
    }
}
