//! Everything computed once per view before its pixels ([`Prepared`]): the precision, the
//! critical points of `F`, the memory check, the main reference (one period of the nucleus
//! near the centre for Mandelbrot views), its table and the common series start; and the way
//! from a batch of spans to the pixel loops ([`Rows`]).

use super::*;

/// Everything computed once per deep render before the pixels: what the view's pixels read
/// (its centre, pixel spacing, offset from the references, series start) and the references
/// themselves, which views derived from this one share ([`Prepared::derive`]).
pub(crate) struct Prepared {
    pub(super) spec: RenderSpec,
    /// `Perturbation`, `Bla` or `Mpfr`.
    pub(super) engine: Engine,
    pub(super) opts: DeepOptions,
    pub(super) bits: u32,
    pub(super) mandelbrot: bool,
    /// `c` of the view (the centre for Mandelbrot images, the fixed `c` for Julia).
    pub(super) c: Cx<Mpfr>,
    /// `c` rounded to `f64` (every pixel's escape radius and colour start from it; converting
    /// it per pixel would be a measurable share of a shallow view).
    pub(super) c_f64: (f64, f64),
    /// The pixel-plane centre in MPFR.
    pub(super) center: Cx<Mpfr>,
    pub(super) z0: Cx<Mpfr>,
    /// Pixel spacing `2r/H`.
    pub(super) step: Fx,
    /// A log-polar view's radius and its rows' and columns' factors ([`PixelMap::LogPolar`];
    /// `None` for a grid).
    pub(super) polar: Option<(Fx, Arc<PolarTable>)>,
    /// The references' origin minus the view's centre: for Mandelbrot views their `c` (non-zero
    /// when a nucleus is the reference), for Julia views the main reference's start (non-zero
    /// in a derived view). A pixel's offset from the origin is its offset from the centre minus
    /// this.
    pub(super) shift: Cx<Fx>,
    /// Where every pixel starts (BLA with the series on; iteration 0 otherwise).
    pub(super) common: Option<CommonStart>,
    pub(super) stats: DeepStats,
    /// What the pixels did so far, over every call.
    pub(super) totals: Totals,
    pub(super) shared: Arc<Shared>,
}

/// What a preparation shares with the views derived from it: the references (the main one,
/// and one per critical point of `F`, built when a pixel first needs it), how to make them,
/// and the main reference's series start with the disc it holds for.
pub(crate) struct Shared {
    pub(super) refs: Vec<OnceLock<Reference>>,
    /// Held while a critical-point reference is built (the others wait for it, as they would
    /// in `OnceLock::get_or_init`, but a cancelled build leaves the slot empty).
    pub(super) building: Mutex<()>,
    pub(super) maker: RefMaker,
    /// Critical points of `F` at `c` that are not the first reference's start, for the test.
    pub(super) critical: Vec<Cx<f64>>,
    /// The first reference starts at a critical point (Picard's 0).
    pub(super) main_is_critical: bool,
    /// The references' origin in MPFR: their `c` for Mandelbrot views, the main reference's
    /// start for Julia views.
    pub(super) origin: Cx<Mpfr>,
    /// Mandelbrot views: the largest offset of a pixel's `c` from the origin that the tables
    /// and settle tubes hold for (with a relative 1e-9 to spare); in `Fx`, which holds it at
    /// any depth (zero for Julia views).
    pub(super) disc: Fx,
    /// The series start of the main reference and the largest offset from the origin it holds
    /// for.
    pub(super) common: Option<(CommonStart, Fx)>,
    /// The memory limit the preparation was checked against (derived views are too).
    pub(super) memory_limit: u64,
}

