//! What the image-quality options cost on the standard views, in one run so that the ratios
//! are the figures to quote (`cargo bench --bench quality`):
//!
//! - `plain`: the counts and smooth values of a prepared renderer (references, tables and the
//!   series start are built once, outside the timing: they do not depend on the options);
//! - `de`: the same with distance estimates (goal: ≤ 1.6× `plain` at 4e533 and 1e50);
//! - `samples4`: `plain` plus three displaced renders on the same references, what
//!   `--samples 4` computes (goal: ≈ 4× `plain`).
//!
//! 160×90 pixels of the 1e50 and 4e533 locations of `benches/locations`, all threads.

#[path = "../tests/common/mod.rs"]
mod common;

use common::benchmark_view as location;
use criterion::{Criterion, criterion_group, criterion_main};
use jungck::render::colour::sample_offset;
use jungck::render::{RenderOptions, Renderer};
use std::hint::black_box;
use std::time::Duration;

fn quality(c: &mut Criterion) {
    let mut g = c.benchmark_group("quality");
    g.sample_size(10).measurement_time(Duration::from_secs(8));
    for name in ["1e50", "4e533"] {
        let spec = location(name, 160, 90);
        let opts = |de| RenderOptions {
            de,
            ..RenderOptions::default()
        };
        let plain = Renderer::new(&spec, &opts(false), None).unwrap();
        let de = Renderer::new(&spec, &opts(true), None).unwrap();
        let displaced: Vec<Renderer> = (1..4)
            .map(|i| {
                let (dx, dy) = sample_offset(i);
                plain.displaced(dx, dy)
            })
            .collect();
        g.bench_function(format!("{name}/plain"), |b| {
            b.iter(|| black_box(plain.render().unwrap().iterations))
        });
        g.bench_function(format!("{name}/de"), |b| {
            b.iter(|| black_box(de.render().unwrap().iterations))
        });
        g.bench_function(format!("{name}/samples4"), |b| {
            b.iter(|| {
                let mut n = plain.render().unwrap().iterations;
                for r in &displaced {
                    n += r.render().unwrap().iterations;
                }
                black_box(n)
            })
        });
    }
    g.finish();
}

criterion_group!(benches, quality);
criterion_main!(benches);
