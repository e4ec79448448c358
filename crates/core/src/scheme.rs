//! `T(z) = z^n + c` and the fixed-point iteration schemes over it, written once for every
//! [`Real`] type.
//!
//! A scheme step is a short program over a handful of complex registers (the iterate `X`, the
//! intermediate stages `Y` and `Z`, and scratch `A`, `B`) built from two operations: `T` and the
//! convex combination `w·a + (1−w)·b`. Each scheme is a few lines of such operations; the
//! [`Machine`] supplies them for any number type. Register indices are constants, so after
//! inlining the `f64` machine compiles to straight-line float code.

use crate::complex::{Cx, Scratch};
use crate::escape::escape_radius_without_c;
use crate::params::{SchemeKind, SchemeParams};
use crate::real::Real;

/// A register of the [`Machine`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reg {
    /// The iterate `x_k`.
    X = 0,
    /// First intermediate stage (`y_k`).
    Y = 1,
    /// Second intermediate stage (`z_k`, three-step schemes only).
    Z = 2,
    A = 3,
    B = 4,
}

/// Which weight of the scheme a combination uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum W {
    Alpha = 0,
    Beta = 1,
    Gamma = 2,
}

/// The operations scheme programs are written in. [`Machine`] executes them on values; the
/// perturbation and bilinear-approximation machines of [`crate::perturb`] execute the *same*
/// programs on differences from a reference orbit and on linear coefficients, so every scheme
/// is written once and all engines agree on what it is.
///
/// `T` only ever reads the iterate or a stage register (`X`, `Y`, `Z`), never scratch, so a
/// reference orbit that records `X_k` and the stages of step `k` is all a delta machine needs.
pub trait Ops {
    /// The Jungck map `S` is not the identity.
    fn has_jungck_s(&self) -> bool;
    fn swap(&mut self, a: Reg, b: Reg);
    /// `dst = T(src) = src^n + c`; `dst ≠ src`, `src` is `X`, `Y` or `Z`.
    fn t(&mut self, dst: Reg, src: Reg);
    /// `dst = w·a + (1−w)·b`; `dst` may be `b`, never `a`.
    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg);
    /// `dst = S(src) = s·src + t`.
    fn s_apply(&mut self, dst: Reg, src: Reg);
    /// `r = S⁻¹(r) = (r − t)/s`.
    fn s_solve(&mut self, r: Reg);
}

/// One fixed-point iteration scheme over `T`: a step `x_k → x_{k+1}` in register operations.
pub trait Scheme {
    const KIND: SchemeKind;
    /// Intermediate stages the step leaves in `Y` (and `Z`): 0, 1 or 2.
    const STAGES: usize;
    fn step<M: Ops>(m: &mut M);
}

use Reg::*;
use W::*;

/// `x' = T x`.
pub struct Picard;
impl Scheme for Picard {
    const KIND: SchemeKind = SchemeKind::Picard;
    const STAGES: usize = 0;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.swap(X, A);
    }
}

/// `x' = (1−α) x + α T x`.
pub struct Mann;
impl Scheme for Mann {
    const KIND: SchemeKind = SchemeKind::Mann;
    const STAGES: usize = 0;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(X, Alpha, A, X);
    }
}

/// `y = (1−β) x + β T x`, `x' = (1−α) x + α T y`.
pub struct Ishikawa;
impl Scheme for Ishikawa {
    const KIND: SchemeKind = SchemeKind::Ishikawa;
    const STAGES: usize = 1;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(Y, Beta, A, X);
        m.t(A, Y);
        m.mix(X, Alpha, A, X);
    }
}

/// `S y = (1−β) S x + β T x`, `S x' = (1−α) S x + α T y`, solved for `y` and `x'` with the
/// injective affine `S z = s z + t` (identity by default, when it is Ishikawa exactly).
pub struct JungckIshikawa;
impl Scheme for JungckIshikawa {
    const KIND: SchemeKind = SchemeKind::JungckIshikawa;
    const STAGES: usize = 1;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        if !m.has_jungck_s() {
            return Ishikawa::step(m);
        }
        m.t(A, X);
        m.s_apply(B, X);
        m.mix(Y, Beta, A, B);
        m.s_solve(Y);
        m.t(A, Y);
        m.mix(X, Alpha, A, B);
        m.s_solve(X);
    }
}

