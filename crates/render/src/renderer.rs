//! The one entry point for rendering: a [`Renderer`] is built once per view — it decides what
//! `--engine auto` means there, checks the view and the memory, and for the deep engines
//! computes the reference orbits, BLA tables and the series start — and is then asked for any
//! rectangle of that view's pixels (the whole image, a tile, a subsampled preview) into the
//! caller's buffers, as often as the caller likes.
//!
//! A pixel's count and smooth value depend on the view and the pixel only, never on which
//! other pixels are computed with it, so a tile or a preview holds exactly the values the
//! whole image has at those pixels (tested).

use crate::deep::{DeepError, DeepOptions, DeepStats, Engine, Prepared};
use crate::engine::{Counts, EngineOptions, Kernel, KernelChoice, Partial, RenderControl};
use crate::view::{RenderSpec, View, ViewError, default_memory_limit};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

/// Why a render was refused or could not finish. Every message names the parameter to change.
pub type RenderError = DeepError;

/// How to render: the engine, its settings and the memory it may use.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RenderOptions {
    /// `Auto` picks `F64` where its counts can be trusted ([`View::f64_accurate`]) and `Bla`
    /// deeper.
    pub engine: Engine,
    /// Settings of the deep engines.
    pub deep: DeepOptions,
    /// Settings of the `f64` engine.
    pub f64: EngineOptions,
    /// Bytes the render may allocate (the image and, for the deep engines, the reference
    /// orbits and tables), checked before anything is allocated.
    pub memory_limit: u64,
    /// Run a forced `F64` even where its pixels are not distinct in `f64` (the accuracy
    /// study measures that failure); otherwise such a view is refused with what to change.
    pub unresolved_f64: bool,
    /// Compute every escaped pixel's distance estimate too ([`Counts::de`]): the orbit's
    /// derivative is carried beside it by every engine. Off, the engines run exactly as
    /// without it.
    pub de: bool,
}

impl Default for RenderOptions {
    fn default() -> Self {
        RenderOptions {
            engine: Engine::Auto,
            deep: DeepOptions::default(),
            f64: EngineOptions::default(),
            memory_limit: default_memory_limit(),
            unresolved_f64: false,
            de: false,
        }
    }
}

impl RenderOptions {
    /// The defaults with `engine`.
    pub fn engine(engine: Engine) -> RenderOptions {
        RenderOptions {
            engine,
            ..RenderOptions::default()
        }
    }
}

/// A rectangle of a view's pixels, possibly subsampled: its pixel `(i, j)` (row-major, `i <
/// rows`, `j < cols`) is the view's pixel `(row + i·step, col + j·step)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Rect {
    pub row: u32,
    pub col: u32,
    pub rows: u32,
    pub cols: u32,
    pub step: u32,
}

impl Rect {
    /// Every pixel of `view`.
    pub fn full(view: &View) -> Rect {
        Rect::preview(view, 1)
    }

    /// Every `step`-th pixel of every `step`-th row of `view`, from pixel `(0, 0)`: a preview
    /// `step` times smaller in each direction whose values are the full image's.
    pub fn preview(view: &View, step: u32) -> Rect {
        let step = step.max(1);
        Rect {
            row: 0,
            col: 0,
            rows: view.height.div_ceil(step),
            cols: view.width.div_ceil(step),
            step,
        }
    }

    /// Pixels in the rectangle.
    pub fn len(&self) -> usize {
        self.rows as usize * self.cols as usize
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn check(&self, view: &View) -> Result<(), ViewError> {
        let bad = |allowed: String| ViewError::Invalid {
            name: "rectangle",
            value: format!(
                "{}x{} at ({}, {}) step {}",
                self.cols, self.rows, self.row, self.col, self.step
            ),
            allowed,
        };
        if self.step == 0 {
            return Err(bad("must have a step of at least 1".into()));
        }
        let last =
            |first: u32, n: u32| u64::from(first) + u64::from(n.max(1) - 1) * u64::from(self.step);
        if last(self.row, self.rows) >= u64::from(view.height)
            || last(self.col, self.cols) >= u64::from(view.width)
        {
            return Err(bad(format!(
                "must lie inside the {}x{} view",
                view.width, view.height
            )));
        }
        Ok(())
    }
}

/// The caller's buffers for a rectangle's pixels ([`Renderer::render_rect`]), `rect.len()`
/// values each, row-major: counts as in the NPY contract, smooth values (`NaN` where a pixel
/// did not escape) and, when not empty, distance estimates (see [`Counts::de`]).
pub struct Buffers<'a> {
    pub counts: &'a mut [u32],
    pub smooth: &'a mut [f32],
    pub de: &'a mut [[f32; 2]],
}

