//! `jungck mandelbrot`, `jungck julia` and `jungck rerender`: escape-time images, their raw
//! counts as NPY, and parameters embedded in the PNG so an image can be made again exactly.

use crate::args::{
    SchemeArgs, UsageError, check_outputs, parse_complex, parse_max_iter, parse_positive,
    parse_precision, parse_side, parse_whole,
};
use crate::out::outln;
use anyhow::{Context, Result};
use clap::Args;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::{SchemeKind, SchemeParams};
use jungck_render::check::{CheckControl, check_against_mpfr};
use jungck_render::checkpoint;
use jungck_render::colour::{Colouring, Palette, Scale, Shading};
use jungck_render::frame::auto_frame;
use jungck_render::npy::{npy_f32, npy_u32};
use jungck_render::pngmeta::{PARAMS_KEY, encode_png_with_text, read_png_text};
use jungck_render::view::default_memory_limit;
use jungck_render::{
    DeepOptions, Engine, Partial, Plane, RenderControl, RenderError, RenderOptions, RenderSpec,
    RenderStats, Renderer, View,
};
use std::path::{Path, PathBuf};

/// Version of the parameter text stored in PNGs; newer files are refused with a clear error.
const PARAMS_VERSION: u32 = 1;

/// A built-in palette's name, or a palette file (TOML, `jungck_render::colour`).
pub(crate) fn parse_palette(s: &str) -> Result<Palette, String> {
    if let Some(p) = Palette::built_in(s) {
        return Ok(p);
    }
    let path = Path::new(s);
    if path.extension().is_none_or(|e| e != "toml") && !path.exists() {
        return Err(format!(
            "must be one of {} or a palette file (.toml)",
            Palette::NAMES.join(", ")
        ));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| format!("cannot read the palette file {s}: {e}"))?;
    let name = path
        .file_stem()
        .and_then(|n| n.to_str())
        .unwrap_or("custom");
    Palette::from_toml(&text, name).map_err(|e| format!("the palette file {s} {e}"))
}
fn parse_scale(s: &str) -> Result<Scale, String> {
    s.parse()
}
/// Most samples per pixel: past this the image converges far below an 8-bit step anyway.
pub const MAX_SAMPLES: u64 = 256;

fn parse_samples(s: &str) -> Result<u32, String> {
    crate::args::parse_whole(s, 1, MAX_SAMPLES, "").map(|v| v as u32)
}
fn parse_shading(s: &str) -> Result<Shading, String> {
    s.parse()
}
fn parse_angle(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v.abs() <= 360.0 => Ok(v),
        _ => Err("must be an angle in degrees from -360 to 360, e.g. 45".into()),
    }
}
fn parse_strength(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if (0.0..=100.0).contains(&v) => Ok(v),
        _ => Err("must be a number from 0 to 100, e.g. 1".into()),
    }
}

/// `--period`'s default for a scale: iterations per cycle (linear), cycles per 8 units of
/// `ln(1+ν)` (log), a factor on the automatic number of cycles (auto).
fn default_period(scale: Scale) -> f64 {
    match scale {
        Scale::Auto => 1.0,
        _ => 32.0,
    }
}

