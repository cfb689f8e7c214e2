//! [`Optics`]: a dataset's lens, sensor and calibration setup, applied to each rendered view.

use glam::{DVec2, DVec3};
use renderer::Frame;
use scenes::recipe::Recipe;
use scenes::{Camera, Intrinsics, Scene};

use super::calibration::BoardTarget;
use super::lens::{DistCoeffs, Lens};
use super::lens_at_size;
use super::warp::WarpCache;
use crate::error::{Error, Result};

/// The lens, sensor and calibration setup of one dataset.
#[derive(Debug)]
pub struct Optics {
    /// Intrinsics of the lens at the run's image size (cameras start from these).
    intrinsics: Intrinsics,
    /// The distortion used for every view.
    dist: DistCoeffs,
    /// Margin-render scale.
    scale: f64,
    /// Undistorted radius up to which the coefficients are one-to-one.
    fold_radius: f64,
    /// Warp maps by camera geometry (empty for a pinhole lens).
    warps: WarpCache,
    /// Per-view sensor effects.
    sensor: scenes::recipe::SensorSpec,
    /// The checkerboard and its pose ranges (`recipe.calibration`).
    calibration: Option<BoardTarget>,
}

impl Optics {
    /// Resolve the recipe's lens at the run's image size, check the sections, and find the
    /// calibration board (from `scene_text`, the scene file's JSON) when `calibration` is set.
    /// `targets` are the sampler's target object indices.
    pub fn new(
        recipe: &Recipe,
        scene: &Scene,
        scene_text: &str,
        targets: &[usize],
        width: u32,
        height: u32,
    ) -> Result<Self> {
        recipe.lens.validate().map_err(Error::InvalidArgument)?;
        recipe.sensor.validate().map_err(Error::InvalidArgument)?;
        let (intrinsics, dist) = lens_at_size(&recipe.lens, &scene.intrinsics, width, height)?;
        // Check now (folding, render size) so a bad lens fails before the first pair.
        let lens = Lens::new(intrinsics, dist)?;
        if !dist.is_zero() {
            lens.render_intrinsics(recipe.lens.render_scale())?;
        }
        let calibration = match &recipe.calibration {
            None => None,
            Some(poses) => Some(BoardTarget::new(recipe, poses, scene, scene_text, targets)?),
        };
        Ok(Self {
            intrinsics,
            dist,
            scale: recipe.lens.render_scale(),
            fold_radius: lens.valid_radius(),
            warps: WarpCache::default(),
            sensor: recipe.sensor.clone(),
            calibration,
        })
    }

    /// Intrinsics of the lens at the run's image size: the sampler's cameras get these.
    pub fn intrinsics(&self) -> Intrinsics {
        self.intrinsics
    }

    /// The distortion coefficients every view is rendered with.
    pub fn dist(&self) -> &DistCoeffs {
        &self.dist
    }

    /// Whether views are warped (non-zero distortion).
    pub fn distorts(&self) -> bool {
        !self.dist.is_zero()
    }

    /// The calibration board, when the recipe poses cameras around one.
    pub fn calibration(&self) -> Option<&BoardTarget> {
        self.calibration.as_ref()
    }

    /// The recipe's sensor section.
    pub fn sensor(&self) -> &scenes::recipe::SensorSpec {
        &self.sensor
    }

    /// Pixel of a world point in `camera`'s (distorted) image: OpenCV's `projectPoints` with
    /// the camera's K and this lens's `dist_coeffs`; `None` behind the camera or beyond the
    /// lens's fold.
    pub fn project(&self, camera: &Camera, p_world: DVec3) -> Option<DVec2> {
        let p = camera.world_to_cam(p_world);
        if !self.distorts() {
            return camera.project(p_world);
        }
        // As `Lens::project`: the fold radius depends on the coefficients only.
        if p.z <= 0.0 || DVec2::new(p.x / p.z, p.y / p.z).length() >= self.fold_radius {
            return None;
        }
        crate::optics::lens::project_point(p, &camera.intrinsics, &self.dist)
    }

    /// Render `camera`'s view through the lens: `render` draws a pinhole frame for the camera
    /// it is given; with distortion that camera is the margin render's and the frame is
    /// warped to `camera`'s image.
    pub fn render_view(
        &mut self,
        camera: &Camera,
        render: impl FnOnce(&Camera) -> Result<Frame>,
    ) -> Result<Frame> {
        if !self.distorts() {
            return render(camera);
        }
        let warp = self.warps.get(&camera.intrinsics, &self.dist, self.scale)?;
        let margin = Camera {
            intrinsics: *warp.render(),
            ..*camera
        };
        let frame = render(&margin)?;
        warp.apply(&frame)
    }
}
