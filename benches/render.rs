//! Throughput of the f64 escape-time engine: Ishikawa iterations per second for n = 2, 3, 4 on
//! one core and on all cores, beside a naive one-pixel-at-a-time `num_complex::Complex64` loop
//! on the same view in the same run (the ratio is the figure to quote).
//!
//! The view is inside the set, with cycle detection off, so every pixel runs `max_iter` steps
//! and the figure is the raw kernel speed; `with_cycles` shows what detection saves.

#[path = "../tests/common/mod.rs"]
#[allow(dead_code)] // (this bench uses only the renderer helper)
mod common;

use common::render;
use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use jungck::core::{ComplexDecimal, SchemeParams};
use jungck::render::{EngineOptions, Plane, RenderSpec, View};

use num_complex::Complex64;
use std::hint::black_box;
use std::time::Duration;

const LIMIT: u64 = 1 << 30;

fn spec(n: u32, size: u32, max_iter: u32) -> RenderSpec {
    RenderSpec {
        params: SchemeParams::jungck_ishikawa(n, "0.5", "0.5").unwrap(),
        plane: Plane::Mandelbrot {
            z0: ComplexDecimal::zero(),
        },
        view: View {
            center: "0.1".parse().unwrap(),
            radius: "0.05".parse().unwrap(),
            width: size,
            height: size,
            map: jungck_render::PixelMap::Grid,
        },
        max_iter,
        bailout: None,
    }
}

/// The textbook loop: one pixel at a time, `Complex64::powu`, the same escape radius.
fn naive(s: &RenderSpec) -> u64 {
    let n = s.params.n;
    let (a, b) = (0.5, 0.5);
    let r0 = jungck::core::escape::escape_radius_without_c(&s.params);
    let mut total = 0u64;
    for row in 0..s.view.height {
        for col in 0..s.view.width {
            let (re, im) = s.view.point(row, col);
            let c = Complex64::new(re, im);
            let r2 = r0.max(c.norm()).powi(2);
            let mut x = Complex64::new(0.0, 0.0);
            let mut k = 0;
            while k < s.max_iter && x.norm_sqr() <= r2 {
                let y = b * (x.powu(n) + c) + (1.0 - b) * x;
                x = a * (y.powu(n) + c) + (1.0 - a) * x;
                k += 1;
            }
            total += u64::from(k);
        }
    }
    total
}

fn bench(cr: &mut Criterion) {
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let all = rayon::ThreadPoolBuilder::new().build().unwrap();
    let plain = EngineOptions {
        detect_cycles: false,
        ..EngineOptions::default()
    };
    for n in [2u32, 3, 4] {
        let s = spec(n, 128, 1000);
        let iters = render(&s, plain, LIMIT).unwrap().iterations;
        let mut g = cr.benchmark_group(format!("ishikawa_n{n}"));
        g.sample_size(10).measurement_time(Duration::from_secs(3));
        g.throughput(Throughput::Elements(iters));
        g.bench_function("simd_1_thread", |b| {
            b.iter(|| one.install(|| render(black_box(&s), plain, LIMIT).unwrap()))
        });
        g.bench_function("simd_all_threads", |b| {
            b.iter(|| all.install(|| render(black_box(&s), plain, LIMIT).unwrap()))
        });
        g.bench_function("with_cycles_all_threads", |b| {
            b.iter(|| {
                all.install(|| render(black_box(&s), EngineOptions::default(), LIMIT).unwrap())
            })
        });
        let small = spec(n, 32, 1000);
        g.throughput(Throughput::Elements(naive(&small)));
        g.bench_function("naive_complex64_1_thread", |b| {
            b.iter(|| naive(black_box(&small)))
        });
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
