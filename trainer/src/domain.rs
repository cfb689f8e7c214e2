//! What a run's training data looked like — the distances, image sizes, camera intrinsics and
//! rigs of its pairs, read from their labels at train time and kept in `config.json` — and the
//! checks `eval` and `predict` make against it: an answer outside the distances the network saw,
//! an input of another size, aspect or camera, a rig it was never trained on.
//!
//! Intrinsics are compared scaled to the image size (`fx/width`, `fy/height`, and the principal
//! point as a fraction of the image, `(cx + ½)/width`, `(cy + ½)/height`, pixel centres at
//! integers), which a resize leaves unchanged: the same camera rendered at another size is the
//! same camera. A different aspect ratio is reported on its own.

use dataset::reader::{PairEntry, PairSummary};
use serde::{Deserialize, Serialize};

use crate::loader::Sample;
use crate::target::RigScale;
use crate::{Error, Result, Target};

/// One intrinsics comparison: its name, the input's and the training data's (min, max) range,
/// and the tolerance as a function of the value.
type IntrinsicsCheck<'a> = (&'a str, [f64; 2], [f64; 2], &'a dyn Fn(f64) -> f64);

/// Relative tolerance on aspect ratios (a pixel of rounding at small sizes stays inside).
const ASPECT_TOLERANCE: f64 = 0.01;
/// Relative tolerance on `fx/width` and `fy/height`.
const FOCAL_TOLERANCE: f64 = 0.02;
/// Absolute tolerance on the principal point as a fraction of the image.
const CENTRE_TOLERANCE: f64 = 0.02;

/// Camera intrinsics of a set of pairs, each `[min, max]` over every camera of every pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IntrinsicsRange {
    /// Focal length along x, pixels.
    pub fx_px: [f64; 2],
    /// Focal length along y, pixels.
    pub fy_px: [f64; 2],
    /// Principal point x, pixels (pixel (0,0)'s centre at 0).
    pub cx_px: [f64; 2],
    /// Principal point y, pixels.
    pub cy_px: [f64; 2],
    /// `fx / width`: the horizontal field of view, whatever the image size.
    pub fx_per_width: [f64; 2],
    /// `fy / height`.
    pub fy_per_height: [f64; 2],
    /// `(cx + 0.5) / width`: the principal point as a fraction of the width (0.5 = centred).
    pub cx_fraction: [f64; 2],
    /// `(cy + 0.5) / height`.
    pub cy_fraction: [f64; 2],
}

impl IntrinsicsRange {
    /// The middle of the recorded camera at a `width × height` image: focal lengths and
    /// principal point scaled from `fx/width`, `fy/height` and the centre fractions.
    pub fn camera_at(&self, width: u32, height: u32) -> scenes::Intrinsics {
        let mid = |r: [f64; 2]| 0.5 * (r[0] + r[1]);
        let (w, h) = (f64::from(width), f64::from(height));
        scenes::Intrinsics {
            width,
            height,
            fx: mid(self.fx_per_width) * w,
            fy: mid(self.fy_per_height) * h,
            cx: mid(self.cx_fraction) * w - 0.5,
            cy: mid(self.cy_fraction) * h - 0.5,
        }
    }
}

/// Image sizes and cameras of a set of pairs (both views), each `[min, max]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ImageFacts {
    /// Width, pixels.
    pub width_px: [u32; 2],
    /// Height, pixels.
    pub height_px: [u32; 2],
    /// Width / height.
    pub aspect: [f64; 2],
    /// Intrinsics, when known (labels with a pinhole `K`; photos with `--K`, `--calibration`
    /// or `--lens`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub intrinsics: Option<IntrinsicsRange>,
}

/// What the training pairs of a run looked like (`config.json` → `training_data`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainingData {
    /// Training pairs surveyed.
    pub pairs: usize,
    /// Distance from camera 2 to the target, metres, `[min, max]`.
    pub distance_m: [f64; 2],
    /// Image sizes and intrinsics.
    pub images: ImageFacts,
    /// The labels' rig kinds (`converged`, `parallel`, `calibration`), sorted; empty when the
    /// labels do not record a rig.
    pub rigs: Vec<String>,
    /// The rigs' baselines, metres, `[min, max]` (absent in runs made before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub baseline_m: Option<[f64; 2]>,
    /// Whether both cameras of every training pair stood equally far from the target (to a
    /// millimetre): a rig aimed from its centre, as the parallel rig is. A pair's mirror image
    /// then has the same distance, which is what lets inference average the two
    /// ([`crate::infer::Trained::mirror_average`]). Absent in runs made before it was recorded.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cameras_equidistant: Option<bool>,
    /// Disparity runs ([`Target::Disparity`]): the training targets' disparities as fractions
    /// of the view width, `[min, max]` — the range the network can tell, whatever the rig.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub disparity_per_width: Option<[f64; 2]>,
}

