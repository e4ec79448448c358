//! `jungck zoom`: a zoom video into one view, from exponential-map strips rendered once on
//! shared references (see the `jungck-zoom` crate), as H.264 through the system's ffmpeg,
//! numbered PNG frames, per-frame counts and the strips themselves in EXR.
//!
//! Work is kept in files as it finishes — the strips (`strip_00000.exr`, …, `flat.exr`) and
//! the frames — so that Ctrl-C loses at most the strip and the frames in progress and
//! `--resume` continues from the files whose parameters match, to the same bytes as an
//! uninterrupted run. Strips no later frame needs are deleted unless `--exr-strips` keeps
//! them; the working directory goes once the video is written.

use crate::args::{UsageError, check_outputs, parse_positive};
use crate::out::outln;
use crate::render_cmd::{
    CANCEL, ImageArgs, Job, JuliaArgs, MandelbrotArgs, install_interrupt_handler, plane_job,
    progress_bar, save_params,
};
use anyhow::{Context, Result};
use clap::{Args, Subcommand};
use jungck_core::decimal::Decimal;
use jungck_render::colour::{Colourer, sample_offset};
use jungck_render::pngmeta::{encode_png_with_text, read_png_text};
use jungck_render::rawexr;
use jungck_render::{Counts, Plane, RenderError, write_bytes_atomic};
use jungck_zoom::{Assembler, FrameTable, Geometry, Source, StripRenderer, Timeline};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

#[derive(Args, Debug, Clone)]
pub struct ZoomArgs {
    #[command(subcommand)]
    pub plane: ZoomPlane,
}

#[derive(Subcommand, Debug, Clone)]
pub enum ZoomPlane {
    /// Zoom into a Mandelbrot-plane view (pixel = c).
    Mandelbrot(Box<ZoomMandelbrot>),
    /// Zoom into a Julia-plane view (pixel = x_0).
    Julia(Box<ZoomJulia>),
}

#[derive(Args, Debug, Clone)]
pub struct ZoomMandelbrot {
    #[command(flatten)]
    pub view: MandelbrotArgs,
    #[command(flatten)]
    pub video: VideoArgs,
}

#[derive(Args, Debug, Clone)]
pub struct ZoomJulia {
    #[command(flatten)]
    pub view: JuliaArgs,
    #[command(flatten)]
    pub video: VideoArgs,
}

/// The video: its timing, where it starts, and the outputs beside `--out`.
#[derive(Args, Debug, Clone)]
pub struct VideoArgs {
    /// Frames per second.
    #[arg(long, default_value = "30", value_parser = parse_fps, allow_hyphen_values = true)]
    pub fps: u32,
    /// Seconds the video lasts at a constant zoom speed (default: one octave of radius per
    /// second).
    #[arg(long, value_parser = parse_seconds, allow_hyphen_values = true, conflicts_with_all = ["speed", "keyframes"])]
    pub duration: Option<f64>,
    /// Zoom speed in octaves (halvings of the radius) per second, instead of --duration.
    #[arg(long, value_parser = parse_speed, allow_hyphen_values = true, conflicts_with = "keyframes")]
    pub speed: Option<f64>,
    /// The first frame's radius (default: the whole set's automatic framing, widened to keep
    /// it in view around the zoom's centre). The view's --radius is the last frame's.
    #[arg(long, value_parser = parse_positive, allow_hyphen_values = true, conflicts_with = "keyframes")]
    pub radius_start: Option<Decimal>,
    /// A TOML file of [[keyframe]] tables (time = SECONDS, radius = "DECIMAL"): the radius at
    /// each time, the depth between them a monotone cubic. The first is at time 0 and sets
    /// the start; the last must have the view's --radius.
    #[arg(long)]
    pub keyframes: Option<PathBuf>,
    /// H.264 quality (x264's constant rate factor: 0 lossless … 51 worst; 18 looks lossless).
    #[arg(long, default_value = "18", value_parser = parse_crf, allow_hyphen_values = true)]
    pub crf: u32,
    /// Also keep every frame as a numbered PNG in this directory (frame_00000.png, …).
    #[arg(long)]
    pub frames: Option<PathBuf>,
    /// Also write every frame's escape counts (the sample nearest each pixel's centre) as
    /// NumPy <u4 arrays frame_00000.npy, … in this directory.
    #[arg(long)]
    pub counts_dir: Option<PathBuf>,
    /// Keep the exponential-map strips as EXR files in this directory (N, NF, K and, with a
    /// distance-estimate colouring, DEX/DEY), for zoomasm and the like.
    #[arg(long)]
    pub exr_strips: Option<PathBuf>,
    /// Write nothing: render N strips spread evenly over the depth (and the flat image),
    /// timing each, and print what all the strips would cost.
    #[arg(long, value_name = "N", value_parser = parse_estimate, allow_hyphen_values = true)]
    pub estimate: Option<u32>,
}

