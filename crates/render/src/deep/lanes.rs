//! The SIMD lane loop: up to eight pixels in the lanes of a vector take plain steps,
//! main-start rebases and BLA jumps together ([`deep_row_lanes`], [`plain_steps`]), and a pixel
//! goes back to the scalar driver at any event of its own, so its path never depends on its
//! neighbours. One kernel per instruction set ([`deep_row`]).

use super::*;

/// With `DE` every pixel's derivative runs beside its delta, in the lanes as in scalar code,
/// and the span's distance estimates are filled.
pub(super) fn deep_row<'a, S: Scheme, const DE: bool>(
    rc: &RowCtx<'a>,
    sp: Span,
    totals: &Totals,
    memos: &mut Memos<'a>,
) -> u64 {
    match crate::engine::KernelChoice::select(crate::Isa::Auto) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `select` returns it only when the CPU supports AVX-512F.
        crate::engine::KernelChoice::Avx512 => unsafe {
            deep_row_avx512::<S, DE>(rc, sp, totals, memos)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `select` returns it only when the CPU supports AVX2.
        crate::engine::KernelChoice::Avx2 => unsafe {
            deep_row_avx2::<S, DE>(rc, sp, totals, memos)
        },
        crate::engine::KernelChoice::Portable => deep_row_lanes::<S, crate::lanes::Lanes<4>, DE>(
            rc,
            sp,
            totals,
            plain_steps::<S, _, DE>,
            memos,
        ),
    }
}

/// A lane kernel for one instruction set: [`deep_row_lanes`] over its vector type, with the
/// plain steps in a function of their own compiled for that set (see [`plain_steps`]).
macro_rules! lane_kernel {
    ($name:ident, $feature:literal, $lanes:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        fn $name<'a, S: Scheme, const DE: bool>(
            rc: &RowCtx<'a>,
            sp: Span,
            totals: &Totals,
            memos: &mut Memos<'a>,
        ) -> u64 {
            #[target_feature(enable = $feature)]
            #[inline(never)]
            fn plain<S: Scheme, const DE: bool>(
                t: &LaneTests<$lanes>,
                vm: &mut DeltaMachine<$lanes>,
                dv: &mut Deriv<$lanes>,
                st: &mut LaneState,
                done: &mut usize,
                tried: u64,
            ) -> (Probe<$lanes>, u64) {
                plain_steps::<S, $lanes, DE>(t, vm, dv, st, done, tried)
            }
            // (The closure has this function's target features, so it may call `plain`.)
            let plain: PlainSteps<$lanes> =
                |t, vm, dv, st, done, tried| plain::<S, DE>(t, vm, dv, st, done, tried);
            deep_row_lanes::<S, $lanes, DE>(rc, sp, totals, plain, memos)
        }
    };
}

lane_kernel!(deep_row_avx512, "avx512f", crate::lanes::x86::F64x8);
lane_kernel!(deep_row_avx2, "avx2", crate::lanes::x86::F64x4);

/// Vector lanes look a BLA jump up only where one of at least `2^VECTOR_JUMP_LEVEL` steps is
/// valid; shorter jumps save less than the lookup costs.
pub(super) const VECTOR_JUMP_LEVEL: usize = 4;

/// What the lane loop's tests found at one index (see `deep_row_lanes`).
pub(super) struct Probe<L: Simd> {
    /// The lanes' `X`.
    pub(super) xr: Cx<L>,
    /// `x − s₀`, the delta a rebase onto the main start would give, and its `|·|²`.
    pub(super) x0: Cx<L>,
    pub(super) t0: L,
    /// `|δ|²`.
    pub(super) nd: L,
    /// Escapes and critical-point events of active lanes, lanes that may jump, lanes that
    /// rebase.
    pub(super) event: u64,
    pub(super) bla: u64,
    pub(super) rebase: u64,
}

/// Lane `i`'s reference step at `done` steps past `cur[i]`.
///
/// # Safety
/// `cur[i] + done` must point into the lane's reference orbit (see `deep_row_lanes`).
#[inline(always)]
pub(super) unsafe fn ref_at(
    cur: &[*const RefStep<f64>; 8],
    i: usize,
    done: usize,
) -> &RefStep<f64> {
    unsafe { &*cur[i].wrapping_add(done) }
}

/// The lanes' `X` at `done` steps past `cur`.
#[inline(always)]
pub(super) fn gather_x<L: Simd>(cur: &[*const RefStep<f64>; 8], done: usize) -> Cx<L> {
    // SAFETY: the lane loop's pointers stay in bounds (see `deep_row_lanes`).
    L::gather_cx(|i| unsafe { &ref_at(cur, i, done).x })
}

