//! The deep engines (perturbation, BLA) against direct per-pixel MPFR, the arbiter, from
//! shallow views to past 1e-1000.

use jungck::core::{ComplexDecimal, Decimal, SchemeKind, SchemeParams};
use jungck::render::deep::render_deep;
use jungck::render::{Counts, DeepOptions, Engine, Plane, RenderSpec, View};

const LIMIT: u64 = 4 << 30;

fn spec(params: SchemeParams, plane: Plane, center: &str, radius: &str, w: u32, h: u32, it: u32) -> RenderSpec {
    RenderSpec {
        params,
        plane,
        view: View {
            center: center.parse().unwrap(),
            radius: radius.parse().unwrap(),
            width: w,
            height: h,
        },
        max_iter: it,
        bailout: None,
    }
}

fn mandel() -> Plane {
    Plane::Mandelbrot { z0: ComplexDecimal::zero() }
}

fn run(s: &RenderSpec, engine: Engine) -> Counts {
    let opts = DeepOptions { engine, ..DeepOptions::default() };
    let (c, st) = render_deep(s, opts, LIMIT).unwrap();
    eprintln!("{engine:?}: {st:?}");
    c
}

fn disagreement(a: &Counts, b: &Counts) -> f64 {
    let d = a.counts.iter().zip(&b.counts).filter(|(x, y)| x != y).count();
    d as f64 / a.counts.len() as f64
}

fn distinct(c: &Counts) -> usize {
    let mut v = c.counts.clone();
    v.sort();
    v.dedup();
    v.len()
}

#[test]
fn shallow_sanity() {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    for (kind, a, b) in [(SchemeKind::Picard, "1", "1"), (SchemeKind::Ishikawa, "0.5", "0.5")] {
        let p = SchemeParams::new(kind, 2, d(a), d(b), d("1")).unwrap();
        let s = spec(p, mandel(), "-0.75+0.1i", "0.05", 32, 24, 500);
        let m = run(&s, Engine::Mpfr);
        let pt = run(&s, Engine::Perturbation);
        let bl = run(&s, Engine::Bla);
        eprintln!("{kind:?}: distinct {} pert {} bla {}", distinct(&m), disagreement(&m, &pt), disagreement(&m, &bl));
    }
}
