//! Lenses, sensors and calibration: the recipe sections `lens`, `sensor` and `calibration`
//! (`docs/lens-and-sensor.md`) and the real-photo steps of `predict` ([`photo`]). The lens model
//! ([`lens`]), sensor effects ([`sensor`]) and [`photo`] need no renderer; the rest is
//! generation and needs the `render` feature.
//!
//! * **Lens**: every view is rendered as a pinhole image with [`crate::optics::lens::Lens::render_intrinsics`]
//!   (a margin render) and warped to the distorted frame — colour bilinear, depth and ids
//!   nearest — by one [`crate::optics::lens::WarpMap`] per distinct camera geometry (cached, see
//!   `warp`). The generator's validity checks then run on the warped ids, and every pixel
//!   label (target centre, board corners) is [`crate::optics::lens::Lens::project`], i.e. OpenCV's
//!   `projectPoints(K, dist_coeffs)`.
//! * **Sensor**: `effects` draws each view's effects from the pair's own sensor RNG stream and
//!   applies them last, to the colour image only.
//! * **Calibration**: `calibration` poses each camera around a checkerboard target and labels
//!   the board's inner corners.
//!
//! With empty `lens` and `sensor` sections and no `calibration`, nothing here draws a random
//! number or touches a pixel: datasets are byte for byte those rendered without this module.

#[cfg(feature = "render")]
mod calibration;
#[cfg(feature = "render")]
pub(crate) mod effects;
pub mod lens;
pub mod photo;
pub mod sensor;
#[cfg(feature = "render")]
mod setup;
#[cfg(feature = "render")]
mod warp;

use scenes::Intrinsics;
use scenes::recipe::{Recipe, RigKind};

use crate::error::{Error, Result};
use crate::optics::lens::{DistCoeffs, lens_preset};

#[cfg(feature = "render")]
pub use calibration::{BoardTarget, CalibrationLabel};
#[cfg(feature = "render")]
pub use effects::{SENSOR_STREAM, sensor_rng};
#[cfg(feature = "render")]
pub use setup::Optics;
#[cfg(feature = "render")]
pub use warp::WarpCache;

/// The lens's intrinsics at the run's image size and its coefficients: a preset's own focal
/// length per width; explicit `dist_coeffs` with `fx`/`fy`/`cx`/`cy` (pixels at the scene
/// camera's size, defaults the scene camera's) scaled like the scene camera; an empty section
/// the scene camera itself.
pub fn lens_at_size(
    spec: &scenes::recipe::LensSpec,
    scene: &Intrinsics,
    width: u32,
    height: u32,
) -> Result<(Intrinsics, DistCoeffs)> {
    if let Some(name) = &spec.preset {
        let preset = lens_preset(name)
            .map_err(|e| Error::InvalidArgument(format!("recipe.lens.preset: {e}")))?;
        return Ok((preset.intrinsics(width, height), preset.dist));
    }
    let dist = match &spec.dist_coeffs {
        Some(values) => DistCoeffs::from_opencv(values)?,
        None => DistCoeffs::ZERO,
    };
    let fx = spec.fx.unwrap_or(scene.fx);
    let k = Intrinsics {
        fx,
        fy: spec.fy.or(spec.fx).unwrap_or(scene.fy),
        cx: spec.cx.unwrap_or(scene.cx),
        cy: spec.cy.unwrap_or(scene.cy),
        ..*scene
    };
    Ok((k.with_image_size(width, height), dist))
}

/// Whether the pairs of `recipe` carry disparity maps: only a parallel rig through a pinhole
/// lens does. Disparity is defined along the rows of rectified pinhole images; a distorting
/// lens bends those rows, so its parallel pairs are labelled like any other (poses, `K`,
/// `dist_coeffs`) and become a rectified pair once undistorted with that calibration. An
/// unknown preset counts as pinhole here; [`Optics::new`] refuses it before any pair is made.
pub fn writes_disparity(recipe: &Recipe) -> bool {
    let distorts = match (&recipe.lens.preset, &recipe.lens.dist_coeffs) {
        (Some(name), _) => lens_preset(name).is_ok_and(|p| !p.dist.is_zero()),
        (None, Some(values)) => DistCoeffs::from_opencv(values).is_ok_and(|d| !d.is_zero()),
        (None, None) => false,
    };
    recipe.rig == RigKind::Parallel && !distorts
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::recipe::LensSpec;

    fn scene_k() -> Intrinsics {
        Intrinsics::from_lens(640, 480, 50.0, 36.0)
    }

    #[test]
    fn empty_lens_is_the_scene_camera_at_the_run_size() {
        let (k, d) = lens_at_size(&LensSpec::default(), &scene_k(), 160, 120).unwrap();
        assert_eq!(k, scene_k().with_image_size(160, 120));
        assert!(d.is_zero());
    }

    #[test]
    fn presets_and_explicit_coefficients_resolve() {
        let drone = LensSpec {
            preset: Some("drone-wide".into()),
            ..LensSpec::default()
        };
        let (k, d) = lens_at_size(&drone, &scene_k(), 160, 120).unwrap();
        assert_eq!((k.fx, k.fy, k.cx, k.cy), (88.0, 88.0, 79.5, 59.5));
        assert_eq!(d.to_opencv(), [-0.2, 0.03, 0.0004, -0.0002, 0.0]);
        let explicit = LensSpec {
            dist_coeffs: Some(vec![-0.1, 0.01, 0.0, 0.0]),
            fx: Some(400.0),
            cx: Some(320.0),
            ..LensSpec::default()
        };
        let (k, d) = lens_at_size(&explicit, &scene_k(), 320, 240).unwrap();
        // Given at the scene's 640×480, halved with the image; fy defaults to fx.
        assert_eq!((k.fx, k.fy, k.cx, k.cy), (200.0, 200.0, 159.75, 119.5));
        assert_eq!(d.to_opencv(), [-0.1, 0.01, 0.0, 0.0, 0.0]);
        let unknown = LensSpec {
            preset: Some("fisheye".into()),
            ..LensSpec::default()
        };
        let err = lens_at_size(&unknown, &scene_k(), 160, 120)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("fisheye") && err.contains("drone-wide"),
            "{err}"
        );
    }

    #[test]
    fn only_the_parallel_rig_through_a_pinhole_lens_writes_disparity() {
        let lens = |preset: Option<&str>, dist: Option<Vec<f64>>| LensSpec {
            preset: preset.map(str::to_string),
            dist_coeffs: dist,
            ..LensSpec::default()
        };
        let recipe = |rig, lens| Recipe {
            rig,
            lens,
            ..Recipe::default()
        };
        let parallel = RigKind::Parallel;
        assert!(writes_disparity(&recipe(parallel, LensSpec::default())));
        assert!(writes_disparity(&recipe(
            parallel,
            lens(Some("pinhole"), None)
        )));
        assert!(writes_disparity(&recipe(
            parallel,
            lens(None, Some(vec![0.0; 5]))
        )));
        assert!(!writes_disparity(&recipe(
            parallel,
            lens(Some("webcam"), None)
        )));
        let barrel = lens(None, Some(vec![-0.18, 0.05, 0.0, 0.0]));
        assert!(!writes_disparity(&recipe(parallel, barrel)));
        assert!(!writes_disparity(&recipe(
            RigKind::Converged,
            LensSpec::default()
        )));
    }
}
