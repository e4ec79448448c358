//! The common start of a deep view, computed once: every pixel's delta as a polynomial in its
//! offset, by running the perturbation step on truncated series with a proven remainder
//! ([`jungck_core::series`], `docs/math.md` §8.7).
//!
//! Mandelbrot pixels start at `δ = 0` with their own `Δc`, Julia pixels at `δ = Δz0`; for
//! every pixel of a deep view the first period (often more) of the reference is the same
//! sequence of BLA jumps, which the per-pixel code would repeat a million times. Here the
//! delta is a series in `s = offset/T` (`T` the largest offset of the image, so `|s| ≤ 1`)
//! and runs the reference's steps until one of these could differ between pixels:
//!
//! - **accuracy**: the remainder bound exceeds `ε` times the linear term (`e ≤ ε·|b_1|`, so
//!   every pixel's delta is the exact one of an offset within relative `ε` of its own — the
//!   BLA tables' tolerance, and no pixel gets a looser one);
//! - **events**: an escape, a rebase onto a start or critical point (or Pauldelbrot's test,
//!   which only runs where a rebase is considered) becomes possible for some `|s| ≤ 1`:
//!   `(|X| + S)² ≥ bail`, or `0 < |X − P| ≤ 2S` for a point `P` (`S` bounds `|δ|` on the
//!   disc); otherwise `|X + δ − P| < |δ|` cannot hold. The reference's end (Zhuoran's rebase onto its
//!   start, the nucleus references' period) is passed through when the choice is the same for
//!   every pixel: no critical points and no rebase floor.
//!
//! A pixel then starts at the last index reached with `δ` = the polynomial at its `s`, and the
//! per-pixel code goes on from there. Only the rounding differs from running each pixel:
//! counts move only where an orbit is chaotically sensitive (`tests/deep.rs` checks them
//! against MPFR).

use jungck_core::complex::Cx;
use jungck_core::perturb::{DeltaMachine, RefStep};
use jungck_core::real::Real;
use jungck_core::scheme::Scheme;
use jungck_core::series::Series;
use jungck_core::{Fx, SchemeParams};

/// Terms of the series: degree 7 in the offset.
pub const TERMS: usize = 8;

/// Below this `T` the coefficients are `Fx`; above it `f64` (several times faster): every
/// coefficient and bound that matters is then at least `ε·T` and far inside `f64`'s range,
/// and what underflows is below `1e-308`, negligible against the remainder allowed.
const F64_MIN_T: f64 = 1e-250;

/// Where every pixel starts: iteration `k` at index `m` of the main reference, with the delta
/// `Σ coef[i]·s^i` for its `s = offset/T`.
#[derive(Clone, Debug)]
pub struct CommonStart {
    pub k: u32,
    pub m: usize,
    coef: Coefs,
    inv_t: Fx,
}

/// The coefficients in the type the series ran in. Each pixel evaluates them once, and in
/// `Fx` that cost a sixth of a `1e14` render (1280×720); `f64` coefficients evaluate in `f64`,
/// with the same roundings (`Fx` rounds as `f64` does) unless a partial sum is subnormal.
/// `Fx` coefficients keep a copy over one power of two ([`Scaled`]) where they fit one.
// (One per render: its size does not matter, an indirection per pixel might.)
#[allow(clippy::large_enum_variant)]
#[derive(Clone, Debug)]
enum Coefs {
    F64([Cx<f64>; TERMS]),
    Fx([Cx<Fx>; TERMS], Option<Scaled>),
}

/// `Fx` coefficients as `f64` mantissas over one power of two: `coef[i] = m[i]·2^e` for
/// `i < len`, every non-zero part a normal `f64` (the largest in `[1, 2)`), and the terms from
/// `len` on too small to change a bit of the sum for any `|s| ≤ 1` (in a deep view each
/// coefficient is about `|δ|` times the one before, so `len` is 1 or 2). `Fx` operations
/// round as `f64` ones do on the same values, and a power of two changes no rounding, so
/// Horner's rule on the mantissas gives the bits it gives in `Fx` wherever no product falls
/// below `f64`'s normal range ([`Scaled::horner`] checks each one). On 4e533 (1280×720) the
/// pixels' `Fx` Horner was a twentieth of the render's instructions.
#[derive(Clone, Debug)]
struct Scaled {
    m: [Cx<f64>; TERMS],
    len: usize,
    e: i32,
}

