//! Every numeric parameter of every command, fed values drawn across the whole decimal range:
//! zero and negative zero, subnormal-sized and past f64's range (1e±400), far past any range
//! (1e±100000), integer edges (2^32, 2^64), complex mixtures, and pseudo-random decimals from a
//! fixed seed (so a failure repeats). Each run must end with status 0, 1 or 2 (never a panic's
//! 101 or a signal), with no "panicked" on standard error, within [`LIMIT`].
//!
//! `paper` and `bench` are whole jobs (a minute or more at any size), so a run of theirs that
//! is still working at [`JOB_LIMIT`] is stopped and counts as accepted; what they parse is the
//! same parsers the render commands use, which run to the end here.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::Mutex;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// Longest a case may take.
const LIMIT: Duration = Duration::from_secs(60);
/// Where a `paper` or `bench` run that is still working is stopped.
const JOB_LIMIT: Duration = Duration::from_secs(5);

/// Values every option gets.
const EDGES: &[&str] = &[
    "0",
    "-0",
    "1",
    "-1",
    "0.5",
    "2",
    "3",
    "65",
    "1e-400",
    "-1e-400",
    "1e400",
    "-1e400",
    "1e-100000",
    "1e100000",
    "4.9e-324",
    "2.2e-308",
    "1e-310",
    "1.7976931348623157e308",
    "2e308",
    "1e145",
    "1e-300",
    "1e300",
    "4294967294",
    "4294967295",
    "4294967296",
    "18446744073709551616",
    "1e400i",
    "1e-400+1e400i",
    "-1e100000-1e-100000i",
    "nan",
    "inf",
    "",
];

/// Pseudo-random decimals: sign, 1 to 17 digits, an exponent within ±400 or ±100000, and
/// sometimes an imaginary part.
fn drawn(seed: u64, count: usize) -> Vec<String> {
    let mut x = seed ^ 0x9E37_79B9_7F4A_7C15;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let number = |next: &mut dyn FnMut() -> u64| {
        let digits = 1 + (next() % 17) as usize;
        let mantissa: String = (0..digits)
            .map(|_| char::from(b'0' + (next() % 10) as u8))
            .collect();
        let span = if next().is_multiple_of(2) {
            400
        } else {
            100_000
        };
        let e = (next() % (2 * span + 1)) as i64 - span as i64;
        let sign = if next().is_multiple_of(3) { "-" } else { "" };
        format!("{sign}{mantissa}e{e}")
    };
    (0..count)
        .map(|_| {
            let re = number(&mut next);
            if next().is_multiple_of(4) {
                let im = number(&mut next);
                let sep = if im.starts_with('-') { "" } else { "+" };
                format!("{re}{sep}{im}i")
            } else {
                re
            }
        })
        .collect()
}

struct Case {
    args: Vec<String>,
    /// A whole job: stopping it at [`JOB_LIMIT`] is fine.
    job: bool,
}

