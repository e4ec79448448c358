//! The deep engines (perturbation and BLA) against direct per-pixel MPFR, the arbiter, at
//! 1e-20, 1e-60, 1e-320 and past 1e-1000, for the classical set, Ishikawa with unit and with
//! fractional weights, n = 2 and 3, a Mandelbrot and a Julia plane; plus determinism across
//! thread counts, the glitch correction, and refusals.
//!
//! Every view is chosen where the set has structure at its scale (a Misiurewicz point, a
//! repelling fixed point, or a boundary point found by bisection in MPFR), and each test checks
//! that the counts vary across the image before comparing them.

mod common;

use common::{boundary_point, mandel, repelling_fixed_point, spec};
use jungck::core::{ComplexDecimal, Decimal, SchemeKind, SchemeParams};
use jungck::mpfr::reference::MIN_CYCLE_STEPS;
use jungck::render::{
    Counts, DeepError, DeepOptions, DeepStats, Engine, Plane, RenderOptions, RenderSpec, Renderer,
};

const LIMIT: u64 = 4 << 30;

fn params(kind: SchemeKind, n: u32, a: &str, b: &str) -> SchemeParams {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    SchemeParams::new(kind, n, d(a), d(b), d("1")).unwrap()
}

fn opts(engine: Engine) -> RenderOptions {
    RenderOptions {
        memory_limit: LIMIT,
        ..RenderOptions::engine(engine)
    }
}

/// `engine` with its deep settings changed by `f`.
fn tuned(engine: Engine, f: impl FnOnce(&mut DeepOptions)) -> RenderOptions {
    let mut o = opts(engine);
    f(&mut o.deep);
    o
}

/// `spec` prepared with `o` under `limit` bytes.
fn prepare(s: &RenderSpec, o: RenderOptions, limit: u64) -> Result<Renderer, DeepError> {
    Renderer::new(
        s,
        &RenderOptions {
            memory_limit: limit,
            ..o
        },
        None,
    )
}

/// The counts and the deep engine's statistics of `spec`.
fn render_deep(
    s: &RenderSpec,
    o: RenderOptions,
    limit: u64,
) -> Result<(Counts, DeepStats), DeepError> {
    let r = prepare(s, o, limit)?;
    let counts = r.render()?;
    Ok((counts, r.stats().deep.expect("a deep engine")))
}

fn render(s: &RenderSpec, engine: Engine) -> Counts {
    prepare(s, opts(engine), LIMIT).unwrap().render().unwrap()
}

fn disagreement(a: &Counts, b: &Counts) -> f64 {
    a.fraction_differing(b)
}

fn distinct(c: &Counts) -> usize {
    c.distinct_counts()
}

/// Perturbation and BLA (with and without the series start) against direct MPFR: at most
/// 0.5 % of the pixels may differ.
fn cross_validate(name: &str, s: &RenderSpec, min_distinct: usize) -> Counts {
    let truth = render(s, Engine::Mpfr);
    let (lo, hi) = (
        truth.counts.iter().min().unwrap(),
        truth.counts.iter().max().unwrap(),
    );
    assert!(
        distinct(&truth) >= min_distinct,
        "{name}: the view must have structure ({} distinct counts, {lo}..{hi})",
        distinct(&truth)
    );
    for (engine, series) in [
        (Engine::Perturbation, false),
        (Engine::Bla, false),
        (Engine::Bla, true),
    ] {
        let o = tuned(engine, |d| d.series = series);
        let (got, stats) = render_deep(s, o, LIMIT).unwrap();
        let rate = disagreement(&truth, &got);
        eprintln!(
            "{name}: {}{} vs mpfr: {:.3} % of {} pixels differ (counts {lo}..{hi}, {} distinct)",
            engine.name(),
            if series {
                format!(" (series start at {})", stats.series_steps)
            } else {
                String::new()
            },
            100.0 * rate,
            truth.counts.len(),
            distinct(&truth)
        );
        assert!(
            rate <= 0.005,
            "{name}: {} disagrees on {:.2} %",
            engine.name(),
            100.0 * rate
        );
    }
    truth
}

