//! PNG files that carry their render parameters in text chunks, so an image can be rendered
//! again exactly (`jungck rerender`).

use image::RgbImage;

/// The keyword of the chunk that holds the parameters.
pub const PARAMS_KEY: &str = "jungck-params";

/// Encodes `img` as PNG with `texts` as `iTXt` chunks (UTF-8, uncompressed).
pub fn encode_png_with_text(img: &RgbImage, texts: &[(&str, &str)]) -> Result<Vec<u8>, String> {
    let mut buf = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut buf, img.width(), img.height());
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        for (k, v) in texts {
            enc.add_itxt_chunk((*k).to_string(), (*v).to_string())
                .map_err(|e| e.to_string())?;
        }
        let mut w = enc.write_header().map_err(|e| e.to_string())?;
        w.write_image_data(img.as_raw())
            .map_err(|e| e.to_string())?;
        w.finish().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}

/// The text chunks (`tEXt`, `zTXt`, `iTXt`) of a PNG file, or an error that says why the bytes
/// are not a readable PNG.
pub fn read_png_text(bytes: &[u8]) -> Result<Vec<(String, String)>, String> {
    let dec = png::Decoder::new(std::io::Cursor::new(bytes));
    let reader = dec
        .read_info()
        .map_err(|e| format!("not a readable PNG: {e}"))?;
    let info = reader.info();
    let mut out = Vec::new();
    for t in &info.uncompressed_latin1_text {
        out.push((t.keyword.clone(), t.text.clone()));
    }
    for t in &info.compressed_latin1_text {
        if let Ok(s) = t.get_text() {
            out.push((t.keyword.clone(), s));
        }
    }
    for t in &info.utf8_text {
        if let Ok(s) = t.get_text() {
            out.push((t.keyword.clone(), s));
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_round_trips() {
        let img = RgbImage::from_pixel(3, 2, image::Rgb([1, 2, 3]));
        let bytes =
            encode_png_with_text(&img, &[(PARAMS_KEY, "center = \"-0.5+0.1i\"\n")]).unwrap();
        let texts = read_png_text(&bytes).unwrap();
        assert_eq!(
            texts,
            vec![(
                PARAMS_KEY.to_string(),
                "center = \"-0.5+0.1i\"\n".to_string()
            )]
        );
        let back = image::load_from_memory(&bytes).unwrap().to_rgb8();
        assert_eq!(back, img);
        assert!(read_png_text(b"not a png").is_err());
    }
}

/// Fuzzing of the readers of files jungck did not necessarily write: PNG text chunks, NPY and
/// checkpoints (run long with `PROPTEST_CASES=… cargo test --release -p jungck-render fuzz_`).
#[cfg(test)]
mod fuzz {
    use super::*;
    use proptest::prelude::*;

    fn valid_png() -> Vec<u8> {
        let img = RgbImage::from_pixel(4, 3, image::Rgb([9, 8, 7]));
        encode_png_with_text(&img, &[(PARAMS_KEY, "center = \"0\"\n")]).unwrap()
    }

    proptest! {
        #[test]
        fn fuzz_png_reader_never_panics(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
            let _ = read_png_text(&bytes);
        }

        #[test]
        fn fuzz_mutated_png(pos in 0usize..400, val in any::<u8>(), cut in 0usize..400) {
            let mut b = valid_png();
            let n = b.len();
            b[pos % n] = val;
            b.truncate(cut.max(8).min(n));
            let _ = read_png_text(&b);
        }

        #[test]
        fn fuzz_checkpoint_and_npy_readers(bytes in proptest::collection::vec(any::<u8>(), 0..300)) {
            let _ = crate::checkpoint::load(&bytes);
            let _ = crate::npy::read_npy_u32(&bytes);
            let mut cp = b"JUNGCK-CHECKPOINT 1\n".to_vec();
            cp.extend_from_slice(&bytes);
            let _ = crate::checkpoint::load(&cp);
            let mut npy = b"\x93NUMPY\x01\x00".to_vec();
            npy.extend_from_slice(&bytes);
            let _ = crate::npy::read_npy_u32(&npy);
        }
    }
}