fn scratch() -> PathBuf {
    let d = std::env::temp_dir().join(format!("jungck-edges-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The commands, each with a cheap base invocation and the numeric options to vary.
fn cases(d: &Path) -> Vec<Case> {
    let out = d.join("out.png").display().to_string();
    let small = ["--width", "16", "--height", "12", "--max-iter", "50", "-q"];
    let scheme = ["n", "alpha", "beta", "gamma", "jungck-s", "jungck-t"];
    let run = [
        "max-memory",
        "precision",
        "bla-epsilon",
        "check-mpfr",
        "period",
        "bailout",
        "width",
        "height",
        "max-iter",
    ];
    let mut families: Vec<(Vec<String>, Vec<&str>, bool)> = Vec::new();
    let v = |a: &[&str]| a.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    for (plane, point) in [("julia", "c"), ("mandelbrot", "z0")] {
        let mut base = v(&[plane]);
        base.extend(v(&small));
        base.extend(v(&["--out", &out]));
        // Automatic framing, which turns the parameters into a window.
        let mut opts: Vec<&str> = scheme.to_vec();
        opts.extend([point, "bailout", "max-iter"]);
        families.push((base.clone(), opts, false));
        // An explicit window.
        let mut explicit = base.clone();
        explicit.extend(v(&["--center", "0", "--radius", "2"]));
        let mut opts: Vec<&str> = scheme.to_vec();
        opts.extend(run);
        opts.push(point);
        families.push((explicit.clone(), opts, false));
        let mut centred = base.clone();
        centred.extend(v(&["--radius", "1e-30"]));
        families.push((centred, vec!["center"], false));
        let mut sized = base.clone();
        sized.extend(v(&["--center", "-0.75"]));
        families.push((sized, vec!["radius"], false));
        let mut checked = explicit;
        checked.extend(v(&["--check-mpfr", "4"]));
        families.push((checked, vec!["min-agreement"], false));
    }
    // rerender reads a PNG written here first.
    let png = d.join("source.png");
    let made = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(["julia", "--width", "16", "--height", "12", "-q", "--out"])
        .arg(&png)
        .status()
        .unwrap();
    assert!(made.success());
    families.push((
        v(&["rerender", &png.display().to_string(), "-q", "--out", &out]),
        vec![
            "max-memory",
            "precision",
            "bla-epsilon",
            "check-mpfr",
            "min-agreement",
        ],
        false,
    ));
    let mut point_opts: Vec<&str> = scheme.to_vec();
    point_opts.extend(["c", "digits"]);
    families.push((v(&["fixed-points"]), point_opts.clone(), false));
    families.push((
        v(&["converge", "--max-iter", "200"]),
        [point_opts.as_slice(), &["z0", "tol", "max-iter"]].concat(),
        false,
    ));
    families.push((
        v(&["cycle", "--period", "1"]),
        [point_opts.as_slice(), &["period", "near"]].concat(),
        false,
    ));
    families.push((
        v(&["nucleus", "--period", "3", "--near=-0.1+0.6i"]),
        [scheme.as_slice(), &["z0", "period", "near", "digits"]].concat(),
        false,
    ));
    families.push((
        v(&["orbit", "--iterations", "3"]),
        [
            scheme.as_slice(),
            &[
                "c",
                "z0",
                "iterations",
                "tol",
                "bailout",
                "precision",
                "digits",
                "decimals",
            ],
        ]
        .concat(),
        false,
    ));
    let paper_dir = d.join("paper").display().to_string();
    families.push((
        v(&[
            "paper",
            "--out",
            &paper_dir,
            "--width",
            "16",
            "--height",
            "16",
            "--max-iter",
            "20",
        ]),
        vec!["precision", "width", "height", "max-iter"],
        true,
    ));
    families.push((
        v(&["bench", "--quick", "-q", "--width", "4", "--height", "3"]),
        vec!["width", "height", "threads"],
        true,
    ));
    let mut out_cases = Vec::new();
    for (k, (base, opts, job)) in families.into_iter().enumerate() {
        for (j, opt) in opts.iter().enumerate() {
            let values = EDGES
                .iter()
                .map(|s| s.to_string())
                .chain(drawn((k * 100 + j) as u64, 8));
            // The option replaces the base's own value (clap refuses an option given twice).
            let flag = format!("--{opt}");
            let mut kept = Vec::new();
            let mut skip = false;
            for a in &base {
                if skip {
                    skip = false;
                } else if *a == flag {
                    skip = true;
                } else {
                    kept.push(a.clone());
                }
            }
            for value in values {
                let mut args = kept.clone();
                args.push(format!("{flag}={value}"));
                out_cases.push(Case { args, job });
            }
        }
    }
    out_cases
}

/// Runs one case; `Err` says what went wrong.
fn run(case: &Case) -> Result<(), String> {
    let mut child = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(&case.args)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| e.to_string())?;
    let mut err = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut s = String::new();
        let _ = std::io::Read::read_to_string(&mut err, &mut s);
        s
    });
    let start = Instant::now();
    let limit = if case.job { JOB_LIMIT } else { LIMIT };
    let status = loop {
        if let Some(st) = child.try_wait().map_err(|e| e.to_string())? {
            break Some(st);
        }
        if start.elapsed() > limit {
            let _ = child.kill();
            let _ = child.wait();
            break None;
        }
        std::thread::sleep(Duration::from_millis(5));
    };
    let stderr = reader.join().unwrap_or_default();
    let Some(status) = status else {
        return if case.job {
            Ok(())
        } else {
            Err(format!("still running after {} s", LIMIT.as_secs()))
        };
    };
    if stderr.contains("panicked") {
        return Err(format!("panicked: {}", stderr.lines().next().unwrap_or("")));
    }
    match status.code() {
        Some(0..=2) => Ok(()),
        Some(c) => Err(format!("exit status {c}: {}", stderr.trim())),
        None => Err(format!("killed by a signal: {status:?}")),
    }
}

#[test]
fn every_numeric_parameter_at_every_edge_ends_cleanly() {
    let d = scratch();
    let all = cases(&d);
    let next = AtomicUsize::new(0);
    let failures = Mutex::new(Vec::new());
    let start = Instant::now();
    std::thread::scope(|s| {
        for _ in 0..3 {
            s.spawn(|| {
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(case) = all.get(i) else { break };
                    if let Err(why) = run(case) {
                        failures
                            .lock()
                            .unwrap()
                            .push(format!("jungck {}: {why}", case.args.join(" ")));
                    }
                }
            });
        }
    });
    println!(
        "{} cases in {:.1} s",
        all.len(),
        start.elapsed().as_secs_f64()
    );
    let _ = std::fs::remove_dir_all(&d);
    let failures = failures.into_inner().unwrap();
    assert!(
        failures.is_empty(),
        "{} of {} cases failed:\n{}",
        failures.len(),
        all.len(),
        failures.join("\n")
    );
}
