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

    fn stops(self) -> &'static [[u8; 3]] {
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
            let mut hist = vec![0u64; top + 2];
            let mut total = 0u64;
            for v in nu.iter().flatten() {
                hist[(v.max(0.0) as usize).min(top)] += 1;
                total += 1;
            }
            let mut cdf = Vec::with_capacity(hist.len());
            let mut acc = 0u64;
            for h in &hist {
                acc += h;
                cdf.push(acc as f64 / total.max(1) as f64);
            }
            Box::new(move |v| {
                let v = v.max(0.0);
                let i = (v as usize).min(top);
                let f = v - i as f64;
                let lo = if i == 0 { 0.0 } else { cdf[i - 1] };
                // 0.999 keeps the last colour from wrapping to the first.
                (lo + (cdf[i] - lo) * f.clamp(0.0, 1.0)) * 0.999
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
    fn interior_and_histogram() {
        let counts = Counts {
            width: 3,
            height: 1,
            counts: vec![1, 5, 10],
            smooth: vec![1.5, 5.5, f32::NAN],
            iterations: 0,
            max_iter: 10,
        };
        let img = colourize(&counts, &Colouring::default());
        assert_eq!(img.get_pixel(2, 0).0, [0, 0, 0]);
        assert_ne!(img.get_pixel(0, 0).0, img.get_pixel(1, 0).0);
    }
}
