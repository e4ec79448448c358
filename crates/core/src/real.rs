//! The number-type abstraction every formula in jungck is written against.
//!
//! MPFR values are heap-allocated and carry their own precision, so they are not `Copy`, and
//! allocating a temporary per operation would dominate the cost of an iteration. The trait is
//! therefore built around *in-place* and *three-address* operations (`self = a · b`) that the
//! caller provides storage for, plus an explicit context (`Ctx`) that says how to create new
//! values: nothing for the machine floats, the precision in bits for MPFR. Written this way, the
//! same generic code compiles to plain register arithmetic for `f64` and to allocation-free
//! `mpfr_*` calls for MPFR.

use crate::decimal::Decimal;
use std::fmt::Debug;

/// A real number type that one implementation of each formula can be written against.
///
/// Rounding is whatever the type does natively (round-to-nearest for all types shipped here).
/// Operands of the three-address forms (`assign_*`) must not alias `self`; Rust's borrow rules
/// already guarantee that.
pub trait Real: Clone + PartialOrd + Debug + Send + Sync + 'static {
    /// What it takes to create a value: `()` for machine floats, the precision for MPFR.
    type Ctx: Clone + Debug + Send + Sync;

    /// Significand bits of values created with `ctx`.
    fn precision(ctx: &Self::Ctx) -> u32;
    /// The context this value was created with.
    fn ctx(&self) -> Self::Ctx;
    /// Short name of the type for reports (`f32`, `f64`, `mpfr`).
    fn type_name() -> &'static str;

    /// The value nearest to `v`.
    fn from_f64(v: f64, ctx: &Self::Ctx) -> Self;
    /// The value nearest to the exact decimal `d` (correctly rounded, never via `f64` for types
    /// wider than `f64`).
    fn from_decimal(d: &Decimal, ctx: &Self::Ctx) -> Self;
    /// Nearest `f64` (saturating to ±∞ or 0 outside its range).
    fn to_f64(&self) -> f64;
    /// Scientific notation with `digits` significant digits, `d.ddde±x`, correctly rounded.
    fn to_sci(&self, digits: usize) -> String;

    fn zero(ctx: &Self::Ctx) -> Self {
        Self::from_f64(0.0, ctx)
    }
    fn one(ctx: &Self::Ctx) -> Self {
        Self::from_f64(1.0, ctx)
    }

    /// `self = a`, reusing `self`'s storage.
    fn set(&mut self, a: &Self);
    fn add_assign(&mut self, a: &Self);
    fn sub_assign(&mut self, a: &Self);
    fn mul_assign(&mut self, a: &Self);
    fn div_assign(&mut self, a: &Self);
    fn neg_assign(&mut self);
    /// `self = 2·self` (exact).
    fn mul2_assign(&mut self);
    /// `self = |self|`.
    fn abs_assign(&mut self);
    /// `self = √self`.
    fn sqrt_assign(&mut self);
    /// `self = a + b`.
    fn assign_add(&mut self, a: &Self, b: &Self);
    /// `self = a − b`.
    fn assign_sub(&mut self, a: &Self, b: &Self);
    /// `self = a · b`.
    fn assign_mul(&mut self, a: &Self, b: &Self);
    /// `self += a · b` (fused where the type does that natively, MPFR; two roundings for machine
    /// floats so that no slow software `fma` is called on targets without the instruction).
    fn add_mul(&mut self, a: &Self, b: &Self);
    /// `self −= a · b`.
    fn sub_mul(&mut self, a: &Self, b: &Self);

    /// `self = max(self, a)` (elementwise for vector types, so escape radii that depend on a
    /// per-pixel `c` stay per pixel).
    #[inline(always)]
    fn max_assign(&mut self, a: &Self) {
        if *a > *self {
            self.set(a);
        }
    }

    fn is_finite(&self) -> bool;
    fn is_zero(&self) -> bool;
    fn is_sign_negative(&self) -> bool;
}

/// Significant decimal digits needed to print every bit of a `bits`-bit significand so that the
/// printed string reads back to the same value: `⌈bits·log10 2⌉ + 1` (17 for `f64`, 9 for `f32`).
pub fn digits_for_bits(bits: u32) -> usize {
    (f64::from(bits) * std::f64::consts::LOG10_2).ceil() as usize + 1
}

