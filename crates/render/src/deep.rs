//! Deep zoom: every pixel as a delta from MPFR reference orbits, in `f64` where that holds and
//! in the extended-exponent [`Fx`] where `f64` would underflow, skipping iterations with
//! bilinear approximation tables; and direct per-pixel MPFR, the slow ground truth.
//!
//! Per pixel (`docs/math.md` §8):
//! - the orbit is `x_k = X^j_m + δ` against reference `j` at index `m`. The references are the
//!   orbit of the view's centre and the orbits of the critical points of `F`, all at the centre's
//!   `c`, so a pixel may switch between them (`F` is autonomous for constant weights);
//! - **rebasing** (Zhuoran): when the pixel is closer to some reference's start than to the
//!   reference it follows, or that reference has ended, it continues from index 0 of the
//!   reference whose start is nearest;
//! - **glitches**: a pixel that comes within `τ·|δ|` of a critical point of `F` would lose the
//!   information that tells it from its neighbours (Pauldelbrot's test, generalised from the
//!   critical point 0 of `z^n + c` to the `D − 1` of `F`). It is counted and rebased onto the
//!   reference started at that point, where the delta is small again; with those references
//!   switched off the pixel is recomputed in MPFR instead;
//! - `δ` is `f64` while it and `Δc` are comfortably inside `f64`'s range, and `Fx` otherwise,
//!   switching back and forth as the orbit demands, so shallow views pay nothing for depth;
//! - with BLA, the longest table entry valid for `|δ|` replaces that many steps.

use crate::engine::{Partial, RenderControl, Span, run_batches, run_rect, smooth_value};
use crate::lanes::Simd;
use crate::start::{Coef, CommonStart, StartBounds, common_start};
use crate::view::{Plane, RenderSpec, ViewError};
use jungck_core::complex::Cx;
use jungck_core::decimal::ComplexDecimal;
use jungck_core::perturb::{
    Bla, BlaSettings, BlaTable, Coefs, DeltaMachine, F64Jump, PeriodDetector, RefStep, Rung,
    nucleus_offset, quad_step,
};
use jungck_core::poly::{CriticalPoints, aberth};
use jungck_core::real::Real;
use jungck_core::scheme::{Machine, Scheme, WithScheme, dispatch, step_degree};
use jungck_core::settle::settle_radii;
use jungck_core::{Fx, SchemeParams};
use jungck_mpfr::reference::{
    ReferenceOrbit, from_fx, reference_orbit, reference_orbit_until, to_fx, view_bits,
};
use jungck_mpfr::{MAX_PRECISION, Mpfr};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Mutex, OnceLock};

/// Which engine renders the pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// `f64` where its counts can be trusted, BLA otherwise.
    Auto,
    /// The direct `f64` SIMD engine.
    F64,
    /// Perturbation with rebasing, every step computed.
    Perturbation,
    /// Perturbation with bilinear-approximation skipping.
    Bla,
    /// Direct per-pixel MPFR (the ground truth; slow).
    Mpfr,
}

impl Engine {
    pub const ALL: [Engine; 5] = [
        Engine::Auto,
        Engine::F64,
        Engine::Perturbation,
        Engine::Bla,
        Engine::Mpfr,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Engine::Auto => "auto",
            Engine::F64 => "f64",
            Engine::Perturbation => "perturbation",
            Engine::Bla => "bla",
            Engine::Mpfr => "mpfr",
        }
    }

    /// The engine `auto` means for `spec`: `f64` while its counts can be trusted
    /// ([`crate::View::f64_accurate`]), BLA deeper.
    pub fn resolve(self, spec: &RenderSpec) -> Engine {
        match self {
            Engine::Auto if spec.view.f64_accurate() => Engine::F64,
            Engine::Auto => Engine::Bla,
            e => e,
        }
    }
}

impl std::str::FromStr for Engine {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Engine::ALL
            .into_iter()
            .find(|e| e.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                format!(
                    "unknown engine {s:?}: must be one of {}",
                    Engine::ALL.map(|e| e.name()).join(", ")
                )
            })
    }
}

/// Settings of the deep engines that do not change what the counts mean.
#[derive(Clone, Copy, Debug)]
pub struct DeepOptions {
    /// MPFR bits of the references (or of every pixel for `Mpfr`); automatic from the radius
    /// when `None`. A value below what the view needs is refused.
    pub precision: Option<u32>,
    /// BLA: relative size of the neglected terms per `T` (math.md §8).
    pub bla_epsilon: f64,
    /// Pauldelbrot's tolerance: a pixel within `τ·|δ|` of a critical point of `F` is a glitch.
    pub glitch_tolerance: f64,
    /// Rebase onto references started at the critical points of `F` (the glitch correction);
    /// off, glitched pixels are recomputed in MPFR.
    pub critical_references: bool,
    /// BLA: start every pixel where the view's common start ends, computed once as a series
    /// in the pixel's offset ([`crate::start`]); off, every pixel runs from iteration 0.
    pub series: bool,
    /// Settle a pixel as interior once it is inside its reference's proven tube
    /// ([`settle_radii`]); off, interior pixels step to max_iter (the counts are the same:
    /// for measuring the step rate on an interior view, where every pixel settles at once).
    pub settle: bool,
    /// Mandelbrot views: the disc of pixel `c`s the BLA tables, settle tubes and series start
    /// are made for, as a multiple (at least 1) of the one the view needs, so that pans and
    /// zooms out within it can reuse the references ([`crate::Renderer::reach`]). Above 1 the
    /// counts are the same, the jumps a little shorter.
    pub disc_margin: f64,
}

impl Default for DeepOptions {
    fn default() -> Self {
        DeepOptions {
            precision: None,
            bla_epsilon: 2f64.powi(-40),
            glitch_tolerance: 1e-3,
            critical_references: true,
            series: true,
            settle: true,
            disc_margin: 1.0,
        }
    }
}

/// What a deep render did, for `-v` and the benchmarks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DeepStats {
    pub bits: u32,
    /// The references are at the nucleus of this period near the centre (not at the centre).
    pub nucleus_period: Option<u32>,
    /// Steps of each reference orbit the render computed, in index order: the main one, then
    /// those of the critical points that some pixel rebased onto (they are computed then).
    pub reference_steps: Vec<usize>,
    /// Scheme steps computed per pixel, summed.
    pub perturbation_steps: u64,
    /// Steps replaced by BLA jumps, and the jumps.
    pub bla_steps: u64,
    pub bla_jumps: u64,
    /// Pixels that met Pauldelbrot's test and were corrected by a critical-point reference.
    pub corrected_pixels: u64,
    /// Pixels settled as interior inside a proven tube around their reference (docs/math.md
    /// §8.3a), without stepping them to max_iter.
    pub settled_pixels: u64,
    /// Pixels recomputed in MPFR (glitches that no reference could correct).
    pub mpfr_pixels: u64,
    /// Iterations of the common start that every pixel skipped (series approximation).
    pub series_steps: u32,
    /// References that run without a BLA table because it did not fit in the memory limit
    /// (plain perturbation there), and the largest such table in MiB.
    pub tables_skipped: u32,
    pub skipped_table_mib: u64,
}

/// Why a deep render was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeepError {
    #[error(transparent)]
    View(#[from] ViewError),
    #[error(
        "--precision {given} is too low for this view: its pixels need at least {need} bits \
         (leave --precision out to choose it automatically)"
    )]
    PrecisionTooLow { given: u32, need: u64 },
    #[error(
        "this view needs {need} bits of precision, more than the largest supported \
         ({MAX_PRECISION}): use a larger --radius"
    )]
    PrecisionTooHigh { need: u64 },
    #[error(
        "the reference orbits need about {need_mib} MiB ({refs} orbits of up to {steps} \
         steps), more than the limit of {limit_mib} MiB: lower --max-iter or raise --max-memory"
    )]
    TooLarge {
        need_mib: u64,
        limit_mib: u64,
        refs: usize,
        steps: u32,
    },
    #[error("interrupted")]
    Cancelled,
}

