//! What the network predicts (distance or x, y, z) and how targets are normalised.

use dataset::reader::PairLabel;
use serde::{Deserialize, Serialize};

use crate::model::Activation;
use crate::{Error, Result};

/// The quantity a run learns.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Target {
    /// Distance from camera 2 to the target centre, metres (the thesis's first network).
    Distance,
    /// Target centre minus camera-2 centre in world axes, metres (the thesis's x, y, z).
    XyzWorld,
    /// Target centre in camera 2's OpenCV axes (x right, y down, z forward), metres.
    XyzCamera,
}

impl Target {
    /// Values per sample.
    pub fn outputs(self) -> usize {
        match self {
            Target::Distance => 1,
            Target::XyzWorld | Target::XyzCamera => 3,
        }
    }

    /// Whether the value can be taken from `index.jsonl` without opening the label.
    pub fn from_index_only(self) -> bool {
        self == Target::Distance
    }

    /// The target values of a pair, metres.
    pub fn values(self, label: &PairLabel) -> Vec<f64> {
        let cam2 = &label.cameras[1];
        match self {
            Target::Distance => vec![label.distance_m],
            Target::XyzWorld => cam2.target_offset_world.to_vec(),
            Target::XyzCamera => cam2.target_in_cam.to_vec(),
        }
    }
}

/// Camera-2 axes to world axes for one pair: `R_world_to_camᵀ · v`, with camera 2's rotation
/// from the label — the attitude a drone knows from its IMU and compass, not a fact about
/// the target. Lets a camera-axes run report errors along the thesis's world x, y, z.
pub fn camera2_to_world(label: &PairLabel, path: &std::path::Path, v: &[f64]) -> Result<[f64; 3]> {
    let bad = || {
        Error::Invalid(format!(
            "{}: cameras[1].R_world_to_cam is not a 3×3 matrix of numbers",
            path.display()
        ))
    };
    let rows = label.cameras[1].r_world_to_cam.as_array().ok_or_else(bad)?;
    if rows.len() != 3 || v.len() != 3 {
        return Err(bad());
    }
    let mut r = [[0.0f64; 3]; 3];
    for (i, row) in rows.iter().enumerate() {
        let row = row.as_array().filter(|r| r.len() == 3).ok_or_else(bad)?;
        for (j, x) in row.iter().enumerate() {
            r[i][j] = x.as_f64().ok_or_else(bad)?;
        }
    }
    Ok(std::array::from_fn(|j| {
        (0..3).map(|i| r[i][j] * v[i]).sum()
    }))
}

/// Smallest normalisation scale, metres.
const MIN_SCALE_M: f64 = 0.01;

/// Affine per-output normalisation `normalised = (metres − offset) / scale`, chosen from the
/// training set so that targets sit well inside the output activation's range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Subtracted first, metres.
    pub offset: Vec<f64>,
    /// Divided by next, metres.
    pub scale: Vec<f64>,
}

