//! Validated parameters of a scheme: the one place where ranges are checked, so that every
//! command and every number type rejects the same inputs with the same words.

use crate::decimal::{ComplexDecimal, Decimal};
use std::fmt;
use std::str::FromStr;

/// Largest supported degree of `T(z) = z^n + c`. One scheme step has degree up to n³ in x; past
/// this the images are all escape and the precision needed is absurd.
pub const MAX_DEGREE: u32 = 64;

/// A parameter that is outside what the mathematics or the implementation allows.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid {name} = {value}: {allowed}")]
pub struct ParamError {
    /// The parameter's name as the user sees it (`alpha`, `n`, …).
    pub name: &'static str,
    pub value: String,
    /// What is allowed, in words.
    pub allowed: String,
}

impl ParamError {
    pub fn new(name: &'static str, value: impl fmt::Display, allowed: impl Into<String>) -> Self {
        ParamError {
            name,
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// The iteration schemes of fixed-point theory that jungck implements (see `docs/math.md`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum SchemeKind {
    Picard,
    Mann,
    Ishikawa,
    JungckIshikawa,
    Noor,
    /// Agarwal–O'Regan–Sahu's S-iteration.
    S,
    /// Phuengrattana–Suantai.
    Sp,
    /// Chugh–Kumar–Kumar.
    Cr,
    PicardMann,
    PicardIshikawa,
}

impl SchemeKind {
    pub const ALL: [SchemeKind; 10] = [
        SchemeKind::Picard,
        SchemeKind::Mann,
        SchemeKind::Ishikawa,
        SchemeKind::JungckIshikawa,
        SchemeKind::Noor,
        SchemeKind::S,
        SchemeKind::Sp,
        SchemeKind::Cr,
        SchemeKind::PicardMann,
        SchemeKind::PicardIshikawa,
    ];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            SchemeKind::Picard => "picard",
            SchemeKind::Mann => "mann",
            SchemeKind::Ishikawa => "ishikawa",
            SchemeKind::JungckIshikawa => "jungck-ishikawa",
            SchemeKind::Noor => "noor",
            SchemeKind::S => "s",
            SchemeKind::Sp => "sp",
            SchemeKind::Cr => "cr",
            SchemeKind::PicardMann => "picard-mann",
            SchemeKind::PicardIshikawa => "picard-ishikawa",
        }
    }

    /// Which of α, β, γ the scheme uses.
    pub fn uses(self) -> (bool, bool, bool) {
        match self {
            SchemeKind::Picard => (false, false, false),
            SchemeKind::Mann | SchemeKind::PicardMann => (true, false, false),
            SchemeKind::Ishikawa
            | SchemeKind::JungckIshikawa
            | SchemeKind::S
            | SchemeKind::PicardIshikawa => (true, true, false),
            SchemeKind::Noor | SchemeKind::Sp | SchemeKind::Cr => (true, true, true),
        }
    }
}

impl fmt::Display for SchemeKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for SchemeKind {
    type Err = ParamError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        SchemeKind::ALL
            .into_iter()
            .find(|k| k.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                let names: Vec<_> = SchemeKind::ALL.iter().map(|k| k.name()).collect();
                ParamError::new("scheme", s, format!("must be one of {}", names.join(", ")))
            })
    }
}

/// Checks `0 < w ≤ 1` exactly on the decimal (so `1.0000000000000000001` is refused even though
/// it rounds to 1 in `f64`).
pub fn check_weight(name: &'static str, w: &Decimal) -> Result<(), ParamError> {
    if w <= &Decimal::zero() || w > &Decimal::one() {
        return Err(ParamError::new(
            name,
            w,
            format!("must satisfy 0 < {name} <= 1"),
        ));
    }
    Ok(())
}

/// Checks `2 ≤ n ≤ MAX_DEGREE`.
pub fn check_degree(n: u32) -> Result<(), ParamError> {
    if !(2..=MAX_DEGREE).contains(&n) {
        return Err(ParamError::new(
            "n",
            n,
            format!("must be an integer with 2 <= n <= {MAX_DEGREE}"),
        ));
    }
    Ok(())
}

