//! `jungck mandelbrot`, `jungck julia` and `jungck rerender`: escape-time images, their raw
//! counts as NPY, and parameters embedded in the PNG so an image can be made again exactly.

use crate::args::{SchemeArgs, UsageError, parse_complex, parse_positive};
use anyhow::{Context, Result};
use clap::Args;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::{SchemeKind, SchemeParams};
use jungck_render::colour::{Colouring, Palette, Scale, colourize};
use jungck_render::frame::auto_frame;
use jungck_render::npy::npy_u32;
use jungck_render::pngmeta::{PARAMS_KEY, encode_png_with_text, read_png_text};
use jungck_render::view::{MAX_SIDE, default_memory_limit};
use jungck_render::{EngineOptions, Plane, RenderSpec, View, render};
use std::path::{Path, PathBuf};

/// Version of the parameter text stored in PNGs; newer files are refused with a clear error.
const PARAMS_VERSION: u32 = 1;

fn parse_side(s: &str) -> Result<u32, String> {
    let msg = || format!("must be a whole number of pixels from 1 to {MAX_SIDE}");
    let v: u64 = s.trim().parse().map_err(|_| msg())?;
    if !(1..=u64::from(MAX_SIDE)).contains(&v) {
        return Err(msg());
    }
    Ok(v as u32)
}

fn parse_max_iter(s: &str) -> Result<u32, String> {
    let msg = || format!("must be a whole number from 1 to {}", u32::MAX - 1);
    let v: u64 = s.trim().parse().map_err(|_| msg())?;
    if !(1..u64::from(u32::MAX)).contains(&v) {
        return Err(msg());
    }
    Ok(v as u32)
}

fn parse_palette(s: &str) -> Result<Palette, String> {
    s.parse()
}
fn parse_scale(s: &str) -> Result<Scale, String> {
    s.parse()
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
    /// classic, fire, ocean or grey.
    #[arg(long, default_value = "classic", value_parser = parse_palette)]
    pub palette: Palette,
    /// linear, log or histogram.
    #[arg(long, default_value = "histogram", value_parser = parse_scale)]
    pub scale: Scale,
    /// Iterations per palette cycle (linear scale; cycles per 8 units of ln(1+count) for log).
    #[arg(long, default_value = "32", value_parser = parse_positive, allow_hyphen_values = true)]
    pub period: Decimal,
    /// The PNG to write (atomically).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the raw counts as a NumPy <u4 array of shape (height, width).
    #[arg(long)]
    pub counts: Option<PathBuf>,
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
    /// Where to write the new PNG (default: IMAGE-rerender.png beside it).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Also write the raw counts.
    #[arg(long)]
    pub counts: Option<PathBuf>,
}

/// A fully determined image: what `rerender` reads back.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    pub spec: RenderSpec,
    pub colouring: Colouring,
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
        lines.extend([
            ("palette", self.colouring.palette.name().to_string()),
            ("scale", self.colouring.scale.name().to_string()),
            ("period", format!("{}", self.colouring.period)),
        ]);
        lines
            .into_iter()
            .map(|(k, v)| format!("{k} = \"{v}\"\n"))
            .collect()
    }

    /// Parses [`Job::to_text`]'s format; every value goes through the same validation as the
    /// command line.
    pub fn from_text(text: &str) -> Result<Job, UsageError> {
        let mut map = std::collections::BTreeMap::new();
        for (i, line) in text.lines().enumerate() {
            let line = line.trim();
            if line.is_empty() || line.starts_with('#') {
                continue;
            }
            let (k, v) = line.split_once('=').ok_or_else(|| {
                UsageError(format!(
                    "parameters line {}: expected key = \"value\"",
                    i + 1
                ))
            })?;
            let v = v.trim().trim_matches('"').to_string();
            map.insert(k.trim().to_string(), v);
        }
        const KNOWN: [&str; 20] = [
            "version", "plane", "scheme", "n", "alpha", "beta", "gamma", "jungck_s", "jungck_t",
            "c", "z0", "center", "radius", "width", "height", "max_iter", "bailout", "palette",
            "scale", "period",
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
        };
        let max_iter = parse_max_iter(&get("max_iter")?).map_err(|e| bad("max_iter", e))?;
        let bailout = match map.get("bailout") {
            Some(b) => Some(parse_positive(b).map_err(|e| bad("bailout", e))?),
            None => None,
        };
        let colouring = Colouring {
            palette: parse_palette(&get("palette")?).map_err(|e| bad("palette", e))?,
            scale: parse_scale(&get("scale")?).map_err(|e| bad("scale", e))?,
            period: get("period")?
                .parse()
                .map_err(|_| bad("period", "not a number".into()))?,
            interior: [0, 0, 0],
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
        })
    }
}