#[test]
fn classical_set_past_1e1000_at_a_misiurewicz_point() {
    // c = i lands on a repelling 2-cycle: the set has structure at every scale around it.
    let p = params(SchemeKind::Picard, 2, "1", "1");
    let s = spec(&p, mandel(), "0+1i", "1e-1010", 24, 18, 8000);
    cross_validate("picard c=i r=1e-1010", &s, 4);
}

/// The public "1e14" benchmark view (the classical set, a period-252 minibrot).
fn view_1e14(width: u32, height: u32, max_iter: u32) -> RenderSpec {
    let p = params(SchemeKind::Picard, 2, "1", "1");
    spec(
        &p,
        mandel(),
        "-1.759817130804847813610825010561798238244-0.01259331079974986538374663184326485845034i",
        "2e-14",
        width,
        height,
        max_iter,
    )
}

#[test]
fn a_minibrot_view_takes_one_period_of_its_nucleus_as_the_reference() {
    // The public "1e14" benchmark view (a period-252 minibrot, max_iter 4036): the centre is
    // replaced by the nucleus, whose orbit is computed for one period only, and every pixel
    // that outlives it rebases at its end (these live 1.5 to 2.6 periods).
    let s = view_1e14(32, 18, 4036);
    let (counts, stats) = render_deep(&s, opts(Engine::Bla), LIMIT).unwrap();
    let period = stats.nucleus_period.expect("the view's nucleus is found");
    assert_eq!(stats.reference_steps, vec![period as usize]);
    // Every pixel's first period is the same series of steps: computed once, as a series in
    // the pixel's Δc, through the rebase at the reference's end.
    assert!(
        stats.series_steps > period,
        "the series start ends at {}",
        stats.series_steps
    );
    let long = counts.counts.iter().filter(|&&k| k > period).count();
    assert!(
        long * 2 > counts.counts.len(),
        "only {long} pixels outlive a period"
    );
    // After the series start every pixel's BLA jumps are a few steps long with no long one
    // ahead: the pixels take those as plain steps in the vector lanes (a scalar jump costs
    // about 14 lane steps), so they take fewer than two jumps each, where they took eight.
    assert!(
        stats.bla_jumps < 2 * counts.counts.len() as u64,
        "{} BLA jumps for {} pixels",
        stats.bla_jumps,
        counts.counts.len()
    );
    cross_validate("picard 1e14 benchmark view at 32x18", &s, 50);
}

#[test]
fn ishikawa_unit_weights_1e320() {
    // α = β = 1 is T∘T, for which c = i is a Misiurewicz point too.
    let p = params(SchemeKind::Ishikawa, 2, "1", "1");
    let s = spec(&p, mandel(), "0+1i", "3e-320", 24, 18, 4000);
    cross_validate("ishikawa a=b=1 c=i r=3e-320", &s, 4);
}

#[test]
fn ishikawa_fractional_weights_n2_1e60() {
    let p = params(SchemeKind::Ishikawa, 2, "0.5", "0.5");
    let c = boundary_point(&p, ("0", "0"), ("0", "8"), "1e-60", 3000);
    let s = spec(&p, mandel(), &c, "1e-60", 24, 18, 3000);
    cross_validate("ishikawa a=b=0.5 n=2 r=1e-60", &s, 4);
}

#[test]
fn ishikawa_cubic_1e20() {
    let p = params(SchemeKind::Ishikawa, 3, "0.7", "0.4");
    let c = boundary_point(&p, ("0", "0"), ("0.3", "8"), "1e-20", 2000);
    let s = spec(&p, mandel(), &c, "1e-20", 24, 18, 2000);
    cross_validate("ishikawa a=0.7 b=0.4 n=3 r=1e-20", &s, 4);
}