/// Options shared by both planes.
#[derive(Args, Debug, Clone)]
pub struct ImageArgs {
    #[command(flatten)]
    pub scheme: SchemeArgs,
    /// Centre of the view (default: the whole set, found by a coarse pre-pass).
    #[arg(long, value_parser = parse_complex, allow_hyphen_values = true)]
    pub center: Option<ComplexDecimal>,
    /// Half the image height in the plane.
    #[arg(long, value_parser = parse_positive, allow_hyphen_values = true)]
    pub radius: Option<Decimal>,
    #[arg(long, default_value = "800", value_parser = parse_side, allow_hyphen_values = true)]
    pub width: u32,
    #[arg(long, default_value = "600", value_parser = parse_side, allow_hyphen_values = true)]
    pub height: u32,
    /// Largest count; pixels that do not escape by then get this value.
    #[arg(long, default_value = "1000", value_parser = parse_max_iter, allow_hyphen_values = true)]
    pub max_iter: u32,
    /// Escape radius; only a value above the proven radius takes effect.
    #[arg(long, value_parser = parse_positive, allow_hyphen_values = true)]
    pub bailout: Option<Decimal>,
    /// classic, fire, ocean, grey, or a palette file (a TOML gradient: see docs/colour.md).
    #[arg(long, default_value = "classic", value_parser = parse_palette)]
    pub palette: Palette,
    /// auto (cycles over the log of the escape time above the view's smallest, as many as
    /// its spread calls for), linear, log or histogram (the look of jungck before auto).
    #[arg(long, default_value = "auto", value_parser = parse_scale)]
    pub scale: Scale,
    /// Iterations per palette cycle (linear scale, default 32), cycles per 8 units of
    /// ln(1+count) (log, default 32), or a factor on the automatic cycles (auto, default 1).
    #[arg(long, value_parser = parse_period, allow_hyphen_values = true)]
    pub period: Option<f64>,
    /// Shade the palette's colour: counts (none), de (darker towards the set by the distance
    /// estimate in pixels) or slope (relief lighting from the distance estimate).
    #[arg(long, default_value = "counts", value_parser = parse_shading)]
    pub colour: Shading,
    /// Samples per pixel (1 to 256): the pixel's centre and K−1 more at fixed offsets inside
    /// it, coloured and averaged in linear light. The counts, --de and --exr outputs keep the
    /// centre sample. On deep views every sample reuses the references and tables.
    #[arg(long, default_value = "1", value_parser = parse_samples, allow_hyphen_values = true)]
    pub samples: u32,
    /// slope: where the light comes from, degrees counter-clockwise from the image's right.
    #[arg(long, default_value = "45", value_parser = parse_angle, allow_hyphen_values = true)]
    pub light_angle: f64,
    /// slope: how strongly slopes are lit and shaded (0 = flat).
    #[arg(long, default_value = "1", value_parser = parse_strength, allow_hyphen_values = true)]
    pub light_strength: f64,
    /// The PNG to write (atomically; through a symbolic link to its target; `-` for standard
    /// output).
    #[arg(long, allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
    /// Also write the raw counts as a NumPy <u4 array of shape (height, width) (`-` for
    /// standard output).
    #[arg(long, allow_hyphen_values = true)]
    pub counts: Option<PathBuf>,
    /// Also write each pixel's distance estimate to the set, in pixels (0 inside), as a NumPy
    /// <f4 array of shape (height, width) (`-` for standard output).
    #[arg(long, allow_hyphen_values = true)]
    pub de: Option<PathBuf>,
    /// Also write the raw channels as OpenEXR in the deep-zoom tools' conventions (N, NF, DEX,
    /// DEY; the parameters in the header), to colour in zoomasm and the like (`-` for standard
    /// output).
    #[arg(long, allow_hyphen_values = true)]
    pub exr: Option<PathBuf>,
    /// Take every render parameter from this file (written by --save-params; coordinates as
    /// strings, so no digit is lost); options that would contradict it are refused.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Write the render's parameters to this file (atomically; `-` for standard output), to
    /// edit or reuse with --params.
    #[arg(long, allow_hyphen_values = true)]
    pub save_params: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// How a render runs (never what it computes).
#[derive(Args, Debug, Clone)]
pub struct RunArgs {
    /// Memory the render may use, e.g. 8G, 512M (default: half the machine's RAM).
    #[arg(long, value_parser = parse_bytes)]
    pub max_memory: Option<u64>,
    /// Continue an interrupted render from its checkpoint (OUT.jungck-checkpoint).
    #[arg(long)]
    pub resume: bool,
    /// No progress bar and no summary line.
    #[arg(long, short = 'q')]
    pub quiet: bool,
    /// Report the kernel, threads, timing and throughput.
    #[arg(long, short = 'v')]
    pub verbose: bool,
    /// auto (f64 down to a radius of 2^-36 of the coordinates, bla deeper), f64, perturbation, bla, or mpfr
    /// (direct per-pixel MPFR: the slow ground truth).
    #[arg(long, default_value = "auto", value_parser = parse_engine)]
    pub engine: Engine,
    /// MPFR bits of the reference orbits (or of every pixel for --engine mpfr); default: what
    /// the radius needs. Lower than that is refused.
    #[arg(long, value_parser = parse_precision, allow_hyphen_values = true)]
    pub precision: Option<u32>,
    /// BLA tolerance: the relative size of the terms the (second-order) approximation neglects per T
    /// (default 2^-40; larger skips more and risks more pixels differing from perturbation).
    #[arg(long, value_parser = parse_epsilon, allow_hyphen_values = true)]
    pub bla_epsilon: Option<f64>,
    /// BLA: do not compute the view's common start once as a series in the pixel offset;
    /// every pixel then runs from iteration 0 (slower, for comparisons).
    #[arg(long)]
    pub no_series: bool,
    /// Deep engines: do not settle interior pixels inside their reference's proven tube; they
    /// step to max_iter instead (the same counts, slower: for measuring the step rate).
    #[arg(long)]
    pub no_settle: bool,
    /// After the render, recompute N pixels, sampled uniformly from the image, in direct
    /// per-pixel MPFR and print how many agree, listing the ones that differ. The sample is
    /// the same for every engine; it costs N MPFR pixels (--engine mpfr's speed).
    #[arg(long, value_name = "N", value_parser = parse_check, allow_hyphen_values = true)]
    pub check_mpfr: Option<usize>,
    /// With --check-mpfr: end with exit status 3 when fewer than this percentage of the
    /// sampled pixels agree (for scripts; the image and counts are written either way). Deep
    /// views keep a few chaotically sensitive pixels, whose counts move with the last bits of
    /// any arithmetic, so 100 is rarely the right bar.
    #[arg(long, value_name = "PERCENT", requires = "check_mpfr", value_parser = parse_percent, allow_hyphen_values = true)]
    pub min_agreement: Option<f64>,
}

fn parse_percent(s: &str) -> Result<f64, String> {
    match s.trim().trim_end_matches('%').parse::<f64>() {
        Ok(v) if v > 0.0 && v <= 100.0 => Ok(v),
        _ => Err("must be a percentage with 0 < PERCENT <= 100, e.g. 99.5".into()),
    }
}

/// Most pixels `--check-mpfr` samples.
pub const MAX_CHECK_PIXELS: u64 = 1_000_000;

fn parse_check(s: &str) -> Result<usize, String> {
    parse_whole(s, 1, MAX_CHECK_PIXELS, " of pixels").map(|v| v as usize)
}

/// A palette period: a number with `1e-100 <= period < 1e100` (it divides counts in `f64`).
fn parse_period(s: &str) -> Result<f64, String> {
    let msg = || "must be a number with 1e-100 <= period < 1e100, e.g. 32".to_string();
    let d = crate::args::parse_decimal(s).map_err(|_| msg())?;
    if d.is_negative() || d.order().is_none_or(|o| !(-100..100).contains(&o)) {
        return Err(msg());
    }
    d.canonical().parse().map_err(|_| msg())
}

fn parse_epsilon(s: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && (1e-300..1.0).contains(&v) => Ok(v),
        _ => Err("must be a number with 1e-300 <= epsilon < 1, e.g. 1e-12".into()),
    }
}

fn parse_engine(s: &str) -> Result<Engine, String> {
    s.parse()
}

/// `123`, `64K`, `512M`, `8G` (powers of 1024).
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let msg = || "must be a size in bytes such as 8G, 512M or 1048576".to_string();
    let t = s.trim();
    let (num, mult) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let m = match c.to_ascii_uppercase() {
                'K' => 1u64 << 10,
                'M' => 1 << 20,
                'G' => 1 << 30,
                'T' => 1 << 40,
                _ => return Err(msg()),
            };
            (&t[..i], m)
        }
        _ => (t, 1),
    };
    let v: u64 = num.trim().parse().map_err(|_| msg())?;
    let bytes = v.checked_mul(mult).ok_or_else(msg)?;
    if bytes == 0 {
        return Err(msg());
    }
    Ok(bytes)
}

