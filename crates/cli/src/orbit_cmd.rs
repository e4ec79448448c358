//! `jungck orbit`: one orbit, printed as a table, CSV or JSON, optionally plotted.

use crate::args::{
    Format, PrecisionArgs, SchemeArgs, UsageError, parse_complex, parse_iterations, parse_positive,
};
use crate::numbers::{WithReal, with_real};
use crate::report::{OrbitReport, orbit_report};
use anyhow::Result;
use clap::Args;
use jungck_core::decimal::{ComplexDecimal, Decimal};
use jungck_core::orbit::OrbitOptions;
use jungck_core::real::Real;
use std::path::PathBuf;

/// Memory an orbit report may take before it is refused.
const MAX_REPORT_BYTES: u64 = 4 << 30;

#[derive(Args, Debug)]
pub struct OrbitArgs {
    #[command(flatten)]
    pub scheme: SchemeArgs,
    /// The parameter c of T(z) = z^n + c, e.g. 0.1 or -0.5+0.25i.
    #[arg(long, default_value = "0.1", value_parser = parse_complex, allow_hyphen_values = true)]
    pub c: ComplexDecimal,
    /// Starting point x_0 (write negative values as --z0=-0.3+0.7i or --z0 -0.3+0.7i).
    #[arg(long, default_value = "-0.3124999945+0.7942708667i", value_parser = parse_complex, allow_hyphen_values = true)]
    pub z0: ComplexDecimal,
    /// Number of scheme steps (the orbit has iterations + 1 points: x_0 ..= x_N).
    #[arg(long, default_value = "24", value_parser = parse_iterations, allow_hyphen_values = true)]
    pub iterations: usize,
    /// Stop once |x_k − x_{k−1}| < tol.
    #[arg(long, value_parser = parse_positive, allow_hyphen_values = true)]
    pub tol: Option<Decimal>,
    /// Escape radius; only a value above the proven radius takes effect.
    #[arg(long, value_parser = parse_positive, allow_hyphen_values = true)]
    pub bailout: Option<Decimal>,
    #[command(flatten)]
    pub precision: PrecisionArgs,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Decimals of the paper's column |Re x_k| (printed as the paper does: rounded to 5 decimals,
    /// then cut; x_0 is the typed z0, truncated).
    #[arg(long, default_value_t = 4, value_parser = clap::value_parser!(u8).range(0..=40))]
    pub decimals: u8,
    /// Show the intermediate stages (y_k, z_k) in the table.
    #[arg(long)]
    pub stages: bool,
    /// Write the output to this file (atomically) instead of standard output.
    #[arg(long, allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
    /// Draw |x_k| against k into this PNG (`-` for standard output, with --out naming a file).
    #[arg(long, allow_hyphen_values = true)]
    pub plot: Option<PathBuf>,
}

struct Compute<'a> {
    args: &'a OrbitArgs,
    params: jungck_core::SchemeParams,
    digits: usize,
}

impl WithReal for Compute<'_> {
    type Output = OrbitReport;
    fn run<R: Real>(self, ctx: R::Ctx) -> OrbitReport {
        let opts = OrbitOptions {
            iterations: self.args.iterations,
            tol: self.args.tol.clone(),
            bailout: self.args.bailout.clone(),
        };
        orbit_report::<R>(
            &self.params,
            &self.args.c,
            &self.args.z0,
            &opts,
            &ctx,
            self.digits,
            usize::from(self.args.decimals),
        )
    }
}

pub fn run(args: &OrbitArgs) -> Result<()> {
    let params = args.scheme.params()?;
    let (nt, digits) = args.precision.resolve()?;
    // Refuse before computing what could not be held: every point keeps 2 + 2·stages numbers
    // and as many decimal strings of `digits` characters.
    let stages = jungck_core::scheme::stages(params.kind) as u64;
    let per_point = (2 + 2 * stages) * (u64::from(nt.bits()) / 8 + 32 + 2 * digits as u64 + 64);
    let need = (args.iterations as u64 + 1) * per_point;
    if need > MAX_REPORT_BYTES {
        return Err(UsageError(format!(
            "an orbit of {} iterations at {} bits needs about {} MiB (limit {} MiB): lower \
             --iterations or the precision",
            args.iterations,
            nt.bits(),
            need >> 20,
            MAX_REPORT_BYTES >> 20
        ))
        .into());
    }
    let mut outputs = vec![match &args.out {
        Some(p) => ("--out", p.as_path()),
        None => ("the table (printed without --out)", crate::args::printed()),
    }];
    if let Some(p) = &args.plot {
        outputs.push(("--plot", p));
    }
    crate::args::check_outputs(&outputs)?;
    let report = with_real(
        nt,
        Compute {
            args,
            params,
            digits,
        },
    );
    let text = match args.format {
        Format::Table => report.table(args.stages),
        Format::Csv => report.csv(),
        Format::Json => report.json(),
    };
    match &args.out {
        Some(p) => jungck_render::write_bytes_atomic(p, text.as_bytes())?,
        None => crate::out::print(format_args!("{text}"))?,
    }
    if let Some(p) = &args.plot {
        report.plot().save_png(p)?;
    }
    Ok(())
}
