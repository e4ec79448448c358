//! The scalar pixel driver: a pixel's state ([`Pixel`]) and its start from the common series
//! ([`start_pixel`]); [`run`], the loop of perturbation steps, rebases, glitch tests, BLA jumps
//! and settling in one number type; [`drive`], which switches between `f64` and `Fx` and hands
//! a pixel over to the vector lanes; and [`finish`], its count and smooth value.

use super::*;

/// Below this `|δ|²` (`|δ| ≈ 1e-145`) the `f64` loop's squared norms would underflow: the
/// delta moves to `Fx`.
pub(super) const F64_LOW: f64 = 1e-290;
/// Back to `f64` only above this (hysteresis, so an orbit near the limit does not flip-flop).
pub(super) const F64_HIGH: f64 = 1e-270;

/// Where a pixel is: iteration, reference, index in it, and its delta when it changes type.
#[derive(Clone)]
pub(super) struct Pixel {
    pub(super) k: u32,
    pub(super) j: usize,
    pub(super) m: usize,
    pub(super) delta: Cx<Fx>,
    pub(super) dc: Cx<Fx>,
    pub(super) dc_f64: Cx<f64>,
    /// The pixel's own `c` in `f64` (the fixed `c` of Julia images): its escape radius and colour.
    pub(super) c_f64: Cx<f64>,
    pub(super) bail_sq: f64,
    /// `|Δc|²` if it is too small for `f64` (then it must stay negligible against `δ`).
    pub(super) dc_tiny: Option<f64>,
    /// `∂x/∂(pixel)`: the orbit's derivative in the pixel's parameter, in units of the pixel
    /// spacing (kept only when the render makes distance estimates).
    pub(super) deriv: Cx<Fx>,
    /// `∂c/∂(pixel)` of its `T`s: the spacing for Mandelbrot images, 0 for Julia images;
    /// in `f64` 0 where `Δc` is negligible there (`dc_tiny`), as `Δc` itself is.
    pub(super) e: Cx<Fx>,
    pub(super) e_f64: Cx<f64>,
    pub(super) corrected: bool,
    pub(super) settled: bool,
    pub(super) steps: u64,
    pub(super) bla_steps: u64,
    pub(super) bla_jumps: u64,
}

impl Pixel {
    /// May the delta live in `f64` at `|δ|² = nd`?
    #[inline(always)]
    pub(super) fn f64_ok(&self, nd: f64, low: f64) -> bool {
        (nd >= low || nd == 0.0) && self.dc_tiny.is_none_or(|t| nd > t && nd >= low)
    }

    /// Does scalar code run the pixel's current delta in `f64` ([`drive`]'s choice)?
    #[inline(always)]
    pub(super) fn in_f64(&self) -> bool {
        let mut nd = Fx::ZERO;
        self.delta.norm_sqr_into(&mut nd);
        // (A tiny Fx delta converts to 0.0, which `f64_ok` would take for an exact zero.)
        if nd.is_zero() {
            self.dc_tiny.is_none()
        } else {
            let nd = nd.to_f64();
            nd >= F64_LOW && self.f64_ok(nd, F64_LOW)
        }
    }

    /// The exit scalar code gives at once for a pixel whose lane saw it escape at its
    /// current index: its first tests ([`run`] in `f64`: the iteration limit, a cyclic
    /// reference's last index, the escape), the same operations on the same values. `None`
    /// where scalar code would do anything else, and then it runs.
    #[inline(always)]
    pub(super) fn escape_now(&self, orbit: &[RefStep<f64>], max_iter: u32) -> Option<Exit> {
        if self.m + 1 >= orbit.len() {
            return None;
        }
        let delta = Cx::new(self.delta.re.to_f64(), self.delta.im.to_f64());
        let (mut x, mut nx) = (Cx::<f64>::zero(&()), 0.0);
        // (The cheap test first: most lanes that come back have escaped.)
        let escaped = escape_test(&mut x, &mut nx, &orbit[self.m].x, &delta, &self.bail_sq);
        (escaped && self.k < max_iter && self.in_f64()).then(|| Exit::Escaped(self.k, x.to_f64()))
    }
}

