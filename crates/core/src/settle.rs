//! Proven interior settling: around a reference orbit that does not escape, a tube of radii
//! `u_m` such that every orbit inside it at step `m` (for every `c` of a disc) stays inside it to
//! the reference's end, so it cannot escape before max_iter. The deep engines give such a
//! pixel its count (max_iter) at once instead of stepping it there.
//!
//! The bound comes from the scheme's own register program run on first-order **Taylor models**
//! with a remainder ([`ModelMachine`], `docs/math.md` §8.3a): the disc `D(X̃_m, t)` and the
//! disc of `c` go through one step, and the model, which contains `F(x, c)` exactly for every
//! `x`, `c` in them (the rounding of `f64` and of the weights included), bounds
//! `|x_{m+1} − X̃_{m+1}|` by `φ_m(t)`. The computed bound is a polynomial in `t` with
//! non-negative coefficients, hence convex, so on `[0, cap]` it lies below its chord:
//! `φ_m(t) ≤ φ_m(0) + a_m t`. The tube then follows backwards from the end: `u_L = cap_L`,
//! `u_m = min(cap_m, (u_{m+1} − φ_m(0))/a_m)` (0 when that is not positive), where
//! `cap_m ≤ cap` keeps the tube inside the escape radius.

use crate::complex::{Cx, Scratch};
use crate::escape::escape_radius_without_c;
use crate::params::SchemeParams;
use crate::perturb::Weights;
use crate::scheme::{Ops, Reg, Scheme, W, WithScheme, dispatch};

/// Unit roundoff of `f64`.
const EPS: f64 = f64::EPSILON / 2.0;
/// The widest tube considered is `2^10·C` within these bounds: far below the scale of an
/// orbit, so that the chord's slope is the derivative's size to a few digits, far above what
/// the disc of `c` moves the orbit by (`|∂F/∂c|·C` per step), and wide enough to catch an
/// orbit long before its delta would shrink to the precision of the reference.
const MIN_CAP: f64 = 1.0 / (1u64 << 20) as f64;
const MAX_CAP: f64 = 1.0 / (1u64 << 8) as f64;

/// A first-order Taylor model of a register over the step's two unknowns, `δ = x − X̃_m`
/// (`|δ| ≤ t`) and `Δc` (`|Δc| ≤ C`): every value it stands for is `m + j·δ + k·Δc + e` with
/// `|e| ≤ r`. Plain balls lose the correlation between the terms of a convex combination
/// (`α T(y) + (1 − α) x` with `y` itself from `x`) and overestimate the growth of `F` by the
/// sum of the terms' sizes instead of `|F'|`; the linear parts here cancel as the derivative
/// does, and only the second and higher orders go into `r`.
#[derive(Clone, Copy, Debug)]
struct Model {
    m: Cx<f64>,
    j: Cx<f64>,
    k: Cx<f64>,
    r: f64,
}

fn abs(z: &Cx<f64>) -> f64 {
    z.re.hypot(z.im)
}

fn mul(a: &Cx<f64>, b: &Cx<f64>) -> Cx<f64> {
    let mut p = Cx::new(0.0, 0.0);
    p.assign_mul(a, b);
    p
}

/// An upper bound of a radius sum or product of a few terms computed with round-to-nearest
/// (each rounding is below `EPS` relative; the absolute term covers underflow).
fn up(r: f64) -> f64 {
    r * (1.0 + 16.0 * EPS) + f64::MIN_POSITIVE
}

/// The scheme's [`Ops`] on [`Model`]s: the centres take the same `f64` operations as the value
/// machine, the radii bound everything else.
struct ModelMachine {
    regs: [Model; 5],
    n: u32,
    /// `c` rounded to `f64` and that rounding.
    c: Cx<f64>,
    c_err: f64,
    /// The ranges of `δ` and `Δc`.
    t: f64,
    dc: f64,
    /// `α, β, γ` rounded to `f64` and `1 − w` of those (as the value machine has them).
    w: [f64; 3],
    wc: [f64; 3],
    /// The Jungck map's `s`, `t` and `1/s` when it is not the identity.
    jungck: Option<[Cx<f64>; 3]>,
    /// `C(n, j)` for `j = 0..=n`.
    binom: Vec<f64>,
    scratch: Scratch<f64>,
}

