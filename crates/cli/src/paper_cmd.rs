//! `jungck paper`: the orbit tables of "New Julia and Mandelbrot Sets for Jungck Ishikawa
//! Iterates" (Joshi, Chauhan and Negi) recomputed beside the printed values, and its figures.

use crate::args::parse_precision;
use crate::out::outln;
use crate::render_cmd::{Job, render_job};
use anyhow::{Context, Result};
use clap::Args;
use jungck_core::paper::{FIGURES, FigurePlane, PaperFigure, PaperTable, RowCheck, TABLES};
use jungck_mpfr::Mpfr;
use jungck_plot::{LinePlot, Series, Style};
use jungck_render::frame::auto_frame;
use jungck_render::write_bytes_atomic;
use jungck_render::{Plane, RenderSpec};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct PaperArgs {
    /// Directory to write into (created if missing).
    #[arg(long, default_value = "paper")]
    pub out: PathBuf,
    /// MPFR precision of the reference orbits, in bits.
    #[arg(long, default_value = "256", value_parser = parse_precision)]
    pub precision: u32,
    /// Size of each figure in pixels.
    #[arg(long, default_value = "600", value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub width: u32,
    #[arg(long, default_value = "450", value_parser = clap::value_parser!(u32).range(16..=8192))]
    pub height: u32,
    /// Iteration limit of the figures.
    #[arg(long, default_value = "500", value_parser = clap::value_parser!(u32).range(1..=1_000_000))]
    pub max_iter: u32,
}

/// One rendered figure and its measured symmetries.
struct FigureResult {
    fig: &'static PaperFigure,
    view: String,
    symmetries: Vec<(String, f64)>,
}

/// Renders every figure of the paper, framed automatically, and measures its symmetries on the
/// count arrays: the mirror c ↦ c̄ (z ↦ z̄ for Julia sets with real c) and, for Mandelbrot sets,
/// rotation by 2π/(n−1) (n ≥ 3).
fn figures(args: &PaperArgs) -> Result<Vec<FigureResult>> {
    use jungck_render::colour::Colouring;
    use jungck_render::symmetry::{MIRROR, measure, rotation};
    let dir = args.out.join("figures");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let limit = jungck_render::view::default_memory_limit();
    let mut out = Vec::new();
    // A progress bar on standard error (drawn only on a terminal): the figures take seconds.
    let bar = indicatif::ProgressBar::new(FIGURES.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} figures, ETA {eta}")
            .expect("valid template"),
    );
    for fig in &FIGURES {
        bar.inc(1);
        let params = jungck_core::SchemeParams::jungck_ishikawa(fig.n, fig.alpha, fig.beta)?;
        let plane = match fig.plane {
            FigurePlane::Julia => Plane::Julia {
                c: fig.c.parse().expect("valid c"),
            },
            FigurePlane::Mandelbrot => Plane::Mandelbrot {
                z0: jungck_core::ComplexDecimal::zero(),
            },
        };
        let mut spec = RenderSpec {
            params,
            plane,
            view: jungck_render::View {
                center: jungck_core::ComplexDecimal::zero(),
                radius: jungck_core::Decimal::one(),
                width: args.width,
                height: args.height,
                map: jungck_render::PixelMap::Grid,
            },
            max_iter: args.max_iter,
            bailout: None,
        };
        spec.view = auto_frame(&spec, args.width, args.height, limit)?;
        let job = Job {
            spec: spec.clone(),
            colouring: Colouring::default(),
            samples: 1,
        };
        let (png, counts) = render_job(&job)?;
        write_bytes_atomic(&dir.join(format!("{}.png", fig.id)), &png)?;
        let mut symmetries = vec![(
            "mirror".to_string(),
            measure(&spec, &counts, MIRROR, limit)?,
        )];
        if fig.plane == FigurePlane::Mandelbrot && fig.n >= 3 {
            let name = format!("rotation by 2pi/{}", fig.n - 1);
            symmetries.push((name, measure(&spec, &counts, rotation(fig.n - 1), limit)?));
        }
        out.push(FigureResult {
            fig,
            view: spec.view.caption(),
            symmetries,
        });
    }
    bar.finish_and_clear();
    Ok(out)
}

fn html_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