fn parse_estimate(s: &str) -> Result<u32, String> {
    crate::args::parse_whole(s, 2, 1000, " strips").map(|v| v as u32)
}

fn parse_fps(s: &str) -> Result<u32, String> {
    crate::args::parse_whole(
        s,
        1,
        u64::from(jungck_zoom::plan::MAX_FPS),
        " frames per second",
    )
    .map(|v| v as u32)
}

fn positive_number(s: &str, max: f64, what: &str) -> Result<f64, String> {
    match s.trim().parse::<f64>() {
        Ok(v) if v > 0.0 && v <= max => Ok(v),
        _ => Err(format!("must be {what} above 0 and at most {max}")),
    }
}

fn parse_seconds(s: &str) -> Result<f64, String> {
    positive_number(s, 86_400.0, "a number of seconds")
}

fn parse_speed(s: &str) -> Result<f64, String> {
    positive_number(s, 10_000.0, "a number of octaves per second")
}

fn parse_crf(s: &str) -> Result<u32, String> {
    crate::args::parse_whole(s, 0, 51, "").map(|v| v as u32)
}

/// A zoom stopped by Ctrl-C or SIGTERM (exit status 130): what is kept, and how to go on.
#[derive(Debug, thiserror::Error)]
#[error(
    "interrupted: {strips} of {total_strips} strips and {frames} of {total_frames} frames are \
     done and kept in {dir}; run the same command with --resume to finish"
)]
pub struct Interrupted {
    strips: u32,
    total_strips: u32,
    frames: usize,
    total_frames: usize,
    dir: String,
}

/// Why `--out` cannot be written: `ffmpeg` is not on PATH.
const NO_FFMPEG: &str = "--out needs ffmpeg, which is not on PATH: install it (Debian/Ubuntu: \
                         apt-get install ffmpeg), or write --frames DIR and encode them yourself";

pub fn run(a: &ZoomArgs, given: &[&str]) -> Result<()> {
    let (image, video, plane) = match &a.plane {
        ZoomPlane::Mandelbrot(m) => (
            &m.view.image,
            &m.video,
            Plane::Mandelbrot {
                z0: m.view.z0.clone(),
            },
        ),
        ZoomPlane::Julia(j) => (
            &j.view.image,
            &j.video,
            Plane::Julia {
                c: j.view.c.clone(),
            },
        ),
    };
    for (flag, set) in [
        ("--counts", image.counts.is_some()),
        ("--de", image.de.is_some()),
        ("--exr", image.exr.is_some()),
        ("--check-mpfr", image.run.check_mpfr.is_some()),
    ] {
        if set {
            return Err(UsageError(format!(
                "{flag} is for still images: a zoom writes --out VIDEO, --frames DIR, \
                 --counts-dir DIR and --exr-strips DIR"
            ))
            .into());
        }
    }
    if image.params.is_none() && (image.center.is_none() || image.radius.is_none()) {
        return Err(UsageError(
            "give the view the zoom ends at: --center and --radius (or --params FILE)".into(),
        )
        .into());
    }
    let job = plane_job(image, plane, given)?;
    let plan = Plan::new(image, video, &job)?;
    plan.run(image, video, &job)
}

/// Everything decided before any pixel: the timeline, the strips, the outputs.
struct Plan {
    timeline: Timeline,
    geometry: Geometry,
    r_start: Decimal,
    /// The video file, when one is asked for (`--out`, or by default when nothing else is).
    out: Option<PathBuf>,
    /// Where the frames' PNGs go (the user's --frames, or the working directory's).
    frames_dir: Option<PathBuf>,
    strips_dir: PathBuf,
    work: PathBuf,
    /// What determines the strips (the view, the geometry, the engine options), in every
    /// strip file: a video in other colours or at another speed reuses them.
    strip_text: String,
    /// The video's whole description, in every frame file.
    text: String,
}

