//! The scalar type of a controller: `f32` or `f64`, with elementary functions through `libm`
//! so that the same code builds without `std`.

use core::fmt::Debug;
use core::ops::{Add, AddAssign, Div, DivAssign, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real scalar, implemented for `f32` and `f64`.
///
/// Every function goes through `libm`, so results are the same with and without `std` and on
/// every target. Nothing here panics; non-finite arguments propagate as IEEE 754 says.
pub trait Float:
    Copy
    + Debug
    + Default
    + PartialEq
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + DivAssign
    + Send
    + Sync
    + 'static
{
    /// 0
    const ZERO: Self;
    /// 1
    const ONE: Self;
    /// 2
    const TWO: Self;
    /// ½
    const HALF: Self;
    /// Machine epsilon.
    const EPSILON: Self;
    /// Largest finite value.
    const MAX: Self;
    /// Smallest positive normal value.
    const MIN_POSITIVE: Self;
    /// +∞
    const INFINITY: Self;
    /// NaN
    const NAN: Self;

    /// Converts from `f64`, rounding to nearest.
    fn from_f64(x: f64) -> Self;
    /// Converts to `f64` exactly.
    fn to_f64(self) -> f64;
    /// `true` when neither NaN nor ±∞.
    fn is_finite(self) -> bool;
    /// `true` when NaN.
    fn is_nan(self) -> bool;
    /// `true` for a finite number greater than zero (not NaN, ±∞, ±0 or negative): what the
    /// generated controllers require of their gains. `f32`/`f64` test the bits with one
    /// integer comparison (the positive finite non-zero values are the bit patterns
    /// `1..=MAX.to_bits()`).
    fn is_finite_positive(self) -> bool {
        self > Self::ZERO && self < Self::INFINITY
    }
    /// |x|
    fn abs(self) -> Self;
    /// sign(x) ∈ {−1, 0, 1}, with sign(0) = 0 (the set-valued sign's selection used in
    /// sliding-mode control); NaN gives NaN.
    fn sign(self) -> Self {
        if self > Self::ZERO {
            Self::ONE
        } else if self < Self::ZERO {
            -Self::ONE
        } else {
            self
        }
    }
    /// √x
    fn sqrt(self) -> Self;
    /// sin x
    fn sin(self) -> Self;
    /// cos x
    fn cos(self) -> Self;
    /// tan x
    fn tan(self) -> Self;
    /// eˣ
    fn exp(self) -> Self;
    /// eˣ − 1, accurate for small x (the default `exp(x) − 1` loses digits; `f32` and `f64`
    /// use `libm::expm1`).
    fn exp_m1(self) -> Self {
        self.exp() - Self::ONE
    }
    /// ln x
    fn ln(self) -> Self;
    /// tanh x
    fn tanh(self) -> Self;
    /// atan x
    fn atan(self) -> Self;
    /// atan2(self, x)
    fn atan2(self, x: Self) -> Self;
    /// selfᵉ for a real exponent.
    fn powf(self, e: Self) -> Self;
    /// The larger of two values; if one is NaN, the other.
    fn max(self, other: Self) -> Self;
    /// The smaller of two values; if one is NaN, the other.
    fn min(self, other: Self) -> Self;
    /// Fused or unfused `self * a + b`.
    fn mul_add(self, a: Self, b: Self) -> Self {
        self * a + b
    }
    /// |x|ᵃ · sign(x), the signed power used by super-twisting and terminal surfaces
    /// (`⌈x⌋ᵃ` in Levant's notation). Zero at zero for every a > 0.
    fn signed_pow(self, a: Self) -> Self {
        if self == Self::ZERO {
            Self::ZERO
        } else {
            self.abs().powf(a) * self.sign()
        }
    }
    /// Saturation: x clamped to [−1, 1]; NaN stays NaN.
    fn sat(self) -> Self {
        if self > Self::ONE {
            Self::ONE
        } else if self < -Self::ONE {
            -Self::ONE
        } else {
            self
        }
    }
    /// x clamped to [lo, hi] (no panic when lo > hi: the result is then `hi`).
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        let y = if self < lo { lo } else { self };
        if y > hi { hi } else { y }
    }
}

macro_rules! impl_float {
    ($t:ty, $sqrt:ident, $sin:ident, $cos:ident, $tan:ident, $exp:ident, $expm1:ident,
     $ln:ident, $tanh:ident, $atan:ident, $atan2:ident, $pow:ident, $fmax:ident, $fmin:ident,
     $fabs:ident) => {
        impl Float for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TWO: Self = 2.0;
            const HALF: Self = 0.5;
            const EPSILON: Self = <$t>::EPSILON;
            const MAX: Self = <$t>::MAX;
            const MIN_POSITIVE: Self = <$t>::MIN_POSITIVE;
            const INFINITY: Self = <$t>::INFINITY;
            const NAN: Self = <$t>::NAN;
            #[inline]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn is_finite_positive(self) -> bool {
                self.to_bits().wrapping_sub(1) < <$t>::MAX.to_bits()
            }
            #[inline]
            fn is_nan(self) -> bool {
                <$t>::is_nan(self)
            }
            #[inline]
            fn abs(self) -> Self {
                libm::$fabs(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                libm::$sqrt(self)
            }
            #[inline]
            fn sin(self) -> Self {
                libm::$sin(self)
            }
            #[inline]
            fn cos(self) -> Self {
                libm::$cos(self)
            }
            #[inline]
            fn tan(self) -> Self {
                libm::$tan(self)
            }
            #[inline]
            fn exp(self) -> Self {
                libm::$exp(self)
            }
            #[inline]
            fn exp_m1(self) -> Self {
                libm::$expm1(self)
            }
            #[inline]
            fn ln(self) -> Self {
                libm::$ln(self)
            }
            #[inline]
            fn tanh(self) -> Self {
                libm::$tanh(self)
            }
            #[inline]
            fn atan(self) -> Self {
                libm::$atan(self)
            }
            #[inline]
            fn atan2(self, x: Self) -> Self {
                libm::$atan2(self, x)
            }
            #[inline]
            fn powf(self, e: Self) -> Self {
                libm::$pow(self, e)
            }
            #[inline]
            fn max(self, other: Self) -> Self {
                libm::$fmax(self, other)
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                libm::$fmin(self, other)
            }
        }
    };
}

impl_float!(
    f64, sqrt, sin, cos, tan, exp, expm1, log, tanh, atan, atan2, pow, fmax, fmin, fabs
);
impl_float!(
    f32, sqrtf, sinf, cosf, tanf, expf, expm1f, logf, tanhf, atanf, atan2f, powf, fmaxf, fminf,
    fabsf
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sign_is_zero_at_zero_and_nan_propagates() {
        assert_eq!(0.0f64.sign(), 0.0);
        assert_eq!((-3.0f64).sign(), -1.0);
        assert_eq!(2.0f32.sign(), 1.0);
        assert!(f64::NAN.sign().is_nan());
    }

    #[test]
    fn signed_pow_matches_definition() {
        assert!(((-4.0f64).signed_pow(0.5) + 2.0).abs() < 1e-15);
        assert!((9.0f64.signed_pow(0.5) - 3.0).abs() < 1e-15);
        assert_eq!(0.0f64.signed_pow(0.5), 0.0);
    }

    #[test]
    fn clamp_to_never_panics_on_inverted_bounds() {
        assert_eq!(5.0f64.clamp_to(1.0, -1.0), -1.0);
        assert_eq!(0.5f64.clamp_to(-1.0, 1.0), 0.5);
        assert_eq!(3.0f64.sat(), 1.0);
    }
}
