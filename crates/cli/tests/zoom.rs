//! `jungck zoom`: the video ffprobe sees (frame count, size, rate, duration), the frames,
//! counts and strips beside it, an interrupted zoom resumed to the same bytes, and the
//! refusals. The ffmpeg tests print why they skip where ffmpeg is absent, unless
//! `JUNGCK_REQUIRE_FFMPEG` is set (CI installs ffmpeg and sets it, so they cannot skip there).

mod common;

use common::{jungck, scratch, stderr};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// Whether ffmpeg and ffprobe can run here; panics where they are required but missing.
fn have_ffmpeg(test: &str) -> bool {
    let ok = ["ffmpeg", "ffprobe"].iter().all(|t| {
        Command::new(t)
            .arg("-version")
            .output()
            .is_ok_and(|o| o.status.success())
    });
    if !ok {
        assert!(
            std::env::var_os("JUNGCK_REQUIRE_FFMPEG").is_none(),
            "{test}: ffmpeg/ffprobe are required (JUNGCK_REQUIRE_FFMPEG) but not found"
        );
        eprintln!("{test}: skipped: ffmpeg and ffprobe are not installed (apt-get install ffmpeg)");
    }
    ok
}

/// A short zoom: Picard's classical set into a spiral near the main cardioid's neck.
fn zoom_args(out: &Path, w: &str, h: &str, extra: &[&str]) -> Vec<String> {
    let mut v: Vec<String> = [
        "zoom",
        "mandelbrot",
        "--scheme",
        "picard",
        "--center=-0.7453+0.1127i",
        "--radius",
        "1e-4",
        "--width",
        w,
        "--height",
        h,
        "-q",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.push(out.display().to_string());
    for (flag, default) in [("--radius-start", "2"), ("--max-iter", "1500")] {
        if !extra.contains(&flag) && !extra.contains(&"--keyframes") {
            v.extend([flag.to_string(), default.to_string()]);
        }
    }
    v.extend(extra.iter().map(|s| s.to_string()));
    v
}

fn files(dir: &Path, ext: &str) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == ext))
        .collect();
    v.sort();
    v
}

