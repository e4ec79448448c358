//! [`Fx`]: an `f64` mantissa with its own `i32` binary exponent, for the deltas, pixel offsets
//! and approximation coefficients of zooms past `1e-308`, where `f64` underflows.
//!
//! The value is `m · 2^e`. Normalisation is lazy: products and sums leave `m` as the hardware
//! computed it and rescale only when its exponent leaves `±RANGE`, so a chain of operations
//! costs about two `f64` operations and an integer compare each. Rounding is that of the `f64`
//! operation on the mantissas (round to nearest), so `Fx` carries 53 significant bits over an
//! exponent range of about `±2^31` — `1e±646 000 000`.

use crate::complex::Cx;
use crate::decimal::Decimal;
use crate::real::Real;
use std::cmp::Ordering;

/// `|exponent of m|` stays at most this: products of two such mantissas cannot overflow.
const RANGE: i32 = 400;
/// Exponent of zero: far below every non-zero value, so comparisons and sums need no case.
const ZERO_E: i32 = i32::MIN / 4;

/// An extended-exponent float, `m · 2^e` (see the module doc).
#[derive(Clone, Copy, Debug, Default)]
pub struct Fx {
    m: f64,
    e: i32,
}

/// Unbiased exponent of a normal `f64` (`⌊log2 |v|⌋`).
#[inline(always)]
fn exponent(v: f64) -> i32 {
    ((v.to_bits() >> 52) & 0x7ff) as i32 - 1023
}

/// `2^k` for `-1022 ≤ k ≤ 1023`.
#[inline(always)]
fn pow2(k: i32) -> f64 {
    debug_assert!((-1022..=1023).contains(&k));
    f64::from_bits(((k + 1023) as u64) << 52)
}

/// `v · 2^k` for any `k`, with `f64`'s overflow and gradual underflow.
fn scale(v: f64, k: i32) -> f64 {
    let k = k.clamp(-2200, 2200);
    let (a, b) = (k / 3, k - 2 * (k / 3));
    v * pow2(a) * pow2(a) * pow2(b.clamp(-1022, 1023))
}

impl Fx {
    pub const ZERO: Fx = Fx { m: 0.0, e: ZERO_E };

    /// `m · 2^e` exactly (renormalised).
    #[inline(always)]
    pub fn new(m: f64, e: i32) -> Fx {
        Fx { m, e }.normalized()
    }

    /// The mantissa in `[1, 2)` and the exponent: `self = m · 2^e` (`(0, ZERO_E)` for zero).
    pub fn parts(self) -> (f64, i32) {
        let n = self.normalized();
        (n.m, n.e)
    }

    /// `⌊log2 |self|⌋` (a very negative number for zero).
    #[inline(always)]
    pub fn log2_floor(self) -> i32 {
        if self.m == 0.0 {
            ZERO_E
        } else {
            self.e.saturating_add(exponent(self.m))
        }
    }

    #[inline(always)]
    fn normalized(self) -> Fx {
        let m = self.m;
        if m == 0.0 {
            return Fx::ZERO;
        }
        if !m.is_finite() {
            return Fx { m, e: 0 };
        }
        let k = exponent(m);
        if k == -1023 {
            // Subnormal mantissa (only from `from_f64`): scale it up first.
            return Fx::new(m * pow2(600), self.e - 600);
        }
        Fx {
            m: m * pow2(-k),
            e: self.e.saturating_add(k),
        }
    }

    /// Renormalises only when the mantissa's exponent left `±RANGE` (the lazy step).
    #[inline(always)]
    fn lazy(m: f64, e: i32) -> Fx {
        let k = exponent(m);
        if (-RANGE..=RANGE).contains(&k) {
            Fx { m, e }
        } else {
            Fx { m, e }.normalized()
        }
    }

    #[inline(always)]
    fn mul(a: Fx, b: Fx) -> Fx {
        let m = a.m * b.m;
        if m == 0.0 {
            return if m.is_nan() { Fx { m, e: 0 } } else { Fx::ZERO };
        }
        Fx::lazy(m, a.e.saturating_add(b.e).max(ZERO_E))
    }

