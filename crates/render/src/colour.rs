//! From counts to colours: palettes (cyclic gradients, from files or built in), the scales that
//! map escape times onto them, distance-estimate and slope shading, and the average of several
//! samples per pixel in linear light. Pure functions of the counts, so a colouring is as
//! deterministic as the counts.
//!
//! A palette file is a small TOML gradient (the built-ins are such files, in `palettes/`):
//!
//! ```toml
//! name = "classic"
//! interpolate = "oklab"          # or "srgb"
//! stops = [[0.0, "#000764"], [0.2, "#206bcb"], [0.4, "#edffff"], [0.6, "#ffaa00"], [0.8, "#5a1e02"]]
//! ```
//!
//! Positions are in `[0, 1)` and increase; after the last stop the gradient returns to the
//! first (palettes are cyclic). Between stops colours are interpolated in Oklab, the
//! perceptually uniform space (`palette` crate), unless the file asks for sRGB.

use crate::engine::Counts;
use image::RgbImage;
use palette::{IntoColor, LinSrgb, Mix, Oklab, Srgb};
use rayon::prelude::*;

/// Entries of a palette's table over one cycle: adjacent entries differ by far less than one
/// 8-bit step for any gradient with fewer than a few hundred stops.
const TABLE: usize = 4096;

/// A cyclic colour gradient (see the module doc).
#[derive(Clone, Debug)]
pub struct Palette {
    name: String,
    stops: Vec<(f64, [u8; 3])>,
    oklab: bool,
    /// One cycle in linear light, `TABLE` entries.
    table: Vec<[f32; 3]>,
}

impl PartialEq for Palette {
    fn eq(&self, other: &Self) -> bool {
        (&self.name, &self.stops, self.oklab) == (&other.name, &other.stops, other.oklab)
    }
}

/// The built-in palettes, as palette files.
const BUILT_IN: [(&str, &str); 4] = [
    ("classic", include_str!("../palettes/classic.toml")),
    ("fire", include_str!("../palettes/fire.toml")),
    ("ocean", include_str!("../palettes/ocean.toml")),
    ("grey", include_str!("../palettes/grey.toml")),
];

#[derive(serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct PaletteFile {
    name: Option<String>,
    interpolate: Option<String>,
    stops: Vec<(f64, String)>,
}

fn hex_colour(s: &str) -> Option<[u8; 3]> {
    let h = s.strip_prefix('#')?;
    if h.len() != 6 || !h.bytes().all(|b| b.is_ascii_hexdigit()) {
        return None;
    }
    let v = u32::from_str_radix(h, 16).ok()?;
    Some([(v >> 16) as u8, (v >> 8) as u8, v as u8])
}

