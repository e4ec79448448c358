//! Wall-clock measurement done the way criterion does it, small enough to run inside the
//! binary: warm up, calibrate the work per sample to a time budget, take several samples and
//! report the median with the spread. Criterion itself is a benchmark-harness dependency and
//! cannot be shipped in `jungck bench`; the criterion benches in `benches/` time the same
//! kernels so that the two can be compared.

use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// How long to measure.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// Time spent running the kernel before the first sample (caches, branch predictors,
    /// CPU frequency).
    pub warm_up: Duration,
    /// Target length of one sample.
    pub sample: Duration,
    /// Number of samples (odd, so that the median is one of them).
    pub samples: usize,
}

impl Budget {
    pub const QUICK: Budget = Budget {
        warm_up: Duration::from_millis(2),
        sample: Duration::from_millis(3),
        samples: 3,
    };
    pub const FULL: Budget = Budget {
        warm_up: Duration::from_millis(30),
        sample: Duration::from_millis(30),
        samples: 11,
    };
}

/// Time per unit of work over the samples, in nanoseconds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    pub median: f64,
    pub min: f64,
    pub max: f64,
    pub samples: usize,
    /// Units of work per sample.
    pub units: u64,
}

impl Stats {
    /// From per-unit times of each sample.
    pub fn from_samples(mut ns: Vec<f64>, units: u64) -> Stats {
        assert!(!ns.is_empty(), "at least one sample");
        ns.sort_by(f64::total_cmp);
        let n = ns.len();
        let median = if n % 2 == 1 {
            ns[n / 2]
        } else {
            0.5 * (ns[n / 2 - 1] + ns[n / 2])
        };
        Stats {
            median,
            min: ns[0],
            max: ns[n - 1],
            samples: n,
            units,
        }
    }

    /// `(max − min)/median`: how far apart the samples were.
    pub fn spread(&self) -> f64 {
        (self.max - self.min) / self.median
    }

    pub fn json(&self) -> Value {
        json!({
            "median": self.median,
            "min": self.min,
            "max": self.max,
            "samples": self.samples,
            "units_per_sample": self.units,
        })
    }
}

/// Times `run(k)`, which does `k` units of work, in ns per unit. `k` is calibrated by doubling
/// until one call fills a sample; the calibration runs count as warm-up.
pub fn measure(budget: &Budget, mut run: impl FnMut(u64)) -> Stats {
    let start = Instant::now();
    let mut k = 1u64;
    let mut last;
    loop {
        let t = Instant::now();
        run(k);
        last = t.elapsed();
        if last >= budget.sample / 2 || k >= 1 << 40 {
            break;
        }
        k *= 2;
    }
    // Scale to the sample length from the last (longest) calibration run.
    let per_unit = last.as_secs_f64() / k as f64;
    let units = ((budget.sample.as_secs_f64() / per_unit.max(1e-12)) as u64).clamp(1, 1 << 40);
    while start.elapsed() < budget.warm_up {
        run(units.min(k));
    }
    let ns = (0..budget.samples.max(1))
        .map(|_| {
            let t = Instant::now();
            run(units);
            t.elapsed().as_secs_f64() * 1e9 / units as f64
        })
        .collect();
    Stats::from_samples(ns, units)
}

/// Like [`measure`], but every sample runs `run(k)` on `threads` threads at once: the wall time
/// per unit of the whole machine (`threads` units are done in parallel).
pub fn measure_parallel(budget: &Budget, threads: usize, run: impl Fn(u64) + Sync) -> Stats {
    let threads = threads.max(1);
    let s = measure(budget, |k| {
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| run(k));
            }
        });
    });
    let t = threads as f64;
    Stats {
        median: s.median / t,
        min: s.min / t,
        max: s.max / t,
        ..s
    }
}

/// Times a whole job (a render) `samples` times after one warm-up run, in ns per job; the job's
/// result from the last run is returned.
pub fn measure_job<T>(samples: usize, mut job: impl FnMut() -> T) -> (Stats, T) {
    let mut out = job();
    let ns = (0..samples.max(1))
        .map(|_| {
            let t = Instant::now();
            out = job();
            t.elapsed().as_secs_f64() * 1e9
        })
        .collect();
    (Stats::from_samples(ns, 1), out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_and_spread() {
        let s = Stats::from_samples(vec![3.0, 1.0, 2.0], 5);
        assert_eq!((s.median, s.min, s.max, s.samples), (2.0, 1.0, 3.0, 3));
        assert_eq!(s.spread(), 1.0);
        let e = Stats::from_samples(vec![4.0, 1.0, 2.0, 3.0], 1);
        assert_eq!(e.median, 2.5);
    }

    #[test]
    fn measure_scales_with_the_work() {
        // A spin of a fixed number of dependent operations per unit: the per-unit time must
        // not depend on how many units a sample holds.
        let spin = |k: u64| {
            let mut x = 1u64;
            for i in 0..k * 1000 {
                x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(i));
            }
            std::hint::black_box(x);
        };
        let s = measure(&Budget::QUICK, spin);
        assert!(s.median > 0.0 && s.min <= s.median && s.median <= s.max);
        assert!(s.units >= 1);
        let p = measure_parallel(&Budget::QUICK, 2, spin);
        assert!(p.median > 0.0);
    }
}