/// How a call ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Outcome {
    /// Every pixel asked for is computed; the scheme steps it took.
    Complete { iterations: u64 },
    /// The cancel flag stopped it; the buffers hold finished and unfinished rows alike.
    Cancelled,
}

enum Inner {
    F64(EngineOptions),
    Deep(Box<Prepared>),
}

/// A view prepared for rendering (see the module's documentation).
pub struct Renderer {
    spec: RenderSpec,
    engine: Engine,
    inner: Inner,
    prepare_secs: f64,
    /// Scheme steps of every call so far.
    iterations: AtomicU64,
    /// Made with [`RenderOptions::de`]: its [`Partial`]s hold distance estimates.
    de: bool,
}

/// Whether a view can be rendered from another one's references (see [`Renderer::reach`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Reach {
    /// The same view: ask this renderer for its pixels.
    Same,
    /// A nearby view (a pan, a zoom) whose pixels lie where this renderer's reference
    /// orbits, BLA tables and settle tubes hold, at a precision they have: only the view's
    /// own series start is to be computed.
    References,
    /// Nothing to share: the reason.
    No(String),
}

impl Renderer {
    /// Prepares `spec` for rendering: resolves `opts.engine`, validates the view against
    /// `opts.memory_limit` (and for `f64` that its pixels are distinct there), and for the deep
    /// engines computes the references, tables and series start. `cancel` stops that
    /// computation ([`DeepError::Cancelled`]).
    pub fn new(
        spec: &RenderSpec,
        opts: &RenderOptions,
        cancel: Option<&AtomicBool>,
    ) -> Result<Renderer, RenderError> {
        let start = std::time::Instant::now();
        spec.check_range()?;
        let engine = opts.engine.resolve(spec);
        let inner = if engine == Engine::F64 {
            if opts.unresolved_f64 {
                spec.view.validate_common(opts.memory_limit)?;
            } else {
                spec.view.validate(opts.memory_limit)?;
            }
            crate::engine::check_max_iter(spec.max_iter)?;
            Inner::F64(opts.f64)
        } else {
            let p = Prepared::new(spec, engine, opts.deep, opts.memory_limit, cancel)?;
            Inner::Deep(Box::new(p))
        };
        Ok(Renderer {
            spec: spec.clone(),
            engine,
            inner,
            prepare_secs: start.elapsed().as_secs_f64(),
            iterations: AtomicU64::new(0),
            de: opts.de,
        })
    }

    pub fn spec(&self) -> &RenderSpec {
        &self.spec
    }

    /// The engine in use (`auto` resolved).
    pub fn engine(&self) -> Engine {
        self.engine
    }

    /// MPFR bits of the deep engines' references (or pixels, for `Mpfr`); `None` for `f64`.
    pub fn bits(&self) -> Option<u32> {
        match &self.inner {
            Inner::F64(_) => None,
            Inner::Deep(p) => Some(p.bits()),
        }
    }

    /// Computes the pixels of `rect` into the caller's buffers (see [`Buffers`]; distance
    /// estimates need a renderer made with [`RenderOptions::de`]).
    pub fn render_rect(
        &self,
        rect: &Rect,
        bufs: Buffers<'_>,
        ctl: &RenderControl,
    ) -> Result<Outcome, RenderError> {
        rect.check(&self.spec.view)?;
        let n = rect.len();
        let de_ok = bufs.de.is_empty() || (self.de && bufs.de.len() == n);
        if bufs.counts.len() != n || bufs.smooth.len() != n || !de_ok {
            return Err(ViewError::Invalid {
                name: "buffers",
                value: format!(
                    "{} counts, {} smooth values and {} distance estimates",
                    bufs.counts.len(),
                    bufs.smooth.len(),
                    bufs.de.len()
                ),
                allowed: format!(
                    "must hold the rectangle's {n} pixels each (distance estimates: none, or \
                     {n} from a renderer made with them)"
                ),
            }
            .into());
        }
        let done = match &self.inner {
            Inner::F64(o) => {
                let k = Kernel::new(&self.spec, o);
                crate::engine::run_rect(rect, bufs, ctl, |s| k.spans(s, o.isa))
            }
            Inner::Deep(p) => p.render_rect(rect, bufs, ctl),
        };
        Ok(match done {
            Some(iterations) => {
                self.iterations.fetch_add(iterations, Ordering::Relaxed);
                Outcome::Complete { iterations }
            }
            None => Outcome::Cancelled,
        })
    }