impl Normalisation {
    /// Statistics of the training targets (`samples` rows of `outputs` values) for an output
    /// layer with this activation. Bounded activations get min–max scaling into the inner 90 %
    /// of their range (so the thesis's sigmoid saturation cannot happen); one-sided ones into
    /// `[0.1, 1]`; linear outputs get mean/standard deviation.
    pub fn fit(targets: &[Vec<f64>], outputs: usize, activation: Activation) -> Result<Self> {
        if targets.is_empty() {
            return Err(Error::Invalid(
                "no training samples to normalise targets".into(),
            ));
        }
        let (lo, hi) = activation.range();
        let mut offset = Vec::with_capacity(outputs);
        let mut scale = Vec::with_capacity(outputs);
        for k in 0..outputs {
            let col = targets.iter().map(|t| t[k]);
            let min = col.clone().fold(f64::INFINITY, f64::min);
            let max = col.clone().fold(f64::NEG_INFINITY, f64::max);
            let n = targets.len() as f64;
            let mean = col.clone().sum::<f64>() / n;
            let std = (col.map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
            // Never divide by less than a centimetre: a target that is constant up to float
            // noise (x, y in camera axes when the cameras aim at the target) would otherwise be
            // blown up into noise the loss chases.
            let spread = (max - min).max(MIN_SCALE_M);
            let (o, s) = match (lo.is_finite(), hi.is_finite()) {
                (true, true) => {
                    // [min, max] → [lo + 5 %, hi − 5 %] of the range.
                    let s = spread / (0.9 * (hi - lo));
                    (min - (lo + 0.05 * (hi - lo)) * s, s)
                }
                (true, false) => {
                    // [min, max] → [lo + 0.1·…, lo + 1]: stays clear of the floor.
                    let s = spread / 0.9;
                    (min - (lo + 0.1) * s, s)
                }
                _ => (mean, std.max(MIN_SCALE_M)),
            };
            offset.push(o);
            scale.push(s);
        }
        Ok(Self { offset, scale })
    }

    /// Metres to normalised.
    pub fn normalise(&self, metres: &[f64]) -> Vec<f32> {
        metres
            .iter()
            .enumerate()
            .map(|(i, v)| {
                ((v - self.offset[i % self.offset.len()]) / self.scale[i % self.scale.len()]) as f32
            })
            .collect()
    }

    /// Normalised to metres.
    pub fn denormalise(&self, values: &[f32]) -> Vec<f64> {
        values
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                v as f64 * self.scale[i % self.scale.len()] + self.offset[i % self.offset.len()]
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn camera_axes_turn_into_world_axes() {
        // Camera looking along world +x: camera x = world −y, y = world −z, z = world +x.
        let cam = r#"{"image": "a.png", "image_size": {"width": 4, "height": 4},
            "K": [[1, 0, 2], [0, 1, 2], [0, 0, 1]],
            "R_world_to_cam": [[0, -1, 0], [0, 0, -1], [1, 0, 0]],
            "t_world_to_cam": [0, 0, 0], "position_world": [0, 0, 0],
            "target_in_cam": [0, 0, 1], "target_offset_world": [1, 0, 0], "distance_m": 1}"#;
        let text = format!(
            r#"{{"schema": "parallax.pair/1", "index": 0, "seed": 1, "conventions": "",
            "target": {{"name": "t", "center_world": [1, 0, 0], "size_m": 0.1}},
            "cameras": [{cam}, {cam}], "distance_m": 1}}"#
        );
        let path = std::path::Path::new("labels/000000.json");
        let label = dataset::reader::parse_label(text.as_bytes(), path).unwrap();
        let w = camera2_to_world(&label, path, &[0.1, -0.05, 4.0]).unwrap();
        assert_eq!(w, [4.0, -0.1, 0.05]);
        let broken = text.replace(
            "[[0, -1, 0], [0, 0, -1], [1, 0, 0]]",
            "[[0, -1], [0, 0, -1], [1, 0, 0]]",
        );
        let label = dataset::reader::parse_label(broken.as_bytes(), path).unwrap();
        let e = camera2_to_world(&label, path, &[0.0; 3])
            .unwrap_err()
            .to_string();
        assert!(e.contains("000000.json") && e.contains("3×3"), "{e}");
    }

    #[test]
    fn sigmoid_targets_stay_inside_the_range() {
        let t: Vec<Vec<f64>> = [2.0, 4.0, 10.0].iter().map(|&v| vec![v]).collect();
        let n = Normalisation::fit(&t, 1, Activation::Sigmoid).unwrap();
        let z = n.normalise(&[2.0, 10.0]);
        assert!(
            (z[0] - 0.05).abs() < 1e-6 && (z[1] - 0.95).abs() < 1e-6,
            "{z:?}"
        );
        let back = n.denormalise(&z);
        assert!((back[1] - 10.0).abs() < 1e-5);
        let n = Normalisation::fit(&t, 1, Activation::Linear).unwrap();
        assert!((n.offset[0] - 16.0 / 3.0).abs() < 1e-12);
        // A constant (or float-noise) target keeps a scale of at least 1 cm.
        let noise: Vec<Vec<f64>> = [1e-17, -2e-17, 3e-17].iter().map(|&v| vec![v]).collect();
        let n = Normalisation::fit(&noise, 1, Activation::Linear).unwrap();
        assert_eq!(n.scale[0], 0.01);
        assert!(n.normalise(&[0.005])[0] < 0.6);
        let n = Normalisation::fit(&noise, 1, Activation::Sigmoid).unwrap();
        assert!((n.scale[0] - 0.01 / 0.9).abs() < 1e-12);
        let n = Normalisation::fit(&t, 1, Activation::Relu).unwrap();
        let z = n.normalise(&[2.0, 10.0]);
        assert!(
            (z[0] - 0.1).abs() < 1e-6 && (z[1] - 1.0).abs() < 1e-6,
            "{z:?}"
        );
    }
}
