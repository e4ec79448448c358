//! What the binary's tests and the server's bench share: running `jungck`, scratch
//! directories, a `jungck serve` on a free port, and the benchmark views of
//! `benches/locations`. (`benches/serve.rs` includes this file by path.)

#![allow(dead_code)] // (not every includer uses every item)

use jungck_core::decimal::ComplexDecimal;
use jungck_core::real::Real;
use jungck_mpfr::Mpfr;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};

/// `jungck ARGS` (borrowed or owned strings), its standard input closed.
pub fn jungck<S: AsRef<std::ffi::OsStr>>(args: &[S]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(args)
        .stdin(Stdio::null())
        .output()
        .expect("the binary runs")
}

pub fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// An empty directory of this test process for `tag`.
pub fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jungck-test-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A `jungck serve --port 0` with `extra` options, stopped when dropped.
pub struct Server {
    child: Child,
    /// `127.0.0.1:PORT`.
    pub addr: String,
}

impl Server {
    pub fn start(extra: &[&str]) -> Server {
        let mut child = Command::new(env!("CARGO_BIN_EXE_jungck"))
            .args(["serve", "--port", "0"])
            .args(extra)
            .stdout(Stdio::piped())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        let mut line = String::new();
        BufReader::new(child.stdout.take().unwrap())
            .read_line(&mut line)
            .unwrap();
        let addr = line
            .trim()
            .strip_prefix("jungck serve: http://")
            .and_then(|s| s.strip_suffix('/'))
            .unwrap_or_else(|| panic!("unexpected first line {line:?}"))
            .to_string();
        Server { child, addr }
    }

    pub fn url(&self) -> String {
        format!("http://{}/", self.addr)
    }
}

impl Drop for Server {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// A benchmark view (`benches/locations/NAME.toml`, the classical set): centre, radius
/// (`2/zoom`) and max_iter.
pub fn location(name: &str) -> (String, String, u64) {
    let file =
        Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("../../benches/locations/{name}.toml"));
    let t: toml::Table = std::fs::read_to_string(file).unwrap().parse().unwrap();
    let s = |k: &str| t[k].as_str().unwrap().to_string();
    let (re, im) = (s("real"), s("imag"));
    let sign = if im.starts_with('-') { "" } else { "+" };
    let zoom = s("zoom").to_ascii_lowercase();
    let (m, e) = zoom.split_once('e').unwrap();
    let radius = format!(
        "{}e-{}",
        2.0 / m.parse::<f64>().unwrap(),
        e.parse::<i64>().unwrap()
    );
    let max_iter = t["iterations"].as_integer().unwrap() as u64;
    (format!("{re}{sign}{im}i"), radius, max_iter)
}

/// The API options of a benchmark view at `w`×`h`.
pub fn location_view(name: &str, w: u32, h: u32) -> serde_json::Value {
    let (center, radius, max_iter) = location(name);
    serde_json::json!({
        "plane": "mandelbrot", "scheme": "picard", "alpha": "1", "beta": "1",
        "center": center, "radius": radius, "width": w, "height": h, "max_iter": max_iter,
    })
}

/// `center` moved right by `fraction` of the width of a `w`×`h` image of half-height `radius`,
/// in MPFR (every digit kept).
pub fn panned(center: &str, radius: &str, fraction: f64, w: u32, h: u32) -> String {
    let c: ComplexDecimal = center.parse().unwrap();
    let r = radius.parse().unwrap();
    let bits = 4000u32;
    let mut re = Mpfr::from_decimal(&c.re, &bits);
    let mut d = Mpfr::from_decimal(&r, &bits);
    d.mul_assign(&Mpfr::from_f64(
        2.0 * fraction * f64::from(w) / f64::from(h),
        &bits,
    ));
    re.add_assign(&d);
    let im = c.im.to_string();
    let sign = if im.starts_with('-') { "" } else { "+" };
    format!("{}{sign}{im}i", re.to_sci(1200))
}