#[derive(Args, Debug, Clone)]
pub struct MandelbrotArgs {
    #[command(flatten)]
    pub image: ImageArgs,
    /// The starting point x_0 of every pixel's orbit.
    #[arg(long, default_value = "0", value_parser = parse_complex, allow_hyphen_values = true)]
    pub z0: ComplexDecimal,
}

#[derive(Args, Debug, Clone)]
pub struct JuliaArgs {
    #[command(flatten)]
    pub image: ImageArgs,
    /// The parameter c of T(z) = z^n + c.
    #[arg(long, default_value = "0.1", value_parser = parse_complex, allow_hyphen_values = true)]
    pub c: ComplexDecimal,
}

#[derive(Args, Debug, Clone)]
pub struct RerenderArgs {
    /// A PNG written by jungck.
    pub image: PathBuf,
    /// Where to write the new PNG (default: IMAGE-rerender.png beside it; `-` for standard
    /// output).
    #[arg(long, allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
    /// Also write the raw counts (`-` for standard output).
    #[arg(long, allow_hyphen_values = true)]
    pub counts: Option<PathBuf>,
    /// Also write the distance estimates in pixels (`-` for standard output).
    #[arg(long, allow_hyphen_values = true)]
    pub de: Option<PathBuf>,
    /// Also write the raw channels as OpenEXR (`-` for standard output).
    #[arg(long, allow_hyphen_values = true)]
    pub exr: Option<PathBuf>,
    /// Write the image's parameters to this file (`-` for standard output).
    #[arg(long, allow_hyphen_values = true)]
    pub save_params: Option<PathBuf>,
    #[command(flatten)]
    pub run: RunArgs,
}

/// A render stopped by Ctrl-C or SIGTERM; its checkpoint is saved when there is one (exit
/// status 130).
#[derive(Debug)]
pub struct Interrupted {
    pub done: usize,
    pub total: usize,
    /// Where the finished rows are, or why they are not kept.
    pub checkpoint: Result<String, &'static str>,
}

impl std::fmt::Display for Interrupted {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "interrupted after {} of {} rows", self.done, self.total)?;
        match &self.checkpoint {
            Ok(cp) => write!(
                f,
                "; the finished rows are saved in {cp}: run the same command with --resume to \
                 finish"
            ),
            Err(why) => write!(f, "; nothing is saved ({why})"),
        }
    }
}

impl std::error::Error for Interrupted {}

/// Ctrl-C or SIGTERM during `--check-mpfr`, after the outputs were written (exit status 130).
#[derive(Debug, thiserror::Error)]
#[error(
    "the MPFR check was interrupted after {done} of {total} pixels; the image and the counts \
     are complete and written"
)]
pub struct CheckInterrupted {
    pub done: usize,
    pub total: usize,
}

/// `--min-agreement` not met (exit status 3); the outputs are written.
#[derive(Debug, thiserror::Error)]
#[error(
    "{agree} of {sampled} sampled pixels agree with MPFR ({percent:.2} %), below \
     --min-agreement {min}; the image and the counts are written"
)]
pub struct CheckFailed {
    pub agree: usize,
    pub sampled: usize,
    pub percent: f64,
    pub min: f64,
}

/// A progress bar of `total` `unit`s with the elapsed time and an ETA.
pub(crate) fn progress_bar(total: usize, unit: &str) -> indicatif::ProgressBar {
    let b = indicatif::ProgressBar::new(total as u64);
    b.set_style(
        indicatif::ProgressStyle::with_template(&format!(
            "{{bar:40}} {{pos}}/{{len}} {unit}  {{elapsed_precise}} elapsed, ETA {{eta}}"
        ))
        .expect("valid template"),
    );
    b
}

/// Set by the Ctrl-C / SIGTERM handler; renders stop at the next batch of rows.
pub(crate) static CANCEL: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

pub(crate) fn install_interrupt_handler() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if CANCEL.swap(true, std::sync::atomic::Ordering::SeqCst) {
                // A second interrupt: stop now (atomic outputs leave at most a temp file).
                std::process::exit(130);
            }
        });
    });
}

/// A fully determined image: what `rerender` reads back.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub spec: RenderSpec,
    pub colouring: Colouring,
    /// Samples per pixel, averaged in linear light (`--samples`).
    pub samples: u32,
}

impl Job {
    /// The parameter text stored in the PNG (`key = "value"` lines, exact decimals).
    pub fn to_text(&self) -> String {
        let s = &self.spec;
        let p = &s.params;
        let mut lines = vec![
            ("version", PARAMS_VERSION.to_string()),
            ("plane", s.plane.name().to_string()),
            ("scheme", p.kind.name().to_string()),
            ("n", p.n.to_string()),
            ("alpha", p.alpha.to_string()),
            ("beta", p.beta.to_string()),
            ("gamma", p.gamma.to_string()),
            ("jungck_s", p.s.to_string()),
            ("jungck_t", p.t.to_string()),
        ];
        match &s.plane {
            Plane::Julia { c } => lines.push(("c", c.to_string())),
            Plane::Mandelbrot { z0 } => lines.push(("z0", z0.to_string())),
        }
        lines.extend([
            ("center", s.view.center.to_string()),
            ("radius", s.view.radius.to_string()),
            ("width", s.view.width.to_string()),
            ("height", s.view.height.to_string()),
            ("max_iter", s.max_iter.to_string()),
        ]);
        if let Some(b) = &s.bailout {
            lines.push(("bailout", b.to_string()));
        }
        let col = &self.colouring;
        lines.push(("palette", col.palette.name().to_string()));
        if !col.palette.is_built_in() {
            lines.push(("gradient", col.palette.to_line()));
        }
        lines.extend([
            ("scale", col.scale.name().to_string()),
            ("period", format!("{}", col.period)),
        ]);
        if col.shading != Shading::Counts {
            lines.push(("colour", col.shading.name().to_string()));
        }
        if self.samples > 1 {
            lines.push(("samples", self.samples.to_string()));
        }
        if col.shading == Shading::Slope {
            lines.push(("light_angle", format!("{}", col.light_angle)));
            lines.push(("light_strength", format!("{}", col.light_strength)));
        }
        lines
            .into_iter()
            .map(|(k, v)| format!("{k} = \"{v}\"\n"))
            .collect()
    }