/// `z = (1−γ) x + γ T x`, `y = (1−β) x + β T z`, `x' = (1−α) x + α T y`.
pub struct Noor;
impl Scheme for Noor {
    const KIND: SchemeKind = SchemeKind::Noor;
    const STAGES: usize = 2;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(Z, Gamma, A, X);
        m.t(A, Z);
        m.mix(Y, Beta, A, X);
        m.t(A, Y);
        m.mix(X, Alpha, A, X);
    }
}

/// Agarwal's S-iteration: `y = (1−β) x + β T x`, `x' = (1−α) T x + α T y`.
pub struct SIteration;
impl Scheme for SIteration {
    const KIND: SchemeKind = SchemeKind::S;
    const STAGES: usize = 1;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(Y, Beta, A, X);
        m.t(B, Y);
        m.mix(X, Alpha, B, A);
    }
}

/// `z = (1−γ) x + γ T x`, `y = (1−β) z + β T z`, `x' = (1−α) y + α T y`.
pub struct Sp;
impl Scheme for Sp {
    const KIND: SchemeKind = SchemeKind::Sp;
    const STAGES: usize = 2;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(Z, Gamma, A, X);
        m.t(A, Z);
        m.mix(Y, Beta, A, Z);
        m.t(A, Y);
        m.mix(X, Alpha, A, Y);
    }
}

/// `z = (1−γ) x + γ T x`, `y = (1−β) T x + β T z`, `x' = (1−α) y + α T y`.
pub struct Cr;
impl Scheme for Cr {
    const KIND: SchemeKind = SchemeKind::Cr;
    const STAGES: usize = 2;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(Z, Gamma, A, X);
        m.t(B, Z);
        m.mix(Y, Beta, B, A);
        m.t(A, Y);
        m.mix(X, Alpha, A, Y);
    }
}

/// `y = (1−α) x + α T x`, `x' = T y`.
pub struct PicardMann;
impl Scheme for PicardMann {
    const KIND: SchemeKind = SchemeKind::PicardMann;
    const STAGES: usize = 1;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(Y, Alpha, A, X);
        m.t(X, Y);
    }
}

/// `z = (1−β) x + β T x`, `y = (1−α) x + α T z`, `x' = T y`.
pub struct PicardIshikawa;
impl Scheme for PicardIshikawa {
    const KIND: SchemeKind = SchemeKind::PicardIshikawa;
    const STAGES: usize = 2;
    #[inline(always)]
    fn step<M: Ops>(m: &mut M) {
        m.t(A, X);
        m.mix(Z, Beta, A, X);
        m.t(A, Z);
        m.mix(Y, Alpha, A, X);
        m.t(X, Y);
    }
}

/// Code that is generic over the scheme, called back with the concrete [`Scheme`] type so that
/// hot loops are monomorphised per scheme (no per-iteration dispatch).
pub trait WithScheme {
    type Output;
    fn run<S: Scheme>(self) -> Self::Output;
}

/// Calls `f.run::<S>()` for the scheme `S` of `kind`.
pub fn dispatch<F: WithScheme>(kind: SchemeKind, f: F) -> F::Output {
    match kind {
        SchemeKind::Picard => f.run::<Picard>(),
        SchemeKind::Mann => f.run::<Mann>(),
        SchemeKind::Ishikawa => f.run::<Ishikawa>(),
        SchemeKind::JungckIshikawa => f.run::<JungckIshikawa>(),
        SchemeKind::Noor => f.run::<Noor>(),
        SchemeKind::S => f.run::<SIteration>(),
        SchemeKind::Sp => f.run::<Sp>(),
        SchemeKind::Cr => f.run::<Cr>(),
        SchemeKind::PicardMann => f.run::<PicardMann>(),
        SchemeKind::PicardIshikawa => f.run::<PicardIshikawa>(),
    }
}

