//! Zoom frames against still renders: a frame resampled from the exponential-map strips at
//! radius `r` is compared with a direct still render of the same view and size, at a shallow,
//! a 1e-50 and a 1e-300 frame, for Picard and for Jungck–Ishikawa. The strips' samples lie
//! up to half a frame pixel from the pixels' centres (the rings are cut by angle and log
//! radius), so a pixel on a steep slope of the counts may differ; the goal is at most 1 % of
//! the pixels differing by more than one count, at one sample per pixel.

mod common;

use common::{mandel, repelling_fixed_point, spec};
use jungck::core::{ComplexDecimal, Decimal, SchemeKind, SchemeParams};
use jungck::render::colour::{Colourer, Colouring};
use jungck::render::{Counts, Plane, RenderOptions, RenderSpec, Renderer};
use jungck_zoom::{Assembler, FrameTable, Geometry, StripRenderer};

const W: u32 = 320;
const H: u32 = 180;

/// The counts of the frame at `r_frame` of a zoom from `r_start` to `r_end` about `end`'s
/// centre (rendering only the strips that frame needs), and the still of that frame's view.
fn frame_and_still(
    end: &RenderSpec,
    r_start: &str,
    r_frame: &str,
    density: f64,
) -> (Counts, Counts) {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    let (r_start, r_frame) = (d(r_start), d(r_frame));
    let ln = |r: &Decimal| jungck::mpfr::polar::ln_abs(r).unwrap();
    let x_end = ln(&end.view.radius) - ln(&r_start);
    let x = ln(&r_frame) - ln(&r_start);
    let (w, h) = (end.view.width, end.view.height);
    let g = Geometry::new(w, h, density, x_end).unwrap();
    let mut strips = StripRenderer::new(&g, end, &r_start, RenderOptions::default());
    let table = FrameTable::new(w, h, &[(0.0, 0.0)]);
    let (range, flat) = g.needs(x, table.ln_range());
    let flat = flat.then(|| strips.render(g.strips, None).unwrap().unwrap());
    let col = Colouring::default();
    let any = flat.clone().unwrap_or_else(|| {
        strips
            .render(range.expect("strips or the flat image").0, None)
            .unwrap()
            .unwrap()
    });
    let colourer = Colourer::new(&any, &col);
    let asm = Assembler {
        geometry: &g,
        table: &table,
        colourer: &colourer,
        per_frame: false,
    };
    let mut sources = Vec::new();
    let first = range.map_or(0, |r| r.0);
    if let Some((a, b)) = range {
        for j in a..=b {
            let c = strips.render(j, None).unwrap().unwrap();
            sources.push(asm.source(j, c));
        }
    }
    let flat = flat.map(|c| asm.source(g.strips, c));
    let list: Vec<_> = sources.iter().collect();
    let frame = asm.frame(x, first, &list, flat.as_ref());
    // The still of the frame's radius, as the frames' timeline computes it.
    let mut still = end.clone();
    still.view.radius = jungck::mpfr::polar::times_exp(&r_start, x, 40);
    assert_eq!(
        still.view.radius.rounded_significant(12),
        r_frame.rounded_significant(12)
    );
    let s = Renderer::new(&still, &RenderOptions::default(), None)
        .unwrap()
        .render()
        .unwrap();
    let f = Counts {
        counts: frame.counts,
        ..s.clone()
    };
    (f, s)
}