/// Baselines within this fraction of each other count as one: the rounding of camera
/// positions in the labels.
const BASELINE_TOLERANCE: f64 = 0.01;

/// One thing about an input that the training data did not cover.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Warning {
    /// `outside_training_range`, `image_size`, `aspect`, `intrinsics`, `camera_unknown` (photos
    /// answered as if taken with the training camera) or `baseline` (an answer for an assumed
    /// baseline: photos without one, or a disparity run's pair).
    pub kind: &'static str,
    /// What differs, in words.
    pub message: String,
    /// The input's value(s).
    pub input: serde_json::Value,
    /// The training data's.
    pub training: serde_json::Value,
}

/// How many predictions fall outside the training data's distance range.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OutsideRange {
    /// Predictions outside `[min, max]`.
    pub count: usize,
    /// Of them, below the minimum.
    pub below: usize,
    /// Of them, above the maximum.
    pub above: usize,
    /// Predictions checked.
    pub of: usize,
    /// The training data's distance range, metres.
    pub training_distance_m: [f64; 2],
    /// The line printed by `eval`.
    pub message: String,
}

/// The image sizes, intrinsics and rigs of some pairs.
#[derive(Debug, Clone, PartialEq)]
pub struct Survey {
    /// Image facts (`None` for no pairs).
    pub images: Option<ImageFacts>,
    /// Rig kinds, sorted and distinct.
    pub rigs: Vec<String>,
    /// Baselines, metres, `[min, max]` (`None` when no label records one).
    pub baseline_m: Option<[f64; 2]>,
    /// Every pair's two cameras are equally far from its target (see
    /// [`TrainingData::cameras_equidistant`]); `true` for no pairs.
    pub cameras_equidistant: bool,
}

/// How close camera 1's and camera 2's distances to the target must be to count as equal: a
/// millimetre, far below what the networks resolve and far above the labels' rounding.
const EQUIDISTANT_M: f64 = 1e-3;

fn widen<T: PartialOrd + Copy>(span: &mut Option<[T; 2]>, v: T) {
    match span {
        None => *span = Some([v, v]),
        Some([lo, hi]) => {
            if v < *lo {
                *lo = v;
            }
            if v > *hi {
                *hi = v;
            }
        }
    }
}

/// `fx, fy, cx, cy` of a `[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]` matrix, if it is one.
fn pinhole(k: &serde_json::Value) -> Option<[f64; 4]> {
    let rows = k.as_array().filter(|r| r.len() == 3)?;
    let at = |i: usize, j: usize| rows[i].as_array().and_then(|r| r.get(j)?.as_f64());
    let v = [at(0, 0)?, at(1, 1)?, at(0, 2)?, at(1, 2)?];
    (v.iter().all(|x| x.is_finite()) && v[0] > 0.0 && v[1] > 0.0).then_some(v)
}

/// Accumulates [`ImageFacts`] one camera at a time.
#[derive(Default)]
struct FactsBuilder {
    width: Option<[u32; 2]>,
    height: Option<[u32; 2]>,
    aspect: Option<[f64; 2]>,
    k: [Option<[f64; 2]>; 8],
    cameras: usize,
    with_k: usize,
}

impl FactsBuilder {
    fn add(&mut self, width: u32, height: u32, k: Option<[f64; 4]>) {
        self.cameras += 1;
        widen(&mut self.width, width);
        widen(&mut self.height, height);
        widen(
            &mut self.aspect,
            f64::from(width) / f64::from(height.max(1)),
        );
        if let Some([fx, fy, cx, cy]) = k {
            self.with_k += 1;
            let (w, h) = (f64::from(width.max(1)), f64::from(height.max(1)));
            let values = [
                fx,
                fy,
                cx,
                cy,
                fx / w,
                fy / h,
                (cx + 0.5) / w,
                (cy + 0.5) / h,
            ];
            for (span, v) in self.k.iter_mut().zip(values) {
                widen(span, v);
            }
        }
    }

