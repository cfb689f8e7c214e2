//! Encoders for every output file: colour (PNG/JPEG), instance ids (16-bit PNG), planar depth
//! (OpenEXR, one f32 channel `Z`), disparity (KITTI uint16 PNG and PFM) and side-by-side pairs.
//! All encoders are deterministic: the same pixels give the same bytes.

use std::io::Cursor;

use image::codecs::jpeg::JpegEncoder;
use image::codecs::png::{CompressionType, FilterType, PngEncoder};
use image::{ExtendedColorType, ImageEncoder};

use crate::error::{Error, Result};

fn image_error(what: &str, e: impl std::fmt::Display) -> Error {
    Error::Image {
        path: what.into(),
        message: e.to_string(),
    }
}

fn check_len(what: &str, len: usize, width: u32, height: u32, per_pixel: usize) -> Result<()> {
    let expected = width as usize * height as usize * per_pixel;
    if len != expected {
        return Err(image_error(
            what,
            format!("{len} values for a {width}×{height} image (expected {expected})"),
        ));
    }
    Ok(())
}

/// RGB8 pixels as PNG (fast deflate, adaptive filter).
pub fn png_rgb8(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    check_len("colour image", rgb.len(), width, height, 3)?;
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(rgb, width, height, ExtendedColorType::Rgb8)
        .map_err(|e| image_error("colour image", e))?;
    Ok(out)
}

/// RGB8 pixels as baseline JPEG at `quality` (1–100).
pub fn jpeg_rgb8(rgb: &[u8], width: u32, height: u32, quality: u8) -> Result<Vec<u8>> {
    check_len("colour image", rgb.len(), width, height, 3)?;
    let mut out = Vec::new();
    JpegEncoder::new_with_quality(&mut out, quality.clamp(1, 100))
        .write_image(rgb, width, height, ExtendedColorType::Rgb8)
        .map_err(|e| image_error("colour image", e))?;
    Ok(out)
}

/// 16-bit values as a greyscale PNG (ids: 0 = background, object i → i + 1; KITTI disparity).
pub fn png_gray16(values: &[u16], width: u32, height: u32) -> Result<Vec<u8>> {
    check_len("16-bit image", values.len(), width, height, 1)?;
    let bytes: Vec<u8> = values.iter().flat_map(|v| v.to_ne_bytes()).collect();
    let mut out = Vec::new();
    PngEncoder::new_with_quality(&mut out, CompressionType::Fast, FilterType::Adaptive)
        .write_image(&bytes, width, height, ExtendedColorType::L16)
        .map_err(|e| image_error("16-bit image", e))?;
    Ok(out)
}

/// Planar depth (metres, +inf where nothing was hit) as an uncompressed scan-line OpenEXR file
/// with one f32 channel named `Z`.
pub fn exr_depth(depth: &[f32], width: u32, height: u32) -> Result<Vec<u8>> {
    use exr::prelude::*;
    check_len("depth image", depth.len(), width, height, 1)?;
    let w = width as usize;
    let channels = SpecificChannels::build()
        .with_channel("Z")
        .with_pixel_fn(|pos: Vec2<usize>| (depth[pos.y() * w + pos.x()],));
    let image =
        Image::from_encoded_channels((w, height as usize), Encoding::UNCOMPRESSED, channels);
    let mut out = Cursor::new(Vec::new());
    image
        .write()
        .non_parallel()
        .to_buffered(&mut out)
        .map_err(|e| image_error("depth image", e))?;
    Ok(out.into_inner())
}

/// Disparity in pixels from planar depth: d = f·B/Z (0 where there is no geometry).
pub fn disparity_from_depth(depth: &[f32], focal_px: f64, baseline_m: f64) -> Vec<f32> {
    depth
        .iter()
        .map(|&z| {
            if z.is_finite() && z > 0.0 {
                (focal_px * baseline_m / f64::from(z)) as f32
            } else {
                0.0
            }
        })
        .collect()
}

/// KITTI disparity PNG values: round(d·256) as uint16, 0 = invalid (no geometry or too large).
pub fn kitti_disparity(disparity: &[f32]) -> Vec<u16> {
    disparity
        .iter()
        .map(|&d| {
            let v = (f64::from(d) * 256.0).round();
            if d > 0.0 && v >= 1.0 && v <= f64::from(u16::MAX) {
                v as u16
            } else {
                0
            }
        })
        .collect()
}