impl Plan {
    fn new(image: &ImageArgs, video: &VideoArgs, job: &Job) -> Result<Plan> {
        let usage = |m: String| anyhow::Error::from(UsageError(m));
        let spec = &job.spec;
        let r_end = spec.view.radius.clone();
        let ln = |d: &Decimal| jungck_mpfr::polar::ln_abs(d).expect("radii are positive");
        let (timeline, r_start) = match &video.keyframes {
            Some(path) => {
                let text = std::fs::read_to_string(path).map_err(|e| {
                    usage(format!("cannot read the keyframes {}: {e}", path.display()))
                })?;
                let keys = jungck_zoom::parse_keyframes(&text)
                    .map_err(|e| usage(format!("{}: {e}", path.display())))?;
                let t = Timeline::keyframes(video.fps, &keys)
                    .map_err(|e| usage(format!("{}: {e}", path.display())))?;
                let last = keys.last().map(|k| k.radius.clone());
                if last.as_ref() != Some(&r_end) {
                    return Err(usage(format!(
                        "{}: the last keyframe's radius must be the view's --radius {r_end}",
                        path.display()
                    )));
                }
                (t, keys[0].radius.clone())
            }
            None => {
                let r_start = match &video.radius_start {
                    Some(r) => r.clone(),
                    None => default_start(job, image)?,
                };
                let x_end = ln(&r_end) - ln(&r_start);
                if x_end >= 0.0 {
                    return Err(usage(format!(
                        "--radius-start {r_start} must be larger than the view's --radius \
                         {r_end}: a zoom goes in"
                    )));
                }
                let octaves = -x_end / std::f64::consts::LN_2;
                let seconds = match (video.duration, video.speed) {
                    (Some(d), _) => d,
                    (None, Some(s)) => octaves / s,
                    (None, None) => octaves,
                };
                let frames = (seconds * f64::from(video.fps)).round() as u64;
                let t = Timeline::constant(video.fps, frames, x_end)
                    .map_err(|e| usage(e.to_string()))?;
                (t, r_start)
            }
        };
        let density = f64::from(job.samples).sqrt();
        let (w, h) = (spec.view.width, spec.view.height);
        // Frames deeper than the last are drawn from its flat image; none may be shallower
        // than the first (the strips start at its corner).
        let x_end = timeline.deepest();
        if timeline.x.iter().any(|&x| x > 1e-12) {
            return Err(usage(
                "a keyframe's radius is larger than the first's: the strips start at the first \
                 frame; make the first keyframe the widest"
                    .into(),
            ));
        }
        let geometry = Geometry::new(w, h, density, x_end).map_err(usage)?;
        let nothing_else =
            video.frames.is_none() && video.counts_dir.is_none() && video.exr_strips.is_none();
        let out = match &image.out {
            Some(o) => Some(o.clone()),
            None if nothing_else => Some(PathBuf::from("zoom.mp4")),
            None => None,
        };
        if out.is_some() && (w % 2 == 1 || h % 2 == 1) {
            return Err(usage(format!(
                "H.264 in yuv420p needs an even --width and --height, not {w}x{h}"
            )));
        }
        if let Some(o) = &out {
            if jungck_render::is_stdout(o) {
                return Err(usage(
                    "--out - is not supported for a video: name a file (zoom.mp4)".into(),
                ));
            }
            check_outputs(&[("--out", o.as_path())])?;
        }
        let work = match (&out, &video.frames, &video.counts_dir, &video.exr_strips) {
            (Some(o), ..) => {
                let mut name = o.file_name().unwrap_or_default().to_os_string();
                name.push(".jungck-zoom");
                o.with_file_name(name)
            }
            (None, Some(d), ..) | (None, None, Some(d), _) | (None, None, None, Some(d)) => {
                d.join(".jungck-zoom")
            }
            (None, None, None, None) => unreachable!("a default --out is set"),
        };
        let frames_dir = match (&video.frames, &out) {
            (Some(d), _) => Some(d.clone()),
            (None, Some(_)) => Some(work.join("frames")),
            (None, None) => None,
        };
        let strips_dir = video
            .exr_strips
            .clone()
            .unwrap_or_else(|| work.join("strips"));
        let strip_text = strip_description(job, &r_start, &geometry, &image.run);
        let text = format!("{strip_text}{}", video_description(job, &timeline));
        Ok(Plan {
            timeline,
            geometry,
            r_start,
            out,
            frames_dir,
            strips_dir,
            work,
            strip_text,
            text,
        })
    }

    /// Bytes the run will hold on disk at most: the strips a frame needs at once (or all of
    /// them, with --exr-strips), the frames' PNGs and counts, the video (estimated from their
    /// uncompressed sizes: EXR and PNG compress fractal data by 2–4×, H.264 by far more).
    fn disk_needed(&self, video: &VideoArgs, de: bool) -> u64 {
        let g = &self.geometry;
        let per_strip = u64::from(g.strip_w) * u64::from(g.strip_h) * if de { 20 } else { 12 };
        let kept = if video.exr_strips.is_some() {
            u64::from(g.strips)
        } else {
            16
        };
        let (w, h) = g.frame;
        let px = u64::from(w) * u64::from(h);
        let frames = self.timeline.frames() as u64;
        let mut need = kept * per_strip + u64::from(g.flat_side).pow(2) * 20;
        if self.frames_dir.is_some() {
            need += frames * px * 3;
        }
        if video.counts_dir.is_some() {
            need += frames * px * 4;
        }
        if self.out.is_some() {
            need += frames * px / 8;
        }
        need
    }

