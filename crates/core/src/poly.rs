//! The polynomial equations behind fixed points, cycles and nuclei, given by evaluation (value
//! and derivative in any [`Real`]), and the Aberth–Ehrlich method that finds all their roots.
//!
//! Nothing here expands a polynomial into coefficients: `F^q` has degree `(n^(s+1))^q`, and its
//! coefficients would be huge and ill-conditioned, while evaluating it is just `q` scheme steps
//! over [`Dual`] numbers. High-precision refinement and certification live in `jungck-mpfr`.

use crate::complex::{Cx, Scratch};
use crate::decimal::ComplexDecimal;
use crate::dual::{Dual, derivative, seed, value};
use crate::escape::escape_radius;
use crate::params::{SchemeKind, SchemeParams};
use crate::real::Real;
use crate::scheme::{Machine, step_degree};

/// A polynomial known through evaluation.
pub trait PolyFn: Sync {
    /// An upper bound on the degree (what the root-inclusion discs need), as `f64` because
    /// `D^q` overflows integers quickly.
    fn degree(&self) -> f64;
    /// `(P(z), P'(z))` in the type of `z`.
    fn eval<R: Real>(&self, z: &Cx<R>) -> (Cx<R>, Cx<R>);
    /// Real coefficients: the roots are closed under conjugation.
    fn real_coefficients(&self) -> bool;
    /// Roots closed under `z ↦ −conj(z)` (a mirror in the imaginary axis).
    fn mirror_imaginary(&self) -> bool {
        false
    }
    /// Every root lies in `|z| ≤ root_radius()` (where Aberth starts).
    fn root_radius(&self) -> f64;
}

fn cx_dual<R: Real>(z: &ComplexDecimal, ctx: &R::Ctx) -> Cx<Dual<R>> {
    Cx::from_decimal(z, ctx)
}

fn is_real(z: &ComplexDecimal) -> bool {
    z.im.is_zero()
}

/// The affine Jungck map `S z = s z + t` of `p` (identity unless the scheme is Jungck).
fn jungck_s(p: &SchemeParams) -> (ComplexDecimal, ComplexDecimal) {
    if p.kind == SchemeKind::JungckIshikawa {
        (p.s.clone(), p.t.clone())
    } else {
        ("1".parse().expect("literal"), ComplexDecimal::zero())
    }
}

/// The fixed points of `T` — for Jungck schemes the coincidence points `T p = S p` — as the
/// roots of `P(z) = z^n − s z + (c − t)`. They are fixed points of every scheme.
#[derive(Clone, Debug)]
pub struct FixedPointEquation {
    n: u32,
    c: ComplexDecimal,
    s: ComplexDecimal,
    t: ComplexDecimal,
}

impl FixedPointEquation {
    pub fn new(p: &SchemeParams, c: &ComplexDecimal) -> Self {
        let (s, t) = jungck_s(p);
        FixedPointEquation {
            n: p.n,
            c: c.clone(),
            s,
            t,
        }
    }
}

impl PolyFn for FixedPointEquation {
    fn degree(&self) -> f64 {
        f64::from(self.n)
    }
    fn eval<R: Real>(&self, z: &Cx<R>) -> (Cx<R>, Cx<R>) {
        let ctx = z.re.ctx();
        let mut scratch = Scratch::new(&ctx);
        let x = seed(z, true);
        let mut p = Cx::zero(&ctx);
        p.assign_powi(&x, self.n, &mut scratch);
        let mut sx = cx_dual::<R>(&self.s, &ctx);
        sx.mul_assign(&x, &mut scratch);
        p.sub_assign(&sx);
        p.add_assign(&cx_dual::<R>(&self.c, &ctx));
        p.sub_assign(&cx_dual::<R>(&self.t, &ctx));
        (value(&p), derivative(&p))
    }
    fn real_coefficients(&self) -> bool {
        is_real(&self.c) && is_real(&self.s) && is_real(&self.t)
    }
    fn mirror_imaginary(&self) -> bool {
        // P(−z̄) = ±conj(P(z)) when the coefficient of z^k is real for even k and imaginary for
        // odd k, or the other way round for odd n: compare the parity pattern.
        let same = |a: &crate::decimal::Decimal, b: &crate::decimal::Decimal| a.cmp(b).is_eq();
        if self.n % 2 == 1 {
            // z^n (odd, real) — needs s real (odd) and b = c − t imaginary (even).
            self.s.im.is_zero() && same(&self.c.re, &self.t.re)
        } else {
            // z^n (even, real) — needs s imaginary (odd) and b real (even).
            self.s.re.is_zero() && same(&self.c.im, &self.t.im)
        }
    }
    fn root_radius(&self) -> f64 {
        // Cauchy: every root has |z| < 1 + max(|s|, |c − t|) (leading coefficient 1).
        let f = |d| f64::from_decimal(d, &());
        let b = (f(&self.c.re) - f(&self.t.re)).hypot(f(&self.c.im) - f(&self.t.im));
        1.0 + self.s.abs_f64().max(b)
    }
}

