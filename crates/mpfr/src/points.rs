//! Fixed points, cycles, periodic parameters and convergence studies, at any precision.
//!
//! Everything is a root of an equation from [`jungck_core::poly`], found and certified by
//! [`crate::roots`]; multipliers come from the scheme step itself carried over dual numbers, so
//! they hold for every scheme (the Ishikawa closed form `1 − α + αλ(1 − β + βλ)` is a test).

use crate::Mpfr;
use crate::roots::{Certified, RootError, all_roots, root_near, working_bits};
use jungck_core::SchemeParams;
use jungck_core::complex::Cx;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::poly::{
    FixedPointEquation, PeriodicParameters, PeriodicPoints, PolyFn, multiplier,
};
use jungck_core::real::{Real, bits_for_digits};
use jungck_core::scheme::{Machine, step_degree};
use rug::Float;

/// Attracting `|μ| < 1`, repelling `|μ| > 1`, indifferent `|μ| = 1` (to the precision used).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Class {
    Attracting,
    Repelling,
    Indifferent,
}

impl Class {
    pub fn name(self) -> &'static str {
        match self {
            Class::Attracting => "attracting",
            Class::Repelling => "repelling",
            Class::Indifferent => "indifferent",
        }
    }
}

/// A multiplier with its class.
#[derive(Clone, Debug)]
pub struct Multiplier {
    pub mu: Cx<Mpfr>,
    pub abs: f64,
    pub class: Class,
}

/// Classifies `|μ|` against 1 with a margin `2^-(bits/2)`: the root is accurate to about `bits`
/// bits and `μ` to about as many, so a closer `|μ|` is indistinguishable from 1 here.
fn classify(mu: Cx<Mpfr>, bits: u32) -> Multiplier {
    let a = Float::with_val(mu.re.0.prec(), mu.re.0.hypot_ref(&mu.im.0));
    let margin = Float::with_val(64, -(f64::from(bits) / 2.0).floor()).exp2();
    let dev = Float::with_val(64, &a - 1u32);
    let class = if dev.clone().abs() <= margin {
        Class::Indifferent
    } else if dev.is_sign_negative() {
        Class::Attracting
    } else {
        Class::Repelling
    };
    Multiplier {
        abs: a.to_f64(),
        mu,
        class,
    }
}

/// A fixed point `p` of `T` (coincidence point of `T` and `S` for Jungck), with `λ = T'(p)`
/// and the multiplier of the scheme at `p`.
#[derive(Clone, Debug)]
pub struct FixedPoint {
    pub point: Certified,
    pub lambda: Cx<Mpfr>,
    pub multiplier: Multiplier,
}

fn c_at(c: &ComplexDecimal, bits: u32) -> Cx<Mpfr> {
    Cx::from_decimal(c, &bits)
}

/// All `n` fixed points of `T` for the scheme `params` at `c`, certified to `digits` digits.
pub fn fixed_points(
    params: &SchemeParams,
    c: &ComplexDecimal,
    digits: usize,
) -> Result<Vec<FixedPoint>, RootError> {
    let eq = FixedPointEquation::new(params, c);
    let roots = all_roots(&eq, digits)?;
    Ok(roots
        .into_iter()
        .map(|point| {
            let bits = point.z.re.0.prec();
            let cm = c_at(c, bits);
            let mu = multiplier(params, &cm, &point.z, 1);
            // λ = T'(p) = n p^(n−1)
            let mut lambda = Cx::from_f64(1.0, 0.0, &bits);
            if params.n > 1 {
                lambda.assign_powi(
                    &point.z,
                    params.n - 1,
                    &mut jungck_core::complex::Scratch::new(&bits),
                );
            }
            let nn = Mpfr::from_f64(f64::from(params.n), &bits);
            lambda.scale_assign(&nn);
            FixedPoint {
                lambda,
                multiplier: classify(mu, bits),
                point,
            }
        })
        .collect())
}

/// A cycle of exact period `q` of the scheme step: its points in orbit order and multiplier.
#[derive(Clone, Debug)]
pub struct Cycle {
    pub points: Vec<Certified>,
    pub multiplier: Multiplier,
}