/// Bits that hold `digits` significant decimal digits: `⌈digits·log2 10⌉`.
pub fn bits_for_digits(digits: u32) -> u32 {
    (f64::from(digits) * std::f64::consts::LOG2_10).ceil() as u32
}

macro_rules! machine_float {
    ($t:ty, $bits:expr, $name:literal) => {
        impl Real for $t {
            type Ctx = ();

            fn precision(_: &()) -> u32 {
                $bits
            }
            fn ctx(&self) {}
            fn type_name() -> &'static str {
                $name
            }
            #[inline(always)]
            fn from_f64(v: f64, _: &()) -> Self {
                v as $t
            }
            fn from_decimal(d: &Decimal, _: &()) -> Self {
                // Rust's float parser rounds correctly for mantissas of any length.
                d.canonical()
                    .parse::<$t>()
                    .expect("a validated decimal always parses")
            }
            #[inline(always)]
            fn to_f64(&self) -> f64 {
                *self as f64
            }
            fn to_sci(&self, digits: usize) -> String {
                crate::decimal::normalize_sci(&format!("{:.*e}", digits.max(1) - 1, self))
            }
            #[inline(always)]
            fn set(&mut self, a: &Self) {
                *self = *a;
            }
            #[inline(always)]
            fn add_assign(&mut self, a: &Self) {
                *self += *a;
            }
            #[inline(always)]
            fn sub_assign(&mut self, a: &Self) {
                *self -= *a;
            }
            #[inline(always)]
            fn mul_assign(&mut self, a: &Self) {
                *self *= *a;
            }
            #[inline(always)]
            fn div_assign(&mut self, a: &Self) {
                *self /= *a;
            }
            #[inline(always)]
            fn neg_assign(&mut self) {
                *self = -*self;
            }
            #[inline(always)]
            fn mul2_assign(&mut self) {
                *self += *self;
            }
            #[inline(always)]
            fn abs_assign(&mut self) {
                *self = self.abs();
            }
            #[inline(always)]
            fn sqrt_assign(&mut self) {
                *self = self.sqrt();
            }
            #[inline(always)]
            fn assign_add(&mut self, a: &Self, b: &Self) {
                *self = *a + *b;
            }
            #[inline(always)]
            fn assign_sub(&mut self, a: &Self, b: &Self) {
                *self = *a - *b;
            }
            #[inline(always)]
            fn assign_mul(&mut self, a: &Self, b: &Self) {
                *self = *a * *b;
            }
            #[inline(always)]
            fn add_mul(&mut self, a: &Self, b: &Self) {
                *self += *a * *b;
            }
            #[inline(always)]
            fn sub_mul(&mut self, a: &Self, b: &Self) {
                *self -= *a * *b;
            }
            #[inline(always)]
            fn is_finite(&self) -> bool {
                <$t>::is_finite(*self)
            }
            #[inline(always)]
            fn is_zero(&self) -> bool {
                *self == 0.0
            }
            #[inline(always)]
            fn is_sign_negative(&self) -> bool {
                <$t>::is_sign_negative(*self)
            }
        }
    };
}

machine_float!(f32, 24, "f32");
machine_float!(f64, 53, "f64");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn digit_counts_match_the_usual_round_trip_rules() {
        assert_eq!(digits_for_bits(53), 17);
        assert_eq!(digits_for_bits(24), 9);
        assert_eq!(bits_for_digits(1000), 3322);
    }

    #[test]
    fn decimal_conversion_is_correctly_rounded() {
        let d: Decimal = "0.1".parse().unwrap();
        assert_eq!(f64::from_decimal(&d, &()), 0.1);
        assert_eq!(f32::from_decimal(&d, &()), 0.1f32);
        // A halfway case that a naive digit-by-digit parse gets wrong.
        let d: Decimal = "9007199254740993".parse().unwrap();
        assert_eq!(f64::from_decimal(&d, &()), 9007199254740992.0);
    }

    #[test]
    fn scientific_output_has_the_requested_digits() {
        assert_eq!((-0.3125f64).to_sci(5), "-3.1250e-1");
        assert_eq!(0.0f64.to_sci(3), "0.00e0");
        assert_eq!(12345.0f32.to_sci(2), "1.2e4");
    }
}