    /// Renders the rows of `partial` not done yet (a resumable render of the whole view: rows
    /// are independent, so one resumed from a checkpoint gives the same bytes); `Ok(false)`
    /// when the cancel flag stopped it, without the batch in progress.
    pub fn render_into(
        &self,
        partial: &mut Partial,
        ctl: &RenderControl,
    ) -> Result<bool, RenderError> {
        let before = partial.counts.iterations;
        let done = match &self.inner {
            Inner::F64(o) => {
                let k = Kernel::new(&self.spec, o);
                crate::engine::run_batches(&self.spec, partial, ctl, |s| k.spans(s, o.isa))?
            }
            Inner::Deep(p) => p.render_into(partial, ctl)?,
        };
        self.iterations
            .fetch_add(partial.counts.iterations - before, Ordering::Relaxed);
        Ok(done)
    }

    /// An empty [`Partial`] of the view, for [`Renderer::render_into`].
    pub fn partial(&self) -> Partial {
        Partial::new_unchecked(&self.spec, self.de)
    }

    /// The whole view in one go.
    pub fn render(&self) -> Result<Counts, RenderError> {
        let mut partial = self.partial();
        self.render_into(&mut partial, &RenderControl::default())?;
        Ok(partial.into_counts())
    }

    /// The count of pixel `(row, col)` computed directly in MPFR, with this render's pixel
    /// mapping and precision (the `mpfr` engine's pixel); `None` for the `f64` engine, which
    /// has no precision of its own to check against.
    pub fn mpfr_count(&self, row: u32, col: u32) -> Option<u32> {
        match &self.inner {
            Inner::F64(_) => None,
            Inner::Deep(p) => Some(p.mpfr_count(row, col)),
        }
    }

    /// What the renderer did so far, over every call.
    pub fn stats(&self) -> RenderStats {
        let (kernel, deep) = match &self.inner {
            Inner::F64(o) => (KernelChoice::select(o.isa).name().to_string(), None),
            Inner::Deep(p) => (
                format!("{} at {} bits", self.engine.name(), p.bits()),
                Some(p.stats()),
            ),
        };
        RenderStats {
            engine: self.engine,
            kernel,
            threads: rayon::current_num_threads(),
            prepare_secs: self.prepare_secs,
            iterations: self.iterations.load(Ordering::Relaxed),
            deep,
        }
    }

    /// Whether `other` (a pan or a zoom of this view, say) can be rendered from this
    /// renderer's references. The deep engines' references, tables and settle tubes hold for
    /// the scheme, the plane's fixed value, max_iter and bailout they were made with, at their
    /// precision, and — for Mandelbrot views, where every pixel's `c` differs from the
    /// references' — for pixels within the disc of `c` they were made for.
    pub fn reach(&self, other: &RenderSpec) -> Reach {
        let s = &self.spec;
        if other == s {
            return Reach::Same;
        }
        let no = |why: &str| Reach::No(why.to_string());
        if other.params != s.params || other.max_iter != s.max_iter || other.bailout != s.bailout {
            return no("the scheme, max-iter or bailout differ");
        }
        if other.plane != s.plane {
            return no("the plane or its fixed value differs");
        }
        let Inner::Deep(p) = &self.inner else {
            return no("the f64 engine keeps no references");
        };
        if other.view.validate_common(u64::MAX).is_err() {
            return no("the view is invalid");
        }
        if crate::deep::bits_needed(other) > u64::from(p.bits()) {
            return no("the view needs more precision than the references have");
        }
        if !p.serves(other) {
            return no("the view's pixels leave the disc of c the references were made for");
        }
        Reach::References
    }