    #[inline(always)]
    fn add(a: Fx, b: Fx) -> Fx {
        if b.m == 0.0 {
            return a;
        }
        if a.m == 0.0 {
            return b;
        }
        let (ta, tb) = (a.log2_floor(), b.log2_floor());
        if ta > tb + 60 {
            return a;
        }
        if tb > ta + 60 {
            return b;
        }
        // Align on the exponent of the larger part; the shift is at most 60 + 2·RANGE bits.
        let (hi, lo) = if ta >= tb { (a, b) } else { (b, a) };
        let m = hi.m + lo.m * pow2(lo.e - hi.e);
        if m == 0.0 {
            return Fx::ZERO;
        }
        Fx::lazy(m, hi.e)
    }

    #[inline(always)]
    fn neg(self) -> Fx {
        Fx {
            m: -self.m,
            e: self.e,
        }
    }
}

/// A complex `Fx` as two `f64` mantissas over one exponent: `(re + i·im)·2^e`. The smaller
/// part keeps its bits down to `2^-1074` of the larger, far below the `2^-53` of the modulus
/// that a complex product can resolve anyway.
#[derive(Clone, Copy)]
struct Shared {
    re: f64,
    im: f64,
    e: i64,
}

impl Shared {
    #[inline(always)]
    fn of(z: &Cx<Fx>) -> Shared {
        let (a, b) = (z.re, z.im);
        let e = a.e.max(b.e);
        let part = |v: Fx| {
            let d = v.e - e;
            if d < -1022 { 0.0 } else { v.m * pow2(d) }
        };
        Shared {
            re: part(a),
            im: part(b),
            e: i64::from(e),
        }
    }

    /// `a·b` (mantissas below `2^±400` each, so no overflow).
    #[inline(always)]
    fn mul(a: Shared, b: Shared) -> Shared {
        Shared {
            re: a.re * b.re - a.im * b.im,
            im: a.re * b.im + a.im * b.re,
            e: a.e + b.e,
        }
    }

    #[inline(always)]
    fn add(a: Shared, b: Shared) -> Shared {
        let (hi, lo) = if a.e >= b.e { (a, b) } else { (b, a) };
        let d = lo.e - hi.e;
        if d < -1022 {
            return hi;
        }
        let s = pow2(d as i32);
        Shared {
            re: hi.re + lo.re * s,
            im: hi.im + lo.im * s,
            e: hi.e,
        }
    }

    /// The same value with the larger mantissa in `[1, 2)`, so that another product cannot
    /// overflow.
    #[inline(always)]
    fn norm(self) -> Shared {
        let big = self.re.abs().max(self.im.abs());
        if big == 0.0 || !big.is_finite() {
            return self;
        }
        let k = exponent(big);
        if k == -1023 {
            return self;
        }
        let s = pow2(-k);
        Shared {
            re: self.re * s,
            im: self.im * s,
            e: self.e + i64::from(k),
        }
    }

    #[inline(always)]
    fn fx(self) -> Cx<Fx> {
        let e = self.e.clamp(i64::from(ZERO_E), i64::from(i32::MAX)) as i32;
        Cx::new(Fx::new(self.re, e), Fx::new(self.im, e))
    }
}

/// The second-order BLA jump in `Fx` (`core::perturb::quad_step`), with each complex value
/// over one exponent: the mantissa arithmetic is that of `f64` complex numbers and the
/// exponents are added once per product, about a third of the generic `Fx` operations (which
/// rescale each part on its own). This is the jump of deltas past `f64`'s range.
#[inline]
pub fn quad_step_fx(k: &crate::perturb::Coefs<Fx>, delta: &mut Cx<Fx>, dc: &Cx<Fx>) {
    let (d, c) = (Shared::of(delta), Shared::of(dc));
    let of = Shared::of;
    let mut s = Shared::add(
        Shared::mul(of(&k.aa), d).norm(),
        Shared::mul(of(&k.ab), c).norm(),
    );
    s = Shared::add(s, of(&k.a)).norm();
    let u = Shared::mul(s, d).norm();
    let v = Shared::add(Shared::mul(of(&k.bb), c).norm(), of(&k.b)).norm();
    let w = Shared::mul(v, c).norm();
    *delta = Shared::add(u, w).fx();
}

