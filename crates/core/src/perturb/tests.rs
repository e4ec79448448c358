//! Tests of the delta machine, the coefficients and the table against the scheme step itself.

use super::*;
use crate::decimal::Decimal;
use crate::scheme::Machine;

fn params(kind: SchemeKind, n: u32) -> SchemeParams {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    SchemeParams::new(kind, n, d("0.7"), d("0.4"), d("0.9")).unwrap()
}

/// Reference steps in f64 from `x0` at `c`.
fn reference(p: &SchemeParams, c: (f64, f64), x0: (f64, f64), len: usize) -> Vec<RefStep<f64>> {
    let mut m = Machine::<f64>::new(p, &Cx::new(c.0, c.1), &());
    m.set_x(&Cx::new(x0.0, x0.1));
    let mut out = Vec::new();
    for _ in 0..len {
        let x = *m.x();
        m.steps(p.kind, 1);
        let st = [*m.stage(0), *m.stage(1)];
        out.push(RefStep { x, stages: st });
    }
    out
}

fn to_fx(refs: &[RefStep<f64>]) -> Vec<RefStep<Fx>> {
    let f = |z: &Cx<f64>| Cx::new(Fx::from(z.re), Fx::from(z.im));
    refs.iter()
        .map(|r| RefStep {
            x: f(&r.x),
            stages: [f(&r.stages[0]), f(&r.stages[1])],
        })
        .collect()
}

struct Steps<'a>(&'a mut DeltaMachine<f64>, &'a [RefStep<f64>]);
impl WithScheme for Steps<'_> {
    type Output = ();
    fn run<S: Scheme>(self) {
        for r in self.1 {
            self.0.step::<S>(r);
        }
    }
}

#[test]
fn deltas_follow_the_direct_orbit_for_every_scheme() {
    for kind in SchemeKind::ALL {
        for n in [2, 3, 4, 5] {
            let p = params(kind, n);
            let (c, dc) = ((-0.2, 0.1), (1e-7, -2e-7));
            let (x0, dx) = ((0.05, -0.1), (3e-7, 1e-7));
            let refs = reference(&p, c, x0, 6);
            let pix = reference(&p, (c.0 + dc.0, c.1 + dc.1), (x0.0 + dx.0, x0.1 + dx.1), 7);
            let mut m = DeltaMachine::new(&p, &Cx::new(dc.0, dc.1), &());
            m.set_delta(&Cx::new(dx.0, dx.1));
            dispatch(kind, Steps(&mut m, &refs));
            // The reference's X_6, one step past its last recorded step.
            let mut mm = Machine::<f64>::new(&p, &Cx::new(c.0, c.1), &());
            mm.set_x(&refs[5].x);
            mm.steps(kind, 1);
            let got = m.delta().to_f64();
            let want = (pix[6].x.re - mm.x().re, pix[6].x.im - mm.x().im);
            let err = (got.0 - want.0).hypot(got.1 - want.1);
            assert!(
                err < 1e-9 * want.0.hypot(want.1),
                "{kind} n={n}: {got:?} vs {want:?}"
            );
        }
    }
}

#[test]
fn extended_deltas_match_f64_deltas_and_scale_past_f64() {
    for kind in SchemeKind::ALL {
        let p = params(kind, 2);
        let refs = reference(&p, (-0.2, 0.1), (0.05, -0.1), 20);
        let fx = to_fx(&refs);
        // Deltas of size 2^-3000 · (1e-3 …): the linear regime, so δ_k/2^-3000 is the
        // same for any scale; compare with f64 at scale 1e-9 (where δ² is negligible).
        let (d0, dc) = ((3e-3, 1e-3), (1e-3, -2e-3));
        let tiny = |v: f64| Fx::new(v, -3000);
        let mut mf = DeltaMachine::new(&p, &Cx::new(dc.0 * 1e-9, dc.1 * 1e-9), &());
        mf.set_delta(&Cx::new(d0.0 * 1e-9, d0.1 * 1e-9));
        let mut mx = DeltaMachine::new(&p, &Cx::new(tiny(dc.0), tiny(dc.1)), &());
        mx.set_delta(&Cx::new(tiny(d0.0), tiny(d0.1)));
        struct Both<'a>(
            &'a mut DeltaMachine<f64>,
            &'a mut DeltaMachine<Fx>,
            &'a [RefStep<f64>],
            &'a [RefStep<Fx>],
        );
        impl WithScheme for Both<'_> {
            type Output = ();
            fn run<S: Scheme>(self) {
                for (a, b) in self.2.iter().zip(self.3) {
                    self.0.step::<S>(a);
                    self.1.step::<S>(b);
                }
            }
        }
        dispatch(kind, Both(&mut mf, &mut mx, &refs, &fx));
        let f = mf.delta().to_f64();
        let (re, ie) = (mx.delta().re.parts(), mx.delta().im.parts());
        let back = |(m, e): (f64, i32)| m * 2f64.powi(e + 3000) * 1e-9 / 1e-9;
        let x = (back(re), back(ie));
        let g = (f.0 / 1e-9, f.1 / 1e-9);
        assert!(
            (x.0 - g.0).abs() + (x.1 - g.1).abs() < 1e-5 * (g.0.abs() + g.1.abs()),
            "{kind}: {x:?} vs {g:?}"
        );
    }
}

