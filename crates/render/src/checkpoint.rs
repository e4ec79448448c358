//! Checkpoints of long renders: the finished rows and the parameters they belong to, written
//! atomically beside the output so that `--resume` continues where an interrupted run stopped.
//!
//! Layout (little-endian): `JUNGCK-CHECKPOINT 1\n`, u32 length + parameter text (UTF-8), u32
//! width, u32 height, u32 max_iter, one byte per row (1 = done), the counts (u32) and the smooth
//! values (f32 bits) of all pixels (rows not done are zero), u64 iterations; for a render with
//! distance estimates, then the estimates (two f32 per pixel).

use crate::engine::{Counts, Partial};
use crate::output::{OutputError, write_bytes_atomic};
use std::path::Path;

const MAGIC: &[u8] = b"JUNGCK-CHECKPOINT 1\n";

/// The checkpoint file of an output.
pub fn checkpoint_path(out: &Path) -> std::path::PathBuf {
    let mut name = out.file_name().unwrap_or_default().to_os_string();
    name.push(".jungck-checkpoint");
    out.with_file_name(name)
}

pub fn save(path: &Path, params: &str, p: &Partial) -> Result<(), OutputError> {
    let c = &p.counts;
    let mut b = Vec::with_capacity(64 + params.len() + c.counts.len() * 8 + p.done.len());
    b.extend_from_slice(MAGIC);
    b.extend_from_slice(&(params.len() as u32).to_le_bytes());
    b.extend_from_slice(params.as_bytes());
    for v in [c.width, c.height, c.max_iter] {
        b.extend_from_slice(&v.to_le_bytes());
    }
    b.extend(p.done.iter().map(|&d| u8::from(d)));
    for v in &c.counts {
        b.extend_from_slice(&v.to_le_bytes());
    }
    for v in &c.smooth {
        b.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    b.extend_from_slice(&c.iterations.to_le_bytes());
    for v in c.de.iter().flatten() {
        b.extend_from_slice(&v.to_bits().to_le_bytes());
    }
    write_bytes_atomic(path, &b)
}

/// Reads a checkpoint: the parameter text and the partial render, or why the file is not one.
pub fn load(bytes: &[u8]) -> Result<(String, Partial), String> {
    let bad = || "not a jungck checkpoint (or a damaged one)".to_string();
    let rest = bytes.strip_prefix(MAGIC).ok_or_else(bad)?;
    let mut at = 0usize;
    let mut take = |n: usize| -> Result<&[u8], String> {
        let s = rest.get(at..at + n).ok_or_else(bad)?;
        at += n;
        Ok(s)
    };
    let u32_at = |s: &[u8]| u32::from_le_bytes([s[0], s[1], s[2], s[3]]);
    let len = u32_at(take(4)?) as usize;
    let params = String::from_utf8(take(len)?.to_vec()).map_err(|_| bad())?;
    let (w, h, max_iter) = (u32_at(take(4)?), u32_at(take(4)?), u32_at(take(4)?));
    let px = (w as usize).checked_mul(h as usize).ok_or_else(bad)?;
    let done: Vec<bool> = take(h as usize)?.iter().map(|&d| d == 1).collect();
    let counts = take(px * 4)?.chunks_exact(4).map(u32_at).collect();
    let smooth = take(px * 4)?
        .chunks_exact(4)
        .map(|s| f32::from_bits(u32_at(s)))
        .collect();
    let it = take(8)?;
    let iterations = u64::from_le_bytes(it.try_into().map_err(|_| bad())?);
    // (Absent for a render without distance estimates; anything else left over is damage.)
    let de = take(px * 8).map_or_else(
        |_| Vec::new(),
        |b| {
            b.chunks_exact(8)
                .map(|s| [0, 4].map(|i| f32::from_bits(u32_at(&s[i..]))))
                .collect()
        },
    );
    if at != rest.len() {
        return Err(bad());
    }
    Ok((
        params,
        Partial {
            counts: Counts {
                width: w,
                height: h,
                counts,
                smooth,
                de,
                iterations,
                max_iter,
            },
            done,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_damage() {
        let p = Partial {
            counts: Counts {
                width: 2,
                height: 2,
                counts: vec![1, 2, 0, 0],
                smooth: vec![1.5, f32::NAN, 0.0, 0.0],
                de: Vec::new(),
                iterations: 9,
                max_iter: 50,
            },
            done: vec![true, false],
        };
        let dir = std::env::temp_dir().join(format!("jungck-cp-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("x.png.jungck-checkpoint");
        save(&path, "a = \"1\"\n", &p).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (text, q) = load(&bytes).unwrap();
        assert_eq!(text, "a = \"1\"\n");
        assert_eq!(q.counts.counts, p.counts.counts);
        assert_eq!(q.done, p.done);
        assert!(q.counts.smooth[1].is_nan());
        assert!(load(&bytes[..bytes.len() - 1]).is_err());
        assert!(load(b"hello").is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