/// `|x|²` of a complex in `f64`.
pub(super) fn norm(z: &Cx<f64>) -> f64 {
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
        let need = bits_needed(spec);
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
        let polar = polar_of(spec, &radius, (0.0, 0.0));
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
        let mut half_diag = step;
        half_diag.mul_assign(&Fx::from(spec.view.half_diagonal_pixels()));
        let orbit = |c: &Cx<Mpfr>, s: &Cx<Mpfr>, len: u32| {
            reference_orbit(&spec.params, c, s, len, spec.bailout.as_ref(), cancel)
                .ok_or(DeepError::Cancelled)
        };
        let (mut main, mut ref_c, mut shift, mut nucleus) =
            (None, c.clone(), Cx::new(Fx::ZERO, Fx::ZERO), None);
        if with_refs && mandelbrot {
            let m = nucleus_reference(spec, &c, main_start, half_diag, bits, cancel, &fits)?;
            (main, ref_c, shift, nucleus) = (Some(m.orbit), m.c, m.shift, m.period);
        } else if with_refs {
            main = Some(orbit(&c, main_start, spec.max_iter)?);
        }
        let margin = |mut d: Fx| {
            if opts.disc_margin > 1.0 {
                d.mul_assign(&Fx::from(opts.disc_margin));
            }
            d
        };
        let dc_max = if mandelbrot {
            let mut d = Fx::ZERO;
            shift.abs_into(&mut d);
            d.add_assign(&half_diag);
            margin(d)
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
        // Every pixel's common start (a series along the main orbit) holds for offsets from
        // the origin up to `t`: the tables' disc for Mandelbrot views, the view's half-diagonal
        // (with the margin) for Julia views.
        let t = if mandelbrot {
            dc_max
        } else {
            margin(half_diag)
        };
        // The main reference now, its series start computed while its table is built; one per
        // critical point of F when a pixel first rebases onto it (interior views and most
        // Picard ones never do).
        let mut refs: Vec<OnceLock<Reference>> = Vec::new();
        let mut common = None;
        if let Some(orbit) = main {
            let (main_ref, cs) = maker.finish_beside(orbit, |o| {
                common_start_for(spec, engine, &opts, &maker, &critical, o, t)
            });
            refs.push(OnceLock::from(main_ref));
            common = cs.map(|cs| (cs, t));
            if opts.critical_references {
                refs.extend(critical.iter().map(|_| OnceLock::new()));
            }
        }
        let mut stats = DeepStats {
            bits,
            nucleus_period: nucleus,
            series_steps: common.as_ref().map_or(0, |c| c.0.k),
            ..DeepStats::default()
        };
        maker.budget.report(&mut stats);
        let origin = if mandelbrot {
            maker.c.clone()
        } else {
            center.clone()
        };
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
            polar,
            shift,
            common: common.as_ref().map(|c| c.0.clone()),
            stats,
            totals: Totals::default(),
            shared: Arc::new(Shared {
                refs,
                building: Mutex::new(()),
                maker,
                critical,
                main_is_critical,
                origin,
                disc: {
                    let mut d = dc_max;
                    d.mul_assign(&Fx::from(1.0 + 1e-9));
                    d
                },
                common,
                memory_limit,
            }),
        })
    }

    /// The preparation of `spec`, a view with this one's scheme, plane, max-iter and bailout
    /// whose pixels need no more precision than this one's (see [`crate::Renderer::reach`]),
    /// on this one's references: only the view's centre, spacing and offset from the
    /// references are computed, and its series start where the shared one does not hold for
    /// it. `None` when the view's pixels leave the disc the references were made for.
    pub(crate) fn derive(&self, spec: &RenderSpec) -> Result<Option<Prepared>, DeepError> {
        let sh = &self.shared;
        spec.view.validate_common(sh.memory_limit)?;
        let bits = self.bits;
        let at = self.placement(spec);
        if self.mandelbrot && !at.within(&sh.disc) {
            return Ok(None);
        }
        let common = match &sh.common {
            Some((cs, t)) if at.within(t) => Some(cs.clone()),
            _ => match sh.refs.first().and_then(|r| r.get()) {
                Some(main) => common_start_for(
                    spec,
                    self.engine,
                    &self.opts,
                    &sh.maker,
                    &sh.critical,
                    &main.orbit,
                    at.reach,
                ),
                None => None,
            },
        };
        let Placement {
            center,
            step,
            shift,
            radius,
            ..
        } = at;
        let polar = polar_of(spec, &radius, (0.0, 0.0));
        let c = match &spec.plane {
            Plane::Julia { .. } => self.c.clone(),
            Plane::Mandelbrot { .. } => center.clone(),
        };
        let stats = DeepStats {
            bits,
            nucleus_period: self.stats.nucleus_period,
            series_steps: common.as_ref().map_or(0, |c| c.k),
            ..DeepStats::default()
        };
        Ok(Some(Prepared {
            spec: spec.clone(),
            engine: self.engine,
            opts: self.opts,
            bits,
            mandelbrot: self.mandelbrot,
            c_f64: c.to_f64(),
            c,
            center,
            z0: self.z0.clone(),
            step,
            polar,
            shift,
            common,
            stats,
            totals: Totals::default(),
            shared: sh.clone(),
        }))
    }

    /// The same view with every pixel displaced by `(dx, dy)` pixels (right, down; each at
    /// most ½): one sample of supersampling. Its pixels lie within this view's reach, which
    /// keeps a pixel to spare ([`crate::View::half_diagonal_pixels`]), so the references,
    /// tables, tubes and the series start (whose disc is that reach) all hold unchanged; only
    /// the centre and its offset from the references' origin move.
    /// A log-polar view keeps its centre and moves its rows and columns instead (by
    /// `(dx, dy)` of their own pixels).
    pub(crate) fn displaced(&self, dx: f64, dy: f64) -> Prepared {
        debug_assert!(dx.abs() <= 0.5 && dy.abs() <= 0.5);
        let bits = self.bits;
        let d = |v: f64| {
            let mut s = self.step;
            s.mul_assign(&Fx::from(v));
            s
        };
        let (polar, (dx, dy)) = match &self.polar {
            Some((r, _)) => (
                Some((*r, Arc::new(PolarTable::new(&self.spec.view, (dx, dy))))),
                (0.0, 0.0),
            ),
            None => (None, (dx, dy)),
        };
        let (ox, oy) = (d(dx), d(-dy));
        let mut center = self.center.clone();
        center.add_assign(&Cx::new(from_fx(ox, bits), from_fx(oy, bits)));
        let mut shift = self.shift;
        shift.re.sub_assign(&ox);
        shift.im.sub_assign(&oy);
        let c = if self.mandelbrot {
            center.clone()
        } else {
            self.c.clone()
        };
        Prepared {
            spec: self.spec.clone(),
            engine: self.engine,
            opts: self.opts,
            bits,
            mandelbrot: self.mandelbrot,
            c_f64: c.to_f64(),
            c,
            center,
            z0: self.z0.clone(),
            step: self.step,
            polar,
            shift,
            common: self.common.clone(),
            stats: self.stats.clone(),
            totals: Totals::default(),
            shared: self.shared.clone(),
        }
    }

    /// Where `spec`'s view lies on these references, in `Fx` (so at any depth).
    fn placement(&self, spec: &RenderSpec) -> Placement {
        let bits = self.bits;
        let center = Cx::<Mpfr>::from_decimal(&spec.view.center, &bits);
        let radius = Mpfr::from_decimal(&spec.view.radius, &bits);
        let mut step = radius.0.clone() * 2u32;
        step /= spec.view.height;
        let step = to_fx(&Mpfr(step));
        let mut d = self.shared.origin.clone();
        d.sub_assign(&center);
        let shift = Cx::new(to_fx(&d.re), to_fx(&d.im));
        let mut reach = step;
        reach.mul_assign(&Fx::from(spec.view.half_diagonal_pixels()));
        let mut far = Fx::ZERO;
        shift.abs_into(&mut far);
        reach.add_assign(&far);
        Placement {
            center,
            step,
            shift,
            reach,
            radius,
        }
    }

    /// Whether every pixel of `spec` (a valid view) lies in the disc of `c` the references'
    /// tables and settle tubes were made for; every Julia view does.
    pub(crate) fn serves(&self, spec: &RenderSpec) -> bool {
        !self.mandelbrot || self.placement(spec).within(&self.shared.disc)
    }

    /// Reference `i` (0 the main one, `i ≥ 1` the one from critical point `i − 1`) where it
    /// has been computed: the main one always, a critical point's once a pixel rebased onto it
    /// ([`Prepared::reference_or_build`]).
    pub(super) fn reference(&self, i: usize) -> &Reference {
        self.shared.refs[i]
            .get()
            .expect("built before any pixel is on it")
    }

    /// Reference `i`, computed the first time a pixel asks for it (by one thread; the others
    /// wait for it). `None` when `cancel` stops the computation (up to max_iter MPFR steps):
    /// the pixel is then abandoned and its batch discarded (`run_batches`).
    pub(super) fn reference_or_build(
        &self,
        i: usize,
        cancel: Option<&AtomicBool>,
    ) -> Option<&Reference> {
        if let Some(r) = self.shared.refs[i].get() {
            return Some(r);
        }
        let _one = self
            .shared
            .building
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        if self.shared.refs[i].get().is_none() {
            let r = self
                .shared
                .maker
                .critical(self.shared.critical[i - 1], cancel)?;
            let _ = self.shared.refs[i].set(r);
        }
        self.shared.refs[i].get()
    }

    /// Where reference `i` starts, without computing it.
    pub(super) fn start(&self, i: usize) -> Cx<f64> {
        match i {
            0 => self.reference(0).start,
            _ => self.shared.critical[i - 1],
        }
    }

    pub fn bits(&self) -> u32 {
        self.bits
    }

    /// The offset of pixel `(row, col)` from the centre, `((col + ½ − W/2)·s, −(row + ½ − H/2)·s)`
    /// with `s = 2r/H`: the pixel mapping of the `f64` engine, with one rounding in `Fx`.
    /// A log-polar pixel's is `ρ·(cos, sin)` of its row's radius and its column's angle.
    pub fn offset(&self, row: u32, col: u32) -> Cx<Fx> {
        if let Some((r, t)) = &self.polar {
            let c = col as usize;
            let mut rho = *r;
            rho.mul_assign(&Fx::from(t.rho[row as usize]));
            let mut re = rho;
            re.mul_assign(&Fx::from(t.cos[c]));
            let mut im = rho;
            im.mul_assign(&Fx::from(t.sin[c]));
            return Cx::new(re, im);
        }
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
        bufs: crate::renderer::Buffers<'_>,
        ctl: &RenderControl,
    ) -> Option<u64> {
        let rc = RowCtx::new(self, ctl.cancel);
        run_rect(rect, bufs, ctl, |spans| self.spans(&rc, spans))
    }

    pub(super) fn spans(&self, rc: &RowCtx, spans: Vec<Span>) -> u64 {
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
        self.shared.maker.budget.report(&mut s);
        s.reference_steps = self
            .shared
            .refs
            .iter()
            .filter_map(|r| r.get().map(|r| r.orbit.len()))
            .collect();
        s
    }

    /// Bytes the references built so far take (orbits, tables and per-index data): what a
    /// cache of preparations holds beside the renders.
    pub(crate) fn reference_bytes(&self) -> u64 {
        self.shared
            .refs
            .iter()
            .filter_map(|r| r.get())
            .map(|r| {
                let len = r.orbit.len() as u64;
                Reference::bytes_for(len) + r.table.as_ref().map_or(0, |_| BlaTable::bytes_for(len))
            })
            .sum()
    }

    /// Whether `other` renders from the same references as this preparation.
    pub(crate) fn shares_references(&self, other: &Prepared) -> bool {
        Arc::ptr_eq(&self.shared, &other.shared)
    }

    /// The count of pixel `(row, col)` in direct MPFR (the `mpfr` engine's pixel).
    pub fn mpfr_count(&self, row: u32, col: u32) -> u32 {
        struct One<'a>(&'a Prepared, u32, u32);
        impl WithScheme for One<'_> {
            type Output = u32;
            fn run<S: Scheme>(self) -> u32 {
                mpfr_pixel::<S>(self.0, self.1, self.2, false).count
            }
        }
        dispatch(self.spec.params.kind, One(self, row, col))
    }
}