    /// A renderer of `other` on this renderer's references, where [`Renderer::reach`] says
    /// they serve it: no reference orbit, table or settle tube is computed (only, for a Julia
    /// view beyond the disc of the shared series start, its own series start). `Ok(None)`
    /// where they do not serve it. The counts are the deep engine's from these references;
    /// a fresh [`Renderer::new`] of `other` may choose another reference (the nucleus near
    /// its own centre) and precision, so pixels at the engine's tolerance may differ from it,
    /// as any two references may.
    pub fn reuse(&self, other: &RenderSpec) -> Result<Option<Renderer>, RenderError> {
        let start = std::time::Instant::now();
        if matches!(self.reach(other), Reach::No(_)) {
            return Ok(None);
        }
        other.check_range()?;
        let Inner::Deep(p) = &self.inner else {
            return Ok(None);
        };
        let Some(d) = p.derive(other)? else {
            return Ok(None);
        };
        Ok(Some(Renderer {
            spec: other.clone(),
            engine: self.engine,
            inner: Inner::Deep(Box::new(d)),
            prepare_secs: start.elapsed().as_secs_f64(),
            iterations: AtomicU64::new(0),
            de: self.de,
        }))
    }

    /// A renderer of the same view with every pixel's point displaced by `(dx, dy)` pixels
    /// (right, down; each clamped to ½), on this renderer's references and tables: one sample
    /// of supersampling, at the cost of its pixels only.
    pub fn displaced(&self, dx: f64, dy: f64) -> Renderer {
        let (dx, dy) = (dx.clamp(-0.5, 0.5), dy.clamp(-0.5, 0.5));
        let inner = match &self.inner {
            Inner::F64(o) => Inner::F64(EngineOptions {
                subpixel: (dx, dy),
                ..*o
            }),
            Inner::Deep(p) => Inner::Deep(Box::new(p.displaced(dx, dy))),
        };
        Renderer {
            spec: self.spec.clone(),
            engine: self.engine,
            inner,
            prepare_secs: 0.0,
            iterations: AtomicU64::new(0),
            de: self.de,
        }
    }

    /// Whether `other` renders from the same reference orbits as this renderer (one made by
    /// [`Renderer::reuse`] of the other, or both of a third).
    pub fn shares_references(&self, other: &Renderer) -> bool {
        match (&self.inner, &other.inner) {
            (Inner::Deep(a), Inner::Deep(b)) => a.shares_references(b),
            _ => false,
        }
    }

    /// Bytes of the reference orbits and tables built so far (0 for `f64`), shared by the
    /// renderers [`Renderer::reuse`] makes: what keeping this renderer for reuse costs.
    pub fn reference_bytes(&self) -> u64 {
        match &self.inner {
            Inner::F64(_) => 0,
            Inner::Deep(p) => p.reference_bytes(),
        }
    }
}

/// A render's statistics, for `-v` and the benchmarks. `Display` prints them as the CLI
/// reports them: the kernel, and for the deep engines the references, the series start, the
/// BLA jumps, glitches and settled pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderStats {
    pub engine: Engine,
    /// The kernel, e.g. `f64 AVX2 (4 lanes x 4 machines)` or `bla at 1800 bits`.
    pub kernel: String,
    pub threads: usize,
    /// Seconds [`Renderer::new`] took (the references and tables of the deep engines).
    pub prepare_secs: f64,
    /// Scheme steps computed by every call so far.
    pub iterations: u64,
    /// The deep engines' figures.
    pub deep: Option<DeepStats>,
}

