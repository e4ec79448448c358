//! Cross-crate precision tests: the same generic formulas in f32, f64 and MPFR, with MPFR at a
//! much higher precision as the arbiter.

use jungck::core::complex::Cx;
use jungck::core::orbit::{Orbit, OrbitOptions, Outcome, orbit};
use jungck::core::paper::TABLES;
use jungck::core::real::Real;
use jungck::core::{ComplexDecimal, SchemeKind, SchemeParams};
use jungck::mpfr::Mpfr;

fn opts(iterations: usize) -> OrbitOptions {
    OrbitOptions {
        iterations,
        tol: None,
        bailout: None,
    }
}

fn run<R: Real>(p: &SchemeParams, c: &str, z0: &str, n: usize, ctx: &R::Ctx) -> Orbit<R> {
    let c: ComplexDecimal = c.parse().unwrap();
    let z0: ComplexDecimal = z0.parse().unwrap();
    orbit(
        p,
        &Cx::from_decimal(&c, ctx),
        &Cx::from_decimal(&z0, ctx),
        &opts(n),
        ctx,
    )
}

/// |a − b| in f64, with `b` the MPFR reference (difference taken in MPFR, so the reference's
/// digits beyond f64 count).
fn err<R: Real>(a: &Cx<R>, b: &Cx<Mpfr>, bits: u32) -> f64 {
    let digits = jungck::core::real::digits_for_bits(R::precision(&a.re.ctx())) + 2;
    let to_m = |x: &R| Mpfr::from_decimal(&x.to_sci(digits).parse().unwrap(), &bits);
    let mut dr = to_m(&a.re);
    dr.sub_assign(&b.re);
    let mut di = to_m(&a.im);
    di.sub_assign(&b.im);
    dr.to_f64().hypot(di.to_f64())
}

#[test]
fn f32_f64_and_mpfr256_agree_to_their_precision_where_the_map_contracts() {
    for t in &TABLES {
        let p = t.params();
        let steps = t.rows.iter().map(|r| r.0).max().unwrap() - 1;
        let reference = run::<Mpfr>(&p, t.c, t.z0, steps, &1024);
        let a = run::<f32>(&p, t.c, t.z0, steps, &());
        let b = run::<f64>(&p, t.c, t.z0, steps, &());
        let m = run::<Mpfr>(&p, t.c, t.z0, steps, &256);
        let (mut w32, mut w64, mut w256) = (0f64, 0f64, 0f64);
        for k in 0..=steps {
            let r = &reference.points[k];
            let scale = r.re.to_f64().hypot(r.im.to_f64()).max(1.0);
            w32 = w32.max(err(&a.points[k], r, 1024) / scale);
            w64 = w64.max(err(&b.points[k], r, 1024) / scale);
            w256 = w256.max(err(&m.points[k], r, 1024) / scale);
        }
        eprintln!(
            "{}: max relative error f32 {w32:.2e}, f64 {w64:.2e}, mpfr-256 {w256:.2e}",
            t.id
        );
        // A contracting orbit keeps the error at a small multiple of the unit roundoff.
        assert!(
            w32 < 64.0 * f64::from(f32::EPSILON),
            "{}: f32 {w32:e}",
            t.id
        );
        assert!(w64 < 64.0 * f64::EPSILON, "{}: f64 {w64:e}", t.id);
        assert!(w256 < 64.0 * 2f64.powi(-255), "{}: mpfr-256 {w256:e}", t.id);
        // And the precisions are really different: f32 is not secretly computed in f64.
        assert!(w32 > 1e3 * w64, "{}: f32 {w32:e} vs f64 {w64:e}", t.id);
    }
}