/// `F_c^q(x0)` over dual numbers (the derivative along whichever of `c`, `x0` was seeded).
fn iterate<R: Real>(
    params: &SchemeParams,
    c: &Cx<Dual<R>>,
    x0: &Cx<Dual<R>>,
    q: u64,
) -> Cx<Dual<R>> {
    let mut m = Machine::new(params, c, &x0.re.ctx());
    m.set_x(x0);
    m.steps(params.kind, q);
    m.x().clone()
}

/// `F_c^q(x0) − x0` and its derivative along the seeded variable.
fn return_gap<R: Real>(
    params: &SchemeParams,
    c: &Cx<Dual<R>>,
    x0: &Cx<Dual<R>>,
    q: u64,
) -> (Cx<R>, Cx<R>) {
    let mut g = iterate(params, c, x0, q);
    g.sub_assign(x0);
    (value(&g), derivative(&g))
}

/// `G(x) = F^q(x) − x` for the scheme step `F` at a fixed `c`: its roots are the points of
/// period dividing `q`.
#[derive(Clone, Debug)]
pub struct PeriodicPoints {
    params: SchemeParams,
    c: ComplexDecimal,
    q: u64,
}

impl PeriodicPoints {
    pub fn new(params: &SchemeParams, c: &ComplexDecimal, q: u64) -> Self {
        PeriodicPoints {
            params: params.clone(),
            c: c.clone(),
            q,
        }
    }

    /// The number of roots of `G` (with multiplicity): `D^q`.
    pub fn root_count(&self) -> f64 {
        (step_degree(&self.params) as f64).powf(self.q as f64)
    }
}

impl PolyFn for PeriodicPoints {
    fn degree(&self) -> f64 {
        self.root_count()
    }
    fn eval<R: Real>(&self, z: &Cx<R>) -> (Cx<R>, Cx<R>) {
        let c = cx_dual::<R>(&self.c, &z.re.ctx());
        return_gap(&self.params, &c, &seed(z, true), self.q)
    }
    fn real_coefficients(&self) -> bool {
        let (s, t) = jungck_s(&self.params);
        is_real(&self.c) && is_real(&s) && is_real(&t)
    }
    fn root_radius(&self) -> f64 {
        // A point beyond the escape radius escapes, so it is not periodic.
        escape_radius(
            &self.params,
            (
                f64::from_decimal(&self.c.re, &()),
                f64::from_decimal(&self.c.im, &()),
            ),
        )
    }
}

/// `G(c) = F_c^q(z0) − z0`: its roots are the parameters where the orbit of `z0` is periodic
/// with period dividing `q` (for the critical-point-free start `z0` the analogue of the
/// Mandelbrot set's nuclei). `F` has total degree at most `D` in `(x, c)`, so `G` has degree at
/// most `D^q` in `c`.
#[derive(Clone, Debug)]
pub struct PeriodicParameters {
    params: SchemeParams,
    z0: ComplexDecimal,
    q: u64,
}

