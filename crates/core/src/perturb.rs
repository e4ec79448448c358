//! Perturbation and bilinear approximation of a scheme step, written once for every scheme by
//! executing the scheme's own register program ([`Ops`]) on other things than values.
//!
//! A pixel's orbit is `x_k = X_m + δ` with `X` a reference orbit computed in MPFR. The
//! [`DeltaMachine`] runs the step program on the deltas of every register:
//!
//! - `T`: `T(X + δ) − T(X) = δ · Σ_{j=0}^{n−1} (X+δ)^j X^{n−1−j}` `+ Δc` — the exact difference
//!   `Σ_{j≥1} C(n,j) X^{n−j} δ^j` in a form without cancellation (`2X + δ` times `δ` for n = 2);
//! - `w·a + (1−w)·b` and `S` are affine, so their deltas are `w·δa + (1−w)·δb` and `s·δ`.
//!
//! The [`QuadMachine`] runs the same program on second-order coefficients (`δ_reg ≈ a·δx +
//! b·Δc + aa·δx² + ab·δx·Δc + bb·Δc²`) to get one step's approximation and the bounds
//! ([`Validity`]) that give the radius in `|δx|` within which it holds; [`Bla::then`] merges
//! two. The [`LinearMachine`] (first order only) serves the nucleus search. The derivation
//! of the radius is in `docs/math.md` §8.4.

use crate::complex::{Cx, Scratch};
use crate::params::{SchemeKind, SchemeParams};
use crate::real::Real;
use crate::scheme::{Ops, Reg, Scheme, W, WithScheme, dispatch};
use crate::xfloat::Fx;
use rayon::prelude::*;

/// The reference values one step needs: `X_k` and the stages `Y_k`, `Z_k` of step `k`.
#[derive(Clone, Debug, PartialEq)]
pub struct RefStep<R> {
    pub x: Cx<R>,
    pub stages: [Cx<R>; 2],
}

/// The weights of a scheme in `R`, and the Jungck map's `s` and `1/s` when it is not the
/// identity (its `t` cancels in every difference).
#[derive(Clone, Debug)]
pub(crate) struct Weights<R: Real> {
    pub(crate) w: [R; 3],
    pub(crate) wc: [R; 3],
    pub(crate) s: Option<(Cx<R>, Cx<R>)>,
}

impl<R: Real> Weights<R> {
    pub(crate) fn new(p: &SchemeParams, ctx: &R::Ctx) -> Self {
        let one = R::one(ctx);
        let w = [&p.alpha, &p.beta, &p.gamma].map(|d| R::from_decimal(d, ctx));
        let wc = w.clone().map(|x| {
            let mut r = one.clone();
            r.sub_assign(&x);
            r
        });
        let s = (p.kind == SchemeKind::JungckIshikawa && !p.s_is_identity()).then(|| {
            let s = Cx::from_decimal(&p.s, ctx);
            let mut inv = s.clone();
            inv.recip_assign(&mut Scratch::new(ctx));
            (s, inv)
        });
        Weights { w, wc, s }
    }
}

/// Index of a stage register in [`RefStep`] (`X` is separate).
#[inline(always)]
fn ref_of<R>(r: &RefStep<R>, src: Reg) -> &Cx<R> {
    match src {
        Reg::X => &r.x,
        Reg::Y => &r.stages[0],
        Reg::Z => &r.stages[1],
        _ => unreachable!("T reads only X, Y or Z"),
    }
}

/// The deltas of every register against a reference step (see the module doc).
#[derive(Clone, Debug)]
pub struct DeltaMachine<R: Real> {
    d: [Cx<R>; 5],
    refs: RefStep<R>,
    dc: Cx<R>,
    n: u32,
    weights: Weights<R>,
    scratch: Scratch<R>,
    u: Cx<R>,
    acc: Cx<R>,
    pu: Cx<R>,
    /// `w·Δc` for each weight (see [`DeltaMachine::mix`]).
    wdc: [Cx<R>; 3],
    /// `T`'s delta into `.0` from `.1`, still to be formed from `acc` (see
    /// [`DeltaMachine::mix`]).
    pending: Option<(Reg, Reg)>,
}

impl<R: Real> DeltaMachine<R> {
    /// `dc` is `Δc`, the pixel's offset in `c` (zero for Julia sets).
    pub fn new(params: &SchemeParams, dc: &Cx<R>, ctx: &R::Ctx) -> Self {
        let z = Cx::zero(ctx);
        let mut m = DeltaMachine {
            d: std::array::from_fn(|_| z.clone()),
            refs: RefStep {
                x: z.clone(),
                stages: [z.clone(), z.clone()],
            },
            dc: z.clone(),
            n: params.n,
            weights: Weights::new(params, ctx),
            scratch: Scratch::new(ctx),
            u: z.clone(),
            acc: z.clone(),
            pu: z.clone(),
            wdc: [z.clone(), z.clone(), z],
            pending: None,
        };
        m.set_dc(dc);
        m
    }

    #[inline(always)]
    pub fn delta(&self) -> &Cx<R> {
        &self.d[Reg::X as usize]
    }

    #[inline(always)]
    pub fn set_delta(&mut self, d: &Cx<R>) {
        self.d[Reg::X as usize].set(d);
    }

    #[inline(always)]
    pub fn dc(&self) -> &Cx<R> {
        &self.dc
    }

    /// A new pixel's `Δc` (the machine is cloned per pixel from one template).
    #[inline(always)]
    pub fn set_dc(&mut self, dc: &Cx<R>) {
        self.dc.set(dc);
        for (wdc, w) in self.wdc.iter_mut().zip(&self.weights.w) {
            wdc.assign_scaled(w, dc);
        }
    }

    /// One step `δ ← F(X_k + δ) − X_{k+1}` against reference step `r`.
    #[inline(always)]
    pub fn step<S: Scheme>(&mut self, r: &RefStep<R>) {
        self.refs.x.set(&r.x);
        for i in 0..S::STAGES {
            self.refs.stages[i].set(&r.stages[i]);
        }
        // (Always `None` between steps; saying so lets the optimiser fold every `settle`.)
        debug_assert!(self.pending.is_none());
        self.pending = None;
        S::step(self);
        self.settle();
    }

    /// Forms a pending `T` delta: `δ_dst = δ_src·acc + Δc`.
    #[inline(always)]
    fn settle(&mut self) {
        if let Some((dst, src)) = self.pending.take() {
            let [d, s] = self
                .d
                .get_disjoint_mut([dst as usize, src as usize])
                .expect("T needs distinct registers");
            d.assign_mul(s, &self.acc);
            d.add_assign(&self.dc);
        }
    }
}

impl<R: Real> Ops for DeltaMachine<R> {
    #[inline(always)]
    fn has_jungck_s(&self) -> bool {
        self.weights.s.is_some()
    }

    #[inline(always)]
    fn swap(&mut self, a: Reg, b: Reg) {
        self.settle();
        self.d.swap(a as usize, b as usize);
    }

    /// Computes `acc` with `T(X+δ) − T(X) = δ·acc`; the delta itself is formed by the `mix`
    /// that follows, or by [`DeltaMachine::settle`] before anything else reads it.
    #[inline(always)]
    fn t(&mut self, dst: Reg, src: Reg) {
        self.settle();
        debug_assert_ne!(dst, src, "T needs distinct registers");
        let x = ref_of(&self.refs, src);
        let s = &self.d[src as usize];
        let acc = &mut self.acc;
        if self.n == 2 {
            // (X+δ)² − X² = δ·(2X + δ)
            acc.set(x);
            acc.re.mul2_assign();
            acc.im.mul2_assign();
            acc.add_assign(s);
        } else {
            // Σ_{j<n} u^j X^{n−1−j} with u = X + δ, by S_j = S_{j−1}·X + u^j.
            self.u.set(x);
            self.u.add_assign(s);
            acc.set(&self.u);
            acc.add_assign(x);
            self.pu.set(&self.u);
            for _ in 2..self.n {
                acc.mul_assign(x, &mut self.scratch);
                self.pu.mul_assign(&self.u, &mut self.scratch);
                acc.add_assign(&self.pu);
            }
        }
        self.pending = Some((dst, src));
    }

    /// `w·a + (1−w)·b` where `a` is the `T` delta just computed, `δ_src·acc + Δc`, is formed
    /// as `(w·δ_src)·acc + (w·Δc + (1−w)·δ_b)`: `w·δ_src` runs beside `acc` and the last sum
    /// off the delta's dependency chain, which is then one add, one complex product and one
    /// add per stage instead of two adds more and a scaling (multi-stage schemes are bound by
    /// that chain's latency). `a` itself is formed too, for programs that read it later; where
    /// none does, the optimiser drops it.
    #[inline(always)]
    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg) {
        let Some((p, src)) = self.pending.filter(|&(p, _)| p == a) else {
            self.settle();
            return mix_regs(&mut self.d, &self.weights, dst, w, a, b);
        };
        debug_assert_eq!(p, a);
        let wi = w as usize;
        self.u
            .assign_scaled(&self.weights.w[wi], &self.d[src as usize]);
        self.pu
            .assign_scaled(&self.weights.wc[wi], &self.d[b as usize]);
        self.pu.add_assign(&self.wdc[wi]);
        self.settle();
        let d = &mut self.d[dst as usize];
        d.assign_mul(&self.u, &self.acc);
        d.add_assign(&self.pu);
    }

    #[inline(always)]
    fn s_apply(&mut self, dst: Reg, src: Reg) {
        self.settle();
        let (s, _) = self.weights.s.as_ref().expect("Jungck map");
        let [d, x] = self
            .d
            .get_disjoint_mut([dst as usize, src as usize])
            .expect("S needs distinct registers");
        d.assign_mul(s, x);
    }

    #[inline(always)]
    fn s_solve(&mut self, r: Reg) {
        self.settle();
        let (_, inv) = self.weights.s.as_ref().expect("Jungck map");
        self.d[r as usize].mul_assign(inv, &mut self.scratch);
    }
}