    /// Parses a parameter file (TOML: `key = "value"` or numbers; the format of
    /// [`Job::to_text`]); every value goes through the same validation as the command line.
    pub fn from_text(text: &str) -> Result<Job, UsageError> {
        let table: toml::Table = text.parse().map_err(|e: toml::de::Error| {
            UsageError(format!("parameters are not valid TOML: {}", e.message()))
        })?;
        let mut map = std::collections::BTreeMap::new();
        for (k, v) in &table {
            let v = match v {
                toml::Value::String(s) => s.clone(),
                toml::Value::Integer(i) => i.to_string(),
                toml::Value::Float(f) => f.to_string(),
                other => {
                    return Err(UsageError(format!(
                        "parameter {k:?}: expected a string or a number, found {}",
                        other.type_str()
                    )));
                }
            };
            map.insert(k.clone(), v);
        }
        const KNOWN: [&str; 25] = [
            "version",
            "plane",
            "scheme",
            "n",
            "alpha",
            "beta",
            "gamma",
            "jungck_s",
            "jungck_t",
            "c",
            "z0",
            "center",
            "radius",
            "width",
            "height",
            "max_iter",
            "bailout",
            "palette",
            "gradient",
            "scale",
            "period",
            "colour",
            "light_angle",
            "light_strength",
            "samples",
        ];
        if let Some(k) = map.keys().find(|k| !KNOWN.contains(&k.as_str())) {
            return Err(UsageError(format!(
                "unknown parameter {k:?} in the stored parameters"
            )));
        }
        let get = |k: &str| {
            map.get(k)
                .cloned()
                .ok_or_else(|| UsageError(format!("the stored parameters lack {k:?}")))
        };
        let bad = |k: &str, e: String| UsageError(format!("stored parameter {k}: {e}"));
        let version: u32 = get("version")?
            .parse()
            .map_err(|_| bad("version", "not a number".into()))?;
        if version > PARAMS_VERSION {
            return Err(UsageError(format!(
                "the image was written by a newer jungck (parameters version {version}; this one \
                 reads up to {PARAMS_VERSION})"
            )));
        }
        let dec = |k: &str| crate::args::parse_decimal(&get(k)?).map_err(|e| bad(k, e));
        let cx = |k: &str| parse_complex(&get(k)?).map_err(|e| bad(k, e));
        let kind: SchemeKind =
            crate::args::parse_scheme(&get("scheme")?).map_err(|e| bad("scheme", e))?;
        let n = crate::args::parse_degree(&get("n")?).map_err(|e| bad("n", e))?;
        let params = SchemeParams::new(kind, n, dec("alpha")?, dec("beta")?, dec("gamma")?)?
            .with_jungck_s(cx("jungck_s")?, cx("jungck_t")?)?;
        let plane = match get("plane")?.as_str() {
            "julia" => Plane::Julia { c: cx("c")? },
            "mandelbrot" => Plane::Mandelbrot { z0: cx("z0")? },
            other => {
                return Err(bad(
                    "plane",
                    format!("{other:?} is not julia or mandelbrot"),
                ));
            }
        };
        let side = |k: &str| parse_side(&get(k)?).map_err(|e| bad(k, e));
        let view = View {
            center: cx("center")?,
            radius: parse_positive(&get("radius")?).map_err(|e| bad("radius", e))?,
            width: side("width")?,
            height: side("height")?,
            map: jungck_render::PixelMap::Grid,
        };
        let max_iter = parse_max_iter(&get("max_iter")?).map_err(|e| bad("max_iter", e))?;
        let bailout = match map.get("bailout") {
            Some(b) => Some(parse_positive(b).map_err(|e| bad("bailout", e))?),
            None => None,
        };
        let name = get("palette")?;
        let palette = match map.get("gradient") {
            Some(g) => Palette::from_line(&name, g).map_err(|e| bad("gradient", e))?,
            None => Palette::built_in(&name).ok_or_else(|| {
                bad(
                    "palette",
                    format!(
                        "{name:?} is not built in ({}) and no gradient is stored",
                        Palette::NAMES.join(", ")
                    ),
                )
            })?,
        };
        let opt = |k: &str, default: &str| map.get(k).cloned().unwrap_or_else(|| default.into());
        let colouring = Colouring {
            palette,
            scale: parse_scale(&get("scale")?).map_err(|e| bad("scale", e))?,
            period: parse_period(&get("period")?).map_err(|e| bad("period", e))?,
            interior: [0, 0, 0],
            shading: parse_shading(&opt("colour", "counts")).map_err(|e| bad("colour", e))?,
            light_angle: parse_angle(&opt("light_angle", "45"))
                .map_err(|e| bad("light_angle", e))?,
            light_strength: parse_strength(&opt("light_strength", "1"))
                .map_err(|e| bad("light_strength", e))?,
        };
        Ok(Job {
            spec: RenderSpec {
                params,
                plane,
                view,
                max_iter,
                bailout,
            },
            colouring,
            samples: parse_samples(&opt("samples", "1")).map_err(|e| bad("samples", e))?,
        })
    }
}

/// The PNG bytes (with parameters) and the counts of a finished render (one sample per pixel).
pub fn encode_job(job: &Job, counts: &jungck_render::Counts) -> Result<Vec<u8>> {
    encode_image(
        job,
        &jungck_render::colour::colourize(counts, &job.colouring),
    )
}

/// The PNG bytes of a coloured image of `job`, with its parameters.
pub fn encode_image(job: &Job, img: &image::RgbImage) -> Result<Vec<u8>> {
    let text = job.to_text();
    let software = format!("jungck {}", env!("CARGO_PKG_VERSION"));
    encode_png_with_text(img, &[(PARAMS_KEY, &text), ("Software", &software)])
        .map_err(|e| anyhow::anyhow!("PNG encoding failed: {e}"))
}

