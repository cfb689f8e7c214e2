//! The fixed choices of command-line flags, as `clap::ValueEnum` types: clap refuses any other
//! spelling (listing the choices), so the commands match whole enums and never fall back to a
//! default for a word they did not expect. Each converts to the library type it selects.

use dataset::prep::{ColourMode, Layout};
use trainer::Loss;
use trainer::LrSchedule;
use trainer::OptimSpec;
use trainer::Target;

/// `train --target`: what the network predicts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum TargetArg {
    /// Distance from camera 2 to the target centre.
    Distance,
    /// Target centre minus camera-2 centre in world axes.
    XyzWorld,
    /// Target centre in camera 2's axes.
    XyzCamera,
    /// The target's disparity as a fraction of the view width, `(fx/W)·B/Z`: scale-free, turned
    /// into metres with each pair's or photo rig's own camera and baseline (parallel rig only).
    Disparity,
}

impl From<TargetArg> for Target {
    fn from(arg: TargetArg) -> Self {
        match arg {
            TargetArg::Distance => Target::Distance,
            TargetArg::XyzWorld => Target::XyzWorld,
            TargetArg::XyzCamera => Target::XyzCamera,
            TargetArg::Disparity => Target::Disparity,
        }
    }
}

/// `train --lr-schedule`: how the learning rate changes over the run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ScheduleArg {
    /// The same rate at every step.
    Constant,
    /// Cosine decay to 1 % of the rate at the last step.
    Cosine,
}

impl From<ScheduleArg> for LrSchedule {
    fn from(arg: ScheduleArg) -> Self {
        match arg {
            ScheduleArg::Constant => LrSchedule::Constant,
            ScheduleArg::Cosine => LrSchedule::Cosine,
        }
    }
}

/// `train --optimiser`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum OptimiserArg {
    /// Stochastic gradient descent with (Nesterov) momentum.
    Sgd,
    /// Adam.
    Adam,
    /// Adam with decoupled weight decay.
    #[value(name = "adamw")]
    AdamW,
    /// RMSprop with momentum.
    #[value(name = "rmsprop")]
    RmsProp,
    /// AdaGrad.
    #[value(name = "adagrad")]
    AdaGrad,
}

impl OptimiserArg {
    /// The learning rate without `--lr`: SGD needs a larger one.
    pub fn default_lr(self) -> f64 {
        match self {
            OptimiserArg::Sgd => 0.01,
            _ => 0.001,
        }
    }

    /// The optimiser with the `--momentum`, `--nesterov` and `--weight-decay` values (each
    /// optimiser takes those it has).
    pub fn spec(self, momentum: f64, nesterov: bool, weight_decay: f64) -> OptimSpec {
        match self {
            OptimiserArg::Sgd => OptimSpec::Sgd {
                momentum,
                nesterov,
                weight_decay,
            },
            OptimiserArg::Adam => OptimSpec::Adam { weight_decay },
            OptimiserArg::AdamW => OptimSpec::AdamW { weight_decay },
            OptimiserArg::RmsProp => OptimSpec::RmsProp {
                momentum,
                weight_decay,
            },
            OptimiserArg::AdaGrad => OptimSpec::AdaGrad { weight_decay },
        }
    }
}

/// `train --loss`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LossArg {
    /// Mean squared error.
    Mse,
    /// Mean absolute error.
    Mae,
    /// Mean absolute percentage error.
    Mape,
    /// Mean squared logarithmic error.
    Msle,
    /// ln cosh of the error.
    LogCosh,
    /// Huber loss with δ = 1.
    Huber,
}

impl From<LossArg> for Loss {
    fn from(arg: LossArg) -> Self {
        match arg {
            LossArg::Mse => Loss::Mse,
            LossArg::Mae => Loss::Mae,
            LossArg::Mape => Loss::Mape,
            LossArg::Msle => Loss::Msle,
            LossArg::LogCosh => Loss::LogCosh,
            LossArg::Huber => Loss::Huber,
        }
    }
}

/// A switch spelled `on` or `off` (`train --mirror`), for flags whose default depends on
/// other choices, so that both values must be sayable.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Switch {
    /// Enabled.
    On,
    /// Disabled.
    Off,
}

impl Switch {
    /// Whether the switch is on.
    pub fn is_on(self) -> bool {
        self == Switch::On
    }
}

/// `--colour` of `prep` and `train`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum ColourArg {
    /// Greyscale views.
    Grey,
    /// Colour views.
    Colour,
}

impl From<ColourArg> for ColourMode {
    fn from(arg: ColourArg) -> Self {
        match arg {
            ColourArg::Grey => ColourMode::Grey,
            ColourArg::Colour => ColourMode::Colour,
        }
    }
}

/// `--layout` of `prep` and `train`: how the two views are combined.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum LayoutArg {
    /// Side by side in one image.
    SideBySide,
    /// Stacked as channels.
    Channels,
}

impl From<LayoutArg> for Layout {
    fn from(arg: LayoutArg) -> Self {
        match arg {
            LayoutArg::SideBySide => Layout::SideBySide,
            LayoutArg::Channels => Layout::Channels,
        }
    }
}

/// `--rig` of `predict` and `experiment`: the camera rig, by the name scene recipes and run
/// configurations use.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RigArg {
    /// Cameras on an arc around the target, both aimed at it.
    Converged,
    /// Cameras side by side with parallel axes.
    Parallel,
}

impl From<RigArg> for scenes::recipe::RigKind {
    fn from(arg: RigArg) -> Self {
        match arg {
            RigArg::Converged => scenes::recipe::RigKind::Converged,
            RigArg::Parallel => scenes::recipe::RigKind::Parallel,
        }
    }
}

impl RigArg {
    /// The rig's name in scene recipes and run configurations.
    pub fn name(self) -> &'static str {
        match self {
            RigArg::Converged => "converged",
            RigArg::Parallel => "parallel",
        }
    }
}
