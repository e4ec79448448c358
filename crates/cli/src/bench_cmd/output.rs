//! The study's results as JSON, CSV, plain tables and a markdown report with plots. Every
//! sentence the report states is computed here from the numbers it prints.

use super::Plan;
use super::accuracy::{
    DepthRow, FIXED_POINT_BITS, FixedPointRow, NEWTON_DIGITS, ORBIT_BITS, ORBIT_TOLERANCE, OrbitRow,
};
use super::cost::{CostRow, NumberType, PrecisionStep};
use super::engines::EngineRow;
use super::timing::Stats;
use anyhow::{Context, Result};
use jungck_plot::{LinePlot, Series, Style};
use jungck_render::{Engine, RenderSpec, write_bytes_atomic};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

/// Everything one `jungck bench` run measured.
pub struct Results {
    pub plan: Plan,
    pub kernel: &'static str,
    pub cost: Vec<CostRow>,
    pub precision_steps: Vec<PrecisionStep>,
    /// The cost rounds' host probe (see `timing::Timings::host_json`).
    pub host: Value,
    /// Cost rounds in all and dropped for their probe.
    pub rounds: (usize, usize),
    pub engine_view: RenderSpec,
    pub engine_view_name: String,
    pub engines: Vec<EngineRow>,
    pub orbits: Vec<OrbitRow>,
    pub depth: Vec<DepthRow>,
    pub fixed_points: Vec<FixedPointRow>,
}

/// A pixel fraction above this counts as the engine failing at that radius.
pub const FAILING: f64 = 0.01;

fn opt(k: Option<usize>) -> Value {
    k.map_or(Value::Null, |k| json!(k))
}

fn opt_text(k: Option<usize>) -> String {
    k.map_or("never".into(), |k| k.to_string())
}

impl Results {
    /// The cost row of `t` for `scheme`, `n`.
    fn row(&self, t: NumberType, scheme: &str, n: u32) -> Option<&CostRow> {
        self.cost
            .iter()
            .find(|r| r.number_type == t && r.scheme.name() == scheme && r.n == n)
    }

    /// `(view, largest radius where f64 fails, worst deep-engine fraction over all radii)`.
    pub fn breakdowns(&self) -> Vec<(String, Option<String>, f64)> {
        let mut views: Vec<&str> = self.depth.iter().map(|d| d.view.as_str()).collect();
        views.dedup();
        views
            .into_iter()
            .map(|v| {
                let rows = self.depth.iter().filter(|d| d.view == v);
                let f64_fails = rows
                    .clone()
                    .find(|d| frac(d, Engine::F64) > FAILING)
                    .map(|d| d.radius.clone());
                let deep = rows
                    .flat_map(|d| [frac(d, Engine::Perturbation), frac(d, Engine::Bla)])
                    .fold(0.0, f64::max);
                (v.to_string(), f64_fails, deep)
            })
            .collect()
    }

