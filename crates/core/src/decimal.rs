//! Exact decimal numbers as the user typed them, and the complex-number syntax of the paper.
//!
//! Parameters are kept as validated decimal text until a number type is chosen, so that an MPFR
//! run at 10 000 bits sees every digit the user typed: converting through `f64` first would
//! silently cut a deep-zoom centre to 17 digits.

use std::cmp::Ordering;
use std::fmt;
use std::str::FromStr;

/// Largest accepted decimal exponent magnitude. MPFR's default exponent range covers about
/// ±3·10⁸ decimal orders; inputs beyond this bound would silently become 0 or ∞.
pub const MAX_DECIMAL_EXPONENT: i64 = 100_000_000;
/// Largest accepted number of significant digits in one number.
pub const MAX_DECIMAL_DIGITS: usize = 1_000_000;

/// Why a piece of text is not a number.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum NumberError {
    #[error("'{0}' is not a decimal number (expected e.g. 0.5, -1.5e-3, .25)")]
    NotDecimal(String),
    #[error(
        "'{0}' is not a complex number (expected a, bi, a+bi or a-bi, e.g. -0.3124999945+0.7942708667i)"
    )]
    NotComplex(String),
    #[error("the exponent of '{0}' is out of range (at most {MAX_DECIMAL_EXPONENT} in magnitude)")]
    ExponentRange(String),
    #[error("'{0}…' has more than {MAX_DECIMAL_DIGITS} significant digits")]
    TooManyDigits(String),
}

/// An exact decimal `±m·10^e`, kept normalised (no leading or trailing zeros in `m`).
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct Decimal {
    negative: bool,
    /// Significant digits, ASCII, no leading or trailing zeros; empty for zero.
    digits: String,
    exp: i64,
}

impl Decimal {
    pub fn zero() -> Self {
        Decimal {
            negative: false,
            digits: String::new(),
            exp: 0,
        }
    }

    pub fn one() -> Self {
        Decimal {
            negative: false,
            digits: "1".into(),
            exp: 0,
        }
    }

    /// The decimal closest to an `f64`'s shortest round-trip representation.
    pub fn from_f64(v: f64) -> Option<Self> {
        if !v.is_finite() {
            return None;
        }
        format!("{v:e}").parse().ok()
    }

    pub fn is_zero(&self) -> bool {
        self.digits.is_empty()
    }

    pub fn is_negative(&self) -> bool {
        self.negative && !self.is_zero()
    }

    /// Number of significant digits.
    pub fn significant_digits(&self) -> usize {
        self.digits.len()
    }

    /// Decimal order of magnitude: the value lies in `[10^o, 10^(o+1))` in absolute value.
    /// `None` for zero.
    pub fn order(&self) -> Option<i64> {
        (!self.is_zero()).then(|| self.exp + self.digits.len() as i64 - 1)
    }

    /// `m e x` text that every float parser here (Rust's, MPFR's) reads exactly.
    pub fn canonical(&self) -> String {
        if self.is_zero() {
            return "0".into();
        }
        format!(
            "{}{}e{}",
            if self.negative { "-" } else { "" },
            self.digits,
            self.exp
        )
    }

    /// The value rounded half away from zero to a multiple of `10^power` (for display: the
    /// digits a person would write, e.g. a view's centre to its pixel size).
    pub fn rounded_to(&self, power: i64) -> Decimal {
        let drop = power.saturating_sub(self.exp);
        if self.is_zero() || drop <= 0 {
            return self.clone();
        }
        let len = self.digits.len() as i64;
        if drop > len {
            return Decimal::zero();
        }
        let keep = (len - drop) as usize;
        let mut kept: Vec<u8> = self.digits.as_bytes()[..keep].to_vec();
        if self.digits.as_bytes()[keep] >= b'5' {
            increment_digits(&mut kept);
        }
        let text = String::from_utf8(kept).expect("ASCII digits");
        format!("{}{text}e{power}", if self.negative { "-" } else { "" })
            .parse()
            .unwrap_or_else(|_| Decimal::zero())
    }

