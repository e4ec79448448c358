//! Command-line arguments shared by the subcommands, with value parsers that call the one
//! validation layer in `jungck-core` so that every command refuses the same inputs in the same
//! words.

use clap::{Args, ValueEnum};
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::params::{
    ParamError, SchemeKind, SchemeParams, check_degree, check_weight, jungck_s_is_identity,
};
use jungck_core::real::{bits_for_digits, digits_for_bits};
use jungck_mpfr::{MAX_PRECISION, MIN_PRECISION, check_precision};
use jungck_render::Destination;
use std::path::Path;

/// A request that cannot be carried out as given (exit code 2, like clap's own errors).
#[derive(Debug, thiserror::Error)]
#[error("{0}")]
pub struct UsageError(pub String);

impl From<ParamError> for UsageError {
    fn from(e: ParamError) -> Self {
        UsageError(e.to_string())
    }
}

/// A clap error as one line without clap's `error: ` prefix: what was wrong and what is
/// allowed (the usage hint clap appends is available through --help). A first line that ends
/// in ':' lists its subject on the indented lines below ("required arguments were not
/// provided:"); those join it.
pub fn clap_message(e: &clap::Error) -> String {
    let text = e.render().to_string();
    let mut lines = text.lines();
    let first = lines.next().unwrap_or("invalid arguments");
    let mut first = first.strip_prefix("error: ").unwrap_or(first).to_string();
    if first.ends_with(':') {
        let items: Vec<&str> = lines
            .take_while(|l| l.starts_with(' '))
            .map(str::trim)
            .collect();
        first = format!("{first} {}", items.join(", "));
    }
    first
}

/// `A`'s options as `jungck <name> --key=value …` would parse them: the same defaults, ranges
/// and wording, for requests that do not come from a command line (the server's).
pub fn parse_options<A: clap::Args + clap::FromArgMatches>(
    name: &'static str,
    options: &[(String, String)],
) -> Result<A, UsageError> {
    let argv =
        std::iter::once(name.to_string()).chain(options.iter().map(|(k, v)| format!("--{k}={v}")));
    let usage = |e: clap::Error| UsageError(clap_message(&e));
    let m = A::augment_args(clap::Command::new(name))
        .try_get_matches_from(argv)
        .map_err(usage)?;
    A::from_arg_matches(&m).map_err(usage)
}

/// Largest number of iterations of one orbit.
pub const MAX_ITERATIONS: u64 = 100_000_000;
/// Largest `--digits`.
pub const MAX_DIGITS: u32 = 1_000_000;

pub fn parse_complex(s: &str) -> Result<ComplexDecimal, String> {
    s.parse()
        .map_err(|e: jungck_core::NumberError| e.to_string())
}

pub fn parse_decimal(s: &str) -> Result<Decimal, String> {
    s.parse()
        .map_err(|e: jungck_core::NumberError| e.to_string())
}

fn weight(name: &'static str, s: &str) -> Result<Decimal, String> {
    let d = parse_decimal(s)?;
    check_weight(name, &d).map_err(|e| e.allowed)?;
    Ok(d)
}

pub fn parse_alpha(s: &str) -> Result<Decimal, String> {
    weight("alpha", s)
}
pub fn parse_beta(s: &str) -> Result<Decimal, String> {
    weight("beta", s)
}
pub fn parse_gamma(s: &str) -> Result<Decimal, String> {
    weight("gamma", s)
}

pub fn parse_degree(s: &str) -> Result<u32, String> {
    let allowed = || check_degree(0).err().map(|e| e.allowed).unwrap_or_default();
    let n: u32 = s.trim().parse().map_err(|_| allowed())?;
    check_degree(n).map_err(|e| e.allowed)?;
    Ok(n)
}

pub fn parse_scheme(s: &str) -> Result<SchemeKind, String> {
    s.parse().map_err(|e: ParamError| e.allowed)
}

/// A whole number in `lo..=hi`; the error says "must be a whole number{unit} from lo to hi"
/// (`unit` such as " of pixels", or empty).
pub fn parse_whole(s: &str, lo: u64, hi: u64, unit: &str) -> Result<u64, String> {
    let msg = || format!("must be a whole number{unit} from {lo} to {hi}");
    let v: u64 = s.trim().parse().map_err(|_| msg())?;
    if !(lo..=hi).contains(&v) {
        return Err(msg());
    }
    Ok(v)
}

