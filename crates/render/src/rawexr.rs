//! Raw per-pixel data in OpenEXR, in the channel conventions of the deep-zoom tools (Kalles
//! Fraktaler 2+, Fraktaler-3; zoomasm colours and assembles such files), so that a render can
//! be coloured afterwards in what their users already have.
//!
//! | channel | type | value |
//! |---|---|---|
//! | `N` | u32 | `⌊ν⌋` of the continuous escape time `ν`; `0xFFFFFFFF` for pixels that did not escape |
//! | `NF` | f32 | `ν − N`, in `[0, 1)` (0 inside) |
//! | `DEX`, `DEY` | f32 | the distance estimate as a vector in pixels, x right and y down (0 inside) |
//! | `K` | u32 | (zoom strips only) the escape count, as `--counts` holds it |
//!
//! So `N + NF` is the smooth count the PNG was coloured from. `N` is at least 1 (0 means "no
//! data" to those tools): a pixel that starts beyond the smoothing bailout, whose `ν` is below
//! 1, gets `N = 1` and a negative `NF`. Counts never pass 2³² − 2 here (`--max-iter` is a u32),
//! so the split `N0`/`N1` channels of longer renders are never needed.
//!
//! The header holds `Iterations` (the maximum iteration count: an int, or a string past
//! `i32::MAX`, as the tools read it) and `jungck` (the view's parameter file, the same text as
//! `--save-params`). The exr crate keeps custom attributes in hash maps, whose order changes
//! from run to run; one attribute sits in the image's map and one in the layer's, which keeps
//! the file's bytes the same on every run.

use crate::engine::Counts;
use exr::prelude::*;
use std::io::Cursor;

/// `N` of a pixel that did not escape.
pub const INTERIOR: u32 = u32::MAX;

/// The four channels of one pixel: `(N, NF, DEX, DEY)` (see the module documentation).
pub fn pixel(counts: &Counts, i: usize) -> (u32, f32, f32, f32) {
    let nu = counts.smooth[i];
    if counts.counts[i] >= counts.max_iter || !nu.is_finite() {
        return (INTERIOR, 0.0, 0.0, 0.0);
    }
    let nu = f64::from(nu);
    let n = nu.floor().clamp(1.0, f64::from(INTERIOR - 1));
    let (dx, dy) = counts.de.get(i).map_or((0.0, 0.0), |v| (v[0], -v[1]));
    (n as u32, (nu - n) as f32, dx, dy)
}

/// The bytes of an EXR file holding `counts`' raw channels (with `DEX`/`DEY` only when the
/// render carried distance estimates), with `params` (a parameter file's text) in the header.
pub fn encode(counts: &Counts, params: &str) -> std::result::Result<Vec<u8>, String> {
    encode_channels(counts, params, false)
}

/// [`encode`] with the escape counts themselves as a channel `K` beside `N` and `NF`, so that
/// the file holds everything a [`Counts`] does ([`Raw::to_counts`]): the zoom's strips,
/// which the assembler reads back.
pub fn encode_with_counts(counts: &Counts, params: &str) -> std::result::Result<Vec<u8>, String> {
    encode_channels(counts, params, true)
}

