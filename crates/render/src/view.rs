//! What is rendered: the plane (Julia or Mandelbrot), the window and the limits, validated.

use jungck_core::SchemeParams;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::real::Real;

/// Which plane the pixels live in.
#[derive(Clone, Debug, PartialEq)]
pub enum Plane {
    /// Pixel = starting point `x_0`, `c` fixed.
    Julia { c: ComplexDecimal },
    /// Pixel = `c`, starting point `z0` fixed (0 by default).
    Mandelbrot { z0: ComplexDecimal },
}

impl Plane {
    pub fn name(&self) -> &'static str {
        match self {
            Plane::Julia { .. } => "julia",
            Plane::Mandelbrot { .. } => "mandelbrot",
        }
    }
}

/// The window: `radius` is half the image height in the plane.
#[derive(Clone, Debug, PartialEq)]
pub struct View {
    pub center: ComplexDecimal,
    pub radius: Decimal,
    pub width: u32,
    pub height: u32,
    /// Where the pixels lie: a grid (every still), or rings of the exponential map (the
    /// strips of a zoom video).
    pub map: PixelMap,
}

/// How a view's pixels are laid out in the plane.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum PixelMap {
    /// The square grid of [`View::point`]: `radius` is half the image's height.
    #[default]
    Grid,
    /// The exponential map: columns are angles, rows are logarithms of the distance from the
    /// centre, both in steps of `2π/W`, so pixels are square on the plane at every radius.
    /// Pixel `(row, col)` lies at `centre + radius·e^(−2π(row+½)/W)·e^(2πi(col+½)/W)`: row 0
    /// is the outermost ring (just inside `radius`), column 0 starts at the positive real
    /// axis and the angle grows counter-clockwise. A strip of `H` rows spans the factor
    /// `e^(2πH/W)` of radius (an octave for `H ≈ 0.110·W`).
    LogPolar,
}

/// Largest span of one log-polar view, `2πH/W`, in natural-log units: 64 octaves (its finest
/// pixel is then still a normal `f64` multiple of its radius).
pub const MAX_LOG_POLAR_SPAN: f64 = 64.0 * std::f64::consts::LN_2;

/// The radius factor and direction of every row and column of a log-polar view, computed once
/// per view (correctly rounded by MPFR, so the same on every CPU): row `i`'s factor
/// `e^(−2π(i+½+dy)/W)` and column `j`'s `(cos, sin)` of `2π(j+½+dx)/W`, for a displacement
/// `(dx, dy)` of every pixel (supersampling).
#[derive(Clone, Debug, PartialEq)]
pub struct PolarTable {
    pub rho: Vec<f64>,
    pub cos: Vec<f64>,
    pub sin: Vec<f64>,
}

impl PolarTable {
    pub fn new(view: &View, (dx, dy): (f64, f64)) -> PolarTable {
        let w = f64::from(view.width);
        let rho = (0..view.height)
            .map(|i| jungck_mpfr::polar::exp_turns(-(f64::from(i) + 0.5 + dy) / w))
            .collect();
        let (cos, sin) = (0..view.width)
            .map(|j| jungck_mpfr::polar::cos_sin_turns((f64::from(j) + 0.5 + dx) / w))
            .unzip();
        PolarTable { rho, cos, sin }
    }
}

/// Smallest radius, relative to the coordinates' scale, at which `--engine auto` renders in
/// `f64` (2^-36, about 1.5e-11; see [`View::f64_accurate`]).
pub const F64_MIN_DEPTH: f64 = 1.0 / (1u64 << 36) as f64;

/// Largest side accepted.
pub const MAX_SIDE: u32 = 1 << 20;
/// Bytes a render holds per pixel: counts (4), smooth values (4), RGB (3), the PNG or NPY
/// encoding buffer (≤ 4) and slack.
pub const BYTES_PER_PIXEL: u64 = 16;

/// Why a render request was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ViewError {
    #[error("invalid {name} = {value}: {allowed}")]
    Invalid {
        name: &'static str,
        value: String,
        allowed: String,
    },
    #[error(
        "the escape radius of these parameters is {r0}, above 1e{MAX_ORDER}, the largest the \
         renderers take: it grows as the weights shrink ((2/alpha)^(1/(n-1)) for Mann) and as \
         |s| grows; raise the smallest weight or n, or lower |s|"
    )]
    EscapeRadius { r0: String },
    #[error(
        "a {width}x{height} image needs about {need_mib} MiB, more than the limit of {limit_mib} \
         MiB: lower --width/--height"
    )]
    TooLarge {
        width: u32,
        height: u32,
        need_mib: u64,
        limit_mib: u64,
    },
}

