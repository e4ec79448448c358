//! A reference orbit as the pixel loops read it ([`Reference`]): the MPFR orbit rounded to
//! `f64` and `Fx`, its BLA table, the vector lanes' per-index keys ([`LaneKey`]), the settle
//! tube and the quiet path's norms. [`RefMaker`] builds them — the main reference during
//! preparation, a critical point's when a pixel first rebases onto it — within what the
//! memory limit leaves for tables ([`TableBudget`]).

use super::*;

/// A reference orbit and what the pixel loops read from it.
pub(super) struct Reference {
    pub(super) orbit: ReferenceOrbit,
    pub(super) table: Option<BlaTable>,
    /// What the vector lanes test at every index (see [`LaneKey`]).
    pub(super) lane_keys: Vec<LaneKey>,
    /// Per index `m`: the largest lane key `r2` at `m … m + 2^VECTOR_JUMP_LEVEL`, where a
    /// pixel with a smaller `|δ|²` has no long jump ahead (see `run`'s handoff).
    pub(super) long_ahead: Vec<f64>,
    pub(super) start: Cx<f64>,
    /// References that reach max_iter without escaping: per index, the `|δ|²` below which
    /// a pixel provably stays in a tube around the orbit to its end ([`settle_radii`]), so it
    /// is settled as interior at once (empty for other references).
    pub(super) settle: Vec<f64>,
    /// `|X_m|²` where `X_m` is more than 1e-100 from the first start and every critical point
    /// (`+∞` elsewhere): what the `Fx` loop's quiet path needs (see `run`).
    pub(super) quiet_x2: Vec<f64>,
}

impl Reference {
    /// Bytes a reference of `steps` steps takes without its BLA table: the orbit in both
    /// roundings and the per-index data of [`RefMaker::finish`] (lane keys and their
    /// look-ahead, the quiet path's `|X|²`, the settle tube and the `x` values it is computed
    /// from).
    pub(super) fn bytes_for(steps: u64) -> u64 {
        let per_index = size_of::<LaneKey>() + 3 * size_of::<f64>() + size_of::<Cx<f64>>();
        ReferenceOrbit::bytes_for(steps) + (steps + 1) * per_index as u64
    }
}

/// Bytes left for BLA tables under the render's memory limit, once the orbits are counted.
/// A reference whose table does not fit runs without one: plain perturbation steps against
/// the same orbit, so the counts are those of `--engine perturbation` there, only slower.
/// The render reports it ([`DeepStats::tables_skipped`]) rather than refusing a view whose
/// references turn out far shorter than max_iter (a nucleus of one period, an escaping
/// centre), which the refusal before the orbits are known would have to assume.
#[derive(Debug, Default)]
pub(super) struct TableBudget {
    pub(super) left: AtomicU64,
    pub(super) skipped: AtomicU32,
    /// The largest table that did not fit, in bytes.
    pub(super) largest_skipped: AtomicU64,
}

impl TableBudget {
    /// Takes `bytes` from the budget if they are there.
    pub(super) fn take(&self, bytes: u64) -> bool {
        let ok = self
            .left
            .fetch_update(Ordering::Relaxed, Ordering::Relaxed, |l| {
                l.checked_sub(bytes)
            })
            .is_ok();
        if !ok {
            self.skipped.fetch_add(1, Ordering::Relaxed);
            self.largest_skipped.fetch_max(bytes, Ordering::Relaxed);
        }
        ok
    }

    /// The tables left out so far, into the render's statistics.
    pub(super) fn report(&self, s: &mut DeepStats) {
        s.tables_skipped = self.skipped.load(Ordering::Relaxed);
        s.skipped_table_mib = self.largest_skipped.load(Ordering::Relaxed) >> 20;
    }
}