    /// The value rounded to `digits` significant digits (see [`Decimal::rounded_to`]).
    pub fn rounded_significant(&self, digits: usize) -> Decimal {
        match self.order() {
            Some(o) => self.rounded_to(o.saturating_sub(digits.max(1) as i64 - 1)),
            None => Decimal::zero(),
        }
    }

    pub fn neg(&self) -> Self {
        let mut d = self.clone();
        d.negative = !d.negative && !d.is_zero();
        d
    }

    /// Exact comparison of absolute values.
    fn cmp_abs(&self, other: &Self) -> Ordering {
        match (self.order(), other.order()) {
            (None, None) => Ordering::Equal,
            (None, Some(_)) => Ordering::Less,
            (Some(_), None) => Ordering::Greater,
            (Some(a), Some(b)) if a != b => a.cmp(&b),
            // Same order: compare digit strings left-aligned (shorter = trailing zeros).
            _ => self.digits.as_bytes().cmp(other.digits.as_bytes()),
        }
    }
}

impl Ord for Decimal {
    fn cmp(&self, other: &Self) -> Ordering {
        match (self.is_negative(), other.is_negative()) {
            (false, true) => Ordering::Greater,
            (true, false) => Ordering::Less,
            (false, false) => self.cmp_abs(other),
            (true, true) => other.cmp_abs(self),
        }
    }
}

impl PartialOrd for Decimal {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl fmt::Display for Decimal {
    /// Plain positional notation when it is short, scientific otherwise.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.is_zero() {
            return f.write_str("0");
        }
        let sign = if self.negative { "-" } else { "" };
        let len = self.digits.len() as i64;
        let point = len + self.exp; // digits before the decimal point
        if self.exp >= 0 && point <= 21 {
            write!(f, "{sign}{}{}", self.digits, "0".repeat(self.exp as usize))
        } else if point > 0 && self.exp < 0 {
            let (a, b) = self.digits.split_at(point as usize);
            write!(f, "{sign}{a}.{b}")
        } else if point <= 0 && point > -6 {
            write!(
                f,
                "{sign}0.{}{}",
                "0".repeat((-point) as usize),
                self.digits
            )
        } else {
            let (a, b) = self.digits.split_at(1);
            let dot = if b.is_empty() { "" } else { "." };
            write!(f, "{sign}{a}{dot}{b}e{}", point - 1)
        }
    }
}

impl FromStr for Decimal {
    type Err = NumberError;

    /// `[+-] (digits [. [digits]] | . digits) [(e|E) [+-] digits]`, nothing else: no `inf`,
    /// `nan`, hex or digit separators, because a pasted coordinate with any of those is a mistake.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = || NumberError::NotDecimal(text.to_string());
        let b = text.as_bytes();
        let mut i = 0;
        let mut negative = false;
        if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
            negative = b[i] == b'-';
            i += 1;
        }
        let int_start = i;
        while i < b.len() && b[i].is_ascii_digit() {
            i += 1;
        }
        let int_part = &text[int_start..i];
        let mut frac_part = "";
        if i < b.len() && b[i] == b'.' {
            i += 1;
            let s = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            frac_part = &text[s..i];
        }
        if int_part.is_empty() && frac_part.is_empty() {
            return Err(bad());
        }
        let mut exp: i64 = 0;
        if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
            i += 1;
            let mut eneg = false;
            if i < b.len() && (b[i] == b'+' || b[i] == b'-') {
                eneg = b[i] == b'-';
                i += 1;
            }
            let s = i;
            while i < b.len() && b[i].is_ascii_digit() {
                i += 1;
            }
            if s == i {
                return Err(bad());
            }
            let e = &text[s..i];
            let e = e.trim_start_matches('0');
            if e.len() > 12 {
                return Err(NumberError::ExponentRange(text.to_string()));
            }
            exp = if e.is_empty() {
                0
            } else {
                e.parse().map_err(|_| bad())?
            };
            if eneg {
                exp = -exp;
            }
        }
        if i != b.len() {
            return Err(bad());
        }
        let mut digits = String::with_capacity(int_part.len() + frac_part.len());
        digits.push_str(int_part);
        digits.push_str(frac_part);
        let exp = exp - frac_part.len() as i64;
        let lead = digits.len() - digits.trim_start_matches('0').len();
        digits.drain(..lead);
        let trimmed = digits.trim_end_matches('0').len();
        let exp = exp + (digits.len() - trimmed) as i64;
        digits.truncate(trimmed);
        if digits.len() > MAX_DECIMAL_DIGITS {
            return Err(NumberError::TooManyDigits(text.chars().take(40).collect()));
        }
        let d = Decimal {
            negative: negative && !digits.is_empty(),
            exp: if digits.is_empty() { 0 } else { exp },
            digits,
        };
        if let Some(o) = d.order()
            && (o.abs() > MAX_DECIMAL_EXPONENT || d.exp.abs() > MAX_DECIMAL_EXPONENT)
        {
            return Err(NumberError::ExponentRange(text.to_string()));
        }
        Ok(d)
    }
}

