//! Distance estimates of every engine against direct MPFR on dual numbers, the arbiter: the
//! `f64` engine, perturbation, BLA with and without the series start, at a shallow view, at
//! 1e-50, at 1e-300 and at 1e-400 (whose pixel spacing is past `f64`'s range), for Picard,
//! Mann and Jungck–Ishikawa (with a Jungck map that is not the identity), n = 2 and 3, on
//! Mandelbrot and Julia planes.
//!
//! The bar: on at least 99 % of the pixels that escape in MPFR, the engine's estimate (as a
//! vector: length and direction) is within 1e-3 of MPFR's, relative to its length. Each view's
//! median and 99th percentile of the relative difference are printed. Turning the
//! estimates on must not change a single count or smooth value.

mod common;

use common::{boundary_point, mandel, repelling_fixed_point, spec};
use jungck::core::{ComplexDecimal, Decimal, SchemeKind, SchemeParams};
use jungck::render::{Counts, DeepOptions, Engine, Plane, RenderOptions, RenderSpec, Renderer};

const LIMIT: u64 = 4 << 30;
const W: u32 = 16;
const H: u32 = 12;

fn d(s: &str) -> Decimal {
    s.parse().unwrap()
}

fn params(kind: SchemeKind, n: u32, a: &str, b: &str) -> SchemeParams {
    let mut p = SchemeParams::new(kind, n, d(a), d(b), d("1")).unwrap();
    if kind == SchemeKind::JungckIshikawa {
        p.s = ComplexDecimal::new(d("1.1"), d("0.1"));
        p.t = ComplexDecimal::new(d("0.05"), d("-0.02"));
    }
    p
}

fn render(s: &RenderSpec, engine: Engine, series: bool, de: bool) -> Counts {
    let o = RenderOptions {
        memory_limit: LIMIT,
        de,
        deep: DeepOptions {
            series,
            ..DeepOptions::default()
        },
        ..RenderOptions::engine(engine)
    };
    Renderer::new(s, &o, None).unwrap().render().unwrap()
}

/// Sorted relative differences of the estimates on the pixels that escape in `truth`
/// (a pixel whose count differs from MPFR's counts as a difference of 1).
fn differences(truth: &Counts, got: &Counts) -> Vec<f64> {
    let mut out: Vec<f64> = (0..truth.counts.len())
        .filter(|&i| truth.counts[i] < truth.max_iter)
        .map(|i| {
            if got.counts[i] != truth.counts[i] {
                return 1.0;
            }
            let (t, g) = (truth.de[i], got.de[i]);
            let len = f64::from(t[0]).hypot(f64::from(t[1]));
            let diff = f64::from(g[0] - t[0]).hypot(f64::from(g[1] - t[1]));
            if len > 0.0 { diff / len } else { diff }
        })
        .collect();
    out.sort_by(f64::total_cmp);
    out
}

fn quantile(v: &[f64], q: f64) -> f64 {
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Every engine that renders `s` against MPFR, with the bar of the module doc.
fn check(name: &str, s: &RenderSpec) {
    let truth = render(s, Engine::Mpfr, false, true);
    let exterior = truth.counts.iter().filter(|&&k| k < s.max_iter).count();
    let lengths = truth.de_lengths();
    let (lo, hi) = lengths
        .iter()
        .filter(|&&l| l > 0.0)
        .fold((f32::MAX, 0f32), |(a, b), &l| (a.min(l), b.max(l)));
    assert!(
        exterior >= truth.counts.len() / 4 && truth.distinct_counts() >= 4,
        "{name}: the view must have structure ({exterior} exterior pixels, {} distinct counts)",
        truth.distinct_counts()
    );
    assert!(
        hi > 4.0 * lo,
        "{name}: the estimates must vary ({lo}..{hi} pixels)"
    );
    let shallow = Engine::Auto.resolve(s) == Engine::F64;
    let mut engines = vec![
        (Engine::Perturbation, false),
        (Engine::Bla, false),
        (Engine::Bla, true),
    ];
    if shallow {
        engines.insert(0, (Engine::F64, false));
    }
    for (engine, series) in engines {
        let got = render(s, engine, series, true);
        let diffs = differences(&truth, &got);
        let good = diffs.iter().filter(|&&x| x <= 1e-3).count();
        eprintln!(
            "{name}: {}{}: {good} of {} exterior pixels within 1e-3; relative difference \
             median {:.1e}, 99th percentile {:.1e} (estimates {lo:.3}..{hi:.1} pixels)",
            engine.name(),
            if series { " + series" } else { "" },
            diffs.len(),
            quantile(&diffs, 0.5),
            quantile(&diffs, 0.99),
        );
        assert!(
            good as f64 >= 0.99 * diffs.len() as f64,
            "{name}: {} agrees with MPFR on only {good} of {} exterior pixels",
            engine.name(),
            diffs.len()
        );
        // The estimates change nothing else.
        let plain = render(s, engine, series, false);
        assert_eq!(plain.counts, got.counts, "{name}: {} counts", engine.name());
        let bits = |c: &Counts| c.smooth.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&plain), bits(&got), "{name}: {} smooth", engine.name());
        assert!(plain.de.is_empty());
    }
}