    fn finish(self) -> Option<ImageFacts> {
        let (width_px, height_px, aspect) = (self.width?, self.height?, self.aspect?);
        // Intrinsics only when every camera has them: a partial range would hide the rest.
        let intrinsics = (self.with_k == self.cameras)
            .then(|| {
                let [a, b, c, d, e, f, g, h] = self.k;
                Some(IntrinsicsRange {
                    fx_px: a?,
                    fy_px: b?,
                    cx_px: c?,
                    cy_px: d?,
                    fx_per_width: e?,
                    fy_per_height: f?,
                    cx_fraction: g?,
                    cy_fraction: h?,
                })
            })
            .flatten();
        Some(ImageFacts {
            width_px,
            height_px,
            aspect,
            intrinsics,
        })
    }
}

impl ImageFacts {
    /// One image of `width × height` with these intrinsics (`fx, fy, cx, cy`, pixels).
    pub fn single(width: u32, height: u32, k: Option<[f64; 4]>) -> ImageFacts {
        let mut b = FactsBuilder::default();
        b.add(width, height, k);
        // One camera always gives facts.
        b.finish().unwrap_or(ImageFacts {
            width_px: [width; 2],
            height_px: [height; 2],
            aspect: [1.0; 2],
            intrinsics: None,
        })
    }

    fn size_text(&self) -> String {
        let [w0, w1] = self.width_px;
        let [h0, h1] = self.height_px;
        let size = if w0 == w1 && h0 == h1 {
            format!("{w0}x{h0}")
        } else {
            format!("{w0}x{h0} to {w1}x{h1}")
        };
        format!("{size} (aspect {})", span_text(self.aspect, 2))
    }

    fn size_json(&self) -> serde_json::Value {
        serde_json::json!({
            "width_px": self.width_px, "height_px": self.height_px, "aspect": self.aspect
        })
    }

    /// What differs between `input` and these (training) facts: aspect ratio (or, with the
    /// same aspect, the size) and the intrinsics scaled to the image size. `what` names the
    /// input in the messages ("input", "the evaluated data").
    pub fn differences(&self, input: &ImageFacts, what: &str) -> Vec<Warning> {
        let mut out = Vec::new();
        let aspect_inside = inside(input.aspect, self.aspect, |v| v * ASPECT_TOLERANCE);
        let size_inside = input.width_px[0] >= self.width_px[0]
            && input.width_px[1] <= self.width_px[1]
            && input.height_px[0] >= self.height_px[0]
            && input.height_px[1] <= self.height_px[1];
        if !aspect_inside {
            out.push(Warning {
                kind: "aspect",
                message: format!(
                    "{what} {} differs from the training data's {}",
                    input.size_text(),
                    self.size_text()
                ),
                input: input.size_json(),
                training: self.size_json(),
            });
        } else if !size_inside {
            out.push(Warning {
                kind: "image_size",
                message: format!(
                    "{what} {} has another size than the training data's {}; the aspect is \
                     the same, so the preprocessing resizes it, but fine detail differs",
                    input.size_text(),
                    self.size_text()
                ),
                input: input.size_json(),
                training: self.size_json(),
            });
        }
        if let (Some(mine), Some(theirs)) = (&self.intrinsics, &input.intrinsics) {
            let relative = |v: f64| v.abs() * FOCAL_TOLERANCE;
            let absolute = |_: f64| CENTRE_TOLERANCE;
            let checks: [IntrinsicsCheck; 4] = [
                (
                    "fx/width",
                    theirs.fx_per_width,
                    mine.fx_per_width,
                    &relative,
                ),
                (
                    "fy/height",
                    theirs.fy_per_height,
                    mine.fy_per_height,
                    &relative,
                ),
                ("cx/width", theirs.cx_fraction, mine.cx_fraction, &absolute),
                ("cy/height", theirs.cy_fraction, mine.cy_fraction, &absolute),
            ];
            let differing: Vec<_> = checks
                .iter()
                .filter(|(_, i, t, tol)| !inside(*i, *t, tol))
                .collect();
            if !differing.is_empty() {
                let parts: Vec<String> = differing
                    .iter()
                    .map(|(name, i, t, _)| {
                        format!("{name} {} vs {}", span_text(*i, 3), span_text(*t, 3))
                    })
                    .collect();
                let json = |r: &IntrinsicsRange| {
                    serde_json::json!({
                        "fx_per_width": r.fx_per_width, "fy_per_height": r.fy_per_height,
                        "cx_fraction": r.cx_fraction, "cy_fraction": r.cy_fraction,
                    })
                };
                out.push(Warning {
                    kind: "intrinsics",
                    message: format!(
                        "{what} has other camera intrinsics than the training data (scaled to \
                         the image size, input vs training): {}",
                        parts.join(", ")
                    ),
                    input: json(theirs),
                    training: json(mine),
                });
            }
        }
        out
    }
}