/// Smallest `j` dividing `q` with `F^j(z) = z` to within `2^-(bits/2)` (relative): the exact
/// period of a root of `F^q(x) − x` computed to `bits` bits.
fn exact_period(params: &SchemeParams, c: &Cx<Mpfr>, z: &Cx<Mpfr>, q: u64) -> u64 {
    let bits = z.re.0.prec();
    let mut m = Machine::new(params, c, &bits);
    m.set_x(z);
    let tol = Float::with_val(64, -(f64::from(bits) / 2.0).floor()).exp2()
        * (1.0 + z.re.to_f64().hypot(z.im.to_f64()));
    let mut steps = 0;
    for j in (1..q).filter(|j| q.is_multiple_of(*j)) {
        m.steps(params.kind, j - steps);
        steps = j;
        let mut d = m.x().clone();
        d.sub_assign(z);
        if Float::with_val(64, d.re.0.hypot_ref(&d.im.0)) <= tol {
            return j;
        }
    }
    q
}

/// All cycles of exact period `q` at `c` (needs `D^q ≤` [`crate::roots::MAX_ALL_ROOTS`]).
pub fn cycles(
    params: &SchemeParams,
    c: &ComplexDecimal,
    q: u64,
    digits: usize,
) -> Result<Vec<Cycle>, RootError> {
    let g = PeriodicPoints::new(params, c, q);
    let roots = all_roots(&g, digits)?;
    let bits = roots[0].z.re.0.prec();
    let cm = c_at(c, bits);
    let mut used = vec![false; roots.len()];
    let mut out = Vec::new();
    for i in 0..roots.len() {
        if used[i] || exact_period(params, &cm, &roots[i].z, q) != q {
            continue;
        }
        // Walk the orbit and match each point to the certified root it lands in.
        let mut m = Machine::new(params, &cm, &bits);
        m.set_x(&roots[i].z);
        let mut points = Vec::with_capacity(q as usize);
        for k in 0..q {
            if k > 0 {
                m.steps(params.kind, 1);
            }
            let j = nearest(&roots, m.x());
            used[j] = true;
            points.push(roots[j].clone());
        }
        let mu = multiplier(params, &cm, &roots[i].z, q);
        out.push(Cycle {
            points,
            multiplier: classify(mu, bits),
        });
    }
    Ok(out)
}

fn nearest(roots: &[Certified], x: &Cx<Mpfr>) -> usize {
    let dist = |r: &Certified| {
        let (a, b) = (
            r.z.re.to_f64() - x.re.to_f64(),
            r.z.im.to_f64() - x.im.to_f64(),
        );
        a.hypot(b)
    };
    (0..roots.len())
        .min_by(|&a, &b| dist(&roots[a]).total_cmp(&dist(&roots[b])))
        .expect("at least one root")
}

/// Why a cycle or nucleus search found nothing to report.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SearchError {
    #[error(transparent)]
    Root(#[from] RootError),
    #[error("Newton converged to a point of period {found}, not {wanted}: try another guess")]
    LowerPeriod { found: u64, wanted: u64 },
}

/// `Ok` if `z` has exact period `q` at `c`, else the period Newton landed on.
fn require_period(
    params: &SchemeParams,
    c: &Cx<Mpfr>,
    z: &Cx<Mpfr>,
    q: u64,
) -> Result<(), SearchError> {
    match exact_period(params, c, z, q) {
        found if found == q => Ok(()),
        found => Err(SearchError::LowerPeriod { found, wanted: q }),
    }
}

/// The cycle of exact period `q` through the periodic point Newton reaches from `guess`.
pub fn cycle_near(
    params: &SchemeParams,
    c: &ComplexDecimal,
    q: u64,
    guess: &ComplexDecimal,
    digits: usize,
) -> Result<Cycle, SearchError> {
    let g = PeriodicPoints::new(params, c, q);
    let bits = working_bits(digits, g.degree());
    let first = root_near(&g, &Cx::from_decimal(guess, &64), digits)?;
    let bits = bits.max(first.z.re.0.prec());
    let cm = c_at(c, bits);
    require_period(params, &cm, &first.z, q)?;
    let mut m = Machine::new(params, &cm, &bits);
    m.set_x(&first.z);
    let mut points = vec![first.clone()];
    for _ in 1..q {
        m.steps(params.kind, 1);
        points.push(root_near(&g, m.x(), digits)?);
    }
    let mu = multiplier(params, &cm, &first.z, q);
    Ok(Cycle {
        points,
        multiplier: classify(mu, bits),
    })
}

/// A parameter `c` where the orbit of `z0` has exact period `q`, with the multiplier of that
/// cycle.
#[derive(Clone, Debug)]
pub struct Nucleus {
    pub c: Certified,
    pub multiplier: Multiplier,
}

