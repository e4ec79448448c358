//! Unit tests of the deep engines' internals: lanes against scalar code, the memo against the
//! lookup, rebasing, settling.

use super::*;
use crate::view::test_spec;
use jungck_core::SchemeKind;

/// Mann's `F` (α = 0.6) has a critical point at `−(1−α)/(2α) = −1/3`, away from the main
/// start 0, so it gets a reference of its own when a pixel first needs it.
fn mann_view() -> RenderSpec {
    test_spec(SchemeKind::Mann, "0.6", "-0.75+0.1i", "1e-30", (4, 4), 500)
}

#[test]
fn a_cancelled_critical_reference_is_not_kept_and_builds_later() {
    let p = Prepared::new(
        &mann_view(),
        Engine::Bla,
        DeepOptions::default(),
        1 << 30,
        None,
    )
    .unwrap();
    assert_eq!(p.shared.critical.len(), 1, "{:?}", p.shared.critical);
    assert!(p.shared.refs[1].get().is_none(), "lazy");
    let raised = AtomicBool::new(true);
    assert!(p.reference_or_build(1, Some(&raised)).is_none());
    assert!(
        p.shared.refs[1].get().is_none(),
        "a cancelled build leaves the slot empty"
    );
    let r = p.reference_or_build(1, None).expect("not cancelled");
    assert_eq!(r.start, p.shared.critical[0]);
    assert!(r.orbit.len() > 1);
    // Built once: a raised flag no longer matters.
    let again = p
        .reference_or_build(1, Some(&raised))
        .expect("already built");
    assert!(std::ptr::eq(r, again));
}

/// Renders `spec` row by row with 1, 2, 4 and 8 lanes and requires the same counts,
/// smooth-value bits, plain steps and BLA jumps from each (so the AVX2 and AVX-512 kernels
/// give the same image), in a view whose counts vary.
/// Returns the jumps and the pixels settled early.
fn lanes_agree<S: Scheme>(name: &str, spec: &RenderSpec, o: DeepOptions) -> (Prepared, u64, u64) {
    use crate::lanes::Lanes;
    let p = Prepared::new(spec, Engine::Bla, o, 1 << 30, None).unwrap();
    let rc = RowCtx::new(&p, None);
    let (w, h) = (spec.view.width as usize, spec.view.height);
    // Counts, smooth-value bits, plain steps, jumps, pixels settled early.
    type Image = (Vec<u32>, Vec<u32>, u64, u64, u64);
    fn image<S: Scheme, L: Simd>(rc: &RowCtx, w: usize, h: u32) -> Image {
        let totals = Totals::default();
        let (mut counts, mut smooth) = (vec![0u32; w], vec![0f32; w]);
        let (mut all, mut bits, mut steps) = (Vec::new(), Vec::new(), 0);
        for row in 0..h {
            let sp = Span {
                row,
                cols: crate::engine::Cols::ALL,
                counts: &mut counts,
                smooth: &mut smooth,
                de: &mut [],
            };
            steps += deep_row_lanes::<S, L, false>(
                rc,
                sp,
                &totals,
                plain_steps::<S, L, false>,
                &mut Memos::new(),
            );
            all.extend_from_slice(&counts);
            bits.extend(smooth.iter().map(|v| v.to_bits()));
        }
        let load = |a: &AtomicU64| a.load(Ordering::Relaxed);
        (
            all,
            bits,
            steps,
            load(&totals.bla_jumps),
            load(&totals.settled),
        )
    }
    let one = image::<S, Lanes<1>>(&rc, w, h);
    for (n, other) in [
        (2, image::<S, Lanes<2>>(&rc, w, h)),
        (4, image::<S, Lanes<4>>(&rc, w, h)),
        (8, image::<S, Lanes<8>>(&rc, w, h)),
    ] {
        let differ = one.0.iter().zip(&other.0).filter(|(a, b)| a != b).count();
        let smooth = one.1.iter().zip(&other.1).filter(|(a, b)| a != b).count();
        assert_eq!(
            (differ, smooth, other.2, other.3),
            (0, 0, one.2, one.3),
            "{name}: {n} lanes against 1: differing counts, smooth values; steps, jumps"
        );
    }
    // (Not vacuous: the counts vary, and the pixels step.)
    let (lo, hi) = (one.0.iter().min().unwrap(), one.0.iter().max().unwrap());
    eprintln!(
        "{name}: counts {lo}..{hi}, {} steps, {} jumps, {} settled",
        one.2, one.3, one.4
    );
    assert!(hi > lo && one.2 > 0, "{name}");
    (p, one.3, one.4)
}