fn index_html(tables: &[TableResult], figs: &[FigureResult]) -> String {
    let mut h = String::from(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>jungck: New Julia and \
         Mandelbrot Sets for Jungck Ishikawa Iterates, reproduced</title>\n<style>body{font-family:sans-serif;max-width:1300px;margin:auto}\
         figure{display:inline-block;margin:8px;width:400px;vertical-align:top}\
         img{width:100%}figcaption{font-size:13px}</style></head><body>\n\
         <h1>New Julia and Mandelbrot Sets for Jungck Ishikawa Iterates, reproduced</h1>\n\
         <h2>Orbit tables</h2>\n<p>Every table recomputed in MPFR beside the printed values: \
         <a href=\"tables.md\">tables.md</a>.</p>\n",
    );
    for t in tables {
        let id = t.table.id;
        let ok = t.mpfr.iter().filter(|r| r.matches()).count();
        let _ = writeln!(
            h,
            "<figure><img src=\"tables/{id}.png\" alt=\"{id}\"><figcaption>{} — {ok}/{} rows \
             match (<a href=\"tables/{id}.md\">table</a>)</figcaption></figure>",
            html_escape(t.table.caption),
            t.mpfr.len()
        );
    }
    h.push_str("<h2>Julia and Mandelbrot figures</h2>\n<p>Symmetry: fraction of pixels whose count equals the count at the mirrored (rotated) point, measured on the count arrays.</p>\n");
    for f in figs {
        let sym: Vec<String> = f
            .symmetries
            .iter()
            .map(|(n, v)| format!("{n}: {:.4}%", 100.0 * v))
            .collect();
        let _ = writeln!(
            h,
            "<figure><img src=\"figures/{id}.png\" alt=\"{id}\"><figcaption>{}<br>{}<br>{}</figcaption></figure>",
            html_escape(f.fig.caption),
            html_escape(&f.view),
            html_escape(&sym.join(", ")),
            id = f.fig.id
        );
    }
    h.push_str("</body></html>\n");
    h
}

struct TableResult {
    table: &'static PaperTable,
    mpfr: Vec<RowCheck>,
    f64_agrees: bool,
}

fn markdown(t: &TableResult, bits: u32) -> String {
    let tb = t.table;
    let mut s = format!("# {}\n\n", tb.caption);
    let _ = writeln!(
        s,
        "Scheme jungck-ishikawa (S z = z), n = {}, alpha = {}, beta = {}, c = {}, z0 = {}.\n\
         Row r is x_(r-1); the column is |Re x_k| printed as the paper prints (rounded to 5 \
         decimals, cut to {}). Reference: MPFR at {bits} bits; f64 gives the same printed \
         values: {}.\n",
        tb.n,
        tb.alpha,
        tb.beta,
        tb.c,
        tb.z0,
        tb.decimals,
        if t.f64_agrees { "yes" } else { "no" }
    );
    if let Some(r) = tb.remark {
        let _ = writeln!(s, "Note: {r}.\n");
    }
    s.push_str("| row | k | paper | ours | match | truncated | Re x_k |\n");
    s.push_str("|---:|---:|---:|---:|:---:|---:|---:|\n");
    for r in &t.mpfr {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} |",
            r.row,
            r.row - 1,
            r.printed,
            r.ours,
            if r.matches() { "=" } else { "**≠**" },
            r.truncated,
            r.exact_re
        );
    }
    s
}

fn csv(t: &TableResult) -> String {
    let mut s = String::from("row,k,paper,ours,match,truncated,re\n");
    for r in &t.mpfr {
        let _ = writeln!(
            s,
            "{},{},{},{},{},{},{}",
            r.row,
            r.row - 1,
            r.printed,
            r.ours,
            r.matches(),
            r.truncated,
            r.exact_re
        );
    }
    s
}