/// A reference orbit and what the pixel loops read from it.
struct Reference {
    orbit: ReferenceOrbit,
    table: Option<BlaTable>,
    /// What the vector lanes test at every index (see [`LaneKey`]).
    lane_keys: Vec<LaneKey>,
    /// Per index `m`: the largest lane key `r2` at `m … m + 2^VECTOR_JUMP_LEVEL`, where a
    /// pixel with a smaller `|δ|²` has no long jump ahead (see `run`'s handoff).
    long_ahead: Vec<f64>,
    start: Cx<f64>,
    /// References that reach max_iter without escaping: per index, the `|δ|²` below which
    /// a pixel provably stays in a tube around the orbit to its end ([`settle_radii`]), so it
    /// is settled as interior at once (empty for other references).
    settle: Vec<f64>,
    /// `|X_m|²` where `X_m` is more than 1e-100 from the first start and every critical point
    /// (`+∞` elsewhere): what the `Fx` loop's quiet path needs (see `run`).
    quiet_x2: Vec<f64>,
}

impl Reference {
    /// Bytes a reference of `steps` steps takes without its BLA table: the orbit in both
    /// roundings and the per-index data of [`RefMaker::finish`] (lane keys and their
    /// look-ahead, the quiet path's `|X|²`, the settle tube and the `x` values it is computed
    /// from).
    fn bytes_for(steps: u64) -> u64 {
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
struct TableBudget {
    left: AtomicU64,
    skipped: AtomicU32,
    /// The largest table that did not fit, in bytes.
    largest_skipped: AtomicU64,
}

impl TableBudget {
    /// Takes `bytes` from the budget if they are there.
    fn take(&self, bytes: u64) -> bool {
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
    fn report(&self, s: &mut DeepStats) {
        s.tables_skipped = self.skipped.load(Ordering::Relaxed);
        s.skipped_table_mib = self.largest_skipped.load(Ordering::Relaxed) >> 20;
    }
}

/// The per-index bounds the vector lanes test every step. (`repr(C)`: `tube` follows `r2`,
/// so lanes that test both load them as one pair, [`LaneKey::r2_tube`].)
#[derive(Clone, Copy, Debug)]
#[repr(C)]
struct LaneKey {
    /// The larger `r²` of the tree entry of `2^VECTOR_JUMP_LEVEL` steps (where one starts)
    /// and of the chain if it is at least that long (0 without a table): the lanes look a
    /// jump up only where a long one is possible.
    r2: f64,
    /// The settle tube's `|δ|²` here (0 where the reference has none): a lane inside it goes
    /// to scalar code, which settles the pixel by the same test. Tested every step, so where
    /// a pixel settles is its own, not where a neighbour's event ended the lanes' run.
    tube: f64,
    /// A `|δ|²` below which no critical point's test can fire here (see [`quiet_r2`]): the
    /// lanes skip those tests (the `n² − 1` points of Ishikawa's `F` cost a quarter of its
    /// step) while every lane is below it.
    quiet: f64,
}

impl LaneKey {
    /// `[r2, tube]`.
    #[inline(always)]
    fn r2_tube(&self) -> &[f64; 2] {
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
fn quiet_r2(x: Cx<f64>, crit: &[Cx<f64>], kappa: f64) -> f64 {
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
struct RefMaker {
    params: SchemeParams,
    /// `c` of the references.
    c: Cx<Mpfr>,
    max_iter: u32,
    bailout: Option<jungck_core::Decimal>,
    bits: u32,
    /// BLA settings when the engine builds tables.
    table: Option<BlaSettings>,
    /// `c` of the references rounded to `f64`, and the largest `|Δc|` of a pixel from it (0
    /// for Julia images): the disc the settle tubes hold for.
    c_f64: Cx<f64>,
    dc_max: f64,
    /// The first reference's start and the critical points, for the quiet path of `run`.
    points: Vec<Cx<f64>>,
    /// The `κ` of the lanes' critical-point test ([`quiet_r2`]).
    crit_kappa: f64,
    /// What the tables may take.
    budget: TableBudget,
    /// Whether references get settle tubes ([`DeepOptions::settle`]).
    settle: bool,
}

impl RefMaker {
    /// The reference started at critical point `p`, to max_iter steps (`None` if cancelled).
    fn critical(&self, p: Cx<f64>, cancel: Option<&AtomicBool>) -> Option<Reference> {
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
    fn finish(&self, orbit: ReferenceOrbit) -> Reference {
        self.finish_beside(orbit, |_| ()).0
    }

    /// [`Self::finish`], with `beside` run on the orbit while its BLA table is built: the
    /// table's passes are parallel, `beside` (the common start, a serial series run) takes a
    /// core they would leave idle between passes. (On 4e533 the two took 0.22 s and 0.28 s.)
    fn finish_beside<T: Send>(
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
const TUBE_MIN_LEAD: usize = 64;

/// `|X − P|²` beyond which an `Fx` delta (`|δ|² < 1e-240`) cannot bring the pixel near `P`.
const QUIET_SEP_SQ: f64 = 1e-200;

/// Everything computed once per deep render before the pixels.
pub struct Prepared {
    spec: RenderSpec,
    /// `Perturbation`, `Bla` or `Mpfr`.
    engine: Engine,
    opts: DeepOptions,
    bits: u32,
    mandelbrot: bool,
    /// `c` of the references (the centre for Mandelbrot images, the fixed `c` for Julia).
    c: Cx<Mpfr>,
    /// `c` rounded to `f64` (every pixel's escape radius and colour start from it; converting
    /// per pixel was 1.5 % of the 1e14 view).
    c_f64: (f64, f64),
    /// The pixel-plane centre in MPFR.
    center: Cx<Mpfr>,
    z0: Cx<Mpfr>,
    /// Pixel spacing `2r/H`.
    step: Fx,
    /// The references' `c` minus the view's (non-zero when a nucleus is the reference).
    shift: Cx<Fx>,
    refs: Vec<OnceLock<Reference>>,
    /// Held while a critical-point reference is built (the others wait for it, as they would
    /// in `OnceLock::get_or_init`, but a cancelled build leaves the slot empty).
    building: Mutex<()>,
    maker: RefMaker,
    /// Critical points of `F` at `c` that are not the first reference's start, for the test.
    critical: Vec<Cx<f64>>,
    /// The first reference starts at a critical point (Picard's 0).
    main_is_critical: bool,
    /// Where every pixel starts (BLA with the series on; iteration 0 otherwise).
    common: Option<CommonStart>,
    stats: DeepStats,
    /// What the pixels did so far, over every call.
    totals: Totals,
}

/// `|x|²` of a complex in `f64`.
fn norm(z: &Cx<f64>) -> f64 {
    z.re * z.re + z.im * z.im
}

impl Prepared {
    /// Validates the view (sides, memory, precision), finds the critical points and computes
    /// the reference orbits and BLA tables of `engine` (`Perturbation`, `Bla` or `Mpfr`).
    /// `cancel` interrupts the reference computation.
    pub(crate) fn new(
        spec: &RenderSpec,
        engine: Engine,
        opts: DeepOptions,
        memory_limit: u64,
        cancel: Option<&AtomicBool>,
    ) -> Result<Prepared, DeepError> {
        spec.view.validate_common(memory_limit)?;
        crate::engine::check_max_iter(spec.max_iter)?;
        let (mandelbrot, c_dec, z0_dec) = match &spec.plane {
            Plane::Julia { c } => (false, c.clone(), ComplexDecimal::zero()),
            Plane::Mandelbrot { z0 } => (true, spec.view.center.clone(), z0.clone()),
        };
        let mut need = view_bits(&spec.view.center, &spec.view.radius, spec.view.height);
        if !mandelbrot {
            // Julia images also need the fixed c to the pixels' accuracy.
            need = need.max(view_bits(&c_dec, &spec.view.radius, spec.view.height));
        }
        if need > u64::from(MAX_PRECISION) {
            return Err(DeepError::PrecisionTooHigh { need });
        }
        let bits = match opts.precision {
            Some(p) if u64::from(p) < need => {
                return Err(DeepError::PrecisionTooLow { given: p, need });
            }
            Some(p) => p,
            None => need as u32,
        };
        let mp = |z: &ComplexDecimal| Cx::<Mpfr>::from_decimal(z, &bits);
        let (c, center, z0) = (mp(&c_dec), mp(&spec.view.center), mp(&z0_dec));
        let radius = Mpfr::from_decimal(&spec.view.radius, &bits);
        let mut step = radius.0.clone() * 2u32;
        step /= spec.view.height;
        let step = to_fx(&Mpfr(step));

        let main_start = if mandelbrot { &z0 } else { &center };
        let main_f = main_start.to_f64();
        let (critical, main_is_critical) = critical_points(&spec.params, &c_dec, main_f);
        let main_f_cx = Cx::new(main_f.0, main_f.1);
        debug_assert!(matches!(
            engine,
            Engine::Perturbation | Engine::Bla | Engine::Mpfr
        ));
        let with_refs = engine != Engine::Mpfr;
        let n_refs = if !with_refs {
            0
        } else if opts.critical_references {
            1 + critical.len()
        } else {
            1
        };
        // Orbits are computed before their length is known, so each is counted at max_iter;
        // their BLA tables, ~6x an orbit's bytes per step, are built from what is left once a
        // reference's length is known (`TableBudget`): a reference of one period needs a
        // table of one period, whatever max_iter is.
        let steps = u64::from(spec.max_iter);
        let image =
            u64::from(spec.view.width) * u64::from(spec.view.height) * crate::view::BYTES_PER_PIXEL;
        // `extra`: orbit bytes beside the references' (a Mandelbrot centre's orbit while the
        // nucleus's is computed).
        let fits = |extra: u64| {
            let total = Reference::bytes_for(steps) * n_refs as u64 + extra + image;
            if total > memory_limit {
                return Err(DeepError::TooLarge {
                    need_mib: total >> 20,
                    limit_mib: memory_limit >> 20,
                    refs: n_refs + usize::from(extra > 0),
                    steps: spec.max_iter,
                });
            }
            Ok(())
        };
        fits(0)?;

        // The largest |Δc| of the image about the view's centre: half its diagonal plus a pixel.
        let (w, h) = (f64::from(spec.view.width), f64::from(spec.view.height));
        let mut half_diag = step;
        half_diag.mul_assign(&Fx::from(0.5 * (w * w + h * h).sqrt() + 1.0));
        let orbit = |c: &Cx<Mpfr>, s: &Cx<Mpfr>, len: u32| {
            reference_orbit(&spec.params, c, s, len, spec.bailout.as_ref(), cancel)
                .ok_or(DeepError::Cancelled)
        };
        let (mut main, mut ref_c, mut shift, mut nucleus) =
            (None, c.clone(), Cx::new(Fx::ZERO, Fx::ZERO), None);
        if with_refs && mandelbrot {
            // A centre that escapes before max_iter makes a short reference: every pixel that
            // lives longer must rebase and run without BLA past its end. The nucleus of the
            // minibrot the view is about never escapes. Its period shows while the centre's
            // orbit is computed (the ball method), and Newton by perturbation finds it to about
            // 2^-50 of the half-diagonal (math.md §8.5).
            let mut det = PeriodDetector::new(&spec.params, half_diag);
            let centre = reference_orbit_until(
                &spec.params,
                &c,
                main_start,
                spec.max_iter,
                spec.bailout.as_ref(),
                cancel,
                &mut |st, next| det.push(st, next),
            )
            .ok_or(DeepError::Cancelled)?;
            let period =
                (!centre.lasts(spec.max_iter) && !centre.escaped).then_some(centre.len() as u32);
            let found = period.and_then(|period| {
                let u = nucleus_offset(&spec.params, &centre.fx, period, half_diag)?;
                let mut cn = c.clone();
                cn.add_assign(&Cx::new(from_fx(u.re, bits), from_fx(u.im, bits)));
                Some((cn, u, period))
            });
            // The centre's orbit stays while the one that replaces it is computed.
            if period.is_some() {
                fits(Reference::bytes_for(centre.len() as u64))?;
            }
            if let Some((cn, u, period)) = found {
                // One period is the whole reference: at its end `X_p ≈ z0`, the start, and
                // every pixel rebases there (any orbit at the same `c` is a valid reference), so
                // the orbit need not stay periodic to max_iter, nor the nucleus be exact. An
                // error `e` only leaves `|X_p − z0| ≈ |dX_p/dc|·e`, far below the pixels' own
                // `|δ_p| ≈ |dX_p/dc|·|Δc|` for `e ≈ 2^-50ρ`.
                main = Some(orbit(&cn, main_start, period)?);
                ref_c = cn;
                shift = u;
                nucleus = Some(period);
            } else if centre.escaped || centre.lasts(spec.max_iter) {
                main = Some(centre);
            } else {
                main = Some(orbit(&c, main_start, spec.max_iter)?);
            }
        } else if with_refs {
            main = Some(orbit(&c, main_start, spec.max_iter)?);
        }
        let dc_max = if mandelbrot {
            let mut d = Fx::ZERO;
            shift.abs_into(&mut d);
            d.add_assign(&half_diag);
            if opts.disc_margin > 1.0 {
                d.mul_assign(&Fx::from(opts.disc_margin));
            }
            d
        } else {
            Fx::ZERO
        };
        let settings = BlaSettings {
            epsilon: opts.bla_epsilon,
            dc_max,
            mandelbrot,
        };
        let ref_c_f64 = ref_c.to_f64();
        let maker = RefMaker {
            params: spec.params.clone(),
            c: ref_c,
            max_iter: spec.max_iter,
            bailout: spec.bailout.clone(),
            bits,
            table: (engine == Engine::Bla).then_some(settings),
            c_f64: Cx::new(ref_c_f64.0, ref_c_f64.1),
            dc_max: dc_max.to_f64() * (1.0 + 1e-9),
            points: std::iter::once(main_f_cx)
                .chain(critical.iter().copied())
                .collect(),
            crit_kappa: if opts.critical_references {
                1.0
            } else {
                opts.glitch_tolerance * opts.glitch_tolerance
            },
            budget: TableBudget::default(),
            settle: opts.settle,
        };
        // The main orbit at its real length; the critical points' ones (built when a pixel
        // first needs one) still at max_iter.
        let orbits = main
            .as_ref()
            .map_or(0, |o| Reference::bytes_for(o.len() as u64))
            + Reference::bytes_for(steps) * (n_refs.saturating_sub(1)) as u64;
        maker.budget.left.store(
            memory_limit.saturating_sub(image + orbits),
            Ordering::Relaxed,
        );
        // Every pixel's common start (a series along the main orbit), computed while the
        // orbit's table is built.
        let common_of = |orbit: &ReferenceOrbit| {
            if engine != Engine::Bla || !opts.series {
                return None;
            }
            let start = orbit.f64[0].x;
            let t = if mandelbrot { dc_max } else { half_diag };
            let m64 = f64_machine(spec, maker.c.to_f64());
            // The escape radius is 1-Lipschitz in |c|, so no pixel's is below this.
            let r = (m64.bailout_sq().sqrt() - if mandelbrot { t.to_f64() } else { 0.0 })
                * (1.0 - 1e-12);
            let bounds = StartBounds {
                t,
                mandelbrot,
                start,
                critical: &critical,
                floor: floor_sq(&start),
                bail_sq: r * r,
                max_iter: spec.max_iter,
                epsilon: opts.bla_epsilon,
                // (A heuristic, not tuned: a quarter step per pixel.)
                max_steps: (spec.view.width.saturating_mul(spec.view.height) / 4).max(256),
                cycle_start: orbit.cycle_start(),
            };
            struct Run<'a>(&'a SchemeParams, &'a [RefStep<Fx>], &'a StartBounds<'a>);
            impl WithScheme for Run<'_> {
                type Output = Option<CommonStart>;
                fn run<S: Scheme>(self) -> Option<CommonStart> {
                    common_start::<S>(self.0, self.1, self.2)
                }
            }
            dispatch(spec.params.kind, Run(&spec.params, &orbit.fx, &bounds))
        };
        // The main reference now; one per critical point of F when a pixel first rebases onto
        // it (interior views and most Picard ones never do).
        let mut refs: Vec<OnceLock<Reference>> = Vec::new();
        let mut common = None;
        if let Some(orbit) = main {
            let (main_ref, cs) = maker.finish_beside(orbit, common_of);
            refs.push(OnceLock::from(main_ref));
            common = cs;
            if opts.critical_references {
                refs.extend(critical.iter().map(|_| OnceLock::new()));
            }
        }
        let mut stats = DeepStats {
            bits,
            nucleus_period: nucleus,
            series_steps: common.as_ref().map_or(0, |c| c.k),
            ..DeepStats::default()
        };
        maker.budget.report(&mut stats);
        Ok(Prepared {
            spec: spec.clone(),
            engine,
            opts,
            bits,
            mandelbrot,
            c_f64: c.to_f64(),
            c,
            center,
            z0,
            step,
            shift,
            refs,
            building: Mutex::new(()),
            maker,
            critical,
            main_is_critical,
            common,
            stats,
            totals: Totals::default(),
        })
    }

    /// Reference `i` (0 the main one, `i ≥ 1` the one from critical point `i − 1`) where it
    /// has been computed: the main one always, a critical point's once a pixel rebased onto it
    /// ([`Prepared::reference_or_build`]).
    fn reference(&self, i: usize) -> &Reference {
        self.refs[i].get().expect("built before any pixel is on it")
    }

    /// Reference `i`, computed the first time a pixel asks for it (by one thread; the others
    /// wait for it). `None` when `cancel` stops the computation (up to max_iter MPFR steps):
    /// the pixel is then abandoned and its batch discarded (`run_batches`).
    fn reference_or_build(&self, i: usize, cancel: Option<&AtomicBool>) -> Option<&Reference> {
        if let Some(r) = self.refs[i].get() {
            return Some(r);
        }
        let _one = self.building.lock().unwrap_or_else(|e| e.into_inner());
        if self.refs[i].get().is_none() {
            let r = self.maker.critical(self.critical[i - 1], cancel)?;
            let _ = self.refs[i].set(r);
        }
        self.refs[i].get()
    }

    /// Where reference `i` starts, without computing it.
    fn start(&self, i: usize) -> Cx<f64> {
        match i {
            0 => self.reference(0).start,
            _ => self.critical[i - 1],
        }
    }

    pub fn bits(&self) -> u32 {
        self.bits
    }

    /// The offset of pixel `(row, col)` from the centre, `((col + ½ − W/2)·s, −(row + ½ − H/2)·s)`
    /// with `s = 2r/H`: the pixel mapping of the `f64` engine, with one rounding in `Fx`.
    pub fn offset(&self, row: u32, col: u32) -> Cx<Fx> {
        let v = &self.spec.view;
        let u = f64::from(col) + 0.5 - 0.5 * f64::from(v.width);
        let w = -(f64::from(row) + 0.5 - 0.5 * f64::from(v.height));
        let mut re = self.step;
        re.mul_assign(&Fx::from(u));
        let mut im = self.step;
        im.mul_assign(&Fx::from(w));
        Cx::new(re, im)
    }

    /// Renders the rows of `partial` not done yet (see [`crate::Renderer::render_into`]).
    pub(crate) fn render_into(
        &self,
        partial: &mut Partial,
        ctl: &RenderControl,
    ) -> Result<bool, ViewError> {
        let rc = RowCtx::new(self, ctl.cancel);
        run_batches(&self.spec, partial, ctl, |spans| self.spans(&rc, spans))
    }

    /// Renders a rectangle of the view into the caller's buffers (see
    /// [`crate::Renderer::render_rect`]): `None` when cancelled.
    pub(crate) fn render_rect(
        &self,
        rect: &crate::Rect,
        counts: &mut [u32],
        smooth: &mut [f32],
        ctl: &RenderControl,
    ) -> Option<u64> {
        let rc = RowCtx::new(self, ctl.cancel);
        run_rect(rect, counts, smooth, ctl, |spans| self.spans(&rc, spans))
    }

    fn spans(&self, rc: &RowCtx, spans: Vec<Span>) -> u64 {
        dispatch(
            self.spec.params.kind,
            Rows {
                p: self,
                rc,
                spans,
                totals: &self.totals,
            },
        )
    }

    /// What the render did so far: the preparation's figures and the pixels' tallies over
    /// every call.
    pub fn stats(&self) -> DeepStats {
        let mut s = self.stats.clone();
        let t = &self.totals;
        let get = |a: &AtomicU64| a.load(Ordering::Relaxed);
        s.perturbation_steps = get(&t.steps);
        s.bla_steps = get(&t.bla_steps);
        s.bla_jumps = get(&t.bla_jumps);
        s.corrected_pixels = get(&t.corrected);
        s.settled_pixels = get(&t.settled);
        s.mpfr_pixels = get(&t.mpfr);
        self.maker.budget.report(&mut s);
        s.reference_steps = self
            .refs
            .iter()
            .filter_map(|r| r.get().map(|r| r.orbit.len()))
            .collect();
        s
    }

    /// `c` of the references (the nucleus near the centre of a Mandelbrot view, the view's
    /// `c` otherwise).
    pub(crate) fn reference_c(&self) -> &Cx<Mpfr> {
        &self.maker.c
    }

    /// The largest `|Δc|` of a pixel from [`Prepared::reference_c`] that the tables and
    /// settle tubes hold for (0 for Julia views).
    pub(crate) fn dc_max(&self) -> f64 {
        self.maker.dc_max
    }

    /// The deep engine it runs: `Perturbation`, `Bla` or `Mpfr`.
    pub fn engine(&self) -> Engine {
        self.engine
    }

    /// The count of pixel `(row, col)` in direct MPFR (the `mpfr` engine's pixel).
    pub fn mpfr_count(&self, row: u32, col: u32) -> u32 {
        struct One<'a>(&'a Prepared, u32, u32);
        impl WithScheme for One<'_> {
            type Output = u32;
            fn run<S: Scheme>(self) -> u32 {
                mpfr_pixel::<S>(self.0, self.1, self.2).0
            }
        }
        dispatch(self.spec.params.kind, One(self, row, col))
    }
}

/// The critical points of `F` at `c` (Aberth in `f64`; multiple roots converge slowly, so the
/// tolerance is loose and near-equal roots are merged), without the one that coincides with
/// the main reference's start; and whether one did.
fn critical_points(p: &SchemeParams, c: &ComplexDecimal, main: (f64, f64)) -> (Vec<Cx<f64>>, bool) {
    let cp = CriticalPoints::new(p, c);
    let roots = aberth::<f64, _>(&cp, cp.count(), &(), 1e-10, 2000)
        .or_else(|_| aberth::<f64, _>(&cp, cp.count(), &(), 1e-5, 4000))
        .unwrap_or_default();
    let scale = |z: &Cx<f64>| norm(z).sqrt().max(1.0);
    let mut out: Vec<Cx<f64>> = Vec::new();
    let mut main_is_critical = false;
    let main = Cx::new(main.0, main.1);
    for z in roots.into_iter().filter(|z| z.is_finite()) {
        let near = |a: &Cx<f64>, b: &Cx<f64>| {
            let d = Cx::new(a.re - b.re, a.im - b.im);
            norm(&d).sqrt() < 1e-6 * scale(a)
        };
        if near(&z, &main) {
            main_is_critical = true;
        } else if !out.iter().any(|o| near(o, &z)) {
            out.push(z);
        }
    }
    (out, main_is_critical)
}

/// Per-row tallies, added to the shared [`Totals`] once per row.
#[derive(Default)]
struct Tally {
    steps: u64,
    bla_steps: u64,
    bla_jumps: u64,
    corrected: u64,
    settled: u64,
    mpfr: u64,
}

#[derive(Default)]
struct Totals {
    steps: AtomicU64,
    bla_steps: AtomicU64,
    bla_jumps: AtomicU64,
    corrected: AtomicU64,
    settled: AtomicU64,
    mpfr: AtomicU64,
}

struct Rows<'a, 'b, 'c> {
    p: &'a Prepared,
    /// Built once per call (not per row): what every pixel reads.
    rc: &'a RowCtx<'b>,
    spans: Vec<Span<'c>>,
    totals: &'a Totals,
}

impl WithScheme for Rows<'_, '_, '_> {
    type Output = u64;
    fn run<S: Scheme>(self) -> u64 {
        let (p, rc, totals) = (self.p, self.rc, self.totals);
        // The jump memos live as long as a rayon job (several rows of one thread): their
        // answers hold for every pixel, and a memo warm from the row before misses less.
        self.spans
            .into_par_iter()
            .map_init(Memos::new, |memos, sp| {
                if p.engine == Engine::Mpfr {
                    mpfr_row::<S>(p, sp)
                } else {
                    deep_row::<S>(rc, sp, totals, memos)
                }
            })
            .sum()
    }
}

/// The number types the pixel loop runs in.
trait Num: Coef {
    const IS_F64: bool;
    fn steps(o: &ReferenceOrbit) -> &[RefStep<Self>];
    /// The references' starts, the critical points of the glitch test and the smallest
    /// rebased `|δ|²` per start (`RowCtx::min_f64`), in this type.
    fn points<'a>(rc: &'a RowCtx) -> (&'a [Cx<Self>], &'a [Cx<Self>], &'a [Self]);
    /// `|δ|² < r²` of a table entry.
    fn within(nd: Self, r: &Rung) -> bool;
    /// The jump of an [`F64Jump`] (only `f64` deltas take them).
    #[inline(always)]
    fn apply_f64(c: &F64Jump, delta: &mut Cx<Self>, dc: &Cx<Self>) {
        let of = |z: &Cx<f64>| Cx::new(Self::from_f64(z.re, &()), Self::from_f64(z.im, &()));
        let k = &c.k;
        let k = Coefs {
            a: of(&k.a),
            b: of(&k.b),
            aa: of(&k.aa),
            ab: of(&k.ab),
            bb: of(&k.bb),
        };
        quad_step(&k, delta, dc);
    }
    /// The jump of a tree entry (`dc` is the pixel's `Δc` in this type, zero when
    /// negligible; `nd = |δ|²`).
    #[inline(always)]
    fn apply(b: &Bla, delta: &mut Cx<Self>, _dc: &Cx<Self>, dc_fx: &Cx<Fx>, nd: Self) {
        let mut d = Cx::new(delta.re.fx(), delta.im.fx());
        b.apply(&mut d, dc_fx, &nd.fx());
        *delta = Cx::new(Self::of_fx(d.re), Self::of_fx(d.im));
    }
}

impl Num for f64 {
    const IS_F64: bool = true;
    #[inline(always)]
    fn steps(o: &ReferenceOrbit) -> &[RefStep<f64>] {
        &o.f64
    }
    fn points<'a>(rc: &'a RowCtx) -> (&'a [Cx<f64>], &'a [Cx<f64>], &'a [f64]) {
        (&rc.starts_f64, &rc.crit_f64, &rc.min_f64)
    }
    #[inline(always)]
    fn within(nd: f64, r: &Rung) -> bool {
        nd < r.r2_f64
    }
    #[inline(always)]
    fn apply_f64(c: &F64Jump, delta: &mut Cx<f64>, dc: &Cx<f64>) {
        quad_step(&c.k, delta, dc);
    }
    #[inline(always)]
    fn apply(b: &Bla, delta: &mut Cx<f64>, dc: &Cx<f64>, dc_fx: &Cx<Fx>, nd: f64) {
        match &b.k_f64 {
            Some(k) => quad_step(k, delta, dc),
            None => {
                let mut d = Cx::new(Fx::from(delta.re), Fx::from(delta.im));
                b.apply(&mut d, dc_fx, &Fx::from(nd));
                *delta = Cx::new(d.re.to_f64(), d.im.to_f64());
            }
        }
    }
}

impl Num for Fx {
    const IS_F64: bool = false;
    #[inline(always)]
    fn steps(o: &ReferenceOrbit) -> &[RefStep<Fx>] {
        &o.fx
    }
    fn points<'a>(rc: &'a RowCtx) -> (&'a [Cx<Fx>], &'a [Cx<Fx>], &'a [Fx]) {
        (&rc.starts_fx, &rc.crit_fx, &rc.min_fx)
    }
    #[inline(always)]
    fn within(nd: Fx, r: &Rung) -> bool {
        nd < r.r2
    }
}

/// A BLA jump: a tree entry, or (for `f64` deltas) a chain to the next dip or a tree entry's
/// compact copy.
#[derive(Clone, Copy)]
enum Jump<'a> {
    Tree(&'a Bla),
    F64(&'a F64Jump),
}

impl Jump<'_> {
    /// The steps it skips.
    #[inline(always)]
    fn len(self) -> u32 {
        match self {
            Jump::Tree(b) => b.len,
            Jump::F64(c) => c.len,
        }
    }

    /// The jump (`core::perturb::quad_step`); the number of steps skipped.
    #[inline(always)]
    fn apply<R: Num>(self, delta: &mut Cx<R>, dc: &Cx<R>, dc_fx: &Cx<Fx>, nd: R) -> u32 {
        match self {
            Jump::Tree(b) => R::apply(b, delta, dc, dc_fx, nd),
            Jump::F64(c) => R::apply_f64(c, delta, dc),
        }
        self.len()
    }
}

/// The jump a delta with `|δ|² = nd` takes at reference index `m` without passing `end`: the
/// longer of the tree's entry (at odd indices) and the chain to the next dip, if either is
/// valid (`jump_guard`: see [`BlaTable::jump_guard`]). None at index 0, where a pixel has just
/// started or rebased.
#[inline(always)]
fn find_jump<R: Num>(
    tab: &BlaTable,
    m: usize,
    end: usize,
    nd: R,
    jump_guard: f64,
) -> Option<Jump<'_>> {
    if m == 0 {
        return None;
    }
    let ok = |r: &Rung| r.x2_max < jump_guard && R::within(nd, r);
    let tree = if m & 1 == 1 {
        if R::IS_F64 {
            tab.lookup_level(m, end, ok)
        } else {
            tab.lookup_level_bisect(m, end, ok)
        }
    } else {
        None
    };
    // (`Fx` deltas are below 1e-145: they pass every dip the tree's entries cover.)
    if R::IS_F64
        && let Some(c) = tab.chain(m, end, tree.map_or(0, |l| 1 << l), ok)
    {
        return Some(Jump::F64(c));
    }
    let l = tree?;
    if R::IS_F64 {
        let c = tab.compact(l, m);
        if c.len != 0 {
            return Some(Jump::F64(c));
        }
    }
    Some(Jump::Tree(tab.entry(l, m)?))
}

/// The jump memos of the rows of one rayon job (`map_init`, all on one thread): one for the
/// scalar code (pixel starts, the same path for most pixels) and one for the lanes (jumps at
/// scattered indices), so that the lanes do not evict the path. The lanes' has 4096 slots: with 512, 1e50's lanes (a dip every ~100
/// of 86 614 indices) missed often enough that memo lookups were 10 % of its render. Larger
/// (2048 and 16 384 slots) was 4–15 % slower on every bench view: the memos left the caches.
struct Memos<'a> {
    scalar: JumpMemo<'a>,
    lanes: JumpMemo<'a>,
}