    pub fn json(&self) -> Value {
        let cost: Vec<Value> = self
            .cost
            .iter()
            .map(|r| {
                json!({
                    "number_type": r.number_type.name(),
                    "bits": r.number_type.bits(),
                    "n": r.n,
                    "scheme": r.scheme.name(),
                    "ns_per_iter": r.one_thread.median,
                    "ns_per_iter_min": r.one_thread.min,
                    "ns_per_iter_max": r.one_thread.max,
                    "ns_per_iter_q1": r.one_thread.q1,
                    "ns_per_iter_q3": r.one_thread.q3,
                    "samples": r.one_thread.samples,
                    "threads": r.threads,
                    "ns_per_iter_all_threads": r.all_threads.median,
                    "all_threads": r.all_threads.json(),
                    "times_f64": r.times_f64.json(),
                    "all_threads_speedup": r.speedup.json(),
                })
            })
            .collect();
        let engines: Vec<Value> = self
            .engines
            .iter()
            .map(|e| {
                json!({
                    "engine": e.engine.name(),
                    "threads": e.threads,
                    "seconds": e.time.median * 1e-9,
                    "seconds_min": e.time.min * 1e-9,
                    "seconds_max": e.time.max * 1e-9,
                    "seconds_q1": e.time.q1 * 1e-9,
                    "seconds_q3": e.time.q3 * 1e-9,
                    "samples": e.time.samples,
                    "speedup_over_one_thread": e.speedup.json(),
                    "pixels": e.pixels,
                    "pixels_per_s": e.pixels_per_s(),
                    "iterations_per_s": e.iterations_per_s(),
                    "disagreement_with_mpfr": e.disagreement,
                })
            })
            .collect();
        let v = &self.engine_view.view;
        let orbits: Vec<Value> = self
            .orbits
            .iter()
            .map(|o| {
                json!({
                    "case": o.case.name,
                    "scheme": o.case.params.kind.name(),
                    "c": o.case.c.to_string(),
                    "z0": o.case.z0.to_string(),
                    "steps": o.steps,
                    "escaped": o.escaped,
                    "lyapunov": o.lyapunov,
                    "departs_f32": opt(o.departs_f32),
                    "departs_f64": opt(o.departs_f64),
                    "predicted_f32": o.predicted(24),
                    "predicted_f64": o.predicted(53),
                })
            })
            .collect();
        let depth: Vec<Value> = self
            .depth
            .iter()
            .map(|d| {
                let mut m = serde_json::Map::new();
                for (e, f) in &d.disagreement {
                    m.insert(e.name().into(), json!(f));
                }
                json!({
                    "view": d.view,
                    "radius": d.radius,
                    "distinct_counts": d.distinct,
                    "disagreement_with_mpfr": m,
                })
            })
            .collect();
        let fixed: Vec<Value> = self
            .fixed_points
            .iter()
            .map(|f| {
                json!({
                    "table": f.table,
                    "digits_f32": f.digits_f32,
                    "digits_f64": f.digits_f64,
                    "digits_mpfr": f.digits_mpfr,
                    "mpfr_bits": FIXED_POINT_BITS,
                    "digits_f64_vs_mpfr": f.digits_f64_vs_mpfr,
                    "steps_f64": f.steps_f64,
                    "steps_mpfr": f.steps_mpfr,
                })
            })
            .collect();
        json!({
            "quick": self.plan.quick,
            "threads": self.plan.threads,
            "kernel": self.kernel,
            "iteration_cost": cost,
            "iteration_cost_host": self.host,
            "mpfr_precision_steps": self.precision_steps.iter().map(|p| json!({
                "scheme": p.scheme.name(),
                "n": p.n,
                "from_bits": p.from_bits,
                "bits": p.bits,
                "ratio": p.ratio.json(),
            })).collect::<Vec<_>>(),
            "engines": {
                "view": self.engine_view_name,
                "center": v.center.to_string(),
                "radius": v.radius.to_string(),
                "width": v.width,
                "height": v.height,
                "max_iter": self.engine_view.max_iter,
                "results": engines,
            },
            "accuracy": {
                "orbit_tolerance": ORBIT_TOLERANCE,
                "orbit_reference_bits": ORBIT_BITS,
                "orbits": orbits,
                "depth": depth,
                "fixed_points": fixed,
            },
        })
    }

    fn cost_table(&self, md: bool) -> String {
        let t = self.plan.threads;
        let head = [
            "type".to_string(),
            "bits".into(),
            "scheme".into(),
            "n".into(),
            "ns/step 1 thread".into(),
            "IQR".into(),
            format!("ns/step {t} threads"),
            "speed-up".into(),
            "× f64".into(),
        ];
        let rows = self.cost.iter().map(|r| {
            vec![
                r.number_type.name().to_string(),
                r.number_type.bits().to_string(),
                r.scheme.name().to_string(),
                r.n.to_string(),
                format!("{:.2}", r.one_thread.median),
                format!("±{:.0}%", 50.0 * r.one_thread.iqr()),
                format!("{:.2}", r.all_threads.median),
                format!("{}", Range(&r.speedup, 2)),
                format!("{}", Range(&r.times_f64, 1)),
            ]
        });
        table(md, &head, &[6, 5, 9, 2, 16, 5, 16, 16, 16], rows)
    }

    fn engine_table(&self, md: bool) -> String {
        let head = [
            "engine", "threads", "seconds", "IQR", "speed-up", "Mpixel/s", "Giter/s", "≠ mpfr",
        ]
        .map(String::from);
        let rows = self.engines.iter().map(|e| {
            vec![
                e.engine.name().to_string(),
                e.threads.to_string(),
                format!("{:.4}", e.time.median * 1e-9),
                format!("±{:.0}%", 50.0 * e.time.iqr()),
                format!("{}", Range(&e.speedup, 2)),
                format!("{:.3}", e.pixels_per_s() * 1e-6),
                format!("{:.3}", e.iterations_per_s() * 1e-9),
                format!("{:.1}%", 100.0 * e.disagreement),
            ]
        });
        table(md, &head, &[12, 7, 10, 5, 16, 9, 9, 8], rows)
    }

