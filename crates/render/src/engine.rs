//! The f64 escape-time engine: the scheme machine of `jungck-core` over [`Lanes`] of pixels,
//! compiled per instruction set and chosen at run time, rows spread over cores with rayon.
//!
//! Per pixel the count is the smallest `k ≥ 0` with `|x_k| > R` (`R` the proven escape radius
//! or a larger `--bailout`), or `max_iter`. Orbits that settle on an attracting cycle are
//! recognised (Brent-style: `x` is saved at `k = 2^j` and every later iterate compared with it;
//! a return within `1e-13` means a cycle) and given `max_iter` without running to it, which
//! makes the large interiors of these sets cheap.
//!
//! Determinism: every pixel is computed independently, from the same `f64` operations whatever
//! the lane width, instruction set or thread count, so the counts are identical bytes.

use crate::lanes::{Lanes, Simd};
use crate::view::{
    PixelMap, Plane, PolarTable, RenderSpec, Transform, ViewError, log_polar_point, pixel_point,
};
use jungck_core::complex::Cx;
use jungck_core::perturb::Deriv;
use jungck_core::real::Real;
use jungck_core::scheme::{Machine, Scheme, WithScheme, dispatch, step_degree};
use rayon::prelude::*;

/// `|x_k − x_saved|² below this` means the orbit has returned to a point it visited: a cycle.
const CYCLE_EPS_SQ: f64 = 1e-26;
/// Smooth colouring continues each escaped orbit (only for the colour, never the count) until
/// `|x|² > BIG_SQ` or [`EXTRA_STEPS`] steps, so the log-log formula is in its asymptotic regime.
const BIG_SQ: f64 = 1e20;
const EXTRA_STEPS: u32 = 8;

/// Per-pixel results of a render.
#[derive(Clone, Debug, PartialEq)]
pub struct Counts {
    pub width: u32,
    pub height: u32,
    /// Escape counts, row-major, row 0 at the top.
    pub counts: Vec<u32>,
    /// Continuous escape time `ν` (`NaN` for pixels that did not escape); see `docs/math.md`.
    pub smooth: Vec<f32>,
    /// The distance estimate as a vector in pixel units (see [`de_vector`]), one per pixel when
    /// it was asked for ([`crate::RenderOptions::de`]), else empty. `[0, 0]` for pixels that
    /// did not escape.
    pub de: Vec<[f32; 2]>,
    /// Scheme steps actually computed (for throughput figures).
    pub iterations: u64,
    pub max_iter: u32,
}

impl Counts {
    /// The distance estimates' lengths in pixel units (0 inside), row-major: `--de`'s values.
    pub fn de_lengths(&self) -> Vec<f32> {
        self.de.iter().map(|v| v[0].hypot(v[1])).collect()
    }

    /// The fraction of pixels whose count differs from `other`'s (the measure every
    /// engine-against-MPFR comparison quotes).
    pub fn fraction_differing(&self, other: &Counts) -> f64 {
        let differ = self
            .counts
            .iter()
            .zip(&other.counts)
            .filter(|(a, b)| a != b)
            .count();
        differ as f64 / self.counts.len().max(1) as f64
    }

    /// How many distinct counts the image has (a view whose pixels all agree proves nothing).
    pub fn distinct_counts(&self) -> usize {
        let mut v = self.counts.clone();
        v.sort_unstable();
        v.dedup();
        v.len()
    }
}

/// Everything the kernel needs, in `f64`.
pub(crate) struct Kernel<'a> {
    spec: &'a RenderSpec,
    mandelbrot: bool,
    c: (f64, f64),
    z0: (f64, f64),
    center: (f64, f64),
    step: f64,
    transform: Transform,
    /// A log-polar view's rows and columns, each row's factor times the radius (`None` for a
    /// grid).
    polar: Option<PolarTable>,
    bailout: Option<f64>,
    ln_degree: f64,
    detect_cycles: bool,
}