impl Memos<'_> {
    fn new() -> Self {
        Memos {
            scalar: JumpMemo::new(),
            lanes: JumpMemo::with_slots(12),
        }
    }
}

/// [`find_jump`]'s answers for `f64` deltas, remembered per index for the interval of `|δ|²`
/// in which the answer cannot change ([`BlaTable::quiet_interval`]). Pixels of one view take
/// the same jumps at the same indices, mostly (every pixel of 5e113 starts with the same ~40
/// jumps), and a lookup reads the tree's rungs, the chain's key and the jump: several cache
/// misses, where a remembered answer costs one. The answer is exactly `find_jump`'s, so the
/// counts do not change. (`Fx` deltas are looked up every time: a memo of those cost 4e533
/// more than it saved.)
///
/// Two ways per set, the most recently used first: with one, 1e50's scalar memo missed on
/// one lookup in five, half of them where neighbouring pixels at the same index wanted
/// answers for different `|δ|²` intervals and evicted each other, half on other indices.
struct JumpMemo<'a> {
    slots: Vec<[Option<MemoSlot<'a>>; 2]>,
}

#[derive(Clone, Copy)]
struct MemoSlot<'a> {
    table: *const BlaTable,
    m: usize,
    end: usize,
    guard: f64,
    lo: f64,
    hi: f64,
    jump: Option<Jump<'a>>,
}

