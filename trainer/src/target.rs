//! What the network predicts (distance or x, y, z) and how targets are normalised.

use dataset::reader::PairSummary;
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
    /// The target's disparity as a fraction of the view's width, `(fx / W)·B / Z` — camera 2's
    /// focal length over its image width, the rig's baseline, the distance from camera 2: the
    /// same number at any resolution, and with a pair's own camera and baseline it gives the
    /// distance back exactly, `Z = (fx / W)·B / answer` ([`RigScale`]). Times the input's view
    /// width it is the disparity, in input pixels, of a target that far straight ahead. Pairs
    /// of the parallel rig only.
    Disparity,
}

impl Target {
    /// Values per sample.
    pub fn outputs(self) -> usize {
        match self {
            Target::Distance | Target::Disparity => 1,
            Target::XyzWorld | Target::XyzCamera => 3,
        }
    }

    /// Whether the value can be taken from `index.jsonl` without opening the label.
    pub fn from_index_only(self) -> bool {
        self == Target::Distance
    }

    /// The target values of the pair whose label (read from `path`) is `label`: metres, or
    /// for the disparity a fraction of the view width.
    pub fn values(self, label: &PairSummary, path: &std::path::Path) -> Result<Vec<f64>> {
        let cam2 = &label.cameras[1];
        Ok(match self {
            Target::Distance => vec![label.distance_m],
            Target::XyzWorld => cam2.target_offset_world.to_vec(),
            Target::XyzCamera => cam2.target_in_cam.to_vec(),
            Target::Disparity => {
                vec![RigScale::of_label(label, path)?.disparity_per_width(label.distance_m)]
            }
        })
    }
}

/// What turns a disparity answer into metres: a camera's focal length over its image width and
/// a rig's baseline. `Z = fx_per_width · baseline_m / disparity_per_width`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RigScale {
    /// `fx / W` of the camera the views were taken with (after any photo steps).
    pub fx_per_width: f64,
    /// Distance between the two camera centres, metres.
    pub baseline_m: f64,
}

impl RigScale {
    /// Camera 2's `fx / W` and the rig's baseline from a pair's label (read from `path`).
    /// Only the parallel rig has a disparity `fx·B/Z` along its rows.
    pub fn of_label(label: &PairSummary, path: &std::path::Path) -> Result<RigScale> {
        let invalid = |what: String| Error::Invalid(format!("{}: {what}", path.display()));
        let rig = label.rig.as_ref().ok_or_else(|| {
            invalid("the disparity target needs the label's rig (kind and baseline)".into())
        })?;
        if rig.kind != "parallel" {
            return Err(invalid(format!(
                "the disparity target needs pairs of the parallel rig; this pair is of the {}                  rig (train it with --target distance)",
                rig.kind
            )));
        }
        let baseline_m = rig
            .baseline_m
            .filter(|b| b.is_finite() && *b > 0.0)
            .ok_or_else(|| invalid("rig.baseline_m is missing or not > 0".into()))?;
        let cam2 = &label.cameras[1];
        let fx = cam2
            .k
            .get(0)
            .and_then(|row| row.get(0))
            .and_then(serde_json::Value::as_f64)
            .filter(|f| f.is_finite() && *f > 0.0)
            .ok_or_else(|| invalid("cameras[1].K[0][0] (fx) is missing or not > 0".into()))?;
        let width = f64::from(cam2.image_size.width);
        if width < 1.0 {
            return Err(invalid("cameras[1].image_size.width is 0".into()));
        }
        Ok(RigScale {
            fx_per_width: fx / width,
            baseline_m,
        })
    }

    /// The distance a disparity (fraction of the view width) means on this rig, metres.
    pub fn distance_m(&self, disparity_per_width: f64) -> f64 {
        self.fx_per_width * self.baseline_m / disparity_per_width
    }

    /// The disparity (fraction of the view width) of a target `distance_m` away.
    pub fn disparity_per_width(&self, distance_m: f64) -> f64 {
        self.fx_per_width * self.baseline_m / distance_m
    }
}