impl<'a> Kernel<'a> {
    pub(crate) fn new(spec: &'a RenderSpec, opts: &EngineOptions) -> Kernel<'a> {
        let f = |d| f64::from_decimal(d, &());
        let (c, z0, mandelbrot) = match &spec.plane {
            Plane::Julia { c } => ((f(&c.re), f(&c.im)), (0.0, 0.0), false),
            Plane::Mandelbrot { z0 } => ((0.0, 0.0), (f(&z0.re), f(&z0.im)), true),
        };
        let polar = (spec.view.map == PixelMap::LogPolar).then(|| {
            let mut t = PolarTable::new(&spec.view, opts.subpixel);
            let r = f(&spec.view.radius);
            t.rho.iter_mut().for_each(|f| *f *= r);
            t
        });
        Kernel {
            spec,
            mandelbrot,
            c,
            z0,
            center: {
                let (c, s, o) = (spec.view.center_f64(), spec.view.step(), opts.subpixel);
                if polar.is_some() {
                    c
                } else {
                    (c.0 + o.0 * s, c.1 - o.1 * s)
                }
            },
            step: spec.view.step(),
            transform: opts.transform,
            polar,
            bailout: spec.bailout.as_ref().map(f),
            ln_degree: (step_degree(&spec.params) as f64).ln(),
            detect_cycles: opts.detect_cycles,
        }
    }

    /// The point of pixel `(row, col)`, the displacement of supersampling included: the
    /// grid's [`pixel_point`] or the exponential map's [`log_polar_point`], then the transform.
    #[inline(always)]
    fn point(&self, row: u32, col: u32) -> (f64, f64) {
        let p = match &self.polar {
            None => {
                let view = &self.spec.view;
                pixel_point(
                    self.center.0,
                    self.center.1,
                    self.step,
                    view.width,
                    view.height,
                    row,
                    f64::from(col),
                )
            }
            Some(t) => {
                let (r, c) = (row as usize, col as usize);
                log_polar_point(self.center.0, self.center.1, t.rho[r], (t.cos[c], t.sin[c]))
            }
        };
        self.transform.apply(p)
    }

    /// Computes `spans` over the cores with the kernel `isa` selects; the scheme steps.
    pub(crate) fn spans(&self, spans: Vec<Span<'_>>, isa: Isa) -> u64 {
        struct Spans<'a, 'b, 'c> {
            k: &'a Kernel<'b>,
            spans: Vec<Span<'c>>,
            isa: Isa,
        }
        impl WithScheme for Spans<'_, '_, '_> {
            type Output = u64;
            fn run<S: Scheme>(self) -> u64 {
                let (k, isa) = (self.k, self.isa);
                self.spans
                    .into_par_iter()
                    .map(|mut sp| {
                        let steps = row_dispatch::<S>(k, sp.reborrow(), isa);
                        steps + de_span::<S>(k, &mut sp)
                    })
                    .sum()
            }
        }
        dispatch(
            self.spec.params.kind,
            Spans {
                k: self,
                spans,
                isa,
            },
        )
    }
}

/// Instruction-set choice of the engine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Isa {
    /// The widest the CPU supports (AVX-512, then AVX2, then portable).
    Auto,
    /// AVX2 even where AVX-512 is available (falls back to portable without AVX2).
    Avx2,
    /// Plain Rust lanes, no `std::arch`.
    Portable,
}

/// Options of the engine that do not change the counts' definition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EngineOptions {
    pub transform: Transform,
    /// Recognise attracting cycles (on by default; off gives the plain loop, for comparison).
    pub detect_cycles: bool,
    /// Which kernel to run (tests compare them; they must agree bit for bit).
    pub isa: Isa,
    /// Every pixel's point displaced by this many pixels (right, down): one sample of
    /// supersampling ([`crate::Renderer::displaced`]).
    pub subpixel: (f64, f64),
}

impl Default for EngineOptions {
    fn default() -> Self {
        EngineOptions {
            transform: Transform::IDENTITY,
            detect_cycles: true,
            isa: Isa::Auto,
            subpixel: (0.0, 0.0),
        }
    }
}

/// A render in progress: the rows done so far. Rows are independent, so a render interrupted
/// and resumed from a `Partial` gives the same bytes as one that ran through.
#[derive(Clone, Debug, PartialEq)]
pub struct Partial {
    pub counts: Counts,
    /// `done[row]`: the row's counts and smooth values are final.
    pub done: Vec<bool>,
}

