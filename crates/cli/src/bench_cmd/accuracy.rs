//! How far each number type can be trusted, measured against MPFR: orbits (where a chaotic
//! orbit in f32/f64 parts from the true one, against the Lyapunov prediction), images (the
//! fraction of pixels whose count differs from direct MPFR as the view radius shrinks), and
//! fixed points (digits of the iterated limit against the certified Newton value).

use super::engines::{ENGINES, StudyView, render_with};
use anyhow::{Context, Result};
use jungck_core::complex::Cx;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::dual::{derivative, seed};
use jungck_core::paper::TABLES;
use jungck_core::real::Real;
use jungck_core::scheme::Machine;
use jungck_core::{SchemeKind, SchemeParams};
use jungck_mpfr::Mpfr;
use jungck_mpfr::points::fixed_points;
use jungck_render::Engine;

/// Relative error at which an orbit counts as departed from the true one.
pub const ORBIT_TOLERANCE: f64 = 1e-6;
/// Precision of the true orbit.
pub const ORBIT_BITS: u32 = 4096;

/// A bounded chaotic orbit: real `c` and `z0`, where the real line is invariant, so the orbit
/// stays bounded in every precision while errors grow like `e^{λk}`.
#[derive(Clone, Debug)]
pub struct OrbitCase {
    pub name: String,
    pub params: SchemeParams,
    pub c: ComplexDecimal,
    pub z0: ComplexDecimal,
}

fn d(s: &str) -> Decimal {
    s.parse().expect("a decimal literal")
}

/// The orbit cases: the left end of each scheme's real slice, where the real map is chaotic.
pub fn orbit_cases() -> Vec<OrbitCase> {
    let case = |kind: SchemeKind, a: &str, b: &str, c: &str| OrbitCase {
        name: format!("{} n=2 c={c}", kind.name()),
        params: SchemeParams::new(kind, 2, d(a), d(b), Decimal::one()).expect("valid"),
        c: c.parse().expect("a complex literal"),
        z0: "0.1".parse().expect("a complex literal"),
    };
    vec![
        case(SchemeKind::Picard, "1", "1", "-1.9"),
        case(SchemeKind::Picard, "1", "1", "-1.6"),
        case(SchemeKind::Mann, "0.5", "1", "-7.6"),
        case(SchemeKind::Ishikawa, "0.5", "0.5", "-6.1"),
    ]
}

/// What the orbit study found for one case.
#[derive(Clone, Debug)]
pub struct OrbitRow {
    pub case: OrbitCase,
    /// Steps compared (the true orbit's length, or where it escaped).
    pub steps: usize,
    pub escaped: bool,
    /// Lyapunov exponent `(1/K)·Σ ln|F'(x_k)|` along the true orbit.
    pub lyapunov: f64,
    /// First `k` with `|x_k − X_k| > 1e-6·|X_k|`, per type (`None`: never within `steps`).
    pub departs_f32: Option<usize>,
    pub departs_f64: Option<usize>,
}

impl OrbitRow {
    /// `ln(tol/u)/λ`: steps for a unit-roundoff error `u` to grow to the tolerance.
    pub fn predicted(&self, bits: u32) -> Option<f64> {
        let u = 2f64.powi(-(bits as i32));
        (self.lyapunov > 0.0).then(|| (ORBIT_TOLERANCE / u).ln() / self.lyapunov)
    }
}

/// `|x − truth| > tol·|truth|` (a non-finite `x`, an overflowed orbit, has departed too).
fn departed(x: (f64, f64), truth: (f64, f64)) -> bool {
    let e = (x.0 - truth.0).hypot(x.1 - truth.1) / truth.0.hypot(truth.1);
    e.is_nan() || e > ORBIT_TOLERANCE
}

