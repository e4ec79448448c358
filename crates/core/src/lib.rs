//! The mathematics of jungck, written once over a generic real type.
//!
//! - [`real::Real`]: the number-type trait (`f32`, `f64` here; MPFR in `jungck-mpfr`).
//! - [`complex::Cx`]: complex numbers over it, allocation-free.
//! - [`scheme`]: `T(z) = z^n + c` and the ten iteration schemes as register programs.
//! - [`escape`]: proven escape radii.
//! - [`dual`]: forward-mode derivatives as a `Real`, so every formula also gives `F'`.
//! - [`poly`]: fixed-point, cycle and nucleus equations by evaluation; Aberth's method.
//! - [`xfloat::Fx`]: an `f64` mantissa with a wide exponent, for zooms past `1e-308`.
//! - [`series`]: truncated power series with a proven remainder, as a `Real` (series
//!   approximation of a view's common start).
//! - [`perturb`]: the same scheme programs run on deltas (perturbation) and on second-order
//!   coefficients (the BLA tables).
//! - [`settle`]: proven tubes around non-escaping reference orbits (interior settling).
//! - [`orbit`]: orbits with escape and convergence detection.
//! - [`decimal`]: exact decimal and complex literals, the paper's notation.
//! - [`paper`]: the paper's orbit tables as printed.
//!
//! This crate never depends on rug (see `docs/ARCHITECTURE.md`).

pub mod complex;
pub mod decimal;
pub mod dual;
pub mod escape;
pub mod orbit;
pub mod paper;
pub mod params;
pub mod perturb;
pub mod poly;
pub mod real;
pub mod scheme;
pub mod series;
pub mod settle;
pub mod xfloat;

pub use complex::Cx;
pub use decimal::{ComplexDecimal, Decimal, NumberError};
pub use params::{ParamError, SchemeKind, SchemeParams};
pub use real::Real;
pub use xfloat::Fx;
