//! glTF 2.0 (`.gltf` with embedded or external buffers, `.glb`) → scene objects.
//!
//! glTF is Y up; parallax is Z up. Every object's transform is `C · node_world`, where
//! `C` maps (x, y, z)_gltf → (x, −z, y): a +90° rotation about X. Meshes stay in their node's
//! local glTF frame (shared between nodes that reuse them).
//!
//! Besides meshes, [`load_gltf_scene`] returns the file's `KHR_lights_punctual` lights (in our
//! world and light units) and its camera nodes. The extensions read are
//! [`SUPPORTED_EXTENSIONS`]; a file that *requires* any other is refused by name.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use glam::{Mat4, Vec4};

use crate::error::{Error, Result};
use crate::model::{Light, Object, ObjectKind};

mod camera;
mod checks;
mod light;
mod meshes;

use camera::camera_node;
pub use camera::{CameraNode, CameraProjection, find_camera_node};
use checks::{
    check_container, check_image_sources, check_image_views, check_position_accessors,
    check_required_extensions, check_uris,
};
use light::import_light;
use meshes::Loader;
pub(crate) use meshes::unique_name;

/// Largest number of elements accepted in one accessor (checked before anything is allocated).
pub const MAX_ACCESSOR_COUNT: usize = 1 << 24;
/// Deepest node hierarchy accepted (deeper is treated as a cycle).
const MAX_DEPTH: usize = 256;

/// The glTF (Y up) → parallax (Z up) change of basis: (x, y, z) → (x, −z, y).
pub fn y_up_to_z_up() -> Mat4 {
    Mat4::from_cols(Vec4::X, Vec4::Z, -Vec4::Y, Vec4::W)
}

/// glTF extensions parallax reads; a file whose `extensionsRequired` names another is refused.
pub const SUPPORTED_EXTENSIONS: [&str; 5] = [
    "KHR_lights_punctual",
    "KHR_materials_emissive_strength",
    "KHR_materials_unlit",
    "KHR_mesh_quantization",
    "KHR_texture_transform",
];

/// glTF light intensity (lux for directional, candela for point and spot lights) per renderer
/// intensity unit: 683 lm/W (Blender's glTF exporter, "Standard" lighting) times π (Blender
/// shades a white diffuse surface under S W/m² to S/π; ours, under intensity I, to I). See
/// docs/scene-format.md.
pub const GLTF_LIGHT_UNITS_PER_INTENSITY: f32 = 683.0 * std::f32::consts::PI;

/// Everything parallax takes from a glTF file.
#[derive(Debug, Clone)]
pub struct GltfScene {
    /// One object per mesh-carrying node (see [`load_gltf`]).
    pub objects: Vec<Object>,
    /// `KHR_lights_punctual` lights of the scene's nodes, in world coordinates (Z up).
    pub lights: Vec<ImportedLight>,
    /// Nodes of the scene that carry a camera, in depth-first node order.
    pub cameras: Vec<CameraNode>,
}

/// One light of a glTF file, converted to renderer units (see
/// [`GLTF_LIGHT_UNITS_PER_INTENSITY`]).
#[derive(Debug, Clone, PartialEq)]
pub struct ImportedLight {
    /// The light's name, else its node's name, else `lightN` (N = light index).
    pub name: String,
    /// The light in world coordinates (Z up).
    pub light: Light,
    /// glTF `range` in metres (point and spot lights only; `None` = unlimited).
    pub range: Option<f32>,
}

/// Load every mesh-carrying node of the default scene (or scene 0) of a glTF/GLB file as one
/// [`Object`] (kind `Item`) named after the node (or its mesh, or `nodeN`), made unique with
/// `-2`, `-3`, ... suffixes.
pub fn load_gltf(path: &Path) -> Result<Vec<Object>> {
    Ok(load_gltf_scene(path)?.objects)
}

/// [`load_gltf`] on bytes already in memory (`.gltf` JSON or `.glb`). `path` names the file in
/// error messages and its folder resolves relative buffer and image URIs.
pub fn load_gltf_slice(bytes: &[u8], path: &Path) -> Result<Vec<Object>> {
    Ok(load_gltf_scene_slice(bytes, path)?.objects)
}

/// Objects, lights and camera nodes of the default scene (or scene 0) of a glTF/GLB file.
pub fn load_gltf_scene(path: &Path) -> Result<GltfScene> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_gltf_scene_slice(&bytes, path)
}