impl ModelMachine {
    fn new(params: &SchemeParams, c: Cx<f64>, dc: f64) -> Self {
        // The weights and Jungck's `s`, `1/s` exactly as the delta machines round them.
        let Weights { w, wc, s } = Weights::<f64>::new(params, &());
        let jungck = s.map(|(s, inv)| [s, Cx::<f64>::from_decimal(&params.t, &()), inv]);
        let n = params.n;
        let mut binom = vec![1.0f64; n as usize + 1];
        for j in 1..=n as usize {
            binom[j] = binom[j - 1] * f64::from(n + 1 - j as u32) / j as f64;
        }
        let zero = Cx::new(0.0, 0.0);
        ModelMachine {
            regs: [Model {
                m: zero,
                j: zero,
                k: zero,
                r: 0.0,
            }; 5],
            n,
            c,
            c_err: 2.0 * EPS * abs(&c),
            t: 0.0,
            dc,
            w,
            wc,
            jungck,
            binom,
            scratch: Scratch::new(&()),
        }
    }

    /// The largest `|value − m|` of a model.
    fn dev(&self, a: &Model) -> f64 {
        up(abs(&a.j) * self.t + abs(&a.k) * self.dc + a.r)
    }

    /// `F` from `D(x, t)` for every `Δc`: the model of `x_{m+1}`.
    fn step<S: Scheme>(&mut self, x: Cx<f64>, t: f64) -> Model {
        self.t = t;
        self.regs[Reg::X as usize] = Model {
            m: x,
            j: Cx::new(1.0, 0.0),
            k: Cx::new(0.0, 0.0),
            r: 0.0,
        };
        S::step(self);
        self.regs[Reg::X as usize]
    }

    /// A bound of `|x_{m+1} − next|` over the model.
    fn reach(&self, a: &Model, next: &Cx<f64>) -> f64 {
        let mut d = a.m;
        d.sub_assign(next);
        up(up(abs(&d)) + self.dev(a))
    }
}

impl Ops for ModelMachine {
    fn has_jungck_s(&self) -> bool {
        self.jungck.is_some()
    }

    fn swap(&mut self, a: Reg, b: Reg) {
        self.regs.swap(a as usize, b as usize);
    }

    fn t(&mut self, dst: Reg, src: Reg) {
        let a = self.regs[src as usize];
        let n = self.n;
        let mut m = a.m;
        m.assign_powi(&a.m, n, &mut self.scratch);
        // T'(m) = n·m^{n−1}.
        let mut d1 = a.m;
        if n > 1 {
            d1.assign_powi(&a.m, n - 1, &mut self.scratch);
        } else {
            d1 = Cx::new(1.0, 0.0);
        }
        d1.scale_assign(&f64::from(n));
        // |(m + d)^n − m^n − n m^{n−1} d| ≤ Σ_{j≥2} C(n,j)|m|^{n−j}|d|^j (Horner in |d|, no
        // cancellation; `a^k` is rounded once per product, `4n·EPS` relative covers it).
        let (s, am) = (self.dev(&a), up(abs(&a.m)));
        let mut g = 0.0;
        for i in (2..=n as usize).rev() {
            g = (g + self.binom[i] * am.powi(n as i32 - i as i32)) * s;
        }
        let g = up(g * s) * (1.0 + 4.0 * f64::from(n) * EPS);
        // Binary powering: at most 2·log₂ n complex products, each within 3·EPS relative; the
        // derivative's powers likewise; and the products below.
        let ad = abs(&d1);
        let rounding = 8.0 * f64::from(n) * EPS * (am.powi(n as i32) + ad * s);
        let (j, mut k) = (mul(&d1, &a.j), mul(&d1, &a.k));
        k.re += 1.0;
        m.add_assign(&self.c);
        let r = up(ad * a.r + g + rounding + self.c_err + 2.0 * EPS * (abs(&m) + self.dc));
        self.regs[dst as usize] = Model { m, j, k, r };
    }

