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

mod coefs;
mod delta;
mod deriv;
mod nucleus;
mod table;
#[cfg(test)]
mod tests;

pub use coefs::*;
pub use delta::*;
pub use deriv::*;
pub use nucleus::*;
pub use table::*;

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
