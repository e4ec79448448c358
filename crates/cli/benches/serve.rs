//! `jungck serve` from the page's side: time from sending a view on the live stream to its first
//! preview pass and to its full frame, at 1280×720 on the 1e50 and 4e533 benchmark views, for
//! the first visit and after a pan of 10 % of the width, beside the CLI's render of the same
//! view. Rounds interleave the variants, and medians are printed, since this host's speed
//! drifts. `cargo bench -p jungck-cli --bench serve` (`-- --rounds N`, default 3).

#[path = "../tests/common/mod.rs"]
mod common;

use common::{location, panned};
use std::net::TcpStream;
use std::process::Command;
use std::time::Instant;
use tungstenite::Message;

type Socket = tungstenite::WebSocket<tungstenite::stream::MaybeTlsStream<TcpStream>>;

const W: u32 = 1280;
const H: u32 = 720;

fn view(center: &str, radius: &str, max_iter: u64) -> serde_json::Value {
    serde_json::json!({
        "plane": "mandelbrot", "scheme": "picard", "alpha": "1", "beta": "1",
        "center": center, "radius": radius, "width": W, "height": H, "max_iter": max_iter,
    })
}

/// Seconds to the first binary frame and to "done" of one view, and whether it reused the
/// references of a view before.
fn stream(ws: &mut Socket, seq: u64, v: &serde_json::Value) -> (f64, f64, bool) {
    let start = Instant::now();
    let req = serde_json::json!({"seq": seq, "view": v});
    ws.send(Message::Text(req.to_string().into())).unwrap();
    let (mut first, mut reused) = (None, false);
    loop {
        match ws.read().unwrap() {
            Message::Binary(_) => {
                first.get_or_insert(start.elapsed().as_secs_f64());
            }
            Message::Text(t) => {
                let m: serde_json::Value = serde_json::from_str(&t).unwrap();
                assert_ne!(m["type"], "error", "{m}");
                if m["type"] == "view" && m["seq"] == seq {
                    reused = m["reused"] == true;
                }
                if m["type"] == "done" && m["seq"] == seq {
                    return (
                        first.unwrap_or(f64::NAN),
                        start.elapsed().as_secs_f64(),
                        reused,
                    );
                }
            }
            _ => {}
        }
    }
}

fn cli(v: &serde_json::Value) -> f64 {
    let out = std::env::temp_dir().join(format!("jungck-serve-bench-{}.png", std::process::id()));
    let o = v.as_object().unwrap();
    let mut args = vec!["mandelbrot".to_string(), "-q".into()];
    for (k, v) in o.iter().filter(|(k, _)| *k != "plane") {
        let v = v
            .as_str()
            .map(str::to_string)
            .unwrap_or_else(|| v.to_string());
        args.push(format!("--{}={v}", k.replace('_', "-")));
    }
    args.push(format!("--out={}", out.display()));
    let start = Instant::now();
    let st = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(&args)
        .status()
        .unwrap();
    assert!(st.success());
    let _ = std::fs::remove_file(out);
    start.elapsed().as_secs_f64()
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args()
        .skip_while(|a| a != "--rounds")
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or(3);
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    println!(
        "jungck serve, {W}x{H}, {} threads, {cpu}, medians of {rounds} interleaved rounds (s)",
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    println!(
        "| view | first preview | full frame | after a 10 % pan: preview | full | CLI render |"
    );
    println!("|---|---:|---:|---:|---:|---:|");
    let mut seq = 0;
    for name in ["1e50", "4e533"] {
        let (center, radius, max_iter) = location(name);
        let (a, b) = (
            view(&center, &radius, max_iter),
            view(&panned(&center, &radius, 0.1, W, H), &radius, max_iter),
        );
        let mut t: [Vec<f64>; 5] = Default::default();
        for _ in 0..rounds {
            // A fresh server per round: the first visit reuses nothing, the pan reuses its
            // references.
            let server = common::Server::start(&[]);
            let (mut ws, _) = tungstenite::connect(format!("ws://{}/ws", server.addr)).unwrap();
            seq += 1;
            let (p, f, first_reused) = stream(&mut ws, seq, &a);
            seq += 1;
            let (pp, pf, pan_reused) = stream(&mut ws, seq, &b);
            assert!(
                !first_reused && pan_reused,
                "{name}: the pan reuses the references"
            );
            drop(server);
            let c = cli(&a);
            for (v, x) in t.iter_mut().zip([p, f, pp, pf, c]) {
                v.push(x);
            }
        }
        let m: Vec<String> = t.into_iter().map(|v| format!("{:.3}", median(v))).collect();
        println!("| {name} | {} |", m.join(" | "));
    }
}