    fn mix(&mut self, dst: Reg, w: W, a: Reg, b: Reg) {
        let (wi, wc) = (self.w[w as usize], self.wc[w as usize]);
        let (ma, mb) = (self.regs[a as usize], self.regs[b as usize]);
        let lin = |x: &Cx<f64>, y: &Cx<f64>| {
            let mut z = *y;
            z.scale_assign(&wc);
            z.add_scaled(&wi, x);
            z
        };
        let (m, j, k) = (lin(&ma.m, &mb.m), lin(&ma.j, &mb.j), lin(&ma.k, &mb.k));
        // The exact weights are within EPS·|w| of `wi` and EPS·(|w| + |1 − w|) of `wc`; the
        // products and sums round within EPS of each term.
        let (aw, ac) = (wi.abs(), wc.abs());
        let spread =
            4.0 * EPS * (aw + ac) * (abs(&ma.m) + abs(&mb.m) + self.dev(&ma) + self.dev(&mb));
        let r = up(aw * ma.r + ac * mb.r + spread);
        self.regs[dst as usize] = Model { m, j, k, r };
    }

    fn s_apply(&mut self, dst: Reg, src: Reg) {
        let [s, t, _] = self.jungck.expect("Jungck map");
        let a = self.regs[src as usize];
        let mut m = mul(&s, &a.m);
        m.add_assign(&t);
        let as_ = abs(&s);
        let r = up(as_ * a.r + 8.0 * EPS * (as_ * (abs(&a.m) + self.dev(&a)) + abs(&t)));
        self.regs[dst as usize] = Model {
            m,
            j: mul(&s, &a.j),
            k: mul(&s, &a.k),
            r,
        };
    }

    fn s_solve(&mut self, reg: Reg) {
        let [_, t, inv] = self.jungck.expect("Jungck map");
        let a = self.regs[reg as usize];
        let mut m = a.m;
        m.sub_assign(&t);
        m.mul_assign(&inv, &mut self.scratch);
        let ai = abs(&inv);
        let size = abs(&a.m) + abs(&t) + self.dev(&a);
        let r = up(ai * a.r + 8.0 * EPS * ai * size);
        self.regs[reg as usize] = Model {
            m,
            j: mul(&a.j, &inv),
            k: mul(&a.k, &inv),
            r,
        };
    }
}

