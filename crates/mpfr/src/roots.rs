//! Roots of [`PolyFn`]s to any number of digits, with every printed digit certified.
//!
//! 1. Aberth–Ehrlich in `f64` (MPFR at 64 bits if `f64` overflows) separates all roots.
//! 2. Newton with precision doubling takes each root to the target: each step at precision `2p`
//!    from a `p`-bit-accurate start gives `2p` bits, so the whole refinement costs about two
//!    Newton steps at full precision.
//! 3. Certification: for a polynomial of degree `D`, the disc `|w − z| ≤ D·|P(z)/P'(z)|`
//!    contains a root (from `P'/P = Σ 1/(z − ζ_j)`). `|P(z)|` is bounded by its value at a
//!    64-bit-higher precision plus the difference between the two evaluations (the rounding
//!    error estimate). When all `D` discs are pairwise disjoint each holds exactly one root. A
//!    component is printed only if both ends of its interval round to the same digits, so the
//!    printed string is the correctly rounded value of the true root; a component whose disc
//!    straddles zero is exactly zero when a symmetry of the polynomial forces it
//!    (see [`PolyFn::real_coefficients`]), and otherwise more precision is tried.

use crate::Mpfr;
use jungck_core::Cx;
use jungck_core::complex::Scratch;
use jungck_core::poly::{PolyFn, aberth};
use jungck_core::real::{Real, bits_for_digits};
use rug::Float;
use rug::float::Round;

/// Most roots [`all_roots`] looks for at once (Aberth costs `count²` per sweep).
pub const MAX_ALL_ROOTS: usize = 1024;

/// Bits of the numbers that carry radii and error estimates (MPFR, for the exponent range).
const RADIUS_BITS: u32 = 64;

#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RootError {
    #[error(
        "the equation has {count} roots, more than the {limit} that can be found at once; \
         pass --near <guess> to find one by Newton"
    )]
    TooMany { count: f64, limit: usize },
    #[error("Newton did not converge from this start ({start}); try a closer guess")]
    NoConvergence { start: String },
    #[error(
        "the roots could not be separated: two of them agree to {bits} bits. The parameters \
         may be where roots collide (a multiple root, e.g. a parabolic parameter)"
    )]
    NotSeparated { bits: u32 },
    #[error("could not find all roots: Aberth's method did not converge ({0})")]
    Aberth(String),
    #[error("could not certify {what} to the requested digits even at {bits} bits")]
    Uncertified { what: String, bits: u32 },
}

/// A root with a proven error radius: the true root lies within `radius` of `z`.
#[derive(Clone, Debug)]
pub struct Certified {
    pub z: Cx<Mpfr>,
    pub radius: Float,
    /// A symmetry of the equation proves the real (imaginary) part is exactly zero.
    pub zero_re: bool,
    pub zero_im: bool,
}

/// One printed component of a certified root.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Part {
    /// Correctly rounded significant digits, or zero (see the flags).
    pub text: String,
    /// Exactly zero, proven by a symmetry of the equation.
    pub exact_zero: bool,
    /// Printed as zero because `|part| ≤ radius` with the radius below `10^-digits` of the
    /// root's size (or of 1): zero to the requested accuracy, sign unknown.
    pub zero_within_radius: bool,
}

impl Certified {
    /// Both components to `digits` significant digits, or `None` if the radius does not
    /// decide them.
    pub fn parts(&self, digits: usize) -> Option<[Part; 2]> {
        let zero = || Mpfr::zero(&RADIUS_BITS).to_sci(digits);
        let scale = abs(&self.z)
            .max(&Float::with_val(RADIUS_BITS, 1u32))
            .clone();
        let small_radius = self.radius.clone()
            <= scale * Float::with_val(RADIUS_BITS, -(digits as f64) - 1.0).exp10();
        let part = |x: &Mpfr, exact: bool| {
            // A zero radius means `z` is the root itself (P(z) = 0 exactly).
            if exact || (x.0.is_zero() && self.radius.is_zero()) {
                return Some(Part {
                    text: zero(),
                    exact_zero: true,
                    zero_within_radius: false,
                });
            }
            if let Some(text) = certified_digits(x, &self.radius, digits) {
                return Some(Part {
                    text,
                    exact_zero: false,
                    zero_within_radius: false,
                });
            }
            let straddles = Float::with_val(RADIUS_BITS, x.0.abs_ref()) <= self.radius;
            (straddles && small_radius).then(|| Part {
                text: zero(),
                exact_zero: false,
                zero_within_radius: true,
            })
        };
        Some([
            part(&self.z.re, self.zero_re)?,
            part(&self.z.im, self.zero_im)?,
        ])
    }

