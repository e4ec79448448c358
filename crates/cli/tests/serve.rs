//! `jungck serve` over real sockets: the HTTP API renders the CLI's bytes at every depth, the
//! `Host` and `Origin` checks, every limit, malformed bodies and frames (the server stays up),
//! and the live stream: passes coarse to fine whose last one equals the API's counts, and a
//! newer view that cancels an older one.

use std::io::{Read, Write};
use std::net::TcpStream;
use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

mod common;

use common::{Server, location_view as location, panned};

/// HTTP for the tests: raw requests over a socket.
trait Http {
    fn request(&self, method: &str, path: &str, headers: &[(&str, &str)], body: &[u8]) -> Reply;
    fn post(&self, path: &str, body: &str) -> Reply;
}

impl Http for Server {
    /// One HTTP/1.1 request; the status, the headers (lower-case names) and the body.
    fn request(&self, method: &str, path: &str, headers: &[(&str, &str)], body: &[u8]) -> Reply {
        let mut s = TcpStream::connect(&self.addr).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(120))).unwrap();
        let mut head = format!(
            "{method} {path} HTTP/1.1\r\nConnection: close\r\nContent-Length: {}\r\n",
            body.len()
        );
        if !headers.iter().any(|(k, _)| k.eq_ignore_ascii_case("host")) {
            head.push_str(&format!("Host: {}\r\n", self.addr));
        }
        for (k, v) in headers {
            head.push_str(&format!("{k}: {v}\r\n"));
        }
        head.push_str("\r\n");
        s.write_all(head.as_bytes()).unwrap();
        s.write_all(body).unwrap();
        let mut raw = Vec::new();
        s.read_to_end(&mut raw).unwrap();
        parse_reply(&raw)
    }

    fn post(&self, path: &str, body: &str) -> Reply {
        self.request(
            "POST",
            path,
            &[("Content-Type", "application/json")],
            body.as_bytes(),
        )
    }
}

struct Reply {
    status: u16,
    headers: Vec<(String, String)>,
    body: Vec<u8>,
}

impl Reply {
    fn text(&self) -> String {
        String::from_utf8_lossy(&self.body).into_owned()
    }

    fn error(&self) -> String {
        let v: serde_json::Value = serde_json::from_slice(&self.body)
            .unwrap_or_else(|_| panic!("not JSON: {}", self.text()));
        v["error"].as_str().expect("an error message").to_string()
    }
}

fn parse_reply(raw: &[u8]) -> Reply {
    let end = raw
        .windows(4)
        .position(|w| w == b"\r\n\r\n")
        .expect("a header");
    let head = String::from_utf8_lossy(&raw[..end]).into_owned();
    let mut lines = head.lines();
    let status = lines
        .next()
        .unwrap()
        .split(' ')
        .nth(1)
        .unwrap()
        .parse()
        .unwrap();
    let headers: Vec<(String, String)> = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_string()))
        .collect();
    let mut body = raw[end + 4..].to_vec();
    if headers
        .iter()
        .any(|(k, v)| k == "transfer-encoding" && v.contains("chunked"))
    {
        body = dechunk(&body);
    }
    Reply {
        status,
        headers,
        body,
    }
}

fn dechunk(mut b: &[u8]) -> Vec<u8> {
    let mut out = Vec::new();
    loop {
        let nl = b.windows(2).position(|w| w == b"\r\n").unwrap();
        let n = usize::from_str_radix(std::str::from_utf8(&b[..nl]).unwrap().trim(), 16).unwrap();
        if n == 0 {
            return out;
        }
        out.extend_from_slice(&b[nl + 2..nl + 2 + n]);
        b = &b[nl + 4 + n..];
    }
}

