//! A frame from the strips and the flat image: every sample of every pixel is found on the
//! exponential map (or, near the end, in the flat image) and interpolated bilinearly between
//! the four nearest samples' colours; the counts take the nearest sample of each pixel's
//! centre. Colours come from one [`Colourer`] for the whole video, never normalised per
//! frame.

use crate::geometry::{FrameTable, Geometry};
use jungck_render::Counts;
use jungck_render::colour::{self, Colourer, Colouring, Scale};
use rayon::prelude::*;

/// A strip or the flat image, ready to be sampled.
pub struct Source {
    pub counts: Counts,
    /// Every sample's colour when the shading does not depend on the frame (no distance
    /// estimate), else empty.
    colours: Vec<[f32; 3]>,
    /// `ln(unit / r_start)` of its distance estimates' unit (its nominal pixel `2R/H`).
    ln_unit: f64,
}

/// One assembled frame.
pub struct Frame {
    /// sRGB, row-major, 3 bytes per pixel.
    pub rgb: Vec<u8>,
    /// The count of the sample nearest each pixel's centre (the NPY layout of `--counts`).
    pub counts: Vec<u32>,
}

/// What frames are assembled with.
pub struct Assembler<'a> {
    pub geometry: &'a Geometry,
    pub table: &'a FrameTable,
    pub colourer: &'a Colourer<'a>,
    /// The shading reads distance estimates (in frame pixels, so per frame).
    pub per_frame: bool,
}

impl<'a> Assembler<'a> {
    /// Strip `j`'s (or, for `j = strips`, the flat image's) counts as a source.
    pub fn source(&self, j: u32, counts: Counts) -> Source {
        let g = self.geometry;
        let ln_unit = if j == g.strips {
            g.x_end + (2.0 / f64::from(g.flat_side)).ln_exact()
        } else {
            g.strip_x(j) + (2.0 / f64::from(g.strip_h)).ln_exact()
        };
        let colours = if self.per_frame {
            Vec::new()
        } else {
            (0..counts.counts.len())
                .into_par_iter()
                .map(|i| {
                    self.colourer.linear(
                        counts.counts[i],
                        counts.smooth[i],
                        counts.max_iter,
                        [0.0; 2],
                    )
                })
                .collect()
        };
        Source {
            counts,
            colours,
            ln_unit,
        }
    }

    /// Frame at `x = ln(r/r_start)` from `strips` (strip `first + i` at `i`) and `flat`,
    /// which must hold what [`Geometry::needs`] says the frame needs.
    pub fn frame(&self, x: f64, first: u32, strips: &[&Source], flat: Option<&Source>) -> Frame {
        let g = self.geometry;
        let t = self.table;
        let (w, h) = (t.w as usize, t.h as usize);
        let n = t.samples as usize;
        let frame_unit = x + (2.0 / t.h as f64).ln_exact();
        // Distance estimates in frame pixels: a source's unit over the frame's.
        let de_scale = |s: &Source| jungck_mpfr::polar::exp(s.ln_unit - frame_unit) as f32;
        let strip_scale: Vec<f32> = strips.iter().map(|s| de_scale(s)).collect();
        let flat_scale = flat.map_or(1.0, de_scale);
        // The flat image's pixels per frame radius.
        let flat_zoom = jungck_mpfr::polar::exp(x - g.x_end) * 0.5 * f64::from(g.flat_side);
        let (sw, sh) = (g.strip_w as i64, g.strip_h as i64);
        let rows = i64::from(g.strips) * sh;
        let ln_flat = g.ln_flat();
        let colour_of = |s: &Source, i: usize, scale: f32| -> [f32; 3] {
            if !s.colours.is_empty() {
                return s.colours[i];
            }
            let c = &s.counts;
            let de =
                c.de.get(i)
                    .map_or([0.0; 2], |d| [d[0] * scale, d[1] * scale]);
            self.colourer
                .linear(c.counts[i], c.smooth[i], c.max_iter, de)
        };
        // A strip sample by global row and column (column taken round the ring).
        let strip_at = |row: i64, col: i64| -> (usize, usize) {
            let row = row.clamp(0, rows - 1);
            let j = (row / sh) as u32;
            let k = (j.saturating_sub(first) as usize).min(strips.len() - 1);
            let i = (row % sh) as usize * sw as usize + col.rem_euclid(sw) as usize;
            (k, i)
        };
        let mut rgb = vec![0u8; w * h * 3];
        let mut counts = vec![0u32; w * h];
        rgb.par_chunks_mut(w * 3)
            .zip(counts.par_chunks_mut(w))
            .enumerate()
            .for_each(|(row, (out, cnt))| {
                for col in 0..w {
                    let mut acc = [0f32; 3];
                    for s in 0..n {
                        let at = (row * w + col) * n + s;
                        let (lr, turns) = t.polar[at];
                        let l = lr + x - g.a;
                        let (colour, nearest) = if l < ln_flat || strips.is_empty() {
                            let f = flat.expect("the frame needs the flat image");
                            let (u, v) = t.offset[at];
                            let side = i64::from(g.flat_side);
                            let fc = u * flat_zoom + 0.5 * side as f64 - 0.5;
                            let fr = 0.5 * side as f64 - v * flat_zoom - 0.5;
                            let pick = |r: i64, c: i64| {
                                (r.clamp(0, side - 1) * side + c.clamp(0, side - 1)) as usize
                            };
                            let c = bilinear(fr, fc, |r, c| colour_of(f, pick(r, c), flat_scale));
                            let k = f.counts.counts[pick(round(fr), round(fc))];
                            (c, k)
                        } else {
                            let gr = g.row_of(l);
                            let gc = turns * sw as f64 - 0.5;
                            let c = bilinear(gr, gc, |r, c| {
                                let (k, i) = strip_at(r, c);
                                colour_of(strips[k], i, strip_scale[k])
                            });
                            let (k, i) = strip_at(round(gr), round(gc));
                            (c, strips[k].counts.counts[i])
                        };
                        if s == 0 {
                            cnt[col] = nearest;
                        }
                        for j in 0..3 {
                            acc[j] += colour[j];
                        }
                    }
                    let px = colour::encode(acc.map(|v| v / n as f32));
                    out[col * 3..col * 3 + 3].copy_from_slice(&px);
                }
            });
        Frame { rgb, counts }
    }
}