    /// The real and imaginary parts as in [`Certified::parts`].
    pub fn strings(&self, digits: usize) -> Option<(String, String)> {
        self.parts(digits).map(|[a, b]| (a.text, b.text))
    }

    /// `log10` of the radius (how many digits are proven, roughly).
    pub fn log10_radius(&self) -> f64 {
        if self.radius.is_zero() {
            f64::NEG_INFINITY
        } else {
            let (m, e) = self.radius.to_f64_exp();
            m.abs().log10() + f64::from(e) * std::f64::consts::LOG10_2
        }
    }
}

/// The correctly rounded `digits`-digit string of every number in `[x − r, x + r]`, if they
/// all round to the same one.
fn certified_digits(x: &Mpfr, r: &Float, digits: usize) -> Option<String> {
    let prec = x.0.prec() + RADIUS_BITS;
    let lo = Float::with_val_round(prec, &x.0 - r, Round::Down).0;
    let hi = Float::with_val_round(prec, &x.0 + r, Round::Up).0;
    if lo.is_sign_negative() != hi.is_sign_negative() || lo.is_zero() || hi.is_zero() {
        return None;
    }
    let (a, b) = (Mpfr(lo).to_sci(digits), Mpfr(hi).to_sci(digits));
    (a == b).then_some(a)
}

fn with_prec(z: &Cx<Mpfr>, prec: u32) -> Cx<Mpfr> {
    let f = |x: &Mpfr| Mpfr(Float::with_val(prec, &x.0));
    Cx::new(f(&z.re), f(&z.im))
}

fn abs(z: &Cx<Mpfr>) -> Float {
    Float::with_val(RADIUS_BITS, z.re.0.hypot_ref(&z.im.0))
}

/// Working precision for `digits` decimal digits of a root of a degree-`degree` polynomial:
/// the digits, the `log2 D` bits the inclusion disc costs, and guard bits.
pub fn working_bits(digits: usize, degree: f64) -> u32 {
    bits_for_digits(digits as u32) + degree.log2().ceil().max(0.0) as u32 + 32
}

/// One Newton step `z ← z − P(z)/P'(z)`; returns `|P/P'|` (`None` if `P'(z) = 0`).
fn newton_step<P: PolyFn>(p: &P, z: &mut Cx<Mpfr>) -> Option<Float> {
    let prec = z.re.0.prec();
    let (v, mut d) = p.eval(z);
    if d.re.is_zero() && d.im.is_zero() {
        return None;
    }
    let mut s = Scratch::new(&prec);
    d.recip_assign(&mut s);
    d.mul_assign(&v, &mut s);
    z.sub_assign(&d);
    Some(abs(&d))
}