/// Degree of one step `F` as a polynomial in `x`: every stage applies `T` to the previous one,
/// so `F` has degree `n^(stages+1)` (`n²` for Ishikawa and Jungck–Ishikawa).
pub fn step_degree(p: &SchemeParams) -> u64 {
    u64::from(p.n).pow(stages(p.kind) as u32 + 1)
}

/// Number of intermediate stages of a scheme.
pub fn stages(kind: SchemeKind) -> usize {
    struct Stages;
    impl WithScheme for Stages {
        type Output = usize;
        fn run<S: Scheme>(self) -> usize {
            S::STAGES
        }
    }
    dispatch(kind, Stages)
}

/// The Jungck map in number type `R`: `s`, `t` and `1/s`.
#[derive(Clone, Debug)]
struct JungckS<R> {
    s: Cx<R>,
    t: Cx<R>,
    inv_s: Cx<R>,
}

/// `dst = w·a + (1−w)·b` on a register file (`wc = 1 − w`). Values, deltas and linear
/// coefficients all mix linearly, so every [`Ops`] machine shares it.
#[inline(always)]
pub(crate) fn mix_registers<R: Real>(
    regs: &mut [Cx<R>; 5],
    wi: &R,
    wc: &R,
    dst: Reg,
    a: Reg,
    b: Reg,
) {
    if dst == b {
        let [d, a] = regs
            .get_disjoint_mut([dst as usize, a as usize])
            .expect("mix: dst must differ from a");
        d.scale_assign(wc);
        d.add_scaled(wi, a);
    } else {
        let [d, a, b] = regs
            .get_disjoint_mut([dst as usize, a as usize, b as usize])
            .expect("mix needs distinct registers");
        d.assign_scaled(wc, b);
        d.add_scaled(wi, a);
    }
}

/// The registers and constants of one scheme in one number type: everything a step needs, so
/// that stepping allocates nothing. Clone one per thread.
#[derive(Clone, Debug)]
pub struct Machine<R: Real> {
    regs: [Cx<R>; 5],
    scratch: Scratch<R>,
    tmp: Cx<R>,
    n: u32,
    c: Cx<R>,
    /// `α, β, γ` and `1−α, 1−β, 1−γ`.
    w: [R; 3],
    wc: [R; 3],
    jungck: Option<JungckS<R>>,
    /// `R₀²`, the part of the squared escape radius that does not depend on `c`.
    r0_sq: R,
    /// `max(R₀², |c − t|², user bailout²)`.
    bailout_sq: R,
    user_bailout_sq: Option<R>,
}

impl<R: Real> Machine<R> {
    /// A machine for `params` with `T(z) = z^n + c`, every constant rounded from its exact decimal
    /// into `R` at `ctx`. The Jungck map is only materialised for the Jungck scheme, and only when
    /// it is not the identity.
    pub fn new(params: &SchemeParams, c: &Cx<R>, ctx: &R::Ctx) -> Self {
        let one = R::one(ctx);
        let weight = |d| R::from_decimal(d, ctx);
        let w = [
            weight(&params.alpha),
            weight(&params.beta),
            weight(&params.gamma),
        ];
        let wc = w.clone().map(|x| {
            let mut r = one.clone();
            r.sub_assign(&x);
            r
        });
        let jungck =
            (params.kind == SchemeKind::JungckIshikawa && !params.s_is_identity()).then(|| {
                let s = Cx::from_decimal(&params.s, ctx);
                let mut inv_s = s.clone();
                inv_s.recip_assign(&mut Scratch::new(ctx));
                JungckS {
                    s,
                    t: Cx::from_decimal(&params.t, ctx),
                    inv_s,
                }
            });
        let r0 = escape_radius_without_c(params);
        let mut r0_sq = R::from_f64(r0, ctx);
        r0_sq.mul_assign(&R::from_f64(r0, ctx));
        let zero = Cx::zero(ctx);
        let mut m = Machine {
            regs: [
                zero.clone(),
                zero.clone(),
                zero.clone(),
                zero.clone(),
                zero.clone(),
            ],
            scratch: Scratch::new(ctx),
            tmp: zero,
            n: params.n,
            c: c.clone(),
            w,
            wc,
            jungck,
            bailout_sq: r0_sq.clone(),
            r0_sq,
            user_bailout_sq: None,
        };
        m.update_bailout();
        m
    }