impl Partial {
    /// An empty render of `spec`, whose view and memory the caller has validated
    /// ([`crate::Renderer::new`] does, for the engine it runs); with room for distance
    /// estimates when `de`.
    pub fn new_unchecked(spec: &RenderSpec, de: bool) -> Partial {
        let (w, h) = (spec.view.width as usize, spec.view.height as usize);
        Partial {
            counts: Counts {
                width: spec.view.width,
                height: spec.view.height,
                counts: vec![0; w * h],
                smooth: vec![0.0; w * h],
                de: if de {
                    vec![[0.0; 2]; w * h]
                } else {
                    Vec::new()
                },
                iterations: 0,
                max_iter: spec.max_iter,
            },
            done: vec![false; h],
        }
    }

    pub fn rows_done(&self) -> usize {
        self.done.iter().filter(|&&d| d).count()
    }

    pub fn is_complete(&self) -> bool {
        self.done.iter().all(|&d| d)
    }

    pub fn into_counts(self) -> Counts {
        self.counts
    }
}

/// `1 ≤ max_iter < u32::MAX` (the count `max_iter` means "did not escape").
pub(crate) fn check_max_iter(max_iter: u32) -> Result<(), ViewError> {
    if max_iter == 0 || max_iter == u32::MAX {
        return Err(ViewError::Invalid {
            name: "max-iter",
            value: max_iter.to_string(),
            allowed: format!("must be from 1 to {}", u32::MAX - 1),
        });
    }
    Ok(())
}

/// How a caller steers a long render: a flag to stop at the next batch of rows, a progress
/// callback (rows done, rows in all) after every batch, and for resumable renders into a
/// [`Partial`] a callback with its state after every batch (checkpoints).
#[derive(Default)]
pub struct RenderControl<'a> {
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
    pub progress: Option<&'a (dyn Fn(usize, usize) + Sync)>,
    pub after_batch: Option<&'a (dyn Fn(&Partial) + Sync)>,
}

/// Which columns of the view a span of a row holds: its `j`-th pixel is column
/// `first + j·step`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Cols {
    pub first: u32,
    pub step: u32,
}

impl Cols {
    /// Every column from 0 on.
    pub const ALL: Cols = Cols { first: 0, step: 1 };

    /// The view column of the span's `j`-th pixel.
    #[inline]
    pub fn at(self, j: usize) -> u32 {
        self.first + j as u32 * self.step
    }
}

/// Pixels of one row handed to an engine: the row, which of its columns, and their counts,
/// smooth values and (when it is not empty) distance estimates to fill (one per column).
pub(crate) struct Span<'a> {
    pub row: u32,
    pub cols: Cols,
    pub counts: &'a mut [u32],
    pub smooth: &'a mut [f32],
    pub de: &'a mut [[f32; 2]],
}

impl Span<'_> {
    /// The same pixels, borrowed again (an engine that fills them in two passes).
    pub(crate) fn reborrow(&mut self) -> Span<'_> {
        Span {
            row: self.row,
            cols: self.cols,
            counts: self.counts,
            smooth: self.smooth,
            de: self.de,
        }
    }
}

/// The distance estimate of a pixel that escaped at `x` with `d = ∂x/∂p` in pixel units
/// (`p` its `c` or `x₀`): the vector `ln|x|·x/d`, whose length `|x|·ln|x|/|d|` is the
/// classical exterior estimate and whose direction is the gradient of the potential `ln|x|`
/// (away from the set), in the plane's orientation. `[0, 0]` where it is not finite.
pub(crate) fn de_vector(x: (f64, f64), d: (f64, f64)) -> [f32; 2] {
    let nx = x.0 * x.0 + x.1 * x.1;
    let nd = d.0 * d.0 + d.1 * d.1;
    // ln|x|·x·conj(d)/|d|²
    let f = 0.5 * nx.ln() / nd;
    let v = (f * (x.0 * d.0 + x.1 * d.1), f * (x.1 * d.0 - x.0 * d.1));
    if v.0.is_finite() && v.1.is_finite() {
        [v.0 as f32, v.1 as f32]
    } else {
        [0.0, 0.0]
    }
}