/// `x = X + δ`, and whether it escapes (`|x|² > bail`, or not finite): the scalar loop's
/// escape test ([`run`]), also asked by [`Pixel::escape_now`], which must answer as it does.
#[inline(always)]
pub(super) fn escape_test<R: Num>(
    x: &mut Cx<R>,
    nx: &mut R,
    xm: &Cx<R>,
    delta: &Cx<R>,
    bail: &R,
) -> bool {
    x.assign_add(xm, delta);
    x.norm_sqr_into(nx);
    *nx > *bail || !nx.is_finite()
}

pub(super) enum Exit {
    Escaped(u32, (f64, f64)),
    MaxIter,
    /// The delta left (or may re-enter) `f64`'s range: continue in the other type.
    Switch,
    /// A glitch no reference corrects: recompute the pixel in MPFR.
    Glitch,
    /// Ready for plain `f64` steps in a vector lane.
    Handoff,
}

/// What every pixel of a row reads, in both number types.
pub(super) struct RowCtx<'a> {
    pub(super) p: &'a Prepared,
    /// The render's cancel flag, for the lazy reference builds.
    pub(super) cancel: Option<&'a AtomicBool>,
    pub(super) tau_sq: f64,
    pub(super) starts_f64: Vec<Cx<f64>>,
    pub(super) starts_fx: Vec<Cx<Fx>>,
    pub(super) crit_f64: Vec<Cx<f64>>,
    pub(super) crit_fx: Vec<Cx<Fx>>,
    /// Per start (the first reference's, then the critical points'): the smallest `|x − P|²`
    /// a rebase onto it may produce. The stored `P` and `X_m` carry rounding errors of
    /// `2^-53|P|`, so a delta below `2^-30|P|` would keep fewer than 23 good bits (a start at 0
    /// has no such limit: Zhuoran's case).
    pub(super) min_f64: Vec<f64>,
    pub(super) min_fx: Vec<Fx>,
    /// `ln d` of the step's degree `d`, for the smooth values (a logarithm per pixel less).
    pub(super) ln_degree: f64,
}

/// Rebased deltas smaller than this fraction of the start's size are refused (see `RowCtx`).
pub(super) const REBASE_FLOOR: f64 = 9.313225746154785e-10; // 2^-30

pub(super) fn floor_sq(p: &Cx<f64>) -> f64 {
    let r = norm(p).sqrt() * REBASE_FLOOR;
    r * r
}

impl<'a> RowCtx<'a> {
    pub(super) fn new(p: &'a Prepared, cancel: Option<&'a AtomicBool>) -> Self {
        let starts_f64: Vec<Cx<f64>> = (0..p.shared.refs.len()).map(|i| p.start(i)).collect();
        let min_f64: Vec<f64> = std::iter::once(starts_f64.first().map_or(0.0, floor_sq))
            .chain(p.shared.critical.iter().map(floor_sq))
            .collect();
        let fx = |zs: &[Cx<f64>]| -> Vec<Cx<Fx>> {
            zs.iter()
                .map(|z| Cx::new(Fx::from(z.re), Fx::from(z.im)))
                .collect()
        };
        RowCtx {
            p,
            cancel,
            tau_sq: p.opts.glitch_tolerance * p.opts.glitch_tolerance,
            starts_fx: fx(&starts_f64),
            starts_f64,
            crit_fx: fx(&p.shared.critical),
            crit_f64: p.shared.critical.clone(),
            min_fx: min_f64.iter().map(|v| Fx::from(*v)).collect(),
            min_f64,
            ln_degree: (step_degree(&p.spec.params) as f64).ln(),
        }
    }
}