/// Per index `m` of the orbit `xs` (`X̃_0 … X̃_L`, the reference rounded to `f64`, at `c`):
/// the squared `|δ|` below which a pixel at `m` — whose exact `c` is within `dc` of `c`, and
/// whose delta `δ = x − X_m` is computed to better than half its size — provably never leaves
/// the tube before step `L`, hence cannot escape before it; 0 where no tube is proven. (The
/// pixel loops' `X_m` may be the `Fx` copy or the exact value instead of `X̃_m`: that rounding
/// is taken off the radius.)
///
/// With `cycle = Some(s)` the orbit repeats (`X̃_L = X̃_s`, the pixel then goes on from index
/// `s` with the same delta) and the tube holds for ever: its radius at `L` is at most its
/// radius at `s`, so a pixel inside it at `L` is inside it at `s`. It is found by lowering
/// the end radius to the one the backward pass gives at `s` until that is no smaller (a few
/// rounds for an attracting cycle; none found, no tube). An orbit that holds several rounds
/// of its cycle gets one round's tube on each.
pub fn settle_radii(
    params: &SchemeParams,
    c: Cx<f64>,
    dc: f64,
    xs: &[Cx<f64>],
    cycle: Option<usize>,
) -> Vec<f64> {
    if let Some(s) = cycle {
        let q = round_of(xs, s);
        if s + q + 1 < xs.len() {
            // Several rounds of one cycle (`mpfr::reference` stores a short one so): the
            // closed tube of one round holds on every round (a pixel inside it at a round's
            // end is inside it at `s`), so one round is computed and repeated. (Over all
            // rounds every backward pass would cost as many times more: for a 2 000-step
            // stored orbit of a fixed point, most of an interior view's render.)
            let one = settle_radii(params, c, dc, &xs[..=s + q], cycle);
            return (0..xs.len())
                .map(|k| match k {
                    k if k < s + q => one[k],
                    k if k + 1 == xs.len() => one[s + q],
                    k => one[s + (k - s) % q],
                })
                .collect();
        }
    }
    struct Tube<'a> {
        machine: ModelMachine,
        xs: &'a [Cx<f64>],
        cap: f64,
    }
    impl WithScheme for Tube<'_> {
        type Output = Vec<(f64, f64)>;
        /// `(φ_m(0), a_m)` per step.
        fn run<S: Scheme>(mut self) -> Vec<(f64, f64)> {
            let (mm, cap) = (&mut self.machine, self.cap);
            self.xs
                .windows(2)
                .map(|w| {
                    let at0 = mm.step::<S>(w[0], 0.0);
                    let b = mm.reach(&at0, &w[1]);
                    let at_cap = mm.step::<S>(w[0], cap);
                    let a = up((mm.reach(&at_cap, &w[1]) - b) / cap);
                    (b, a)
                })
                .collect()
        }
    }
    let Some(last) = xs.last() else {
        return Vec::new();
    };
    // No pixel escapes while |x| ≤ R₀ (its radius is at least that, whatever its `c`).
    let r0 = escape_radius_without_c(params) * (1.0 - 1e-9);
    let widest = (1024.0 * dc).clamp(MIN_CAP, MAX_CAP);
    let cap = |x: &Cx<f64>| widest.min(r0 - up(abs(x))).max(0.0);
    let steps = dispatch(
        params.kind,
        Tube {
            machine: ModelMachine::new(params, c, dc),
            xs,
            cap: widest,
        },
    );
    // The tube backwards from radius `end` at the last index.
    let pass = |end: f64| {
        let mut u = vec![0.0; xs.len()];
        let mut next = end;
        u[xs.len() - 1] = next;
        for (i, &(b, a)) in steps.iter().enumerate().rev() {
            next = if b.is_finite() && a.is_finite() && next > b {
                let reach = if a > 0.0 {
                    (next - b) / a
                } else {
                    f64::INFINITY
                };
                cap(&xs[i]).min(reach * (1.0 - 16.0 * EPS))
            } else {
                0.0
            };
            u[i] = next;
        }
        u
    };
    let mut u = pass(cap(last));
    if let Some(s) = cycle {
        const ROUNDS: usize = 16;
        let mut end = cap(last);
        let mut closed = false;
        for _ in 0..ROUNDS {
            if u[s] >= end {
                closed = true;
                break;
            }
            end = u[s];
            if end <= 0.0 {
                break;
            }
            u = pass(end);
        }
        if !closed {
            return vec![0.0; xs.len()];
        }
    }
    // The pixel's true distance to X̃_m is at most twice its computed |δ| plus the rounding of
    // X̃_m itself (4·EPS·|X̃_m|, and an underflowed part far below any tube).
    u.iter()
        .zip(xs)
        .map(|(&u, x)| {
            let d = 0.5 * (u - 4.0 * EPS * abs(x) - 1e-300);
            if d > 0.0 { d * d } else { 0.0 }
        })
        .collect()
}

