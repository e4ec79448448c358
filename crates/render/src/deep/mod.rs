//! Deep zoom: every pixel as a delta from MPFR reference orbits, in `f64` where that holds and
//! in the extended-exponent [`Fx`] where `f64` would underflow, skipping iterations with
//! bilinear approximation tables; and direct per-pixel MPFR, the slow ground truth.
//!
//! Per pixel (`docs/math.md` §8):
//! - the orbit is `x_k = X^j_m + δ` against reference `j` at index `m`. The references are the
//!   orbit of the view's centre and the orbits of the critical points of `F`, all at the centre's
//!   `c`, so a pixel may switch between them (`F` is autonomous for constant weights);
//! - **rebasing** (Zhuoran): when the pixel is closer to some reference's start than to the
//!   reference it follows, or that reference has ended, it continues from index 0 of the
//!   reference whose start is nearest;
//! - **glitches**: a pixel that comes within `τ·|δ|` of a critical point of `F` would lose the
//!   information that tells it from its neighbours (Pauldelbrot's test, generalised from the
//!   critical point 0 of `z^n + c` to the `D − 1` of `F`). It is counted and rebased onto the
//!   reference started at that point, where the delta is small again; with those references
//!   switched off the pixel is recomputed in MPFR instead;
//! - `δ` is `f64` while it and `Δc` are comfortably inside `f64`'s range, and `Fx` otherwise,
//!   switching back and forth as the orbit demands, so shallow views pay nothing for depth;
//! - with BLA, the longest table entry valid for `|δ|` replaces that many steps.

mod jump;
mod lanes;
mod mpfr;
mod prepare;
mod reference;
mod scalar;
#[cfg(test)]
mod tests;

// The rooms share one namespace: each `use super::*`s the others' items.
use jump::*;
use lanes::*;
use mpfr::*;
pub(crate) use prepare::Prepared;
pub use prepare::bits_needed;
use prepare::*;
use reference::*;
use scalar::*;

use crate::engine::{Partial, RenderControl, Span, de_vector, run_batches, run_rect, smooth_value};
use crate::lanes::Simd;
use crate::start::{Coef, CommonStart, StartBounds, common_start};
use crate::view::{PixelMap, Plane, PolarTable, RenderSpec, ViewError};
use jungck_core::complex::Cx;
use jungck_core::decimal::ComplexDecimal;
use jungck_core::dual::{self, Dual};
use jungck_core::perturb::{
    Bla, BlaSettings, BlaTable, Coefs, DeltaMachine, Deriv, F64Jump, PeriodDetector, RefStep, Rung,
    nucleus_offset, quad_step, quad_step_deriv,
};
use jungck_core::poly::{CriticalPoints, aberth};
use jungck_core::real::Real;
use jungck_core::scheme::{Machine, Scheme, WithScheme, dispatch, step_degree};
use jungck_core::settle::settle_radii;
use jungck_core::{Fx, SchemeParams};
use jungck_mpfr::reference::{
    ReferenceOrbit, from_fx, reference_orbit, reference_orbit_until, to_fx, view_bits,
};
use jungck_mpfr::{MAX_PRECISION, Mpfr};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex, OnceLock};

/// Which engine renders the pixels.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// `f64` where its counts can be trusted, BLA otherwise.
    Auto,
    /// The direct `f64` SIMD engine.
    F64,
    /// Perturbation with rebasing, every step computed.
    Perturbation,
    /// Perturbation with bilinear-approximation skipping.
    Bla,
    /// Direct per-pixel MPFR (the ground truth; slow).
    Mpfr,
}

impl Engine {
    pub const ALL: [Engine; 5] = [
        Engine::Auto,
        Engine::F64,
        Engine::Perturbation,
        Engine::Bla,
        Engine::Mpfr,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Engine::Auto => "auto",
            Engine::F64 => "f64",
            Engine::Perturbation => "perturbation",
            Engine::Bla => "bla",
            Engine::Mpfr => "mpfr",
        }
    }

    /// The engine `auto` means for `spec`: `f64` while its counts can be trusted
    /// ([`crate::View::f64_accurate`]), BLA deeper.
    pub fn resolve(self, spec: &RenderSpec) -> Engine {
        match self {
            Engine::Auto if spec.view.f64_accurate() => Engine::F64,
            Engine::Auto => Engine::Bla,
            e => e,
        }
    }
}

