//! The recipe sections `lens`, `sensor` and `calibration`: how each view is distorted by a
//! lens, degraded by a sensor, and (for calibration datasets) posed around a checkerboard.
//!
//! This crate only describes and checks the sections; the dataset crate renders with them
//! (`dataset::optics`). An absent or empty `lens` / `sensor` section changes nothing: the
//! dataset is byte for byte the one rendered without it. Field meanings and examples:
//! `docs/lens-and-sensor.md`.

use serde::{Deserialize, Serialize};

use crate::distribution::Distribution;

/// Recipe section `lens`: render every view through a Brown–Conrady lens (OpenCV's model).
///
/// Either a `preset` (its focal length per image width and its coefficients) or explicit
/// `dist_coeffs` with optional `fx`/`fy`/`cx`/`cy` (pixels at the scene camera's image size;
/// absent values are the scene camera's). Empty = the scene's pinhole camera.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LensSpec {
    /// Named lens: `pinhole`, `webcam`, `drone-wide` or `tele-pincushion`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub preset: Option<String>,
    /// OpenCV coefficients `[k1, k2, p1, p2]` or `[k1, k2, p1, p2, k3]`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dist_coeffs: Option<Vec<f64>>,
    /// Focal length along x, pixels at the scene camera's image size (with `dist_coeffs`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fx: Option<f64>,
    /// Focal length along y, pixels at the scene camera's image size (default `fx`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub fy: Option<f64>,
    /// Principal point x, pixels at the scene camera's image size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cx: Option<f64>,
    /// Principal point y, pixels at the scene camera's image size.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cy: Option<f64>,
    /// Focal-length factor of the undistorted margin render (default 1; 2 supersamples).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub scale: Option<f64>,
}

impl LensSpec {
    /// True when the section is absent or `{}`.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// The margin-render scale (default 1).
    pub fn render_scale(&self) -> f64 {
        self.scale.unwrap_or(1.0)
    }

    /// Check the section's shape (preset names and whether the lens folds inside the image are
    /// checked where the lens is built, at the run's image size).
    pub fn validate(&self) -> Result<(), String> {
        let explicit_k = [self.fx, self.fy, self.cx, self.cy];
        if self.preset.is_some() && self.dist_coeffs.is_some() {
            return Err("recipe.lens: give either `preset` or `dist_coeffs`, not both".into());
        }
        if self.preset.is_some() && explicit_k.iter().any(Option::is_some) {
            return Err(
                "recipe.lens: a `preset` sets its own focal length and principal point; \
                        fx/fy/cx/cy go with `dist_coeffs`"
                    .into(),
            );
        }
        if let Some(d) = &self.dist_coeffs
            && (!matches!(d.len(), 4 | 5) || !d.iter().all(|v| v.is_finite()))
        {
            return Err(format!(
                "recipe.lens.dist_coeffs must be 4 or 5 finite numbers [k1, k2, p1, p2(, k3)], got {d:?}"
            ));
        }
        for (name, v) in [("fx", self.fx), ("fy", self.fy)] {
            if let Some(v) = v
                && !(v.is_finite() && v > 0.0 && v <= 1e7)
            {
                return Err(format!(
                    "recipe.lens.{name} = {v} must be a positive number of pixels"
                ));
            }
        }
        for (name, v) in [("cx", self.cx), ("cy", self.cy)] {
            if let Some(v) = v
                && !(v.is_finite() && v.abs() <= 1e6)
            {
                return Err(format!(
                    "recipe.lens.{name} = {v} must be a finite pixel coordinate"
                ));
            }
        }
        if let Some(s) = self.scale
            && !(s.is_finite() && s > 0.0 && s <= 8.0)
        {
            return Err(format!("recipe.lens.scale = {s} must be in (0, 8]"));
        }
        Ok(())
    }
}

