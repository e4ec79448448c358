//! Pixels and files: image output that never loses earlier work, and the plots of jungck.
//!
//! The f64 escape-time engines will live here too; like `jungck-core`, this crate never depends
//! on rug (see `docs/ARCHITECTURE.md`).

pub mod font;
pub mod output;
pub mod plot;

pub use output::{OutputError, check_writable, write_atomic, write_bytes_atomic};
