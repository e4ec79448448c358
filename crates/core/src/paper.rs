//! The nine orbit tables of "New Julia and Mandelbrot Sets for Jungck Ishikawa Iterates"
//! (Joshi, Chauhan and Negi, section III.5), exactly as printed.
//!
//! Row `r` of a table is `x_{r−1}`, and the printed column `|Sz|` is `|Re x_k|`. Every table
//! uses `c = 0.1` and the Jungck–Ishikawa scheme with `S z = z`.
//!
//! How the values were printed, measured against exact orbits (see [`printed_form`], [`typed_form`]):
//! every computed value was rounded to 5 decimals, and the 4-decimal tables then drop the fifth
//! digit. Row 1 is the starting point as typed, truncated. With this reading all rows of eight
//! tables reproduce digit for digit. Plain truncation of the exact value, the other natural
//! reading, fails on 19 rows of six tables, every one of them a value within
//! 10⁻⁵ below a printed digit boundary (e.g. quadratic Table 1, row 7: the exact 0.1015989… is
//! printed 0.1016).

/// One printed table.
#[derive(Clone, Debug)]
pub struct PaperTable {
    /// Short identifier, e.g. `quadratic-1`.
    pub id: &'static str,
    /// The paper's caption.
    pub caption: &'static str,
    pub n: u32,
    pub alpha: &'static str,
    pub beta: &'static str,
    pub c: &'static str,
    pub z0: &'static str,
    /// Decimals printed in the table.
    pub decimals: usize,
    /// `(row, printed value)`; row `r` is `x_{r−1}`.
    pub rows: &'static [(usize, &'static str)],
    /// What we know about the table's agreement with the exact orbit.
    pub remark: Option<&'static str>,
}

