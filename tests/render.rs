//! The f64 render engine against MPFR per pixel (the arbiter), against the scalar f64 machine
//! bit for bit, and on the special cases of the paper's parameters (`c = −5`, unit weights, Mann).

mod common;

use common::render;
use common::{mandel, spec};
use jungck::core::complex::Cx;
use jungck::core::orbit::{OrbitOptions, Outcome, orbit};
use jungck::core::real::Real;
use jungck::core::{Decimal, SchemeKind, SchemeParams};
use jungck::mpfr::Mpfr;
use jungck::render::engine::count_scalar;
use jungck::render::{EngineOptions, Isa, Plane, RenderSpec};

const LIMIT: u64 = 1 << 30;

/// The contract's count of one pixel by MPFR at `bits`, from the identical f64 point.
fn mpfr_count(s: &RenderSpec, point: (f64, f64), bits: u32) -> u32 {
    let p = Cx::<Mpfr>::new(
        Mpfr::from_f64(point.0, &bits),
        Mpfr::from_f64(point.1, &bits),
    );
    let (c, z0) = match &s.plane {
        Plane::Julia { c } => (Cx::from_decimal(c, &bits), p),
        Plane::Mandelbrot { z0 } => (p, Cx::from_decimal(z0, &bits)),
    };
    let opts = OrbitOptions {
        iterations: s.max_iter as usize,
        tol: None,
        bailout: s.bailout.clone(),
    };
    match orbit(&s.params, &c, &z0, &opts, &bits).outcome {
        Outcome::Escaped { k } => k as u32,
        _ => s.max_iter,
    }
}

/// Pixels whose engine count differs from MPFR-200.
fn mismatches(s: &RenderSpec) -> usize {
    let counts = render(s, EngineOptions::default(), LIMIT).unwrap();
    let mut bad = 0;
    for row in 0..s.view.height {
        for col in 0..s.view.width {
            let want = mpfr_count(s, s.view.point(row, col), 200);
            if counts.counts[(row * s.view.width + col) as usize] != want {
                bad += 1;
            }
        }
    }
    bad
}

#[test]
fn counts_match_mpfr_per_pixel() {
    let ji = |n, a, b| SchemeParams::jungck_ishikawa(n, a, b).unwrap();
    let views = [
        spec(
            &ji(2, "0.5", "0.5"),
            mandel(),
            "-2.939",
            "3.37",
            24,
            18,
            200,
        ),
        spec(&ji(3, "0.4", "0.6"), mandel(), "0", "2", 20, 16, 200),
        spec(
            &ji(2, "0.8", "0.4"),
            Plane::Julia {
                c: "0.1".parse().unwrap(),
            },
            "-0.3",
            "1.5",
            24,
            18,
            300,
        ),
        spec(
            &ji(4, "0.5", "0.5"),
            Plane::Julia {
                c: "-0.2+0.3i".parse().unwrap(),
            },
            "0",
            "1.2",
            20,
            16,
            200,
        ),
    ];
    for s in &views {
        let bad = mismatches(s);
        assert!(
            bad <= 1,
            "{} n={}: {bad} pixels differ from MPFR",
            s.plane.name(),
            s.params.n
        );
    }
}

#[test]
fn the_false_corollary_pixel_stays_bounded() {
    // n = 2, α = β = ½, c = −5 is beyond R₀ = 4 yet the orbit of 0 is bounded: the engine must
    // iterate it (count = max_iter), as MPFR does.
    let s = spec(
        &SchemeParams::jungck_ishikawa(2, "0.5", "0.5").unwrap(),
        mandel(),
        "-5",
        "0.001",
        3,
        3,
        500,
    );
    let counts = render(&s, EngineOptions::default(), LIMIT).unwrap();
    assert_eq!(counts.counts[4], 500);
    assert_eq!(mpfr_count(&s, s.view.point(1, 1), 200), 500);
    assert_eq!(mismatches(&s), 0);
}

#[test]
fn unit_weights_give_the_classical_mandelbrot_set_at_half_the_count() {
    let one = Decimal::one();
    let ishikawa = SchemeParams::new(
        SchemeKind::Ishikawa,
        2,
        one.clone(),
        one.clone(),
        one.clone(),
    )
    .unwrap();
    let picard = SchemeParams::new(SchemeKind::Picard, 2, one.clone(), one.clone(), one).unwrap();
    let s = spec(&ishikawa, mandel(), "-0.75", "1.3", 32, 24, 150);
    let classic = RenderSpec {
        params: picard,
        max_iter: 300,
        ..s.clone()
    };
    let counts = render(&s, EngineOptions::default(), LIMIT).unwrap();
    for row in 0..24 {
        for col in 0..32 {
            let j = mpfr_count(&classic, s.view.point(row, col), 200);
            // x_k = z_2k, and past the radius the classical orbit grows monotonically.
            let want = j.div_ceil(2).min(150);
            assert_eq!(
                counts.counts[(row * 32 + col) as usize],
                want,
                "pixel {row},{col}"
            );
        }
    }
}