impl<'a> JumpMemo<'a> {
    /// 512 slots (32 KB): the paths of one view's pixels fit, and it stays in L1/L2.
    fn new() -> Self {
        Self::with_slots(9)
    }

    /// `2^bits` slots, in `2^(bits − 1)` sets of two (`bits ≥ 1`).
    fn with_slots(bits: u32) -> Self {
        debug_assert!(bits >= 1);
        JumpMemo {
            slots: vec![[None; 2]; 1 << (bits - 1)],
        }
    }

    /// `find_jump(tab, m, end, nd, guard)`.
    #[inline(always)]
    fn find<R: Num>(
        &mut self,
        tab: &'a BlaTable,
        m: usize,
        end: usize,
        nd: R,
        guard: f64,
    ) -> Option<Jump<'a>> {
        if !R::IS_F64 {
            return find_jump(tab, m, end, nd, guard);
        }
        let x = nd.to_f64();
        // (Tree starts are `1 + i·2^j`: their low bits alike, hence the multiplicative hash.)
        let h = ((m as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 32) as usize;
        let mask = self.slots.len() - 1;
        let set = &mut self.slots[h & mask];
        let fits = |s: &Option<MemoSlot>| {
            s.as_ref().is_some_and(|s| {
                s.m == m
                    && s.end == end
                    && s.guard == guard
                    && std::ptr::eq(s.table, tab)
                    && s.lo <= x
                    && x < s.hi
            })
        };
        if fits(&set[0]) {
            return set[0].and_then(|s| s.jump);
        }
        if fits(&set[1]) {
            set.swap(0, 1);
            return set[0].and_then(|s| s.jump);
        }
        let jump = find_jump(tab, m, end, nd, guard);
        if x.is_finite() {
            let (lo, hi) = tab.quiet_interval(m, x);
            set[1] = set[0];
            set[0] = Some(MemoSlot {
                table: tab,
                m,
                end,
                guard,
                lo,
                hi,
                jump,
            });
        }
        jump
    }
}