/// An exact complex number `re + im·i` in the paper's notation.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct ComplexDecimal {
    pub re: Decimal,
    pub im: Decimal,
}

impl ComplexDecimal {
    pub fn new(re: Decimal, im: Decimal) -> Self {
        ComplexDecimal { re, im }
    }

    pub fn zero() -> Self {
        Self::new(Decimal::zero(), Decimal::zero())
    }

    pub fn real(re: Decimal) -> Self {
        Self::new(re, Decimal::zero())
    }

    pub fn is_zero(&self) -> bool {
        self.re.is_zero() && self.im.is_zero()
    }

    /// Both parts rounded to a multiple of `10^power` ([`Decimal::rounded_to`]).
    pub fn rounded_to(&self, power: i64) -> Self {
        Self::new(self.re.rounded_to(power), self.im.rounded_to(power))
    }

    /// Decimal order of magnitude of the larger part (`|z|` lies within a factor of 15 of
    /// `10^order`); `None` for zero. Exact for any exponent, unlike [`Self::abs_f64`].
    pub fn order(&self) -> Option<i64> {
        self.re.order().max(self.im.order())
    }

    /// Magnitude estimate in `f64` (exact enough for choosing radii and precisions).
    pub fn abs_f64(&self) -> f64 {
        use crate::real::Real;
        f64::from_decimal(&self.re, &()).hypot(f64::from_decimal(&self.im, &()))
    }
}

impl fmt::Display for ComplexDecimal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.re.is_zero(), self.im.is_zero()) {
            (_, true) => write!(f, "{}", self.re),
            (true, false) => write!(f, "{}i", self.im),
            (false, false) => {
                let sign = if self.im.is_negative() { "" } else { "+" };
                write!(f, "{}{sign}{}i", self.re, self.im)
            }
        }
    }
}

impl FromStr for ComplexDecimal {
    type Err = NumberError;

    /// `a`, `bi`, `a+bi`, `a-bi`, `i`, `-i`, `a+i`; white space is ignored. The imaginary part
    /// must carry its `i`: `1+2` is rejected rather than guessed at.
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let s: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        let bad = || NumberError::NotComplex(text.to_string());
        if s.is_empty() {
            return Err(bad());
        }
        // The split is the last sign that is not at the start and not part of an exponent.
        let b = s.as_bytes();
        let split = (1..b.len())
            .rev()
            .find(|&j| (b[j] == b'+' || b[j] == b'-') && !matches!(b[j - 1], b'e' | b'E'));
        let imag_text = |t: &str| -> Result<Decimal, NumberError> {
            match t {
                "" | "+" => Ok(Decimal::one()),
                "-" => Ok(Decimal::one().neg()),
                _ => t.parse().map_err(|e| match e {
                    NumberError::NotDecimal(_) => bad(),
                    other => other,
                }),
            }
        };
        let real_text = |t: &str| -> Result<Decimal, NumberError> {
            t.parse().map_err(|e| match e {
                NumberError::NotDecimal(_) => bad(),
                other => other,
            })
        };
        if let Some(body) = s.strip_suffix(['i', 'I']) {
            match split {
                Some(j) if j < body.len() => Ok(ComplexDecimal::new(
                    real_text(&body[..j])?,
                    imag_text(&body[j..])?,
                )),
                _ => Ok(ComplexDecimal::new(Decimal::zero(), imag_text(body)?)),
            }
        } else {
            if split.is_some() {
                return Err(bad());
            }
            Ok(ComplexDecimal::real(real_text(&s)?))
        }
    }
}