/// The Julia view of Ishikawa's scheme (α = 0.6, β = 0.3, c = −0.4+0.6i) centred at its
/// repelling fixed point (340 digits): self-similar there at every scale.
fn repelling_julia_view(radius: &str, max_iter: u32) -> RenderSpec {
    let p = params(SchemeKind::Ishikawa, 2, "0.6", "0.3");
    let c: ComplexDecimal = "-0.4+0.6i".parse().unwrap();
    let center = repelling_fixed_point(&p, &c, 340);
    spec(&p, Plane::Julia { c }, &center, radius, 24, 18, max_iter)
}

#[test]
fn julia_set_1e320_at_a_repelling_fixed_point() {
    // Repelling fixed points lie on the Julia set, which is self-similar around them.
    let s = repelling_julia_view("1e-320", 4000);
    cross_validate("julia ishikawa n=2 r=1e-320", &s, 4);
}

#[test]
fn julia_interior_pixels_settle_early_and_still_match_mpfr() {
    // Interior pixels of a Julia view converge to the attracting cycle with the critical-point
    // reference they follow: their deltas shrink forever (into Fx) unless settled as interior
    // once they provably cannot grow back. The counts must not change.
    for radius in ["1e-9", "1e-40"] {
        let s = repelling_julia_view(radius, 3000);
        cross_validate(&format!("julia interior r={radius}"), &s, 4);
        let (counts, stats) = render_deep(&s, opts(Engine::Perturbation), LIMIT).unwrap();
        let interior = counts.counts.iter().filter(|&&c| c == s.max_iter).count() as u64;
        assert!(interior > 0, "the view has interior pixels");
        assert!(
            stats.settled_pixels > interior / 2,
            "r={radius}: {} of {interior} interior pixels settled",
            stats.settled_pixels
        );
        eprintln!(
            "julia interior r={radius}: {} of {interior} interior pixels settled early; \
             references of {:?} steps",
            stats.settled_pixels, stats.reference_steps
        );
        // The references fall onto the attracting cycle and end where they repeat: pixels
        // that outlive one go on around its cycle (and the counts above match MPFR).
        assert!(stats.reference_steps.iter().all(|&l| l < 3000));
    }
}

#[test]
fn pixels_go_round_a_cyclic_reference_and_match_mpfr() {
    // The basilica (Picard, c = −1) around its repelling fixed point α = (1 − √5)/2: rounded
    // to the view's precision, α maps to itself exactly, so the reference is a cycle of one
    // step; the critical point's orbit is the exact 2-cycle 0, −1 (each stored for
    // `MIN_CYCLE_STEPS` steps round). Pixels go round them before they escape or settle, in
    // scalar code and in the lanes.
    let p = params(SchemeKind::Picard, 2, "1", "1");
    let c: ComplexDecimal = "-1".parse().unwrap();
    let alpha = "-0.61803398874989484820458683436563811772030917980576286213544862270526046281890244970720720418939113748475+0i";
    let s = spec(&p, Plane::Julia { c }, alpha, "1e-30", 24, 18, 3000);
    let truth = cross_validate("picard julia c=-1 at the alpha fixed point r=1e-30", &s, 10);
    let (counts, stats) = render_deep(&s, opts(Engine::Bla), LIMIT).unwrap();
    assert!(
        stats
            .reference_steps
            .iter()
            .all(|&l| l <= MIN_CYCLE_STEPS + 4),
        "{:?}",
        stats.reference_steps
    );
    let escaped = counts.counts.iter().filter(|&&k| k < s.max_iter).count();
    assert!(escaped > 50 && counts.counts.iter().all(|&k| k > 300));
    assert!(stats.settled_pixels > 0);
    // The escaping pixels leave before the stored rounds end, and settled ones stop early:
    // with settling off the interior pixels step to max_iter, past the references' ends, so
    // they must go round, and still match MPFR.
    assert!(
        stats
            .reference_steps
            .iter()
            .all(|&l| l < s.max_iter as usize)
    );
    for engine in [Engine::Perturbation, Engine::Bla] {
        let o = tuned(engine, |d| d.settle = false);
        let (got, st) = render_deep(&s, o, LIMIT).unwrap();
        assert_eq!(st.settled_pixels, 0);
        assert!(got.counts.contains(&s.max_iter));
        let rate = disagreement(&truth, &got);
        assert!(rate <= 0.005, "{}, settling off: {rate}", engine.name());
    }
}