/// On a chaotic orbit the f64 error grows until it is as large as the orbit. The error is
/// reported, not asserted small; the reference itself is checked against a run at twice its
/// precision.
#[test]
fn f64_error_on_a_chaotic_orbit_is_measured_against_mpfr_1024() {
    // Picard n = 2, c = −2: the real dynamics is the doubling map, Lyapunov exponent ln 2.
    let one = jungck::core::Decimal::one();
    let p = SchemeParams::new(SchemeKind::Picard, 2, one.clone(), one.clone(), one).unwrap();
    let steps = 200;
    let r1024 = run::<Mpfr>(&p, "-2", "0.3", steps, &1024);
    let r2048 = run::<Mpfr>(&p, "-2", "0.3", steps, &2048);
    let f = run::<f64>(&p, "-2", "0.3", steps, &());
    assert_eq!(r1024.outcome, Outcome::Completed);
    let mut first_bad = None;
    // Linearised error growth: e_k ≈ e_0 · Π_{j<k} |T'(x_j)| with T'(x) = 2x and e_0 the
    // rounding of z0 = 0.3 to f64.
    let mut predicted = None;
    let mut growth = 0.3 * f64::EPSILON / 2.0; // at most half an ulp of 0.3
    for k in 0..=steps {
        if predicted.is_none() && growth > 1e-6 {
            predicted = Some(k);
        }
        growth *= 2.0 * r1024.points[k].re.to_f64().abs();
        let ref_err = err(&r1024.points[k], &r2048.points[k], 2048);
        assert!(
            ref_err < 1e-200,
            "the 1024-bit reference is good at k = {k}"
        );
        let e = err(&f.points[k], &r1024.points[k], 1024);
        if first_bad.is_none() && e > 1e-6 {
            first_bad = Some(k);
        }
        if k % 10 == 0 {
            eprintln!("chaotic orbit: k = {k:3}  |x_k(f64) - x_k(mpfr-1024)| = {e:.3e}");
        }
    }
    let k = first_bad.expect("f64 loses the chaotic orbit within 200 steps");
    let est = predicted.expect("the linearised error passes 1e-6");
    eprintln!("f64 departs from MPFR-1024 by > 1e-6 at k = {k} (linearised estimate {est})");
    assert!(k.abs_diff(est) <= 8, "measured {k}, estimated {est}");
}

#[test]
fn the_paper_tables_reproduce_in_mpfr() {
    for t in &TABLES {
        for r in t.reproduce::<Mpfr>(&256) {
            assert!(
                r.matches(),
                "{} row {}: {} vs {}",
                t.id,
                r.row,
                r.ours,
                r.printed
            );
        }
    }
}

#[test]
fn unit_weights_give_the_classical_orbit_at_every_precision() {
    // α = β = 1: x_k = z_{2k} of z ↦ z² + c exactly, also in MPFR.
    let one = jungck::core::Decimal::one();
    let p = SchemeParams::new(
        SchemeKind::Ishikawa,
        2,
        one.clone(),
        one.clone(),
        one.clone(),
    )
    .unwrap();
    let q = SchemeParams::new(SchemeKind::Picard, 2, one.clone(), one.clone(), one).unwrap();
    let a = run::<Mpfr>(&p, "-0.5+0.3i", "0", 50, &300);
    let b = run::<Mpfr>(&q, "-0.5+0.3i", "0", 100, &300);
    for k in 0..=50 {
        assert_eq!(a.points[k], b.points[2 * k], "k = {k}");
    }
}

#[test]
fn mann_n2_is_conjugate_to_the_classical_quadratic_map() {
    // w = αx + (1−α)/2 turns Mann's x' = (1−α)x + α(x² + c) into w' = w² + C with
    // C = α²c + (1−α²)/4.
    let d = |s: &str| s.parse::<jungck::core::Decimal>().unwrap();
    let p = SchemeParams::new(SchemeKind::Mann, 2, d("0.3"), d("1"), d("1")).unwrap();
    let bits = 400;
    let x = run::<Mpfr>(&p, "0.2+0.1i", "0.1-0.2i", 40, &bits);
    let alpha = Mpfr::from_f64(0.3, &bits);
    let a = Mpfr::from_decimal(&d("0.3"), &bits);
    assert_ne!(alpha, a, "the weight is parsed exactly, not via f64");
    let half_one_minus = {
        let mut h = Mpfr::one(&bits);
        h.sub_assign(&a);
        h.0 /= 2;
        h
    };
    let w_of = |z: &Cx<Mpfr>| {
        let mut w = z.clone();
        w.scale_assign(&a);
        w.re.add_assign(&half_one_minus);
        w
    };
    // C = α²c + (1−α²)/4.
    let c = Cx::<Mpfr>::from_decimal(&"0.2+0.1i".parse().unwrap(), &bits);
    let mut a2 = a.clone();
    a2.mul_assign(&a);
    let mut cc = c.clone();
    cc.scale_assign(&a2);
    let mut q = Mpfr::one(&bits);
    q.sub_assign(&a2);
    q.0 /= 4;
    cc.re.add_assign(&q);
    let mut w = w_of(&x.points[0]);
    let mut s = jungck::core::complex::Scratch::new(&bits);
    for k in 1..=40 {
        w.sqr_assign(&mut s);
        w.add_assign(&cc);
        let e = err(&w, &w_of(&x.points[k]), bits);
        assert!(e < 1e-100, "k = {k}: {e:e}");
    }
}

