//! Orbits `x_0 = z0, x_{k+1} = F(x_k)` with the intermediate stages of every step, stopped at
//! a proven escape or at convergence.

use crate::complex::Cx;
use crate::decimal::Decimal;
use crate::params::SchemeParams;
use crate::real::Real;
use crate::scheme::{Machine, Scheme, WithScheme, dispatch};

/// How an orbit computation ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// `|x_k| > R` (or the user's larger bailout): the orbit provably tends to ∞.
    Escaped { k: usize },
    /// `|x_k − x_{k−1}| < tol`.
    Converged { k: usize },
    /// All requested iterations done without either.
    Completed,
}

/// What to compute.
#[derive(Clone, Debug)]
pub struct OrbitOptions {
    /// Number of scheme steps: the orbit has `iterations + 1` points unless it stops early.
    pub iterations: usize,
    /// Stop when `|x_k − x_{k−1}| < tol`.
    pub tol: Option<Decimal>,
    /// Escape radius override; only a larger value than the proven radius takes effect.
    pub bailout: Option<Decimal>,
}

/// An orbit in number type `R`.
#[derive(Clone, Debug)]
pub struct Orbit<R> {
    /// `x_0 ..= x_last`.
    pub points: Vec<Cx<R>>,
    /// `stages[k]` are the intermediate stages (`y_k`, then `z_k`) of the step from `x_k`;
    /// one entry fewer than `points`.
    pub stages: Vec<Vec<Cx<R>>>,
    pub outcome: Outcome,
    /// The escape radius that was applied, squared (depends on `c`).
    pub bailout_sq: R,
}

/// The orbit of `z0` under the scheme with parameter `c`, every constant rounded into `R`.
pub fn orbit<R: Real>(
    params: &SchemeParams,
    c: &Cx<R>,
    z0: &Cx<R>,
    opts: &OrbitOptions,
    ctx: &R::Ctx,
) -> Orbit<R> {
    struct Run<'a, R: Real> {
        params: &'a SchemeParams,
        c: &'a Cx<R>,
        z0: &'a Cx<R>,
        opts: &'a OrbitOptions,
        ctx: &'a R::Ctx,
    }
    impl<R: Real> WithScheme for Run<'_, R> {
        type Output = Orbit<R>;
        fn run<S: Scheme>(self) -> Orbit<R> {
            orbit_with::<S, R>(self.params, self.c, self.z0, self.opts, self.ctx)
        }
    }
    dispatch(
        params.kind,
        Run {
            params,
            c,
            z0,
            opts,
            ctx,
        },
    )
}