/// Brings scientific notation from any formatter (Rust's `{:e}`, MPFR's) to one shape:
/// `[-]d[.ddd]e[-]x`, no `+` in the exponent, no leading zeros in it.
pub fn normalize_sci(s: &str) -> String {
    let (mant, exp) = match s.find(['e', 'E', '@']) {
        Some(p) => (&s[..p], &s[p + 1..]),
        None => (s, "0"),
    };
    let (eneg, edigits) = match exp.as_bytes().first() {
        Some(b'-') => (true, &exp[1..]),
        Some(b'+') => (false, &exp[1..]),
        _ => (false, exp),
    };
    let e: i64 = edigits.parse().unwrap_or(0);
    let e = if eneg { -e } else { e };
    // MPFR prints at most one digit before the point already; but be defensive about
    // mantissas such as "12.5" from other sources.
    let (neg, m) = match mant.strip_prefix('-') {
        Some(r) => ("-", r),
        None => ("", mant),
    };
    let (ip, fp) = m.split_once('.').unwrap_or((m, ""));
    if ip.len() <= 1 {
        return format!("{neg}{m}e{e}");
    }
    let shift = ip.len() as i64 - 1;
    format!("{neg}{}.{}{fp}e{}", &ip[..1], &ip[1..], e + shift)
}

/// `|v|` of a scientific string, written in fixed point with exactly `decimals` decimals,
/// truncated (not rounded) — the way the paper's tables print their values.
///
/// The input must carry more significant digits than are kept, otherwise the truncation is
/// meaningless; callers pass strings with the full precision of the number type.
pub fn truncate_abs_fixed(sci: &str, decimals: usize) -> String {
    let s = normalize_sci(sci);
    let s = s.trim_start_matches('-');
    let (mant, exp) = s.split_once('e').unwrap_or((s, "0"));
    let e: i64 = exp.parse().unwrap_or(0);
    let digits: String = mant.chars().filter(|c| c.is_ascii_digit()).collect();
    // value = 0.digits × 10^(e+1)
    let point = e + 1;
    let (int_part, frac_part): (String, String) = if point <= 0 {
        ("0".into(), "0".repeat((-point) as usize) + &digits)
    } else if (point as usize) >= digits.len() {
        (
            digits.clone() + &"0".repeat(point as usize - digits.len()),
            String::new(),
        )
    } else {
        (
            digits[..point as usize].to_string(),
            digits[point as usize..].to_string(),
        )
    };
    let int_part = {
        let t = int_part.trim_start_matches('0');
        if t.is_empty() {
            "0".to_string()
        } else {
            t.to_string()
        }
    };
    let mut frac: String = frac_part.chars().take(decimals).collect();
    while frac.len() < decimals {
        frac.push('0');
    }
    if decimals == 0 {
        int_part
    } else {
        format!("{int_part}.{frac}")
    }
}

/// Adds one unit in the last place to ASCII decimal digits, carrying (`999` becomes `1000`).
fn increment_digits(digits: &mut Vec<u8>) {
    for d in digits.iter_mut().rev() {
        if *d == b'9' {
            *d = b'0';
        } else {
            *d += 1;
            return;
        }
    }
    digits.insert(0, b'1');
}