/// Renders a job in one go (the paper's figures).
pub fn render_job(job: &Job) -> Result<(Vec<u8>, jungck_render::Counts)> {
    let opts = RenderOptions::engine(Engine::F64);
    let counts = Renderer::new(&job.spec, &opts, None)
        .and_then(|r| r.render())
        .map_err(|e| UsageError(e.to_string()))?;
    let png = encode_job(job, &counts)?;
    Ok((png, counts))
}

/// Seconds between checkpoints of a long render.
const CHECKPOINT_EVERY: std::time::Duration = std::time::Duration::from_secs(20);

impl RunArgs {
    /// The renderer's options these arguments ask for.
    pub fn render_options(&self) -> RenderOptions {
        let deep = DeepOptions::default();
        RenderOptions {
            engine: self.engine,
            deep: DeepOptions {
                precision: self.precision,
                bla_epsilon: self.bla_epsilon.unwrap_or(deep.bla_epsilon),
                series: !self.no_series,
                settle: !self.no_settle,
                ..deep
            },
            memory_limit: self.max_memory.unwrap_or_else(default_memory_limit),
            ..RenderOptions::default()
        }
    }
}

/// The checkpoint of an interrupted render of `job` if `--resume` asks for it and there is
/// one; an empty render otherwise.
fn resume_state(job: &Job, cp: &Path, text: &str, run: &RunArgs, de: bool) -> Result<Partial> {
    if run.resume {
        match std::fs::read(cp) {
            Ok(bytes) => {
                let (saved, p) = checkpoint::load(&bytes)
                    .map_err(|e| UsageError(format!("{}: {e}", cp.display())))?;
                if saved != text {
                    return Err(UsageError(format!(
                        "{} belongs to a different render (its parameters differ from this \
                         command's); delete it or repeat the original command",
                        cp.display()
                    ))
                    .into());
                }
                if p.counts.de.is_empty() == de {
                    return Err(UsageError(format!(
                        "{} was saved {} distance estimates; repeat the original command \
                         ({} --de and shading by them) or delete it",
                        cp.display(),
                        if de { "without" } else { "with" },
                        if de { "without" } else { "with" }
                    ))
                    .into());
                }
                return Ok(p);
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if !run.quiet {
                    eprintln!(
                        "no checkpoint {}: starting from the first row",
                        cp.display()
                    );
                }
            }
            Err(e) => return Err(UsageError(format!("cannot read {}: {e}", cp.display())).into()),
        }
    }
    Ok(Partial::new_unchecked(&job.spec, de))
}

/// What a render writes, by the options that name it.
struct Outputs<'a> {
    /// The PNG.
    out: &'a Path,
    counts: Option<&'a Path>,
    de: Option<&'a Path>,
    exr: Option<&'a Path>,
    save_params: Option<&'a Path>,
}

impl Outputs<'_> {
    /// Checks every output up front (see [`check_outputs`]); `--check-mpfr` prints its report
    /// on standard output, so no output may go there beside it. Returns the checkpoint path:
    /// beside a PNG that is a file, none for a PNG that is streamed (`-`, a pipe, a device).
    fn check(&self, run: &RunArgs) -> Result<Option<std::path::PathBuf>, UsageError> {
        let mut list = vec![("--out", self.out)];
        list.extend(self.counts.map(|p| ("--counts", p)));
        list.extend(self.de.map(|p| ("--de", p)));
        list.extend(self.exr.map(|p| ("--exr", p)));
        list.extend(self.save_params.map(|p| ("--save-params", p)));
        if run.check_mpfr.is_some() {
            list.push(("--check-mpfr (its report)", crate::args::printed()));
        }
        let dests = check_outputs(&list)?;
        let cp = dests[0]
            .is_file()
            .then(|| checkpoint::checkpoint_path(self.out));
        if run.resume && cp.is_none() {
            return Err(UsageError(format!(
                "--resume needs --out to name a file ({} is not one): the checkpoint is kept \
                 beside it",
                self.out.display()
            )));
        }
        Ok(cp)
    }
}

/// Why an output that is not a file has no checkpoint.
const NO_CHECKPOINT: &str = "the image is streamed, not a file, so no checkpoint is kept";