/// Whether `[lo, hi]` lies inside `range` widened by `tolerance(range end)` on each side.
fn inside(value: [f64; 2], range: [f64; 2], tolerance: impl Fn(f64) -> f64) -> bool {
    value[0] >= range[0] - tolerance(range[0]) && value[1] <= range[1] + tolerance(range[1])
}

/// `a` or `a–b` at `digits` decimals.
fn span_text([lo, hi]: [f64; 2], digits: usize) -> String {
    let (a, b) = (format!("{lo:.digits$}"), format!("{hi:.digits$}"));
    if a == b { a } else { format!("{a}–{b}") }
}

/// Read the labels of `pairs`: image sizes, intrinsics and rig kinds of both views.
pub fn survey<'a>(pairs: impl IntoIterator<Item = &'a PairEntry>) -> Result<Survey> {
    let mut facts = FactsBuilder::default();
    let mut rigs: Vec<String> = Vec::new();
    let mut baseline_m = None;
    let mut cameras_equidistant = true;
    for pair in pairs {
        let label: PairSummary = pair.load_label()?;
        cameras_equidistant &= match label.cameras.as_slice() {
            [one, two] => (one.distance_m - two.distance_m).abs() <= EQUIDISTANT_M,
            _ => false,
        };
        for cam in &label.cameras {
            facts.add(cam.image_size.width, cam.image_size.height, pinhole(&cam.k));
        }
        if let Some(rig) = &label.rig {
            if !rigs.contains(&rig.kind) {
                rigs.push(rig.kind.clone());
            }
            if let Some(b) = rig.baseline_m.filter(|b| b.is_finite() && *b > 0.0) {
                widen(&mut baseline_m, b);
            }
        }
    }
    rigs.sort();
    Ok(Survey {
        images: facts.finish(),
        rigs,
        baseline_m,
        cameras_equidistant,
    })
}

/// A list of rig kinds in words: "converged", "converged and parallel".
fn rigs_text(rigs: &[String]) -> String {
    match rigs {
        [] => "no recorded rig".into(),
        [one] => one.clone(),
        [rest @ .., last] => format!("{} and {last}", rest.join(", ")),
    }
}

impl TrainingData {
    /// Survey the training samples of a run learning `target` (distances from the index, the
    /// rest from the labels; disparities from the samples' targets).
    pub fn survey(train: &[Sample], target: Target) -> Result<TrainingData> {
        let mut distance: Option<[f64; 2]> = None;
        let mut disparity: Option<[f64; 2]> = None;
        for s in train {
            widen(&mut distance, s.pair.distance_m);
            if target == Target::Disparity {
                widen(&mut disparity, s.target[0]);
            }
        }
        let Survey {
            images,
            rigs,
            baseline_m,
            cameras_equidistant,
        } = survey(train.iter().map(|s| &s.pair))?;
        match (distance, images) {
            (Some(distance_m), Some(images)) => Ok(TrainingData {
                pairs: train.len(),
                distance_m,
                images,
                rigs,
                baseline_m,
                cameras_equidistant: Some(cameras_equidistant),
                disparity_per_width: disparity,
            }),
            _ => Err(Error::Invalid(
                "no training pairs to record the training data of".into(),
            )),
        }
    }

    /// One line for `train`: distances, image size, rigs.
    pub fn summary(&self) -> String {
        let [lo, hi] = self.distance_m;
        let rig = if self.rigs.is_empty() {
            "no rig in the labels".to_string()
        } else {
            format!("{} rig", rigs_text(&self.rigs))
        };
        let baseline = match self.baseline_m {
            Some([a, b]) if (b - a).abs() < 5e-3 => format!(", baseline {a:.2} m"),
            Some([a, b]) => format!(", baselines {a:.2}–{b:.2} m"),
            None => String::new(),
        };
        format!(
            "training data: distances {lo:.2}–{hi:.2} m, images {}, {rig}{baseline}",
            self.images.size_text()
        )
    }