/// What the lane loop tests against during one run (its lanes do not change within it).
/// (Methods rather than closures over the loop's locals: as closures the kernel ran 20×
/// slower.)
pub(super) struct LaneTests<'a, L: Simd> {
    /// A machine with the scheme's constants (its registers are overwritten).
    pub(super) blank: &'a DeltaMachine<L>,
    pub(super) bail: L,
    /// The main reference's start, `None` when it is 0 (Picard's `z^n + c`).
    pub(super) s0: Option<Cx<L>>,
    pub(super) floor0: L,
    pub(super) crit: &'a [Cx<L>],
    /// Pauldelbrot's `τ²` when critical points only matter for the glitch test.
    pub(super) crit_tau: Option<L>,
    pub(super) low: L,
    pub(super) active: u64,
    /// The first active lane (idle lanes read what it reads, see [`LaneTests::moved`]).
    pub(super) first: usize,
    /// For rebases onto the main reference's start ([`LaneTests::rebase`]): that reference,
    /// Pauldelbrot's `τ²`, whether its start is a critical point, and the iteration limit.
    pub(super) main_orbit: &'a [RefStep<f64>],
    pub(super) main_keys: &'a [LaneKey],
    pub(super) main_cycle: Option<(usize, usize)>,
    pub(super) tau: L,
    pub(super) main_is_critical: bool,
    pub(super) max_iter: u32,
    /// Whether some lane's reference (or the main one, which lanes rebase onto) has a settle
    /// tube: only then do the lanes test [`LaneKey::tube`].
    pub(super) tubes: bool,
}

/// Where the lanes are: their reference, index and limits, kept across the lane loop's runs
/// and updated by it and by [`plain_steps`] (which rebases lanes itself).
pub(super) struct LaneState<'a> {
    /// Per lane: its reference, that reference's table (if BLA is on), and its cycle
    /// (`ReferenceOrbit::cycle`) with its length.
    pub(super) jrefs: [usize; 8],
    pub(super) tables: [Option<&'a BlaTable>; 8],
    pub(super) cycles: [Option<(usize, usize)>; 8],
    pub(super) lens: [usize; 8],
    /// The main reference's table (if BLA is on).
    pub(super) main_table: Option<&'a BlaTable>,
    /// Per lane: steps left before a reference end or max_iter, from the run's start.
    pub(super) left: [usize; 8],
    /// Lanes that run one step further than `left` says, to the last index of their
    /// reference, and rebase there onto the main start themselves (Zhuoran's rebase at a
    /// reference's end) where scalar code would choose it, or go round a cyclic reference; a
    /// pixel that a critical point would take goes to scalar code.
    pub(super) wraps: u64,
    /// The steps before the first lane reaches its limit.
    pub(super) run_len: usize,
    /// Lane `i` is at index `done + off[i]` of its reference (wrapping: after a rebase the
    /// offset is negative) and reads it at `cur[i] + done`; jumps add to both. Only the sums
    /// are in bounds, hence `wrapping_add`.
    pub(super) off: [usize; 8],
    pub(super) cur: [*const RefStep<f64>; 8],
    pub(super) cur_key: [*const LaneKey; 8],
    /// Per lane: steps skipped by jumps in this run, and the iteration count when the run
    /// began.
    pub(super) skipped: [u32; 8],
    pub(super) k_at: [u32; 8],
    /// Lanes whose rebase in this run corrected a glitch.
    pub(super) corrected: u64,
}

impl LaneState<'_> {
    /// Lane `i`'s limit once it is at index `m` of a reference of `len` entries with `iters`
    /// iterations left, `done` steps into the run ([`lane_limit`]).
    #[inline(always)]
    pub(super) fn limit(&mut self, i: usize, len: usize, m: usize, iters: usize, done: usize) {
        let (l, w) = lane_limit(len, m, iters);
        self.left[i] = done + l;
        self.wraps = self.wraps & !(1 << i) | u64::from(w) << i;
    }

    /// Lane `i`'s iterations left after `done` steps of this run.
    #[inline(always)]
    pub(super) fn budget(&self, i: usize, max_iter: u32, done: usize) -> usize {
        (max_iter - self.k_at[i] - self.skipped[i]) as usize - done
    }
}

/// Steps a lane may run from index `m` of a reference of `len` steps with `iters`
/// iterations left, and whether it wraps at the reference's end.
#[inline(always)]
pub(super) fn lane_limit(len: usize, m: usize, iters: usize) -> (usize, bool) {
    let to_end = len - 1 - m;
    if to_end < iters {
        (to_end + 1, true)
    } else {
        (to_end.min(iters), false)
    }
}

impl<'a, L: Simd> LaneTests<'a, L> {
    /// The steps before the first lane reaches its limit.
    #[inline(always)]
    pub(super) fn shortest(&self, left: &[usize; 8]) -> usize {
        (0..L::LANES).map(|i| left[i]).min().unwrap_or(0)
    }

    /// After some lanes' pointers moved (a jump, a rebase, a cycle): idle lanes read what the
    /// first active lane reads (their results are masked out, but their reads must be in
    /// bounds), and the run ends at the new shortest limit.
    #[inline(always)]
    pub(super) fn moved(&self, st: &mut LaneState<'_>) {
        for l in (0..L::LANES).filter(|&l| self.active >> l & 1 == 0) {
            st.cur[l] = st.cur[self.first];
            st.cur_key[l] = st.cur_key[self.first];
        }
        st.run_len = self.shortest(&st.left);
    }

