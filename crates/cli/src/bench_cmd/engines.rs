//! The study's views and the render engines run on them: throughput (one thread and all
//! threads) and the fraction of pixels whose count differs from direct MPFR.

use super::timing::{Budget, Row, Stats, Wall, measure};
use anyhow::{Context, Result};
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::{SchemeKind, SchemeParams};
use jungck_mpfr::points::{Class, fixed_points};
use jungck_render::{Counts, Engine, Plane, RenderOptions, RenderSpec, Renderer, View};
use std::cell::RefCell;

/// A view centred where the fractal has structure at every scale, so that its counts vary
/// across the image at any radius.
#[derive(Clone, Debug)]
pub struct StudyView {
    pub name: String,
    pub params: SchemeParams,
    pub plane: Plane,
    pub center: ComplexDecimal,
    pub max_iter: u32,
}

impl StudyView {
    pub fn spec(&self, radius: &Decimal, width: u32, height: u32) -> RenderSpec {
        RenderSpec {
            params: self.params.clone(),
            plane: self.plane.clone(),
            view: View {
                center: self.center.clone(),
                radius: radius.clone(),
                width,
                height,
                map: jungck_render::PixelMap::Grid,
            },
            max_iter: self.max_iter,
            bailout: None,
        }
    }
}

fn decimal(s: &str) -> Decimal {
    s.parse().expect("a decimal literal")
}

/// The classical Mandelbrot set (`--scheme picard`) at `c = i`, a Misiurewicz point: the
/// critical orbit lands on a repelling 2-cycle, so the set is asymptotically self-similar there.
pub fn misiurewicz_view() -> StudyView {
    let one = Decimal::one();
    StudyView {
        name: "picard mandelbrot c=i".into(),
        params: SchemeParams::new(SchemeKind::Picard, 2, one.clone(), one.clone(), one)
            .expect("valid"),
        plane: Plane::Mandelbrot {
            z0: ComplexDecimal::zero(),
        },
        center: "0+1i".parse().expect("a complex literal"),
        max_iter: 4000,
    }
}

/// The Julia set of Ishikawa's scheme (n = 2, α = 0.6, β = 0.3, c = −0.4+0.6i) at a repelling
/// fixed point, certified to `digits` digits (enough for the deepest radius studied): repelling
/// fixed points lie on the Julia set, which is self-similar around them.
pub fn julia_view(digits: usize) -> Result<StudyView> {
    let params = SchemeParams::new(
        SchemeKind::Ishikawa,
        2,
        decimal("0.6"),
        decimal("0.3"),
        Decimal::one(),
    )
    .expect("valid");
    let c: ComplexDecimal = "-0.4+0.6i".parse().expect("a complex literal");
    let fps = fixed_points(&params, &c, digits).context("fixed points of the Julia view")?;
    let rep = fps
        .iter()
        .find(|f| f.multiplier.class == Class::Repelling)
        .context("the Julia view has no repelling fixed point")?;
    let (re, im) = rep
        .point
        .strings(digits)
        .context("the fixed point is not certified to the digits asked")?;
    let sign = if im.starts_with('-') { "" } else { "+" };
    Ok(StudyView {
        name: "ishikawa julia a=0.6 b=0.3 c=-0.4+0.6i".into(),
        params,
        plane: Plane::Julia { c },
        center: format!("{re}{sign}{im}i").parse().expect("printed digits"),
        max_iter: 4000,
    })
}

/// Counts of `spec` by `engine`. `F64` runs the direct `f64` engine even where it cannot
/// resolve the pixels (that failure is what the study measures); the others run as
/// `jungck mandelbrot --engine E` would.
pub fn render_with(spec: &RenderSpec, engine: Engine) -> Result<Counts> {
    let opts = RenderOptions {
        unresolved_f64: true,
        ..RenderOptions::engine(engine)
    };
    Ok(Renderer::new(spec, &opts, None)?.render()?)
}

/// The four engines, in the order reported.
pub const ENGINES: [Engine; 4] = [Engine::F64, Engine::Perturbation, Engine::Bla, Engine::Mpfr];

/// One engine's throughput on the fixed view.
#[derive(Clone, Debug)]
pub struct EngineRow {
    pub engine: Engine,
    pub threads: usize,
    /// ns per render.
    pub time: Stats,
    /// The one-thread render's time over this one's, round by round.
    pub speedup: Stats,
    pub pixels: u64,
    /// `Σ min(count, max_iter)`: the iterations the image stands for, whatever was skipped.
    pub pixel_iterations: u64,
    /// Fraction of pixels whose count differs from direct MPFR.
    pub disagreement: f64,
}

impl EngineRow {
    pub fn pixels_per_s(&self) -> f64 {
        self.pixels as f64 / (self.time.median * 1e-9)
    }
    pub fn iterations_per_s(&self) -> f64 {
        self.pixel_iterations as f64 / (self.time.median * 1e-9)
    }
}

/// Renders `spec` with every engine on one thread and on `threads`: `samples` rounds, each
/// rendering once with every engine and thread count in turn (direct MPFR only in the first
/// `mpfr_samples` rounds: it is two orders of magnitude slower).
pub fn engine_throughput(
    spec: &RenderSpec,
    threads: usize,
    samples: usize,
    mpfr_samples: usize,
    mut progress: impl FnMut(&str),
) -> Result<Vec<EngineRow>> {
    let truth = render_with(spec, Engine::Mpfr)?;
    let mut counts = [1, threads.max(1)].to_vec();
    counts.dedup();
    let mut cases = Vec::new();
    for engine in ENGINES {
        for &t in &counts {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .context("thread pool")?;
            cases.push((engine, t, pool, RefCell::new(None)));
        }
    }
    progress(&format!("engines: {} rows, {samples} rounds", cases.len()));
    let mut rows: Vec<Row> = cases
        .iter()
        .map(|(engine, _, pool, out)| {
            let rounds = if *engine == Engine::Mpfr {
                mpfr_samples
            } else {
                samples
            };
            Row::job(rounds, move || {
                out.replace(Some(pool.install(|| render_with(spec, *engine))));
            })
        })
        .collect();
    let budget = Budget {
        rounds: samples.max(mpfr_samples),
        ..Budget::QUICK
    };
    let timings = measure(&Wall::new(), &budget, &mut rows, None);
    drop(rows);
    let one_thread: Vec<usize> = cases
        .iter()
        .map(|c| {
            cases
                .iter()
                .position(|d| d.0 == c.0)
                .expect("every engine runs on one thread")
        })
        .collect();
    cases
        .into_iter()
        .enumerate()
        .map(|(i, (engine, t, _, out))| {
            let out = out.into_inner().expect("every row ran")?;
            Ok(EngineRow {
                engine,
                threads: t,
                time: timings.stats(i),
                speedup: timings.ratio(one_thread[i], i),
                pixels: out.counts.len() as u64,
                pixel_iterations: out.counts.iter().map(|&c| u64::from(c)).sum(),
                disagreement: truth.fraction_differing(&out),
            })
        })
        .collect()
}
