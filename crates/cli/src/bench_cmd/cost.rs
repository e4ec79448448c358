//! The cost of one scheme step in each number type: the one generic `Machine` of `core`,
//! monomorphised per type and scheme, stepping the orbit of the paper's Table 1 start at
//! `c = 0.1+0.1i`.
//!
//! That orbit converges to an attracting fixed point off the real axis, so the operands keep
//! their size and the timing does not drift: no overflow, MPFR mantissas stay full, and no
//! component decays towards zero. (With the paper's real `c = 0.1` the imaginary part does,
//! through the subnormals, which made f32 look 4× slower than f64 on short runs.)

use super::timing::{Budget, Stats, measure, measure_parallel};
use jungck_core::complex::Cx;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::real::Real;
use jungck_core::scheme::{Machine, Scheme, WithScheme, dispatch};
use jungck_core::{Fx, SchemeKind, SchemeParams};
use jungck_mpfr::Mpfr;
use std::hint::black_box;

/// MPFR precisions measured.
pub const MPFR_BITS: [u32; 8] = [53, 64, 128, 256, 512, 1024, 4096, 16384];
/// Degrees measured.
pub const DEGREES: [u32; 3] = [2, 3, 4];
/// Schemes measured: one, two and three evaluations of `T` per step.
pub const SCHEMES: [SchemeKind; 3] = [SchemeKind::Picard, SchemeKind::Mann, SchemeKind::Ishikawa];

/// A number type of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum NumberType {
    F32,
    F64,
    /// `core::xfloat::Fx`, the extended-exponent type of the deep engines.
    Fx,
    Mpfr(u32),
}

impl NumberType {
    pub fn all() -> Vec<NumberType> {
        let mut v = vec![NumberType::F32, NumberType::F64, NumberType::Fx];
        v.extend(MPFR_BITS.map(NumberType::Mpfr));
        v
    }
    pub fn name(self) -> &'static str {
        match self {
            NumberType::F32 => "f32",
            NumberType::F64 => "f64",
            NumberType::Fx => "fx",
            NumberType::Mpfr(_) => "mpfr",
        }
    }
    /// Significand bits.
    pub fn bits(self) -> u32 {
        match self {
            NumberType::F32 => f32::precision(&()),
            NumberType::F64 => f64::precision(&()),
            NumberType::Fx => Fx::precision(&()),
            NumberType::Mpfr(b) => b,
        }
    }
    pub fn label(self) -> String {
        match self {
            NumberType::Mpfr(b) => format!("mpfr-{b}"),
            t => t.name().to_string(),
        }
    }
}

/// One row of the table.
#[derive(Clone, Debug)]
pub struct CostRow {
    pub number_type: NumberType,
    pub n: u32,
    pub scheme: SchemeKind,
    /// ns per step on one thread.
    pub one_thread: Stats,
    /// ns per step of the whole machine with every thread stepping its own orbit.
    pub all_threads: Stats,
    pub threads: usize,
}

/// The measured scheme with weights ½ (every weight a scheme uses).
pub fn scheme_params(kind: SchemeKind, n: u32) -> SchemeParams {
    let half: Decimal = "0.5".parse().expect("a decimal");
    SchemeParams::new(kind, n, half.clone(), half.clone(), half).expect("valid weights")
}

fn start<R: Real>(p: &SchemeParams, ctx: &R::Ctx) -> Machine<R> {
    let c: ComplexDecimal = "0.1+0.1i".parse().expect("a decimal");
    let z0: ComplexDecimal = "-0.3124999945+0.7942708667i".parse().expect("a decimal");
    let mut m = Machine::new(p, &Cx::from_decimal(&c, ctx), ctx);
    m.set_x(&Cx::from_decimal(&z0, ctx));
    m
}

struct Time<'a, R: Real> {
    m0: &'a Machine<R>,
    budget: &'a Budget,
    threads: usize,
}

impl<R: Real> WithScheme for Time<'_, R> {
    type Output = (Stats, Stats);
    fn run<S: Scheme>(self) -> (Stats, Stats) {
        let m0 = self.m0;
        let run = |k: u64| {
            let mut m = m0.clone();
            for _ in 0..k {
                m.step::<S>();
            }
            black_box(m.x());
        };
        (
            measure(self.budget, run),
            measure_parallel(self.budget, self.threads, run),
        )
    }
}

fn time<R: Real>(p: &SchemeParams, ctx: R::Ctx, budget: &Budget, threads: usize) -> (Stats, Stats) {
    let m0 = start::<R>(p, &ctx);
    dispatch(
        p.kind,
        Time {
            m0: &m0,
            budget,
            threads,
        },
    )
}

/// Measures every type × degree × scheme; `progress` is told each row's label first.
pub fn iteration_cost(
    budget: &Budget,
    threads: usize,
    mut progress: impl FnMut(&str),
) -> Vec<CostRow> {
    let mut rows = Vec::new();
    for t in NumberType::all() {
        for scheme in SCHEMES {
            for n in DEGREES {
                progress(&format!("{} {} n={n}", t.label(), scheme.name()));
                let p = scheme_params(scheme, n);
                let (one_thread, all_threads) = match t {
                    NumberType::F32 => time::<f32>(&p, (), budget, threads),
                    NumberType::F64 => time::<f64>(&p, (), budget, threads),
                    NumberType::Fx => time::<Fx>(&p, (), budget, threads),
                    NumberType::Mpfr(b) => time::<Mpfr>(&p, b, budget, threads),
                };
                rows.push(CostRow {
                    number_type: t,
                    n,
                    scheme,
                    one_thread,
                    all_threads,
                    threads,
                });
            }
        }
    }
    rows
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_timed_orbits_stay_bounded_in_every_type() {
        // A diverging orbit would time infinities or huge MPFR exponents, not steps; a
        // component decaying to zero would time subnormals or zeros.
        for scheme in SCHEMES {
            for n in DEGREES {
                let p = scheme_params(scheme, n);
                let mut a = start::<f32>(&p, &());
                let mut b = start::<Mpfr>(&p, &64);
                a.steps(scheme, 10_000);
                b.steps(scheme, 10_000);
                assert!(!a.escaped() && !b.escaped(), "{scheme:?} n={n}");
                assert!((a.x().re.to_f64() - b.x().re.to_f64()).abs() < 1e-5);
                assert!(
                    a.x().im.abs() > 1e-3 && a.x().re.abs() > 1e-3,
                    "{scheme:?} n={n}"
                );
            }
        }
    }
}
