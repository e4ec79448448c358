//! Pixels and files: the f64 and deep escape-time engines, colouring, and the image, array
//! and EXR outputs that never lose earlier work.
//!
//! The deep engines (`deep`) take their reference orbits from `jungck-mpfr`; this crate never
//! uses rug directly (see `docs/ARCHITECTURE.md`).

pub mod check;
pub mod checkpoint;
pub mod colour;
pub mod deep;
pub mod engine;
pub mod frame;
pub mod lanes;
pub mod npy;
pub mod output;
pub mod pngmeta;
pub mod rawexr;
pub mod renderer;
pub mod start;
pub mod symmetry;
pub mod view;

pub use deep::{DeepError, DeepOptions, DeepStats, Engine};
pub use engine::{Counts, EngineOptions, Isa, Partial, RenderControl};
pub use output::{
    Destination, OutputError, STDOUT_PATH, check_writable, is_stdout, write_atomic,
    write_bytes_atomic,
};
pub use renderer::{
    Buffers, Outcome, Reach, Rect, RenderError, RenderOptions, RenderStats, Renderer,
};
pub use view::{PixelMap, Plane, PolarTable, RenderSpec, Transform, View, ViewError};