/// Camera-2 axes to world axes for one pair: `R_world_to_camᵀ · v`, with camera 2's rotation
/// from the label — the attitude a drone knows from its IMU and compass, not a fact about
/// the target. Lets a camera-axes run report errors along the thesis's world x, y, z.
pub fn camera2_to_world(
    label: &PairSummary,
    path: &std::path::Path,
    v: &[f64],
) -> Result<[f64; 3]> {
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

/// Smallest normalisation scale, metres (or, for outputs in log space, natural-log units: 1 %).
const MIN_SCALE_M: f64 = 0.01;

/// Values below this (metres) count as this before a logarithm is taken: 1 mm.
const LOG_FLOOR_M: f64 = 1e-3;

/// Bounds of the exponent of a log-space output (metres = e^(offset + scale·y)): keeps e^… finite
/// and > 0 in `f32` and `f64` however far the network's output is driven (e^−50 ≈ 2·10⁻²² m).
pub const LOG_EXPONENT_LIMIT: f64 = 50.0;

impl Target {
    /// Per output: whether the quantity is positive whatever the scene — the distance, and the
    /// forward component z of camera axes (a target the camera sees is in front of it). Such
    /// outputs are parameterised so that no network output can make them ≤ 0 (see
    /// `Normalisation::fit`). World-axes offsets have no sign of their own.
    pub fn positive_outputs(self) -> Vec<bool> {
        match self {
            Target::Distance | Target::Disparity => vec![true],
            Target::XyzWorld => vec![false; 3],
            Target::XyzCamera => vec![false, false, true],
        }
    }
}

/// Per-output normalisation. Affine outputs: `normalised = (metres − offset) / scale`. Log-space
/// outputs (`log[i]`): `normalised = (ln metres − offset) / scale`, i.e. the network predicts the
/// normalised logarithm and `metres = e^(offset + scale·y)` is > 0 for every output `y`, and
/// squared errors of `y` are relative errors (as MAPE is). Chosen from the training set so that
/// targets sit well inside the output activation's range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Normalisation {
    /// Subtracted first, metres (log-space outputs: natural-log units of metres).
    pub offset: Vec<f64>,
    /// Divided by next, metres (log-space outputs: natural-log units).
    pub scale: Vec<f64>,
    /// Per output: whether it is parameterised in log space. Absent in runs trained before this
    /// existed: every output affine, exactly as they were trained.
    #[serde(default)]
    pub log: Vec<bool>,
}

/// `(offset, scale)` mapping `values` into the activation's range (see [`Normalisation::fit`]).
fn affine_fit(values: &[f64], (lo, hi): (f64, f64)) -> (f64, f64) {
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let std = (values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / n).sqrt();
    // Never divide by less than a centimetre: a target that is constant up to float
    // noise (x, y in camera axes when the cameras aim at the target) would otherwise be
    // blown up into noise the loss chases.
    let spread = (max - min).max(MIN_SCALE_M);
    match (lo.is_finite(), hi.is_finite()) {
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
    }
}

impl Normalisation {
    /// Statistics of the training targets (`samples` rows of `outputs` values) for an output
    /// layer with this activation. Bounded activations get min–max scaling into the inner 90 %
    /// of their range (so the thesis's sigmoid saturation cannot happen); one-sided ones into
    /// `[0.1, 1]`; linear outputs get mean/standard deviation.
    ///
    /// An output marked in `positive` (see [`Target::positive_outputs`]) whose affine map could
    /// reach 0 m or less — always for a linear output, for the others when the activation's
    /// floor maps below 0 m — is fitted in log space instead, so it is > 0 by construction.
    pub fn fit(
        targets: &[Vec<f64>],
        outputs: usize,
        activation: Activation,
        positive: &[bool],
    ) -> Result<Self> {
        if targets.is_empty() {
            return Err(Error::Invalid(
                "no training samples to normalise targets".into(),
            ));
        }
        let range = activation.range();
        let mut offset = Vec::with_capacity(outputs);
        let mut scale = Vec::with_capacity(outputs);
        let mut log = Vec::with_capacity(outputs);
        for k in 0..outputs {
            let col: Vec<f64> = targets.iter().map(|t| t[k]).collect();
            let (o, s) = affine_fit(&col, range);
            // The smallest value the affine map can give: −∞ for a linear output.
            let floor_positive = o + range.0 * s > 0.0;
            if positive.get(k).copied().unwrap_or(false) && !floor_positive {
                let logs: Vec<f64> = col.iter().map(|v| v.max(LOG_FLOOR_M).ln()).collect();
                let (o, s) = affine_fit(&logs, range);
                offset.push(o);
                scale.push(s);
                log.push(true);
            } else {
                offset.push(o);
                scale.push(s);
                log.push(false);
            }
        }
        Ok(Self { offset, scale, log })
    }