/// `Pixel::escape_now` finishes pixels that come back from their lane without the scalar
/// code: wherever it answers, the scalar driver must give the same exit, count and `x`
/// bit for bit. The pixels go through the scalar code's handoffs and the plain steps a
/// lane takes in between, and both are asked at every index.
#[test]
fn an_escape_seen_in_a_lane_is_the_one_scalar_code_finds() {
    use jungck_core::scheme::Picard;
    let spec = test_spec(
        SchemeKind::Picard,
        "1",
        "-1.759817130804847813610825010561798238244-0.012593310799749865383746631843264858450i",
        "2e-14",
        (24, 14),
        4036,
    );
    let p = Prepared::new(&spec, Engine::Bla, DeepOptions::default(), 1 << 30, None).unwrap();
    let rc = RowCtx::new(&p, None);
    let mut m64 = f64_machine(&p.spec, p.c_f64);
    let mut memo = JumpMemo::new();
    let max_iter = spec.max_iter;
    let (mut fast, mut none) = (0, 0);
    for row in 0..spec.view.height {
        for col in 0..spec.view.width {
            let mut px = start_pixel(&p, &mut m64, row, col, false);
            let mut lm = LaneMachines {
                d64: DeltaMachine::<f64>::new(&spec.params, &px.dc_f64, &()),
                dfx: DeltaMachine::<Fx>::new(&spec.params, &px.dc, &()),
                v64: Deriv::new(&spec.params, &Cx::new(0.0, 0.0), &()),
                vfx: Deriv::new(&spec.params, &Cx::zero(&()), &()),
            };
            loop {
                let orbit = &p.reference(px.j).orbit.f64;
                let seen = px.escape_now(orbit, max_iter);
                let mut scalar = px.clone();
                let e = drive::<Picard, false>(&rc, &mut scalar, &mut lm, true, &mut memo);
                match (&seen, &e) {
                    (Some(Exit::Escaped(k, x)), Exit::Escaped(k2, x2)) => {
                        assert_eq!(
                            (k, x.0.to_bits(), x.1.to_bits()),
                            (k2, x2.0.to_bits(), x2.1.to_bits())
                        );
                        fast += 1;
                    }
                    (Some(_), _) => panic!(
                        "({row}, {col}) at {}: escape_now answered, scalar code did not escape",
                        px.k
                    ),
                    (None, Exit::Escaped(..)) => none += 1,
                    (None, _) => {}
                }
                if !matches!(e, Exit::Handoff) {
                    break;
                }
                // A lane's plain step from the handoff.
                px = scalar;
                let orbit = &p.reference(px.j).orbit.f64;
                if px.m + 1 >= orbit.len() {
                    continue;
                }
                lm.d64
                    .set_delta(&Cx::new(px.delta.re.to_f64(), px.delta.im.to_f64()));
                lm.d64.step::<Picard>(&orbit[px.m]);
                let d = lm.d64.delta();
                px.delta = Cx::new(Fx::from(d.re), Fx::from(d.im));
                (px.m, px.k) = (px.m + 1, px.k + 1);
            }
        }
    }
    // (Not vacuous: it answers for a third of the pixels; the others escape within the
    // scalar code's own steps.)
    eprintln!("escape_now answered for {fast} pixels, scalar code alone for {none}");
    assert!(fast > 50, "{fast}");
}

/// Every pixel's path is its own, whatever its lane neighbours do. Lanes meet each other's
/// events at the ends of shared runs; once a neighbour's escape sent lanes with a rebase
/// due to scalar code, where they took a short jump that a lane would have stepped (a
/// pixel of 1e50 ended 61 iterations apart with 8 lanes). A Picard minibrot view, where
/// rebases and escapes are frequent.
#[test]
fn a_pixel_does_not_depend_on_its_lane_neighbours() {
    let spec = test_spec(
        SchemeKind::Picard,
        "1",
        "-1.759817130804847813610825010561798238244-0.012593310799749865383746631843264858450i",
        "2e-14",
        (48, 27),
        4036,
    );
    let o = DeepOptions::default();
    let (_, jumps, _) = lanes_agree::<jungck_core::scheme::Picard>("picard 2e-14", &spec, o);
    assert!(jumps > 0);
}

/// The same with rebases onto a critical point's reference: Mann's `F` (α = 0.6) near its
/// boundary at 1e-30 (a point found by bisecting the MPFR count between 0 and −3+5i),
/// where the pixels rebase onto the reference started at −1/3.
#[test]
fn lanes_agree_where_pixels_rebase_onto_a_critical_point() {
    let spec = test_spec(
        SchemeKind::Mann,
        "0.6",
        "-1.0687800045832819911801794111406253594339+1.7813000076388033186336323519010422657231i",
        "1e-30",
        (48, 27),
        3000,
    );
    let o = DeepOptions::default();
    let (p, jumps, _) = lanes_agree::<jungck_core::scheme::Mann>("mann 1e-30", &spec, o);
    assert!(jumps > 0);
    assert!(
        p.shared.refs[1].get().is_some(),
        "the critical point's reference was used"
    );
}