    fn orbit_table(&self, md: bool) -> String {
        let head = [
            "case",
            "λ",
            "f32 departs",
            "predicted",
            "f64 departs",
            "predicted",
            "steps",
        ]
        .map(String::from);
        let p = |v: Option<f64>| v.map_or("-".into(), |v| format!("{v:.0}"));
        let rows = self.orbits.iter().map(|o| {
            vec![
                o.case.name.clone(),
                format!("{:.3}", o.lyapunov),
                opt_text(o.departs_f32),
                p(o.predicted(24)),
                opt_text(o.departs_f64),
                p(o.predicted(53)),
                format!("{}{}", o.steps, if o.escaped { " (escaped)" } else { "" }),
            ]
        });
        table(md, &head, &[26, 6, 11, 9, 11, 9, 6], rows)
    }

    fn depth_table(&self, md: bool) -> String {
        let head = ["view", "radius", "counts", "f64", "perturbation", "bla"].map(String::from);
        let rows = self.depth.iter().map(|d| {
            vec![
                d.view.clone(),
                d.radius.clone(),
                d.distinct.to_string(),
                format!("{:.1}%", 100.0 * frac(d, Engine::F64)),
                format!("{:.1}%", 100.0 * frac(d, Engine::Perturbation)),
                format!("{:.1}%", 100.0 * frac(d, Engine::Bla)),
            ]
        });
        table(md, &head, &[40, 7, 6, 7, 12, 7], rows)
    }

    fn fixed_table(&self, md: bool) -> String {
        let head = [
            "table".to_string(),
            "f32".into(),
            "f64".into(),
            format!("mpfr-{FIXED_POINT_BITS}"),
            "f64 vs mpfr".into(),
            "steps f64".into(),
            "steps mpfr".into(),
        ];
        let rows = self.fixed_points.iter().map(|f| {
            vec![
                f.table.to_string(),
                format!("{:.1}", f.digits_f32),
                format!("{:.1}", f.digits_f64),
                format!("{:.1}", f.digits_mpfr),
                format!("{:.1}", f.digits_f64_vs_mpfr),
                f.steps_f64.to_string(),
                f.steps_mpfr.to_string(),
            ]
        });
        table(md, &head, &[12, 5, 5, 9, 11, 9, 10], rows)
    }

    fn findings(&self) -> Vec<String> {
        let mut out = self.cost_findings();
        let t = self.plan.threads;
        let scaled: Vec<String> = self
            .engines
            .iter()
            .filter(|e| e.threads == t && t > 1)
            .map(|e| {
                let verdict = if e.speedup.above(1.0) {
                    ""
                } else if e.speedup.below(1.0) {
                    " (slower: the view is too small to share)"
                } else {
                    " (not resolved)"
                };
                format!("{} {}{verdict}", e.engine.name(), Range(&e.speedup, 2))
            })
            .collect();
        if !scaled.is_empty() {
            out.push(format!(
                "Rendering the engine view on {t} threads against one, round by round: {}.",
                scaled.join(", ")
            ));
        }
        for (view, fails, deep) in self.breakdowns() {
            out.push(match fails {
                Some(r) => format!(
                    "{view}: direct f64 first differs from MPFR on more than {:.0}% of the \
                     pixels at radius {r}; perturbation and BLA differ on at most {:.1}% at every \
                     radius down to {}.",
                    100.0 * FAILING,
                    100.0 * deep,
                    self.plan.radii.last().copied().unwrap_or("")
                ),
                None => format!(
                    "{view}: direct f64 agrees with MPFR at every radius studied; perturbation \
                     and BLA differ on at most {:.1}%.",
                    100.0 * deep
                ),
            });
        }
        for d in self.depth.iter().filter(|d| d.radius == "1e-20") {
            out.push(format!(
                "At radius 1e-20 ({}): f64 differs from MPFR on {:.1}% of the pixels, \
                 perturbation on {:.1}%, BLA on {:.1}%.",
                d.view,
                100.0 * frac(d, Engine::F64),
                100.0 * frac(d, Engine::Perturbation),
                100.0 * frac(d, Engine::Bla)
            ));
        }
        if let Some(f) = self
            .fixed_points
            .iter()
            .map(|f| f.digits_f64)
            .reduce(f64::min)
        {
            let m = self
                .fixed_points
                .iter()
                .map(|f| f.digits_mpfr)
                .fold(f64::INFINITY, f64::min);
            out.push(format!(
                "Iterating the paper's nine orbits to their limits gives at least {f:.1} correct \
                 digits in f64 and {m:.1} in MPFR-{FIXED_POINT_BITS} (against Newton to \
                 {NEWTON_DIGITS} certified digits)."
            ));
        }
        out
    }

