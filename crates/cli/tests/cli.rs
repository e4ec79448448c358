//! The `jungck` binary as a user meets it: the interface contracts, the paper's Table 1, and
//! clear one-line errors for bad input that never touch existing files.

mod common;

use common::{jungck, scratch, stderr, stdout};
use jungck_render::npy::read_npy_u32;
use std::path::PathBuf;
use std::process::{Command, Output};

#[test]
fn default_orbit_reproduces_quadratic_table_1() {
    let o = jungck(&["orbit"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let col: Vec<String> = stdout(&o)
        .lines()
        .filter(|l| !l.starts_with('#') && !l.trim_start().starts_with('k'))
        .map(|l| l.split_whitespace().last().unwrap().to_string())
        .collect();
    let paper = "0.3124 0.0478 0.0146 0.0546 0.0789 0.0933 0.1016 0.1063 0.1090 0.1106 0.1115 \
                 0.1120 0.1123 0.1124 0.1125 0.1126 0.1126 0.1126 0.1126 0.1126 0.1127 0.1127 \
                 0.1127 0.1127";
    let paper: Vec<&str> = paper.split_whitespace().collect();
    assert_eq!(col[..24], paper[..], "rows 1..24 (x_0..x_23)");
}

#[test]
fn json_contract_of_orbit() {
    let o = jungck(&[
        "orbit",
        "--n",
        "2",
        "--alpha",
        "0.5",
        "--beta",
        "0.5",
        "--c",
        "0.1",
        "--z0=-0.3124999945+0.7942708667i",
        "--iterations",
        "24",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let orbit = v["orbit"].as_array().unwrap();
    assert_eq!(orbit.len(), 25);
    assert_eq!(orbit[0]["k"], 0);
    let re0: f64 = orbit[0]["re"].as_str().unwrap().parse().unwrap();
    assert_eq!(re0, -0.3124999945);
    // All 17 digits of f64.
    assert_eq!(orbit[0]["re"].as_str().unwrap(), "-3.1249999449999999e-1");
    for (k, e) in orbit.iter().enumerate() {
        assert_eq!(e["k"], k);
        assert!(e["re"].is_string() && e["im"].is_string());
    }
    assert!(
        orbit[0]["y"]["re"].is_string(),
        "intermediate stage y_k is reported"
    );
}

#[test]
fn mpfr_orbits_print_every_digit_and_parse_inputs_exactly() {
    let o = jungck(&[
        "orbit",
        "--precision",
        "256",
        "--z0",
        "0.1000000000000000000000000000000000001",
        "--iterations",
        "0",
        "--format",
        "json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let re = v["orbit"][0]["re"].as_str().unwrap();
    assert!(
        re.starts_with("1.000000000000000000000000000000000001000"),
        "{re}"
    );
    assert_eq!(
        re.split('e').next().unwrap().len(),
        79 + 1,
        "79 digits for 256 bits: {re}"
    );
    let o = jungck(&[
        "orbit",
        "--digits",
        "50",
        "--iterations",
        "3",
        "--format",
        "csv",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let line = stdout(&o).lines().nth(1).unwrap().to_string();
    let re = line.split(',').nth(1).unwrap();
    assert_eq!(
        re.trim_start_matches('-').split('e').next().unwrap().len(),
        51,
        "{re}"
    );
}

#[test]
fn escape_is_reported_with_the_theorems_radius() {
    let o = jungck(&["orbit", "--z0", "3+3i", "--format", "json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["outcome"]["kind"], "escaped");
    assert_eq!(v["outcome"]["k"], 0, "|3+3i| > R = 4 already");
    // The false corollary: c = −5 > R₀ = 4, yet the orbit of 0 stays bounded.
    let o = jungck(&[
        "orbit",
        "--c",
        "-5",
        "--z0",
        "0",
        "--iterations",
        "5000",
        "--format",
        "json",
    ]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["outcome"]["kind"], "completed");
}

#[test]
fn plots_and_outputs_are_written() {
    let d = scratch("plot");
    let png = d.join("orbit.png");
    let csv = d.join("orbit.csv");
    let o = jungck(&[
        "orbit",
        "--plot",
        png.to_str().unwrap(),
        "--out",
        csv.to_str().unwrap(),
        "--format",
        "csv",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(std::fs::read(&png).unwrap().starts_with(b"\x89PNG"));
    assert!(
        std::fs::read_to_string(&csv)
            .unwrap()
            .starts_with("k,re,im,abs,abs_re,y_re,y_im\n")
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_input_is_a_one_line_error_naming_the_parameter() {
    let d = scratch("bad");
    let keep = d.join("keep.csv");
    std::fs::write(&keep, b"precious").unwrap();
    let out = keep.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["--alpha", "0"], "0 < alpha <= 1"),
        (&["--alpha", "1.5"], "0 < alpha <= 1"),
        (&["--alpha", "1.00000000000000000001"], "0 < alpha <= 1"),
        (&["--beta", "-0.2"], "0 < beta <= 1"),
        (&["--gamma", "2"], "0 < gamma <= 1"),
        (&["--n", "1"], "2 <= n <= 64"),
        (&["--n", "x"], "2 <= n <= 64"),
        (&["--z0", "1+2"], "not a complex number"),
        (&["--c", "abc"], "not a complex number"),
        (&["--c", "1e99999999999"], "exponent"),
        (&["--iterations", "-3"], "whole number from 0"),
        (&["--iterations", "1e3"], "whole number from 0"),
        (&["--precision", "0"], "from 2 to"),
        (&["--precision", "99999999999"], "from 2 to"),
        (&["--digits", "0"], "from 1 to"),
        (&["--scheme", "newton"], "must be one of"),
        (&["--tol", "-1"], "positive"),
        (&["--jungck-s", "0"], "non-zero"),
        (
            &["--scheme", "mann", "--jungck-t", "1"],
            "only to --scheme jungck-ishikawa",
        ),
        (
            &["--number-type", "f32", "--precision", "100"],
            "fixed precision",
        ),
        (
            &["--iterations", "100000000", "--precision", "100000"],
            "MiB",
        ),
        (&["--plot", "/nonexistent/x.png"], "/nonexistent"),
    ];
    for (args, want) in cases {
        let mut full = vec!["orbit", "--out", out];
        full.extend_from_slice(args);
        let o = jungck(&full);
        let err = stderr(&o);
        assert!(!o.status.success(), "{args:?} should fail");
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: usage errors exit 2: {err}"
        );
        assert!(
            err.contains(want),
            "{args:?}: {err:?} should mention {want:?}"
        );
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: one line: {err:?}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(
            std::fs::read(&keep).unwrap(),
            b"precious",
            "{args:?} touched the output"
        );
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn paper_command_writes_every_table() {
    let d = scratch("paper");
    let o = jungck(&["paper", "--out", d.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let summary = stdout(&o);
    let (tables, figures) = summary
        .split_once("tables.md\n")
        .expect("tables, then figures");
    for line in tables.lines().skip(1).filter(|l| !l.starts_with("wrote")) {
        let f: Vec<&str> = line.split_whitespace().collect();
        assert_eq!(f[1], f[2], "every row matches: {line}");
    }
    // Every figure rendered, and its symmetries hold on (nearly) every pixel: the mirror
    // exactly, the rotations up to the pixels whose orbits are chaotically sensitive.
    let mut measured = 0;
    for line in figures.lines().skip(1).filter(|l| !l.starts_with("wrote")) {
        let pct: f64 = line
            .rsplit(' ')
            .next()
            .unwrap()
            .trim_end_matches('%')
            .parse()
            .unwrap();
        let want = if line.contains("mirror") { 100.0 } else { 99.9 };
        assert!(pct >= want, "{line}");
        measured += 1;
    }
    assert_eq!(measured, 17 + 6);
    for fig in jungck_core::paper::FIGURES {
        assert!(d.join("figures").join(format!("{}.png", fig.id)).exists());
    }
    let html = std::fs::read_to_string(d.join("index.html")).unwrap();
    assert_eq!(html.matches("<img").count(), 9 + 17);
    for id in ["quadratic-1", "quadratic-3", "cubic-3", "biquadratic-3"] {
        let md = std::fs::read_to_string(d.join("tables").join(format!("{id}.md"))).unwrap();
        assert!(!md.contains("**≠**"), "{id}");
        assert!(d.join("tables").join(format!("{id}.png")).exists());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

fn json_of(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_str(&stdout(o)).expect("valid JSON")
}

#[test]
fn fixed_points_json_contract() {
    let v = json_of(&jungck(&[
        "fixed-points",
        "--n",
        "3",
        "--c",
        "0.1",
        "--digits",
        "120",
        "--format",
        "json",
    ]));
    let fps = v["fixed_points"].as_array().unwrap();
    assert_eq!(fps.len(), 3);
    for f in fps {
        let re = f["re"].as_str().unwrap();
        let mantissa: String = re
            .split('e')
            .next()
            .unwrap()
            .chars()
            .filter(char::is_ascii_digit)
            .collect();
        assert!(mantissa.len() >= 120, "{re}");
        assert!(f["im"].as_str().is_some());
        assert!(f["multiplier_abs"].as_f64().unwrap() > 0.0);
        assert!(["attracting", "repelling", "indifferent"].contains(&f["class"].as_str().unwrap()));
    }
    assert!(fps.iter().any(|f| {
        f["re"]
            .as_str()
            .unwrap()
            .starts_with("1.0103125788101081768")
            && f["class"] == "attracting"
    }));
}

#[test]
fn converge_json_contract() {
    let v = json_of(&jungck(&[
        "converge", "--n", "2", "--c", "-0.5", "--z0", "0", "--tol", "1e-12", "--format", "json",
    ]));
    let k = v["iterations"].as_u64().unwrap();
    assert!(k > 0);
    let re = v["fixed_point"]["re"].as_str().unwrap();
    assert!(re.starts_with("-3.660254037844386"), "{re}"); // (1 − √3)/2
    assert!(v["fixed_point"]["im"].as_str().is_some());
    // One step fewer is not yet within tol: k is the smallest.
    let fewer = jungck(&[
        "converge",
        "--n",
        "2",
        "--c",
        "-0.5",
        "--z0",
        "0",
        "--tol",
        "1e-12",
        "--max-iter",
        &(k - 1).to_string(),
    ]);
    assert_eq!(fewer.status.code(), Some(1));
    assert!(stderr(&fewer).contains("after"), "{}", stderr(&fewer));
}

#[test]
fn cycles_and_nuclei() {
    let v = json_of(&jungck(&[
        "cycle", "--scheme", "picard", "--c", "-1", "--period", "2", "--format", "json",
    ]));
    assert_eq!(v["cycles"].as_array().unwrap().len(), 1);
    assert_eq!(v["cycles"][0]["class"], "attracting");
    let v = json_of(&jungck(&[
        "nucleus", "--scheme", "picard", "--period", "3", "--near", "-1.75", "--digits", "40",
        "--format", "json",
    ]));
    assert!(
        v["c"]["re"]
            .as_str()
            .unwrap()
            .starts_with("-1.754877666246692760049508896358528")
    );
}

#[test]
fn bad_point_requests_fail_clearly() {
    let d = scratch("badpts");
    let keep = d.join("keep.json");
    std::fs::write(&keep, b"precious").unwrap();
    let out = keep.to_str().unwrap();
    let cases: &[(&[&str], &str, i32)] = &[
        (&["fixed-points", "--digits", "0"], "from 1 to", 2),
        (&["fixed-points", "--digits", "10000000"], "from 1 to", 2),
        (&["cycle", "--period", "0"], "from 1 to", 2),
        (&["nucleus", "--period", "0", "--near", "0"], "from 1 to", 2),
        (&["cycle", "--period", "12"], "--near", 2),
        (
            &[
                "cycle", "--scheme", "picard", "--period", "1", "--near", "0.5", "--c", "0.3",
            ],
            "did not converge from this start",
            1,
        ),
        (
            &["fixed-points", "--c", "0.25", "--scheme", "picard"],
            "could not be separated",
            1,
        ),
        (&["converge", "--c", "1", "--z0", "0"], "escapes", 1),
        (
            &["fixed-points", "--out", "/nonexistent/x.json"],
            "/nonexistent",
            2,
        ),
    ];
    for (args, want, code) in cases {
        let mut full = args.to_vec();
        if !args.contains(&"--out") {
            full.extend_from_slice(&["--out", out]);
        }
        let o = jungck(&full);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(*code), "{args:?}: {err}");
        assert!(
            err.contains(want),
            "{args:?}: {err:?} should mention {want:?}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(std::fs::read(&keep).unwrap(), b"precious", "{args:?}");
    }
    std::fs::remove_dir_all(&d).unwrap();
}

fn jungck_env(args: &[&str], threads: &str) -> Output {
    Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(args)
        .env("RAYON_NUM_THREADS", threads)
        .output()
        .expect("the binary runs")
}

#[test]
fn renders_are_byte_identical_at_any_thread_count_and_rerender_exactly() {
    let d = scratch("render");
    let mut outputs = Vec::new();
    for threads in ["1", "2"] {
        let png = d.join(format!("m{threads}.png"));
        let npy = d.join(format!("m{threads}.npy"));
        let o = jungck_env(
            &[
                "mandelbrot",
                "--n",
                "3",
                "--width",
                "123",
                "--height",
                "77",
                "--max-iter",
                "300",
                "--out",
                png.to_str().unwrap(),
                "--counts",
                npy.to_str().unwrap(),
            ],
            threads,
        );
        assert!(o.status.success(), "{}", stderr(&o));
        outputs.push((std::fs::read(&png).unwrap(), std::fs::read(&npy).unwrap()));
    }
    assert_eq!(outputs[0], outputs[1]);
    let json: Vec<Vec<u8>> = ["1", "2"]
        .iter()
        .map(|t| {
            jungck_env(
                &[
                    "fixed-points",
                    "--n",
                    "5",
                    "--digits",
                    "60",
                    "--format",
                    "json",
                ],
                t,
            )
            .stdout
        })
        .collect();
    assert_eq!(json[0], json[1]);
    // NPY contract: v1.0, <u4, C order, (height, width).
    let npy = &outputs[0].1;
    assert_eq!(&npy[..8], b"\x93NUMPY\x01\x00");
    let hl = u16::from_le_bytes([npy[8], npy[9]]) as usize;
    let header = std::str::from_utf8(&npy[10..10 + hl]).unwrap();
    assert!(
        header.contains("'descr': '<u4'") && header.contains("'shape': (77, 123)"),
        "{header}"
    );
    assert_eq!(npy.len(), 10 + hl + 77 * 123 * 4);
    let again = d.join("again.png");
    let o = jungck(&[
        "rerender",
        d.join("m1.png").to_str().unwrap(),
        "--out",
        again.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&again).unwrap(), outputs[0].0);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn julia_counts_follow_the_pixel_contract() {
    let d = scratch("julia");
    let npy = d.join("j.npy");
    let o = jungck(&[
        "julia",
        "--c",
        "0.1",
        "--center",
        "0",
        "--radius",
        "2",
        "--width",
        "4",
        "--height",
        "2",
        "--max-iter",
        "50",
        "--out",
        d.join("j.png").to_str().unwrap(),
        "--counts",
        npy.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (_, _, counts) = read_npy_u32(&std::fs::read(&npy).unwrap()).unwrap();
    // Pixel (0, 0) is −3 + 1i (outside R = 4? |x_0| = 3.16 < 4, escapes soon); pixel (1, 1) is
    // −1 − 1i; the two middle columns straddle 0: −1 ± 1i and 1 ± 1i.
    assert_eq!(counts.len(), 8);
    assert!(counts[0] < 50 && counts[0] > 0, "{counts:?}");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bad_render_requests_fail_before_touching_files() {
    let d = scratch("badrender");
    let keep = d.join("keep.png");
    std::fs::write(&keep, b"precious").unwrap();
    let out = keep.to_str().unwrap();
    let notpng = d.join("x.txt");
    std::fs::write(&notpng, b"hello").unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["mandelbrot", "--width", "0"], "from 1 to"),
        (
            &["mandelbrot", "--width", "1000000", "--height", "1000000"],
            "MiB",
        ),
        (
            &["mandelbrot", "--radius", "0", "--center", "0"],
            "positive",
        ),
        (
            &["mandelbrot", "--radius", "-1", "--center", "0"],
            "positive",
        ),
        (&["julia", "--max-iter", "0"], "from 1 to"),
        (&["mandelbrot", "--check-mpfr", "0"], "from 1 to"),
        (
            &["mandelbrot", "--check-mpfr", "4", "--min-agreement", "101"],
            "0 < PERCENT <= 100",
        ),
        (&["julia", "--center", "0"], "both --center and --radius"),
        (&["julia", "--palette", "rainbow"], "must be one of"),
        (
            &["mandelbrot", "--counts", "/nonexistent/c.npy"],
            "/nonexistent",
        ),
        (
            &["rerender", notpng.to_str().unwrap()],
            "not a readable PNG",
        ),
    ];
    for (args, want) in cases {
        let mut full = args.to_vec();
        full.extend_from_slice(&["--out", out]);
        let o = jungck(&full);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(
            err.contains(want),
            "{args:?}: {err:?} should mention {want:?}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert_eq!(std::fs::read(&keep).unwrap(), b"precious", "{args:?}");
    }
    let o = jungck(&["mandelbrot", "--out", "/nonexistent/x.png"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("/nonexistent"));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A small 1e-30 Picard view with `--check-mpfr 12`, quiet, written to `out`.
fn checked_deep_view(out: &std::path::Path) -> Vec<&str> {
    vec![
        "mandelbrot",
        "--scheme",
        "picard",
        "--center=-1.7497219838672733402845167860981408+0.0000000000000000318721498132i",
        "--radius",
        "1e-30",
        "--width",
        "8",
        "--height",
        "6",
        "--max-iter",
        "3000",
        "--check-mpfr",
        "12",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]
}

#[test]
fn check_mpfr_reports_the_sampled_pixels_on_stdout_even_when_quiet() {
    let d = scratch("checkmpfr");
    let out = d.join("deep.png");
    let o = jungck(&checked_deep_view(&out));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.starts_with("MPFR check ("), "{text}");
    assert!(
        text.contains("12 of 12 sampled pixels agree (100.00 %)"),
        "{text}"
    );
    assert!(out.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_series_start_is_reported_and_can_be_switched_off() {
    let d = scratch("series");
    let out = d.join("deep.png");
    let start = |extra: &[&str]| -> String {
        let mut args = checked_deep_view(&out);
        args.retain(|a| *a != "-q");
        args.push("-v");
        args.extend_from_slice(extra);
        let o = jungck(&args);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(
            stdout(&o).contains("12 of 12 sampled pixels agree"),
            "{}",
            stdout(&o)
        );
        let err = stderr(&o);
        let at = err
            .split("every pixel starts at iteration ")
            .nth(1)
            .unwrap_or_else(|| panic!("no series report in {err}"));
        at.split(' ').next().unwrap().to_string()
    };
    assert_ne!(start(&[]), "0");
    assert_eq!(start(&["--no-series"]), "0");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn interrupted_render_leaves_no_output_and_resumes_to_the_same_bytes() {
    let d = scratch("sigint");
    let args = |out: &std::path::Path, npy: &std::path::Path| -> Vec<String> {
        [
            "julia",
            "--scheme",
            "picard",
            "--c",
            "0.25",
            "--center",
            "0",
            "--radius",
            "1",
            "--width",
            "400",
            "--height",
            "300",
            "--max-iter",
            "100000",
            "--out",
        ]
        .iter()
        .map(|s| s.to_string())
        .chain([
            out.display().to_string(),
            "--counts".into(),
            npy.display().to_string(),
        ])
        .collect()
    };
    let (full_png, full_npy) = (d.join("full.png"), d.join("full.npy"));
    let o = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(args(&full_png, &full_npy))
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", stderr(&o));

    let (png, npy) = (d.join("cut.png"), d.join("cut.npy"));
    let child = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(args(&png, &npy))
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1000));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130), "{}", stderr(&o));
    assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
    assert!(!png.exists() && !npy.exists(), "no partial output");
    let checkpoint = d.join("cut.png.jungck-checkpoint");
    assert!(checkpoint.exists());
    let mut names: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(
        names,
        ["cut.png.jungck-checkpoint", "full.npy", "full.png"],
        "no temp files"
    );

    let mut resume = args(&png, &npy);
    resume.push("--resume".into());
    let o = jungck(&resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&png).unwrap(),
        std::fs::read(&full_png).unwrap()
    );
    assert_eq!(
        std::fs::read(&npy).unwrap(),
        std::fs::read(&full_npy).unwrap()
    );
    assert!(
        !checkpoint.exists(),
        "the checkpoint is removed once the outputs are in place"
    );
    // A checkpoint never resumes a different render.
    std::fs::write(&checkpoint, b"JUNGCK-CHECKPOINT 1\ngarbage").unwrap();
    let o = jungck(&resume);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&png).unwrap(),
        std::fs::read(&full_png).unwrap()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn parameter_files_round_trip_and_refuse_what_they_cannot_honour() {
    let d = scratch("params");
    let (a, b, p) = (d.join("a.png"), d.join("b.png"), d.join("a.toml"));
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let o = jungck(&[
        "julia",
        "--n",
        "3",
        "--c",
        "-0.2+0.5i",
        "--width",
        "64",
        "--height",
        "48",
        "--out",
        &s(&a),
        "--save-params",
        &s(&p),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = jungck(&["julia", "--params", &s(&p), "--out", &s(&b)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    let text = std::fs::read_to_string(&p).unwrap();
    let cases: Vec<(String, &str)> = vec![
        (
            text.replace("version = \"1\"", "version = \"2\""),
            "newer jungck",
        ),
        (format!("{text}hue = \"red\"\n"), "unknown parameter"),
        (
            format!("{text}colour = \"red\"\n"),
            "must be one of counts, de, slope",
        ),
        (text.replace("n = \"3\"", "n = \"99\""), "2 <= n <= 64"),
        (
            "width = [1, 2]\n".to_string(),
            "expected a string or a number",
        ),
        ("this is not toml".to_string(), "not valid TOML"),
    ];
    for (bad, want) in cases {
        std::fs::write(&p, bad).unwrap();
        let o = jungck(&["julia", "--params", &s(&p), "--out", &s(&b)]);
        assert_eq!(o.status.code(), Some(2), "{want}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{want}: {}", stderr(&o));
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn bench_quick_reports_every_measurement_in_a_sensible_order() {
    let dir = scratch("bench");
    let report = dir.join("report");
    let o = jungck(&[
        "bench",
        "--quick",
        "--width",
        "8",
        "--height",
        "6",
        "--format",
        "json",
        "--report",
        report.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON on stdout");
    let cost = v["iteration_cost"]
        .as_array()
        .expect("iteration_cost array");
    // 3 machine types + 8 MPFR precisions, 3 schemes, 3 degrees.
    assert_eq!(cost.len(), 11 * 3 * 3);
    let ns = |ty: &str, bits: u64, n: u64, scheme: &str| {
        cost.iter()
            .find(|r| {
                r["number_type"] == ty && r["bits"] == bits && r["n"] == n && r["scheme"] == scheme
            })
            .and_then(|r| r["ns_per_iter"].as_f64())
            .unwrap_or_else(|| panic!("no row {ty} {bits} {n} {scheme}"))
    };
    for r in cost {
        assert!(r["ns_per_iter"].as_f64().unwrap() > 0.0, "{r}");
        assert!(r["ns_per_iter_all_threads"].as_f64().unwrap() > 0.0, "{r}");
        // Round-by-round summaries: quartiles around the median.
        for s in [
            &r["times_f64"],
            &r["all_threads_speedup"],
            &r["all_threads"],
        ] {
            let q = |k: &str| s[k].as_f64().unwrap();
            assert!(q("q1") <= q("median") && q("median") <= q("q3"), "{r}");
        }
    }
    // Every row was sampled in every kept round; the host record says which were kept.
    let host = &v["iteration_cost_host"];
    let rounds = host["rounds"].as_u64().unwrap();
    let dropped = host["dropped_rounds"].as_u64().unwrap();
    assert_eq!(host["kept"].as_array().unwrap().len() as u64, rounds);
    assert_eq!(
        host["probe_ns_per_unit"].as_array().unwrap().len() as u64,
        rounds
    );
    assert!(
        cost.iter().all(|r| r["samples"] == rounds - dropped),
        "{host}"
    );
    assert_eq!(
        v["mpfr_precision_steps"].as_array().unwrap().len(),
        3 * 3 * 7
    );
    // Rows labelled right: f64 below MPFR-128 below MPFR-1024, summed over the 9 schemes and
    // degrees. Idle, each row's margin is about 10×; row by row, one quick measurement that a
    // build beside the test preempted inverted a pair (4 370 vs 4 306 ns), so the test
    // compares totals, which one inflated row cannot invert.
    let total = |ty: &str, bits: u64| -> f64 {
        let rows = ["picard", "mann", "ishikawa"]
            .iter()
            .flat_map(|s| [2, 3, 4].map(|n| (*s, n)));
        rows.map(|(s, n)| ns(ty, bits, n, s)).sum()
    };
    let (f, m128, m1024) = (total("f64", 53), total("mpfr", 128), total("mpfr", 1024));
    assert!(f < m128 && m128 < m1024, "{f} {m128} {m1024}");
    let engines = v["engines"]["results"].as_array().unwrap();
    for e in ["f64", "perturbation", "bla", "mpfr"] {
        let r = engines.iter().find(|r| r["engine"] == e).expect(e);
        assert!(r["pixels_per_s"].as_f64().unwrap() > 0.0);
    }
    // The accuracy study: at 1e-20 direct f64 fails on the classical set, the deep engines hold.
    let depth = v["accuracy"]["depth"].as_array().unwrap();
    let at = depth
        .iter()
        .find(|d| d["radius"] == "1e-20" && d["view"].as_str().unwrap().starts_with("picard"))
        .expect("a 1e-20 row");
    let dis = &at["disagreement_with_mpfr"];
    assert!(dis["f64"].as_f64().unwrap() > 0.5, "{at}");
    assert!(dis["perturbation"].as_f64().unwrap() <= 0.005, "{at}");
    assert!(dis["bla"].as_f64().unwrap() <= 0.005, "{at}");
    for o in v["accuracy"]["orbits"].as_array().unwrap() {
        assert!(o["departs_f32"].as_u64().unwrap() < o["departs_f64"].as_u64().unwrap());
    }
    assert_eq!(v["accuracy"]["fixed_points"].as_array().unwrap().len(), 9);
    // The report folder: markdown with every section, plots that are PNGs, the raw numbers.
    let md = std::fs::read_to_string(report.join("report.md")).unwrap();
    for section in [
        "## Findings",
        "rounds, every row sampled once per round",
        "## Cost of one scheme step",
        "## Engines",
        "## Orbit agreement",
        "## Image agreement",
        "## Fixed points",
        "cost.png",
    ] {
        assert!(md.contains(section), "report.md lacks {section}");
    }
    for png in ["cost.png", "depth-1.png", "depth-2.png"] {
        let bytes = std::fs::read(report.join(png)).unwrap();
        assert!(bytes.starts_with(b"\x89PNG"), "{png}");
    }
    let saved: serde_json::Value =
        serde_json::from_slice(&std::fs::read(report.join("results.json")).unwrap()).unwrap();
    assert_eq!(
        saved["iteration_cost"].as_array().unwrap().len(),
        cost.len()
    );
}

#[test]
fn bench_refuses_bad_sizes_and_a_file_as_report_folder() {
    let o = jungck(&["bench", "--quick", "--width", "0"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("width"), "{}", stderr(&o));
    let dir = scratch("bench-file");
    let file = dir.join("taken");
    std::fs::write(&file, "keep me").unwrap();
    let o = jungck(&["bench", "--quick", "--report", file.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("not a folder"), "{}", stderr(&o));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "keep me");
}

#[test]
fn a_closed_standard_output_ends_the_run_quietly() {
    // (`… | head -1`: the reader is gone before the check prints; `print!` would panic.)
    let d = scratch("closedout");
    let out = d.join("deep.png");
    let mut child = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(checked_deep_view(&out))
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{:?}: {}", o.status, stderr(&o));
    assert!(!stderr(&o).contains("panicked"), "{}", stderr(&o));
    assert!(out.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn min_agreement_turns_a_failed_mpfr_check_into_exit_status_3() {
    // Ishikawa on a chaotic stretch of its boundary at 5e-32: moving a point by 1e-6 of a
    // pixel moves its count by hundreds, so a few of the 768 pixels differ from MPFR in any
    // arithmetic but MPFR's own (about 2 % here).
    let d = scratch("minagree");
    let out = d.join("deep.png");
    let run = |min: &str| {
        jungck(&[
            "mandelbrot",
            "--scheme",
            "ishikawa",
            "--center=-2.1344385302135114698176802031072916666666666666666666666666666666666666666666668\
             -0.753994790671919811409413521853125i",
            "--radius",
            "5e-32",
            "--width",
            "32",
            "--height",
            "24",
            "--max-iter",
            "3000",
            "--check-mpfr",
            "768",
            "--min-agreement",
            min,
            "-q",
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let strict = run("100");
    assert_eq!(strict.status.code(), Some(3), "{}", stderr(&strict));
    let text = stdout(&strict);
    assert!(text.starts_with("MPFR check ("), "{text}");
    assert!(!text.contains("768 of 768"), "{text}");
    assert!(
        stderr(&strict).contains("below --min-agreement 100; the image and the counts are written"),
        "{}",
        stderr(&strict)
    );
    assert!(out.exists());
    let lenient = run("50");
    assert!(lenient.status.success(), "{}", stderr(&lenient));
    let verdict = |t: &str| -> Vec<String> {
        // (The first line ends with the check's time.)
        let mut v: Vec<String> = t.lines().map(str::to_string).collect();
        v[0] = v[0].split(" in ").next().unwrap().to_string();
        v
    };
    assert_eq!(
        verdict(&stdout(&lenient)),
        verdict(&text),
        "the same check either way"
    );
    // Without --check-mpfr there is nothing to hold to the bar.
    let alone = jungck(&[
        "mandelbrot",
        "--min-agreement",
        "99",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(alone.status.code(), Some(2));
    assert!(
        stderr(&alone).contains("--check-mpfr"),
        "{}",
        stderr(&alone)
    );
    std::fs::remove_dir_all(&d).unwrap();
}

/// A `.npy` of `<f4` written by `--de`: its shape and values.
fn read_npy_f32(bytes: &[u8]) -> (Vec<usize>, Vec<f32>) {
    assert_eq!(&bytes[..8], b"\x93NUMPY\x01\x00");
    let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(&bytes[10..10 + hl]).unwrap();
    assert!(header.contains("'descr': '<f4'"), "{header}");
    let shape = header
        .split("'shape': (")
        .nth(1)
        .unwrap()
        .split(')')
        .next()
        .unwrap();
    let dims = shape
        .split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|s| s.trim().parse().unwrap())
        .collect();
    let data = bytes[10 + hl..]
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    (dims, data)
}

#[test]
fn distance_estimates_shading_and_samples_are_deterministic_and_follow_the_counts() {
    let d = scratch("de");
    let s = |p: &PathBuf| p.to_string_lossy().into_owned();
    // A shallow view (f64) and a deep one (BLA), each at one and two threads.
    let shallow = [
        "mandelbrot",
        "--width",
        "48",
        "--height",
        "32",
        "--max-iter",
        "300",
    ];
    let deep = [
        "mandelbrot",
        "--scheme",
        "picard",
        "--center=0+1i",
        "--radius",
        "1e-40",
        "--width",
        "48",
        "--height",
        "32",
        "--max-iter",
        "2000",
    ];
    for (name, view) in [("shallow", &shallow[..]), ("deep", &deep[..])] {
        let mut outs: Vec<Vec<Vec<u8>>> = Vec::new();
        for threads in ["1", "2"] {
            let (png, de, counts, plain) = (
                d.join(format!("{name}-{threads}.png")),
                d.join(format!("{name}-{threads}-de.npy")),
                d.join(format!("{name}-{threads}-counts.npy")),
                d.join(format!("{name}-{threads}-plain.npy")),
            );
            let mut a: Vec<&str> = view.to_vec();
            let (ps, ds, cs, ls) = (s(&png), s(&de), s(&counts), s(&plain));
            a.extend([
                "--colour",
                "slope",
                "--samples",
                "4",
                "--out",
                &ps,
                "--de",
                &ds,
                "--counts",
                &cs,
                "-q",
            ]);
            let o = jungck_env(&a, threads);
            assert!(o.status.success(), "{name}: {}", stderr(&o));
            // Without estimates or samples: the same counts.
            let mut b: Vec<&str> = view.to_vec();
            let junk = s(&d.join("junk.png"));
            b.extend(["--out", &junk, "--counts", &ls, "-q"]);
            assert!(jungck_env(&b, threads).status.success());
            assert_eq!(
                std::fs::read(&counts).unwrap(),
                std::fs::read(&plain).unwrap()
            );
            outs.push(
                [png, de, counts]
                    .iter()
                    .map(|p| std::fs::read(p).unwrap())
                    .collect(),
            );
        }
        assert_eq!(
            outs[0], outs[1],
            "{name}: the same bytes at 1 and 2 threads"
        );
        let (shape, de) = read_npy_f32(&outs[0][1]);
        assert_eq!(shape, vec![32, 48]);
        let (h, w, counts) = read_npy_u32(&outs[0][2]).unwrap();
        assert_eq!((h, w), (32, 48));
        let top = if name == "deep" { 2000 } else { 300 };
        for (k, e) in counts.iter().zip(&de) {
            assert_eq!(*k == top, *e == 0.0, "{name}: count {k}, estimate {e}");
            assert!(e.is_finite() && *e >= 0.0);
        }
        assert!(de.iter().any(|&e| e > 0.0 && e < 1.0) && de.iter().any(|&e| e > 2.0));
    }
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn palette_files_render_and_rerender_and_bad_ones_are_refused() {
    let d = scratch("palettes");
    let s = |p: &PathBuf| p.to_string_lossy().into_owned();
    let good = d.join("sunset.toml");
    std::fs::write(
        &good,
        "stops = [[0.0, \"#1a0633\"], [0.3, \"#d1345b\"], [0.6, \"#ffb347\"]]\n",
    )
    .unwrap();
    let (png, again) = (d.join("p.png"), d.join("again.png"));
    let view = ["julia", "--width", "40", "--height", "30", "-q"];
    let mut a: Vec<String> = view.iter().map(|v| v.to_string()).collect();
    a.extend(["--palette".into(), s(&good), "--out".into(), s(&png)]);
    let a: Vec<&str> = a.iter().map(String::as_str).collect();
    let o = jungck(&a);
    assert!(o.status.success(), "{}", stderr(&o));
    // The gradient lives in the PNG: rerendering needs no palette file.
    std::fs::remove_file(&good).unwrap();
    let o = jungck(&["rerender", &s(&png), "--out", &s(&again), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(std::fs::read(&png).unwrap(), std::fs::read(&again).unwrap());
    let keep = std::fs::read(&png).unwrap();
    let bad = d.join("bad.toml");
    for (text, want) in [
        ("stops = [[0.0, \"#000000\"]]", "at least two"),
        ("stops = [[0.0, \"#000000\"], [0.5, \"blue\"]]", "#rrggbb"),
        (
            "stops = [[0.5, \"#000000\"], [0.2, \"#ffffff\"]]",
            "must increase",
        ),
        ("not toml at all", "not a palette file"),
    ] {
        std::fs::write(&bad, text).unwrap();
        let o = jungck(&["julia", "--palette", &s(&bad), "--out", &s(&png), "-q"]);
        assert_eq!(o.status.code(), Some(2), "{text}: {}", stderr(&o));
        assert!(stderr(&o).contains(want), "{text}: {}", stderr(&o));
        assert_eq!(std::fs::read(&png).unwrap(), keep, "nothing written");
    }
    let missing = s(&d.join("missing.toml"));
    let o = jungck(&["julia", "--palette", &missing, "--out", &s(&png)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("cannot read the palette file"),
        "{}",
        stderr(&o)
    );
    for (n, want) in [("0", "from 1 to 256"), ("10000", "from 1 to 256")] {
        let o = jungck(&["julia", "--samples", n, "--out", &s(&png), "-q"]);
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(stderr(&o).contains(want), "{}", stderr(&o));
        assert_eq!(std::fs::read(&png).unwrap(), keep);
    }
    std::fs::remove_dir_all(&d).unwrap();
}

/// Whether the Python `OpenEXR` package is there to read our files independently; `.ci/run`
/// installs it and sets `JUNGCK_REQUIRE_OPENEXR`, so CI never skips the check.
fn python_openexr() -> bool {
    let ok = Command::new("python3")
        .args(["-c", "import OpenEXR, numpy"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        assert!(
            std::env::var_os("JUNGCK_REQUIRE_OPENEXR").is_none(),
            "JUNGCK_REQUIRE_OPENEXR is set but python3 cannot import OpenEXR and numpy"
        );
        eprintln!("skipped the OpenEXR reader: pip install OpenEXR numpy");
    }
    ok
}

#[test]
fn exr_holds_the_raw_channels_of_the_npy_outputs_at_any_thread_count() {
    let d = scratch("exr");
    let s = |p: &PathBuf| p.to_string_lossy().into_owned();
    let view = [
        "mandelbrot",
        "--scheme",
        "jungck-ishikawa",
        "--width",
        "40",
        "--height",
        "30",
        "--max-iter",
        "3000",
        "-q",
    ];
    let mut files: Vec<Vec<u8>> = Vec::new();
    let (exr_path, counts, de, png) = (
        d.join("raw.exr"),
        d.join("counts.npy"),
        d.join("de.npy"),
        d.join("p.png"),
    );
    for threads in ["1", "2"] {
        let mut a: Vec<String> = view.iter().map(|v| v.to_string()).collect();
        for (k, p) in [
            ("--exr", &exr_path),
            ("--counts", &counts),
            ("--de", &de),
            ("--out", &png),
        ] {
            a.extend([k.to_string(), s(p)]);
        }
        let a: Vec<&str> = a.iter().map(String::as_str).collect();
        let o = jungck_env(&a, threads);
        assert!(o.status.success(), "{}", stderr(&o));
        let bytes = std::fs::read(&exr_path).unwrap();
        if let Some(first) = files.first() {
            assert!(*first == bytes, "the same EXR bytes at 1 and 2 threads");
        }
        files.push(bytes);
    }
    // Our own reading: every channel against the NPY outputs.
    let raw = jungck_render::rawexr::decode(&files[0]).unwrap();
    assert_eq!(
        (raw.width, raw.height, raw.iterations),
        (40, 30, Some(3000))
    );
    let (n, nf) = (raw.n, raw.nf);
    let (dex, dey): (Vec<f32>, Vec<f32>) =
        raw.de.unwrap().into_iter().map(|v| (v[0], v[1])).unzip();
    let (shape, lengths) = read_npy_f32(&std::fs::read(&de).unwrap());
    assert_eq!(shape, [30, 40]);
    let (h, w, k) = read_npy_u32(&std::fs::read(&counts).unwrap()).unwrap();
    assert_eq!((h, w), (30, 40));
    let mut escaped = 0;
    for i in 0..k.len() {
        if k[i] == 3000 {
            assert_eq!((n[i], nf[i], dex[i], dey[i]), (u32::MAX, 0.0, 0.0, 0.0));
            continue;
        }
        escaped += 1;
        let smooth = f64::from(n[i]) + f64::from(nf[i]);
        assert!((0.0..1.0).contains(&nf[i]), "NF {}", nf[i]);
        assert!(smooth >= f64::from(k[i]) && smooth < f64::from(k[i]) + 64.0);
        let len = dex[i].hypot(dey[i]);
        assert!(
            (len - lengths[i]).abs() <= 1e-6 * lengths[i],
            "{len} {}",
            lengths[i]
        );
    }
    assert!(escaped > 100 && escaped < k.len(), "{escaped} escaped");
    // An independent reader: the OpenEXR library through Python.
    if python_openexr() {
        let script = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../tests/exr/check.py");
        let o = Command::new("python3")
            .arg(script)
            .args([s(&exr_path), s(&counts), s(&de), "3000".into()])
            .output()
            .unwrap();
        assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
        println!("{}", stdout(&o));
    }
    // An EXR that cannot be written: refused before the render, nothing written.
    let keep = std::fs::read(&png).unwrap();
    let nowhere = s(&d.join("missing/raw.exr"));
    let o = jungck(&["julia", "--exr", &nowhere, "--out", &s(&png), "-q"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("raw.exr: directory"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&png).unwrap(), keep);
    std::fs::remove_dir_all(&d).unwrap();
}