/// Recipe section `sensor`: effects applied last to each view's colour image, in a camera's
/// order (exposure → vignetting → blur → shot noise → read noise → JPEG). Every field is a
/// [`Distribution`] drawn per view; an absent field is off.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensorSpec {
    /// Exposure change in stops (linear light × 2^ev), within [-10, 10].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub exposure_ev: Option<Distribution>,
    /// Share of light lost in the image corners (cos⁴-like falloff), within [0, 0.99].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub vignette: Option<Distribution>,
    /// Gaussian blur σ in pixels, within [0, 50].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub blur_sigma_px: Option<Distribution>,
    /// Shot noise: photons a white pixel collects, within [1, 1e7] (100 very noisy, 10 000 mild).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photons_at_white: Option<Distribution>,
    /// Read noise σ in 8-bit grey levels, within [0, 255].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub noise_sigma: Option<Distribution>,
    /// Re-encode as JPEG at this quality (drawn values rounded to an integer), within [1, 100].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub jpeg_quality: Option<Distribution>,
}

impl SensorSpec {
    /// True when the section is absent or `{}`.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Check every distribution and that all its draws are in the effect's range.
    pub fn validate(&self) -> Result<(), String> {
        let fields = [
            ("exposure_ev", &self.exposure_ev, -10.0, 10.0),
            ("vignette", &self.vignette, 0.0, 0.99),
            ("blur_sigma_px", &self.blur_sigma_px, 0.0, 50.0),
            ("photons_at_white", &self.photons_at_white, 1.0, 1e7),
            ("noise_sigma", &self.noise_sigma, 0.0, 255.0),
            ("jpeg_quality", &self.jpeg_quality, 1.0, 100.0),
        ];
        for (name, d, lo, hi) in fields {
            if let Some(d) = d {
                d.validate_within(&format!("recipe.sensor.{name}"), lo, hi)?;
            }
        }
        Ok(())
    }
}

/// Recipe section `calibration`: instead of the thesis rig, pose each camera independently
/// around the target, a `builtin:checkerboard` object, as a person waving a camera at a
/// calibration board would. Angles in degrees, distances in metres; every field a
/// [`Distribution`] drawn per camera.
///
/// The camera looks from `distance_m` at an aim point on the board (offset from its centre by
/// `aim_offset` × half the board's size along each board axis), from a direction tilted by
/// `tilt_deg` away from the board's normal toward `azimuth_deg` (0° = the board's +X, 90° =
/// its +Y), rolled by `roll_deg` about its optical axis (0 = the board's +Y up in the image).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationPoses {
    /// Camera distance from the aim point, metres (> 0).
    pub distance_m: Distribution,
    /// Angle between the viewing direction and the board's normal, within [0, 80] degrees.
    pub tilt_deg: Distribution,
    /// Direction of the tilt about the board's normal, degrees.
    pub azimuth_deg: Distribution,
    /// Rotation about the optical axis, within [-180, 180] degrees.
    pub roll_deg: Distribution,
    /// Aim point offset from the board centre, in half board sizes, within [-1, 1].
    pub aim_offset: Distribution,
}

impl Default for CalibrationPoses {
    /// Poses that keep OpenCV's 9 × 6 sample board (25 mm squares) mostly in view of a 64°
    /// lens: 0.3–0.7 m away, tilted up to 40°, rolled ±15°, aimed within a quarter board.
    fn default() -> Self {
        Self {
            distance_m: Distribution::Uniform { min: 0.3, max: 0.7 },
            tilt_deg: Distribution::Uniform {
                min: 0.0,
                max: 40.0,
            },
            azimuth_deg: Distribution::Uniform {
                min: 0.0,
                max: 360.0,
            },
            roll_deg: Distribution::Uniform {
                min: -15.0,
                max: 15.0,
            },
            aim_offset: Distribution::Uniform {
                min: -0.25,
                max: 0.25,
            },
        }
    }
}

