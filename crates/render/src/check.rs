//! A finished image checked against direct MPFR on a sample of its pixels.
//!
//! Direct per-pixel MPFR is the arbiter of every engine, but a whole deep view in MPFR takes
//! hours (1e50 at 1280×720: about 18 core-hours). A uniform sample of a few hundred pixels
//! takes seconds to minutes and estimates the share of pixels an engine gets wrong, with the
//! pixel mapping, precision and escape test of the render itself (an `mpfr` [`Renderer`]), so a
//! disagreement is the engine's and not the check's. The sample is a fixed function of the
//! image's size and the sample's, so the same pixels are checked for every engine and run.

use crate::deep::{DeepError, DeepOptions, Engine};
use crate::engine::Counts;
use crate::renderer::{RenderOptions, Renderer};
use crate::view::RenderSpec;
use rayon::prelude::*;
use std::collections::BTreeSet;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

/// A sampled pixel whose count differs from direct MPFR.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Disagreement {
    pub row: u32,
    pub col: u32,
    /// The image's count.
    pub count: u32,
    /// Direct MPFR's count.
    pub mpfr: u32,
}

/// The outcome of [`check_against_mpfr`].
#[derive(Clone, Debug, PartialEq)]
pub struct MpfrCheck {
    pub sampled: usize,
    /// The MPFR precision of the check (the render's, unless `--precision` differs).
    pub bits: u32,
    /// Row-major.
    pub disagreements: Vec<Disagreement>,
}

impl MpfrCheck {
    pub fn agreeing(&self) -> usize {
        self.sampled - self.disagreements.len()
    }

    /// The share of sampled pixels that agree, in percent.
    pub fn percent(&self) -> f64 {
        if self.sampled == 0 {
            100.0
        } else {
            100.0 * self.agreeing() as f64 / self.sampled as f64
        }
    }
}

/// `n` distinct pixels `(row, col)` of a `width × height` image (all of them if it has fewer),
/// uniformly at random from a fixed seed, in row-major order.
///
/// Floyd's algorithm draws exactly `n` indices with no rejection loop, and splitmix64 makes the
/// choice identical on every platform; the modulo bias at 2^64 is far below anything a sample
/// of pixels could show.
pub fn sample_pixels(width: u32, height: u32, n: usize) -> Vec<(u32, u32)> {
    let total = u64::from(width) * u64::from(height);
    let n = (n as u64).min(total);
    let mut state = 0x6a75_6e67_636b_u64 ^ total.rotate_left(17) ^ n;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut chosen = BTreeSet::new();
    for j in total - n..total {
        let t = next() % (j + 1);
        if !chosen.insert(t) {
            chosen.insert(j);
        }
    }
    let w = u64::from(width);
    chosen
        .into_iter()
        .map(|i| ((i / w) as u32, (i % w) as u32))
        .collect()
}

/// Callbacks of a running check.
#[derive(Default)]
pub struct CheckControl<'a> {
    /// Raised: the check stops after the pixels in progress and returns `Ok(None)`.
    pub cancel: Option<&'a AtomicBool>,
    /// Called with the number of pixels done after each one.
    pub after_pixel: Option<&'a (dyn Fn(usize) + Sync)>,
}

/// Recomputes `n` sampled pixels of `counts` (a render of `spec`) in direct MPFR at the
/// precision the view needs (or `precision`) and lists the ones that differ. `Ok(None)` when
/// cancelled.
pub fn check_against_mpfr(
    spec: &RenderSpec,
    precision: Option<u32>,
    counts: &Counts,
    n: usize,
    memory_limit: u64,
    ctl: &CheckControl,
) -> Result<Option<MpfrCheck>, DeepError> {
    let (w, h) = (spec.view.width, spec.view.height);
    assert_eq!(
        (counts.width, counts.height),
        (w, h),
        "the counts are a render of this view"
    );
    let opts = RenderOptions {
        engine: Engine::Mpfr,
        deep: DeepOptions {
            precision,
            ..DeepOptions::default()
        },
        memory_limit,
        ..RenderOptions::default()
    };
    let prep = Renderer::new(spec, &opts, ctl.cancel)?;
    let pixels = sample_pixels(w, h, n);
    let cancelled = || ctl.cancel.is_some_and(|c| c.load(Ordering::Relaxed));
    let done = AtomicUsize::new(0);
    let mpfr: Vec<Option<u32>> = pixels
        .par_iter()
        .map(|&(row, col)| {
            if cancelled() {
                return None;
            }
            let k = prep.mpfr_count(row, col).expect("a deep engine");
            let d = done.fetch_add(1, Ordering::Relaxed) + 1;
            if let Some(f) = ctl.after_pixel {
                f(d);
            }
            Some(k)
        })
        .collect();
    if cancelled() {
        return Ok(None);
    }
    let disagreements = pixels
        .iter()
        .zip(mpfr)
        .filter_map(|(&(row, col), m)| {
            let m = m.expect("not cancelled");
            let count = counts.counts[row as usize * w as usize + col as usize];
            (count != m).then_some(Disagreement {
                row,
                col,
                count,
                mpfr: m,
            })
        })
        .collect();
    Ok(Some(MpfrCheck {
        sampled: pixels.len(),
        bits: prep.bits().expect("a deep engine"),
        disagreements,
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_distinct_in_range_and_repeatable() {
        let s = sample_pixels(37, 11, 100);
        assert_eq!(s.len(), 100);
        assert!(s.iter().all(|&(r, c)| r < 11 && c < 37));
        assert!(s.windows(2).all(|p| p[0] < p[1]), "sorted and distinct");
        assert_eq!(s, sample_pixels(37, 11, 100));
        assert_ne!(s, sample_pixels(37, 11, 101)[..100]);
    }

    #[test]
    fn a_sample_larger_than_the_image_is_the_whole_image() {
        let s = sample_pixels(5, 3, 1000);
        let all: Vec<_> = (0..3).flat_map(|r| (0..5).map(move |c| (r, c))).collect();
        assert_eq!(s, all);
        assert!(sample_pixels(5, 3, 0).is_empty());
    }

    #[test]
    fn samples_spread_over_the_image() {
        // Each quarter of a 64×64 image holds a quarter of 2 000 samples, within 4 sigma.
        let s = sample_pixels(64, 64, 2000);
        for (rq, cq) in [(0, 0), (0, 1), (1, 0), (1, 1)] {
            let k = s
                .iter()
                .filter(|&&(r, c)| r / 32 == rq && c / 32 == cq)
                .count();
            assert!((500i64 - k as i64).abs() < 80, "quarter ({rq}, {cq}): {k}");
        }
    }
}
