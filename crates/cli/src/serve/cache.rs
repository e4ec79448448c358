//! The references of recent live views, kept so that the next view of any tab — a pan, a zoom
//! — renders on them ([`Renderer::reuse`]) instead of computing its MPFR reference orbit,
//! tables and settle tubes again. Bounded by memory: the least recently used preparations
//! are dropped while the references kept take more than the budget (the server's
//! `--max-memory`).
//!
//! Fresh preparations of the stream are made to be reused: with a disc four times the view's
//! (pans of about a width and zooms out by four stay within it) and, unless the request names
//! its precision, the precision of a radius two decades smaller (zooms in by at least ten,
//! by up to a hundred from the top of a decade, since precision grows a decade at a time:
//! `view_bits`). Both leave the full frame's time unchanged within this host's noise on the
//! benchmark views (a disc 256 times the view's costs no measurable time either); see
//! `docs/serve.md`.

use jungck_mpfr::MAX_PRECISION;
use jungck_render::deep::bits_needed;
use jungck_render::{RenderError, RenderOptions, RenderSpec, Renderer};
use std::sync::atomic::AtomicBool;
use std::sync::{Arc, Mutex};

/// The disc of a fresh stream preparation, as a multiple of its view's.
pub const DISC_MARGIN: f64 = 4.0;
/// Bits of precision a fresh stream preparation has beyond what its view needs: two decades'
/// worth, `⌈2 log2 10⌉`.
pub const PRECISION_HEADROOM: u32 = 7;

/// A preparation kept for reuse, with the options its requests asked for.
struct Entry {
    asked: RenderOptions,
    renderer: Arc<Renderer>,
}

/// Recent preparations, least recently used first.
pub struct References {
    budget: u64,
    entries: Mutex<Vec<Entry>>,
}

/// What [`References::renderer`] gives: the renderer and whether it reuses kept references.
pub struct Prepared {
    pub renderer: Arc<Renderer>,
    pub reused: bool,
}

impl References {
    pub fn new(budget: u64) -> References {
        References {
            budget,
            entries: Mutex::new(Vec::new()),
        }
    }

    /// A renderer of `spec` with `asked` (the request's options): on kept references where one
    /// of them serves it with the engine `asked` resolves to, else freshly prepared for reuse
    /// and kept.
    pub fn renderer(
        &self,
        spec: &RenderSpec,
        asked: &RenderOptions,
        cancel: Option<&AtomicBool>,
    ) -> Result<Prepared, RenderError> {
        if let Some(renderer) = self.reuse(spec, asked) {
            return Ok(Prepared {
                renderer: Arc::new(renderer),
                reused: true,
            });
        }
        let renderer = Arc::new(Renderer::new(spec, &for_reuse(spec, asked), cancel)?);
        self.keep(asked, &renderer);
        Ok(Prepared {
            renderer,
            reused: false,
        })
    }

    /// Bytes of the references kept.
    #[cfg(test)]
    fn bytes(&self) -> u64 {
        let entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        entries.iter().map(|e| e.renderer.reference_bytes()).sum()
    }

    /// The newest kept preparation that serves `spec`, marked as used.
    fn reuse(&self, spec: &RenderSpec, asked: &RenderOptions) -> Option<Renderer> {
        let engine = asked.engine.resolve(spec);
        // Candidates are taken out of the lock: deriving parses the view in MPFR.
        let candidates: Vec<Arc<Renderer>> = {
            let entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
            entries
                .iter()
                .rev()
                .filter(|e| e.asked == *asked && e.renderer.engine() == engine)
                .map(|e| e.renderer.clone())
                .collect()
        };
        for kept in candidates {
            // A view the references cannot serve, or one that is out of range, is prepared
            // afresh (which reports what is wrong with it).
            if let Ok(Some(r)) = kept.reuse(spec) {
                let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
                if let Some(i) = entries.iter().position(|e| Arc::ptr_eq(&e.renderer, &kept)) {
                    let e = entries.remove(i);
                    entries.push(e);
                }
                return Some(r);
            }
        }
        None
    }