/// Runs one case for `max_steps` steps.
pub fn orbit_agreement(case: &OrbitCase, max_steps: usize) -> OrbitRow {
    let p = &case.params;
    let bits = ORBIT_BITS;
    let mut truth = Machine::<Mpfr>::new(p, &Cx::from_decimal(&case.c, &bits), &bits);
    truth.set_x(&Cx::from_decimal(&case.z0, &bits));
    let mut m32 = Machine::<f32>::new(p, &Cx::from_decimal(&case.c, &()), &());
    m32.set_x(&Cx::from_decimal(&case.z0, &()));
    let mut m64 = Machine::<f64>::new(p, &Cx::from_decimal(&case.c, &()), &());
    m64.set_x(&Cx::from_decimal(&case.z0, &()));
    // F'(X_k) from the one scheme code over dual numbers, at the true iterate.
    let cf = Cx::<f64>::from_decimal(&case.c, &());
    let mut dual = Machine::new(p, &seed(&cf, false), &());
    let (mut departs_f32, mut departs_f64) = (None, None);
    let (mut log_sum, mut steps, mut escaped) = (0.0, 0, false);
    for k in 0..max_steps {
        let t = truth.x().to_f64();
        let x32 = m32.x().to_f64();
        if departs_f32.is_none() && departed(x32, t) {
            departs_f32 = Some(k);
        }
        if departs_f64.is_none() && departed(m64.x().to_f64(), t) {
            departs_f64 = Some(k);
        }
        dual.set_x(&seed(&Cx::new(t.0, t.1), true));
        dual.steps(p.kind, 1);
        let fd = derivative(dual.x());
        log_sum += fd.re.hypot(fd.im).ln();
        steps = k + 1;
        truth.steps(p.kind, 1);
        m32.steps(p.kind, 1);
        m64.steps(p.kind, 1);
        if truth.escaped() {
            escaped = true;
            break;
        }
    }
    OrbitRow {
        case: case.clone(),
        steps,
        escaped,
        lyapunov: log_sum / steps.max(1) as f64,
        departs_f32,
        departs_f64,
    }
}

/// One radius of the depth study.
#[derive(Clone, Debug)]
pub struct DepthRow {
    pub view: String,
    /// The radius as written in the plan (`1e-20`).
    pub radius: String,
    /// log10 of the radius, for plots.
    pub log10_radius: f64,
    /// Distinct counts of the MPFR image.
    pub distinct: usize,
    /// `(engine, fraction of pixels that differ from direct MPFR)`.
    pub disagreement: Vec<(Engine, f64)>,
}

/// Renders `view` at every radius with every engine and compares with direct MPFR.
pub fn depth_study(
    view: &StudyView,
    radii: &[&str],
    width: u32,
    height: u32,
    mut progress: impl FnMut(&str),
) -> Result<Vec<DepthRow>> {
    let mut rows = Vec::new();
    for r in radii {
        progress(&format!("{} r={r}", view.name));
        let radius = d(r);
        let spec = view.spec(&radius, width, height);
        let truth = render_with(&spec, Engine::Mpfr)
            .with_context(|| format!("{} at radius {r}", view.name))?;
        let mut dis = Vec::new();
        for e in ENGINES.into_iter().filter(|&e| e != Engine::Mpfr) {
            dis.push((e, truth.fraction_differing(&render_with(&spec, e)?)));
        }
        rows.push(DepthRow {
            view: view.name.clone(),
            log10_radius: radius.order().map_or(0.0, |o| o as f64),
            radius: r.to_string(),
            distinct: truth.distinct_counts(),
            disagreement: dis,
        });
    }
    Ok(rows)
}

/// The paper's limits reached by iteration, per type, against the certified value.
#[derive(Clone, Debug)]
pub struct FixedPointRow {
    pub table: &'static str,
    /// Significant digits of agreement with the Newton value (`−log10` of the relative
    /// error, capped at the certified digits).
    pub digits_f32: f64,
    pub digits_f64: f64,
    pub digits_mpfr: f64,
    /// Digits of agreement between the f64 and the MPFR iterate.
    pub digits_f64_vs_mpfr: f64,
    pub steps_f64: usize,
    pub steps_mpfr: usize,
}

/// Precision of the MPFR iteration of the fixed-point study.
pub const FIXED_POINT_BITS: u32 = 256;
/// Certified digits of the Newton values.
pub const NEWTON_DIGITS: usize = 100;
const COMPARE_BITS: u32 = 512;

/// Iterates until `|x_{k+1} − x_k| ≤ 2^(2−p)·|x_k|` (`p` the type's bits) or `max_steps`.
fn iterate_to_limit<R: Real>(
    p: &SchemeParams,
    c: &ComplexDecimal,
    z0: &ComplexDecimal,
    ctx: &R::Ctx,
    max_steps: usize,
) -> (Cx<R>, usize) {
    let mut m = Machine::<R>::new(p, &Cx::from_decimal(c, ctx), ctx);
    m.set_x(&Cx::from_decimal(z0, ctx));
    let tol = 2f64.powi(2 - R::precision(ctx) as i32);
    let tol_sq = R::from_f64(tol * tol, ctx);
    let (mut step2, mut x2) = (R::zero(ctx), R::zero(ctx));
    let mut prev = m.x().clone();
    let mut k = 0;
    while k < max_steps {
        m.steps(p.kind, 1);
        k += 1;
        m.step_size_sqr(&prev, &mut step2);
        m.x().norm_sqr_into(&mut x2);
        x2.mul_assign(&tol_sq);
        if step2 <= x2 || m.escaped() {
            break;
        }
        prev.set(m.x());
    }
    (m.x().clone(), k)
}