/// The distance estimates of a span whose counts the kernel has computed: every escaped pixel
/// again on the scalar machine with its derivative registers beside it (`perturb::Deriv`),
/// for as many steps as its count. The counts stay the kernel's; the estimate is that of
/// the same orbit. Returns the steps it took (none without estimates to make).
fn de_span<S: Scheme>(k: &Kernel, sp: &mut Span) -> u64 {
    if sp.de.is_empty() {
        return 0;
    }
    let mut m = Machine::<f64>::new(&k.spec.params, &Cx::new(k.c.0, k.c.1), &());
    // ∂c/∂p: one for Mandelbrot images (p = c), zero for Julia images (p = x₀).
    let e = Cx::new(if k.mandelbrot { 1.0 } else { 0.0 }, 0.0);
    let mut dv = Deriv::new(&k.spec.params, &e, &());
    let mut steps = 0u64;
    for (j, de) in sp.de.iter_mut().enumerate() {
        let count = sp.counts[j];
        if count >= k.spec.max_iter {
            *de = [0.0, 0.0];
            continue;
        }
        let p = k.point(sp.row, sp.cols.at(j));
        if k.mandelbrot {
            m.set_c(&Cx::new(p.0, p.1));
            m.set_x(&Cx::new(k.z0.0, k.z0.1));
            dv.set(&Cx::new(0.0, 0.0));
        } else {
            m.set_x(&Cx::new(p.0, p.1));
            dv.set(&Cx::new(1.0, 0.0));
        }
        for _ in 0..count {
            dv.step_values::<S>(&mut m);
        }
        steps += u64::from(count);
        // In pixel units: ∂x/∂(pixel) = ∂x/∂p · spacing.
        let d = dv.get();
        *de = de_vector(m.x().to_f64(), (d.re * k.step, d.im * k.step));
    }
    steps
}

/// Batches of a few rows per core keep cancellation and checkpoints prompt.
fn batch_rows() -> usize {
    (rayon::current_num_threads() * 4).max(1)
}

fn cancelled(ctl: &RenderControl) -> bool {
    ctl.cancel
        .is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
}