    /// The factor that turns the network's answer into the distance for a rig of baseline
    /// `baseline_m`: `baseline_m` over the training rigs' (the middle of their range). Stereo
    /// geometry scales with the baseline — the same disparity at twice the baseline is twice the
    /// distance — so this is what the network would answer had it been trained on that rig. Runs
    /// without a recorded baseline cannot say, and say so.
    pub fn baseline_factor(&self, baseline_m: f64) -> Result<f64> {
        if !(baseline_m.is_finite() && baseline_m > 0.0) {
            return Err(Error::Invalid(format!(
                "baseline {baseline_m} m: expected a distance between the camera centres > 0"
            )));
        }
        match self.baseline_m {
            Some([lo, hi]) => Ok(baseline_m / (0.5 * (lo + hi))),
            None => Err(Error::Invalid(format!(
                "a baseline of {baseline_m} m was given, but the run records no training \
                 baseline to scale from (it was trained before parallax recorded one, or on \
                 labels without a rig); retrain it, or leave the baseline out"
            ))),
        }
    }

    /// Whether the training baselines varied (by more than [`BASELINE_TOLERANCE`]).
    pub fn baselines_vary(&self) -> bool {
        self.baseline_m
            .is_some_and(|[lo, hi]| hi - lo > BASELINE_TOLERANCE * hi)
    }

    /// The factor a distance answer needs for a pair taken with `baseline_m`, when that lies
    /// outside the training baselines (beyond [`BASELINE_TOLERANCE`]): `baseline_m` over the
    /// middle training baseline, as [`TrainingData::baseline_factor`]. `None` inside them (the
    /// network answers such pairs as it was trained to), for a baseline that is not a positive
    /// number, and for runs that record none.
    pub fn foreign_baseline_factor(&self, baseline_m: f64) -> Option<f64> {
        let [lo, hi] = self.baseline_m?;
        let inside = baseline_m >= (1.0 - BASELINE_TOLERANCE) * lo
            && baseline_m <= (1.0 + BASELINE_TOLERANCE) * hi;
        let valid = baseline_m.is_finite() && baseline_m > 0.0;
        (valid && !inside).then(|| baseline_m / (0.5 * (lo + hi)))
    }

    /// Refuse pairs of a rig the run was not trained on. `data_rigs` are the rig kinds of the
    /// input; `what` names it ("--data …", "--rig parallel"). Runs whose labels recorded no rig
    /// accept everything.
    pub fn check_rigs(&self, data_rigs: &[String], what: &str) -> Result<()> {
        if self.rigs.is_empty() {
            return Ok(());
        }
        let foreign: Vec<String> = data_rigs
            .iter()
            .filter(|r| !self.rigs.contains(r))
            .cloned()
            .collect();
        if foreign.is_empty() {
            return Ok(());
        }
        Err(Error::Invalid(format!(
            "{what} is of the {} rig, but the run was trained on the {} rig only: its answers \
             for another rig's geometry would be meaningless (train on pairs of both rigs to use \
             one network for either)",
            rigs_text(&foreign),
            rigs_text(&self.rigs)
        )))
    }

    /// The warning for one predicted distance outside the training range, if it is.
    pub fn distance_warning(&self, distance_m: f64) -> Option<Warning> {
        let [lo, hi] = self.distance_m;
        if (lo..=hi).contains(&distance_m) {
            return None;
        }
        Some(Warning {
            kind: "outside_training_range",
            message: format!(
                "the predicted distance {distance_m:.3} m is outside the training data's \
                 distance range {lo:.2}–{hi:.2} m: the network never saw such a distance, do not \
                 trust it"
            ),
            input: serde_json::json!(distance_m),
            training: serde_json::json!(self.distance_m),
        })
    }

    /// Disparity runs: the middle training camera and baseline, which turn the network's
    /// answer into the distance it meant on the training rigs (`None` for other runs, or when
    /// the run records no camera or baseline).
    pub fn reference_rig(&self) -> Option<RigScale> {
        self.disparity_per_width?;
        let k = self.images.intrinsics.as_ref()?;
        let [b_lo, b_hi] = self.baseline_m?;
        Some(RigScale {
            fx_per_width: 0.5 * (k.fx_per_width[0] + k.fx_per_width[1]),
            baseline_m: 0.5 * (b_lo + b_hi),
        })
    }