/// The same on a Julia view whose interior pixels settle in a tube around the attracting
/// cycle (a test made where a lane's run ends, so its timing depends on the neighbours;
/// its result must not): Ishikawa α = 0.6, β = 0.3, c = −0.4+0.6i at 1e-30 around its
/// repelling fixed point.
#[test]
fn lanes_agree_on_a_julia_view_with_settling_pixels() {
    let d = |s: &str| s.parse::<jungck_core::Decimal>().unwrap();
    let mut spec = test_spec(
        SchemeKind::Picard,
        "1",
        "1.37595385170901173089714131796623876895938702-0.342483795709889482750282829524504814826410799i",
        "1e-30",
        (48, 27),
        3000,
    );
    spec.params = SchemeParams::new(SchemeKind::Ishikawa, 2, d("0.6"), d("0.3"), d("1")).unwrap();
    spec.plane = Plane::Julia {
        c: "-0.4+0.6i".parse().unwrap(),
    };
    let o = DeepOptions::default();
    let (_, _, settled) = lanes_agree::<jungck_core::scheme::Ishikawa>("julia 1e-30", &spec, o);
    assert!(settled > 0, "no pixel settled early");
}

/// The same where lanes go round a cyclic reference (in `plain_steps`, or in the lane
/// loop when another lane ends the run there): the basilica's Julia set (c = −1) at its
/// fixed point `α`, whose reference repeats after one step (stored `MIN_CYCLE_STEPS`
/// rounds, shorter than max_iter), with settling off so that the interior pixels go round
/// to max_iter.
#[test]
fn lanes_agree_going_round_a_cyclic_reference() {
    let mut spec = test_spec(
        SchemeKind::Picard,
        "1",
        "-0.61803398874989484820458683436563811772030917980576286213544862270526046281890244970720720418939113748475+0i",
        "1e-30",
        (48, 27),
        3000,
    );
    spec.plane = Plane::Julia {
        c: "-1".parse().unwrap(),
    };
    let o = DeepOptions {
        settle: false,
        ..DeepOptions::default()
    };
    let (p, _, _) = lanes_agree::<jungck_core::scheme::Picard>("basilica 1e-30", &spec, o);
    let orbit = &p.reference(0).orbit;
    assert!(orbit.cycle.is_some(), "a cyclic reference");
    assert!(orbit.len() < spec.max_iter as usize, "pixels must go round");
}

/// `settle: false` leaves the counts as they are and makes every interior pixel step to
/// max_iter: on this all-interior view (the step-rate bench's) every pixel settles at its
/// first step otherwise.
#[test]
fn settling_off_gives_the_same_counts_from_every_step() {
    let spec = test_spec(SchemeKind::Picard, "1", "-0.1+0.75i", "1e-20", (8, 6), 500);
    let pixels = 8 * 6;
    for engine in [Engine::Perturbation, Engine::Bla] {
        let on = DeepOptions::default();
        let off = DeepOptions {
            settle: false,
            ..on
        };
        let run = |o| {
            let p = Prepared::new(&spec, engine, o, 1 << 30, None).unwrap();
            let mut partial = Partial::new_unchecked(&spec, false);
            assert!(
                p.render_into(&mut partial, &RenderControl::default())
                    .unwrap()
            );
            (partial.into_counts(), p.stats())
        };
        let (a, sa) = run(on);
        let (b, sb) = run(off);
        assert_eq!(a.counts, vec![500; pixels], "{engine:?}: all interior");
        assert_eq!(b.counts, a.counts, "{engine:?}");
        assert_eq!(
            (sa.settled_pixels, a.iterations),
            (pixels as u64, 0),
            "{engine:?}"
        );
        assert_eq!(sb.settled_pixels, 0, "{engine:?}");
        // (BLA: the common start's series steps, then steps and jumps.)
        let stepped = b.iterations + sb.bla_steps + u64::from(sb.series_steps) * pixels as u64;
        assert_eq!(stepped, 500 * pixels as u64, "{engine:?}: steps and jumps");
    }
}