fn orbit_with<S: Scheme, R: Real>(
    params: &SchemeParams,
    c: &Cx<R>,
    z0: &Cx<R>,
    opts: &OrbitOptions,
    ctx: &R::Ctx,
) -> Orbit<R> {
    let mut m = Machine::<R>::new(params, c, ctx);
    let bailout = opts.bailout.as_ref().map(|b| R::from_decimal(b, ctx));
    m.set_user_bailout(bailout.as_ref());
    let tol_sq = opts.tol.as_ref().map(|t| {
        let mut t = R::from_decimal(t, ctx);
        t.mul_assign(&t.clone());
        t
    });
    m.set_x(z0);
    let mut points = Vec::with_capacity(opts.iterations.min(1 << 20) + 1);
    let mut stages = Vec::with_capacity(points.capacity());
    points.push(z0.clone());
    let mut step_sq = R::zero(ctx);
    let mut outcome = Outcome::Completed;
    if m.escaped() {
        outcome = Outcome::Escaped { k: 0 };
    } else {
        for k in 1..=opts.iterations {
            m.step::<S>();
            stages.push((0..S::STAGES).map(|i| m.stage(i).clone()).collect());
            let prev = points.last().expect("x_0 is always there");
            m.step_size_sqr(prev, &mut step_sq);
            points.push(m.x().clone());
            if m.escaped() {
                outcome = Outcome::Escaped { k };
                break;
            }
            if let Some(t) = &tol_sq
                && step_sq < *t
            {
                outcome = Outcome::Converged { k };
                break;
            }
        }
    }
    Orbit {
        points,
        stages,
        outcome,
        bailout_sq: m.bailout_sq().clone(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SchemeParams;

    fn opts(iterations: usize) -> OrbitOptions {
        OrbitOptions {
            iterations,
            tol: None,
            bailout: None,
        }
    }

    #[test]
    fn the_false_corollary_is_not_relied_on() {
        // n = 2, α = β = ½: R₀ = 4, yet c = −5 keeps the orbit of 0 bounded (a 2-cycle).
        let p = SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap();
        let c = Cx::<f64>::from_f64(-5.0, 0.0, &());
        let o = orbit(&p, &c, &Cx::zero(&()), &opts(10_000), &());
        assert_eq!(o.outcome, Outcome::Completed);
        let last = o.points.last().unwrap().to_f64();
        let before = o.points[o.points.len() - 3].to_f64();
        assert!((last.0 - before.0).abs() < 1e-9 && last.1.abs() < 1e-12);
        assert!(last.0.hypot(last.1) < 5.0);
    }

    #[test]
    fn escape_and_convergence_are_detected() {
        let p = SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap();
        let c = Cx::<f64>::from_f64(0.1, 0.0, &());
        let far = Cx::<f64>::from_f64(3.0, 3.0, &());
        let o = orbit(&p, &c, &far, &opts(100), &());
        assert!(matches!(o.outcome, Outcome::Escaped { k } if k <= 3));
        let o = orbit(&p, &c, &Cx::from_f64(3.0, 3.0, &()), &opts(0), &());
        assert_eq!(
            o.outcome,
            Outcome::Escaped { k: 0 },
            "|3+3i| > 4 escapes at k = 0"
        );
        let mut conv = opts(1000);
        conv.tol = Some("1e-12".parse().unwrap());
        let o = orbit(&p, &c, &Cx::zero(&()), &conv, &());
        let Outcome::Converged { k } = o.outcome else {
            panic!("{:?}", o.outcome)
        };
        assert_eq!(o.points.len(), k + 1);
        assert_eq!(o.stages.len(), k);
        assert!((o.points[k].re - 0.112_701_665_379_258_3).abs() < 1e-11);
    }

    #[test]
    fn repelling_for_t_attracting_for_ishikawa() {
        // n = 2, c = −1.3125: p = −0.75 has λ = T'(p) = −1.5 (repelling for T = Picard) but
        // μ = 0.6875 for Ishikawa with α = β = ½ (docs/math.md §4).
        let c = Cx::<f64>::from_f64(-1.3125, 0.0, &());
        let near = Cx::<f64>::from_f64(-0.75 + 1e-6, 1e-6, &());
        let ish = SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap();
        let o = orbit(&ish, &c, &near, &opts(200), &());
        let last = o.points.last().unwrap().to_f64();
        assert!(
            (last.0 + 0.75).abs() < 1e-14 && last.1.abs() < 1e-14,
            "{last:?}"
        );
        // The observed contraction ratio is μ.
        let e = |k: usize| {
            let (a, b) = o.points[k].to_f64();
            (a + 0.75).hypot(b)
        };
        assert!((e(21) / e(20) - 0.6875).abs() < 1e-3);
        let one = crate::decimal::Decimal::one();
        let picard = SchemeParams::new(
            crate::params::SchemeKind::Picard,
            2,
            one.clone(),
            one.clone(),
            one,
        )
        .unwrap();
        let o = orbit(&picard, &c, &near, &opts(40), &());
        let (a, b) = o.points[20].to_f64();
        assert!((a + 0.75).hypot(b) > 1e-3, "Picard is repelled from p");
    }
}