    /// What an answer assumes about the rig that took the views, as warnings: for `photos`
    /// (not renders of the training camera) whose camera is not `camera_known`, that they were
    /// taken with the training camera; without `baseline_given`, for photos or when the
    /// training baselines varied (a disparity run's pair has none of its own), that the
    /// baseline was the training rigs' middle one. A distance is only as right as these are.
    pub fn assumed_rig(
        &self,
        photos: bool,
        camera_known: bool,
        baseline_given: bool,
    ) -> Vec<Warning> {
        let mut out = Vec::new();
        if let Some(k) = self
            .images
            .intrinsics
            .as_ref()
            .filter(|_| photos && !camera_known)
        {
            let fx = 0.5 * (k.fx_per_width[0] + k.fx_per_width[1]);
            let fov = 2.0 * (0.5 / fx).atan().to_degrees();
            out.push(Warning {
                kind: "camera_unknown",
                message: format!(
                    "the photos' camera is unknown: the distance assumes they were taken with \
                     the training camera (fx {fx:.3} × the width, a {fov:.0}° horizontal field \
                     of view); give their calibration (--calibration, --K and --dist, or --lens)"
                ),
                input: serde_json::Value::Null,
                training: serde_json::json!({ "fx_per_width": k.fx_per_width }),
            });
        }
        if let Some([lo, hi]) = self.baseline_m.filter(|_| !baseline_given) {
            let varied = self.baselines_vary();
            let mid = 0.5 * (lo + hi);
            if photos || (varied && self.disparity_per_width.is_some()) {
                let whose = if varied {
                    format!("{mid:.3} m, the middle of the training rigs' {lo:.2}–{hi:.2} m")
                } else {
                    format!("the training rig's {mid:.3} m")
                };
                out.push(Warning {
                    kind: "baseline",
                    message: format!(
                        "no baseline given: the distance assumes {whose}; give the photo rig's \
                         (--baseline, or baseline_m in --calibration)"
                    ),
                    input: serde_json::Value::Null,
                    training: serde_json::json!([lo, hi]),
                });
            }
        }
        out
    }

    /// The distances the network tells on its reference rig, metres, `[min, max]`: for
    /// disparity runs those of the training disparities on [`TrainingData::reference_rig`]
    /// (wider than the training distances when the baselines varied), else the training
    /// distances.
    pub fn answer_distance_m(&self) -> [f64; 2] {
        match (self.reference_rig(), self.disparity_per_width) {
            (Some(rig), Some([d_lo, d_hi])) => [rig.distance_m(d_hi), rig.distance_m(d_lo)],
            _ => self.distance_m,
        }
    }

    /// The warning for one disparity answer (fraction of the width) outside the training
    /// disparities, in pixels of views `view_width` wide; `None` inside, or for other runs.
    pub fn disparity_warning(
        &self,
        disparity_per_width: f64,
        view_width: usize,
    ) -> Option<Warning> {
        let [lo, hi] = self.disparity_per_width?;
        if (lo..=hi).contains(&disparity_per_width) {
            return None;
        }
        let w = view_width as f64;
        Some(Warning {
            kind: "outside_training_range",
            message: format!(
                "the predicted disparity {:.2} px is outside the training data's disparity range \
                 {:.2}–{:.2} px (at the input's {view_width} px width): the network never saw \
                 such a disparity, do not trust it",
                disparity_per_width * w,
                lo * w,
                hi * w
            ),
            input: serde_json::json!(disparity_per_width * w),
            training: serde_json::json!([lo * w, hi * w]),
        })
    }

