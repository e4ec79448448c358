//! The elementary functions of the exponential map (log-polar pixels and zoom depths),
//! correctly rounded by MPFR, so that every engine, every CPU and every C library computes
//! the same pixel positions: `f64::exp`/`sin`/`cos` come from the platform's libm, whose last
//! bit may differ between libraries and between their FMA and plain code paths.

use jungck_core::decimal::Decimal;
use jungck_core::real::Real;
use rug::Float;
use rug::float::Constant;

/// Working precision: well past the 53 bits kept, so the final rounding is the only one for
/// every argument but the rarest ties (which then round the same way everywhere).
const BITS: u32 = 160;

/// `(cos 2πt, sin 2πt)`, each rounded to the nearest `f64`.
pub fn cos_sin_turns(t: f64) -> (f64, f64) {
    let mut a = Float::with_val(BITS, Constant::Pi);
    a *= 2u32;
    a *= t;
    let (s, c) = a.sin_cos(Float::new(BITS));
    (c.to_f64(), s.to_f64())
}

/// `e^x` rounded to the nearest `f64` (0 or `+∞` beyond its range).
pub fn exp(x: f64) -> f64 {
    Float::with_val(BITS, x).exp().to_f64()
}

/// `e^(2πu)` rounded to the nearest `f64`: the radius factor of a log-polar row `u` turns
/// out (`u < 0`) or in.
pub fn exp_turns(u: f64) -> f64 {
    let mut a = Float::with_val(BITS, Constant::Pi);
    a *= 2u32;
    a *= u;
    a.exp().to_f64()
}

/// `(ln √(x² + y²), atan2(y, x)/2π mod 1)`, each rounded to the nearest `f64`: a plane
/// offset's place on the exponential map (its log radius and its angle in turns, in `[0, 1)`).
/// `(−∞, 0)` at the origin.
pub fn ln_hypot_turns(x: f64, y: f64) -> (f64, f64) {
    let (fx, fy) = (Float::with_val(BITS, x), Float::with_val(BITS, y));
    let r = Float::with_val(BITS, fx.hypot_ref(&fy)).ln();
    let mut t = Float::with_val(BITS, fy.atan2_ref(&fx));
    let mut tau = Float::with_val(BITS, Constant::Pi);
    tau *= 2u32;
    t /= &tau;
    if t < 0 {
        t += 1u32;
    }
    let turns = t.to_f64();
    // (A tiny negative angle rounds up to exactly 1.)
    (r.to_f64(), if turns >= 1.0 { 0.0 } else { turns })
}

/// `ln |d|` rounded to the nearest `f64`, for any decimal (a radius of `1e-100000` has the
/// logarithm −230258.5…); `None` for zero.
pub fn ln_abs(d: &Decimal) -> Option<f64> {
    if d.is_zero() {
        return None;
    }
    let bits = BITS + 64;
    let mut v = crate::Mpfr::from_decimal(d, &bits).0;
    v.abs_mut();
    Some(v.ln().to_f64())
}

/// `d · e^x` to `digits` significant decimal digits: a radius `x` natural-log units from
/// `d`, at any depth (`x = −2302.6` is 1000 decades in).
pub fn times_exp(d: &Decimal, x: f64, digits: usize) -> Decimal {
    let bits = BITS.max((digits as f64 * std::f64::consts::LOG2_10) as u32 + 64);
    let v = crate::Mpfr::from_decimal(d, &bits);
    let e = Float::with_val(bits, x).exp();
    let p = crate::Mpfr(v.0 * e);
    p.to_sci(digits)
        .parse()
        .expect("MPFR prints a decimal it can read back")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_functions_agree_with_libm_to_an_ulp_and_are_exact_where_known() {
        for t in [0.0, 0.1, 0.25, 0.3, 0.5, 0.77, 0.999] {
            let (c, s) = cos_sin_turns(t);
            let a = 2.0 * std::f64::consts::PI * t;
            assert!(
                (c - a.cos()).abs() <= 2e-16 && (s - a.sin()).abs() <= 2e-16,
                "{t}"
            );
        }
        assert!(cos_sin_turns(0.25).0.abs() < 1e-40);
        assert_eq!(cos_sin_turns(0.0), (1.0, 0.0));
        assert_eq!(exp(0.0), 1.0);
        assert!((exp_turns(-0.5) - (-std::f64::consts::PI).exp()).abs() < 1e-17);
        let d: Decimal = "3e-1000".parse().unwrap();
        let ln = ln_abs(&d).unwrap();
        assert!(
            (ln - (3f64.ln() - 1000.0 * 10f64.ln())).abs() < 1e-11,
            "{ln}"
        );
        assert_eq!(ln_abs(&Decimal::zero()), None);
        let (l, t) = ln_hypot_turns(3.0, -4.0);
        assert!(
            (l - 5f64.ln()).abs() < 1e-16
                && (t - (1.0 + (-4f64).atan2(3.0) / std::f64::consts::TAU)).abs() < 1e-16
        );
        assert_eq!(ln_hypot_turns(1.0, 0.0), (0.0, 0.0));
        assert_eq!(ln_hypot_turns(0.0, 2.0).1, 0.25);
        // Ten decades down from 2 and back.
        let r = times_exp(&"2".parse().unwrap(), -10.0 * 10f64.ln(), 20);
        assert_eq!(r.rounded_significant(12).to_string(), "2e-10");
        let back = times_exp(&r, 10.0 * 10f64.ln(), 20);
        assert_eq!(back.rounded_significant(12).to_string(), "2");
    }
}
