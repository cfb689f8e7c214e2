//! The real-photo path: the steps that turn a camera's photo into an image like a parallax
//! render, before the run's preprocessing ([`crate::prep::PrepConfig`]) sees it.
//!
//! Order, fixed: **undistort → rotate → crop to an aspect ratio → resize**.
//!
//! * Undistort first, because calibrated `K` and `dist_coeffs` describe the image files exactly
//!   as the camera wrote them (that is what OpenCV's `calibrateCamera` on those files returns):
//!   after a rotation or a crop they would no longer apply. The output keeps the photo's size and
//!   `K` (OpenCV's `undistort` with `newCameraMatrix = K`): barrel photos lose their bulging
//!   borders, pincushion photos get black corners.
//! * Rotations by multiples of 90° are exact pixel moves; cropping and resizing only change the
//!   image geometry the network sees, not the lens model, so they come after.
//!
//! Rotation is clockwise as seen on screen (90° turns a landscape image into a portrait one whose
//! top row is the original's left column, read bottom to top).

use std::path::Path;

use image::RgbImage;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use scenes::Intrinsics;

use crate::optics::lens::{DistCoeffs, Lens, WarpMap, lens_preset, warp_rgb8};
use crate::optics::sensor::SensorEffects;
use crate::{Error, Result};

/// A clockwise rotation by a multiple of 90°.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Rotation {
    /// Unchanged.
    #[default]
    None,
    /// 90° clockwise.
    Cw90,
    /// 180°.
    Cw180,
    /// 270° clockwise (90° counter-clockwise).
    Cw270,
}

impl Rotation {
    /// From degrees clockwise: 0, 90, 180 or 270 (−90 is 270).
    pub fn from_degrees(degrees: i32) -> Result<Self> {
        match degrees.rem_euclid(360) {
            0 => Ok(Self::None),
            90 => Ok(Self::Cw90),
            180 => Ok(Self::Cw180),
            270 => Ok(Self::Cw270),
            _ => Err(Error::InvalidArgument(format!(
                "rotation {degrees}°: only 0, 90, 180 and 270 degrees (clockwise) are supported"
            ))),
        }
    }
}

/// Rotate an image clockwise by a multiple of 90° (exact, no resampling).
pub fn rotate(image: &RgbImage, rotation: Rotation) -> RgbImage {
    match rotation {
        Rotation::None => image.clone(),
        Rotation::Cw90 => image::imageops::rotate90(image),
        Rotation::Cw180 => image::imageops::rotate180(image),
        Rotation::Cw270 => image::imageops::rotate270(image),
    }
}

/// A width : height ratio, e.g. 4:3.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Aspect {
    /// Width part of the ratio.
    pub width: u32,
    /// Height part of the ratio.
    pub height: u32,
}

impl Aspect {
    /// Parse `W:H` (e.g. `4:3`, `16:9`, `1:1`); both parts positive integers.
    pub fn parse(text: &str) -> Result<Self> {
        let parsed = text.split_once(':').and_then(|(w, h)| {
            let (w, h) = (w.trim().parse::<u32>().ok()?, h.trim().parse::<u32>().ok()?);
            (w > 0 && h > 0).then_some(Self {
                width: w,
                height: h,
            })
        });
        parsed.ok_or_else(|| {
            Error::InvalidArgument(format!(
                "aspect ratio {text:?}: expected W:H with positive integers, e.g. 4:3"
            ))
        })
    }
}

/// The centred region `(x0, y0, width, height)` of a `width × height` image with the given
/// aspect ratio: the full height and `round(height · a.w / a.h)` columns when the image is too
/// wide, else the full width and `round(width · a.h / a.w)` rows. The margin is split evenly,
/// the odd pixel going to the right or bottom.
pub fn aspect_crop_rect(width: u32, height: u32, aspect: Aspect) -> (u32, u32, u32, u32) {
    let (w, h) = (u64::from(width), u64::from(height));
    let (aw, ah) = (u64::from(aspect.width), u64::from(aspect.height));
    let (cw, ch) = if w * ah > h * aw {
        // Too wide: keep the height. Integer rounding of h·aw/ah (half up).
        (((2 * h * aw + ah) / (2 * ah)).clamp(1, w), h)
    } else {
        (w, ((2 * w * ah + aw) / (2 * aw)).clamp(1, h))
    };
    let (x0, y0) = ((w - cw) / 2, (h - ch) / 2);
    (x0 as u32, y0 as u32, cw as u32, ch as u32)
}

/// Crop the centred region of the given aspect ratio (see [`aspect_crop_rect`]).
pub fn crop_to_aspect(image: &RgbImage, aspect: Aspect) -> RgbImage {
    let (x0, y0, w, h) = aspect_crop_rect(image.width(), image.height(), aspect);
    image::imageops::crop_imm(image, x0, y0, w, h).to_image()
}

/// Pinhole intrinsics without an image size: `fx, fy, cx, cy` in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PinholeK {
    /// Focal length along x, pixels.
    pub fx: f64,
    /// Focal length along y, pixels.
    pub fy: f64,
    /// Principal point x, pixels (pixel (0,0)'s centre is at 0).
    pub cx: f64,
    /// Principal point y, pixels.
    pub cy: f64,
}

impl PinholeK {
    /// Parse `fx,fy,cx,cy` (four numbers, focal lengths > 0).
    pub fn parse(text: &str) -> Result<Self> {
        let v = parse_numbers(text);
        match v.as_deref() {
            Some(&[fx, fy, cx, cy]) if fx > 0.0 && fy > 0.0 => Ok(Self { fx, fy, cx, cy }),
            _ => Err(Error::InvalidArgument(format!(
                "K {text:?}: expected four numbers fx,fy,cx,cy in pixels with fx, fy > 0, \
                 e.g. 1450,1450,1999.5,1499.5"
            ))),
        }
    }
}

