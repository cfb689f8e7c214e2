//! parallax's linked CPU trainer: the thesis's distance CNN (and better ones) on burn's flex
//! backend, trained from parallax datasets with a streaming loader, checkpoints that resume
//! bit-identically, evaluation in metres and single-pair prediction.

// Public namespaces: the training session, its loader, the network description, the metrics,
// the answers' intervals, the verdicts on answers, the benchmark and the machine it ran on.
pub mod bench;
pub mod compare;
pub mod heads;
pub mod interval;
pub mod loader;
pub mod machine;
pub mod metrics;
pub mod model;
pub mod pair_check;
pub mod preset;
pub mod stereo;
pub mod train;
pub mod verdict;

// Implementation: the CPU kernels, inference, the run folder and the plots.
mod alloc_tuning;
mod batch_parallel;
mod domain;
mod error;
mod fast_conv;
mod fast_norm;
mod fast_pool;
mod fold;
mod group;
mod infer;
mod loss;
mod optim;
mod plot;
mod run;
mod scatter;
mod schedule;
mod shipped;
mod simd;
mod target;
#[cfg(test)]
mod test_support;

pub use error::{Error, Result};

// What a network is trained for and how.
pub use loss::Loss;
pub use optim::OptimSpec;
pub use schedule::LrSchedule;
pub use target::{RigScale, Target};

// A trained run: its folder, evaluation and prediction.
pub use infer::{PairAnswer, RigCalibration, Trained};
pub use run::{MetricsLine, RunConfig, RunDir, read_json};

// Plots of a run's metrics and of its predictions.
pub use plot::{grouped_plot_name, plot_files, plot_grouped};
pub use scatter::{IntervalPoint, plot_interval_errors, plot_scatter};
