//! Several pixels' worth of `f64` as one [`Real`]: the scheme machine of `jungck-core` run over
//! such a type steps all its pixels at once, so no formula is rewritten for SIMD. `Lanes<N>`
//! (plain arrays) is the portable kernel's type; [`x86::F64x8`] and [`x86::F64x4`] wrap the
//! AVX-512 and AVX2 vector types for the kernels the engine picks at run time (arrays of `f64`
//! were split and spilled by the compiler; vector types stay in registers).
//!
//! The arithmetic is exactly `f64`'s, lane by lane and in the same order (no fused
//! multiply-add), so every lane's result is bit-identical to the scalar `f64` machine — a test
//! checks it — and the image does not depend on the instruction set.
//!
//! Predicates of [`Real`] (`is_finite`, comparisons, …) are *uniform*: true only when they hold
//! in every lane. The engine does its per-lane tests (escape) on the lanes directly.

use jungck_core::complex::Cx;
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

/// `for i in 0..N { e }`.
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

/// `z`'s parts in order, as one pair.
#[inline(always)]
fn parts_of(z: &Cx<f64>) -> &[f64; 2] {
    // SAFETY: `Cx` is `repr(C)` with two `f64` fields, `re` then `im`: the layout of
    // `[f64; 2]`, with the same alignment.
    unsafe { &*(z as *const Cx<f64>).cast::<[f64; 2]>() }
}

/// A vector of pixels the engine can test lane by lane. The arithmetic comes from [`Real`];
/// these are the few per-lane operations of the escape and cycle tests.
pub trait Simd: Real<Ctx = ()> + Copy {
    const LANES: usize;
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self;
    fn lane(&self, i: usize) -> f64;
    /// Bit `i` set where `self[i] > b[i]` (false for NaN).
    fn gt_mask(&self, b: &Self) -> u64;
    /// Bit `i` set where `self[i] < b[i]` (false for NaN).
    fn lt_mask(&self, b: &Self) -> u64;
    /// Bit `i` set where `!(self[i] <= b[i])` (true for NaN).
    fn nle_mask(&self, b: &Self) -> u64;
    /// The lanes' pairs `f(i)` as one vector of first and one of second elements. (The lane
    /// loop reads two values at each lane's own index every step; the vector types load each
    /// pair at once.)
    #[inline(always)]
    fn gather_pair<'a>(f: impl Fn(usize) -> &'a [f64; 2]) -> [Self; 2] {
        [Self::from_fn(|i| f(i)[0]), Self::from_fn(|i| f(i)[1])]
    }
    /// The lanes' complex numbers `f(i)` as one vector of real and one of imaginary parts.
    #[inline(always)]
    fn gather_cx<'a>(f: impl Fn(usize) -> &'a Cx<f64>) -> Cx<Self> {
        let [re, im] = Self::gather_pair(|i| parts_of(f(i)));
        Cx::new(re, im)
    }
    /// `a` in the lanes whose bit is set in `mask`, `b` in the others.
    #[inline(always)]
    fn select(mask: u64, a: &Self, b: &Self) -> Self {
        Self::from_fn(|i| {
            if mask >> i & 1 == 1 {
                a.lane(i)
            } else {
                b.lane(i)
            }
        })
    }
    /// Lanes whose bit is set in `mask` become `v`.
    fn replace(&mut self, mask: u64, v: f64) {
        let old = *self;
        *self = Self::from_fn(|i| if mask >> i & 1 == 1 { v } else { old.lane(i) });
    }
}

impl<const N: usize> Simd for Lanes<N> {
    const LANES: usize = N;
    #[inline(always)]
    fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
        Lanes(std::array::from_fn(f))
    }
    #[inline(always)]
    fn lane(&self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn gt_mask(&self, b: &Self) -> u64 {
        (0..N).fold(0, |m, i| m | (u64::from(self.0[i] > b.0[i]) << i))
    }
    #[inline(always)]
    fn lt_mask(&self, b: &Self) -> u64 {
        (0..N).fold(0, |m, i| m | (u64::from(self.0[i] < b.0[i]) << i))
    }
    #[inline(always)]
    fn nle_mask(&self, b: &Self) -> u64 {
        (0..N).fold(0, |m, i| {
            let beyond = self.0[i].partial_cmp(&b.0[i]).is_none_or(|o| o.is_gt());
            m | (u64::from(beyond) << i)
        })
    }
}