    fn run(&self, image: &ImageArgs, video: &VideoArgs, job: &Job) -> Result<()> {
        let run = &image.run;
        if let Some(n) = video.estimate {
            return self.estimate(n, job, run);
        }
        let ffmpeg = if self.out.is_some() {
            Some(find_ffmpeg()?)
        } else {
            None
        };
        let de = job.colouring.shading.needs_de();
        for d in [
            Some(&self.work),
            self.frames_dir.as_ref(),
            video.counts_dir.as_ref(),
        ]
        .into_iter()
        .flatten()
        .chain([&self.strips_dir])
        {
            std::fs::create_dir_all(d)
                .with_context(|| format!("cannot create the directory {}", d.display()))?;
        }
        let need = self.disk_needed(video, de);
        if let Ok(free) = fs4::available_space(&self.work)
            && need > free
        {
            return Err(UsageError(format!(
                "this video needs up to {} MiB on the disk of {}, which has {} MiB free: lower \
                 --duration, --width/--height or --samples, or write to a larger disk",
                need >> 20,
                self.work.display(),
                free >> 20
            ))
            .into());
        }
        save_params(job, image.save_params.as_deref())?;
        install_interrupt_handler();
        let mut opts = run.render_options();
        opts.de = de;
        let g = &self.geometry;
        let n_frames = self.timeline.frames();
        let start = std::time::Instant::now();
        let mut strips = StripRenderer::new(g, &job.spec, &self.r_start, opts);
        // The colouring of every frame, fixed by the final view.
        let flat_counts = self.strip(&mut strips, g.strips, run)?;
        let colouring = jungck_zoom::video_colouring(&job.colouring, &flat_counts);
        let colourer = Colourer::new(&flat_counts, &colouring);
        let offsets: Vec<(f64, f64)> = (0..job.samples).map(sample_offset).collect();
        let table = FrameTable::new(g.frame.0, g.frame.1, &offsets);
        let range = table.ln_range();
        let asm = Assembler {
            geometry: g,
            table: &table,
            colourer: &colourer,
            per_frame: colouring.shading.needs_de(),
        };
        let flat = asm.source(g.strips, flat_counts);
        let needs: Vec<_> = self.timeline.x.iter().map(|&x| g.needs(x, range)).collect();
        // The last frame that needs strip j (to delete it after), and which frames are done.
        let mut last_use = vec![None::<usize>; g.strips as usize];
        for (k, (s, _)) in needs.iter().enumerate() {
            if let Some((a, b)) = s {
                for j in *a..=*b {
                    last_use[j as usize] = Some(k);
                }
            }
        }
        let done: Vec<bool> = (0..n_frames)
            .map(|k| run.resume && self.frame_done(k, video))
            .collect();
        let frames_left = done.iter().filter(|d| !**d).count();
        let bar = (!run.quiet).then(|| progress_bar(frames_left, "frames"));
        let mut loaded: BTreeMap<u32, Source> = BTreeMap::new();
        // Frames are encoded and written on a thread of their own while the next is
        // assembled (the PNG encoder is serial); a few wait in between.
        let finished = std::thread::scope(|sc| -> Result<bool> {
            let (tx, rx) = std::sync::mpsc::sync_channel::<(usize, jungck_zoom::Frame)>(2);
            let writer = sc.spawn(move || -> Result<()> {
                for (k, f) in rx {
                    self.write_frame(k, &f, video)?;
                }
                Ok(())
            });
            let fed = (|| -> Result<bool> {
                for k in 0..n_frames {
                    if done[k] {
                        continue;
                    }
                    let (range_k, _) = needs[k];
                    if let Some((a, b)) = range_k {
                        loaded.retain(|&j, _| j >= a);
                        for j in a..=b {
                            if let std::collections::btree_map::Entry::Vacant(e) = loaded.entry(j) {
                                let counts = match self.strip(&mut strips, j, run) {
                                    Ok(c) => c,
                                    Err(_) if CANCEL.load(Ordering::Relaxed) => return Ok(false),
                                    Err(e) => return Err(e),
                                };
                                e.insert(asm.source(j, counts));
                            }
                        }
                    }
                    if CANCEL.load(Ordering::Relaxed) {
                        return Ok(false);
                    }
                    let (first, list): (u32, Vec<&Source>) = match range_k {
                        Some((a, b)) => (a, (a..=b).map(|j| &loaded[&j]).collect()),
                        None => (0, Vec::new()),
                    };
                    let frame = asm.frame(self.timeline.x[k], first, &list, Some(&flat));
                    if tx.send((k, frame)).is_err() {
                        // The writer stopped on an error, which it returns.
                        return Ok(true);
                    }
                    if let Some(b) = &bar {
                        b.inc(1);
                    }
                    // Strips no later frame needs: gone from the disk unless kept on request.
                    if video.exr_strips.is_none() {
                        for (j, l) in last_use.iter().enumerate() {
                            if *l == Some(k) {
                                let _ = std::fs::remove_file(self.strip_path(j as u32));
                            }
                        }
                    }
                }
                Ok(true)
            })();
            drop(tx);
            let wrote = writer.join().expect("the frame writer does not panic");
            let finished = fed?;
            wrote?;
            Ok(finished)
        })?;
        if !finished {
            if let Some(b) = &bar {
                b.abandon();
            }
            return Err(self.interrupted_count());
        }
        if let Some(b) = &bar {
            b.finish_and_clear();
        }
        drop(loaded);
        if let (Some(out), Some(ffmpeg)) = (&self.out, &ffmpeg) {
            self.encode(ffmpeg, out, video.crf)?;
        }
        self.clean_up(video);
        if !run.quiet {
            let what = match &self.out {
                Some(o) => o.display().to_string(),
                None => "the frames".into(),
            };
            eprintln!(
                "wrote {what}: {n_frames} frames {}x{} at {} fps ({:.2} s), from {} strips \
                 {}x{} and a flat image {}x{} on {} reference preparations, in {:.1} s",
                g.frame.0,
                g.frame.1,
                self.timeline.fps,
                self.timeline.duration(),
                g.strips,
                g.strip_w,
                g.strip_h,
                g.flat_side,
                g.flat_side,
                strips.preparations,
                start.elapsed().as_secs_f64()
            );
        }
        Ok(())
    }

