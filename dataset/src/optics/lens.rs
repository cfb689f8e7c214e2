//! The Brown–Conrady lens model exactly as OpenCV's `projectPoints` / `undistortPoints` use it,
//! and image warps between pinhole renders and distorted images.
//!
//! On normalised camera coordinates (x, y) = (X/Z, Y/Z), with r² = x² + y²:
//!
//! ```text
//! x' = x·(1 + k1·r² + k2·r⁴ + k3·r⁶) + 2·p1·x·y + p2·(r² + 2·x²)
//! y' = y·(1 + k1·r² + k2·r⁴ + k3·r⁶) + p1·(r² + 2·y²) + 2·p2·x·y
//! u  = fx·x' + cx,   v = fy·y' + cy
//! ```
//!
//! Pixel (0,0)'s centre is at (0,0) (as in [`scenes::camera`]). `dist_coeffs` are in OpenCV's
//! order `[k1, k2, p1, p2, k3]`.
//!
//! **Rendering through a lens** (see `docs/lens-and-sensor.md`): [`Lens::render_intrinsics`]
//! gives a pinhole camera (same centre and orientation) whose image contains the undistorted
//! ray of every pixel of the distorted image; render that, then [`WarpMap::distort`] +
//! [`warp_rgb8`] / [`warp_depth`] / [`warp_ids`] produce the distorted frame. For each output
//! pixel centre the map undistorts the pixel to its normalised ray and projects the ray with
//! the render's pinhole K: a 3D point projected with `projectPoints(K, dist_coeffs)` therefore
//! lands where the render shows it. Colour is sampled bilinearly; depth and ids with the nearest
//! sample, never blended. [`WarpMap::undistort`] is the inverse (real photo → pinhole image).
//!
//! **Validity**: a polynomial lens model folds back on itself far enough from the centre (for
//! k1 < 0 the distorted radius eventually decreases). [`Lens::new`] finds the first radius where
//! the mapping stops being locally invertible (Jacobian determinant ≤ 0) and rejects the lens
//! when any pixel of its image would need a ray beyond it: such coefficients do not describe a
//! real lens over that image, and warping with them produces mirrored garbage.

use glam::{DVec2, DVec3};
use scenes::Intrinsics;

use crate::error::{Error, Result};

/// Brown–Conrady distortion coefficients (OpenCV's 5-coefficient model).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DistCoeffs {
    /// Radial r² coefficient.
    pub k1: f64,
    /// Radial r⁴ coefficient.
    pub k2: f64,
    /// First tangential coefficient.
    pub p1: f64,
    /// Second tangential coefficient.
    pub p2: f64,
    /// Radial r⁶ coefficient.
    pub k3: f64,
}

impl DistCoeffs {
    /// No distortion (a pinhole camera).
    pub const ZERO: Self = Self {
        k1: 0.0,
        k2: 0.0,
        p1: 0.0,
        p2: 0.0,
        k3: 0.0,
    };

    /// From OpenCV's array: 4 values `[k1, k2, p1, p2]` or 5 `[k1, k2, p1, p2, k3]`. Longer
    /// OpenCV models (rational, thin prism, tilt: 8, 12 or 14 values) are rejected unless the
    /// extra terms are all zero.
    pub fn from_opencv(values: &[f64]) -> Result<Self> {
        let extra_nonzero = values.iter().skip(5).any(|v| *v != 0.0);
        if values.len() < 4 || !matches!(values.len(), 4 | 5 | 8 | 12 | 14) || extra_nonzero {
            return Err(Error::InvalidArgument(format!(
                "dist_coeffs {values:?}: expected [k1, k2, p1, p2] or [k1, k2, p1, p2, k3] \
                 (OpenCV's rational/thin-prism/tilt terms are not supported)"
            )));
        }
        let d = Self {
            k1: values[0],
            k2: values[1],
            p1: values[2],
            p2: values[3],
            k3: values.get(4).copied().unwrap_or(0.0),
        };
        d.check_finite()?;
        Ok(d)
    }

    /// OpenCV's array `[k1, k2, p1, p2, k3]`, as written to labels.
    pub fn to_opencv(&self) -> [f64; 5] {
        [self.k1, self.k2, self.p1, self.p2, self.k3]
    }

    /// Whether every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.to_opencv().iter().all(|v| *v == 0.0)
    }

    fn check_finite(&self) -> Result<()> {
        if self.to_opencv().iter().all(|v| v.is_finite()) {
            Ok(())
        } else {
            Err(Error::InvalidArgument(format!(
                "dist_coeffs {:?} must be finite numbers",
                self.to_opencv()
            )))
        }
    }
}

/// Apply the distortion to a normalised point (the formula in the module docs).
pub fn distort_normalized(p: DVec2, d: &DistCoeffs) -> DVec2 {
    let (x, y) = (p.x, p.y);
    let r2 = x * x + y * y;
    let radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    DVec2::new(
        x * radial + 2.0 * d.p1 * x * y + d.p2 * (r2 + 2.0 * x * x),
        y * radial + d.p1 * (r2 + 2.0 * y * y) + 2.0 * d.p2 * x * y,
    )
}

/// Jacobian of [`distort_normalized`] as rows `[[∂x'/∂x, ∂x'/∂y], [∂y'/∂x, ∂y'/∂y]]`.
fn jacobian(p: DVec2, d: &DistCoeffs) -> [[f64; 2]; 2] {
    let (x, y) = (p.x, p.y);
    let r2 = x * x + y * y;
    let radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
    let d_radial = d.k1 + r2 * (2.0 * d.k2 + 3.0 * r2 * d.k3); // ∂radial/∂(r²)
    let cross = 2.0 * x * y * d_radial + 2.0 * d.p1 * x + 2.0 * d.p2 * y;
    [
        [
            radial + 2.0 * x * x * d_radial + 2.0 * d.p1 * y + 6.0 * d.p2 * x,
            cross,
        ],
        [
            cross,
            radial + 2.0 * y * y * d_radial + 6.0 * d.p1 * y + 2.0 * d.p2 * x,
        ],
    ]
}

/// Determinant of the distortion's Jacobian: > 0 where the lens is locally invertible and
/// keeps orientation.
pub fn jacobian_determinant(p: DVec2, d: &DistCoeffs) -> f64 {
    let j = jacobian(p, d);
    j[0][0] * j[1][1] - j[0][1] * j[1][0]
}