/// A Julia view of `p` at `c` centred on a repelling fixed point (on the Julia set, which is
/// self-similar there at every scale).
fn julia_view(p: &SchemeParams, c: &str, radius: &str, max_iter: u32) -> RenderSpec {
    let c: ComplexDecimal = c.parse().unwrap();
    let center = repelling_fixed_point(p, &c, 480);
    spec(p, Plane::Julia { c }, &center, radius, W, H, max_iter)
}

const DEPTHS: [&str; 4] = ["2e-3", "1e-50", "1e-300", "1e-400"];

#[test]
fn picard_mandelbrot_at_a_misiurewicz_point() {
    // c = i lands on a repelling 2-cycle: structure at every scale around it.
    let p = params(SchemeKind::Picard, 2, "1", "1");
    for r in DEPTHS {
        check(
            &format!("picard n=2 c=i r={r}"),
            &spec(&p, mandel(), "0+1i", r, W, H, 3000),
        );
    }
}

#[test]
fn picard_cubic_julia() {
    let p = params(SchemeKind::Picard, 3, "1", "1");
    for r in DEPTHS {
        check(
            &format!("picard n=3 julia r={r}"),
            &julia_view(&p, "-0.2+0.7i", r, 3000),
        );
    }
}

#[test]
fn mann_julia() {
    let p = params(SchemeKind::Mann, 2, "0.5", "1");
    for r in DEPTHS {
        check(
            &format!("mann n=2 a=0.5 julia r={r}"),
            &julia_view(&p, "-0.4+0.6i", r, 3000),
        );
    }
}

#[test]
fn mann_cubic_julia() {
    let p = params(SchemeKind::Mann, 3, "0.7", "1");
    for r in DEPTHS {
        check(
            &format!("mann n=3 a=0.7 julia r={r}"),
            &julia_view(&p, "0.1+0.6i", r, 3000),
        );
    }
}

#[test]
fn jungck_ishikawa_julia() {
    let p = params(SchemeKind::JungckIshikawa, 2, "0.6", "0.3");
    for r in DEPTHS {
        check(
            &format!("jungck-ishikawa n=2 julia r={r}"),
            &julia_view(&p, "-0.4+0.6i", r, 3000),
        );
    }
}

#[test]
fn jungck_ishikawa_cubic_julia() {
    let p = params(SchemeKind::JungckIshikawa, 3, "0.7", "0.4");
    for r in DEPTHS {
        check(
            &format!("jungck-ishikawa n=3 julia r={r}"),
            &julia_view(&p, "0.2+0.5i", r, 3000),
        );
    }
}

#[test]
fn mandelbrot_planes_of_mann_and_jungck_ishikawa() {
    for (kind, n, a, b, out, r) in [
        (
            SchemeKind::JungckIshikawa,
            2,
            "0.6",
            "0.3",
            ("-3", "5"),
            "1e-50",
        ),
        (SchemeKind::Mann, 3, "0.7", "1", ("0.3", "8"), "1e-20"),
    ] {
        let p = params(kind, n, a, b);
        let c = boundary_point(&p, ("0", "0"), out, r, 3000);
        check(
            &format!("{kind:?} n={n} mandelbrot r={r}"),
            &spec(&p, mandel(), &c, r, W, H, 3000),
        );
    }
}