/// The per-index bounds the vector lanes test every step. (`repr(C)`: `tube` follows `r2`,
/// so lanes that test both load them as one pair, [`LaneKey::r2_tube`].)
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(super) struct LaneKey {
    /// The larger `r²` of the tree entry of `2^VECTOR_JUMP_LEVEL` steps (where one starts)
    /// and of the chain if it is at least that long (0 without a table): the lanes look a
    /// jump up only where a long one is possible.
    pub(super) r2: f64,
    /// The settle tube's `|δ|²` here (0 where the reference has none): a lane inside it goes
    /// to scalar code, which settles the pixel by the same test. Tested every step, so where
    /// a pixel settles is its own, not where a neighbour's event ended the lanes' run.
    pub(super) tube: f64,
    /// A `|δ|²` below which no critical point's test can fire here (see [`quiet_r2`]): the
    /// lanes skip those tests (the `n² − 1` points of Ishikawa's `F` cost a quarter of its
    /// step) while every lane is below it.
    pub(super) quiet: f64,
}

impl LaneKey {
    /// `[r2, tube]`.
    #[inline(always)]
    pub(super) fn r2_tube(&self) -> &[f64; 2] {
        // SAFETY: `repr(C)` puts `tube` right after `r2`, both `f64`: the layout of
        // `[f64; 2]`, with the same alignment.
        unsafe { &*(&self.r2 as *const f64).cast::<[f64; 2]>() }
    }
}

/// The `|δ|²` below which `|X + δ − P|² < κ|δ|²` cannot hold for any critical point `P`
/// (`κ`: 1 when the test hands over to critical-point references, Pauldelbrot's `τ²`
/// otherwise), for the `f64` values the lanes test. With `D = min |X − P|`, `|X + δ − P| ≥ D −
/// |δ|`, so `|δ| < D/(1 + √κ)` suffices; the margins (relative 1e-6, absolute 1e-14 of the
/// operands) exceed the rounding of the lanes' `x − P`, `|·|²` and `κ|δ|²` many times over,
/// so a lane below the bound would have computed no event: skipping the test changes
/// nothing.
pub(super) fn quiet_r2(x: Cx<f64>, crit: &[Cx<f64>], kappa: f64) -> f64 {
    let Some(d2) = crit
        .iter()
        .map(|c| norm(&Cx::new(x.re - c.re, x.im - c.im)))
        .min_by(f64::total_cmp)
    else {
        return f64::INFINITY;
    };
    let scale = crit
        .iter()
        .map(|c| c.re.abs().max(c.im.abs()))
        .fold(x.re.abs().max(x.im.abs()), f64::max);
    let d = d2.sqrt() * (1.0 - 1e-6) - 1e-14 * scale;
    let q = d / (1.0 + kappa.sqrt());
    if d > 0.0 && q.is_finite() {
        q * q * (1.0 - 1e-6)
    } else {
        0.0
    }
}

/// What computing a reference needs after `Prepared::new`: the main one is finished there, the
/// critical points' ones on first use.
pub(super) struct RefMaker {
    pub(super) params: SchemeParams,
    /// `c` of the references.
    pub(super) c: Cx<Mpfr>,
    pub(super) max_iter: u32,
    pub(super) bailout: Option<jungck_core::Decimal>,
    pub(super) bits: u32,
    /// BLA settings when the engine builds tables.
    pub(super) table: Option<BlaSettings>,
    /// `c` of the references rounded to `f64`, and the largest `|Δc|` of a pixel from it (0
    /// for Julia images): the disc the settle tubes hold for.
    pub(super) c_f64: Cx<f64>,
    pub(super) dc_max: f64,
    /// The first reference's start and the critical points, for the quiet path of `run`.
    pub(super) points: Vec<Cx<f64>>,
    /// The `κ` of the lanes' critical-point test ([`quiet_r2`]).
    pub(super) crit_kappa: f64,
    /// What the tables may take.
    pub(super) budget: TableBudget,
    /// Whether references get settle tubes ([`DeepOptions::settle`]).
    pub(super) settle: bool,
}

