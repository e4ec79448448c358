//! The cost of one scheme step in each number type: the one generic `Machine` of `core`,
//! monomorphised per type and scheme, stepping the orbit of the paper's Table 1 start at
//! `c = 0.1+0.1i`.
//!
//! That orbit converges to an attracting fixed point off the real axis, so the operands keep
//! their size and the timing does not drift: no overflow, MPFR mantissas stay full, and no
//! component decays towards zero. (With the paper's real `c = 0.1` the imaginary part does,
//! through the subnormals, which made f32 look 4× slower than f64 on short runs.)

use super::timing::{Budget, Row, Stats, Timings, Wall, measure};
use jungck_core::complex::Cx;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::real::Real;
use jungck_core::scheme::{Machine, Scheme, WithScheme, dispatch};
use jungck_core::{Fx, SchemeKind, SchemeParams};
use jungck_mpfr::Mpfr;
use std::hint::black_box;
use std::sync::atomic::{AtomicU64, Ordering};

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
    /// One-thread cost over f64's (same scheme and n), round by round.
    pub times_f64: Stats,
    /// One-thread time over all-threads time per step, round by round.
    pub speedup: Stats,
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

/// The probe: four independent chains of 64×64→128-bit products, whose cost never changes.
/// Like GMP's inner loops it keeps the multiplier busy, and on the shared VMs this project is
/// measured on it slows down with MPFR (up to 2× for seconds) where a latency-bound `f64`
/// chain keeps its speed; run on every thread at once, it sees a slow core whichever it is.
fn probe(k: u64) {
    let mut x = [1u64, 2, 3, 4];
    for _ in 0..k * 16 {
        for v in &mut x {
            let p = u128::from(*v) * 0x9e37_79b9_7f4a_7c15;
            *v = p as u64 ^ (p >> 64) as u64;
        }
    }
    black_box(x);
}

/// Steps `k` times from `m0`.
fn steps<S: Scheme, R: Real>(m0: &Machine<R>, k: u64) {
    let mut m = m0.clone();
    for _ in 0..k {
        m.step::<S>();
    }
    black_box(m.x());
}

/// Runs `k` units per thread of `pool`, handed out in chunks to whichever thread is free, as a
/// render hands out pixels: a thread slowed by the host does less of the work instead of
/// holding the others up, so the time is the machine's throughput.
fn shared(pool: &rayon::ThreadPool, k: u64, run: impl Fn(u64) + Sync) {
    let threads = pool.current_num_threads() as u64;
    let total = k * threads;
    let chunk = (k / 32).max(1);
    let next = AtomicU64::new(0);
    pool.broadcast(|_| {
        loop {
            let start = next.fetch_add(chunk, Ordering::Relaxed);
            if start >= total {
                break;
            }
            run(chunk.min(total - start));
        }
    });
}

/// The one-thread and all-threads rows of one machine.
struct Rows<'a, R: Real> {
    m0: Machine<R>,
    pool: &'a rayon::ThreadPool,
}

impl<'a, R: Real> WithScheme for Rows<'a, R> {
    type Output = [Row<'a>; 2];
    fn run<S: Scheme>(self) -> [Row<'a>; 2] {
        let (m1, pool) = (self.m0.clone(), self.pool);
        let m = self.m0;
        [
            Row::kernel(1, move |k| steps::<S, R>(&m1, k)),
            Row::kernel(pool.current_num_threads(), move |k| {
                shared(pool, k, |chunk| steps::<S, R>(&m, chunk))
            }),
        ]
    }
}

fn rows<'a, R: Real>(p: &SchemeParams, ctx: R::Ctx, pool: &'a rayon::ThreadPool) -> [Row<'a>; 2] {
    let m0 = start::<R>(p, &ctx);
    dispatch(p.kind, Rows { m0, pool })
}

/// The measured cost rows and the rounds they were sampled in.
pub struct Cost {
    pub rows: Vec<CostRow>,
    /// Each MPFR precision's one-thread cost over the next lower one's, round by round.
    pub precision_steps: Vec<PrecisionStep>,
    pub timings: Timings,
}

/// How much dearer a step is at `bits` than at `from_bits` (same scheme and n).
#[derive(Clone, Debug)]
pub struct PrecisionStep {
    pub scheme: SchemeKind,
    pub n: u32,
    pub from_bits: u32,
    pub bits: u32,
    pub ratio: Stats,
}

impl PrecisionStep {
    /// `scheme n=N from→to`, as the report names a step.
    pub fn label(&self) -> String {
        format!(
            "{} n={} {}→{}",
            self.scheme.name(),
            self.n,
            self.from_bits,
            self.bits
        )
    }
}

/// Measures every type × degree × scheme on one thread and on `threads`, every row once per
/// round; `progress` is told what is being done.
pub fn iteration_cost(
    budget: &Budget,
    threads: usize,
    mut progress: impl FnMut(&str),
) -> anyhow::Result<Cost> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads.max(1))
        .build()?;
    let mut cases = Vec::new();
    let mut timed = vec![Row::kernel(pool.current_num_threads(), |k| {
        pool.broadcast(|_| probe(k));
    })];
    for t in NumberType::all() {
        for scheme in SCHEMES {
            for n in DEGREES {
                let p = scheme_params(scheme, n);
                timed.extend(match t {
                    NumberType::F32 => rows::<f32>(&p, (), &pool),
                    NumberType::F64 => rows::<f64>(&p, (), &pool),
                    NumberType::Fx => rows::<Fx>(&p, (), &pool),
                    NumberType::Mpfr(b) => rows::<Mpfr>(&p, b, &pool),
                });
                cases.push((t, scheme, n));
            }
        }
    }
    progress(&format!(
        "iteration cost: {} rows, {} rounds",
        timed.len(),
        budget.rounds
    ));
    let timings = measure(&Wall::new(), budget, &mut timed, Some(PROBE));
    drop(timed);
    let case = |t: NumberType, scheme, n| {
        cases
            .iter()
            .position(|&c| c == (t, scheme, n))
            .expect("every type, scheme and degree is measured")
    };
    let rows = cases
        .iter()
        .enumerate()
        .map(|(i, &(number_type, scheme, n))| {
            let (one, all) = (one_thread_row(i), one_thread_row(i) + 1);
            CostRow {
                number_type,
                n,
                scheme,
                one_thread: timings.stats(one),
                all_threads: timings.stats(all),
                times_f64: timings.ratio(one, one_thread_row(case(NumberType::F64, scheme, n))),
                speedup: timings.ratio(one, all),
                threads: pool.current_num_threads(),
            }
        })
        .collect();
    let mut precision_steps = Vec::new();
    for scheme in SCHEMES {
        for n in DEGREES {
            for w in MPFR_BITS.windows(2) {
                let row = |b| one_thread_row(case(NumberType::Mpfr(b), scheme, n));
                precision_steps.push(PrecisionStep {
                    scheme,
                    n,
                    from_bits: w[0],
                    bits: w[1],
                    ratio: timings.ratio(row(w[1]), row(w[0])),
                });
            }
        }
    }
    Ok(Cost {
        rows,
        precision_steps,
        timings,
    })
}

/// The probe's row index among the timed rows.
const PROBE: usize = 0;

/// The timed row of case `i` on one thread (the all-threads row follows it).
fn one_thread_row(i: usize) -> usize {
    1 + 2 * i
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shared_work_is_done_exactly_once() {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(3)
            .build()
            .unwrap();
        let done = AtomicU64::new(0);
        shared(&pool, 1000, |c| {
            done.fetch_add(c, Ordering::Relaxed);
        });
        assert_eq!(done.into_inner(), 3000);
    }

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
