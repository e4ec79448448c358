//! NumPy `.npy` (format version 1.0) for the raw counts (`<u4`) and distance estimates
//! (`<f4`): C order, shape `(height, width)`.

/// The bytes of a `.npy` file holding `data` as a `(height, width)` array of little-endian `u32`.
pub fn npy_u32(data: &[u32], height: u32, width: u32) -> Vec<u8> {
    npy("<u4", data.iter().map(|v| v.to_le_bytes()), height, width)
}

/// The bytes of a `.npy` file holding `data` as a `(height, width)` array of little-endian `f32`.
pub fn npy_f32(data: &[f32], height: u32, width: u32) -> Vec<u8> {
    npy("<f4", data.iter().map(|v| v.to_le_bytes()), height, width)
}

fn npy(
    descr: &str,
    data: impl ExactSizeIterator<Item = [u8; 4]>,
    height: u32,
    width: u32,
) -> Vec<u8> {
    assert_eq!(
        data.len(),
        height as usize * width as usize,
        "shape matches the data"
    );
    let dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': ({height}, {width}), }}");
    // Magic (6) + version (2) + header length (2) + dict + padding + '\n', a multiple of 64.
    let unpadded = 10 + dict.len() + 1;
    let pad = (64 - unpadded % 64) % 64;
    let header_len = dict.len() + pad + 1;
    let mut out = Vec::with_capacity(10 + header_len + data.len() * 4);
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header_len as u16).to_le_bytes());
    out.extend_from_slice(dict.as_bytes());
    out.extend(std::iter::repeat_n(b' ', pad));
    out.push(b'\n');
    for v in data {
        out.extend_from_slice(&v);
    }
    out
}

/// Reads back what [`npy_u32`] writes: `(height, width, data)`, or `None` for anything else.
pub fn read_npy_u32(bytes: &[u8]) -> Option<(u32, u32, Vec<u32>)> {
    if bytes.len() < 10 || &bytes[..8] != b"\x93NUMPY\x01\x00" {
        return None;
    }
    let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
    let header = std::str::from_utf8(bytes.get(10..10 + hl)?).ok()?;
    if !header.contains("'descr': '<u4'") || !header.contains("'fortran_order': False") {
        return None;
    }
    let shape = header.split("'shape': (").nth(1)?.split(')').next()?;
    let mut dims = shape.split(',').map(|s| s.trim().parse::<u32>());
    let (h, w) = (dims.next()?.ok()?, dims.next()?.ok()?);
    let body = &bytes[10 + hl..];
    if body.len() != h as usize * w as usize * 4 {
        return None;
    }
    let data = body
        .chunks_exact(4)
        .map(|c| u32::from_le_bytes([c[0], c[1], c[2], c[3]]))
        .collect();
    Some((h, w, data))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_is_aligned_and_round_trips() {
        let data: Vec<u32> = (0..6).map(|i| i * 1000 + 7).collect();
        let bytes = npy_u32(&data, 2, 3);
        let hl = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        assert_eq!((10 + hl) % 64, 0);
        assert_eq!(bytes[10 + hl - 1], b'\n');
        assert_eq!(read_npy_u32(&bytes), Some((2, 3, data)));
    }
}