/// The shortest `q` with which `xs[s..]` repeats bit for bit, whole rounds to its end.
fn round_of(xs: &[Cx<f64>], s: usize) -> usize {
    let len = xs.len().saturating_sub(s + 1);
    let same = |a: &Cx<f64>, b: &Cx<f64>| {
        a.re.to_bits() == b.re.to_bits() && a.im.to_bits() == b.im.to_bits()
    };
    (1..len)
        .find(|&q| len.is_multiple_of(q) && (s + q..xs.len()).all(|k| same(&xs[k], &xs[k - q])))
        .unwrap_or(len)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decimal::Decimal;
    use crate::params::SchemeKind;
    use crate::scheme::Machine;

    fn params(kind: SchemeKind, n: u32) -> SchemeParams {
        let d = |s: &str| s.parse::<Decimal>().unwrap();
        let p = SchemeParams::new(kind, n, d("0.7"), d("0.4"), d("0.9")).unwrap();
        if kind == SchemeKind::JungckIshikawa {
            let z = |s: &str| s.parse().unwrap();
            return p.with_jungck_s(z("1.5+0.5i"), z("0.1-0.2i")).unwrap();
        }
        p
    }

    /// One step of the value machine from `x` at `c`.
    fn step(p: &SchemeParams, x: Cx<f64>, c: Cx<f64>) -> Cx<f64> {
        let mut m = Machine::<f64>::new(p, &c, &());
        m.set_x(&x);
        m.steps(p.kind, 1);
        *m.x()
    }

    /// One step of the model machine from `D(x, t)`: the centre and the largest deviation.
    fn model_step(p: &SchemeParams, x: Cx<f64>, t: f64, c: Cx<f64>, dc: f64) -> (Cx<f64>, f64) {
        struct One<'a>(&'a mut ModelMachine, Cx<f64>, f64);
        impl WithScheme for One<'_> {
            type Output = (Cx<f64>, f64);
            fn run<S: Scheme>(self) -> (Cx<f64>, f64) {
                let m = self.0.step::<S>(self.1, self.2);
                (m.m, self.0.dev(&m))
            }
        }
        let mut bm = ModelMachine::new(p, c, dc);
        dispatch(p.kind, One(&mut bm, x, t))
    }

    fn orbit(p: &SchemeParams, c: Cx<f64>, len: usize) -> Vec<Cx<f64>> {
        let mut m = Machine::<f64>::new(p, &c, &());
        (0..=len)
            .map(|_| {
                let x = *m.x();
                m.steps(p.kind, 1);
                x
            })
            .collect()
    }

    #[test]
    fn model_centres_take_the_value_machines_operations() {
        for kind in SchemeKind::ALL {
            for n in [2, 3, 5] {
                let p = params(kind, n);
                let (x, c) = (Cx::new(0.31, -0.27), Cx::new(-0.4, 0.45));
                let (m, r) = model_step(&p, x, 0.0, c, 0.0);
                assert_eq!(m, step(&p, x, c), "{kind:?} n={n}");
                // A point still has the roundings of a step.
                assert!(r > 0.0 && r < 1e-14, "{kind:?} n={n}: {r}");
            }
        }
    }

    #[test]
    fn every_image_of_the_disc_lies_inside_the_model_bound() {
        for kind in SchemeKind::ALL {
            for n in [2, 3, 4] {
                let p = params(kind, n);
                let (x, c, t, dc) = (Cx::new(0.3, -0.2), Cx::new(-0.5, 0.3), 1e-3, 2e-4);
                let (m, r) = model_step(&p, x, t, c, dc);
                let mut widest = 0f64;
                for i in 0..64 {
                    for j in 0..8 {
                        let (a, e) = (i as f64 * 0.0982, j as f64 * 0.785);
                        let xs = Cx::new(x.re + t * a.cos(), x.im + t * a.sin());
                        let cs = Cx::new(c.re + dc * e.cos(), c.im + dc * e.sin());
                        let mut d = step(&p, xs, cs);
                        d.sub_assign(&m);
                        widest = widest.max(abs(&d));
                    }
                }
                // Inside, and not much larger: the linear part is exact, so the bound is
                // `|F_x|t + |F_c|C` up to the second order.
                assert!(widest <= r, "{kind:?} n={n}: {widest} > {r}");
                assert!(widest > 0.9 * r, "{kind:?} n={n}: {widest} vs {r}");
            }
        }
    }

    #[test]
    fn orbits_inside_an_interior_tube_stay_in_it() {
        // Ishikawa α = β = ½ at c = i: attracted to a fixed point; every c within 1e-9 too.
        let p = SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap();
        let (c, dc, len) = (Cx::new(0.0, 1.0), 1e-9, 300);
        let xs = orbit(&p, c, len);
        let v = settle_radii(&p, c, dc, &xs, None);
        assert_eq!(v.len(), xs.len());
        assert!(v.iter().all(|&v| v > 1e-16), "{:?}", &v[..5]);
        // Orbits started on the tube's edge (as the pixel loops would test it: |δ|² < v)
        // with `c` anywhere in the disc.
        for (i, m0) in [0usize, 7, 150].into_iter().enumerate() {
            for k in 0..16 {
                let (a, e) = (k as f64 * 0.39, (k + i) as f64 * 1.1);
                let r = v[m0].sqrt() * 0.999;
                let mut x = Cx::new(xs[m0].re + r * a.cos(), xs[m0].im + r * a.sin());
                let cs = Cx::new(c.re + dc * e.cos(), c.im + dc * e.sin());
                for (m, xm) in xs.iter().enumerate().skip(m0) {
                    let mut d = x;
                    d.sub_assign(xm);
                    assert!(abs(&d) <= 2.0 * v[m].sqrt() + 1e-15, "{m0} {k} {m}");
                    x = step(&p, x, cs);
                }
            }
        }
    }

    #[test]
    fn a_tube_around_a_cycle_holds_for_ever() {
        // Orbits that repeat exactly in f64 (as the MPFR reference does at its precision):
        // Ishikawa at c = i (a fixed point), Picard at c = −1 (the 2-cycle 0, −1) and
        // Mann α = 0.9 at c = −1.1 (a 2-cycle).
        let mann = SchemeParams::new(
            SchemeKind::Mann,
            2,
            "0.9".parse().unwrap(),
            "1".parse().unwrap(),
            "1".parse().unwrap(),
        )
        .unwrap();
        let cases = [
            (
                SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap(),
                Cx::new(0.0, 1.0),
            ),
            (params(SchemeKind::Picard, 2), Cx::new(-1.0, 0.0)),
            (mann, Cx::new(-1.1, 0.0)),
        ];
        for (p, c) in cases {
            let xs = orbit(&p, c, 4000);
            // Brent: the first exact return to a saved X_s (s a power of two).
            let (s, end) = (1..xs.len())
                .find_map(|k| {
                    let s = 1 << (usize::BITS - 1 - k.leading_zeros());
                    (s < k && xs[k] == xs[s]).then_some((s, k))
                })
                .expect("the f64 orbit repeats");
            let xs = &xs[..=end];
            let dc = 1e-9;
            let v = settle_radii(&p, c, dc, xs, Some(s));
            assert!(v.iter().all(|&v| v > 1e-16), "{c:?}: {:?}", &v[..4]);
            assert!(v[end] <= v[s] * (1.0 + 1e-12));
            // Stored three rounds round (as `mpfr::reference` stores short cycles): one
            // round's tube, repeated.
            let three: Vec<Cx<f64>> = xs
                .iter()
                .chain(&xs[s + 1..])
                .chain(&xs[s + 1..])
                .copied()
                .collect();
            assert_eq!(round_of(&three, s), end - s);
            let v3 = settle_radii(&p, c, dc, &three, Some(s));
            let per = end - s;
            for (k, &r) in v3.iter().enumerate() {
                let want = match k {
                    k if k < end => v[k],
                    k if k + 1 == three.len() => v[end],
                    k => v[s + (k - s) % per],
                };
                assert_eq!(r.to_bits(), want.to_bits(), "{c:?} {k}");
            }
            // Orbits from the tube's edge, with any c of the disc, for ten times around.
            for m0 in [0, s, end - 1] {
                for k in 0..16 {
                    let (a, e) = (k as f64 * 0.39, k as f64 * 1.1);
                    let r = v[m0].sqrt() * 0.999;
                    let mut x = Cx::new(xs[m0].re + r * a.cos(), xs[m0].im + r * a.sin());
                    let cs = Cx::new(c.re + dc * e.cos(), c.im + dc * e.sin());
                    let mut m = m0;
                    for _ in 0..10 * end {
                        if m == end {
                            m = s;
                        }
                        let mut d = x;
                        d.sub_assign(&xs[m]);
                        assert!(abs(&d) <= 2.0 * v[m].sqrt() + 1e-15, "{c:?} {m0} {k} {m}");
                        x = step(&p, x, cs);
                        m += 1;
                    }
                }
            }
        }
    }

    #[test]
    fn no_tube_where_some_c_of_the_disc_escapes() {
        // Picard at the cusp c = 1/4: the orbit creeps towards 1/2, but c = 1/4 + 1e-2 in the
        // disc escapes in a few dozen steps, from anywhere near it.
        let p = params(SchemeKind::Picard, 2);
        let (c, len) = (Cx::new(0.25, 0.0), 2000);
        let xs = orbit(&p, c, len);
        let v = settle_radii(&p, c, 1e-2, &xs, None);
        assert!(v[..len - 200].iter().all(|&v| v == 0.0));
        // The same machinery on an attracting fixed point (c = −0.1) proves a tube at once.
        let c = Cx::new(-0.1, 0.0);
        let v = settle_radii(&p, c, 1e-6, &orbit(&p, c, len), None);
        assert!(v[0] > 1e-14, "{}", v[0]);
    }
}