/// A machine float exactly in MPFR.
fn exact<R: Real>(x: &Cx<R>) -> Cx<Mpfr> {
    let (re, im) = x.to_f64();
    Cx::from_f64(re, im, &COMPARE_BITS)
}

/// `−log10(|x − p|/|p|)`, capped at `cap`.
fn digits(x: &Cx<Mpfr>, p: &Cx<Mpfr>, cap: f64) -> f64 {
    // MPFR rounds each result to its destination's precision, so operands of any precision
    // mix exactly here.
    let b = COMPARE_BITS;
    let mut diff = Cx::zero(&b);
    diff.assign_sub(x, p);
    let (mut e, mut s) = (Mpfr::zero(&b), Mpfr::zero(&b));
    diff.norm_sqr_into(&mut e);
    p.norm_sqr_into(&mut s);
    if e.is_zero() {
        return cap;
    }
    e.div_assign(&s);
    // log10 of an MPFR value below f64's range would be -inf; its exponent is enough.
    let rel = e.0.clone().log10().to_f64() / 2.0;
    (-rel).min(cap)
}

/// The paper's nine tables: each orbit iterated to its limit in f32, f64 and MPFR-256.
pub fn fixed_point_study(max_steps: usize) -> Result<Vec<FixedPointRow>> {
    let mut rows = Vec::new();
    for t in TABLES.iter() {
        let p = t.params();
        let c: ComplexDecimal = t.c.parse().expect("table literal");
        let z0: ComplexDecimal = t.z0.parse().expect("table literal");
        let (x32, _) = iterate_to_limit::<f32>(&p, &c, &z0, &(), max_steps);
        let (x64, steps_f64) = iterate_to_limit::<f64>(&p, &c, &z0, &(), max_steps);
        let (x32, x64) = (exact(&x32), exact(&x64));
        let (xmp, steps_mpfr) = iterate_to_limit::<Mpfr>(&p, &c, &z0, &FIXED_POINT_BITS, max_steps);
        let fps = fixed_points(&p, &c, NEWTON_DIGITS)
            .with_context(|| format!("fixed points of {}", t.id))?;
        // The limit is the fixed point the MPFR iterate ended next to.
        let cap = NEWTON_DIGITS as f64;
        let newton = fps
            .iter()
            .map(|f| f.point.z.clone())
            .max_by(|a, b| digits(&xmp, a, cap).total_cmp(&digits(&xmp, b, cap)))
            .context("no fixed points")?;
        rows.push(FixedPointRow {
            table: t.id,
            digits_f32: digits(&x32, &newton, cap),
            digits_f64: digits(&x64, &newton, cap),
            digits_mpfr: digits(&xmp, &newton, cap),
            digits_f64_vs_mpfr: digits(&x64, &xmp, cap),
            steps_f64,
            steps_mpfr,
        });
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chaotic_orbits_part_where_lyapunov_says() {
        let rows: Vec<OrbitRow> = orbit_cases()
            .iter()
            .map(|c| orbit_agreement(c, 600))
            .collect();
        for r in &rows {
            assert!(!r.escaped, "{}", r.case.name);
            assert!(r.lyapunov > 0.1, "{}: λ = {}", r.case.name, r.lyapunov);
            let (k32, k64) = (r.departs_f32.unwrap(), r.departs_f64.unwrap());
            assert!(k32 < k64, "{}", r.case.name);
            // Within a factor of three of ln(tol/u)/λ (the start's rounding and the
            // orbit's local stretching spread it).
            let pred = r.predicted(53).unwrap();
            assert!(
                (pred / 3.0..pred * 3.0).contains(&(k64 as f64)),
                "{}: {k64} vs {pred}",
                r.case.name
            );
        }
    }

    #[test]
    fn iterated_limits_agree_with_newton_to_the_types_precision() {
        let rows = fixed_point_study(20_000).unwrap();
        assert_eq!(rows.len(), 9);
        for r in rows {
            assert!((5.0..8.5).contains(&r.digits_f32), "{r:?}");
            assert!((13.0..17.0).contains(&r.digits_f64), "{r:?}");
            assert!(r.digits_mpfr > 70.0, "{r:?}");
        }
    }
}