impl std::fmt::Display for RenderStats {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "kernel {}, {} threads", self.kernel, self.threads)?;
        if let Some(st) = &self.deep {
            write!(
                f,
                "\nreferences: {} at {} (steps {:?}) in {:.3} s; every pixel starts at \
                 iteration {} (series); {} steps skipped by {} BLA jumps; glitches: {} pixels \
                 corrected by critical-point references, {} recomputed in MPFR; {} interior \
                 pixels settled early",
                st.reference_steps.len(),
                match st.nucleus_period {
                    Some(p) => format!("the nucleus of period {p} near the centre"),
                    None => "the centre".into(),
                },
                st.reference_steps,
                self.prepare_secs,
                st.series_steps,
                st.bla_steps,
                st.bla_jumps,
                st.corrected_pixels,
                st.mpfr_pixels,
                st.settled_pixels
            )?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::view::{Plane, test_spec};
    use jungck_core::SchemeKind;
    use jungck_core::real::Real;
    use jungck_mpfr::Mpfr;

    /// The 1e14 benchmark view's centre, at 1e-13 (BLA) and 1e-3 (f64), 40×24.
    fn views() -> [RenderSpec; 2] {
        let c =
            "-1.759817130804847813610825010561798238244-0.012593310799749865383746631843264858450i";
        [
            test_spec(SchemeKind::Picard, "1", c, "1e-13", (40, 24), 4036),
            test_spec(SchemeKind::Mann, "0.6", "0.3+0.9i", "0.5", (40, 24), 500),
        ]
    }

    fn rect(r: &Renderer, rect: Rect) -> (Vec<u32>, Vec<u32>) {
        let (mut c, mut s) = (vec![0; rect.len()], vec![0.0; rect.len()]);
        let out = r
            .render_rect(
                &rect,
                Buffers {
                    counts: &mut c,
                    smooth: &mut s,
                    de: &mut [],
                },
                &RenderControl::default(),
            )
            .unwrap();
        assert!(matches!(out, Outcome::Complete { .. }));
        (c, s.iter().map(|v| v.to_bits()).collect())
    }

    #[test]
    fn tiles_and_previews_hold_the_whole_images_values() {
        for (spec, engine) in views().into_iter().zip([Engine::Bla, Engine::F64]) {
            let r = Renderer::new(&spec, &RenderOptions::default(), None).unwrap();
            assert_eq!(r.engine(), engine);
            let full = r.render().unwrap();
            assert!(full.distinct_counts() > 5, "{engine:?}: structure");
            let w = spec.view.width as usize;
            let at = |row: u32, col: u32| {
                let i = row as usize * w + col as usize;
                (full.counts[i], full.smooth[i].to_bits())
            };
            for t in [
                Rect::full(&spec.view),
                Rect::preview(&spec.view, 8),
                Rect::preview(&spec.view, 3),
                Rect {
                    row: 5,
                    col: 7,
                    rows: 9,
                    cols: 13,
                    step: 1,
                },
                Rect {
                    row: 23,
                    col: 39,
                    rows: 1,
                    cols: 1,
                    step: 5,
                },
                Rect {
                    row: 1,
                    col: 2,
                    rows: 4,
                    cols: 6,
                    step: 6,
                },
            ] {
                let (c, s) = rect(&r, t);
                for i in 0..t.rows {
                    for j in 0..t.cols {
                        let k = (i * t.cols + j) as usize;
                        let want = at(t.row + i * t.step, t.col + j * t.step);
                        assert_eq!((c[k], s[k]), want, "{engine:?} {t:?} ({i}, {j})");
                    }
                }
            }
        }
    }

    #[test]
    fn rectangles_outside_the_view_or_buffers_of_the_wrong_size_are_refused() {
        let spec = &views()[1];
        let r = Renderer::new(spec, &RenderOptions::default(), None).unwrap();
        let ctl = RenderControl::default();
        let bad = |t: Rect, n: usize| {
            let (mut c, mut s) = (vec![0; n], vec![0.0; n]);
            r.render_rect(
                &t,
                Buffers {
                    counts: &mut c,
                    smooth: &mut s,
                    de: &mut [],
                },
                &ctl,
            )
            .unwrap_err()
            .to_string()
        };
        let t = |row, col, rows, cols, step| Rect {
            row,
            col,
            rows,
            cols,
            step,
        };
        assert!(bad(t(0, 0, 1, 1, 0), 1).contains("step"));
        assert!(bad(t(0, 0, 25, 1, 1), 25).contains("inside the 40x24 view"));
        assert!(bad(t(0, 39, 1, 2, 1), 2).contains("inside"));
        assert!(bad(t(0, 0, 3, 15, 3), 45).contains("inside"));
        assert!(bad(t(0, 0, 2, 2, 1), 3).contains("buffers"));
    }

    #[test]
    fn a_raised_cancel_flag_stops_a_rectangle() {
        let spec = &views()[0];
        let r = Renderer::new(spec, &RenderOptions::default(), None).unwrap();
        let flag = AtomicBool::new(true);
        let ctl = RenderControl {
            cancel: Some(&flag),
            ..RenderControl::default()
        };
        let t = Rect::full(&spec.view);
        let (mut c, mut s) = (vec![0; t.len()], vec![0.0; t.len()]);
        let out = r
            .render_rect(
                &t,
                Buffers {
                    counts: &mut c,
                    smooth: &mut s,
                    de: &mut [],
                },
                &ctl,
            )
            .unwrap();
        assert_eq!(out, Outcome::Cancelled);
    }

    #[test]
    fn statistics_add_up_over_calls_and_print_themselves() {
        let spec = &views()[0];
        let r = Renderer::new(spec, &RenderOptions::default(), None).unwrap();
        let a = r.render().unwrap().iterations;
        let b = r.render().unwrap().iterations;
        let st = r.stats();
        assert_eq!((a, st.iterations), (b, a + b));
        let deep = st.deep.as_ref().expect("BLA");
        assert!(deep.bla_jumps > 0);
        let text = st.to_string();
        assert!(text.starts_with("kernel bla at "), "{text}");
        assert!(text.contains("BLA jumps"), "{text}");
    }

    #[test]
    fn nearby_views_are_told_apart_from_the_others() {
        let spec = views()[0].clone();
        let plain = Renderer::new(&spec, &RenderOptions::default(), None).unwrap();
        let bits = plain.bits().unwrap();
        // Zooming in needs more bits than the view itself.
        let mut closer = spec.clone();
        closer.view.radius = "5e-14".parse().unwrap();
        assert!(matches!(plain.reach(&closer), Reach::No(_)));
        // With 16 bits to spare and twice the disc:
        let mut opts = RenderOptions::default();
        opts.deep.precision = Some(bits + 16);
        opts.deep.disc_margin = 2.0;
        let r = Renderer::new(&spec, &opts, None).unwrap();
        assert_eq!(r.reach(&spec), Reach::Same);
        let with = |f: &dyn Fn(&mut RenderSpec)| {
            let mut s = spec.clone();
            f(&mut s);
            r.reach(&s)
        };
        let dec = |v: &str| v.parse::<jungck_core::Decimal>().unwrap();
        // A zoom in by 2 about the centre, and a pan by a pixel: inside the disc.
        assert_eq!(with(&|s| s.view.radius = dec("5e-14")), Reach::References);
        let pan = |dx: &'static str| {
            move |s: &mut RenderSpec| {
                let mut re = Mpfr::from_decimal(&s.view.center.re, &200);
                re.add_assign(&Mpfr::from_decimal(&dec(dx), &200));
                s.view.center.re = re.to_sci(60).parse().unwrap();
            }
        };
        assert_eq!(with(&pan("1e-14")), Reach::References);
        // The same counts from the larger disc.
        assert_eq!(r.render().unwrap().counts, plain.render().unwrap().counts);
        // Out of the disc: a pan by the image's width, a zoom out by 4.
        assert!(matches!(with(&pan("1e-12")), Reach::No(_)));
        assert!(matches!(
            with(&|s| s.view.radius = dec("4e-13")),
            Reach::No(_)
        ));
        // Other parameters.
        assert!(matches!(with(&|s| s.max_iter = 5000), Reach::No(_)));
        assert!(matches!(
            with(&|s| s.plane = Plane::Julia {
                c: "0".parse().unwrap()
            }),
            Reach::No(_)
        ));
        // More precision than the references have.
        assert!(matches!(
            with(&|s| s.view.radius = dec("1e-40")),
            Reach::No(_)
        ));
        // The f64 engine keeps nothing.
        let shallow = &views()[1];
        let f = Renderer::new(shallow, &RenderOptions::default(), None).unwrap();
        let mut other = shallow.clone();
        other.view.radius = dec("0.25");
        assert!(matches!(f.reach(&other), Reach::No(_)));
    }
}
