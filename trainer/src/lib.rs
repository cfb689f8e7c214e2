//! parallax's linked CPU trainer: the thesis's distance CNN (and better ones) on burn's flex
//! backend, trained from parallax datasets with a streaming loader, checkpoints that resume
//! bit-identically, evaluation in metres and single-pair prediction.

mod alloc_tuning;
mod batch_parallel;
pub mod bench;
pub mod compare;
pub mod domain;
pub mod error;
pub mod fast_conv;
pub mod fast_norm;
pub mod fast_pool;
pub mod fold;
pub mod group;
pub mod infer;
pub mod loader;
pub mod loss;
pub mod machine;
pub mod metrics;
pub mod model;
pub mod optim;
pub mod plot;
pub mod preset;
pub mod run;
pub mod scatter;
pub mod schedule;
pub mod shipped;
pub mod simd;
pub mod stereo;
pub mod target;
#[cfg(test)]
mod test_support;
pub mod train;
pub mod verdict;

pub use error::{Error, Result};