impl PeriodicParameters {
    pub fn new(params: &SchemeParams, z0: &ComplexDecimal, q: u64) -> Self {
        PeriodicParameters {
            params: params.clone(),
            z0: z0.clone(),
            q,
        }
    }
}

impl PolyFn for PeriodicParameters {
    fn degree(&self) -> f64 {
        (step_degree(&self.params) as f64).powf(self.q as f64)
    }
    fn eval<R: Real>(&self, c: &Cx<R>) -> (Cx<R>, Cx<R>) {
        let x0 = cx_dual::<R>(&self.z0, &c.re.ctx());
        return_gap(&self.params, &seed(c, true), &x0, self.q)
    }
    fn real_coefficients(&self) -> bool {
        let (s, t) = jungck_s(&self.params);
        is_real(&self.z0) && is_real(&s) && is_real(&t)
    }
    fn root_radius(&self) -> f64 {
        f64::INFINITY
    }
}

/// The multiplier `(F^q)'(x)` of the scheme at `x` (for a point of period `q`, the multiplier of
/// its cycle), by carrying the derivative through `q` steps.
pub fn multiplier<R: Real>(params: &SchemeParams, c: &Cx<R>, x: &Cx<R>, q: u64) -> Cx<R> {
    derivative(&iterate(params, &seed(c, false), &seed(x, true), q))
}

/// `F'(x)` for one scheme step at a fixed `c`: its roots are the critical points of `F`, where
/// a pixel's orbit loses the information that tells it from its neighbours (`D − 1` of them;
/// only `0` for Picard). Evaluated with second-order dual numbers.
#[derive(Clone, Debug)]
pub struct CriticalPoints {
    params: SchemeParams,
    c: ComplexDecimal,
}

impl CriticalPoints {
    pub fn new(params: &SchemeParams, c: &ComplexDecimal) -> Self {
        CriticalPoints {
            params: params.clone(),
            c: c.clone(),
        }
    }

    /// How many there are, with multiplicity: `deg F − 1`.
    pub fn count(&self) -> usize {
        step_degree(&self.params) as usize - 1
    }
}

impl PolyFn for CriticalPoints {
    fn degree(&self) -> f64 {
        step_degree(&self.params) as f64 - 1.0
    }
    fn eval<R: Real>(&self, z: &Cx<R>) -> (Cx<R>, Cx<R>) {
        let ctx = z.re.ctx();
        // x + ε₁ + ε₂ along the real axis: the ε₁ part of F is F', the ε₁ε₂ part is F''.
        let inner = seed(z, true);
        let mut one = Cx::<Dual<R>>::zero(&ctx);
        one.re = Dual::new(R::one(&ctx), R::zero(&ctx));
        let x = Cx::new(
            Dual::new(inner.re.clone(), one.re.clone()),
            Dual::new(inner.im.clone(), one.im.clone()),
        );
        let c = Cx::<Dual<Dual<R>>>::from_decimal(&self.c, &ctx);
        let mut m = Machine::new(&self.params, &c, &ctx);
        m.set_x(&x);
        m.steps(self.params.kind, 1);
        let f = m.x();
        let d1 = Cx::new(f.re.v.d.clone(), f.im.v.d.clone());
        let d2 = Cx::new(f.re.d.d.clone(), f.im.d.d.clone());
        (d1, d2)
    }
    fn real_coefficients(&self) -> bool {
        is_real(&self.c)
    }
    fn root_radius(&self) -> f64 {
        let f = |d| f64::from_decimal(d, &());
        escape_radius(&self.params, (f(&self.c.re), f(&self.c.im)))
    }
}

/// Why Aberth's method stopped without an answer.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AberthError {
    #[error("the evaluation overflowed the number type")]
    NonFinite,
    #[error("no convergence in {0} sweeps")]
    NoConvergence(usize),
}

