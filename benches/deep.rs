//! The deep engines, in one run so that the ratios are the figures to quote:
//!
//! - `deep_vs_mpfr`: perturbation against direct per-pixel MPFR on the same 1e-40 views (goal
//!   ≥ 300×): one all interior, one on the boundary;
//! - `bla_vs_perturbation`: BLA against plain perturbation on a view with ≥ 100 000 iterations
//!   (the `4e533` benchmark location, 32×18, kernels only: the shared reference and the table
//!   are built once; goal ≥ 10×);
//! - `perturbation_rate`: perturbation steps per second on one core (goal ≥ 5e8 for n = 2),
//!   Picard and Ishikawa.
//!
//! Throughput is in scheme steps of the pixels (`Counts::iterations`, BLA-skipped steps not
//! counted), so `Elements/s` is the steps actually computed per second.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use jungck::core::{Decimal, SchemeKind, SchemeParams};
use jungck::render::{Engine, RenderOptions, RenderSpec, Renderer};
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

fn run(s: &RenderSpec, opts: RenderOptions) -> u64 {
    let r = Renderer::new(black_box(s), &opts, None).unwrap();
    r.render().unwrap().iterations
}

fn engine(engine: Engine) -> RenderOptions {
    RenderOptions {
        memory_limit: LIMIT,
        ..RenderOptions::engine(engine)
    }
}

/// The `4e533` location of `benches/locations` with every digit of its centre (a centre cut
/// to 190 digits is another place at this radius, where all pixels have the same count).
const LOC_4E533: (&str, &str) = (
    "-1.7691083304074772808923062435577784835600639118623400650778788340418929715985908084423\
     4601990886820204375798539711744042815186207867460953613415842432757944592767829349335811\
     2333445291014142565932118624495970123204844421824353001868066369287727901987459220461426\
     8420905821786062918666635035342611915658806880066347282330639604002596506287211145256744\
     7461778249159612483961826938045120616222919425540724435314735525341255820663672868054494\
     8343043687334876817161811548434128474621486997968757044320805797353787079320992599433404\
     96912407404389999999999999999999998\
     -0.0090206880570726176003609359849476201123055846741238668897279198171291100002730703257\
     3465274857726041164197728426795343558667918574806252145218561840172051237592827928284001\
     7325461435395900347333831678867372709608373937732035861376732233573306124188011779554347\
     2467270322925169006099066989627478449886024284049770185184903331804575294502523633927531\
     5448898727818174162698044355889583608736485127229946909629832632750839622459160046934443\
     9018862266215051078424481599350178419410453543640423233428241935033928198320388056103242\
     79071648713679999999999999999999998i",
    "5e-534",
);

fn deep_vs_mpfr(c: &mut Criterion) {
    let mut g = c.benchmark_group("deep_vs_mpfr");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    // `interior`: every pixel is inside the component of c = i, and perturbation settles
    // each on its first step (docs/math.md §8.3a): the reference and its tube are the cost.
    // `boundary`: a point of the boundary on the imaginary axis (bisection in MPFR, counts
    // 294..2000, 33 distinct): the pixels are stepped, so this is the ratio per step.
    for (view, center) in [
        ("interior", "0+1i"),
        (
            "boundary",
            "0+2.55097200171445327730006759123830226942198704i",
        ),
    ] {
        let s = spec(SchemeKind::Ishikawa, center, "1e-40", 32, 24, 2000);
        for e in [Engine::Perturbation, Engine::Mpfr] {
            g.throughput(Throughput::Elements(run(&s, engine(e)).max(1)));
            g.bench_function(format!("{view}/{}", e.name()), |b| {
                b.iter(|| run(&s, engine(e)))
            });
        }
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
        32,
        18,
        120_000,
    );
    // The kernels: the reference (one period of the nucleus, the same for both) and the BLA
    // table are computed once, outside the timed loop.
    for e in [Engine::Bla, Engine::Perturbation] {
        let prep = Renderer::new(&s, &engine(e), None).unwrap();
        g.bench_function(e.name(), |b| {
            b.iter(|| black_box(prep.render().unwrap().iterations))
        });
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
        // Inside the set near c = i at 1e-20: every pixel runs max_iter plain steps, with
        // settling off (on, every pixel settles at its first step, and the bench would time
        // no steps at all).
        let center = if kind == SchemeKind::Picard {
            "-0.1+0.75i"
        } else {
            "0+1i"
        };
        let s = spec(kind, center, "1e-20", 64, 48, 4000);
        let mut opts = engine(Engine::Perturbation);
        opts.deep.settle = false;
        let steps = pool.install(|| run(&s, opts));
        let all = u64::from(s.view.width * s.view.height * s.max_iter);
        assert!(
            steps * 10 >= all * 9,
            "{}: {steps} of {all} steps: the view no longer measures plain steps",
            kind.name()
        );
        g.throughput(Throughput::Elements(steps));
        g.bench_function(kind.name(), |b| b.iter(|| pool.install(|| run(&s, opts))));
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