fn scratch(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("jungck-serve-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The CLI invocation of the same options (`--key=value`, `_` as `-`).
fn cli_args(v: &serde_json::Value) -> Vec<String> {
    let o = v.as_object().unwrap();
    let mut a = vec![o["plane"].as_str().unwrap().to_string()];
    for (k, v) in o {
        if k == "plane" {
            continue;
        }
        let v = match v {
            serde_json::Value::String(s) => s.clone(),
            other => other.to_string(),
        };
        a.push(format!("--{}={v}", k.replace('_', "-")));
    }
    a
}

fn cli(args: &[String]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_api_renders_the_cli_bytes_at_every_depth() {
    let server = Server::start(&[]);
    let d = scratch("api");
    let julia = serde_json::json!({
        "plane": "julia", "alpha": "0.6", "beta": "0.3", "c": "-0.4+0.6i",
        "center": "1.3759538517090117308971413179662387689-0.34248379570988948275028282952450481483i",
        "radius": "1e-30", "width": 64, "height": 36, "max_iter": 4000,
    });
    let framed = serde_json::json!({"plane": "mandelbrot", "n": 3, "width": 48, "height": 32, "max_iter": 200});
    for (name, v) in [
        ("shallow", location("shallow", 64, 36)),
        ("1e50", location("1e50", 64, 36)),
        ("4e533", location("4e533", 64, 36)),
        ("julia", julia),
        ("framed", framed),
    ] {
        let npy = d.join(format!("{name}.npy"));
        let png = d.join(format!("{name}.png"));
        let mut args = cli_args(&v);
        args.extend([
            "-q".to_string(),
            format!("--counts={}", npy.display()),
            format!("--out={}", png.display()),
        ]);
        let o = cli(&args);
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let r = server.post("/api/render", &v.to_string());
        assert_eq!(r.status, 200, "{name}: {}", r.text());
        assert_eq!(r.body, std::fs::read(&npy).unwrap(), "{name}: the counts");
        let r = server.post("/api/render.png", &v.to_string());
        assert_eq!(r.status, 200, "{name}: {}", r.text());
        assert_eq!(r.body, std::fs::read(&png).unwrap(), "{name}: the PNG");
    }
    // The PNG carries its parameters: rerender makes the same bytes.
    let saved = d.join("saved.png");
    let v = location("1e50", 32, 18);
    std::fs::write(&saved, server.post("/api/render.png", &v.to_string()).body).unwrap();
    let again = d.join("again.png");
    let o = cli(&[
        "rerender".into(),
        saved.display().to_string(),
        "-q".into(),
        format!("--out={}", again.display()),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(&again).unwrap(),
        std::fs::read(&saved).unwrap()
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_nucleus_api_finds_what_jungck_nucleus_finds() {
    let server = Server::start(&[]);
    let opts = serde_json::json!({
        "scheme": "picard", "alpha": "1", "beta": "1", "period": 3, "near": "-0.1+0.6i", "digits": 30,
    });
    let r = server.post("/api/nucleus", &opts.to_string());
    assert_eq!(r.status, 200, "{}", r.text());
    let v: serde_json::Value = serde_json::from_slice(&r.body).unwrap();
    let c = v["c"].as_str().unwrap();
    let o = cli(&cli_args_of("nucleus", &opts, &["--format=json"]));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let cli: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let (re, im) = (
        cli["c"]["re"].as_str().unwrap(),
        cli["c"]["im"].as_str().unwrap(),
    );
    // The same digits: the CLI prints scientific notation, the API positional.
    let dec = |s: &str| {
        s.parse::<jungck_core::decimal::Decimal>()
            .unwrap()
            .to_string()
    };
    let (a, b) = c
        .trim_end_matches('i')
        .split_at(c[1..].find(['+', '-']).unwrap() + 1);
    assert_eq!(
        (a.to_string(), b.trim_start_matches('+').to_string()),
        (dec(re), dec(im))
    );
    assert!(
        a.starts_with("-0.12256116687665361997"),
        "the rabbit's nucleus: {c}"
    );
    for (body, words) in [
        (r#"{"period": 3}"#, "--near"),
        (
            r#"{"period": 3, "near": "0", "digits": 5000}"#,
            "limit of 2000",
        ),
        (
            r#"{"period": 3, "near": "0", "plane": "julia"}"#,
            "unknown option",
        ),
    ] {
        let r = server.post("/api/nucleus", body);
        assert_eq!(r.status, 400, "{body}: {}", r.text());
        assert!(r.error().contains(words), "{body}: {}", r.error());
    }
}

/// `jungck <cmd> --key=value …` of a JSON object of options, with `extra`.
fn cli_args_of(cmd: &str, v: &serde_json::Value, extra: &[&str]) -> Vec<String> {
    let mut plane = v.clone();
    plane["plane"] = cmd.into();
    let mut a = cli_args(&plane);
    a.extend(extra.iter().map(|s| s.to_string()));
    a
}

#[test]
fn other_hosts_and_origins_are_refused() {
    let server = Server::start(&[]);
    let body = br#"{"plane": "mandelbrot", "center": "0", "radius": "2", "width": 8, "height": 8}"#;
    let own = format!("http://{}", server.addr);
    let port = server.addr.rsplit(':').next().unwrap().to_string();
    let localhost = format!("localhost:{port}");
    let cases: Vec<(Vec<(&str, &str)>, u16)> = vec![
        (vec![], 200),
        (vec![("Origin", own.as_str())], 200),
        (vec![("Host", localhost.as_str())], 200),
        (vec![("Origin", "http://evil.example")], 403),
        (vec![("Origin", "null")], 403),
        (vec![("Host", "evil.example")], 421),
        (
            vec![
                ("Host", "evil.example:80"),
                ("Origin", "http://evil.example:80"),
            ],
            421,
        ),
    ];
    for (headers, want) in cases {
        let r = server.request("POST", "/api/render", &headers, body);
        assert_eq!(r.status, want, "{headers:?}: {}", r.text());
        if want != 200 {
            assert!(!r.error().is_empty());
        }
        let r = server.request("GET", "/", &headers, b"");
        assert_eq!(r.status, want, "page, {headers:?}");
    }
}

#[test]
fn every_limit_is_checked_before_work_and_named() {
    let server = Server::start(&["--max-renders", "1"]);
    let cases = [
        (
            r#"{"plane": "mandelbrot", "width": 5000, "height": 5000}"#,
            "pixels",
        ),
        (
            r#"{"plane": "mandelbrot", "max_iter": 20000000}"#,
            "max_iter",
        ),
        (
            r#"{"plane": "mandelbrot", "precision": 100000}"#,
            "precision",
        ),
        (
            r#"{"plane": "mandelbrot", "center": "-1.5", "radius": "1e-30000"}"#,
            "precision",
        ),
        (r#"{"plane": "mandelbrot", "width": 0}"#, "from 1 to"),
        (r#"{"plane": "julia", "c": "1e400"}"#, "invalid c"),
        (
            r#"{"plane": "mandelbrot", "out": "x.png"}"#,
            "unknown option",
        ),
        (
            r#"{"plane": "mandelbrot", "n": [2]}"#,
            "expected a string or a number",
        ),
        (r#"{"width": 8}"#, "lacks \"plane\""),
        (r#"{"plane": "torus"}"#, "mandelbrot or julia"),
        (r#"[1, 2]"#, "JSON object"),
        ("{", "not valid JSON"),
    ];
    for (body, words) in cases {
        let r = server.post("/api/render", body);
        assert_eq!(r.status, 400, "{body}: {}", r.text());
        assert!(r.error().contains(words), "{body}: {}", r.error());
    }
    let big = format!(
        r#"{{"plane": "mandelbrot", "scheme": "{}"}}"#,
        "x".repeat(100_000)
    );
    assert_eq!(server.post("/api/render", &big).status, 413);
    // One render at a time: a second request while one runs is refused with 429.
    let slow = r#"{"plane": "mandelbrot", "engine": "mpfr", "center": "-0.75", "radius": "1.5", "width": 400, "height": 300, "max_iter": 3000}"#;
    let addr = server.addr.clone();
    let first = std::thread::spawn(move || {
        let mut s = TcpStream::connect(&addr).unwrap();
        let req = format!(
            "POST /api/render HTTP/1.1\r\nHost: {addr}\r\nContent-Length: {}\r\n\r\n{slow}",
            slow.len()
        );
        s.write_all(req.as_bytes()).unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        // Going away cancels the render.
    });
    std::thread::sleep(Duration::from_millis(500));
    let r = server.post("/api/render", slow);
    first.join().unwrap();
    assert_eq!(r.status, 429, "{}", r.text());
    assert!(r.error().contains("--max-renders"), "{}", r.error());
    assert!(r.headers.iter().any(|(k, _)| k == "retry-after"));
    // The abandoned render stopped: the slot is free again soon.
    let start = Instant::now();
    loop {
        let r = server.post(
            "/api/render",
            r#"{"plane": "mandelbrot", "center": "0", "radius": "2", "width": 8, "height": 8}"#,
        );
        if r.status == 200 {
            break;
        }
        assert!(
            start.elapsed() < Duration::from_secs(10),
            "the abandoned render still runs"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
}

#[test]
fn malformed_bodies_and_frames_never_bring_the_server_down() {
    let server = Server::start(&[]);
    let mut x = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        x
    };
    let atoms = [
        "null",
        "true",
        "1e999",
        "-1",
        "\"\"",
        "\"1e400\"",
        "[]",
        "{}",
        "\"julia\"",
        "0.5",
        "\"-0.75+0.1i\"",
        "4294967296",
        "\"\\u0000\"",
        "\"mandelbrot\"",
    ];
    let keys = [
        "plane", "width", "height", "max_iter", "center", "radius", "c", "n", "alpha", "engine",
        "x",
    ];
    for i in 0..200 {
        let body: Vec<u8> = if i % 4 == 0 {
            (0..(next() % 200)).map(|_| next() as u8).collect()
        } else {
            let fields: Vec<String> = (0..(next() % 6))
                .map(|_| {
                    format!(
                        "\"{}\": {}",
                        keys[(next() % keys.len() as u64) as usize],
                        atoms[(next() % atoms.len() as u64) as usize]
                    )
                })
                .collect();
            format!("{{{}}}", fields.join(", ")).into_bytes()
        };
        let body = if i % 2 == 0 {
            // Small images, so the bodies that happen to be valid render at once.
            let mut v: serde_json::Value =
                serde_json::from_slice(&body).unwrap_or(serde_json::Value::Null);
            if let Some(o) = v.as_object_mut() {
                o.insert("width".into(), 8.into());
                o.insert("height".into(), 8.into());
                o.insert("max_iter".into(), 50.into());
            }
            if v.is_null() {
                body
            } else {
                v.to_string().into_bytes()
            }
        } else {
            body
        };
        let r = server.request("POST", "/api/render", &[], &body);
        assert!(
            r.status == 200 || (400..500).contains(&r.status),
            "{}: {} {}",
            String::from_utf8_lossy(&body),
            r.status,
            r.text()
        );
    }
    // Garbage on the stream: an error message each, and the connection still serves a view.
    let (mut ws, _) = tungstenite::connect(format!("ws://{}/ws", server.addr)).unwrap();
    for bad in [
        tungstenite::Message::Binary(vec![1, 2, 3].into()),
        tungstenite::Message::Text("not json".into()),
        tungstenite::Message::Text(r#"{"seq": 1}"#.into()),
        tungstenite::Message::Text(r#"{"seq": 2, "view": {"plane": "julia", "width": -3}}"#.into()),
    ] {
        ws.send(bad).unwrap();
        let reply = ws.read().unwrap();
        let v: serde_json::Value = serde_json::from_str(reply.to_text().unwrap()).unwrap();
        assert_eq!(v["type"], "error", "{v}");
    }
    let view = r#"{"seq": 3, "view": {"plane": "mandelbrot", "center": "0", "radius": "2", "width": 8, "height": 8}}"#;
    ws.send(tungstenite::Message::Text(view.into())).unwrap();
    let (_, frames) = read_until_done(&mut ws, 3);
    assert!(!frames.is_empty());
    assert_eq!(server.request("GET", "/api/palettes", &[], b"").status, 200);
}

/// A pass of the stream: step, cols, rows and the values (checked against its distance
/// estimates, which follow them).
type Frame = (u32, u32, u32, Vec<f32>);
type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

/// The "view" message and the binary frames of view `seq` until its "done" (frames of other
/// views are skipped).
fn read_until_done(ws: &mut Socket, seq: u32) -> (serde_json::Value, Vec<Frame>) {
    let (mut info, mut frames) = (serde_json::Value::Null, Vec::new());
    loop {
        match ws.read().unwrap() {
            tungstenite::Message::Binary(b) => {
                let u = |i: usize| u32::from_le_bytes(b[i..i + 4].try_into().unwrap());
                assert_eq!(&b[..4], b"JGK2");
                if u(4) != seq {
                    continue;
                }
                let n = (u(12) * u(16)) as usize;
                assert_eq!(b.len(), 20 + 12 * n, "values and distance estimates");
                let floats: Vec<f32> = b[20..]
                    .chunks_exact(4)
                    .map(|c| f32::from_le_bytes(c.try_into().unwrap()))
                    .collect();
                let (values, de) = floats.split_at(n);
                for (v, d) in values.iter().zip(de.chunks_exact(2)) {
                    let len = d[0].hypot(d[1]);
                    // Zero inside; positive and finite for every escaped pixel.
                    assert_eq!(v.is_nan(), len == 0.0, "{v} {d:?}");
                    assert!(len.is_finite());
                }
                frames.push((u(8), u(12), u(16), values.to_vec()));
            }
            tungstenite::Message::Text(t) => {
                let v: serde_json::Value = serde_json::from_str(&t).unwrap();
                assert_ne!(v["type"], "error", "{v}");
                if v["seq"] == seq && v["type"] == "view" {
                    info = v;
                } else if v["seq"] == seq && v["type"] == "done" {
                    return (info, frames);
                }
            }
            _ => {}
        }
    }
}

/// The fraction of pixels where a full pass's values and the API's NPY counts of the same view
/// disagree: on whether the pixel escaped, or on its count (ν's whole part, or the count).
fn frame_disagreement(npy: &[u8], values: &[f32], max_iter: u32) -> f64 {
    let header = u16::from_le_bytes([npy[8], npy[9]]) as usize + 10;
    let counts: Vec<u32> = npy[header..]
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes(c.try_into().unwrap()))
        .collect();
    assert_eq!(counts.len(), values.len());
    let differ = counts
        .iter()
        .zip(values)
        .filter(|&(&k, &v)| {
            if k == max_iter || v.is_nan() {
                (k == max_iter) != v.is_nan()
            } else {
                (v - k as f32).abs() > 1.0 + 1e-3 * k as f32
            }
        })
        .count();
    differ as f64 / counts.len() as f64
}

/// Sends view `seq` and reads it to the end.
fn stream_view(
    ws: &mut Socket,
    seq: u32,
    view: &serde_json::Value,
) -> (serde_json::Value, Vec<Frame>) {
    let req = serde_json::json!({"seq": seq, "view": view});
    ws.send(tungstenite::Message::Text(req.to_string().into()))
        .unwrap();
    read_until_done(ws, seq)
}

#[test]
fn the_stream_refines_to_the_api_counts_and_a_new_view_cancels_the_old() {
    let server = Server::start(&["--max-renders", "1"]);
    let (mut ws, _) = tungstenite::connect(format!("ws://{}/ws", server.addr)).unwrap();
    let view = location("1e50", 96, 64);
    let npy = server.post("/api/render", &view.to_string()).body;
    let (_, frames) = stream_view(&mut ws, 1, &view);
    let steps: Vec<u32> = frames.iter().map(|f| f.0).collect();
    assert_eq!(steps, [8, 4, 1], "coarse to fine");
    let (_, cols, rows, values) = frames.last().unwrap();
    assert_eq!((*cols, *rows), (96, 64));
    // The last pass is the whole image: its values say which pixels escaped and their counts
    // (ν's whole part or the count), those of the API's NPY to the deep engine's tolerance
    // (the stream's references are made to serve the next views too).
    let max_iter = view["max_iter"].as_u64().unwrap() as u32;
    let rate = frame_disagreement(&npy, values, max_iter);
    assert!(rate <= 0.005, "{:.2} % differ", 100.0 * rate);
    // A slow view (about a minute in direct MPFR), then a quick one: with one render slot,
    // the quick one can only run once the slow one has stopped.
    let slow = serde_json::json!({"seq": 2, "view": {
        "plane": "mandelbrot", "engine": "mpfr", "center": "-0.75", "radius": "1.5",
        "width": 400, "height": 300, "max_iter": 3000,
    }});
    let quick = serde_json::json!({"seq": 3, "view": {"plane": "mandelbrot", "center": "0", "radius": "2", "width": 16, "height": 16}});
    ws.send(tungstenite::Message::Text(slow.to_string().into()))
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let start = Instant::now();
    ws.send(tungstenite::Message::Text(quick.to_string().into()))
        .unwrap();
    let (_, frames) = read_until_done(&mut ws, 3);
    assert_eq!(frames.last().unwrap().0, 1);
    assert!(
        start.elapsed() < Duration::from_secs(20),
        "the quick view waited {:?} for the slow one",
        start.elapsed()
    );
}

#[test]
fn pans_and_zooms_on_the_stream_reuse_the_references() {
    // The reference orbit of the 1e50 view is 263 010 MPFR steps: a pan of 10 % of the width
    // and a zoom in by 2 render on it, and agree with fresh renders of their own views.
    let server = Server::start(&[]);
    let (mut ws, _) = tungstenite::connect(format!("ws://{}/ws", server.addr)).unwrap();
    let (w, h) = (96, 64);
    let view = location("1e50", w, h);
    let (info, _) = stream_view(&mut ws, 1, &view);
    assert_eq!(info["reused"], false, "{info}");
    let (center, radius) = (
        view["center"].as_str().unwrap(),
        view["radius"].as_str().unwrap(),
    );
    let mut pan = view.clone();
    pan["center"] = panned(center, radius, 0.1, w, h).into();
    let mut zoom = view.clone();
    assert_eq!(radius, "2e-50");
    zoom["radius"] = "1e-50".into();
    let mut other = view.clone();
    other["max_iter"] = (view["max_iter"].as_u64().unwrap() / 2).into();
    let max_iter = view["max_iter"].as_u64().unwrap() as u32;
    for (seq, next, reused) in [(2, &pan, true), (3, &zoom, true), (4, &other, false)] {
        let (info, frames) = stream_view(&mut ws, seq, next);
        assert_eq!(info["reused"], reused, "{info}");
        if reused {
            let npy = server.post("/api/render", &next.to_string()).body;
            let rate = frame_disagreement(&npy, &frames.last().unwrap().3, max_iter);
            assert!(rate <= 0.005, "view {seq}: {:.2} % differ", 100.0 * rate);
        }
    }
}

#[test]
fn an_api_render_reports_its_progress_by_token() {
    let server = Server::start(&[]);
    // Direct MPFR at 100x75: seconds, in batches of rows.
    let body = r#"{"plane": "mandelbrot", "engine": "mpfr", "center": "-0.75", "radius": "1.5",
        "width": 100, "height": 75, "max_iter": 3000}"#;
    let seen = std::thread::scope(|s| {
        let render = s.spawn(|| server.post("/api/render.png?progress=save-1", body));
        let mut seen = Vec::new();
        while !render.is_finished() {
            let r = server.request("GET", "/api/progress?token=save-1", &[], b"");
            if r.status == 200 {
                let v: serde_json::Value = serde_json::from_slice(&r.body).unwrap();
                seen.push((v["done"].as_u64().unwrap(), v["total"].as_u64().unwrap()));
            } else {
                assert_eq!(r.status, 404, "{}", r.text());
            }
            std::thread::sleep(Duration::from_millis(50));
        }
        let png = render.join().unwrap();
        assert_eq!(png.status, 200, "{}", png.text());
        assert_eq!(&png.body[1..4], b"PNG");
        seen
    });
    // Rows done grow to the height, and some were seen part way.
    assert!(seen.windows(2).all(|w| w[0].0 <= w[1].0), "{seen:?}");
    assert!(
        seen.iter()
            .all(|&(d, t)| t == 75 && d <= t || (d, t) == (0, 0)),
        "{seen:?}"
    );
    assert!(seen.iter().any(|&(d, t)| 0 < d && d < t), "{seen:?}");
    // Gone once the render is done; malformed tokens and queries are refused.
    let gone = server.request("GET", "/api/progress?token=save-1", &[], b"");
    assert_eq!(gone.status, 404);
    assert!(gone.error().contains("save-1"), "{}", gone.error());
    for (path, words) in [
        ("/api/progress", "lacks ?token="),
        ("/api/progress?token=a%20b", "progress token is 1 to 64"),
        ("/api/progress?progress=x", "unknown query parameter"),
    ] {
        let r = server.request("GET", path, &[], b"");
        assert_eq!(r.status, 400, "{path}");
        assert!(r.error().contains(words), "{path}: {}", r.error());
    }
    let r = server.post(&format!("/api/render?progress={}", "x".repeat(65)), body);
    assert_eq!(r.status, 400);
    assert!(r.error().contains("1 to 64"), "{}", r.error());
    let r = server.post("/api/render?width=3", body);
    assert_eq!(r.status, 400);
    assert!(
        r.error().contains("unknown query parameter"),
        "{}",
        r.error()
    );
}
