//! Helpers shared by the integration tests.
#![allow(dead_code)] // each test file uses a different subset of the helpers

use std::path::PathBuf;

use glam::Vec3;
use scenes::{Mesh, Object};

/// A file in `tests/fixtures`.
pub fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

/// The object with this name (panics with the list of names otherwise; tests only).
pub fn object<'a>(objects: &'a [Object], name: &str) -> &'a Object {
    objects.iter().find(|o| o.name == name).unwrap_or_else(|| {
        panic!(
            "no object {name:?} in {:?}",
            objects.iter().map(|o| &o.name).collect::<Vec<_>>()
        )
    })
}

/// Triangles of a mesh as position triples.
pub fn triangles(mesh: &Mesh) -> Vec<[Vec3; 3]> {
    mesh.indices
        .chunks_exact(3)
        .map(|t| [0, 1, 2].map(|k| Vec3::from(mesh.positions[t[k] as usize])))
        .collect()
}

/// Unnormalised face normal (length = twice the area).
pub fn face_cross(t: &[Vec3; 3]) -> Vec3 {
    (t[1] - t[0]).cross(t[2] - t[0])
}

pub fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).length() <= tol
}