/// A table for a Mandelbrot reference with `ε = 1e-10` and no `Δc`.
fn small_settings() -> BlaSettings {
    BlaSettings {
        epsilon: 1e-10,
        dc_max: Fx::ZERO,
        mandelbrot: true,
    }
}

fn small_table(p: &SchemeParams, fx: &[RefStep<Fx>]) -> BlaTable {
    BlaTable::build(p, fx, &small_settings())
}

/// A chain's pass key, computed without the merged coefficients, is the rung of the
/// whole merge, bit for bit (the build's lookups must not depend on the shortcut).
#[test]
fn a_merges_rung_alone_is_the_rung_of_the_merge() {
    for kind in SchemeKind::ALL {
        let p = params(kind, 2);
        let refs = reference(&p, (-0.1226, 0.7449), (0.0, 0.0), 40);
        let fx = to_fx(&refs);
        let set = BlaSettings {
            epsilon: 2f64.powi(-40),
            dc_max: Fx::from(1e-13),
            mandelbrot: true,
        };
        let single = BlaTable::singles(&p, &fx[..fx.len() - 1], &set);
        let chains = BlaTable::chains(&single, set.dc_max);
        let mut nonzero = 0;
        for (c, next) in chains.iter().zip(&single[1..]) {
            let want = Rung::of(&c.then(next, set.dc_max).bla);
            let got = c.then_rung(next, set.dc_max);
            let bits = |r: &Rung| (r.r2_f64.to_bits(), r.x2_max.to_bits(), r.r2.parts());
            assert_eq!(bits(&got), bits(&want), "{kind}");
            nonzero += usize::from(want.r2_f64 > 0.0);
        }
        assert!(nonzero > 10, "{kind}: only {nonzero} merges with a radius");
    }
}

#[test]
fn linear_coefficients_are_the_derivatives() {
    // A = ∂F/∂x and B = ∂F/∂c from dual numbers, for every scheme.
    for kind in SchemeKind::ALL {
        let p = params(kind, 3);
        let (c, x) = (Cx::new(-0.2, 0.1), Cx::new(0.3, -0.2));
        let refs = reference(&p, (c.re, c.im), (x.re, x.im), 2);
        let fx = to_fx(&refs);
        let t = small_table(&p, &fx);
        let a = t.levels[0][0].k.a.to_f64();
        let b = t.levels[0][0].k.b.to_f64();
        let da = crate::poly::multiplier(&p, &c, &x, 1).to_f64();
        let mut m = Machine::<crate::dual::Dual<f64>>::new(&p, &crate::dual::seed(&c, true), &());
        m.set_x(&crate::dual::seed(&x, false));
        m.steps(kind, 1);
        let db = crate::dual::derivative(m.x()).to_f64();
        assert!((a.0 - da.0).abs() + (a.1 - da.1).abs() < 1e-12, "{kind}");
        assert!((b.0 - db.0).abs() + (b.1 - db.1).abs() < 1e-12, "{kind}");
        assert!(t.levels[0][0].r > Fx::ZERO);
    }
}