/// Disparity as a little-endian greyscale PFM (`Pf`, scale −1, rows bottom to top, as the format
/// requires); invalid pixels (no geometry) are +inf, the Middlebury convention.
pub fn pfm(disparity: &[f32], width: u32, height: u32) -> Result<Vec<u8>> {
    check_len("disparity image", disparity.len(), width, height, 1)?;
    let mut out = format!("Pf\n{width} {height}\n-1.0\n").into_bytes();
    let w = width as usize;
    for row in disparity.chunks(w).rev() {
        for &d in row {
            let v = if d > 0.0 { d } else { f32::INFINITY };
            out.extend_from_slice(&v.to_le_bytes());
        }
    }
    Ok(out)
}

/// Two equally sized RGB8 views side by side (view 1 left), as the thesis fed its network.
pub fn side_by_side(left: &[u8], right: &[u8], width: u32, height: u32) -> Result<Vec<u8>> {
    check_len("left view", left.len(), width, height, 3)?;
    check_len("right view", right.len(), width, height, 3)?;
    let row = width as usize * 3;
    let mut out = Vec::with_capacity(left.len() * 2);
    for (a, b) in left.chunks(row).zip(right.chunks(row)) {
        out.extend_from_slice(a);
        out.extend_from_slice(b);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gray16_png_round_trips_exact_values() {
        let values: Vec<u16> = (0..12).map(|i| i * 5000).collect();
        let png = png_gray16(&values, 4, 3).unwrap();
        let img = image::load_from_memory(&png).unwrap().into_luma16();
        assert_eq!(img.dimensions(), (4, 3));
        assert_eq!(img.into_raw(), values);
        assert_eq!(png, png_gray16(&values, 4, 3).unwrap(), "deterministic");
    }

    #[test]
    fn exr_has_one_z_channel_with_exact_values() {
        use exr::prelude::*;
        let depth = vec![1.5f32, 2.25, f32::INFINITY, 0.125, 7.0, 3.0];
        let bytes = exr_depth(&depth, 3, 2).unwrap();
        let image = read()
            .no_deep_data()
            .largest_resolution_level()
            .all_channels()
            .first_valid_layer()
            .all_attributes()
            .from_buffered(Cursor::new(bytes))
            .unwrap();
        let layer = &image.layer_data;
        assert_eq!(layer.size, Vec2(3, 2));
        assert_eq!(layer.channel_data.list.len(), 1);
        let channel = &layer.channel_data.list[0];
        assert_eq!(channel.name, Text::from("Z"));
        let values: Vec<f32> = channel.sample_data.values_as_f32().collect();
        assert_eq!(values, depth);
    }

    #[test]
    fn disparity_is_f_b_over_z_in_kitti_and_pfm() {
        let depth = [2.0f32, 4.0, f32::INFINITY, 8.0];
        let d = disparity_from_depth(&depth, 100.0, 0.5);
        assert_eq!(d, vec![25.0, 12.5, 0.0, 6.25]);
        assert_eq!(kitti_disparity(&d), vec![6400, 3200, 0, 1600]);
        let pfm = pfm(&d, 2, 2).unwrap();
        let header = b"Pf\n2 2\n-1.0\n";
        assert_eq!(&pfm[..header.len()], header);
        let floats: Vec<f32> = pfm[header.len()..]
            .chunks(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        // Bottom row first.
        assert_eq!(floats, vec![f32::INFINITY, 6.25, 25.0, 12.5]);
    }

    #[test]
    fn side_by_side_puts_view_one_left() {
        let a = vec![1u8; 2 * 3];
        let b = vec![2u8; 2 * 3];
        assert_eq!(
            side_by_side(&a, &b, 2, 1).unwrap(),
            [vec![1u8; 6], vec![2u8; 6]].concat()
        );
        assert!(png_rgb8(&a, 3, 1).is_err());
        let jpg = jpeg_rgb8(&[128u8; 8 * 8 * 3], 8, 8, 90).unwrap();
        assert_eq!(&jpg[..2], &[0xFF, 0xD8]);
    }
}