    /// Changes `c` (the pixel of a Mandelbrot image) and the escape radius that depends on it.
    #[inline(always)]
    pub fn set_c(&mut self, c: &Cx<R>) {
        self.c.set(c);
        self.update_bailout();
    }

    #[inline(always)]
    pub fn c(&self) -> &Cx<R> {
        &self.c
    }

    /// Raises the escape radius to at least `b` (a smaller value than the proven radius is
    /// ignored: below it, "escaped" would not be a proof).
    pub fn set_user_bailout(&mut self, b: Option<&R>) {
        self.user_bailout_sq = b.map(|b| {
            let mut s = b.clone();
            s.mul_assign(b);
            s
        });
        self.update_bailout();
    }

    #[inline(always)]
    fn update_bailout(&mut self) {
        // |c − t|² with t from the Jungck map (0 for every other scheme).
        let tmp = &mut self.tmp;
        tmp.set(&self.c);
        if let Some(j) = &self.jungck {
            tmp.sub_assign(&j.t);
        }
        tmp.norm_sqr_into(&mut self.scratch.a);
        let b = &mut self.bailout_sq;
        b.set(&self.r0_sq);
        b.max_assign(&self.scratch.a);
        if let Some(u) = &self.user_bailout_sq {
            b.max_assign(u);
        }
    }

    /// The squared escape radius in force for the current `c`.
    #[inline(always)]
    pub fn bailout_sq(&self) -> &R {
        &self.bailout_sq
    }

    pub fn degree(&self) -> u32 {
        self.n
    }

    #[inline(always)]
    pub fn x(&self) -> &Cx<R> {
        &self.regs[X as usize]
    }

    #[inline(always)]
    pub fn set_x(&mut self, x: &Cx<R>) {
        self.regs[X as usize].set(x);
    }

    /// Any register's value (the derivative of `T` reads its input, `perturb::Deriv`).
    #[inline(always)]
    pub fn reg(&self, r: Reg) -> &Cx<R> {
        &self.regs[r as usize]
    }

    /// The intermediate stage `i` (0 = `y`, 1 = `z`) of the last step.
    #[inline(always)]
    pub fn stage(&self, i: usize) -> &Cx<R> {
        &self.regs[[Y, Z][i] as usize]
    }

    /// One scheme step `x ← F(x)`.
    #[inline(always)]
    pub fn step<S: Scheme>(&mut self) {
        S::step(self)
    }

    /// `count` steps of the scheme `kind`, dispatched once (for callers that are not
    /// monomorphised per scheme; hot loops use [`Machine::step`]).
    pub fn steps(&mut self, kind: SchemeKind, count: u64) {
        struct Steps<'a, R: Real>(&'a mut Machine<R>, u64);
        impl<R: Real> WithScheme for Steps<'_, R> {
            type Output = ();
            fn run<S: Scheme>(self) {
                for _ in 0..self.1 {
                    self.0.step::<S>();
                }
            }
        }
        dispatch(kind, Steps(self, count));
    }

    /// `|x|² > bailout²`: the orbit provably escapes from here.
    #[inline(always)]
    pub fn escaped(&mut self) -> bool {
        self.regs[X as usize].norm_sqr_into(&mut self.scratch.a);
        self.scratch.a > self.bailout_sq || !self.scratch.a.is_finite()
    }

    /// `out = |x − prev|²`.
    pub fn step_size_sqr(&mut self, prev: &Cx<R>, out: &mut R) {
        self.tmp.assign_sub(&self.regs[X as usize], prev);
        self.tmp.norm_sqr_into(out);
    }
}

