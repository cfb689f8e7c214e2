//! Image preprocessing: the thesis's OpenCV steps (§4.2) as pure functions on 8-bit RGB images.
//!
//! Per view, in this order: crop a margin, resize (bilinear, OpenCV `INTER_LINEAR` sampling),
//! scale the HSV saturation, apply contrast/brightness like OpenCV's `convertScaleAbs`, and
//! optionally convert to greyscale (OpenCV's `COLOR_RGB2GRAY` weights, bit-exact). The two views
//! of a pair are then combined side by side or stacked as channels into one CHW `f32` tensor with
//! values in `[0, 1]`. The same [`PrepConfig`] is stored in a training run so `train`, `eval` and
//! `predict` preprocess identically.
//!
//! [`crate::optics::photo`] holds the real-photo steps (undistort, rotate, aspect crop, resize) that `prep` and
//! `predict` apply to camera photos *before* this preprocessing; training never uses them.

use std::path::Path;

use image::{Rgb, RgbImage};
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// Whether a view keeps its colour or becomes one greyscale channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ColourMode {
    /// One channel, `Y = 0.299 R + 0.587 G + 0.114 B` (OpenCV's fixed-point weights).
    Grey,
    /// Three channels, R, G, B.
    Colour,
}

/// How a view is resized after cropping.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Resize {
    /// To exactly this many pixels.
    Size {
        /// Width in pixels.
        width: u32,
        /// Height in pixels.
        height: u32,
    },
    /// To `floor(side · percent / 100)` of the cropped size (the thesis's `scale_percent`).
    Percent(f32),
}

/// How the two preprocessed views become one network input.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Layout {
    /// View 1 on the left, view 2 on the right: `C × H × 2W`.
    SideBySide,
    /// View 1's channels then view 2's: `2C × H × W`.
    Channels,
}

/// Every preprocessing parameter; part of a training run's configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PrepConfig {
    /// Greyscale or colour.
    pub colour: ColourMode,
    /// Resize after cropping (`None` keeps the cropped size).
    pub resize: Option<Resize>,
    /// Margin cut from each side, in percent of the width (left/right) and height (top/bottom).
    pub crop_percent: f32,
    /// HSV saturation factor (1 = unchanged); saturation is clamped to its maximum.
    pub saturation: f32,
    /// Contrast α of `saturate(|α·x + β|)`.
    pub alpha: f32,
    /// Brightness β of `saturate(|α·x + β|)`, in 8-bit levels.
    pub beta: f32,
    /// How the two views are combined.
    pub layout: Layout,
}

impl Default for PrepConfig {
    fn default() -> Self {
        Self {
            colour: ColourMode::Grey,
            resize: Some(Resize::Size {
                width: 64,
                height: 48,
            }),
            crop_percent: 0.0,
            saturation: 1.0,
            alpha: 1.0,
            beta: 0.0,
            layout: Layout::SideBySide,
        }
    }
}

/// One preprocessed view: 8-bit samples, row-major, `channels` interleaved per pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct View {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// 1 (grey) or 3 (RGB).
    pub channels: u32,
    /// `height · width · channels` samples.
    pub data: Vec<u8>,
}

impl View {
    /// The view flipped left to right (each row reversed, pixels kept whole).
    pub fn mirrored(&self) -> View {
        let (w, c) = (self.width as usize, self.channels as usize);
        let mut data = Vec::with_capacity(self.data.len());
        for row in self.data.chunks_exact(w * c) {
            for pixel in row.chunks_exact(c).rev() {
                data.extend_from_slice(pixel);
            }
        }
        View { data, ..*self }
    }
}

impl PrepConfig {
    /// Check the parameters are usable (finite, in range).
    pub fn validate(&self) -> Result<()> {
        let bad = |what: &str| Err(Error::InvalidArgument(format!("preprocessing: {what}")));
        if !(0.0..50.0).contains(&self.crop_percent) {
            return bad("crop margin must be in [0, 50) percent");
        }
        if !(self.saturation.is_finite() && self.saturation >= 0.0) {
            return bad("saturation factor must be a finite number ≥ 0");
        }
        if !(self.alpha.is_finite() && self.beta.is_finite()) {
            return bad("contrast α and brightness β must be finite");
        }
        match self.resize {
            Some(Resize::Size { width, height }) if width == 0 || height == 0 => {
                bad("resize size must be at least 1×1")
            }
            Some(Resize::Percent(p)) if !(p.is_finite() && p > 0.0) => {
                bad("resize percent must be > 0")
            }
            _ => Ok(()),
        }
    }