/// Newton from `start` to `target` bits with precision doubling. Errors if the start does not
/// converge at 64 bits within 200 steps.
pub fn refine<P: PolyFn>(p: &P, start: &Cx<Mpfr>, target: u32) -> Result<Cx<Mpfr>, RootError> {
    let fail = || RootError::NoConvergence {
        start: format!("{:.6e}{:+.6e}i", start.re.to_f64(), start.im.to_f64()),
    };
    let mut prec = 64u32.min(target);
    let mut z = with_prec(start, prec);
    let mut converged = false;
    for _ in 0..200 {
        let step = newton_step(p, &mut z).ok_or_else(fail)?;
        if !z.is_finite() {
            return Err(fail());
        }
        let size = abs(&z);
        if step.is_zero() || step <= size * Float::with_val(RADIUS_BITS, -52).exp2() {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(fail());
    }
    while prec < target {
        prec = (prec * 2).min(target);
        z = with_prec(&z, prec);
        newton_step(p, &mut z).ok_or_else(fail)?;
    }
    // Two more steps at the target absorb a start that was not quite 64-bit accurate.
    for _ in 0..2 {
        newton_step(p, &mut z).ok_or_else(fail)?;
    }
    if !z.is_finite() {
        return Err(fail());
    }
    Ok(z)
}

/// The inclusion radius `D·(|P(z)| + e)/|P'(z)|` at `z`'s precision, `e` the rounding error
/// estimate from a 64-bit-higher evaluation.
pub fn inclusion_radius<P: PolyFn>(p: &P, z: &Cx<Mpfr>) -> Float {
    let prec = z.re.0.prec();
    let (v1, d1) = p.eval(z);
    let (v2, _) = p.eval(&with_prec(z, prec + 64));
    let mut diff = with_prec(&v2, prec + 64);
    diff.sub_assign(&with_prec(&v1, prec + 64));
    let num: Float = abs(&v2) + abs(&diff);
    let den: Float = abs(&d1) * (1.0 - 1e-12);
    if den.is_zero() {
        return Float::with_val(RADIUS_BITS, f64::INFINITY);
    }
    let r: Float = num / den * p.degree() * (1.0 + 1e-12);
    Float::with_val_round(RADIUS_BITS, r, Round::Up).0
}

/// Distance between two points, rounded down (for disjointness tests).
fn distance_down(a: &Cx<Mpfr>, b: &Cx<Mpfr>) -> Float {
    let prec = a.re.0.prec().max(b.re.0.prec()) + 8;
    let mut d = with_prec(a, prec);
    d.sub_assign(&with_prec(b, prec));
    let r = Float::with_val_round(RADIUS_BITS, d.re.0.hypot_ref(&d.im.0), Round::Down).0;
    r * (1.0 - 1e-12)
}

fn conj(z: &Cx<Mpfr>) -> Cx<Mpfr> {
    let mut w = z.clone();
    w.im.neg_assign();
    w
}

fn neg_conj(z: &Cx<Mpfr>) -> Cx<Mpfr> {
    let mut w = z.clone();
    w.re.neg_assign();
    w
}

/// Marks components forced to zero: the image of disc `i` under the symmetry `map` must meet
/// disc `i` and no other disc, so the symmetric root is the root itself.
fn symmetric_zero(roots: &[Certified], i: usize, map: fn(&Cx<Mpfr>) -> Cx<Mpfr>) -> bool {
    let image = map(&roots[i].z);
    let r = &roots[i].radius;
    roots.iter().enumerate().all(|(j, other)| {
        let d = distance_down(&image, &other.z);
        let apart = d > Float::with_val(RADIUS_BITS, r + &other.radius);
        if i == j { !apart } else { apart }
    })
}

/// Certifies approximate roots that are meant to be *all* roots of `p`: radii, pairwise
/// disjointness and symmetry-forced zeros.
fn certify_all<P: PolyFn>(p: &P, zs: &[Cx<Mpfr>]) -> Result<Vec<Certified>, RootError> {
    let mut roots: Vec<Certified> = zs
        .iter()
        .map(|z| Certified {
            z: z.clone(),
            radius: inclusion_radius(p, z),
            zero_re: false,
            zero_im: false,
        })
        .collect();
    for i in 0..roots.len() {
        for j in i + 1..roots.len() {
            let d = distance_down(&roots[i].z, &roots[j].z);
            if d <= Float::with_val(RADIUS_BITS, &roots[i].radius + &roots[j].radius) {
                return Err(RootError::NotSeparated {
                    bits: zs[i].re.0.prec(),
                });
            }
        }
    }
    for i in 0..roots.len() {
        let zero_im = p.real_coefficients() && symmetric_zero(&roots, i, conj);
        let zero_re = p.mirror_imaginary() && symmetric_zero(&roots, i, neg_conj);
        roots[i].zero_im = zero_im;
        roots[i].zero_re = zero_re;
    }
    Ok(roots)
}

/// Approximations of all roots of `p` (degree ≤ [`MAX_ALL_ROOTS`]) to about 50 bits.
fn separate<P: PolyFn>(p: &P) -> Result<Vec<Cx<Mpfr>>, RootError> {
    let count = p.degree();
    if count > MAX_ALL_ROOTS as f64 {
        return Err(RootError::TooMany {
            count,
            limit: MAX_ALL_ROOTS,
        });
    }
    let count = count as usize;
    let sweeps = 2000;
    match aberth::<f64, P>(p, count, &(), 1e-11, sweeps) {
        Ok(z) => Ok(z
            .iter()
            .map(|z| Cx::new(Mpfr::from_f64(z.re, &64), Mpfr::from_f64(z.im, &64)))
            .collect()),
        Err(_) => aberth::<Mpfr, P>(p, count, &RADIUS_BITS, 1e-15, sweeps)
            .map_err(|e| RootError::Aberth(e.to_string())),
    }
}

/// Every root of `p`, certified to `digits` significant digits in both parts.
pub fn all_roots<P: PolyFn>(p: &P, digits: usize) -> Result<Vec<Certified>, RootError> {
    let mut zs = separate(p)?;
    let mut target = working_bits(digits, p.degree());
    for attempt in 0..4 {
        zs = zs
            .iter()
            .map(|z| refine(p, z, target))
            .collect::<Result<_, _>>()?;
        let roots = certify_all(p, &zs)?;
        if roots.iter().all(|r| fully_decided(r, digits)) || attempt == 3 {
            return decided(roots, digits, target);
        }
        target += target / 2;
    }
    unreachable!("the last attempt returns")
}

/// The root that Newton reaches from `guess`, certified to `digits` digits (no claim that it
/// is the root nearest to the guess, only that it is a root).
pub fn root_near<P: PolyFn>(
    p: &P,
    guess: &Cx<Mpfr>,
    digits: usize,
) -> Result<Certified, RootError> {
    let mut target = working_bits(digits, p.degree());
    let mut z = guess.clone();
    for attempt in 0..4 {
        z = refine(p, &z, target)?;
        let mut root = Certified {
            radius: inclusion_radius(p, &z),
            z: z.clone(),
            zero_re: false,
            zero_im: false,
        };
        if p.real_coefficients() {
            root.zero_im = symmetric_zero(std::slice::from_ref(&root), 0, conj);
        }
        if fully_decided(&root, digits) || attempt == 3 {
            return decided(vec![root], digits, target).map(|mut v| v.remove(0));
        }
        target += target / 2;
    }
    unreachable!("the last attempt returns")
}

/// Every part has digits or a proven zero (no "zero within the radius" that more precision
/// might still resolve).
fn fully_decided(r: &Certified, digits: usize) -> bool {
    r.parts(digits)
        .is_some_and(|p| p.iter().all(|p| !p.zero_within_radius))
}

fn decided(roots: Vec<Certified>, digits: usize, bits: u32) -> Result<Vec<Certified>, RootError> {
    for (i, r) in roots.iter().enumerate() {
        if r.strings(digits).is_none() {
            return Err(RootError::Uncertified {
                what: format!(
                    "root {} ({:.6e}{:+.6e}i)",
                    i + 1,
                    r.z.re.to_f64(),
                    r.z.im.to_f64()
                ),
                bits,
            });
        }
    }
    Ok(roots)
}

#[cfg(test)]
mod tests {
    use super::*;
    use jungck_core::poly::FixedPointEquation;
    use jungck_core::{ComplexDecimal, SchemeParams};

    fn eq(n: u32, c: &str) -> FixedPointEquation {
        let p = SchemeParams::jungck_ishikawa(n, "0.5", "0.5").unwrap();
        FixedPointEquation::new(&p, &c.parse::<ComplexDecimal>().unwrap())
    }

    #[test]
    fn quadratic_roots_have_the_closed_form() {
        // z² − z + 0.1 = 0: z = (1 ± √0.6)/2, real.
        let roots = all_roots(&eq(2, "0.1"), 60).unwrap();
        let want = |sign: f64| {
            let s = Float::with_val(400, Float::parse("0.6").unwrap()).sqrt();
            Mpfr((Float::with_val(400, 1) + s * sign) / 2u32).to_sci(60)
        };
        let mut got: Vec<String> = roots.iter().map(|r| r.strings(60).unwrap().0).collect();
        got.sort();
        let mut expect = vec![want(1.0), want(-1.0)];
        expect.sort();
        assert_eq!(got, expect);
        assert!(roots.iter().all(|r| r.zero_im && !r.zero_re));
    }

    #[test]
    fn a_double_root_is_refused_not_misprinted() {
        // z² − z + 1/4 = (z − 1/2)².
        assert!(matches!(
            all_roots(&eq(2, "0.25"), 30),
            Err(RootError::NotSeparated { .. } | RootError::NoConvergence { .. })
        ));
    }

    #[test]
    fn imaginary_axis_roots_are_exactly_imaginary() {
        // n = 3, c = 0.2i: z = iy with y³ + y − 0.2 = 0 ... one root on the imaginary axis.
        let roots = all_roots(&eq(3, "0.2i"), 40).unwrap();
        assert_eq!(roots.iter().filter(|r| r.zero_re).count(), 1);
        assert!(roots.iter().all(|r| !r.zero_im));
    }
}