#[inline(always)]
fn mix_regs<R: Real>(regs: &mut [Cx<R>; 5], wt: &Weights<R>, dst: Reg, w: W, a: Reg, b: Reg) {
    crate::scheme::mix_registers(regs, &wt.w[w as usize], &wt.wc[w as usize], dst, a, b);
}

/// The coefficients of a second-order approximation of the delta after some steps, in the
/// delta `δ` and the pixel's `Δc` before them:
/// `δ' ≈ A·δ + B·Δc + AA·δ² + AB·δ·Δc + BB·Δc²` (Julia views: `Δc = 0`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Coefs<R> {
    pub a: Cx<R>,
    pub b: Cx<R>,
    pub aa: Cx<R>,
    pub ab: Cx<R>,
    pub bb: Cx<R>,
}

impl Coefs<Fx> {
    /// `self` followed by `next`, to second order: `next` applied to `self`'s output
    /// `L + Q` (linear and quadratic parts) keeps `A₂(L + Q) + AA₂L² + AB₂·L·Δc + BB₂Δc²`
    /// and drops the third- and fourth-order rest.
    fn then(&self, next: &Coefs<Fx>) -> Coefs<Fx> {
        let mut s = Scratch::new(&());
        let (a1, b1) = (&self.a, &self.b);
        let a = cx_mul(&next.a, a1, &mut s);
        let mut b = cx_mul(&next.a, b1, &mut s);
        b.add_assign(&next.b);
        let mut aa = cx_mul(&next.a, &self.aa, &mut s);
        aa.add_assign(&cx_mul(&next.aa, &cx_mul(a1, a1, &mut s), &mut s));
        let mut ab = cx_mul(&next.a, &self.ab, &mut s);
        let mut two_a1b1 = cx_mul(a1, b1, &mut s);
        two_a1b1.scale_assign(&Fx::from(2.0));
        ab.add_assign(&cx_mul(&next.aa, &two_a1b1, &mut s));
        ab.add_assign(&cx_mul(&next.ab, a1, &mut s));
        let mut bb = cx_mul(&next.a, &self.bb, &mut s);
        bb.add_assign(&cx_mul(&next.aa, &cx_mul(b1, b1, &mut s), &mut s));
        bb.add_assign(&cx_mul(&next.ab, b1, &mut s));
        bb.add_assign(&next.bb);
        Coefs { a, b, aa, ab, bb }
    }

    fn to_f64(self) -> Option<Coefs<f64>> {
        let f = |z: Cx<Fx>| {
            let (re, im) = z.to_f64();
            (re.is_finite() && im.is_finite()).then_some(Cx::new(re, im))
        };
        Some(Coefs {
            a: f(self.a)?,
            b: f(self.b)?,
            aa: f(self.aa)?,
            ab: f(self.ab)?,
            bb: f(self.bb)?,
        })
    }
}

/// Where an approximation holds, as bounds over the `T` operations it covers (`docs/math.md`
/// §8.4): at each `T` the input's coefficients (in the approximation's own input `δ`) divided
/// by that `T`'s budget. `acc` bounds the quadratic part of every `T` input (`[a, aa, ab,
/// bb]` over `ε|X|/(n−1)`: the terms the second order drops stay `ε`-relative), `size` the
/// whole input (`[a, b, aa, ab, bb]` over `κ|X|`: `|δ_l| ≤ κ|X_l|` at every covered index,
/// which the escape guard and the cubic terms of `n ≥ 3` need). Maxima over the `T`s, so
/// that two approximations merge without going back to their steps; the `a` bounds are for
/// an input that itself has a quadratic part (the second half of a merge).
#[derive(Clone, Copy, Debug)]
pub struct Validity {
    acc: [Fx; 4],
    size: [Fx; 5],
}

impl Validity {
    const NONE: Validity = Validity {
        acc: [Fx::ZERO; 4],
        size: [Fx::ZERO; 5],
    };

    /// The validity of `first` followed by `second`, whose `T` inputs, in `first`'s input,
    /// have the coefficients of [`Coefs::then`]: bounded term by term.
    fn then(&self, first: &Coefs<Fx>, second: &Validity) -> Validity {
        let (a1, b1) = (abs(&first.a), abs(&first.b));
        let (aa1, ab1, bb1) = (abs(&first.aa), abs(&first.ab), abs(&first.bb));
        // (g_a, g_aa, g_ab, g_bb) of the second half → its T inputs' quadratic parts.
        let quad = |ga: Fx, gaa: Fx, gab: Fx, gbb: Fx| -> [Fx; 3] {
            let mut aa = fx_mul(ga, aa1);
            aa.add_assign(&fx_mul(gaa, fx_mul(a1, a1)));
            let mut ab = fx_mul(ga, ab1);
            ab.add_assign(&fx_mul(fx_mul(gaa, a1), fx_mul(b1, Fx::from(2.0))));
            ab.add_assign(&fx_mul(gab, a1));
            let mut bb = fx_mul(ga, bb1);
            bb.add_assign(&fx_mul(gaa, fx_mul(b1, b1)));
            bb.add_assign(&fx_mul(gab, b1));
            bb.add_assign(&gbb);
            [aa, ab, bb]
        };
        let max = |x: Fx, y: Fx| if y > x { y } else { x };
        let g = &second.acc;
        let [gaa, gab, gbb] = quad(g[0], g[1], g[2], g[3]);
        let h = &second.size;
        let [haa, hab, hbb] = quad(h[0], h[2], h[3], h[4]);
        let mut hb = fx_mul(h[0], b1);
        hb.add_assign(&h[1]);
        let (f, e) = (&self.acc, &self.size);
        Validity {
            acc: [
                max(f[0], fx_mul(g[0], a1)),
                max(f[1], gaa),
                max(f[2], gab),
                max(f[3], gbb),
            ],
            size: [
                max(e[0], fx_mul(h[0], a1)),
                max(e[1], hb),
                max(e[2], haa),
                max(e[3], hab),
                max(e[4], hbb),
            ],
        }
    }

    /// The largest `|δ|` for which both bounds hold with `|Δc| ≤ dc_max` (0 if none).
    fn radius(&self, dc_max: Fx) -> Fx {
        let c2 = fx_mul(dc_max, dc_max);
        let (g, h) = (&self.acc, &self.size);
        let acc = solve(g[1], fx_mul(g[2], dc_max), fx_mul(g[3], c2));
        let mut lin = h[0];
        lin.add_assign(&fx_mul(h[3], dc_max));
        let mut con = fx_mul(h[1], dc_max);
        con.add_assign(&fx_mul(h[4], c2));
        let size = solve(h[2], lin, con);
        if acc < size { acc } else { size }
    }
}

/// The largest `t ≥ 0` with `α t² + β t + γ ≤ 1` (`α, β, γ ≥ 0`): `2(1−γ)/(β + √(β² +
/// 4α(1−γ)))`, the root without cancellation; 0 if `γ ≥ 1`, `+∞` if `α = β = 0`.
fn solve(alpha: Fx, beta: Fx, gamma: Fx) -> Fx {
    let one = Fx::from(1.0);
    let mut room = one;
    room.sub_assign(&gamma);
    if room <= Fx::ZERO {
        return Fx::ZERO;
    }
    let mut disc = beta;
    disc.mul_assign(&beta);
    let mut t = alpha;
    t.mul_assign(&room);
    t.mul_assign(&Fx::from(4.0));
    disc.add_assign(&t);
    disc.sqrt_assign();
    disc.add_assign(&beta);
    if disc.is_zero() {
        return Fx::from(f64::INFINITY);
    }
    room.mul_assign(&Fx::from(2.0));
    room.div_assign(&disc);
    room
}

/// `|δ_l| ≤ κ|X_l|` inside every approximation (for `n ≥ 3` also `√(6ε/((n−1)(n−2)))`, where
/// the cubic term of `T` reaches `ε`): the bound the escape guard relies on.
pub const BLA_KAPPA: f64 = 1.0 / 1024.0;

/// A second-order approximation of `len` steps from reference index `k`: for `|δx| < r`,
/// `δx_{k+len} = A·δx_k + B·Δc + AA·δx_k² + AB·δx_k·Δc + BB·Δc²` to relative accuracy about
/// `ε` (`docs/math.md` §8.4). (The name stays: it is the bilinear approximation's table.)
#[derive(Clone, Copy, Debug)]
pub struct Bla {
    pub k: Coefs<Fx>,
    pub r: Fx,
    pub len: u32,
    /// `r²` in `f64` (0 when it underflows: such entries are only usable by `Fx` deltas).
    pub r2_f64: f64,
    /// The coefficients in `f64` when all are finite there, for deltas that live in `f64`.
    pub k_f64: Option<Coefs<f64>>,
    /// The largest `|X_l|²` of the reference over the indices the entry covers. A jump skips
    /// the escape tests of those indices, so it is only taken where no pixel within the radius
    /// can have escaped: inside the radius `|δ_l| ≤ κ|X_l|` at every covered index (every
    /// scheme step starts with `T(x)`, whose input the radius holds within `κ|X|`), so
    /// `x2_max·(1 + κ + 3ε)² < R²` rules an escape out (see [`BlaTable::jump_guard`]).
    pub x2_max: f64,
    /// The `|δ|²` below which the quadratic terms are under `2⁻⁶⁴` of the linear ones (for
    /// every `|Δc|` of the image as well): there the jump need not compute them, as their sum
    /// is below the rounding of the linear products themselves. `Fx` deltas (`|δ| < 1e-290`)
    /// are nearly always there, and their jump does two shared-exponent products instead of
    /// five. (Set when the entry is stored: [`Built::stored`].)
    pub lin_nd: Fx,
}

/// [`Bla::r2_f64`] of a radius `r`: rounded to `f64` first, then squared.
fn f64_r2(r: Fx) -> f64 {
    let rf = r.to_f64();
    rf * rf
}

