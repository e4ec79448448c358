//! Golden hashes: the counts and smooth values of the seven standard benchmark views
//! (`benches/locations`) at a small size, and of views of other schemes, planes, degrees and
//! engines, against `tests/golden/hashes.txt`. A change that keeps outputs keeps these hashes;
//! one that changes counts on purpose updates the file in the same commit, with the reason.
//!
//! `JUNGCK_BLESS=1 cargo test --release --test golden` rewrites the file from the current
//! build (then `git diff tests/golden/hashes.txt` shows what moved).

mod common;

use common::{mandel, spec};
use jungck::core::{Decimal, SchemeKind, SchemeParams};
use jungck::render::frame::auto_frame;
use jungck::render::{Counts, Engine, Plane, RenderOptions, RenderSpec, Renderer};
use std::collections::BTreeMap;
use std::path::Path;

const LIMIT: u64 = 4 << 30;
/// The benchmark views' size here: small enough that all seven take well under a minute.
const SIDES: (u32, u32) = (160, 90);

/// FNV-1a, 64 bits: a fixed function of the bytes (the standard library's hashers may change).
fn fnv(bytes: impl IntoIterator<Item = u8>) -> u64 {
    bytes.into_iter().fold(0xcbf2_9ce4_8422_2325, |h, b| {
        (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3)
    })
}

/// `counts:smooth`, the hashes of the counts' and the smooth values' little-endian bytes.
fn digest(c: &Counts) -> String {
    let counts = fnv(c.counts.iter().flat_map(|v| v.to_le_bytes()));
    let smooth = fnv(c.smooth.iter().flat_map(|v| v.to_bits().to_le_bytes()));
    format!("{counts:016x}:{smooth:016x}")
}

fn params(kind: SchemeKind, n: u32, a: &str, b: &str, g: &str) -> SchemeParams {
    let d = |s: &str| s.parse::<Decimal>().unwrap();
    SchemeParams::new(kind, n, d(a), d(b), d(g)).unwrap()
}

/// `2/zoom` as an exact decimal, for the zooms of the benchmark files (mantissas 1, 4 and 5).
fn radius_of(zoom: &str) -> String {
    let z = zoom.to_ascii_lowercase();
    let (m, e) = z.split_once('e').unwrap_or((&z, "0"));
    let e: i64 = e.parse().expect("an exponent");
    let m: f64 = m.parse().expect("a mantissa");
    let r = 2.0 / m;
    assert!(
        r * m == 2.0 && format!("{r}").len() <= 3,
        "2/{m} is not a short decimal"
    );
    format!("{r}e{}", -e)
}

/// The benchmark view in `file` at `SIDES`, as `scripts/bench-locations.sh` renders it (the
/// classical set: Picard).
fn location(file: &Path) -> RenderSpec {
    let text = std::fs::read_to_string(file).unwrap();
    let t: toml::Table = text.parse().unwrap();
    let s = |k: &str| t[k].as_str().unwrap().to_string();
    let (re, im) = (s("real"), s("imag"));
    let sign = if im.starts_with('-') { "" } else { "+" };
    let center = format!("{re}{sign}{im}i");
    let it = t["iterations"].as_integer().unwrap() as u32;
    let p = params(SchemeKind::Picard, 2, "1", "1", "1");
    let (w, h) = SIDES;
    spec(&p, mandel(), &center, &radius_of(&s("zoom")), w, h, it)
}