#[test]
fn interior_mandelbrot_pixels_settle_only_where_the_tube_is_proven() {
    // Ishikawa α = β = ½ at c = i: attracted to a fixed point, and so is every c of a 1e-40
    // disc around it. The tube of the centre's orbit holds for the whole disc, so every pixel
    // is settled on its first step (this view is all interior: its counts cannot vary; the
    // point is that they equal MPFR's while no pixel is stepped).
    let p = params(SchemeKind::Ishikawa, 2, "0.5", "0.5");
    let s = spec(&p, mandel(), "0+1i", "1e-40", 24, 18, 2000);
    let truth = render(&s, Engine::Mpfr);
    assert!(truth.counts.iter().all(|&c| c == s.max_iter));
    for engine in [Engine::Perturbation, Engine::Bla] {
        let (got, stats) = render_deep(&s, opts(engine), LIMIT).unwrap();
        assert_eq!(got.counts, truth.counts, "{}", engine.name());
        assert_eq!(stats.settled_pixels, 24 * 18, "{}", engine.name());
        assert_eq!(stats.perturbation_steps, 0, "{}", engine.name());
    }
    // The same centre at radius 1: the image reaches outside the component, the disc of `c`
    // contains escaping parameters, and no tube is proven before the reference's last steps.
    // Counts vary and still match MPFR.
    let s = spec(&p, mandel(), "0+1i", "1", 24, 18, 2000);
    cross_validate("ishikawa a=b=0.5 interior centre r=1", &s, 4);
    let (_, stats) = render_deep(&s, opts(Engine::Perturbation), LIMIT).unwrap();
    eprintln!("r=1: {} pixels settled", stats.settled_pixels);
    assert_eq!(stats.settled_pixels, 0);
}

#[test]
fn mann_1e60_rebases_onto_critical_point_references() {
    // Mann's F has critical points away from 0: they get references of their own, computed
    // when the first pixel rebases onto one.
    let p = params(SchemeKind::Mann, 2, "0.6", "1");
    let c = boundary_point(&p, ("0", "0"), ("-3", "5"), "1e-60", 3000);
    let s = spec(&p, mandel(), &c, "1e-60", 24, 18, 3000);
    let prep = prepare(&s, opts(Engine::Bla), LIMIT).unwrap();
    assert_eq!(
        prep.stats().deep.unwrap().reference_steps.len(),
        1,
        "only the main one before the pixels"
    );
    let (_, stats) = render_deep(&s, opts(Engine::Bla), LIMIT).unwrap();
    eprintln!("references computed: {:?}", stats.reference_steps);
    // Its boundary points found this way sit between two slowly escaping levels (counts
    // max_iter − 1 and max_iter): there a BLA jump that skipped the escape test of a step where
    // the reference passes just inside the escape radius moved a tenth of the pixels by one
    // count, until jumps were kept off such steps (`Bla::x2_max`).
    cross_validate("mann a=0.6 n=2 r=1e-60", &s, 2);
}