fn invalid(name: &'static str, value: impl ToString, allowed: &str) -> ViewError {
    ViewError::Invalid {
        name,
        value: value.to_string(),
        allowed: allowed.into(),
    }
}

impl View {
    /// What every engine needs: sides, a positive radius and the image's memory (`limit`
    /// bytes), checked before anything is allocated.
    pub fn validate_common(&self, limit: u64) -> Result<(), ViewError> {
        for (name, v) in [("width", self.width), ("height", self.height)] {
            if v == 0 || v > MAX_SIDE {
                return Err(invalid(
                    name,
                    v,
                    &format!("must be from 1 to {MAX_SIDE} pixels"),
                ));
            }
        }
        if self.radius <= Decimal::zero() {
            return Err(invalid("radius", &self.radius, "must be positive"));
        }
        if self.map == PixelMap::LogPolar && self.log_span() > MAX_LOG_POLAR_SPAN {
            return Err(invalid(
                "height",
                self.height,
                &format!(
                    "a log-polar view spans at most 64 octaves: height <= {} for width {}",
                    (MAX_LOG_POLAR_SPAN * f64::from(self.width) / std::f64::consts::TAU) as u64,
                    self.width
                ),
            ));
        }
        let need = u64::from(self.width) * u64::from(self.height) * BYTES_PER_PIXEL;
        if need > limit {
            return Err(ViewError::TooLarge {
                width: self.width,
                height: self.height,
                need_mib: need >> 20,
                limit_mib: limit >> 20,
            });
        }
        Ok(())
    }

    /// The `f64` engine resolves this view's pixels (see [`View::validate`]).
    pub fn f64_resolves(&self) -> bool {
        self.validate_f64().is_ok()
    }

    /// The `f64` engine's counts can be trusted here: its pixels resolve, and the radius is at
    /// least [`F64_MIN_DEPTH`] of the coordinates' scale. Resolving the pixels is not enough:
    /// a view of radius `r` shows features of size `~r`, whose orbits amplify a rounding error
    /// of `2^-53` of the scale by `~scale/r`, so deep views in `f64` change counts even where
    /// neighbouring pixels are distinct (`jungck bench`: above 1 % of the pixels from about
    /// 1e-13 on, 0.2 % at 1e-12; the 4x2 check of the 1e14 benchmark view, 5 of 8 pixels).
    pub fn f64_accurate(&self) -> bool {
        if !self.f64_resolves() {
            return false;
        }
        let r = f64::from_decimal(&self.radius, &()) * self.inner_factor();
        let (cr, ci) = self.center_f64();
        r >= cr.abs().max(ci.abs()).max(1.0) * F64_MIN_DEPTH
    }

    /// Checks sides, radius and memory (`limit` bytes) for the `f64` engine.
    pub fn validate(&self, limit: u64) -> Result<(), ViewError> {
        self.validate_common(limit)?;
        self.validate_f64()
    }

    fn validate_f64(&self) -> Result<(), ViewError> {
        let r = f64::from_decimal(&self.radius, &());
        if self.radius <= Decimal::zero() || !r.is_finite() || r == 0.0 {
            return Err(invalid(
                "radius",
                &self.radius,
                "must be a positive number representable in f64 (about 1e-308 to 1e308)",
            ));
        }
        let (cr, ci) = self.center_f64();
        if !cr.is_finite() || !ci.is_finite() {
            return Err(invalid("center", &self.center, "must be finite in f64"));
        }
        // Pixels must be distinguishable in f64: at least 2^-48 of the largest coordinate apart
        // (16 ulps), or neighbouring pixels would start from the same or barely different points.
        let scale = cr.abs().max(ci.abs()).max(r);
        let min_step = scale * 2f64.powi(-48);
        if self.finest_step() < min_step {
            let min_radius =
                min_step * self.step() / self.finest_step() * f64::from(self.height) / 2.0;
            return Err(invalid(
                "radius",
                &self.radius,
                &format!(
                    "is too small for f64 at this centre: pixels {:.2e} apart are below f64's resolution \
                     there; use a radius of at least {min_radius:.1e} or a deep engine \
                     (--engine auto, perturbation, bla or mpfr)",
                    self.finest_step()
                ),
            ));
        }
        Ok(())
    }

