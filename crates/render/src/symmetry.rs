//! The paper's symmetry claims, measured: render the view and its image under a symmetry `σ`
//! (each pixel's point mapped by `σ` before iterating) and count the pixels whose counts agree.

use crate::engine::{Counts, EngineOptions};
use crate::renderer::{RenderError, RenderOptions, Renderer};
use crate::view::{RenderSpec, Transform};

/// Fraction of pixels with equal counts in two renders of the same size.
pub fn agreement(a: &Counts, b: &Counts) -> f64 {
    let same = a
        .counts
        .iter()
        .zip(&b.counts)
        .filter(|(x, y)| x == y)
        .count();
    same as f64 / a.counts.len().max(1) as f64
}

/// Agreement of `base` (the render of `spec`) with the render of `σ(view)`.
pub fn measure(
    spec: &RenderSpec,
    base: &Counts,
    sigma: Transform,
    limit: u64,
) -> Result<f64, RenderError> {
    let opts = RenderOptions {
        f64: EngineOptions {
            transform: sigma,
            ..EngineOptions::default()
        },
        memory_limit: limit,
        ..RenderOptions::engine(crate::Engine::F64)
    };
    let image = Renderer::new(spec, &opts, None)?.render()?;
    Ok(agreement(base, &image))
}

/// The mirror `c ↦ c̄`.
pub const MIRROR: Transform = Transform {
    rot: (1.0, 0.0),
    conj: true,
};

/// Rotation by `2π/m`.
pub fn rotation(m: u32) -> Transform {
    let th = std::f64::consts::TAU / f64::from(m);
    Transform {
        rot: (th.cos(), th.sin()),
        conj: false,
    }
}
