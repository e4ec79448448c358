//! `jungck fixed-points | converge | cycle | nucleus`: certified high-precision points.
//!
//! All the mathematics is in `jungck_mpfr::points`; this module validates, calls it and prints
//! tables or JSON in which every digit is one the root finder certified.

use crate::args::{
    SchemeArgs, UsageError, check_outputs, parse_complex, parse_digits, parse_positive, parse_whole,
};
use anyhow::{Result, bail};
use clap::{Args, ValueEnum};
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::real::Real;
use jungck_core::{Cx, SchemeParams};
use jungck_mpfr::Mpfr;
use jungck_mpfr::points::{
    self, ConvergenceOutcome, Cycle, FixedPoint, Multiplier, periodic_point_count,
};
use jungck_mpfr::roots::{Certified, MAX_ALL_ROOTS};
use serde_json::{Value, json};
use std::path::PathBuf;

/// Largest period accepted: each evaluation runs `q` scheme steps at about `q·log2(D)` extra
/// bits (the inclusion disc of a degree-`D^q` equation), so cost grows like `q²`.
pub const MAX_PERIOD: u64 = 10_000;

fn parse_period(s: &str) -> Result<u64, String> {
    parse_whole(s, 1, MAX_PERIOD, "")
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum PointFormat {
    Table,
    Json,
}

/// Options every point command shares.
#[derive(Args, Debug)]
pub struct Common {
    #[command(flatten)]
    pub scheme: SchemeArgs,
    /// Significant decimal digits of every printed coordinate, each one certified.
    #[arg(long, default_value = "30", value_parser = parse_digits, allow_hyphen_values = true)]
    pub digits: u32,
    #[arg(long, value_enum, default_value_t = PointFormat::Table)]
    pub format: PointFormat,
    /// Write the output to this file (atomically) instead of standard output.
    #[arg(long, allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
}

#[derive(Args, Debug)]
pub struct FixedPointsArgs {
    #[command(flatten)]
    pub common: Common,
    /// The parameter c of T(z) = z^n + c.
    #[arg(long, default_value = "0.1", value_parser = parse_complex, allow_hyphen_values = true)]
    pub c: ComplexDecimal,
}

#[derive(Args, Debug)]
pub struct ConvergeArgs {
    #[command(flatten)]
    pub common: Common,
    #[arg(long, default_value = "0.1", value_parser = parse_complex, allow_hyphen_values = true)]
    pub c: ComplexDecimal,
    /// Starting point x_0.
    #[arg(long, default_value = "-0.3124999945+0.7942708667i", value_parser = parse_complex, allow_hyphen_values = true)]
    pub z0: ComplexDecimal,
    /// Stop at the first k with |x_k − p| < tol (1e-10000 <= tol; the orbit runs at the
    /// precision tol needs).
    #[arg(long, default_value = "1e-12", value_parser = parse_tol, allow_hyphen_values = true)]
    pub tol: Decimal,
    /// Give up after this many steps.
    #[arg(long, default_value = "1000000", value_parser = crate::args::parse_max_iter, allow_hyphen_values = true)]
    pub max_iter: u32,
}

#[derive(Args, Debug)]
pub struct CycleArgs {
    #[command(flatten)]
    pub common: Common,
    #[arg(long, default_value = "0.1", value_parser = parse_complex, allow_hyphen_values = true)]
    pub c: ComplexDecimal,
    /// Exact period q of the cycles (points with F^q(x) = x and no smaller such q).
    #[arg(long, value_parser = parse_period, allow_hyphen_values = true)]
    pub period: u64,
    /// Find only the cycle Newton reaches from this point (otherwise all cycles).
    #[arg(long, value_parser = parse_complex, allow_hyphen_values = true)]
    pub near: Option<ComplexDecimal>,
}

#[derive(Args, Debug)]
pub struct NucleusArgs {
    #[command(flatten)]
    pub common: Common,
    /// The start whose orbit is to be periodic (0 for the usual Mandelbrot nuclei).
    #[arg(long, default_value = "0", value_parser = parse_complex, allow_hyphen_values = true)]
    pub z0: ComplexDecimal,
    /// Exact period q.
    #[arg(long, value_parser = parse_period, allow_hyphen_values = true)]
    pub period: u64,
    /// Guess for c; Newton in c starts here.
    #[arg(long, value_parser = parse_complex, allow_hyphen_values = true)]
    pub near: ComplexDecimal,
}

fn header(p: &SchemeParams, digits: u32) -> Value {
    json!({
        "scheme": p.kind.name(),
        "n": p.n,
        "alpha": p.alpha.to_string(),
        "beta": p.beta.to_string(),
        "gamma": p.gamma.to_string(),
        "digits": digits,
    })
}

fn describe(p: &SchemeParams) -> String {
    format!(
        "scheme {} n={} alpha={} beta={}",
        p.kind.name(),
        p.n,
        p.alpha,
        p.beta
    )
}

/// A certified point as JSON: `re`, `im` (correctly rounded digits) and its error bound.
fn point_json(r: &Certified, digits: usize) -> Value {
    let [re, im] = r.parts(digits).expect("certified to these digits");
    let mut v = json!({
        "re": re.text,
        "im": im.text,
        "error_bound": error_bound(r),
    });
    for (name, part) in [("re", &re), ("im", &im)] {
        if part.exact_zero {
            v[format!("{name}_exactly_zero")] = json!(true);
        }
        if part.zero_within_radius {
            v[format!("{name}_zero_within_error_bound")] = json!(true);
        }
    }
    v
}

/// The proven bound on `|printed root − true root|` as a power of ten ("0" when exact).
fn error_bound(r: &Certified) -> String {
    let l = r.log10_radius();
    if l.is_finite() {
        format!("1e{}", l.ceil() as i64)
    } else {
        "0".into()
    }
}

fn point_text(r: &Certified, digits: usize) -> String {
    let (re, im) = r.strings(digits).expect("certified to these digits");
    format!(
        "re = {re}\n    im = {im}\n    |error| <= {}",
        error_bound(r)
    )
}

fn cx_json(z: &Cx<Mpfr>) -> Value {
    json!({"re": z.re.to_sci(17), "im": z.im.to_sci(17)})
}

fn mult_json(m: &Multiplier) -> Value {
    json!({"re": m.mu.re.to_sci(17), "im": m.mu.im.to_sci(17), "abs": m.abs})
}

fn emit(common: &Common, text: String) -> Result<()> {
    match &common.out {
        Some(p) => jungck_render::write_bytes_atomic(p, text.as_bytes())?,
        None => crate::out::print(format_args!("{text}"))?,
    }
    Ok(())
}

fn json_text(v: &Value) -> String {
    let mut s = serde_json::to_string_pretty(v).expect("JSON of strings and numbers");
    s.push('\n');
    s
}

/// Smallest order of `converge --tol`: the orbit runs at about `-order + 20` digits, and the
/// steps to get there grow with them (1e-10000 takes about 20 s).
const MIN_TOL_ORDER: i64 = -10_000;

fn parse_tol(s: &str) -> Result<Decimal, String> {
    let d = parse_positive(s)?;
    if d.order().is_some_and(|o| o < MIN_TOL_ORDER) {
        return Err(format!(
            "must be a positive number of at least 1e{MIN_TOL_ORDER} (for more digits of the fixed \
             points use fixed-points --digits)"
        ));
    }
    Ok(d)
}

fn check_out(common: &Common) -> Result<(), UsageError> {
    match &common.out {
        Some(p) => check_outputs(&[("--out", p)]).map(drop),
        None => Ok(()),
    }
}

pub fn fixed_points(args: &FixedPointsArgs) -> Result<()> {
    let p = args.common.scheme.params()?;
    check_out(&args.common)?;
    let digits = args.common.digits as usize;
    let fps = points::fixed_points(&p, &args.c, digits)?;
    let text = match args.common.format {
        PointFormat::Json => {
            let mut v = header(&p, args.common.digits);
            v["c"] = json!(args.c.to_string());
            v["fixed_points"] = fps
                .iter()
                .map(|f: &FixedPoint| {
                    let mut o = point_json(&f.point, digits);
                    o["multiplier_abs"] = json!(f.multiplier.abs);
                    o["multiplier"] = mult_json(&f.multiplier);
                    o["class"] = json!(f.multiplier.class.name());
                    o["lambda"] = cx_json(&f.lambda);
                    o
                })
                .collect();
            json_text(&v)
        }
        PointFormat::Table => {
            let mut s = format!(
                "# fixed points of T(z) = z^{} + {} ({}), {} certified significant digits\n\
                 # lambda = T'(p); mu = multiplier of the scheme at p\n",
                p.n,
                args.c,
                describe(&p),
                digits
            );
            for (i, f) in fps.iter().enumerate() {
                let lam = f.lambda.re.to_f64().hypot(f.lambda.im.to_f64());
                s += &format!(
                    "p{} {}\n    |lambda| = {:.6}   |mu| = {:.6}   {}\n",
                    i + 1,
                    point_text(&f.point, digits),
                    lam,
                    f.multiplier.abs,
                    f.multiplier.class.name()
                );
            }
            s
        }
    };
    emit(&args.common, text)
}

pub fn converge(args: &ConvergeArgs) -> Result<()> {
    let p = args.common.scheme.params()?;
    check_out(&args.common)?;
    let digits = args.common.digits as usize;
    let r = points::converge(
        &p,
        &args.c,
        &args.z0,
        &args.tol,
        u64::from(args.max_iter),
        digits,
    )?;
    let (iterations, index, ratio) = match r.outcome {
        ConvergenceOutcome::Converged {
            iterations,
            index,
            ratio,
        } => (iterations, index, ratio),
        ConvergenceOutcome::Escaped { k } => bail!(
            "the orbit of z0 = {} escapes at k = {k} (|x_k| beyond the proven escape radius): it \
             converges to no fixed point",
            args.z0
        ),
        ConvergenceOutcome::NotConverged {
            max_iter,
            nearest,
            distance,
        } => bail!(
            "after {max_iter} steps the orbit is still {distance:.3e} from the nearest fixed point \
             of T (p{}), more than tol = {}: it may approach a cycle or a fixed point of the \
             scheme that is not one of T, or converge too slowly (raise --max-iter)",
            nearest + 1,
            args.tol
        ),
    };
    let fp = &r.fixed_points[index];
    let text = match args.common.format {
        PointFormat::Json => {
            let mut v = header(&p, args.common.digits);
            v["c"] = json!(args.c.to_string());
            v["z0"] = json!(args.z0.to_string());
            v["tol"] = json!(args.tol.to_string());
            v["outcome"] = json!("converged");
            v["iterations"] = json!(iterations);
            v["fixed_point"] = point_json(&fp.point, digits);
            v["multiplier"] = mult_json(&fp.multiplier);
            v["class"] = json!(fp.multiplier.class.name());
            v["observed_ratio"] = match &ratio {
                Some(q) => {
                    let mut o = cx_json(q);
                    o["abs"] = json!(q.re.to_f64().hypot(q.im.to_f64()));
                    o
                }
                None => Value::Null,
            };
            v["precision_bits"] = json!(r.bits);
            json_text(&v)
        }
        PointFormat::Table => {
            let mut s = format!(
                "# {}, c = {}, z0 = {}, tol = {}\n\
                 converged: |x_k - p| < tol first at k = {iterations}\n\
                 p {}\n\
                 multiplier mu = {} {:+}i   |mu| = {:.6}   {}\n",
                describe(&p),
                args.c,
                args.z0,
                args.tol,
                point_text(&fp.point, digits),
                fp.multiplier.mu.re.to_sci(12),
                fp.multiplier.mu.im.to_f64(),
                fp.multiplier.abs,
                fp.multiplier.class.name()
            );
            if let Some(q) = &ratio {
                s += &format!(
                    "observed (x_k - p)/(x_k-1 - p) = {} {:+}i   |ratio| = {:.6}\n",
                    q.re.to_sci(12),
                    q.im.to_f64(),
                    q.re.to_f64().hypot(q.im.to_f64())
                );
            }
            s
        }
    };
    emit(&args.common, text)
}

fn cycle_json(c: &Cycle, digits: usize) -> Value {
    json!({
        "points": c.points.iter().map(|r| point_json(r, digits)).collect::<Vec<_>>(),
        "multiplier": mult_json(&c.multiplier),
        "multiplier_abs": c.multiplier.abs,
        "class": c.multiplier.class.name(),
    })
}

pub fn cycle(args: &CycleArgs) -> Result<()> {
    let p = args.common.scheme.params()?;
    check_out(&args.common)?;
    let digits = args.common.digits as usize;
    let q = args.period;
    let cycles = match &args.near {
        Some(g) => vec![points::cycle_near(&p, &args.c, q, g, digits)?],
        None => {
            let count = periodic_point_count(&p, q);
            if count > MAX_ALL_ROOTS as f64 {
                return Err(UsageError(format!(
                    "period {q} means F^q(x) = x has {count:.3e} solutions, more than the \
                     {MAX_ALL_ROOTS} that can be found at once: pass --near <point> to find one \
                     cycle by Newton"
                ))
                .into());
            }
            points::cycles(&p, &args.c, q, digits)?
        }
    };
    let text = match args.common.format {
        PointFormat::Json => {
            let mut v = header(&p, args.common.digits);
            v["c"] = json!(args.c.to_string());
            v["period"] = json!(q);
            v["cycles"] = cycles.iter().map(|c| cycle_json(c, digits)).collect();
            json_text(&v)
        }
        PointFormat::Table => {
            let mut s = format!(
                "# cycles of exact period {q} of F at c = {} ({}): {} found\n",
                args.c,
                describe(&p),
                cycles.len()
            );
            for (i, c) in cycles.iter().enumerate() {
                s += &format!(
                    "cycle {}: |mu| = {:.6e}  {}\n",
                    i + 1,
                    c.multiplier.abs,
                    c.multiplier.class.name()
                );
                for (k, r) in c.points.iter().enumerate() {
                    s += &format!("  x{k} {}\n", point_text(r, digits).replace('\n', "\n  "));
                }
            }
            s
        }
    };
    emit(&args.common, text)
}

/// The nucleus `jungck nucleus --key=value …` finds, with the options parsed by the command's
/// own parser (defaults, ranges, wording): the explorer's "zoom to the nearest nucleus".
/// Returns `c` to the requested digits, the cycle multiplier's modulus and its class.
pub fn nucleus_from_options(
    options: &[(String, String)],
) -> Result<(ComplexDecimal, f64, &'static str), UsageError> {
    let args: NucleusArgs = crate::args::parse_options("nucleus", options)?;
    let p = args.common.scheme.params()?;
    let digits = args.common.digits as usize;
    let nu = points::nucleus(&p, &args.z0, args.period, &args.near, digits)
        .map_err(|e| UsageError(e.to_string()))?;
    let (re, im) = nu
        .c
        .strings(digits)
        .ok_or_else(|| UsageError(format!("the nucleus is not certified to {digits} digits")))?;
    let part = |s: &str| crate::args::parse_decimal(s).map_err(UsageError);
    Ok((
        ComplexDecimal::new(part(&re)?, part(&im)?),
        nu.multiplier.abs,
        nu.multiplier.class.name(),
    ))
}

pub fn nucleus(args: &NucleusArgs) -> Result<()> {
    let p = args.common.scheme.params()?;
    check_out(&args.common)?;
    let digits = args.common.digits as usize;
    let nu = points::nucleus(&p, &args.z0, args.period, &args.near, digits)?;
    let text = match args.common.format {
        PointFormat::Json => {
            let mut v = header(&p, args.common.digits);
            v["z0"] = json!(args.z0.to_string());
            v["period"] = json!(args.period);
            v["c"] = point_json(&nu.c, digits);
            v["multiplier"] = mult_json(&nu.multiplier);
            v["multiplier_abs"] = json!(nu.multiplier.abs);
            v["class"] = json!(nu.multiplier.class.name());
            json_text(&v)
        }
        PointFormat::Table => format!(
            "# parameter c where the orbit of z0 = {} has exact period {} ({})\n\
             c {}\n\
             cycle multiplier |mu| = {:.6e}  {}\n",
            args.z0,
            args.period,
            describe(&p),
            point_text(&nu.c, digits),
            nu.multiplier.abs,
            nu.multiplier.class.name()
        ),
    };
    emit(&args.common, text)
}