    /// `--estimate N`: the strips' cost, from `n` of them spread over the depth (each with
    /// the preparation the video pays for it), and the frames' from the first one's.
    fn estimate(&self, n: u32, job: &Job, run: &crate::render_cmd::RunArgs) -> Result<()> {
        install_interrupt_handler();
        let g = &self.geometry;
        let mut opts = run.render_options();
        opts.de = job.colouring.shading.needs_de();
        let mut strips = StripRenderer::new(g, &job.spec, &self.r_start, opts);
        let last = g.strips - 1;
        let mut picks: Vec<u32> = (0..n)
            .map(|i| (f64::from(i) * f64::from(last) / f64::from(n - 1)).round() as u32)
            .collect();
        picks.dedup();
        let (mut render_secs, mut prep_secs, mut preps) = (0.0, 0.0, 0u32);
        eprintln!(
            "{} strips {}x{} and a flat image {}x{}, {} frames {}x{}; sampled strips:",
            g.strips,
            g.strip_w,
            g.strip_h,
            g.flat_side,
            g.flat_side,
            self.timeline.frames(),
            g.frame.0,
            g.frame.1
        );
        let mut flat = None;
        for &j in picks.iter().chain(std::iter::once(&g.strips)) {
            let (p0, n0) = (strips.prepare_secs, strips.preparations);
            let t = std::time::Instant::now();
            match strips.render(j, Some(&CANCEL)) {
                Ok(Some(c)) => {
                    if j == g.strips {
                        flat = Some(c);
                    }
                }
                Ok(None) | Err(RenderError::Cancelled) => {
                    return Err(self.interrupted(0, self.timeline.frames()));
                }
                Err(e) => return Err(UsageError(e.to_string()).into()),
            }
            let secs = t.elapsed().as_secs_f64();
            let prep = strips.prepare_secs - p0;
            let name = if j == g.strips {
                "flat".to_string()
            } else {
                format!("strip {j}")
            };
            let radius = if j == g.strips {
                job.spec.view.radius.rounded_significant(3)
            } else {
                jungck_mpfr::polar::times_exp(&self.r_start, g.strip_x(j), 3)
            };
            eprintln!(
                "  {name:>11} (radius {radius}): {secs:.2} s, of which {prep:.2} s preparing references"
            );
            if j < g.strips {
                render_secs += secs - prep;
                prep_secs += prep;
                preps += strips.preparations - n0;
            }
        }
        let sampled = picks.len() as f64;
        let strips_total = (render_secs + prep_secs) / sampled * f64::from(g.strips);
        // A frame's cost is the same at every depth (its samples and colours): the first
        // frame's, from its (shallow, quick) strips, assembled and encoded three times.
        let flat = flat.expect("rendered above");
        let colouring = jungck_zoom::video_colouring(&job.colouring, &flat);
        let colourer = Colourer::new(&flat, &colouring);
        let offsets: Vec<(f64, f64)> = (0..job.samples).map(sample_offset).collect();
        let t = std::time::Instant::now();
        let table = FrameTable::new(g.frame.0, g.frame.1, &offsets);
        let table_secs = t.elapsed().as_secs_f64();
        let asm = Assembler {
            geometry: g,
            table: &table,
            colourer: &colourer,
            per_frame: colouring.shading.needs_de(),
        };
        let x0 = self.timeline.x[0];
        let (range, _) = g.needs(x0, table.ln_range());
        let (a, b) = range.expect("the first frame lies on the strips");
        let mut sources = Vec::new();
        for j in a..=b {
            match strips.render(j, Some(&CANCEL)) {
                Ok(Some(c)) => sources.push(asm.source(j, c)),
                Ok(None) | Err(RenderError::Cancelled) => {
                    return Err(self.interrupted(0, self.timeline.frames()));
                }
                Err(e) => return Err(UsageError(e.to_string()).into()),
            }
        }
        let list: Vec<&Source> = sources.iter().collect();
        let flat_source = asm.source(g.strips, flat);
        let (w, h) = g.frame;
        let t = std::time::Instant::now();
        for _ in 0..3 {
            let f = asm.frame(x0, a, &list, Some(&flat_source));
            let img = image::RgbImage::from_raw(w, h, f.rgb).expect("w·h·3 bytes");
            encode_png_with_text(&img, &[(ZOOM_KEY, &self.text)])
                .map_err(|e| anyhow::anyhow!("PNG encoding failed: {e}"))?;
        }
        let per_frame = t.elapsed().as_secs_f64() / 3.0;
        let frames_total = per_frame * self.timeline.frames() as f64 + table_secs;
        outln!(
            "estimate: {:.0} s: {:.0} s for the {} strips ({:.2} s per strip, of which {:.2} s \
             preparing {} references for {} sampled strips) and {:.0} s for the {} frames \
             ({:.3} s per frame assembled and PNG-encoded, {:.2} s for the sample table); the \
             H.264 encoding not included",
            strips_total + frames_total,
            strips_total,
            g.strips,
            (render_secs + prep_secs) / sampled,
            prep_secs / sampled,
            preps,
            picks.len(),
            frames_total,
            self.timeline.frames(),
            per_frame,
            table_secs
        )?;
        Ok(())
    }