/// The batch loop every engine shares: the rows of `partial` not done yet, a few per core at a
/// time, given to `work` (which returns the scheme steps it computed); stops early
/// (`Ok(false)`) when the cancel flag is raised, calls back after every batch.
pub(crate) fn run_batches(
    spec: &RenderSpec,
    partial: &mut Partial,
    ctl: &RenderControl,
    mut work: impl FnMut(Vec<Span<'_>>) -> u64,
) -> Result<bool, ViewError> {
    let (w, h) = (spec.view.width as usize, spec.view.height as usize);
    if partial.counts.counts.len() != w * h || partial.done.len() != h {
        return Err(ViewError::Invalid {
            name: "resume state",
            value: format!("{}x{}", partial.counts.width, partial.counts.height),
            allowed: format!("must match the view, {w}x{h}"),
        });
    }
    let todo: Vec<usize> = (0..h).filter(|&r| !partial.done[r]).collect();
    let total = todo.len();
    let mut finished = 0;
    for chunk in todo.chunks(batch_rows()) {
        if cancelled(ctl) {
            return Ok(false);
        }
        let Partial { counts, done } = partial;
        // Only the span of rows this batch covers is walked (`chunk` is sorted).
        let (first, last) = (chunk[0], chunk[chunk.len() - 1]);
        let span = first * w..(last + 1) * w;
        let mut rows = Vec::with_capacity(chunk.len());
        let mut wanted = chunk.iter().copied().peekable();
        let de_span = if counts.de.is_empty() {
            0..0
        } else {
            span.clone()
        };
        let mut des = counts.de[de_span].chunks_mut(w);
        for (row, (c, s)) in (first..).zip(
            counts.counts[span.clone()]
                .chunks_mut(w)
                .zip(counts.smooth[span].chunks_mut(w)),
        ) {
            let de = des.next().unwrap_or_default();
            if wanted.next_if_eq(&row).is_some() {
                rows.push(Span {
                    row: row as u32,
                    cols: Cols::ALL,
                    counts: c,
                    smooth: s,
                    de,
                });
            }
        }
        counts.iterations += work(rows);
        // Cancelled while the batch ran: its rows may be incomplete (a deep pixel gives up
        // when the reference it needs stops computing), so none of them counts as done.
        if cancelled(ctl) {
            return Ok(false);
        }
        for &r in chunk {
            done[r] = true;
        }
        finished += chunk.len();
        if let Some(cb) = ctl.progress {
            cb(finished, total);
        }
        if let Some(cb) = ctl.after_batch {
            cb(partial);
        }
    }
    Ok(true)
}

/// The batch loop of a rectangle (see [`crate::Rect`]): its rows in batches, into the
/// caller's buffers (`rect.cols` values per row; `de` empty or as long as the others).
/// `None` when the cancel flag stopped it (the buffers then hold finished and unfinished rows
/// alike); else the scheme steps.
pub(crate) fn run_rect(
    rect: &crate::renderer::Rect,
    bufs: crate::renderer::Buffers<'_>,
    ctl: &RenderControl,
    mut work: impl FnMut(Vec<Span<'_>>) -> u64,
) -> Option<u64> {
    let w = rect.cols as usize;
    let total = rect.rows as usize;
    let batch = batch_rows();
    let mut iterations = 0;
    let crate::renderer::Buffers { counts, smooth, de } = bufs;
    let mut des = de.chunks_mut(w);
    let rows = counts
        .chunks_mut(w)
        .zip(smooth.chunks_mut(w))
        .map(move |(c, s)| (c, s, des.next().unwrap_or_default()))
        .enumerate();
    let mut rows = rows.peekable();
    let mut done = 0;
    while rows.peek().is_some() {
        if cancelled(ctl) {
            return None;
        }
        let spans: Vec<Span> = rows
            .by_ref()
            .take(batch)
            .map(|(i, (c, s, de))| Span {
                row: rect.row + i as u32 * rect.step,
                cols: Cols {
                    first: rect.col,
                    step: rect.step,
                },
                counts: c,
                smooth: s,
                de,
            })
            .collect();
        done += spans.len();
        iterations += work(spans);
        if cancelled(ctl) {
            return None;
        }
        if let Some(cb) = ctl.progress {
            cb(done, total);
        }
    }
    Some(iterations)
}

/// The widest kernel this CPU runs. `K` independent machines of one SIMD register each are
/// stepped in lockstep: one step is a chain of about ten dependent operations, so a single
/// vector would wait on latency most of the time; `K` was chosen by measurement
/// (`docs/benchmarks.md`).
fn row_dispatch<S: Scheme>(k: &Kernel, sp: Span, isa: Isa) -> u64 {
    match KernelChoice::select(isa) {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `select` returns it only when the CPU supports AVX-512F.
        KernelChoice::Avx512 => unsafe { row_avx512::<S>(k, sp) },
        #[cfg(target_arch = "x86_64")]
        // SAFETY: `select` returns it only when the CPU supports AVX2.
        KernelChoice::Avx2 => unsafe { row_avx2::<S>(k, sp) },
        KernelChoice::Portable => row_kernel::<S, Lanes<4>, 2>(k, sp),
    }
}

/// The kernel an [`Isa`] request runs on this CPU.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum KernelChoice {
    #[cfg(target_arch = "x86_64")]
    Avx512,
    #[cfg(target_arch = "x86_64")]
    Avx2,
    Portable,
}

impl KernelChoice {
    pub fn select(isa: Isa) -> KernelChoice {
        #[cfg(target_arch = "x86_64")]
        if isa != Isa::Portable {
            if isa == Isa::Auto && std::arch::is_x86_feature_detected!("avx512f") {
                return KernelChoice::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2") {
                return KernelChoice::Avx2;
            }
        }
        let _ = isa;
        KernelChoice::Portable
    }

    pub fn name(self) -> &'static str {
        match self {
            #[cfg(target_arch = "x86_64")]
            KernelChoice::Avx512 => "f64 AVX-512 (8 lanes x 4 machines)",
            #[cfg(target_arch = "x86_64")]
            KernelChoice::Avx2 => "f64 AVX2 (4 lanes x 4 machines)",
            KernelChoice::Portable => "f64 portable (4 lanes x 2 machines)",
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn row_avx512<S: Scheme>(k: &Kernel, sp: Span) -> u64 {
    row_kernel::<S, crate::lanes::x86::F64x8, 4>(k, sp)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn row_avx2<S: Scheme>(k: &Kernel, sp: Span) -> u64 {
    row_kernel::<S, crate::lanes::x86::F64x4, 4>(k, sp)
}

/// One span of a row, `K·L::LANES` pixels at a time.
#[inline(always)]
fn row_kernel<S: Scheme, L: Simd, const K: usize>(k: &Kernel, sp: Span) -> u64 {
    let Span {
        row,
        cols,
        counts,
        smooth,
        de: _,
    } = sp;
    const { assert!(K <= 8, "at most 8 interleaved machines") };
    let n = L::LANES;
    let max_iter = k.spec.max_iter;
    let splat = |z: (f64, f64)| Cx::new(L::from_f64(z.0, &()), L::from_f64(z.1, &()));
    let mut template = Machine::<L>::new(&k.spec.params, &splat(k.c), &());
    template.set_user_bailout(k.bailout.map(|b| L::from_f64(b, &())).as_ref());
    let mut scalar = Machine::<f64>::new(&k.spec.params, &Cx::new(k.c.0, k.c.1), &());
    scalar.set_user_bailout(k.bailout.as_ref());
    let z0 = splat(k.z0);
    let w = counts.len();
    let mut total = 0u64;
    let mut col0 = 0usize;
    while col0 < w {
        // Lanes past the span's end repeat its last pixel; their results are dropped.
        let point = |g: usize, i: usize| k.point(row, cols.at((col0 + g * n + i).min(w - 1)));
        let points: [Cx<L>; K] = std::array::from_fn(|g| {
            Cx::new(L::from_fn(|i| point(g, i).0), L::from_fn(|i| point(g, i).1))
        });
        // Fresh copies whose addresses never leave this function (every method they meet is
        // inlined), so the machines' registers stay in SIMD registers.
        let mut ms: [Machine<L>; K] = std::array::from_fn(|g| {
            let mut m = template.clone();
            if k.mandelbrot {
                m.set_c(&points[g]);
                m.set_x(&z0);
            } else {
                m.set_x(&points[g]);
            }
            m
        });
        let mut st: [LaneState<L>; K] =
            std::array::from_fn(|g| LaneState::new(max_iter, *ms[g].bailout_sq()));
        let mut saved: [Cx<L>; K] = std::array::from_fn(|g| *ms[g].x());
        for g in 0..K {
            st[g].settle(0, ms[g].x());
            st[g].save(ms[g].x(), &mut saved[g]);
        }
        let mut next_save = 2u32;
        let mut it = 0u32;
        // Written out per machine (constant indices, folded for g ≥ K) so that the compiler
        // interleaves the K independent steps and keeps them in registers; a loop over the
        // machines is not unrolled and runs them one after another from memory.
        macro_rules! each {
            ($g:ident, $body:block) => {
                each!(@ $g $body 0 1 2 3 4 5 6 7)
            };
            (@ $g:ident $body:block $($n:literal)*) => {
                $(if $n < K { let $g = $n; $body })*
            };
        }
        // The loop is instantiated once per common degree with the degree made known to the
        // compiler, so the `n == 2` / `n == 3` / `n == 4` choice inside `T` is hoisted out of
        // it (one branch per chunk, not per step).
        macro_rules! iterate {
            () => {
                while st.iter().any(|s| s.remaining != 0) && it < max_iter {
                    if it + 2 <= max_iter {
                        // Two steps per escape test: x_{k−1} is kept, and a lane found beyond the radius
                        // at k is checked at k − 1 too, so the count is still the first such k.
                        let mut prev: [Cx<L>; K] = std::array::from_fn(|_| z0.clone());
                        each!(g, {
                            ms[g].step::<S>();
                        });
                        each!(g, {
                            prev[g].clone_from(ms[g].x());
                        });
                        each!(g, {
                            ms[g].step::<S>();
                        });
                        it += 2;
                        each!(g, {
                            st[g].settle_pair(it, &prev[g], ms[g].x());
                            if k.detect_cycles {
                                st[g].cycles(it, ms[g].x(), &mut saved[g]);
                            }
                        });
                    } else {
                        it += 1;
                        each!(g, {
                            ms[g].step::<S>();
                        });
                        each!(g, {
                            st[g].settle(it, ms[g].x());
                        });
                    }
                    if k.detect_cycles && it == next_save {
                        each!(g, {
                            st[g].save(ms[g].x(), &mut saved[g]);
                        });
                        next_save = next_save.saturating_mul(2);
                    }
                }
            };
        }
        let degree = ms[0].degree();
        match degree {
            2..=4 => {
                for m in &ms {
                    // SAFETY: every machine is a clone of `template`, whose degree is `degree`.
                    unsafe { std::hint::assert_unchecked(m.degree() == degree) };
                }
                match degree {
                    2 => iterate!(),
                    3 => iterate!(),
                    _ => iterate!(),
                }
            }
            _ => iterate!(),
        }
        for (g, st) in st.iter().enumerate() {
            for i in 0..n {
                let col = col0 + g * n + i;
                if col >= w {
                    break;
                }
                let c = st.count[i];
                counts[col] = c;
                total += u64::from(st.stopped[i]);
                smooth[col] = if c < max_iter {
                    if k.mandelbrot {
                        let p = point(g, i);
                        scalar.set_c(&Cx::new(p.0, p.1));
                    }
                    smooth_value::<S>(&mut scalar, c, st.escaped_at[i], k.ln_degree)
                } else {
                    f32::NAN
                };
            }
        }
        col0 += n * K;
    }
    total
}

/// Where each lane of a vector stands.
///
/// The hot tests are one vector compare each; lanes that are done get an infinite radius (so
/// `n > b` never fires again: `∞ > ∞` and `NaN > ∞` are false) and a NaN saved point (so the
/// cycle test never fires again). An active lane cannot be NaN without first exceeding its
/// radius (NaN needs an ∞ first, and `∞ > b`), so `n > b` is the contract's `|x_k| > R`.
struct LaneState<L: Simd> {
    b: L,
    /// Bit `i` set while lane `i` runs.
    remaining: u64,
    count: [u32; 64],
    /// The step at which the lane stopped (escape or cycle), for throughput figures.
    stopped: [u32; 64],
    escaped_at: [(f64, f64); 64],
}

impl<L: Simd> LaneState<L> {
    fn new(max_iter: u32, b: L) -> Self {
        LaneState {
            b,
            remaining: if L::LANES == 64 {
                u64::MAX
            } else {
                (1u64 << L::LANES) - 1
            },
            count: [max_iter; 64],
            stopped: [max_iter; 64],
            escaped_at: [(0.0, 0.0); 64],
        }
    }

    fn running(&self) -> u64 {
        self.remaining
    }

    fn stop(&mut self, i: usize, it: u32, at: Option<(f64, f64)>) {
        self.remaining &= !(1 << i);
        self.stopped[i] = it;
        if let Some(x) = at {
            self.count[i] = it;
            self.escaped_at[i] = x;
        }
    }

    /// Running lanes with `!(|x|² <= b)` escape at `it`.
    #[inline(always)]
    fn settle(&mut self, it: u32, x: &Cx<L>) {
        let mut n = L::zero(&());
        x.norm_sqr_into(&mut n);
        let esc = n.nle_mask(&self.b) & self.running();
        if esc != 0 {
            for i in 0..L::LANES {
                if esc >> i & 1 == 1 {
                    self.stop(i, it, Some((x.re.lane(i), x.im.lane(i))));
                }
            }
            self.b.replace(esc, f64::INFINITY);
        }
    }

    /// As [`LaneState::settle`] for `x = x_it` with `prev = x_{it−1}`, testing only `x`: a lane
    /// beyond the radius at `it − 1` is beyond it at `it` as well, so no escape is missed.
    /// Beyond `R` every scheme multiplies `|x|` by at least `1 + 2·10⁻¹²` (the radius in use
    /// carries a 10⁻¹² margin over the proven one, docs/math.md §3), far above the 10⁻¹⁵ of
    /// rounding; NaN, which needs an ∞ first, counts as beyond.
    #[inline(always)]
    fn settle_pair(&mut self, it: u32, prev: &Cx<L>, x: &Cx<L>) {
        let mut n = L::zero(&());
        x.norm_sqr_into(&mut n);
        let esc = n.nle_mask(&self.b) & self.running();
        if esc != 0 {
            let mut np = L::zero(&());
            prev.norm_sqr_into(&mut np);
            let early = np.nle_mask(&self.b);
            for i in 0..L::LANES {
                if esc >> i & 1 == 1 {
                    if early >> i & 1 == 1 {
                        self.stop(i, it - 1, Some((prev.re.lane(i), prev.im.lane(i))));
                    } else {
                        self.stop(i, it, Some((x.re.lane(i), x.im.lane(i))));
                    }
                }
            }
            self.b.replace(esc, f64::INFINITY);
        }
    }

    /// Lanes back within `1e-13` of the saved iterate are on a cycle: they keep `max_iter`.
    #[inline(always)]
    fn cycles(&mut self, it: u32, x: &Cx<L>, saved: &mut Cx<L>) {
        let mut d = *x;
        d.sub_assign(saved);
        let mut d2 = L::zero(&());
        d.norm_sqr_into(&mut d2);
        let cyc = d2.lt_mask(&L::from_f64(CYCLE_EPS_SQ, &()));
        let cyc = cyc & self.running();
        if cyc != 0 {
            for i in 0..L::LANES {
                if cyc >> i & 1 == 1 {
                    self.stop(i, it, None);
                }
            }
            self.b.replace(cyc, f64::INFINITY);
            saved.re.replace(cyc, f64::NAN);
        }
    }

    /// Saves `x` as the new reference point of the cycle test (done lanes stay NaN).
    #[inline(always)]
    fn save(&self, x: &Cx<L>, saved: &mut Cx<L>) {
        saved.clone_from(x);
        let done = self.b.gt_mask(&L::from_f64(f64::MAX, &()));
        if done != 0 {
            saved.re.replace(done, f64::NAN);
        }
    }
}

/// `ν = k + j + 1 − log_D(ln|x_{k+j}| / ln B)` after `j` extra steps past the escape, with
/// `B² = BIG_SQ` and `D` the degree of one step (docs/math.md §7: the log-log formula needs the
/// degree of F, n² for Ishikawa, not n).
pub(crate) fn smooth_value<S: Scheme>(
    m: &mut Machine<f64>,
    k: u32,
    x: (f64, f64),
    ln_d: f64,
) -> f32 {
    m.set_x(&Cx::new(x.0, x.1));
    let norm = |m: &Machine<f64>| m.x().re * m.x().re + m.x().im * m.x().im;
    let mut last = norm(m);
    let mut j = 0;
    while last < BIG_SQ && j < EXTRA_STEPS {
        m.step::<S>();
        let n = norm(m);
        if !n.is_finite() {
            break;
        }
        last = n;
        j += 1;
    }
    let ln_big = 0.5 * BIG_SQ.ln();
    let ratio = (0.5 * last.ln()) / ln_big;
    let nu = f64::from(k) + f64::from(j) + 1.0 - ratio.ln() / ln_d;
    nu as f32
}

/// The count of one pixel by the plain loop on the scalar `f64` machine (no cycle detection):
/// the reference the vector engine is checked against.
pub fn count_scalar(spec: &RenderSpec, point: (f64, f64)) -> u32 {
    struct One<'a>(&'a RenderSpec, (f64, f64));
    impl WithScheme for One<'_> {
        type Output = u32;
        fn run<S: Scheme>(self) -> u32 {
            let (spec, p) = (self.0, self.1);
            let f = |d| f64::from_decimal(d, &());
            let (c, x0) = match &spec.plane {
                Plane::Julia { c } => ((f(&c.re), f(&c.im)), p),
                Plane::Mandelbrot { z0 } => (p, (f(&z0.re), f(&z0.im))),
            };
            let mut m = Machine::<f64>::new(&spec.params, &Cx::new(c.0, c.1), &());
            m.set_user_bailout(spec.bailout.as_ref().map(f).as_ref());
            m.set_x(&Cx::new(x0.0, x0.1));
            for k in 0..spec.max_iter {
                if m.escaped() {
                    return k;
                }
                m.step::<S>();
            }
            spec.max_iter
        }
    }
    dispatch(spec.params.kind, One(spec, point))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::test_spec;
    use jungck_core::SchemeKind;
    use std::sync::atomic::{AtomicBool, Ordering};

    #[test]
    fn a_batch_cancelled_while_it_runs_does_not_count_as_done() {
        let batch = rayon::current_num_threads() * 4;
        let s = test_spec(SchemeKind::Picard, "1", "0", "2", (3, 3 * batch as u32), 10);
        let flag = AtomicBool::new(false);
        let ctl = RenderControl {
            cancel: Some(&flag),
            ..RenderControl::default()
        };
        let mut partial = Partial::new_unchecked(&s, false);
        let mut batches = 0;
        let complete = run_batches(&s, &mut partial, &ctl, |rows| {
            batches += 1;
            if batches == 2 {
                flag.store(true, Ordering::Relaxed);
            }
            rows.len() as u64
        })
        .unwrap();
        assert!(!complete);
        assert_eq!(batches, 2);
        assert_eq!(
            partial.rows_done(),
            batch,
            "only the batch finished before the flag"
        );
        assert!(partial.done[..batch].iter().all(|&d| d));
        // Lowered again, the rest is done, the discarded batch included.
        flag.store(false, Ordering::Relaxed);
        assert!(run_batches(&s, &mut partial, &ctl, |rows| rows.len() as u64).unwrap());
        assert!(partial.is_complete());
    }
}