/// Below this `|δ|²` (`|δ| ≈ 1e-145`) the `f64` loop's squared norms would underflow: the
/// delta moves to `Fx`.
const F64_LOW: f64 = 1e-290;
/// Back to `f64` only above this (hysteresis, so an orbit near the limit does not flip-flop).
const F64_HIGH: f64 = 1e-270;

/// Where a pixel is: iteration, reference, index in it, and its delta when it changes type.
#[derive(Clone)]
struct Pixel {
    k: u32,
    j: usize,
    m: usize,
    delta: Cx<Fx>,
    dc: Cx<Fx>,
    dc_f64: Cx<f64>,
    /// The pixel's own `c` in `f64` (the fixed `c` of Julia images): its escape radius and colour.
    c_f64: Cx<f64>,
    bail_sq: f64,
    /// `|Δc|²` if it is too small for `f64` (then it must stay negligible against `δ`).
    dc_tiny: Option<f64>,
    corrected: bool,
    settled: bool,
    steps: u64,
    bla_steps: u64,
    bla_jumps: u64,
}

impl Pixel {
    /// May the delta live in `f64` at `|δ|² = nd`?
    #[inline(always)]
    fn f64_ok(&self, nd: f64, low: f64) -> bool {
        (nd >= low || nd == 0.0) && self.dc_tiny.is_none_or(|t| nd > t && nd >= low)
    }

