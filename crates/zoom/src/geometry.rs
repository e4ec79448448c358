//! Where the strips and the flat image lie, and where a frame's pixels fall on them.
//!
//! The strips are one exponential map cut into pieces: global row `g` (strip `j = g / H`,
//! its row `g mod H`) is the ring at `ρ = R₀·e^(−2π(g+½)/W)` around the centre, its column
//! `c` the angle `2π(c+½)/W`. `W` is chosen so that the ring at the first frame's corner is
//! sampled at least once per frame pixel (`W ≥ π·√(w² + h²)` for a `w×h` frame, times the
//! density); then every ring of every frame is (a frame's inner rings are finer still, as
//! they are deeper frames' outer rings). `H` makes a strip an octave: `2πH/W ≥ ln 2`.
//! `R₀` is the first frame's corner plus a row. Inside the last frame's inner disc
//! (`ρ < 0.9·r_end`) a flat image of the final view takes over: the strips would have to go
//! on for ever towards the centre.

use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_render::{PixelMap, View};
use std::f64::consts::{LN_2, TAU};

/// Where the flat image takes over from the strips: `ρ < FLAT · r_end`.
pub const FLAT: f64 = 0.9;

/// Widest strip accepted (a 16K frame at density 2).
pub const MAX_STRIP_WIDTH: u32 = 1 << 18;

/// The layout of a zoom's strips and flat image.
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// The frames' size.
    pub frame: (u32, u32),
    /// Strip width `W` (samples per ring) and height `H` (rings per strip).
    pub strip_w: u32,
    pub strip_h: u32,
    /// Strips from the outermost in.
    pub strips: u32,
    /// `ln(R₀ / r_start)`.
    pub a: f64,
    /// `ln(r_end / r_start)` (the deepest frame's `x`).
    pub x_end: f64,
    /// Side of the flat image (square, half-side `r_end`).
    pub flat_side: u32,
}

impl Geometry {
    /// The strips of a `w×h` video whose deepest frame is `x_end = ln(r_end/r_start)` below its
    /// first (≤ 0), sampled `density` times as finely as the frames need in each direction.
    pub fn new(w: u32, h: u32, density: f64, x_end: f64) -> Result<Geometry, String> {
        let diag = f64::from(w).hypot(f64::from(h));
        let sw = (std::f64::consts::PI * diag * density).ceil();
        if !(sw >= 8.0 && sw <= f64::from(MAX_STRIP_WIDTH)) {
            return Err(format!(
                "a {w}x{h} frame at density {density} needs strips {sw} samples wide; at most \
                 {MAX_STRIP_WIDTH}: lower --width/--height or --samples"
            ));
        }
        let strip_w = sw as u32;
        let strip_h = (f64::from(strip_w) * LN_2 / TAU).ceil() as u32;
        // The first frame's corner, in units of its radius (half its height), plus a row.
        let corner = diag / f64::from(h);
        let a = corner.ln() + TAU / f64::from(strip_w);
        let mut g = Geometry {
            frame: (w, h),
            strip_w,
            strip_h,
            strips: 0,
            a,
            x_end,
            flat_side: (f64::from(strip_w) / std::f64::consts::PI).ceil() as u32 + 2,
        };
        // Rows down to the flat image's boundary, and two for the interpolation.
        let last = g.row_of(g.ln_flat()).ceil() + 2.0;
        g.strips = ((last + 1.0) / f64::from(strip_h)).ceil().max(1.0) as u32;
        Ok(g)
    }

    /// `2πH/W`: the log-radius factor one strip spans.
    pub fn span(&self) -> f64 {
        TAU * f64::from(self.strip_h) / f64::from(self.strip_w)
    }

    /// The global row (fractional) of the ring at `ℓ = ln(ρ / R₀)`.
    pub fn row_of(&self, l: f64) -> f64 {
        -l * f64::from(self.strip_w) / TAU - 0.5
    }

    /// `ln(ρ / R₀)` below which the flat image is used.
    pub fn ln_flat(&self) -> f64 {
        FLAT.ln() + self.x_end - self.a
    }

    /// `ln(R_j / r_start)`: strip `j`'s outer radius.
    pub fn strip_x(&self, j: u32) -> f64 {
        self.a - f64::from(j) * self.span()
    }

