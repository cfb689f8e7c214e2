//! parallax's linked CPU trainer: the thesis's distance CNN (and better ones) on burn's flex
//! backend, trained from parallax datasets with a streaming loader, checkpoints that resume
//! bit-identically, evaluation in metres and single-pair prediction.

pub mod error;
pub mod loader;
pub mod loss;
pub mod metrics;
pub mod model;
pub mod optim;
pub mod run;
pub mod target;

pub use error::{Error, Result};