/// Runs the pixel in number type `R` until it escapes, ends or must change type.
///
/// The loop is arranged for the common step: one escape test, one rebase test per start, one
/// jump lookup (the tree's entries start at odd indices, chains anywhere; radii shrink with
/// the level, so a failed level 1 means no tree jump; usually answered by the row's
/// [`JumpMemo`]), the step, one range test. The rebase itself and the glitch tests run only
/// when a start or critical point is nearer than the reference.
///
/// With `DE` the derivative registers `dv_out` step beside the deltas (plain steps through
/// [`Deriv::step_delta`], jumps through [`jump_deriv`]; a rebase leaves `x`, hence its
/// derivative, as it is), and the pixel's `deriv` is kept current.
#[inline(always)]
pub(super) fn run<'a, S: Scheme, R: Num, const DE: bool>(
    rc: &RowCtx<'a>,
    bail_sq: f64,
    dm_out: &mut DeltaMachine<R>,
    dv_out: &mut Deriv<R>,
    px: &mut Pixel,
    vector: bool,
    memo: &mut JumpMemo<'a>,
) -> Exit {
    // Hand the pixel to a vector lane at the first plain step that BLA cannot skip, or that
    // only a short jump skips with no long one ahead (see below).
    let handoff = vector && R::IS_F64;
    // A local copy whose address never escapes, so its registers can live in CPU registers.
    let mut dm = dm_out.clone();
    let dm = &mut dm;
    let mut dv = dv_out.clone();
    let dv = &mut dv;
    if DE {
        dv.set(&Cx::new(R::of_fx(px.deriv.re), R::of_fx(px.deriv.im)));
        dv.set_seed(&R::seed(px));
    }
    let p = rc.p;
    let max_iter = p.spec.max_iter;
    let use_bla = p.engine == Engine::Bla;
    let bail = R::from_f64(bail_sq, &());
    let tau = R::from_f64(rc.tau_sq, &());
    let high = R::from_f64(F64_HIGH, &());
    let (starts, crit, floors) = R::points(rc);
    let mut tmp = Cx::new(R::of_fx(px.delta.re), R::of_fx(px.delta.im));
    dm.set_delta(&tmp);
    let (mut k, mut m, mut j) = (px.k, px.m, px.j);
    let mut rf = p.reference(j);
    let mut orbit = R::steps(&rf.orbit);
    let mut table = rf.table.as_ref().filter(|_| use_bla);
    let mut settle = &rf.settle[..];
    let mut quiet_x2 = &rf.quiet_x2[..];
    let mut wrap = rf.orbit.cycle_start();
    let quiet_bail = bail_sq * (1.0 - 1e-9);
    let quiet_nd = R::from_f64(1e-240, &());
    let jump_guard = BlaTable::jump_guard(bail_sq, p.opts.bla_epsilon);
    let (mut x, mut d) = (Cx::<R>::zero(&()), Cx::<R>::zero(&()));
    let (mut nx, mut nd, mut t) = (R::zero(&()), R::zero(&()), R::zero(&()));
    // Every call makes at least one step before handing back, so events cannot ping-pong.
    let mut progressed = false;
    // `|δ|²`, kept current wherever the delta changes (at a rebase, and after each step for
    // the type test): on 4e533 an `Fx` norm recomputed at the top of every iteration was a
    // tenth of the `Fx` loop.
    dm.delta().norm_sqr_into(&mut nd);
    let exit = 'pixel: loop {
        if k >= max_iter {
            break Exit::MaxIter;
        }
        if let Some(s) = wrap
            && m + 1 >= orbit.len()
        {
            // `X_L = X_s` bit for bit (`ReferenceOrbit::cycle`): the same delta goes on from
            // index `s`.
            m = s;
        }
        // An `Fx` delta (`|δ| < 1e-120`) at an index whose `X` is far inside the escape radius
        // and over 1e-100 from every start and critical point: `x` can neither escape nor come
        // near a point it would rebase onto or glitch at, so those tests (a dozen `Fx`
        // operations) are skipped.
        let quiet = !R::IS_F64 && quiet_x2[m] < quiet_bail && nd < quiet_nd;
        if !quiet && escape_test(&mut x, &mut nx, &orbit[m].x, dm.delta(), &bail) {
            break Exit::Escaped(k, x.to_f64());
        }
        // (A tube around a cyclic reference holds for ever, see `settle_radii`.)
        if !settle.is_empty()
            && (wrap.is_some() || m + ((max_iter - k) as usize) < orbit.len())
            && nd < R::from_f64(settle[m], &())
        {
            px.settled = true;
            break Exit::MaxIter;
        }
        let mut near = m + 1 >= orbit.len();
        if !quiet {
            d.assign_sub(&x, &starts[0]);
            d.norm_sqr_into(&mut t);
            near |= t < nd && t >= floors[0];
        }
        // Critical points matter for rebasing when they have references, else only for the
        // glitch test.
        let crit_lim = if p.opts.critical_references {
            nd
        } else {
            let mut l = nd;
            l.mul_assign(&tau);
            l
        };
        for c in crit.iter().filter(|_| !quiet) {
            d.assign_sub(&x, c);
            d.norm_sqr_into(&mut t);
            near |= t < crit_lim;
        }
        let mut rebased = false;
        if near {
            if quiet {
                // (Only the reference's end: the tests need `x`.)
                x.assign_add(&orbit[m].x, dm.delta());
            }
            // Rebasing (and Pauldelbrot's test): the nearest start closer than the reference,
            // or any if the reference has ended.
            let ended = m + 1 >= orbit.len();
            let mut lim = nd;
            lim.mul_assign(&tau);
            d.assign_sub(&x, &starts[0]);
            d.norm_sqr_into(&mut t);
            let mut best = ((ended || t < nd) && t >= floors[0]).then_some((0, t));
            let glitch_main = p.shared.main_is_critical && t < lim;
            let (mut glitch_crit, mut uncorrectable) = (false, false);
            for (i, c) in crit.iter().enumerate() {
                d.assign_sub(&x, c);
                d.norm_sqr_into(&mut t);
                let glitch = t < lim;
                glitch_crit |= glitch;
                let allowed = t >= floors[i + 1];
                // A glitch with no reference to rebase onto, or too close to rebase precisely:
                // only MPFR can settle it.
                uncorrectable |= glitch && (!p.opts.critical_references || !allowed);
                if p.opts.critical_references
                    && allowed
                    && (ended || t < nd)
                    && best.as_ref().is_none_or(|(_, b)| t < *b)
                {
                    best = Some((i + 1, t));
                }
            }
            if uncorrectable || ended && best.is_none() {
                break 'pixel Exit::Glitch;
            }
            px.corrected |= glitch_crit || glitch_main && best.is_some();
            if let Some((i, _)) = best {
                let Some(r) = p.reference_or_build(i, rc.cancel) else {
                    break 'pixel Exit::MaxIter;
                };
                tmp.assign_sub(&x, &starts[i]);
                dm.set_delta(&tmp);
                j = i;
                m = 0;
                rf = r;
                orbit = R::steps(&rf.orbit);
                table = rf.table.as_ref().filter(|_| use_bla);
                settle = &rf.settle[..];
                quiet_x2 = &rf.quiet_x2[..];
                wrap = rf.orbit.cycle_start();
                dm.delta().norm_sqr_into(&mut nd);
                rebased = true;
            }
        }
        let jump = table.and_then(|tab| {
            let end = (orbit.len() - 1).min(m + (max_iter - k) as usize);
            memo.find(tab, m, end, nd, jump_guard)
        });
        // (Never right after a rebase: the lane would recompute the distances from the
        // rounded new delta and could ask for the same rebase again, forever.)
        //
        // A jump shorter than the lanes' own (`2^VECTOR_JUMP_LEVEL` steps) is left to the
        // lanes' plain steps where no long jump is possible in the next `2^VECTOR_JUMP_LEVEL`
        // indices at this `|δ|` (which only grows): a scalar jump is a lookup and a chain of
        // dependent operations, about as long as 14 steps of a lane. On 1e14 the pixels took
        // seven jumps of three steps each after the series start, a fifth of the render; a
        // short jump that leads into long ones (the dips of 5e113) stays here.
        if handoff
            && progressed
            && !near
            && !rebased
            && jump.is_none_or(|j| {
                j.len() < 1 << VECTOR_JUMP_LEVEL && R::from_f64(rf.long_ahead[m], &()) <= nd
            })
            && (table.is_none() || m & 1 == 1)
        {
            break Exit::Handoff;
        }
        if let Some(jp) = jump {
            tmp = *dm.delta();
            if DE {
                let mut d = *dv.get();
                jump_deriv(jp, &tmp, dm.dc(), &px.dc, &mut d, dv.seed(), &px.e);
                dv.set(&d);
            }
            let len = jp.apply(&mut tmp, dm.dc(), &px.dc, nd);
            dm.set_delta(&tmp);
            m += len as usize;
            k += len;
            px.bla_steps += u64::from(len);
            px.bla_jumps += 1;
        } else {
            if DE {
                dv.step_delta::<S>(dm, &orbit[m]);
            } else {
                dm.step::<S>(&orbit[m]);
            }
            m += 1;
            k += 1;
            px.steps += 1;
        }
        progressed = true;
        // Type change: f64 deltas that fall towards underflow go to Fx, Fx deltas that grew
        // into f64's range come back.
        dm.delta().norm_sqr_into(&mut nd);
        let switch = if R::IS_F64 {
            !px.f64_ok(nd.to_f64(), F64_LOW)
        } else {
            nd >= high && px.f64_ok(nd.to_f64(), F64_HIGH)
        };
        if switch {
            break Exit::Switch;
        }
    };
    (px.k, px.m, px.j) = (k, m, j);
    let dl = dm.delta();
    px.delta = Cx::new(dl.re.fx(), dl.im.fx());
    if DE {
        let d = dv.get();
        px.deriv = Cx::new(d.re.fx(), d.im.fx());
    }
    exit
}