/// Parse OpenCV `dist_coeffs` given as `k1,k2,p1,p2[,k3]`.
pub fn parse_dist(text: &str) -> Result<DistCoeffs> {
    let v = parse_numbers(text).ok_or_else(|| {
        Error::InvalidArgument(format!(
            "dist_coeffs {text:?}: expected comma-separated numbers k1,k2,p1,p2[,k3]"
        ))
    })?;
    if !matches!(v.len(), 4 | 5) {
        return Err(Error::InvalidArgument(format!(
            "dist_coeffs {text:?}: expected 4 or 5 numbers k1,k2,p1,p2[,k3], got {}",
            v.len()
        )));
    }
    DistCoeffs::from_opencv(&v)
}

/// Finite comma-separated numbers, or `None`.
fn parse_numbers(text: &str) -> Option<Vec<f64>> {
    text.split(',')
        .map(|s| s.trim().parse::<f64>().ok().filter(|v| v.is_finite()))
        .collect()
}

/// Where the lens of a photo comes from.
#[derive(Debug, Clone, PartialEq)]
pub enum LensSource {
    /// A named preset of [`crate::optics::lens::LENS_PRESETS`], scaled to each photo's size
    /// (`fx = fy = fx_per_width · width`, centred principal point).
    Preset(String),
    /// Calibrated values. `size` is the image size `k` was calibrated at: photos of another size
    /// with the same aspect ratio get `K` rescaled ([`Intrinsics::resized`]); without a size, `k`
    /// is used as given.
    Calibrated {
        /// Intrinsics in pixels.
        k: PinholeK,
        /// Distortion coefficients.
        dist: DistCoeffs,
        /// Calibration image size (width, height), if known.
        size: Option<(u32, u32)>,
    },
}

impl LensSource {
    /// The checked lens for a photo of this size.
    pub fn lens(&self, width: u32, height: u32) -> Result<Lens> {
        match self {
            Self::Preset(name) => lens_preset(name)?.lens(width, height),
            Self::Calibrated { k, dist, size } => {
                let full = |w, h| Intrinsics {
                    width: w,
                    height: h,
                    fx: k.fx,
                    fy: k.fy,
                    cx: k.cx,
                    cy: k.cy,
                };
                let intrinsics = match *size {
                    None => full(width, height),
                    Some((cw, ch)) if (cw, ch) == (width, height) => full(cw, ch),
                    Some((cw, ch)) => {
                        // Rescaling K is only meaningful when the photo is the calibrated image
                        // resampled, i.e. with the same aspect ratio (within a pixel).
                        let expect_h = f64::from(width) * f64::from(ch) / f64::from(cw);
                        if (expect_h - f64::from(height)).abs() > 1.0 {
                            return Err(Error::InvalidArgument(format!(
                                "the calibration is for {cw}×{ch} images but the photo is \
                                 {width}×{height} (another aspect ratio): K cannot be rescaled; \
                                 undistort before cropping, or calibrate at this size"
                            )));
                        }
                        full(cw, ch).resized(width, height)
                    }
                };
                Lens::new(intrinsics, *dist)
            }
        }
    }

    /// Read a calibration file: a JSON object with `K` (3×3 rows, or 9 numbers row-major) and
    /// `dist_coeffs` (4 or 5 numbers, OpenCV order) at the top level, or in `cameras[0]` as in a
    /// parallax pair label; the image size from `image_size` {width, height} when present.
    pub fn from_calibration_file(path: &Path) -> Result<Self> {
        let (root, bad) = read_calibration(path)?;
        let obj = if root.get("K").is_some() {
            &root
        } else {
            root.pointer("/cameras/0")
                .filter(|c| c.get("K").is_some())
                .ok_or_else(|| {
                    bad(
                        "no \"K\" at the top level or in cameras[0] (expected a calibration \
                         JSON with K and dist_coeffs, or a parallax pair label)"
                            .into(),
                    )
                })?
        };
        Self::from_camera(obj, &bad, "")
    }

    /// Read a calibration file for a pair: `(camera 2's lens, camera 1's own lens when it
    /// differs)`. A file whose `cameras` list gives both cameras a `K` describes each camera
    /// (the principal points of a rectified pair often differ); any other file, or two equal
    /// cameras, gives one lens for both views, as [`LensSource::from_calibration_file`].
    pub fn pair_from_calibration_file(path: &Path) -> Result<(Self, Option<Self>)> {
        let (root, bad) = read_calibration(path)?;
        let camera = |i: usize| {
            root.pointer(&format!("/cameras/{i}"))
                .filter(|c| c.get("K").is_some())
        };
        match (root.get("K"), camera(0), camera(1)) {
            (None, Some(first), Some(second)) => {
                let one = Self::from_camera(first, &bad, "cameras[0].")?;
                let two = Self::from_camera(second, &bad, "cameras[1].")?;
                Ok(if one == two {
                    (two, None)
                } else {
                    (two, Some(one))
                })
            }
            _ => Ok((Self::from_calibration_file(path)?, None)),
        }
    }

    /// One camera's lens from its calibration object; `at` prefixes field names in errors.
    fn from_camera(
        obj: &serde_json::Value,
        bad: &dyn Fn(String) -> Error,
        at: &str,
    ) -> Result<Self> {
        let k = json_numbers(&obj["K"]).ok_or_else(|| bad(format!("\"{at}K\" must be numbers")))?;
        if k.len() != 9 || k[1] != 0.0 || k[3] != 0.0 || k[6..] != [0.0, 0.0, 1.0] {
            return Err(bad(format!(
                "\"{at}K\" {k:?}: expected [[fx, 0, cx], [0, fy, cy], [0, 0, 1]] (no skew)"
            )));
        }
        if !(k[0] > 0.0 && k[4] > 0.0) {
            return Err(bad(format!(
                "\"{at}K\": focal lengths {} and {} must be > 0",
                k[0], k[4]
            )));
        }
        let dist = obj.get("dist_coeffs").ok_or_else(|| {
            bad(format!(
                "no \"{at}dist_coeffs\" next to \"{at}K\" (use [0, 0, 0, 0, 0] for a pinhole)"
            ))
        })?;
        let dist = json_numbers(dist)
            .ok_or_else(|| bad(format!("\"{at}dist_coeffs\" must be a list of numbers")))?;
        let dist = DistCoeffs::from_opencv(&dist).map_err(|e| bad(e.to_string()))?;
        let size = match obj.get("image_size") {
            None => None,
            Some(s) => {
                let dim = |k: &str| s.get(k).and_then(|v| v.as_u64()).filter(|v| *v > 0);
                match (dim("width"), dim("height")) {
                    (Some(w), Some(h)) if w <= u32::MAX as u64 && h <= u32::MAX as u64 => {
                        Some((w as u32, h as u32))
                    }
                    _ => {
                        return Err(bad(format!(
                            "\"{at}image_size\" must be {{\"width\": W, \"height\": H}} in pixels"
                        )));
                    }
                }
            }
        };
        Ok(Self::Calibrated {
            k: PinholeK {
                fx: k[0],
                fy: k[4],
                cx: k[2],
                cy: k[5],
            },
            dist,
            size,
        })
    }
}