/// Undistorted radius beyond which this module never looks (≈ 87° off axis): a pinhole render
/// cannot show rays that far out anyway.
pub const MAX_UNDISTORTED_RADIUS: f64 = 20.0;

/// Invert [`distort_normalized`]: the normalised point whose distortion is `pd`, on the branch
/// connected to the image centre. Like OpenCV's `undistortPoints`, it starts from `pd` and
/// iterates the fixed point x ← (x_d − tangential(x)) / radial(x); unlike OpenCV it then
/// refines with Newton's method to machine precision and, if that fails or lands beyond a fold,
/// follows the ray from the centre in small steps. Fails when no such point exists (the lens
/// folds back before reaching `pd`).
pub fn undistort_normalized(pd: DVec2, d: &DistCoeffs) -> Result<DVec2> {
    undistort_within(pd, d, MAX_UNDISTORTED_RADIUS, false).ok_or_else(|| {
        Error::InvalidArgument(format!(
            "cannot undistort normalised point ({}, {}) with dist_coeffs {:?}: the lens model folds back \
             (or exceeds {MAX_UNDISTORTED_RADIUS} normalised units) before reaching it",
            pd.x,
            pd.y,
            d.to_opencv()
        ))
    })
}

/// Project a camera-frame point (OpenCV axes, metres) to distorted pixels exactly as OpenCV's
/// `projectPoints` with zero rvec/tvec does; `None` when the point is not in front of the camera.
/// No validity check: beyond a lens's fold this returns OpenCV's (meaningless) value too — use
/// [`Lens::project`] for a checked projection.
pub fn project_point(p_cam: DVec3, k: &Intrinsics, d: &DistCoeffs) -> Option<DVec2> {
    if p_cam.z <= 0.0 {
        return None;
    }
    let pd = distort_normalized(DVec2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z), d);
    Some(DVec2::new(k.fx * pd.x + k.cx, k.fy * pd.y + k.cy))
}

fn newton(target: DVec2, mut x: DVec2, d: &DistCoeffs) -> Option<DVec2> {
    let tolerance = 1e-15 * (1.0 + target.length());
    for _ in 0..40 {
        let f = distort_normalized(x, d) - target;
        if f.length() <= tolerance {
            return Some(x);
        }
        let j = jacobian(x, d);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if !(det.is_finite() && det.abs() > 1e-300) {
            return None;
        }
        let step = DVec2::new(
            j[1][1] * f.x - j[0][1] * f.y,
            -j[1][0] * f.x + j[0][0] * f.y,
        ) / det;
        x -= step;
        if !x.is_finite() || x.length() > 1e3 {
            return None;
        }
        if step.length() <= 1e-16 * (1.0 + x.length()) {
            break;
        }
    }
    // Floating-point stagnation a hair above the tolerance is still a converged solution.
    let residual = (distort_normalized(x, d) - target).length();
    (residual <= 1e-12 * (1.0 + target.length())).then_some(x)
}

/// Whether `x` is inside `r_limit` and the Jacobian stays positive along the segment from the
/// centre to it. `fold_free_disc`: the caller knows the Jacobian is positive everywhere inside
/// `r_limit` (a [`Lens`]'s fold radius), so the segment needs no sampling.
fn on_first_branch(x: DVec2, d: &DistCoeffs, r_limit: f64, fold_free_disc: bool) -> bool {
    x.length() < r_limit
        && (fold_free_disc
            || (1..=32).all(|i| jacobian_determinant(x * (f64::from(i) / 32.0), d) > 0.0))
}

/// Undistort on the central branch, never beyond radius `r_limit` (see [`on_first_branch`]).
fn undistort_within(
    pd: DVec2,
    d: &DistCoeffs,
    r_limit: f64,
    fold_free_disc: bool,
) -> Option<DVec2> {
    if !pd.is_finite() {
        return None;
    }
    // OpenCV's initial guess and fixed-point iteration (its default is 5 iterations).
    let mut x = pd;
    for _ in 0..5 {
        let r2 = x.length_squared();
        let radial = 1.0 + r2 * (d.k1 + r2 * (d.k2 + r2 * d.k3));
        let dx = 2.0 * d.p1 * x.x * x.y + d.p2 * (r2 + 2.0 * x.x * x.x);
        let dy = d.p1 * (r2 + 2.0 * x.y * x.y) + 2.0 * d.p2 * x.x * x.y;
        let next = DVec2::new(pd.x - dx, pd.y - dy) / radial;
        if !next.is_finite() || next.length() > r_limit {
            break;
        }
        x = next;
    }
    if let Some(sol) = newton(pd, x, d).filter(|s| on_first_branch(*s, d, r_limit, fold_free_disc))
    {
        return Some(sol);
    }
    // Continuation from the centre: each step starts next to its solution, so Newton stays on
    // the branch connected to the origin.
    let steps = ((pd.length() / 0.02).ceil() as u32).clamp(1, 4000);
    let mut x = DVec2::ZERO;
    for s in 1..=steps {
        let target = pd * (f64::from(s) / f64::from(steps));
        x = newton(target, x, d)?;
        if x.length() >= r_limit || jacobian_determinant(x, d) <= 0.0 {
            return None;
        }
    }
    // A step may still have jumped across a fold onto an outer branch: check the whole ray.
    on_first_branch(x, d, r_limit, fold_free_disc).then_some(x)
}

/// Smallest undistorted radius, over all directions, where the Jacobian determinant first
/// reaches 0 (or [`MAX_UNDISTORTED_RADIUS`] if it never does).
fn fold_radius(d: &DistCoeffs) -> f64 {
    const DIRECTIONS: u32 = 720;
    let mut fold = MAX_UNDISTORTED_RADIUS;
    for a in 0..DIRECTIONS {
        let dir = DVec2::from_angle(std::f64::consts::TAU * f64::from(a) / f64::from(DIRECTIONS));
        let mut r_prev = 0.0;
        let mut r = 0.0;
        while r < fold {
            // Fine steps near the centre, geometric steps further out.
            r = (r + 0.002 * r.max(1.0)).min(fold);
            if jacobian_determinant(dir * r, d) <= 0.0 {
                // Bisect the sign change for a tight bound.
                let (mut lo, mut hi) = (r_prev, r);
                for _ in 0..50 {
                    let mid = 0.5 * (lo + hi);
                    if jacobian_determinant(dir * mid, d) > 0.0 {
                        lo = mid
                    } else {
                        hi = mid
                    }
                }
                fold = fold.min(lo);
                break;
            }
            r_prev = r;
        }
    }
    fold
}