/// Every golden view: name, spec, engine.
fn views() -> Vec<(String, RenderSpec, Engine)> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("benches/locations");
    let mut v = Vec::new();
    for name in [
        "shallow", "1e14", "1e50", "5e113", "5e227", "4e533", "1e1086",
    ] {
        let s = location(&dir.join(format!("{name}.toml")));
        v.push((format!("bench {name}"), s, Engine::Auto));
    }
    let one_e14 = location(&dir.join("1e14.toml"));
    let mut small = one_e14.clone();
    (small.view.width, small.view.height) = (16, 9);
    v.push((
        "bench 1e14 perturbation".into(),
        one_e14,
        Engine::Perturbation,
    ));
    v.push(("bench 1e14 16x9 mpfr".into(), small, Engine::Mpfr));

    // The default view of `jungck mandelbrot` (n = 2, α = β = ½), framed automatically.
    let ji = params(SchemeKind::JungckIshikawa, 2, "0.5", "0.5", "1");
    let mut s = spec(&ji, mandel(), "0", "1", 160, 120, 1000);
    s.view = auto_frame(&s, 160, 120, LIMIT).unwrap();
    v.push(("jungck-ishikawa mandelbrot auto".into(), s, Engine::Auto));
    // A Julia set of Ishikawa's scheme, n = 3.
    let ish = params(SchemeKind::Ishikawa, 3, "0.6", "0.3", "1");
    let julia = |c: &str| Plane::Julia {
        c: c.parse().unwrap(),
    };
    let s = spec(&ish, julia("-0.2+0.5i"), "0", "1.6", 120, 90, 500);
    v.push(("ishikawa n=3 julia".into(), s, Engine::Auto));
    // Noor (three weights), n = 4, Mandelbrot, f64.
    let noor = params(SchemeKind::Noor, 4, "0.7", "0.4", "0.3");
    let s = spec(&noor, mandel(), "0.1-0.2i", "1.5", 120, 90, 300);
    v.push(("noor n=4 mandelbrot".into(), s, Engine::Auto));
    // A deep Julia view (the README's): Jungck–Ishikawa at 1e-30, BLA.
    let ji6 = params(SchemeKind::JungckIshikawa, 2, "0.6", "0.3", "1");
    let s = spec(
        &ji6,
        julia("-0.4+0.6i"),
        "1.3759538517090117308971413179662387689-0.34248379570988948275028282952450481483i",
        "1e-30",
        96,
        72,
        4000,
    );
    v.push(("jungck-ishikawa julia 1e-30".into(), s, Engine::Auto));
    // A deep Ishikawa view at 5e-32 whose pixels rebase onto the references of all three
    // critical points of F (tests/deep.rs).
    let ish2 = params(SchemeKind::Ishikawa, 2, "0.5", "0.5", "1");
    let c = "-2.1344385302135114698176802031072916666666666666666666666666666666666666666666668\
             -0.753994790671919811409413521853125i";
    let s = spec(&ish2, mandel(), c, "5e-32", 48, 36, 1200);
    v.push(("ishikawa mandelbrot 5e-32 critical".into(), s, Engine::Auto));
    v
}

fn golden_file() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/golden/hashes.txt")
}

fn read_golden() -> BTreeMap<String, String> {
    let text = std::fs::read_to_string(golden_file()).unwrap_or_default();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
        .filter_map(|l| l.rsplit_once(' '))
        .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
        .collect()
}

#[test]
fn outputs_keep_their_golden_hashes() {
    let mut got = BTreeMap::new();
    for (name, s, engine) in views() {
        let t = std::time::Instant::now();
        let r = Renderer::new(
            &s,
            &RenderOptions {
                memory_limit: LIMIT,
                ..RenderOptions::engine(engine)
            },
            None,
        )
        .unwrap();
        let c = r.render().unwrap();
        assert!(
            c.distinct_counts() >= 3,
            "{name}: the view must have structure"
        );
        eprintln!(
            "{name}: {} in {:.2} s, {}",
            r.engine().name(),
            t.elapsed().as_secs_f64(),
            digest(&c)
        );
        got.insert(name, digest(&c));
    }
    if std::env::var_os("JUNGCK_BLESS").is_some() {
        let mut text = String::from(
            "# Golden hashes of tests/golden.rs: view, then FNV-1a of its counts and of its smooth\n\
             # values. Regenerate with JUNGCK_BLESS=1 only for a change of outputs on purpose.\n",
        );
        for (k, v) in &got {
            text.push_str(&format!("{k} {v}\n"));
        }
        std::fs::write(golden_file(), text).unwrap();
        return;
    }
    let want = read_golden();
    let moved: Vec<String> = got
        .iter()
        .filter(|(k, v)| want.get(*k) != Some(v))
        .map(|(k, v)| format!("{k}: {} -> {v}", want.get(k).map_or("(none)", |s| s)))
        .collect();
    assert!(
        moved.is_empty() && want.len() == got.len(),
        "outputs changed (update tests/golden/hashes.txt with JUNGCK_BLESS=1 only if on \
         purpose):\n{}",
        moved.join("\n")
    );
}