    /// The largest distance of a pixel's point from the centre plus a pixel, in units of
    /// [`View::step`]: half the image's diagonal plus one for a grid, the radius (`H/2` steps)
    /// plus one for the exponential map.
    pub fn half_diagonal_pixels(&self) -> f64 {
        let (w, h) = (f64::from(self.width), f64::from(self.height));
        match self.map {
            PixelMap::Grid => 0.5 * (w * w + h * h).sqrt() + 1.0,
            PixelMap::LogPolar => 0.5 * h + 1.0,
        }
    }

    /// `2πH/W`: the natural logarithm of the radius factor a log-polar view spans (0 for a
    /// grid).
    pub fn log_span(&self) -> f64 {
        match self.map {
            PixelMap::Grid => 0.0,
            PixelMap::LogPolar => {
                std::f64::consts::TAU * f64::from(self.height) / f64::from(self.width)
            }
        }
    }

    /// The innermost pixels' distance from the centre relative to the radius (1 for a grid,
    /// whose pixels are all `step()` apart).
    fn inner_factor(&self) -> f64 {
        jungck_mpfr::polar::exp(-self.log_span())
    }

    /// The smallest distance between neighbouring pixels: [`View::step`] for a grid, the
    /// innermost ring's `2π·ρ/W` for the exponential map. What the precision and the choice of
    /// `f64` depend on.
    pub fn finest_step(&self) -> f64 {
        match self.map {
            PixelMap::Grid => self.step(),
            PixelMap::LogPolar => {
                f64::from_decimal(&self.radius, &()) * self.inner_factor() * std::f64::consts::TAU
                    / f64::from(self.width)
            }
        }
    }

    /// The height a grid view of this radius would have with this view's finest spacing: the
    /// `height` the precision rule ([`jungck_mpfr::reference::view_bits`]) takes.
    pub fn resolution_height(&self) -> u32 {
        match self.map {
            PixelMap::Grid => self.height,
            PixelMap::LogPolar => {
                let h = 2.0 / (self.inner_factor() * std::f64::consts::TAU / f64::from(self.width));
                h.ceil().min(f64::from(u32::MAX)) as u32
            }
        }
    }

    /// `center … radius …` as a person writes them, for captions and messages: the centre to
    /// the pixel size (the decimal order of `2r/H`), the radius to 4 significant digits. The
    /// view itself keeps every digit (parameter files and PNGs store the exact values).
    pub fn caption(&self) -> String {
        let order = self.radius.order().unwrap_or(0);
        let half = (f64::from(self.height) / 2.0).max(1.0);
        let power = order - half.log10().ceil() as i64;
        format!(
            "center {} radius {}",
            self.center.rounded_to(power),
            self.radius.rounded_significant(4)
        )
    }

    pub fn center_f64(&self) -> (f64, f64) {
        (
            f64::from_decimal(&self.center.re, &()),
            f64::from_decimal(&self.center.im, &()),
        )
    }

    /// The pixel spacing `2r/H` (of a grid; the unit of the distance estimates of either map).
    pub fn step(&self) -> f64 {
        2.0 * f64::from_decimal(&self.radius, &()) / f64::from(self.height)
    }

    /// The point of pixel `(row, col)`: `re = Re(center) + (col + 0.5 − W/2)·2r/H`,
    /// `im = Im(center) − (row + 0.5 − H/2)·2r/H`, in exactly the `f64` operations the engine
    /// uses, so other paths (MPFR per pixel) can start from the identical point.
    /// For the exponential map, [`log_polar_point`] with this row's and column's factors.
    pub fn point(&self, row: u32, col: u32) -> (f64, f64) {
        let (cr, ci) = self.center_f64();
        match self.map {
            PixelMap::Grid => {
                let s = self.step();
                pixel_point(cr, ci, s, self.width, self.height, row, f64::from(col))
            }
            PixelMap::LogPolar => {
                let w = f64::from(self.width);
                let rho = jungck_mpfr::polar::exp_turns(-(f64::from(row) + 0.5) / w);
                let cs = jungck_mpfr::polar::cos_sin_turns((f64::from(col) + 0.5) / w);
                let r = f64::from_decimal(&self.radius, &());
                log_polar_point(cr, ci, r * rho, cs)
            }
        }
    }
}