/// Whether `S z = s·z + t` is the identity map.
pub fn jungck_s_is_identity(s: &ComplexDecimal, t: &ComplexDecimal) -> bool {
    *s == ComplexDecimal::real(Decimal::one()) && t.is_zero()
}

/// Everything that defines the map `F` whose orbits we study, except `c` (which is the pixel of
/// a Mandelbrot image) and the starting point.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct SchemeParams {
    pub kind: SchemeKind,
    /// Degree of `T(z) = z^n + c`.
    pub n: u32,
    pub alpha: Decimal,
    pub beta: Decimal,
    pub gamma: Decimal,
    /// `S z = s·z + t` of the Jungck scheme; identity by default. Ignored by other schemes.
    pub s: ComplexDecimal,
    pub t: ComplexDecimal,
}

impl SchemeParams {
    /// Validated parameters. Weights a scheme does not use are still range-checked, so that a
    /// typo is never silently ignored.
    pub fn new(
        kind: SchemeKind,
        n: u32,
        alpha: Decimal,
        beta: Decimal,
        gamma: Decimal,
    ) -> Result<Self, ParamError> {
        check_degree(n)?;
        check_weight("alpha", &alpha)?;
        check_weight("beta", &beta)?;
        check_weight("gamma", &gamma)?;
        Ok(SchemeParams {
            kind,
            n,
            alpha,
            beta,
            gamma,
            s: ComplexDecimal::real(Decimal::one()),
            t: ComplexDecimal::zero(),
        })
    }

    /// The paper's scheme with the given weights (γ unused, `S` the identity).
    pub fn jungck_ishikawa(n: u32, alpha: &str, beta: &str) -> Result<Self, ParamError> {
        let p = |name: &'static str, v: &str| {
            v.parse::<Decimal>()
                .map_err(|e| ParamError::new(name, v, e.to_string()))
        };
        Self::new(
            SchemeKind::JungckIshikawa,
            n,
            p("alpha", alpha)?,
            p("beta", beta)?,
            Decimal::one(),
        )
    }

    /// Sets the Jungck map `S z = s·z + t`; `s ≠ 0` keeps `S` injective.
    pub fn with_jungck_s(
        mut self,
        s: ComplexDecimal,
        t: ComplexDecimal,
    ) -> Result<Self, ParamError> {
        if s.is_zero() {
            return Err(ParamError::new(
                "s",
                &s,
                "must be non-zero (S z = s*z + t must be injective)",
            ));
        }
        self.s = s;
        self.t = t;
        Ok(self)
    }

    /// Whether the Jungck map is the identity, in which case the scheme is exactly Ishikawa's.
    pub fn s_is_identity(&self) -> bool {
        jungck_s_is_identity(&self.s, &self.t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_are_checked_exactly() {
        let d = |s: &str| s.parse::<Decimal>().unwrap();
        assert!(check_weight("alpha", &d("1")).is_ok());
        assert!(check_weight("alpha", &d("1e-300")).is_ok());
        for bad in ["0", "-0.5", "1.5", "1.0000000000000000000001"] {
            let e = check_weight("alpha", &d(bad)).unwrap_err();
            assert!(e.to_string().contains("0 < alpha <= 1"), "{e}");
        }
    }

    #[test]
    fn degree_and_scheme_names() {
        assert!(check_degree(1).is_err());
        assert!(check_degree(2).is_ok());
        assert!(check_degree(MAX_DEGREE + 1).is_err());
        for k in SchemeKind::ALL {
            assert_eq!(k.name().parse::<SchemeKind>().unwrap(), k);
        }
        assert!("newton".parse::<SchemeKind>().is_err());
    }

    #[test]
    fn jungck_s_must_be_injective() {
        let p = SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap();
        assert!(p.s_is_identity());
        assert!(
            p.clone()
                .with_jungck_s(ComplexDecimal::zero(), ComplexDecimal::zero())
                .is_err()
        );
        let q = p
            .with_jungck_s("2".parse().unwrap(), "1i".parse().unwrap())
            .unwrap();
        assert!(!q.s_is_identity());
    }
}