const fn rows_from_one<const N: usize>(
    v: &'static [&'static str; N],
) -> [(usize, &'static str); N] {
    let mut out = [(0usize, ""); N];
    let mut i = 0;
    while i < N {
        out[i] = (i + 1, v[i]);
        i += 1;
    }
    out
}

const Q1: [(usize, &str); 24] = rows_from_one(&[
    "0.3124", "0.0478", "0.0146", "0.0546", "0.0789", "0.0933", "0.1016", "0.1063", "0.1090",
    "0.1106", "0.1115", "0.1120", "0.1123", "0.1124", "0.1125", "0.1126", "0.1126", "0.1126",
    "0.1126", "0.1126", "0.1127", "0.1127", "0.1127", "0.1127",
]);
const Q2: [(usize, &str); 20] = rows_from_one(&[
    "0.2750", "0.7462", "0.7270", "0.4839", "0.1549", "0.0799", "0.0985", "0.1078", "0.1111",
    "0.1121", "0.1125", "0.1126", "0.1126", "0.1127", "0.1127", "0.1127", "0.1127", "0.1127",
    "0.1127", "0.1127",
]);
const Q3: [(usize, &str); 14] = [
    (140, "0.1126"),
    (141, "0.1126"),
    (142, "0.1126"),
    (143, "0.1126"),
    (144, "0.1126"),
    (145, "0.1126"),
    (146, "0.1127"),
    (147, "0.1127"),
    (148, "0.1127"),
    (149, "0.1127"),
    (150, "0.1127"),
    (151, "0.1127"),
    (152, "0.1127"),
    (153, "0.1127"),
];
const C1: [(usize, &str); 10] = rows_from_one(&[
    "0.0937", "0.0988", "0.1005", "0.1009", "0.1010", "0.1010", "0.1010", "0.1010", "0.1010",
    "0.1010",
]);
const C2: [(usize, &str); 20] = rows_from_one(&[
    "0.0250", "0.0684", "0.0838", "0.0888", "0.0934", "0.0967", "0.0987", "0.0998", "0.1004",
    "0.1007", "0.1008", "0.1009", "0.1009", "0.1010", "0.1010", "0.1010", "0.1010", "0.1010",
    "0.1010", "0.1010",
]);
const C3: [(usize, &str); 20] = rows_from_one(&[
    "1.10625", "0.13639", "0.12193", "0.11184", "0.10620", "0.10355", "0.10232", "0.10172",
    "0.10142", "0.10125", "0.10116", "0.10111", "0.10108", "0.10106", "0.10105", "0.10104",
    "0.10104", "0.10103", "0.10103", "0.10103",
]);
const B1: [(usize, &str); 10] = rows_from_one(&[
    "0.0062", "0.0764", "0.0953", "0.0991", "0.0999", "0.1000", "0.1000", "0.1001", "0.1001",
    "0.1001",
]);
const B2: [(usize, &str); 20] = rows_from_one(&[
    "0.0687", "0.4891", "0.2088", "0.0544", "0.0227", "0.0613", "0.0807", "0.0903", "0.0952",
    "0.0976", "0.0988", "0.0994", "0.0997", "0.0999", "0.1000", "0.1000", "0.1000", "0.1000",
    "0.1001", "0.1001",
]);
const B3: [(usize, &str); 24] = rows_from_one(&[
    "0.26875", "0.04699", "0.06819", "0.08093", "0.08858", "0.09318", "0.09594", "0.09760",
    "0.09860", "0.09920", "0.09956", "0.09978", "0.09991", "0.09998", "0.10003", "0.10006",
    "0.10007", "0.10009", "0.10009", "0.10009", "0.10010", "0.10010", "0.10010", "0.10010",
]);

/// Decimals every computed value of the paper was rounded to before printing.
pub const PAPER_ROUNDING_DECIMALS: usize = 5;

/// All nine tables in the paper's order.
pub const TABLES: [PaperTable; 9] = [
    PaperTable {
        id: "quadratic-1",
        caption: "Quadratic Table 1: orbit of F for z0 = -0.3124999945+0.7942708667i, alpha = beta = 0.5, c = 0.1",
        n: 2,
        alpha: "0.5",
        beta: "0.5",
        c: "0.1",
        z0: "-0.3124999945+0.7942708667i",
        decimals: 4,
        rows: &Q1,
        remark: None,
    },
    PaperTable {
        id: "quadratic-2",
        caption: "Quadratic Table 2: orbit of F for z0 = 0.275-1.625i, alpha = 0.8, beta = 0.4, c = 0.1",
        n: 2,
        alpha: "0.8",
        beta: "0.4",
        c: "0.1",
        z0: "0.275-1.625i",
        decimals: 4,
        rows: &Q2,
        remark: None,
    },
    PaperTable {
        id: "quadratic-3",
        caption: "Quadratic Table 3: orbit of F for z0 = 1.5-7.6i, alpha = beta = 0.1, c = 0.1 (rows 140-153)",
        n: 2,
        alpha: "0.1",
        beta: "0.1",
        c: "0.1",
        z0: "1.5-7.6i",
        decimals: 4,
        rows: &Q3,
        remark: Some(
            "reproduces with the paper's rounding (first 0.1127 at row 146, as printed); truncating \
             the exact value instead keeps 0.1126 until row 170, which made it look shifted",
        ),
    },
    PaperTable {
        id: "cubic-1",
        caption: "Cubic Table 1: orbit of F for z0 = 0.09375+0.2625i, alpha = beta = 0.8, c = 0.1",
        n: 3,
        alpha: "0.8",
        beta: "0.8",
        c: "0.1",
        z0: "0.09375+0.2625i",
        decimals: 4,
        rows: &C1,
        remark: None,
    },
    PaperTable {
        id: "cubic-2",
        caption: "Cubic Table 2: orbit of F for z0 = 0.025-1.3875i, alpha = beta = 0.5, c = 0.1",
        n: 3,
        alpha: "0.5",
        beta: "0.5",
        c: "0.1",
        z0: "0.025-1.3875i",
        decimals: 4,
        rows: &C2,
        remark: None,
    },
    PaperTable {
        id: "cubic-3",
        caption: "Cubic Table 3: orbit of F for z0 = -1.10625-0.39375i, alpha = 0.4, beta = 0.6, c = 0.1",
        n: 3,
        alpha: "0.4",
        beta: "0.6",
        c: "0.1",
        z0: "-1.10625-0.39375i",
        decimals: 5,
        rows: &C3,
        remark: None,
    },
    PaperTable {
        id: "biquadratic-1",
        caption: "Biquadratic Table 1: orbit of F for z0 = -0.00625+0.6625i, alpha = beta = 0.8, c = 0.1",
        n: 4,
        alpha: "0.8",
        beta: "0.8",
        c: "0.1",
        z0: "-0.00625+0.6625i",
        decimals: 4,
        rows: &B1,
        remark: None,
    },
    PaperTable {
        id: "biquadratic-2",
        caption: "Biquadratic Table 2: orbit of F for z0 = -0.06875+1.0875i, alpha = beta = 0.5, c = 0.1",
        n: 4,
        alpha: "0.5",
        beta: "0.5",
        c: "0.1",
        z0: "-0.06875+1.0875i",
        decimals: 4,
        rows: &B2,
        remark: None,
    },
    PaperTable {
        id: "biquadratic-3",
        caption: "Biquadratic Table 3: orbit of F for z0 = -0.26875+1.04375i, alpha = 0.4, beta = 0.6, c = 0.1",
        n: 4,
        alpha: "0.4",
        beta: "0.6",
        c: "0.1",
        z0: "-0.26875+1.04375i",
        decimals: 5,
        rows: &B3,
        remark: Some(
            "row 20 is printed 0.10009, which is the exact value 0.100094... rounded (a copy of the \
             paper that shows 0.10010 there has a misprint)",
        ),
    },
];

/// A computed value the way the paper prints it: `|v|` rounded to [`PAPER_ROUNDING_DECIMALS`]
/// decimals, then cut to `decimals` (or rounded to `decimals` when more are asked for).
pub fn printed_form(sci: &str, decimals: usize) -> String {
    use crate::decimal::{round_abs_fixed, truncate_abs_fixed};
    if decimals > PAPER_ROUNDING_DECIMALS {
        return round_abs_fixed(sci, decimals);
    }
    truncate_abs_fixed(&round_abs_fixed(sci, PAPER_ROUNDING_DECIMALS), decimals)
}

/// A typed input (row 1, `z0`) the way the paper prints it: `|v|` truncated to `decimals`.
pub fn typed_form(v: &crate::decimal::Decimal, decimals: usize) -> String {
    use crate::decimal::{normalize_sci, truncate_abs_fixed};
    truncate_abs_fixed(&normalize_sci(&v.canonical()), decimals)
}

/// One row of a table set beside our value.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct RowCheck {
    /// The paper's row number (row `r` is `x_{r−1}`).
    pub row: usize,
    pub printed: &'static str,
    /// Our `Re x_{r−1}` printed the way the paper prints: row 1 (the typed `z0`) by
    /// [`typed_form`], computed rows by [`printed_form`].
    pub ours: String,
    /// Our `|Re x_{r−1}|` truncated to the table's decimals (the other reading, which fails).
    pub truncated: String,
    /// `Re x_{r−1}` with every digit of the number type.
    pub exact_re: String,
}