/// The periodic parameter Newton reaches from `guess`.
pub fn nucleus(
    params: &SchemeParams,
    z0: &ComplexDecimal,
    q: u64,
    guess: &ComplexDecimal,
    digits: usize,
) -> Result<Nucleus, SearchError> {
    let g = PeriodicParameters::new(params, z0, q);
    let c = root_near(&g, &Cx::from_decimal(guess, &64), digits)?;
    let bits = c.z.re.0.prec();
    let z = Cx::from_decimal(z0, &bits);
    require_period(params, &c.z, &z, q)?;
    let mu = multiplier(params, &c.z, &z, q);
    Ok(Nucleus {
        multiplier: classify(mu, bits),
        c,
    })
}

/// How an orbit ended in a convergence study.
#[derive(Clone, Debug)]
pub enum ConvergenceOutcome {
    /// `|x_k − p| < tol` first at `k = iterations`; `ratio` is `(x_k − p)/(x_{k−1} − p)`.
    Converged {
        iterations: u64,
        index: usize,
        ratio: Option<Cx<Mpfr>>,
    },
    /// `|x_k|` exceeded the escape radius: the orbit tends to infinity.
    Escaped { k: u64 },
    /// Neither within `max_iter` steps; `nearest` is the fixed point closest to the last iterate.
    NotConverged {
        max_iter: u64,
        nearest: usize,
        distance: f64,
    },
}

/// A convergence study: the fixed points and what the orbit of `z0` did.
#[derive(Clone, Debug)]
pub struct Convergence {
    pub fixed_points: Vec<FixedPoint>,
    pub outcome: ConvergenceOutcome,
    pub bits: u32,
}

/// Runs the scheme from `z0` in MPFR at a precision that resolves `tol` until the orbit is
/// within `tol` of a fixed point of `T`, escapes, or `max_iter` steps pass. The fixed points
/// are certified to at least `digits` significant digits (more where `tol` needs them).
pub fn converge(
    params: &SchemeParams,
    c: &ComplexDecimal,
    z0: &ComplexDecimal,
    tol: &Decimal,
    max_iter: u64,
    digits: usize,
) -> Result<Convergence, RootError> {
    // Digits below tol's order, plus margin, and at least 20.
    let tol_digits = (-tol.order().unwrap_or(0)).max(0) as usize;
    let digits = (tol_digits + 20).max(digits);
    let fixed = fixed_points(params, c, digits)?;
    let bits = bits_for_digits(digits as u32) + 32;
    let cm = c_at(c, bits);
    let mut m = Machine::new(params, &cm, &bits);
    m.set_x(&Cx::from_decimal(z0, &bits));
    let ps: Vec<Cx<Mpfr>> = fixed.iter().map(|f| f.point.z.clone()).collect();
    let tol = Mpfr::from_decimal(tol, &bits);
    let mut tol_sq = tol.clone();
    tol_sq.mul_assign(&tol);
    let mut diff = Cx::zero(&bits);
    let mut prev_diff: Vec<Cx<Mpfr>> = vec![Cx::zero(&bits); ps.len()];
    let mut d2 = Mpfr::zero(&bits);
    let mut best = (0usize, f64::INFINITY);
    for k in 0..=max_iter {
        if k > 0 {
            m.steps(params.kind, 1);
            if m.escaped() {
                return Ok(Convergence {
                    fixed_points: fixed,
                    outcome: ConvergenceOutcome::Escaped { k },
                    bits,
                });
            }
        }
        best = (0, f64::INFINITY);
        for (j, p) in ps.iter().enumerate() {
            diff.assign_sub(m.x(), p);
            diff.norm_sqr_into(&mut d2);
            if d2 < tol_sq {
                let ratio = (k > 0).then(|| {
                    let mut r = prev_diff[j].clone();
                    r.recip_assign(&mut jungck_core::complex::Scratch::new(&bits));
                    r.mul_assign(&diff, &mut jungck_core::complex::Scratch::new(&bits));
                    r
                });
                return Ok(Convergence {
                    fixed_points: fixed,
                    outcome: ConvergenceOutcome::Converged {
                        iterations: k,
                        index: j,
                        ratio,
                    },
                    bits,
                });
            }
            let dist = d2.to_f64().sqrt();
            if dist < best.1 {
                best = (j, dist);
            }
            prev_diff[j].set(&diff);
        }
    }
    Ok(Convergence {
        fixed_points: fixed,
        outcome: ConvergenceOutcome::NotConverged {
            max_iter,
            nearest: best.0,
            distance: best.1,
        },
        bits,
    })
}