/// Every entry of the tree and every chain, applied to deltas at 0.9 of its radius (and
/// the largest `Δc`), lands within a few `ε` of the plain perturbation steps, relative to
/// the size of its terms; and the second-order terms matter: the same jumps without them
/// are far off.
#[test]
fn second_order_jumps_match_the_plain_steps_within_their_radius() {
    let eps = 2f64.powi(-40);
    let cases = [
        (SchemeKind::Picard, 2, (-0.1226, 0.7449)),
        (SchemeKind::Picard, 3, (-0.2, 0.6)),
        (SchemeKind::Ishikawa, 2, (-0.2, 0.1)),
        (SchemeKind::JungckIshikawa, 2, (-0.2, 0.1)),
    ];
    let mut second_order_mattered = 0;
    for (kind, n, c) in cases {
        let p = params(kind, n);
        let refs = reference(&p, c, (0.0, 0.0), 40);
        let dc_max = 1e-13;
        let set = BlaSettings {
            epsilon: eps,
            dc_max: Fx::from(dc_max),
            mandelbrot: true,
        };
        let fx = to_fx(&refs);
        let t = BlaTable::build(&p, &fx, &set);
        let mut entries: Vec<(usize, &Bla)> = Vec::new();
        for (l, level) in t.levels.iter().enumerate().skip(1) {
            entries.extend(level.iter().enumerate().map(|(i, b)| (1 + (i << l), b)));
        }
        let single = BlaTable::singles(&p, &fx[..fx.len() - 1], &set);
        let chains: Vec<Bla> = BlaTable::chains(&single, set.dc_max)
            .iter()
            .map(|c| c.bla)
            .collect();
        entries.extend(chains.iter().enumerate().skip(1));
        for (m, b) in entries {
            let r = b.r.to_f64();
            if r == 0.0 || b.len < 2 {
                continue;
            }
            for (dir, cdir) in [((0.6, 0.8), (1.0, 0.0)), ((-1.0, 0.0), (0.0, -1.0))] {
                let d0 = Cx::new(0.9 * r * dir.0, 0.9 * r * dir.1);
                let dc = Cx::new(dc_max * cdir.0, dc_max * cdir.1);
                let mut dm = DeltaMachine::new(&p, &dc, &());
                dm.set_delta(&d0);
                dispatch(kind, Steps(&mut dm, &refs[m..m + b.len as usize]));
                let want = *dm.delta();
                let k = b.k_f64.expect("finite");
                let mut got = d0;
                quad_step(&k, &mut got, &dc);
                let mut lin = Coefs {
                    aa: Cx::new(0.0, 0.0),
                    ..k
                };
                lin.ab = lin.aa;
                lin.bb = lin.aa;
                let mut first = d0;
                quad_step(&lin, &mut first, &dc);
                let norm = |z: Cx<f64>| z.re.hypot(z.im);
                let sub = |a: Cx<f64>, b: Cx<f64>| Cx::new(a.re - b.re, a.im - b.im);
                let terms = norm(k.a) * norm(d0)
                    + norm(k.b) * dc_max
                    + norm(k.aa) * norm(d0).powi(2)
                    + norm(k.ab) * norm(d0) * dc_max
                    + norm(k.bb) * dc_max * dc_max;
                let err = norm(sub(got, want));
                assert!(
                    err <= 16.0 * eps * terms,
                    "{kind} n={n} at {m}, {} steps: error {err:e} of {terms:e}",
                    b.len
                );
                if norm(sub(first, want)) > 1e3 * eps * terms {
                    second_order_mattered += 1;
                }
            }
        }
    }
    assert!(second_order_mattered > 20, "{second_order_mattered}");
}

