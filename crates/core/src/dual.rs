//! Forward-mode derivatives as a [`Real`]: `Dual<R>` carries a value and its derivative along
//! one real direction, so every formula written against [`Real`] — every scheme step, every
//! power — also yields its derivative without a second implementation.
//!
//! The maps of jungck are holomorphic in `x` and in `c`, so one real direction is enough: seed
//! `Re x` (or `Re c`) with derivative 1 and the complex derivative `F'(x)` is
//! `(Re x').d + i·(Im x').d` (the Cauchy–Riemann equations make the derivative along the real
//! axis the complex derivative). [`seed`] and [`derivative`] do exactly that.

use crate::complex::Cx;
use crate::decimal::Decimal;
use crate::real::Real;
use std::cmp::Ordering;

/// `v + d·ε` with `ε² = 0`. `t` is scratch space so that products do not allocate (MPFR).
#[derive(Clone, Debug)]
pub struct Dual<R> {
    pub v: R,
    pub d: R,
    t: R,
}

impl<R: Real> Dual<R> {
    pub fn new(v: R, d: R) -> Self {
        let t = d.clone();
        Dual { v, d, t }
    }
}

impl<R: Real> PartialEq for Dual<R> {
    fn eq(&self, other: &Self) -> bool {
        self.v == other.v
    }
}

/// Ordered by value only: comparisons in the schemes (escape tests) are about values.
impl<R: Real> PartialOrd for Dual<R> {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        self.v.partial_cmp(&other.v)
    }
}

impl<R: Real> Real for Dual<R> {
    type Ctx = R::Ctx;

    fn precision(ctx: &R::Ctx) -> u32 {
        R::precision(ctx)
    }
    fn ctx(&self) -> R::Ctx {
        self.v.ctx()
    }
    fn type_name() -> &'static str {
        R::type_name()
    }
    fn from_f64(v: f64, ctx: &R::Ctx) -> Self {
        Dual::new(R::from_f64(v, ctx), R::zero(ctx))
    }
    fn from_decimal(d: &Decimal, ctx: &R::Ctx) -> Self {
        Dual::new(R::from_decimal(d, ctx), R::zero(ctx))
    }
    fn to_f64(&self) -> f64 {
        self.v.to_f64()
    }
    fn to_sci(&self, digits: usize) -> String {
        self.v.to_sci(digits)
    }
    fn set(&mut self, a: &Self) {
        self.v.set(&a.v);
        self.d.set(&a.d);
    }
    fn add_assign(&mut self, a: &Self) {
        self.v.add_assign(&a.v);
        self.d.add_assign(&a.d);
    }
    fn sub_assign(&mut self, a: &Self) {
        self.v.sub_assign(&a.v);
        self.d.sub_assign(&a.d);
    }
    fn mul_assign(&mut self, a: &Self) {
        // (v + dε)(w + eε) = vw + (dw + ve)ε
        self.t.assign_mul(&self.d, &a.v);
        self.t.add_mul(&self.v, &a.d);
        std::mem::swap(&mut self.d, &mut self.t);
        self.v.mul_assign(&a.v);
    }
    fn div_assign(&mut self, a: &Self) {
        // (v + dε)/(w + eε) = v/w + (d − (v/w)e)/w ε
        self.v.div_assign(&a.v);
        self.d.sub_mul(&self.v, &a.d);
        self.d.div_assign(&a.v);
    }
    fn neg_assign(&mut self) {
        self.v.neg_assign();
        self.d.neg_assign();
    }
    fn mul2_assign(&mut self) {
        self.v.mul2_assign();
        self.d.mul2_assign();
    }
    fn abs_assign(&mut self) {
        if self.v.is_sign_negative() {
            self.neg_assign();
        }
    }
    fn sqrt_assign(&mut self) {
        // √v + d/(2√v) ε
        self.v.sqrt_assign();
        self.t.set(&self.v);
        self.t.mul2_assign();
        self.d.div_assign(&self.t);
    }
    fn assign_add(&mut self, a: &Self, b: &Self) {
        self.v.assign_add(&a.v, &b.v);
        self.d.assign_add(&a.d, &b.d);
    }
    fn assign_sub(&mut self, a: &Self, b: &Self) {
        self.v.assign_sub(&a.v, &b.v);
        self.d.assign_sub(&a.d, &b.d);
    }
    fn assign_mul(&mut self, a: &Self, b: &Self) {
        self.v.assign_mul(&a.v, &b.v);
        self.d.assign_mul(&a.d, &b.v);
        self.d.add_mul(&a.v, &b.d);
    }
    fn add_mul(&mut self, a: &Self, b: &Self) {
        self.v.add_mul(&a.v, &b.v);
        self.d.add_mul(&a.d, &b.v);
        self.d.add_mul(&a.v, &b.d);
    }
    fn sub_mul(&mut self, a: &Self, b: &Self) {
        self.v.sub_mul(&a.v, &b.v);
        self.d.sub_mul(&a.d, &b.v);
        self.d.sub_mul(&a.v, &b.d);
    }
    fn is_finite(&self) -> bool {
        self.v.is_finite() && self.d.is_finite()
    }
    fn is_zero(&self) -> bool {
        self.v.is_zero()
    }
    fn is_sign_negative(&self) -> bool {
        self.v.is_sign_negative()
    }
}

/// `z` as a dual number, with derivative 1 along the real axis when `vary` (the variable the
/// derivative is taken with respect to) and 0 otherwise (a constant).
pub fn seed<R: Real>(z: &Cx<R>, vary: bool) -> Cx<Dual<R>> {
    let ctx = z.re.ctx();
    let d = if vary { R::one(&ctx) } else { R::zero(&ctx) };
    Cx::new(
        Dual::new(z.re.clone(), d),
        Dual::new(z.im.clone(), R::zero(&ctx)),
    )
}

/// The value part of a dual complex number.
pub fn value<R: Real>(z: &Cx<Dual<R>>) -> Cx<R> {
    Cx::new(z.re.v.clone(), z.im.v.clone())
}

/// The complex derivative of a holomorphic result seeded by [`seed`].
pub fn derivative<R: Real>(z: &Cx<Dual<R>>) -> Cx<R> {
    Cx::new(z.re.d.clone(), z.im.d.clone())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::complex::Scratch;

    #[test]
    fn derivative_of_a_power_is_n_z_to_the_n_minus_1() {
        let z = Cx::<f64>::from_f64(0.3, -0.7, &());
        let mut s = Scratch::new(&());
        for n in 1..=9u32 {
            let mut p = Cx::zero(&());
            p.assign_powi(&seed(&z, true), n, &mut s);
            let d = derivative(&p);
            let mut want = Cx::from_f64(f64::from(n), 0.0, &());
            for _ in 1..n {
                want.mul_assign(&z, &mut Scratch::new(&()));
            }
            assert!(
                (d.re - want.re).abs() < 1e-13 && (d.im - want.im).abs() < 1e-13,
                "n = {n}: {d:?} vs {want:?}"
            );
        }
    }

    #[test]
    fn quotient_and_root_rules() {
        // d/dx (x / (1 + x)) = 1/(1+x)² and d/dx √x = 1/(2√x) at x = 3.
        let x = Dual::new(3.0f64, 1.0);
        let mut q = x.clone();
        let mut den = Dual::from_f64(1.0, &());
        den.add_assign(&x);
        q.div_assign(&den);
        assert!((q.d - 1.0 / 16.0).abs() < 1e-15);
        let mut r = x;
        r.sqrt_assign();
        assert!((r.d - 1.0 / (2.0 * 3f64.sqrt())).abs() < 1e-15);
    }
}