/// MPFR bits the pixels of `spec` need: the centre's (and for Julia views the fixed `c`'s)
/// digits to the pixel size.
pub fn bits_needed(spec: &RenderSpec) -> u64 {
    let v = &spec.view;
    // (A log-polar view's finest pixels are its innermost ring's.)
    let h = v.resolution_height();
    let mut need = view_bits(&v.center, &v.radius, h);
    if let Plane::Julia { c } = &spec.plane {
        // Julia images also need the fixed c to the pixels' accuracy.
        need = need.max(view_bits(c, &v.radius, h));
    }
    need
}

/// The main reference of a Mandelbrot view, its `c`, its offset from the view's centre and
/// the nucleus's period when it is one.
struct MainReference {
    orbit: ReferenceOrbit,
    c: Cx<Mpfr>,
    shift: Cx<Fx>,
    period: Option<u32>,
}

/// The main reference of a Mandelbrot view centred at `c`: one period of the nucleus near the
/// centre when there is one, else the centre's own orbit. A centre that escapes before
/// max_iter makes a short reference: every pixel that lives longer must rebase and run
/// without BLA past its end. The nucleus of the minibrot the view is about never escapes. Its
/// period shows while the centre's orbit is computed (the ball method), and Newton by
/// perturbation finds it to about 2^-50 of the half-diagonal (math.md §8.5). `fits` checks
/// the memory with an orbit of that many bytes beside the references.
fn nucleus_reference(
    spec: &RenderSpec,
    c: &Cx<Mpfr>,
    start: &Cx<Mpfr>,
    half_diag: Fx,
    bits: u32,
    cancel: Option<&AtomicBool>,
    fits: &dyn Fn(u64) -> Result<(), DeepError>,
) -> Result<MainReference, DeepError> {
    let orbit = |c: &Cx<Mpfr>, len: u32| {
        reference_orbit(&spec.params, c, start, len, spec.bailout.as_ref(), cancel)
            .ok_or(DeepError::Cancelled)
    };
    let mut det = PeriodDetector::new(&spec.params, half_diag);
    let centre = reference_orbit_until(
        &spec.params,
        c,
        start,
        spec.max_iter,
        spec.bailout.as_ref(),
        cancel,
        &mut |st, next| det.push(st, next),
    )
    .ok_or(DeepError::Cancelled)?;
    let period = (!centre.lasts(spec.max_iter) && !centre.escaped).then_some(centre.len() as u32);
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
    let at_centre = |orbit| MainReference {
        orbit,
        c: c.clone(),
        shift: Cx::new(Fx::ZERO, Fx::ZERO),
        period: None,
    };
    Ok(if let Some((cn, u, period)) = found {
        // One period is the whole reference: at its end `X_p ≈ z0`, the start, and every pixel
        // rebases there (any orbit at the same `c` is a valid reference), so the orbit need
        // not stay periodic to max_iter, nor the nucleus be exact. An error `e` only leaves
        // `|X_p − z0| ≈ |dX_p/dc|·e`, far below the pixels' own `|δ_p| ≈ |dX_p/dc|·|Δc|` for
        // `e ≈ 2^-50ρ`.
        MainReference {
            orbit: orbit(&cn, period)?,
            c: cn,
            shift: u,
            period: Some(period),
        }
    } else if centre.escaped || centre.lasts(spec.max_iter) {
        at_centre(centre)
    } else {
        at_centre(orbit(c, spec.max_iter)?)
    })
}