/// Renders `job` into its outputs, resumable and interruptible: a checkpoint of the finished
/// rows is kept beside a PNG file while it runs and on Ctrl-C, and removed when the outputs are
/// in place. Nothing is written over an output until the render is complete (but the
/// parameters, which are known at once).
fn write_outputs(job: &Job, outs: &Outputs, run: &RunArgs) -> Result<()> {
    let cp = outs.check(run)?;
    save_params(job, outs.save_params)?;
    let mut opts = run.render_options();
    opts.de = outs.de.is_some() || outs.exr.is_some() || job.colouring.shading.needs_de();
    let text = job.to_text();
    // The image's size and memory first: the checkpoint is read into an image of the view.
    job.spec
        .view
        .validate_common(opts.memory_limit)
        .map_err(|e| UsageError(e.to_string()))?;
    let mut partial = match &cp {
        Some(cp) => resume_state(job, cp, &text, run, opts.de)?,
        None => Partial::new_unchecked(&job.spec, opts.de),
    };
    install_interrupt_handler();
    let start = std::time::Instant::now();
    let engine = opts.engine.resolve(&job.spec);
    if run.verbose && engine != Engine::F64 {
        eprintln!("computing the reference orbits ({} engine)", engine.name());
    }
    let renderer = match Renderer::new(&job.spec, &opts, Some(&CANCEL)) {
        Ok(r) => r,
        Err(RenderError::Cancelled) => {
            return Err(Interrupted {
                done: partial.rows_done(),
                total: partial.done.len(),
                checkpoint: Err("interrupted before the first row"),
            }
            .into());
        }
        Err(e) => return Err(UsageError(e.to_string()).into()),
    };
    let skipped_early = renderer.stats().deep.map_or(0, |d| d.tables_skipped);
    warn_skipped_tables(&renderer.stats(), 0, opts.memory_limit);
    let total = partial.done.len();
    let bar = std::sync::OnceLock::<indicatif::ProgressBar>::new();
    let last_cp = std::sync::Mutex::new(std::time::Instant::now());
    let cp_error = std::sync::Mutex::new(None::<String>);
    let after = |p: &Partial| {
        if !run.quiet && start.elapsed().as_secs_f64() > 1.0 {
            let b = bar.get_or_init(|| progress_bar(total, "rows"));
            b.set_position(p.rows_done() as u64);
        }
        let mut last = last_cp.lock().expect("not poisoned");
        if let Some(cp) = cp
            .as_deref()
            .filter(|_| last.elapsed() > CHECKPOINT_EVERY && !p.is_complete())
        {
            if let Err(e) = checkpoint::save(cp, &text, p) {
                *cp_error.lock().expect("not poisoned") = Some(e.to_string());
            }
            *last = std::time::Instant::now();
        }
    };
    let ctl = RenderControl {
        cancel: Some(&CANCEL),
        after_batch: Some(&after),
        ..RenderControl::default()
    };
    let complete = renderer
        .render_into(&mut partial, &ctl)
        .map_err(|e| UsageError(e.to_string()))?;
    if let Some(b) = bar.get() {
        b.finish_and_clear();
    }
    if let Some(e) = cp_error.lock().expect("not poisoned").take() {
        eprintln!("warning: could not write the checkpoint: {e}");
    }
    if !complete {
        let checkpoint = match &cp {
            Some(cp) => {
                checkpoint::save(cp, &text, &partial)?;
                Ok(cp.display().to_string())
            }
            None => Err(NO_CHECKPOINT),
        };
        return Err(Interrupted {
            done: partial.rows_done(),
            total,
            checkpoint,
        }
        .into());
    }
    let counts = partial.into_counts();
    let img = supersample(job, &renderer, &counts, run)?;
    let render_secs = start.elapsed().as_secs_f64();
    let png = encode_image(job, &img)?;
    // A reader of standard output that stopped early does not keep the other outputs from
    // being written; the run then ends as quietly as a Unix filter does.
    let mut closed = None;
    let mut write = |p: &Path, bytes: &[u8]| match jungck_render::write_bytes_atomic(p, bytes) {
        Err(e) if e.is_closed_stdout() => {
            closed = Some(e);
            Ok(())
        }
        r => r,
    };
    if let Some(p) = outs.counts {
        write(p, &npy_u32(&counts.counts, counts.height, counts.width))?;
    }
    if let Some(p) = outs.de {
        write(
            p,
            &npy_f32(&counts.de_lengths(), counts.height, counts.width),
        )?;
    }
    if let Some(p) = outs.exr {
        let bytes = jungck_render::rawexr::encode(&counts, &text).map_err(|message| {
            jungck_render::OutputError::Encode {
                path: p.to_path_buf(),
                message,
            }
        })?;
        write(p, &bytes)?;
    }
    write(outs.out, &png)?;
    if let Some(cp) = &cp {
        let _ = std::fs::remove_file(cp);
    }
    if let Some(e) = closed {
        return Err(e.into());
    }
    let stats = renderer.stats();
    warn_skipped_tables(&stats, skipped_early, opts.memory_limit);
    if run.verbose {
        let write_secs = start.elapsed().as_secs_f64() - render_secs;
        eprintln!(
            "{stats}\n{}x{} pixels, {} iterations in {render_secs:.3} s ({:.3e} it/s); colouring \
             and writing {write_secs:.3} s",
            counts.width,
            counts.height,
            counts.iterations,
            counts.iterations as f64 / render_secs.max(1e-9)
        );
    }
    if let Some(n) = run.check_mpfr {
        check_mpfr(job, run, &counts, n, opts.memory_limit)?;
    }
    Ok(())
}

/// The image of a finished render: its counts' colours, averaged with `job.samples − 1` more
/// samples per pixel at [`sample_offset`]s, each rendered on `renderer`'s references
/// ([`Renderer::displaced`]) and added as it finishes. Interrupted, nothing is written; a
/// checkpoint of the centre samples that is already on disk stays for `--resume`.
fn supersample(
    job: &Job,
    renderer: &Renderer,
    counts: &jungck_render::Counts,
    run: &RunArgs,
) -> Result<image::RgbImage> {
    use jungck_render::colour::{Samples, sample_offset};
    let mut acc = Samples::new(counts, &job.colouring);
    let extra = job.samples.saturating_sub(1);
    let start = std::time::Instant::now();
    let bar = std::sync::OnceLock::<indicatif::ProgressBar>::new();
    for i in 1..=extra {
        let (dx, dy) = sample_offset(i);
        let r = renderer.displaced(dx, dy);
        let mut p = r.partial();
        let ctl = RenderControl {
            cancel: Some(&CANCEL),
            ..RenderControl::default()
        };
        let complete = r
            .render_into(&mut p, &ctl)
            .map_err(|e| UsageError(e.to_string()))?;
        if !complete {
            return Err(Interrupted {
                done: (i - 1) as usize,
                total: extra as usize,
                checkpoint: Err("interrupted while supersampling: the samples are redone"),
            }
            .into());
        }
        acc.add(&p.into_counts());
        if !run.quiet && start.elapsed().as_secs_f64() > 1.0 {
            bar.get_or_init(|| progress_bar(extra as usize, "samples"))
                .set_position(u64::from(i));
        }
    }
    if let Some(b) = bar.get() {
        b.finish_and_clear();
    }
    Ok(acc.image())
}

/// Says so when references beyond the first `already` reported ran without a BLA table
/// (it did not fit in the memory limit): the render is right but slower than it could be.
pub(crate) fn warn_skipped_tables(stats: &RenderStats, already: u32, limit: u64) {
    let Some(st) = &stats.deep else { return };
    if st.tables_skipped > already {
        eprintln!(
            "warning: {} reference(s) run without a BLA table: the largest needs {} MiB, more \
             than the memory limit ({} MiB) leaves beside the orbits. Their pixels take plain \
             perturbation steps (slower; counts as with --engine perturbation); raise \
             --max-memory to use BLA",
            st.tables_skipped - already,
            st.skipped_table_mib,
            limit >> 20
        );
    }
}

