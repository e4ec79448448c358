//! Line plots of orbit data (|x_k| against k), drawn directly into an RGB image.

use crate::font::{draw_text, text_width};
use crate::output::{OutputError, write_bytes_atomic};
use image::{ImageEncoder, Rgb, RgbImage};
use std::path::Path;

/// One series of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    pub points: Vec<(f64, f64)>,
    pub color: [u8; 3],
    /// Legend entry (none when empty).
    pub label: String,
}

/// A 2-D line plot.
#[derive(Clone, Debug)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Plot `log10(y)` (chosen automatically by [`LinePlot::auto_log`] for escaping orbits).
    pub log_y: bool,
    pub width: u32,
    pub height: u32,
}

/// Tick positions covering `[lo, hi]` at a 1-2-5 step.
fn ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    let span = (hi - lo).max(f64::MIN_POSITIVE);
    let raw = span / target.max(1) as f64;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * mag)
        .find(|s| span / s <= target as f64)
        .unwrap_or(10.0 * mag);
    let mut t = (lo / step).ceil() * step;
    let mut out = Vec::new();
    while t <= hi + step * 1e-9 && out.len() < 50 {
        out.push(if t.abs() < step * 1e-9 { 0.0 } else { t });
        t += step;
    }
    out
}

fn label(v: f64) -> String {
    let a = v.abs();
    if v == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.1e}")
    } else {
        let s = format!("{v:.4}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

impl LinePlot {
    /// Switches to a log scale when the data spans more than four decades (escaping orbits).
    pub fn auto_log(mut self) -> Self {
        let ys = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|p| p.1));
        let (mut lo, mut hi) = (f64::INFINITY, 0f64);
        for y in ys.filter(|y| y.is_finite() && *y > 0.0) {
            lo = lo.min(y);
            hi = hi.max(y);
        }
        self.log_y = hi > 0.0 && hi / lo > 1e4;
        self
    }

    /// Draws the plot.
    pub fn render(&self) -> RgbImage {
        let (w, h) = (self.width.max(200), self.height.max(150));
        let mut img = RgbImage::from_pixel(w, h, Rgb([255, 255, 255]));
        let tf = |y: f64| if self.log_y { y.log10() } else { y };
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().map(|&(x, y)| (x, tf(y))))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect();
        let (mut x0, mut x1, mut y0, mut y1) = (0.0, 1.0, 0.0, 1.0);
        if !pts.is_empty() {
            x0 = pts.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
            x1 = pts.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
            y0 = pts.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            y1 = pts.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
        }
        if !self.log_y && y0 > 0.0 && y0 < 0.5 * y1 {
            y0 = 0.0; // anchor moduli at zero unless that squashes the data
        }
        if x1 <= x0 {
            x1 = x0 + 1.0;
        }
        if y1 <= y0 {
            let d = y0.abs().max(1e-3) * 0.05;
            y0 -= d;
            y1 += d;
        }
        let pad = (y1 - y0) * 0.05;
        let (y0, y1) = (y0 - if y0 == 0.0 { 0.0 } else { pad }, y1 + pad);
        let legend = self.series.iter().any(|s| !s.label.is_empty());
        let (left, right, top) = (90i64, 20i64, 40i64);
        let bottom = if legend { 66i64 } else { 50 };
        let (pw, ph) = (i64::from(w) - left - right, i64::from(h) - top - bottom);
        let sx = |x: f64| left as f64 + (x - x0) / (x1 - x0) * pw as f64;
        let sy = |y: f64| (top + ph) as f64 - (y - y0) / (y1 - y0) * ph as f64;
        let put = |img: &mut RgbImage, x: i64, y: i64, c: [u8; 3]| {
            if x >= 0 && y >= 0 && x < i64::from(w) && y < i64::from(h) {
                img.put_pixel(x as u32, y as u32, Rgb(c));
            }
        };
        let grid = [230, 230, 230];
        let ink = [40, 40, 40];
        for t in ticks(x0, x1, 10) {
            let x = sx(t).round() as i64;
            for y in top..=top + ph {
                put(&mut img, x, y, grid);
            }
            let l = label(t);
            let tw = i64::from(text_width(&l, 1));
            draw_text(&l, x - tw / 2, top + ph + 8, 1, |a, b| {
                put(&mut img, a, b, ink)
            });
        }
        for t in ticks(y0, y1, 8) {
            let y = sy(t).round() as i64;
            for x in left..=left + pw {
                put(&mut img, x, y, grid);
            }
            let l = if self.log_y {
                format!("1e{}", label(t))
            } else {
                label(t)
            };
            let tw = i64::from(text_width(&l, 1));
            draw_text(&l, left - 8 - tw, y - 3, 1, |a, b| put(&mut img, a, b, ink));
        }
        for x in left..=left + pw {
            put(&mut img, x, top + ph, ink);
            put(&mut img, x, top, ink);
        }
        for y in top..=top + ph {
            put(&mut img, left, y, ink);
            put(&mut img, left + pw, y, ink);
        }
        let tw = i64::from(text_width(&self.title, 2));
        draw_text(&self.title, (i64::from(w) - tw) / 2, 10, 2, |a, b| {
            put(&mut img, a, b, ink)
        });
        let xl = i64::from(text_width(&self.x_label, 1));
        draw_text(
            &self.x_label,
            left + (pw - xl) / 2,
            top + ph + 30,
            1,
            |a, b| put(&mut img, a, b, ink),
        );
        let yl = if self.log_y {
            format!("{} (log)", self.y_label)
        } else {
            self.y_label.clone()
        };
        draw_text(&yl, 6, top - 16, 1, |a, b| put(&mut img, a, b, ink));
        for s in &self.series {
            let p: Vec<(f64, f64)> = s
                .points
                .iter()
                .map(|&(x, y)| (x, tf(y)))
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(|(x, y)| (sx(x), sy(y)))
                .collect();
            for seg in p.windows(2) {
                let (a, b) = (seg[0], seg[1]);
                let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil() as i64).max(1);
                for i in 0..=steps {
                    let t = i as f64 / steps as f64;
                    let x = (a.0 + (b.0 - a.0) * t).round() as i64;
                    let y = (a.1 + (b.1 - a.1) * t).round() as i64;
                    put(&mut img, x, y, s.color);
                    put(&mut img, x, y + 1, s.color);
                }
            }
            for &(x, y) in &p {
                let (x, y) = (x.round() as i64, y.round() as i64);
                for dy in -2..=2 {
                    for dx in -2..=2 {
                        put(&mut img, x + dx, y + dy, s.color);
                    }
                }
            }
        }
        // Legend, in a row under the x label (outside the data): a swatch and the label per
        // named series.
        let mut x = left;
        for s in self.series.iter().filter(|s| !s.label.is_empty()) {
            let y = i64::from(h) - 12;
            for dy in 0..7 {
                for dx in 0..14 {
                    put(&mut img, x + dx, y + dy, s.color);
                }
            }
            draw_text(&s.label, x + 20, y, 1, |a, b| put(&mut img, a, b, ink));
            x += 20 + i64::from(text_width(&s.label, 1)) + 24;
        }
        img
    }

    /// Renders and writes a PNG atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), OutputError> {
        let png = encode_png(&self.render()).map_err(|message| OutputError::Encode {
            path: path.to_path_buf(),
            message,
        })?;
        write_bytes_atomic(path, &png)
    }
}

