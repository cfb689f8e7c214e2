//! Regression losses. Scale-free losses (MAPE, MSLE) are taken on metres, the others on the
//! normalised targets, so one learning rate suits datasets of any distance range.

use burn::nn::loss::{HuberLossConfig, MseLoss, Reduction};
use burn::tensor::Tensor;
use serde::{Deserialize, Serialize};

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

    /// The mean loss. `pred`/`target` are normalised; `scale`/`offset` (`1 × outputs`) map them
    /// to metres.
    pub fn compute(
        self,
        pred: Tensor<2>,
        target: Tensor<2>,
        scale: Tensor<2>,
        offset: Tensor<2>,
    ) -> Tensor<1> {
        let metres = |t: Tensor<2>| t * scale.clone() + offset.clone();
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
    use burn::tensor::{Device, TensorData};

    fn t(v: &[f32], d: &Device) -> Tensor<2> {
        Tensor::from_data(TensorData::new(v.to_vec(), [v.len(), 1]), d)
    }

    #[test]
    fn losses_match_hand_computed_values() {
        let d = Device::flex();
        // Normalised p = [1, 3], t = [2, 2]; metres = 2·x + 1 → p = [3, 7], t = [5, 5].
        let eval = |loss: Loss| {
            loss.compute(
                t(&[1.0, 3.0], &d),
                t(&[2.0, 2.0], &d),
                t(&[2.0], &d),
                t(&[1.0], &d),
            )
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
}
