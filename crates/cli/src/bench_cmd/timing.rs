//! Wall-clock measurement that ranks correctly on a host whose speed drifts.
//!
//! A shared machine's speed can halve for seconds to minutes. Timing one row's samples together
//! and the next row's later compares the rows under different host conditions, so the order of
//! two rows can come out of the host rather than of the rows. Here every row is calibrated once
//! (its units per sample), then sampled once per **round**, round after round, the rows visited
//! forwards in even rounds and backwards in odd ones (a drift that is linear over a round cancels
//! between two rounds). Comparisons are made **within a round** — the ratio of two rows' samples
//! taken moments apart — and summarised across rounds as a median with an inter-quartile range.
//!
//! A fixed probe row measures the host's speed a few times in every round; rounds whose slowest
//! probe is far from the median are dropped from every summary and reported.
//!
//! The clock and the work come through [`Clock`] and [`Row`], so a test can replay a drifting
//! host without a real one (see the tests below). Criterion is a benchmark-harness dependency and
//! cannot be shipped in `jungck bench`; the criterion benches in `benches/` time the same kernels
//! for comparisons between builds.

use serde_json::{Value, json};
use std::time::{Duration, Instant};

/// Where time comes from.
pub trait Clock {
    /// Time since an arbitrary origin, never decreasing.
    fn now(&self) -> Duration;
}

/// The real monotonic clock.
pub struct Wall(Instant);

impl Wall {
    pub fn new() -> Wall {
        Wall(Instant::now())
    }
}

impl Clock for Wall {
    fn now(&self) -> Duration {
        self.0.elapsed()
    }
}

/// How long to measure.
#[derive(Clone, Copy, Debug)]
pub struct Budget {
    /// Target length of one sample (the calibration runs before the rounds are the warm-up).
    pub sample: Duration,
    /// Rounds: samples per row.
    pub rounds: usize,
}

impl Budget {
    pub const QUICK: Budget = Budget {
        sample: Duration::from_millis(3),
        rounds: 9,
    };
    pub const FULL: Budget = Budget {
        sample: Duration::from_millis(12),
        rounds: 15,
    };
}

/// A round is dropped when its probe is slower than the probes' median by more than this
/// (relative). The host only ever slows down, so a fast probe drops nothing.
pub const PROBE_TOLERANCE: f64 = 0.25;

/// One timed thing: `run(k)` does `k` units of work, `lanes` of them at once (threads), so one
/// unit of the whole machine costs `wall / (k · lanes)`.
pub struct Row<'a> {
    pub run: Box<dyn FnMut(u64) + 'a>,
    pub lanes: f64,
    /// Calibrate the units per sample to the budget (`false`: one unit per sample, for whole
    /// jobs such as renders; the row is then run once as its warm-up).
    pub calibrate: bool,
    /// Sampled only in the first `rounds` rounds (a slow row can take fewer samples).
    pub rounds: usize,
}