fn round(v: f64) -> i64 {
    (v + 0.5).floor() as i64
}

/// The bilinear blend at `(r, c)` of `at`'s values at the four surrounding whole positions.
fn bilinear(r: f64, c: f64, at: impl Fn(i64, i64) -> [f32; 3]) -> [f32; 3] {
    let (r0, c0) = (r.floor(), c.floor());
    let (fr, fc) = ((r - r0) as f32, (c - c0) as f32);
    let (r0, c0) = (r0 as i64, c0 as i64);
    let (a, b, cc, d) = (
        at(r0, c0),
        at(r0, c0 + 1),
        at(r0 + 1, c0),
        at(r0 + 1, c0 + 1),
    );
    std::array::from_fn(|j| {
        let top = a[j] + (b[j] - a[j]) * fc;
        let bottom = cc[j] + (d[j] - cc[j]) * fc;
        top + (bottom - top) * fr
    })
}

/// `ln` through MPFR, correctly rounded (the same on every C library).
trait LnExact {
    fn ln_exact(self) -> f64;
}

impl LnExact for f64 {
    fn ln_exact(self) -> f64 {
        let d = jungck_core::decimal::Decimal::from_f64(self).expect("a finite positive f64");
        jungck_mpfr::polar::ln_abs(&d).expect("positive")
    }
}

/// Palette cycles across the final view under the video's automatic colouring.
pub const AUTO_CYCLES: f64 = 6.0;

/// The colouring of a video: `col` itself for the linear, log and histogram scales (the
/// histogram from `flat`, the final view), and for `auto` a linear scale whose period puts
/// [`AUTO_CYCLES`] (times `col.period`) palette cycles between the 2nd and 98th percentiles of
/// the final view's escape times. One linear map for every frame: bands keep their place
/// in the plane as the video zooms, as the deep-zoom tools colour by iteration count; the
/// still's `auto` (a logarithm above the view's smallest escape time) would be a different
/// map per frame.
pub fn video_colouring(col: &Colouring, flat: &Counts) -> Colouring {
    if col.scale != Scale::Auto {
        return col.clone();
    }
    let mut nu: Vec<f64> = flat
        .counts
        .iter()
        .zip(&flat.smooth)
        .filter(|(k, s)| **k < flat.max_iter && s.is_finite())
        .map(|(_, s)| f64::from(*s))
        .collect();
    let spread = if nu.len() < 2 {
        0.0
    } else {
        nu.sort_by(f64::total_cmp);
        let q = |p: f64| nu[((nu.len() - 1) as f64 * p) as usize];
        q(0.98) - q(0.02)
    };
    Colouring {
        scale: Scale::Linear,
        period: (spread / (AUTO_CYCLES * col.period.max(1e-9))).max(1.0),
        ..col.clone()
    }
}