impl std::str::FromStr for Engine {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Engine::ALL
            .into_iter()
            .find(|e| e.name().eq_ignore_ascii_case(s))
            .ok_or_else(|| {
                format!(
                    "unknown engine {s:?}: must be one of {}",
                    Engine::ALL.map(|e| e.name()).join(", ")
                )
            })
    }
}

/// Settings of the deep engines that do not change what the counts mean.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DeepOptions {
    /// MPFR bits of the references (or of every pixel for `Mpfr`); automatic from the radius
    /// when `None`. A value below what the view needs is refused.
    pub precision: Option<u32>,
    /// BLA: relative size of the neglected terms per `T` (math.md §8).
    pub bla_epsilon: f64,
    /// Pauldelbrot's tolerance: a pixel within `τ·|δ|` of a critical point of `F` is a glitch.
    pub glitch_tolerance: f64,
    /// Rebase onto references started at the critical points of `F` (the glitch correction);
    /// off, glitched pixels are recomputed in MPFR.
    pub critical_references: bool,
    /// BLA: start every pixel where the view's common start ends, computed once as a series
    /// in the pixel's offset ([`crate::start`]); off, every pixel runs from iteration 0.
    pub series: bool,
    /// Settle a pixel as interior once it is inside its reference's proven tube
    /// ([`settle_radii`]); off, interior pixels step to max_iter (the counts are the same:
    /// for measuring the step rate on an interior view, where every pixel settles at once).
    pub settle: bool,
    /// Mandelbrot views: the disc of pixel `c`s the BLA tables, settle tubes and series start
    /// are made for, as a multiple (at least 1) of the one the view needs, so that pans and
    /// zooms out within it can reuse the references ([`crate::Renderer::reuse`]); Julia
    /// views: the disc of the series start, likewise. Above 1 the jumps are a little shorter
    /// and the series start a little earlier, and the counts agree with the margin-1 render
    /// to the engine's tolerance (not always bit for bit).
    pub disc_margin: f64,
}

impl Default for DeepOptions {
    fn default() -> Self {
        DeepOptions {
            precision: None,
            bla_epsilon: 2f64.powi(-40),
            glitch_tolerance: 1e-3,
            critical_references: true,
            series: true,
            settle: true,
            disc_margin: 1.0,
        }
    }
}

/// What a deep render did, for `-v` and the benchmarks.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct DeepStats {
    pub bits: u32,
    /// The references are at the nucleus of this period near the centre (not at the centre).
    pub nucleus_period: Option<u32>,
    /// Steps of each reference orbit the render computed, in index order: the main one, then
    /// those of the critical points that some pixel rebased onto (they are computed then).
    pub reference_steps: Vec<usize>,
    /// Scheme steps computed per pixel, summed.
    pub perturbation_steps: u64,
    /// Steps replaced by BLA jumps, and the jumps.
    pub bla_steps: u64,
    pub bla_jumps: u64,
    /// Pixels that met Pauldelbrot's test and were corrected by a critical-point reference.
    pub corrected_pixels: u64,
    /// Pixels settled as interior inside a proven tube around their reference (docs/math.md
    /// §8.3a), without stepping them to max_iter.
    pub settled_pixels: u64,
    /// Pixels recomputed in MPFR (glitches that no reference could correct).
    pub mpfr_pixels: u64,
    /// Iterations of the common start that every pixel skipped (series approximation).
    pub series_steps: u32,
    /// References that run without a BLA table because it did not fit in the memory limit
    /// (plain perturbation there), and the largest such table in MiB.
    pub tables_skipped: u32,
    pub skipped_table_mib: u64,
}

/// Why a deep render was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DeepError {
    #[error(transparent)]
    View(#[from] ViewError),
    #[error(
        "--precision {given} is too low for this view: its pixels need at least {need} bits \
         (leave --precision out to choose it automatically)"
    )]
    PrecisionTooLow { given: u32, need: u64 },
    #[error(
        "this view needs {need} bits of precision, more than the largest supported \
         ({MAX_PRECISION}): use a larger --radius"
    )]
    PrecisionTooHigh { need: u64 },
    #[error(
        "the reference orbits need about {need_mib} MiB ({refs} orbits of up to {steps} \
         steps), more than the limit of {limit_mib} MiB: lower --max-iter or raise --max-memory"
    )]
    TooLarge {
        need_mib: u64,
        limit_mib: u64,
        refs: usize,
        steps: u32,
    },
    #[error("interrupted")]
    Cancelled,
}