impl<'a> Row<'a> {
    /// A kernel doing `k` units per call, calibrated, sampled every round.
    pub fn kernel(lanes: usize, run: impl FnMut(u64) + 'a) -> Row<'a> {
        Row {
            run: Box::new(run),
            lanes: lanes.max(1) as f64,
            calibrate: true,
            rounds: usize::MAX,
        }
    }

    /// A whole job (one unit per sample) sampled in the first `rounds` rounds.
    pub fn job(rounds: usize, mut run: impl FnMut() + 'a) -> Row<'a> {
        Row {
            run: Box::new(move |k| {
                for _ in 0..k {
                    run();
                }
            }),
            lanes: 1.0,
            calibrate: false,
            rounds,
        }
    }
}

/// How often the probe is sampled in each round; the round's host speed is the slowest of them.
pub const PROBES_PER_ROUND: usize = 4;

/// The order of the samples, `(round, row)`: round after round, the rows forwards then
/// backwards, with the probe (if any) at [`PROBES_PER_ROUND`] evenly spaced places.
pub fn interleaved(rows: usize, rounds: usize, probe: Option<usize>) -> Vec<(usize, usize)> {
    let others: Vec<usize> = (0..rows).filter(|&i| Some(i) != probe).collect();
    let stride = others.len().div_ceil(PROBES_PER_ROUND).max(1);
    let mut order = Vec::new();
    for round in 0..rounds {
        let mut pass = others.clone();
        if round % 2 == 1 {
            pass.reverse();
        }
        for (j, &i) in pass.iter().enumerate() {
            if let Some(p) = probe.filter(|_| j % stride == 0) {
                order.push((round, p));
            }
            order.push((round, i));
        }
        if let Some(p) = probe.filter(|_| pass.is_empty()) {
            order.push((round, p));
        }
    }
    order
}

/// Every row's samples, in ns per unit, by round.
#[derive(Clone, Debug)]
pub struct Timings {
    /// `[row][round]`; `None` where the row was not sampled in that round.
    pub ns: Vec<Vec<Option<f64>>>,
    pub units: Vec<u64>,
    /// The probe row's index, if one was given.
    pub probe: Option<usize>,
    /// Rounds kept (all when no probe or when the probe disagrees with itself too often).
    pub kept: Vec<bool>,
}

/// Calibrates then samples `rows` in the interleaved order.
pub fn measure(
    clock: &dyn Clock,
    budget: &Budget,
    rows: &mut [Row],
    probe: Option<usize>,
) -> Timings {
    let order = interleaved(rows.len(), budget.rounds, probe);
    measure_in_order(clock, budget, rows, probe, &order)
}

/// Calibrates every row, then takes the samples in `order`.
pub fn measure_in_order(
    clock: &dyn Clock,
    budget: &Budget,
    rows: &mut [Row],
    probe: Option<usize>,
    order: &[(usize, usize)],
) -> Timings {
    let units: Vec<u64> = rows
        .iter_mut()
        .map(|r| calibrate(clock, budget, r))
        .collect();
    let mut ns = vec![vec![None; budget.rounds]; rows.len()];
    for &(round, i) in order {
        let row = &mut rows[i];
        if round >= row.rounds.min(budget.rounds) {
            continue;
        }
        let t = clock.now();
        (row.run)(units[i]);
        let dt = clock.now().saturating_sub(t);
        let v = dt.as_secs_f64() * 1e9 / (units[i] as f64 * row.lanes);
        // A row sampled more than once in a round (the probe) keeps its slowest sample.
        let slot: &mut Option<f64> = &mut ns[i][round];
        *slot = Some(slot.map_or(v, |w| w.max(v)));
    }
    let kept = keep(probe.map(|p| &ns[p][..]), budget.rounds);
    Timings {
        ns,
        units,
        probe,
        kept,
    }
}

/// Units per sample: doubled until one call fills half a sample, then scaled to a sample.
fn calibrate(clock: &dyn Clock, budget: &Budget, row: &mut Row) -> u64 {
    if !row.calibrate {
        (row.run)(1);
        return 1;
    }
    let mut time = |k: u64| {
        let t = clock.now();
        (row.run)(k);
        clock.now().saturating_sub(t)
    };
    let mut k = 1u64;
    loop {
        let dt = time(k);
        if dt >= budget.sample / 2 || k >= 1 << 40 {
            // Confirmed by a second run: one call that the host held up (a first wake-up of
            // the threads, a preemption) would otherwise fix a sample at a few units, which
            // then time the call's overhead instead of the work.
            let again = time(k);
            if again >= budget.sample / 4 || k >= 1 << 40 {
                let per_unit = dt.min(again).as_secs_f64() / k as f64;
                let units = budget.sample.as_secs_f64() / per_unit.max(1e-12);
                return (units as u64).clamp(1, 1 << 40);
            }
        }
        k *= 2;
    }
}

/// Rounds whose probe is at most [`PROBE_TOLERANCE`] slower than the probes' median.
fn keep(probe: Option<&[Option<f64>]>, rounds: usize) -> Vec<bool> {
    let all = vec![true; rounds];
    let Some(p) = probe else { return all };
    let values: Vec<f64> = p.iter().flatten().copied().collect();
    let Some(m) = Stats::of(&values).map(|s| s.median) else {
        return all;
    };
    p.iter()
        .map(|v| v.is_some_and(|v| v <= m * (1.0 + PROBE_TOLERANCE)))
        .collect()
}

impl Timings {
    /// Row `i`'s ns per unit over the kept rounds.
    pub fn stats(&self, i: usize) -> Stats {
        self.over_kept(|r| self.ns[i][r])
            .map_or(Stats::EMPTY, |s| Stats {
                units: self.units[i],
                ..s
            })
    }

    /// `row a / row b`, sample by sample within each kept round both were sampled in.
    pub fn ratio(&self, a: usize, b: usize) -> Stats {
        self.over_kept(|r| Some(self.ns[a][r]? / self.ns[b][r]?))
            .unwrap_or(Stats::EMPTY)
    }

    /// The statistics of `value(round)` over the kept rounds where it has one.
    fn over_kept(&self, value: impl Fn(usize) -> Option<f64>) -> Option<Stats> {
        let v: Vec<f64> = (0..self.kept.len())
            .filter(|&r| self.kept[r])
            .filter_map(value)
            .collect();
        Stats::of(&v)
    }

    /// Rounds in all, and rounds dropped for their probe.
    pub fn rounds(&self) -> (usize, usize) {
        (self.kept.len(), self.kept.iter().filter(|k| !**k).count())
    }

    /// The host record: every round's probe and whether it was kept.
    pub fn host_json(&self) -> Value {
        let (rounds, dropped) = self.rounds();
        json!({
            "rounds": rounds,
            "dropped_rounds": dropped,
            "probe_tolerance": PROBE_TOLERANCE,
            "probe_ns_per_unit": self.probe.map(|p| self.ns[p].clone()),
            "kept": self.kept,
        })
    }
}

/// A median with its inter-quartile range and extremes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stats {
    pub median: f64,
    /// First and third quartiles (linear interpolation between order statistics).
    pub q1: f64,
    pub q3: f64,
    pub min: f64,
    pub max: f64,
    pub samples: usize,
    /// Units of work per sample.
    pub units: u64,
}

impl Stats {
    const EMPTY: Stats = Stats {
        median: f64::NAN,
        q1: f64::NAN,
        q3: f64::NAN,
        min: f64::NAN,
        max: f64::NAN,
        samples: 0,
        units: 0,
    };

