//! The edges of the range renders take ([`RenderSpec::check_range`]): just inside, every
//! engine agrees with direct per-pixel MPFR on every pixel; just outside, the request is
//! refused with the parameter's name and the range that works, never rendered wrong.
//!
//! Past f64's square root (1.3e154) an escape test in `f64` can no longer tell escape from
//! none: before the range existed, `julia --c 1e300` and `--bailout 1e200` rendered counts off
//! by one against MPFR, and `--alpha 1e-400` panicked in the framing.

mod common;

use common::{mandel, spec};
use jungck::core::{ComplexDecimal, Decimal, SchemeKind, SchemeParams};
use jungck::render::check::{CheckControl, check_against_mpfr};
use jungck::render::{Engine, Plane, RenderOptions, RenderSpec, Renderer};

const LIMIT: u64 = 1 << 30;

fn d(s: &str) -> Decimal {
    s.parse().unwrap()
}

fn cx(s: &str) -> ComplexDecimal {
    s.parse().unwrap()
}

fn scheme(kind: SchemeKind, n: u32, a: &str, b: &str, g: &str) -> SchemeParams {
    SchemeParams::new(kind, n, d(a), d(b), d(g)).unwrap()
}

fn ishikawa() -> SchemeParams {
    scheme(SchemeKind::JungckIshikawa, 2, "0.5", "0.5", "1")
}

fn julia(c: &str) -> Plane {
    Plane::Julia { c: cx(c) }
}

/// Views at the edges of the range, each named by what it pushes there.
fn edge_views() -> Vec<(&'static str, RenderSpec)> {
    let sp = |p: &SchemeParams, plane: Plane, c: &str, r: &str| spec(p, plane, c, r, 24, 16, 200);
    let with_bailout = |mut s: RenderSpec, b: &str| {
        s.bailout = Some(d(b));
        s
    };
    let jungck_s = |s: &str, t: &str, a: &str| {
        scheme(SchemeKind::JungckIshikawa, 2, a, "0.5", "1")
            .with_jungck_s(cx(s), cx(t))
            .unwrap()
    };
    let p = ishikawa();
    vec![
        ("|c| near 1e145", sp(&p, julia("9e144"), "0", "1e72")),
        (
            "complex c near 1e145",
            sp(&p, julia("-3e144+1e144i"), "0", "2e72"),
        ),
        (
            "bailout near 1e145, Mandelbrot",
            with_bailout(sp(&p, mandel(), "0", "2"), "9e144"),
        ),
        (
            "bailout near 1e145, Julia",
            with_bailout(sp(&p, julia("0.1"), "0", "2"), "9e144"),
        ),
        (
            "escape radius near 1e145 from alpha",
            sp(
                &scheme(SchemeKind::Mann, 2, "3e-145", "1", "1"),
                mandel(),
                "0",
                "1e100",
            ),
        ),
        (
            "alpha 1e-300 with n = 64",
            sp(
                &scheme(SchemeKind::Ishikawa, 64, "1e-300", "0.5", "1"),
                julia("0.1"),
                "0",
                "2",
            ),
        ),
        (
            "|s| 1e-299",
            sp(&jungck_s("1e-299", "0", "0.5"), julia("0.1"), "0", "1"),
        ),
        (
            "|s| 1e100",
            sp(&jungck_s("1e100", "0", "1e-40"), julia("0.1"), "0", "1"),
        ),
        (
            "|t| near 1e145",
            sp(
                &jungck_s("1", "1e144", "0.5"),
                julia("0.1"),
                "1e144",
                "1e140",
            ),
        ),
        (
            "Mandelbrot centre near 1e150",
            sp(&p, mandel(), "1e149", "1e140"),
        ),
        (
            "Julia centre near 1e150",
            sp(&p, julia("0.1"), "1e149", "1e140"),
        ),
        (
            "|z0| near 1e145",
            sp(&p, Plane::Mandelbrot { z0: cx("1e144") }, "0", "2"),
        ),
        (
            "Noor n = 5 far out",
            sp(
                &scheme(SchemeKind::Noor, 5, "0.5", "0.5", "0.5"),
                mandel(),
                "-1e149",
                "3e148",
            ),
        ),
    ]
}