/// `v` as an `f64` if that is exact and `v` is zero or normal there.
fn normal_f64(v: Fx) -> Option<f64> {
    let f = v.to_f64();
    (v.is_zero() || f.abs() >= f64::MIN_POSITIVE).then_some(f)
}

fn abs_fx(mut v: Fx) -> Fx {
    v.abs_assign();
    v
}

impl Scaled {
    /// The fewest leading terms that hold every bit of the sum, over one power of two; `None`
    /// where those have a non-zero part more than `2^1022` below their largest.
    ///
    /// Horner's rule forms `acc·s + coef[h]` with `|acc| ≤ u = Σ_{i>h} 2^{i−h}|coef[i]|₁` for
    /// `|s|∞ ≤ 1` (`|z|₁ = |Re z| + |Im z|`); where both parts of `coef[h]` exceed `2⁶⁴u`,
    /// each part of the product is more than 60 binades below them and the `Fx` sum returns
    /// `coef[h]` itself, so the terms above `h` change nothing.
    fn of(coef: &[Cx<Fx>; TERMS]) -> Option<Scaled> {
        let margin = Fx::new(1.0, 64);
        let absorbs = |h: usize| {
            let mut u = Fx::ZERO;
            for c in coef[h + 1..].iter().rev() {
                u.add_assign(&abs_fx(c.re));
                u.add_assign(&abs_fx(c.im));
                u.mul2_assign();
            }
            u.mul_assign(&margin);
            u.is_zero() || abs_fx(coef[h].re) > u && abs_fx(coef[h].im) > u
        };
        let len = (0..TERMS).find(|&h| absorbs(h))? + 1;
        let kept = &coef[..len];
        let parts = kept.iter().flat_map(|z| [z.re, z.im]);
        let e = parts
            .filter(|v| !v.is_zero())
            .map(Fx::log2_floor)
            .max()
            .unwrap_or(0);
        let down = Fx::new(1.0, e.checked_neg()?);
        let mut ok = true;
        let mut m = [Cx::new(0.0, 0.0); TERMS];
        for (m, z) in m.iter_mut().zip(kept) {
            let mut part = |mut v: Fx| {
                v.mul_assign(&down);
                let f = normal_f64(v);
                ok &= f.is_some();
                f.unwrap_or(0.0)
            };
            *m = Cx::new(part(z.re), part(z.im));
        }
        ok.then_some(Scaled { m, len, e })
    }

    /// [`horner`] in `Fx` at `s`, in `f64` on the mantissas; `None` where `|s|∞ > 1`, `s`
    /// has a part below `f64`'s normal range, or a product of two non-zero values falls below
    /// it (`Fx` would keep bits there that `f64` rounds away).
    fn horner(&self, s: &Cx<Fx>) -> Option<Cx<Fx>> {
        let s = Cx::new(normal_f64(s.re)?, normal_f64(s.im)?);
        if s.re.abs() > 1.0 || s.im.abs() > 1.0 {
            return None;
        }
        let mut acc = self.m[self.len - 1];
        let mut lost = false;
        for c in self.m[..self.len - 1].iter().rev() {
            // (The step's own products, which the optimiser computes once.)
            for (a, b) in [
                (acc.re, s.re),
                (acc.im, s.im),
                (acc.re, s.im),
                (acc.im, s.re),
            ] {
                lost |= (a * b).abs() < f64::MIN_POSITIVE && a != 0.0 && b != 0.0;
            }
            horner_step(&mut acc, &s, c);
        }
        (!lost && acc.re.is_finite() && acc.im.is_finite())
            .then(|| Cx::new(Fx::new(acc.re, self.e), Fx::new(acc.im, self.e)))
    }
}

/// `Σ coef[i]·s^i` by Horner's rule.
fn horner<R: Coef>(coef: &[Cx<R>; TERMS], s: &Cx<R>) -> Cx<R> {
    let mut acc = coef[TERMS - 1];
    for c in coef[..TERMS - 1].iter().rev() {
        horner_step(&mut acc, s, c);
    }
    acc
}

/// `acc ← acc·s + c`: Horner's step, the same operations in every type (so that
/// [`Scaled::horner`] rounds as [`horner`] in `Fx` does).
#[inline(always)]
fn horner_step<R: Coef>(acc: &mut Cx<R>, s: &Cx<R>, c: &Cx<R>) {
    let prev = *acc;
    acc.assign_mul(&prev, s);
    acc.add_assign(c);
}

