//! When each frame is shown and what radius it shows: a constant zoom speed, or keyframes
//! whose depth is interpolated by a monotone cubic.
//!
//! A frame's radius is held as `x = ln(r / r_start)` in `f64` (0 at the first frame, negative
//! deeper): 1e-1000 is `x ≈ −2302.6`, whose `f64` rounding moves the radius by a relative
//! 1e-13, far below a pixel. Exact radii, where a view needs one, come from
//! [`jungck_mpfr::polar::times_exp`].

use jungck_core::decimal::Decimal;

/// Why a video description was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid {name}: {why}")]
pub struct PlanError {
    pub name: &'static str,
    pub why: String,
}

fn bad(name: &'static str, why: impl Into<String>) -> PlanError {
    PlanError {
        name,
        why: why.into(),
    }
}

/// Most frames one video may have (about 9 hours at 30 fps).
pub const MAX_FRAMES: u64 = 1_000_000;
/// Most frames per second.
pub const MAX_FPS: u32 = 240;

/// One keyframe: at `time` seconds the view's radius is `radius`.
#[derive(Clone, Debug, PartialEq)]
pub struct Keyframe {
    pub time: f64,
    pub radius: Decimal,
}

/// Every frame's radius, as `ln(r_k / r_start)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Timeline {
    pub fps: u32,
    /// `ln(r_k / r_start)` of frame `k`.
    pub x: Vec<f64>,
}

impl Timeline {
    /// Constant speed: `frames` frames (at least 2), frame `k` at `r_start·(r_end/r_start)^(k/(frames−1))`.
    pub fn constant(fps: u32, frames: u64, x_end: f64) -> Result<Timeline, PlanError> {
        check_frames(fps, frames)?;
        let last = (frames - 1) as f64;
        Ok(Timeline {
            fps,
            x: (0..frames).map(|k| x_end * (k as f64 / last)).collect(),
        })
    }

    /// Keyframes (at least two, the first at time 0, times increasing): the depth `x` at
    /// the keyframes' times and, between them, the monotone cubic of Fritsch and Carlson
    /// through them, so that between two keyframes the zoom never passes either's depth and
    /// comes back, and stops where two neighbours have the same radius. `x` of a keyframe
    /// is `ln(radius / first radius)`; the video lasts until the last keyframe, with
    /// `round(fps·duration) + 1` frames, frame `k` at `k·duration/(frames − 1)` seconds.
    pub fn keyframes(fps: u32, keys: &[Keyframe]) -> Result<Timeline, PlanError> {
        if keys.len() < 2 {
            return Err(bad("keyframes", "need at least two keyframes"));
        }
        if keys[0].time != 0.0 {
            return Err(bad("keyframes", "the first keyframe must be at time 0"));
        }
        for w in keys.windows(2) {
            if w[1].time.partial_cmp(&w[0].time) != Some(std::cmp::Ordering::Greater)
                || !w[1].time.is_finite()
            {
                return Err(bad(
                    "keyframes",
                    format!("times must increase: {} follows {}", w[1].time, w[0].time),
                ));
            }
        }
        let ln0 = ln_radius(&keys[0].radius)?;
        let mut ys = Vec::with_capacity(keys.len());
        for k in keys {
            ys.push(ln_radius(&k.radius)? - ln0);
        }
        let ts: Vec<f64> = keys.iter().map(|k| k.time).collect();
        let duration = *ts.last().expect("two keyframes");
        let frames = (duration * f64::from(fps)).round() as u64 + 1;
        check_frames(fps, frames)?;
        let cubic = MonotoneCubic::new(&ts, &ys);
        let last = (frames - 1) as f64;
        Ok(Timeline {
            fps,
            x: (0..frames)
                .map(|k| cubic.at(duration * (k as f64 / last)))
                .collect(),
        })
    }

    pub fn frames(&self) -> usize {
        self.x.len()
    }

    /// Seconds the video lasts: frames / fps (each frame is shown for 1/fps).
    pub fn duration(&self) -> f64 {
        self.x.len() as f64 / f64::from(self.fps)
    }

    /// The deepest frame's `x`.
    pub fn deepest(&self) -> f64 {
        self.x.iter().copied().fold(0.0, f64::min)
    }
}

fn check_frames(fps: u32, frames: u64) -> Result<(), PlanError> {
    if fps == 0 || fps > MAX_FPS {
        return Err(bad("fps", format!("must be from 1 to {MAX_FPS}")));
    }
    if frames < 2 {
        return Err(bad(
            "duration",
            "the video needs at least 2 frames: raise --duration or --fps",
        ));
    }
    if frames > MAX_FRAMES {
        return Err(bad(
            "duration",
            format!("{frames} frames is more than {MAX_FRAMES}: lower --duration or --fps"),
        ));
    }
    Ok(())
}

fn ln_radius(r: &Decimal) -> Result<f64, PlanError> {
    if r.is_negative() || r.is_zero() {
        return Err(bad("keyframes", format!("radius {r} must be positive")));
    }
    jungck_mpfr::polar::ln_abs(r).ok_or_else(|| bad("keyframes", "radius must be positive"))
}

/// Fritsch–Carlson monotone cubic Hermite interpolation.
struct MonotoneCubic {
    t: Vec<f64>,
    y: Vec<f64>,
    m: Vec<f64>,
}