#[test]
fn every_engine_agrees_with_mpfr_at_the_edges_of_the_range() {
    for (what, s) in edge_views() {
        s.check_range()
            .unwrap_or_else(|e| panic!("{what} is inside: {e}"));
        for engine in [Engine::F64, Engine::Perturbation, Engine::Bla] {
            let opts = RenderOptions {
                memory_limit: LIMIT,
                ..RenderOptions::engine(engine)
            };
            let counts = Renderer::new(&s, &opts, None)
                .and_then(|r| r.render())
                .unwrap_or_else(|e| panic!("{what}, {engine:?}: {e}"));
            let pixels = counts.counts.len();
            let check =
                check_against_mpfr(&s, None, &counts, pixels, LIMIT, &CheckControl::default())
                    .unwrap()
                    .expect("not cancelled");
            assert_eq!(
                check.agreeing(),
                check.sampled,
                "{what}, {engine:?}: {:?}",
                &check.disagreements[..check.disagreements.len().min(5)]
            );
        }
    }
}

#[test]
fn just_outside_the_range_is_refused_by_name() {
    let p = ishikawa();
    let sp = |p: &SchemeParams, plane: Plane, c: &str, r: &str| spec(p, plane, c, r, 24, 16, 200);
    let mut big_bailout = sp(&p, mandel(), "0", "2");
    big_bailout.bailout = Some(d("1e145"));
    let cases: Vec<(RenderSpec, &str)> = vec![
        (sp(&p, julia("1e145"), "0", "1"), "invalid c = 1e145"),
        (sp(&p, julia("1e400"), "0", "1"), "invalid c = 1e400"),
        (big_bailout, "invalid bailout"),
        (
            sp(
                &scheme(SchemeKind::JungckIshikawa, 2, "1e-400", "0.5", "1"),
                mandel(),
                "0",
                "2",
            ),
            "invalid alpha = 1e-400: renders take 1e-300 <= alpha <= 1",
        ),
        (
            sp(
                &scheme(SchemeKind::Noor, 2, "0.5", "0.5", "1e-100000"),
                mandel(),
                "0",
                "2",
            ),
            "invalid gamma",
        ),
        (
            sp(
                &scheme(SchemeKind::Mann, 2, "1e-150", "1", "1"),
                mandel(),
                "0",
                "2",
            ),
            "escape radius",
        ),
        (
            sp(
                &ishikawa().with_jungck_s(cx("1e400"), cx("0")).unwrap(),
                julia("0.1"),
                "0",
                "1",
            ),
            "invalid jungck_s",
        ),
        (
            sp(
                &ishikawa().with_jungck_s(cx("1"), cx("1e145")).unwrap(),
                julia("0.1"),
                "0",
                "1",
            ),
            "invalid jungck_t",
        ),
        (sp(&p, mandel(), "1e150", "1"), "invalid center"),
        (sp(&p, mandel(), "0", "1e150"), "invalid radius"),
        (
            sp(&p, Plane::Mandelbrot { z0: cx("1e145i") }, "0", "2"),
            "invalid z0",
        ),
    ];
    for (s, words) in cases {
        for engine in [
            Engine::Auto,
            Engine::F64,
            Engine::Perturbation,
            Engine::Bla,
            Engine::Mpfr,
        ] {
            let opts = RenderOptions {
                memory_limit: LIMIT,
                ..RenderOptions::engine(engine)
            };
            let e = Renderer::new(&s, &opts, None)
                .err()
                .unwrap_or_else(|| panic!("{words}: {engine:?} accepted it"));
            assert!(e.to_string().contains(words), "{engine:?}: {e}");
        }
        let e = jungck::render::frame::auto_frame(&s, 24, 16, LIMIT).unwrap_err();
        assert!(e.to_string().contains(words), "framing: {e}");
    }
    // A weight the scheme does not use is not held against it.
    let picard = scheme(SchemeKind::Picard, 2, "1e-400", "1e-400", "1e-400");
    sp(&picard, mandel(), "0", "2").check_range().unwrap();
}
