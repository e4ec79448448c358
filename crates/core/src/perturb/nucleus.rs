//! Nuclei near a view's centre: the ball-method [`PeriodDetector`] run beside the centre's
//! reference orbit, and Newton's method by perturbation ([`nucleus_offset`]), `docs/math.md`
//! §8.5.

use super::*;

/// Watches a Mandelbrot-plane reference orbit as it is computed for the period of the nucleus
/// nearest to it: the first `k` at which the disc of parameters of radius `rho` around the
/// reference's `c` maps over `z0` — to first order `|X_k − z0| < |dX_k/dc|·rho` (the ball
/// method), with `dX/dc` carried along in `Fx` by the step's linear coefficients.
pub struct PeriodDetector {
    pub(super) params: SchemeParams,
    pub(super) weights: Weights<Fx>,
    pub(super) rho: Fx,
    pub(super) d: Cx<Fx>,
    pub(super) z0: Option<Cx<Fx>>,
    pub(super) k: u32,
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
