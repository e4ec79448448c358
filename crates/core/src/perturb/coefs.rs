//! One step's bilinear approximation ([`Bla`]): the step program run on second-order
//! coefficients ([`QuadMachine`]) and on first-order ones ([`LinearMachine`], for the nucleus
//! search), the bounds that give the radius within which an approximation holds
//! ([`Validity`]), and the merge of two consecutive approximations ([`Bla::then`]).

use super::*;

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
    pub(super) fn then(&self, next: &Coefs<Fx>) -> Coefs<Fx> {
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

    pub(super) fn to_f64(self) -> Option<Coefs<f64>> {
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
    pub(super) acc: [Fx; 4],
    pub(super) size: [Fx; 5],
}

impl Validity {
    pub(super) const NONE: Validity = Validity {
        acc: [Fx::ZERO; 4],
        size: [Fx::ZERO; 5],
    };

    /// The validity of `first` followed by `second`, whose `T` inputs, in `first`'s input,
    /// have the coefficients of [`Coefs::then`]: bounded term by term.
    pub(super) fn then(&self, first: &Coefs<Fx>, second: &Validity) -> Validity {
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
    pub(super) fn radius(&self, dc_max: Fx) -> Fx {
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
pub(super) fn solve(alpha: Fx, beta: Fx, gamma: Fx) -> Fx {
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
pub(super) fn f64_r2(r: Fx) -> f64 {
    let rf = r.to_f64();
    rf * rf
}

/// A table entry while the table is built: the entry and the [`Validity`] bounds that merging
/// needs. The stored entries (~300 bytes) drop the bounds (144 bytes), which no lookup reads.
#[derive(Clone, Copy, Debug)]
pub(super) struct Built {
    pub(super) bla: Bla,
    pub(super) valid: Validity,
}

impl Built {
    /// `self` followed by `next`: the coefficients of [`Coefs::then`], and the radius of
    /// the merged bounds (at most `self`'s: the bounds only grow).
    pub(super) fn then(&self, next: &Built, dc_max: Fx) -> Built {
        let (a, b) = (&self.bla, &next.bla);
        let (valid, r) = self.then_bounds(next, dc_max);
        Built {
            bla: Bla::new(a.k.then(&b.k), r, a.len + b.len, a.x2_max.max(b.x2_max)),
            valid,
        }
    }

    /// The bounds and radius of [`Built::then`].
    #[inline(always)]
    pub(super) fn then_bounds(&self, next: &Built, dc_max: Fx) -> (Validity, Fx) {
        let valid = self.valid.then(&self.bla.k, &next.valid);
        let r = valid.radius(dc_max);
        (valid, if r < self.bla.r { r } else { self.bla.r })
    }

    /// `Rung::of(&self.then(next, dc_max).bla)` without the merged coefficients, which a
    /// chain's pass key does not read: about half of a merge's instructions (its thirteen
    /// complex products and their `f64` copies), in one merge in three of the table build's.
    pub(super) fn then_rung(&self, next: &Built, dc_max: Fx) -> Rung {
        let (_, r) = self.then_bounds(next, dc_max);
        Rung::of_radius(r, f64_r2(r), self.bla.x2_max.max(next.bla.x2_max))
    }

    /// The entry as the table stores it: without the bounds, with its [`Bla::lin_nd`] (only
    /// stored entries are jumped with, so the chains and pass tests of the build skip it).
    pub(super) fn stored(&self, dc_max: Fx) -> Bla {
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
    pub(super) fn new(k: Coefs<Fx>, r: Fx, len: u32, x2_max: f64) -> Bla {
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
    pub(super) fn linear_below(k: &Coefs<Fx>, r: Fx, dc_max: Fx) -> Fx {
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
pub(super) fn fx_mul(a: Fx, b: Fx) -> Fx {
    let mut p = a;
    p.mul_assign(&b);
    p
}

/// `x·y` as a value.
pub(super) fn cx_mul(x: &Cx<Fx>, y: &Cx<Fx>, s: &mut Scratch<Fx>) -> Cx<Fx> {
    let mut z = *x;
    z.mul_assign(y, s);
    z
}

pub(super) fn abs(z: &Cx<Fx>) -> Fx {
    let mut r = Fx::ZERO;
    z.abs_into(&mut r);
    r
}

/// Linear coefficients of every register (`δ_reg ≈ a·δx + b·Δc`) through one step: `F'` and
/// `∂F/∂c` for the nucleus search (the BLA table has its own [`QuadMachine`]).
pub(super) struct LinearMachine<'a> {
    pub(super) a: [Cx<Fx>; 5],
    pub(super) b: [Cx<Fx>; 5],
    pub(super) refs: &'a RefStep<Fx>,
    pub(super) n: u32,
    pub(super) weights: Weights<Fx>,
    pub(super) mandelbrot: bool,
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
pub(super) struct QuadMachine<'a> {
    pub(super) c: [[Cx<Fx>; 5]; 5],
    pub(super) refs: &'a RefStep<Fx>,
    pub(super) n: u32,
    pub(super) weights: Weights<Fx>,
    /// `ε/(n−1)` and `κ`: a `T` input's quadratic part may reach the first times `|X_src|`,
    /// the whole input the second (see math.md §8.4).
    pub(super) acc: Fx,
    pub(super) kappa: Fx,
    pub(super) mandelbrot: bool,
    pub(super) valid: Validity,
}

/// Indices of [`QuadMachine::c`].
pub(super) const CA: usize = 0;
pub(super) const CB: usize = 1;
pub(super) const CAA: usize = 2;
pub(super) const CAB: usize = 3;
pub(super) const CBB: usize = 4;

impl QuadMachine<'_> {
    pub(super) fn coefs(&self, r: Reg) -> Coefs<Fx> {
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