#[test]
fn ishikawa_pixels_rebase_onto_all_three_critical_point_references() {
    // A stretch of Ishikawa's boundary (α = β = ½) at 5e-32, reached by zooming towards the
    // slowest-escaping pixel: its pixels rebase onto the references of all three critical
    // points of F. Past about 1 250 iterations its counts turn chaotic: pixel (13, 10) has the
    // MPFR count 1 371, and 1 285 or 1 259 a 1e-8 or 1e-10 pixel spacing to the right (at
    // max_iter 1 250 the BLA image had it at 1 233, and after a change of the tree's
    // alignment at 1 241). So max_iter stays below that.
    let p = params(SchemeKind::Ishikawa, 2, "0.5", "0.5");
    let c = "-2.1344385302135114698176802031072916666666666666666666666666666666666666666666668\
             -0.753994790671919811409413521853125i";
    let s = spec(&p, mandel(), c, "5e-32", 24, 18, 1200);
    let (_, stats) = render_deep(&s, opts(Engine::Bla), LIMIT).unwrap();
    assert_eq!(
        stats.reference_steps.len(),
        4,
        "the main reference and the three critical points': {:?}",
        stats.reference_steps
    );
    cross_validate("ishikawa a=b=0.5 n=2 r=5e-32, critical references", &s, 100);
}

#[test]
fn glitch_correction_either_way_agrees_with_mpfr() {
    // With the critical-point references switched off, pixels that meet Pauldelbrot's test
    // near a critical point of F are recomputed in MPFR; both ways agree with MPFR, and the
    // counts of pixels that needed it are reported.
    let p = params(SchemeKind::Mann, 2, "0.6", "1");
    // (About c = i some pixels rebase onto the critical point's reference, which is then
    // computed; about −0.2+0.9i, where this test used to look, none does.)
    let s = spec(&p, mandel(), "0+1i", "0.3", 48, 36, 300);
    let truth = render(&s, Engine::Mpfr);
    let with = render_deep(&s, opts(Engine::Perturbation), LIMIT).unwrap();
    let without = render_deep(
        &s,
        tuned(Engine::Perturbation, |d| d.critical_references = false),
        LIMIT,
    )
    .unwrap();
    eprintln!(
        "glitches: {} pixels corrected by critical-point references; {} recomputed in MPFR \
         without them",
        with.1.corrected_pixels, without.1.mpfr_pixels
    );
    assert!(with.1.reference_steps.len() > 1);
    assert!(disagreement(&truth, &with.0) <= 0.005);
    assert!(disagreement(&truth, &without.0) <= 0.005);
}

#[test]
fn shallow_views_agree_with_mpfr_and_the_f64_engine() {
    let p = params(SchemeKind::Ishikawa, 2, "0.5", "0.5");
    let s = spec(&p, mandel(), "-2+0.5i", "1.5", 40, 30, 200);
    let truth = render(&s, Engine::Mpfr);
    assert!(distinct(&truth) > 10);
    for e in [Engine::Perturbation, Engine::Bla] {
        assert!(disagreement(&truth, &render(&s, e)) <= 0.005, "{e:?}");
    }
    let f64_counts = render(&s, Engine::F64);
    assert!(disagreement(&truth, &f64_counts) <= 0.005);
}

#[test]
fn the_same_bytes_whatever_the_thread_count() {
    let p = params(SchemeKind::Picard, 2, "1", "1");
    let s = spec(&p, mandel(), "0+1i", "1e-400", 40, 30, 6000);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&s, Engine::Bla))
    };
    let (one, two) = (run(1), run(2));
    assert_eq!(one.counts, two.counts);
    let bits = |c: &Counts| c.smooth.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
}