    /// Channels per view after preprocessing.
    pub fn view_channels(&self) -> u32 {
        match self.colour {
            ColourMode::Grey => 1,
            ColourMode::Colour => 3,
        }
    }

    /// The `[channels, height, width]` of the combined input for source views of this size.
    pub fn input_shape(&self, source_width: u32, source_height: u32) -> Result<[usize; 3]> {
        let (w, h) = self.view_size(source_width, source_height)?;
        let c = self.view_channels() as usize;
        Ok(match self.layout {
            Layout::SideBySide => [c, h as usize, 2 * w as usize],
            Layout::Channels => [2 * c, h as usize, w as usize],
        })
    }

    /// Size of one preprocessed view for a source view of this size.
    pub fn view_size(&self, source_width: u32, source_height: u32) -> Result<(u32, u32)> {
        let (cw, ch) = crop_rect(source_width, source_height, self.crop_percent).2;
        let size = match self.resize {
            None => (cw, ch),
            Some(Resize::Size { width, height }) => (width, height),
            Some(Resize::Percent(p)) => (
                (cw as f64 * p as f64 / 100.0).floor() as u32,
                (ch as f64 * p as f64 / 100.0).floor() as u32,
            ),
        };
        if size.0 == 0 || size.1 == 0 {
            return Err(Error::InvalidArgument(format!(
                "preprocessing a {source_width}×{source_height} image gives an empty image"
            )));
        }
        Ok(size)
    }

    /// Run every per-view step on one RGB image.
    pub fn prepare_view(&self, image: &RgbImage) -> Result<View> {
        self.validate()?;
        let (w, h) = self.view_size(image.width(), image.height())?;
        let (x0, y0, (cw, chh)) = crop_rect(image.width(), image.height(), self.crop_percent);
        let cropped = image::imageops::crop_imm(image, x0, y0, cw, chh).to_image();
        let mut img = if (w, h) == (cw, chh) {
            cropped
        } else {
            resize_bilinear(&cropped, w, h)
        };
        if self.saturation != 1.0 {
            scale_saturation(&mut img, self.saturation);
        }
        if self.alpha != 1.0 || self.beta != 0.0 {
            convert_scale_abs(&mut img, self.alpha, self.beta);
        }
        Ok(match self.colour {
            ColourMode::Colour => View {
                width: w,
                height: h,
                channels: 3,
                data: img.into_raw(),
            },
            ColourMode::Grey => View {
                width: w,
                height: h,
                channels: 1,
                data: img.pixels().map(grey).collect(),
            },
        })
    }

    /// Decode an image file and preprocess it.
    pub fn load_view(&self, path: &Path) -> Result<View> {
        let image = load_rgb(path)?;
        self.prepare_view(&image).map_err(|e| match e {
            Error::InvalidArgument(m) => Error::Image {
                path: path.to_path_buf(),
                message: m,
            },
            other => other,
        })
    }

    /// Combine two preprocessed views into a CHW tensor with values in `[0, 1]`.
    pub fn combine(&self, first: &View, second: &View) -> Result<Vec<f32>> {
        if (first.width, first.height, first.channels)
            != (second.width, second.height, second.channels)
        {
            return Err(Error::InvalidArgument(format!(
                "the two views differ in size after preprocessing: {}×{}×{} vs {}×{}×{}",
                first.width,
                first.height,
                first.channels,
                second.width,
                second.height,
                second.channels
            )));
        }
        let (w, h, c) = (
            first.width as usize,
            first.height as usize,
            first.channels as usize,
        );
        let mut out = Vec::with_capacity(2 * w * h * c);
        match self.layout {
            Layout::SideBySide => {
                for ch in 0..c {
                    for y in 0..h {
                        for view in [first, second] {
                            let row = &view.data[y * w * c..(y + 1) * w * c];
                            out.extend(row.iter().skip(ch).step_by(c).map(|&v| v as f32 / 255.0));
                        }
                    }
                }
            }
            Layout::Channels => {
                for view in [first, second] {
                    for ch in 0..c {
                        out.extend(
                            view.data
                                .iter()
                                .skip(ch)
                                .step_by(c)
                                .map(|&v| v as f32 / 255.0),
                        );
                    }
                }
            }
        }
        Ok(out)
    }