impl CommonStart {
    /// The delta of the pixel at `offset` (its `Δc` for Mandelbrot images, its `Δz0` for
    /// Julia images).
    pub fn delta(&self, offset: &Cx<Fx>) -> Cx<Fx> {
        let mut s = *offset;
        s.re.mul_assign(&self.inv_t);
        s.im.mul_assign(&self.inv_t);
        match &self.coef {
            // (`|s| ≤ 1`, so `s` converts exactly unless it is below `1e-308`, where its
            // terms are far below the remainder allowed.)
            Coefs::F64(c) => {
                let d = horner(c, &Cx::new(s.re.to_f64(), s.im.to_f64()));
                Cx::new(d.re.fx(), d.im.fx())
            }
            Coefs::Fx(c, scaled) => scaled
                .as_ref()
                .and_then(|sc| sc.horner(&s))
                .unwrap_or_else(|| horner(c, &s)),
        }
    }
}

impl CommonStart {
    /// The delta of the pixel at `offset` and its derivative in the offset,
    /// `Σ i·coef[i]·s^{i−1} / T` (the distance estimate's start). The remainder bound holds
    /// for the delta; the derivative of the truncated series is the series of the
    /// derivative up to terms of the remainder's order divided by the distance to the
    /// disc's edge, and the estimates are checked against MPFR (`tests/de.rs`).
    pub fn delta_and_slope(&self, offset: &Cx<Fx>) -> (Cx<Fx>, Cx<Fx>) {
        let mut s = *offset;
        s.re.mul_assign(&self.inv_t);
        s.im.mul_assign(&self.inv_t);
        let c: [Cx<Fx>; TERMS] = match &self.coef {
            Coefs::F64(c) => c.map(|z| Cx::new(Fx::from(z.re), Fx::from(z.im))),
            Coefs::Fx(c, _) => *c,
        };
        let mut slope_coef = [Cx::new(Fx::ZERO, Fx::ZERO); TERMS];
        for i in 1..TERMS {
            let f = Fx::from(i as f64);
            let mut z = c[i];
            z.re.mul_assign(&f);
            z.im.mul_assign(&f);
            slope_coef[i - 1] = z;
        }
        let mut slope = horner(&slope_coef, &s);
        slope.re.mul_assign(&self.inv_t);
        slope.im.mul_assign(&self.inv_t);
        (self.delta(offset), slope)
    }
}

/// What the common start must respect.
pub struct StartBounds<'a> {
    /// The largest `|offset|` of the image (`T`).
    pub t: Fx,
    pub mandelbrot: bool,
    /// The main reference's start and the critical points that pixels test.
    pub start: Cx<f64>,
    pub critical: &'a [Cx<f64>],
    /// The smallest rebased `|δ|²` onto the main start (0 for a start at 0).
    pub floor: f64,
    /// The smallest escape radius² of the image's pixels.
    pub bail_sq: f64,
    pub max_iter: u32,
    pub epsilon: f64,
    /// At most this many steps: the series runs serially at about 4 µs a step in `Fx`, while
    /// the steps it takes from a pixel are mostly BLA jumps of many iterations each.
    pub max_steps: u32,
    /// The main reference's cycle start `s` when it ends where it repeats (`X_L = X_s`):
    /// pixels go on from index `s` there with the same delta, and so does the series.
    pub cycle_start: Option<usize>,
}

/// The machine number types of the deep engines, `f64` and `Fx`, with their conversions
/// (the series' coefficients here, the pixels' deltas in `deep`).
pub(crate) trait Coef: Real<Ctx = ()> + Copy {
    fn of_fx(v: Fx) -> Self;
    fn fx(self) -> Fx;
}

impl Coef for f64 {
    #[inline(always)]
    fn of_fx(v: Fx) -> f64 {
        v.to_f64()
    }
    #[inline(always)]
    fn fx(self) -> Fx {
        Fx::from(self)
    }
}

impl Coef for Fx {
    #[inline(always)]
    fn of_fx(v: Fx) -> Fx {
        v
    }
    #[inline(always)]
    fn fx(self) -> Fx {
        self
    }
}

fn modulus<R: Coef>(re: &R, im: &R) -> R {
    let mut r = R::zero(&());
    Cx::new(*re, *im).abs_into(&mut r);
    r
}