    /// How many of `distances` (the network's answers on its reference rig, see
    /// [`TrainingData::answer_distance_m`]) fall outside the range it was trained on.
    pub fn outside_range(&self, distances: &[f64]) -> OutsideRange {
        let [lo, hi] = self.answer_distance_m();
        let below = distances.iter().filter(|&&d| d.is_nan() || d < lo).count();
        let above = distances.iter().filter(|&&d| d > hi).count();
        let count = below + above;
        let of = distances.len();
        let range = match self.disparity_per_width {
            Some(_) => format!("{lo:.2}–{hi:.2} m (its disparities, on the middle training rig)"),
            None => format!("{lo:.2}–{hi:.2} m"),
        };
        let message = if count == 0 {
            format!(
                "none of the {of} predictions is outside the training data's distance range {range}"
            )
        } else {
            format!(
                "{count} of {of} predictions ({:.1} %) are outside the training data's distance \
                 range {range} ({below} below, {above} above): do not trust those",
                100.0 * count as f64 / of.max(1) as f64
            )
        };
        OutsideRange {
            count,
            below,
            above,
            of,
            training_distance_m: [lo, hi],
            message,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thesis(width: u32, height: u32) -> ImageFacts {
        // The thesis camera: a 50 mm lens on a 36 mm sensor, centred.
        let fx = 50.0 / 36.0 * f64::from(width);
        let (cx, cy) = (
            (f64::from(width) - 1.0) / 2.0,
            (f64::from(height) - 1.0) / 2.0,
        );
        ImageFacts::single(width, height, Some([fx, fx, cx, cy]))
    }

    #[test]
    fn the_recorded_camera_at_another_size() {
        // Recorded at 128×96, asked for at 256×192: twice the focal length, the centre stays
        // the centre ((W − 1)/2 with pixel centres at integers).
        let k = thesis(128, 96).intrinsics.unwrap().camera_at(256, 192);
        assert!((k.fx - 50.0 / 36.0 * 256.0).abs() < 1e-9 && (k.fy - k.fx).abs() < 1e-9);
        assert!((k.cx - 127.5).abs() < 1e-9 && (k.cy - 95.5).abs() < 1e-9);
        assert_eq!((k.width, k.height), (256, 192));
    }

    #[test]
    fn the_same_camera_at_another_size_has_the_same_intrinsics() {
        let train = thesis(128, 96);
        let k = train.intrinsics.as_ref().unwrap();
        assert!((k.fx_per_width[0] - 50.0 / 36.0).abs() < 1e-12);
        assert_eq!(k.cx_fraction, [0.5, 0.5]);
        let bigger = thesis(640, 480);
        let w = train.differences(&bigger, "the evaluated data");
        assert_eq!(w.len(), 1, "{w:?}");
        assert_eq!(w[0].kind, "image_size");
        assert!(
            w[0].message.contains("640x480 (aspect 1.33)"),
            "{}",
            w[0].message
        );
        assert!(train.differences(&thesis(128, 96), "input").is_empty());
    }

    #[test]
    fn another_aspect_and_another_lens_are_named() {
        let train = thesis(128, 96);
        let photo = ImageFacts::single(741, 500, Some([460.0, 460.0, 370.0, 249.5]));
        let w = train.differences(&photo, "input");
        assert_eq!(w.len(), 2, "{w:?}");
        assert_eq!(w[0].kind, "aspect");
        assert_eq!(
            w[0].message,
            "input 741x500 (aspect 1.48) differs from the training data's 128x96 (aspect 1.33)"
        );
        assert_eq!(w[0].input["width_px"], serde_json::json!([741, 741]));
        assert_eq!(w[1].kind, "intrinsics");
        // 460 / 741 = 0.621 against 50/36 = 1.389; 460 / 500 = 0.920; the centre matches.
        assert!(
            w[1].message.contains("fx/width 0.621 vs 1.389"),
            "{}",
            w[1].message
        );
        assert!(
            w[1].message.contains("fy/height 0.920 vs 1.852"),
            "{}",
            w[1].message
        );
        assert!(!w[1].message.contains("cx/width"), "{}", w[1].message);
        // Within the tolerance (a 1 % longer focal length): nothing to say.
        let close = ImageFacts::single(
            128,
            96,
            Some([1.01 * 50.0 / 36.0 * 128.0, 177.8, 63.5, 47.5]),
        );
        assert!(train.differences(&close, "input").is_empty());
    }

    #[test]
    fn distances_outside_the_range_and_foreign_rigs() {
        let t = TrainingData {
            pairs: 3,
            distance_m: [2.0, 5.5],
            images: thesis(32, 24),
            rigs: vec!["converged".into()],
            baseline_m: Some([0.9, 1.1]),
            cameras_equidistant: Some(false),
            disparity_per_width: None,
        };
        assert!((t.baseline_factor(0.5).unwrap() - 0.5).abs() < 1e-12);
        assert!(
            t.baseline_factor(-1.0)
                .unwrap_err()
                .to_string()
                .contains("-1")
        );
        let old = TrainingData {
            baseline_m: None,
            ..t.clone()
        };
        assert!(
            old.baseline_factor(1.0)
                .unwrap_err()
                .to_string()
                .contains("records no training baseline")
        );
        assert!(t.distance_warning(2.0).is_none() && t.distance_warning(5.5).is_none());
        let w = t.distance_warning(7.25).unwrap();
        assert!(
            w.message.contains("7.250 m") && w.message.contains("2.00–5.50 m"),
            "{w:?}"
        );
        let o = t.outside_range(&[1.0, 3.0, 6.0, 9.0, f64::NAN]);
        assert_eq!((o.count, o.below, o.above, o.of), (4, 2, 2, 5));
        assert!(
            o.message.starts_with("4 of 5 predictions (80.0 %)"),
            "{}",
            o.message
        );
        assert!(t.check_rigs(&["converged".into()], "--data d").is_ok());
        let e = t
            .check_rigs(&["converged".into(), "parallel".into()], "--data d")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--data d is of the parallel rig")
                && e.contains("trained on the converged rig only"),
            "{e}"
        );
        let both = TrainingData {
            rigs: vec!["converged".into(), "parallel".into()],
            ..t.clone()
        };
        assert!(both.check_rigs(&["parallel".into()], "x").is_ok());
        let unknown = TrainingData { rigs: vec![], ..t };
        assert!(unknown.check_rigs(&["parallel".into()], "x").is_ok());
    }

    #[test]
    fn photos_say_which_camera_and_baseline_their_answer_assumes() {
        let metric = TrainingData {
            pairs: 3,
            distance_m: [1.5, 8.7],
            images: thesis(128, 96),
            rigs: vec!["parallel".into()],
            baseline_m: Some([1.0, 1.0]),
            cameras_equidistant: Some(true),
            disparity_per_width: None,
        };
        let kinds = |w: Vec<Warning>| w.iter().map(|w| w.kind).collect::<Vec<_>>();
        // Renders of the training camera and rig: nothing assumed.
        assert!(metric.assumed_rig(false, false, false).is_empty());
        // Photos: their camera and baseline, each unless given.
        let both = metric.assumed_rig(true, false, false);
        assert_eq!(kinds(both.clone()), ["camera_unknown", "baseline"]);
        // The thesis camera: 50 mm on a 36 mm sensor, 39.6° across.
        assert!(
            both[0].message.contains("fx 1.389 × the width, a 40°"),
            "{}",
            both[0].message
        );
        assert!(
            both[1].message.contains("the training rig's 1.000 m"),
            "{}",
            both[1].message
        );
        assert_eq!(kinds(metric.assumed_rig(true, true, false)), ["baseline"]);
        assert_eq!(
            kinds(metric.assumed_rig(true, false, true)),
            ["camera_unknown"]
        );
        assert!(metric.assumed_rig(true, true, true).is_empty());
        // A pair's own baseline counts as the training rig's within 1 %; beyond, its factor.
        assert!(!metric.baselines_vary());
        assert_eq!(metric.foreign_baseline_factor(1.005), None);
        assert_eq!(metric.foreign_baseline_factor(0.25), Some(0.25));
        assert!((metric.foreign_baseline_factor(1.5).unwrap_or(f64::NAN) - 1.5).abs() < 1e-12);
        for nonsense in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            assert_eq!(metric.foreign_baseline_factor(nonsense), None, "{nonsense}");
        }
        // A disparity run on many baselines: a render says nothing of its own baseline either.
        let disparity = TrainingData {
            baseline_m: Some([0.5, 1.0]),
            disparity_per_width: Some([0.02, 0.9]),
            ..metric.clone()
        };
        let assumed = disparity.assumed_rig(false, false, false);
        assert_eq!(kinds(assumed.clone()), ["baseline"]);
        assert!(
            assumed[0]
                .message
                .contains("0.750 m, the middle of the training rigs' 0.50–1.00 m"),
            "{}",
            assumed[0].message
        );
        assert!(disparity.assumed_rig(false, false, true).is_empty());
        // A run that records neither camera nor baseline can assume nothing it could name.
        let old = TrainingData {
            baseline_m: None,
            images: ImageFacts {
                intrinsics: None,
                ..thesis(128, 96)
            },
            ..metric
        };
        assert!(old.assumed_rig(true, false, false).is_empty());
    }
}
