//! The `jungck` command.

mod args;
mod bench_cmd;
mod numbers;
mod orbit_cmd;
mod out;
mod paper_cmd;
mod points_cmd;
mod render_cmd;
mod report;
mod serve;
mod zoom_cmd;

use clap::{CommandFactory, FromArgMatches, Parser, Subcommand};
use std::process::ExitCode;

/// Jungck–Ishikawa fractals: orbits, fixed points, renders and deep zooms of the iteration
/// schemes of fixed-point theory applied to T(z) = z^n + c.
#[derive(Parser, Debug)]
#[command(name = "jungck", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Compute one orbit x_0 = z0, x_k+1 = F(x_k) in f32, f64 or MPFR (default: the paper's
    /// quadratic Table 1).
    Orbit(Box<orbit_cmd::OrbitArgs>),
    /// Regenerate the paper's tables and figures beside our values, with plots.
    Paper(paper_cmd::PaperArgs),
    /// Render a Relative Superior Mandelbrot set (pixel = c) to PNG, optionally with raw counts.
    Mandelbrot(Box<render_cmd::MandelbrotArgs>),
    /// Render a Relative Superior Julia set (pixel = x_0) to PNG, optionally with raw counts.
    Julia(Box<render_cmd::JuliaArgs>),
    /// Render again, exactly, the image whose parameters a jungck PNG carries.
    Rerender(render_cmd::RerenderArgs),
    /// All n fixed points of T (roots of z^n - z + c) to any number of certified digits, with
    /// the scheme's multiplier and class at each.
    FixedPoints(Box<points_cmd::FixedPointsArgs>),
    /// How many scheme steps the orbit of z0 needs to come within tol of a fixed point, and the
    /// observed contraction ratio against the multiplier.
    Converge(Box<points_cmd::ConvergeArgs>),
    /// Cycles of exact period q of the scheme step F (all of them, or the one near a guess).
    Cycle(Box<points_cmd::CycleArgs>),
    /// A parameter c where the orbit of z0 is periodic with exact period q, by Newton in c.
    Nucleus(Box<points_cmd::NucleusArgs>),
    /// Measure on this machine what a scheme step costs in each number type and what each
    /// render engine delivers, and how far each can be trusted against MPFR.
    Bench(Box<bench_cmd::BenchArgs>),
    /// Explore the sets in a browser: a local server with the explorer page and an HTTP API
    /// that renders exactly what the CLI renders.
    Serve(serve::ServeArgs),
    /// A zoom video into a view: exponential-map strips rendered once on shared references,
    /// resampled into frames (H.264 through ffmpeg, PNG frames, counts, EXR strips).
    Zoom(zoom_cmd::ZoomArgs),
}

fn main() -> ExitCode {
    let parsed = Cli::command()
        .try_get_matches()
        .and_then(|m| Cli::from_arg_matches(&m).map(|cli| (cli, m)));
    let (cli, matches) = match parsed {
        Ok(cli) => cli,
        Err(e) => {
            use clap::error::ErrorKind;
            if matches!(
                e.kind(),
                ErrorKind::DisplayHelp
                    | ErrorKind::DisplayVersion
                    | ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand
            ) {
                let _ = e.print();
                return if e.kind() == ErrorKind::DisplayHelpOnMissingArgumentOrSubcommand {
                    ExitCode::from(2)
                } else {
                    ExitCode::SUCCESS
                };
            }
            eprintln!("error: {}", args::clap_message(&e));
            return ExitCode::from(2);
        }
    };
    let result = match &cli.command {
        Command::Orbit(a) => orbit_cmd::run(a),
        Command::Paper(a) => paper_cmd::run(a),
        Command::Mandelbrot(a) => render_cmd::mandelbrot(a, &typed(&matches, "mandelbrot")),
        Command::Julia(a) => render_cmd::julia(a, &typed(&matches, "julia")),
        Command::Rerender(a) => render_cmd::rerender(a),
        Command::FixedPoints(a) => points_cmd::fixed_points(a),
        Command::Converge(a) => points_cmd::converge(a),
        Command::Cycle(a) => points_cmd::cycle(a),
        Command::Nucleus(a) => points_cmd::nucleus(a),
        Command::Bench(a) => bench_cmd::run(a),
        Command::Serve(a) => serve::run(a),
        Command::Zoom(a) => zoom_cmd::run(a, &typed_zoom(&matches)),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e)
            if e.downcast_ref::<out::Closed>().is_some()
                || e.downcast_ref::<jungck_render::OutputError>()
                    .is_some_and(|o| o.is_closed_stdout()) =>
        {
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<render_cmd::Interrupted>().is_some()
                || e.downcast_ref::<render_cmd::CheckInterrupted>().is_some()
                || e.downcast_ref::<zoom_cmd::Interrupted>().is_some()
            {
                ExitCode::from(130)
            } else if e.downcast_ref::<render_cmd::CheckFailed>().is_some() {
                ExitCode::from(3)
            } else if e.downcast_ref::<args::UsageError>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::FAILURE
            }
        }
    }
}

/// The ids of the options of `sub` that were typed on the command line (not defaults).
fn typed<'a>(matches: &'a clap::ArgMatches, sub: &str) -> Vec<&'a str> {
    typed_in(matches.subcommand_matches(sub))
}

/// [`typed`] for `jungck zoom <plane>`.
fn typed_zoom(matches: &clap::ArgMatches) -> Vec<&str> {
    typed_in(
        matches
            .subcommand_matches("zoom")
            .and_then(|z| z.subcommand().map(|(_, m)| m)),
    )
}

fn typed_in(m: Option<&clap::ArgMatches>) -> Vec<&str> {
    let Some(m) = m else {
        return Vec::new();
    };
    m.ids()
        .map(|id| id.as_str())
        .filter(|id| m.value_source(id) == Some(clap::parser::ValueSource::CommandLine))
        .collect()
}