/// Real Newton on p^n − p + c written out in MPFR arithmetic, independently of the root
/// finder: the reference for the paper's limits.
fn newton_real(n: u32, c: f64, start: f64, bits: u32) -> Mpfr {
    let mut p = Mpfr::from_f64(start, &bits);
    let c = Mpfr::from_decimal(&jungck::core::Decimal::from_f64(c).unwrap(), &bits);
    let (mut v, mut d, mut pw) = (Mpfr::zero(&bits), Mpfr::zero(&bits), Mpfr::zero(&bits));
    for _ in 0..40 {
        pw.set(&Mpfr::one(&bits));
        for _ in 1..n {
            pw.mul_assign(&p);
        }
        // v = p^n − p + c, d = n p^(n−1) − 1
        v.assign_mul(&pw, &p);
        v.sub_assign(&p);
        v.add_assign(&c);
        d.set(&pw);
        d.mul_assign(&Mpfr::from_f64(f64::from(n), &bits));
        d.sub_assign(&Mpfr::one(&bits));
        v.div_assign(&d);
        p.sub_assign(&v);
    }
    p
}

#[test]
fn the_papers_limits_to_200_certified_digits() {
    use jungck::mpfr::points::{Class, fixed_points};
    for (n, prefix) in [
        (2u32, "1.1270166537925831148"),
        (3, "1.0103125788101081768"),
        (4, "1.001004022140976"),
    ] {
        let table = TABLES.iter().find(|t| t.n == n).unwrap();
        let p = table.params();
        let c: ComplexDecimal = table.c.parse().unwrap();
        let fps = fixed_points(&p, &c, 200).unwrap();
        let limit = fps
            .iter()
            .find(|f| f.multiplier.class == Class::Attracting)
            .expect("the orbits of the paper converge, so one fixed point attracts");
        let (re, im) = limit.point.strings(200).unwrap();
        assert!(re.starts_with(prefix), "n = {n}: {re}");
        assert!(limit.point.parts(200).unwrap()[1].exact_zero, "{im}");
        // An independent computation at 1200 bits agrees in every printed digit.
        let indep = newton_real(n, 0.1, 0.1, 1200);
        assert_eq!(re, indep.to_sci(200), "n = {n}");
        // The printed value satisfies the equation to the printed accuracy.
        let printed: jungck::core::Decimal = re.parse().unwrap();
        let x = Mpfr::from_decimal(&printed, &1200);
        let mut r = x.clone();
        for _ in 1..n {
            r.mul_assign(&x);
        }
        r.sub_assign(&x);
        r.add_assign(&Mpfr::from_decimal(&"0.1".parse().unwrap(), &1200));
        assert!(
            r.to_f64().abs() < 1e-200,
            "n = {n}: residual {}",
            r.to_sci(5)
        );
        // The orbits of the paper's tables end next to this limit.
        let rows = table.reproduce::<f64>(&());
        let last = rows.last().unwrap();
        let end: f64 = last.exact_re.parse().unwrap();
        assert!((end.abs() - limit.point.z.re.to_f64()).abs() < 1e-3);
    }
}

mod properties {
    //! The generic formulas in f64 against MPFR-256 on random inputs: one step of every scheme.
    use super::*;
    use jungck::core::scheme::Machine;
    use proptest::prelude::*;

    fn weight() -> impl Strategy<Value = String> {
        (1u32..=1000).prop_map(|k| format!("{}", f64::from(k) / 1000.0))
    }

    proptest! {
        #[test]
        fn one_step_in_f64_matches_mpfr(
            kind in 0usize..10, n in 2u32..=4,
            a in weight(), b in weight(), g in weight(),
            x in (-1.0f64..1.0, -1.0f64..1.0), c in (-1.0f64..1.0, -1.0f64..1.0),
        ) {
            let d = |s: &str| s.parse::<jungck::core::Decimal>().unwrap();
            let p = SchemeParams::new(SchemeKind::ALL[kind], n, d(&a), d(&b), d(&g)).unwrap();
            let step = |bits: u32| -> (f64, f64) {
                let cm = Cx::<Mpfr>::from_f64(c.0, c.1, &bits);
                let mut m = Machine::new(&p, &cm, &bits);
                m.set_x(&Cx::from_f64(x.0, x.1, &bits));
                m.steps(p.kind, 1);
                m.x().to_f64()
            };
            let mut m = Machine::<f64>::new(&p, &Cx::new(c.0, c.1), &());
            m.set_x(&Cx::new(x.0, x.1));
            m.steps(p.kind, 1);
            let got = m.x().to_f64();
            let want = step(256);
            // Each value in a step is at most 2^6 in modulus here; a few dozen roundings.
            let tol = 1e-13 * (1.0 + want.0.hypot(want.1));
            prop_assert!((got.0 - want.0).hypot(got.1 - want.1) <= tol, "{got:?} vs {want:?}");
        }
    }
}