/// A calibration file's JSON and a maker of errors naming the file.
fn read_calibration(path: &Path) -> Result<(serde_json::Value, impl Fn(String) -> Error + use<>)> {
    let named = path.to_path_buf();
    let bad = move |message: String| Error::Json {
        path: named.clone(),
        message,
    };
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let root = serde_json::from_slice(&bytes).map_err(|e| bad(format!("not valid JSON: {e}")))?;
    Ok((root, bad))
}

/// Numbers of a JSON number array, flattening one level of nesting (3×3 matrices).
fn json_numbers(v: &serde_json::Value) -> Option<Vec<f64>> {
    let mut out = Vec::new();
    for item in v.as_array()? {
        match item {
            serde_json::Value::Array(row) => {
                for x in row {
                    out.push(x.as_f64()?);
                }
            }
            x => out.push(x.as_f64()?),
        }
    }
    out.iter().all(|x| x.is_finite()).then_some(out)
}

/// Undistort a photo taken through `lens` (whose intrinsics must have the photo's size) into a
/// pinhole image with the same size and K, as OpenCV's `undistort`; pixels whose ray the photo
/// does not show are black.
pub fn undistort(photo: &RgbImage, lens: &Lens) -> Result<RgbImage> {
    let k = *lens.intrinsics();
    check_size("the lens", &k, photo, "the photo")?;
    let map = WarpMap::undistort(lens, &k)?;
    let data = warp_rgb8(&map, photo.as_raw())?;
    image_from(k.width, k.height, data)
}

/// Refuse an image whose size is not the one camera `k` describes; the message names both.
fn check_size(camera: &str, k: &Intrinsics, image: &RgbImage, what: &str) -> Result<()> {
    if (k.width, k.height) == image.dimensions() {
        return Ok(());
    }
    Err(Error::InvalidArgument(format!(
        "{camera} is for {}×{} images but {what} is {}×{}",
        k.width,
        k.height,
        image.width(),
        image.height()
    )))
}

fn image_from(width: u32, height: u32, data: Vec<u8>) -> Result<RgbImage> {
    RgbImage::from_raw(width, height, data).ok_or_else(|| {
        Error::InvalidArgument(format!(
            "internal: a {width}×{height} image has the wrong size"
        ))
    })
}

/// The photo steps, applied in the order of the module docs. The default does nothing.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PhotoSteps {
    /// Undistort with this lens (scaled to each photo's size): camera 2's, and camera 1's too
    /// unless `view1_undistort` gives its own.
    pub undistort: Option<LensSource>,
    /// Camera 1's own lens, when a calibration gives each camera one
    /// ([`LensSource::pair_from_calibration_file`]). View 1 of a pair is then undistorted
    /// straight into camera 2's pinhole camera (`undistort`'s K), so both views share one
    /// camera and a shift along the rows is the disparity `fx·B/Z` whatever the two principal
    /// points were. Used by [`PhotoSteps::load_pair`]; a single photo is taken as camera 2's.
    pub view1_undistort: Option<LensSource>,
    /// Then rotate clockwise.
    pub rotate: Rotation,
    /// Then crop the centred region of this aspect ratio.
    pub crop_aspect: Option<Aspect>,
    /// Then resize (bilinear, OpenCV `INTER_LINEAR` positions) to (width, height).
    pub resize: Option<(u32, u32)>,
}

impl PhotoSteps {
    /// Whether no step is set.
    pub fn is_identity(&self) -> bool {
        *self == Self::default()
    }

    /// Check the lens (for a photo of this size) and the resize, before any image work.
    pub fn check(&self, width: u32, height: u32) -> Result<()> {
        if let Some((w, h)) = self.resize
            && (w == 0 || h == 0)
        {
            return Err(Error::InvalidArgument(format!(
                "photo resize {w}×{h}: width and height must be at least 1"
            )));
        }
        if let Some(lens) = &self.undistort {
            lens.lens(width, height)?;
        }
        if let Some(lens) = &self.view1_undistort {
            if self.undistort.is_none() {
                return Err(Error::InvalidArgument(
                    "camera 1's own lens needs camera 2's too (both come from one calibration)"
                        .into(),
                ));
            }
            lens.lens(width, height)?;
        }
        Ok(())
    }

    /// The pinhole intrinsics of the image the steps make from a `width × height` photo, when
    /// they undistort (without a lens the photo's K is unknown): the lens's K, then moved with
    /// the rotation (90° clockwise: fx' = fy, fy' = fx, cx' = H − 1 − cy, cy' = cx), shifted by the
    /// crop and rescaled with the resize ([`Intrinsics::resized`]). This is the camera a network
    /// must have been trained with (e.g. the scene's `camera.focal_px`) to see the photo as it
    /// saw its training images.
    pub fn output_intrinsics(&self, width: u32, height: u32) -> Result<Option<Intrinsics>> {
        let Some(source) = &self.undistort else {
            return Ok(None);
        };
        let mut k = *source.lens(width, height)?.intrinsics();
        let (w, h) = (f64::from(k.width), f64::from(k.height));
        k = match self.rotate {
            Rotation::None => k,
            Rotation::Cw90 => Intrinsics {
                width: k.height,
                height: k.width,
                fx: k.fy,
                fy: k.fx,
                cx: h - 1.0 - k.cy,
                cy: k.cx,
            },
            Rotation::Cw180 => Intrinsics {
                cx: w - 1.0 - k.cx,
                cy: h - 1.0 - k.cy,
                ..k
            },
            Rotation::Cw270 => Intrinsics {
                width: k.height,
                height: k.width,
                fx: k.fy,
                fy: k.fx,
                cx: k.cy,
                cy: w - 1.0 - k.cx,
            },
        };
        if let Some(a) = self.crop_aspect {
            let (x0, y0, cw, ch) = aspect_crop_rect(k.width, k.height, a);
            k = Intrinsics {
                width: cw,
                height: ch,
                cx: k.cx - f64::from(x0),
                cy: k.cy - f64::from(y0),
                ..k
            };
        }
        if let Some((rw, rh)) = self.resize {
            k = k.resized(rw, rh);
        }
        Ok(Some(k))
    }