/// What a command prints on standard output when no file is named, as a path of
/// [`check_outputs`]: a `-` output beside it would interleave with it.
pub fn printed() -> &'static Path {
    Path::new(jungck_render::STDOUT_PATH)
}

/// Refuses, before any work, what the outputs of one command cannot do: a path that cannot be
/// written (see [`jungck_render::check_writable`]), two outputs that name the same file (after
/// links, `.` and `..`), and two outputs on standard output (`-`, or what a command prints
/// there). `outputs` pairs each path with the option that names it, for the message. Returns
/// where each output goes, in order.
pub fn check_outputs(outputs: &[(&str, &Path)]) -> Result<Vec<Destination>, UsageError> {
    let mut dests: Vec<Destination> = Vec::with_capacity(outputs.len());
    for (i, &(flag, path)) in outputs.iter().enumerate() {
        let d = jungck_render::check_writable(path).map_err(|e| UsageError(e.to_string()))?;
        if let Some(j) = dests.iter().position(|o| o.identity() == d.identity()) {
            let other = outputs[j].0;
            return Err(UsageError(if d == Destination::Stdout {
                format!(
                    "{other} and {flag} both go to standard output (-): only one output can; \
                     name a file for the other"
                )
            } else {
                format!(
                    "{other} and {flag} both write {}: give each output its own file",
                    outputs[i].1.display()
                )
            }));
        }
        dests.push(d);
    }
    Ok(dests)
}

pub fn parse_iterations(s: &str) -> Result<usize, String> {
    parse_whole(s, 0, MAX_ITERATIONS, "").map(|v| v as usize)
}

pub fn parse_positive(s: &str) -> Result<Decimal, String> {
    let d = parse_decimal(s)?;
    if d <= Decimal::zero() {
        return Err("must be a positive number".into());
    }
    Ok(d)
}

pub fn parse_precision(s: &str) -> Result<u32, String> {
    let v = parse_whole(
        s,
        u64::from(MIN_PRECISION),
        u64::from(MAX_PRECISION),
        " of bits",
    )?;
    Ok(check_precision(v).expect("in range"))
}

/// An image side: 1 to [`jungck_render::view::MAX_SIDE`] pixels.
pub fn parse_side(s: &str) -> Result<u32, String> {
    let max = jungck_render::view::MAX_SIDE;
    parse_whole(s, 1, u64::from(max), " of pixels").map(|v| v as u32)
}

/// The largest count of a render, or the steps after which a convergence study gives up: 1 to
/// `u32::MAX − 1` (a render's count `max_iter` means "did not escape").
pub fn parse_max_iter(s: &str) -> Result<u32, String> {
    parse_whole(s, 1, u64::from(u32::MAX - 1), "").map(|v| v as u32)
}

pub fn parse_digits(s: &str) -> Result<u32, String> {
    parse_whole(s, 1, u64::from(MAX_DIGITS), " of decimal digits").map(|v| v as u32)
}

/// The scheme and its parameters.
#[derive(Args, Debug, Clone)]
pub struct SchemeArgs {
    /// Iteration scheme: picard, mann, ishikawa, jungck-ishikawa, noor, s, sp, cr, picard-mann,
    /// picard-ishikawa.
    #[arg(long, default_value = "jungck-ishikawa", value_parser = parse_scheme)]
    pub scheme: SchemeKind,
    /// Degree n of T(z) = z^n + c.
    #[arg(long, default_value = "2", value_parser = parse_degree, allow_hyphen_values = true)]
    pub n: u32,
    /// Weight α of the outer step (Mann's only weight), 0 < α ≤ 1.
    #[arg(long, default_value = "0.5", value_parser = parse_alpha, allow_hyphen_values = true)]
    pub alpha: Decimal,
    /// Weight β of the inner step, 0 < β ≤ 1.
    #[arg(long, default_value = "0.5", value_parser = parse_beta, allow_hyphen_values = true)]
    pub beta: Decimal,
    /// Weight γ of the innermost step of three-step schemes (noor, sp, cr), 0 < γ ≤ 1.
    #[arg(long, default_value = "0.5", value_parser = parse_gamma, allow_hyphen_values = true)]
    pub gamma: Decimal,
    /// Slope s of the Jungck map S z = s·z + t (jungck-ishikawa only), s ≠ 0.
    #[arg(long = "jungck-s", default_value = "1", value_parser = parse_complex, allow_hyphen_values = true)]
    pub s: ComplexDecimal,
    /// Shift t of the Jungck map S z = s·z + t (jungck-ishikawa only).
    #[arg(long = "jungck-t", default_value = "0", value_parser = parse_complex, allow_hyphen_values = true)]
    pub t: ComplexDecimal,
}

