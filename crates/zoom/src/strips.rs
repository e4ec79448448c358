//! Rendering the strips and the flat image on shared references.
//!
//! Strips are taken in fixed groups of [`GROUP`] from the outermost in. A group is prepared
//! once, at its deepest strip (the precision that strip needs, the nucleus near the centre
//! it finds) with its Mandelbrot disc widened to the group's outermost strip, and every strip
//! of the group is rendered from those references ([`Renderer::reuse`]): no reference orbit
//! or table is computed per strip. Julia views need no disc: their first group's references
//! serve every strip. The groups are fixed by the strip indices alone, so a resumed video
//! renders every strip from the same references as an uninterrupted one, and gives the same
//! bytes.

use crate::geometry::Geometry;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_render::{
    Counts, Partial, Plane, RenderControl, RenderError, RenderOptions, RenderSpec, Renderer,
};
use std::sync::atomic::AtomicBool;

/// Strips per prepared group: eight octaves, so a table's disc is at most 2^8 times the
/// deepest strip's own.
pub const GROUP: u32 = 8;

/// What the strips of one video are rendered with.
pub struct StripRenderer<'a> {
    pub geometry: &'a Geometry,
    /// The video's view: the scheme, plane, centre, max-iter and bailout (its radius is the
    /// end radius, its size the frames').
    pub spec: &'a RenderSpec,
    pub r_start: &'a Decimal,
    pub opts: RenderOptions,
    /// The group prepared last, by its index.
    group: Option<(u32, Renderer)>,
    /// References prepared so far, and the seconds they took.
    pub preparations: u32,
    pub prepare_secs: f64,
}

impl<'a> StripRenderer<'a> {
    pub fn new(
        geometry: &'a Geometry,
        spec: &'a RenderSpec,
        r_start: &'a Decimal,
        opts: RenderOptions,
    ) -> StripRenderer<'a> {
        StripRenderer {
            geometry,
            spec,
            r_start,
            opts,
            group: None,
            preparations: 0,
            prepare_secs: 0.0,
        }
    }

    fn center(&self) -> &ComplexDecimal {
        &self.spec.view.center
    }

    /// Strip `j`'s render spec.
    pub fn strip_spec(&self, j: u32) -> RenderSpec {
        RenderSpec {
            view: self.geometry.strip_view(j, self.center(), self.r_start),
            ..self.spec.clone()
        }
    }

    /// The flat image's render spec.
    pub fn flat_spec(&self) -> RenderSpec {
        RenderSpec {
            view: self
                .geometry
                .flat_view(self.center(), &self.spec.view.radius),
            ..self.spec.clone()
        }
    }

    /// A renderer of `spec` (strip `j`, or the flat image as `j = strips`) on its group's
    /// references.
    fn renderer(
        &mut self,
        j: u32,
        spec: &RenderSpec,
        cancel: Option<&AtomicBool>,
    ) -> Result<Renderer, RenderError> {
        let last = self.geometry.strips; // the flat image's index
        let g = (j / GROUP).min(last / GROUP);
        if self.group.as_ref().is_none_or(|(i, _)| *i != g) {
            self.group = None;
            let deepest = ((g + 1) * GROUP - 1).min(last);
            let first = g * GROUP;
            let deep_spec = if deepest == last {
                self.flat_spec()
            } else {
                self.strip_spec(deepest)
            };
            let mut opts = self.opts;
            if matches!(self.spec.plane, Plane::Mandelbrot { .. }) {
                // The group's outermost strip reaches e^(span·(deepest − first)) times as far
                // as its deepest (the flat image's half-diagonal is about its radius·√2).
                let octaves = f64::from(deepest - first) * self.geometry.span();
                opts.deep.disc_margin = opts.deep.disc_margin.max(1.0) * octaves.exp() * 1.5;
            }
            let t = std::time::Instant::now();
            let r = Renderer::new(&deep_spec, &opts, cancel)?;
            self.preparations += 1;
            self.prepare_secs += t.elapsed().as_secs_f64();
            self.group = Some((g, r));
        }
        let (_, group) = self.group.as_ref().expect("prepared above");
        if let Some(r) = group.reuse(spec)? {
            return Ok(r);
        }
        if group.spec() == spec {
            return Renderer::new(spec, &self.opts, cancel);
        }
        // The f64 engine keeps no references; a view outside the group's disc (a nucleus
        // far off-centre) gets its own.
        self.preparations += u32::from(group.bits().is_some());
        Renderer::new(spec, &self.opts, cancel)
    }

    /// Renders strip `j` (or the flat image for `j = strips`); `Ok(None)` when `cancel` stopped
    /// it.
    pub fn render(
        &mut self,
        j: u32,
        cancel: Option<&AtomicBool>,
    ) -> Result<Option<Counts>, RenderError> {
        let spec = if j == self.geometry.strips {
            self.flat_spec()
        } else {
            self.strip_spec(j)
        };
        let r = match self.renderer(j, &spec, cancel) {
            Ok(r) => r,
            Err(RenderError::Cancelled) => return Ok(None),
            Err(e) => return Err(e),
        };
        let mut partial: Partial = r.partial();
        let ctl = RenderControl {
            cancel,
            ..RenderControl::default()
        };
        if !r.render_into(&mut partial, &ctl)? {
            return Ok(None);
        }
        Ok(Some(partial.into_counts()))
    }
}