/// A table entry while the table is built: the entry and the [`Validity`] bounds that merging
/// needs. The stored entries (~300 bytes) drop the bounds (144 bytes), which no lookup reads.
#[derive(Clone, Copy, Debug)]
struct Built {
    bla: Bla,
    valid: Validity,
}

impl Built {
    /// `self` followed by `next`: the coefficients of [`Coefs::then`], and the radius of
    /// the merged bounds (at most `self`'s: the bounds only grow).
    fn then(&self, next: &Built, dc_max: Fx) -> Built {
        let (a, b) = (&self.bla, &next.bla);
        let (valid, r) = self.then_bounds(next, dc_max);
        Built {
            bla: Bla::new(a.k.then(&b.k), r, a.len + b.len, a.x2_max.max(b.x2_max)),
            valid,
        }
    }

    /// The bounds and radius of [`Built::then`].
    #[inline(always)]
    fn then_bounds(&self, next: &Built, dc_max: Fx) -> (Validity, Fx) {
        let valid = self.valid.then(&self.bla.k, &next.valid);
        let r = valid.radius(dc_max);
        (valid, if r < self.bla.r { r } else { self.bla.r })
    }

    /// `Rung::of(&self.then(next, dc_max).bla)` without the merged coefficients, which a
    /// chain's pass key does not read: about half of a merge's instructions (its thirteen
    /// complex products and their `f64` copies), in one merge in three of the table build's.
    fn then_rung(&self, next: &Built, dc_max: Fx) -> Rung {
        let (_, r) = self.then_bounds(next, dc_max);
        Rung::of_radius(r, f64_r2(r), self.bla.x2_max.max(next.bla.x2_max))
    }

    /// The entry as the table stores it: without the bounds, with its [`Bla::lin_nd`] (only
    /// stored entries are jumped with, so the chains and pass tests of the build skip it).
    fn stored(&self, dc_max: Fx) -> Bla {
        let b = &self.bla;
        Bla {
            lin_nd: Bla::linear_below(&b.k, b.r, dc_max),
            ..*b
        }
    }
}

impl Bla {
    /// An entry with its `f64` copies filled in (`lin_nd` 0, the full jump, until
    /// [`Built::stored`]).
    fn new(k: Coefs<Fx>, r: Fx, len: u32, x2_max: f64) -> Bla {
        Bla {
            k,
            r,
            len,
            r2_f64: f64_r2(r),
            k_f64: k.to_f64(),
            x2_max,
            lin_nd: Fx::ZERO,
        }
    }

    /// [`Bla::lin_nd`]: with `u = 2⁻⁶⁴`, `|AA||δ| ≤ u|A|`, `|AB||Δc| ≤ u|A|` and
    /// `|BB||Δc| ≤ u|B|` bound the dropped terms by `2u(|Aδ| + |BΔc|)` (0 if the `Δc` terms
    /// are too large; at most `r²`, the entry's own bound).
    fn linear_below(k: &Coefs<Fx>, r: Fx, dc_max: Fx) -> Fx {
        let u = Fx::new(1.0, -64);
        let (a, b) = (abs(&k.a), abs(&k.b));
        let (aa, ab, bb) = (abs(&k.aa), abs(&k.ab), abs(&k.bb));
        if fx_mul(ab, dc_max) > fx_mul(u, a) || fx_mul(bb, dc_max) > fx_mul(u, b) {
            return Fx::ZERO;
        }
        let mut lin = fx_mul(u, a);
        if lin >= fx_mul(aa, r) {
            lin = r;
        } else {
            lin.div_assign(&aa);
        }
        fx_mul(lin, lin)
    }

    /// The jump of a delta with `|δ|² = nd`.
    #[inline(always)]
    pub fn apply(&self, delta: &mut Cx<Fx>, dc: &Cx<Fx>, nd: &Fx) {
        if *nd < self.lin_nd {
            crate::xfloat::lin_step_fx(&self.k, delta, dc);
        } else {
            crate::xfloat::quad_step_fx(&self.k, delta, dc);
        }
    }
}

/// `δ ← δ·(A + AA·δ + AB·Δc) + Δc·(B + BB·Δc)` in any number type (the entries' `Fx`
/// coefficients, or their `f64` copies for deltas that live in `f64`).
#[inline(always)]
pub fn quad_step<R: Real>(k: &Coefs<R>, delta: &mut Cx<R>, dc: &Cx<R>) {
    let ctx = delta.re.ctx();
    let mut s = Cx::zero(&ctx);
    s.assign_mul(&k.aa, delta);
    let mut t = Cx::zero(&ctx);
    t.assign_mul(&k.ab, dc);
    s.add_assign(&t);
    s.add_assign(&k.a);
    let mut u = Cx::zero(&ctx);
    u.assign_mul(&s, delta);
    let mut v = Cx::zero(&ctx);
    v.assign_mul(&k.bb, dc);
    v.add_assign(&k.b);
    t.assign_mul(&v, dc);
    u.add_assign(&t);
    *delta = u;
}

/// `a·b` as a value (the `Fx` operations assign in place).
fn fx_mul(a: Fx, b: Fx) -> Fx {
    let mut p = a;
    p.mul_assign(&b);
    p
}

/// `x·y` as a value.
fn cx_mul(x: &Cx<Fx>, y: &Cx<Fx>, s: &mut Scratch<Fx>) -> Cx<Fx> {
    let mut z = *x;
    z.mul_assign(y, s);
    z
}

fn abs(z: &Cx<Fx>) -> Fx {
    let mut r = Fx::ZERO;
    z.abs_into(&mut r);
    r
}

/// Linear coefficients of every register (`δ_reg ≈ a·δx + b·Δc`) through one step: `F'` and
/// `∂F/∂c` for the nucleus search (the BLA table has its own [`QuadMachine`]).
struct LinearMachine<'a> {
    a: [Cx<Fx>; 5],
    b: [Cx<Fx>; 5],
    refs: &'a RefStep<Fx>,
    n: u32,
    weights: Weights<Fx>,
    mandelbrot: bool,
}

impl Ops for LinearMachine<'_> {
    fn has_jungck_s(&self) -> bool {
        self.weights.s.is_some()
    }
    fn swap(&mut self, a: Reg, b: Reg) {
        self.a.swap(a as usize, b as usize);
        self.b.swap(a as usize, b as usize);
    }
    fn t(&mut self, dst: Reg, src: Reg) {
        let x = ref_of(self.refs, src);
        let mut s = Scratch::new(&());
        let (sa, sb) = (&self.a[src as usize], &self.b[src as usize]);
        // T'(X) = n X^{n−1}
        let mut dt = Cx::zero(&());
        if self.n == 2 {
            dt.set(x);
        } else {
            dt.assign_powi(x, self.n - 1, &mut s);
        }
        let nf = Fx::from(f64::from(self.n));
        dt.scale_assign(&nf);
        let mut na = dt;
        na.mul_assign(sa, &mut s);
        let mut nb = dt;
        nb.mul_assign(sb, &mut s);
        if self.mandelbrot {
            nb.re.add_assign(&Fx::from(1.0));
        }
        self.a[dst as usize] = na;
        self.b[dst as usize] = nb;
    }
    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg) {
        mix_regs(&mut self.a, &self.weights, dst, w, a, b);
        mix_regs(&mut self.b, &self.weights, dst, w, a, b);
    }
    fn s_apply(&mut self, dst: Reg, src: Reg) {
        let (s, _) = self.weights.s.as_ref().expect("Jungck map");
        let (a, b) = (self.a[src as usize], self.b[src as usize]);
        self.a[dst as usize].assign_mul(s, &a);
        self.b[dst as usize].assign_mul(s, &b);
    }
    fn s_solve(&mut self, r: Reg) {
        let (_, inv) = self.weights.s.as_ref().expect("Jungck map");
        let mut s = Scratch::new(&());
        self.a[r as usize].mul_assign(inv, &mut s);
        self.b[r as usize].mul_assign(inv, &mut s);
    }
}

/// Second-order coefficients of every register (in the step's input `δx` and `Δc`, one array
/// per coefficient of [`Coefs`]) through one step, and the [`Validity`] bounds of its `T`s.
struct QuadMachine<'a> {
    c: [[Cx<Fx>; 5]; 5],
    refs: &'a RefStep<Fx>,
    n: u32,
    weights: Weights<Fx>,
    /// `ε/(n−1)` and `κ`: a `T` input's quadratic part may reach the first times `|X_src|`,
    /// the whole input the second (see math.md §8.4).
    acc: Fx,
    kappa: Fx,
    mandelbrot: bool,
    valid: Validity,
}

/// Indices of [`QuadMachine::c`].
const CA: usize = 0;
const CB: usize = 1;
const CAA: usize = 2;
const CAB: usize = 3;
const CBB: usize = 4;

impl QuadMachine<'_> {
    fn coefs(&self, r: Reg) -> Coefs<Fx> {
        let g = |i: usize| self.c[i][r as usize];
        Coefs {
            a: g(CA),
            b: g(CB),
            aa: g(CAA),
            ab: g(CAB),
            bb: g(CBB),
        }
    }
}

