//! parallax dataset generation, dataset reading and image preprocessing.
//!
//! Generation: [`sampling`] draws the thesis's camera pairs from a per-sample RNG,
//! [`clearance`] rejects cameras inside geometry, the generator renders and checks the target's
//! visibility, [`encode`] turns frames into files written atomically by [`fsio`], and
//! [`manifest`] records what was made; [`procedural`] draws a procedural room per pair;
//! [`optics`] holds the lens, sensor and real-photo models. Formats: `docs/dataset-format.md`.

pub mod clearance;
#[cfg(feature = "render")]
pub mod coco;
pub mod dataset_path;
pub mod encode;
pub mod error;
pub mod fsio;
#[cfg(feature = "render")]
pub mod generate;
#[cfg(feature = "render")]
pub mod inventory;
#[cfg(feature = "render")]
pub mod label;
pub mod layout;
#[cfg(feature = "render")]
pub mod manifest;
#[cfg(feature = "render")]
pub mod merge;
pub mod optics;
#[cfg(feature = "render")]
pub mod pair;
pub mod prep;
#[cfg(feature = "render")]
pub mod procedural;
#[cfg(feature = "render")]
pub mod randomize;
pub mod reader;
pub mod rejection;
pub mod sampling;
pub mod shard;
#[cfg(feature = "render")]
pub mod verify;

pub use error::{Error, Result};