/// Where a view lies on a preparation's references.
struct Placement {
    /// The view's centre, at the references' precision.
    center: Cx<Mpfr>,
    /// Pixel spacing `2r/H`.
    step: Fx,
    /// The references' origin minus the centre.
    shift: Cx<Fx>,
    /// The largest offset of a pixel from the origin: |shift| + half the diagonal + a pixel.
    reach: Fx,
    /// The view's radius, at the references' precision.
    radius: Mpfr,
}

/// A log-polar view's radius in `Fx` and its rows' and columns' factors, displaced by
/// `sub` pixels; `None` for a grid.
fn polar_of(spec: &RenderSpec, radius: &Mpfr, sub: (f64, f64)) -> Option<(Fx, Arc<PolarTable>)> {
    (spec.view.map == PixelMap::LogPolar)
        .then(|| (to_fx(radius), Arc::new(PolarTable::new(&spec.view, sub))))
}

impl Placement {
    /// Whether `reach` is within `limit`, with a relative 1e-9 to spare.
    fn within(&self, limit: &Fx) -> bool {
        let mut r = self.reach;
        r.mul_assign(&Fx::from(1.0 + 1e-9));
        r <= *limit
    }
}

/// The common start of every pixel whose offset from the origin is at most `t` (a series
/// along the main orbit, [`common_start`]); `None` without BLA or with the series off.
fn common_start_for(
    spec: &RenderSpec,
    engine: Engine,
    opts: &DeepOptions,
    maker: &RefMaker,
    critical: &[Cx<f64>],
    orbit: &ReferenceOrbit,
    t: Fx,
) -> Option<CommonStart> {
    if engine != Engine::Bla || !opts.series {
        return None;
    }
    let mandelbrot = matches!(spec.plane, Plane::Mandelbrot { .. });
    let start = orbit.f64[0].x;
    let m64 = f64_machine(spec, maker.c.to_f64());
    // The escape radius is 1-Lipschitz in |c|, so no pixel's is below this.
    let r = (m64.bailout_sq().sqrt() - if mandelbrot { t.to_f64() } else { 0.0 }) * (1.0 - 1e-12);
    let bounds = StartBounds {
        t,
        mandelbrot,
        start,
        critical,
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
}

/// The critical points of `F` at `c` (Aberth in `f64`; multiple roots converge slowly, so the
/// tolerance is loose and near-equal roots are merged), without the one that coincides with
/// the main reference's start; and whether one did.
pub(super) fn critical_points(
    p: &SchemeParams,
    c: &ComplexDecimal,
    main: (f64, f64),
) -> (Vec<Cx<f64>>, bool) {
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
pub(super) struct Tally {
    pub(super) steps: u64,
    pub(super) bla_steps: u64,
    pub(super) bla_jumps: u64,
    pub(super) corrected: u64,
    pub(super) settled: u64,
    pub(super) mpfr: u64,
}

#[derive(Default)]
pub(super) struct Totals {
    pub(super) steps: AtomicU64,
    pub(super) bla_steps: AtomicU64,
    pub(super) bla_jumps: AtomicU64,
    pub(super) corrected: AtomicU64,
    pub(super) settled: AtomicU64,
    pub(super) mpfr: AtomicU64,
}

pub(super) struct Rows<'a, 'b, 'c> {
    pub(super) p: &'a Prepared,
    /// Built once per call (not per row): what every pixel reads.
    pub(super) rc: &'a RowCtx<'b>,
    pub(super) spans: Vec<Span<'c>>,
    pub(super) totals: &'a Totals,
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
                } else if sp.de.is_empty() {
                    deep_row::<S, false>(rc, sp, totals, memos)
                } else {
                    deep_row::<S, true>(rc, sp, totals, memos)
                }
            })
            .sum()
    }
}