    /// Load, preprocess and combine a pair of image files (view 1, view 2).
    pub fn load_pair(&self, first: &Path, second: &Path) -> Result<Vec<f32>> {
        let a = self.load_view(first)?;
        let b = self.load_view(second)?;
        self.combine(&a, &b).map_err(|e| Error::Image {
            path: second.to_path_buf(),
            message: format!("does not match {}: {e}", first.display()),
        })
    }
}

impl PrepConfig {
    /// Load a pair as its mirror image: both views preprocessed, flipped left to right and
    /// swapped (view 2's mirror first). That is the pair the mirrored world would give with the
    /// cameras' roles exchanged: camera 1 is the new camera 2, and disparities keep their sign.
    pub fn load_pair_mirrored(&self, first: &Path, second: &Path) -> Result<Vec<f32>> {
        let a = self.load_view(first)?.mirrored();
        let b = self.load_view(second)?.mirrored();
        self.combine(&b, &a).map_err(|e| Error::Image {
            path: second.to_path_buf(),
            message: format!("does not match {}: {e}", first.display()),
        })
    }
}

/// Decode an image file (PNG or JPEG) to 8-bit RGB.
pub fn load_rgb(path: &Path) -> Result<RgbImage> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let image = image::load_from_memory(&bytes).map_err(|e| Error::Image {
        path: path.to_path_buf(),
        // The decoder's words say what is wrong; the hint says what would be read.
        message: format!("cannot decode image: {e} (hint: give a PNG or JPEG file)"),
    })?;
    Ok(image.to_rgb8())
}

/// Save a preprocessed view as an 8-bit PNG (grey or RGB), atomically.
pub fn save_view(view: &View, path: &Path) -> Result<()> {
    let color = if view.channels == 1 {
        image::ExtendedColorType::L8
    } else {
        image::ExtendedColorType::Rgb8
    };
    use image::ImageEncoder;
    let mut bytes = Vec::new();
    image::codecs::png::PngEncoder::new(&mut bytes)
        .write_image(&view.data, view.width, view.height, color)
        .map_err(|e| Error::Image {
            path: path.to_path_buf(),
            message: format!("cannot encode PNG: {e}"),
        })?;
    let tmp = path.with_extension("png.tmp");
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    std::fs::write(&tmp, &bytes).map_err(io)?;
    std::fs::rename(&tmp, path).map_err(io)
}

/// Place two views side by side (same size and channels) as one image, for `parallax prep`.
pub fn side_by_side(first: &View, second: &View) -> Result<View> {
    if (first.width, first.height, first.channels) != (second.width, second.height, second.channels)
    {
        return Err(Error::InvalidArgument(
            "the two views differ in size after preprocessing".into(),
        ));
    }
    let row = (first.width * first.channels) as usize;
    let mut data = Vec::with_capacity(2 * first.data.len());
    for y in 0..first.height as usize {
        data.extend_from_slice(&first.data[y * row..(y + 1) * row]);
        data.extend_from_slice(&second.data[y * row..(y + 1) * row]);
    }
    Ok(View {
        width: 2 * first.width,
        height: first.height,
        channels: first.channels,
        data,
    })
}

/// `(x0, y0, (width, height))` of the region left after cutting `percent` from every side.
fn crop_rect(width: u32, height: u32, percent: f32) -> (u32, u32, (u32, u32)) {
    let mx = (width as f64 * percent as f64 / 100.0).floor() as u32;
    let my = (height as f64 * percent as f64 / 100.0).floor() as u32;
    let w = width.saturating_sub(2 * mx);
    let h = height.saturating_sub(2 * my);
    (mx, my, (w, h))
}

/// Bilinear resize with OpenCV's `INTER_LINEAR` sample positions (pixel centres aligned,
/// `src = (dst + 0.5) · scale − 0.5`, clamped at the borders), rounded to nearest.
pub fn resize_bilinear(image: &RgbImage, width: u32, height: u32) -> RgbImage {
    let (sw, sh) = (image.width(), image.height());
    let taps = |dst: u32, src_len: u32, dst_len: u32| -> (u32, u32, f32) {
        let scale = src_len as f64 / dst_len as f64;
        let s = ((dst as f64 + 0.5) * scale - 0.5).max(0.0);
        let i0 = (s.floor() as u32).min(src_len - 1);
        let i1 = (i0 + 1).min(src_len - 1);
        (i0, i1, (s - i0 as f64).clamp(0.0, 1.0) as f32)
    };
    let xs: Vec<_> = (0..width).map(|x| taps(x, sw, width)).collect();
    let mut out = RgbImage::new(width, height);
    for y in 0..height {
        let (y0, y1, fy) = taps(y, sh, height);
        for (x, &(x0, x1, fx)) in xs.iter().enumerate() {
            let p = |xx, yy| image.get_pixel(xx, yy).0;
            let (a, b, c, d) = (p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1));
            let mut px = [0u8; 3];
            for k in 0..3 {
                let top = a[k] as f32 * (1.0 - fx) + b[k] as f32 * fx;
                let bottom = c[k] as f32 * (1.0 - fx) + d[k] as f32 * fx;
                px[k] = (top * (1.0 - fy) + bottom * fy).round().clamp(0.0, 255.0) as u8;
            }
            out.put_pixel(x as u32, y, Rgb(px));
        }
    }
    out
}

