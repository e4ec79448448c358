//! Render specs from literals and the f64 engine through the renderer, shared by the
//! cross-crate tests and the benches (`benches/deep.rs` and `benches/render.rs` include this
//! file by path).

use jungck::core::{ComplexDecimal, SchemeParams};
use jungck::render::{
    Counts, Engine, EngineOptions, Plane, RenderError, RenderOptions, RenderSpec, Renderer, View,
};

/// A spec of `w`×`h` pixels about `center` with half-height `radius`, proven escape radius.
pub fn spec(
    params: &SchemeParams,
    plane: Plane,
    center: &str,
    radius: &str,
    w: u32,
    h: u32,
    max_iter: u32,
) -> RenderSpec {
    RenderSpec {
        params: params.clone(),
        plane,
        view: View {
            center: center.parse().unwrap(),
            radius: radius.parse().unwrap(),
            width: w,
            height: h,
        },
        max_iter,
        bailout: None,
    }
}

/// The parameter plane from `z0 = 0`.
pub fn mandel() -> Plane {
    Plane::Mandelbrot {
        z0: ComplexDecimal::zero(),
    }
}

/// The counts of the `f64` engine with `opts`, through the renderer.
#[allow(dead_code)] // (not every test file renders with the f64 engine)
pub fn render(s: &RenderSpec, opts: EngineOptions, limit: u64) -> Result<Counts, RenderError> {
    let o = RenderOptions {
        f64: opts,
        memory_limit: limit,
        ..RenderOptions::engine(Engine::F64)
    };
    Renderer::new(s, &o, None)?.render()
}