impl Ops for QuadMachine<'_> {
    fn has_jungck_s(&self) -> bool {
        self.weights.s.is_some()
    }
    fn swap(&mut self, a: Reg, b: Reg) {
        for c in &mut self.c {
            c.swap(a as usize, b as usize);
        }
    }
    fn t(&mut self, dst: Reg, src: Reg) {
        let x = ref_of(self.refs, src);
        let mut s = Scratch::new(&());
        let k = self.coefs(src);
        // The bounds: each coefficient over this T's budget (a huge number where the budget
        // is 0, at X = 0, unless the coefficient is 0 too).
        let ax = abs(x);
        let ratio = |v: &Cx<Fx>, budget: &Fx| {
            let v = abs(v);
            if v.is_zero() {
                Fx::ZERO
            } else if budget.is_zero() {
                Fx::new(1.0, 1 << 24)
            } else {
                let mut q = v;
                q.div_assign(budget);
                q
            }
        };
        let max = |x: &mut Fx, y: Fx| {
            if y > *x {
                *x = y;
            }
        };
        let (mut ka, mut kk) = (ax, ax);
        ka.mul_assign(&self.acc);
        kk.mul_assign(&self.kappa);
        for (i, v) in [&k.a, &k.aa, &k.ab, &k.bb].into_iter().enumerate() {
            max(&mut self.valid.acc[i], ratio(v, &ka));
        }
        for (i, v) in [&k.a, &k.b, &k.aa, &k.ab, &k.bb].into_iter().enumerate() {
            max(&mut self.valid.size[i], ratio(v, &kk));
        }
        // T(X+d) − T(X) = t1·d + t2·d² + …: t1 = n X^{n−1}, t2 = C(n,2) X^{n−2}.
        let n = self.n;
        let mut t1 = Cx::zero(&());
        let mut t2 = Cx::from_f64(1.0, 0.0, &());
        if n == 2 {
            t1.set(x);
        } else {
            t1.assign_powi(x, n - 1, &mut s);
            if n > 3 {
                t2.assign_powi(x, n - 2, &mut s);
            } else {
                t2.set(x);
            }
        }
        t1.scale_assign(&Fx::from(f64::from(n)));
        t2.scale_assign(&Fx::from(f64::from(n * (n - 1) / 2)));
        let mut nb = cx_mul(&t1, &k.b, &mut s);
        if self.mandelbrot {
            nb.re.add_assign(&Fx::from(1.0));
        }
        let mut naa = cx_mul(&t1, &k.aa, &mut s);
        naa.add_assign(&cx_mul(&t2, &cx_mul(&k.a, &k.a, &mut s), &mut s));
        let mut nab = cx_mul(&t1, &k.ab, &mut s);
        let mut two_ab = cx_mul(&k.a, &k.b, &mut s);
        two_ab.scale_assign(&Fx::from(2.0));
        nab.add_assign(&cx_mul(&t2, &two_ab, &mut s));
        let mut nbb = cx_mul(&t1, &k.bb, &mut s);
        nbb.add_assign(&cx_mul(&t2, &cx_mul(&k.b, &k.b, &mut s), &mut s));
        let d = dst as usize;
        self.c[CA][d] = cx_mul(&t1, &k.a, &mut s);
        self.c[CB][d] = nb;
        self.c[CAA][d] = naa;
        self.c[CAB][d] = nab;
        self.c[CBB][d] = nbb;
    }
    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg) {
        for c in &mut self.c {
            mix_regs(c, &self.weights, dst, w, a, b);
        }
    }
    fn s_apply(&mut self, dst: Reg, src: Reg) {
        let (s, _) = self.weights.s.as_ref().expect("Jungck map");
        for c in &mut self.c {
            let v = c[src as usize];
            c[dst as usize].assign_mul(s, &v);
        }
    }
    fn s_solve(&mut self, r: Reg) {
        let (_, inv) = self.weights.s.as_ref().expect("Jungck map");
        let mut s = Scratch::new(&());
        for c in &mut self.c {
            c[r as usize].mul_assign(inv, &mut s);
        }
    }
}

/// What a BLA table is built for.
#[derive(Clone, Copy, Debug)]
pub struct BlaSettings {
    /// Relative size of the neglected terms per `T` (`2^-40` by default, see math.md §8).
    pub epsilon: f64,
    /// The largest `|Δc|` of the image (zero for Julia sets).
    pub dc_max: Fx,
    pub mandelbrot: bool,
}

/// The single-step approximation at every reference step, then merged pairwise into levels:
/// `levels[0][m]` is step `m`, and `levels[j][i]` (`j ≥ 1`) covers steps
/// `1 + i·2^j .. 1 + (i+1)·2^j`. The merged levels are aligned to index 1, not 0: a pixel
/// always starts (and rebases) at index 0, whose step is done exactly (for `z^n + c` its
/// radius is 0: `X_0 = 0`), and at index 1 it finds the longest entries of the tree. Aligned
/// to 0, index 1 held only a single step, and every pass through the reference climbed
/// 2, 4, 8, … — a dozen jumps on the `1e50` view where one does.
#[derive(Clone, Debug)]
pub struct BlaTable {
    /// (Read through [`BlaTable::entry`], which knows the alignment.)
    levels: Vec<Vec<Bla>>,
    /// What the lookup tests, grouped by start index: for every odd `m` the rungs of the
    /// entries starting there, levels `1 ..= top(m)` in order (see [`BlaTable::rungs_at`]).
    /// One lookup reads one or two cache lines here, then the one entry it takes; climbing the
    /// levels themselves touched a line per level in tables of tens of MB (a quarter of the
    /// scalar pixel time went to those misses on the `1e50` view).
    rungs: Vec<Rung>,
    /// `chains[m]` covers the steps from `m` up to (not including) the next *dip*, a step whose single-step radius is below [`DIP_RATIO`] of both its
    /// neighbours'. Dips are where `X` comes close to a point that makes the step nonlinear
    /// (for `z² + c`, near-returns to 0): a tree entry's radius is capped by every dip it
    /// covers, so a pixel whose delta is too large to pass a dip stopped before each one and
    /// climbed the tree's aligned levels again after it, several jumps per stretch between
    /// dips. A chain is one jump from wherever the pixel is to the next dip (the `1e50` view:
    /// dips every 112 steps, 4.7 tree jumps between two of them).
    chains: Vec<F64Jump>,
    /// The chains' lengths (0 where a chain's coefficients overflow `f64`), apart: most lookups need only this to see that the tree's entry
    /// is longer, and 4 bytes per index stay in cache where the keys do not.
    chain_lens: Vec<u32>,
    /// What the lookup of `chains[m]` tests, one cache line per index.
    chain_keys: Vec<ChainKey>,
    /// `compact[l][i]`: `levels[l][i]` as an [`F64Jump`] (level 0 is empty: single steps are
    /// never looked up).
    compact: Vec<Vec<F64Jump>>,
}

/// A jump over `len` steps with `f64` coefficients: a chain (chains serve `f64` deltas only),
/// or the compact copy of a tree entry that `f64` deltas read instead of the entry. 88 bytes
/// where a [`Bla`] takes over three times that: a jump on the `1e50` view is bound by the
/// latency of these reads (`len` 0: the coefficients do not fit `f64`).
#[derive(Clone, Copy, Debug)]
pub struct F64Jump {
    pub k: Coefs<f64>,
    pub len: u32,
}

impl F64Jump {
    fn of(b: &Bla) -> F64Jump {
        let z = Cx::new(0.0, 0.0);
        match b.k_f64 {
            Some(k) => F64Jump { k, len: b.len },
            None => F64Jump {
                k: Coefs {
                    a: z,
                    b: z,
                    aa: z,
                    ab: z,
                    bb: z,
                },
                len: 0,
            },
        }
    }
}

/// A chain's rung, and the radius of the chain followed by its dip's step: a delta
/// within that can pass the dip, and is better served by the tree's longer entries (chains
/// from dip to dip would take it a stretch at a time).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
struct ChainKey {
    rung: Rung,
    pass_r2_f64: f64,
    pass_r2: Fx,
}

/// A step whose radius is below this fraction of both neighbours' is a dip: chains end there.
pub const DIP_RATIO: f64 = 1.0 / 16.0;

/// The part of an entry a lookup tests: its radius squared (in `f64`, 0 where that
/// underflows, and in `Fx`) and [`Bla::x2_max`].
#[derive(Clone, Copy, Debug)]
pub struct Rung {
    pub r2_f64: f64,
    pub x2_max: f64,
    pub r2: Fx,
}

impl Rung {
    const NEVER: Rung = Rung {
        r2_f64: 0.0,
        x2_max: f64::INFINITY,
        r2: Fx::ZERO,
    };

    fn of(b: &Bla) -> Rung {
        Rung::of_radius(b.r, b.r2_f64, b.x2_max)
    }

    /// The rung of an entry of radius `r` (`r2_f64`: its [`Bla::r2_f64`]).
    fn of_radius(r: Fx, r2_f64: f64, x2_max: f64) -> Rung {
        let mut r2 = r;
        r2.mul_assign(&r);
        Rung { r2_f64, x2_max, r2 }
    }
}

impl BlaTable {
    /// Bytes a table for `steps` reference steps takes at its peak, while it is built: about
    /// two tree entries and one tree rung and compact copy per step, one chain with its key and
    /// length, and the single steps' bounds, which the build keeps until the chains are made.
    pub fn bytes_for(steps: u64) -> u64 {
        let per_step = size_of::<Built>()
            + 2 * size_of::<Bla>()
            + size_of::<Rung>()
            + 2 * size_of::<F64Jump>()
            + size_of::<ChainKey>()
            + 4;
        steps * per_step as u64
    }