/// The first-order part of [`quad_step_fx`], `δ ← A·δ + B·Δc`: what the jump computes where
/// the entry proves the quadratic terms below the products' own rounding
/// ([`crate::perturb::Bla::apply`]). Two products instead of five.
#[inline]
pub fn lin_step_fx(k: &crate::perturb::Coefs<Fx>, delta: &mut Cx<Fx>, dc: &Cx<Fx>) {
    let (d, c) = (Shared::of(delta), Shared::of(dc));
    let u = Shared::mul(Shared::of(&k.a), d).norm();
    let w = Shared::mul(Shared::of(&k.b), c).norm();
    *delta = Shared::add(u, w).fx();
}

impl From<f64> for Fx {
    #[inline(always)]
    fn from(v: f64) -> Fx {
        Fx { m: v, e: 0 }.normalized()
    }
}

impl PartialEq for Fx {
    fn eq(&self, other: &Self) -> bool {
        self.partial_cmp(other) == Some(Ordering::Equal)
    }
}

impl Fx {
    /// The order by the sign of `self − other`, as the sum computes it: exact for finite
    /// values (an `f64` sum is zero only when exact, and never has the wrong sign). The
    /// reference for [`PartialOrd`], and its answer at infinities.
    fn cmp_by_difference(&self, other: &Self) -> Option<Ordering> {
        Fx::add(*self, other.neg()).m.partial_cmp(&0.0)
    }
}

/// By sign, then binade, then mantissa, without the sum: deltas are compared with radii at
/// every BLA lookup, and a sum (two binades, an alignment, a rescale) was most of the `Fx`
/// lookups' time on 4e533. The answers are [`Fx::cmp_by_difference`]'s (a test checks).
impl PartialOrd for Fx {
    #[inline(always)]
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        let (a, b) = (self.m, other.m);
        if !a.is_finite() || !b.is_finite() {
            return self.cmp_by_difference(other);
        }
        let sign = |v: f64| (v > 0.0) as i8 - (v < 0.0) as i8;
        let (sa, sb) = (sign(a), sign(b));
        if sa != sb || sa == 0 {
            return Some(sa.cmp(&sb));
        }
        let (ta, tb) = (self.log2_floor(), other.log2_floor());
        let by_size = if ta != tb {
            ta.cmp(&tb)
        } else {
            // The same binade: the stored exponents differ by at most `2·RANGE`, so `b`
            // rescales exactly onto `a`'s.
            a.abs().partial_cmp(&(b.abs() * pow2(other.e - self.e)))?
        };
        Some(if sa > 0 { by_size } else { by_size.reverse() })
    }
}

impl Real for Fx {
    type Ctx = ();