/// Machine-vector lane types built on `std::arch`. The compiler treats them as single vector
/// values, so a machine over them lives in SIMD registers (arrays of `f64` it splits and
/// spills). Only the engine's kernels for the matching instruction set create them, after
/// checking the CPU; each operation is the correctly rounded IEEE operation, exactly as `f64`.
#[cfg(target_arch = "x86_64")]
pub mod x86 {
    use super::Simd;
    use jungck_core::decimal::Decimal;
    use jungck_core::real::Real;
    use std::arch::x86_64::*;
    use std::cmp::Ordering;

    macro_rules! vector_real {
        ($name:ident, $v:ty, $n:literal, $feat:literal, $set1:ident, $add:ident, $sub:ident,
         $mul:ident, $div:ident, $sqrt:ident, $max:ident,
         |$a:ident, $b:ident| gt $gt:expr, lt $lt:expr, nle $nle:expr,
         { $($simd_extra:item)* }) => {
            /// See the module documentation.
            #[derive(Clone, Copy, Debug)]
            pub struct $name($v);

            // SAFETY (for every `unsafe` block on this type): values exist only inside kernels
            // compiled with this instruction set and entered after `is_x86_feature_detected!`.
            impl $name {
                // Plain reinterpretations rather than the store and load intrinsics: those
                // are functions with the instruction set's target feature, and LLVM called
                // them out of line wherever `lane(i)` was inlined through a function without
                // it (the lanes' jump lookup on `4e533` spent 2 % of its time in such calls).
                #[inline(always)]
                fn arr(&self) -> [f64; $n] {
                    // SAFETY: the vector is `$n` `f64`s, with no invalid bit patterns.
                    unsafe { std::mem::transmute::<$v, [f64; $n]>(self.0) }
                }
                #[inline(always)]
                fn from_arr(a: [f64; $n]) -> Self {
                    // SAFETY: as for `arr`.
                    $name(unsafe { std::mem::transmute::<[f64; $n], $v>(a) })
                }
            }

            impl PartialEq for $name {
                fn eq(&self, o: &Self) -> bool {
                    self.arr() == o.arr()
                }
            }

            /// Uniform comparison, as for `Lanes`.
            impl PartialOrd for $name {
                fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
                    super::Lanes(self.arr()).partial_cmp(&super::Lanes(o.arr()))
                }
            }

            impl Real for $name {
                type Ctx = ();
                fn precision(_: &()) -> u32 {
                    53
                }
                fn ctx(&self) {}
                fn type_name() -> &'static str {
                    "f64-simd"
                }
                #[inline(always)]
                fn from_f64(v: f64, _: &()) -> Self {
                    $name(unsafe { $set1(v) })
                }
                fn from_decimal(d: &Decimal, ctx: &()) -> Self {
                    Self::from_f64(f64::from_decimal(d, ctx), ctx)
                }
                fn to_f64(&self) -> f64 {
                    self.arr()[0]
                }
                fn to_sci(&self, digits: usize) -> String {
                    self.arr()[0].to_sci(digits)
                }
                #[inline(always)]
                fn set(&mut self, a: &Self) {
                    *self = *a;
                }
                #[inline(always)]
                fn add_assign(&mut self, a: &Self) {
                    self.0 = unsafe { $add(self.0, a.0) };
                }
                #[inline(always)]
                fn sub_assign(&mut self, a: &Self) {
                    self.0 = unsafe { $sub(self.0, a.0) };
                }
                #[inline(always)]
                fn mul_assign(&mut self, a: &Self) {
                    self.0 = unsafe { $mul(self.0, a.0) };
                }
                #[inline(always)]
                fn div_assign(&mut self, a: &Self) {
                    self.0 = unsafe { $div(self.0, a.0) };
                }
                #[inline(always)]
                fn neg_assign(&mut self) {
                    self.0 = unsafe { $sub($set1(-0.0), self.0) };
                    // −0.0 − x flips the sign of every x, zeros included, like `-x`.
                }
                #[inline(always)]
                fn mul2_assign(&mut self) {
                    self.0 = unsafe { $add(self.0, self.0) };
                }
                fn abs_assign(&mut self) {
                    *self = Self::from_arr(self.arr().map(f64::abs));
                }
                #[inline(always)]
                fn sqrt_assign(&mut self) {
                    self.0 = unsafe { $sqrt(self.0) };
                }
                #[inline(always)]
                fn assign_add(&mut self, a: &Self, b: &Self) {
                    self.0 = unsafe { $add(a.0, b.0) };
                }
                #[inline(always)]
                fn assign_sub(&mut self, a: &Self, b: &Self) {
                    self.0 = unsafe { $sub(a.0, b.0) };
                }
                #[inline(always)]
                fn assign_mul(&mut self, a: &Self, b: &Self) {
                    self.0 = unsafe { $mul(a.0, b.0) };
                }
                #[inline(always)]
                fn add_mul(&mut self, a: &Self, b: &Self) {
                    self.0 = unsafe { $add(self.0, $mul(a.0, b.0)) };
                }
                #[inline(always)]
                fn sub_mul(&mut self, a: &Self, b: &Self) {
                    self.0 = unsafe { $sub(self.0, $mul(a.0, b.0)) };
                }
                #[inline(always)]
                fn max_assign(&mut self, a: &Self) {
                    // max(self, a) lane-wise; radii are never NaN.
                    self.0 = unsafe { $max(self.0, a.0) };
                }
                fn is_finite(&self) -> bool {
                    self.arr().iter().all(|x| x.is_finite())
                }
                fn is_zero(&self) -> bool {
                    self.arr().iter().all(|&x| x == 0.0)
                }
                fn is_sign_negative(&self) -> bool {
                    self.arr().iter().all(|x| x.is_sign_negative())
                }
            }