/// A distorting camera: intrinsics (pixels, image size) plus Brown–Conrady coefficients,
/// checked to be a one-to-one mapping over its whole image.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lens {
    intrinsics: Intrinsics,
    dist: DistCoeffs,
    /// First fold radius (undistorted, normalised); rays at or beyond it are not modelled.
    fold_radius: f64,
    /// Undistorted normalised bounds of the image's pixel area: [x_min, x_max, y_min, y_max].
    ray_bounds: [f64; 4],
}

/// Largest side of the pinhole render [`Lens::render_intrinsics`] may ask for.
pub const MAX_RENDER_SIDE: u32 = 16384;

impl Lens {
    /// Check and build a lens. Errors name the coefficients and what is wrong: non-finite
    /// values, bad intrinsics, or a mapping that folds back inside the image.
    pub fn new(intrinsics: Intrinsics, dist: DistCoeffs) -> Result<Self> {
        check_intrinsics(&intrinsics, "lens")?;
        dist.check_finite()?;
        let fold = fold_radius(&dist);
        let mut bounds = [
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::INFINITY,
            f64::NEG_INFINITY,
        ];
        // The pixel area's outline, every half pixel: for a one-to-one mapping the extreme rays
        // of the whole image lie on the image of its outline.
        for px in outline(intrinsics.width, intrinsics.height) {
            let pd = DVec2::new(
                (px.x - intrinsics.cx) / intrinsics.fx,
                (px.y - intrinsics.cy) / intrinsics.fy,
            );
            let Some(x) = undistort_within(pd, &dist, fold, true) else {
                if fold >= MAX_UNDISTORTED_RADIUS {
                    return Err(Error::InvalidArgument(format!(
                        "the {}×{} image with fx {}, fy {} and dist_coeffs {:?} sees pixel ({:.1}, {:.1}) \
                         more than 87° off axis; use a longer focal length",
                        intrinsics.width,
                        intrinsics.height,
                        intrinsics.fx,
                        intrinsics.fy,
                        dist.to_opencv(),
                        px.x,
                        px.y
                    )));
                }
                return Err(Error::InvalidArgument(format!(
                    "dist_coeffs {:?} fold back inside the {}×{} image (pixel ({:.1}, {:.1}) has no ray before the \
                     fold at undistorted radius {fold:.4}): the mapping is not monotonic there; use smaller \
                     coefficients or a longer focal length",
                    dist.to_opencv(),
                    intrinsics.width,
                    intrinsics.height,
                    px.x,
                    px.y
                )));
            };
            bounds = [
                bounds[0].min(x.x),
                bounds[1].max(x.x),
                bounds[2].min(x.y),
                bounds[3].max(x.y),
            ];
        }
        Ok(Self {
            intrinsics,
            dist,
            fold_radius: fold,
            ray_bounds: bounds,
        })
    }

    /// The distorted image's intrinsics (K and size).
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// The distortion coefficients, exactly as given.
    pub fn dist(&self) -> &DistCoeffs {
        &self.dist
    }

    /// Undistorted normalised radius up to which the model is one-to-one.
    pub fn valid_radius(&self) -> f64 {
        self.fold_radius
    }

    /// OpenCV `projectPoints` of a camera-frame point; `None` when it is behind the camera or
    /// its ray is beyond the lens's fold (where OpenCV's value is meaningless).
    pub fn project(&self, p_cam: DVec3) -> Option<DVec2> {
        if p_cam.z <= 0.0
            || DVec2::new(p_cam.x / p_cam.z, p_cam.y / p_cam.z).length() >= self.fold_radius
        {
            return None;
        }
        project_point(p_cam, &self.intrinsics, &self.dist)
    }

    /// OpenCV `undistortPoints` of a distorted pixel: its normalised ray (x, y) = (X/Z, Y/Z).
    pub fn pixel_to_normalized(&self, px: DVec2) -> Result<DVec2> {
        let i = &self.intrinsics;
        let pd = DVec2::new((px.x - i.cx) / i.fx, (px.y - i.cy) / i.fy);
        undistort_within(pd, &self.dist, self.fold_radius, true).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "pixel ({}, {}) is beyond the fold of dist_coeffs {:?}",
                px.x,
                px.y,
                self.dist.to_opencv()
            ))
        })
    }

    /// The pinhole camera to render so that [`WarpMap::distort`] finds every ray of this lens's
    /// image inside the render, with one pixel to spare for bilinear sampling: focal lengths
    /// `scale`× the lens's (1 keeps the centre's sampling density; 2 supersamples), principal
    /// point and size fitted to the rays' extent (much larger than the image for barrel lenses,
    /// about the image plus the pad for pincushion lenses).
    pub fn render_intrinsics(&self, scale: f64) -> Result<Intrinsics> {
        if !(scale.is_finite() && scale > 0.0 && scale <= 8.0) {
            return Err(Error::InvalidArgument(format!(
                "render scale {scale} must be in (0, 8]"
            )));
        }
        const PAD: f64 = 1.0;
        let fx = self.intrinsics.fx * scale;
        let fy = self.intrinsics.fy * scale;
        let [x_min, x_max, y_min, y_max] = self.ray_bounds;
        let cx = (PAD - fx * x_min).ceil();
        let cy = (PAD - fy * y_min).ceil();
        let width = (fx * x_max + cx + PAD).ceil() + 1.0;
        let height = (fy * y_max + cy + PAD).ceil() + 1.0;
        let max = f64::from(MAX_RENDER_SIDE);
        if !(width <= max && height <= max) {
            return Err(Error::InvalidArgument(format!(
                "dist_coeffs {:?} on this {}×{} image see rays up to {:.1}° off axis: the pinhole render \
                 would need {width}×{height} pixels (limit {MAX_RENDER_SIDE}); use a milder lens or a smaller scale",
                self.dist.to_opencv(),
                self.intrinsics.width,
                self.intrinsics.height,
                x_min
                    .abs()
                    .max(x_max)
                    .hypot(y_min.abs().max(y_max))
                    .atan()
                    .to_degrees()
            )));
        }
        Ok(Intrinsics {
            width: width as u32,
            height: height as u32,
            fx,
            fy,
            cx,
            cy,
        })
    }
}