impl Palette {
    /// Names of the built-in palettes.
    pub const NAMES: [&'static str; 4] = ["classic", "fire", "ocean", "grey"];

    /// A built-in palette by name.
    pub fn built_in(name: &str) -> Option<Palette> {
        let (_, text) = BUILT_IN.iter().find(|(n, _)| *n == name)?;
        Some(Palette::from_toml(text, name).expect("the built-in palettes are valid"))
    }

    /// The default palette.
    pub fn classic() -> Palette {
        Palette::built_in("classic").expect("classic is built in")
    }

    /// A palette from the text of a palette file; `fallback_name` names it when the file does
    /// not. The error says what to change.
    pub fn from_toml(text: &str, fallback_name: &str) -> Result<Palette, String> {
        let f: PaletteFile = toml::from_str(text)
            .map_err(|e| format!("is not a palette file ({})", e.message().trim()))?;
        let oklab = match f.interpolate.as_deref() {
            None | Some("oklab") => true,
            Some("srgb") => false,
            Some(other) => {
                return Err(format!(
                    "interpolate = {other:?}: must be \"oklab\" or \"srgb\""
                ));
            }
        };
        let mut stops = Vec::with_capacity(f.stops.len());
        for (at, colour) in &f.stops {
            let c = hex_colour(colour).ok_or_else(|| {
                format!("stop colour {colour:?} must be sRGB hex, #rrggbb (e.g. \"#ffaa00\")")
            })?;
            stops.push((*at, c));
        }
        Palette::new(
            f.name.unwrap_or_else(|| fallback_name.to_string()),
            stops,
            oklab,
        )
    }

    /// A palette from its stops (positions in `[0, 1)`, increasing; at least two).
    pub fn new(name: String, stops: Vec<(f64, [u8; 3])>, oklab: bool) -> Result<Palette, String> {
        if stops.len() < 2 {
            return Err(format!(
                "has {} colour stop{}: a gradient needs at least two",
                stops.len(),
                if stops.len() == 1 { "" } else { "s" }
            ));
        }
        for w in stops.windows(2) {
            if w[0].0.partial_cmp(&w[1].0) != Some(std::cmp::Ordering::Less) {
                return Err(format!(
                    "stop positions must increase: {} is followed by {}",
                    w[0].0, w[1].0
                ));
            }
        }
        let (first, last) = (stops[0].0, stops[stops.len() - 1].0);
        if !(0.0..1.0).contains(&first) || !(0.0..1.0).contains(&last) {
            return Err(format!(
                "stop positions must lie in [0, 1) (the cycle closes at 1); found {first} to {last}"
            ));
        }
        let mut p = Palette {
            name,
            stops,
            oklab,
            table: Vec::new(),
        };
        p.table = (0..TABLE)
            .map(|i| p.interpolate(i as f64 / TABLE as f64))
            .collect();
        Ok(p)
    }

    pub fn name(&self) -> &str {
        &self.name
    }

    /// Whether it is the built-in palette of its name.
    pub fn is_built_in(&self) -> bool {
        Palette::built_in(&self.name).is_some_and(|b| b == *self)
    }

    /// The stops as one line, `at #rrggbb, …` (`srgb:` first for sRGB interpolation): how
    /// parameter files store a palette that is not built in ([`Palette::from_line`]).
    pub fn to_line(&self) -> String {
        let stops: Vec<String> = self
            .stops
            .iter()
            .map(|(at, c)| format!("{at} #{:02x}{:02x}{:02x}", c[0], c[1], c[2]))
            .collect();
        format!(
            "{}{}",
            if self.oklab { "" } else { "srgb: " },
            stops.join(", ")
        )
    }

    /// The palette of [`Palette::to_line`].
    pub fn from_line(name: &str, line: &str) -> Result<Palette, String> {
        let (oklab, rest) = match line.trim().strip_prefix("srgb:") {
            Some(r) => (false, r),
            None => (true, line),
        };
        let mut stops = Vec::new();
        for part in rest.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let bad =
                || format!("stop {part:?} must be a position and #rrggbb, e.g. \"0.5 #ffaa00\"");
            let (at, c) = part.split_once(' ').ok_or_else(bad)?;
            let at: f64 = at.trim().parse().map_err(|_| bad())?;
            stops.push((at, hex_colour(c.trim()).ok_or_else(bad)?));
        }
        Palette::new(name.to_string(), stops, oklab)
    }

