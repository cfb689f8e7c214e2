//! Scene files and the in-memory scene model of parallax.
//!
//! World frame: right-handed, **Z up**, metres. Cameras follow OpenCV (x right, y down,
//! z forward; pixel (0,0)'s centre at (0,0)). See `docs/scene-format.md`.

pub mod assets;
pub mod camera;
pub mod color;
pub mod distribution;
pub mod error;
pub mod gltf_loader;
pub mod load;
pub mod mesh_util;
pub mod model;
pub mod obj_loader;
pub mod primitives;
pub mod procedural;
pub mod recipe;
pub mod scene_file;
pub mod texture_gen;

pub use camera::{Camera, Intrinsics};
pub use distribution::Distribution;
pub use error::{Error, Result};
pub use load::{SceneDocument, default_scene, load_path, load_scene_str};
pub use model::{
    FilterMode, Light, Lighting, Material, Mesh, Object, ObjectKind, RangedLight, Sampler, Scene,
    Texture, WrapMode,
};