impl MonotoneCubic {
    fn new(t: &[f64], y: &[f64]) -> MonotoneCubic {
        let n = t.len();
        let d: Vec<f64> = (0..n - 1)
            .map(|i| (y[i + 1] - y[i]) / (t[i + 1] - t[i]))
            .collect();
        let mut m = vec![0.0; n];
        m[0] = d[0];
        m[n - 1] = d[n - 2];
        for i in 1..n - 1 {
            m[i] = if d[i - 1] * d[i] <= 0.0 {
                0.0
            } else {
                0.5 * (d[i - 1] + d[i])
            };
        }
        for i in 0..n - 1 {
            if d[i] == 0.0 {
                m[i] = 0.0;
                m[i + 1] = 0.0;
                continue;
            }
            let (a, b) = (m[i] / d[i], m[i + 1] / d[i]);
            let s = a * a + b * b;
            if s > 9.0 {
                let tau = 3.0 / s.sqrt();
                m[i] = tau * a * d[i];
                m[i + 1] = tau * b * d[i];
            }
        }
        MonotoneCubic {
            t: t.to_vec(),
            y: y.to_vec(),
            m,
        }
    }

    fn at(&self, t: f64) -> f64 {
        let n = self.t.len();
        let i = self.t.partition_point(|&s| s <= t).clamp(1, n - 1) - 1;
        let h = self.t[i + 1] - self.t[i];
        let s = ((t - self.t[i]) / h).clamp(0.0, 1.0);
        let (s2, s3) = (s * s, s * s * s);
        let h00 = 2.0 * s3 - 3.0 * s2 + 1.0;
        let h10 = s3 - 2.0 * s2 + s;
        let h01 = -2.0 * s3 + 3.0 * s2;
        let h11 = s3 - s2;
        h00 * self.y[i] + h10 * h * self.m[i] + h01 * self.y[i + 1] + h11 * h * self.m[i + 1]
    }
}

/// Parses a keyframe file: TOML with one `[[keyframe]]` table per keyframe, each with a
/// `time` in seconds (a number) and a `radius` (a decimal string, every digit kept).
pub fn parse_keyframes(text: &str) -> Result<Vec<Keyframe>, PlanError> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct File {
        keyframe: Vec<Key>,
    }
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Key {
        time: f64,
        radius: String,
    }
    let f: File = toml::from_str(text).map_err(|e| {
        bad(
            "keyframes",
            format!(
                "expected [[keyframe]] tables with time = SECONDS and radius = \"DECIMAL\": {}",
                e.message()
            ),
        )
    })?;
    f.keyframe
        .into_iter()
        .map(|k| {
            if !k.time.is_finite() || k.time < 0.0 {
                return Err(bad("keyframes", format!("time {} must be >= 0", k.time)));
            }
            let radius: Decimal = k.radius.trim().parse().map_err(|_| {
                bad(
                    "keyframes",
                    format!("radius {:?} is not a decimal", k.radius),
                )
            })?;
            Ok(Keyframe {
                time: k.time,
                radius,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(time: f64, radius: &str) -> Keyframe {
        Keyframe {
            time,
            radius: radius.parse().unwrap(),
        }
    }

    #[test]
    fn constant_speed_frames_follow_the_geometric_formula() {
        let t = Timeline::constant(30, 5, -8.0).unwrap();
        assert_eq!(t.x, [0.0, -2.0, -4.0, -6.0, -8.0]);
        assert_eq!(t.deepest(), -8.0);
        assert!(Timeline::constant(30, 1, -1.0).is_err());
        assert!(Timeline::constant(0, 10, -1.0).is_err());
        assert!(Timeline::constant(30, MAX_FRAMES + 1, -1.0).is_err());
    }

    #[test]
    fn keyframes_are_hit_and_the_cubic_never_overshoots() {
        // Fast, then a pause (equal radii), then slow, then back out a little.
        let keys = [
            key(0.0, "2"),
            key(2.0, "2e-20"),
            key(3.0, "2e-20"),
            key(6.0, "2e-25"),
            key(7.0, "2e-24"),
        ];
        let t = Timeline::keyframes(10, &keys).unwrap();
        assert_eq!(t.frames(), 71);
        let ln10 = 10f64.ln();
        for (k, want) in [(0, 0.0), (20, -20.0), (30, -20.0), (60, -25.0), (70, -24.0)] {
            assert!((t.x[k] - want * ln10).abs() < 1e-9, "frame {k}: {}", t.x[k]);
        }
        // Monotone within each segment, and still during the pause.
        let seg = |a: usize, b: usize| &t.x[a..=b];
        assert!(seg(0, 20).windows(2).all(|w| w[1] <= w[0]));
        assert!(seg(20, 30).iter().all(|&v| (v + 20.0 * ln10).abs() < 1e-9));
        assert!(seg(30, 60).windows(2).all(|w| w[1] <= w[0]));
        assert!(seg(60, 70).windows(2).all(|w| w[1] >= w[0]));
        assert!(t.x.iter().all(|&v| v <= 1e-12 && v >= -25.0 * ln10 - 1e-9));
    }

    #[test]
    fn bad_keyframes_are_refused_with_the_reason() {
        let e = |keys: &[Keyframe]| Timeline::keyframes(30, keys).unwrap_err().to_string();
        assert!(e(&[key(0.0, "1")]).contains("at least two"));
        assert!(e(&[key(1.0, "1"), key(2.0, "0.5")]).contains("time 0"));
        assert!(e(&[key(0.0, "1"), key(0.0, "0.5")]).contains("increase"));
        let p = |s: &str| parse_keyframes(s).unwrap_err().to_string();
        assert!(p("[[keyframe]]\ntime = 0\n").contains("radius"));
        assert!(p("[[keyframe]]\ntime = -1\nradius = \"1\"\n").contains(">= 0"));
        assert!(p("[[keyframe]]\ntime = 0\nradius = \"x\"\n").contains("not a decimal"));
        let ok = parse_keyframes("[[keyframe]]\ntime = 0\nradius = \"2\"\n[[keyframe]]\ntime = 1.5\nradius = \"1e-300\"\n").unwrap();
        assert_eq!(ok[1], key(1.5, "1e-300"));
    }
}