    /// Does scalar code run the pixel's current delta in `f64` ([`drive`]'s choice)?
    #[inline(always)]
    fn in_f64(&self) -> bool {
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
    fn escape_now(&self, orbit: &[RefStep<f64>], max_iter: u32) -> Option<Exit> {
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
fn escape_test<R: Num>(x: &mut Cx<R>, nx: &mut R, xm: &Cx<R>, delta: &Cx<R>, bail: &R) -> bool {
    x.assign_add(xm, delta);
    x.norm_sqr_into(nx);
    *nx > *bail || !nx.is_finite()
}

enum Exit {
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
struct RowCtx<'a> {
    p: &'a Prepared,
    /// The render's cancel flag, for the lazy reference builds.
    cancel: Option<&'a AtomicBool>,
    tau_sq: f64,
    starts_f64: Vec<Cx<f64>>,
    starts_fx: Vec<Cx<Fx>>,
    crit_f64: Vec<Cx<f64>>,
    crit_fx: Vec<Cx<Fx>>,
    /// Per start (the first reference's, then the critical points'): the smallest `|x − P|²`
    /// a rebase onto it may produce. The stored `P` and `X_m` carry rounding errors of
    /// `2^-53|P|`, so a delta below `2^-30|P|` would keep fewer than 23 good bits (a start at 0
    /// has no such limit: Zhuoran's case).
    min_f64: Vec<f64>,
    min_fx: Vec<Fx>,
}

/// Rebased deltas smaller than this fraction of the start's size are refused (see `RowCtx`).
const REBASE_FLOOR: f64 = 9.313225746154785e-10; // 2^-30

fn floor_sq(p: &Cx<f64>) -> f64 {
    let r = norm(p).sqrt() * REBASE_FLOOR;
    r * r
}

impl<'a> RowCtx<'a> {
    fn new(p: &'a Prepared, cancel: Option<&'a AtomicBool>) -> Self {
        let starts_f64: Vec<Cx<f64>> = (0..p.refs.len()).map(|i| p.start(i)).collect();
        let min_f64: Vec<f64> = std::iter::once(starts_f64.first().map_or(0.0, floor_sq))
            .chain(p.critical.iter().map(floor_sq))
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
            crit_fx: fx(&p.critical),
            crit_f64: p.critical.clone(),
            min_fx: min_f64.iter().map(|v| Fx::from(*v)).collect(),
            min_f64,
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
#[inline(always)]
fn run<'a, S: Scheme, R: Num>(
    rc: &RowCtx<'a>,
    bail_sq: f64,
    dm_out: &mut DeltaMachine<R>,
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
            let glitch_main = p.main_is_critical && t < lim;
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
            let len = jp.apply(&mut tmp, dm.dc(), &px.dc, nd);
            dm.set_delta(&tmp);
            m += len as usize;
            k += len;
            px.bla_steps += u64::from(len);
            px.bla_jumps += 1;
        } else {
            dm.step::<S>(&orbit[m]);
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
    exit
}

/// Runs a pixel in scalar code from its current state, through type changes, until it has a
/// result or (with `vector`) is ready for plain `f64` steps in a lane (`Exit::Handoff`).
fn drive<'a, S: Scheme>(
    rc: &RowCtx<'a>,
    px: &mut Pixel,
    d64: &mut DeltaMachine<f64>,
    dfx: &mut DeltaMachine<Fx>,
    vector: bool,
    memo: &mut JumpMemo<'a>,
) -> Exit {
    loop {
        let e = if px.in_f64() {
            run::<S, f64>(rc, px.bail_sq, d64, px, vector, memo)
        } else {
            run::<S, Fx>(rc, px.bail_sq, dfx, px, false, memo)
        };
        if !matches!(e, Exit::Switch) {
            return e;
        }
    }
}

/// An `f64` machine at `c` with the render's bailout: pixels' escape radii and colours.
fn f64_machine(spec: &RenderSpec, c: (f64, f64)) -> Machine<f64> {
    let mut m = Machine::<f64>::new(&spec.params, &Cx::new(c.0, c.1), &());
    let bail = spec.bailout.as_ref().map(|b| f64::from_decimal(b, &()));
    m.set_user_bailout(bail.as_ref());
    m
}

/// A pixel's starting state.
fn start_pixel(p: &Prepared, m64: &mut Machine<f64>, row: u32, col: u32) -> Pixel {
    let off = p.offset(row, col);
    let (delta, dc) = if p.mandelbrot {
        let mut dc = off;
        dc.sub_assign(&p.shift);
        (Cx::new(Fx::ZERO, Fx::ZERO), dc)
    } else {
        (off, Cx::new(Fx::ZERO, Fx::ZERO))
    };
    let c_f64 = pixel_c(p, &off);
    m64.set_c(&c_f64);
    let (k, m, delta) = match &p.common {
        Some(cs) => (
            cs.k,
            cs.m,
            cs.delta(if p.mandelbrot { &dc } else { &delta }),
        ),
        None => (0, 0, delta),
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
        corrected: false,
        settled: false,
        steps: 0,
        bla_steps: 0,
        bla_jumps: 0,
    }
}

/// The `c` in `f64` of the pixel at `off` from the centre (the fixed `c` of Julia images):
/// its escape radius and the colour's extra steps.
fn pixel_c(p: &Prepared, off: &Cx<Fx>) -> Cx<f64> {
    let (cf, off) = (p.c_f64, off.to_f64());
    if p.mandelbrot {
        Cx::new(cf.0 + off.0, cf.1 + off.1)
    } else {
        Cx::new(cf.0, cf.1)
    }
}

/// Count and smooth value of a finished pixel (recomputed in MPFR after a glitch).
fn finish<S: Scheme>(
    p: &Prepared,
    m64: &mut Machine<f64>,
    row: u32,
    col: u32,
    px: &Pixel,
    e: Exit,
    t: &mut Tally,
) -> (u32, f32, u64) {
    let ln_d = (step_degree(&p.spec.params) as f64).ln();
    t.steps += px.steps;
    t.bla_steps += px.bla_steps;
    t.bla_jumps += px.bla_jumps;
    t.corrected += u64::from(px.corrected);
    t.settled += u64::from(px.settled);
    m64.set_c(&px.c_f64);
    match e {
        Exit::Escaped(k, x) => (k, smooth_value::<S>(m64, k, x, ln_d), px.steps),
        Exit::MaxIter => (p.spec.max_iter, f32::NAN, px.steps),
        _ => {
            t.mpfr += 1;
            let (k, x, s) = mpfr_pixel::<S>(p, row, col);
            let sv = x.map_or(f32::NAN, |x| smooth_value::<S>(m64, k, x, ln_d));
            (k, sv, px.steps + s)
        }
    }
}

fn deep_row<'a, S: Scheme>(
    rc: &RowCtx<'a>,
    sp: Span,
    totals: &Totals,
    memos: &mut Memos<'a>,
) -> u64 {
    match crate::engine::KernelChoice::select(crate::Isa::Auto) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `select` returns it only when the CPU supports AVX-512F.
        crate::engine::KernelChoice::Avx512 => unsafe {
            deep_row_avx512::<S>(rc, sp, totals, memos)
        },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `select` returns it only when the CPU supports AVX2.
        crate::engine::KernelChoice::Avx2 => unsafe { deep_row_avx2::<S>(rc, sp, totals, memos) },
        crate::engine::KernelChoice::Portable => {
            deep_row_lanes::<S, crate::lanes::Lanes<4>>(rc, sp, totals, plain_steps::<S, _>, memos)
        }
    }
}

/// A lane kernel for one instruction set: [`deep_row_lanes`] over its vector type, with the
/// plain steps in a function of their own compiled for that set (see [`plain_steps`]).
macro_rules! lane_kernel {
    ($name:ident, $feature:literal, $lanes:ty) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = $feature)]
        fn $name<'a, S: Scheme>(
            rc: &RowCtx<'a>,
            sp: Span,
            totals: &Totals,
            memos: &mut Memos<'a>,
        ) -> u64 {
            #[target_feature(enable = $feature)]
            #[inline(never)]
            fn plain<S: Scheme>(
                t: &LaneTests<$lanes>,
                vm: &mut DeltaMachine<$lanes>,
                st: &mut LaneState,
                done: &mut usize,
                tried: u64,
            ) -> (Probe<$lanes>, u64) {
                plain_steps::<S, $lanes>(t, vm, st, done, tried)
            }
            // (The closure has this function's target features, so it may call `plain`.)
            let plain: PlainSteps<$lanes> =
                |t, vm, st, done, tried| plain::<S>(t, vm, st, done, tried);
            deep_row_lanes::<S, $lanes>(rc, sp, totals, plain, memos)
        }
    };
}