impl CalibrationPoses {
    /// Check the distributions' ranges.
    pub fn validate(&self) -> Result<(), String> {
        self.distance_m
            .validate_within("recipe.calibration.distance_m", 1e-3, 1e5)?;
        self.tilt_deg
            .validate_within("recipe.calibration.tilt_deg", 0.0, 80.0)?;
        self.azimuth_deg
            .validate_within("recipe.calibration.azimuth_deg", -3600.0, 3600.0)?;
        self.roll_deg
            .validate_within("recipe.calibration.roll_deg", -180.0, 180.0)?;
        self.aim_offset
            .validate_within("recipe.calibration.aim_offset", -1.0, 1.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lens_forms_parse_and_conflicts_are_named() {
        let preset: LensSpec =
            serde_json::from_str(r#"{"preset": "drone-wide", "scale": 1.5}"#).unwrap();
        assert_eq!(preset.preset.as_deref(), Some("drone-wide"));
        assert_eq!(preset.render_scale(), 1.5);
        assert!(preset.validate().is_ok());
        let explicit: LensSpec =
            serde_json::from_str(r#"{"dist_coeffs": [-0.1, 0.01, 0, 0], "fx": 300, "cy": 60}"#)
                .unwrap();
        assert!(explicit.validate().is_ok());
        assert!(
            LensSpec::default().is_empty()
                && serde_json::from_str::<LensSpec>("{}").unwrap().is_empty()
        );
        let both = LensSpec {
            preset: Some("webcam".into()),
            dist_coeffs: Some(vec![0.0; 5]),
            ..LensSpec::default()
        };
        assert!(both.validate().unwrap_err().contains("not both"));
        let preset_k = LensSpec {
            preset: Some("webcam".into()),
            fx: Some(100.0),
            ..LensSpec::default()
        };
        assert!(preset_k.validate().unwrap_err().contains("fx/fy/cx/cy"));
        let short = LensSpec {
            dist_coeffs: Some(vec![0.1, 0.0, 0.0]),
            ..LensSpec::default()
        };
        assert!(short.validate().unwrap_err().contains("4 or 5"));
        let scale = LensSpec {
            scale: Some(0.0),
            ..LensSpec::default()
        };
        assert!(scale.validate().unwrap_err().contains("scale"));
        let err = serde_json::from_str::<LensSpec>(r#"{"k1": 0.1}"#)
            .unwrap_err()
            .to_string();
        assert!(err.contains("k1"), "{err}");
    }

    #[test]
    fn sensor_fields_are_distributions_checked_against_their_ranges() {
        let s: SensorSpec = serde_json::from_str(
            r#"{"exposure_ev": {"uniform": [-1, 1]}, "vignette": 0.3, "photons_at_white": {"choice": [100, 1000]},
                "jpeg_quality": {"uniform": [60, 95]}}"#,
        )
        .unwrap();
        assert_eq!(s.vignette, Some(Distribution::Fixed(0.3)));
        assert!(s.blur_sigma_px.is_none() && !s.is_empty());
        assert!(s.validate().is_ok());
        let bad = SensorSpec {
            vignette: Some(Distribution::Uniform { min: 0.5, max: 1.0 }),
            ..SensorSpec::default()
        };
        assert!(
            bad.validate()
                .unwrap_err()
                .contains("recipe.sensor.vignette")
        );
        let bad = SensorSpec {
            jpeg_quality: Some(Distribution::Fixed(0.0)),
            ..SensorSpec::default()
        };
        assert!(bad.validate().unwrap_err().contains("jpeg_quality"));
        let unbounded = SensorSpec {
            noise_sigma: Some(Distribution::Normal {
                mean: 2.0,
                std: 1.0,
                min: None,
                max: None,
            }),
            ..SensorSpec::default()
        };
        assert!(
            unbounded.validate().is_err(),
            "a normal without a lower clamp can go negative"
        );
        assert!(serde_json::from_str::<SensorSpec>("{}").unwrap().is_empty());
    }

    #[test]
    fn calibration_defaults_are_valid_and_ranges_are_checked() {
        let c: CalibrationPoses =
            serde_json::from_str(r#"{"tilt_deg": {"uniform": [10, 50]}}"#).unwrap();
        assert_eq!(
            c.tilt_deg,
            Distribution::Uniform {
                min: 10.0,
                max: 50.0
            }
        );
        assert_eq!(c.distance_m, CalibrationPoses::default().distance_m);
        assert!(c.validate().is_ok());
        let steep = CalibrationPoses {
            tilt_deg: Distribution::Fixed(85.0),
            ..CalibrationPoses::default()
        };
        assert!(steep.validate().unwrap_err().contains("tilt_deg"));
        let behind = CalibrationPoses {
            distance_m: Distribution::Fixed(0.0),
            ..CalibrationPoses::default()
        };
        assert!(behind.validate().unwrap_err().contains("distance_m"));
    }
}