    /// The lanes at the last index of a run that only wrap round a cyclic reference there
    /// (`done + 1 == run_len`): a lane at its reference's last index (`wraps`, `left` used
    /// up) whose reference repeats. Any other lane at that index ends the run (its rebase
    /// or critical point is the lane loop's).
    #[inline(always)]
    pub(super) fn ending(&self, st: &LaneState<'_>) -> (u64, u64) {
        let ended = (0..L::LANES)
            .filter(|&i| st.wraps >> i & 1 == 1 && st.left[i] == st.run_len)
            .fold(0u64, |e, i| e | 1 << i)
            & self.active;
        let cycling = (0..L::LANES)
            .filter(|&i| ended >> i & 1 == 1 && st.cycles[i].is_some())
            .fold(0u64, |e, i| e | 1 << i);
        (ended, cycling)
    }

    /// Round the cycle for the lanes in `cycling` at `done`: `X_L = X_s` bit for bit, so the
    /// delta goes on from index `s`, `p` entries back, unchanged. Returns the lanes' `X`.
    #[inline(always)]
    pub(super) fn go_round(&self, st: &mut LaneState<'_>, cycling: u64, done: usize) -> Cx<L> {
        for i in (0..L::LANES).filter(|i| cycling >> i & 1 == 1) {
            let (s, per) = st.cycles[i].expect("a cyclic reference");
            st.off[i] = st.off[i].wrapping_sub(per);
            st.cur[i] = st.cur[i].wrapping_sub(per);
            st.cur_key[i] = st.cur_key[i].wrapping_sub(per);
            let iters = st.budget(i, self.max_iter, done);
            st.limit(i, st.lens[i], s, iters, done);
        }
        self.moved(st);
        gather_x(&st.cur, done)
    }

    /// Zhuoran's rebase of the lanes in `rebase` onto the main reference's start at `done`
    /// steps into the run, as scalar code would do it here (`pr`: the probe there): no
    /// critical point is nearer than the reference (else the lane would have raised an
    /// event), so the start is the only candidate; the new delta `x − s0` takes its step at
    /// index 0 next. Returns the lanes' `X` there.
    #[inline(always)]
    pub(super) fn rebase(
        &self,
        st: &mut LaneState<'_>,
        delta: &mut Cx<L>,
        pr: &Probe<L>,
        rebase: u64,
        done: usize,
    ) -> Cx<L> {
        if self.main_is_critical {
            let mut lim = pr.nd;
            lim.mul_assign(&self.tau);
            st.corrected |= pr.t0.lt_mask(&lim) & rebase;
        }
        delta.re = L::select(rebase, &pr.x0.re, &delta.re);
        delta.im = L::select(rebase, &pr.x0.im, &delta.im);
        for i in (0..L::LANES).filter(|i| rebase >> i & 1 == 1) {
            st.off[i] = 0usize.wrapping_sub(done);
            st.cur[i] = self.main_orbit.as_ptr().wrapping_sub(done);
            st.cur_key[i] = self.main_keys.as_ptr().wrapping_sub(done);
            st.jrefs[i] = 0;
            st.tables[i] = st.main_table;
            st.cycles[i] = self.main_cycle;
            st.lens[i] = self.main_orbit.len();
            // Steps left: to the reference's end or to max_iter, whichever is first.
            let iters = st.budget(i, self.max_iter, done);
            st.limit(i, self.main_orbit.len(), 0, iters, done);
        }
        self.moved(st);
        gather_x(&st.cur, done)
    }

    /// Whether the run's tests are the common case of the classical set: no settle tube, a
    /// main start at 0 and no critical point but the start. [`plain_steps`] then runs a copy
    /// of its loop with those tests compiled out (LLVM kept testing the flags on every step,
    /// about one instruction in six of the loop on AVX2).
    #[inline(always)]
    pub(super) fn common(&self) -> bool {
        !self.tubes && self.s0.is_none() && self.crit.is_empty()
    }

    /// The tests of every lane at `done` steps past `cur`, before its step. With `COMMON`
    /// the caller has checked [`LaneTests::common`], and the tests it rules out are not made.
    #[inline(always)]
    pub(super) fn probe<const COMMON: bool>(
        &self,
        vm: &DeltaMachine<L>,
        nd: L,
        cur: &[*const RefStep<f64>; 8],
        cur_key: &[*const LaneKey; 8],
        done: usize,
        tried: u64,
    ) -> Probe<L> {
        let zero = L::from_f64(0.0, &());
        let xr = gather_x::<L>(cur, done);
        let (mut x, mut d) = (xr, xr);
        let (mut nx, mut tt) = (zero, zero);
        x.assign_add(&xr, vm.delta());
        x.norm_sqr_into(&mut nx);
        let mut event = nx.nle_mask(&self.bail);
        // A jump of at least 2^VECTOR_JUMP_LEVEL steps may be valid here.
        // SAFETY: the keys are as long as their orbit.
        let key = |i: usize| unsafe { &*cur_key[i].wrapping_add(done) };
        let (tubes, s0, crit) = if COMMON {
            (false, None, &[][..])
        } else {
            (self.tubes, self.s0.as_ref(), self.crit)
        };
        let (r2, tube) = if tubes {
            let [r2, tube] = L::gather_pair(|i| key(i).r2_tube());
            (r2, Some(tube))
        } else {
            (L::from_fn(|i| key(i).r2), None)
        };
        let bla = nd.lt_mask(&r2) & self.active & !tried;
        // (`x − 0` is `x` exactly, so a start at 0 needs no arithmetic.)
        let (x0, t0) = match s0 {
            Some(s0) => {
                let (mut x0, mut t0) = (x, zero);
                x0.assign_sub(&x, s0);
                x0.norm_sqr_into(&mut t0);
                (x0, t0)
            }
            None => (x, nx),
        };
        let rebase = t0.lt_mask(&nd) & !t0.lt_mask(&self.floor0) & self.active;
        if let Some(tube) = tube {
            event |= nd.lt_mask(&tube);
        }
        let mut crit_lim = nd;
        if let Some(tau) = &self.crit_tau {
            crit_lim.mul_assign(tau);
        }
        if !crit.is_empty() {
            let quiet = L::from_fn(|i| key(i).quiet);
            if !nd.lt_mask(&quiet) & self.active != 0 {
                for c in crit {
                    d.assign_sub(&x, c);
                    d.norm_sqr_into(&mut tt);
                    event |= tt.lt_mask(&crit_lim);
                }
            }
        }
        Probe {
            xr,
            x0,
            nd,
            t0,
            event: event & self.active,
            bla,
            rebase,
        }
    }