            impl Simd for $name {
                const LANES: usize = $n;
                #[inline(always)]
                fn from_fn(f: impl FnMut(usize) -> f64) -> Self {
                    Self::from_arr(std::array::from_fn(f))
                }
                #[inline(always)]
                fn lane(&self, i: usize) -> f64 {
                    self.arr()[i]
                }
                #[inline(always)]
                fn gt_mask(&self, o: &Self) -> u64 {
                    let ($a, $b) = (self.0, o.0);
                    unsafe { $gt }
                }
                #[inline(always)]
                fn lt_mask(&self, o: &Self) -> u64 {
                    let ($a, $b) = (self.0, o.0);
                    unsafe { $lt }
                }
                #[inline(always)]
                fn nle_mask(&self, o: &Self) -> u64 {
                    let ($a, $b) = (self.0, o.0);
                    unsafe { $nle }
                }
                $($simd_extra)*
            }
        };
    }

    vector_real!(F64x8, __m512d, 8, "avx512f", _mm512_set1_pd, _mm512_add_pd, _mm512_sub_pd,
        _mm512_mul_pd, _mm512_div_pd, _mm512_sqrt_pd, _mm512_max_pd,
        |a, b| gt u64::from(_mm512_cmp_pd_mask::<_CMP_GT_OQ>(a, b)),
        lt u64::from(_mm512_cmp_pd_mask::<_CMP_LT_OQ>(a, b)),
        nle u64::from(_mm512_cmp_pd_mask::<_CMP_NLE_UQ>(a, b)), {
        /// One 16-byte load per lane and eight shuffles, where the default takes sixteen
        /// loads (half of them with a shuffle) and six more shuffles.
        #[inline(always)]
        fn gather_pair<'a>(f: impl Fn(usize) -> &'a [f64; 2]) -> [Self; 2] {
            // SAFETY: each `f(i)` is two consecutive `f64`s.
            unsafe {
                let l = |i: usize| _mm_loadu_pd(f(i).as_ptr());
                // 128-bit lane j: pair 2j in `even`, pair 2j + 1 in `odd`.
                let half = |a: usize, b: usize| _mm256_set_m128d(l(b), l(a));
                let even = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(half(0, 2)), half(4, 6));
                let odd = _mm512_insertf64x4::<1>(_mm512_castpd256_pd512(half(1, 3)), half(5, 7));
                [
                    F64x8(_mm512_unpacklo_pd(even, odd)),
                    F64x8(_mm512_unpackhi_pd(even, odd)),
                ]
            }
        }
    });

    vector_real!(F64x4, __m256d, 4, "avx2", _mm256_set1_pd, _mm256_add_pd, _mm256_sub_pd,
    _mm256_mul_pd, _mm256_div_pd, _mm256_sqrt_pd, _mm256_max_pd,
    |a, b| gt _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_GT_OQ>(a, b)) as u64,
    lt _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(a, b)) as u64,
    nle _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_NLE_UQ>(a, b)) as u64, {
        /// One 16-byte load per lane and four shuffles, where the default takes eight loads
        /// and six shuffles.
        #[inline(always)]
        fn gather_pair<'a>(f: impl Fn(usize) -> &'a [f64; 2]) -> [Self; 2] {
            // SAFETY: each `f(i)` is two consecutive `f64`s.
            unsafe {
                let l = |i: usize| _mm_loadu_pd(f(i).as_ptr());
                // [a0 b0 a2 b2] and [a1 b1 a3 b3]
                let (lo, hi) = (_mm256_set_m128d(l(2), l(0)), _mm256_set_m128d(l(3), l(1)));
                [
                    F64x4(_mm256_unpacklo_pd(lo, hi)),
                    F64x4(_mm256_unpackhi_pd(lo, hi)),
                ]
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vector types' `gather_cx` and `gather_pair` equal the default (lane by lane, bit
    /// for bit), whichever lane reads which element.
    #[test]
    fn the_gathers_match_the_default() {
        let zs: Vec<Cx<f64>> = (0..8)
            .map(|i| Cx::new(1.5 * i as f64 - 3.25, -0.125 * i as f64 + 1e-300))
            .collect();
        let pairs: Vec<[f64; 2]> = zs.iter().map(|z| [z.im * 7.0, -z.re]).collect();
        let order = [5usize, 0, 7, 2, 2, 6, 1, 3];
        let want = |i: usize| (zs[order[i]].re, zs[order[i]].im);
        let l = Lanes::<8>::gather_cx(|i| &zs[order[i]]);
        let [a, b] = Lanes::<8>::gather_pair(|i| &pairs[order[i]]);
        for i in 0..8 {
            assert_eq!((l.re.lane(i), l.im.lane(i)), want(i));
            assert_eq!([a.lane(i), b.lane(i)], pairs[order[i]]);
        }
        fn check<L: Simd>(l: Cx<L>, [a, b]: [L; 2], d: &Cx<Lanes<8>>, p: [&Lanes<8>; 2]) {
            for i in 0..L::LANES {
                let got = [l.re.lane(i), l.im.lane(i), a.lane(i), b.lane(i)];
                let want = [d.re.lane(i), d.im.lane(i), p[0].lane(i), p[1].lane(i)];
                assert_eq!(got.map(f64::to_bits), want.map(f64::to_bits), "lane {i}");
            }
        }
        #[cfg(target_arch = "x86_64")]
        {
            let z = |i: usize| &zs[order[i]];
            let q = |i: usize| &pairs[order[i]];
            if std::arch::is_x86_feature_detected!("avx2") {
                use x86::F64x4 as V;
                check(V::gather_cx(z), V::gather_pair(q), &l, [&a, &b]);
            }
            if std::arch::is_x86_feature_detected!("avx512f") {
                use x86::F64x8 as V;
                check(V::gather_cx(z), V::gather_pair(q), &l, [&a, &b]);
            }
        }
    }
}