/// All `count` roots of `p` by the Aberth–Ehrlich method (cubic convergence for simple roots,
/// Gauss–Seidel updates), from starts spread on a circle, until every correction is below
/// `tol` relative to its root. Multiple roots converge linearly and hit the sweep limit.
pub fn aberth<R: Real, P: PolyFn>(
    p: &P,
    count: usize,
    ctx: &R::Ctx,
    tol: f64,
    max_sweeps: usize,
) -> Result<Vec<Cx<R>>, AberthError> {
    let radius = p.root_radius().clamp(1e-3, 1e6);
    // Starts on a circle slightly inside the root bound, rotated off the real axis so that
    // conjugate-symmetric problems do not start symmetric (which Aberth cannot break).
    let mut z: Vec<Cx<R>> = (0..count)
        .map(|k| {
            let th = std::f64::consts::TAU * (k as f64 + 0.37) / count as f64 + 0.41;
            let r = 0.8 * radius * (1.0 + 0.05 * ((k % 3) as f64));
            Cx::from_f64(r * th.cos(), r * th.sin(), ctx)
        })
        .collect();
    let mut s = Scratch::new(ctx);
    let (mut sum, mut diff, mut w) = (Cx::zero(ctx), Cx::zero(ctx), Cx::zero(ctx));
    let (mut t, mut u) = (R::zero(ctx), R::zero(ctx));
    let one = Cx::from_f64(1.0, 0.0, ctx);
    for _ in 0..max_sweeps {
        let mut worst = 0.0f64;
        for i in 0..count {
            let (v, d) = p.eval(&z[i]);
            if v.re.is_zero() && v.im.is_zero() {
                continue;
            }
            // N = P/P'
            let mut newton = d.clone();
            newton.recip_assign(&mut s);
            newton.mul_assign(&v, &mut s);
            // Σ 1/(z_i − z_j)
            sum.set(&Cx::zero(ctx));
            for (j, zj) in z.iter().enumerate() {
                if j != i {
                    diff.assign_sub(&z[i], zj);
                    diff.recip_assign(&mut s);
                    sum.add_assign(&diff);
                }
            }
            // w = N / (1 − N·Σ)
            w.assign_mul(&newton, &sum);
            let mut den = one.clone();
            den.sub_assign(&w);
            den.recip_assign(&mut s);
            w.assign_mul(&newton, &den);
            if !w.is_finite() {
                return Err(AberthError::NonFinite);
            }
            z[i].sub_assign(&w);
            w.norm_sqr_into(&mut t);
            z[i].norm_sqr_into(&mut u);
            let rel = (t.to_f64() / u.to_f64().max(1e-300)).sqrt();
            worst = worst.max(rel);
        }
        if worst <= tol {
            return Ok(z);
        }
    }
    Err(AberthError::NoConvergence(max_sweeps))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decimal::Decimal;

    fn ishikawa(n: u32, a: &str, b: &str) -> SchemeParams {
        SchemeParams::jungck_ishikawa(n, a, b).unwrap()
    }

    #[test]
    fn critical_points_of_mann_and_ishikawa() {
        // Mann: F' = 1 − α + α n x^{n−1} vanishes at x^{n−1} = −(1−α)/(αn).
        let d = |s: &str| s.parse::<Decimal>().unwrap();
        let mann = SchemeParams::new(SchemeKind::Mann, 3, d("0.5"), d("1"), d("1")).unwrap();
        let c: ComplexDecimal = "0.1+0.2i".parse().unwrap();
        let cp = CriticalPoints::new(&mann, &c);
        assert_eq!(cp.count(), 2);
        let roots = aberth::<f64, _>(&cp, cp.count(), &(), 1e-14, 500).unwrap();
        for z in &roots {
            let mut p = Cx::zero(&());
            p.assign_powi(z, 2, &mut Scratch::new(&()));
            assert!(
                (p.re + 1.0 / 3.0).abs() < 1e-12 && p.im.abs() < 1e-12,
                "{z:?}"
            );
        }
        // Ishikawa n=2: three critical points, each a zero of the dual-number derivative.
        let p = ishikawa(2, "0.6", "0.3");
        let cp = CriticalPoints::new(&p, &c);
        let roots = aberth::<f64, _>(&cp, cp.count(), &(), 1e-14, 500).unwrap();
        assert_eq!(roots.len(), 3);
        for z in &roots {
            let m = multiplier(&p, &Cx::new(0.1, 0.2), z, 1);
            assert!(m.re.hypot(m.im) < 1e-12, "{z:?}: {m:?}");
        }
    }

    #[test]
    fn fixed_point_equation_roots_satisfy_it() {
        let p = ishikawa(5, "0.3", "0.6");
        let c: ComplexDecimal = "0.2-0.4i".parse().unwrap();
        let eq = FixedPointEquation::new(&p, &c);
        let roots = aberth::<f64, _>(&eq, 5, &(), 1e-14, 500).unwrap();
        for z in &roots {
            let (v, _) = eq.eval(z);
            let (re, im) = v.to_f64();
            assert!(re.hypot(im) < 1e-13, "{z:?}");
        }
    }

    #[test]
    fn multiplier_matches_the_ishikawa_formula_and_a_difference_quotient() {
        // μ = 1 − α + αλ(1 − β + βλ), λ = T'(p), for the paper's quadratic fixed point.
        let p = ishikawa(2, "0.3", "0.6");
        let c = Cx::<f64>::from_f64(0.1, 0.0, &());
        let eq = FixedPointEquation::new(&p, &"0.1".parse().unwrap());
        let roots = aberth::<f64, _>(&eq, 2, &(), 1e-14, 500).unwrap();
        for x in roots {
            let mu = multiplier(&p, &c, &x, 1);
            let (a, b) = (0.3, 0.6);
            let lam = (2.0 * x.re, 2.0 * x.im);
            let inner = (1.0 - b + b * lam.0, b * lam.1);
            let prod = (
                lam.0 * inner.0 - lam.1 * inner.1,
                lam.0 * inner.1 + lam.1 * inner.0,
            );
            let want = (1.0 - a + a * prod.0, a * prod.1);
            assert!((mu.re - want.0).abs() < 1e-14 && (mu.im - want.1).abs() < 1e-14);
            // Central difference of F along the real axis.
            let h = 1e-6;
            let step = |dx: f64| {
                let mut m = Machine::new(&p, &c, &());
                m.set_x(&Cx::from_f64(x.re + dx, x.im, &()));
                m.steps(p.kind, 1);
                m.x().to_f64()
            };
            let (fp, fm) = (step(h), step(-h));
            let fd = ((fp.0 - fm.0) / (2.0 * h), (fp.1 - fm.1) / (2.0 * h));
            assert!((mu.re - fd.0).abs() < 1e-8 && (mu.im - fd.1).abs() < 1e-8);
        }
    }

    #[test]
    fn periodic_points_include_the_fixed_points() {
        let p = ishikawa(2, "0.5", "0.5");
        let c: ComplexDecimal = "-0.3+0.2i".parse().unwrap();
        let g = PeriodicPoints::new(&p, &c, 2);
        assert_eq!(g.root_count(), 16.0);
        let roots = aberth::<f64, _>(&g, 16, &(), 1e-13, 1000).unwrap();
        let eq = FixedPointEquation::new(&p, &c);
        for f in aberth::<f64, _>(&eq, 2, &(), 1e-14, 500).unwrap() {
            assert!(roots.iter().any(|r| {
                let d = (r.re - f.re).hypot(r.im - f.im);
                d < 1e-10
            }));
        }
        for r in &roots {
            let (v, _) = g.eval(r);
            assert!(v.re.hypot(v.im) < 1e-9);
        }
    }

    #[test]
    fn symmetry_flags() {
        let p = ishikawa(3, "0.5", "0.5");
        let d = |s: &str| s.parse::<ComplexDecimal>().unwrap();
        assert!(FixedPointEquation::new(&p, &d("0.1")).real_coefficients());
        assert!(!FixedPointEquation::new(&p, &d("0.1i")).real_coefficients());
        // n odd, c imaginary: z ↦ −z̄ maps roots of z³ − z + c to roots.
        assert!(FixedPointEquation::new(&p, &d("0.1i")).mirror_imaginary());
        assert!(!FixedPointEquation::new(&p, &d("0.1")).mirror_imaginary());
        let _ = Decimal::one();
    }
}
