//! The PFM format ("portable float map") the Middlebury archive stores its ground truth in:
//! a text header — `Pf` (one channel; `PF` would be three), the width, the height and a
//! scale whose sign gives the byte order (negative: little-endian), each followed by white
//! space and the scale by exactly one byte of it — then 32-bit floats, the bottom row first.

use anyhow::{Context, bail};

use super::Disparity;

/// The largest side accepted: far beyond any stereo photograph, small enough that a broken
/// header cannot ask for gigabytes.
const MAX_SIDE: u32 = 1 << 15;

/// Decode a one-channel PFM into a disparity map (top row first), infinity and NaN as
/// unknown (NaN).
pub(super) fn decode(bytes: &[u8]) -> anyhow::Result<Disparity> {
    let mut at = 0;
    let mut token = || -> anyhow::Result<&str> {
        while bytes.get(at).is_some_and(u8::is_ascii_whitespace) {
            at += 1;
        }
        let start = at;
        while bytes.get(at).is_some_and(|b| !b.is_ascii_whitespace()) {
            at += 1;
        }
        if at == start || at >= bytes.len() {
            bail!("the header ends early");
        }
        let text = std::str::from_utf8(&bytes[start..at]).context("the header is not text")?;
        // The one byte of white space that ends each header field.
        at += 1;
        Ok(text)
    };
    match token()? {
        "Pf" => {}
        "PF" => bail!("a three-channel PFM (`PF`), not a disparity map (`Pf`)"),
        other => bail!("not a PFM file (starts with {other:?}, expected `Pf`)"),
    }
    let side = |t: &str| -> anyhow::Result<u32> {
        t.parse::<u32>()
            .ok()
            .filter(|v| (1..=MAX_SIDE).contains(v))
            .with_context(|| format!("size {t:?} is not a number of pixels from 1 to {MAX_SIDE}"))
    };
    let width = side(token()?)?;
    let height = side(token()?)?;
    let scale_text = token()?;
    let scale: f64 = scale_text
        .parse()
        .ok()
        .filter(|s: &f64| s.is_finite() && *s != 0.0)
        .with_context(|| format!("scale {scale_text:?} is not a non-zero number"))?;
    let data = &bytes[at..];
    let count = width as usize * height as usize;
    if data.len() < 4 * count {
        bail!(
            "{width}×{height} floats need {} bytes after the header, the file has {}",
            4 * count,
            data.len()
        );
    }
    let word = |i: usize| {
        let b = [
            data[4 * i],
            data[4 * i + 1],
            data[4 * i + 2],
            data[4 * i + 3],
        ];
        if scale < 0.0 {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let (w, h) = (width as usize, height as usize);
    let mut values = Vec::with_capacity(count);
    for row in (0..h).rev() {
        values.extend(
            (0..w)
                .map(|x| word(row * w + x))
                .map(|v| if v.is_finite() { v } else { f32::NAN }),
        );
    }
    Ok(Disparity {
        width,
        height,
        values,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A PFM file of `rows` (top row first) with the given scale.
    fn pfm(rows: &[&[f32]], scale: &str) -> Vec<u8> {
        let mut bytes = format!("Pf\n{} {}\n{scale}\n", rows[0].len(), rows.len()).into_bytes();
        for row in rows.iter().rev() {
            for v in *row {
                if scale.starts_with('-') {
                    bytes.extend(v.to_le_bytes());
                } else {
                    bytes.extend(v.to_be_bytes());
                }
            }
        }
        bytes
    }

    #[test]
    fn rows_come_top_first_in_either_byte_order_and_infinity_is_unknown() {
        let rows: [&[f32]; 2] = [&[1.5, f32::INFINITY, 3.0], &[4.25, 5.0, 6.0]];
        for scale in ["-1.0", "1.0"] {
            let d = decode(&pfm(&rows, scale)).unwrap();
            assert_eq!((d.width, d.height), (3, 2));
            assert_eq!(d.values[0], 1.5);
            assert!(d.values[1].is_nan());
            assert_eq!(&d.values[2..], &[3.0, 4.25, 5.0, 6.0]);
        }
    }

    #[test]
    fn broken_files_are_refused_with_what_is_wrong() {
        let good = pfm(&[&[1.0, 2.0]], "-1.0");
        let error = |bytes: &[u8]| decode(bytes).err().map(|e| format!("{e:#}")).unwrap();
        assert!(error(&good[..good.len() - 1]).contains("need 8 bytes"));
        assert!(error(b"P6\n2 1\n255\n").contains("not a PFM file"));
        assert!(error(b"PF\n2 1\n-1.0\n").contains("three-channel"));
        assert!(error(b"Pf\n0 1\n-1.0\n").contains("not a number of pixels"));
        assert!(error(b"Pf\n99999999 99999999\n-1.0\n").contains("not a number of pixels"));
        assert!(error(b"Pf\n2 1\n0\n").contains("non-zero"));
        assert!(error(b"Pf\n2").contains("ends early"));
        assert!(error(b"").contains("ends early"));
    }
}