    /// The cost section's findings: each comparison is stated where the inter-quartile range
    /// of its round-by-round ratio lies on one side of the comparison, and said to be not
    /// resolved otherwise.
    fn cost_findings(&self) -> Vec<String> {
        let mut out = Vec::new();
        let (rounds, dropped) = self.rounds;
        out.push(format!(
            "Costs are medians over {} rounds, every row sampled once per round{}; ranges are \
             inter-quartile ranges of the round-by-round values.",
            rounds - dropped,
            if dropped > 0 {
                format!(
                    " ({dropped} of {rounds} rounds dropped: the host probe was more than {:.0}% \
                     slower than its median)",
                    100.0 * super::timing::PROBE_TOLERANCE
                )
            } else {
                String::new()
            }
        ));
        for bits in [128, 1024, 16384] {
            let (Some(m), Some(f)) = (
                self.row(NumberType::Mpfr(bits), "ishikawa", 2),
                self.row(NumberType::F64, "ishikawa", 2),
            ) else {
                continue;
            };
            let r = &m.times_f64;
            out.push(if r.above(1.0) {
                format!(
                    "One Ishikawa step (n = 2) costs {:.0} ns in MPFR-{bits}, {} the f64 step \
                     ({:.1} ns).",
                    m.one_thread.median,
                    Range(r, 0),
                    f.one_thread.median
                )
            } else {
                format!(
                    "MPFR-{bits} against f64 (Ishikawa, n = 2) is not resolved: {}.",
                    Range(r, 2)
                )
            });
        }
        let cases = self.cost.len() / NumberType::all().len();
        let (rises, falls): (Vec<_>, Vec<_>) = (
            self.precision_steps
                .iter()
                .filter(|p| p.ratio.above(1.0))
                .collect(),
            self.precision_steps
                .iter()
                .filter(|p| p.ratio.below(1.0))
                .collect(),
        );
        let steps = self.precision_steps.len();
        let unresolved: Vec<String> = self
            .precision_steps
            .iter()
            .filter(|p| !p.ratio.above(1.0) && !p.ratio.below(1.0))
            .map(PrecisionStep::label)
            .collect();
        let mut rise = format!(
            "MPFR's cost rises from each precision to the next in {} of {steps} steps ({cases} \
             schemes and degrees, {} precisions)",
            rises.len(),
            steps / cases.max(1) + 1
        );
        if !unresolved.is_empty() {
            let _ = write!(rise, "; not resolved: {}", unresolved.join(", "));
        }
        if !falls.is_empty() {
            let f: Vec<String> = falls
                .iter()
                .map(|p| format!("{} {}", p.label(), Range(&p.ratio, 2)))
                .collect();
            let _ = write!(rise, "; falls: {}", f.join(", "));
        }
        rise.push('.');
        out.push(rise);
        let mpfr53: Vec<&CostRow> = self
            .cost
            .iter()
            .filter(|r| r.number_type == NumberType::Mpfr(53))
            .collect();
        let cheaper = mpfr53.iter().filter(|r| r.times_f64.above(1.0)).count();
        let lo = mpfr53
            .iter()
            .map(|r| r.times_f64.median)
            .fold(f64::INFINITY, f64::min);
        let hi = mpfr53
            .iter()
            .map(|r| r.times_f64.median)
            .fold(0.0, f64::max);
        out.push(format!(
            "f64 is cheaper than MPFR-53 in {cheaper} of {} schemes and degrees (MPFR-53 costs \
             {lo:.0}× to {hi:.0}× the f64 step).",
            mpfr53.len()
        ));
        let t = self.plan.threads;
        if t > 1 {
            let gains = self.cost.iter().filter(|r| r.speedup.above(1.5)).count();
            let worst = self
                .cost
                .iter()
                .min_by(|a, b| a.speedup.median.total_cmp(&b.speedup.median));
            if let Some(w) = worst {
                out.push(format!(
                    "{t} threads, each stepping its own orbit, give more than 1.5× in {gains} of \
                     {} rows (the whole inter-quartile range above 1.5×); the least is {} {} \
                     n={} with {}.",
                    self.cost.len(),
                    w.number_type.label(),
                    w.scheme.name(),
                    w.n,
                    Range(&w.speedup, 2)
                ));
            }
        }
        out
    }

