//! What one octave of a zoom video costs by strips and frame by frame, at several depths of
//! the 1e50 benchmark view's centre (classical set, its max-iter), in one run so that the
//! ratios are the figures to quote (`cargo bench --bench zoom`):
//!
//! - `strip`: one octave strip of a 320×180 video (1 007 × 111 samples), rendered on its
//!   group's references (prepared once, outside the timing, as a video pays it once per eight
//!   octaves);
//! - `still`: one 320×180 still at the strip's depth, with its own preparation, as rendering a
//!   video frame by frame pays it: an octave at 30 frames per second is 30 of them;
//! - `frame`: assembling one frame from the strips it needs (colours precomputed per strip).
//!
//! `scripts/zoom-cost.sh` measures the whole 1280×720 video both ways, whole processes.

#[path = "../tests/common/mod.rs"]
mod common;

use criterion::{Criterion, criterion_group, criterion_main};
use jungck::core::Decimal;
use jungck::render::colour::{Colourer, Colouring};
use jungck::render::{RenderOptions, RenderSpec, Renderer};
use jungck_zoom::{Assembler, FrameTable, Geometry, StripRenderer};
use std::hint::black_box;
use std::time::Duration;

const W: u32 = 320;
const H: u32 = 180;

/// The 1e50 benchmark view's centre and max-iter, at radius `r_end`, `W`×`H`.
fn view(r_end: &str) -> RenderSpec {
    let mut v = common::benchmark_view("1e50", W, H);
    v.view.radius = r_end.parse().unwrap();
    v
}

fn zoom(c: &mut Criterion) {
    let mut g = c.benchmark_group("zoom");
    g.sample_size(10).measurement_time(Duration::from_secs(6));
    let end = view("2e-50");
    let r_start: Decimal = "2".parse().unwrap();
    let ln = |r: &Decimal| jungck::mpfr::polar::ln_abs(r).unwrap();
    let geometry = Geometry::new(W, H, 1.0, ln(&end.view.radius) - ln(&r_start)).unwrap();
    let table = FrameTable::new(W, H, &[(0.0, 0.0)]);
    for octaves in [5u32, 40, 100, 160] {
        let x = -f64::from(octaves) * std::f64::consts::LN_2;
        let (range, _) = geometry.needs(x, table.ln_range());
        let (first, last) = range.unwrap();
        let mut strips = StripRenderer::new(&geometry, &end, &r_start, RenderOptions::default());
        // The group's preparation, outside the timing.
        strips.render(first, None).unwrap();
        g.bench_function(format!("strip/{octaves}-octaves"), |b| {
            b.iter(|| black_box(strips.render(first, None).unwrap()))
        });
        let mut still = end.clone();
        still.view.radius = jungck::mpfr::polar::times_exp(&r_start, x, 40);
        g.bench_function(format!("still/{octaves}-octaves"), |b| {
            b.iter(|| {
                let r = Renderer::new(&still, &RenderOptions::default(), None).unwrap();
                black_box(r.render().unwrap())
            })
        });
        let counts: Vec<_> = (first..=last)
            .map(|j| strips.render(j, None).unwrap().unwrap())
            .collect();
        let col = Colouring::default();
        let colourer = Colourer::new(&counts[0], &col);
        let asm = Assembler {
            geometry: &geometry,
            table: &table,
            colourer: &colourer,
            per_frame: false,
        };
        let sources: Vec<_> = counts
            .into_iter()
            .zip(first..)
            .map(|(c, j)| asm.source(j, c))
            .collect();
        let list: Vec<_> = sources.iter().collect();
        g.bench_function(format!("frame/{octaves}-octaves"), |b| {
            b.iter(|| black_box(asm.frame(x, first, &list, None)))
        });
    }
    g.finish();
}

criterion_group!(benches, zoom);
criterion_main!(benches);