#[test]
fn impossible_requests_are_refused_with_the_number() {
    let p = params(SchemeKind::Picard, 2, "1", "1");
    let s = spec(&p, mandel(), "0+1i", "1e-100", 16, 16, 1000);
    let low = tuned(Engine::Bla, |d| d.precision = Some(100));
    match prepare(&s, low, LIMIT) {
        Err(DeepError::PrecisionTooLow { given: 100, need }) => assert!(need > 332),
        other => panic!("{:?}", other.err()),
    }
    let long = spec(&p, mandel(), "0+1i", "1e-100", 16, 16, 100_000_000);
    match prepare(&long, opts(Engine::Bla), 1 << 30) {
        Err(e @ DeepError::TooLarge { .. }) => assert!(e.to_string().contains("MiB")),
        other => panic!("{:?}", other.err()),
    }
    // A centre with 100 000 digits: the precision follows the radius, not the digits.
    let digits = format!("-1.{}", "3".repeat(100_000));
    let s = spec(&p, mandel(), &digits, "1e-30", 4, 4, 100);
    let prep = prepare(&s, opts(Engine::Bla), LIMIT).unwrap();
    assert!(prep.bits().unwrap() < 300, "{:?}", prep.bits());
}

/// The memory limit refuses what the orbits cannot fit, before computing them; a BLA table
/// that does not fit is left out (that reference's pixels take plain perturbation steps: the
/// counts of the perturbation engine, exactly), and a reference far shorter than max_iter (a
/// nucleus of one period) gets its table however large max_iter is.
#[test]
fn tables_fit_the_memory_left_by_the_orbits() {
    // A Julia view's reference: from the repelling fixed point the orbit falls onto an
    // attracting cycle and ends where it repeats exactly (the critical points' orbits too;
    // a short cycle is stored several rounds, but never past max_iter). Its four orbits are counted at max_iter (~190 kB each) before they are
    // computed; at the smallest limit that admits them (to 8 KiB) no table fits beside them.
    let s = repelling_julia_view("1e-30", 1000);
    let plain = tuned(Engine::Bla, |d| d.series = false);
    let small = (64..)
        .map(|k| k << 13)
        .find(|&l| prepare(&s, plain, l).is_ok())
        .unwrap();
    match prepare(&s, plain, small - (8 << 10)) {
        Err(e @ DeepError::TooLarge { .. }) => {
            assert!(e.to_string().contains("orbits"), "{e}")
        }
        other => panic!("{:?}", other.err()),
    }
    let (skipped, st) = render_deep(&s, plain, small).unwrap();
    assert!(st.reference_steps[0] <= 1000, "{:?}", st.reference_steps);
    assert_eq!(st.tables_skipped as usize, st.reference_steps.len());
    assert_eq!((st.bla_jumps, st.bla_steps), (0, 0));
    let pert = tuned(Engine::Perturbation, |d| d.series = false);
    let (reference, _) = render_deep(&s, pert, LIMIT).unwrap();
    assert!(distinct(&reference) >= 4, "the view must have structure");
    assert_eq!(skipped.counts, reference.counts);
    let (_, full) = render_deep(&s, plain, LIMIT).unwrap();
    assert_eq!(full.tables_skipped, 0);
    assert!(full.bla_jumps > 0);
    // The 1e14 benchmark view at max_iter 2 000 000: a table of max_iter steps would need
    // about 2.4 GB, the nucleus's one period (252 steps) needs 0.3 MB.
    let s = view_1e14(16, 9, 2_000_000);
    let (counts, st) = render_deep(&s, opts(Engine::Bla), 1 << 30).unwrap();
    assert_eq!(st.reference_steps, vec![252]);
    assert_eq!(st.tables_skipped, 0);
    assert!(st.bla_jumps > 0);
    assert!(distinct(&counts) >= 4);
}