    /// The step of every lane at `done` steps past `cur` (`xr`: their `X`); the new `|δ|²`
    /// and the active lanes whose delta fell towards underflow.
    #[inline(always)]
    pub(super) fn step<S: Scheme, const DE: bool>(
        &self,
        vm: &mut DeltaMachine<L>,
        dv: &mut Deriv<L>,
        xr: Cx<L>,
        cur: &[*const RefStep<f64>; 8],
        done: usize,
    ) -> (L, u64) {
        let mut rs = RefStep {
            x: xr,
            stages: [xr, xr],
        };
        for st in 0..S::STAGES {
            // SAFETY: as for `gather_x`.
            rs.stages[st] = L::gather_cx(|i| unsafe { &ref_at(cur, i, done).stages[st] });
        }
        if DE {
            dv.step_delta::<S>(vm, &rs);
        } else {
            vm.step::<S>(&rs);
        }
        let mut nd = L::from_f64(0.0, &());
        vm.delta().norm_sqr_into(&mut nd);
        (nd, nd.lt_mask(&self.low) & self.active)
    }
}

/// [`plain_steps`] for one lane type, compiled as a function of its own for the kernel's
/// instruction set.
pub(super) type PlainSteps<L> = fn(
    &LaneTests<L>,
    &mut DeltaMachine<L>,
    &mut Deriv<L>,
    &mut LaneState,
    &mut usize,
    u64,
) -> (Probe<L>, u64);

/// The lane loop's common case: plain steps of every lane from `*done` while no lane raises
/// anything but a rebase onto the main start, up to the run's last index (`tried`: lanes
/// whose jump lookup failed at `*done`). Returns the probe where it stopped, and the lanes
/// whose delta fell towards underflow on the last step (then the probe is stale); `*done`
/// reaches `st.run_len` only when a rebase shortened the run (then the probe is stale too).
///
/// The rebases are the lane loop's own ([`LaneTests::rebase`]), taken here where the lane
/// loop would take nothing else at that index (no event, no jump to look up, not the run's
/// last index): on 1e14 they were three of every four returns to the lane loop.
///
/// The kernels call it out of line, through [`PlainSteps`]: inlined into the whole lane
/// loop, LLVM kept the delta and the step count on the stack, a store-to-load round trip on
/// every step's critical path.
#[inline(always)]
pub(super) fn plain_steps<S: Scheme, L: Simd, const DE: bool>(
    t: &LaneTests<L>,
    vm: &mut DeltaMachine<L>,
    dv: &mut Deriv<L>,
    st: &mut LaneState,
    done: &mut usize,
    tried: u64,
) -> (Probe<L>, u64) {
    if t.common() {
        plain_run::<S, L, DE, true>(t, vm, dv, st, done, tried)
    } else {
        plain_run::<S, L, DE, false>(t, vm, dv, st, done, tried)
    }
}