/// Disagreeing pixels `--check-mpfr` lists one by one.
const LISTED_DISAGREEMENTS: usize = 20;

/// `--check-mpfr N`: sampled pixels of the finished image against direct MPFR, reported on
/// standard output (it is what the user asked for, so `-q` does not silence it).
fn check_mpfr(
    job: &Job,
    run: &RunArgs,
    counts: &jungck_render::Counts,
    n: usize,
    limit: u64,
) -> Result<()> {
    let start = std::time::Instant::now();
    let total = n.min(counts.counts.len());
    let done = std::sync::atomic::AtomicUsize::new(0);
    let bar = std::sync::OnceLock::<indicatif::ProgressBar>::new();
    let after = |d: usize| {
        done.fetch_max(d, std::sync::atomic::Ordering::Relaxed);
        if !run.quiet && start.elapsed().as_secs_f64() > 1.0 {
            bar.get_or_init(|| progress_bar(total, "MPFR pixels"))
                .set_position(d as u64);
        }
    };
    let ctl = CheckControl {
        cancel: Some(&CANCEL),
        after_pixel: Some(&after),
    };
    let outcome = check_against_mpfr(&job.spec, run.precision, counts, n, limit, &ctl);
    if let Some(b) = bar.get() {
        b.finish_and_clear();
    }
    let check = match outcome {
        Ok(Some(c)) => c,
        Ok(None) | Err(RenderError::Cancelled) => {
            return Err(CheckInterrupted {
                done: done.into_inner(),
                total,
            }
            .into());
        }
        Err(e) => return Err(UsageError(e.to_string()).into()),
    };
    outln!(
        "MPFR check ({} bits): {} of {} sampled pixels agree ({:.2} %) in {:.1} s",
        check.bits,
        check.agreeing(),
        check.sampled,
        check.percent(),
        start.elapsed().as_secs_f64()
    )?;
    for d in check.disagreements.iter().take(LISTED_DISAGREEMENTS) {
        outln!(
            "  row {}, col {}: count {}, MPFR {}",
            d.row,
            d.col,
            d.count,
            d.mpfr
        )?;
    }
    if check.disagreements.len() > LISTED_DISAGREEMENTS {
        outln!(
            "  … and {} more",
            check.disagreements.len() - LISTED_DISAGREEMENTS
        )?;
    }
    match run.min_agreement {
        Some(min) if (check.agreeing() as f64) * 100.0 < min * check.sampled as f64 => {
            Err(CheckFailed {
                agree: check.agreeing(),
                sampled: check.sampled,
                percent: check.percent(),
                min,
            }
            .into())
        }
        _ => Ok(()),
    }
}

pub(crate) fn save_params(job: &Job, path: Option<&Path>) -> Result<()> {
    if let Some(p) = path {
        jungck_render::write_bytes_atomic(p, job.to_text().as_bytes())?;
    }
    Ok(())
}

fn load_params(path: &Path) -> Result<Job, UsageError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        UsageError(format!(
            "cannot read the parameter file {}: {e}",
            path.display()
        ))
    })?;
    Job::from_text(&text).map_err(|e| UsageError(format!("{}: {}", path.display(), e.0)))
}

fn job_from(image: &ImageArgs, plane: Plane) -> Result<Job> {
    let params = image.scheme.params()?;
    let mut spec = RenderSpec {
        params,
        plane,
        view: View {
            center: ComplexDecimal::zero(),
            radius: Decimal::one(),
            width: image.width,
            height: image.height,
            map: jungck_render::PixelMap::Grid,
        },
        max_iter: image.max_iter,
        bailout: image.bailout.clone(),
    };
    let limit = image.run.max_memory.unwrap_or_else(default_memory_limit);
    // Refuse impossible sizes before the framing pre-pass.
    spec.view
        .validate_common(limit)
        .map_err(|e| UsageError(e.to_string()))?;
    spec.view = match (&image.center, &image.radius) {
        (Some(c), Some(r)) => View {
            center: c.clone(),
            radius: r.clone(),
            width: image.width,
            height: image.height,
            map: jungck_render::PixelMap::Grid,
        },
        (None, None) => auto_frame(&spec, image.width, image.height, limit)
            .map_err(|e| UsageError(e.to_string()))?,
        _ => {
            return Err(UsageError(
                "give both --center and --radius, or neither for automatic framing".into(),
            )
            .into());
        }
    };
    // The f64 engine must resolve the pixels; the deep engines check the view themselves.
    if image.run.engine == Engine::F64 {
        spec.view
            .validate(limit)
            .map_err(|e| UsageError(e.to_string()))?;
    }
    Ok(Job {
        spec,
        colouring: Colouring {
            palette: image.palette.clone(),
            scale: image.scale,
            period: image.period.unwrap_or_else(|| default_period(image.scale)),
            interior: [0, 0, 0],
            shading: image.colour,
            light_angle: image.light_angle,
            light_strength: image.light_strength,
        },
        samples: image.samples,
    })
}

/// Options that a parameter file fixes: giving one of them with --params is refused, so that
/// nothing the user typed is silently ignored.
const FROM_PARAMS: [&str; 22] = [
    "scheme",
    "n",
    "alpha",
    "beta",
    "gamma",
    "s",
    "t",
    "center",
    "radius",
    "width",
    "height",
    "max_iter",
    "bailout",
    "palette",
    "scale",
    "period",
    "z0",
    "c",
    "colour",
    "light_angle",
    "light_strength",
    "samples",
];