    fn heading(&self) -> String {
        let v = &self.engine_view.view;
        format!(
            "threads {}, kernel {}, {}; engine view: {} at {} radius {}, {}x{}, max_iter {}",
            self.plan.threads,
            self.kernel,
            if self.plan.quick { "quick" } else { "full" },
            self.engine_view_name,
            short(&v.center.to_string()),
            v.radius,
            v.width,
            v.height,
            self.engine_view.max_iter
        )
    }

    pub fn table(&self) -> String {
        let mut s = format!("# jungck bench: {}\n\n", self.heading());
        s.push_str(
            "## iteration cost (median over rounds; IQR = half the inter-quartile range; \
             speed-up and × f64 within each round: median [q1, q3])\n",
        );
        s.push_str(&self.cost_table(false));
        s.push_str("\n## engines on the fixed view\n");
        s.push_str(&self.engine_table(false));
        s.push_str(&format!(
            "\n## orbit agreement with MPFR-{ORBIT_BITS} (first k off by {ORBIT_TOLERANCE:e} relative)\n"
        ));
        s.push_str(&self.orbit_table(false));
        s.push_str("\n## pixels whose count differs from direct MPFR\n");
        s.push_str(&self.depth_table(false));
        s.push_str("\n## digits of the iterated limit against Newton\n");
        s.push_str(&self.fixed_table(false));
        s.push_str("\n## findings\n");
        for f in self.findings() {
            let _ = writeln!(s, "- {f}");
        }
        s
    }