/// Below `lin_nd` the first-order jump is the second-order one to within the products'
/// rounding: at `0.99·√lin_nd` and the largest `Δc`, for every entry of Picard n=2 and
/// n=3 and Ishikawa, with tiny and with larger image radii (where the `Δc` terms rule the
/// shortcut out).
#[test]
fn first_order_jumps_are_taken_only_where_the_quadratic_terms_are_rounding() {
    let cases = [
        (SchemeKind::Picard, 2, (-0.1226, 0.7449)),
        (SchemeKind::Picard, 3, (-0.2, 0.6)),
        (SchemeKind::Ishikawa, 2, (-0.2, 0.1)),
    ];
    let (mut used, mut refused) = (0, 0);
    let abs_fx = |z: &Cx<Fx>| abs(z);
    for (kind, n, c) in cases {
        let p = params(kind, n);
        let refs = to_fx(&reference(&p, c, (0.0, 0.0), 40));
        for dc_max in [Fx::new(1.0, -700), Fx::from(1e-13)] {
            let set = BlaSettings {
                epsilon: 2f64.powi(-40),
                dc_max,
                mandelbrot: true,
            };
            let t = BlaTable::build(&p, &refs, &set);
            for b in t.levels.iter().flatten() {
                if b.lin_nd.is_zero() {
                    refused += 1;
                    continue;
                }
                assert!(
                    b.lin_nd <= fx_mul(b.r, b.r),
                    "{kind} n={n}: lin_nd above r²"
                );
                used += 1;
                let mut lin_r = b.lin_nd;
                lin_r.sqrt_assign();
                let mut d0 = Cx::new(fx_mul(lin_r, Fx::from(0.99 * 0.6)), Fx::ZERO);
                d0.im = fx_mul(lin_r, Fx::from(0.99 * 0.8));
                let dc = Cx::new(Fx::ZERO, dc_max);
                let mut nd = Fx::ZERO;
                d0.norm_sqr_into(&mut nd);
                let (mut got, mut want) = (d0, d0);
                b.apply(&mut got, &dc, &nd);
                quad_step(&b.k, &mut want, &dc);
                let mut diff = got;
                diff.sub_assign(&want);
                let mut terms = fx_mul(abs_fx(&b.k.a), abs_fx(&d0));
                terms.add_assign(&fx_mul(abs_fx(&b.k.b), dc_max));
                assert!(
                    abs_fx(&diff) <= fx_mul(terms, Fx::new(1.0, -50)),
                    "{kind} n={n}, {} steps: {got:?} vs {want:?}",
                    b.len
                );
            }
        }
    }
    assert!(
        used > 100 && refused > 100,
        "used {used}, refused {refused}"
    );
}

#[test]
fn the_rungs_of_every_start_are_its_entries_in_level_order() {
    let p = params(SchemeKind::Picard, 2);
    for len in [2, 3, 5, 16, 17, 37, 64, 100] {
        let refs = reference(&p, (-0.2, 0.1), (0.0, 0.0), len);
        let t = small_table(&p, &to_fx(&refs));
        let top = t.levels.len() - 1;
        for m in 0..len + 3 {
            let got = t.rungs_at(m);
            // Entries start at odd indices: level j at 1, 1 + 2^j, 1 + 2·2^j, …
            let want: Vec<(f64, f64)> = if m % 2 == 0 {
                Vec::new()
            } else {
                (1..=top)
                    .take_while(|&j| (m - 1).is_multiple_of(1 << j))
                    .map_while(|j| t.entry(j, m))
                    .map(|b| (b.r2_f64, b.x2_max))
                    .collect()
            };
            if m == 1 && len >= 3 {
                // Index 1 has every level whose entry fits the orbit's `len − 1` steps.
                assert_eq!(want.len(), (len - 2).ilog2() as usize, "orbit of {len}");
            }
            let have: Vec<(f64, f64)> = got
                .iter()
                .filter(|r| r.x2_max.is_finite())
                .map(|r| (r.r2_f64, r.x2_max))
                .collect();
            assert_eq!(have, want, "orbit of {len} steps, start {m}");
            // Radii shrink and `x2_max` grows with the level: what bisection relies on.
            assert!(
                got.windows(2)
                    .all(|w| w[1].r2 <= w[0].r2 && w[1].x2_max >= w[0].x2_max),
                "orbit of {len} steps, start {m}"
            );
            // The lookup takes the longest entry whose rung and all below it pass.
            for limit in [0.0, 1e-12, 1e-6, 1.0] {
                let ok = |r: &Rung| r.r2_f64 > limit && r.x2_max < 1e9;
                let level = t.lookup_level(m, len, ok);
                for end in [len, m + 5, m + 9] {
                    assert_eq!(
                        t.lookup_level_bisect(m, end, ok),
                        t.lookup_level(m, end, ok),
                        "start {m}, end {end}, limit {limit}"
                    );
                }
                let found = level.map(|l| t.entry(l, m).expect("the lookup's entry"));
                let climb = want.iter().take_while(|(r2, _)| *r2 > limit).count();
                let climb = (1..=climb)
                    .rev()
                    .find(|&j| m + (1 << j) <= len)
                    .unwrap_or(0);
                assert_eq!(
                    found.map_or(0, |b| b.len),
                    if climb > 0 { 1 << climb } else { 0 }
                );
                // What `f64` deltas read instead: the same entry's coefficients.
                assert_eq!(level.map(|l| 1 << l), found.map(|b| b.len));
                if let (Some(l), Some(b)) = (level, found) {
                    let c = t.compact(l, m);
                    let k = b.k_f64.expect("this orbit's entries fit f64");
                    assert_eq!((c.k, c.len), (k, b.len));
                }
            }
        }
    }
}