/// Number of roots of `F^q(x) − x`: `D^q` with `D` the degree of one step.
pub fn periodic_point_count(params: &SchemeParams, q: u64) -> f64 {
    (step_degree(params) as f64).powf(q as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ishikawa(n: u32, a: &str, b: &str) -> SchemeParams {
        SchemeParams::jungck_ishikawa(n, a, b).unwrap()
    }
    fn cd(s: &str) -> ComplexDecimal {
        s.parse().unwrap()
    }
    fn picard() -> SchemeParams {
        let one = Decimal::one();
        SchemeParams::new(
            jungck_core::SchemeKind::Picard,
            2,
            one.clone(),
            one.clone(),
            one,
        )
        .unwrap()
    }

    #[test]
    fn repelling_for_t_attracting_for_ishikawa() {
        // n = 2, c = −1.3125: p = −0.75, λ = −1.5, Ishikawa α = β = 1/2 gives μ = 0.6875.
        let p = ishikawa(2, "0.5", "0.5");
        let fp = fixed_points(&p, &cd("-1.3125"), 30).unwrap();
        let q = fp.iter().find(|f| f.point.z.re.to_f64() < 0.0).unwrap();
        assert_eq!(
            q.point.strings(30).unwrap().0,
            Mpfr::from_f64(-0.75, &200).to_sci(30)
        );
        let lam = q.lambda.re.to_f64();
        assert!(lam < -1.0);
        assert_eq!(q.multiplier.class, Class::Attracting);
        assert!((q.multiplier.abs - 0.6875).abs() < 1e-20);
        let picard = picard();
        let fp = fixed_points(&picard, &cd("-1.3125"), 30).unwrap();
        assert!(fp.iter().all(|f| f.multiplier.class == Class::Repelling));
    }

    #[test]
    fn indifferent_fixed_point_is_recognised() {
        // Picard, c = −3/4: p = −1/2, λ = −1.
        let picard = picard();
        let fp = fixed_points(&picard, &cd("-0.75"), 50).unwrap();
        assert!(fp.iter().any(|f| f.multiplier.class == Class::Indifferent));
    }

    #[test]
    fn convergence_count_and_ratio() {
        let p = ishikawa(2, "0.5", "0.5");
        let r = converge(
            &p,
            &cd("-0.5"),
            &cd("0"),
            &"1e-12".parse().unwrap(),
            10_000,
            20,
        )
        .unwrap();
        let ConvergenceOutcome::Converged {
            iterations,
            index,
            ratio,
        } = r.outcome
        else {
            panic!("{:?}", r.outcome)
        };
        assert!(iterations > 3);
        let mu = &r.fixed_points[index].multiplier;
        let ratio = ratio.unwrap();
        let (dr, di) = (
            ratio.re.to_f64() - mu.mu.re.to_f64(),
            ratio.im.to_f64() - mu.mu.im.to_f64(),
        );
        assert!(dr.hypot(di) < 1e-6, "ratio vs μ: {dr} {di}");
        let esc = converge(
            &p,
            &cd("1"),
            &cd("0"),
            &"1e-12".parse().unwrap(),
            10_000,
            20,
        )
        .unwrap();
        assert!(matches!(esc.outcome, ConvergenceOutcome::Escaped { .. }));
    }

    #[test]
    fn two_cycles_of_picard_quadratic() {
        // z² − 1: the 2-cycle {0, −1}, superattracting (μ = 0).
        let picard = picard();
        let cs = cycles(&picard, &cd("-1"), 2, 40).unwrap();
        assert_eq!(cs.len(), 1);
        assert!(cs[0].multiplier.abs < 1e-30);
        assert_eq!(cs[0].multiplier.class, Class::Attracting);
        // Period 3 of z² + c: (4 − 2)/... 6 points, 2 cycles.
        assert_eq!(cycles(&picard, &cd("0.1+0.2i"), 3, 30).unwrap().len(), 2);
    }

    #[test]
    fn nucleus_of_the_period_two_bulb() {
        // Picard z² + c, z0 = 0, period 2: c = −1 exactly.
        let picard = picard();
        let nu = nucleus(&picard, &cd("0"), 2, &cd("-0.9+0.1i"), 50).unwrap();
        assert_eq!(
            nu.c.strings(50).unwrap().0,
            Mpfr::from_f64(-1.0, &64).to_sci(50)
        );
        assert!(nu.c.zero_im);
        assert!(matches!(
            nucleus(&picard, &cd("0"), 2, &cd("0.01"), 30),
            Err(SearchError::LowerPeriod { found: 1, .. })
        ));
    }
}