/// [`plain_steps`], with the tests [`LaneTests::common`] rules out compiled out (`COMMON`).
#[inline(always)]
fn plain_run<S: Scheme, L: Simd, const DE: bool, const COMMON: bool>(
    t: &LaneTests<L>,
    vm: &mut DeltaMachine<L>,
    dv: &mut Deriv<L>,
    st: &mut LaneState,
    done: &mut usize,
    tried: u64,
) -> (Probe<L>, u64) {
    // A machine of its own whose address never escapes, so that its registers live in CPU
    // registers (through `vm`, every step stored them to memory); only the delta and `Δc`
    // carry over.
    let mut m = t.blank.clone();
    m.set_delta(vm.delta());
    m.set_dc(vm.dc());
    let mut dl = dv.clone();
    let mut at = *done;
    let mut nd = L::from_f64(0.0, &());
    m.delta().norm_sqr_into(&mut nd);
    let mut pr = t.probe::<COMMON>(&m, nd, &st.cur, &st.cur_key, at, tried);
    let mut below = 0;
    'run: loop {
        // (The hot loop: kept free of the last index's tests below.)
        while at + 1 < st.run_len {
            if pr.event | pr.bla | pr.rebase != 0 {
                if pr.event != 0 || pr.bla & !pr.rebase != 0 {
                    break 'run;
                }
                let mut d = *m.delta();
                pr.xr = t.rebase(st, &mut d, &pr, pr.rebase, at);
                m.set_delta(&d);
            }
            (nd, below) = t.step::<S, DE>(&mut m, &mut dl, pr.xr, &st.cur, at);
            at += 1;
            if below != 0 || at == st.run_len {
                break 'run;
            }
            pr = t.probe::<COMMON>(&m, nd, &st.cur, &st.cur_key, at, 0);
        }
        // The run's last index. Lanes that only go round a cyclic reference here stay, as
        // the lane loop would take them round (their jump lookups wait for index `s`); any
        // other lane that reaches its limit here, an event or a jump is the lane loop's.
        let (ended, cycling) = t.ending(st);
        if cycling == 0 || ended & !cycling != 0 {
            break;
        }
        if pr.event != 0 || pr.bla & !pr.rebase & !cycling != 0 {
            break;
        }
        if pr.rebase != 0 {
            let mut d = *m.delta();
            pr.xr = t.rebase(st, &mut d, &pr, pr.rebase, at);
            m.set_delta(&d);
        }
        // (A lane that rebased here left the cycle.)
        let cycling = cycling & !pr.rebase;
        if cycling != 0 {
            pr.xr = t.go_round(st, cycling, at);
        }
        (nd, below) = t.step::<S, DE>(&mut m, &mut dl, pr.xr, &st.cur, at);
        at += 1;
        if below != 0 || at == st.run_len {
            break;
        }
        pr = t.probe::<COMMON>(&m, nd, &st.cur, &st.cur_key, at, 0);
    }
    vm.set_delta(m.delta());
    if DE {
        dv.set(dl.get());
    }
    *done = at;
    (pr, below)
}

/// A pixel in a vector lane.
pub(super) struct Slot {
    pub(super) px: Pixel,
    /// The pixel's view column, and its place in the span.
    pub(super) col: u32,
    pub(super) at: u32,
}

/// A lane's scalar machines for its pixels' events. They stay in place for the whole row (a
/// new pixel only sets its `Δc`): moving them with the pixel cost a `memcpy` of a kilobyte
/// per event.
pub(super) struct LaneMachines {
    pub(super) d64: DeltaMachine<f64>,
    pub(super) dfx: DeltaMachine<Fx>,
    /// The derivative registers beside them (used with distance estimates only).
    pub(super) v64: Deriv<f64>,
    pub(super) vfx: Deriv<Fx>,
}

/// `v` with lane `i` replaced by `x`.
#[inline(always)]
pub(super) fn with_lane<L: Simd>(v: L, i: usize, x: f64) -> L {
    L::from_fn(|k| if k == i { x } else { v.lane(k) })
}