    /// Apply every step to one photo.
    pub fn apply(&self, photo: &RgbImage) -> Result<RgbImage> {
        self.check(photo.width(), photo.height())?;
        let img = match &self.undistort {
            Some(source) => undistort(photo, &source.lens(photo.width(), photo.height())?)?,
            None => photo.clone(),
        };
        Ok(self.after_undistortion(img))
    }

    /// The steps for view 1 of a pair: with camera 1's own lens, undistortion into camera 2's
    /// pinhole camera; otherwise [`PhotoSteps::apply`].
    pub fn apply_view1(&self, photo: &RgbImage) -> Result<RgbImage> {
        let (Some(own), Some(shared)) = (&self.view1_undistort, &self.undistort) else {
            return self.apply(photo);
        };
        let (w, h) = photo.dimensions();
        self.check(w, h)?;
        let lens = own.lens(w, h)?;
        check_size("camera 1's lens", lens.intrinsics(), photo, "the photo")?;
        let map = WarpMap::undistort(&lens, shared.lens(w, h)?.intrinsics())?;
        let img = image_from(w, h, warp_rgb8(&map, photo.as_raw())?)?;
        Ok(self.after_undistortion(img))
    }

    /// The steps after undistortion: rotate, crop, resize.
    fn after_undistortion(&self, mut img: RgbImage) -> RgbImage {
        if self.rotate != Rotation::None {
            img = rotate(&img, self.rotate);
        }
        if let Some(a) = self.crop_aspect {
            img = crop_to_aspect(&img, a);
        }
        if let Some((w, h)) = self.resize
            && (w, h) != img.dimensions()
        {
            img = crate::prep::resize_bilinear(&img, w, h);
        }
        img
    }

    /// Decode a photo file and apply the steps; errors name the file.
    pub fn load(&self, path: &Path) -> Result<RgbImage> {
        let photo = crate::prep::load_rgb(path)?;
        self.apply(&photo).map_err(|e| match e {
            Error::InvalidArgument(message) => Error::Image {
                path: path.to_path_buf(),
                message,
            },
            other => other,
        })
    }

    /// Decode a left/right pair (view 1, view 2) and apply the steps to both. The two photos
    /// must have the same size (they come from one camera).
    pub fn load_pair(&self, first: &Path, second: &Path) -> Result<[RgbImage; 2]> {
        let a = crate::prep::load_rgb(first)?;
        let b = crate::prep::load_rgb(second)?;
        if a.dimensions() != b.dimensions() {
            return Err(Error::Image {
                path: second.to_path_buf(),
                message: format!(
                    "is {}×{} but {} is {}×{}: the two views of a pair must have the same size",
                    b.width(),
                    b.height(),
                    first.display(),
                    a.width(),
                    a.height()
                ),
            });
        }
        let named = |path: &Path, r: Result<RgbImage>| {
            r.map_err(|e| match e {
                Error::InvalidArgument(message) => Error::Image {
                    path: path.to_path_buf(),
                    message,
                },
                other => other,
            })
        };
        Ok([
            named(first, self.apply_view1(&a))?,
            named(second, self.apply(&b))?,
        ])
    }
}

/// Make a synthetic "photo" from a pinhole render: warp it through `lens` (the render must
/// contain every ray of the lens's image, e.g. rendered with [`Lens::render_intrinsics`] or a
/// wider camera with the same centre and axes), then apply `sensor` effects with a ChaCha8 RNG
/// seeded by `seed`. The inverse of [`PhotoSteps`]' undistortion, for tests and worked examples.
pub fn simulate_photo(
    render: &RgbImage,
    render_k: &Intrinsics,
    lens: &Lens,
    sensor: &SensorEffects,
    seed: u64,
) -> Result<RgbImage> {
    if (render_k.width, render_k.height) != render.dimensions() {
        return Err(Error::InvalidArgument(format!(
            "render intrinsics are for {}×{} but the render is {}×{}",
            render_k.width,
            render_k.height,
            render.width(),
            render.height()
        )));
    }
    let map = WarpMap::distort(lens, render_k)?;
    let distorted = warp_rgb8(&map, render.as_raw())?;
    let (w, h) = (map.width(), map.height());
    let noisy = sensor.apply(&distorted, w, h, &mut ChaCha8Rng::seed_from_u64(seed))?;
    image_from(w, h, noisy)
}

/// Resample a pinhole render to other pinhole intrinsics (same camera centre and axes), e.g.
/// the pinhole image a lens's photo undistorts to. Pixels outside the render are an error.
pub fn reproject_pinhole(
    render: &RgbImage,
    render_k: &Intrinsics,
    target: &Intrinsics,
) -> Result<RgbImage> {
    let lens = Lens::new(*target, DistCoeffs::ZERO)?;
    simulate_photo(render, render_k, &lens, &SensorEffects::default(), 0)
}

/// Resample a pinhole image taken with `from` to the pinhole camera `to` (same centre and
/// axes; any size, focal length and principal point), bilinear; pixels whose ray the image
/// does not show are black. This is how a photo is shown to a network as the camera it was
/// trained with saw the world: the same field of view per pixel, so the same disparity.
pub fn reframe(image: &RgbImage, from: &Intrinsics, to: &Intrinsics) -> Result<RgbImage> {
    check_size("the camera to reframe from", from, image, "the image")?;
    let map = WarpMap::undistort(&Lens::new(*from, DistCoeffs::ZERO)?, to)?;
    image_from(to.width, to.height, warp_rgb8(&map, image.as_raw())?)
}