fn encode_channels(
    counts: &Counts,
    params: &str,
    with_k: bool,
) -> std::result::Result<Vec<u8>, String> {
    let len = counts.counts.len();
    let (mut n, mut nf) = (Vec::with_capacity(len), Vec::with_capacity(len));
    let (mut dex, mut dey) = (Vec::new(), Vec::new());
    let with_de = !counts.de.is_empty();
    for i in 0..len {
        let (a, b, x, y) = pixel(counts, i);
        n.push(a);
        nf.push(b);
        if with_de {
            dex.push(x);
            dey.push(y);
        }
    }
    let mut channels: SmallVec<[AnyChannel<FlatSamples>; 4]> = SmallVec::new();
    channels.push(AnyChannel::new("N", FlatSamples::U32(n)));
    channels.push(AnyChannel::new("NF", FlatSamples::F32(nf)));
    if with_k {
        channels.push(AnyChannel::new(
            "K",
            FlatSamples::U32(counts.counts.clone()),
        ));
    }
    if with_de {
        channels.push(AnyChannel::new("DEX", FlatSamples::F32(dex)));
        channels.push(AnyChannel::new("DEY", FlatSamples::F32(dey)));
    }
    let size = (counts.width as usize, counts.height as usize);
    let mut layer_attributes = LayerAttributes {
        software_name: Some(Text::from("jungck")),
        ..LayerAttributes::default()
    };
    layer_attributes
        .other
        .insert(Text::from("jungck"), AttributeValue::Text(text(params)?));
    let layer = Layer::new(
        size,
        layer_attributes,
        Encoding::SMALL_LOSSLESS,
        AnyChannels::sort(channels),
    );
    let mut image = Image::from_layer(layer);
    let iterations = match i32::try_from(counts.max_iter) {
        Ok(v) => AttributeValue::I32(v),
        Err(_) => AttributeValue::Text(Text::from(counts.max_iter.to_string().as_str())),
    };
    image
        .attributes
        .other
        .insert(Text::from("Iterations"), iterations);
    let mut out = Cursor::new(Vec::new());
    image
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .map_err(|e| e.to_string())?;
    Ok(out.into_inner())
}

/// An EXR text attribute: bytes, which the format does not restrict; parameter files are
/// ASCII (coordinates as decimal strings).
fn text(s: &str) -> std::result::Result<Text, String> {
    Text::new_or_none(s).ok_or_else(|| "the parameters are not representable as EXR text".into())
}

/// The raw channels of an EXR file in these conventions, as [`decode`] reads them.
#[derive(Clone, Debug, PartialEq)]
pub struct Raw {
    pub width: u32,
    pub height: u32,
    /// `N`, row-major, row 0 at the top.
    pub n: Vec<u32>,
    /// `NF`.
    pub nf: Vec<f32>,
    /// `(DEX, DEY)`, when the file has them.
    pub de: Option<Vec<[f32; 2]>>,
    /// `K`, when the file has it.
    pub k: Option<Vec<u32>>,
    /// The header's `Iterations`.
    pub iterations: Option<u32>,
    /// The header's `jungck` parameter text.
    pub params: Option<String>,
}

/// Reads what [`encode`] writes (any file with at least `N` and `NF` channels of those types,
/// `DEX`/`DEY` optional), or says what it lacks.
pub fn decode(bytes: &[u8]) -> std::result::Result<Raw, String> {
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .non_parallel()
        .from_buffered(Cursor::new(bytes))
        .map_err(|e| format!("not a readable EXR file: {e}"))?;
    let layer = &image.layer_data;
    let channel = |name: &str| {
        layer
            .channel_data
            .list
            .iter()
            .find(|c| c.name == *name)
            .map(|c| &c.sample_data)
    };
    let floats = |name: &str| match channel(name) {
        Some(FlatSamples::F32(v)) => Ok(Some(v.clone())),
        None => Ok(None),
        Some(_) => Err(format!("channel {name} is not f32")),
    };
    let n = match channel("N") {
        Some(FlatSamples::U32(v)) => v.clone(),
        Some(_) => return Err("channel N is not u32".into()),
        None => return Err("no channel N".into()),
    };
    let nf = floats("NF")?.ok_or("no channel NF")?;
    let k = match channel("K") {
        Some(FlatSamples::U32(v)) => Some(v.clone()),
        Some(_) => return Err("channel K is not u32".into()),
        None => None,
    };
    let de = match (floats("DEX")?, floats("DEY")?) {
        (Some(x), Some(y)) => Some(x.into_iter().zip(y).map(|(x, y)| [x, y]).collect()),
        _ => None,
    };
    // A single-part file has one header: a reader may give its attributes as the image's or
    // the layer's.
    let attribute = |name: &str| {
        let name = Text::from(name);
        image
            .attributes
            .other
            .get(&name)
            .or(layer.attributes.other.get(&name))
    };
    let iterations = match attribute("Iterations") {
        Some(AttributeValue::I32(v)) => u32::try_from(*v).ok(),
        Some(AttributeValue::Text(t)) => t.to_string().parse().ok(),
        _ => None,
    };
    let params = match attribute("jungck") {
        Some(AttributeValue::Text(t)) => Some(t.to_string()),
        _ => None,
    };
    Ok(Raw {
        width: layer.size.0 as u32,
        height: layer.size.1 as u32,
        n,
        nf,
        de,
        k,
        iterations,
        params,
    })
}

