//! Cost of one scheme step in each number type (the same generic code for all of them), so that
//! regressions in the core or the MPFR wrapper show up in `cargo bench`.
//!
//! Reported per step: the orbit of Table 1's start point is iterated `STEPS` times; the orbit
//! converges, so the operands keep their size and the timing is stable.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use jungck::core::complex::Cx;
use jungck::core::real::Real;
use jungck::core::scheme::{Ishikawa, Machine};
use jungck::core::{ComplexDecimal, SchemeParams};
use jungck::mpfr::Mpfr;
use std::hint::black_box;

const STEPS: u64 = 1000;

fn steps<R: Real>(p: &SchemeParams, ctx: &R::Ctx) -> Machine<R> {
    let c: ComplexDecimal = "0.1".parse().unwrap();
    let z0: ComplexDecimal = "-0.3124999945+0.7942708667i".parse().unwrap();
    let mut m = Machine::new(p, &Cx::from_decimal(&c, ctx), ctx);
    m.set_x(&Cx::from_decimal(&z0, ctx));
    m
}

fn bench_type<R: Real>(c: &mut Criterion, label: &str, ctx: R::Ctx) {
    let mut g = c.benchmark_group(format!("ishikawa_step/{label}"));
    g.throughput(Throughput::Elements(STEPS));
    for n in [2u32, 3, 4] {
        let p = SchemeParams::jungck_ishikawa(n, "0.5", "0.5").unwrap();
        let p = SchemeParams {
            kind: jungck::core::SchemeKind::Ishikawa,
            ..p
        };
        g.bench_with_input(BenchmarkId::from_parameter(n), &p, |b, p| {
            let m0 = steps::<R>(p, &ctx);
            b.iter(|| {
                let mut m = m0.clone();
                for _ in 0..STEPS {
                    m.step::<Ishikawa>();
                }
                black_box(m.x().re.to_f64())
            })
        });
    }
    g.finish();
}

fn iteration_cost(c: &mut Criterion) {
    bench_type::<f32>(c, "f32", ());
    bench_type::<f64>(c, "f64", ());
    for bits in [53u32, 256, 1024] {
        bench_type::<Mpfr>(c, &format!("mpfr{bits}"), bits);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = iteration_cost
}
criterion_main!(benches);
