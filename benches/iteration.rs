//! Cost of one scheme step in each number type (the same generic code for all of them), so that
//! regressions in the core, the extended-exponent type or the MPFR wrapper show up in
//! `cargo bench`. These are the kernels `jungck bench` times (its "iteration_cost" table):
//! Picard, Mann and Ishikawa (one, two and three `T` per step), n = 2, 3, 4, in f32, f64, `Fx`
//! and MPFR at 53 to 16384 bits.
//!
//! Reported per step: the orbit of Table 1's start point at `c = 0.1+0.1i` is iterated `STEPS`
//! times; it converges to a fixed point off the real axis, so the operands keep their size and
//! no component decays into the subnormals (as the imaginary part does for the paper's real c).

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use jungck::core::complex::Cx;
use jungck::core::real::Real;
use jungck::core::scheme::Machine;
use jungck::core::{ComplexDecimal, Decimal, Fx, SchemeKind, SchemeParams};
use jungck::mpfr::Mpfr;
use std::hint::black_box;

const STEPS: u64 = 200;

fn start<R: Real>(p: &SchemeParams, ctx: &R::Ctx) -> Machine<R> {
    let c: ComplexDecimal = "0.1+0.1i".parse().unwrap();
    let z0: ComplexDecimal = "-0.3124999945+0.7942708667i".parse().unwrap();
    let mut m = Machine::new(p, &Cx::from_decimal(&c, ctx), ctx);
    m.set_x(&Cx::from_decimal(&z0, ctx));
    m
}

fn bench_type<R: Real>(c: &mut Criterion, label: &str, ctx: R::Ctx, degrees: &[u32]) {
    let half: Decimal = "0.5".parse().unwrap();
    for kind in [SchemeKind::Picard, SchemeKind::Mann, SchemeKind::Ishikawa] {
        let mut g = c.benchmark_group(format!("{}_step/{label}", kind.name()));
        g.throughput(Throughput::Elements(STEPS));
        for &n in degrees {
            let p = SchemeParams::new(kind, n, half.clone(), half.clone(), half.clone()).unwrap();
            g.bench_with_input(BenchmarkId::from_parameter(n), &p, |b, p| {
                let m0 = start::<R>(p, &ctx);
                b.iter(|| {
                    let mut m = m0.clone();
                    // `steps` dispatches once, then runs the monomorphised scheme loop.
                    m.steps(kind, STEPS);
                    black_box(m.x().re.to_f64())
                })
            });
        }
        g.finish();
    }
}

fn iteration_cost(c: &mut Criterion) {
    bench_type::<f32>(c, "f32", (), &[2, 3, 4]);
    bench_type::<f64>(c, "f64", (), &[2, 3, 4]);
    bench_type::<Fx>(c, "fx", (), &[2, 3, 4]);
    for bits in [53u32, 64, 128, 256, 512, 1024, 4096, 16384] {
        bench_type::<Mpfr>(c, &format!("mpfr{bits}"), bits, &[2, 4]);
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(10).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = iteration_cost
}
criterion_main!(benches);
