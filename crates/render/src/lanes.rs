//! `N` pixels' worth of `f64` as one [`Real`]: the scheme machine of `jungck-core` run over
//! `Lanes<N>` steps `N` pixels at once, and the lane loops below compile to SIMD instructions
//! (AVX-512 or AVX2, chosen at run time by the engine) when inlined into a kernel built for
//! that instruction set. No formula is rewritten for SIMD.
//!
//! The arithmetic is exactly `f64`'s, lane by lane and in the same order (no fused
//! multiply-add), so every lane's result is bit-identical to the scalar `f64` machine — a test
//! checks it — and the image does not depend on the instruction set.
//!
//! Predicates of [`Real`] (`is_finite`, comparisons, …) are *uniform*: true only when they hold
//! in every lane. The engine does its per-lane tests (escape) on the lanes directly.

use jungck_core::decimal::Decimal;
use jungck_core::real::Real;
use std::cmp::Ordering;

#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(64))]
pub struct Lanes<const N: usize>(pub [f64; N]);

impl<const N: usize> Lanes<N> {
    #[inline(always)]
    pub fn splat(v: f64) -> Self {
        Lanes([v; N])
    }
}

/// `Some(order)` when every lane compares the same way.
impl<const N: usize> PartialOrd for Lanes<N> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        let first = self.0[0].partial_cmp(&other.0[0])?;
        (1..N)
            .all(|i| self.0[i].partial_cmp(&other.0[i]) == Some(first))
            .then_some(first)
    }
}

macro_rules! lanewise {
    ($self:ident, $i:ident, $e:expr) => {
        for $i in 0..N {
            $e;
        }
    };
}

impl<const N: usize> Real for Lanes<N> {
    type Ctx = ();

    fn precision(_: &()) -> u32 {
        53
    }
    fn ctx(&self) {}
    fn type_name() -> &'static str {
        "f64-lanes"
    }
    #[inline(always)]
    fn from_f64(v: f64, _: &()) -> Self {
        Lanes::splat(v)
    }
    fn from_decimal(d: &Decimal, ctx: &()) -> Self {
        Lanes::splat(f64::from_decimal(d, ctx))
    }
    fn to_f64(&self) -> f64 {
        self.0[0]
    }
    fn to_sci(&self, digits: usize) -> String {
        self.0[0].to_sci(digits)
    }
    #[inline(always)]
    fn set(&mut self, a: &Self) {
        *self = *a;
    }
    #[inline(always)]
    fn add_assign(&mut self, a: &Self) {
        lanewise!(self, i, self.0[i] += a.0[i]);
    }
    #[inline(always)]
    fn sub_assign(&mut self, a: &Self) {
        lanewise!(self, i, self.0[i] -= a.0[i]);
    }
    #[inline(always)]
    fn mul_assign(&mut self, a: &Self) {
        lanewise!(self, i, self.0[i] *= a.0[i]);
    }
    #[inline(always)]
    fn div_assign(&mut self, a: &Self) {
        lanewise!(self, i, self.0[i] /= a.0[i]);
    }
    #[inline(always)]
    fn neg_assign(&mut self) {
        lanewise!(self, i, self.0[i] = -self.0[i]);
    }
    #[inline(always)]
    fn mul2_assign(&mut self) {
        lanewise!(self, i, self.0[i] += self.0[i]);
    }
    #[inline(always)]
    fn abs_assign(&mut self) {
        lanewise!(self, i, self.0[i] = self.0[i].abs());
    }
    #[inline(always)]
    fn sqrt_assign(&mut self) {
        lanewise!(self, i, self.0[i] = self.0[i].sqrt());
    }
    #[inline(always)]
    fn assign_add(&mut self, a: &Self, b: &Self) {
        lanewise!(self, i, self.0[i] = a.0[i] + b.0[i]);
    }
    #[inline(always)]
    fn assign_sub(&mut self, a: &Self, b: &Self) {
        lanewise!(self, i, self.0[i] = a.0[i] - b.0[i]);
    }
    #[inline(always)]
    fn assign_mul(&mut self, a: &Self, b: &Self) {
        lanewise!(self, i, self.0[i] = a.0[i] * b.0[i]);
    }
    #[inline(always)]
    fn add_mul(&mut self, a: &Self, b: &Self) {
        lanewise!(self, i, self.0[i] += a.0[i] * b.0[i]);
    }
    #[inline(always)]
    fn sub_mul(&mut self, a: &Self, b: &Self) {
        lanewise!(self, i, self.0[i] -= a.0[i] * b.0[i]);
    }
    #[inline(always)]
    fn max_assign(&mut self, a: &Self) {
        lanewise!(
            self,
            i,
            if a.0[i] > self.0[i] {
                self.0[i] = a.0[i]
            }
        );
    }
    fn is_finite(&self) -> bool {
        self.0.iter().all(|x| x.is_finite())
    }
    fn is_zero(&self) -> bool {
        self.0.iter().all(|&x| x == 0.0)
    }
    fn is_sign_negative(&self) -> bool {
        self.0.iter().all(|x| x.is_sign_negative())
    }
}
