//! The `recipe.sweep` section: render the same camera pairs once per value of one lighting
//! parameter (e.g. sun elevation 10°…80°). See `docs/randomization.md#sweeps`.

use serde::{Deserialize, Serialize};

use crate::color::{KELVIN_MAX, KELVIN_MIN};

/// Most values a sweep may list.
pub const MAX_SWEEP_VALUES: usize = 1024;

/// A lighting parameter that a sweep sets.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum SweepParameter {
    /// Sun azimuth, degrees counter-clockwise from +X.
    #[serde(rename = "sun.azimuth_deg")]
    SunAzimuthDeg,
    /// Sun elevation above the horizon, degrees in [-90, 90].
    #[serde(rename = "sun.elevation_deg")]
    SunElevationDeg,
    /// Sun intensity.
    #[serde(rename = "sun.intensity")]
    SunIntensity,
    /// Sun colour temperature, kelvin.
    #[serde(rename = "sun.kelvin")]
    SunKelvin,
    /// Sun shadow softness, texels.
    #[serde(rename = "sun.softness")]
    SunSoftness,
    /// Ambient intensity.
    #[serde(rename = "ambient.intensity")]
    AmbientIntensity,
    /// Ambient colour temperature, kelvin.
    #[serde(rename = "ambient.kelvin")]
    AmbientKelvin,
}

impl SweepParameter {
    /// Every parameter, in documentation order.
    pub const ALL: [SweepParameter; 7] = [
        SweepParameter::SunAzimuthDeg,
        SweepParameter::SunElevationDeg,
        SweepParameter::SunIntensity,
        SweepParameter::SunKelvin,
        SweepParameter::SunSoftness,
        SweepParameter::AmbientIntensity,
        SweepParameter::AmbientKelvin,
    ];

    /// The name written in scene files and labels (`sun.elevation_deg`).
    pub fn name(self) -> &'static str {
        match self {
            SweepParameter::SunAzimuthDeg => "sun.azimuth_deg",
            SweepParameter::SunElevationDeg => "sun.elevation_deg",
            SweepParameter::SunIntensity => "sun.intensity",
            SweepParameter::SunKelvin => "sun.kelvin",
            SweepParameter::SunSoftness => "sun.softness",
            SweepParameter::AmbientIntensity => "ambient.intensity",
            SweepParameter::AmbientKelvin => "ambient.kelvin",
        }
    }

    /// The range of accepted values.
    pub fn range(self) -> (f64, f64) {
        match self {
            SweepParameter::SunAzimuthDeg => (-360.0, 360.0),
            SweepParameter::SunElevationDeg => (-90.0, 90.0),
            SweepParameter::SunIntensity | SweepParameter::AmbientIntensity => (0.0, 1e6),
            SweepParameter::SunKelvin | SweepParameter::AmbientKelvin => (KELVIN_MIN, KELVIN_MAX),
            SweepParameter::SunSoftness => (0.0, 64.0),
        }
    }
}

/// Render every camera pair once per value of `parameter`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Sweep {
    /// The parameter set per rendering.
    pub parameter: SweepParameter,
    /// Its values, in output order.
    pub values: Vec<f64>,
}

impl Sweep {
    /// Check the values; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        if self.values.is_empty() || self.values.len() > MAX_SWEEP_VALUES {
            return Err(format!(
                "recipe.sweep.values must list 1..={MAX_SWEEP_VALUES} values, got {}",
                self.values.len()
            ));
        }
        let (lo, hi) = self.parameter.range();
        for (i, v) in self.values.iter().enumerate() {
            if !(v.is_finite() && *v >= lo && *v <= hi) {
                return Err(format!(
                    "recipe.sweep.values[{i}] = {v} is outside [{lo}, {hi}] for {}",
                    self.parameter.name()
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_parse_by_name_and_values_are_checked() {
        for p in SweepParameter::ALL {
            let text = format!(r#"{{"parameter": "{}", "values": [1]}}"#, p.name());
            let s: Sweep = serde_json::from_str(&text).unwrap();
            assert_eq!(s.parameter, p);
            assert_eq!(serde_json::to_value(p).unwrap(), p.name());
        }
        let err = serde_json::from_str::<Sweep>(r#"{"parameter": "sun.height", "values": [1]}"#)
            .unwrap_err();
        assert!(err.to_string().contains("sun.elevation_deg"), "{err}");
        let s: Sweep =
            serde_json::from_str(r#"{"parameter": "sun.elevation_deg", "values": [10, 95]}"#)
                .unwrap();
        assert!(
            s.validate()
                .unwrap_err()
                .contains("recipe.sweep.values[1] = 95")
        );
        let s = Sweep {
            parameter: SweepParameter::SunKelvin,
            values: vec![],
        };
        assert!(s.validate().unwrap_err().contains("recipe.sweep.values"));
        let s = Sweep {
            parameter: SweepParameter::AmbientIntensity,
            values: vec![0.1, 0.5],
        };
        assert!(s.validate().is_ok());
    }
}