    fn strip_path(&self, j: u32) -> PathBuf {
        if j == self.geometry.strips {
            self.strips_dir.join("flat.exr")
        } else {
            self.strips_dir.join(format!("strip_{j:05}.exr"))
        }
    }

    /// The EXR header text of strip `j`.
    fn strip_text(&self, j: u32) -> String {
        format!("{}strip = \"{j}\"\n", self.strip_text)
    }

    /// Strip `j` (the flat image for `j = strips`): read back from its file when it holds
    /// this video's strip, else rendered and written.
    fn strip(
        &self,
        strips: &mut StripRenderer,
        j: u32,
        run: &crate::render_cmd::RunArgs,
    ) -> Result<Counts> {
        let path = self.strip_path(j);
        let text = self.strip_text(j);
        if let Ok(bytes) = std::fs::read(&path)
            && let Some(counts) = read_strip(&bytes, &text, &self.geometry, j)
        {
            return Ok(counts);
        }
        if run.verbose {
            eprintln!("rendering strip {j} of {}", self.geometry.strips);
        }
        let counts = match strips.render(j, Some(&CANCEL)) {
            Ok(Some(c)) => c,
            Ok(None) => return Err(self.interrupted_count()),
            Err(RenderError::Cancelled) => return Err(self.interrupted_count()),
            Err(e) => return Err(UsageError(e.to_string()).into()),
        };
        let stored = to_strip_units(&counts, &self.geometry, j);
        let bytes = rawexr::encode_with_counts(&stored, &text).map_err(|e| anyhow::anyhow!(e))?;
        write_bytes_atomic(&path, &bytes)?;
        // What the file holds, as a resumed run reads it: the frames see the same values
        // either way.
        read_strip(&bytes, &text, &self.geometry, j)
            .ok_or_else(|| anyhow::anyhow!("the strip {} does not read back", path.display()))
    }

    fn frame_path(dir: &Path, k: usize, ext: &str) -> PathBuf {
        dir.join(format!("frame_{k:05}.{ext}"))
    }

    fn frame_text(&self, k: usize) -> String {
        format!("{}frame = \"{k}\"\n", self.text)
    }

    /// Whether frame `k`'s files are all there from an earlier run of this video.
    fn frame_done(&self, k: usize, video: &VideoArgs) -> bool {
        let png_ok = self.frames_dir.as_ref().is_none_or(|d| {
            std::fs::read(Self::frame_path(d, k, "png"))
                .ok()
                .and_then(|b| read_png_text(&b).ok())
                .is_some_and(|t| {
                    t.iter()
                        .any(|(key, v)| key == ZOOM_KEY && *v == self.frame_text(k))
                })
        });
        let (w, h) = self.geometry.frame;
        let npy_ok = video.counts_dir.as_ref().is_none_or(|d| {
            std::fs::read(Self::frame_path(d, k, "npy"))
                .ok()
                .and_then(|b| jungck_render::npy::read_npy_u32(&b))
                .is_some_and(|(rows, cols, _)| (rows, cols) == (h, w))
        });
        png_ok && npy_ok
    }