fn check_intrinsics(k: &Intrinsics, what: &str) -> Result<()> {
    let ok = k.width > 0
        && k.height > 0
        && k.width <= MAX_RENDER_SIDE
        && k.height <= MAX_RENDER_SIDE
        && k.fx.is_finite()
        && k.fy.is_finite()
        && k.fx > 0.0
        && k.fy > 0.0
        && k.cx.is_finite()
        && k.cy.is_finite();
    if ok {
        Ok(())
    } else {
        Err(Error::InvalidArgument(format!(
            "{what} intrinsics {k:?}: need a 1..={MAX_RENDER_SIDE} pixel image, positive finite focal lengths and a finite principal point"
        )))
    }
}

/// Points every half pixel along the outline of the pixel area [−½, W−½] × [−½, H−½].
fn outline(width: u32, height: u32) -> impl Iterator<Item = DVec2> {
    let (w, h) = (f64::from(width), f64::from(height));
    let along_x = (0..=2 * width).map(move |i| f64::from(i) / 2.0 - 0.5);
    let along_y = (0..=2 * height).map(move |j| f64::from(j) / 2.0 - 0.5);
    along_x
        .clone()
        .flat_map(move |x| [DVec2::new(x, -0.5), DVec2::new(x, h - 0.5)])
        .chain(along_y.flat_map(move |y| [DVec2::new(-0.5, y), DVec2::new(w - 0.5, y)]))
}

/// Per-output-pixel source coordinates for resampling one image into another.
#[derive(Debug, Clone, PartialEq)]
pub struct WarpMap {
    width: u32,
    height: u32,
    source_width: u32,
    source_height: u32,
    /// Source pixel coordinates per output pixel, row-major; NaN where no source pixel exists.
    coords: Vec<DVec2>,
}

impl WarpMap {
    /// Map from a pinhole render with intrinsics `render` (normally
    /// [`Lens::render_intrinsics`]; same camera centre and axes) to the lens's distorted image.
    /// Errors when the render does not contain some output pixel's ray.
    pub fn distort(lens: &Lens, render: &Intrinsics) -> Result<Self> {
        check_intrinsics(render, "render")?;
        let out = lens.intrinsics;
        let mut coords = Vec::with_capacity(out.width as usize * out.height as usize);
        for v in 0..out.height {
            for u in 0..out.width {
                let ray = lens.pixel_to_normalized(DVec2::new(f64::from(u), f64::from(v)))?;
                let s = DVec2::new(render.fx * ray.x + render.cx, render.fy * ray.y + render.cy);
                if !inside(s, render.width, render.height) {
                    return Err(Error::InvalidArgument(format!(
                        "the {}×{} pinhole render does not contain the ray of distorted pixel ({u}, {v}) \
                         (it falls at ({:.2}, {:.2})); render with Lens::render_intrinsics",
                        render.width, render.height, s.x, s.y
                    )));
                }
                coords.push(s);
            }
        }
        Ok(Self {
            width: out.width,
            height: out.height,
            source_width: render.width,
            source_height: render.height,
            coords,
        })
    }

    /// Map from the lens's distorted image (e.g. a real photo) to a pinhole image with
    /// intrinsics `pinhole` (OpenCV's `undistort` uses `pinhole = K` of the lens). Output pixels
    /// whose ray is outside the photo, or beyond the lens's fold, have no source.
    pub fn undistort(lens: &Lens, pinhole: &Intrinsics) -> Result<Self> {
        check_intrinsics(pinhole, "pinhole")?;
        let src = lens.intrinsics;
        let mut coords = Vec::with_capacity(pinhole.width as usize * pinhole.height as usize);
        for v in 0..pinhole.height {
            for u in 0..pinhole.width {
                let ray = DVec2::new(
                    (f64::from(u) - pinhole.cx) / pinhole.fx,
                    (f64::from(v) - pinhole.cy) / pinhole.fy,
                );
                let s = if ray.length() < lens.fold_radius {
                    let pd = distort_normalized(ray, &lens.dist);
                    DVec2::new(src.fx * pd.x + src.cx, src.fy * pd.y + src.cy)
                } else {
                    DVec2::NAN
                };
                coords.push(if inside(s, src.width, src.height) {
                    s
                } else {
                    DVec2::NAN
                });
            }
        }
        Ok(Self {
            width: pinhole.width,
            height: pinhole.height,
            source_width: src.width,
            source_height: src.height,
            coords,
        })
    }

    /// Output image width.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Output image height.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Expected source image size (width, height).
    pub fn source_size(&self) -> (u32, u32) {
        (self.source_width, self.source_height)
    }

    /// Source pixel coordinates sampled for output pixel (x, y), `None` outside the source.
    pub fn source_coords(&self, x: u32, y: u32) -> Option<DVec2> {
        if x >= self.width || y >= self.height {
            return None;
        }
        let s = self.coords[(y * self.width + x) as usize];
        s.is_finite().then_some(s)
    }

    /// Number of output pixels that have a source.
    pub fn covered(&self) -> usize {
        self.coords.iter().filter(|s| s.is_finite()).count()
    }

    fn check_source(&self, len: usize, channels: usize, what: &str) -> Result<()> {
        let want = self.source_width as usize * self.source_height as usize * channels;
        if len != want {
            return Err(Error::InvalidArgument(format!(
                "{what}: {len} values, but the warp expects a {}×{} source ({want} values)",
                self.source_width, self.source_height
            )));
        }
        Ok(())
    }

    /// Nearest source pixel index per output pixel.
    fn nearest_indices(&self) -> impl Iterator<Item = Option<usize>> + '_ {
        let (w, h) = (self.source_width, self.source_height);
        self.coords.iter().map(move |s| {
            s.is_finite().then(|| {
                let x = (s.x.round().max(0.0) as u32).min(w - 1);
                let y = (s.y.round().max(0.0) as u32).min(h - 1);
                (y * w + x) as usize
            })
        })
    }
}

