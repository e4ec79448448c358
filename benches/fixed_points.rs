//! Certified fixed points at high precision: the targets of the fixed-point issue are 1 000
//! digits of all roots for n = 7 under 1 s and 10 000 digits for n = 2 under 5 s.

use criterion::{Criterion, criterion_group, criterion_main};
use jungck::core::{ComplexDecimal, SchemeParams};
use jungck::mpfr::points::fixed_points;
use std::hint::black_box;
use std::time::Duration;

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("fixed_points");
    g.sample_size(10).measurement_time(Duration::from_secs(3));
    let cases = [
        (7u32, "0.1+0.2i", 1000usize),
        (2, "0.1", 10_000),
        (7, "0.1+0.2i", 10_000),
    ];
    for (n, cv, digits) in cases {
        let p = SchemeParams::jungck_ishikawa(n, "0.5", "0.5").unwrap();
        let cz: ComplexDecimal = cv.parse().unwrap();
        g.bench_function(format!("n{n}_{digits}_digits"), |b| {
            b.iter(|| fixed_points(black_box(&p), &cz, digits).unwrap())
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