impl RowCheck {
    pub fn matches(&self) -> bool {
        self.ours == self.printed
    }
}

impl PaperTable {
    pub fn params(&self) -> crate::params::SchemeParams {
        crate::params::SchemeParams::jungck_ishikawa(self.n, self.alpha, self.beta)
            .expect("the paper's parameters are valid")
    }

    /// Recomputes the table's rows in number type `R`.
    ///
    /// The truncation is only trustworthy when the number type carries many more digits than
    /// the table prints; `f64` suffices for these orbits (they contract), MPFR confirms it.
    pub fn reproduce<R: crate::real::Real>(&self, ctx: &R::Ctx) -> Vec<RowCheck> {
        use crate::complex::Cx;
        let c = Cx::<R>::from_decimal(&self.c.parse().expect("valid c"), ctx);
        let z0_typed: crate::decimal::ComplexDecimal = self.z0.parse().expect("valid z0");
        let z0 = Cx::<R>::from_decimal(&z0_typed, ctx);
        // Row 1 is the typed z0: both readings print it from its exact decimal.
        let row1 = typed_form(&z0_typed.re, self.decimals);
        let last = self.rows.iter().map(|r| r.0).max().unwrap_or(1);
        let opts = crate::orbit::OrbitOptions {
            iterations: last - 1,
            tol: None,
            bailout: None,
        };
        let orbit = crate::orbit::orbit(&self.params(), &c, &z0, &opts, ctx);
        let digits = crate::real::digits_for_bits(R::precision(ctx));
        self.rows
            .iter()
            .map(|&(row, printed)| {
                let x = &orbit.points[row - 1];
                let exact_re = x.re.to_sci(digits);
                RowCheck {
                    row,
                    printed,
                    ours: if row == 1 {
                        row1.clone()
                    } else {
                        printed_form(&exact_re, self.decimals)
                    },
                    truncated: if row == 1 {
                        row1.clone()
                    } else {
                        crate::decimal::truncate_abs_fixed(&exact_re, self.decimals)
                    },
                    exact_re,
                }
            })
            .collect()
    }
}