/// `|v|` of a scientific string in fixed point with `decimals` decimals, rounded half-up.
///
/// The string should carry all the digits of its number type: then a tie (a 5 followed only by
/// zeros) is a true tie and half-up is well defined.
pub fn round_abs_fixed(sci: &str, decimals: usize) -> String {
    let long = truncate_abs_fixed(sci, decimals + 1);
    let (int_part, frac) = long.split_once('.').unwrap_or((&long, ""));
    let mut digits: Vec<u8> = int_part.bytes().chain(frac.bytes()).collect();
    let round_up = digits.pop().is_some_and(|d| d >= b'5');
    if round_up {
        increment_digits(&mut digits);
    }
    let s = String::from_utf8(digits).expect("ASCII digits");
    let split = s.len() - decimals;
    if decimals == 0 {
        s
    } else {
        format!("{}.{}", &s[..split], &s[split..])
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn rounding_for_display_keeps_the_digits_a_person_writes() {
        let d = |s: &str| s.parse::<super::Decimal>().unwrap();
        let r = |s: &str, p: i64| d(s).rounded_to(p).to_string();
        assert_eq!(r("-0.8290000000000001", -3), "-0.829");
        assert_eq!(r("1.9260000000000002", -3), "1.926");
        assert_eq!(r("0.9996", -3), "1");
        assert_eq!(r("-0.9996", -3), "-1");
        assert_eq!(r("0.0004", -3), "0");
        assert_eq!(r("0.0005", -3), "0.001");
        assert_eq!(r("123.45", 1), "120");
        assert_eq!(r("2e-14", -17), "2e-14");
        assert_eq!(r("0", -3), "0");
        assert_eq!(d("1.92549").rounded_significant(4).to_string(), "1.925");
        assert_eq!(d("9.9999e-30").rounded_significant(3).to_string(), "1e-29");
    }

    use super::*;

    fn d(s: &str) -> Decimal {
        s.parse().unwrap()
    }

    #[test]
    fn decimals_parse_and_normalise() {
        assert_eq!(d("0.5").canonical(), "5e-1");
        assert_eq!(d("-1.5e-3").canonical(), "-15e-4");
        assert_eq!(d(".25").canonical(), "25e-2");
        assert_eq!(d("100").canonical(), "1e2");
        assert_eq!(d("-0.000").canonical(), "0");
        assert_eq!(d("+7.").canonical(), "7e0");
        assert_eq!(d("2E+40").canonical(), "2e40");
        for bad in [
            "", "-", ".", "e5", "1e", "1e+", "abc", "1.2.3", "inf", "nan", "0x10", "1_000", "1 ",
        ] {
            assert!(
                bad.parse::<Decimal>().is_err(),
                "{bad:?} should be rejected"
            );
        }
        assert!(matches!(
            "1e999999999999".parse::<Decimal>(),
            Err(NumberError::ExponentRange(_))
        ));
    }

    #[test]
    fn decimal_comparison_is_exact() {
        assert!(d("1.0000000000000000000001") > Decimal::one());
        assert!(d("0.99999999999999999999999") < Decimal::one());
        assert_eq!(d("1.000").cmp(&Decimal::one()), Ordering::Equal);
        assert!(d("-0.1") < Decimal::zero());
        assert!(d("-2") < d("-1.5"));
        assert!(d("1e-400") > Decimal::zero());
        assert!(d("10") > d("9.99"));
    }

    #[test]
    fn decimal_display_round_trips() {
        for s in ["0.5", "-1.5e-30", "123", "0.001", "12.75", "1e30", "-7"] {
            let v = d(s);
            assert_eq!(v.to_string().parse::<Decimal>().unwrap(), v, "{s}");
        }
        assert_eq!(d("0.1").to_string(), "0.1");
        assert_eq!(d("1.5e-3").to_string(), "0.0015");
    }

    #[test]
    fn complex_numbers_in_the_papers_notation() {
        let c = |s: &str| s.parse::<ComplexDecimal>().unwrap();
        assert_eq!(c("0.1"), ComplexDecimal::real(d("0.1")));
        assert_eq!(c("2i"), ComplexDecimal::new(Decimal::zero(), d("2")));
        assert_eq!(c("-0.3124999945+0.7942708667i").re, d("-0.3124999945"));
        assert_eq!(c("-0.3124999945+0.7942708667i").im, d("0.7942708667"));
        assert_eq!(c("0.275-1.625i").im, d("-1.625"));
        assert_eq!(c("-1.5e-3+2e-40i").im, d("2e-40"));
        assert_eq!(c("1e-3-2E+4i").im, d("-2e4"));
        assert_eq!(c("i").im, Decimal::one());
        assert_eq!(c("-i").im, Decimal::one().neg());
        assert_eq!(c("3-i").im, Decimal::one().neg());
        assert_eq!(c(" 1 + 2i ").im, d("2"));
        for bad in [
            "1+2", "abc", "", "1+2j", "1++2i", "i1", "--1", "1+2i+3i", "1e-i",
        ] {
            assert!(
                bad.parse::<ComplexDecimal>().is_err(),
                "{bad:?} should be rejected"
            );
        }
    }

    #[test]
    fn truncation_matches_the_papers_printing() {
        assert_eq!(truncate_abs_fixed("-3.124999945e-1", 4), "0.3124");
        assert_eq!(truncate_abs_fixed("1.12699999e-1", 4), "0.1126");
        assert_eq!(truncate_abs_fixed("1.10625e0", 5), "1.10625");
        assert_eq!(truncate_abs_fixed("6.25e-3", 4), "0.0062");
        assert_eq!(truncate_abs_fixed("1.5e1", 2), "15.00");
        assert_eq!(truncate_abs_fixed("0e0", 3), "0.000");
        assert_eq!(round_abs_fixed("1.015989e-1", 5), "0.10160");
        assert_eq!(round_abs_fixed("-9.99996e-1", 5), "1.00000");
        assert_eq!(round_abs_fixed("1.2344e0", 3), "1.234");
        assert_eq!(round_abs_fixed("9.5e0", 0), "10");
    }

    #[test]
    fn scientific_notation_is_normalised() {
        assert_eq!(normalize_sci("1.5e+03"), "1.5e3");
        assert_eq!(normalize_sci("-2.0e-007"), "-2.0e-7");
        assert_eq!(normalize_sci("12.5e1"), "1.25e2");
        assert_eq!(normalize_sci("3.0"), "3.0e0");
    }
}

/// Property tests and fuzzing of the number parser (run long with
/// `PROPTEST_CASES=2000000 cargo test --release -p jungck-core fuzz_`; see docs/testing.md).
#[cfg(test)]
mod fuzz {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn fuzz_any_text_parses_or_errors(s in "\\PC{0,80}") {
            let _ = s.parse::<Decimal>();
            let _ = s.parse::<ComplexDecimal>();
        }

        #[test]
        fn fuzz_number_like_text(s in "[ +-]{0,2}[0-9]{0,25}(\\.[0-9]{0,25})?([eE][+-]?[0-9]{0,12})?[ij]?") {
            let _ = s.parse::<Decimal>();
            let _ = s.parse::<ComplexDecimal>();
        }

        #[test]
        fn decimals_round_trip_through_their_display(
            m in "[+-]?[0-9]{1,30}(\\.[0-9]{1,30})?",
            e in -400i32..400,
        ) {
            let s = format!("{m}e{e}");
            let d: Decimal = s.parse().unwrap();
            let back: Decimal = d.to_string().parse().unwrap();
            prop_assert_eq!(d.cmp(&back), std::cmp::Ordering::Equal);
            // f64 rounding of the exact decimal agrees with Rust's own parser.
            let ours = <f64 as crate::real::Real>::from_decimal(&d, &());
            let std: f64 = s.parse().unwrap();
            prop_assert_eq!(ours, std);
        }

        #[test]
        fn complex_literals_round_trip(a in -1e6f64..1e6, b in -1e6f64..1e6) {
            let z: ComplexDecimal = format!("{a}{b:+}i").parse().unwrap();
            let back: ComplexDecimal = z.to_string().parse().unwrap();
            prop_assert_eq!(z.re.cmp(&back.re), std::cmp::Ordering::Equal);
            prop_assert_eq!(z.im.cmp(&back.im), std::cmp::Ordering::Equal);
        }
    }
}