    /// Of a set of values; `None` when it is empty.
    pub fn of(values: &[f64]) -> Option<Stats> {
        if values.is_empty() {
            return None;
        }
        let mut v = values.to_vec();
        v.sort_by(f64::total_cmp);
        let q = |p: f64| {
            let x = p * (v.len() - 1) as f64;
            let (lo, hi) = (x.floor() as usize, x.ceil() as usize);
            v[lo] + (v[hi] - v[lo]) * (x - lo as f64)
        };
        Some(Stats {
            median: q(0.5),
            q1: q(0.25),
            q3: q(0.75),
            min: v[0],
            max: v[v.len() - 1],
            samples: v.len(),
            units: 1,
        })
    }

    /// The inter-quartile range relative to the median.
    pub fn iqr(&self) -> f64 {
        (self.q3 - self.q1) / self.median
    }

    /// Whether the whole inter-quartile range lies above `x`.
    pub fn above(&self, x: f64) -> bool {
        self.q1 > x
    }

    /// Whether the whole inter-quartile range lies below `x`.
    pub fn below(&self, x: f64) -> bool {
        self.q3 < x
    }

    pub fn json(&self) -> Value {
        json!({
            "median": self.median,
            "q1": self.q1,
            "q3": self.q3,
            "min": self.min,
            "max": self.max,
            "samples": self.samples,
            "units_per_sample": self.units,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;
    use std::rc::Rc;

    #[test]
    fn quartiles_interpolate() {
        let s = Stats::of(&[3.0, 1.0, 2.0, 5.0, 4.0]).unwrap();
        assert_eq!(
            (s.median, s.q1, s.q3, s.min, s.max),
            (3.0, 2.0, 4.0, 1.0, 5.0)
        );
        let e = Stats::of(&[4.0, 1.0, 2.0, 3.0]).unwrap();
        assert_eq!((e.median, e.q1, e.q3), (2.5, 1.75, 3.25));
        assert!(Stats::of(&[]).is_none());
        assert!(s.above(1.9) && !s.above(2.0) && s.below(4.1) && !s.below(4.0));
    }

    #[test]
    fn the_order_visits_every_row_once_per_round() {
        let o = interleaved(3, 2, None);
        assert_eq!(o, [(0, 0), (0, 1), (0, 2), (1, 2), (1, 1), (1, 0)]);
        // With the probe (row 1) four times per round, evenly spaced among the other rows.
        let o = interleaved(9, 2, Some(1));
        let round: Vec<usize> = o.iter().filter(|s| s.0 == 1).map(|s| s.1).collect();
        assert_eq!(round, [1, 8, 7, 1, 6, 5, 1, 4, 3, 1, 2, 0]);
        assert_eq!(o.len(), 24);
    }

    /// A simulated host: virtual time, advanced by each workload by its cost in ns per unit
    /// times the host's slowdown at that moment.
    struct Host {
        t: Rc<Cell<f64>>,
        /// Slowdown × while the virtual time lies in `[from, to)`.
        slow: (f64, f64, f64),
    }

    impl Clock for Rc<Cell<f64>> {
        fn now(&self) -> Duration {
            Duration::from_secs_f64(self.get() * 1e-9)
        }
    }

    impl Host {
        fn row(&self, cost: f64) -> Row<'static> {
            let (t, (from, to, factor)) = (self.t.clone(), self.slow);
            Row::kernel(1, move |k| {
                for _ in 0..k {
                    let now = t.get();
                    let f = if (from..to).contains(&now) {
                        factor
                    } else {
                        1.0
                    };
                    t.set(now + cost * f);
                }
            })
        }
    }

    /// Row 0 is the probe (cost 10 ns); rows 1.. cost 10, 12, …, 20 ns per unit: each row is
    /// dearer than the one before by less than the host's slowdown.
    const COSTS: [f64; 7] = [10.0, 10.0, 12.0, 14.0, 16.0, 18.0, 20.0];

    fn run(
        order: &dyn Fn(usize, usize, Option<usize>) -> Vec<(usize, usize)>,
        slow: bool,
    ) -> (Timings, f64) {
        let budget = Budget {
            sample: Duration::from_micros(100),
            rounds: 9,
        };
        // The run's length without a slowdown places the slow third in the middle of it.
        let total = if slow { run(order, false).1 } else { 0.0 };
        let host = Host {
            t: Rc::new(Cell::new(0.0)),
            slow: (total / 3.0, 2.0 * total / 3.0, 2.0),
        };
        let mut rows: Vec<Row> = COSTS.iter().map(|&c| host.row(c)).collect();
        let order = order(rows.len(), budget.rounds, Some(0));
        let t = measure_in_order(&host.t, &budget, &mut rows, Some(0), &order);
        (t, host.t.get())
    }

    /// The order the rows were timed in before rounds: all of one row's samples, then the next.
    fn row_by_row(rows: usize, rounds: usize, _probe: Option<usize>) -> Vec<(usize, usize)> {
        (0..rows)
            .flat_map(|i| (0..rounds).map(move |r| (r, i)))
            .collect()
    }

    fn ranked(t: &Timings) -> bool {
        (2..COSTS.len()).all(|i| t.stats(i).median > t.stats(i - 1).median)
    }

    #[test]
    fn rounds_rank_known_costs_on_a_host_that_slows_down_and_recovers() {
        let (t, _) = run(&interleaved, true);
        assert!(
            ranked(&t),
            "{:?}",
            (1..7).map(|i| t.stats(i).median).collect::<Vec<_>>()
        );
        for (i, &c) in COSTS.iter().enumerate().skip(1) {
            // Medians of the kept rounds are the undisturbed costs; ratios within a round are
            // exact in every round the slowdown covers whole.
            let s = t.stats(i);
            assert!((s.median / c - 1.0).abs() < 0.02, "row {i}: {s:?}");
            let r = t.ratio(i, 1);
            assert!(
                (r.median / (c / COSTS[1]) - 1.0).abs() < 1e-6,
                "row {i}: {r:?}"
            );
        }
        // The probe saw the slow rounds, and they were dropped and counted.
        let (rounds, dropped) = t.rounds();
        assert_eq!(rounds, 9);
        assert!((2..=4).contains(&dropped), "{dropped} rounds dropped");
    }

    #[test]
    fn one_row_at_a_time_ranks_them_wrong_on_the_same_host() {
        // The same workloads and slowdown, timed the old way: the middle rows are measured
        // while the host is slow, and no probe round can tell.
        let (t, _) = run(&row_by_row, true);
        assert!(!ranked(&t));
        assert_eq!(t.rounds().1, 0);
        // Without a slowdown either order ranks them.
        assert!(ranked(&run(&row_by_row, false).0));
        assert!(ranked(&run(&interleaved, false).0));
    }

    #[test]
    fn a_held_up_first_call_does_not_fix_the_sample_size() {
        // The first call of a kernel costing 1 ns per unit takes 10 ms (a wake-up): the
        // units per sample must still fill a sample with work.
        let t = Rc::new(Cell::new(0.0));
        let (c, first) = (t.clone(), Cell::new(true));
        let mut rows = vec![Row::kernel(1, move |k| {
            let hold = if first.replace(false) { 1e7 } else { 0.0 };
            c.set(c.get() + hold + k as f64);
        })];
        let budget = Budget {
            sample: Duration::from_millis(2),
            rounds: 3,
        };
        let m = measure(&t, &budget, &mut rows, None);
        let units = m.units[0] as f64;
        assert!((units / 2e6 - 1.0).abs() < 0.01, "{units} units per sample");
        assert!((m.stats(0).median - 1.0).abs() < 1e-9);
    }

    #[test]
    fn jobs_are_warmed_up_once_and_sampled_in_their_rounds() {
        let calls = Rc::new(Cell::new(0));
        let c = calls.clone();
        let mut rows = vec![Row::job(2, move || c.set(c.get() + 1))];
        let t = measure(&Wall::new(), &Budget::QUICK, &mut rows, None);
        drop(rows);
        assert_eq!(calls.get(), 3);
        assert_eq!(t.stats(0).samples, 2);
        assert_eq!(t.rounds(), (Budget::QUICK.rounds, 0));
    }

    #[test]
    fn a_real_kernel_scales_with_the_work() {
        // A spin of a fixed number of dependent operations per unit: the per-unit time must
        // not depend on how many units a sample holds.
        let spin = |k: u64| {
            let mut x = 1u64;
            for i in 0..k * 1000 {
                x = std::hint::black_box(x.wrapping_mul(6364136223846793005).wrapping_add(i));
            }
            std::hint::black_box(x);
        };
        let mut rows = vec![Row::kernel(1, spin)];
        let t = measure(&Wall::new(), &Budget::QUICK, &mut rows, None);
        let s = t.stats(0);
        assert!(s.median > 0.0 && s.min <= s.q1 && s.q1 <= s.median && s.median <= s.q3);
        assert!(s.units >= 1 && s.samples == Budget::QUICK.rounds);
    }
}