/// Runs a pixel in scalar code from its current state, through type changes, until it has a
/// result or (with `vector`) is ready for plain `f64` steps in a lane (`Exit::Handoff`).
pub(super) fn drive<'a, S: Scheme, const DE: bool>(
    rc: &RowCtx<'a>,
    px: &mut Pixel,
    lm: &mut LaneMachines,
    vector: bool,
    memo: &mut JumpMemo<'a>,
) -> Exit {
    loop {
        let e = if px.in_f64() {
            run::<S, f64, DE>(rc, px.bail_sq, &mut lm.d64, &mut lm.v64, px, vector, memo)
        } else {
            run::<S, Fx, DE>(rc, px.bail_sq, &mut lm.dfx, &mut lm.vfx, px, false, memo)
        };
        if !matches!(e, Exit::Switch) {
            return e;
        }
    }
}

/// An `f64` machine at `c` with the render's bailout: pixels' escape radii and colours.
pub(super) fn f64_machine(spec: &RenderSpec, c: (f64, f64)) -> Machine<f64> {
    let mut m = Machine::<f64>::new(&spec.params, &Cx::new(c.0, c.1), &());
    let bail = spec.bailout.as_ref().map(|b| f64::from_decimal(b, &()));
    m.set_user_bailout(bail.as_ref());
    m
}