    /// Keeps `renderer` (when it has references) as the most recently used, dropping the least
    /// recently used while the references kept take more than the budget.
    fn keep(&self, asked: &RenderOptions, renderer: &Arc<Renderer>) {
        if renderer.reference_bytes() == 0 {
            return;
        }
        let mut entries = self.entries.lock().unwrap_or_else(|e| e.into_inner());
        entries.push(Entry {
            asked: *asked,
            renderer: renderer.clone(),
        });
        // (Sizes are read now: a critical point's reference may have been built since.)
        let mut total: u64 = entries.iter().map(|e| e.renderer.reference_bytes()).sum();
        while total > self.budget && !entries.is_empty() {
            total -= entries.remove(0).renderer.reference_bytes();
        }
    }
}

/// `asked` for a fresh stream preparation: the disc and precision to serve the next views too.
fn for_reuse(spec: &RenderSpec, asked: &RenderOptions) -> RenderOptions {
    let mut o = *asked;
    o.deep.disc_margin = o.deep.disc_margin.max(DISC_MARGIN);
    let need = bits_needed(spec);
    // (A view past the largest precision is left to be refused as such.)
    if o.deep.precision.is_none() && need <= u64::from(MAX_PRECISION) {
        let bits = (need + u64::from(PRECISION_HEADROOM)).min(u64::from(MAX_PRECISION));
        o.deep.precision = Some(bits as u32);
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use jungck_core::{ComplexDecimal, SchemeKind, SchemeParams};
    use jungck_render::{Engine, Plane, View};

    fn view(center: &str, radius: &str) -> RenderSpec {
        let d = |s: &str| s.parse::<jungck_core::Decimal>().unwrap();
        RenderSpec {
            params: SchemeParams::new(SchemeKind::Picard, 2, d("1"), d("1"), d("1")).unwrap(),
            plane: Plane::Mandelbrot {
                z0: ComplexDecimal::zero(),
            },
            view: View {
                center: center.parse().unwrap(),
                radius: d(radius),
                width: 32,
                height: 18,
                map: jungck_render::PixelMap::Grid,
            },
            max_iter: 3000,
            bailout: None,
        }
    }

    #[test]
    fn pans_and_zooms_reuse_what_is_kept_within_the_budget() {
        let c = "-1.7497219943613102445+0.0000000000000000001i";
        let asked = RenderOptions::default();
        let cache = References::new(u64::MAX);
        let first = cache.renderer(&view(c, "1e-18"), &asked, None).unwrap();
        assert!(!first.reused);
        // A pan by half the radius, a zoom in by 32 and a zoom out by 3: the same references.
        let pan = "-1.7497219943613102440+0.0000000000000000001i";
        for (center, radius) in [(pan, "1e-18"), (c, "3.125e-20"), (c, "3e-18")] {
            let next = cache.renderer(&view(center, radius), &asked, None).unwrap();
            assert!(next.reused, "{center} {radius}");
            assert!(next.renderer.shares_references(&first.renderer));
        }
        // Deeper than the precision kept, another engine, the f64 engine's views: fresh.
        let deeper = cache.renderer(&view(c, "1e-21"), &asked, None).unwrap();
        assert!(!deeper.reused);
        let perturbation = RenderOptions::engine(Engine::Perturbation);
        assert!(
            !cache
                .renderer(&view(c, "1e-18"), &perturbation, None)
                .unwrap()
                .reused
        );
        let shallow = cache.renderer(&view("-0.5+0i", "1"), &asked, None).unwrap();
        assert!(!shallow.reused);
        assert_eq!(shallow.renderer.reference_bytes(), 0);
        // The deep preparations are kept (not the f64 one's, which has no references).
        let one = first.renderer.reference_bytes();
        assert!(one > 0 && cache.bytes() > one, "{} of {one}", cache.bytes());
        // A budget of one preparation drops the older one for the newer.
        let small = References::new(one);
        small.renderer(&view(c, "1e-18"), &asked, None).unwrap();
        assert_eq!(small.bytes(), one);
        small.renderer(&view(c, "1e-21"), &asked, None).unwrap();
        assert!(
            !small
                .renderer(&view(c, "1e-18"), &asked, None)
                .unwrap()
                .reused
        );
        assert!(small.bytes() <= one);
    }
}
