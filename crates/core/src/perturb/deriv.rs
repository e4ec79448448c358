//! The derivative of an orbit with respect to the pixel ([`Deriv`]): the scheme's step program
//! run on derivative registers beside any machine that knows the registers' values, so that the
//! distance estimate comes from the same program as the values, for every scheme at once.
//!
//! With `p` the pixel's parameter (`c` for Mandelbrot images, `x₀` for Julia images) and
//! `D_r = ∂r/∂p` for every register `r`, the two operations of a step differentiate as
//!
//! - `T`: `D_dst = n·u^{n−1}·D_src + e`, `u` the value of `src` and `e = ∂c/∂p` (1 for
//!   Mandelbrot images, 0 for Julia images);
//! - `w·a + (1−w)·b`, `S z = s z + t` and `S⁻¹`: linear, so `D_dst = w·D_a + (1−w)·D_b`,
//!   `s·D_src` and `D_r/s`.
//!
//! The value `u` comes from the machine the derivative runs beside: a value machine
//! ([`Machine`](crate::scheme::Machine), `u` its register) or a delta machine ([`DeltaMachine`],
//! `u = X + δ`, the reference's stage plus the pixel's delta). Renderers seed `D` and `e` in
//! units of their pixel spacing (`∂x/∂pixel`), which stays in `f64`'s range at depths where
//! `∂x/∂c` does not.

use super::*;

/// A machine whose registers have values the derivative of `T` can read.
pub trait Values<R: Real>: Ops {
    /// `out = ` the value of register `r` (`X`, `Y` or `Z`) now.
    fn value_into(&mut self, r: Reg, out: &mut Cx<R>);
}

impl<R: Real> Values<R> for crate::scheme::Machine<R> {
    #[inline(always)]
    fn value_into(&mut self, r: Reg, out: &mut Cx<R>) {
        out.set(self.reg(r));
    }
}

impl<R: Real> Values<R> for DeltaMachine<R> {
    #[inline(always)]
    fn value_into(&mut self, r: Reg, out: &mut Cx<R>) {
        self.settle();
        out.assign_add(ref_of(&self.refs, r), &self.d[r as usize]);
    }
}

/// The derivative registers of one pixel (see the module doc).
#[derive(Clone, Debug)]
pub struct Deriv<R: Real> {
    d: [Cx<R>; 5],
    /// `∂c/∂p` in the derivative's units.
    e: Cx<R>,
    n: u32,
    /// `n` in `R`.
    n_r: R,
    weights: Weights<R>,
    scratch: Scratch<R>,
    u: Cx<R>,
    p: Cx<R>,
}

impl<R: Real> Deriv<R> {
    /// Derivative registers for `params` with `∂c/∂p = e` and `∂x/∂p = 0`.
    pub fn new(params: &SchemeParams, e: &Cx<R>, ctx: &R::Ctx) -> Self {
        let z = Cx::zero(ctx);
        Deriv {
            d: std::array::from_fn(|_| z.clone()),
            e: e.clone(),
            n: params.n,
            n_r: R::from_f64(f64::from(params.n), ctx),
            weights: Weights::new(params, ctx),
            scratch: Scratch::new(ctx),
            u: z.clone(),
            p: z,
        }
    }

    /// `∂x/∂p`.
    #[inline(always)]
    pub fn get(&self) -> &Cx<R> {
        &self.d[Reg::X as usize]
    }

    #[inline(always)]
    pub fn set(&mut self, d: &Cx<R>) {
        self.d[Reg::X as usize].set(d);
    }

    /// `∂c/∂p`.
    #[inline(always)]
    pub fn seed(&self) -> &Cx<R> {
        &self.e
    }

    #[inline(always)]
    pub fn set_seed(&mut self, e: &Cx<R>) {
        self.e.set(e);
    }

    /// One step beside a delta machine: `δ ← F(X_k + δ) − X_{k+1}` and `D ← ∂F/∂x·D + ∂F/∂c·e`.
    #[inline(always)]
    pub fn step_delta<S: Scheme>(&mut self, dm: &mut DeltaMachine<R>, r: &RefStep<R>) {
        dm.refs.x.set(&r.x);
        for i in 0..S::STAGES {
            dm.refs.stages[i].set(&r.stages[i]);
        }
        debug_assert!(dm.pending.is_none());
        S::step(&mut Tandem {
            m: &mut *dm,
            dv: self,
        });
        dm.settle();
    }