/// Which plane a figure of the paper shows.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigurePlane {
    /// Pixel = z0, c fixed.
    Julia,
    /// Pixel = c, z0 = 0 (the captions' "c = 0.1" has no meaning in the parameter plane).
    Mandelbrot,
}

/// One Julia or Mandelbrot figure of the paper (§6 and §7), by its caption's parameters.
#[derive(Clone, Copy, Debug)]
pub struct PaperFigure {
    pub id: &'static str,
    pub caption: &'static str,
    pub plane: FigurePlane,
    pub n: u32,
    pub alpha: &'static str,
    pub beta: &'static str,
    pub c: &'static str,
}

macro_rules! figure {
    ($id:literal, $plane:ident, $n:literal, $a:literal, $b:literal, $cap:literal) => {
        PaperFigure {
            id: $id,
            caption: $cap,
            plane: FigurePlane::$plane,
            n: $n,
            alpha: $a,
            beta: $b,
            c: "0.1",
        }
    };
}

/// The 17 figures. The cubic Julia captions appear under the biquadratic heading in the text
/// (each caption twice); we read the first of each pair as cubic, the second as biquadratic.
pub const FIGURES: [PaperFigure; 17] = [
    figure!(
        "julia-2-a",
        Julia,
        2,
        "0.5",
        "0.5",
        "Quadratic Julia set, alpha = beta = 0.5, c = 0.1 (Fig 1)"
    ),
    figure!(
        "julia-2-b",
        Julia,
        2,
        "0.8",
        "0.4",
        "Quadratic Julia set, alpha = 0.8, beta = 0.4, c = 0.1 (Fig 2)"
    ),
    figure!(
        "julia-2-c",
        Julia,
        2,
        "0.1",
        "0.1",
        "Quadratic Julia set, alpha = beta = 0.1, c = 0.1 (Fig 3)"
    ),
    figure!(
        "julia-3-a",
        Julia,
        3,
        "0.8",
        "0.8",
        "Cubic Julia set, alpha = beta = 0.8, c = 0.1 (Fig 1)"
    ),
    figure!(
        "julia-3-b",
        Julia,
        3,
        "0.5",
        "0.5",
        "Cubic Julia set, alpha = beta = 0.5, c = 0.1 (Fig 2)"
    ),
    figure!(
        "julia-3-c",
        Julia,
        3,
        "0.4",
        "0.6",
        "Cubic Julia set, alpha = 0.4, beta = 0.6, c = 0.1 (Fig 3)"
    ),
    figure!(
        "julia-4-a",
        Julia,
        4,
        "0.8",
        "0.8",
        "Biquadratic Julia set, alpha = beta = 0.8, c = 0.1 (Fig 1)"
    ),
    figure!(
        "julia-4-b",
        Julia,
        4,
        "0.5",
        "0.5",
        "Biquadratic Julia set, alpha = beta = 0.5, c = 0.1 (Fig 2)"
    ),
    figure!(
        "julia-4-c",
        Julia,
        4,
        "0.4",
        "0.6",
        "Biquadratic Julia set, alpha = 0.4, beta = 0.6, c = 0.1 (Fig 3)"
    ),
    figure!(
        "mandelbrot-2-a",
        Mandelbrot,
        2,
        "0.5",
        "0.5",
        "Quadratic Mandelbrot set, alpha = beta = 0.5 (Fig 1)"
    ),
    figure!(
        "mandelbrot-2-b",
        Mandelbrot,
        2,
        "0.8",
        "0.4",
        "Quadratic Mandelbrot set, alpha = 0.8, beta = 0.4 (Fig 2)"
    ),
    figure!(
        "mandelbrot-3-a",
        Mandelbrot,
        3,
        "0.8",
        "0.8",
        "Cubic Mandelbrot set, alpha = beta = 0.8 (Fig 1)"
    ),
    figure!(
        "mandelbrot-3-b",
        Mandelbrot,
        3,
        "0.5",
        "0.5",
        "Cubic Mandelbrot set, alpha = beta = 0.5 (Fig 2)"
    ),
    figure!(
        "mandelbrot-3-c",
        Mandelbrot,
        3,
        "0.4",
        "0.6",
        "Cubic Mandelbrot set, alpha = 0.4, beta = 0.6 (Fig 3)"
    ),
    figure!(
        "mandelbrot-4-a",
        Mandelbrot,
        4,
        "0.8",
        "0.8",
        "Biquadratic Mandelbrot set, alpha = beta = 0.8 (Fig 1)"
    ),
    figure!(
        "mandelbrot-4-b",
        Mandelbrot,
        4,
        "0.5",
        "0.5",
        "Biquadratic Mandelbrot set, alpha = beta = 0.5 (Fig 2)"
    ),
    figure!(
        "mandelbrot-4-c",
        Mandelbrot,
        4,
        "0.4",
        "0.6",
        "Biquadratic Mandelbrot set, alpha = 0.4, beta = 0.6 (Fig 3)"
    ),
];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn all_nine_tables_reproduce_in_f64() {
        for t in &TABLES {
            let rows = t.reproduce::<f64>(&());
            let bad: Vec<_> = rows.iter().filter(|r| !r.matches()).collect();
            assert!(bad.is_empty(), "{}: {bad:#?}", t.id);
        }
    }

    /// The reading "truncate the exact value" fails only on values just below a printed digit
    /// boundary, which is the signature of rounding at the fifth decimal.
    #[test]
    fn truncation_fails_only_just_below_a_digit_boundary() {
        let mut failures = 0;
        for t in &TABLES {
            for r in t.reproduce::<f64>(&()) {
                if r.truncated != r.printed {
                    failures += 1;
                    let exact: f64 = r.exact_re.parse::<f64>().unwrap().abs();
                    let printed: f64 = r.printed.parse().unwrap();
                    assert!(
                        printed > exact && printed - exact < 0.5e-5,
                        "{} row {}: {exact} printed {printed}",
                        t.id,
                        r.row
                    );
                }
            }
        }
        assert_eq!(failures, 41, "rows that plain truncation gets wrong");
    }
}
