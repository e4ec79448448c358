//! Line plots of orbit data (|x_k| against k) and benchmark figures, drawn by `plotters` into
//! an RGB image and written as PNG through the one atomic writer of `jungck-render`.
//!
//! The text is set in DejaVu Sans, embedded in the binary (`fonts/`, with its licence), so a
//! plot looks the same on every machine and needs no system font.

use image::{ImageEncoder, RgbImage};
use jungck_render::{OutputError, write_bytes_atomic};
use plotters::prelude::*;
use plotters::style::{FontStyle, register_font};
use std::path::Path;
use std::sync::Once;

/// The embedded typeface (DejaVu Sans; `fonts/LICENSE-DejaVu`).
static FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// The family every text of a plot asks for.
const FAMILY: &str = "sans-serif";

fn register() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Registration fails only for bytes that are not a font, which these are.
        let _ = register_font(FAMILY, FontStyle::Normal, FONT);
    });
}

/// How one series is drawn.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Style {
    /// Joined points with small dots.
    #[default]
    Line,
    /// Hollow rings only, large enough that a line through the same points shows inside them.
    Rings,
}

/// One series of a plot.
#[derive(Clone, Debug)]
pub struct Series {
    pub points: Vec<(f64, f64)>,
    pub color: [u8; 3],
    /// Legend entry (none when empty).
    pub label: String,
    pub style: Style,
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

/// A tick label on an axis spanning `span`: as many decimals as tell neighbouring ticks (about
/// a tenth of the span apart) apart, plain where that is short, scientific notation elsewhere.
fn label(v: f64, span: f64) -> String {
    let a = v.abs();
    let tick = (span / 10.0).max(f64::MIN_POSITIVE);
    if a < tick * 1e-6 {
        return "0".into();
    }
    if !(1e-3..1e5).contains(&a) {
        // Mantissa digits: those of the value down to the order of the tick.
        let digits = (a.log10().floor() - tick.log10().floor()).clamp(1.0, 12.0) as usize;
        return format!("{v:.digits$e}");
    }
    let decimals = (1.0 - tick.log10().floor()).clamp(0.0, 15.0) as usize;
    let s = format!("{v:.decimals$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

/// The axis ranges of `points` (x then y), widened where they are empty or flat and padded by
/// 5 % so that no point sits on the frame.
fn ranges(points: &[(f64, f64)], log_y: bool) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (0.0, 1.0, 0.0, 1.0);
    if !points.is_empty() {
        x0 = points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min);
        x1 = points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max);
        y0 = points.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
        y1 = points.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    }
    if !log_y && y0 > 0.0 && y0 < 0.5 * y1 {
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
    let (px, py) = ((x1 - x0) * 0.03, (y1 - y0) * 0.05);
    let y0 = if y0 == 0.0 { 0.0 } else { y0 - py };
    ((x0 - px, x1 + px), (y0, y1 + py))
}

/// Room above the data for the legend, so that it never covers a point.
fn headroom((y0, y1): (f64, f64), legend: bool) -> (f64, f64) {
    if legend {
        (y0, y1 + (y1 - y0) * 0.3)
    } else {
        (y0, y1)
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

    /// The series' points as plotted (log10 of y on a log scale), finite ones only.
    fn plotted(&self, s: &Series) -> Vec<(f64, f64)> {
        s.points
            .iter()
            .map(|&(x, y)| (x, if self.log_y { y.log10() } else { y }))
            .filter(|p| p.0.is_finite() && p.1.is_finite())
            .collect()
    }

    /// Draws the plot.
    pub fn render(&self) -> Result<RgbImage, String> {
        register();
        let (w, h) = (self.width.max(320), self.height.max(240));
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        self.draw(&mut buf, w, h).map_err(|e| e.to_string())?;
        RgbImage::from_raw(w, h, buf).ok_or_else(|| "the plot's buffer has the wrong size".into())
    }

    fn draw(&self, buf: &mut [u8], w: u32, h: u32) -> Result<(), Box<dyn std::error::Error>> {
        let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let all: Vec<(f64, f64)> = self.series.iter().flat_map(|s| self.plotted(s)).collect();
        let legend = self.series.iter().any(|s| !s.label.is_empty());
        let ((x0, x1), y) = ranges(&all, self.log_y);
        let (y0, y1) = headroom(y, legend);
        let (xspan, yspan) = (x1 - x0, y1 - y0);
        let text = |size: u32| (FAMILY, size).into_font();
        let mut chart = ChartBuilder::on(&root)
            .caption(&self.title, text(22))
            .margin(14)
            .x_label_area_size(48)
            .y_label_area_size(86)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let y_desc = if self.log_y {
            format!("{} (log scale)", self.y_label)
        } else {
            self.y_label.clone()
        };
        let log = self.log_y;
        chart
            .configure_mesh()
            .x_desc(&self.x_label)
            .y_desc(y_desc)
            .label_style(text(15))
            .axis_desc_style(text(17))
            .x_labels(10)
            .y_labels(8)
            .x_label_formatter(&|v| label(*v, xspan))
            .y_label_formatter(&|v| {
                if log {
                    format!("1e{}", label(*v, yspan))
                } else {
                    label(*v, yspan)
                }
            })
            .light_line_style(RGBColor(240, 240, 240))
            .bold_line_style(RGBColor(222, 222, 222))
            .draw()?;
        for s in &self.series {
            let colour = RGBColor(s.color[0], s.color[1], s.color[2]);
            let pts = self.plotted(s);
            let drawn = match s.style {
                Style::Line => {
                    chart.draw_series(pts.iter().map(|&p| Circle::new(p, 3, colour.filled())))?;
                    chart.draw_series(LineSeries::new(pts, colour.stroke_width(2)))?
                }
                Style::Rings => chart.draw_series(
                    pts.iter()
                        .map(|&p| Circle::new(p, 7, colour.stroke_width(2))),
                )?,
            };
            if !s.label.is_empty() {
                drawn.label(&s.label).legend(move |(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 16, y + 5)], colour.filled())
                });
            }
        }
        if legend {
            chart
                .configure_series_labels()
                .position(SeriesLabelPosition::UpperRight)
                .background_style(WHITE.mix(0.85))
                .border_style(RGBColor(160, 160, 160))
                .label_font(text(15))
                .draw()?;
        }
        root.present()?;
        Ok(())
    }

    /// Renders and writes a PNG atomically.
    pub fn save_png(&self, path: &Path) -> Result<(), OutputError> {
        let encode = |message| OutputError::Encode {
            path: path.to_path_buf(),
            message,
        };
        let png = encode_png(&self.render().map_err(encode)?).map_err(encode)?;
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

    fn plot() -> LinePlot {
        LinePlot {
            title: "|x_k|".into(),
            x_label: "k".into(),
            y_label: "|x_k|".into(),
            series: vec![Series {
                points: (0..20).map(|k| (k as f64, 0.1 + 0.01 * k as f64)).collect(),
                color: [200, 30, 30],
                label: "ours".into(),
                style: Style::Line,
            }],
            log_y: false,
            width: 400,
            height: 300,
        }
    }

    #[test]
    fn a_plot_draws_its_series_and_its_text() {
        let img = plot().render().unwrap();
        let red = img.pixels().filter(|p| p.0 == [200, 30, 30]).count();
        assert!(red > 100, "series pixels drawn: {red}");
        // Text is drawn in dark ink, anti-aliased: many grey levels, not one.
        let mut greys: Vec<u8> = img
            .pixels()
            .filter(|p| p.0[0] == p.0[1] && p.0[1] == p.0[2] && p.0[0] < 200)
            .map(|p| p.0[0])
            .collect();
        greys.sort_unstable();
        greys.dedup();
        assert!(greys.len() > 20, "glyph shades: {}", greys.len());
        // The same pixels every time.
        assert_eq!(plot().render().unwrap(), img);
    }

    #[test]
    fn escaping_orbits_get_a_log_scale() {
        let escaping = LinePlot {
            series: vec![Series {
                points: vec![(0.0, 1.0), (1.0, 1e3), (2.0, 1e9), (3.0, 1e27)],
                color: [0, 0, 0],
                label: String::new(),
                style: Style::Rings,
            }],
            ..plot()
        }
        .auto_log();
        assert!(escaping.log_y);
        escaping.render().unwrap();
    }

    #[test]
    fn labels_tell_neighbouring_ticks_apart() {
        assert_eq!(label(0.25, 1.0), "0.25");
        assert_eq!(label(1e-20, 1.0), "0");
        assert_eq!(label(123456.0, 1e5), "1.2e5");
        assert_eq!(label(20.0, 100.0), "20");
        // The paper's Table 3 spans a ten-thousandth: ticks need six decimals.
        assert_eq!(label(0.11265, 0.0002), "0.11265");
        assert_ne!(label(0.11262, 0.0002), label(0.11264, 0.0002));
    }
}