    fn precision(_: &()) -> u32 {
        53
    }
    fn ctx(&self) {}
    fn type_name() -> &'static str {
        "fx"
    }
    #[inline(always)]
    fn from_f64(v: f64, _: &()) -> Self {
        Fx::from(v)
    }
    /// Within a few ulps (the mantissa is correctly rounded, the power of ten is built by
    /// squaring in `Fx`); exact conversions of deep coordinates go through MPFR instead.
    fn from_decimal(d: &Decimal, _: &()) -> Self {
        let s = d.canonical();
        let (digits, exp) = match s.split_once('e') {
            Some((m, e)) => (m, e.parse::<i64>().unwrap_or(0)),
            None => return Fx::ZERO,
        };
        let (sign, digits) = match digits.strip_prefix('-') {
            Some(d) => (-1.0, d),
            None => (1.0, digits),
        };
        // value = 0.DIGITS · 10^(exp + len); 40 digits decide the f64 mantissa.
        let head = &digits[..digits.len().min(40)];
        let m: f64 = format!("0.{head}").parse().unwrap_or(0.0);
        let k = exp.saturating_add(digits.len() as i64);
        let (mut base, mut left, mut p) = (Fx::from(10.0), k.unsigned_abs(), Fx::from(1.0));
        while left > 0 {
            if left & 1 == 1 {
                p = Fx::mul(p, base);
            }
            base = Fx::mul(base, base);
            left >>= 1;
        }
        let mut r = Fx::from(sign * m);
        if k < 0 {
            r.div_assign(&p);
        } else {
            r = Fx::mul(r, p);
        }
        r
    }
    #[inline(always)]
    fn to_f64(&self) -> f64 {
        if self.m == 0.0 || !self.m.is_finite() {
            return self.m;
        }
        let e = self.e;
        if (-RANGE..=RANGE).contains(&e) {
            self.m * pow2(e)
        } else {
            scale(self.m, e)
        }
    }
    fn to_sci(&self, digits: usize) -> String {
        if self.m == 0.0 || !self.m.is_finite() {
            return self.m.to_sci(digits);
        }
        let (m, e) = self.parts();
        let l = m.abs().log10() + f64::from(e) * std::f64::consts::LOG10_2;
        let e10 = l.floor();
        let mant = 10f64.powf(l - e10).copysign(m);
        let s = format!("{:.*}", digits.max(1) - 1, mant);
        // Rounding may give 10.0…: let the f64 printer renormalise it.
        let v: f64 = s.parse().unwrap_or(mant);
        let printed = crate::decimal::normalize_sci(&format!("{:.*e}", digits.max(1) - 1, v));
        let (pm, pe) = printed.split_once('e').unwrap_or((&printed, "0"));
        format!("{pm}e{}", pe.parse::<i64>().unwrap_or(0) + e10 as i64)
    }
    #[inline(always)]
    fn set(&mut self, a: &Self) {
        *self = *a;
    }
    #[inline(always)]
    fn add_assign(&mut self, a: &Self) {
        *self = Fx::add(*self, *a);
    }
    #[inline(always)]
    fn sub_assign(&mut self, a: &Self) {
        *self = Fx::add(*self, a.neg());
    }
    #[inline(always)]
    fn mul_assign(&mut self, a: &Self) {
        *self = Fx::mul(*self, *a);
    }
    fn div_assign(&mut self, a: &Self) {
        let (am, ae) = a.parts();
        let (sm, se) = self.parts();
        *self = if sm == 0.0 {
            Fx { m: sm / am, e: 0 }.normalized()
        } else {
            Fx::new(sm / am, se.saturating_sub(ae))
        };
    }
    #[inline(always)]
    fn neg_assign(&mut self) {
        self.m = -self.m;
    }
    #[inline(always)]
    fn mul2_assign(&mut self) {
        self.e = self.e.saturating_add(1);
        if self.m == 0.0 {
            self.e = ZERO_E;
        }
    }
    #[inline(always)]
    fn abs_assign(&mut self) {
        self.m = self.m.abs();
    }
    fn sqrt_assign(&mut self) {
        let (m, e) = self.parts();
        if m == 0.0 {
            return;
        }
        if !m.is_finite() || m < 0.0 {
            *self = Fx { m: m.sqrt(), e: 0 };
            return;
        }
        // Make the exponent even so it halves exactly. The root of a mantissa in `[1, 4)` is
        // in `[1, 2)`, already normalised (the BLA tables take several roots per entry).
        let (m, e) = if e % 2 != 0 { (m * 2.0, e - 1) } else { (m, e) };
        *self = Fx {
            m: m.sqrt(),
            e: e / 2,
        };
    }
    #[inline(always)]
    fn assign_add(&mut self, a: &Self, b: &Self) {
        *self = Fx::add(*a, *b);
    }
    #[inline(always)]
    fn assign_sub(&mut self, a: &Self, b: &Self) {
        *self = Fx::add(*a, b.neg());
    }
    #[inline(always)]
    fn assign_mul(&mut self, a: &Self, b: &Self) {
        *self = Fx::mul(*a, *b);
    }
    #[inline(always)]
    fn add_mul(&mut self, a: &Self, b: &Self) {
        *self = Fx::add(*self, Fx::mul(*a, *b));
    }
    #[inline(always)]
    fn sub_mul(&mut self, a: &Self, b: &Self) {
        *self = Fx::add(*self, Fx::mul(*a, *b).neg());
    }
    #[inline(always)]
    fn is_finite(&self) -> bool {
        self.m.is_finite()
    }
    #[inline(always)]
    fn is_zero(&self) -> bool {
        self.m == 0.0
    }
    #[inline(always)]
    fn is_sign_negative(&self) -> bool {
        self.m.is_sign_negative()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn fx(v: f64) -> Fx {
        Fx::from(v)
    }

    #[test]
    fn values_far_below_f64_keep_53_bits() {
        // (1e-200)^5 = 1e-1000: zero in f64, exact-to-rounding here.
        let mut p = fx(1.0);
        for _ in 0..5 {
            p.mul_assign(&Fx::from_decimal(&"1e-200".parse().unwrap(), &()));
        }
        let want = Fx::from_decimal(&"1e-1000".parse().unwrap(), &());
        let mut q = p;
        q.div_assign(&want);
        assert!((q.to_f64() - 1.0).abs() < 1e-14, "{}", q.to_f64());
        assert_eq!(p.to_f64(), 0.0);
        assert_eq!(p.to_sci(6), "1.00000e-1000");
        // Sums across a gap larger than 53 bits return the larger operand.
        let mut s = want;
        s.add_assign(&fx(1.0));
        assert_eq!(s.to_f64(), 1.0);
        assert!(want > Fx::ZERO && -want.to_f64() <= 0.0 && want < fx(1e-300));
    }

    #[test]
    fn square_root_and_signs() {
        let mut v = Fx::new(1.0, -2001);
        v.sqrt_assign();
        let (m, e) = v.parts();
        assert_eq!(e, -1001);
        assert!((m - std::f64::consts::SQRT_2).abs() < 1e-15);
        let mut n = fx(-3.0);
        n.abs_assign();
        assert_eq!(n.to_f64(), 3.0);
        assert!(fx(-1.0).is_sign_negative() && Fx::ZERO.is_zero());
    }

    proptest! {
        /// In f64's range, every operation equals the f64 operation to 1 ulp (the exponent
        /// bookkeeping is exact; only the mantissa operation rounds).
        #[test]
        fn matches_f64_in_its_range(a in -1e100f64..1e100, b in -1e100f64..1e100) {
            let close = |x: Fx, y: f64| {
                let x = x.to_f64();
                x == y || (x - y).abs() <= 2.0 * f64::EPSILON * (y.abs().max(x.abs()))
            };
            let (fa, fb) = (fx(a), fx(b));
            let mut r = Fx::ZERO;
            r.assign_add(&fa, &fb);
            prop_assert!(close(r, a + b));
            r.assign_sub(&fa, &fb);
            prop_assert!(close(r, a - b));
            r.assign_mul(&fa, &fb);
            prop_assert!(close(r, a * b));
            r = fa;
            r.div_assign(&fb);
            prop_assert!(close(r, a / b));
            prop_assert_eq!(fa.partial_cmp(&fb), a.partial_cmp(&b));
            r = fa;
            r.abs_assign();
            r.sqrt_assign();
            prop_assert!(close(r, a.abs().sqrt()));
            // A root comes out normalised: its parts are its own fields.
            prop_assert!(r.m == 0.0 || r.parts() == (r.m, r.e));
        }

        /// The direct comparison answers as the sign of the difference does, across
        /// exponents, signs, zeros and lazily normalised mantissas.
        #[test]
        fn comparison_is_the_sign_of_the_difference(
            a in -4.0f64..4.0, b in -4.0f64..4.0,
            ea in -3000i32..3000, de in -70i32..70,
            la in -350i32..350, lb in -350i32..350,
            zero in 0u8..8,
        ) {
            // Mantissas anywhere in the lazy range (as products leave them), equal values
            // written two ways, and zeros.
            let x = Fx { m: a * pow2(la), e: ea - la };
            let y = match zero {
                0 => Fx::ZERO,
                1 => Fx::ZERO.neg(),
                2 => Fx { m: x.m * pow2(lb.clamp(-300, 300) / 2), e: x.e - lb.clamp(-300, 300) / 2 },
                _ => Fx { m: b * pow2(lb), e: ea + de - lb },
            };
            for (p, q) in [(x, y), (y, x), (x, x), (y, y)] {
                prop_assert_eq!(p.partial_cmp(&q), p.cmp_by_difference(&q), "{:?} {:?}", p, q);
            }
        }

        /// Scaling both operands by `2^k` for any `k` scales the result exactly.
        #[test]
        fn scale_invariance(a in -1e3f64..1e3, b in -1e3f64..1e3, k in -100_000i32..100_000) {
            let s = |v: f64| Fx::new(v, k);
            let mut sum = Fx::ZERO;
            sum.assign_add(&s(a), &s(b));
            let (m1, e1) = sum.parts();
            let (m2, e2) = fx(a + b).parts();
            prop_assert!(m1 == m2 && (m1 == 0.0 || e1 == e2 + k));
            let mut prod = Fx::ZERO;
            prod.assign_mul(&s(a), &s(b));
            let (m1, e1) = prod.parts();
            let (m2, e2) = fx(a * b).parts();
            prop_assert!(m1 == m2 && (m1 == 0.0 || e1 == e2 + 2 * k));
            // The root of `a·4^k` is the root of `a` times `2^k`, bit for bit.
            let mut root = Fx::new(a.abs(), 2 * k);
            root.sqrt_assign();
            let (m1, e1) = root.parts();
            let (m2, e2) = fx(a.abs().sqrt()).parts();
            prop_assert!(m1 == m2 && (m1 == 0.0 || e1 == e2 + k));
        }
    }

    #[test]
    fn the_shared_exponent_jump_matches_the_generic_one() {
        use crate::perturb::{Coefs, quad_step};
        let mut seed = 0x9e3779b97f4a7c15u64;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let big = |m: f64, e: i32| Fx::new(m, e);
        let abs = |z: &Cx<Fx>| {
            let mut n = Fx::ZERO;
            z.abs_into(&mut n);
            n
        };
        let prod = |xs: &[&Cx<Fx>]| {
            let mut p = Fx::from(1.0);
            for x in xs {
                p.mul_assign(&abs(x));
            }
            p
        };
        for case in 0..4000 {
            // Exponents from 2^-5000 (1e-1505) to 2^0, parts up to 2^±1200 apart, exact zeros.
            let mut pick = |spread: i32| {
                let e = (next() * 2500.0) as i32 - 2500;
                let re = if case % 17 == 0 {
                    Fx::ZERO
                } else {
                    big(next(), e)
                };
                let im = big(next(), e + (next() * f64::from(spread)) as i32);
                Cx::new(re, im)
            };
            let k = Coefs {
                a: pick(80),
                b: pick(5),
                aa: pick(80),
                ab: pick(40),
                bb: pick(5),
            };
            let (d, c) = (pick(80), pick(1200));
            let (mut fast, mut slow) = (d, d);
            quad_step_fx(&k, &mut fast, &c);
            quad_step(&k, &mut slow, &c);
            let mut diff = fast;
            diff.sub_assign(&slow);
            // (Relative to the terms: a sum that cancels is as uncertain either way.)
            let mut tol = Fx::ZERO;
            for t in [
                prod(&[&k.a, &d]),
                prod(&[&k.b, &c]),
                prod(&[&k.aa, &d, &d]),
                prod(&[&k.ab, &d, &c]),
                prod(&[&k.bb, &c, &c]),
            ] {
                tol.add_assign(&t);
            }
            tol.mul_assign(&Fx::from(1e-15));
            assert!(abs(&diff) <= tol, "case {case}: {fast:?} vs {slow:?}");
            // The first-order jump against the generic one without quadratic terms.
            let z = Cx::new(Fx::ZERO, Fx::ZERO);
            let lin = Coefs {
                aa: z,
                ab: z,
                bb: z,
                ..k
            };
            let (mut fast, mut slow) = (d, d);
            lin_step_fx(&k, &mut fast, &c);
            quad_step(&lin, &mut slow, &c);
            diff = fast;
            diff.sub_assign(&slow);
            let mut tol = prod(&[&k.a, &d]);
            tol.add_assign(&prod(&[&k.b, &c]));
            tol.mul_assign(&Fx::from(1e-15));
            assert!(
                abs(&diff) <= tol,
                "case {case}, first order: {fast:?} vs {slow:?}"
            );
        }
    }
}