#[test]
fn chains_run_from_every_index_to_the_next_dip() {
    let p = params(SchemeKind::Picard, 2);
    // Near the period-3 nucleus X comes back near 0 every third step: dips.
    let refs = reference(&p, (-0.1226, 0.7449), (0.0, 0.0), 61);
    let fx = to_fx(&refs);
    let t = small_table(&p, &fx);
    let single = &BlaTable::singles(&p, &fx[..fx.len() - 1], &small_settings());
    let dips: Vec<usize> = (0..single.len())
        .filter(|&q| BlaTable::is_dip(single, q))
        .collect();
    assert!(dips.len() >= 15, "dips {dips:?}");
    let close = |a: (f64, f64), b: (f64, f64)| {
        let scale = a.0.hypot(a.1).max(1e-300);
        (a.0 - b.0).hypot(a.1 - b.1) <= 1e-12 * scale
    };
    for m in 0..single.len() {
        let end = dips
            .iter()
            .copied()
            .find(|&q| q > m)
            .unwrap_or(single.len());
        let mut built = single[m];
        for s in &single[m + 1..end] {
            built = built.then(s, Fx::ZERO);
        }
        let want = built.bla;
        let got = &t.chains[m];
        let got_r2 = t.chain_keys[m].rung.r2_f64;
        assert_eq!(got.len as usize, end - m, "chain at {m}");
        assert!(
            close((got.k.a.re, got.k.a.im), want.k.a.to_f64()),
            "A at {m}"
        );
        assert!(
            close((got.k.b.re, got.k.b.im), want.k.b.to_f64()),
            "B at {m}"
        );
        assert!(
            close((got.k.aa.re, got.k.aa.im), want.k.aa.to_f64()),
            "AA at {m}"
        );
        assert!(close((got_r2, 0.0), (want.r2_f64, 0.0)), "r at {m}");
        // The lookup: long enough, inside `end`, within the chain and unable to pass the dip.
        let pass = single.get(end).map(|d| built.then(d, Fx::ZERO).bla);
        for limit in [0.0, 1e-30, 1e-12, 1e-6, 1.0] {
            for stop in [end, end + 1, single.len()] {
                let found = t.chain(m, stop, 0, |r| r.r2_f64 > limit);
                let expect = m >= 1
                    && got.len >= 2
                    && end <= stop
                    && got_r2 > limit
                    && pass.is_none_or(|b| b.r2_f64 <= limit);
                assert_eq!(
                    found.is_some(),
                    expect,
                    "start {m}, limit {limit}, stop {stop}"
                );
                // A tree entry at least as long wins.
                assert!(t.chain(m, stop, got.len, |r| r.r2_f64 > limit).is_none());
            }
        }
    }
}

#[test]
fn merged_entries_know_the_largest_orbit_point_they_skip() {
    let p = params(SchemeKind::Ishikawa, 2);
    let refs = reference(&p, (-0.2, 0.1), (0.3, -0.2), 16);
    let fx = to_fx(&refs);
    let t = small_table(&p, &fx);
    let x2 = |m: usize| {
        let x = refs[m].x;
        x.re * x.re + x.im * x.im
    };
    for (level, entries) in t.levels.iter().enumerate() {
        for (i, e) in entries.iter().enumerate() {
            // (Level 0 is every step; the merged levels start at index 1.)
            let first = usize::from(level > 0) + (i << level);
            let span = first..first + (1 << level);
            let want = span.map(x2).fold(0.0, f64::max);
            assert_eq!(e.x2_max, want, "level {level} entry {i}");
        }
    }
    // A pixel whose escape radius the largest skipped point nearly reaches cannot jump.
    let top = t.entry(2, 1).expect("16 steps hold 4-step entries");
    assert!(top.x2_max < BlaTable::jump_guard(top.x2_max * 1.01, 1e-10));
    assert!(top.x2_max >= BlaTable::jump_guard(top.x2_max * (1.0 + 1e-12), 1e-10));
}