    fn write_frame(&self, k: usize, f: &jungck_zoom::Frame, video: &VideoArgs) -> Result<()> {
        let (w, h) = self.geometry.frame;
        if let Some(d) = &self.frames_dir {
            let img = image::RgbImage::from_raw(w, h, f.rgb.clone()).expect("w·h·3 bytes");
            let software = format!("jungck {}", env!("CARGO_PKG_VERSION"));
            let text = self.frame_text(k);
            let png = encode_png_with_text(&img, &[(ZOOM_KEY, &text), ("Software", &software)])
                .map_err(|e| anyhow::anyhow!("PNG encoding failed: {e}"))?;
            write_bytes_atomic(&Self::frame_path(d, k, "png"), &png)?;
        }
        if let Some(d) = &video.counts_dir {
            let npy = jungck_render::npy::npy_u32(&f.counts, h, w);
            write_bytes_atomic(&Self::frame_path(d, k, "npy"), &npy)?;
        }
        Ok(())
    }

    /// The frames into `out` by ffmpeg (H.264, yuv420p), through a file in the working
    /// directory and then the one atomic writer.
    fn encode(&self, ffmpeg: &Path, out: &Path, crf: u32) -> Result<()> {
        let frames = self.frames_dir.as_ref().expect("a video has frames");
        let ext = out
            .extension()
            .and_then(|e| e.to_str())
            .unwrap_or("mp4")
            .to_string();
        let tmp = self.work.join(format!("video.{ext}"));
        let o = std::process::Command::new(ffmpeg)
            .args(["-hide_banner", "-loglevel", "error", "-nostdin", "-y"])
            .args(["-framerate", &self.timeline.fps.to_string()])
            .args(["-start_number", "0", "-i"])
            .arg(frames.join("frame_%05d.png"))
            .args([
                "-c:v",
                "libx264",
                "-preset",
                "medium",
                "-crf",
                &crf.to_string(),
            ])
            .args(["-pix_fmt", "yuv420p", "-movflags", "+faststart"])
            .args([
                "-map_metadata",
                "-1",
                "-fflags",
                "+bitexact",
                "-flags:v",
                "+bitexact",
            ])
            .arg(&tmp)
            .output()
            .with_context(|| format!("cannot run {}", ffmpeg.display()))?;
        if !o.status.success() {
            anyhow::bail!(
                "ffmpeg failed ({}): {}",
                o.status,
                String::from_utf8_lossy(&o.stderr).trim()
            );
        }
        let bytes =
            std::fs::read(&tmp).with_context(|| format!("cannot read {}", tmp.display()))?;
        write_bytes_atomic(out, &bytes)?;
        let _ = std::fs::remove_file(&tmp);
        Ok(())
    }

    /// Removes what only the run needed: the working directory (its frames and strips), the
    /// strips directory when it is the working one.
    fn clean_up(&self, video: &VideoArgs) {
        if video.exr_strips.is_none() {
            let _ = std::fs::remove_dir_all(&self.strips_dir);
        }
        if video.frames.is_none()
            && let Some(d) = &self.frames_dir
        {
            let _ = std::fs::remove_dir_all(d);
        }
        let _ = std::fs::remove_dir(&self.work);
    }

    fn interrupted(&self, frames: usize, total_frames: usize) -> anyhow::Error {
        let strips = (0..self.geometry.strips)
            .filter(|&j| self.strip_path(j).exists())
            .count() as u32;
        Interrupted {
            strips,
            total_strips: self.geometry.strips + 1,
            frames,
            total_frames,
            dir: self.work.display().to_string(),
        }
        .into()
    }

    fn interrupted_count(&self) -> anyhow::Error {
        let frames = self
            .frames_dir
            .as_ref()
            .map_or(0, |d| count_files(d, "png"));
        self.interrupted(frames, self.timeline.frames())
    }
}

/// The PNG text key of a frame's description (not `jungck-params`: a frame is resampled, not
/// a still `rerender` could make).
const ZOOM_KEY: &str = "jungck-zoom";

fn count_files(dir: &Path, ext: &str) -> usize {
    std::fs::read_dir(dir).map_or(0, |r| {
        r.filter_map(|e| e.ok())
            .filter(|e| e.path().extension().is_some_and(|x| x == ext))
            .count()
    })
}

/// The strip's distance estimates in its own local pixels (`2π·ρ/W` on ring `ρ`), as the EXR
/// conventions have them, from the engines' unit (the strip's nominal `2R/H`); the flat
/// image's are in its pixels already. Read back, they are turned into the engines' unit again
/// ([`read_strip`]).
fn to_strip_units(c: &Counts, g: &Geometry, j: u32) -> Counts {
    let mut c = c.clone();
    if j < g.strips && !c.de.is_empty() {
        let f = ring_factors(g);
        let w = g.strip_w as usize;
        for (i, d) in c.de.iter_mut().enumerate() {
            let s = f[i / w];
            *d = [d[0] * s, d[1] * s];
        }
    }
    c
}