    /// Strip `j`'s view (log-polar, centre `center`, radius `R_j`).
    pub fn strip_view(&self, j: u32, center: &ComplexDecimal, r_start: &Decimal) -> View {
        View {
            center: center.clone(),
            radius: jungck_mpfr::polar::times_exp(r_start, self.strip_x(j), RADIUS_DIGITS),
            width: self.strip_w,
            height: self.strip_h,
            map: PixelMap::LogPolar,
        }
    }

    /// The flat image's view: the final view's centre and radius, square.
    pub fn flat_view(&self, center: &ComplexDecimal, r_end: &Decimal) -> View {
        View {
            center: center.clone(),
            radius: r_end.clone(),
            width: self.flat_side,
            height: self.flat_side,
            map: PixelMap::Grid,
        }
    }

    /// The strips a frame at `x` needs (first and last, inclusive; `None` when it lies
    /// inside the flat image entirely) and whether it needs the flat image, given the
    /// smallest and largest `ln(ρ/r)` of its samples (`FrameTable::ln_range`).
    pub fn needs(&self, x: f64, (lo, hi): (f64, f64)) -> (Option<(u32, u32)>, bool) {
        let top = hi + x - self.a;
        let bottom = lo + x - self.a;
        let flat = bottom < self.ln_flat();
        let deepest = bottom.max(self.ln_flat());
        if top < self.ln_flat() {
            return (None, true);
        }
        let first = self.row_of(top).floor().max(0.0);
        let last = self.row_of(deepest).floor() + 1.0;
        let h = f64::from(self.strip_h);
        let j0 = (first / h).floor() as u32;
        let j1 = ((last / h).floor() as u32).min(self.strips - 1);
        (Some((j0, j1.max(j0))), flat)
    }

    /// Plane pixels of all strips, and of the flat image.
    pub fn pixels(&self) -> (u64, u64) {
        (
            u64::from(self.strips) * u64::from(self.strip_w) * u64::from(self.strip_h),
            u64::from(self.flat_side).pow(2),
        )
    }
}

/// Significant digits of a strip's radius: a relative 1e-40 moves no pixel.
const RADIUS_DIGITS: usize = 40;

/// Where every sample of a frame lies relative to the frame's centre and radius: `ln(ρ/r)`
/// and the angle in turns (correctly rounded by MPFR, so every CPU resamples alike), and the
/// offset in radii for the flat image. The same for every frame of a video: only `x` moves.
pub struct FrameTable {
    pub w: u32,
    pub h: u32,
    /// Samples per pixel.
    pub samples: u32,
    /// Per pixel (row-major), per sample: `(ln(ρ/r), turns)`.
    pub polar: Vec<(f64, f64)>,
    /// Per pixel, per sample: `(u, v)`, the offset in radii (right, up).
    pub offset: Vec<(f64, f64)>,
}

impl FrameTable {
    /// `offsets`: the sample positions within a pixel (right, down; sample 0 the centre).
    pub fn new(w: u32, h: u32, offsets: &[(f64, f64)]) -> FrameTable {
        use rayon::prelude::*;
        let n = offsets.len();
        let unit = 2.0 / f64::from(h);
        let offset: Vec<(f64, f64)> = (0..(w as usize * h as usize * n))
            .map(|i| {
                let (p, s) = (i / n, i % n);
                let (row, col) = ((p / w as usize) as f64, (p % w as usize) as f64);
                let (dx, dy) = offsets[s];
                (
                    (col + 0.5 + dx - 0.5 * f64::from(w)) * unit,
                    (0.5 * f64::from(h) - row - 0.5 - dy) * unit,
                )
            })
            .collect();
        let polar = offset
            .par_iter()
            .map(|&(u, v)| jungck_mpfr::polar::ln_hypot_turns(u, v))
            .collect();
        FrameTable {
            w,
            h,
            samples: n as u32,
            polar,
            offset,
        }
    }