    /// Builds the table for the reference steps `refs` (all of them: the last one's `X` is the
    /// end of the orbit and has no step).
    pub fn build(params: &SchemeParams, refs: &[RefStep<Fx>], set: &BlaSettings) -> BlaTable {
        let steps = refs.len().saturating_sub(1);
        let single = Self::singles(params, &refs[..steps], set);
        let merge = |prev: &[Built]| -> Vec<Built> {
            prev.par_chunks_exact(2)
                .map(|p| p[0].then(&p[1], set.dc_max))
                .collect()
        };
        let stored = |level: &[Built]| -> Vec<Bla> {
            level.par_iter().map(|b| b.stored(set.dc_max)).collect()
        };
        // Each merged level keeps its bounds only until the level above is built; the single
        // steps keep theirs for the chains, and are stored last.
        let mut levels = vec![Vec::new()];
        // Level 1 pairs the steps from index 1 on (see the type's doc).
        let mut next = merge(single.get(1..).unwrap_or(&[]));
        while !next.is_empty() {
            let above = merge(&next);
            levels.push(stored(&next));
            next = above;
        }
        // Chains stretch by stretch, each kept only as its compact jumps and lookup keys.
        let (chains, chain_keys): (Vec<Vec<F64Jump>>, Vec<Vec<ChainKey>>) =
            Self::stretches(&single)
                .into_par_iter()
                .map(|(from, to)| {
                    let built = Self::stretch_chains(&single[from..to], set.dc_max);
                    let key = |c: &Built| {
                        let pass = match single.get(to) {
                            Some(dip) => c.then_rung(dip, set.dc_max),
                            None => Rung::NEVER,
                        };
                        ChainKey {
                            rung: Rung::of(&c.bla),
                            pass_r2_f64: pass.r2_f64,
                            pass_r2: pass.r2,
                        }
                    };
                    let jumps = built.iter().map(|c| F64Jump::of(&c.bla)).collect();
                    (jumps, built.iter().map(key).collect())
                })
                .unzip();
        let (chains, chain_keys) = (chains.concat(), chain_keys.concat());
        levels[0] = stored(&single);
        drop(single);
        let top = levels.len().saturating_sub(1);
        let mut rungs = Vec::new();
        for m in (1..steps).step_by(2) {
            debug_assert_eq!(rungs.len(), Self::rung_offset(m, top));
            // (An entry that would run past the end does not exist; its rung never passes.)
            rungs.extend(
                (1..=Self::top_at(m, top)).map(|j| match levels[j].get((m - 1) >> j) {
                    Some(b) => Rung::of(b),
                    None => Rung::NEVER,
                }),
            );
        }
        let compact = levels
            .iter()
            .enumerate()
            .map(|(l, level)| match l {
                0 => Vec::new(),
                _ => level.par_iter().map(F64Jump::of).collect(),
            })
            .collect();
        BlaTable {
            levels,
            rungs,
            chain_lens: chains.iter().map(|c| c.len).collect(),
            chains,
            chain_keys,
            compact,
        }
    }

    /// The single-step entries of the reference steps `refs`, with their bounds.
    fn singles(params: &SchemeParams, refs: &[RefStep<Fx>], set: &BlaSettings) -> Vec<Built> {
        struct Level0<'a>(&'a SchemeParams, &'a [RefStep<Fx>], &'a BlaSettings);
        impl WithScheme for Level0<'_> {
            type Output = Vec<Built>;
            fn run<S: Scheme>(self) -> Vec<Built> {
                let (p, refs, set) = (self.0, self.1, self.2);
                let weights = Weights::<Fx>::new(p, &());
                let acc = set.epsilon / f64::from(p.n - 1);
                let mut kappa = BLA_KAPPA;
                if p.n >= 3 {
                    let cubic = (6.0 * set.epsilon / f64::from((p.n - 1) * (p.n - 2))).sqrt();
                    kappa = kappa.min(cubic);
                }
                refs.par_iter()
                    .map(|r| {
                        let z = Cx::zero(&());
                        let mut m = QuadMachine {
                            c: [[z; 5]; 5],
                            refs: r,
                            n: p.n,
                            weights: weights.clone(),
                            acc: Fx::from(acc),
                            kappa: Fx::from(kappa),
                            mandelbrot: set.mandelbrot,
                            valid: Validity::NONE,
                        };
                        m.c[CA][Reg::X as usize] = Cx::from_f64(1.0, 0.0, &());
                        S::step(&mut m);
                        let (xr, xi) = r.x.to_f64();
                        let valid = m.valid;
                        Built {
                            bla: Bla::new(
                                m.coefs(Reg::X),
                                valid.radius(set.dc_max),
                                1,
                                xr * xr + xi * xi,
                            ),
                            valid,
                        }
                    })
                    .collect()
            }
        }
        dispatch(params.kind, Level0(params, refs, set))
    }

    /// Whether step `q` of `single` (the level-0 entries) is a dip (see [`BlaTable::chains`]).
    fn is_dip(single: &[Built], q: usize) -> bool {
        let theta = Fx::from(DIP_RATIO);
        let lower = |i: usize| {
            let mut t = single[i].bla.r;
            t.mul_assign(&theta);
            single[q].bla.r < t
        };
        q >= 1 && q + 1 < single.len() && lower(q - 1) && lower(q + 1)
    }

    /// Every chain of the single steps `single`, as [`BlaTable::build`] makes them stretch by
    /// stretch (there each stretch's chains are kept only as compact jumps and keys).
    #[cfg(test)]
    fn chains(single: &[Built], dc_max: Fx) -> Vec<Built> {
        let stretches: Vec<Vec<Built>> = Self::stretches(single)
            .into_iter()
            .map(|(from, to)| Self::stretch_chains(&single[from..to], dc_max))
            .collect();
        stretches.concat()
    }

    /// The stretches `from..to` between dips (each dip starts one).
    fn stretches(single: &[Built]) -> Vec<(usize, usize)> {
        let mut starts: Vec<usize> = (1..single.len())
            .filter(|&q| Self::is_dip(single, q))
            .collect();
        starts.insert(0, 0);
        starts.push(single.len());
        starts.windows(2).map(|w| (w[0], w[1])).collect()
    }

    /// The chains of one stretch between dips, built from its end: the chain at `m` is step
    /// `m` alone before the dip, else step `m` followed by the chain at `m + 1`. The
    /// stretches do not depend on each other, so they are built in parallel.
    fn stretch_chains(part: &[Built], dc_max: Fx) -> Vec<Built> {
        let mut chains = part.to_vec();
        for m in (0..part.len().saturating_sub(1)).rev() {
            chains[m] = part[m].then(&chains[m + 1], dc_max);
        }
        chains
    }

    /// The chain that starts at reference index `m ≥ 1` if it is at least two steps and more
    /// than `longer_than` long, ends by index `end`, is `within` its rung and the delta could
    /// not pass its dip.
    #[inline(always)]
    pub fn chain(
        &self,
        m: usize,
        end: usize,
        longer_than: u32,
        within: impl Fn(&Rung) -> bool,
    ) -> Option<&F64Jump> {
        let len = *self.chain_lens.get(m)?;
        if m == 0 || len < 2 || len <= longer_than || m + len as usize > end {
            return None;
        }
        let k = &self.chain_keys[m];
        let pass = Rung {
            r2_f64: k.pass_r2_f64,
            x2_max: k.rung.x2_max,
            r2: k.pass_r2,
        };
        (within(&k.rung) && !within(&pass)).then(|| &self.chains[m])
    }

    /// The chain's `r²` in `f64` at `m` if it is at least `min_len` steps long, else 0.
    pub fn chain_r2(&self, m: usize, min_len: u32) -> f64 {
        match self.chain_lens.get(m) {
            Some(&len) if m >= 1 && len >= min_len => self.chain_keys[m].rung.r2_f64,
            _ => 0.0,
        }
    }

    /// The highest level with an entry starting at odd `m` when levels go up to `top`:
    /// `min(v₂(m − 1), top)`, all of them at index 1.
    #[inline(always)]
    fn top_at(m: usize, top: usize) -> usize {
        ((m - 1).trailing_zeros() as usize).min(top)
    }

    /// Where the rungs of start `m` (odd) begin when levels go up to `top`. Start 1 has `top`
    /// of them, start `2i + 1` (`i ≥ 1`) has `min(1 + v₂(i), top)`, and
    /// `Σ_{1≤i≤q} min(1 + v₂(i), top) = Σ_{k<top} ⌊q/2^k⌋ = (2q − popcount q) − (2(q≫top) −
    /// popcount(q≫top))`.
    #[inline(always)]
    fn rung_offset(m: usize, top: usize) -> usize {
        if m == 1 {
            return 0;
        }
        let q = (m - 1) / 2 - 1;
        let all = |q: usize| 2 * q - q.count_ones() as usize;
        top + all(q)
            - if top < usize::BITS as usize {
                all(q >> top)
            } else {
                0
            }
    }

    /// The rungs of the entries that start at `m`: levels `1 ..= min(v₂(m − 1), top)` for odd
    /// `m`, none for even `m`.
    #[inline(always)]
    pub fn rungs_at(&self, m: usize) -> &[Rung] {
        if m & 1 == 0 || self.levels.len() < 2 {
            return &[];
        }
        let top = self.levels.len() - 1;
        let off = Self::rung_offset(m, top);
        self.rungs
            .get(off..off + Self::top_at(m, top))
            .unwrap_or(&[])
    }

    /// The interval `[lo, hi)` of `f64` `|δ|²` around `nd` that holds no radius a lookup at `m`
    /// compares `|δ|²` with (the tree's rungs, the chain's and its pass's): the lookup's
    /// answer is the same for every `|δ|²` in it. The rungs count up to the first one `nd`
    /// fails: the tree's scan stops there (or lower) for every `|δ|²` of the interval, so
    /// the rungs above never decide, and are not read.
    pub fn quiet_interval(&self, m: usize, nd: f64) -> (f64, f64) {
        let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
        let mut see = |r: f64| {
            if r <= nd {
                lo = lo.max(r);
                true
            } else {
                hi = hi.min(r);
                false
            }
        };
        for r in self.rungs_at(m) {
            if see(r.r2_f64) {
                break;
            }
        }
        if let Some(k) = self.chain_keys.get(m) {
            see(k.rung.r2_f64);
            see(k.pass_r2_f64);
        }
        (lo, hi)
    }

    /// The tree's entry of `level ≥ 1` that starts at `m`: there is one where `m − 1` is a
    /// multiple of `2^level` and the orbit is long enough for it.
    #[inline(always)]
    pub fn entry(&self, level: usize, m: usize) -> Option<&Bla> {
        debug_assert!(level >= 1);
        if m == 0 || !(m - 1).is_multiple_of(1 << level) {
            return None;
        }
        self.levels.get(level)?.get((m - 1) >> level)
    }

    /// The bound on an entry's [`Bla::x2_max`] below which a jump cannot skip an escape, for
    /// a pixel whose squared escape radius is `bail_sq` (with a margin for the rounding of the
    /// stored `|X|²`).
    pub fn jump_guard(bail_sq: f64, epsilon: f64) -> f64 {
        // (κ from the radius, plus 3ε for the terms the approximation neglects.)
        bail_sq / ((1.0 + BLA_KAPPA + 3.0 * epsilon).powi(2) * (1.0 + 1e-9))
    }

    /// The level of the longest entry that starts at reference index `m`, ends by index `end`
    /// and is valid (`within` its rung: `|δ| < r`, and no escape skipped); the entry is
    /// [`BlaTable::entry`]`(level, m)`, `2^level` steps long, and `f64` deltas read its
    /// [`BlaTable::compact`] copy. A merged entry's radius is at most its first half's, so the
    /// search climbs from level 1 and stops at the first level that fails. Level 0 is never
    /// used: a single step is done exactly instead.
    #[inline(always)]
    pub fn lookup_level(
        &self,
        m: usize,
        end: usize,
        within: impl Fn(&Rung) -> bool,
    ) -> Option<usize> {
        let mut found = 0;
        for (i, r) in self.rungs_at(m).iter().enumerate() {
            if m + (2 << i) > end || !within(r) {
                break;
            }
            found = i + 1;
        }
        (found > 0).then_some(found)
    }

    /// [`Self::lookup_level`]'s answer by bisection, in about `log2` of the rungs' count
    /// tests instead of one per level climbed. The same answer: the test holds up to some
    /// level and fails above it, since a merged entry's radius is at most its first half's,
    /// its `x2_max` at least its first half's, and a longer entry only comes nearer `end`.
    /// For `Fx` deltas, whose jumps climb ten levels and more (4e533: 1 745 steps on
    /// average) and are not memoised.
    #[inline(always)]
    pub fn lookup_level_bisect(
        &self,
        m: usize,
        end: usize,
        within: impl Fn(&Rung) -> bool,
    ) -> Option<usize> {
        let rungs = self.rungs_at(m);
        let pass = |i: usize| m + (2 << i) <= end && within(&rungs[i]);
        let (mut lo, mut hi) = (0, rungs.len());
        while lo < hi {
            let mid = (lo + hi) / 2;
            if pass(mid) {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        (lo > 0).then_some(lo)
    }

    /// The entry at `m` of `level ≥ 1` as an [`F64Jump`] (`len` 0 where it does not fit `f64`).
    #[inline(always)]
    pub fn compact(&self, level: usize, m: usize) -> &F64Jump {
        &self.compact[level][(m - 1) >> level]
    }
}

/// Watches a Mandelbrot-plane reference orbit as it is computed for the period of the nucleus
/// nearest to it: the first `k` at which the disc of parameters of radius `rho` around the
/// reference's `c` maps over `z0` — to first order `|X_k − z0| < |dX_k/dc|·rho` (the ball
/// method), with `dX/dc` carried along in `Fx` by the step's linear coefficients.
pub struct PeriodDetector {
    params: SchemeParams,
    weights: Weights<Fx>,
    rho: Fx,
    d: Cx<Fx>,
    z0: Option<Cx<Fx>>,
    k: u32,
}

impl PeriodDetector {
    pub fn new(params: &SchemeParams, rho: Fx) -> Self {
        PeriodDetector {
            params: params.clone(),
            weights: Weights::new(params, &()),
            rho,
            d: Cx::zero(&()),
            z0: None,
            k: 0,
        }
    }

    /// Feeds step `k` and `X_{k+1}`; true when `k + 1` is the period.
    pub fn push(&mut self, step: &RefStep<Fx>, next: &Cx<Fx>) -> bool {
        struct One<'a>(&'a PeriodDetector, &'a RefStep<Fx>);
        impl WithScheme for One<'_> {
            type Output = (Cx<Fx>, Cx<Fx>);
            fn run<S: Scheme>(self) -> Self::Output {
                let z = Cx::zero(&());
                let mut m = LinearMachine {
                    a: [z; 5],
                    b: [z; 5],
                    refs: self.1,
                    n: self.0.params.n,
                    weights: self.0.weights.clone(),
                    mandelbrot: true,
                };
                m.a[Reg::X as usize] = Cx::from_f64(1.0, 0.0, &());
                S::step(&mut m);
                (m.a[Reg::X as usize], m.b[Reg::X as usize])
            }
        }
        let z0 = *self.z0.get_or_insert(step.x);
        let (a, b) = dispatch(self.params.kind, One(self, step));
        let mut s = Scratch::new(&());
        self.d.mul_assign(&a, &mut s);
        self.d.add_assign(&b);
        self.k += 1;
        let mut g = *next;
        g.sub_assign(&z0);
        let (mut gn, mut dn) = (Fx::ZERO, Fx::ZERO);
        g.abs_into(&mut gn);
        self.d.abs_into(&mut dn);
        dn.mul_assign(&self.rho);
        gn < dn
    }

    pub fn steps(&self) -> u32 {
        self.k
    }
}

