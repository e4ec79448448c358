//! Render specs from literals, shared by the cross-crate tests and the deep benches
//! (`benches/deep.rs` includes this file by path).

use jungck::core::{ComplexDecimal, SchemeParams};
use jungck::render::{Plane, RenderSpec, View};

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
