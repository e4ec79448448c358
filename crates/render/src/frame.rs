//! Automatic framing: where is the set? A coarse pre-pass finds it, because its extent depends
//! strongly on the parameters (for n = 2, α = β = ½ the Mandelbrot set reaches c ≈ −7).

use crate::renderer::{RenderError, RenderOptions, Renderer};
use crate::view::{Plane, RenderSpec, View, ViewError};
use crate::{Counts, Engine};
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::escape::{escape_radius, escape_radius_without_c};
use jungck_core::real::Real;

const PRE: u32 = 160;
const PRE_ITER: u32 = 300;
/// Samples of the fine scan along the real axis.
const LINE: u32 = 8192;

/// A view of `width × height` pixels in which the set of `spec` (its view is ignored) fills the
/// image with a small margin.
pub fn auto_frame(
    spec: &RenderSpec,
    width: u32,
    height: u32,
    limit: u64,
) -> Result<View, RenderError> {
    // Within the range every value below is a finite f64 (the window is at most a few
    // hundred escape radii, and those are below 1e150).
    spec.check_range()?;
    let f = |d| f64::from_decimal(d, &());
    let render = |spec: &RenderSpec| -> Result<Counts, RenderError> {
        let opts = RenderOptions {
            memory_limit: limit,
            ..RenderOptions::engine(Engine::F64)
        };
        Renderer::new(spec, &opts, None)?.render()
    };
    let (mut half, symmetric_im, symmetric_re) = match &spec.plane {
        // Every point beyond the escape radius escapes: the filled Julia set is inside it.
        Plane::Julia { c } => (
            escape_radius(&spec.params, (f(&c.re), f(&c.im))) * 1.02,
            c.im.is_zero(),
            false,
        ),
        Plane::Mandelbrot { z0 } => (
            (4.0 * escape_radius_without_c(&spec.params)).max(4.0),
            z0.im.is_zero(),
            z0.is_zero() && spec.params.n % 2 == 1,
        ),
    };
    let dec = |v: f64| {
        Decimal::from_f64(v).ok_or_else(|| {
            RenderError::View(ViewError::Invalid {
                name: "view",
                value: v.to_string(),
                allowed: "automatic framing found no finite window: give --center and --radius"
                    .into(),
            })
        })
    };
    for _ in 0..8 {
        let mut pre = spec.clone();
        pre.max_iter = spec.max_iter.min(PRE_ITER);
        pre.view = View {
            center: ComplexDecimal::zero(),
            radius: dec(half)?,
            width: PRE,
            height: PRE,
            map: crate::view::PixelMap::Grid,
        };
        let counts = render(&pre)?;
        let top = pre.max_iter;
        let most = counts.counts.iter().copied().max().unwrap_or(0);
        // The set: pixels that did not escape; for dust-like sets, the slowest quarter.
        let inside = |k: u32| {
            if most == top {
                k == top
            } else {
                k >= most.max(1) * 3 / 4
            }
        };
        let (mut r0, mut r1, mut c0, mut c1) = (PRE, 0, PRE, 0);
        for (i, &k) in counts.counts.iter().enumerate() {
            if inside(k) {
                let (r, c) = (i as u32 / PRE, i as u32 % PRE);
                (r0, r1, c0, c1) = (r0.min(r), r1.max(r), c0.min(c), c1.max(c));
            }
        }
        if r0 > r1 {
            break;
        }
        let touches = r0 == 0 || c0 == 0 || r1 == PRE - 1 || c1 == PRE - 1;
        if touches && matches!(spec.plane, Plane::Mandelbrot { .. }) {
            half *= 2.0;
            continue;
        }
        let px = 2.0 * half / f64::from(PRE);
        let p = |r: u32, c: u32| pre.view.point(r, c);
        let (lo, hi) = (p(r1, c0), p(r0, c1));
        let (mut lo_re, mut hi_re) = (lo.0, hi.0);
        // Thin or disconnected parts on the real axis (the n = 2, α = β = ½ set reaches −6.98
        // through a string of small pieces) slip through the coarse grid: scan the axis finely.
        if symmetric_im {
            let line = RenderSpec {
                view: View {
                    center: ComplexDecimal::zero(),
                    radius: dec(half / f64::from(LINE))?,
                    width: LINE,
                    height: 1,
                    map: crate::view::PixelMap::Grid,
                },
                ..pre.clone()
            };
            let counts = render(&line)?;
            for (i, &k) in counts.counts.iter().enumerate() {
                if k == top {
                    let re = line.view.point(0, i as u32).0;
                    lo_re = lo_re.min(re);
                    hi_re = hi_re.max(re);
                }
            }
        }
        let (mut cr, mut ci) = (0.5 * (lo_re + hi_re), 0.5 * (lo.1 + hi.1));
        let half_w = 0.5 * (hi_re - lo_re) + px;
        let half_h = 0.5 * (hi.1 - lo.1) + px;
        if symmetric_im && ci.abs() < 2.0 * px {
            ci = 0.0;
        }
        if symmetric_re && cr.abs() < 2.0 * px {
            cr = 0.0;
        }
        let radius = (half_h.max(half_w * f64::from(height) / f64::from(width)) * 1.06).max(px);
        // Round to a few digits of the radius so the printed view is readable.
        let q = 10f64.powf((radius / 1000.0).log10().floor());
        let round = |v: f64| (v / q).round() * q;
        let view = View {
            center: ComplexDecimal::new(dec(round(cr))?, dec(round(ci))?),
            radius: dec(round(radius).max(q))?,
            width,
            height,
            map: crate::view::PixelMap::Grid,
        };
        return Ok(view);
    }
    // Nothing found (everything escapes at this depth): show the search window.
    Ok(View {
        center: ComplexDecimal::zero(),
        radius: dec(half)?,
        width,
        height,
        map: crate::view::PixelMap::Grid,
    })
}