/// `--check-mpfr`'s sampled check reports exactly the sampled pixels where a full direct MPFR
/// render differs: none for MPFR's own counts, and every pixel that was changed on purpose.
#[test]
fn the_sampled_mpfr_check_finds_exactly_the_differing_pixels() {
    use jungck::render::check::{CheckControl, check_against_mpfr, sample_pixels};
    let p = params(SchemeKind::Ishikawa, 3, "0.7", "0.4");
    let c = boundary_point(&p, ("0", "0"), ("0.3", "8"), "1e-20", 2000);
    let s = spec(&p, mandel(), &c, "1e-20", 24, 18, 2000);
    let truth = render(&s, Engine::Mpfr);
    let n = 150;
    let sample = sample_pixels(24, 18, n);
    let check = |counts: &Counts| {
        check_against_mpfr(&s, None, counts, n, LIMIT, &CheckControl::default())
            .unwrap()
            .expect("not cancelled")
    };
    let clean = check(&truth);
    assert_eq!((clean.sampled, clean.agreeing()), (n, n));
    // Change every third sampled pixel and one pixel outside the sample.
    let mut bad = truth.clone();
    let changed: Vec<(u32, u32)> = sample.iter().copied().step_by(3).collect();
    for &(r, col) in &changed {
        bad.counts[r as usize * 24 + col as usize] += 1;
    }
    let outside = (0..18u32)
        .flat_map(|r| (0..24u32).map(move |col| (r, col)))
        .find(|px| !sample.contains(px))
        .unwrap();
    bad.counts[outside.0 as usize * 24 + outside.1 as usize] += 1;
    let found = check(&bad);
    let listed: Vec<(u32, u32)> = found.disagreements.iter().map(|d| (d.row, d.col)).collect();
    assert_eq!(listed, changed);
    assert!(found.disagreements.iter().all(|d| d.count == d.mpfr + 1));
    // An engine's image: the check's verdict is the full comparison's on the sample.
    let bla = render(&s, Engine::Bla);
    let want: Vec<(u32, u32)> = sample
        .iter()
        .copied()
        .filter(|&(r, col)| {
            let i = r as usize * 24 + col as usize;
            bla.counts[i] != truth.counts[i]
        })
        .collect();
    let got: Vec<(u32, u32)> = check(&bla)
        .disagreements
        .iter()
        .map(|d| (d.row, d.col))
        .collect();
    eprintln!(
        "sampled check of the BLA image: {} of {n} differ",
        got.len()
    );
    assert_eq!(got, want);
}

/// `s` with its centre moved by `(dx, dy)` radii and its radius multiplied by `zoom`, in MPFR.
fn moved(s: &RenderSpec, dx: f64, dy: f64, zoom: f64) -> RenderSpec {
    let parse = |d: &Decimal| rug::Float::parse(d.to_string()).unwrap();
    let r = rug::Float::with_val(4000, parse(&s.view.radius));
    let prec = (-(r.clone().log2().to_f64())).max(0.0) as u32 + 200;
    let at = |d: &Decimal, by: f64| {
        let mut v = rug::Float::with_val(prec, parse(d));
        v += rug::Float::with_val(prec, &r * by);
        v.to_string_radix(10, None)
    };
    let (re, im) = (at(&s.view.center.re, dx), at(&s.view.center.im, dy));
    let sign = if im.starts_with('-') { "" } else { "+" };
    let mut t = s.clone();
    t.view.center = format!("{re}{sign}{im}i").parse().unwrap();
    t.view.radius = rug::Float::with_val(prec, &r * zoom)
        .to_string_radix(10, Some(20))
        .parse()
        .unwrap();
    t
}

