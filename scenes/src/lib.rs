//! Scene files and the in-memory scene model of parallax.
//!
//! World frame: right-handed, **Z up**, metres. Cameras follow OpenCV (x right, y down,
//! z forward; pixel (0,0)'s centre at (0,0)). See `docs/scene-format.md`.

pub mod camera;
pub mod error;
pub mod model;

pub use camera::{Camera, Intrinsics};
pub use error::{Error, Result};
pub use model::{
    Light, Lighting, Material, Mesh, Object, Sampler, Scene, Texture, WrapMode, FilterMode,
};