lane_kernel!(deep_row_avx512, "avx512f", crate::lanes::x86::F64x8);
lane_kernel!(deep_row_avx2, "avx2", crate::lanes::x86::F64x4);

/// Vector lanes look a BLA jump up only where one of at least `2^VECTOR_JUMP_LEVEL` steps is
/// valid; shorter jumps save less than the lookup costs.
const VECTOR_JUMP_LEVEL: usize = 4;

/// What the lane loop's tests found at one index (see `deep_row_lanes`).
struct Probe<L: Simd> {
    /// The lanes' `X`.
    xr: Cx<L>,
    /// `x − s₀`, the delta a rebase onto the main start would give, and its `|·|²`.
    x0: Cx<L>,
    t0: L,
    /// `|δ|²`.
    nd: L,
    /// Escapes and critical-point events of active lanes, lanes that may jump, lanes that
    /// rebase.
    event: u64,
    bla: u64,
    rebase: u64,
}

/// Lane `i`'s reference step at `done` steps past `cur[i]`.
///
/// # Safety
/// `cur[i] + done` must point into the lane's reference orbit (see `deep_row_lanes`).
#[inline(always)]
unsafe fn ref_at(cur: &[*const RefStep<f64>; 8], i: usize, done: usize) -> &RefStep<f64> {
    unsafe { &*cur[i].wrapping_add(done) }
}

/// The lanes' `X` at `done` steps past `cur`.
#[inline(always)]
fn gather_x<L: Simd>(cur: &[*const RefStep<f64>; 8], done: usize) -> Cx<L> {
    // SAFETY: the lane loop's pointers stay in bounds (see `deep_row_lanes`).
    L::gather_cx(|i| unsafe { &ref_at(cur, i, done).x })
}

/// What the lane loop tests against during one run (its lanes do not change within it).
/// (Methods rather than closures over the loop's locals: as closures the kernel ran 20×
/// slower.)
struct LaneTests<'a, L: Simd> {
    /// A machine with the scheme's constants (its registers are overwritten).
    blank: &'a DeltaMachine<L>,
    bail: L,
    /// The main reference's start, `None` when it is 0 (Picard's `z^n + c`).
    s0: Option<Cx<L>>,
    floor0: L,
    crit: &'a [Cx<L>],
    /// Pauldelbrot's `τ²` when critical points only matter for the glitch test.
    crit_tau: Option<L>,
    low: L,
    active: u64,
    /// The first active lane (idle lanes read what it reads, see [`LaneTests::moved`]).
    first: usize,
    /// For rebases onto the main reference's start ([`LaneTests::rebase`]): that reference,
    /// Pauldelbrot's `τ²`, whether its start is a critical point, and the iteration limit.
    main_orbit: &'a [RefStep<f64>],
    main_keys: &'a [LaneKey],
    main_cycle: Option<(usize, usize)>,
    tau: L,
    main_is_critical: bool,
    max_iter: u32,
    /// Whether some lane's reference (or the main one, which lanes rebase onto) has a settle
    /// tube: only then do the lanes test [`LaneKey::tube`].
    tubes: bool,
}

/// Where the lanes are: their reference, index and limits, kept across the lane loop's runs
/// and updated by it and by [`plain_steps`] (which rebases lanes itself).
struct LaneState<'a> {
    /// Per lane: its reference, that reference's table (if BLA is on), and its cycle
    /// (`ReferenceOrbit::cycle`) with its length.
    jrefs: [usize; 8],
    tables: [Option<&'a BlaTable>; 8],
    cycles: [Option<(usize, usize)>; 8],
    lens: [usize; 8],
    /// The main reference's table (if BLA is on).
    main_table: Option<&'a BlaTable>,
    /// Per lane: steps left before a reference end or max_iter, from the run's start.
    left: [usize; 8],
    /// Lanes that run one step further than `left` says, to the last index of their
    /// reference, and rebase there onto the main start themselves (Zhuoran's rebase at a
    /// reference's end) where scalar code would choose it, or go round a cyclic reference; a
    /// pixel that a critical point would take goes to scalar code.
    wraps: u64,
    /// The steps before the first lane reaches its limit.
    run_len: usize,
    /// Lane `i` is at index `done + off[i]` of its reference (wrapping: after a rebase the
    /// offset is negative) and reads it at `cur[i] + done`; jumps add to both. Only the sums
    /// are in bounds, hence `wrapping_add`.
    off: [usize; 8],
    cur: [*const RefStep<f64>; 8],
    cur_key: [*const LaneKey; 8],
    /// Per lane: steps skipped by jumps in this run, and the iteration count when the run
    /// began.
    skipped: [u32; 8],
    k_at: [u32; 8],
    /// Lanes whose rebase in this run corrected a glitch.
    corrected: u64,
}

impl LaneState<'_> {
    /// Lane `i`'s limit once it is at index `m` of a reference of `len` entries with `iters`
    /// iterations left, `done` steps into the run ([`lane_limit`]).
    #[inline(always)]
    fn limit(&mut self, i: usize, len: usize, m: usize, iters: usize, done: usize) {
        let (l, w) = lane_limit(len, m, iters);
        self.left[i] = done + l;
        self.wraps = self.wraps & !(1 << i) | u64::from(w) << i;
    }

    /// Lane `i`'s iterations left after `done` steps of this run.
    #[inline(always)]
    fn budget(&self, i: usize, max_iter: u32, done: usize) -> usize {
        (max_iter - self.k_at[i] - self.skipped[i]) as usize - done
    }
}