/// `Σ(|Re b_i| + |Im b_i|) + e`: a bound of `|δ|` on the disc (without square roots, which
/// cost a tenth of the series' time in `Fx`).
fn sup<R: Coef>(d: &Cx<Series<R, TERMS>>) -> R {
    let mut s = d.re.poly_bound();
    s.add_assign(&d.im.poly_bound());
    s.add_assign(&d.re.e);
    s.add_assign(&d.im.e);
    s
}

/// Runs the series along `orbit` (the main reference) from index 0 and returns the last
/// state every pixel reaches alike, or `None` when that is the start itself.
pub fn common_start<S: Scheme>(
    params: &SchemeParams,
    orbit: &[RefStep<Fx>],
    b: &StartBounds,
) -> Option<CommonStart> {
    if orbit.len() < 2 || b.t.is_zero() || !b.t.is_finite() {
        return None;
    }
    let (k, m, coef) = if b.t.to_f64() >= F64_MIN_T {
        let (k, m, c) = series_run::<S, f64>(params, orbit, b)?;
        (k, m, Coefs::F64(c))
    } else {
        let (k, m, c) = series_run::<S, Fx>(params, orbit, b)?;
        (k, m, Coefs::Fx(c, Scaled::of(&c)))
    };
    Some(CommonStart {
        k,
        m,
        coef,
        inv_t: {
            let mut v = Fx::from(1.0);
            v.div_assign(&b.t);
            v
        },
    })
}

