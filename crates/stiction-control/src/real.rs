//! The scalar trait: the few operations a control step needs, implemented for `f32` and `f64`
//! (the elementary functions by `libm`, which has no `std` dependency).

use core::ops::{Add, Div, Mul, Neg, Sub};

/// A real scalar (`f32` or `f64`). Only what a step needs: field operations, comparison, `abs`,
/// `is_finite`, conversions from/to `f64` (used when coefficients are designed in `f64`), and the
/// few elementary functions of the friction models (`exp`, `ln`, `powf`, `sqrt`, `sin`).
pub trait Real:
    Copy
    + Default
    + PartialOrd
    + core::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Additive identity.
    const ZERO: Self;
    /// Multiplicative identity.
    const ONE: Self;
    /// Machine epsilon (distance from 1 to the next representable value).
    const EPSILON: Self;
    /// Conversion from `f64` (rounds to nearest for `f32`).
    fn from_f64(x: f64) -> Self;
    /// Conversion to `f64` (exact for both types).
    fn to_f64(self) -> f64;
    /// `true` unless NaN or infinite.
    fn is_finite(self) -> bool;
    /// Absolute value.
    fn abs(self) -> Self;
    /// `e^x`.
    fn exp(self) -> Self;
    /// Natural logarithm (NaN for negative arguments).
    fn ln(self) -> Self;
    /// `self^e`.
    fn powf(self, e: Self) -> Self;
    /// Square root (NaN for negative arguments).
    fn sqrt(self) -> Self;
    /// Sine of `self` radians.
    fn sin(self) -> Self;
}

macro_rules! impl_real {
    ($t:ty, $exp:path, $ln:path, $pow:path, $sqrt:path, $sin:path) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const EPSILON: Self = <$t>::EPSILON;
            #[inline(always)]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline(always)]
            fn to_f64(self) -> f64 {
                self as f64
            }
            #[inline(always)]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline(always)]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline(always)]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline(always)]
            fn ln(self) -> Self {
                $ln(self)
            }
            #[inline(always)]
            fn powf(self, e: Self) -> Self {
                $pow(self, e)
            }
            #[inline(always)]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline(always)]
            fn sin(self) -> Self {
                $sin(self)
            }
        }
    };
}

impl_real!(
    f32,
    libm::expf,
    libm::logf,
    libm::powf,
    libm::sqrtf,
    libm::sinf
);
impl_real!(f64, libm::exp, libm::log, libm::pow, libm::sqrt, libm::sin);