/// [`load_gltf_scene`] on bytes already in memory.
pub fn load_gltf_scene_slice(bytes: &[u8], path: &Path) -> Result<GltfScene> {
    let fail = |message: String| Error::Mesh {
        path: path.to_path_buf(),
        message,
    };
    check_container(bytes).map_err(fail)?;
    let invalid = |e: gltf::Error| fail(format!("not a valid glTF 2.0 file: {e}"));
    let gltf::Gltf { document, blob } =
        gltf::Gltf::from_slice_without_validation(bytes).map_err(invalid)?;
    // The gltf crate's own validation indexes the POSITION accessor unchecked (gltf-json 1.4.1
    // panics on an out-of-range index, found by fuzzing): check that one first, then validate.
    let mut json = document.into_json();
    check_required_extensions(&mut json).map_err(fail)?;
    check_position_accessors(&json).map_err(fail)?;
    check_image_sources(&json).map_err(fail)?;
    let document = gltf::Document::from_json(json).map_err(invalid)?;
    let base = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    check_uris(&document).map_err(fail)?;
    let buffers = gltf::import_buffers(&document, Some(base), blob)
        .map_err(|e| fail(format!("cannot load buffer data: {e}")))?;
    check_image_views(&document, &buffers).map_err(fail)?;
    let images = gltf::import_images(&document, Some(base), &buffers)
        .map_err(|e| fail(format!("cannot load images: {e}")))?;
    let mut loader = Loader {
        path,
        buffers: &buffers,
        images: &images,
        meshes: HashMap::new(),
        textures: HashMap::new(),
    };

    let scene = document
        .default_scene()
        .or_else(|| document.scenes().next())
        .ok_or_else(|| fail("the file has no scene".into()))?;
    let mut objects = Vec::new();
    let mut lights = Vec::new();
    let mut cameras = Vec::new();
    let mut used_names = HashSet::new();
    // Depth-first over the hierarchy with accumulated glTF-frame world transforms.
    let mut stack: Vec<(gltf::Node, Mat4, usize)> =
        scene.nodes().map(|n| (n, Mat4::IDENTITY, 0)).collect();
    stack.reverse();
    // glTF node hierarchies are trees: a node reached twice (two parents, a cycle, a root listed
    // twice) is refused, which also bounds the walk — a chain of nodes each listing its child
    // twice would otherwise be visited 2^depth times.
    let mut visited = HashSet::new();
    while let Some((node, parent, depth)) = stack.pop() {
        if depth > MAX_DEPTH {
            return Err(fail(format!(
                "node hierarchy deeper than {MAX_DEPTH} levels (a cycle?)"
            )));
        }
        if !visited.insert(node.index()) {
            return Err(fail(format!(
                "node {} is reached twice: glTF requires a tree (each node has at most one parent)",
                node.index()
            )));
        }
        let local = Mat4::from_cols_array_2d(&node.transform().matrix());
        let world = parent * local;
        if !world.is_finite() {
            return Err(fail(format!(
                "node {} has a non-finite transform",
                node.index()
            )));
        }
        if let Some(mesh) = node.mesh() {
            let mirrored = world.determinant() < 0.0;
            let meshes = loader.mesh(&mesh, mirrored)?;
            let base_name = node
                .name()
                .or_else(|| mesh.name())
                .map(str::to_string)
                .unwrap_or_else(|| format!("node{}", node.index()));
            let name = unique_name(&base_name, &mut used_names);
            objects.push(Object {
                mesh_source: format!("{}#{name}", path.display()),
                name,
                meshes,
                transform: y_up_to_z_up() * world,
                kind: ObjectKind::Item,
            });
        }
        if let Some(light) = node.light() {
            lights.push(import_light(&light, &node, y_up_to_z_up() * world).map_err(fail)?);
        }
        if let Some(camera) = node.camera() {
            cameras.push(camera_node(&camera, &node, y_up_to_z_up() * world).map_err(fail)?);
        }
        let children: Vec<_> = node.children().collect();
        for child in children.into_iter().rev() {
            stack.push((child, world, depth + 1));
        }
    }
    if objects.is_empty() {
        return Err(fail(
            "no node of the scene has a mesh: nothing to render".into(),
        ));
    }
    Ok(GltfScene {
        objects,
        lights,
        cameras,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Load a `.gltf` JSON text from memory (no external files).
    fn load(json: &str) -> Result<Vec<Object>> {
        load_gltf_slice(json.as_bytes(), Path::new("/nowhere/t.gltf"))
    }

    fn message(json: &str) -> String {
        load(json)
            .expect_err("the file must be refused")
            .to_string()
    }

    #[test]
    fn an_image_without_uri_or_buffer_view_is_an_error() {
        // Minimised fuzz crasher: `Image::source()` unwrapped the missing `uri`.
        let m = message(r#"{"asset":{"version":"2.0"},"images":[{}]}"#);
        assert!(m.contains("t.gltf"), "{m}");
        assert!(
            m.contains("images[0] has neither `uri` nor `bufferView`"),
            "{m}"
        );
    }

    #[test]
    fn an_image_with_both_sources_or_no_mime_type_is_an_error() {
        let buffer = r#""buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="}],
            "bufferViews":[{"buffer":0,"byteLength":4}]"#;
        let both = format!(
            r#"{{"asset":{{"version":"2.0"}},{buffer},
            "images":[{{"uri":"a.png"}},{{"uri":"a.png","bufferView":0,"mimeType":"image/png"}}]}}"#
        );
        let m = message(&both);
        assert!(
            m.contains("images[1] has both `uri` and `bufferView`"),
            "{m}"
        );
        let no_mime =
            format!(r#"{{"asset":{{"version":"2.0"}},{buffer},"images":[{{"bufferView":0}}]}}"#);
        let m = message(&no_mime);
        assert!(
            m.contains("images[0] has a `bufferView` but no `mimeType`"),
            "{m}"
        );
    }

    #[test]
    fn an_image_view_beyond_its_buffer_is_an_error() {
        // The crate slices the buffer unchecked when decoding the image.
        let json = r#"{"asset":{"version":"2.0"},
            "buffers":[{"byteLength":4,"uri":"data:application/octet-stream;base64,AAAAAA=="}],
            "bufferViews":[{"buffer":0,"byteOffset":2,"byteLength":100}],
            "images":[{"bufferView":0,"mimeType":"image/png"}]}"#;
        let m = message(json);
        assert!(
            m.contains("images[0]: buffer view 0 (bytes 2..+100) lies outside buffer 0 (4 bytes)"),
            "{m}"
        );
    }
}