pub(crate) fn plane_job(image: &ImageArgs, plane: Plane, given: &[&str]) -> Result<Job> {
    let Some(path) = &image.params else {
        return job_from(image, plane);
    };
    if let Some(flag) = given.iter().find(|g| FROM_PARAMS.contains(g)) {
        return Err(UsageError(format!(
            "--{} conflicts with --params {}: the parameter file fixes it (edit the file instead)",
            flag.replace('_', "-"),
            path.display()
        ))
        .into());
    }
    let job = load_params(path)?;
    if job.spec.plane.name() != plane.name() {
        return Err(UsageError(format!(
            "{} describes a {} render, not a {} one",
            path.display(),
            job.spec.plane.name(),
            plane.name()
        ))
        .into());
    }
    Ok(job)
}

fn run_image(image: &ImageArgs, job: &Job, default_out: &str) -> Result<()> {
    let out = image.out.clone().unwrap_or_else(|| default_out.into());
    let outs = Outputs {
        out: &out,
        counts: image.counts.as_deref(),
        de: image.de.as_deref(),
        exr: image.exr.as_deref(),
        save_params: image.save_params.as_deref(),
    };
    write_outputs(job, &outs, &image.run)?;
    if !image.run.quiet {
        eprintln!("wrote {} ({})", shown(&out), describe(job));
    }
    Ok(())
}

/// An output path as messages show it (`-` is standard output).
fn shown(p: &Path) -> String {
    if jungck_render::is_stdout(p) {
        "the image to standard output".into()
    } else {
        p.display().to_string()
    }
}

/// The job and run options of `jungck <plane> --key=value …`, parsed by the command line's own
/// parser (its defaults, ranges and wording) and framed as the command frames them: a server
/// request is this invocation, so it renders the CLI's numbers. `plane` is `mandelbrot` or
/// `julia`; the options must be render options (no outputs, no parameter files).
pub fn job_from_options(
    plane: &str,
    options: &[(String, String)],
) -> Result<(Job, RunArgs), UsageError> {
    use crate::args::parse_options;
    let anyhow_usage = |e: anyhow::Error| match e.downcast::<UsageError>() {
        Ok(u) => u,
        Err(e) => UsageError(format!("{e:#}")),
    };
    let (image, plane) = match plane {
        "mandelbrot" => {
            let a: MandelbrotArgs = parse_options("mandelbrot", options)?;
            (a.image, Plane::Mandelbrot { z0: a.z0 })
        }
        "julia" => {
            let a: JuliaArgs = parse_options("julia", options)?;
            (a.image, Plane::Julia { c: a.c })
        }
        other => {
            return Err(UsageError(format!(
                "invalid plane {other:?}: must be mandelbrot or julia"
            )));
        }
    };
    let job = job_from(&image, plane).map_err(anyhow_usage)?;
    Ok((job, image.run))
}

/// `given`: the ids of the options typed on the command line (to check against --params).
pub fn mandelbrot(a: &MandelbrotArgs, given: &[&str]) -> Result<()> {
    let job = plane_job(&a.image, Plane::Mandelbrot { z0: a.z0.clone() }, given)?;
    run_image(&a.image, &job, "mandelbrot.png")
}

pub fn julia(a: &JuliaArgs, given: &[&str]) -> Result<()> {
    let job = plane_job(&a.image, Plane::Julia { c: a.c.clone() }, given)?;
    run_image(&a.image, &job, "julia.png")
}

fn describe(job: &Job) -> String {
    job.spec.view.caption()
}

pub fn rerender(a: &RerenderArgs) -> Result<()> {
    let bytes = std::fs::read(&a.image)
        .with_context(|| format!("cannot read {}", a.image.display()))
        .map_err(|e| UsageError(format!("{e:#}")))?;
    let texts =
        read_png_text(&bytes).map_err(|e| UsageError(format!("{}: {e}", a.image.display())))?;
    let text = texts
        .iter()
        .find(|(k, _)| k == PARAMS_KEY)
        .map(|(_, v)| v.clone())
        .ok_or_else(|| {
            UsageError(format!(
                "{} carries no jungck parameters (no {PARAMS_KEY:?} text chunk)",
                a.image.display()
            ))
        })?;
    let job = Job::from_text(&text)?;
    let out = a.out.clone().unwrap_or_else(|| {
        let stem = a
            .image
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("image");
        a.image.with_file_name(format!("{stem}-rerender.png"))
    });
    let outs = Outputs {
        out: &out,
        counts: a.counts.as_deref(),
        de: a.de.as_deref(),
        exr: a.exr.as_deref(),
        save_params: a.save_params.as_deref(),
    };
    write_outputs(&job, &outs, &a.run)?;
    if !a.run.quiet {
        eprintln!("wrote {}", shown(&out));
    }
    Ok(())
}

/// The parameter-file loader: round trips, and no panic on any text (run long with
/// `PROPTEST_CASES=… cargo test --release -p jungck-cli --bin jungck fuzz_`).
#[cfg(test)]
mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn sample() -> Job {
        Job {
            spec: RenderSpec {
                params: SchemeParams::jungck_ishikawa(3, "0.4", "0.6").unwrap(),
                plane: Plane::Julia {
                    c: "-0.2+0.5i".parse().unwrap(),
                },
                view: View {
                    center: "-1.7497219838672733402845167860981408+0.0000000000000000318721498132i"
                        .parse()
                        .unwrap(),
                    radius: "0.25".parse().unwrap(),
                    width: 320,
                    height: 200,
                    map: jungck_render::PixelMap::Grid,
                },
                max_iter: 777,
                bailout: Some("100".parse().unwrap()),
            },
            samples: 1,
            colouring: Colouring::default(),
        }
    }

    #[test]
    fn parameter_text_round_trips_exactly() {
        let job = sample();
        assert_eq!(Job::from_text(&job.to_text()).unwrap(), job);
    }

    proptest! {
        #[test]
        fn fuzz_any_text(s in "\\PC{0,300}") {
            let _ = Job::from_text(&s);
        }

        #[test]
        fn fuzz_edited_parameter_files(line in 0usize..25, junk in "[ -~]{0,40}") {
            let text = sample().to_text();
            let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
            let n = lines.len();
            lines[line % n] = junk;
            let _ = Job::from_text(&lines.join("\n"));
        }
    }
}