impl<R: Real> Ops for Machine<R> {
    #[inline(always)]
    fn has_jungck_s(&self) -> bool {
        self.jungck.is_some()
    }

    #[inline(always)]
    fn swap(&mut self, a: Reg, b: Reg) {
        self.regs.swap(a as usize, b as usize);
    }

    /// `dst = T(src) = src^n + c`; `dst ≠ src`.
    #[inline(always)]
    fn t(&mut self, dst: Reg, src: Reg) {
        let [d, s] = self
            .regs
            .get_disjoint_mut([dst as usize, src as usize])
            .expect("T needs distinct registers");
        if self.n == 2 {
            d.set(s);
            d.sqr_assign(&mut self.scratch);
        } else {
            d.assign_powi(s, self.n, &mut self.scratch);
        }
        d.add_assign(&self.c);
    }

    /// `dst = w·a + (1−w)·b`; `dst` may be `b`, never `a`.
    #[inline(always)]
    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg) {
        mix_registers(
            &mut self.regs,
            &self.w[w as usize],
            &self.wc[w as usize],
            dst,
            a,
            b,
        );
    }

    /// `dst = S(src) = s·src + t`.
    #[inline(always)]
    fn s_apply(&mut self, dst: Reg, src: Reg) {
        let j = self.jungck.as_ref().expect("Jungck map");
        let [d, s] = self
            .regs
            .get_disjoint_mut([dst as usize, src as usize])
            .expect("S needs distinct registers");
        d.assign_mul(&j.s, s);
        d.add_assign(&j.t);
    }

    /// `r = S⁻¹(r) = (r − t)/s`.
    #[inline(always)]
    fn s_solve(&mut self, r: Reg) {
        let j = self.jungck.as_ref().expect("Jungck map");
        let r = &mut self.regs[r as usize];
        r.sub_assign(&j.t);
        r.mul_assign(&j.inv_s, &mut self.scratch);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decimal::Decimal;

    fn params(kind: SchemeKind, n: u32) -> SchemeParams {
        let d = |s: &str| s.parse::<Decimal>().unwrap();
        SchemeParams::new(kind, n, d("0.7"), d("0.4"), d("0.9")).unwrap()
    }

    /// The same step written out directly with num-like f64 arithmetic, to check the register
    /// programs against the textbook formulas.
    fn reference_step(p: &SchemeParams, x: (f64, f64), c: (f64, f64)) -> (f64, f64) {
        type C = (f64, f64);
        let n = p.n;
        let t = |z: C| {
            let mut r = (1.0, 0.0);
            for _ in 0..n {
                r = (r.0 * z.0 - r.1 * z.1, r.0 * z.1 + r.1 * z.0);
            }
            (r.0 + c.0, r.1 + c.1)
        };
        let mix = |w: f64, a: C, b: C| (w * a.0 + (1.0 - w) * b.0, w * a.1 + (1.0 - w) * b.1);
        let (a, b, g) = (0.7, 0.4, 0.9);
        match p.kind {
            SchemeKind::Picard => t(x),
            SchemeKind::Mann => mix(a, t(x), x),
            SchemeKind::Ishikawa | SchemeKind::JungckIshikawa => {
                let y = mix(b, t(x), x);
                mix(a, t(y), x)
            }
            SchemeKind::Noor => {
                let z = mix(g, t(x), x);
                let y = mix(b, t(z), x);
                mix(a, t(y), x)
            }
            SchemeKind::S => {
                let y = mix(b, t(x), x);
                mix(a, t(y), t(x))
            }
            SchemeKind::Sp => {
                let z = mix(g, t(x), x);
                let y = mix(b, t(z), z);
                mix(a, t(y), y)
            }
            SchemeKind::Cr => {
                let z = mix(g, t(x), x);
                let y = mix(b, t(z), t(x));
                mix(a, t(y), y)
            }
            SchemeKind::PicardMann => t(mix(a, t(x), x)),
            SchemeKind::PicardIshikawa => {
                let z = mix(b, t(x), x);
                t(mix(a, t(z), x))
            }
        }
    }

    struct OneStep<'a>(&'a SchemeParams, (f64, f64), (f64, f64));
    impl WithScheme for OneStep<'_> {
        type Output = (f64, f64);
        fn run<S: Scheme>(self) -> (f64, f64) {
            let c = Cx::<f64>::from_f64(self.2.0, self.2.1, &());
            let mut m = Machine::new(self.0, &c, &());
            m.set_x(&Cx::from_f64(self.1.0, self.1.1, &()));
            m.step::<S>();
            m.x().to_f64()
        }
    }

    #[test]
    fn every_scheme_matches_its_textbook_formula() {
        for kind in SchemeKind::ALL {
            for n in [2, 3, 4, 7] {
                let p = params(kind, n);
                let (x, c) = ((0.31, -0.52), (0.1, 0.05));
                let got = dispatch(kind, OneStep(&p, x, c));
                let want = reference_step(&p, x, c);
                assert!(
                    (got.0 - want.0).abs() < 1e-14 && (got.1 - want.1).abs() < 1e-14,
                    "{kind} n={n}: {got:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn jungck_with_affine_s_solves_the_implicit_equations() {
        // S y = (1−β) S x + β T x and S x' = (1−α) S x + α T y must hold for the computed y, x'.
        let s: crate::decimal::ComplexDecimal = "1.5-0.5i".parse().unwrap();
        let t: crate::decimal::ComplexDecimal = "0.2+0.1i".parse().unwrap();
        let p = params(SchemeKind::JungckIshikawa, 3)
            .with_jungck_s(s.clone(), t.clone())
            .unwrap();
        let c = Cx::<f64>::from_f64(0.1, 0.0, &());
        let mut m = Machine::new(&p, &c, &());
        let x0 = (0.3, 0.2);
        m.set_x(&Cx::from_f64(x0.0, x0.1, &()));
        m.step::<JungckIshikawa>();
        let (y, x1) = (m.stage(0).to_f64(), m.x().to_f64());
        type C = (f64, f64);
        let mul = |a: C, b: C| (a.0 * b.0 - a.1 * b.1, a.0 * b.1 + a.1 * b.0);
        let sm = |z: C| {
            let v = mul((1.5, -0.5), z);
            (v.0 + 0.2, v.1 + 0.1)
        };
        let tm = |z: C| {
            let v = mul(mul(z, z), z);
            (v.0 + 0.1, v.1)
        };
        let lhs_y = sm(y);
        let (sx, tx) = (sm(x0), tm(x0));
        let rhs_y = (0.6 * sx.0 + 0.4 * tx.0, 0.6 * sx.1 + 0.4 * tx.1);
        assert!((lhs_y.0 - rhs_y.0).abs() < 1e-14 && (lhs_y.1 - rhs_y.1).abs() < 1e-14);
        let lhs_x = sm(x1);
        let ty = tm(y);
        let rhs_x = (0.3 * sx.0 + 0.7 * ty.0, 0.3 * sx.1 + 0.7 * ty.1);
        assert!((lhs_x.0 - rhs_x.0).abs() < 1e-14 && (lhs_x.1 - rhs_x.1).abs() < 1e-14);
    }

    #[test]
    fn unit_weights_give_t_of_t_bit_for_bit() {
        let one = Decimal::one();
        let p = SchemeParams::new(SchemeKind::Ishikawa, 2, one.clone(), one.clone(), one).unwrap();
        let c = Cx::<f64>::from_f64(-0.5, 0.3, &());
        let mut m = Machine::new(&p, &c, &());
        let mut z = (0.0f64, 0.0f64);
        for _ in 0..50 {
            m.step::<Ishikawa>();
            for _ in 0..2 {
                z = ((z.0 + z.1) * (z.0 - z.1) + c.re, 2.0 * z.0 * z.1 + c.im);
            }
            assert_eq!(m.x().to_f64(), z);
        }
    }
}