/// Steps a lane may run from index `m` of a reference of `len` steps with `iters`
/// iterations left, and whether it wraps at the reference's end.
#[inline(always)]
fn lane_limit(len: usize, m: usize, iters: usize) -> (usize, bool) {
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
    fn shortest(&self, left: &[usize; 8]) -> usize {
        (0..L::LANES).map(|i| left[i]).min().unwrap_or(0)
    }

    /// After some lanes' pointers moved (a jump, a rebase, a cycle): idle lanes read what the
    /// first active lane reads (their results are masked out, but their reads must be in
    /// bounds), and the run ends at the new shortest limit.
    #[inline(always)]
    fn moved(&self, st: &mut LaneState<'_>) {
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
    fn ending(&self, st: &LaneState<'_>) -> (u64, u64) {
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
    fn go_round(&self, st: &mut LaneState<'_>, cycling: u64, done: usize) -> Cx<L> {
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
    fn rebase(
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

    /// The tests of every lane at `done` steps past `cur`, before its step.
    #[inline(always)]
    fn probe(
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
        let (r2, tube) = if self.tubes {
            let [r2, tube] = L::gather_pair(|i| key(i).r2_tube());
            (r2, Some(tube))
        } else {
            (L::from_fn(|i| key(i).r2), None)
        };
        let bla = nd.lt_mask(&r2) & self.active & !tried;
        // (`x − 0` is `x` exactly, so a start at 0 needs no arithmetic.)
        let (x0, t0) = match &self.s0 {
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
        if !self.crit.is_empty() {
            let quiet = L::from_fn(|i| key(i).quiet);
            if !nd.lt_mask(&quiet) & self.active != 0 {
                for c in self.crit {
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
    fn step<S: Scheme>(
        &self,
        vm: &mut DeltaMachine<L>,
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
        vm.step::<S>(&rs);
        let mut nd = L::from_f64(0.0, &());
        vm.delta().norm_sqr_into(&mut nd);
        (nd, nd.lt_mask(&self.low) & self.active)
    }
}

/// [`plain_steps`] for one lane type, compiled as a function of its own for the kernel's
/// instruction set.
type PlainSteps<L> =
    fn(&LaneTests<L>, &mut DeltaMachine<L>, &mut LaneState, &mut usize, u64) -> (Probe<L>, u64);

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
fn plain_steps<S: Scheme, L: Simd>(
    t: &LaneTests<L>,
    vm: &mut DeltaMachine<L>,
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
    let mut at = *done;
    let mut nd = L::from_f64(0.0, &());
    m.delta().norm_sqr_into(&mut nd);
    let mut pr = t.probe(&m, nd, &st.cur, &st.cur_key, at, tried);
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
            (nd, below) = t.step::<S>(&mut m, pr.xr, &st.cur, at);
            at += 1;
            if below != 0 || at == st.run_len {
                break 'run;
            }
            pr = t.probe(&m, nd, &st.cur, &st.cur_key, at, 0);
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
        (nd, below) = t.step::<S>(&mut m, pr.xr, &st.cur, at);
        at += 1;
        if below != 0 || at == st.run_len {
            break;
        }
        pr = t.probe(&m, nd, &st.cur, &st.cur_key, at, 0);
    }
    vm.set_delta(m.delta());
    *done = at;
    (pr, below)
}

/// A pixel in a vector lane.
struct Slot {
    px: Pixel,
    /// The pixel's view column, and its place in the span.
    col: u32,
    at: u32,
}

/// A lane's scalar machines for its pixels' events. They stay in place for the whole row (a
/// new pixel only sets its `Δc`): moving them with the pixel cost a `memcpy` of a kilobyte
/// per event.
struct LaneMachines {
    d64: DeltaMachine<f64>,
    dfx: DeltaMachine<Fx>,
}

/// `v` with lane `i` replaced by `x`.
#[inline(always)]
fn with_lane<L: Simd>(v: L, i: usize, x: f64) -> L {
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
fn deep_row_lanes<'a, S: Scheme, L: Simd>(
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
    let mut t = Tally::default();
    let mut steps = 0u64;
    let Span {
        row,
        cols,
        counts,
        smooth,
    } = sp;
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
    let mut write = |at: u32, r: (u32, f32, u64)| {
        counts[at as usize] = r.0;
        smooth[at as usize] = r.1;
        steps += r.2;
    };

    let mut next = 0u32;
    let mut slots: [Option<Slot>; 8] = Default::default();
    let mut machines: [LaneMachines; 8] = std::array::from_fn(|_| LaneMachines {
        d64: dm64.clone(),
        dfx: dmfx.clone(),
    });
    let vm_blank = DeltaMachine::<L>::new(&spec.params, &Cx::zero(&()), &());
    let mut delta = Cx::new(splat(0.0), splat(0.0));
    let mut dc = delta;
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
                        (s, true)
                    }
                    None if next < width => {
                        let (at, col) = (next, cols.at(next as usize));
                        next += 1;
                        let px = start_pixel(p, &mut m64, row, col);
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
                let e = fast.unwrap_or_else(|| {
                    drive::<S>(rc, &mut slot.px, &mut lm.d64, &mut lm.dfx, vector, memo)
                });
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
                write(at, finish::<S>(p, &mut m64, row, col, &slot.px, e, &mut t));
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
            main_is_critical: p.main_is_critical,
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
            let (pr, below) = plain(&tests, &mut vm, &mut st, &mut done, tried);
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
            let (_, below) = tests.step::<S>(&mut vm, xr, &st.cur, done);
            done += 1;
            tried = 0;
            if below != 0 {
                flagged = below;
                break;
            }
        }
        delta = *vm.delta();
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

/// One pixel directly in MPFR at the references' precision: `(count, x at escape, steps)`.
fn mpfr_pixel<S: Scheme>(p: &Prepared, row: u32, col: u32) -> (u32, Option<(f64, f64)>, u64) {
    let bits = p.bits;
    let off = p.offset(row, col);
    let off = Cx::new(from_fx(off.re, bits), from_fx(off.im, bits));
    let mut m = Machine::<Mpfr>::new(&p.spec.params, &p.c, &bits);
    m.set_user_bailout(
        p.spec
            .bailout
            .as_ref()
            .map(|b| Mpfr::from_decimal(b, &bits))
            .as_ref(),
    );
    if p.mandelbrot {
        let mut c = p.c.clone();
        c.add_assign(&off);
        m.set_c(&c);
        m.set_x(&p.z0);
    } else {
        let mut x = p.center.clone();
        x.add_assign(&off);
        m.set_x(&x);
    }
    for k in 0..p.spec.max_iter {
        if m.escaped() {
            return (k, Some(m.x().to_f64()), u64::from(k));
        }
        m.step::<S>();
    }
    (p.spec.max_iter, None, u64::from(p.spec.max_iter))
}

fn mpfr_row<S: Scheme>(p: &Prepared, sp: Span) -> u64 {
    let spec = &p.spec;
    let mut m64 = f64_machine(spec, p.c_f64);
    let ln_d = (step_degree(&spec.params) as f64).ln();
    let mut steps = 0;
    for (j, (count, sm)) in sp.counts.iter_mut().zip(sp.smooth.iter_mut()).enumerate() {
        let (row, col) = (sp.row, sp.cols.at(j));
        let (k, x, s) = mpfr_pixel::<S>(p, row, col);
        steps += s;
        m64.set_c(&pixel_c(p, &p.offset(row, col)));
        *count = k;
        *sm = x.map_or(f32::NAN, |x| smooth_value::<S>(&mut m64, k, x, ln_d));
    }
    steps
}

#[cfg(test)]
mod tests {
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
        assert_eq!(p.critical.len(), 1, "{:?}", p.critical);
        assert!(p.refs[1].get().is_none(), "lazy");
        let raised = AtomicBool::new(true);
        assert!(p.reference_or_build(1, Some(&raised)).is_none());
        assert!(
            p.refs[1].get().is_none(),
            "a cancelled build leaves the slot empty"
        );
        let r = p.reference_or_build(1, None).expect("not cancelled");
        assert_eq!(r.start, p.critical[0]);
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
    fn lanes_agree<S: Scheme>(
        name: &str,
        spec: &RenderSpec,
        o: DeepOptions,
    ) -> (Prepared, u64, u64) {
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
                };
                steps +=
                    deep_row_lanes::<S, L>(rc, sp, &totals, plain_steps::<S, L>, &mut Memos::new());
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
                let mut px = start_pixel(&p, &mut m64, row, col);
                let mut d64 = DeltaMachine::<f64>::new(&spec.params, &px.dc_f64, &());
                let mut dfx = DeltaMachine::<Fx>::new(&spec.params, &px.dc, &());
                loop {
                    let orbit = &p.reference(px.j).orbit.f64;
                    let seen = px.escape_now(orbit, max_iter);
                    let mut scalar = px.clone();
                    let e = drive::<Picard>(&rc, &mut scalar, &mut d64, &mut dfx, true, &mut memo);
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
                    d64.set_delta(&Cx::new(px.delta.re.to_f64(), px.delta.im.to_f64()));
                    d64.step::<Picard>(&orbit[px.m]);
                    let d = d64.delta();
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
            p.refs[1].get().is_some(),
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
        spec.params =
            SchemeParams::new(SchemeKind::Ishikawa, 2, d("0.6"), d("0.3"), d("1")).unwrap();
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
                let mut partial = Partial::new_unchecked(&spec);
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
}