    /// Whether output `i` is in log space.
    pub fn is_log(&self, i: usize) -> bool {
        !self.log.is_empty() && self.log[i % self.log.len()]
    }

    /// Metres to normalised.
    pub fn normalise(&self, metres: &[f64]) -> Vec<f32> {
        metres
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let v = if self.is_log(i) {
                    v.max(LOG_FLOOR_M).ln()
                } else {
                    v
                };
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
                let a = v as f64 * self.scale[i % self.scale.len()]
                    + self.offset[i % self.offset.len()];
                if self.is_log(i) {
                    a.clamp(-LOG_EXPONENT_LIMIT, LOG_EXPONENT_LIMIT).exp()
                } else {
                    a
                }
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

    /// The disparity of a parallel-rig label is `(fx/W)·B/Z`, and the rig scale turns it back;
    /// labels without a parallel rig, a baseline or a focal length are refused by name.
    #[test]
    fn disparity_values_come_from_the_labels_camera_and_baseline() {
        let cam = r#"{"image": "a.png", "image_size": {"width": 160, "height": 120},
            "K": [[200, 0, 79.5], [0, 200, 59.5], [0, 0, 1]],
            "R_world_to_cam": [[1, 0, 0], [0, 1, 0], [0, 0, 1]],
            "t_world_to_cam": [0, 0, 0], "position_world": [0, 0, 0],
            "target_in_cam": [0, 0, 4], "target_offset_world": [0, 0, 4], "distance_m": 4}"#;
        let label_with = |rig: &str| {
            format!(
                r#"{{"schema": "parallax.pair/1", "index": 0, "seed": 1, "conventions": "",
                "target": {{"name": "t", "center_world": [0, 0, 4], "size_m": 0.1}},
                "cameras": [{cam}, {cam}], "distance_m": 4{rig}}}"#
            )
        };
        let path = std::path::Path::new("labels/000000.json");
        let parse = |text: String| dataset::reader::parse_label(text.as_bytes(), path).unwrap();
        let label = parse(label_with(
            r#", "rig": {"kind": "parallel", "baseline_m": 0.5}"#,
        ));
        let v = Target::Disparity.values(&label, path).unwrap();
        // fx/W = 200/160 = 1.25; 1.25 · 0.5 / 4 = 0.15625 of the width: 25 px at 160 px.
        assert_eq!(v, vec![0.15625]);
        let rig = RigScale::of_label(&label, path).unwrap();
        assert_eq!(rig.distance_m(v[0]), 4.0);
        for (rig, needle) in [
            ("", "rig"),
            (
                r#", "rig": {"kind": "converged", "baseline_m": 0.5}"#,
                "parallel rig",
            ),
            (r#", "rig": {"kind": "parallel"}"#, "baseline_m"),
            (
                r#", "rig": {"kind": "parallel", "baseline_m": 0}"#,
                "baseline_m",
            ),
        ] {
            let e = Target::Disparity
                .values(&parse(label_with(rig)), path)
                .unwrap_err()
                .to_string();
            assert!(
                e.contains("000000.json") && e.contains(needle),
                "{rig}: {e}"
            );
        }
        let no_fx = label_with(r#", "rig": {"kind": "parallel", "baseline_m": 0.5}"#)
            .replace("[[200, 0, 79.5]", "[[0, 0, 79.5]");
        let e = Target::Disparity
            .values(&parse(no_fx), path)
            .unwrap_err()
            .to_string();
        assert!(e.contains("K[0][0]"), "{e}");
    }

    #[test]
    fn sigmoid_targets_stay_inside_the_range() {
        let t: Vec<Vec<f64>> = [2.0, 4.0, 10.0].iter().map(|&v| vec![v]).collect();
        let n = Normalisation::fit(&t, 1, Activation::Sigmoid, &[false]).unwrap();
        let z = n.normalise(&[2.0, 10.0]);
        assert!(
            (z[0] - 0.05).abs() < 1e-6 && (z[1] - 0.95).abs() < 1e-6,
            "{z:?}"
        );
        let back = n.denormalise(&z);
        assert!((back[1] - 10.0).abs() < 1e-5);
        let n = Normalisation::fit(&t, 1, Activation::Linear, &[false]).unwrap();
        assert!((n.offset[0] - 16.0 / 3.0).abs() < 1e-12);
        // A constant (or float-noise) target keeps a scale of at least 1 cm.
        let noise: Vec<Vec<f64>> = [1e-17, -2e-17, 3e-17].iter().map(|&v| vec![v]).collect();
        let n = Normalisation::fit(&noise, 1, Activation::Linear, &[false]).unwrap();
        assert_eq!(n.scale[0], 0.01);
        assert!(n.normalise(&[0.005])[0] < 0.6);
        let n = Normalisation::fit(&noise, 1, Activation::Sigmoid, &[false]).unwrap();
        assert!((n.scale[0] - 0.01 / 0.9).abs() < 1e-12);
        let n = Normalisation::fit(&t, 1, Activation::Relu, &[false]).unwrap();
        let z = n.normalise(&[2.0, 10.0]);
        assert!(
            (z[0] - 0.1).abs() < 1e-6 && (z[1] - 1.0).abs() < 1e-6,
            "{z:?}"
        );
    }

    #[test]
    fn positive_targets_stay_positive_however_far_the_output_goes() {
        let t: Vec<Vec<f64>> = [1.0, 2.0, 4.0].iter().map(|&v| vec![v]).collect();
        let n = Normalisation::fit(&t, 1, Activation::Linear, &[true]).unwrap();
        assert_eq!(n.log, vec![true]);
        // Mean and standard deviation of ln d: ln 2 and ln 2 · √(2/3).
        let ln2 = 2f64.ln();
        assert!((n.offset[0] - ln2).abs() < 1e-12, "{n:?}");
        assert!(
            (n.scale[0] - ln2 * (2.0f64 / 3.0).sqrt()).abs() < 1e-12,
            "{n:?}"
        );
        let z = n.normalise(&[2.0, 4.0]);
        assert!(z[0].abs() < 1e-6, "{z:?}");
        let back = n.denormalise(&z);
        assert!(
            (back[0] - 2.0).abs() < 1e-5 && (back[1] - 4.0).abs() < 1e-5,
            "{back:?}"
        );
        // Errors are relative: y ± 1 is the same factor at any distance.
        let up = n.denormalise(&[z[0] + 1.0, z[1] + 1.0]);
        assert!((up[0] / 2.0 - up[1] / 4.0).abs() < 1e-5, "{up:?}");
        // An output driven far negative (or to −∞) is still a positive, finite distance.
        for y in [-1e3f32, -1e30, f32::NEG_INFINITY] {
            let d = n.denormalise(&[y])[0];
            assert!(d > 0.0 && d < 1e-20, "{y} → {d}");
        }
        assert!(n.denormalise(&[f32::INFINITY])[0].is_finite());
        // Camera axes: only the forward z is positive by construction.
        let xyz: Vec<Vec<f64>> = (0..4)
            .map(|i| vec![0.1 * i as f64 - 0.2, 0.05, 2.0 + i as f64])
            .collect();
        let n = Normalisation::fit(
            &xyz,
            3,
            Activation::Linear,
            &Target::XyzCamera.positive_outputs(),
        )
        .unwrap();
        assert_eq!(n.log, vec![false, false, true]);
        let p = n.denormalise(&[-1e3, -1e3, -1e3]);
        assert!(p[0] < 0.0 && p[2] > 0.0, "{p:?}");
        // A sigmoid whose floor stays above 0 m keeps the affine map (the thesis-a setup);
        // a relu whose floor would reach below 0 m goes to log space.
        let thesis: Vec<Vec<f64>> = [0.6, 8.6].iter().map(|&v| vec![v]).collect();
        let n = Normalisation::fit(&thesis, 1, Activation::Sigmoid, &[true]).unwrap();
        assert_eq!(n.log, vec![false]);
        assert!(n.denormalise(&[0.0])[0] > 0.0);
        let n = Normalisation::fit(&thesis, 1, Activation::Relu, &[true]).unwrap();
        assert_eq!(n.log, vec![true]);
        assert!(n.denormalise(&[0.0])[0] > 0.0);
    }

    #[test]
    fn configs_without_the_log_field_stay_affine() {
        let n: Normalisation =
            serde_json::from_str(r#"{"offset": [3.0], "scale": [2.0]}"#).unwrap();
        assert!(n.log.is_empty());
        assert_eq!(n.denormalise(&[-2.0]), vec![-1.0]);
        assert_eq!(n.normalise(&[5.0]), vec![1.0]);
    }
}