    /// The gradient at `t ∈ [0, 1)` in linear light, between its stops (the last one returning
    /// to the first at 1).
    fn interpolate(&self, t: f64) -> [f32; 3] {
        let n = self.stops.len();
        let i = self.stops.partition_point(|s| s.0 <= t);
        let (a, b) = if i == 0 {
            (self.stops[n - 1], self.stops[0])
        } else {
            (self.stops[i - 1], self.stops[i % n])
        };
        let (ta, mut tb) = (a.0, b.0);
        if tb <= ta {
            tb += 1.0;
        }
        let mut u = t;
        if u < ta {
            u += 1.0;
        }
        let f = ((u - ta) / (tb - ta)).clamp(0.0, 1.0) as f32;
        let lin = |c: [u8; 3]| -> LinSrgb<f32> { Srgb::new(c[0], c[1], c[2]).into_linear() };
        let v: LinSrgb<f32> = if self.oklab {
            let (la, lb): (Oklab<f32>, Oklab<f32>) = (lin(a.1).into_color(), lin(b.1).into_color());
            la.mix(lb, f).into_color()
        } else {
            // Between the encoded values, as the gradient's stops are written.
            let (ea, eb) = (
                Srgb::new(a.1[0], a.1[1], a.1[2]).into_format::<f32>(),
                Srgb::new(b.1[0], b.1[1], b.1[2]).into_format::<f32>(),
            );
            ea.mix(eb, f).into_linear()
        };
        [v.red, v.green, v.blue]
    }

    /// The colour at `t` (taken modulo 1) in linear light.
    pub fn linear_at(&self, t: f64) -> [f32; 3] {
        let i = (t.rem_euclid(1.0) * TABLE as f64).round() as usize;
        self.table[i % TABLE]
    }

    /// The colour at `t` (taken modulo 1), sRGB.
    pub fn at(&self, t: f64) -> [u8; 3] {
        encode(self.linear_at(t))
    }

    /// `n` colours evenly spaced over one cycle, the first repeated at the end (the explorer
    /// page interpolates between them).
    pub fn samples(&self, n: usize) -> Vec<[u8; 3]> {
        (0..=n).map(|i| self.at(i as f64 / n as f64)).collect()
    }
}

/// Linear light to 8-bit sRGB.
pub fn encode(c: [f32; 3]) -> [u8; 3] {
    let s: Srgb<u8> = LinSrgb::new(c[0], c[1], c[2]).into_encoding();
    [s.red, s.green, s.blue]
}

/// 8-bit sRGB to linear light.
pub fn decode(c: [u8; 3]) -> [f32; 3] {
    let l: LinSrgb<f32> = Srgb::new(c[0], c[1], c[2]).into_linear();
    [l.red, l.green, l.blue]
}

/// How escape times map onto the palette.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scale {
    /// Cycles in `ln(1 + ν − ν₀)` from the view's smallest escape time `ν₀`, as many over the
    /// view's range as its distribution calls for ([`auto_cycles`]): bands and filaments at
    /// any depth without options (the default).
    Auto,
    /// One palette cycle every `period` iterations.
    Linear,
    /// Cycles in `ln(1 + ν)`: for very high counts near the boundary.
    Log,
    /// Histogram equalisation: equal areas get equal shares of one palette cycle.
    Histogram,
}

impl Scale {
    pub const ALL: [Scale; 4] = [Scale::Auto, Scale::Linear, Scale::Log, Scale::Histogram];
    pub fn name(self) -> &'static str {
        match self {
            Scale::Auto => "auto",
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
            .ok_or_else(|| "must be one of auto, linear, log, histogram".to_string())
    }
}

/// What the palette's colour is shaded by.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Shading {
    /// The counts' colour alone.
    Counts,
    /// Darkened towards the set by the distance estimate in pixels: filaments thinner than a
    /// pixel show as lines.
    De,
    /// Relief lighting of the surface whose height falls with the distance estimate, lit from
    /// [`Colouring::light_angle`] with [`Colouring::light_strength`].
    Slope,
}

impl Shading {
    pub const ALL: [Shading; 3] = [Shading::Counts, Shading::De, Shading::Slope];
    pub fn name(self) -> &'static str {
        match self {
            Shading::Counts => "counts",
            Shading::De => "de",
            Shading::Slope => "slope",
        }
    }
    /// Whether it needs distance estimates.
    pub fn needs_de(self) -> bool {
        self != Shading::Counts
    }
}

impl std::str::FromStr for Shading {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Shading::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| "must be one of counts, de, slope".to_string())
    }
}

