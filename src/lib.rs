//! jungck: Jungck–Ishikawa fractals. This facade re-exports the workspace crates; the
//! command-line tool is the `jungck` binary of `jungck-cli`.
//!
//! - [`core`]: the generic-float mathematics (schemes, escape radii, orbits).
//! - [`mpfr`]: the MPFR number type.
//! - [`render`]: image output and plots.

pub use jungck_core as core;
pub use jungck_mpfr as mpfr;
pub use jungck_render as render;