    /// The smallest and largest `ln(ρ/r)` of the samples.
    pub fn ln_range(&self) -> (f64, f64) {
        self.polar
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), &(l, _)| {
                (lo.min(l), hi.max(l))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strips_sample_every_frame_at_least_once_per_pixel_and_span_an_octave() {
        let g = Geometry::new(1280, 720, 1.0, -50.0 * 10f64.ln()).unwrap();
        assert_eq!(g.strip_w, 4614);
        assert!(g.span() >= LN_2 && g.span() < LN_2 * 1.01, "{}", g.span());
        // The first frame's corner is inside R₀, by about a row.
        let corner = (1280f64.hypot(720.0) / 720.0).ln();
        assert!(g.a > corner && g.a - corner < 2.0 * TAU / 4614.0);
        // Down to 0.9·r_end: about 166 octaves and a bit.
        let octaves = -g.ln_flat() / LN_2;
        assert!((octaves - 167.3).abs() < 0.2, "{octaves}");
        assert!(f64::from(g.strips) * g.span() >= -g.ln_flat());
        // The ring at a frame's corner is one frame pixel per sample apart.
        let ring = TAU / f64::from(g.strip_w) * 1280f64.hypot(720.0) / 720.0;
        assert!(ring <= 2.0 / 720.0 * 1.0001, "{ring}");
    }

    /// The sample a frame pixel takes its count from is the nearest on the map: within half
    /// a sample in angle and in log radius, so at most `√2/2` frame pixels from the pixel's
    /// centre (the ring at the corner is one frame pixel per sample, inner rings finer).
    #[test]
    fn every_frame_pixel_has_a_strip_sample_within_half_a_pixel() {
        let (w, h) = (64u32, 36u32);
        let g = Geometry::new(w, h, 1.0, -10.0).unwrap();
        let t = FrameTable::new(w, h, &[(0.0, 0.0)]);
        let center: ComplexDecimal = "0.25-0.5i".parse().unwrap();
        let (cr, ci) = (0.25, -0.5);
        let one: Decimal = "1".parse().unwrap();
        let mut worst = 0f64;
        for x in [0.0f64, -3.3, -7.1, -9.9] {
            let r = x.exp();
            for (p, &(lr, turns)) in t.polar.iter().enumerate() {
                let l = lr + x - g.a;
                let (u, v) = t.offset[p];
                let (px, py) = (cr + u * r, ci + v * r);
                let (qx, qy) = if l < g.ln_flat() {
                    let f = (x - g.x_end).exp() * 0.5 * f64::from(g.flat_side);
                    let side = f64::from(g.flat_side);
                    let col = (u * f + 0.5 * side - 0.5 + 0.5).floor() as u32;
                    let row = (0.5 * side - v * f - 0.5 + 0.5).floor() as u32;
                    let view = g.flat_view(&center, &Decimal::from_f64(g.x_end.exp()).unwrap());
                    view.point(row, col)
                } else {
                    let gr = (g.row_of(l) + 0.5).floor() as u32;
                    let gc =
                        ((turns * f64::from(g.strip_w) - 0.5 + 0.5).floor() as u32) % g.strip_w;
                    let view = g.strip_view(gr / g.strip_h, &center, &one);
                    view.point(gr % g.strip_h, gc)
                };
                let d = (qx - px).hypot(qy - py) / (2.0 * r / f64::from(h));
                worst = worst.max(d);
            }
        }
        assert!(worst <= 0.5f64.sqrt() * 1.001, "{worst}");
    }

    #[test]
    fn a_frame_needs_the_strips_of_its_rings_and_the_flat_image_at_the_end() {
        let g = Geometry::new(160, 90, 1.0, -20.0).unwrap();
        let t = FrameTable::new(160, 90, &[(0.0, 0.0)]);
        let range = t.ln_range();
        let (strips, flat) = g.needs(0.0, range);
        let (j0, j1) = strips.unwrap();
        assert_eq!(j0, 0);
        assert!(!flat);
        // From the corner (ln ≈ 0.71) to the centre pixels (ln(√2/90) ≈ −4.16): about 7 octaves.
        assert!((6..=9).contains(&(j1 - j0)), "{j0}..{j1}");
        let (_, flat) = g.needs(-20.0, range);
        assert!(flat);
        let (_, flat) = g.needs(-10.0, range);
        assert!(!flat);
    }
}
