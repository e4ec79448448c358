//! From counts to colours: smooth escape time, palettes, and linear / log / histogram scales.
//! Pure functions of the counts, so a colouring is as deterministic as the counts.

use crate::engine::Counts;
use image::RgbImage;
use rayon::prelude::*;

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Palette {
    /// Deep blue, white, gold, dark brown: the classic escape-time look.
    Classic,
    /// Black, red, orange, yellow, white.
    Fire,
    /// Navy, teal, sea green, pale sand.
    Ocean,
    /// Black to white.
    Grey,
}

impl Palette {
    pub const ALL: [Palette; 4] = [
        Palette::Classic,
        Palette::Fire,
        Palette::Ocean,
        Palette::Grey,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Palette::Classic => "classic",
            Palette::Fire => "fire",
            Palette::Ocean => "ocean",
            Palette::Grey => "grey",
        }
    }

    /// The colours the palette blends between, evenly spaced over one cycle (the first
    /// repeated at the end); the explorer page colours with these same stops.
    pub fn stops(self) -> &'static [[u8; 3]] {
        match self {
            Palette::Classic => &[
                [0, 7, 100],
                [32, 107, 203],
                [237, 255, 255],
                [255, 170, 0],
                [90, 30, 2],
                [0, 7, 100],
            ],
            Palette::Fire => &[
                [0, 0, 0],
                [128, 0, 0],
                [230, 80, 0],
                [255, 200, 40],
                [255, 255, 230],
                [0, 0, 0],
            ],
            Palette::Ocean => &[
                [2, 12, 48],
                [0, 90, 120],
                [40, 170, 140],
                [240, 230, 190],
                [2, 12, 48],
            ],
            Palette::Grey => &[[0, 0, 0], [255, 255, 255], [0, 0, 0]],
        }
    }

    /// The colour at `t` (taken modulo 1: palettes are cyclic).
    pub fn at(self, t: f64) -> [u8; 3] {
        let stops = self.stops();
        let t = t.rem_euclid(1.0) * (stops.len() - 1) as f64;
        let i = (t.floor() as usize).min(stops.len() - 2);
        let f = t - i as f64;
        let mix = |a: u8, b: u8| (f64::from(a) + (f64::from(b) - f64::from(a)) * f).round() as u8;
        let (a, b) = (stops[i], stops[i + 1]);
        [mix(a[0], b[0]), mix(a[1], b[1]), mix(a[2], b[2])]
    }
}

impl std::str::FromStr for Palette {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Palette::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Palette::ALL.iter().map(|p| p.name()).collect();
                format!("must be one of {}", names.join(", "))
            })
    }
}

/// How escape times map onto the palette.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// One palette cycle every `period` iterations.
    Linear,
    /// Cycles in `ln(1 + ν)`: for very high counts near the boundary.
    Log,
    /// Histogram equalisation: equal areas get equal shares of one palette cycle.
    Histogram,
}

impl Scale {
    pub const ALL: [Scale; 3] = [Scale::Linear, Scale::Log, Scale::Histogram];
    pub fn name(self) -> &'static str {
        match self {
            Scale::Linear => "linear",
            Scale::Log => "log",
            Scale::Histogram => "histogram",
        }
    }
}

impl std::str::FromStr for Scale {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Scale::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| "must be one of linear, log, histogram".to_string())
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Colouring {
    pub palette: Palette,
    pub scale: Scale,
    /// Iterations per palette cycle (linear), or cycles per unit of `ln(1+ν)` (log).
    pub period: f64,
    pub interior: [u8; 3],
}

impl Default for Colouring {
    fn default() -> Self {
        Colouring {
            palette: Palette::Classic,
            scale: Scale::Histogram,
            period: 32.0,
            interior: [0, 0, 0],
        }
    }
}

/// The share of a list of whole numbers that are `≤ i`, for any `i`.
///
/// A table indexed by `i` is the fast form, but its length is the largest value (up to
/// `max_iter`, 2^32 − 2), so past [`Cdf::DENSE_MAX`] the distinct values are kept sorted with
/// their cumulative counts instead. Both forms divide the same integer counts, so they give
/// the same `f64` for every `i`.
enum Cdf {
    /// `share[i]` for `i ≤ largest`; 1 beyond.
    Dense(Vec<f64>),
    /// Distinct values ascending, each with the count of values `≤` it, and the total.
    Sparse(Vec<(usize, u64)>, u64),
}

impl Cdf {
    /// Largest value held in the table form.
    const DENSE_MAX: usize = 1 << 22;

    fn new(values: impl Iterator<Item = usize> + Clone) -> Cdf {
        let largest = values.clone().max().unwrap_or(0);
        if largest <= Self::DENSE_MAX {
            Self::dense(values, largest)
        } else {
            Self::sparse(values)
        }
    }

    fn dense(values: impl Iterator<Item = usize>, largest: usize) -> Cdf {
        let mut hist = vec![0u64; largest + 1];
        let mut total = 0u64;
        for v in values {
            hist[v] += 1;
            total += 1;
        }
        let mut acc = 0u64;
        let share = hist
            .iter()
            .map(|h| {
                acc += h;
                acc as f64 / total.max(1) as f64
            })
            .collect();
        Cdf::Dense(share)
    }