#[test]
fn ffprobe_confirms_the_frames_size_rate_and_duration_asked_for() {
    if !have_ffmpeg("ffprobe_confirms") {
        return;
    }
    let d = scratch("probe");
    let (mp4, frames, counts, strips) = (
        d.join("z.mp4"),
        d.join("frames"),
        d.join("counts"),
        d.join("strips"),
    );
    let args = zoom_args(
        &mp4,
        "64",
        "36",
        &[
            "--fps",
            "10",
            "--duration",
            "1.2",
            "--frames",
            frames.to_str().unwrap(),
            "--counts-dir",
            counts.to_str().unwrap(),
            "--exr-strips",
            strips.to_str().unwrap(),
        ],
    );
    let o = jungck(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let probe = Command::new("ffprobe")
        .args([
            "-v",
            "error",
            "-select_streams",
            "v:0",
            "-count_frames",
            "-show_entries",
            "stream=codec_name,pix_fmt,width,height,r_frame_rate,nb_read_frames:format=duration",
            "-of",
            "default=noprint_wrappers=1",
        ])
        .arg(&mp4)
        .output()
        .unwrap();
    assert!(probe.status.success(), "{}", stderr(&probe));
    let text = String::from_utf8_lossy(&probe.stdout).into_owned();
    let field = |k: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(&format!("{k}=")))
            .unwrap_or_else(|| panic!("{k} in {text}"))
            .to_string()
    };
    assert_eq!(field("codec_name"), "h264", "{text}");
    assert_eq!(field("pix_fmt"), "yuv420p");
    assert_eq!(
        (field("width"), field("height")),
        ("64".into(), "36".into())
    );
    assert_eq!(field("r_frame_rate"), "10/1");
    assert_eq!(field("nb_read_frames"), "12");
    let duration: f64 = field("duration").parse().unwrap();
    assert!((duration - 1.2).abs() < 1e-6, "{duration}");
    // The frames, their counts and the strips beside the video; the working directory gone.
    assert_eq!(files(&frames, "png").len(), 12);
    let npys = files(&counts, "npy");
    assert_eq!(npys.len(), 12);
    let (rows, cols, first) =
        jungck_render::npy::read_npy_u32(&std::fs::read(&npys[0]).unwrap()).unwrap();
    assert_eq!((rows, cols), (36, 64));
    let (_, _, last) =
        jungck_render::npy::read_npy_u32(&std::fs::read(&npys[11]).unwrap()).unwrap();
    assert!(
        last.iter().sum::<u32>() > first.iter().sum::<u32>(),
        "deeper frames count more"
    );
    let exrs = files(&strips, "exr");
    assert!(exrs.iter().any(|p| p.ends_with("flat.exr")));
    let strip0 = jungck_render::rawexr::decode(&std::fs::read(&exrs[1]).unwrap()).unwrap();
    assert!(strip0.k.is_some() && strip0.width > strip0.height * 8);
    assert!(strip0.params.unwrap().contains("strip = \"0\""));
    assert!(
        !d.join("z.mp4.jungck-zoom").exists(),
        "no working directory left"
    );
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn an_interrupted_zoom_resumes_to_the_same_bytes() {
    if !have_ffmpeg("an_interrupted_zoom_resumes") {
        return;
    }
    let d = scratch("resume");
    let extra = ["--fps", "12", "--duration", "2", "--max-iter", "20000"];
    let full = d.join("full.mp4");
    let o = jungck(&zoom_args(&full, "160", "90", &extra));
    assert!(o.status.success(), "{}", stderr(&o));
    let cut = d.join("cut.mp4");
    let args = zoom_args(&cut, "160", "90", &extra);
    let mut stopped = false;
    for wait in [1500, 800, 400] {
        let child = Command::new(env!("CARGO_BIN_EXE_jungck"))
            .args(&args)
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(wait));
        let _ = Command::new("kill")
            .args(["-INT", &child.id().to_string()])
            .status();
        let o = child.wait_with_output().unwrap();
        if o.status.code() == Some(130) {
            assert!(stderr(&o).contains("--resume"), "{}", stderr(&o));
            assert!(!cut.exists(), "no video from an interrupted run");
            stopped = true;
            break;
        }
        // Finished before the signal: try a shorter wait.
        assert!(o.status.success(), "{}", stderr(&o));
        let _ = std::fs::remove_file(&cut);
    }
    assert!(stopped, "the zoom always finished before Ctrl-C");
    let work = d.join("cut.mp4.jungck-zoom");
    assert!(work.exists(), "the finished work is kept");
    let mut resume = args.clone();
    resume.push("--resume".into());
    let o = jungck(&resume);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&cut).unwrap(),
        std::fs::read(&full).unwrap(),
        "resumed = uninterrupted"
    );
    assert!(!work.exists());
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn impossible_zooms_are_refused_before_any_work() {
    let d = scratch("refuse");
    let out = d.join("z.mp4");
    let run = |extra: &[&str], w: &str| jungck(&zoom_args(&out, w, "36", extra));
    let refused = |o: &Output, words: &str| {
        assert_eq!(o.status.code(), Some(2), "{}", stderr(o));
        assert!(stderr(o).contains(words), "{words}: {}", stderr(o));
        assert_eq!(stderr(o).lines().count(), 1, "{}", stderr(o));
    };
    refused(&run(&[], "65"), "even --width and --height");
    refused(&run(&["--radius-start", "1e-5"], "64"), "must be larger");
    refused(&run(&["--counts", "c.npy"], "64"), "still images");
    refused(&run(&["--fps", "0"], "64"), "--fps");
    refused(&run(&["--duration", "0.01"], "64"), "at least 2 frames");
    let keys = d.join("keys.toml");
    std::fs::write(&keys, "[[keyframe]]\ntime = 0\nradius = \"2\"\n").unwrap();
    refused(
        &run(&["--keyframes", keys.to_str().unwrap()], "64"),
        "at least two",
    );
    std::fs::write(
        &keys,
        "[[keyframe]]\ntime = 0\nradius = \"2\"\n[[keyframe]]\ntime = 1\nradius = \"1e-3\"\n",
    )
    .unwrap();
    refused(
        &run(
            &["--keyframes", keys.to_str().unwrap(), "--radius-start", "3"],
            "64",
        ),
        "cannot be used with",
    );
    refused(
        &run(&["--keyframes", keys.to_str().unwrap()], "64"),
        "last keyframe's radius",
    );
    // No ffmpeg on PATH: how to install it, and nothing written.
    let a = zoom_args(&out, "64", "36", &[]);
    let o = Command::new(env!("CARGO_BIN_EXE_jungck"))
        .args(&a)
        .env("PATH", d.join("empty"))
        .output()
        .unwrap();
    refused(&o, "apt-get install ffmpeg");
    let left: Vec<_> = std::fs::read_dir(&d).unwrap().collect();
    assert_eq!(left.len(), 1, "only keys.toml: {left:?}");
    std::fs::remove_dir_all(&d).unwrap();
}