/// The shared pixel formula (see [`View::point`]).
#[inline(always)]
pub fn pixel_point(cr: f64, ci: f64, s: f64, w: u32, h: u32, row: u32, col: f64) -> (f64, f64) {
    let re = cr + ((col + 0.5) - 0.5 * f64::from(w)) * s;
    let im = ci - ((f64::from(row) + 0.5) - 0.5 * f64::from(h)) * s;
    (re, im)
}

/// The point of a log-polar pixel: `centre + ρ·(cos, sin)`, where `ρ` is the radius times the
/// row's factor and `(cos, sin)` the column's ([`PolarTable`]).
#[inline(always)]
pub fn log_polar_point(cr: f64, ci: f64, rho: f64, (cos, sin): (f64, f64)) -> (f64, f64) {
    (cr + rho * cos, ci + rho * sin)
}

/// A map applied to every pixel's point before iterating: `p ↦ rot · (conj ? p̄ : p)`. The
/// symmetry measurements render the image of the view under the symmetry and compare.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Transform {
    pub rot: (f64, f64),
    pub conj: bool,
}

impl Transform {
    pub const IDENTITY: Transform = Transform {
        rot: (1.0, 0.0),
        conj: false,
    };

    #[inline(always)]
    pub fn apply(&self, p: (f64, f64)) -> (f64, f64) {
        let (re, im) = if self.conj { (p.0, -p.1) } else { p };
        if self.rot == (1.0, 0.0) {
            (re, im)
        } else {
            (
                self.rot.0 * re - self.rot.1 * im,
                self.rot.0 * im + self.rot.1 * re,
            )
        }
    }
}

/// Everything that determines a count image.
#[derive(Clone, Debug, PartialEq)]
pub struct RenderSpec {
    pub params: SchemeParams,
    pub plane: Plane,
    pub view: View,
    pub max_iter: u32,
    /// Escape radius; only a value above the proven radius takes effect.
    pub bailout: Option<Decimal>,
}

/// Largest magnitude, as a power of ten, of the view's points. The engines square such values
/// in `f64` (the deep engines too, for the escape test and the tables), and `(1e150)²` is far
/// inside f64's range, while past about 1.3e154 the square is infinite and escape can no longer
/// be told from no escape.
pub const MAX_VIEW_ORDER: i64 = 150;

/// Largest magnitude, as a power of ten, of the parameters that set the escape radius: `c`,
/// `t`, `z0`, the bailout and `R₀` itself. Below [`MAX_VIEW_ORDER`], so that automatic framing,
/// whose window is a few hundred escape radii at most, stays a view the renderers take.
pub const MAX_ORDER: i64 = 145;

/// Smallest magnitude (a power of ten) of a weight and of `|s|`, and the negated largest of
/// `|s|`: every engine holds them as `f64` numbers, which are normal down to 2.2e-308.
pub const MIN_WEIGHT_ORDER: i64 = -300;