/// The PNG bytes (with parameters) and the counts of a job.
pub fn render_job(job: &Job) -> Result<(Vec<u8>, jungck_render::Counts)> {
    let counts = render(&job.spec, EngineOptions::default(), default_memory_limit())
        .map_err(|e| UsageError(e.to_string()))?;
    let img = colourize(&counts, &job.colouring);
    let text = job.to_text();
    let software = format!("jungck {}", env!("CARGO_PKG_VERSION"));
    let png = encode_png_with_text(&img, &[(PARAMS_KEY, &text), ("Software", &software)])
        .map_err(|e| anyhow::anyhow!("PNG encoding failed: {e}"))?;
    Ok((png, counts))
}

fn write_outputs(job: &Job, out: &Path, counts_path: Option<&Path>) -> Result<()> {
    for p in std::iter::once(out).chain(counts_path) {
        jungck_render::check_writable(p).map_err(|e| UsageError(e.to_string()))?;
    }
    let (png, counts) = render_job(job)?;
    if let Some(p) = counts_path {
        jungck_render::write_bytes_atomic(
            p,
            &npy_u32(&counts.counts, counts.height, counts.width),
        )?;
    }
    jungck_render::write_bytes_atomic(out, &png)?;
    Ok(())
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
        },
        max_iter: image.max_iter,
        bailout: image.bailout.clone(),
    };
    let limit = default_memory_limit();
    // Refuse impossible sizes before the framing pre-pass.
    spec.view
        .validate(limit)
        .map_err(|e| UsageError(e.to_string()))?;
    spec.view = match (&image.center, &image.radius) {
        (Some(c), Some(r)) => View {
            center: c.clone(),
            radius: r.clone(),
            width: image.width,
            height: image.height,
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
    spec.view
        .validate(limit)
        .map_err(|e| UsageError(e.to_string()))?;
    let period: f64 = image.period.to_string().parse().unwrap_or(32.0);
    Ok(Job {
        spec,
        colouring: Colouring {
            palette: image.palette,
            scale: image.scale,
            period,
            interior: [0, 0, 0],
        },
    })
}

pub fn mandelbrot(a: &MandelbrotArgs) -> Result<()> {
    let job = job_from(&a.image, Plane::Mandelbrot { z0: a.z0.clone() })?;
    let out = a
        .image
        .out
        .clone()
        .unwrap_or_else(|| "mandelbrot.png".into());
    write_outputs(&job, &out, a.image.counts.as_deref())?;
    eprintln!("wrote {} ({})", out.display(), describe(&job));
    Ok(())
}

pub fn julia(a: &JuliaArgs) -> Result<()> {
    let job = job_from(&a.image, Plane::Julia { c: a.c.clone() })?;
    let out = a.image.out.clone().unwrap_or_else(|| "julia.png".into());
    write_outputs(&job, &out, a.image.counts.as_deref())?;
    eprintln!("wrote {} ({})", out.display(), describe(&job));
    Ok(())
}

fn describe(job: &Job) -> String {
    format!(
        "center {} radius {}",
        job.spec.view.center, job.spec.view.radius
    )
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
    write_outputs(&job, &out, a.counts.as_deref())?;
    eprintln!("wrote {}", out.display());
    Ok(())
}