/// The table's figure: the paper's printed values as rings and ours printed the same way (the
/// rounded-then-cut form that matches the paper) as a line through them, so that agreement
/// shows as every ring threaded; where a value differs the line misses its ring.
fn plot(t: &TableResult) -> LinePlot {
    let points = |f: &dyn Fn(&jungck_core::paper::RowCheck) -> &str| {
        t.mpfr
            .iter()
            .map(|r| ((r.row - 1) as f64, f(r).parse::<f64>().unwrap_or(f64::NAN)))
            .collect()
    };
    let matched = t.mpfr.iter().filter(|r| r.matches()).count();
    LinePlot {
        title: format!(
            "{}: |Re x_k| as printed ({matched} of {} rows agree)",
            t.table.id,
            t.mpfr.len()
        ),
        x_label: "k".into(),
        y_label: "|Re x_k|".into(),
        series: vec![
            Series {
                points: points(&|r| r.printed),
                color: [210, 40, 40],
                label: "the paper".into(),
                style: Style::Rings,
            },
            Series {
                points: points(&|r| &r.ours),
                color: [31, 90, 180],
                label: format!(
                    "ours, printed to {} decimals as the paper prints",
                    t.table.decimals
                ),
                style: Style::Line,
            },
        ],
        log_y: false,
        width: 900,
        height: 500,
    }
}

fn write(path: &Path, text: &str) -> Result<()> {
    Ok(write_bytes_atomic(path, text.as_bytes())?)
}

pub fn run(args: &PaperArgs) -> Result<()> {
    let dir = args.out.join("tables");
    std::fs::create_dir_all(&dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let results: Vec<TableResult> = TABLES
        .iter()
        .map(|table| {
            let mpfr = table.reproduce::<Mpfr>(&args.precision);
            let f = table.reproduce::<f64>(&());
            let f64_agrees = mpfr.iter().zip(&f).all(|(a, b)| a.ours == b.ours);
            TableResult {
                table,
                mpfr,
                f64_agrees,
            }
        })
        .collect();
    let mut summary = String::from(
        "# The orbit tables of \"New Julia and Mandelbrot Sets for Jungck Ishikawa Iterates\", \
         recomputed\n\n\
         | table | rows | match the paper | match plain truncation | f64 = MPFR |\n\
         |---|---:|---:|---:|:---:|\n",
    );
    outln!(
        "{:<16} {:>5} {:>8} {:>10} {:>6}",
        "table",
        "rows",
        "match",
        "truncated",
        "f64"
    )?;
    for t in &results {
        let id = t.table.id;
        write(&dir.join(format!("{id}.md")), &markdown(t, args.precision))?;
        write(&dir.join(format!("{id}.csv")), &csv(t))?;
        plot(t).save_png(&dir.join(format!("{id}.png")))?;
        let ok = t.mpfr.iter().filter(|r| r.matches()).count();
        let tr = t.mpfr.iter().filter(|r| r.truncated == r.printed).count();
        let n = t.mpfr.len();
        let f = if t.f64_agrees { "yes" } else { "no" };
        let _ = writeln!(
            summary,
            "| [{id}](tables/{id}.md) | {n} | {ok} | {tr} | {f} |"
        );
        outln!("{id:<16} {n:>5} {ok:>8} {tr:>10} {f:>6}")?;
    }
    summary.push_str(
        "\nThe paper printed every computed value rounded to 5 decimals and cut the 4-decimal \
         tables to 4; row 1 is z0 as typed. Plain truncation of the exact value, the other \
         natural reading, misses the rows just below a digit boundary.\n",
    );
    write(&args.out.join("tables.md"), &summary)?;
    outln!("wrote {}", args.out.join("tables.md").display())?;
    let figs = figures(args)?;
    let mut sym = String::from(
        "# Symmetry of the paper's figures, measured\n\n\
         Fraction of pixels whose escape count equals the count at the image point under the \
         symmetry (the view rendered again with every pixel mapped by it).\n\n\
         | figure | view | symmetry | matching pixels |\n|---|---|---|---:|\n",
    );
    outln!("{:<16} {:<26} {:>10}", "figure", "symmetry", "match")?;
    for f in &figs {
        for (name, v) in &f.symmetries {
            let _ = writeln!(
                sym,
                "| {} | {} | {name} | {:.4}% |",
                f.fig.id,
                f.view,
                100.0 * v
            );
            outln!("{:<16} {:<26} {:>9.4}%", f.fig.id, name, 100.0 * v)?;
        }
    }
    write(&args.out.join("symmetry.md"), &sym)?;
    write(&args.out.join("index.html"), &index_html(&results, &figs))?;
    outln!("wrote {}", args.out.join("index.html").display())?;
    Ok(())
}