/// Multiply the HSV saturation of every pixel by `factor`, clamped to full saturation; hue and
/// value are kept exactly. With `V = max`, `S = (V − min)/V`, each channel moves to
/// `V − (V − c) · S'/S`.
pub fn scale_saturation(image: &mut RgbImage, factor: f32) {
    for p in image.pixels_mut() {
        let [r, g, b] = p.0.map(|v| v as f32);
        let v = r.max(g).max(b);
        let min = r.min(g).min(b);
        if v <= 0.0 || v == min {
            continue; // black or grey: no hue, saturation 0 stays 0
        }
        let s = (v - min) / v;
        let k = (s * factor).min(1.0) / s;
        p.0 = [r, g, b].map(|c| (v - (v - c) * k).round().clamp(0.0, 255.0) as u8);
    }
}

/// OpenCV's `convertScaleAbs`: `saturate_cast<u8>(|α·x + β|)`, rounding half to even.
pub fn convert_scale_abs(image: &mut RgbImage, alpha: f32, beta: f32) {
    for v in image.iter_mut() {
        *v = (alpha * *v as f32 + beta)
            .abs()
            .round_ties_even()
            .clamp(0.0, 255.0) as u8;
    }
}

/// OpenCV's fixed-point `RGB2GRAY`: `(4899 R + 9617 G + 1868 B + 8192) >> 14`.
pub fn grey(pixel: &Rgb<u8>) -> u8 {
    let [r, g, b] = pixel.0.map(u32::from);
    ((r * 4899 + g * 9617 + b * 1868 + (1 << 13)) >> 14) as u8
}

#[cfg(test)]
mod tests {
    use super::*;

    fn img(w: u32, h: u32, f: impl Fn(u32, u32) -> [u8; 3]) -> RgbImage {
        RgbImage::from_fn(w, h, |x, y| Rgb(f(x, y)))
    }

    #[test]
    fn grey_matches_opencv_weights() {
        assert_eq!(grey(&Rgb([255, 255, 255])), 255);
        assert_eq!(grey(&Rgb([255, 0, 0])), 76); // 0.299·255 = 76.2
        assert_eq!(grey(&Rgb([0, 255, 0])), 150); // 0.587·255 = 149.7
        assert_eq!(grey(&Rgb([0, 0, 255])), 29); // 0.114·255 = 29.1
        assert_eq!(grey(&Rgb([10, 20, 30])), 18); // 2.99 + 11.74 + 3.42 = 18.15
    }

    #[test]
    fn convert_scale_abs_saturates_and_takes_abs() {
        let mut i = img(4, 1, |x, _| [[0, 100, 200, 250][x as usize]; 3]);
        convert_scale_abs(&mut i, 1.0, 60.0);
        assert_eq!(
            i.pixels().map(|p| p.0[0]).collect::<Vec<_>>(),
            [60, 160, 255, 255]
        );
        let mut i = img(3, 1, |x, _| [[0, 50, 101][x as usize]; 3]);
        convert_scale_abs(&mut i, -0.5, 10.0); // |−0.5x + 10| → 10, 15, 40.5 → 40 (ties to even)
        assert_eq!(i.pixels().map(|p| p.0[0]).collect::<Vec<_>>(), [10, 15, 40]);
    }

    #[test]
    fn saturation_keeps_hue_and_value() {
        let mut i = img(1, 1, |_, _| [200, 150, 100]); // V=200, S=0.5
        scale_saturation(&mut i, 1.5); // S'=0.75 → min = 50, g = 200 − 50·1.5 = 125
        assert_eq!(i.get_pixel(0, 0).0, [200, 125, 50]);
        let mut i = img(1, 1, |_, _| [200, 150, 100]);
        scale_saturation(&mut i, 4.0); // clamped at S=1 → min 0, g = 200 − 50·2 = 100
        assert_eq!(i.get_pixel(0, 0).0, [200, 100, 0]);
        let mut i = img(1, 1, |_, _| [90, 90, 90]);
        scale_saturation(&mut i, 2.0);
        assert_eq!(i.get_pixel(0, 0).0, [90, 90, 90]);
    }