impl RefMaker {
    /// The reference started at critical point `p`, to max_iter steps (`None` if cancelled).
    pub(super) fn critical(&self, p: Cx<f64>, cancel: Option<&AtomicBool>) -> Option<Reference> {
        let bits = self.bits;
        let s = Cx::new(Mpfr::from_f64(p.re, &bits), Mpfr::from_f64(p.im, &bits));
        let orbit = reference_orbit(
            &self.params,
            &self.c,
            &s,
            self.max_iter,
            self.bailout.as_ref(),
            cancel,
        )?;
        Some(self.finish(orbit))
    }

    /// The tables and per-index data of a computed orbit.
    pub(super) fn finish(&self, orbit: ReferenceOrbit) -> Reference {
        self.finish_beside(orbit, |_| ()).0
    }

    /// [`Self::finish`], with `beside` run on the orbit while its BLA table is built: the
    /// table's passes are parallel, `beside` (the common start, a serial series run) takes a
    /// core they would leave idle between passes (on the deep benchmark views the two take
    /// about as long).
    pub(super) fn finish_beside<T: Send>(
        &self,
        orbit: ReferenceOrbit,
        beside: impl FnOnce(&ReferenceOrbit) -> T + Send,
    ) -> (Reference, T) {
        let (table, extra) = rayon::join(
            || {
                self.table
                    .as_ref()
                    .filter(|_| self.budget.take(BlaTable::bytes_for(orbit.len() as u64)))
                    .map(|set| BlaTable::build(&self.params, &orbit.fx, set))
            },
            || beside(&orbit),
        );
        let settle = if self.settle && orbit.lasts(self.max_iter) {
            let xs: Vec<Cx<f64>> = orbit.f64.iter().map(|s| s.x).collect();
            let cycle = orbit.cycle_start();
            let tube = settle_radii(&self.params, self.c_f64, self.dc_max, &xs, cycle);
            // A tube only in the last steps (a reference on a repelling cycle, a disc of `c`
            // with escaping parameters) would only cost the lanes its test. (Around a cycle
            // the tube holds for ever, at every index or none.)
            let early = if cycle.is_some() {
                tube.len()
            } else {
                tube.len().saturating_sub(TUBE_MIN_LEAD)
            };
            if tube[..early].iter().any(|&v| v > 0.0) {
                tube
            } else {
                Vec::new()
            }
        } else {
            Vec::new()
        };
        let j = VECTOR_JUMP_LEVEL;
        let crit = &self.points[1..];
        let lane_keys: Vec<LaneKey> = (0..orbit.f64.len())
            .map(|m| match &table {
                Some(t) => {
                    let tree = t.entry(j, m).map_or(0.0, |b| b.r2_f64);
                    tree.max(t.chain_r2(m, 1 << j))
                }
                None => 0.0,
            })
            .zip(&orbit.f64)
            .enumerate()
            .map(|(m, (r2, s))| LaneKey {
                r2,
                quiet: quiet_r2(s.x, crit, self.crit_kappa),
                tube: settle.get(m).copied().unwrap_or(0.0),
            })
            .collect();
        let long_ahead = (0..lane_keys.len())
            .map(|m| {
                let end = (m + (1 << j) + 1).min(lane_keys.len());
                lane_keys[m..end].iter().map(|k| k.r2).fold(0.0, f64::max)
            })
            .collect();
        let quiet_x2 = orbit
            .f64
            .iter()
            .map(|s| {
                let far = self
                    .points
                    .iter()
                    .all(|q| norm(&Cx::new(s.x.re - q.re, s.x.im - q.im)) > QUIET_SEP_SQ);
                let x2 = norm(&s.x);
                if far && x2.is_finite() {
                    x2
                } else {
                    f64::INFINITY
                }
            })
            .collect();
        let reference = Reference {
            quiet_x2,
            settle,
            lane_keys,
            long_ahead,
            start: orbit.f64[0].x,
            orbit,
            table,
        };
        (reference, extra)
    }
}

/// A reference's settle tube is kept only if it starts at least this many steps before the
/// reference's end.
pub(super) const TUBE_MIN_LEAD: usize = 64;

/// `|X − P|²` beyond which an `Fx` delta (`|δ|² < 1e-240`) cannot bring the pixel near `P`.
pub(super) const QUIET_SEP_SQ: f64 = 1e-200;