#[test]
fn pans_and_zooms_reuse_the_references_and_match_mpfr() {
    // An explorer's next view, on the references of the one before: the MPFR orbits, tables
    // and tubes are not recomputed (the renderers share them), and the counts still agree
    // with direct MPFR, on a Mandelbrot view whose reference is a nucleus off the centre, a
    // Mandelbrot view at 1e-320, and a Julia view at 1e-320 (where every pan outgrows the
    // series start's disc, so the derived view computes its own).
    let picard = view_1e14(24, 18, 4036);
    let ishikawa = spec(
        &params(SchemeKind::Ishikawa, 2, "1", "1"),
        mandel(),
        "0+1i",
        "3e-320",
        24,
        18,
        4000,
    );
    let julia = repelling_julia_view("1e-320", 4000);
    for (name, base) in [
        ("picard 1e14", &picard),
        ("ishikawa 1e-320", &ishikawa),
        ("julia 1e-320", &julia),
    ] {
        // An explorer's references: a disc twice the view's, and precision for a few decades
        // deeper.
        let need = jungck::render::deep::bits_needed(base) as u32;
        let margin = tuned(Engine::Bla, |d| {
            d.disc_margin = 2.0;
            d.precision = Some(need + 16);
        });
        let first = prepare(base, margin, LIMIT).unwrap();
        let steps = first.stats().deep.unwrap().reference_steps;
        for (what, dx, dy, zoom) in [
            ("a 10 % pan", 0.27, 0.0, 1.0),
            ("a diagonal pan", -0.2, 0.3, 1.0),
            ("a zoom in at the corner", 0.6, -0.5, 0.5),
            ("a zoom out", 0.0, 0.0, 1.6),
        ] {
            let next = moved(base, dx, dy, zoom);
            let derived = first
                .reuse(&next)
                .unwrap()
                .unwrap_or_else(|| panic!("{name}: {what} is within reach"));
            assert!(derived.shares_references(&first), "{name}: {what}");
            let got = derived.render().unwrap();
            let stats = derived.stats().deep.unwrap();
            // The main orbit is the first one's; a critical point's, built when a pixel first
            // needs it, is built once for all of them.
            assert_eq!(stats.reference_steps[0], steps[0], "{name}: {what}");
            assert_eq!(
                first.stats().deep.unwrap().reference_steps,
                stats.reference_steps,
                "{name}: {what}: the same references"
            );
            let truth = render(&next, Engine::Mpfr);
            assert!(distinct(&truth) >= 4, "{name}: {what}: structure");
            let rate = disagreement(&truth, &got);
            eprintln!(
                "{name}, {what}: derived vs mpfr {:.3} % differ (series start {})",
                100.0 * rate,
                stats.series_steps
            );
            assert!(
                rate <= 0.005,
                "{name}: {what}: {:.2} % differ",
                100.0 * rate
            );
        }
    }
    // Out of reach: past the disc of a Mandelbrot view's references, another max-iter, the
    // f64 engine.
    let tight = prepare(&picard, opts(Engine::Bla), LIMIT).unwrap();
    assert!(
        tight
            .reuse(&moved(&picard, 0.0, 0.0, 2.0))
            .unwrap()
            .is_none()
    );
    // Past the references' precision.
    let deep = prepare(&ishikawa, opts(Engine::Bla), LIMIT).unwrap();
    assert!(
        deep.reuse(&moved(&ishikawa, 0.0, 0.0, 1e-3))
            .unwrap()
            .is_none()
    );
    // Past the disc below f64's range (where the disc and the reach are 0 in f64): a pan by
    // a hundred radii at 3e-320 and at 1e-400.
    for radius in ["3e-320", "1e-400"] {
        let mut s = ishikawa.clone();
        s.view.radius = radius.parse().unwrap();
        let wide = tuned(Engine::Bla, |d| d.disc_margin = 2.0);
        let r = prepare(&s, wide, LIMIT).unwrap();
        let near = r.reuse(&moved(&s, 0.1, 0.0, 1.0)).unwrap();
        assert!(near.is_some(), "{radius}");
        let far = r.reuse(&moved(&s, 100.0, 0.0, 1.0)).unwrap();
        assert!(far.is_none(), "{radius}");
    }
    let mut other = picard.clone();
    other.max_iter += 1;
    assert!(tight.reuse(&other).unwrap().is_none());
    let shallow = spec(&picard.params, mandel(), "-0.5+0i", "1", 16, 12, 100);
    let f64_renderer = Renderer::new(&shallow, &opts(Engine::F64), None).unwrap();
    assert!(
        f64_renderer
            .reuse(&moved(&shallow, 0.1, 0.0, 1.0))
            .unwrap()
            .is_none()
    );
}