/// The share of pixels whose counts differ by more than one, printed with the view's name.
fn compare(name: &str, end: &RenderSpec, r_start: &str, r_frame: &str) -> f64 {
    let (f, s) = frame_and_still(end, r_start, r_frame, 1.0);
    assert!(s.distinct_counts() >= 8, "{name}: the view needs structure");
    let beyond_one = |a: &[u32], b: &[u32]| {
        let n = a.iter().zip(b).filter(|(a, b)| a.abs_diff(**b) > 1).count();
        n as f64 / a.len() as f64
    };
    let share = beyond_one(&f.counts, &s.counts);
    // How steep the view is at this size: the same measure between each pixel of the still
    // and its right-hand neighbour.
    let w = s.width as usize;
    let (left, right): (Vec<u32>, Vec<u32>) = s
        .counts
        .chunks(w)
        .flat_map(|row| row.windows(2).map(|p| (p[0], p[1])))
        .unzip();
    eprintln!(
        "{name}: frame at r = {r_frame} vs still, {}x{}: {:.3} % of pixels differ by more than \
         1 count ({:.2} % differ at all; counts {}..{}; neighbouring pixels of the still \
         differ by more than 1 at {:.2} %)",
        s.width,
        s.height,
        100.0 * share,
        100.0 * f.fraction_differing(&s),
        s.counts.iter().min().unwrap(),
        s.counts.iter().max().unwrap(),
        100.0 * beyond_one(&left, &right)
    );
    share
}

fn params(kind: SchemeKind, a: &str, b: &str) -> SchemeParams {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    SchemeParams::new(kind, 2, d(a), d(b), d("1")).unwrap()
}

/// The view the zoom ends at: `center` at `r_end`, frame-sized.
fn end(p: &SchemeParams, center: &str, r_end: &str, max_iter: u32) -> RenderSpec {
    spec(p, mandel(), center, r_end, W, H, max_iter)
}

const GOAL: f64 = 0.01;

#[test]
fn picard_frames_match_stills_shallow_1e50_and_1e300() {
    // c = i lands on a repelling 2-cycle: the set has structure at every scale around it.
    let p = params(SchemeKind::Picard, "1", "1");
    let c = "0+1i";
    // The whole set's boundary is the steepest part of any frame; at 640×360 its pixels are as
    // fine as the deep frames' at 320×180.
    let mut shallow = end(&p, c, "1e-4", 3000);
    (shallow.view.width, shallow.view.height) = (640, 360);
    let mut worst = compare("picard c=i shallow", &shallow, "4", "1.5");
    let deep = end(&p, c, "1e-53", 3000);
    worst = worst.max(compare("picard c=i 1e-50", &deep, "4", "1e-50"));
    let deepest = end(&p, c, "1e-303", 3000);
    worst = worst.max(compare("picard c=i 1e-300", &deepest, "4", "1e-300"));
    assert!(worst <= GOAL, "{:.3} % > {GOAL}", 100.0 * worst);
}

/// Jungck–Ishikawa's Julia set (α = 0.6, β = 0.3, c = −0.4+0.6i) about its repelling fixed
/// point (340 digits), where it is self-similar at every scale.
fn repelling_julia(r_end: &str) -> RenderSpec {
    let p = params(SchemeKind::JungckIshikawa, "0.6", "0.3");
    let c: ComplexDecimal = "-0.4+0.6i".parse().unwrap();
    let center = repelling_fixed_point(&p, &c, 340);
    spec(&p, Plane::Julia { c }, &center, r_end, W, H, 3000)
}

#[test]
fn jungck_ishikawa_frames_match_stills_shallow_1e50_and_1e300() {
    let mut worst = compare(
        "jungck-ishikawa julia shallow",
        &repelling_julia("1e-4"),
        "3",
        "1",
    );
    worst = worst.max(compare(
        "jungck-ishikawa julia 1e-50",
        &repelling_julia("1e-53"),
        "2",
        "1e-50",
    ));
    worst = worst.max(compare(
        "jungck-ishikawa julia 1e-300",
        &repelling_julia("1e-303"),
        "2",
        "1e-300",
    ));
    assert!(worst <= GOAL, "{:.3} % > {GOAL}", 100.0 * worst);
}

/// The last frame: its centre from the flat image, its rings from the last strips.
#[test]
fn the_last_frame_joins_the_flat_image_and_the_strips() {
    let p = params(SchemeKind::Picard, "1", "1");
    let share = compare(
        "picard c=i last frame",
        &end(&p, "0+1i", "1e-20", 3000),
        "4",
        "1e-20",
    );
    assert!(share <= GOAL, "{:.3} %", 100.0 * share);
}