/// The stereo baseline in a calibration file, metres: `baseline_m` at the top level, or
/// `rig.baseline_m` as in a parallax pair label; `None` when the file gives none.
pub fn baseline_from_calibration_file(path: &Path) -> Result<Option<f64>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let root: serde_json::Value = serde_json::from_slice(&bytes).map_err(|e| Error::Json {
        path: path.to_path_buf(),
        message: format!("not valid JSON: {e}"),
    })?;
    let Some(value) = root
        .get("baseline_m")
        .or_else(|| root.pointer("/rig/baseline_m"))
    else {
        return Ok(None);
    };
    match value.as_f64() {
        Some(b) if b.is_finite() && b > 0.0 => Ok(Some(b)),
        _ => Err(Error::Json {
            path: path.to_path_buf(),
            message: format!("\"baseline_m\" {value}: expected a distance in metres > 0"),
        }),
    }
}

/// The mean absolute difference of two same-size RGB images, in 8-bit levels.
pub fn mean_abs_difference(a: &RgbImage, b: &RgbImage) -> Result<f64> {
    if a.dimensions() != b.dimensions() {
        return Err(Error::InvalidArgument(format!(
            "cannot compare a {}×{} with a {}×{} image",
            a.width(),
            a.height(),
            b.width(),
            b.height()
        )));
    }
    let sum: u64 = a
        .as_raw()
        .iter()
        .zip(b.as_raw())
        .map(|(x, y)| u64::from(x.abs_diff(*y)))
        .sum();
    Ok(sum as f64 / a.as_raw().len().max(1) as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use image::Rgb;

    fn solid(width: u32, height: u32, colour: [u8; 3]) -> RgbImage {
        RgbImage::from_pixel(width, height, Rgb(colour))
    }

    /// 3×2 image with pixel value 10·x + y + 1 in channel 0 (x, y tracked exactly).
    fn three_by_two() -> RgbImage {
        RgbImage::from_fn(3, 2, |x, y| Rgb([(10 * x + y + 1) as u8, 0, 0]))
    }

    fn channel0(img: &RgbImage) -> Vec<u8> {
        img.pixels().map(|p| p.0[0]).collect()
    }

    #[test]
    fn rotations_of_a_three_by_two_image() {
        // Original rows: [1, 11, 21] / [2, 12, 22].
        let img = three_by_two();
        assert_eq!(
            channel0(&rotate(&img, Rotation::None)),
            [1, 11, 21, 2, 12, 22]
        );
        // 90° clockwise: 2×3, top row is the left column read bottom to top.
        let r = rotate(&img, Rotation::Cw90);
        assert_eq!(r.dimensions(), (2, 3));
        assert_eq!(channel0(&r), [2, 1, 12, 11, 22, 21]);
        let r = rotate(&img, Rotation::Cw180);
        assert_eq!(channel0(&r), [22, 12, 2, 21, 11, 1]);
        let r = rotate(&img, Rotation::Cw270);
        assert_eq!(r.dimensions(), (2, 3));
        assert_eq!(channel0(&r), [21, 22, 11, 12, 1, 2]);
        assert_eq!(Rotation::from_degrees(-90).unwrap(), Rotation::Cw270);
        assert_eq!(Rotation::from_degrees(450).unwrap(), Rotation::Cw90);
        assert!(
            Rotation::from_degrees(45)
                .unwrap_err()
                .to_string()
                .contains("45")
        );
    }

    #[test]
    fn aspect_crop_sizes() {
        let a = |s: &str| Aspect::parse(s).unwrap();
        // 4000×3000 is already 4:3.
        assert_eq!(aspect_crop_rect(4000, 3000, a("4:3")), (0, 0, 4000, 3000));
        // 16:9 1920×1080 to 4:3: keep 1080 rows, 1440 columns, 240 cut on each side.
        assert_eq!(aspect_crop_rect(1920, 1080, a("4:3")), (240, 0, 1440, 1080));
        // Portrait 3000×4000 to 4:3: keep the width, 2250 rows, (4000 − 2250)/2 = 875 off the top.
        assert_eq!(aspect_crop_rect(3000, 4000, a("4:3")), (0, 875, 3000, 2250));
        // 5×5 to 4:3: 5·3/4 = 3.75 → 4 rows, odd margin: 0 above, 1 below.
        assert_eq!(aspect_crop_rect(5, 5, a("4:3")), (0, 0, 5, 4));
        // 7×2 to 1:1 → 2×2 at x0 = 2 (5 cut: 2 left, 3 right).
        assert_eq!(aspect_crop_rect(7, 2, a("1:1")), (2, 0, 2, 2));
        let img = RgbImage::from_fn(7, 2, |x, y| Rgb([(10 * x + y) as u8, 0, 0]));
        assert_eq!(channel0(&crop_to_aspect(&img, a("1:1"))), [20, 30, 21, 31]);
        for bad in ["4x3", "0:3", "4:", "-4:3", "a:b"] {
            assert!(Aspect::parse(bad).unwrap_err().to_string().contains(bad));
        }
    }

    #[test]
    fn parse_k_and_dist() {
        let k = PinholeK::parse("100, 110,49.5,39.5").unwrap();
        assert_eq!((k.fx, k.fy, k.cx, k.cy), (100.0, 110.0, 49.5, 39.5));
        for bad in ["100,110,49.5", "0,1,2,3", "a,b,c,d", "1,1,1,inf"] {
            assert!(
                PinholeK::parse(bad).unwrap_err().to_string().contains(bad),
                "{bad}"
            );
        }
        let d = parse_dist("-0.2,0.03,0.0004,-0.0002").unwrap();
        assert_eq!(d.to_opencv(), [-0.2, 0.03, 0.0004, -0.0002, 0.0]);
        assert_eq!(parse_dist("1,2,3,4,5").unwrap().k3, 5.0);
        let e = parse_dist("1,2,3").unwrap_err().to_string();
        assert!(e.contains("got 3"), "{e}");
        assert!(parse_dist("1,2,x,4").is_err());
    }

    #[test]
    fn folding_lens_is_rejected_with_its_coefficients() {
        // k1 = −1 folds at r = 1/√3 ≈ 0.577 (distorted 0.385); a 100 px wide image with fx 50
        // reaches a normalised distorted radius of 1.
        let source = LensSource::Calibrated {
            k: PinholeK::parse("50,50,49.5,49.5").unwrap(),
            dist: parse_dist("-1,0,0,0").unwrap(),
            size: None,
        };
        let e = PhotoSteps {
            undistort: Some(source),
            ..PhotoSteps::default()
        }
        .apply(&solid(100, 100, [9, 9, 9]))
        .unwrap_err()
        .to_string();
        assert!(e.contains("fold") && e.contains("-1.0"), "{e}");
    }

    #[test]
    fn calibrated_k_is_rescaled_only_for_the_same_aspect() {
        let source = LensSource::Calibrated {
            k: PinholeK {
                fx: 800.0,
                fy: 800.0,
                cx: 399.5,
                cy: 299.5,
            },
            dist: DistCoeffs::ZERO,
            size: Some((800, 600)),
        };
        let k = *source.lens(400, 300).unwrap().intrinsics();
        // Half size: f halves, c' = (c + 0.5)/2 − 0.5 keeps pixel centres.
        assert_eq!((k.fx, k.fy, k.cx, k.cy), (400.0, 400.0, 199.5, 149.5));
        let e = source.lens(400, 400).unwrap_err().to_string();
        assert!(e.contains("800×600") && e.contains("400×400"), "{e}");
    }

    #[test]
    fn calibration_file_top_level_or_label_camera() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.json");
        std::fs::write(
            &p,
            r#"{"K": [[500, 0, 319.5], [0, 490, 239.5], [0, 0, 1]],
                "dist_coeffs": [-0.1, 0.02, 0, 0, 0], "image_size": {"width": 640, "height": 480}}"#,
        )
        .unwrap();
        let LensSource::Calibrated { k, dist, size } =
            LensSource::from_calibration_file(&p).unwrap()
        else {
            panic!("calibrated expected")
        };
        assert_eq!((k.fx, k.fy, k.cx, k.cy), (500.0, 490.0, 319.5, 239.5));
        assert_eq!((dist.k1, dist.k2, size), (-0.1, 0.02, Some((640, 480))));
        std::fs::write(
            &p,
            r#"{"schema": "parallax.pair/1", "cameras": [{"K": [100, 0, 50, 0, 100, 40, 0, 0, 1],
                "dist_coeffs": [0, 0, 0, 0]}]}"#,
        )
        .unwrap();
        let LensSource::Calibrated { k, size, .. } = LensSource::from_calibration_file(&p).unwrap()
        else {
            panic!("calibrated expected")
        };
        assert_eq!((k.fx, k.cy, size), (100.0, 40.0, None));
        for (text, needle) in [
            ("{}", "no \"K\""),
            (r#"{"K": [1, 2, 3]}"#, "expected [[fx"),
            (r#"{"K": [[1,0,0],[0,1,0],[0,0,1]]}"#, "dist_coeffs"),
            (
                r#"{"K": [[1,0,0],[0,1,0],[0,0,1]], "dist_coeffs": [1, 2]}"#,
                "expected [k1",
            ),
            ("not json", "not valid JSON"),
        ] {
            std::fs::write(&p, text).unwrap();
            let e = LensSource::from_calibration_file(&p)
                .unwrap_err()
                .to_string();
            assert!(e.contains("cal.json") && e.contains(needle), "{text}: {e}");
        }
    }

    #[test]
    fn baseline_from_the_top_level_or_a_pair_labels_rig() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("cal.json");
        for (text, wanted) in [
            (r#"{"baseline_m": 0.5}"#, Some(0.5)),
            (
                r#"{"rig": {"kind": "parallel", "baseline_m": 1.07}}"#,
                Some(1.07),
            ),
            (r#"{"K": [1, 0, 0, 0, 1, 0, 0, 0, 1]}"#, None),
        ] {
            std::fs::write(&p, text).unwrap();
            assert_eq!(
                baseline_from_calibration_file(&p).unwrap(),
                wanted,
                "{text}"
            );
        }
        for bad in [r#"{"baseline_m": 0}"#, r#"{"rig": {"baseline_m": "1 m"}}"#] {
            std::fs::write(&p, bad).unwrap();
            let e = baseline_from_calibration_file(&p).unwrap_err().to_string();
            assert!(e.contains("cal.json") && e.contains("baseline_m"), "{e}");
        }
    }

    #[test]
    fn reframing_moves_a_point_to_where_the_other_camera_sees_it() {
        // A 2×2 white block around pixel (30, 20) of a 64×48 image, camera f = 40, c = (31.5, 23.5).
        let from = Intrinsics {
            width: 64,
            height: 48,
            fx: 40.0,
            fy: 40.0,
            cx: 31.5,
            cy: 23.5,
        };
        let img = RgbImage::from_fn(64, 48, |x, y| {
            let on = (29..=30).contains(&x) && (19..=20).contains(&y);
            Rgb([if on { 255 } else { 0 }; 3])
        });
        // Twice the focal length, the same image size: the ray through (29.5, 19.5) lands at
        // c + 2·(p − c) = (27.5, 15.5), and the image shows only its middle half.
        let to = Intrinsics {
            fx: 80.0,
            fy: 80.0,
            ..from
        };
        let out = reframe(&img, &from, &to).unwrap();
        let (mut sx, mut sy, mut sum) = (0.0, 0.0, 0.0);
        for (x, y, p) in out.enumerate_pixels() {
            let w = f64::from(p.0[0]);
            (sx, sy, sum) = (sx + w * f64::from(x), sy + w * f64::from(y), sum + w);
        }
        assert!((sx / sum - 27.5).abs() < 0.05 && (sy / sum - 15.5).abs() < 0.05);
        // Half the focal length shows rays the image does not hold: black, not an error.
        let wide = reframe(
            &solid(64, 48, [200; 3]),
            &from,
            &Intrinsics {
                fx: 20.0,
                fy: 20.0,
                ..from
            },
        )
        .unwrap();
        assert_eq!(wide.get_pixel(0, 0).0, [0; 3]);
        assert_eq!(wide.get_pixel(32, 24).0, [200; 3]);
        assert!(
            reframe(&solid(10, 10, [0; 3]), &from, &to)
                .unwrap_err()
                .to_string()
                .contains("10×10")
        );
    }

    #[test]
    fn steps_run_in_order_undistort_rotate_crop_resize() {
        // A pinhole "lens" undistorts to the same image, so the result is rotate → crop →
        // resize of the input: 8×4 with value 10·x + y, rotated 90° → 4×8, 1:1 crop → rows
        // 2..6, resize 2×2 samples the centres of 2×2 blocks.
        let img = RgbImage::from_fn(8, 4, |x, y| Rgb([(10 * x + y) as u8; 3]));
        let steps = PhotoSteps {
            undistort: Some(LensSource::Preset("pinhole".into())),
            view1_undistort: None,
            rotate: Rotation::Cw90,
            crop_aspect: Some(Aspect::parse("1:1").unwrap()),
            resize: Some((2, 2)),
        };
        let out = steps.apply(&img).unwrap();
        let rotated = rotate(&img, Rotation::Cw90);
        // rotated(x, y) = img(y, 3 − x); crop keeps rotated rows 2..6.
        let expect = |x: u32, y: u32| -> u8 {
            let vals: Vec<f32> = [(0, 0), (1, 0), (0, 1), (1, 1)]
                .iter()
                .map(|(dx, dy)| rotated.get_pixel(2 * x + dx, 2 + 2 * y + dy).0[0] as f32)
                .collect();
            (vals.iter().sum::<f32>() / 4.0).round() as u8
        };
        assert_eq!(
            channel0(&out),
            [expect(0, 0), expect(1, 0), expect(0, 1), expect(1, 1)]
        );
        // By hand: rotated(x, y) = 10·y + 3 − x; block (0, 0) holds 23, 22, 33, 32 → 27.5 → 28.
        assert_eq!(channel0(&out), [28, 26, 48, 46]);
        assert!(PhotoSteps::default().is_identity());
        // K of the result: pinhole preset at 8×4 is fx = fy = 6.4, c = (3.5, 1.5); rotated:
        // 4×8, c = (4 − 1 − 1.5, 3.5) = (1.5, 3.5); crop rows 2..6: c = (1.5, 1.5); resize to
        // 2×2: f = 3.2, c = (1.5 + 0.5)/2 − 0.5 = 0.5.
        let k = steps.output_intrinsics(8, 4).unwrap().unwrap();
        assert_eq!(
            (k.width, k.height, k.fx, k.fy, k.cx, k.cy),
            (2, 2, 3.2, 3.2, 0.5, 0.5)
        );
        assert!(
            PhotoSteps::default()
                .output_intrinsics(8, 4)
                .unwrap()
                .is_none()
        );
    }

    #[test]
    fn rotated_intrinsics_project_points_where_the_rotated_image_shows_them() {
        // A single bright pixel at (u, v) = (6, 1) of a 9×5 image: after each rotation the
        // output K, applied to the same ray, must land on the pixel's new position.
        let source = LensSource::Calibrated {
            k: PinholeK {
                fx: 7.0,
                fy: 5.0,
                cx: 3.7,
                cy: 2.2,
            },
            dist: DistCoeffs::ZERO,
            size: None,
        };
        let mut img = solid(9, 5, [0, 0, 0]);
        img.put_pixel(6, 1, Rgb([255, 255, 255]));
        let ray = ((6.0 - 3.7) / 7.0, (1.0 - 2.2) / 5.0);
        for degrees in [0, 90, 180, 270] {
            let steps = PhotoSteps {
                undistort: Some(source.clone()),
                rotate: Rotation::from_degrees(degrees).unwrap(),
                ..PhotoSteps::default()
            };
            let out = steps.apply(&img).unwrap();
            let k = steps.output_intrinsics(9, 5).unwrap().unwrap();
            assert_eq!((k.width, k.height), out.dimensions());
            let (x, y) = out
                .enumerate_pixels()
                .max_by_key(|(_, _, p)| p.0[0])
                .map(|(x, y, _)| (f64::from(x), f64::from(y)))
                .unwrap();
            // The rotated camera's axes: 90° → (x', y') = (−y, x), 180° → (−x, −y), 270° → (y, −x).
            let (rx, ry) = match degrees {
                0 => ray,
                90 => (-ray.1, ray.0),
                180 => (-ray.0, -ray.1),
                _ => (ray.1, -ray.0),
            };
            let (u, v) = (k.fx * rx + k.cx, k.fy * ry + k.cy);
            assert!(
                (u - x).abs() < 1e-9 && (v - y).abs() < 1e-9,
                "{degrees}°: ({u}, {v}) vs ({x}, {y})"
            );
        }
    }

    #[test]
    fn undistort_recovers_the_pinhole_image_of_a_simulated_drone_photo() {
        // A smooth wide render, the drone lens at 80×60 and its pinhole image at the same K.
        let lens = lens_preset("drone-wide").unwrap().lens(80, 60).unwrap();
        let render_k = lens.render_intrinsics(1.0).unwrap();
        let render = RgbImage::from_fn(render_k.width, render_k.height, |x, y| {
            let (u, v) = (f64::from(x) * 0.11, f64::from(y) * 0.13);
            Rgb([
                (128.0 + 100.0 * u.sin()) as u8,
                (128.0 + 100.0 * v.cos()) as u8,
                (f64::from(x + y) * 0.5) as u8,
            ])
        });
        let photo =
            simulate_photo(&render, &render_k, &lens, &SensorEffects::default(), 1).unwrap();
        assert_eq!(photo.dimensions(), (80, 60));
        let pinhole = reproject_pinhole(&render, &render_k, lens.intrinsics()).unwrap();
        let steps = PhotoSteps {
            undistort: Some(LensSource::Preset("drone-wide".into())),
            ..PhotoSteps::default()
        };
        let back = steps.apply(&photo).unwrap();
        let err = mean_abs_difference(&back, &pinhole).unwrap();
        eprintln!("noise-free drone photo undistorted: mean abs error {err:.3} levels");
        // Measured 0.18 levels: two bilinear resamplings of a smooth image.
        assert!(err < 0.5, "mean abs error {err}");
        // Without undistorting, the photo is far from the pinhole image.
        let raw = mean_abs_difference(&photo, &pinhole).unwrap();
        assert!(raw > 5.0 * err, "distorted {raw} vs undistorted {err}");
    }

    #[test]
    fn mismatched_pair_and_corrupt_photo_errors_name_files() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b, c) = (
            dir.path().join("left.png"),
            dir.path().join("right.png"),
            dir.path().join("broken.jpg"),
        );
        solid(8, 6, [1, 2, 3]).save(&a).unwrap();
        solid(6, 8, [1, 2, 3]).save(&b).unwrap();
        std::fs::write(&c, b"\xff\xd8\xff garbage").unwrap();
        let e = PhotoSteps::default()
            .load_pair(&a, &b)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("right.png") && e.contains("left.png") && e.contains("6×8"),
            "{e}"
        );
        let e = PhotoSteps::default().load(&c).unwrap_err().to_string();
        assert!(e.contains("broken.jpg") && e.contains("decode"), "{e}");
        let [l, r] = PhotoSteps {
            rotate: Rotation::Cw90,
            ..PhotoSteps::default()
        }
        .load_pair(&a, &a)
        .unwrap();
        assert_eq!((l.dimensions(), r.dimensions()), ((6, 8), (6, 8)));
    }
}

