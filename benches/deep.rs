//! The deep engines, in one run so that the ratios are the figures to quote:
//!
//! - `deep_vs_mpfr`: perturbation against direct per-pixel MPFR on the same 1e-40 view (goal
//!   ≥ 300×);
//! - `bla_vs_perturbation`: BLA against plain perturbation on a view with ≥ 100 000 iterations
//!   (the `4e533` benchmark location, goal ≥ 10×);
//! - `perturbation_rate`: perturbation steps per second on one core (goal ≥ 5e8 for n = 2),
//!   Picard and Ishikawa.
//!
//! Throughput is in scheme steps of the pixels (`Counts::iterations`, BLA-skipped steps not
//! counted), so `Elements/s` is the steps actually computed per second.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use jungck::core::{Decimal, SchemeKind, SchemeParams};
use jungck::render::deep::render_deep;
use jungck::render::{DeepOptions, Engine, RenderSpec};
use std::hint::black_box;
use std::time::Duration;

const LIMIT: u64 = 8 << 30;

fn spec(kind: SchemeKind, center: &str, radius: &str, w: u32, h: u32, it: u32) -> RenderSpec {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    let (a, b) = if kind == SchemeKind::Picard {
        ("1", "1")
    } else {
        ("0.5", "0.5")
    };
    let params = SchemeParams::new(kind, 2, d(a), d(b), d("1")).unwrap();
    common::spec(&params, common::mandel(), center, radius, w, h, it)
}

fn run(s: &RenderSpec, engine: Engine) -> u64 {
    let opts = DeepOptions {
        engine,
        ..DeepOptions::default()
    };
    render_deep(black_box(s), opts, LIMIT).unwrap().0.iterations
}

/// The `4e533` location of `../shared/bench-locations` (copied: benches do not read outside
/// the repository), 64×36 pixels.
const LOC_4E533: (&str, &str) = (
    "-1.769108330407477280892306243557778483560063911862340065077878834041892971598590808442346019908868202043757985397117440428151862078674609536134158424327579445927678293493358112333445291014142\
     -0.009020688057072617600360935984947620112305584674123866889727919817129110000273070325734652748577260411641977284267953435586679185748062521452185618401720512375928279282840017325461435395900i",
    "5e-534",
);

fn deep_vs_mpfr(c: &mut Criterion) {
    let mut g = c.benchmark_group("deep_vs_mpfr");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    let s = spec(SchemeKind::Ishikawa, "0+1i", "1e-40", 32, 24, 2000);
    for e in [Engine::Perturbation, Engine::Mpfr] {
        g.throughput(Throughput::Elements(run(&s, e)));
        g.bench_function(e.name(), |b| b.iter(|| run(&s, e)));
    }
    g.finish();
}

fn bla_vs_perturbation(c: &mut Criterion) {
    let mut g = c.benchmark_group("bla_vs_perturbation");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    let s = spec(
        SchemeKind::Picard,
        LOC_4E533.0,
        LOC_4E533.1,
        64,
        36,
        120_000,
    );
    for e in [Engine::Bla, Engine::Perturbation] {
        g.bench_function(e.name(), |b| b.iter(|| run(&s, e)));
    }
    g.finish();
}

fn perturbation_rate(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let mut g = c.benchmark_group("perturbation_rate_1_thread");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for kind in [SchemeKind::Picard, SchemeKind::Ishikawa] {
        // Inside the set near c = i at 1e-20: every pixel runs max_iter plain steps.
        let center = if kind == SchemeKind::Picard {
            "-0.1+0.75i"
        } else {
            "0+1i"
        };
        let s = spec(kind, center, "1e-20", 64, 48, 4000);
        let steps = pool.install(|| run(&s, Engine::Perturbation));
        g.throughput(Throughput::Elements(steps));
        g.bench_function(kind.name(), |b| {
            b.iter(|| pool.install(|| run(&s, Engine::Perturbation)))
        });
    }
    g.finish();
}

criterion_group!(
    benches,
    deep_vs_mpfr,
    bla_vs_perturbation,
    perturbation_rate
);
criterion_main!(benches);