fn inside(s: DVec2, width: u32, height: u32) -> bool {
    s.is_finite()
        && s.x >= -0.5
        && s.y >= -0.5
        && s.x <= f64::from(width) - 0.5
        && s.y <= f64::from(height) - 0.5
}

/// Resample an RGB8 image (row-major, 3 bytes per pixel) bilinearly through a warp map
/// (edge pixels clamped); output pixels without a source are black.
pub fn warp_rgb8(map: &WarpMap, source: &[u8]) -> Result<Vec<u8>> {
    map.check_source(source.len(), 3, "RGB8 source")?;
    let (w, h) = (map.source_width as usize, map.source_height as usize);
    let mut out = vec![0u8; map.width as usize * map.height as usize * 3];
    for (o, s) in out.chunks_exact_mut(3).zip(&map.coords) {
        if !s.is_finite() {
            continue;
        }
        let (x0, y0) = (s.x.floor(), s.y.floor());
        let (tx, ty) = (s.x - x0, s.y - y0);
        let clamp = |v: f64, n: usize| (v.max(0.0) as usize).min(n - 1);
        let (xa, xb) = (clamp(x0, w), clamp(x0 + 1.0, w));
        let (ya, yb) = (clamp(y0, h), clamp(y0 + 1.0, h));
        for c in 0..3 {
            let at = |x: usize, y: usize| f64::from(source[(y * w + x) * 3 + c]);
            let top = at(xa, ya) + (at(xb, ya) - at(xa, ya)) * tx;
            let bottom = at(xa, yb) + (at(xb, yb) - at(xa, yb)) * tx;
            o[c] = (top + (bottom - top) * ty).round().clamp(0.0, 255.0) as u8;
        }
    }
    Ok(out)
}

/// Resample a depth map (metres) with the nearest source pixel, never blending depths across
/// edges; output pixels without a source are +∞ (nothing hit). Planar depth and ray range are
/// both unchanged by the warp: it only moves pixels, the camera centre and axes stay the same.
pub fn warp_depth(map: &WarpMap, source: &[f32]) -> Result<Vec<f32>> {
    map.check_source(source.len(), 1, "depth source")?;
    Ok(map
        .nearest_indices()
        .map(|i| i.map_or(f32::INFINITY, |i| source[i]))
        .collect())
}

/// Resample an instance-id map with the nearest source pixel (ids are labels, never blended);
/// output pixels without a source are 0 (background).
pub fn warp_ids(map: &WarpMap, source: &[u16]) -> Result<Vec<u16>> {
    map.check_source(source.len(), 1, "id source")?;
    Ok(map
        .nearest_indices()
        .map(|i| i.map_or(0, |i| source[i]))
        .collect())
}

/// A named lens for renders and for undistorting photos. The values *resemble* the named kind
/// of camera; they are not measurements of any particular device.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LensPreset {
    /// Name used in recipes and on the command line.
    pub name: &'static str,
    /// One-line description.
    pub description: &'static str,
    /// Focal length in pixels divided by the image width (square pixels, centred principal point).
    pub fx_per_width: f64,
    /// Distortion coefficients.
    pub dist: DistCoeffs,
}

impl LensPreset {
    /// The preset's intrinsics at an image size: `fx = fy = fx_per_width·width`, centred.
    pub fn intrinsics(&self, width: u32, height: u32) -> Intrinsics {
        Intrinsics::centred(width, height, self.fx_per_width * f64::from(width))
    }

    /// The preset as a checked [`Lens`] at an image size.
    pub fn lens(&self, width: u32, height: u32) -> Result<Lens> {
        Lens::new(self.intrinsics(width, height), self.dist)
    }
}

/// Built-in lens presets (values resembling, not measured).
pub const LENS_PRESETS: [LensPreset; 4] = [
    LensPreset {
        name: "pinhole",
        description: "no distortion, ≈64° horizontal field of view",
        fx_per_width: 0.8,
        dist: DistCoeffs::ZERO,
    },
    LensPreset {
        name: "webcam",
        description: "mild barrel distortion resembling a webcam or phone main camera, ≈64° horizontal",
        fx_per_width: 0.8,
        dist: DistCoeffs {
            k1: -0.10,
            k2: 0.02,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        },
    },
    LensPreset {
        name: "drone-wide",
        description: "strong barrel distortion resembling a small drone's wide-angle camera, \
                      ≈98° horizontal / ≈119° diagonal at 4:3, with slight decentring",
        fx_per_width: 0.55,
        dist: DistCoeffs {
            k1: -0.20,
            k2: 0.03,
            p1: 0.0004,
            p2: -0.0002,
            k3: 0.0,
        },
    },
    LensPreset {
        name: "tele-pincushion",
        description: "mild pincushion distortion resembling a short telephoto lens, ≈37° horizontal",
        fx_per_width: 1.5,
        dist: DistCoeffs {
            k1: 0.12,
            k2: 0.0,
            p1: 0.0,
            p2: 0.0,
            k3: 0.0,
        },
    },
];