#[cfg(test)]
mod per_camera_tests {
    use super::*;

    /// A smooth pattern of the world seen by a camera whose principal point is `cx`: the same
    /// rays land `cx − 31.5` px further right than in a centred camera.
    fn view(cx: f64) -> RgbImage {
        RgbImage::from_fn(64, 48, |u, v| {
            let x = f64::from(u) - (cx - 31.5);
            let g = 128.0 + 60.0 * (x / 5.0).sin() + 40.0 * (f64::from(v) / 7.0).cos();
            image::Rgb([g as u8, (255.0 - g) as u8, 90])
        })
    }

    fn calibration(dir: &Path, name: &str, cx: [f64; 2]) -> std::path::PathBuf {
        let camera = |cx: f64| {
            serde_json::json!({"K": [[60.0, 0.0, cx], [0.0, 60.0, 23.5], [0.0, 0.0, 1.0]],
                               "dist_coeffs": [0, 0, 0, 0, 0]})
        };
        let path = dir.join(name);
        let doc = serde_json::json!({"cameras": [camera(cx[0]), camera(cx[1])], "baseline_m": 0.2});
        std::fs::write(&path, doc.to_string()).unwrap();
        path
    }

    /// Two cameras whose principal points differ by 6 px: view 1 is undistorted into camera
    /// 2's camera, so it matches the view a camera-2-like camera 1 takes (the same rays in the
    /// same pixels) within a level away from the border the shift uncovers; with one lens for
    /// both it stays 6 px off.
    #[test]
    fn view_1_is_brought_into_camera_2s_camera() {
        let dir = tempfile::tempdir().unwrap();
        let (first, second) = (dir.path().join("1.png"), dir.path().join("2.png"));
        view(37.5).save(&first).unwrap();
        view(31.5).save(&second).unwrap();
        let both = calibration(dir.path(), "rig.json", [37.5, 31.5]);
        let (two, one) = LensSource::pair_from_calibration_file(&both).unwrap();
        assert!(one.is_some());
        let steps = PhotoSteps {
            undistort: Some(two.clone()),
            view1_undistort: one,
            ..PhotoSteps::default()
        };
        let shared = PhotoSteps {
            undistort: Some(two),
            ..PhotoSteps::default()
        };
        let want = view(31.5);
        let worst = |img: &RgbImage| {
            let mut worst = 0i32;
            for v in 0..48 {
                for u in 8..56 {
                    for c in 0..3 {
                        let d =
                            i32::from(img.get_pixel(u, v)[c]) - i32::from(want.get_pixel(u, v)[c]);
                        worst = worst.max(d.abs());
                    }
                }
            }
            worst
        };
        let [a, b] = steps.load_pair(&first, &second).unwrap();
        assert_eq!(b, want, "view 2 keeps its camera");
        assert!(worst(&a) <= 1, "view 1 off by {} levels", worst(&a));
        let [a_shared, _] = shared.load_pair(&first, &second).unwrap();
        assert!(
            worst(&a_shared) > 40,
            "one lens for both: {}",
            worst(&a_shared)
        );

        // Equal cameras, a top-level K: one lens for both views, as before.
        let equal = calibration(dir.path(), "equal.json", [31.5, 31.5]);
        assert!(
            LensSource::pair_from_calibration_file(&equal)
                .unwrap()
                .1
                .is_none()
        );
        let top = dir.path().join("top.json");
        std::fs::write(
            &top,
            r#"{"K": [[60, 0, 31.5], [0, 60, 23.5], [0, 0, 1]], "dist_coeffs": [0, 0, 0, 0]}"#,
        )
        .unwrap();
        assert!(
            LensSource::pair_from_calibration_file(&top)
                .unwrap()
                .1
                .is_none()
        );
        // A broken second camera is named.
        let broken = dir.path().join("broken.json");
        std::fs::write(
            &broken,
            r#"{"cameras": [{"K": [[60, 0, 31.5], [0, 60, 23.5], [0, 0, 1]], "dist_coeffs": [0, 0, 0, 0]},
                            {"K": [[0, 0, 31.5], [0, 60, 23.5], [0, 0, 1]], "dist_coeffs": [0, 0, 0, 0]}]}"#,
        )
        .unwrap();
        let e = LensSource::pair_from_calibration_file(&broken)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("broken.json") && e.contains("cameras[1].K"),
            "{e}"
        );
    }
}