/// A pixel's starting state; with `de` its derivative too (the series start's slope, or the
/// seed of its parameter).
pub(super) fn start_pixel(
    p: &Prepared,
    m64: &mut Machine<f64>,
    row: u32,
    col: u32,
    de: bool,
) -> Pixel {
    let off = p.offset(row, col);
    // The offset from the references' origin (`Fx` subtracts a zero shift exactly).
    let mut from_origin = off;
    from_origin.sub_assign(&p.shift);
    let (delta, dc) = if p.mandelbrot {
        (Cx::new(Fx::ZERO, Fx::ZERO), from_origin)
    } else {
        (from_origin, Cx::new(Fx::ZERO, Fx::ZERO))
    };
    let c_f64 = pixel_c(p, &off);
    m64.set_c(&c_f64);
    let zero = Cx::new(Fx::ZERO, Fx::ZERO);
    let h = Cx::new(p.step, Fx::ZERO);
    // ∂x₀/∂(pixel): 0 for Mandelbrot images (x₀ = z0), the spacing for Julia images.
    let seed = if p.mandelbrot { zero } else { h };
    let (k, m, delta, deriv) = match &p.common {
        Some(cs) => {
            let off = if p.mandelbrot { &dc } else { &delta };
            if de {
                let (d, slope) = cs.delta_and_slope(off);
                let mut deriv = slope;
                deriv.re.mul_assign(&p.step);
                deriv.im.mul_assign(&p.step);
                (cs.k, cs.m, d, deriv)
            } else {
                (cs.k, cs.m, cs.delta(off), zero)
            }
        }
        None => (0, 0, delta, seed),
    };
    let mut ndc = Fx::ZERO;
    dc.norm_sqr_into(&mut ndc);
    let dc_tiny = (!ndc.is_zero() && ndc.to_f64() < F64_LOW).then(|| {
        let mut t = ndc;
        t.mul_assign(&Fx::from(2f64.powi(120)));
        t.to_f64()
    });
    Pixel {
        k,
        j: 0,
        m,
        delta,
        dc,
        // A Δc too small for f64 is negligible against every f64 delta (`f64_ok`).
        dc_f64: if dc_tiny.is_some() {
            Cx::new(0.0, 0.0)
        } else {
            Cx::new(dc.re.to_f64(), dc.im.to_f64())
        },
        dc_tiny,
        c_f64,
        bail_sq: *m64.bailout_sq(),
        deriv,
        e: if p.mandelbrot { h } else { zero },
        e_f64: if p.mandelbrot && dc_tiny.is_none() {
            Cx::new(p.step.to_f64(), 0.0)
        } else {
            Cx::new(0.0, 0.0)
        },
        corrected: false,
        settled: false,
        steps: 0,
        bla_steps: 0,
        bla_jumps: 0,
    }
}