    /// One step beside a value machine: `x ← F(x)` and its derivative.
    #[inline(always)]
    pub fn step_values<S: Scheme>(&mut self, m: &mut crate::scheme::Machine<R>) {
        S::step(&mut Tandem { m, dv: self });
    }

    /// `D_dst = n·u^{n−1}·D_src + e` with `u` in `self.u`.
    #[inline(always)]
    fn t(&mut self, dst: Reg, src: Reg) {
        if self.n == 2 {
            self.p.set(&self.u);
            self.p.re.mul2_assign();
            self.p.im.mul2_assign();
        } else {
            self.p.assign_powi(&self.u, self.n - 1, &mut self.scratch);
            self.p.scale_assign(&self.n_r);
        }
        let [d, s] = self
            .d
            .get_disjoint_mut([dst as usize, src as usize])
            .expect("T needs distinct registers");
        d.assign_mul(&self.p, s);
        d.add_assign(&self.e);
    }
}

/// A machine and the derivative registers stepped together by one program.
struct Tandem<'a, M, R: Real> {
    m: &'a mut M,
    dv: &'a mut Deriv<R>,
}

impl<R: Real, M: Values<R>> Ops for Tandem<'_, M, R> {
    #[inline(always)]
    fn has_jungck_s(&self) -> bool {
        self.m.has_jungck_s()
    }

    #[inline(always)]
    fn swap(&mut self, a: Reg, b: Reg) {
        self.m.swap(a, b);
        self.dv.d.swap(a as usize, b as usize);
    }

    /// The derivative first: it reads `src`'s value, which the machine's `T` leaves alone but
    /// a later operation may not.
    #[inline(always)]
    fn t(&mut self, dst: Reg, src: Reg) {
        self.m.value_into(src, &mut self.dv.u);
        self.dv.t(dst, src);
        self.m.t(dst, src);
    }

    #[inline(always)]
    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg) {
        self.m.mix(dst, w, a, b);
        mix_regs(&mut self.dv.d, &self.dv.weights, dst, w, a, b);
    }

    #[inline(always)]
    fn s_apply(&mut self, dst: Reg, src: Reg) {
        self.m.s_apply(dst, src);
        let (s, _) = self.dv.weights.s.as_ref().expect("Jungck map");
        let [d, x] = self
            .dv
            .d
            .get_disjoint_mut([dst as usize, src as usize])
            .expect("S needs distinct registers");
        d.assign_mul(s, x);
    }

    #[inline(always)]
    fn s_solve(&mut self, r: Reg) {
        self.m.s_solve(r);
        let (_, inv) = self.dv.weights.s.as_ref().expect("Jungck map");
        self.dv.d[r as usize].mul_assign(inv, &mut self.dv.scratch);
    }
}

/// The derivative of a BLA jump `δ' = δ·(A + AA·δ + AB·Δc) + Δc·(B + BB·Δc)`
/// ([`quad_step`]) at the delta *before* it: `D' = D·(A + 2AA·δ + AB·Δc) + e·(B + AB·δ +
/// 2BB·Δc)`, with `D = ∂δ/∂p` and `e = ∂Δc/∂p`. The terms the approximation drops are of
/// third order in `δ` and `Δc`; their derivatives are of second order, as small against the
/// kept terms as the dropped terms are against the delta.
#[inline(always)]
pub fn quad_step_deriv<R: Real>(
    k: &Coefs<R>,
    delta: &Cx<R>,
    dc: &Cx<R>,
    deriv: &mut Cx<R>,
    e: &Cx<R>,
) {
    let ctx = delta.re.ctx();
    let mut two_d = delta.clone();
    two_d.re.mul2_assign();
    two_d.im.mul2_assign();
    let mut two_c = dc.clone();
    two_c.re.mul2_assign();
    two_c.im.mul2_assign();
    // A + 2AA·δ + AB·Δc
    let mut ga = Cx::zero(&ctx);
    ga.assign_mul(&k.aa, &two_d);
    let mut t = Cx::zero(&ctx);
    t.assign_mul(&k.ab, dc);
    ga.add_assign(&t);
    ga.add_assign(&k.a);
    // B + AB·δ + 2BB·Δc
    let mut gb = Cx::zero(&ctx);
    gb.assign_mul(&k.ab, delta);
    t.assign_mul(&k.bb, &two_c);
    gb.add_assign(&t);
    gb.add_assign(&k.b);
    let mut out = Cx::zero(&ctx);
    out.assign_mul(&ga, deriv);
    t.assign_mul(&gb, e);
    out.add_assign(&t);
    *deriv = out;
}
