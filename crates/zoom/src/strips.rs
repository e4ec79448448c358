//! Rendering the strips and the flat image.
//!
//! **Julia views** share one preparation: the flat image's (the deepest view, so the
//! precision every strip needs), whose reference orbits and BLA tables do not depend on the
//! pixels' offsets; every deep strip is rendered from them ([`Renderer::reuse`]), computing
//! only its own series start. **Mandelbrot views** prepare each deep strip on its own: their
//! tables and settle tubes hold for a disc of `c` around the reference, and a disc widened to
//! serve several octaves makes every BLA jump short and the settle tube small (measured: a
//! group of eight octaves on one preparation left the 1e50 benchmark centre's interior pixels
//! taking plain perturbation steps to max-iter, far slower than a preparation per strip).
//! Strips the `f64` engine resolves need no preparation either way. Each strip's references
//! follow from its index alone, so a resumed video renders every strip as an uninterrupted
//! one does, to the same bytes.

use crate::geometry::Geometry;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_render::{
    Counts, Engine, Partial, Plane, RenderControl, RenderError, RenderOptions, RenderSpec, Renderer,
};
use std::sync::atomic::AtomicBool;

/// What the strips of one video are rendered with.
pub struct StripRenderer<'a> {
    pub geometry: &'a Geometry,
    /// The video's view: the scheme, plane, centre, max-iter and bailout (its radius is the
    /// end radius, its size the frames').
    pub spec: &'a RenderSpec,
    pub r_start: &'a Decimal,
    pub opts: RenderOptions,
    /// A Julia video's shared preparation (the flat image's).
    shared: Option<Renderer>,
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
            shared: None,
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

    /// A renderer of `spec` (a strip or the flat image): its own preparation, or for a deep
    /// strip of a Julia video the shared one's references.
    fn renderer(
        &mut self,
        spec: &RenderSpec,
        cancel: Option<&AtomicBool>,
    ) -> Result<Renderer, RenderError> {
        let julia = matches!(self.spec.plane, Plane::Julia { .. });
        if julia && self.opts.engine.resolve(spec) != Engine::F64 {
            if self.shared.is_none() {
                let flat = self.flat_spec();
                let r = self.prepare(&flat, cancel)?;
                self.shared = Some(r);
            }
            let shared = self.shared.as_ref().expect("prepared above");
            if let Some(r) = shared.reuse(spec)? {
                return Ok(r);
            }
        }
        self.prepare(spec, cancel)
    }

    fn prepare(
        &mut self,
        spec: &RenderSpec,
        cancel: Option<&AtomicBool>,
    ) -> Result<Renderer, RenderError> {
        let t = std::time::Instant::now();
        let r = Renderer::new(spec, &self.opts, cancel)?;
        if r.bits().is_some() {
            self.preparations += 1;
            self.prepare_secs += t.elapsed().as_secs_f64();
        }
        Ok(r)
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
        let r = match self.renderer(&spec, cancel) {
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
