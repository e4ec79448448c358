//! Render specs from literals and the f64 engine through the renderer, shared by the
//! cross-crate tests and the benches (`benches/deep.rs` and `benches/render.rs` include this
//! file by path).

use jungck::core::{ComplexDecimal, Decimal, SchemeKind, SchemeParams};
use jungck::mpfr::points::{Class, fixed_points};
use jungck::render::{
    Counts, Engine, EngineOptions, Plane, RenderError, RenderOptions, RenderSpec, Renderer, View,
};

/// A spec of `w`×`h` pixels about `center` with half-height `radius`, proven escape radius.
pub fn spec(
    params: &SchemeParams,
    plane: Plane,
    center: &str,
    radius: &str,
    w: u32,
    h: u32,
    max_iter: u32,
) -> RenderSpec {
    RenderSpec {
        params: params.clone(),
        plane,
        view: View {
            center: center.parse().unwrap(),
            radius: radius.parse().unwrap(),
            width: w,
            height: h,
            map: jungck_render::PixelMap::Grid,
        },
        max_iter,
        bailout: None,
    }
}

/// The parameter plane from `z0 = 0`.
pub fn mandel() -> Plane {
    Plane::Mandelbrot {
        z0: ComplexDecimal::zero(),
    }
}

/// The counts of the `f64` engine with `opts`, through the renderer.
#[allow(dead_code)] // (not every test file renders with the f64 engine)
pub fn render(s: &RenderSpec, opts: EngineOptions, limit: u64) -> Result<Counts, RenderError> {
    let o = RenderOptions {
        f64: opts,
        memory_limit: limit,
        ..RenderOptions::engine(Engine::F64)
    };
    Renderer::new(s, &o, None)?.render()
}

/// The count of the single point `c` (a 1×1 view's pixel is its centre) by direct MPFR.
#[allow(dead_code)] // (for the cross-validation tests)
fn count_at(p: &SchemeParams, c: &str, radius: &str, it: u32) -> u32 {
    let s = spec(p, mandel(), c, radius, 1, 1, it);
    let o = RenderOptions::engine(Engine::Mpfr);
    Renderer::new(&s, &o, None)
        .unwrap()
        .render()
        .unwrap()
        .counts[0]
}

/// A parameter within `radius/16` of the boundary of `{c : count(c) = it}` on the segment from
/// `inside` (which does not escape) towards `outside` (which does), by bisection in MPFR.
#[allow(dead_code)] // (for the cross-validation tests)
pub fn boundary_point(
    p: &SchemeParams,
    inside: (&str, &str),
    outside: (&str, &str),
    radius: &str,
    it: u32,
) -> String {
    let r: rug::Float = rug::Float::with_val(4000, rug::Float::parse(radius).unwrap());
    let prec = (-(r.clone().log2().to_f64())) as u32 + 200;
    let f = |s: &str| rug::Float::with_val(prec, rug::Float::parse(s).unwrap());
    let (mut a, mut b) = ((f(inside.0), f(inside.1)), (f(outside.0), f(outside.1)));
    let text = |z: &(rug::Float, rug::Float)| {
        let im = z.1.to_string_radix(10, None);
        let sign = if im.starts_with('-') { "" } else { "+" };
        format!("{}{sign}{im}i", z.0.to_string_radix(10, None))
    };
    assert_eq!(count_at(p, &text(&a), radius, it), it, "inside end escapes");
    assert!(
        count_at(p, &text(&b), radius, it) < it,
        "outside end does not escape"
    );
    let stop = rug::Float::with_val(prec, &r / 16u32);
    loop {
        let dre = rug::Float::with_val(prec, &b.0 - &a.0).abs();
        let dim = rug::Float::with_val(prec, &b.1 - &a.1).abs();
        let gap = dre + dim;
        if gap < stop {
            return text(&a);
        }
        let mid = (
            rug::Float::with_val(prec, &a.0 + &b.0) / 2u32,
            rug::Float::with_val(prec, &a.1 + &b.1) / 2u32,
        );
        if count_at(p, &text(&mid), radius, it) == it {
            a = mid;
        } else {
            b = mid;
        }
    }
}

/// A repelling fixed point of `p`'s scheme at `c` to `digits` digits, as a centre: it lies on
/// the Julia set, which is self-similar around it at every scale.
#[allow(dead_code)] // (for the deep Julia views)
pub fn repelling_fixed_point(p: &SchemeParams, c: &ComplexDecimal, digits: usize) -> String {
    let fp = fixed_points(p, c, digits).unwrap();
    let rep = fp
        .iter()
        .find(|f| f.multiplier.class == Class::Repelling)
        .expect("a repelling fixed point");
    let (re, im) = rep.point.strings(digits).unwrap();
    let sign = if im.starts_with('-') { "" } else { "+" };
    format!("{re}{sign}{im}i")
}

/// The benchmark view `benches/locations/NAME.toml` (the classical set, its centre, radius
/// 2/zoom and max-iter) at `w`×`h`.
#[allow(dead_code)] // (for the benches)
pub fn benchmark_view(name: &str, w: u32, h: u32) -> RenderSpec {
    let file = format!(
        "{}/benches/locations/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let t: toml::Table = std::fs::read_to_string(file).unwrap().parse().unwrap();
    let s = |k: &str| t[k].as_str().unwrap().to_string();
    let (re, im) = (s("real"), s("imag"));
    let zoom = s("zoom").to_ascii_lowercase();
    let (m, e) = zoom.split_once('e').unwrap();
    let radius = format!("{}e-{}", 2.0 / m.parse::<f64>().unwrap(), e);
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    let params = SchemeParams::new(SchemeKind::Picard, 2, d("1"), d("1"), d("1")).unwrap();
    let center = format!("{re}{}{im}i", if im.starts_with('-') { "" } else { "+" });
    spec(
        &params,
        mandel(),
        &center,
        &radius,
        w,
        h,
        t["iterations"].as_integer().unwrap() as u32,
    )
}