/// One row: each pixel starts (and returns after every rare event) in scalar code, which does
/// the escapes, rebasing onto critical points (also at a reference's end, where one is nearer
/// than the main start), glitch handling and `Fx` stretches; the plain
/// `f64` steps in between run `L::LANES` pixels at a time, each at its own reference and index
/// (the reference values are gathered per lane). The common events stay in the lane: a rebase
/// onto the main reference's start, when the pixel comes near it or at the reference's end
/// (on 1e14 nine of every ten returns to scalar code were for these), and BLA jumps (on 1e50 a
/// trip every 15 steps: a chain to the next dip, two steps through it, the next chain), each
/// lane jumping from its own index by the scalar code's rule ([`find_jump`]). A lane whose
/// pixel finishes takes the row's next pixel. Every lane computes the same `f64` operations as
/// the scalar machine, so the counts do not depend on which lane or thread a pixel lands in.
#[inline(always)]
pub(super) fn deep_row_lanes<'a, S: Scheme, L: Simd, const DE: bool>(
    rc: &RowCtx<'a>,
    sp: Span,
    totals: &Totals,
    plain: PlainSteps<L>,
    memos: &mut Memos<'a>,
) -> u64 {
    const { assert!(L::LANES <= 8, "at most 8 lanes") };
    let p = rc.p;
    let Memos {
        scalar: memo,
        lanes: lane_memo,
    } = memos;
    let spec = &p.spec;
    let mut m64 = f64_machine(spec, p.c_f64);
    let zero = Cx::<f64>::zero(&());
    let dm64 = DeltaMachine::<f64>::new(&spec.params, &zero, &());
    let dmfx = DeltaMachine::<Fx>::new(&spec.params, &Cx::zero(&()), &());
    let dv64 = Deriv::<f64>::new(&spec.params, &zero, &());
    let dvfx = Deriv::<Fx>::new(&spec.params, &Cx::zero(&()), &());
    let mut t = Tally::default();
    let mut steps = 0u64;
    let Span {
        row,
        cols,
        counts,
        smooth,
        de,
    } = sp;
    debug_assert_eq!(DE, !de.is_empty());
    let width = counts.len() as u32;
    let vector = p.engine != Engine::Mpfr;
    let max_iter = spec.max_iter;
    let lanes = L::LANES;
    let splat = |v: f64| L::from_f64(v, &());
    let s0 = rc.starts_f64[0];
    let s0v = Cx::new(splat(s0.re), splat(s0.im));
    let critv: Vec<Cx<L>> = rc
        .crit_f64
        .iter()
        .map(|c| Cx::new(splat(c.re), splat(c.im)))
        .collect();
    let low = splat(F64_LOW);
    let crit_refs = p.opts.critical_references;
    let tau_v = splat(rc.tau_sq);
    let floor0 = splat(rc.min_f64[0]);
    // The main reference: lanes rebase onto its start, and idle lanes hold it at index 0
    // (and read what an active lane reads).
    let main_orbit: &[RefStep<f64>] = &p.reference(0).orbit.f64;
    let main_keys: &[LaneKey] = &p.reference(0).lane_keys;
    let mut write = |at: u32, r: Finished| {
        counts[at as usize] = r.0;
        smooth[at as usize] = r.1;
        steps += r.2;
        if DE {
            de[at as usize] = r.3;
        }
    };

    let mut next = 0u32;
    let mut slots: [Option<Slot>; 8] = Default::default();
    let mut machines: [LaneMachines; 8] = std::array::from_fn(|_| LaneMachines {
        d64: dm64.clone(),
        dfx: dmfx.clone(),
        v64: dv64.clone(),
        vfx: dvfx.clone(),
    });
    let vm_blank = DeltaMachine::<L>::new(&spec.params, &Cx::zero(&()), &());
    let dv_blank = Deriv::<L>::new(&spec.params, &Cx::zero(&()), &());
    let mut delta = Cx::new(splat(0.0), splat(0.0));
    let mut dc = delta;
    // The lanes' derivatives and `∂c/∂(pixel)` (with `DE` only).
    let (mut deriv, mut e_v) = (delta, delta);
    let mut bail_v = splat(f64::MAX);
    let mut active = 0u64;
    // Per lane: index, and its pixel's guard against jumps over an escape.
    let mut ms = [0usize; 8];
    let use_bla = p.engine == Engine::Bla;
    let table_of = |j: usize| p.reference(j).table.as_ref().filter(|_| use_bla);
    let mut guards = [0.0f64; 8];
    let mut orbits: [&[RefStep<f64>]; 8] = [main_orbit; 8];
    let mut keys: [&[LaneKey]; 8] = [main_keys; 8];
    let mut st = LaneState {
        jrefs: [0; 8],
        tables: [None; 8],
        cycles: [None; 8],
        lens: [main_orbit.len(); 8],
        main_table: table_of(0),
        left: [usize::MAX; 8],
        wraps: 0,
        run_len: 0,
        off: [0; 8],
        cur: [std::ptr::null(); 8],
        cur_key: [std::ptr::null(); 8],
        skipped: [0; 8],
        k_at: [0; 8],
        corrected: 0,
    };
    // A wrapping lane's reference's cycle (`ReferenceOrbit::cycle`): at its last index the
    // lane goes back `p` indices with the same delta instead of rebasing.
    let cycle_of = |j: usize| p.reference(j).orbit.cycle;
    // Lanes rebase onto the main start within a run, so its reference's tube counts for all.
    let main_tube = !p.reference(0).settle.is_empty();
    // Lanes whose pixel must go (back) to scalar code: all, at first.
    let mut pending: u64 = (1u64 << lanes) - 1;
    loop {
        for i in 0..lanes {
            if pending >> i & 1 == 0 {
                continue;
            }
            // The lane's pixel (if any) continues in scalar code; an empty lane takes the
            // next pixel. Either way until a pixel is ready for plain steps.
            let mut placed = false;
            let lm = &mut machines[i];
            loop {
                // (`back`: the pixel came back from its lane, only ever on the first pass.)
                let (slot, back) = match &mut slots[i] {
                    Some(s) => {
                        s.px.delta =
                            Cx::new(Fx::from(delta.re.lane(i)), Fx::from(delta.im.lane(i)));
                        if DE {
                            s.px.deriv =
                                Cx::new(Fx::from(deriv.re.lane(i)), Fx::from(deriv.im.lane(i)));
                        }
                        (s, true)
                    }
                    None if next < width => {
                        let (at, col) = (next, cols.at(next as usize));
                        next += 1;
                        let px = start_pixel(p, &mut m64, row, col, DE);
                        lm.d64.set_dc(&px.dc_f64);
                        lm.dfx.set_dc(&px.dc);
                        (slots[i].insert(Slot { px, col, at }), false)
                    }
                    None => break,
                };
                // One that escaped there finishes here, without the scalar code's setup (on
                // 1e14, where pixels live ~190 steps, most returns).
                let fast = if back {
                    // (The lane's orbit is its pixel's: the loop below keeps them in step.)
                    debug_assert!(std::ptr::eq(
                        orbits[i],
                        &p.reference(slot.px.j).orbit.f64[..]
                    ));
                    slot.px.escape_now(orbits[i], max_iter)
                } else {
                    None
                };
                let e = fast.unwrap_or_else(|| drive::<S, DE>(rc, &mut slot.px, lm, vector, memo));
                if matches!(e, Exit::Handoff) {
                    let px = &slot.px;
                    delta = Cx::new(
                        with_lane(delta.re, i, px.delta.re.to_f64()),
                        with_lane(delta.im, i, px.delta.im.to_f64()),
                    );
                    dc = Cx::new(
                        with_lane(dc.re, i, px.dc_f64.re),
                        with_lane(dc.im, i, px.dc_f64.im),
                    );
                    if DE {
                        let d = px.deriv.to_f64();
                        deriv = Cx::new(with_lane(deriv.re, i, d.0), with_lane(deriv.im, i, d.1));
                        e_v = Cx::new(
                            with_lane(e_v.re, i, px.e_f64.re),
                            with_lane(e_v.im, i, px.e_f64.im),
                        );
                    }
                    bail_v = with_lane(bail_v, i, px.bail_sq);
                    ms[i] = px.m;
                    st.jrefs[i] = px.j;
                    st.tables[i] = table_of(px.j);
                    st.cycles[i] = cycle_of(px.j);
                    st.lens[i] = p.reference(px.j).orbit.f64.len();
                    guards[i] = BlaTable::jump_guard(px.bail_sq, p.opts.bla_epsilon);
                    orbits[i] = &p.reference(px.j).orbit.f64;
                    keys[i] = &p.reference(px.j).lane_keys;
                    st.limit(i, orbits[i].len(), px.m, (max_iter - px.k) as usize, 0);
                    placed = true;
                    break;
                }
                let (at, col) = (slot.at, slot.col);
                write(
                    at,
                    finish::<S>(rc, &mut m64, row, col, &slot.px, e, &mut t, DE),
                );
                slots[i] = None;
            }
            if placed {
                active |= 1 << i;
            } else {
                active &= !(1 << i);
                delta = Cx::new(with_lane(delta.re, i, 0.0), with_lane(delta.im, i, 0.0));
                bail_v = with_lane(bail_v, i, f64::MAX);
                ms[i] = 0;
                orbits[i] = main_orbit;
                keys[i] = main_keys;
                st.left[i] = usize::MAX;
                st.wraps &= !(1 << i);
            }
        }
        if active == 0 {
            break;
        }
        let first = active.trailing_zeros() as usize;
        let tests = LaneTests {
            blank: &vm_blank,
            bail: bail_v,
            s0: (s0.re != 0.0 || s0.im != 0.0).then_some(s0v),
            floor0,
            crit: &critv,
            crit_tau: (!crit_refs).then_some(tau_v),
            low,
            active,
            first,
            main_orbit,
            main_keys,
            main_cycle: cycle_of(0),
            tau: tau_v,
            main_is_critical: p.shared.main_is_critical,
            max_iter,
            tubes: main_tube
                || (0..lanes)
                    .any(|i| active >> i & 1 == 1 && !p.reference(st.jrefs[i]).settle.is_empty()),
        };
        // Plain steps until some lane reaches a limit (known in advance) or raises an event.
        st.run_len = tests.shortest(&st.left);
        // A fresh machine per run, used only in this loop, for the steps at events (plain
        // runs step one of their own in `plain_steps`): one machine live across the whole row
        // stayed in memory, and every step's delta made store-to-load round trips.
        let mut vm = vm_blank.clone();
        vm.set_delta(&delta);
        vm.set_dc(&dc);
        let mut dvm = dv_blank.clone();
        if DE {
            dvm.set(&deriv);
            dvm.set_seed(&e_v);
        }
        let mut done = 0usize;
        let mut flagged = 0u64;
        // Each lane's reference values from its index on, as raw pointers: with slices every
        // gathered value paid a bounds check, 24 per step for Picard. In bounds: an active
        // lane reads below `ms[i] + left[i] ≤ orbits[i].len()` (`done < run_len ≤ left[i]`;
        // `left` reaches the last index only for a wrapping lane, and the radii are as long as
        // their orbit); an idle lane reads what the first active
        // lane reads (its results are masked out).
        let src = |i: usize| if active >> i & 1 == 1 { i } else { first };
        st.off = std::array::from_fn(|i| ms[src(i)]);
        st.cur = std::array::from_fn(|i| orbits[src(i)][ms[src(i)]..].as_ptr());
        st.cur_key = std::array::from_fn(|i| keys[src(i)][ms[src(i)]..].as_ptr());
        // Per lane: jumps taken in this run.
        let mut jumps = [0u32; 8];
        st.skipped = [0; 8];
        st.k_at = std::array::from_fn(|i| slots[i].as_ref().map_or(max_iter, |s| s.px.k));
        st.corrected = 0;
        // Lanes whose lookup found no jump at their current index (until their next step).
        let mut tried = 0u64;
        debug_assert!((0..lanes).all(|i| st.run_len <= orbits[src(i)].len() - ms[src(i)]));
        debug_assert!((0..lanes).all(|i| keys[src(i)].len() == orbits[src(i)].len()));
        while done < st.run_len {
            let start = done;
            let (pr, below) = plain(&tests, &mut vm, &mut dvm, &mut st, &mut done, tried);
            if done > start {
                tried = 0;
            }
            if below != 0 {
                flagged = below;
                break;
            }
            if done == st.run_len {
                // (A rebase in `plain_steps` shortened the run to the step it took.)
                break;
            }
            let (mut xr, mut event, mut rebase) = (pr.xr, pr.event, pr.rebase);
            let (nd, t0) = (pr.nd, pr.t0);
            let mut cycling = 0u64;
            if done + 1 == st.run_len {
                // Wrapping lanes at their reference's last index rebase whatever `|δ|`;
                // below the start's floor only scalar code can settle the pixel.
                // (A cyclic reference's lanes go round instead, below.)
                let ended;
                (ended, cycling) = tests.ending(&st);
                let ended = ended & !cycling;
                let mut scalar_end = ended & t0.lt_mask(&floor0);
                if crit_refs && ended & !scalar_end != 0 {
                    // Scalar code takes the nearest start: a critical point nearer than the
                    // main start (by the same `f64` operations) is its choice. (No lane
                    // raised a glitch here, so none is within `τ|δ|`.)
                    let mut x = xr;
                    x.assign_add(&xr, vm.delta());
                    let (mut d, mut tt) = (x, nd);
                    for c in &critv {
                        d.assign_sub(&x, c);
                        d.norm_sqr_into(&mut tt);
                        scalar_end |= tt.lt_mask(&t0) & ended;
                    }
                }
                event |= scalar_end;
                rebase |= ended & !scalar_end;
            }
            if event != 0 {
                flagged = event & active;
                break;
            }
            // BLA jumps, as scalar code would take them here (after the escape and glitch
            // tests, never where the lane rebases). A lane that jumped is tested again at its
            // new index before it steps: the run goes round without a step.
            let bla = pr.bla & !rebase & !cycling;
            if bla != 0 {
                let (mut moved, mut switch) = (false, 0u64);
                for i in (0..lanes).filter(|i| bla >> i & 1 == 1) {
                    let m = done.wrapping_add(st.off[i]);
                    let end = m + (st.left[i] - done) - (st.wraps >> i & 1) as usize;
                    let jump = st.tables[i]
                        .and_then(|tab| lane_memo.find(tab, m, end, nd.lane(i), guards[i]));
                    let Some(jp) = jump else {
                        tried |= 1 << i;
                        continue;
                    };
                    let px = &slots[i].as_ref().expect("active lane").px;
                    let dl = *vm.delta();
                    let mut di = Cx::new(dl.re.lane(i), dl.im.lane(i));
                    let dci = Cx::new(dc.re.lane(i), dc.im.lane(i));
                    if DE {
                        let dd = *dvm.get();
                        let mut ddi = Cx::new(dd.re.lane(i), dd.im.lane(i));
                        let ei = Cx::new(e_v.re.lane(i), e_v.im.lane(i));
                        jump_deriv(jp, &di, &dci, &px.dc, &mut ddi, &ei, &px.e);
                        dvm.set(&Cx::new(
                            with_lane(dd.re, i, ddi.re),
                            with_lane(dd.im, i, ddi.im),
                        ));
                    }
                    let len = jp.apply(&mut di, &dci, &px.dc, nd.lane(i)) as usize;
                    if !px.f64_ok(di.re * di.re + di.im * di.im, F64_LOW) {
                        switch |= 1 << i;
                    }
                    vm.set_delta(&Cx::new(
                        with_lane(dl.re, i, di.re),
                        with_lane(dl.im, i, di.im),
                    ));
                    st.off[i] = st.off[i].wrapping_add(len);
                    st.cur[i] = st.cur[i].wrapping_add(len);
                    st.cur_key[i] = st.cur_key[i].wrapping_add(len);
                    st.left[i] -= len;
                    st.skipped[i] += len as u32;
                    jumps[i] += 1;
                    moved = true;
                }
                if moved {
                    tests.moved(&mut st);
                    if switch != 0 {
                        // Deltas that fell towards underflow continue in `Fx`.
                        flagged = switch;
                        break;
                    }
                    continue;
                }
            }
            if rebase != 0 {
                let mut d = *vm.delta();
                xr = tests.rebase(&mut st, &mut d, &pr, rebase, done);
                vm.set_delta(&d);
            }
            // (A lane that rebased here left the cycle, as scalar code would after going
            // round: the same `X`, the same test.)
            let cycling = cycling & !rebase;
            if cycling != 0 {
                xr = tests.go_round(&mut st, cycling, done);
            }
            let (_, below) = tests.step::<S, DE>(&mut vm, &mut dvm, xr, &st.cur, done);
            done += 1;
            tried = 0;
            if below != 0 {
                flagged = below;
                break;
            }
        }
        delta = *vm.delta();
        if DE {
            deriv = *dvm.get();
        }
        pending = flagged;
        for i in 0..lanes {
            if active >> i & 1 == 0 {
                continue;
            }
            let slot = slots[i].as_mut().expect("active lane");
            let px = &mut slot.px;
            ms[i] = done.wrapping_add(st.off[i]);
            if px.j != st.jrefs[i] {
                px.j = st.jrefs[i];
                orbits[i] = &p.reference(px.j).orbit.f64;
                keys[i] = &p.reference(px.j).lane_keys;
            }
            px.corrected |= st.corrected >> i & 1 == 1;
            px.m = ms[i];
            px.k += done as u32 + st.skipped[i];
            px.steps += done as u64;
            px.bla_steps += u64::from(st.skipped[i]);
            px.bla_jumps += u64::from(jumps[i]);
            st.left[i] -= done;
            if st.left[i] == 0 {
                pending |= 1 << i;
            }
        }
    }
    for (a, b) in [
        (&totals.steps, t.steps),
        (&totals.bla_steps, t.bla_steps),
        (&totals.bla_jumps, t.bla_jumps),
        (&totals.corrected, t.corrected),
        (&totals.settled, t.settled),
        (&totals.mpfr, t.mpfr),
    ] {
        a.fetch_add(b, Ordering::Relaxed);
    }
    steps
}