    pub fn csv(&self) -> String {
        let mut s = String::from(
            "number_type,bits,n,scheme,ns_per_iter,ns_per_iter_min,ns_per_iter_max,samples,threads,ns_per_iter_all_threads,ns_per_iter_q1,ns_per_iter_q3,times_f64,all_threads_speedup\n",
        );
        for r in &self.cost {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                r.number_type.name(),
                r.number_type.bits(),
                r.n,
                r.scheme.name(),
                r.one_thread.median,
                r.one_thread.min,
                r.one_thread.max,
                r.one_thread.samples,
                r.threads,
                r.all_threads.median,
                r.one_thread.q1,
                r.one_thread.q3,
                r.times_f64.median,
                r.speedup.median
            );
        }
        s.push_str("\nengine,threads,seconds,seconds_min,seconds_max,pixels_per_s,iterations_per_s,disagreement_with_mpfr\n");
        for e in &self.engines {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{}",
                e.engine.name(),
                e.threads,
                e.time.median * 1e-9,
                e.time.min * 1e-9,
                e.time.max * 1e-9,
                e.pixels_per_s(),
                e.iterations_per_s(),
                e.disagreement
            );
        }
        s.push_str(
            "\ncase,lyapunov,departs_f32,predicted_f32,departs_f64,predicted_f64,steps,escaped\n",
        );
        for o in &self.orbits {
            let p = |v: Option<f64>| v.map_or(String::new(), |v| v.to_string());
            let k = |v: Option<usize>| v.map_or(String::new(), |v| v.to_string());
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{}",
                o.case.name,
                o.lyapunov,
                k(o.departs_f32),
                p(o.predicted(24)),
                k(o.departs_f64),
                p(o.predicted(53)),
                o.steps,
                o.escaped
            );
        }
        s.push_str("\nview,radius,distinct_counts,f64,perturbation,bla\n");
        for d in &self.depth {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{}",
                d.view,
                d.radius,
                d.distinct,
                frac(d, Engine::F64),
                frac(d, Engine::Perturbation),
                frac(d, Engine::Bla)
            );
        }
        s.push_str(
            "\ntable,digits_f32,digits_f64,digits_mpfr,digits_f64_vs_mpfr,steps_f64,steps_mpfr\n",
        );
        for f in &self.fixed_points {
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{}",
                f.table,
                f.digits_f32,
                f.digits_f64,
                f.digits_mpfr,
                f.digits_f64_vs_mpfr,
                f.steps_f64,
                f.steps_mpfr
            );
        }
        s
    }

    /// Cost against precision (log-log), one series per scheme at n = 2, with the machine
    /// types drawn as flat lines for comparison.
    fn cost_plot(&self) -> LinePlot {
        const COLOURS: [[u8; 3]; 6] = [
            [31, 90, 180],
            [210, 40, 40],
            [40, 150, 60],
            [120, 120, 120],
            [230, 140, 20],
            [140, 60, 170],
        ];
        let mut series = Vec::new();
        let lx = |b: u32| f64::from(b).log2();
        for (i, scheme) in ["picard", "mann", "ishikawa"].into_iter().enumerate() {
            let pts: Vec<(f64, f64)> = self
                .cost
                .iter()
                .filter(|r| r.scheme.name() == scheme && r.n == 2)
                .filter(|r| matches!(r.number_type, NumberType::Mpfr(_)))
                .map(|r| (lx(r.number_type.bits()), r.one_thread.median))
                .collect();
            series.push(Series {
                points: pts,
                color: COLOURS[i],
                label: format!("mpfr {scheme}"),
                style: Style::Line,
            });
        }
        let (x0, x1) = (lx(24), lx(16384));
        for (i, t) in [NumberType::F64, NumberType::Fx, NumberType::F32]
            .into_iter()
            .enumerate()
        {
            if let Some(ns) = self.row(t, "ishikawa", 2).map(|r| r.one_thread.median) {
                series.push(Series {
                    points: vec![(x0, ns), (x1, ns)],
                    color: COLOURS[3 + i],
                    label: format!("{} ishikawa", t.name()),
                    style: Style::Line,
                });
            }
        }
        LinePlot {
            title: "ns per scheme step, n = 2, one thread".into(),
            x_label: "log2(significand bits)".into(),
            y_label: "ns".into(),
            series,
            log_y: true,
            width: 900,
            height: 560,
        }
    }

    fn depth_plot(&self, view: &str) -> LinePlot {
        let rows: Vec<&DepthRow> = self.depth.iter().filter(|d| d.view == view).collect();
        let series = [
            (Engine::F64, [210, 40, 40]),
            (Engine::Perturbation, [31, 90, 180]),
            (Engine::Bla, [40, 150, 60]),
        ]
        .into_iter()
        .map(|(e, color)| Series {
            points: rows
                .iter()
                .map(|d| (d.log10_radius, 100.0 * frac(d, e)))
                .collect(),
            color,
            label: e.name().to_string(),
            style: Style::Line,
        })
        .collect();
        LinePlot {
            title: format!("pixels differing from MPFR: {view}"),
            x_label: "log10(radius)".into(),
            y_label: "percent of pixels".into(),
            series,
            log_y: false,
            width: 900,
            height: 500,
        }
    }

    fn markdown(&self, plots: &[(String, String)]) -> String {
        let mut s = String::from("# jungck bench report\n\n");
        let _ = writeln!(s, "{}.\n", self.heading());
        let _ = writeln!(
            s,
            "Regenerate with `jungck bench{} --report DIR`.\n",
            if self.plan.quick { " --quick" } else { "" }
        );
        s.push_str("## Findings\n\n");
        for f in self.findings() {
            let _ = writeln!(s, "- {f}");
        }
        s.push_str("\n## Cost of one scheme step\n\n");
        s.push_str(
            "The orbit of the paper's Table 1 start at c = 0.1+0.1i, which converges, so \
             operands keep their size. Every row is sampled once per round, the rounds one after \
             another, so that every row sees the same host; the cost is the median over the \
             rounds, IQR half the inter-quartile range relative to it. The all-threads column \
             is wall time per step with every thread stepping its own orbit; speed-up and × f64 \
             are ratios taken within each round, given as median [q1, q3].\n\n",
        );
        s.push_str(&self.cost_table(true));
        s.push_str("\n## Engines on the fixed view\n\n");
        s.push_str(
            "Giter/s counts the iterations the image stands for (the sum of the counts), \
             whatever an engine skipped.\n\n",
        );
        s.push_str(&self.engine_table(true));
        let _ = writeln!(
            s,
            "\n## Orbit agreement\n\nFirst step at which the orbit in f32 or f64 is off the \
             MPFR-{ORBIT_BITS} orbit by more than {ORBIT_TOLERANCE:e} relative, against \
             `ln(tol/u)/λ` with `u` the unit roundoff and λ the Lyapunov exponent measured along \
             the MPFR orbit.\n"
        );
        s.push_str(&self.orbit_table(true));
        s.push_str(
            "\n## Image agreement with direct MPFR against depth\n\nFraction of pixels whose \
             escape count differs from direct MPFR; `counts` is the number of distinct counts \
             in the MPFR image (a uniform image would prove nothing).\n\n",
        );
        s.push_str(&self.depth_table(true));
        let _ = writeln!(
            s,
            "\n## Fixed points\n\nSignificant digits of agreement of the iterated limit with \
             the Newton value ({NEWTON_DIGITS} certified digits).\n"
        );
        s.push_str(&self.fixed_table(true));
        s.push_str("\n## Plots\n\n");
        for (file, caption) in plots {
            let _ = writeln!(s, "![{caption}]({file})\n");
        }
        s
    }

    /// Writes `report.md`, `results.json`, `results.csv` and the plots into `dir`.
    pub fn write_report(&self, dir: &Path) -> Result<()> {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        let mut plots = vec![(
            "cost.png".to_string(),
            "Cost per step against precision".to_string(),
        )];
        self.cost_plot().save_png(&dir.join("cost.png"))?;
        let mut views: Vec<&str> = self.depth.iter().map(|d| d.view.as_str()).collect();
        views.dedup();
        for (i, v) in views.iter().enumerate() {
            let file = format!("depth-{}.png", i + 1);
            self.depth_plot(v).save_png(&dir.join(&file))?;
            plots.push((file, format!("Disagreement against depth: {v}")));
        }
        let json = serde_json::to_string_pretty(&self.json())? + "\n";
        write_bytes_atomic(&dir.join("results.json"), json.as_bytes())?;
        write_bytes_atomic(&dir.join("results.csv"), self.csv().as_bytes())?;
        write_bytes_atomic(&dir.join("report.md"), self.markdown(&plots).as_bytes())?;
        Ok(())
    }
}

