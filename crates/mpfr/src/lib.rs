//! MPFR numbers for jungck: [`Mpfr`], a [`Real`] over `rug::Float`, so that every formula of
//! `jungck-core` runs at any precision without a second implementation.
//!
//! This is the only crate of the workspace that depends on rug (see `docs/ARCHITECTURE.md`).
//! Loops never use `rug::Complex` (MPC costs 2–3× more than pairs of floats in place) nor
//! `pow` (15–250× slower than binary powering for small integer exponents); the generic core
//! already avoids both.

pub mod points;
pub mod polar;
pub mod reference;
pub mod roots;

use jungck_core::decimal::{Decimal, normalize_sci};
use jungck_core::real::Real;
use rug::Assign;
use rug::Float;
use rug::float::Round;
use rug::ops::NegAssign;
use std::cmp::Ordering;

/// Smallest precision accepted from users, in bits.
pub const MIN_PRECISION: u32 = 2;
/// Largest precision accepted from users, in bits (about ten million decimal digits; one number
/// then takes 4 MiB).
pub const MAX_PRECISION: u32 = 1 << 25;

/// Why a precision was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid precision = {0} bits: must be between {MIN_PRECISION} and {MAX_PRECISION}")]
pub struct PrecisionError(pub u64);

/// Checks a user-supplied precision.
pub fn check_precision(bits: u64) -> Result<u32, PrecisionError> {
    if (u64::from(MIN_PRECISION)..=u64::from(MAX_PRECISION)).contains(&bits) {
        Ok(bits as u32)
    } else {
        Err(PrecisionError(bits))
    }
}

/// A multiple-precision real: a `rug::Float` whose precision is its context.
#[derive(Clone, Debug, PartialEq)]
pub struct Mpfr(pub Float);

impl PartialOrd for Mpfr {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        self.0.partial_cmp(&other.0)
    }
}

impl Mpfr {
    pub fn with_prec(bits: u32) -> Self {
        Mpfr(Float::new(bits))
    }
}

impl Real for Mpfr {
    /// Precision in bits.
    type Ctx = u32;

    fn precision(ctx: &u32) -> u32 {
        *ctx
    }
    fn ctx(&self) -> u32 {
        self.0.prec()
    }
    fn type_name() -> &'static str {
        "mpfr"
    }
    fn from_f64(v: f64, ctx: &u32) -> Self {
        Mpfr(Float::with_val(*ctx, v))
    }
    fn from_decimal(d: &Decimal, ctx: &u32) -> Self {
        let parsed = Float::parse(d.canonical()).expect("a validated decimal always parses");
        Mpfr(Float::with_val_round(*ctx, parsed, Round::Nearest).0)
    }
    fn to_f64(&self) -> f64 {
        self.0.to_f64()
    }
    fn to_sci(&self, digits: usize) -> String {
        if self.0.is_zero() {
            // MPFR prints zero without an exponent; keep the common shape.
            let sign = if self.0.is_sign_negative() { "-" } else { "" };
            let frac = if digits > 1 {
                format!(".{}", "0".repeat(digits - 1))
            } else {
                String::new()
            };
            return format!("{sign}0{frac}e0");
        }
        normalize_sci(&self.0.to_string_radix(10, Some(digits.max(1))))
    }
    fn set(&mut self, a: &Self) {
        self.0.assign(&a.0);
    }
    fn add_assign(&mut self, a: &Self) {
        self.0 += &a.0;
    }
    fn sub_assign(&mut self, a: &Self) {
        self.0 -= &a.0;
    }
    fn mul_assign(&mut self, a: &Self) {
        self.0 *= &a.0;
    }
    fn div_assign(&mut self, a: &Self) {
        self.0 /= &a.0;
    }
    fn neg_assign(&mut self) {
        self.0.neg_assign();
    }
    fn mul2_assign(&mut self) {
        self.0 <<= 1u32;
    }
    fn abs_assign(&mut self) {
        self.0.abs_mut();
    }
    fn sqrt_assign(&mut self) {
        self.0.sqrt_mut();
    }
    fn assign_add(&mut self, a: &Self, b: &Self) {
        self.0.assign(&a.0 + &b.0);
    }
    fn assign_sub(&mut self, a: &Self, b: &Self) {
        self.0.assign(&a.0 - &b.0);
    }
    fn assign_mul(&mut self, a: &Self, b: &Self) {
        self.0.assign(&a.0 * &b.0);
    }
    fn add_mul(&mut self, a: &Self, b: &Self) {
        self.0 += &a.0 * &b.0;
    }
    fn sub_mul(&mut self, a: &Self, b: &Self) {
        self.0 -= &a.0 * &b.0;
    }
    fn is_finite(&self) -> bool {
        self.0.is_finite()
    }
    fn is_zero(&self) -> bool {
        self.0.is_zero()
    }
    fn is_sign_negative(&self) -> bool {
        self.0.is_sign_negative()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use jungck_core::Cx;

    #[test]
    fn decimals_are_parsed_exactly_not_via_f64() {
        let d: Decimal = "0.1000000000000000000000000000000000000001"
            .parse()
            .unwrap();
        let x = Mpfr::from_decimal(&d, &256);
        let mut y = x.clone();
        y.sub_assign(&Mpfr::from_f64(0.1, &256));
        // The f64 nearest 0.1 differs by ~5.5e-18; the 256-bit value keeps the 1e-40 digit.
        assert!(y.0.to_f64().abs() > 1e-18);
        assert_eq!(x.to_sci(40), "1.000000000000000000000000000000000000001e-1");
    }

    #[test]
    fn scientific_output_shape_matches_the_machine_floats() {
        let x = Mpfr::from_f64(-0.3125, &53);
        assert_eq!(x.to_sci(5), (-0.3125f64).to_sci(5));
        assert_eq!(Mpfr::zero(&100).to_sci(3), 0.0f64.to_sci(3));
        assert_eq!(Mpfr::from_f64(12345.0, &53).to_sci(2), "1.2e4");
    }

    #[test]
    fn complex_power_at_high_precision() {
        // (1+i)^8 = 16 exactly.
        let z = Cx::<Mpfr>::from_f64(1.0, 1.0, &500);
        let mut p = Cx::zero(&500);
        p.assign_powi(&z, 8, &mut jungck_core::complex::Scratch::new(&500));
        assert_eq!(p.to_f64(), (16.0, 0.0));
    }

    #[test]
    fn precision_limits() {
        assert!(check_precision(0).is_err());
        assert!(check_precision(1).is_err());
        assert_eq!(check_precision(53), Ok(53));
        assert!(check_precision(u64::from(MAX_PRECISION) + 1).is_err());
    }
}