/// PNG bytes of `img`.
pub fn encode_png(img: &RgbImage) -> Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    image::codecs::png::PngEncoder::new(&mut buf)
        .write_image(
            img.as_raw(),
            img.width(),
            img.height(),
            image::ExtendedColorType::Rgb8,
        )
        .map_err(|e| e.to_string())?;
    Ok(buf)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_cover_the_range_at_round_steps() {
        assert_eq!(ticks(0.0, 10.0, 5), vec![0.0, 2.0, 4.0, 6.0, 8.0, 10.0]);
        let t = ticks(0.0112, 0.1127, 8);
        assert!(t.len() >= 4 && t.iter().all(|v| (0.0112..=0.1128).contains(v)));
    }

    #[test]
    fn a_plot_draws_its_series() {
        let p = LinePlot {
            title: "|x_k|".into(),
            x_label: "k".into(),
            y_label: "|x_k|".into(),
            series: vec![Series {
                points: (0..20).map(|k| (k as f64, 0.1 + 0.01 * k as f64)).collect(),
                color: [200, 30, 30],
                label: String::new(),
            }],
            log_y: false,
            width: 400,
            height: 300,
        };
        let img = p.render();
        let red = img.pixels().filter(|p| p.0 == [200, 30, 30]).count();
        assert!(red > 100, "series pixels drawn: {red}");
        let escaping = LinePlot {
            series: vec![Series {
                points: vec![(0.0, 1.0), (1.0, 1e3), (2.0, 1e9), (3.0, 1e27)],
                color: [0, 0, 0],
                label: String::new(),
            }],
            ..p
        }
        .auto_log();
        assert!(escaping.log_y);
    }
}