/// The derivative registers against dual numbers run through the value machine, for every
/// scheme, degree and plane, beside a value machine and beside a delta machine.
#[test]
fn derivative_registers_agree_with_dual_numbers() {
    use crate::dual::{Dual, derivative, seed};
    struct Run<'a> {
        p: &'a SchemeParams,
        mandelbrot: bool,
    }
    impl WithScheme for Run<'_> {
        type Output = ();
        fn run<S: Scheme>(self) {
            let (p, mb) = (self.p, self.mandelbrot);
            let (c, x0) = (Cx::new(-0.2, 0.1), Cx::new(0.05, -0.1));
            // Truth: the orbit on duals seeded in the pixel's parameter.
            let mut dm = Machine::<Dual<f64>>::new(p, &seed(&c, mb), &());
            dm.set_x(&seed(&x0, !mb));
            // Beside the value machine.
            let e = Cx::new(if mb { 1.0 } else { 0.0 }, 0.0);
            let mut vm = Machine::<f64>::new(p, &c, &());
            vm.set_x(&x0);
            let mut dv = Deriv::new(p, &e, &());
            dv.set(&Cx::new(if mb { 0.0 } else { 1.0 }, 0.0));
            // Beside a delta machine against an orbit offset by a small delta.
            let (dc, dx) = (Cx::new(1e-6, -2e-6), Cx::new(3e-6, 1e-6));
            let (mut cr, mut xr) = (c, x0);
            if mb {
                cr.sub_assign(&dc);
            } else {
                xr.sub_assign(&dx);
            }
            let refs = reference(p, (cr.re, cr.im), (xr.re, xr.im), 8);
            let zero = Cx::new(0.0, 0.0);
            let mut pm = DeltaMachine::new(p, if mb { &dc } else { &zero }, &());
            pm.set_delta(if mb { &zero } else { &dx });
            let mut pv = dv.clone();
            for r in &refs {
                dm.step::<S>();
                dv.step_values::<S>(&mut vm);
                pv.step_delta::<S>(&mut pm, r);
                let want = derivative(dm.x());
                for (got, what) in [(dv.get(), "value"), (pv.get(), "delta")] {
                    let err = ((got.re - want.re).powi(2) + (got.im - want.im).powi(2)).sqrt();
                    let scale = (want.re.powi(2) + want.im.powi(2)).sqrt();
                    assert!(
                        err <= 1e-9 * scale.max(1.0),
                        "{:?} n={} mandelbrot={mb} beside the {what} machine: {got:?} vs {want:?}",
                        p.kind,
                        p.n
                    );
                }
            }
        }
    }
    for kind in SchemeKind::ALL {
        for n in [2, 3, 4] {
            let mut p = params(kind, n);
            if kind == SchemeKind::JungckIshikawa {
                p.s = crate::decimal::ComplexDecimal::new(
                    "1.1".parse().unwrap(),
                    "0.2".parse().unwrap(),
                );
                p.t = crate::decimal::ComplexDecimal::new(
                    "0.1".parse().unwrap(),
                    "-0.05".parse().unwrap(),
                );
            }
            for mandelbrot in [true, false] {
                dispatch(kind, Run { p: &p, mandelbrot });
            }
        }
    }
}

/// A BLA jump's derivative is the derivative of the jump: against central differences of
/// [`quad_step`] in the pixel's parameter.
#[test]
fn jump_derivative_is_the_derivative_of_the_jump() {
    let z = |a: f64, b: f64| Cx::new(a, b);
    let k = Coefs {
        a: z(1.5, -0.3),
        b: z(0.7, 0.2),
        aa: z(-0.4, 0.9),
        ab: z(0.3, 0.1),
        bb: z(0.05, -0.2),
    };
    for mandelbrot in [true, false] {
        // δ and Δc as functions of p: δ = δ₀ + D·p, Δc = Δc₀ + e·p.
        let (d0, c0) = (z(0.02, -0.01), z(-0.015, 0.03));
        let dd = z(0.8, 0.4);
        let e = if mandelbrot { z(1.0, 0.0) } else { z(0.0, 0.0) };
        let at = |p: f64| {
            let mut d = d0;
            d.add_scaled(&p, &dd);
            let mut c = c0;
            c.add_scaled(&p, &e);
            quad_step(&k, &mut d, &c);
            d
        };
        let h = 1e-6;
        let (mut fd, lo) = (at(h), at(-h));
        fd.sub_assign(&lo);
        fd.scale_assign(&(0.5 / h));
        let mut got = dd;
        quad_step_deriv(&k, &d0, &c0, &mut got, &e);
        assert!(
            (got.re - fd.re).abs() < 1e-8 && (got.im - fd.im).abs() < 1e-8,
            "{got:?} vs {fd:?}"
        );
    }
}