/// The memo answers exactly as `find_jump` at every index, for `|δ|²` on, just below and
/// just above every radius there and in between, in an order that revisits indices with
/// other deltas and other ends, through a memo small enough that indices collide.
#[test]
fn the_jump_memo_answers_as_the_lookup_does() {
    let spec = test_spec(
        SchemeKind::Picard,
        "1",
        "-1.759817130804847813610825010561798238244-0.012593310799749865383746631843264858450i",
        "2e-14",
        (8, 8),
        4036,
    );
    let opts = DeepOptions::default();
    let p = Prepared::new(&spec, Engine::Bla, opts, 1 << 30, None).unwrap();
    let tab = p.reference(0).table.as_ref().expect("BLA table");
    let len = p.reference(0).orbit.f64.len();
    let guard = BlaTable::jump_guard(4.0, opts.bla_epsilon);
    let same = |a: Option<Jump>, b: Option<Jump>| match (a, b) {
        (None, None) => true,
        (Some(Jump::Tree(x)), Some(Jump::Tree(y))) => std::ptr::eq(x, y),
        (Some(Jump::F64(x)), Some(Jump::F64(y))) => std::ptr::eq(x, y),
        _ => false,
    };
    // Per index, `|δ|²` swept up and down through every radius there (on, just below,
    // just above, and between), against three ends; then the same queries again through
    // memos of 8 slots and of 2 (one set of two ways), where indices evict each other.
    let mut queries = Vec::new();
    for m in 0..len {
        let mut radii: Vec<f64> = tab.rungs_at(m).iter().map(|r| r.r2_f64).collect();
        radii.push(tab.chain_r2(m, 2));
        let mut nds = vec![0.0];
        for r in radii.into_iter().filter(|r| *r > 0.0) {
            nds.extend([r.next_down(), r, r.next_up(), r * 0.5, r * 2.0]);
        }
        nds.sort_by(f64::total_cmp);
        let down: Vec<f64> = nds.iter().rev().copied().collect();
        for end in [len - 1, (m + 3).min(len - 1), (m + 40).min(len - 1)] {
            for &nd in nds.iter().chain(&down) {
                queries.push((m, end, nd));
            }
        }
    }
    let (mut answers, mut changes) = (0, 0);
    for bits in [9, 3, 1] {
        let mut memo = JumpMemo::with_slots(bits);
        let mut last = None;
        for &(m, end, nd) in &queries {
            let want = find_jump(tab, m, end, nd, guard);
            answers += usize::from(want.is_some());
            changes += usize::from(last.is_some_and(|l| !same(l, want)));
            last = Some(want);
            assert!(
                same(memo.find(tab, m, end, nd, guard), want),
                "m {m}, |δ|² {nd:e}, end {end}, {bits}-bit memo"
            );
        }
    }
    // (Not vacuous: most queries find a jump, and the answer changes often along the way.)
    eprintln!(
        "{answers} jumps, {changes} changes of {}",
        3 * queries.len()
    );
    assert!(
        answers > queries.len() / 2,
        "{answers} of {}",
        3 * queries.len()
    );
    assert!(changes > queries.len() / 8, "{changes} changes");
}

proptest::proptest! {
    /// Below `quiet_r2` no lane can raise a critical-point event, computed as the lanes
    /// compute it, however near the delta is to the bound, the points to `X` or to each
    /// other; and the bound is not vacuous.
    #[test]
    fn below_the_quiet_bound_no_critical_test_fires(
        x in (-3.0f64..3.0, -3.0f64..3.0),
        offsets in proptest::collection::vec((-1.0f64..1.0, -1.0f64..1.0, -12i32..1), 1..9),
        kappa in proptest::sample::select(vec![1.0, 1e-2, 1e-6]),
        theta in 0.0f64..std::f64::consts::TAU,
        frac in proptest::sample::select(vec![1e-9, 0.5, 0.999, 0.999_998, 1.0]),
    ) {
        let x = Cx::new(x.0, x.1);
        let crit: Vec<Cx<f64>> = offsets
            .iter()
            .map(|&(a, b, e)| {
                let s = 10f64.powi(e);
                Cx::new(x.re + a * s, x.im + b * s)
            })
            .collect();
        let q = quiet_r2(x, &crit, kappa);
        proptest::prop_assert!(q >= 0.0);
        let r = q.sqrt() * frac;
        let d = Cx::new(r * theta.cos(), r * theta.sin());
        let nd = d.re * d.re + d.im * d.im;
        if nd < q {
            let xs = Cx::new(x.re + d.re, x.im + d.im);
            let lim = if kappa == 1.0 { nd } else { nd * kappa };
            for c in &crit {
                let (u, v) = (xs.re - c.re, xs.im - c.im);
                proptest::prop_assert!(u * u + v * v >= lim, "event below the bound");
            }
        }
        // Points at least `D` away leave a bound of nearly `(D/(1+√κ))²`.
        let dmin = crit
            .iter()
            .map(|c| norm(&Cx::new(x.re - c.re, x.im - c.im)).sqrt())
            .fold(f64::INFINITY, f64::min);
        if dmin > 1e-6 {
            let ideal = dmin / (1.0 + kappa.sqrt());
            proptest::prop_assert!(q > 0.99 * ideal * ideal, "{q} against {ideal}²");
        }
    }
}
