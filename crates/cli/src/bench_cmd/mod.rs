//! `jungck bench`: what each number type and engine costs on this machine, and how far each
//! can be trusted against MPFR, as tables, JSON or CSV and as a markdown report with plots.
//!
//! The kernels are the library's own (the generic scheme `Machine`, the render engines); this
//! module only times them, compares them with MPFR and writes what it found.

mod accuracy;
mod cost;
mod engines;
mod output;
mod timing;

use crate::args::{Format, UsageError, parse_whole};
use anyhow::Result;
use clap::Args;
use std::io::IsTerminal;
use std::path::PathBuf;

pub use output::Results;

#[derive(Args, Debug)]
pub struct BenchArgs {
    /// Short samples, fewer radii and orbit steps: finishes in well under 30 s.
    #[arg(long)]
    pub quick: bool,
    /// What standard output gets: tables, CSV sections, or one JSON object (its
    /// "iteration_cost" list is the stable contract).
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
    /// Also write a markdown report, PNG plots, JSON and CSV into this folder (created if
    /// missing; files are replaced atomically).
    #[arg(long)]
    pub report: Option<PathBuf>,
    /// Width of the engine and depth-study images (default 24 with --quick, 64 without;
    /// direct MPFR renders every pixel of the depth study, so large sides take long).
    #[arg(long, value_parser = crate::args::parse_side)]
    pub width: Option<u32>,
    /// Height of those images (default three quarters of the width).
    #[arg(long, value_parser = crate::args::parse_side)]
    pub height: Option<u32>,
    /// Threads of the "all threads" measurements (default: every core).
    #[arg(long, value_parser = parse_threads)]
    pub threads: Option<usize>,
    /// No progress lines on standard error.
    #[arg(long, short)]
    pub quiet: bool,
}

fn parse_threads(s: &str) -> Result<usize, String> {
    parse_whole(s, 1, 1024, " of threads").map(|v| v as usize)
}

/// What one run measures; `--quick` shrinks every part.
#[derive(Clone, Debug)]
pub struct Plan {
    pub quick: bool,
    pub budget: timing::Budget,
    pub threads: usize,
    pub width: u32,
    pub height: u32,
    pub engine_radius: &'static str,
    pub engine_samples: usize,
    pub mpfr_samples: usize,
    pub orbit_steps: usize,
    pub radii: &'static [&'static str],
    pub fixed_point_steps: usize,
}

const RADII_QUICK: [&str; 9] = [
    "1", "1e-6", "1e-12", "1e-14", "1e-16", "1e-20", "1e-40", "1e-100", "1e-320",
];
const RADII_FULL: [&str; 16] = [
    "1", "1e-3", "1e-6", "1e-9", "1e-12", "1e-13", "1e-14", "1e-15", "1e-16", "1e-18", "1e-20",
    "1e-40", "1e-80", "1e-160", "1e-300", "1e-320",
];

impl Plan {
    pub fn new(args: &BenchArgs) -> Result<Plan, UsageError> {
        let width = args.width.unwrap_or(if args.quick { 24 } else { 64 });
        let height = args.height.unwrap_or((width * 3 / 4).max(2));
        let threads = args
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        Ok(Plan {
            quick: args.quick,
            budget: if args.quick {
                timing::Budget::QUICK
            } else {
                timing::Budget::FULL
            },
            threads,
            width,
            height,
            engine_radius: "1e-9",
            engine_samples: if args.quick { 3 } else { 7 },
            mpfr_samples: if args.quick { 1 } else { 3 },
            orbit_steps: if args.quick { 1000 } else { 4000 },
            radii: if args.quick {
                &RADII_QUICK
            } else {
                &RADII_FULL
            },
            fixed_point_steps: 20_000,
        })
    }
}

/// Digits of the Julia view's centre: enough for the deepest radius studied.
const CENTER_DIGITS: usize = 340;

/// Runs every measurement of `plan`.
pub fn measure(plan: &Plan, quiet: bool) -> Result<Results> {
    let show = !quiet && std::io::stderr().is_terminal();
    let progress = |what: &str| {
        if show {
            eprint!("\r\x1b[Kbench: {what}");
        }
    };
    let cost = cost::iteration_cost(&plan.budget, plan.threads, progress)?;
    let julia = engines::julia_view(CENTER_DIGITS)?;
    let misiurewicz = engines::misiurewicz_view();
    let engine_spec = julia.spec(
        &plan.engine_radius.parse().expect("a decimal literal"),
        plan.width,
        plan.height,
    );
    let engine_rows = engines::engine_throughput(
        &engine_spec,
        plan.threads,
        plan.engine_samples,
        plan.mpfr_samples,
        progress,
    )?;
    let orbits = accuracy::orbit_cases()
        .iter()
        .map(|c| {
            progress(&format!("orbit {}", c.name));
            accuracy::orbit_agreement(c, plan.orbit_steps)
        })
        .collect();
    let mut depth = Vec::new();
    for v in [&julia, &misiurewicz] {
        depth.extend(accuracy::depth_study(
            v,
            plan.radii,
            plan.width,
            plan.height,
            progress,
        )?);
    }
    progress("fixed points");
    let fixed_points = accuracy::fixed_point_study(plan.fixed_point_steps)?;
    if show {
        eprint!("\r\x1b[K");
    }
    Ok(Results {
        plan: plan.clone(),
        kernel: jungck_render::engine::KernelChoice::select(jungck_render::Isa::Auto).name(),
        cost: cost.rows,
        precision_steps: cost.precision_steps,
        host: cost.timings.host_json(),
        rounds: cost.timings.rounds(),
        engine_view: engine_spec,
        engine_view_name: julia.name.clone(),
        engines: engine_rows,
        orbits,
        depth,
        fixed_points,
    })
}

pub fn run(args: &BenchArgs) -> Result<()> {
    let plan = Plan::new(args)?;
    if let Some(dir) = &args.report {
        output::check_report_dir(dir)?;
    }
    let results = measure(&plan, args.quiet)?;
    if let Some(dir) = &args.report {
        results.write_report(dir)?;
    }
    let text = match args.format {
        Format::Table => results.table(),
        Format::Json => {
            let mut s = serde_json::to_string_pretty(&results.json())?;
            s.push('\n');
            s
        }
        Format::Csv => results.csv(),
    };
    crate::out::print(format_args!("{text}"))?;
    Ok(())
}