impl Raw {
    /// The render the file was written from, where it holds the counts (`K`) and the
    /// iteration limit: smooth values `N + NF` (`NaN` inside), estimates back in the
    /// plane's orientation. `None` for files without them.
    pub fn to_counts(&self) -> Option<Counts> {
        let k = self.k.clone()?;
        let max_iter = self.iterations?;
        let smooth = self
            .n
            .iter()
            .zip(&self.nf)
            .map(|(&n, &f)| {
                if n == INTERIOR {
                    f32::NAN
                } else {
                    (f64::from(n) + f64::from(f)) as f32
                }
            })
            .collect();
        let de = self
            .de
            .as_ref()
            .map_or(Vec::new(), |d| d.iter().map(|v| [v[0], -v[1]]).collect());
        Some(Counts {
            width: self.width,
            height: self.height,
            counts: k,
            smooth,
            de,
            iterations: 0,
            max_iter,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Counts {
        Counts {
            width: 3,
            height: 2,
            counts: vec![5, 100, 7, 1, 100, 2],
            smooth: vec![5.25, f32::NAN, 8.5, 0.25, f32::NAN, 2.0],
            de: vec![
                [0.5, 0.25],
                [0.0, 0.0],
                [2.0, -1.0],
                [9.0, 0.0],
                [0.0, 0.0],
                [1.0, 1.0],
            ],
            iterations: 0,
            max_iter: 100,
        }
    }

    #[test]
    fn channels_follow_the_conventions() {
        let c = sample();
        assert_eq!(pixel(&c, 0), (5, 0.25, 0.5, -0.25));
        assert_eq!(pixel(&c, 1), (INTERIOR, 0.0, 0.0, 0.0));
        assert_eq!(pixel(&c, 2), (8, 0.5, 2.0, 1.0));
        // Below 1: N stays a count, NF carries the rest.
        assert_eq!(pixel(&c, 3), (1, -0.75, 9.0, -0.0));
    }

    #[test]
    fn files_read_back_and_are_the_same_bytes_every_time() {
        let c = sample();
        let bytes = encode(&c, "version = \"1\"\n").unwrap();
        for _ in 0..4 {
            assert_eq!(encode(&c, "version = \"1\"\n").unwrap(), bytes);
        }
        let raw = decode(&bytes).unwrap();
        assert_eq!((raw.width, raw.height), (3, 2));
        assert_eq!(raw.n, [5, INTERIOR, 8, 1, INTERIOR, 2]);
        assert_eq!(raw.nf, [0.25, 0.0, 0.5, -0.75, 0.0, 0.0]);
        let de = raw.de.clone().unwrap();
        assert_eq!((de[0], de[2]), ([0.5, -0.25], [2.0, 1.0]));
        assert_eq!(raw.iterations, Some(100));
        assert_eq!(raw.params.as_deref(), Some("version = \"1\"\n"));
        // Without estimates: counts only.
        let plain = Counts {
            de: Vec::new(),
            ..c.clone()
        };
        assert_eq!(decode(&encode(&plain, "").unwrap()).unwrap().de, None);
        assert_eq!(raw.to_counts(), None, "no K");
        // With the counts, the file is the render again (smooth values of escaped pixels
        // below N = 1 aside, which N clamps).
        let full = decode(&encode_with_counts(&c, "").unwrap()).unwrap();
        let back = full.to_counts().unwrap();
        assert_eq!((back.counts, back.de), (c.counts.clone(), c.de.clone()));
        for (i, (a, b)) in back.smooth.iter().zip(&c.smooth).enumerate() {
            assert!(
                a.to_bits() == b.to_bits() || (a.is_nan() && b.is_nan()),
                "{i}"
            );
        }
        assert!(
            decode(b"not an exr")
                .unwrap_err()
                .contains("not a readable EXR")
        );
    }
}