fn series_run<S: Scheme, R: Coef>(
    params: &SchemeParams,
    orbit: &[RefStep<Fx>],
    b: &StartBounds,
) -> Option<(u32, usize, [Cx<R>; TERMS])> {
    type Ser<R> = Series<R, TERMS>;
    let z = R::zero(&());
    let var = Cx::new(Ser::variable(R::of_fx(b.t)), Ser::constant(z));
    let zero = Cx::new(Ser::constant(z), Ser::constant(z));
    let mut dm = DeltaMachine::<Ser<R>>::new(params, if b.mandelbrot { &var } else { &zero }, &());
    dm.set_delta(if b.mandelbrot { &zero } else { &var });
    let eps = R::from_f64(b.epsilon, &());
    let ser = |z: &Cx<Fx>| Cx::new(Ser::constant(R::of_fx(z.re)), Ser::constant(R::of_fx(z.im)));
    let fx = |z: &Cx<f64>| Cx::new(Fx::from(z.re), Fx::from(z.im));
    let two = Fx::from(2.0);
    let wraps = b.critical.is_empty() && b.floor == 0.0;
    let (mut k, mut m) = (0u32, 0usize);
    let mut best: Option<(u32, usize, Cx<Ser<R>>)> = None;
    loop {
        let d = *dm.delta();
        // Accurate enough for every pixel?
        let mut e = d.re.e;
        e.add_assign(&d.im.e);
        let mut lim = modulus(&d.re.c[1], &d.im.c[1]);
        lim.mul_assign(&eps);
        if !e.is_finite() || e > lim {
            break;
        }
        if k > 0 {
            best = Some((k, m, d));
        }
        if k >= b.max_iter || k >= b.max_steps {
            break;
        }
        // Could some pixel meet an event at index m? (In `Fx`: a reference value below
        // `f64`'s range near a point must not read as exactly on it.)
        let x = &orbit[m].x;
        let mut s = sup(&d).fx();
        s.mul_assign(&Fx::from(1.0 + 1e-9));
        let (xf, sf) = (x.to_f64(), s.to_f64());
        let r = (xf.0 * xf.0 + xf.1 * xf.1).sqrt() + sf;
        if r * r >= b.bail_sq {
            break;
        }
        let mut s2 = s;
        s2.mul_assign(&two);
        // (`|D + δ| < |δ|` needs `|D| < 2|δ|`, and never holds for `D = 0`: the reference's
        // start at index 0, or a reference that stays at it.)
        let near = |p: &Cx<f64>| {
            let mut dv = *x;
            dv.sub_assign(&fx(p));
            let mut dd = Fx::ZERO;
            dv.abs_into(&mut dd);
            !dd.is_zero() && dd <= s2
        };
        if b.critical.iter().any(near) {
            break;
        }
        let end = m + 1 >= orbit.len();
        if end && b.cycle_start.is_none() {
            if !wraps {
                break;
            }
            // Every pixel rebases onto the main start: δ ← (X_m − start) + δ, index 0.
            let mut shift = *x;
            shift.sub_assign(&fx(&b.start));
            let mut nd = d;
            nd.add_assign(&ser(&shift));
            dm.set_delta(&nd);
            m = 0;
        } else {
            if let Some(s) = b.cycle_start.filter(|_| end) {
                // A cyclic reference: `X_s = X_m`, so the tests above hold there, and the
                // pixels go on from `s` with the same delta.
                m = s;
            }
            if near(&b.start) {
                break;
            }
        }
        let st = &orbit[m];
        let step = RefStep {
            x: ser(&st.x),
            stages: [ser(&st.stages[0]), ser(&st.stages[1])],
        };
        dm.step::<S>(&step);
        m += 1;
        k += 1;
    }
    let (k, m, d) = best?;
    Some((k, m, std::array::from_fn(|i| Cx::new(d.re.c[i], d.im.c[i]))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use jungck_core::decimal::Decimal;
    use jungck_core::params::SchemeKind;
    use jungck_core::scheme::{Ishikawa, Machine, Picard};

    fn params(kind: SchemeKind) -> SchemeParams {
        let d = |s: &str| s.parse::<Decimal>().unwrap();
        SchemeParams::new(kind, 2, d("0.7"), d("0.4"), d("0.9")).unwrap()
    }

    /// `len` reference steps in `f64` from 0 at `c`.
    fn reference_f64(p: &SchemeParams, c: (f64, f64), len: usize) -> Vec<RefStep<f64>> {
        let mut m = Machine::<f64>::new(p, &Cx::new(c.0, c.1), &());
        m.set_x(&Cx::new(0.0, 0.0));
        (0..len)
            .map(|_| {
                let x = *m.x();
                m.steps(p.kind, 1);
                RefStep {
                    x,
                    stages: [*m.stage(0), *m.stage(1)],
                }
            })
            .collect()
    }

    /// The same in `Fx`, as the references store it.
    fn reference(p: &SchemeParams, c: (f64, f64), len: usize) -> Vec<RefStep<Fx>> {
        let f = |z: &Cx<f64>| Cx::new(Fx::from(z.re), Fx::from(z.im));
        reference_f64(p, c, len)
            .iter()
            .map(|r| RefStep {
                x: f(&r.x),
                stages: [f(&r.stages[0]), f(&r.stages[1])],
            })
            .collect()
    }

    fn bounds(t: f64, max_iter: u32) -> StartBounds<'static> {
        StartBounds {
            t: Fx::from(t),
            mandelbrot: true,
            start: Cx::new(0.0, 0.0),
            critical: &[],
            floor: 0.0,
            bail_sq: 4.0,
            max_iter,
            epsilon: 2f64.powi(-40),
            max_steps: u32::MAX,
            cycle_start: None,
        }
    }

    /// Points of the disc `|s| ≤ 1`: its centre, and rings at radius ½ and 1.
    fn disc() -> Vec<(f64, f64)> {
        let mut v = vec![(0.0, 0.0)];
        for r in [0.5, 1.0] {
            for i in 0..8 {
                let a = f64::from(i) * std::f64::consts::FRAC_PI_4 + 0.3;
                v.push((r * a.cos(), r * a.sin()));
            }
        }
        v
    }

    /// Each pixel's own perturbation: `k` plain steps from δ = 0 with its `Δc`, rebasing onto
    /// the start at the reference's end as the pixel code does.
    fn per_pixel<S: Scheme>(
        p: &SchemeParams,
        orbit: &[RefStep<f64>],
        dc: Cx<f64>,
        k: u32,
    ) -> Cx<f64> {
        let mut dm = DeltaMachine::<f64>::new(p, &dc, &());
        let mut m = 0;
        for _ in 0..k {
            if m + 1 >= orbit.len() {
                let x = orbit[m].x;
                let mut d = *dm.delta();
                d.add_assign(&x);
                dm.set_delta(&d);
                m = 0;
            }
            dm.step::<S>(&orbit[m]);
            m += 1;
        }
        *dm.delta()
    }

    fn check_agrees<S: Scheme>(p: &SchemeParams, orbit: &[RefStep<Fx>], cs: &CommonStart, t: f64) {
        let f = |z: &Cx<Fx>| Cx::new(z.re.to_f64(), z.im.to_f64());
        let orbit: Vec<RefStep<f64>> = orbit
            .iter()
            .map(|r| RefStep {
                x: f(&r.x),
                stages: [f(&r.stages[0]), f(&r.stages[1])],
            })
            .collect();
        let orbit = &orbit[..];
        for s in disc() {
            let dc = Cx::new(s.0 * t, s.1 * t);
            let want = per_pixel::<S>(p, orbit, dc, cs.k);
            let got = cs
                .delta(&Cx::new(Fx::from(dc.re), Fx::from(dc.im)))
                .to_f64();
            let err = ((got.0 - want.re).powi(2) + (got.1 - want.im).powi(2)).sqrt();
            let size = (want.re * want.re + want.im * want.im).sqrt();
            assert!(
                err <= 1e-9 * size + 1e-300,
                "s = {s:?} at k = {}: series {got:?}, perturbation {want:?}",
                cs.k
            );
        }
    }

    #[test]
    fn the_series_delta_is_every_pixels_perturbed_delta() {
        // Ishikawa near an attracting fixed point: the series runs to max_iter, and its
        // delta at every point of the disc is the one the pixel's own steps give.
        let p = params(SchemeKind::Ishikawa);
        let t = 1e-7;
        let orbit = reference(&p, (-0.2, 0.3), 400);
        let cs = common_start::<Ishikawa>(&p, &orbit, &bounds(t, 300)).expect("a start");
        assert_eq!(cs.k, 300);
        check_agrees::<Ishikawa>(&p, &orbit, &cs, t);
    }

    #[test]
    fn a_periodic_reference_is_passed_through_at_its_end() {
        // c near −1: the reference is one period, 0 → c → c² + c ≈ 0, and every pixel rebases
        // at its end (δ ← δ + X_2, as the nucleus references do); the series goes on through
        // 50 periods.
        let p = params(SchemeKind::Picard);
        let t = 1e-6;
        let orbit = reference(&p, (-1.0 + 1e-9, 0.0), 3);
        let end = orbit[2].x.re.to_f64();
        assert!(end != 0.0 && end.abs() < 1e-8);
        let cs = common_start::<Picard>(&p, &orbit, &bounds(t, 100)).expect("a start");
        assert_eq!((cs.k, cs.m), (100, 2));
        check_agrees::<Picard>(&p, &orbit, &cs, t);
        // With a critical point to choose from the choice could differ: it stops at the end.
        let crit = [Cx::new(5.0, 5.0)];
        let b = StartBounds {
            critical: &crit,
            ..bounds(t, 100)
        };
        let cs = common_start::<Picard>(&p, &orbit, &b).expect("a start");
        assert_eq!((cs.k, cs.m), (2, 2));
    }

    #[test]
    fn it_stops_before_any_pixel_of_the_disc_escapes() {
        // c = 0.26 is just outside the Mandelbrot set: orbits escape slowly, and pixels of the
        // disc escape at different iterations.
        let p = params(SchemeKind::Picard);
        let (c0, t) = (0.26, 1e-6);
        let orbit = reference(&p, (c0, 0.0), 200);
        let cs = common_start::<Picard>(&p, &orbit, &bounds(t, 200)).expect("a start");
        // The first index k with |x_k| > 2 (the pixel code tests x_k before stepping from k,
        // so a start at k is still before that pixel's escape).
        let escape = |s: (f64, f64)| {
            let c = (c0 + s.0 * t, s.1 * t);
            let mut x = (0.0f64, 0.0f64);
            (1..200)
                .find(|_| {
                    x = (x.0 * x.0 - x.1 * x.1 + c.0, 2.0 * x.0 * x.1 + c.1);
                    x.0 * x.0 + x.1 * x.1 > 4.0
                })
                .unwrap_or(200)
        };
        let first = disc().into_iter().map(escape).min().unwrap();
        assert!(first < 200, "the test needs pixels that escape");
        assert!(
            cs.k <= first,
            "series to {} but a pixel escapes at {first}",
            cs.k
        );
        assert!(
            cs.k + 3 >= first,
            "series to {} only, the first escape is {first}",
            cs.k
        );
        check_agrees::<Picard>(&p, &orbit, &cs, t);
    }

    #[test]
    fn it_stops_where_eight_terms_no_longer_hold_the_delta() {
        // A wide disc (2e-3 about c = 0.26): the deltas become too curved for eight terms
        // long before any pixel escapes; where the series stops they are still exact.
        let p = params(SchemeKind::Picard);
        let t = 2e-3;
        let orbit = reference(&p, (0.26, 0.0), 200);
        let cs = common_start::<Picard>(&p, &orbit, &bounds(t, 200)).expect("a start");
        assert!((2..20).contains(&cs.k), "stopped at {}", cs.k);
        check_agrees::<Picard>(&p, &orbit, &cs, t);
    }

    #[test]
    fn fx_and_f64_coefficients_give_the_same_start() {
        // Deep views (T < 1e-250) run in Fx; the two types must agree where both can.
        let p = params(SchemeKind::Ishikawa);
        let orbit = reference(&p, (-0.2, 0.3), 400);
        let b = bounds(1e-7, 300);
        let (k1, m1, c1) = series_run::<Ishikawa, f64>(&p, &orbit, &b).unwrap();
        let (k2, m2, c2) = series_run::<Ishikawa, Fx>(&p, &orbit, &b).unwrap();
        assert_eq!((k1, m1), (k2, m2));
        for (a, b) in c1.iter().zip(&c2) {
            let (a, b) = (a.to_f64(), b.to_f64());
            let scale = a.0.abs().max(a.1.abs()).max(1e-300);
            assert!(
                (a.0 - b.0).abs() <= 1e-12 * scale && (a.1 - b.1).abs() <= 1e-12 * scale,
                "{a:?} vs {b:?}"
            );
        }
    }

    #[test]
    fn f64_coefficients_evaluate_as_in_fx() {
        // The pixels' starts in f64 must be the bits Horner's rule gives in Fx.
        let p = params(SchemeKind::Ishikawa);
        let t = 1e-7;
        let orbit = reference(&p, (-0.2, 0.3), 400);
        let cs = common_start::<Ishikawa>(&p, &orbit, &bounds(t, 300)).expect("a start");
        let Coefs::F64(c) = &cs.coef else {
            panic!("T = 1e-7 runs in f64")
        };
        let in_fx = CommonStart {
            coef: Coefs::Fx(c.map(|z| Cx::new(Fx::from(z.re), Fx::from(z.im))), None),
            ..cs.clone()
        };
        let mut points = disc();
        points.extend((1..40).map(|i| (1.0 / f64::from(i), -0.37 / f64::from(i * i))));
        for (a, b) in points {
            let off = Cx::new(Fx::from(a * t), Fx::from(b * t));
            let (x, y) = (cs.delta(&off), in_fx.delta(&off));
            assert_eq!(x.re.parts(), y.re.parts(), "s = ({a}, {b})");
            assert_eq!(x.im.parts(), y.im.parts(), "s = ({a}, {b})");
        }
    }

    #[test]
    fn a_reference_value_below_f64s_range_near_the_start_stops_it() {
        // X_1 = 1e-400 is 0 in f64, but a pixel 1e-330 away may be nearer 0 than the
        // reference there, and rebase: the series must stop at index 1.
        let p = params(SchemeKind::Picard);
        let mut tiny = Fx::from(1e-200);
        tiny.mul_assign(&Fx::from(1e-200));
        let z = Cx::new(Fx::ZERO, Fx::ZERO);
        let step = |x: Cx<Fx>| RefStep { x, stages: [z, z] };
        let orbit = [
            step(z),
            step(Cx::new(tiny, Fx::ZERO)),
            step(Cx::new(Fx::from(0.5), Fx::ZERO)),
            step(Cx::new(Fx::from(0.25), Fx::ZERO)),
        ];
        let mut t = Fx::from(1e-200);
        t.mul_assign(&Fx::from(1e-130));
        let b = StartBounds {
            t,
            ..bounds(1.0, 100)
        };
        let cs = common_start::<Picard>(&p, &orbit, &b).expect("a start");
        assert_eq!((cs.k, cs.m), (1, 1));
    }

    /// `m·2^e` with `m` in `±[1, 2)` from a 64-bit state (an xorshift step).
    fn random_fx(state: &mut u64, e_lo: i32, e_hi: i32) -> Fx {
        *state ^= *state << 13;
        *state ^= *state >> 7;
        *state ^= *state << 17;
        let m = 1.0 + (*state >> 12) as f64 / (1u64 << 52) as f64;
        let sign = if *state & 1 == 1 { -1.0 } else { 1.0 };
        let span = (e_hi - e_lo + 1) as u64;
        Fx::new(sign * m, e_lo + ((*state >> 40) % span) as i32)
    }

    #[test]
    fn scaled_coefficients_evaluate_as_in_fx() {
        // Coefficients and points spread over wide binades, some parts zero: wherever the
        // scaled form answers it must give Horner's bits in Fx, and it must answer the
        // common case (parts within 2^±300 of each other, s of modest size).
        let mut state = 0x9e37_79b9_7f4a_7c15u64;
        let (mut answered, mut cases) = (0, 0);
        // Even rounds: parts anywhere in a window of `spread` binades; odd rounds: each term
        // `step` binades below the one before, as in a deep view's series (terms 70 binades
        // down are absorbed; a zero part keeps the next term, which 1500 binades down cannot
        // be scaled with it).
        let mut short = 0;
        for round in 0..800 {
            let spread = [40, 300, 700, 1100][round / 2 % 4];
            let step = [0, 30, 70, 400, 1000, 1500][round / 2 % 6];
            let base = -1800 + (round as i32 % 7) * 10;
            let mut coef = [Cx::new(Fx::ZERO, Fx::ZERO); TERMS];
            for (i, z) in coef.iter_mut().enumerate() {
                let (hi, lo) = if round % 2 == 0 {
                    (base, base - spread)
                } else {
                    let top = base - step * i as i32;
                    (top, top - 3)
                };
                z.re = random_fx(&mut state, lo, hi);
                z.im = if (i + round) % 5 == 0 {
                    Fx::ZERO
                } else {
                    random_fx(&mut state, lo, hi)
                };
            }
            let Some(sc) = Scaled::of(&coef) else {
                assert!(
                    if round % 2 == 0 { spread } else { step } > 1022,
                    "round {round} must scale"
                );
                continue;
            };
            short += usize::from(sc.len < TERMS);
            for i in 0..20 {
                let lo = if i % 4 == 0 { -1040 } else { -30 };
                let mut s = Cx::new(random_fx(&mut state, lo, -1), random_fx(&mut state, lo, -1));
                if i % 7 == 0 {
                    s.im = Fx::ZERO;
                }
                cases += 1;
                let want = horner(&coef, &s);
                if let Some(got) = sc.horner(&s) {
                    answered += 1;
                    assert_eq!(got.re.parts(), want.re.parts(), "round {round}, s {s:?}");
                    assert_eq!(got.im.parts(), want.im.parts(), "round {round}, s {s:?}");
                }
            }
        }
        assert!(answered * 2 > cases, "answered {answered} of {cases}");
        assert!(short > 100, "{short} rounds dropped absorbed terms");
    }

    #[test]
    fn scaled_coefficients_refuse_what_f64_would_round_away() {
        // Products of two non-zero parts below 2^-1022 (2^-600 · 2^-500, and the top term's
        // s^k): Fx keeps their bits, f64 would make them subnormal.
        let z = Cx::new(Fx::ZERO, Fx::ZERO);
        let mut coef = [z; TERMS];
        coef[0] = Cx::new(Fx::new(1.0, -1020), Fx::new(1.0, -1000));
        coef[1] = Cx::new(Fx::new(1.5, -600), Fx::ZERO);
        coef[TERMS - 1] = Cx::new(Fx::new(1.0, 0), Fx::ZERO);
        let sc = Scaled::of(&coef).expect("every part within 2^1022 of the largest");
        let s = Cx::new(Fx::new(1.25, -500), Fx::ZERO);
        assert!(sc.horner(&s).is_none());
        // (A part of `s` below f64's normal range is refused too.)
        assert!(sc.horner(&Cx::new(Fx::new(1.0, -1030), Fx::ZERO)).is_none());
        // A part more than 2^1022 below the largest has no scaled form.
        coef[0] = Cx::new(Fx::new(1.0, -1030), Fx::ZERO);
        assert!(Scaled::of(&coef).is_none());
        // The start still evaluates, in Fx.
        let cs = CommonStart {
            k: 1,
            m: 1,
            coef: Coefs::Fx(coef, Scaled::of(&coef)),
            inv_t: Fx::new(1.0, 0),
        };
        assert_eq!(cs.delta(&s).re.parts(), horner(&coef, &s).re.parts());
    }
}