/// The `c` in `f64` of the pixel at `off` from the centre (the fixed `c` of Julia images):
/// its escape radius and the colour's extra steps.
pub(super) fn pixel_c(p: &Prepared, off: &Cx<Fx>) -> Cx<f64> {
    let (cf, off) = (p.c_f64, off.to_f64());
    if p.mandelbrot {
        Cx::new(cf.0 + off.0, cf.1 + off.1)
    } else {
        Cx::new(cf.0, cf.1)
    }
}

/// What a finished pixel writes: count, smooth value, steps, distance estimate.
pub(super) type Finished = (u32, f32, u64, [f32; 2]);

/// Count, smooth value and (with `de`) distance estimate of a finished pixel (recomputed in
/// MPFR after a glitch).
#[allow(clippy::too_many_arguments)]
pub(super) fn finish<S: Scheme>(
    rc: &RowCtx,
    m64: &mut Machine<f64>,
    row: u32,
    col: u32,
    px: &Pixel,
    e: Exit,
    t: &mut Tally,
    de: bool,
) -> Finished {
    let (p, ln_d) = (rc.p, rc.ln_degree);
    t.steps += px.steps;
    t.bla_steps += px.bla_steps;
    t.bla_jumps += px.bla_jumps;
    t.corrected += u64::from(px.corrected);
    t.settled += u64::from(px.settled);
    m64.set_c(&px.c_f64);
    let none = [0.0, 0.0];
    match e {
        Exit::Escaped(k, x) => {
            let v = if de {
                de_vector(x, px.deriv.to_f64())
            } else {
                none
            };
            (k, smooth_value::<S>(m64, k, x, ln_d), px.steps, v)
        }
        Exit::MaxIter => (p.spec.max_iter, f32::NAN, px.steps, none),
        _ => {
            t.mpfr += 1;
            let r = mpfr_pixel::<S>(p, row, col, de);
            let sv =
                r.x.map_or(f32::NAN, |x| smooth_value::<S>(m64, r.count, x, ln_d));
            (r.count, sv, px.steps + r.steps, r.de)
        }
    }
}