    #[test]
    fn bilinear_halving_averages_pixel_pairs() {
        // 4×1 → 2×1: OpenCV samples at src x = 0.5 and 2.5: means of (0,1) and (2,3).
        let i = img(4, 2, |x, _| [[0, 100, 200, 255][x as usize]; 3]);
        let r = resize_bilinear(&i, 2, 1);
        assert_eq!(r.get_pixel(0, 0).0[0], 50);
        assert_eq!(r.get_pixel(1, 0).0[0], 228); // 227.5 rounds up
        // Upscale 2×1 → 4×1: src x = −0.25 (clamped 0), 0.25, 0.75, 1.25 (clamped to 1).
        let i = img(2, 1, |x, _| [[0, 200][x as usize]; 3]);
        let r = resize_bilinear(&i, 4, 1);
        let row: Vec<u8> = r.pixels().map(|p| p.0[0]).collect();
        assert_eq!(row, [0, 50, 150, 200]);
    }

    #[test]
    fn crop_then_resize_then_combine_side_by_side() {
        let cfg = PrepConfig {
            colour: ColourMode::Grey,
            resize: None,
            crop_percent: 25.0,
            layout: Layout::SideBySide,
            ..PrepConfig::default()
        };
        // 4×4 image with value 10·x + y: crop 25 % keeps x,y ∈ {1,2}.
        let a = img(4, 4, |x, y| [(10 * x + y) as u8; 3]);
        let b = img(4, 4, |x, y| [(100 + 10 * x + y) as u8; 3]);
        let va = cfg.prepare_view(&a).unwrap();
        assert_eq!((va.width, va.height), (2, 2));
        assert_eq!(va.data, [11, 21, 12, 22]);
        let vb = cfg.prepare_view(&b).unwrap();
        let t = cfg.combine(&va, &vb).unwrap();
        let expect: Vec<f32> = [11, 21, 111, 121, 12, 22, 112, 122]
            .iter()
            .map(|&v| v as f32 / 255.0)
            .collect();
        assert_eq!(t, expect);
        assert_eq!(cfg.input_shape(4, 4).unwrap(), [1, 2, 4]);
    }

    #[test]
    fn colour_channels_layout_is_chw_per_view() {
        let cfg = PrepConfig {
            colour: ColourMode::Colour,
            resize: None,
            layout: Layout::Channels,
            ..PrepConfig::default()
        };
        let a = img(2, 1, |x, _| [x as u8, 10 + x as u8, 20 + x as u8]);
        let b = img(2, 1, |x, _| [30 + x as u8, 40 + x as u8, 50 + x as u8]);
        let (va, vb) = (cfg.prepare_view(&a).unwrap(), cfg.prepare_view(&b).unwrap());
        let t: Vec<u8> = cfg
            .combine(&va, &vb)
            .unwrap()
            .iter()
            .map(|v| (v * 255.0).round() as u8)
            .collect();
        assert_eq!(t, [0, 1, 10, 11, 20, 21, 30, 31, 40, 41, 50, 51]);
        assert_eq!(cfg.input_shape(2, 1).unwrap(), [6, 1, 2]);
    }

    #[test]
    fn percent_resize_and_mismatch_error() {
        let cfg = PrepConfig {
            resize: Some(Resize::Percent(50.0)),
            ..PrepConfig::default()
        };
        assert_eq!(cfg.view_size(9, 4).unwrap(), (4, 2));
        let cfg = PrepConfig {
            resize: None,
            ..PrepConfig::default()
        };
        let a = cfg.prepare_view(&img(4, 4, |_, _| [0; 3])).unwrap();
        let b = cfg.prepare_view(&img(4, 2, |_, _| [0; 3])).unwrap();
        assert!(
            cfg.combine(&a, &b)
                .unwrap_err()
                .to_string()
                .contains("differ in size")
        );
    }

    #[test]
    fn bad_image_error_names_file() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("broken.png");
        std::fs::write(&p, b"not a png").unwrap();
        let e = PrepConfig::default().load_view(&p).unwrap_err().to_string();
        assert!(e.contains("broken.png") && e.contains("decode"), "{e}");
    }
}