#[derive(Clone, Debug, PartialEq)]
pub struct Colouring {
    pub palette: Palette,
    pub scale: Scale,
    /// Iterations per palette cycle (linear), cycles per 8 units of `ln(1+ν)` (log), or a
    /// factor on the automatic number of cycles (auto: 1 is the automatic choice).
    pub period: f64,
    pub interior: [u8; 3],
    pub shading: Shading,
    /// Direction the light comes from, degrees counter-clockwise from the image's right.
    pub light_angle: f64,
    /// How strongly slopes are lit and shaded (1: a slope of one pixel per pixel at 45°).
    pub light_strength: f64,
}

impl Default for Colouring {
    fn default() -> Self {
        Colouring {
            palette: Palette::classic(),
            scale: Scale::Auto,
            period: 1.0,
            interior: [0, 0, 0],
            shading: Shading::Counts,
            light_angle: 45.0,
            light_strength: 1.0,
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

/// Palette cycles over the `auto` scale's range: `ln(1 + ν − ν₀)` up to its 98th percentile
/// over the escaped pixels spans this many cycles, from 2 for a view whose escape times lie
/// within one octave of each other to 12 for a view that spans many. The percentile rather
/// than the maximum, so that a few slow pixels near the set do not thin the bands of the rest.
pub fn auto_cycles(span: f64) -> f64 {
    (2.0 + 2.0 * span).clamp(2.0, 12.0)
}

/// The map from escape time `ν` to palette position of a colouring, fixed by one image (the
/// pixel-centre samples), so that every sample of a pixel and every frame coloured with it
/// agree.
pub struct Colourer<'a> {
    col: &'a Colouring,
    map: Box<dyn Fn(f64) -> f64 + Sync + 'a>,
    light: [f64; 3],
}

/// `ν` of a pixel: its smooth value, or its count where that is not finite; `None` inside.
fn escape_time(k: u32, s: f32, max_iter: u32) -> Option<f64> {
    (k < max_iter).then(|| {
        if s.is_finite() {
            f64::from(s)
        } else {
            f64::from(k)
        }
    })
}

impl<'a> Colourer<'a> {
    pub fn new(counts: &Counts, col: &'a Colouring) -> Colourer<'a> {
        let nu = || {
            counts
                .counts
                .iter()
                .zip(&counts.smooth)
                .filter_map(|(&k, &s)| escape_time(k, s, counts.max_iter))
        };
        let map: Box<dyn Fn(f64) -> f64 + Sync> = match col.scale {
            Scale::Auto => {
                let lo = nu().fold(f64::INFINITY, f64::min);
                let lo = if lo.is_finite() { lo.max(0.0) } else { 0.0 };
                let mut u: Vec<f64> = nu().map(|v| (1.0 + (v - lo).max(0.0)).ln()).collect();
                let span = if u.is_empty() {
                    1.0
                } else {
                    let i = ((u.len() - 1) as f64 * 0.98) as usize;
                    *u.select_nth_unstable_by(i, f64::total_cmp).1
                };
                let span = span.max(1e-9);
                let k = auto_cycles(span) * col.period.max(1e-9) / span;
                Box::new(move |v| (1.0 + (v - lo).max(0.0)).ln() * k)
            }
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
                let cdf = Cdf::new(nu().map(|v| (v.max(0.0) as usize).min(top)));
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
        // Light from `angle` at 45° elevation, in the plane's orientation.
        let a = col.light_angle.to_radians();
        let e = std::f64::consts::FRAC_1_SQRT_2;
        Colourer {
            col,
            map,
            light: [a.cos() * e, a.sin() * e, e],
        }
    }

    /// One sample's colour in linear light: count `k`, smooth value `s`, distance estimate
    /// `de` (pixel units, plane orientation; ignored without shading).
    pub fn linear(&self, k: u32, s: f32, max_iter: u32, de: [f32; 2]) -> [f32; 3] {
        let Some(v) = escape_time(k, s, max_iter) else {
            return decode(self.col.interior);
        };
        let c = self.col.palette.linear_at((self.map)(v));
        let f = match self.col.shading {
            Shading::Counts => return c,
            Shading::De => de_shade(de),
            Shading::Slope => self.slope_shade(de),
        };
        c.map(|x| (x * f).clamp(0.0, 1.0))
    }

    /// Relief lighting: the surface `h = −s·ln d` (higher towards the set) has the gradient
    /// `−s·u/d` along the estimate's unit vector `u`; its normal, lit from `light`, relative
    /// to a flat surface.
    fn slope_shade(&self, de: [f32; 2]) -> f32 {
        let (x, y) = (f64::from(de[0]), f64::from(de[1]));
        let d = x.hypot(y);
        if d == 0.0 || !d.is_finite() {
            return 1.0;
        }
        // (Softened within a pixel of the set, where the estimate itself is coarse.)
        let g = self.col.light_strength / (d + 0.5);
        // −∇h = s·u/d; the normal is (−∂h/∂x, −∂h/∂y, 1).
        let n = [g * x / d, g * y / d, 1.0];
        let len = (n[0] * n[0] + n[1] * n[1] + 1.0).sqrt();
        let dot = (n[0] * self.light[0] + n[1] * self.light[1] + n[2] * self.light[2]) / len;
        (dot.max(0.0) / self.light[2]) as f32
    }
}

/// The `de` shading: 1 far from the set, falling to 0 at it, half at a quarter of a pixel.
fn de_shade(de: [f32; 2]) -> f32 {
    let d = de[0].hypot(de[1]);
    if !d.is_finite() {
        return 1.0;
    }
    (d / (d + 0.25)).sqrt()
}

/// The image of `counts` under `col` (one sample per pixel).
pub fn colourize(counts: &Counts, col: &Colouring) -> RgbImage {
    Samples::new(counts, col).image()
}

/// Several samples per pixel averaged in linear light: the first (each pixel's centre)
/// fixes the scale, so that every sample of a pixel is coloured by the same map; the others
/// are added one image at a time, so memory does not grow with their number.
pub struct Samples<'a> {
    cl: Colourer<'a>,
    max_iter: u32,
    width: u32,
    height: u32,
    sum: Vec<[f32; 3]>,
    n: u32,
}

impl<'a> Samples<'a> {
    pub fn new(centre: &Counts, col: &'a Colouring) -> Samples<'a> {
        let mut s = Samples {
            cl: Colourer::new(centre, col),
            max_iter: centre.max_iter,
            width: centre.width,
            height: centre.height,
            sum: vec![[0.0; 3]; centre.counts.len()],
            n: 0,
        };
        s.add(centre);
        s
    }

    /// Adds one more sample of every pixel (an image of the same size).
    pub fn add(&mut self, c: &Counts) {
        assert_eq!((c.width, c.height), (self.width, self.height), "same size");
        let (cl, max_iter) = (&self.cl, self.max_iter);
        let none = [0.0f32; 2];
        self.sum.par_iter_mut().enumerate().for_each(|(i, acc)| {
            let de = c.de.get(i).copied().unwrap_or(none);
            let v = cl.linear(c.counts[i], c.smooth[i], max_iter, de);
            for j in 0..3 {
                acc[j] += v[j];
            }
        });
        self.n += 1;
    }

    /// The average of the samples so far, in sRGB.
    pub fn image(&self) -> RgbImage {
        let mut img = RgbImage::new(self.width, self.height);
        let n = self.n.max(1) as f32;
        // (Per pixel in parallel: serial colouring is a noticeable share of a fast render.)
        img.par_chunks_mut(3).zip(&self.sum).for_each(|(px, s)| {
            px.copy_from_slice(&encode(s.map(|x| x / n)));
        });
        img
    }
}

/// The pixel offset of sample `i` of every pixel (right, down; each in `[−½, ½)`): 0 for the
/// centre sample `i = 0`, then the additive recurrence of the plastic number (Roberts' R2
/// sequence), which covers the pixel evenly for any number of samples. A fixed sequence, so
/// a supersampled image is the same bytes at any thread count.
pub fn sample_offset(i: u32) -> (f64, f64) {
    if i == 0 {
        return (0.0, 0.0);
    }
    const G: f64 = 1.324_717_957_244_746; // x³ = x + 1
    let (a1, a2) = (1.0 / G, 1.0 / (G * G));
    let f = |a: f64| (0.5 + a * f64::from(i)).fract() - 0.5;
    (f(a1), f(a2))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn palettes_are_cyclic_and_continuous() {
        for name in Palette::NAMES {
            let p = Palette::built_in(name).unwrap();
            assert!(p.is_built_in());
            assert_eq!(p.at(0.0), p.at(1.0));
            for i in 0..1000 {
                let t = i as f64 / 1000.0;
                let (a, b) = (p.at(t), p.at(t + 0.0005));
                assert!(
                    a.iter().zip(b).all(|(x, y)| x.abs_diff(y) <= 4),
                    "{name} at {t}: {a:?} {b:?}"
                );
            }
            // The stops themselves are the file's colours.
            for (at, c) in &p.stops {
                let got = p.at(*at);
                assert!(
                    got.iter().zip(c).all(|(x, y)| x.abs_diff(*y) <= 1),
                    "{name} at {at}: {got:?} {c:?}"
                );
            }
            let again = Palette::from_line(name, &p.to_line()).unwrap();
            assert_eq!(again, p);
        }
    }

    #[test]
    fn srgb_round_trips_through_linear_light() {
        for v in 0..=255u8 {
            let c = [v, 255 - v, v / 2];
            assert_eq!(encode(decode(c)), c);
        }
    }

    #[test]
    fn bad_palette_files_are_refused_with_what_to_change() {
        let cases = [
            ("stops = [[0.0, \"#000000\"]]", "at least two"),
            ("stops = [[0.0, \"#000000\"], [0.5, \"red\"]]", "#rrggbb"),
            ("stops = [[0.0, \"#000000\"], [0.5, \"#12345\"]]", "#rrggbb"),
            (
                "stops = [[0.5, \"#000000\"], [0.2, \"#ffffff\"]]",
                "must increase",
            ),
            ("stops = [[0.0, \"#000000\"], [1.0, \"#ffffff\"]]", "[0, 1)"),
            (
                "stops = [[0.0, \"#000000\"], [0.5, \"#ffffff\"]]\ninterpolate = \"hsv\"",
                "oklab",
            ),
            ("colours = 3", "not a palette file"),
            ("stops = [", "not a palette file"),
        ];
        for (text, want) in cases {
            let e = Palette::from_toml(text, "x").unwrap_err();
            assert!(e.contains(want), "{text:?}: {e}");
        }
    }

    #[test]
    fn shading_darkens_towards_the_set_and_lights_one_side() {
        assert!(de_shade([0.01, 0.0]) < 0.3 && de_shade([20.0, 0.0]) > 0.99);
        let col = Colouring {
            shading: Shading::Slope,
            light_angle: 0.0,
            ..Colouring::default()
        };
        let counts = Counts {
            width: 1,
            height: 1,
            counts: vec![3],
            smooth: vec![3.5],
            de: vec![[1.0, 0.0]],
            iterations: 0,
            max_iter: 10,
        };
        let c = Colourer::new(&counts, &col);
        // A slope rising to the left (the set to the left, estimate pointing right) faces a
        // light from the right.
        assert!(c.slope_shade([1.0, 0.0]) > 1.0 && c.slope_shade([-1.0, 0.0]) < 1.0);
        assert_eq!(c.slope_shade([0.0, 0.0]), 1.0);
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