impl RenderSpec {
    /// Refuses, naming the parameter and the range that works, values past what the engines
    /// compute in. They are exact decimals, so only their orders are compared: nothing here
    /// converts a value that might not fit.
    pub fn check_range(&self) -> Result<(), ViewError> {
        let p = &self.params;
        let (a, b, g) = p.kind.uses();
        for (name, used, w) in [
            ("alpha", a, &p.alpha),
            ("beta", b, &p.beta),
            ("gamma", g, &p.gamma),
        ] {
            if used && w.order().is_some_and(|o| o < MIN_WEIGHT_ORDER) {
                return Err(invalid(
                    name,
                    w,
                    &format!("renders take 1e{MIN_WEIGHT_ORDER} <= {name} <= 1"),
                ));
            }
        }
        let too_large = |name: &'static str, v: &dyn std::fmt::Display, o: Option<i64>| {
            if o.is_some_and(|o| o >= MAX_ORDER) {
                let abs = if name == "bailout" {
                    name.to_string()
                } else {
                    format!("|{name}|")
                };
                Err(invalid(
                    name,
                    v,
                    &format!("renders take {abs} < 1e{MAX_ORDER}"),
                ))
            } else {
                Ok(())
            }
        };
        if p.kind == jungck_core::SchemeKind::JungckIshikawa && !p.s_is_identity() {
            if p.s
                .order()
                .is_some_and(|o| !(MIN_WEIGHT_ORDER..-MIN_WEIGHT_ORDER).contains(&o))
            {
                return Err(invalid(
                    "jungck_s",
                    &p.s,
                    &format!(
                        "renders take 1e{MIN_WEIGHT_ORDER} <= |s| < 1e{}",
                        -MIN_WEIGHT_ORDER
                    ),
                ));
            }
            too_large("jungck_t", &p.t, p.t.order())?;
        }
        match &self.plane {
            Plane::Julia { c } => too_large("c", c, c.order())?,
            Plane::Mandelbrot { z0 } => too_large("z0", z0, z0.order())?,
        }
        if let Some(bailout) = &self.bailout {
            too_large("bailout", bailout, bailout.order())?;
        }
        let v = &self.view;
        // The farthest pixel is about radius · max(1, width/height) from the centre.
        let aspect = (f64::from(v.width) / f64::from(v.height.max(1)))
            .max(1.0)
            .log10()
            .ceil() as i64;
        let far = format!(
            "renders take views within 1e{MAX_VIEW_ORDER} of 0: |center| < 1e{MAX_VIEW_ORDER} and \
             radius * max(1, width/height) < 1e{MAX_VIEW_ORDER}"
        );
        if v.center.order().is_some_and(|o| o >= MAX_VIEW_ORDER) {
            return Err(invalid("center", &v.center, &far));
        }
        if v.radius
            .order()
            .is_some_and(|o| o + aspect >= MAX_VIEW_ORDER)
        {
            return Err(invalid("radius", &v.radius, &far));
        }
        let r0 = jungck_core::escape::escape_radius_without_c(p);
        // (NaN, from weights whose bound overflows, is refused too.)
        let within = r0.is_finite() && r0 < 10f64.powi(MAX_ORDER as i32);
        if !within {
            return Err(ViewError::EscapeRadius {
                r0: if r0.is_finite() {
                    format!("{r0:.3e}")
                } else {
                    "beyond f64's range".into()
                },
            });
        }
        Ok(())
    }
}

/// Memory a render may use by default: half the machine's RAM (4 GiB if unknown).
pub fn default_memory_limit() -> u64 {
    std::fs::read_to_string("/proc/meminfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("MemTotal:"))
                .and_then(|l| l.split_whitespace().nth(1)?.parse::<u64>().ok())
        })
        .map(|kib| kib * 1024 / 2)
        .unwrap_or(4 << 30)
}

/// A Mandelbrot-plane spec (from `z0 = 0`, proven escape radius) for the crate's unit tests.
#[cfg(test)]
pub(crate) fn test_spec(
    kind: jungck_core::SchemeKind,
    alpha: &str,
    center: &str,
    radius: &str,
    (width, height): (u32, u32),
    max_iter: u32,
) -> RenderSpec {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    RenderSpec {
        params: SchemeParams::new(kind, 2, d(alpha), d("1"), d("1")).unwrap(),
        plane: Plane::Mandelbrot {
            z0: ComplexDecimal::zero(),
        },
        view: View {
            center: center.parse().unwrap(),
            radius: d(radius),
            width,
            height,
            map: PixelMap::Grid,
        },
        max_iter,
        bailout: None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(radius: &str, side: u32) -> View {
        View {
            center: "-1.75+0.01i".parse().unwrap(),
            radius: radius.parse().unwrap(),
            width: side,
            height: side,
            map: PixelMap::Grid,
        }
    }

    #[test]
    fn f64_counts_are_trusted_only_well_above_its_resolution() {
        // A tiny image at 1e-13: its pixels are distinct in f64, yet f64 counts are not to be
        // trusted there (the benchmark's 1e14 view at 4x2 pixels changed 5 of 8 counts).
        let deep = view("1e-13", 2);
        assert!(deep.f64_resolves());
        assert!(!deep.f64_accurate());
        assert!(view("1e-9", 2).f64_accurate());
        // Pixels too close for f64 are never accurate, whatever the radius.
        assert!(!view("1e-9", 1 << 20).f64_accurate());
        let limit = 4u64 << 30;
        assert!(deep.validate(limit).is_ok(), "--engine f64 stays allowed");
    }
}