#[test]
fn mann_n2_is_the_classical_map_in_disguise() {
    // w = αx + (1−α)/2 conjugates Mann to w² + C, C = α²c + (1−α²)/4: the bounded pixels agree.
    let a = 0.6;
    let mann = SchemeParams::new(
        SchemeKind::Mann,
        2,
        "0.6".parse().unwrap(),
        Decimal::one(),
        Decimal::one(),
    )
    .unwrap();
    let s = spec(&mann, mandel(), "0", "1.6", 32, 24, 400);
    let counts = render(&s, EngineOptions::default(), LIMIT).unwrap();
    let mut disagree = 0;
    for row in 0..24 {
        for col in 0..32 {
            let (cr, ci) = s.view.point(row, col);
            let big_c = (a * a * cr + (1.0 - a * a) / 4.0, a * a * ci);
            let bits = 200;
            let picard = SchemeParams::new(
                SchemeKind::Picard,
                2,
                Decimal::one(),
                Decimal::one(),
                Decimal::one(),
            )
            .unwrap();
            let w0 = Cx::<Mpfr>::from_f64((1.0 - a) / 2.0, 0.0, &bits);
            let cc = Cx::<Mpfr>::from_f64(big_c.0, big_c.1, &bits);
            let opts = OrbitOptions {
                iterations: 400,
                tol: None,
                bailout: None,
            };
            let bounded = !matches!(
                orbit(&picard, &cc, &w0, &opts, &bits).outcome,
                Outcome::Escaped { .. }
            );
            let mann_bounded = counts.counts[(row * 32 + col) as usize] == 400;
            disagree += usize::from(bounded != mann_bounded);
        }
    }
    // Only pixels within a few hundred iterations of the boundary may disagree.
    assert!(disagree <= 8, "{disagree} of 768 pixels disagree");
}

#[test]
fn vector_engine_equals_the_scalar_machine_bit_for_bit() {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    for kind in SchemeKind::ALL {
        for n in [2, 3] {
            let p = SchemeParams::new(kind, n, d("0.7"), d("0.4"), d("0.9")).unwrap();
            for plane in [
                mandel(),
                Plane::Julia {
                    c: "-0.3+0.2i".parse().unwrap(),
                },
            ] {
                let s = spec(&p.clone(), plane, "0.1-0.2i", "1.8", 37, 5, 120);
                let plain = EngineOptions {
                    detect_cycles: false,
                    ..EngineOptions::default()
                };
                let fast = render(&s, plain, LIMIT).unwrap();
                for isa in [Isa::Avx2, Isa::Portable] {
                    let other = render(&s, EngineOptions { isa, ..plain }, LIMIT).unwrap();
                    assert_eq!(fast.counts, other.counts, "{kind} n={n} {isa:?}");
                    assert_eq!(
                        fast.smooth.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        other.smooth.iter().map(|v| v.to_bits()).collect::<Vec<_>>(),
                        "{kind} n={n} {isa:?}"
                    );
                }
                let cycles = render(&s, EngineOptions::default(), LIMIT).unwrap();
                assert_eq!(
                    fast.counts, cycles.counts,
                    "{kind} n={n}: cycle detection changed counts"
                );
                for row in 0..5 {
                    for col in 0..37 {
                        let want = count_scalar(&s, s.view.point(row, col));
                        assert_eq!(fast.counts[(row * 37 + col) as usize], want, "{kind} n={n}");
                    }
                }
            }
        }
    }
}

/// One sample of supersampling (`Renderer::displaced`) is the render of the view moved by that
/// fraction of a pixel: on the f64 engine and on BLA, whose displaced renderer keeps the first
/// one's references, tables and series start, against a fresh render of the moved view and
/// against direct MPFR of it. The moves are exact decimals (a quarter of a pixel of 1e-14).
#[test]
fn displaced_renderers_render_the_moved_view() {
    use jungck::render::{Engine, RenderOptions, Renderer};
    let picard = SchemeParams::new(
        SchemeKind::Picard,
        2,
        "1".parse().unwrap(),
        "1".parse().unwrap(),
        "1".parse().unwrap(),
    )
    .unwrap();
    let mann = SchemeParams::new(
        SchemeKind::Mann,
        2,
        "0.6".parse().unwrap(),
        "1".parse().unwrap(),
        "1".parse().unwrap(),
    )
    .unwrap();
    // (params, centre, the centre moved right and down by a quarter pixel, radius, iterations)
    let cases = [
        (
            &picard,
            "-1.759817130804847813610825010561798238244-0.012593310799749865383746631843264858450i",
            "-1.759817130804845313610825010561798238244-0.012593310799752365383746631843264858450i",
            "1e-13",
            4036,
            Engine::Bla,
        ),
        (&mann, "0.3+0.9i", "0.3125+0.8875i", "0.5", 500, Engine::F64),
    ];
    for (params, centre, moved, radius, it, engine) in cases {
        // 20 rows: a pixel is radius / 10, so a quarter pixel is a short decimal.
        let s = spec(params, mandel(), centre, radius, 32, 20, it);
        let m = spec(params, mandel(), moved, radius, 32, 20, it);
        let opts = RenderOptions::engine(engine);
        let first = Renderer::new(&s, &opts, None).unwrap();
        let displaced = first.displaced(0.25, 0.25).render().unwrap();
        let fresh = Renderer::new(&m, &opts, None).unwrap().render().unwrap();
        let mpfr = Renderer::new(&m, &RenderOptions::engine(Engine::Mpfr), None)
            .unwrap()
            .render()
            .unwrap();
        let (vs_fresh, vs_mpfr) = (
            displaced.fraction_differing(&fresh),
            displaced.fraction_differing(&mpfr),
        );
        println!(
            "{engine:?}: displaced vs fresh {vs_fresh:.4}, vs MPFR {vs_mpfr:.4}, fresh vs MPFR {:.4}",
            fresh.fraction_differing(&mpfr)
        );
        assert!(vs_mpfr <= 0.01 && vs_fresh <= 0.01, "{engine:?}");
        assert!(displaced.distinct_counts() > 20);
        // Not the undisplaced image: the move is seen.
        let centred = first.render().unwrap();
        assert!(centred.fraction_differing(&displaced) > 0.05, "{engine:?}");
    }
}