    fn sparse(values: impl Iterator<Item = usize>) -> Cdf {
        let mut sorted: Vec<usize> = values.collect();
        sorted.sort_unstable();
        let mut runs: Vec<(usize, u64)> = Vec::new();
        for (i, &v) in sorted.iter().enumerate() {
            match runs.last_mut() {
                Some(last) if last.0 == v => last.1 = i as u64 + 1,
                _ => runs.push((v, i as u64 + 1)),
            }
        }
        Cdf::Sparse(runs, sorted.len() as u64)
    }

    fn at(&self, i: usize) -> f64 {
        match self {
            Cdf::Dense(share) => share.get(i).or(share.last()).copied().unwrap_or(0.0),
            Cdf::Sparse(runs, total) => {
                let k = runs.partition_point(|&(v, _)| v <= i);
                let below = if k == 0 { 0 } else { runs[k - 1].1 };
                below as f64 / (*total).max(1) as f64
            }
        }
    }
}

/// The image of `counts` under `col`.
pub fn colourize(counts: &Counts, col: &Colouring) -> RgbImage {
    // (Per pixel in parallel: serial colouring is a noticeable share of a fast render.)
    let nu: Vec<Option<f64>> = counts
        .counts
        .par_iter()
        .zip(&counts.smooth)
        .map(|(&k, &s)| {
            (k < counts.max_iter).then(|| {
                if s.is_finite() {
                    f64::from(s)
                } else {
                    f64::from(k)
                }
            })
        })
        .collect();
    let map: Box<dyn Fn(f64) -> f64 + Sync> = match col.scale {
        Scale::Linear => {
            let p = col.period.max(1e-9);
            Box::new(move |v| v / p)
        }
        Scale::Log => {
            let p = col.period.max(1e-9);
            Box::new(move |v| (1.0 + v.max(0.0)).ln() * p / 8.0)
        }
        Scale::Histogram => {
            // Cumulative share of escaped pixels with count ≤ k, interpolated in ν.
            let top = counts.max_iter as usize;
            let cdf = Cdf::new(nu.iter().flatten().map(|v| (v.max(0.0) as usize).min(top)));
            Box::new(move |v| {
                let v = v.max(0.0);
                let i = (v as usize).min(top);
                let f = v - i as f64;
                let lo = if i == 0 { 0.0 } else { cdf.at(i - 1) };
                // 0.999 keeps the last colour from wrapping to the first.
                (lo + (cdf.at(i) - lo) * f.clamp(0.0, 1.0)) * 0.999
            })
        }
    };
    let mut img = RgbImage::new(counts.width, counts.height);
    img.par_chunks_mut(3).zip(&nu).for_each(|(px, v)| {
        px.copy_from_slice(&match v {
            Some(v) => col.palette.at(map(*v)),
            None => col.interior,
        });
    });
    img
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palettes_are_cyclic_and_continuous() {
        for p in Palette::ALL {
            assert_eq!(p.at(0.0), p.at(1.0));
            let (a, b) = (p.at(0.3), p.at(0.3001));
            assert!(a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 2));
        }
    }

    #[test]
    fn both_forms_of_the_histogram_give_the_same_shares() {
        let mut x = 12345u64;
        let values: Vec<usize> = (0..5000)
            .map(|_| {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                ((x >> 33) % 700) as usize
            })
            .collect();
        let dense = Cdf::dense(values.iter().copied(), 699);
        let sparse = Cdf::sparse(values.iter().copied());
        for i in 0..800 {
            assert_eq!(dense.at(i).to_bits(), sparse.at(i).to_bits(), "{i}");
        }
        let none = (
            Cdf::dense(std::iter::empty(), 0),
            Cdf::sparse(std::iter::empty()),
        );
        assert_eq!((none.0.at(3), none.1.at(3)), (0.0, 0.0));
    }

    #[test]
    fn a_huge_max_iter_is_coloured_without_a_table_of_that_size() {
        let top = u32::MAX - 1;
        let counts = Counts {
            width: 3,
            height: 1,
            counts: vec![1, top - 5, top],
            smooth: vec![1.5, (top - 5) as f32, f32::NAN],
            de: Vec::new(),
            iterations: 0,
            max_iter: top,
        };
        let img = colourize(&counts, &Colouring::default());
        assert_eq!(img.get_pixel(2, 0).0, [0, 0, 0]);
        assert_ne!(img.get_pixel(0, 0).0, img.get_pixel(1, 0).0);
    }

    #[test]
    fn interior_and_histogram() {
        let counts = Counts {
            width: 3,
            height: 1,
            counts: vec![1, 5, 10],
            smooth: vec![1.5, 5.5, f32::NAN],
            de: Vec::new(),
            iterations: 0,
            max_iter: 10,
        };
        let img = colourize(&counts, &Colouring::default());
        assert_eq!(img.get_pixel(2, 0).0, [0, 0, 0]);
        assert_ne!(img.get_pixel(0, 0).0, img.get_pixel(1, 0).0);
    }
}