/// Newton's correction `u` towards the nucleus of period `period` from the reference's `c`:
/// the root of `G(u) = X_p + δ_p(u) − z0`, with `δ_p(u)` and `G'(u)` by perturbation over dual
/// numbers, so a Newton iteration costs a `p`-step `Fx` orbit and no MPFR at all. The answer is
/// accurate to about `2^-50` of `|X_p − z0|/|G'|`; repeating from the corrected `c`'s own orbit
/// squares that. `refs` must hold at least `period` steps. `None` if Newton leaves `2·rho`.
pub fn nucleus_offset(
    params: &SchemeParams,
    refs: &[RefStep<Fx>],
    period: u32,
    rho: Fx,
) -> Option<Cx<Fx>> {
    use crate::dual::{Dual, derivative, seed, value};
    type D = Dual<Fx>;
    struct Orbit<'a> {
        params: &'a SchemeParams,
        refs: &'a [RefStep<Fx>],
        u: Cx<Fx>,
        len: usize,
    }
    impl WithScheme for Orbit<'_> {
        /// `(G(u), G'(u))`.
        type Output = (Cx<Fx>, Cx<Fx>);
        fn run<S: Scheme>(self) -> Self::Output {
            let z0 = self.refs[0].x;
            let mut m = DeltaMachine::<D>::new(self.params, &seed(&self.u, true), &());
            for r in &self.refs[..self.len] {
                let lifted = RefStep {
                    x: seed(&r.x, false),
                    stages: r.stages.map(|s| seed(&s, false)),
                };
                m.step::<S>(&lifted);
            }
            let mut g = self.refs[self.len].x;
            g.add_assign(&value(m.delta()));
            g.sub_assign(&z0);
            (g, derivative(m.delta()))
        }
    }
    let len = period as usize;
    if refs.len() <= len {
        return None;
    }
    let mut u = Cx::new(Fx::ZERO, Fx::ZERO);
    let mut sc = Scratch::new(&());
    let mut two_rho = rho;
    two_rho.mul2_assign();
    let mut tol = rho;
    tol.mul_assign(&Fx::from(2f64.powi(-48)));
    for _ in 0..64 {
        let (g, d) = dispatch(
            params.kind,
            Orbit {
                params,
                refs,
                u,
                len,
            },
        );
        if d.re.is_zero() && d.im.is_zero() {
            return None;
        }
        let mut step = d;
        step.recip_assign(&mut sc);
        step.mul_assign(&g, &mut sc);
        u.sub_assign(&step);
        let (mut un, mut sn) = (Fx::ZERO, Fx::ZERO);
        u.abs_into(&mut un);
        step.abs_into(&mut sn);
        if !u.is_finite() || un > two_rho {
            return None;
        }
        // Quadratic convergence: a step this small leaves the last f64 bits to round-off.
        if sn <= tol || sn.is_zero() {
            return Some(u);
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decimal::Decimal;
    use crate::scheme::Machine;

    fn params(kind: SchemeKind, n: u32) -> SchemeParams {
        let d = |s: &str| s.parse::<Decimal>().unwrap();
        SchemeParams::new(kind, n, d("0.7"), d("0.4"), d("0.9")).unwrap()
    }

    /// Reference steps in f64 from `x0` at `c`.
    fn reference(p: &SchemeParams, c: (f64, f64), x0: (f64, f64), len: usize) -> Vec<RefStep<f64>> {
        let mut m = Machine::<f64>::new(p, &Cx::new(c.0, c.1), &());
        m.set_x(&Cx::new(x0.0, x0.1));
        let mut out = Vec::new();
        for _ in 0..len {
            let x = *m.x();
            m.steps(p.kind, 1);
            let st = [*m.stage(0), *m.stage(1)];
            out.push(RefStep { x, stages: st });
        }
        out
    }

    fn to_fx(refs: &[RefStep<f64>]) -> Vec<RefStep<Fx>> {
        let f = |z: &Cx<f64>| Cx::new(Fx::from(z.re), Fx::from(z.im));
        refs.iter()
            .map(|r| RefStep {
                x: f(&r.x),
                stages: [f(&r.stages[0]), f(&r.stages[1])],
            })
            .collect()
    }

    struct Steps<'a>(&'a mut DeltaMachine<f64>, &'a [RefStep<f64>]);
    impl WithScheme for Steps<'_> {
        type Output = ();
        fn run<S: Scheme>(self) {
            for r in self.1 {
                self.0.step::<S>(r);
            }
        }
    }

    #[test]
    fn deltas_follow_the_direct_orbit_for_every_scheme() {
        for kind in SchemeKind::ALL {
            for n in [2, 3, 4, 5] {
                let p = params(kind, n);
                let (c, dc) = ((-0.2, 0.1), (1e-7, -2e-7));
                let (x0, dx) = ((0.05, -0.1), (3e-7, 1e-7));
                let refs = reference(&p, c, x0, 6);
                let pix = reference(&p, (c.0 + dc.0, c.1 + dc.1), (x0.0 + dx.0, x0.1 + dx.1), 7);
                let mut m = DeltaMachine::new(&p, &Cx::new(dc.0, dc.1), &());
                m.set_delta(&Cx::new(dx.0, dx.1));
                dispatch(kind, Steps(&mut m, &refs));
                // The reference's X_6, one step past its last recorded step.
                let mut mm = Machine::<f64>::new(&p, &Cx::new(c.0, c.1), &());
                mm.set_x(&refs[5].x);
                mm.steps(kind, 1);
                let got = m.delta().to_f64();
                let want = (pix[6].x.re - mm.x().re, pix[6].x.im - mm.x().im);
                let err = (got.0 - want.0).hypot(got.1 - want.1);
                assert!(
                    err < 1e-9 * want.0.hypot(want.1),
                    "{kind} n={n}: {got:?} vs {want:?}"
                );
            }
        }
    }

    #[test]
    fn extended_deltas_match_f64_deltas_and_scale_past_f64() {
        for kind in SchemeKind::ALL {
            let p = params(kind, 2);
            let refs = reference(&p, (-0.2, 0.1), (0.05, -0.1), 20);
            let fx = to_fx(&refs);
            // Deltas of size 2^-3000 · (1e-3 …): the linear regime, so δ_k/2^-3000 is the
            // same for any scale; compare with f64 at scale 1e-9 (where δ² is negligible).
            let (d0, dc) = ((3e-3, 1e-3), (1e-3, -2e-3));
            let tiny = |v: f64| Fx::new(v, -3000);
            let mut mf = DeltaMachine::new(&p, &Cx::new(dc.0 * 1e-9, dc.1 * 1e-9), &());
            mf.set_delta(&Cx::new(d0.0 * 1e-9, d0.1 * 1e-9));
            let mut mx = DeltaMachine::new(&p, &Cx::new(tiny(dc.0), tiny(dc.1)), &());
            mx.set_delta(&Cx::new(tiny(d0.0), tiny(d0.1)));
            struct Both<'a>(
                &'a mut DeltaMachine<f64>,
                &'a mut DeltaMachine<Fx>,
                &'a [RefStep<f64>],
                &'a [RefStep<Fx>],
            );
            impl WithScheme for Both<'_> {
                type Output = ();
                fn run<S: Scheme>(self) {
                    for (a, b) in self.2.iter().zip(self.3) {
                        self.0.step::<S>(a);
                        self.1.step::<S>(b);
                    }
                }
            }
            dispatch(kind, Both(&mut mf, &mut mx, &refs, &fx));
            let f = mf.delta().to_f64();
            let (re, ie) = (mx.delta().re.parts(), mx.delta().im.parts());
            let back = |(m, e): (f64, i32)| m * 2f64.powi(e + 3000) * 1e-9 / 1e-9;
            let x = (back(re), back(ie));
            let g = (f.0 / 1e-9, f.1 / 1e-9);
            assert!(
                (x.0 - g.0).abs() + (x.1 - g.1).abs() < 1e-5 * (g.0.abs() + g.1.abs()),
                "{kind}: {x:?} vs {g:?}"
            );
        }
    }

    /// A table for a Mandelbrot reference with `ε = 1e-10` and no `Δc`.
    fn small_settings() -> BlaSettings {
        BlaSettings {
            epsilon: 1e-10,
            dc_max: Fx::ZERO,
            mandelbrot: true,
        }
    }

    fn small_table(p: &SchemeParams, fx: &[RefStep<Fx>]) -> BlaTable {
        BlaTable::build(p, fx, &small_settings())
    }

    /// A chain's pass key, computed without the merged coefficients, is the rung of the
    /// whole merge, bit for bit (the build's lookups must not depend on the shortcut).
    #[test]
    fn a_merges_rung_alone_is_the_rung_of_the_merge() {
        for kind in SchemeKind::ALL {
            let p = params(kind, 2);
            let refs = reference(&p, (-0.1226, 0.7449), (0.0, 0.0), 40);
            let fx = to_fx(&refs);
            let set = BlaSettings {
                epsilon: 2f64.powi(-40),
                dc_max: Fx::from(1e-13),
                mandelbrot: true,
            };
            let single = BlaTable::singles(&p, &fx[..fx.len() - 1], &set);
            let chains = BlaTable::chains(&single, set.dc_max);
            let mut nonzero = 0;
            for (c, next) in chains.iter().zip(&single[1..]) {
                let want = Rung::of(&c.then(next, set.dc_max).bla);
                let got = c.then_rung(next, set.dc_max);
                let bits = |r: &Rung| (r.r2_f64.to_bits(), r.x2_max.to_bits(), r.r2.parts());
                assert_eq!(bits(&got), bits(&want), "{kind}");
                nonzero += usize::from(want.r2_f64 > 0.0);
            }
            assert!(nonzero > 10, "{kind}: only {nonzero} merges with a radius");
        }
    }

    #[test]
    fn linear_coefficients_are_the_derivatives() {
        // A = ∂F/∂x and B = ∂F/∂c from dual numbers, for every scheme.
        for kind in SchemeKind::ALL {
            let p = params(kind, 3);
            let (c, x) = (Cx::new(-0.2, 0.1), Cx::new(0.3, -0.2));
            let refs = reference(&p, (c.re, c.im), (x.re, x.im), 2);
            let fx = to_fx(&refs);
            let t = small_table(&p, &fx);
            let a = t.levels[0][0].k.a.to_f64();
            let b = t.levels[0][0].k.b.to_f64();
            let da = crate::poly::multiplier(&p, &c, &x, 1).to_f64();
            let mut m =
                Machine::<crate::dual::Dual<f64>>::new(&p, &crate::dual::seed(&c, true), &());
            m.set_x(&crate::dual::seed(&x, false));
            m.steps(kind, 1);
            let db = crate::dual::derivative(m.x()).to_f64();
            assert!((a.0 - da.0).abs() + (a.1 - da.1).abs() < 1e-12, "{kind}");
            assert!((b.0 - db.0).abs() + (b.1 - db.1).abs() < 1e-12, "{kind}");
            assert!(t.levels[0][0].r > Fx::ZERO);
        }
    }

    /// Every entry of the tree and every chain, applied to deltas at 0.9 of its radius (and
    /// the largest `Δc`), lands within a few `ε` of the plain perturbation steps, relative to
    /// the size of its terms; and the second-order terms matter: the same jumps without them
    /// are far off.
    #[test]
    fn second_order_jumps_match_the_plain_steps_within_their_radius() {
        let eps = 2f64.powi(-40);
        let cases = [
            (SchemeKind::Picard, 2, (-0.1226, 0.7449)),
            (SchemeKind::Picard, 3, (-0.2, 0.6)),
            (SchemeKind::Ishikawa, 2, (-0.2, 0.1)),
            (SchemeKind::JungckIshikawa, 2, (-0.2, 0.1)),
        ];
        let mut second_order_mattered = 0;
        for (kind, n, c) in cases {
            let p = params(kind, n);
            let refs = reference(&p, c, (0.0, 0.0), 40);
            let dc_max = 1e-13;
            let set = BlaSettings {
                epsilon: eps,
                dc_max: Fx::from(dc_max),
                mandelbrot: true,
            };
            let fx = to_fx(&refs);
            let t = BlaTable::build(&p, &fx, &set);
            let mut entries: Vec<(usize, &Bla)> = Vec::new();
            for (l, level) in t.levels.iter().enumerate().skip(1) {
                entries.extend(level.iter().enumerate().map(|(i, b)| (1 + (i << l), b)));
            }
            let single = BlaTable::singles(&p, &fx[..fx.len() - 1], &set);
            let chains: Vec<Bla> = BlaTable::chains(&single, set.dc_max)
                .iter()
                .map(|c| c.bla)
                .collect();
            entries.extend(chains.iter().enumerate().skip(1));
            for (m, b) in entries {
                let r = b.r.to_f64();
                if r == 0.0 || b.len < 2 {
                    continue;
                }
                for (dir, cdir) in [((0.6, 0.8), (1.0, 0.0)), ((-1.0, 0.0), (0.0, -1.0))] {
                    let d0 = Cx::new(0.9 * r * dir.0, 0.9 * r * dir.1);
                    let dc = Cx::new(dc_max * cdir.0, dc_max * cdir.1);
                    let mut dm = DeltaMachine::new(&p, &dc, &());
                    dm.set_delta(&d0);
                    dispatch(kind, Steps(&mut dm, &refs[m..m + b.len as usize]));
                    let want = *dm.delta();
                    let k = b.k_f64.expect("finite");
                    let mut got = d0;
                    quad_step(&k, &mut got, &dc);
                    let mut lin = Coefs {
                        aa: Cx::new(0.0, 0.0),
                        ..k
                    };
                    lin.ab = lin.aa;
                    lin.bb = lin.aa;
                    let mut first = d0;
                    quad_step(&lin, &mut first, &dc);
                    let norm = |z: Cx<f64>| z.re.hypot(z.im);
                    let sub = |a: Cx<f64>, b: Cx<f64>| Cx::new(a.re - b.re, a.im - b.im);
                    let terms = norm(k.a) * norm(d0)
                        + norm(k.b) * dc_max
                        + norm(k.aa) * norm(d0).powi(2)
                        + norm(k.ab) * norm(d0) * dc_max
                        + norm(k.bb) * dc_max * dc_max;
                    let err = norm(sub(got, want));
                    assert!(
                        err <= 16.0 * eps * terms,
                        "{kind} n={n} at {m}, {} steps: error {err:e} of {terms:e}",
                        b.len
                    );
                    if norm(sub(first, want)) > 1e3 * eps * terms {
                        second_order_mattered += 1;
                    }
                }
            }
        }
        assert!(second_order_mattered > 20, "{second_order_mattered}");
    }

    /// Below `lin_nd` the first-order jump is the second-order one to within the products'
    /// rounding: at `0.99·√lin_nd` and the largest `Δc`, for every entry of Picard n=2 and
    /// n=3 and Ishikawa, with tiny and with larger image radii (where the `Δc` terms rule the
    /// shortcut out).
    #[test]
    fn first_order_jumps_are_taken_only_where_the_quadratic_terms_are_rounding() {
        let cases = [
            (SchemeKind::Picard, 2, (-0.1226, 0.7449)),
            (SchemeKind::Picard, 3, (-0.2, 0.6)),
            (SchemeKind::Ishikawa, 2, (-0.2, 0.1)),
        ];
        let (mut used, mut refused) = (0, 0);
        let abs_fx = |z: &Cx<Fx>| abs(z);
        for (kind, n, c) in cases {
            let p = params(kind, n);
            let refs = to_fx(&reference(&p, c, (0.0, 0.0), 40));
            for dc_max in [Fx::new(1.0, -700), Fx::from(1e-13)] {
                let set = BlaSettings {
                    epsilon: 2f64.powi(-40),
                    dc_max,
                    mandelbrot: true,
                };
                let t = BlaTable::build(&p, &refs, &set);
                for b in t.levels.iter().flatten() {
                    if b.lin_nd.is_zero() {
                        refused += 1;
                        continue;
                    }
                    assert!(
                        b.lin_nd <= fx_mul(b.r, b.r),
                        "{kind} n={n}: lin_nd above r²"
                    );
                    used += 1;
                    let mut lin_r = b.lin_nd;
                    lin_r.sqrt_assign();
                    let mut d0 = Cx::new(fx_mul(lin_r, Fx::from(0.99 * 0.6)), Fx::ZERO);
                    d0.im = fx_mul(lin_r, Fx::from(0.99 * 0.8));
                    let dc = Cx::new(Fx::ZERO, dc_max);
                    let mut nd = Fx::ZERO;
                    d0.norm_sqr_into(&mut nd);
                    let (mut got, mut want) = (d0, d0);
                    b.apply(&mut got, &dc, &nd);
                    quad_step(&b.k, &mut want, &dc);
                    let mut diff = got;
                    diff.sub_assign(&want);
                    let mut terms = fx_mul(abs_fx(&b.k.a), abs_fx(&d0));
                    terms.add_assign(&fx_mul(abs_fx(&b.k.b), dc_max));
                    assert!(
                        abs_fx(&diff) <= fx_mul(terms, Fx::new(1.0, -50)),
                        "{kind} n={n}, {} steps: {got:?} vs {want:?}",
                        b.len
                    );
                }
            }
        }
        assert!(
            used > 100 && refused > 100,
            "used {used}, refused {refused}"
        );
    }

    #[test]
    fn the_rungs_of_every_start_are_its_entries_in_level_order() {
        let p = params(SchemeKind::Picard, 2);
        for len in [2, 3, 5, 16, 17, 37, 64, 100] {
            let refs = reference(&p, (-0.2, 0.1), (0.0, 0.0), len);
            let t = small_table(&p, &to_fx(&refs));
            let top = t.levels.len() - 1;
            for m in 0..len + 3 {
                let got = t.rungs_at(m);
                // Entries start at odd indices: level j at 1, 1 + 2^j, 1 + 2·2^j, …
                let want: Vec<(f64, f64)> = if m % 2 == 0 {
                    Vec::new()
                } else {
                    (1..=top)
                        .take_while(|&j| (m - 1).is_multiple_of(1 << j))
                        .map_while(|j| t.entry(j, m))
                        .map(|b| (b.r2_f64, b.x2_max))
                        .collect()
                };
                if m == 1 && len >= 3 {
                    // Index 1 has every level whose entry fits the orbit's `len − 1` steps.
                    assert_eq!(want.len(), (len - 2).ilog2() as usize, "orbit of {len}");
                }
                let have: Vec<(f64, f64)> = got
                    .iter()
                    .filter(|r| r.x2_max.is_finite())
                    .map(|r| (r.r2_f64, r.x2_max))
                    .collect();
                assert_eq!(have, want, "orbit of {len} steps, start {m}");
                // Radii shrink and `x2_max` grows with the level: what bisection relies on.
                assert!(
                    got.windows(2)
                        .all(|w| w[1].r2 <= w[0].r2 && w[1].x2_max >= w[0].x2_max),
                    "orbit of {len} steps, start {m}"
                );
                // The lookup takes the longest entry whose rung and all below it pass.
                for limit in [0.0, 1e-12, 1e-6, 1.0] {
                    let ok = |r: &Rung| r.r2_f64 > limit && r.x2_max < 1e9;
                    let level = t.lookup_level(m, len, ok);
                    for end in [len, m + 5, m + 9] {
                        assert_eq!(
                            t.lookup_level_bisect(m, end, ok),
                            t.lookup_level(m, end, ok),
                            "start {m}, end {end}, limit {limit}"
                        );
                    }
                    let found = level.map(|l| t.entry(l, m).expect("the lookup's entry"));
                    let climb = want.iter().take_while(|(r2, _)| *r2 > limit).count();
                    let climb = (1..=climb)
                        .rev()
                        .find(|&j| m + (1 << j) <= len)
                        .unwrap_or(0);
                    assert_eq!(
                        found.map_or(0, |b| b.len),
                        if climb > 0 { 1 << climb } else { 0 }
                    );
                    // What `f64` deltas read instead: the same entry's coefficients.
                    assert_eq!(level.map(|l| 1 << l), found.map(|b| b.len));
                    if let (Some(l), Some(b)) = (level, found) {
                        let c = t.compact(l, m);
                        let k = b.k_f64.expect("this orbit's entries fit f64");
                        assert_eq!((c.k, c.len), (k, b.len));
                    }
                }
            }
        }
    }

    #[test]
    fn chains_run_from_every_index_to_the_next_dip() {
        let p = params(SchemeKind::Picard, 2);
        // Near the period-3 nucleus X comes back near 0 every third step: dips.
        let refs = reference(&p, (-0.1226, 0.7449), (0.0, 0.0), 61);
        let fx = to_fx(&refs);
        let t = small_table(&p, &fx);
        let single = &BlaTable::singles(&p, &fx[..fx.len() - 1], &small_settings());
        let dips: Vec<usize> = (0..single.len())
            .filter(|&q| BlaTable::is_dip(single, q))
            .collect();
        assert!(dips.len() >= 15, "dips {dips:?}");
        let close = |a: (f64, f64), b: (f64, f64)| {
            let scale = a.0.hypot(a.1).max(1e-300);
            (a.0 - b.0).hypot(a.1 - b.1) <= 1e-12 * scale
        };
        for m in 0..single.len() {
            let end = dips
                .iter()
                .copied()
                .find(|&q| q > m)
                .unwrap_or(single.len());
            let mut built = single[m];
            for s in &single[m + 1..end] {
                built = built.then(s, Fx::ZERO);
            }
            let want = built.bla;
            let got = &t.chains[m];
            let got_r2 = t.chain_keys[m].rung.r2_f64;
            assert_eq!(got.len as usize, end - m, "chain at {m}");
            assert!(
                close((got.k.a.re, got.k.a.im), want.k.a.to_f64()),
                "A at {m}"
            );
            assert!(
                close((got.k.b.re, got.k.b.im), want.k.b.to_f64()),
                "B at {m}"
            );
            assert!(
                close((got.k.aa.re, got.k.aa.im), want.k.aa.to_f64()),
                "AA at {m}"
            );
            assert!(close((got_r2, 0.0), (want.r2_f64, 0.0)), "r at {m}");
            // The lookup: long enough, inside `end`, within the chain and unable to pass the dip.
            let pass = single.get(end).map(|d| built.then(d, Fx::ZERO).bla);
            for limit in [0.0, 1e-30, 1e-12, 1e-6, 1.0] {
                for stop in [end, end + 1, single.len()] {
                    let found = t.chain(m, stop, 0, |r| r.r2_f64 > limit);
                    let expect = m >= 1
                        && got.len >= 2
                        && end <= stop
                        && got_r2 > limit
                        && pass.is_none_or(|b| b.r2_f64 <= limit);
                    assert_eq!(
                        found.is_some(),
                        expect,
                        "start {m}, limit {limit}, stop {stop}"
                    );
                    // A tree entry at least as long wins.
                    assert!(t.chain(m, stop, got.len, |r| r.r2_f64 > limit).is_none());
                }
            }
        }
    }

    #[test]
    fn merged_entries_know_the_largest_orbit_point_they_skip() {
        let p = params(SchemeKind::Ishikawa, 2);
        let refs = reference(&p, (-0.2, 0.1), (0.3, -0.2), 16);
        let fx = to_fx(&refs);
        let t = small_table(&p, &fx);
        let x2 = |m: usize| {
            let x = refs[m].x;
            x.re * x.re + x.im * x.im
        };
        for (level, entries) in t.levels.iter().enumerate() {
            for (i, e) in entries.iter().enumerate() {
                // (Level 0 is every step; the merged levels start at index 1.)
                let first = usize::from(level > 0) + (i << level);
                let span = first..first + (1 << level);
                let want = span.map(x2).fold(0.0, f64::max);
                assert_eq!(e.x2_max, want, "level {level} entry {i}");
            }
        }
        // A pixel whose escape radius the largest skipped point nearly reaches cannot jump.
        let top = t.entry(2, 1).expect("16 steps hold 4-step entries");
        assert!(top.x2_max < BlaTable::jump_guard(top.x2_max * 1.01, 1e-10));
        assert!(top.x2_max >= BlaTable::jump_guard(top.x2_max * (1.0 + 1e-12), 1e-10));
    }
}
