//! Proven escape radii for every scheme (derivations in `docs/math.md`).
//!
//! For each scheme there is `R₀`, depending only on `n` and the weights, such that with
//! `R = max(|c − t|, R₀)` every orbit that reaches `|x_k| > R` tends to ∞. (`t` is the shift of
//! the Jungck map, 0 elsewhere.) The converse is false: orbits may stay bounded with `|c| > R₀`
//! (n = 2, α = β = ½, c = −5), so nothing in jungck clips the parameter plane by `R₀`.

use crate::params::{SchemeKind, SchemeParams};
use crate::real::Real;

/// Relative safety margin added to the `f64` evaluation of `R₀`, far above its rounding error
/// (a few ulps), so that the radius used is never below the proven one.
const SAFETY: f64 = 1e-12;

/// Smallest `K ≥ 2/w2` with `K·(w1·(w2·K − 1)^n − 1 + w1) ≥ 2`, rounded up: the bound for
/// schemes whose last combination mixes two values of `T` (S-iteration, CR). The left side is
/// increasing in `K` wherever it is positive, so bisection finds the threshold.
fn two_t_threshold(n: u32, w1: f64, w2: f64) -> f64 {
    let f = |k: f64| k * (w1 * (w2 * k - 1.0).powi(n as i32) - 1.0 + w1);
    let mut lo = 2.0 / w2;
    if f(lo) >= 2.0 {
        return lo;
    }
    let mut hi = lo * 2.0;
    while f(hi) < 2.0 {
        lo = hi;
        hi *= 2.0;
    }
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if f(mid) >= 2.0 {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    hi
}

/// `R₀`: the escape radius of the scheme with `|c − t|` left out (take the max with it).
pub fn escape_radius_without_c(p: &SchemeParams) -> f64 {
    let to_f = |d| f64::from_decimal(d, &());
    let (a, b, g) = (to_f(&p.alpha), to_f(&p.beta), to_f(&p.gamma));
    // Every bound is a threshold K on |x|^(n−1).
    let k = match p.kind {
        SchemeKind::Picard => 2.0,
        SchemeKind::Mann | SchemeKind::PicardMann => 2.0 / a,
        SchemeKind::Ishikawa | SchemeKind::PicardIshikawa => (2.0 / a).max(2.0 / b),
        SchemeKind::JungckIshikawa => {
            let s = p.s.abs_f64();
            (1.0 + s * (2.0 - a) / a).max(1.0 + s * (2.0 - b) / b)
        }
        SchemeKind::Noor | SchemeKind::Sp => (2.0 / a).max(2.0 / b).max(2.0 / g),
        SchemeKind::S => two_t_threshold(p.n, a, b),
        SchemeKind::Cr => two_t_threshold(p.n, b, g).max(2.0 / a),
    };
    k.powf(1.0 / f64::from(p.n - 1)) * (1.0 + SAFETY)
}

/// The full escape radius `max(|c − t|, R₀)` for a given `c` in `f64`.
pub fn escape_radius(p: &SchemeParams, c: (f64, f64)) -> f64 {
    let (mut re, mut im) = c;
    if p.kind == SchemeKind::JungckIshikawa {
        re -= f64::from_decimal(&p.t.re, &());
        im -= f64::from_decimal(&p.t.im, &());
    }
    re.hypot(im).max(escape_radius_without_c(p))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::decimal::Decimal;

    fn p(kind: SchemeKind, n: u32, a: &str, b: &str, g: &str) -> SchemeParams {
        let d = |s: &str| s.parse::<Decimal>().unwrap();
        SchemeParams::new(kind, n, d(a), d(b), d(g)).unwrap()
    }

    #[test]
    fn ishikawa_radius_is_the_theorems() {
        let r = escape_radius(&p(SchemeKind::Ishikawa, 2, "0.5", "0.5", "1"), (0.1, 0.0));
        assert!((r - 4.0).abs() < 1e-9);
        let r = escape_radius(
            &p(SchemeKind::JungckIshikawa, 3, "0.8", "0.4", "1"),
            (0.1, 0.0),
        );
        assert!((r - 5f64.sqrt()).abs() < 1e-9);
        // |c| dominates for large parameters.
        let r = escape_radius(&p(SchemeKind::Ishikawa, 2, "0.5", "0.5", "1"), (-7.0, 0.0));
        assert!((r - 7.0).abs() < 1e-12);
        // Picard with n = 2 is the classical radius 2.
        let r = escape_radius(&p(SchemeKind::Picard, 2, "1", "1", "1"), (0.0, 0.0));
        assert!((r - 2.0).abs() < 1e-9);
    }

    /// Each radius is checked the way the proof argues: from points just outside it, along many
    /// directions and for the worst-case `c` on the circle |c| = R, the modulus grows at once.
    #[test]
    fn orbits_just_outside_every_radius_grow() {
        use crate::complex::Cx;
        use crate::scheme::{Machine, Scheme, WithScheme, dispatch};
        struct Grows<'a>(&'a SchemeParams);
        impl WithScheme for Grows<'_> {
            type Output = ();
            fn run<S: Scheme>(self) {
                let r = escape_radius_without_c(self.0) * (1.0 + 1e-6);
                for i in 0..64 {
                    for j in 0..16 {
                        let th = i as f64 * std::f64::consts::TAU / 64.0;
                        let ph = j as f64 * std::f64::consts::TAU / 16.0;
                        let rc = r / (1.0 + 1e-6);
                        let c = Cx::<f64>::from_f64(rc * ph.cos(), rc * ph.sin(), &());
                        let mut m = Machine::new(self.0, &c, &());
                        m.set_x(&Cx::from_f64(r * th.cos(), r * th.sin(), &()));
                        let mut last = r;
                        while last < 1e30 {
                            m.step::<S>();
                            let (a, b) = m.x().to_f64();
                            let now = a.hypot(b);
                            if !now.is_finite() {
                                break; // overflowed: grew past f64
                            }
                            assert!(now > last, "{} grew from {last} to {now}", S::KIND);
                            last = now;
                        }
                    }
                }
            }
        }
        for kind in SchemeKind::ALL {
            for n in [2, 3, 5] {
                for (a, b, g) in [
                    ("0.5", "0.5", "0.5"),
                    ("0.1", "0.9", "0.3"),
                    ("1", "0.05", "1"),
                ] {
                    dispatch(kind, Grows(&p(kind, n, a, b, g)));
                }
            }
        }
    }
}
