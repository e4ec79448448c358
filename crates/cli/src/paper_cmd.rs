//! `jungck paper`: the seed paper's orbit tables recomputed beside the printed values.

use crate::args::parse_precision;
use anyhow::{Context, Result};
use clap::Args;
use jungck_core::paper::{PaperTable, RowCheck, TABLES};
use jungck_mpfr::Mpfr;
use jungck_render::plot::{LinePlot, Series};
use jungck_render::write_bytes_atomic;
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
    s.push_str("| row | k | paper | ours | match | truncated (NOTES.md reading) | Re x_k |\n");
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

fn plot(t: &TableResult) -> LinePlot {
    let ours = t
        .mpfr
        .iter()
        .map(|r| {
            (
                (r.row - 1) as f64,
                r.exact_re.parse::<f64>().unwrap_or(f64::NAN).abs(),
            )
        })
        .collect();
    let printed = t
        .mpfr
        .iter()
        .map(|r| {
            (
                (r.row - 1) as f64,
                r.printed.parse::<f64>().unwrap_or(f64::NAN),
            )
        })
        .collect();
    LinePlot {
        title: format!("{}: |Re x_k| (blue) and the paper (red)", t.table.id),
        x_label: "k".into(),
        y_label: "|Re x_k|".into(),
        series: vec![
            Series {
                points: printed,
                color: [210, 40, 40],
            },
            Series {
                points: ours,
                color: [31, 90, 180],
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
        "# The seed paper's orbit tables, recomputed\n\n\
         | table | rows | match the paper | match plain truncation | f64 = MPFR |\n\
         |---|---:|---:|---:|:---:|\n",
    );
    println!(
        "{:<16} {:>5} {:>8} {:>10} {:>6}",
        "table", "rows", "match", "truncated", "f64"
    );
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
        println!("{id:<16} {n:>5} {ok:>8} {tr:>10} {f:>6}");
    }
    summary.push_str(
        "\nThe paper printed every computed value rounded to 5 decimals and cut the 4-decimal \
         tables to 4; row 1 is z0 as typed. Plain truncation of the exact value (the reading of \
         shared/seed/NOTES.md) misses the rows just below a digit boundary.\n",
    );
    write(&args.out.join("tables.md"), &summary)?;
    println!("wrote {}", args.out.join("tables.md").display());
    Ok(())
}