/// Refuses, before measuring, a report folder that cannot be created or written.
pub fn check_report_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        anyhow::bail!(crate::args::UsageError(format!(
            "--report {}: exists and is not a folder",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    jungck_render::check_writable(&dir.join("report.md"))
        .map_err(|e| crate::args::UsageError(e.to_string()))?;
    Ok(())
}

fn frac(d: &DepthRow, e: Engine) -> f64 {
    d.disagreement
        .iter()
        .find(|(x, _)| *x == e)
        .map_or(f64::NAN, |x| x.1)
}

fn short(s: &str) -> String {
    if s.chars().count() > 40 {
        format!("{}…", s.chars().take(40).collect::<String>())
    } else {
        s.to_string()
    }
}

/// A table as markdown (`md`) or as right-aligned plain text in columns of `widths`.
fn table(
    md: bool,
    head: &[String],
    widths: &[usize],
    rows: impl Iterator<Item = Vec<String>>,
) -> String {
    let mut s = String::new();
    table_row(&mut s, md, head, widths);
    if md {
        let _ = writeln!(s, "|{}", "---:|".repeat(head.len()));
    }
    for r in rows {
        table_row(&mut s, md, &r, widths);
    }
    s
}

fn table_row(s: &mut String, md: bool, cells: &[String], widths: &[usize]) {
    if md {
        let _ = writeln!(s, "| {} |", cells.join(" | "));
    } else {
        let line: Vec<String> = cells
            .iter()
            .zip(widths)
            .map(|(c, w)| format!("{c:>w$}"))
            .collect();
        let _ = writeln!(s, "{}", line.join("  ").trim_end());
    }
}

/// A round-by-round ratio as `median× [q1, q3]` with `digits` decimals.
struct Range<'a>(&'a Stats, usize);

impl std::fmt::Display for Range<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let (s, d) = (self.0, self.1);
        write!(f, "{:.d$}× [{:.d$}, {:.d$}]", s.median, s.q1, s.q3)
    }
}
