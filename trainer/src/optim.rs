//! Optimiser choice, mapped onto burn's optimisers.

use burn::optim::decay::WeightDecayConfig;
use burn::optim::momentum::MomentumConfig;
use burn::optim::{
    AdaGradConfig, AdamConfig, AdamWConfig, ModuleOptimizer, RmsPropConfig, SgdConfig,
};
use serde::{Deserialize, Serialize};

/// Optimiser and its hyper-parameters (the learning rate is separate).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "lowercase", deny_unknown_fields)]
pub enum OptimSpec {
    /// Stochastic gradient descent, optionally with (Nesterov) momentum; dampening 0 as PyTorch
    /// and Keras (burn's default would be 0.1).
    Sgd {
        /// Momentum factor (0 = plain SGD).
        momentum: f64,
        /// Nesterov momentum.
        nesterov: bool,
        /// L2 weight decay.
        weight_decay: f64,
    },
    /// Adam.
    Adam {
        /// L2 weight decay (added to the gradient).
        weight_decay: f64,
    },
    /// AdamW (decoupled weight decay).
    AdamW {
        /// Decoupled weight decay.
        weight_decay: f64,
    },
    /// RMSprop.
    RmsProp {
        /// Momentum factor.
        momentum: f64,
        /// L2 weight decay.
        weight_decay: f64,
    },
    /// AdaGrad.
    AdaGrad {
        /// L2 weight decay.
        weight_decay: f64,
    },
}

impl OptimSpec {
    /// Build the burn optimiser.
    pub fn build(&self) -> ModuleOptimizer {
        let decay = |w: f64| (w > 0.0).then(|| WeightDecayConfig::new(w as f32));
        match *self {
            OptimSpec::Sgd {
                momentum,
                nesterov,
                weight_decay,
            } => SgdConfig::new()
                .with_momentum((momentum > 0.0).then(|| {
                    MomentumConfig::new()
                        .with_momentum(momentum)
                        .with_dampening(0.0)
                        .with_nesterov(nesterov)
                }))
                .with_weight_decay(decay(weight_decay))
                .init(),
            OptimSpec::Adam { weight_decay } => AdamConfig::new()
                .with_epsilon(1e-7)
                .with_weight_decay(decay(weight_decay))
                .init(),
            OptimSpec::AdamW { weight_decay } => AdamWConfig::new()
                .with_epsilon(1e-7)
                .with_weight_decay(weight_decay as f32)
                .init(),
            OptimSpec::RmsProp {
                momentum,
                weight_decay,
            } => RmsPropConfig::new()
                .with_momentum(momentum as f32)
                .with_weight_decay(decay(weight_decay))
                .init(),
            OptimSpec::AdaGrad { weight_decay } => AdaGradConfig::new()
                .with_weight_decay(decay(weight_decay))
                .init(),
        }
    }
}
