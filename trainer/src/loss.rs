//! Regression losses. Scale-free losses (MAPE, MSLE) are taken on metres, the others on the
//! normalised targets, so one learning rate suits datasets of any distance range.

use burn::nn::loss::{HuberLossConfig, MseLoss, Reduction};
use burn::tensor::{Device, Tensor, TensorData};
use serde::{Deserialize, Serialize};

use crate::target::{LOG_EXPONENT_LIMIT, Normalisation};

/// The map from normalised network outputs to metres as tensors (`1 × outputs` each): see
/// [`Normalisation`]; log-space outputs are `e^(offset + scale·y)`.
#[derive(Debug, Clone)]
pub struct ToMetres {
    scale: Tensor<2>,
    offset: Tensor<2>,
    /// 1 for log-space outputs, 0 for affine ones; `None` when every output is affine.
    log: Option<Tensor<2>>,
}

impl ToMetres {
    /// The map of a run's normalisation, on `device`.
    pub fn new(n: &Normalisation, device: &Device) -> Self {
        let k = n.scale.len();
        let t = |v: Vec<f32>| Tensor::<2>::from_data(TensorData::new(v, [1, k]), device);
        let log = (0..k).any(|i| n.is_log(i)).then(|| {
            t((0..k)
                .map(|i| if n.is_log(i) { 1.0 } else { 0.0 })
                .collect())
        });
        Self {
            scale: t(n.scale.iter().map(|&x| x as f32).collect()),
            offset: t(n.offset.iter().map(|&x| x as f32).collect()),
            log,
        }
    }

    /// Identity (scale 1, offset 0) for `outputs` values: losses on the raw outputs.
    pub fn identity(outputs: usize, device: &Device) -> Self {
        Self {
            scale: Tensor::ones([1, outputs], device),
            offset: Tensor::zeros([1, outputs], device),
            log: None,
        }
    }

    /// Normalised values (`batch × outputs`) to metres.
    pub fn apply(&self, t: Tensor<2>) -> Tensor<2> {
        let a = t * self.scale.clone() + self.offset.clone();
        match &self.log {
            None => a,
            Some(m) => {
                // exp only of the log-space columns (the others see e⁰), clamped so that an
                // output driven far off stays finite: no inf·0 = NaN in the gradient.
                let e = (a.clone() * m.clone())
                    .clamp(-LOG_EXPONENT_LIMIT, LOG_EXPONENT_LIMIT)
                    .exp();
                e * m.clone() + a * (m.clone().neg().add_scalar(1.0))
            }
        }
    }
}

/// The training loss.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Loss {
    /// Mean squared error.
    Mse,
    /// Mean absolute error.
    Mae,
    /// Mean absolute percentage error (on metres; denominators below 1 cm count as 1 cm).
    Mape,
    /// Mean squared logarithmic error `(ln(1+p) − ln(1+t))²` (on metres, negatives clamped to 0).
    Msle,
    /// `ln cosh(p − t)`.
    LogCosh,
    /// Huber loss with δ = 1 (on normalised targets).
    Huber,
}

impl Loss {
    /// All names, for help texts.
    pub const NAMES: &'static str = "mse, mae, mape, msle, log-cosh, huber";