impl SchemeArgs {
    pub fn params(&self) -> Result<SchemeParams, UsageError> {
        let p = SchemeParams::new(
            self.scheme,
            self.n,
            self.alpha.clone(),
            self.beta.clone(),
            self.gamma.clone(),
        )?;
        if self.scheme != SchemeKind::JungckIshikawa && !jungck_s_is_identity(&self.s, &self.t) {
            return Err(UsageError(format!(
                "--jungck-s and --jungck-t apply only to --scheme jungck-ishikawa, not {}",
                self.scheme
            )));
        }
        Ok(p.with_jungck_s(self.s.clone(), self.t.clone())?)
    }
}

/// Which number type carries the computation.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum NumberTypeArg {
    /// f64 at 53 bits, MPFR at any other precision.
    Auto,
    F32,
    F64,
    Mpfr,
}

/// A resolved number type.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NumberType {
    F32,
    F64,
    Mpfr(u32),
}

impl NumberType {
    pub fn bits(self) -> u32 {
        match self {
            NumberType::F32 => 24,
            NumberType::F64 => 53,
            NumberType::Mpfr(b) => b,
        }
    }
}

/// Working precision.
#[derive(Args, Debug, Clone)]
pub struct PrecisionArgs {
    /// Working precision in bits (default 53 = f64; any other value uses MPFR).
    #[arg(long, value_parser = parse_precision, conflicts_with = "digits", allow_hyphen_values = true)]
    pub precision: Option<u32>,
    /// Significant decimal digits to compute and print (uses MPFR with guard bits).
    #[arg(long, value_parser = parse_digits, allow_hyphen_values = true)]
    pub digits: Option<u32>,
    /// Number type: auto picks f64 at 53 bits and MPFR otherwise.
    #[arg(long, value_enum, default_value_t = NumberTypeArg::Auto)]
    pub number_type: NumberTypeArg,
}

/// Guard bits added to `--digits` so that the printed digits are not the last, noisy ones.
pub const GUARD_BITS: u32 = 16;

impl PrecisionArgs {
    /// The number type and the number of significant digits to print.
    pub fn resolve(&self) -> Result<(NumberType, usize), UsageError> {
        let bits = match (self.precision, self.digits) {
            (Some(p), _) => Some(p),
            (None, Some(d)) => Some(bits_for_digits(d) + GUARD_BITS),
            (None, None) => None,
        };
        let fixed = |t: &str, own: u32| {
            UsageError(format!(
                "--number-type {t} has a fixed precision of {own} bits; drop --precision/--digits \
                 or use --number-type mpfr"
            ))
        };
        let nt = match self.number_type {
            NumberTypeArg::F32 if bits.is_none_or(|b| b == 24) => NumberType::F32,
            NumberTypeArg::F32 => return Err(fixed("f32", 24)),
            NumberTypeArg::F64 if bits.is_none_or(|b| b == 53) => NumberType::F64,
            NumberTypeArg::F64 => return Err(fixed("f64", 53)),
            NumberTypeArg::Mpfr => NumberType::Mpfr(bits.unwrap_or(53)),
            NumberTypeArg::Auto => match bits {
                Some(b) if b != 53 || self.digits.is_some() => NumberType::Mpfr(b),
                _ => NumberType::F64,
            },
        };
        let digits = match self.digits {
            Some(d) => d as usize,
            None => digits_for_bits(nt.bits()),
        };
        Ok((nt, digits))
    }
}

/// Output formats of the reporting commands.
#[derive(Clone, Copy, Debug, PartialEq, Eq, ValueEnum)]
pub enum Format {
    Table,
    Csv,
    Json,
}