/// Strip `j` from its EXR bytes, if they hold the strip described by `text`, with the
/// distance estimates back in the engines' unit.
fn read_strip(bytes: &[u8], text: &str, g: &Geometry, j: u32) -> Option<Counts> {
    let raw = rawexr::decode(bytes).ok()?;
    if raw.params.as_deref() != Some(text) {
        return None;
    }
    let mut c = raw.to_counts()?;
    let (w, h) = if j == g.strips {
        (g.flat_side, g.flat_side)
    } else {
        (g.strip_w, g.strip_h)
    };
    if (c.width, c.height) != (w, h) {
        return None;
    }
    if j < g.strips && !c.de.is_empty() {
        let f = ring_factors(g);
        for (i, d) in c.de.iter_mut().enumerate() {
            let s = f[i / w as usize];
            *d = [d[0] / s, d[1] / s];
        }
    }
    Some(c)
}

/// Per strip row: the nominal pixel `2R/H` over the ring's `2π·R·e^(−2π(i+½)/W)/W`.
fn ring_factors(g: &Geometry) -> Vec<f32> {
    let w = f64::from(g.strip_w);
    (0..g.strip_h)
        .map(|i| {
            let ring = std::f64::consts::TAU / w
                * jungck_mpfr::polar::exp_turns(-(f64::from(i) + 0.5) / w);
            (2.0 / f64::from(g.strip_h) / ring) as f32
        })
        .collect()
}

/// The first frame's radius when `--radius-start` is not given: the whole set's automatic
/// framing, plus the distance from its centre to the zoom's, so the whole set stays in the
/// first frame.
fn default_start(job: &Job, image: &ImageArgs) -> Result<Decimal> {
    let spec = &job.spec;
    let limit = image
        .run
        .max_memory
        .unwrap_or_else(jungck_render::view::default_memory_limit);
    let v = jungck_render::frame::auto_frame(spec, spec.view.width, spec.view.height, limit)
        .map_err(|e| UsageError(e.to_string()))?;
    let (a, b) = (v.center_f64(), spec.view.center_f64());
    let away = (a.0 - b.0).hypot(a.1 - b.1);
    let r = <f64 as jungck_core::real::Real>::from_decimal(&v.radius, &()) + away;
    Decimal::from_f64(r)
        .map(|d| d.rounded_significant(3))
        .ok_or_else(|| UsageError("the automatic framing failed".into()).into())
}

/// What identifies a video's strips: the view's scheme, plane, centre, end radius, size and
/// limits (the parameter text of a still in the default colours), where the strips start and
/// how they are cut, and the engine options that change counts.
fn strip_description(
    job: &Job,
    r_start: &Decimal,
    g: &Geometry,
    run: &crate::render_cmd::RunArgs,
) -> String {
    let still = Job {
        spec: job.spec.clone(),
        colouring: jungck_render::colour::Colouring::default(),
        samples: 1,
    };
    let mut s = still.to_text();
    for (k, v) in [
        ("zoom_radius_start", r_start.to_string()),
        (
            "zoom_strips",
            format!(
                "{}x{}x{} from {:016x}, flat {} from {:016x}",
                g.strip_w,
                g.strip_h,
                g.strips,
                g.a.to_bits(),
                g.flat_side,
                g.x_end.to_bits()
            ),
        ),
        ("zoom_de", job.colouring.shading.needs_de().to_string()),
        ("engine", run.engine.name().to_string()),
        (
            "precision",
            run.precision.map_or("auto".into(), |p| p.to_string()),
        ),
        (
            "bla_epsilon",
            run.bla_epsilon
                .map_or("default".into(), |e| format!("{e:e}")),
        ),
        ("series", (!run.no_series).to_string()),
        ("settle", (!run.no_settle).to_string()),
    ] {
        s.push_str(&format!("{k} = \"{v}\"\n"));
    }
    s
}

/// What identifies a video's frames beside its strips: the colouring, the samples and the
/// timeline.
fn video_description(job: &Job, t: &Timeline) -> String {
    let x_hash = t.x.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, x| {
        (h ^ x.to_bits()).wrapping_mul(0x100_0000_01b3)
    });
    let mut s = String::from("[video]\n");
    s.push_str(&job.to_text());
    for (k, v) in [
        ("zoom_fps", t.fps.to_string()),
        ("zoom_frames", t.frames().to_string()),
        ("zoom_timeline", format!("{x_hash:016x}")),
    ] {
        s.push_str(&format!("{k} = \"{v}\"\n"));
    }
    s
}

/// `ffmpeg` on PATH, with the message that says how to get it.
fn find_ffmpeg() -> Result<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .map(|d| d.join("ffmpeg"))
        .find(|p| p.is_file())
        .ok_or_else(|| UsageError(NO_FFMPEG.into()).into())
}
