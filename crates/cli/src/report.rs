//! Orbits turned into text: every number printed with all the digits of its type.

use jungck_core::SchemeParams;
use jungck_core::complex::Cx;
use jungck_core::decimal::ComplexDecimal;
use jungck_core::orbit::{OrbitOptions, Outcome, orbit};
use jungck_core::paper::{printed_form, typed_form};
use jungck_core::real::Real;
use jungck_plot::{LinePlot, Series, Style};
use serde_json::{Value, json};
use std::fmt::Write as _;

/// One printed row.
#[derive(Debug, Clone)]
pub struct Row {
    pub k: usize,
    pub re: String,
    pub im: String,
    pub abs: String,
    /// The paper's column: `|Re x_k|` printed the paper's way (see `jungck_core::paper`).
    pub abs_re: String,
    /// Intermediate stages of the step from `x_k`: `(name, re, im)`.
    pub stages: Vec<(&'static str, String, String)>,
    pub abs_f64: f64,
}

/// An orbit with everything needed to print it.
#[derive(Debug, Clone)]
pub struct OrbitReport {
    pub params: SchemeParams,
    pub c: ComplexDecimal,
    pub z0: ComplexDecimal,
    pub number_type: &'static str,
    pub bits: u32,
    pub digits: usize,
    pub escape_radius: String,
    pub outcome: Outcome,
    pub rows: Vec<Row>,
}

const STAGE_NAMES: [&str; 2] = ["y", "z"];

pub fn orbit_report<R: Real>(
    params: &SchemeParams,
    c: &ComplexDecimal,
    z0: &ComplexDecimal,
    opts: &OrbitOptions,
    ctx: &R::Ctx,
    digits: usize,
    decimals: usize,
) -> OrbitReport {
    let cr = Cx::<R>::from_decimal(c, ctx);
    let zr = Cx::<R>::from_decimal(z0, ctx);
    let o = orbit(params, &cr, &zr, opts, ctx);
    let mut abs = R::zero(ctx);
    let rows = o
        .points
        .iter()
        .enumerate()
        .map(|(k, x)| {
            x.abs_into(&mut abs);
            let re = x.re.to_sci(digits);
            Row {
                k,
                abs_re: if k == 0 {
                    typed_form(&z0.re, decimals)
                } else {
                    printed_form(&re, decimals)
                },
                re,
                im: x.im.to_sci(digits),
                abs: abs.to_sci(digits),
                stages: o
                    .stages
                    .get(k)
                    .map(|st| {
                        st.iter()
                            .zip(STAGE_NAMES)
                            .map(|(s, name)| (name, s.re.to_sci(digits), s.im.to_sci(digits)))
                            .collect()
                    })
                    .unwrap_or_default(),
                abs_f64: abs.to_f64(),
            }
        })
        .collect();
    let mut radius = o.bailout_sq.clone();
    radius.sqrt_assign();
    OrbitReport {
        params: params.clone(),
        c: c.clone(),
        z0: z0.clone(),
        number_type: R::type_name(),
        bits: R::precision(ctx),
        digits,
        escape_radius: radius.to_sci(digits.min(17)),
        outcome: o.outcome,
        rows,
    }
}

fn outcome_json(o: Outcome) -> Value {
    match o {
        Outcome::Escaped { k } => json!({"kind": "escaped", "k": k}),
        Outcome::Converged { k } => json!({"kind": "converged", "k": k}),
        Outcome::Completed => json!({"kind": "completed"}),
    }
}

fn outcome_text(o: Outcome) -> String {
    match o {
        Outcome::Escaped { k } => format!("escaped at k = {k} (|x_k| above the escape radius)"),
        Outcome::Converged { k } => format!("converged at k = {k} (|x_k - x_k-1| < tol)"),
        Outcome::Completed => "all iterations done, neither escaped nor converged".into(),
    }
}

impl OrbitReport {
    fn header(&self) -> Vec<String> {
        let p = &self.params;
        let mut h = vec![
            format!(
                "scheme {}  n = {}  alpha = {}  beta = {}  gamma = {}",
                p.kind, p.n, p.alpha, p.beta, p.gamma
            ),
            format!("c = {}  z0 = {}", self.c, self.z0),
            format!(
                "number type {} ({} bits)  escape radius {}",
                self.number_type, self.bits, self.escape_radius
            ),
            format!("outcome: {}", outcome_text(self.outcome)),
        ];
        if !p.s_is_identity() {
            h.insert(1, format!("Jungck map S z = ({})*z + ({})", p.s, p.t));
        }
        h
    }