    /// The mean loss. `pred`/`target` are normalised; `to_metres` maps them to metres.
    pub fn compute(self, pred: Tensor<2>, target: Tensor<2>, to_metres: &ToMetres) -> Tensor<1> {
        let metres = |t: Tensor<2>| to_metres.apply(t);
        match self {
            Loss::Mse => MseLoss::new().forward(pred, target, Reduction::Mean),
            Loss::Mae => (pred - target).abs().mean(),
            Loss::Mape => {
                let (p, t) = (metres(pred), metres(target));
                ((p - t.clone()).abs() / t.abs().clamp_min(0.01))
                    .mean()
                    .mul_scalar(100.0)
            }
            Loss::Msle => {
                let (p, t) = (metres(pred), metres(target));
                (p.clamp_min(0.0).log1p() - t.clamp_min(0.0).log1p())
                    .square()
                    .mean()
            }
            Loss::LogCosh => {
                // ln cosh x = |x| + ln(1 + e^(−2|x|)) − ln 2, stable for large |x|.
                let a = (pred - target).abs();
                (a.clone() + (a.mul_scalar(-2.0).exp()).log1p())
                    .sub_scalar(std::f64::consts::LN_2)
                    .mean()
            }
            Loss::Huber => HuberLossConfig::new(1.0)
                .init()
                .forward(pred, target, Reduction::Mean),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(v: &[f32], d: &Device) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v.to_vec(), [v.len(), 1]), d)
    }

    #[test]
    fn losses_match_hand_computed_values() {
        let d = Device::flex();
        // Normalised p = [1, 3], t = [2, 2]; metres = 2·x + 1 → p = [3, 7], t = [5, 5].
        let affine = Normalisation {
            offset: vec![1.0],
            scale: vec![2.0],
            log: vec![],
        };
        let map = ToMetres::new(&affine, &d);
        let eval = |loss: Loss| {
            loss.compute(t(&[1.0, 3.0], &d), t(&[2.0, 2.0], &d), &map)
                .into_scalar::<f32>() as f64
        };
        assert!((eval(Loss::Mse) - 1.0).abs() < 1e-6);
        assert!((eval(Loss::Mae) - 1.0).abs() < 1e-6);
        assert!((eval(Loss::Mape) - 40.0).abs() < 1e-4); // |3−5|/5 = |7−5|/5 = 0.4
        let msle = ((4f64.ln() - 6f64.ln()).powi(2) + (8f64.ln() - 6f64.ln()).powi(2)) / 2.0;
        assert!((eval(Loss::Msle) - msle).abs() < 1e-6);
        assert!((eval(Loss::LogCosh) - 1f64.cosh().ln()).abs() < 1e-6);
        assert!((eval(Loss::Huber) - 0.5).abs() < 1e-6); // |e| = 1 = δ: 0.5·e²
    }

    #[test]
    fn log_space_outputs_reach_metres_through_exp() {
        let d = Device::flex();
        // ln metres = 0.5·y + 1: y = [0, 2] → e¹, e²; the affine column is 0.5·y + 1.
        let n = Normalisation {
            offset: vec![1.0, 1.0],
            scale: vec![0.5, 0.5],
            log: vec![true, false],
        };
        let map = ToMetres::new(&n, &d);
        let y = Tensor::<2>::from_data(TensorData::new(vec![0.0f32, 0.0, 2.0, 2.0], [2, 2]), &d);
        let m = map.apply(y).into_data().try_into_vec::<f32>().unwrap();
        let e = std::f32::consts::E;
        assert!(
            (m[0] - e).abs() < 1e-5 && (m[1] - 1.0).abs() < 1e-6,
            "{m:?}"
        );
        assert!(
            (m[2] - e * e).abs() < 1e-4 && (m[3] - 2.0).abs() < 1e-6,
            "{m:?}"
        );
        // MAPE on metres: prediction e² against truth e¹ is (e − 1) · 100 %.
        let p = t(&[2.0], &d);
        let single = Normalisation {
            offset: vec![1.0],
            scale: vec![0.5],
            log: vec![true],
        };
        let mape = Loss::Mape
            .compute(p, t(&[0.0], &d), &ToMetres::new(&single, &d))
            .into_scalar::<f32>();
        assert!((mape - 100.0 * (e - 1.0)).abs() < 1e-3, "{mape}");
        // Far-off outputs stay finite.
        let far = t(&[-1e30], &d);
        let m = ToMetres::new(&single, &d).apply(far).into_scalar::<f32>();
        assert!(m > 0.0 && m.is_finite(), "{m}");
    }
}