/// Look up a preset by name; the error lists the valid names.
pub fn lens_preset(name: &str) -> Result<&'static LensPreset> {
    LENS_PRESETS.iter().find(|p| p.name == name).ok_or_else(|| {
        let names: Vec<&str> = LENS_PRESETS.iter().map(|p| p.name).collect();
        Error::InvalidArgument(format!(
            "unknown lens preset {name:?}; known presets: {}",
            names.join(", ")
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn drone(width: u32, height: u32) -> Lens {
        lens_preset("drone-wide")
            .unwrap()
            .lens(width, height)
            .unwrap()
    }

    #[test]
    fn hand_computed_distortion_matches() {
        // x = 0.3, y = −0.2; k1 = −0.2, k2 = 0.05, p1 = 0.001, p2 = −0.002, k3 = 0.01.
        // r² = 0.09 + 0.04 = 0.13, r⁴ = 0.0169, r⁶ = 0.002197
        // radial = 1 − 0.2·0.13 + 0.05·0.0169 + 0.01·0.002197 = 0.97486697
        // x' = 0.3·0.97486697 + 2·0.001·0.3·(−0.2) + (−0.002)·(0.13 + 2·0.09)
        //    = 0.292460091 − 0.00012 − 0.00062 = 0.291720091
        // y' = −0.2·0.97486697 + 0.001·(0.13 + 2·0.04) + 2·(−0.002)·0.3·(−0.2)
        //    = −0.194973394 + 0.00021 + 0.00024 = −0.194523394
        // With fx = 500, fy = 480, cx = 320, cy = 240:
        // u = 500·0.291720091 + 320 = 465.8600455, v = 480·(−0.194523394) + 240 = 146.62877088
        let d = DistCoeffs {
            k1: -0.2,
            k2: 0.05,
            p1: 0.001,
            p2: -0.002,
            k3: 0.01,
        };
        let p = distort_normalized(DVec2::new(0.3, -0.2), &d);
        assert!(
            (p.x - 0.291720091).abs() < 1e-12 && (p.y + 0.194523394).abs() < 1e-12,
            "{p}"
        );
        let k = Intrinsics {
            width: 640,
            height: 480,
            fx: 500.0,
            fy: 480.0,
            cx: 320.0,
            cy: 240.0,
        };
        let px = project_point(DVec3::new(0.6, -0.4, 2.0), &k, &d).unwrap();
        assert!(
            (px.x - 465.8600455).abs() < 1e-9 && (px.y - 146.62877088).abs() < 1e-9,
            "{px}"
        );
        assert!(project_point(DVec3::new(0.6, -0.4, -2.0), &k, &d).is_none());
        let lens = Lens::new(k, d).unwrap();
        assert!((lens.pixel_to_normalized(px).unwrap() - DVec2::new(0.3, -0.2)).length() < 1e-12);
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let d = DistCoeffs {
            k1: -0.2,
            k2: 0.05,
            p1: 0.003,
            p2: -0.002,
            k3: 0.01,
        };
        let p = DVec2::new(0.41, -0.27);
        let j = jacobian(p, &d);
        let h = 1e-6;
        let dx = (distort_normalized(p + DVec2::X * h, &d)
            - distort_normalized(p - DVec2::X * h, &d))
            / (2.0 * h);
        let dy = (distort_normalized(p + DVec2::Y * h, &d)
            - distort_normalized(p - DVec2::Y * h, &d))
            / (2.0 * h);
        for (got, want) in [
            (j[0][0], dx.x),
            (j[1][0], dx.y),
            (j[0][1], dy.x),
            (j[1][1], dy.y),
        ] {
            assert!((got - want).abs() < 1e-8, "{got} vs {want}");
        }
    }

    #[test]
    fn distort_undistort_round_trip_is_below_1e9_over_a_grid() {
        for preset in &LENS_PRESETS {
            let lens = preset.lens(640, 480).unwrap();
            let mut worst = 0.0f64;
            // Undistorted grid covering the lens's rays (and a little beyond, still before any fold).
            let [x0, x1, y0, y1] = lens.ray_bounds;
            for i in 0..=40 {
                for j in 0..=40 {
                    let p = DVec2::new(
                        x0 + (x1 - x0) * f64::from(i) / 40.0,
                        y0 + (y1 - y0) * f64::from(j) / 40.0,
                    );
                    let back =
                        undistort_normalized(distort_normalized(p, &preset.dist), &preset.dist)
                            .unwrap();
                    worst = worst.max((back - p).length());
                }
            }
            assert!(
                worst < 1e-9,
                "{}: worst round-trip error {worst:e}",
                preset.name
            );
        }
    }

    #[test]
    fn presets_have_their_stated_fields_of_view() {
        let hfov = |name: &str| {
            let lens = lens_preset(name).unwrap().lens(640, 480).unwrap();
            let left = lens.pixel_to_normalized(DVec2::new(-0.5, 239.5)).unwrap();
            let right = lens.pixel_to_normalized(DVec2::new(639.5, 239.5)).unwrap();
            (right.x.atan() - left.x.atan()).to_degrees()
        };
        assert!((hfov("pinhole") - 64.0).abs() < 0.5, "{}", hfov("pinhole"));
        assert!(
            (hfov("drone-wide") - 98.0).abs() < 1.5,
            "{}",
            hfov("drone-wide")
        );
        assert!(hfov("webcam") > hfov("pinhole") + 1.0);
        assert!(
            (hfov("tele-pincushion") - 37.0).abs() < 1.5,
            "{}",
            hfov("tele-pincushion")
        );
        let lens = drone(640, 480);
        let corner = lens.pixel_to_normalized(DVec2::new(-0.5, -0.5)).unwrap();
        let diag = 2.0 * corner.length().atan().to_degrees();
        assert!((diag - 119.0).abs() < 2.0, "drone-wide diagonal {diag}");
        assert!(lens_preset("fisheye9000").is_err());
    }

    #[test]
    fn folding_coefficients_are_rejected_with_a_clear_error() {
        // k1 = −1: the distorted radius peaks at r = 1/√3 (r' ≈ 0.385) and then folds back.
        let wide = Intrinsics::centred(320, 240, 0.5 * 320.0);
        let fold = DistCoeffs {
            k1: -1.0,
            ..DistCoeffs::ZERO
        };
        let err = Lens::new(wide, fold).unwrap_err().to_string();
        assert!(
            err.contains("fold back") && err.contains("not monotonic"),
            "{err}"
        );
        // The same lens on a narrow image (corner r' ≈ 0.21) never reaches the fold.
        let narrow = Intrinsics::centred(320, 240, 3.0 * 320.0);
        let lens = Lens::new(narrow, fold).unwrap();
        assert!(
            (lens.valid_radius() - 1.0 / 3f64.sqrt()).abs() < 1e-3,
            "{}",
            lens.valid_radius()
        );
        // Beyond the fold OpenCV's formula maps back into the image; the checked projection refuses.
        let beyond = DVec3::new(1.5, 0.0, 1.0);
        assert!(project_point(beyond, &narrow, &fold).is_some());
        assert!(lens.project(beyond).is_none());
        assert!(
            Lens::new(
                wide,
                DistCoeffs {
                    k2: f64::NAN,
                    ..DistCoeffs::ZERO
                }
            )
            .is_err()
        );
        let fish = Intrinsics::centred(320, 240, 5.0);
        let err = Lens::new(fish, DistCoeffs::ZERO).unwrap_err().to_string();
        assert!(err.contains("87° off axis"), "{err}");
        assert!(DistCoeffs::from_opencv(&[0.1, 0.0, 0.0]).is_err());
        assert!(DistCoeffs::from_opencv(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0]).is_err());
        assert_eq!(
            DistCoeffs::from_opencv(&[0.1, 0.2, 0.3, 0.4])
                .unwrap()
                .to_opencv(),
            [0.1, 0.2, 0.3, 0.4, 0.0]
        );
        assert!(undistort_normalized(DVec2::new(0.6, 0.0), &fold).is_err());
    }

    #[test]
    fn margin_render_covers_every_output_pixel_including_the_corners() {
        for (lens, barrel) in [
            (drone(160, 120), true),
            (
                lens_preset("tele-pincushion")
                    .unwrap()
                    .lens(160, 120)
                    .unwrap(),
                false,
            ),
        ] {
            let render = lens.render_intrinsics(1.0).unwrap();
            // Barrel: rays beyond the pinhole image, a much larger render. Pincushion: rays
            // inside it, so the render is the image plus at most the sampling pad.
            let pinhole_x_max = 159.5 - lens.intrinsics().cx;
            let ray_x_max = lens.ray_bounds[1] * lens.intrinsics().fx;
            if barrel {
                assert!(
                    render.width > 160 + 40 && render.height > 120 + 30,
                    "{render:?}"
                );
                assert!(ray_x_max > pinhole_x_max + 20.0);
            } else {
                assert!(
                    render.width <= 160 + 4 && render.height <= 120 + 4,
                    "{render:?}"
                );
                assert!(
                    ray_x_max < pinhole_x_max - 0.5,
                    "{ray_x_max} vs {pinhole_x_max}"
                );
            }
            let map = WarpMap::distort(&lens, &render).unwrap();
            assert_eq!(map.covered(), 160 * 120);
            for (x, y) in [(0, 0), (159, 0), (0, 119), (159, 119)] {
                let s = map.source_coords(x, y).unwrap();
                assert!(s.x >= 1.0 && s.y >= 1.0, "corner ({x},{y}) → {s}");
                assert!(
                    s.x <= f64::from(render.width) - 2.0 && s.y <= f64::from(render.height) - 2.0,
                    "corner ({x},{y}) → {s}"
                );
            }
            // The output's corner rays sit on the render's margin: at most a few pixels of slack.
            let s = map.source_coords(0, 0).unwrap();
            assert!(s.x < 4.0 && s.y < 4.0, "margin wastes pixels: {s}");
        }
        // The lens's own pinhole K is too small for a barrel lens: refused, not clamped.
        let lens = drone(160, 120);
        assert!(WarpMap::distort(&lens, lens.intrinsics()).is_err());
        let twice = lens.render_intrinsics(2.0).unwrap();
        assert_eq!(twice.fx, 2.0 * lens.intrinsics().fx);
    }

    /// A smooth grey-level pattern as a function of the normalised ray.
    fn pattern(ray: DVec2, channel: usize) -> f64 {
        let phase = channel as f64 * 0.9;
        128.0
            + 70.0 * (3.0 * ray.x + phase).sin() * (2.5 * ray.y - 0.3 * phase).cos()
            + 20.0 * (ray.x * ray.y * 4.0).sin()
    }

    /// "Render" an RGB8 pinhole image of the pattern.
    fn pinhole_image(k: &Intrinsics) -> Vec<u8> {
        let mut out = Vec::new();
        for v in 0..k.height {
            for u in 0..k.width {
                let ray = DVec2::new((f64::from(u) - k.cx) / k.fx, (f64::from(v) - k.cy) / k.fy);
                out.extend((0..3).map(|c| pattern(ray, c).round().clamp(0.0, 255.0) as u8));
            }
        }
        out
    }

    fn mean_abs(a: &[u8], b: &[u8], mask: impl Fn(usize) -> bool) -> f64 {
        let (mut sum, mut n) = (0.0, 0usize);
        for i in 0..a.len() {
            if mask(i / 3) {
                sum += (f64::from(a[i]) - f64::from(b[i])).abs();
                n += 1;
            }
        }
        sum / n as f64
    }

    #[test]
    fn warp_then_undistort_recovers_the_pinhole_image() {
        let lens = drone(160, 120);
        let render = lens.render_intrinsics(1.0).unwrap();
        let distorted = warp_rgb8(
            &WarpMap::distort(&lens, &render).unwrap(),
            &pinhole_image(&render),
        )
        .unwrap();
        // The warp agrees with the pattern evaluated at each distorted pixel's exact ray.
        let mut exact = Vec::new();
        for v in 0..120 {
            for u in 0..160 {
                let ray = lens
                    .pixel_to_normalized(DVec2::new(f64::from(u), f64::from(v)))
                    .unwrap();
                exact.extend((0..3).map(|c| pattern(ray, c).round().clamp(0.0, 255.0) as u8));
            }
        }
        let warp_error = mean_abs(&distorted, &exact, |_| true);
        assert!(
            warp_error < 0.5,
            "distorting warp mean abs error {warp_error:.3} grey levels"
        );
        // Undistorting back to the lens's own K recovers the pinhole render of that K.
        let k = *lens.intrinsics();
        let back_map = WarpMap::undistort(&lens, &k).unwrap();
        let back = warp_rgb8(&back_map, &distorted).unwrap();
        let covered = |i: usize| {
            back_map
                .source_coords(i as u32 % 160, i as u32 / 160)
                .is_some()
        };
        assert!(
            back_map.covered() == 160 * 120,
            "barrel lens: the pinhole image lies inside the photo"
        );
        let error = mean_abs(&back, &pinhole_image(&k), covered);
        assert!(
            error < 1.0,
            "round-trip mean abs error {error:.3} grey levels"
        );
    }

    #[test]
    fn projected_points_land_on_the_warped_feature_within_a_pixel() {
        let lens = drone(200, 150);
        let render = lens.render_intrinsics(1.0).unwrap();
        let points = [
            DVec3::new(0.0, 0.0, 2.0),
            DVec3::new(0.9, 0.6, 1.5),
            DVec3::new(-1.6, -1.1, 1.4),
            DVec3::new(1.7, -1.2, 1.5),
            DVec3::new(-0.3, 0.9, 1.2),
        ];
        for p in points {
            // Pinhole render of a small Gaussian spot at the point's pinhole projection.
            let centre = DVec2::new(
                render.fx * p.x / p.z + render.cx,
                render.fy * p.y / p.z + render.cy,
            );
            let mut img = Vec::new();
            for v in 0..render.height {
                for u in 0..render.width {
                    let d2 = (DVec2::new(f64::from(u), f64::from(v)) - centre).length_squared();
                    img.extend([(250.0 * (-d2 / (2.0 * 1.2 * 1.2)).exp()).round() as u8; 3]);
                }
            }
            let out = warp_rgb8(&WarpMap::distort(&lens, &render).unwrap(), &img).unwrap();
            let expected = lens.project(p).unwrap();
            let (mut sum, mut weight) = (DVec2::ZERO, 0.0);
            for v in 0..150u32 {
                for u in 0..200u32 {
                    let w = f64::from(out[((v * 200 + u) * 3) as usize]);
                    sum += DVec2::new(f64::from(u), f64::from(v)) * w;
                    weight += w;
                }
            }
            assert!(weight > 500.0, "spot of {p} vanished");
            let found = sum / weight;
            assert!(
                (found - expected).length() < 1.0,
                "{p}: spot at {found}, projectPoints says {expected}"
            );
        }
    }

    #[test]
    fn depth_and_ids_are_warped_with_nearest_samples_only() {
        let lens = drone(120, 90);
        let render = lens.render_intrinsics(1.0).unwrap();
        let (w, h) = (render.width, render.height);
        let ids: Vec<u16> = (0..w * h)
            .map(|i| ((i % w / 7 + (i / w / 5) * 3) % 11) as u16)
            .collect();
        let depth: Vec<f32> = ids.iter().map(|&id| 1.0 + 0.5 * f32::from(id)).collect();
        let map = WarpMap::distort(&lens, &render).unwrap();
        let out_ids = warp_ids(&map, &ids).unwrap();
        let out_depth = warp_depth(&map, &depth).unwrap();
        assert_eq!(out_ids.len(), 120 * 90);
        for (id, z) in out_ids.iter().zip(&out_depth) {
            assert!(*id <= 10, "id {id} not in the input");
            // Same nearest sample for both maps: depth still matches its id exactly.
            assert_eq!(
                *z,
                1.0 + 0.5 * f32::from(*id),
                "depth {z} blended or mismatched"
            );
        }
        let distinct: std::collections::BTreeSet<u16> = out_ids.iter().copied().collect();
        assert!(distinct.len() == 11, "all ids survive: {distinct:?}");
        assert!(warp_ids(&map, &ids[1..]).is_err());
        // Undistorting a photo: pixels outside it get the background values.
        let pinhole = Intrinsics::centred(200, 150, 60.0);
        let back = WarpMap::undistort(&lens, &pinhole).unwrap();
        assert!(back.covered() < 200 * 150 && back.covered() > 0);
        let ids_back = warp_ids(&back, &out_ids).unwrap();
        let depth_back = warp_depth(&back, &out_depth).unwrap();
        assert_eq!(ids_back[0], 0);
        assert_eq!(depth_back[0], f32::INFINITY);
    }

    #[test]
    fn checkerboard_corners_project_onto_the_square_junctions_of_a_distorted_render() {
        use glam::DMat3;
        use scenes::assets::checkerboard::{CheckerboardSpec, checkerboard, inner_corners};
        let spec = CheckerboardSpec {
            inner_cols: 5,
            inner_rows: 4,
            square_m: 0.05,
            border_m: 0.03,
        };
        let meshes = checkerboard(&spec).unwrap();
        // Board → camera: board +Y is image up, the board faces the camera, tilted and offset.
        let r = DMat3::from_rotation_y(0.35)
            * DMat3::from_rotation_x(-0.3)
            * DMat3::from_diagonal(DVec3::new(1.0, -1.0, -1.0));
        let t = DVec3::new(0.05, -0.03, 0.3);
        let lens = drone(200, 150);
        let render = lens.render_intrinsics(1.0).unwrap();
        // Analytic ray cast of the margin render: grey by which quad of which mesh is hit.
        let shade = |hit: DVec3| -> u8 {
            for (mesh, grey) in meshes.iter().zip([20u8, 230]) {
                for q in mesh.indices.chunks(6) {
                    let ps: Vec<DVec3> = q
                        .iter()
                        .map(|&i| glam::Vec3::from(mesh.positions[i as usize]).as_dvec3())
                        .collect();
                    let lo = ps.iter().fold(DVec3::splat(f64::MAX), |a, p| a.min(*p));
                    let hi = ps.iter().fold(DVec3::splat(f64::MIN), |a, p| a.max(*p));
                    if hit.x >= lo.x && hit.x < hi.x && hit.y >= lo.y && hit.y < hi.y {
                        return grey;
                    }
                }
            }
            120
        };
        let origin = -(r.transpose() * t);
        let mut img = Vec::new();
        for v in 0..render.height {
            for u in 0..render.width {
                let ray = DVec3::new(
                    (f64::from(u) - render.cx) / render.fx,
                    (f64::from(v) - render.cy) / render.fy,
                    1.0,
                );
                let dir = r.transpose() * ray;
                let hit = origin + dir * (-origin.z / dir.z);
                img.extend([shade(hit); 3]);
            }
        }
        let out = warp_rgb8(&WarpMap::distort(&lens, &render).unwrap(), &img).unwrap();
        let at = |p: DVec2| out[((p.y.round() as usize) * 200 + p.x.round() as usize) * 3];
        let corners = inner_corners(&spec).unwrap();
        for (i, c) in corners.iter().enumerate() {
            let (row, col) = (i / 5, i % 5);
            let px = lens.project(r * c.as_dvec3() + t).unwrap();
            let d = 2.0;
            let [up_left, down_right, up_right, down_left] =
                [(-d, -d), (d, d), (d, -d), (-d, d)].map(|(dx, dy)| at(px + DVec2::new(dx, dy)));
            // Square (row, col) is up-left of corner (row, col); black when row + col is even.
            let black_up_left = (row + col) % 2 == 0;
            let (dark, bright) = if black_up_left {
                (up_left.max(down_right), up_right.min(down_left))
            } else {
                (up_right.max(down_left), up_left.min(down_right))
            };
            assert!(
                dark < 80 && bright > 170,
                "corner ({row},{col}) at {px}: quadrants {up_left} {up_right} {down_left} {down_right}"
            );
        }
    }
}