    pub fn table(&self, stages: bool) -> String {
        let mut out = String::new();
        for line in self.header() {
            let _ = writeln!(out, "# {line}");
        }
        let w = self.digits + 8;
        let p = |s: &str| right(s, w);
        let mut head = format!(
            "{:>6}  {}  {}  {}  {:>10}",
            "k",
            p("Re x_k"),
            p("Im x_k"),
            p("|x_k|"),
            "|Re x_k|"
        );
        let nst = self.rows.iter().map(|r| r.stages.len()).max().unwrap_or(0);
        if stages {
            for name in &STAGE_NAMES[..nst] {
                let _ = write!(
                    head,
                    "  {}  {}",
                    p(&format!("Re {name}_k")),
                    p(&format!("Im {name}_k"))
                );
            }
        }
        let _ = writeln!(out, "{head}");
        for r in &self.rows {
            let _ = write!(
                out,
                "{:>6}  {}  {}  {}  {:>10}",
                r.k,
                p(&r.re),
                p(&r.im),
                p(&r.abs),
                r.abs_re
            );
            if stages {
                for (_, re, im) in &r.stages {
                    let _ = write!(out, "  {}  {}", p(re), p(im));
                }
            }
            let _ = writeln!(out);
        }
        out
    }

    pub fn csv(&self) -> String {
        let nst = self.rows.iter().map(|r| r.stages.len()).max().unwrap_or(0);
        let mut out = String::from("k,re,im,abs,abs_re");
        for name in &STAGE_NAMES[..nst] {
            let _ = write!(out, ",{name}_re,{name}_im");
        }
        out.push('\n');
        for r in &self.rows {
            let _ = write!(out, "{},{},{},{},{}", r.k, r.re, r.im, r.abs, r.abs_re);
            for i in 0..nst {
                match r.stages.get(i) {
                    Some((_, re, im)) => {
                        let _ = write!(out, ",{re},{im}");
                    }
                    None => out.push_str(",,"),
                }
            }
            out.push('\n');
        }
        out
    }

    pub fn json(&self) -> String {
        let p = &self.params;
        let orbit: Vec<Value> = self
            .rows
            .iter()
            .map(|r| {
                let mut v =
                    json!({"k": r.k, "re": r.re, "im": r.im, "abs": r.abs, "abs_re": r.abs_re});
                for (name, re, im) in &r.stages {
                    v[*name] = json!({"re": re, "im": im});
                }
                v
            })
            .collect();
        let doc = json!({
            "scheme": p.kind.name(),
            "n": p.n,
            "alpha": p.alpha.to_string(),
            "beta": p.beta.to_string(),
            "gamma": p.gamma.to_string(),
            "jungck_s": p.s.to_string(),
            "jungck_t": p.t.to_string(),
            "c": self.c.to_string(),
            "z0": self.z0.to_string(),
            "number_type": self.number_type,
            "precision_bits": self.bits,
            "digits": self.digits,
            "escape_radius": self.escape_radius,
            "outcome": outcome_json(self.outcome),
            "orbit": orbit,
        });
        let mut s = serde_json::to_string_pretty(&doc).expect("JSON of strings and numbers");
        s.push('\n');
        s
    }

    pub fn plot(&self) -> LinePlot {
        LinePlot {
            title: format!(
                "|x_k|, {} n={} c={}",
                self.params.kind, self.params.n, self.c
            ),
            x_label: "k".into(),
            y_label: "|x_k|".into(),
            series: vec![Series {
                points: self.rows.iter().map(|r| (r.k as f64, r.abs_f64)).collect(),
                color: [31, 90, 180],
                label: String::new(),
                style: Style::Line,
            }],
            log_y: false,
            width: 900,
            height: 500,
        }
        .auto_log()
    }
}

/// `s` right-aligned in `w` columns. (`format!`'s own width stops at 65 535, and a table of
/// `--digits 1000000` is wider.)
fn right(s: &str, w: usize) -> String {
    let n = s.chars().count();
    let mut out = " ".repeat(w.saturating_sub(n));
    out.push_str(s);
    out
}
