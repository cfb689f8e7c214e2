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
use std::sync::Arc;

use glam::{Mat4, Vec3, Vec4};
use gltf::mesh::Mode;

use crate::error::{Error, Result};
use crate::mesh_util::{
    check_mesh, compute_normals, normalize_all, normals_usable, reverse_winding,
};
use crate::model::{
    FilterMode, Light, Material, Mesh, Object, ObjectKind, Sampler, Texture, WrapMode,
};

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

/// A node of the file that carries a camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraNode {
    /// Node index in the file.
    pub node: usize,
    /// Node name, if it has one.
    pub name: Option<String>,
    /// Node → world transform in our Z-up world; the glTF camera looks down its −Z axis with
    /// +Y up.
    pub transform: Mat4,
    /// The camera's projection.
    pub projection: CameraProjection,
}

/// A glTF camera's projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraProjection {
    /// Perspective: vertical field of view (radians) and optional width / height ratio.
    Perspective {
        /// Vertical field of view, radians, in (0, π).
        yfov: f64,
        /// Width / height of the field of view; `None`: the image's.
        aspect_ratio: Option<f64>,
    },
    /// Orthographic (not supported as a render camera).
    Orthographic,
}

/// Image height used when neither is given for a glTF camera (the scene default's).
const DEFAULT_CAMERA_HEIGHT: u32 = 480;
/// Aspect ratio used to derive a missing image side when the camera has no `aspectRatio`.
const DEFAULT_ASPECT: f64 = 4.0 / 3.0;

impl CameraNode {
    /// `name`, or `node N` for an unnamed node.
    pub fn label(&self) -> String {
        match &self.name {
            Some(n) => format!("{n:?} (node {})", self.node),
            None => format!("node {} (unnamed)", self.node),
        }
    }

    /// The node's camera as an OpenCV pinhole. Image size: `width`/`height` when given; a
    /// missing side follows from the other and `aspectRatio` (4:3 without one), rounded; with
    /// neither, 480 pixels high. Intrinsics follow glTF's projection matrix: `fy = (h/2) /
    /// tan(yfov/2)`, `fx = fy · (w/h) / aspectRatio` (the file's horizontal field of view spans
    /// the image width; `fx = fy` without an `aspectRatio`, or when a side was derived: square
    /// pixels), principal point centred. glTF cameras look down −Z with +Y up; ours down +Z
    /// with y down: the camera's x axis is kept and y, z are negated.
    pub fn opencv_camera(
        &self,
        width: Option<u32>,
        height: Option<u32>,
    ) -> std::result::Result<crate::Camera, String> {
        let CameraProjection::Perspective { yfov, aspect_ratio } = self.projection else {
            return Err(format!(
                "camera {} is orthographic: only perspective cameras can render a view",
                self.label()
            ));
        };
        let aspect = aspect_ratio.unwrap_or(DEFAULT_ASPECT);
        let side = |v: f64| (v.round().clamp(1.0, f64::from(u32::MAX))) as u32;
        let (w, h, derived) = match (width, height) {
            (Some(w), Some(h)) => (w, h, false),
            (Some(w), None) => (w, side(f64::from(w) / aspect), true),
            (None, Some(h)) => (side(f64::from(h) * aspect), h, true),
            (None, None) => (
                side(f64::from(DEFAULT_CAMERA_HEIGHT) * aspect),
                DEFAULT_CAMERA_HEIGHT,
                true,
            ),
        };
        let fy = f64::from(h) / 2.0 / (yfov / 2.0).tan();
        let fx = match aspect_ratio {
            Some(a) if !derived => fy * (f64::from(w) / f64::from(h)) / a,
            _ => fy,
        };
        let mut intrinsics = crate::Intrinsics::centred(w, h, fy);
        intrinsics.fx = fx;
        // Camera axes in the world: columns of the node transform, orthonormalised (a node may
        // carry scale). OpenCV z is the glTF camera's −Z, x its +X, y = z × x (down).
        let m = self.transform.as_dmat4();
        let forward = -m.z_axis.truncate();
        let right = m.x_axis.truncate();
        let position = m.w_axis.truncate();
        let z = forward.normalize_or_zero();
        let x = (right - z * right.dot(z)).normalize_or_zero();
        if z == glam::DVec3::ZERO || x == glam::DVec3::ZERO || !position.is_finite() {
            return Err(format!(
                "camera {}: the node's transform is degenerate",
                self.label()
            ));
        }
        let y = z.cross(x);
        // Rows of R are the camera axes in world coordinates.
        let r = glam::DMat3::from_cols(x, y, z).transpose();
        let camera = crate::Camera {
            intrinsics,
            r_world_to_cam: r,
            t_world_to_cam: -(r * position),
        };
        camera
            .validate()
            .map_err(|e| format!("camera {}: {e}", self.label()))?;
        Ok(camera)
    }
}

/// The camera node a user names: a node name, else a node index. The error lists the file's
/// camera nodes.
pub fn find_camera_node<'a>(
    cameras: &'a [CameraNode],
    selector: &str,
) -> std::result::Result<&'a CameraNode, String> {
    let by_name = cameras.iter().find(|c| c.name.as_deref() == Some(selector));
    let by_index = || {
        selector
            .parse::<usize>()
            .ok()
            .and_then(|i| cameras.iter().find(|c| c.node == i))
    };
    by_name.or_else(by_index).ok_or_else(|| {
        if cameras.is_empty() {
            format!("no camera node {selector:?}: the file's scene has no camera nodes")
        } else {
            let list: Vec<String> = cameras.iter().map(CameraNode::label).collect();
            format!(
                "no camera node {selector:?}; the file's camera nodes: {}",
                list.join(", ")
            )
        }
    })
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

/// Refuse a required extension we do not read, naming it. The gltf crate checks
/// `extensionsRequired` against the extensions it parses itself; mesh quantization needs no
/// parsing (the attribute readers below take its types), so it is dropped from the list the
/// crate validates.
fn check_required_extensions(json: &mut gltf::json::Root) -> std::result::Result<(), String> {
    for ext in &json.extensions_required {
        if !SUPPORTED_EXTENSIONS.contains(&ext.as_str()) {
            return Err(format!(
                "the file requires the glTF extension {ext:?}, which parallax does not support \
                 (supported: {})",
                SUPPORTED_EXTENSIONS.join(", ")
            ));
        }
    }
    json.extensions_required
        .retain(|e| e != "KHR_mesh_quantization");
    Ok(())
}

/// A `KHR_lights_punctual` light on a node with world transform `world` (Z up): it sits at the
/// node's origin and shines along the node's −Z axis.
fn import_light(
    light: &gltf::khr_lights_punctual::Light,
    node: &gltf::Node,
    world: Mat4,
) -> std::result::Result<ImportedLight, String> {
    use gltf::khr_lights_punctual::Kind;
    let what = format!("light {} (node {})", light.index(), node.index());
    let color = light.color();
    if !color.iter().all(|c| c.is_finite() && *c >= 0.0) {
        return Err(format!(
            "{what}: color {color:?} must be finite and non-negative"
        ));
    }
    let raw = light.intensity();
    if !(raw.is_finite() && raw >= 0.0) {
        return Err(format!(
            "{what}: intensity {raw} must be finite and non-negative"
        ));
    }
    let intensity = raw / GLTF_LIGHT_UNITS_PER_INTENSITY;
    let position = world.transform_point3(Vec3::ZERO);
    let axis = world.transform_vector3(Vec3::NEG_Z);
    let direction = axis.normalize_or_zero();
    if !position.is_finite() || direction == Vec3::ZERO {
        return Err(format!(
            "{what}: the node's transform gives no position or direction"
        ));
    }
    let kind = light.kind();
    let range = match (&kind, light.range()) {
        // glTF: a directional light has no range.
        (Kind::Directional, _) | (_, None) => None,
        (_, Some(r)) if r.is_finite() && r > 0.0 => Some(r),
        (_, Some(r)) => return Err(format!("{what}: range {r} must be a positive number")),
    };
    let light_model = match kind {
        Kind::Directional => Light::Sun {
            direction,
            color,
            intensity,
            // Our default sun softness: glTF gives a point-like sun no angular size.
            softness: 1.0,
        },
        Kind::Point => Light::Point {
            position,
            color,
            intensity,
        },
        Kind::Spot {
            inner_cone_angle,
            outer_cone_angle,
        } => {
            let half_pi = std::f32::consts::FRAC_PI_2;
            let ok = inner_cone_angle >= 0.0
                && inner_cone_angle <= outer_cone_angle
                && outer_cone_angle > 0.0
                && outer_cone_angle <= half_pi;
            if !ok {
                return Err(format!(
                    "{what}: spot cone angles inner {inner_cone_angle} and outer \
                     {outer_cone_angle} rad must satisfy 0 <= inner <= outer <= π/2, outer > 0"
                ));
            }
            Light::Spot {
                position,
                direction,
                color,
                intensity,
                inner_angle: inner_cone_angle,
                outer_angle: outer_cone_angle,
            }
        }
    };
    let name = light
        .name()
        .or_else(|| node.name())
        .map(str::to_string)
        .unwrap_or_else(|| format!("light{}", light.index()));
    Ok(ImportedLight {
        name,
        light: light_model,
        range,
    })
}

/// A camera node with world transform `world` (Z up).
fn camera_node(
    camera: &gltf::Camera,
    node: &gltf::Node,
    world: Mat4,
) -> std::result::Result<CameraNode, String> {
    let projection = match camera.projection() {
        gltf::camera::Projection::Orthographic(_) => CameraProjection::Orthographic,
        gltf::camera::Projection::Perspective(p) => {
            let yfov = f64::from(p.yfov());
            if !(yfov > 0.0 && yfov < std::f64::consts::PI) {
                return Err(format!(
                    "camera {} (node {}): yfov {yfov} rad must be in (0, π)",
                    camera.index(),
                    node.index()
                ));
            }
            let aspect_ratio = p.aspect_ratio().map(f64::from);
            if let Some(a) = aspect_ratio
                && !(a.is_finite() && a > 0.0)
            {
                return Err(format!(
                    "camera {} (node {}): aspectRatio {a} must be a positive number",
                    camera.index(),
                    node.index()
                ));
            }
            CameraProjection::Perspective { yfov, aspect_ratio }
        }
    };
    Ok(CameraNode {
        node: node.index(),
        name: node.name().map(str::to_string),
        transform: world,
        projection,
    })
}

/// The component types and shapes glTF allows for the attributes we read; the gltf crate's
/// readers assume them (and panic on others).
fn check_type(
    semantic: &gltf::Semantic,
    accessor: &gltf::Accessor,
) -> std::result::Result<(), String> {
    use gltf::Semantic as S;
    use gltf::accessor::{DataType as T, Dimensions as D};
    let (t, d) = (accessor.data_type(), accessor.dimensions());
    // KHR_mesh_quantization adds (normalized or not) 8/16-bit integer positions, normalized
    // signed 8/16-bit normals and signed texture coordinates to the core types.
    let normalized = accessor.normalized();
    let ok = match semantic {
        S::Positions => matches!(t, T::F32 | T::I8 | T::U8 | T::I16 | T::U16) && d == D::Vec3,
        S::Normals => (t == T::F32 || (matches!(t, T::I8 | T::I16) && normalized)) && d == D::Vec3,
        S::TexCoords(_) => matches!(t, T::F32 | T::I8 | T::U8 | T::I16 | T::U16) && d == D::Vec2,
        S::Colors(_) => matches!(t, T::F32 | T::U8 | T::U16) && matches!(d, D::Vec3 | D::Vec4),
        _ => true, // not read
    };
    if ok {
        Ok(())
    } else {
        Err(format!(
            "component type {t:?} {d:?} is not allowed for this attribute"
        ))
    }
}

/// Every primitive's POSITION accessor index must exist (see [`load_gltf_slice`]).
fn check_position_accessors(json: &gltf::json::Root) -> std::result::Result<(), String> {
    let positions = gltf::json::validation::Checked::Valid(gltf::json::mesh::Semantic::Positions);
    for (m, mesh) in json.meshes.iter().enumerate() {
        for (p, primitive) in mesh.primitives.iter().enumerate() {
            if let Some(index) = primitive.attributes.get(&positions)
                && index.value() >= json.accessors.len()
            {
                return Err(format!(
                    "mesh {m} primitive {p}: POSITION refers to accessor {} but the file has {}",
                    index.value(),
                    json.accessors.len()
                ));
            }
        }
    }
    Ok(())
}

/// glTF 2.0 requires each image to have exactly one of `uri` and `bufferView`, and a `mimeType`
/// with `bufferView`. The gltf crate's `Image::source()` unwraps these (found by fuzzing) and
/// its validation does not check them, so they are checked on the raw JSON first.
fn check_image_sources(json: &gltf::json::Root) -> std::result::Result<(), String> {
    for (i, image) in json.images.iter().enumerate() {
        match (&image.uri, &image.buffer_view) {
            (None, None) => {
                return Err(format!(
                    "images[{i}] has neither `uri` nor `bufferView` (glTF requires exactly one)"
                ));
            }
            (Some(_), Some(_)) => {
                return Err(format!(
                    "images[{i}] has both `uri` and `bufferView` (glTF requires exactly one)"
                ));
            }
            (None, Some(_)) if image.mime_type.is_none() => {
                return Err(format!(
                    "images[{i}] has a `bufferView` but no `mimeType` (glTF requires one)"
                ));
            }
            _ => {}
        }
    }
    Ok(())
}

/// An image stored in a buffer view must lie inside its buffer's data: the gltf crate slices
/// `data[offset..offset + length]` unchecked when it decodes the image.
fn check_image_views(
    document: &gltf::Document,
    buffers: &[gltf::buffer::Data],
) -> std::result::Result<(), String> {
    for image in document.images() {
        // check_image_sources made `source()` safe: a bufferView always comes with a mimeType.
        if let gltf::image::Source::View { view, .. } = image.source() {
            let available = buffers.get(view.buffer().index()).map_or(0, |b| b.0.len());
            let end = view.offset().checked_add(view.length());
            if end.is_none_or(|end| end > available) {
                return Err(format!(
                    "images[{}]: buffer view {} (bytes {}..+{}) lies outside buffer {} ({available} bytes)",
                    image.index(),
                    view.index(),
                    view.offset(),
                    view.length(),
                    view.buffer().index()
                ));
            }
        }
    }
    Ok(())
}

/// Clearer messages than the gltf crate's for the two commonest broken containers: a file that
/// is neither GLB nor JSON (the crate reports a JSON error at 1:1) and a truncated GLB.
fn check_container(bytes: &[u8]) -> std::result::Result<(), String> {
    const GLB_HEADER: usize = 12;
    if let Some(header) = bytes.strip_prefix(b"glTF") {
        if bytes.len() < GLB_HEADER {
            return Err(format!(
                "truncated GLB: {} bytes, shorter than the 12-byte header",
                bytes.len()
            ));
        }
        let declared = u32::from_le_bytes([header[4], header[5], header[6], header[7]]) as usize;
        if declared > bytes.len() {
            return Err(format!(
                "truncated GLB: the header declares {declared} bytes, the file has {}",
                bytes.len()
            ));
        }
        return Ok(());
    }
    let first = bytes
        .iter()
        .copied()
        .find(|b| !b.is_ascii_whitespace() && *b != 0xEF && *b != 0xBB && *b != 0xBF);
    if first != Some(b'{') {
        return Err("neither binary glTF (a .glb starts with the magic `glTF`) nor glTF JSON (starts with `{`)".into());
    }
    Ok(())
}

/// Relative URIs must percent-decode to UTF-8 (the gltf crate would panic otherwise).
fn check_uris(document: &gltf::Document) -> std::result::Result<(), String> {
    let buffer_uris = document.buffers().filter_map(|b| match b.source() {
        gltf::buffer::Source::Uri(u) => Some(u),
        gltf::buffer::Source::Bin => None,
    });
    let image_uris = document.images().filter_map(|i| match i.source() {
        gltf::image::Source::Uri { uri, .. } => Some(uri),
        gltf::image::Source::View { .. } => None,
    });
    for uri in buffer_uris.chain(image_uris) {
        if uri.contains(':') {
            continue; // data: and file: URIs are handled without percent-decoding
        }
        let bytes = uri.as_bytes();
        let mut decoded = Vec::with_capacity(bytes.len());
        let mut i = 0;
        while i < bytes.len() {
            let hex = |b: u8| (b as char).to_digit(16);
            match (
                bytes[i],
                bytes.get(i + 1).copied().and_then(hex),
                bytes.get(i + 2).copied().and_then(hex),
            ) {
                (b'%', Some(h), Some(l)) => {
                    decoded.push((h * 16 + l) as u8);
                    i += 3;
                }
                (b, _, _) => {
                    decoded.push(b);
                    i += 1;
                }
            }
        }
        if String::from_utf8(decoded).is_err() {
            return Err(format!("URI {uri:?} does not percent-decode to UTF-8"));
        }
    }
    Ok(())
}

/// `base`, or `base-2`, `base-3`, ... whichever is not taken yet.
pub(crate) fn unique_name(base: &str, used: &mut HashSet<String>) -> String {
    let mut name = base.to_string();
    let mut k = 2;
    while used.contains(&name) {
        name = format!("{base}-{k}");
        k += 1;
    }
    used.insert(name.clone());
    name
}

struct Loader<'a> {
    path: &'a Path,
    buffers: &'a [gltf::buffer::Data],
    images: &'a [gltf::image::Data],
    meshes: HashMap<(usize, bool), Vec<Arc<Mesh>>>,
    textures: HashMap<(usize, Option<usize>), Arc<Texture>>,
}

impl Loader<'_> {
    fn fail(&self, message: String) -> Error {
        Error::Mesh {
            path: self.path.to_path_buf(),
            message,
        }
    }

    /// All primitives of a glTF mesh (cached; a mirrored copy has reversed winding).
    fn mesh(&mut self, mesh: &gltf::Mesh, mirrored: bool) -> Result<Vec<Arc<Mesh>>> {
        if let Some(m) = self.meshes.get(&(mesh.index(), mirrored)) {
            return Ok(m.clone());
        }
        let mut out = Vec::new();
        for primitive in mesh.primitives() {
            let mut m = self.primitive(mesh, &primitive)?;
            if mirrored {
                reverse_winding(&mut m.indices);
            }
            out.push(Arc::new(m));
        }
        self.meshes.insert((mesh.index(), mirrored), out.clone());
        Ok(out)
    }

    fn primitive(&mut self, mesh: &gltf::Mesh, primitive: &gltf::Primitive) -> Result<Mesh> {
        let what = format!("mesh {} primitive {}", mesh.index(), primitive.index());
        if primitive.mode() != Mode::Triangles {
            return Err(self.fail(format!(
                "{what}: mode {:?} is not supported (only TRIANGLES)",
                primitive.mode()
            )));
        }
        for (semantic, accessor) in primitive.attributes() {
            self.check_accessor(&accessor, &format!("{what} attribute {semantic:?}"))?;
            check_type(&semantic, &accessor)
                .map_err(|m| self.fail(format!("{what} attribute {semantic:?}: {m}")))?;
        }
        if let Some(accessor) = primitive.indices() {
            self.check_accessor(&accessor, &format!("{what} indices"))?;
            use gltf::accessor::{DataType, Dimensions};
            let ok = matches!(
                accessor.data_type(),
                DataType::U8 | DataType::U16 | DataType::U32
            ) && accessor.dimensions() == Dimensions::Scalar;
            if !ok {
                // The gltf crate's reader hits `unreachable!` on other index types (found by fuzzing).
                return Err(self.fail(format!(
                    "{what} indices: {:?} {:?} is not allowed (unsigned 8/16/32-bit scalars only)",
                    accessor.data_type(),
                    accessor.dimensions()
                )));
            }
        }
        let buffers = self.buffers;
        let reader = primitive.reader(|b| buffers.get(b.index()).map(|d| &d.0[..]));
        let (material, uv_map) = self.material(&primitive.material())?;
        let attribute = |semantic: gltf::Semantic| primitive.get(&semantic);
        let positions: Vec<[f32; 3]> = attribute(gltf::Semantic::Positions)
            .and_then(|a| read_vectors::<3>(&a, buffers))
            .ok_or_else(|| self.fail(format!("{what} has no readable POSITION attribute")))?;
        let n = positions.len();
        let indices: Vec<u32> = match reader.read_indices() {
            Some(ix) => ix.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        let mut normals: Vec<[f32; 3]> = attribute(gltf::Semantic::Normals)
            .and_then(|a| read_vectors::<3>(&a, buffers))
            .unwrap_or_default();
        if normals_usable(&normals, n) {
            normalize_all(&mut normals);
        } else {
            normals = compute_normals(&positions, &indices);
        }
        let mut uvs: Vec<[f32; 2]> = attribute(gltf::Semantic::TexCoords(uv_map.set))
            .and_then(|a| read_vectors::<2>(&a, buffers))
            .unwrap_or_default();
        if uvs.len() != n {
            uvs = vec![[0.0; 2]; n];
        } else if let Some(m) = uv_map.transform {
            // An affine map of the UVs commutes with their linear interpolation across a
            // triangle, so applying it per vertex is exact.
            for uv in &mut uvs {
                let [u, v] = *uv;
                *uv = [m[0] * u + m[2] * v + m[4], m[1] * u + m[3] * v + m[5]];
            }
        }
        let mut colors: Vec<[f32; 4]> = reader
            .read_colors(0)
            .map(|c| c.into_rgba_f32().collect())
            .unwrap_or_default();
        if colors.len() != n {
            colors = vec![[1.0; 4]; n];
        }
        let mesh = Mesh {
            positions,
            normals,
            uvs,
            colors,
            indices,
            material,
        };
        check_mesh(&mesh).map_err(|m| self.fail(format!("{what}: {m}")))?;
        Ok(mesh)
    }

    /// Refuse absurd or inconsistent accessors before the reader allocates or slices.
    fn check_accessor(&self, accessor: &gltf::Accessor, what: &str) -> Result<()> {
        let count = accessor.count();
        if count == 0 || count > MAX_ACCESSOR_COUNT {
            return Err(self.fail(format!(
                "{what}: accessor count {count} is outside 1..={MAX_ACCESSOR_COUNT}"
            )));
        }
        if accessor.sparse().is_some() {
            return Err(self.fail(format!("{what}: sparse accessors are not supported")));
        }
        let Some(view) = accessor.view() else {
            return Err(self.fail(format!("{what}: accessor has no buffer view")));
        };
        let elem = accessor.size();
        let stride = view.stride().unwrap_or(elem);
        let needed = stride
            .checked_mul(count - 1)
            .and_then(|v| v.checked_add(elem))
            .and_then(|v| v.checked_add(accessor.offset()));
        let buffer_len = self
            .buffers
            .get(view.buffer().index())
            .map_or(0, |b| b.0.len());
        let view_end = view.offset().checked_add(view.length());
        match (needed, view_end) {
            (Some(need), Some(end)) if need <= view.length() && end <= buffer_len => Ok(()),
            _ => Err(self.fail(format!(
                "{what}: {count} elements of {elem} bytes (stride {stride}) do not fit in buffer view {} ({} bytes)",
                view.index(),
                view.length()
            ))),
        }
    }

    /// The material and which UV set (with which `KHR_texture_transform`) its textures read.
    fn material(&mut self, m: &gltf::Material) -> Result<(Material, UvMap)> {
        let what = match m.index() {
            Some(i) => format!("material {i}"),
            None => "the default material".to_string(),
        };
        let pbr = m.pbr_metallic_roughness();
        let base_info = pbr.base_color_texture();
        let emissive_info = m.emissive_texture();
        let uv_map = uv_map(base_info.as_ref(), emissive_info.as_ref())
            .map_err(|e| self.fail(format!("{what}: {e}")))?;
        let base_color_texture = match &base_info {
            Some(info) => Some(self.texture(&info.texture())?),
            None => None,
        };
        let strength = m.emissive_strength().unwrap_or(1.0);
        let emissive = m.emissive_factor().map(|c| c * strength);
        if !emissive.iter().all(|e| e.is_finite() && *e >= 0.0) {
            return Err(self.fail(format!(
                "{what}: emissiveFactor × emissiveStrength = {emissive:?} must be finite and non-negative"
            )));
        }
        // An emissive texture without emission would change nothing: it is not uploaded.
        let emissive_texture = match &emissive_info {
            Some(info) if emissive.iter().any(|&e| e > 0.0) => Some(self.texture(&info.texture())?),
            _ => None,
        };
        Ok((
            Material {
                base_color: pbr.base_color_factor(),
                base_color_texture,
                metallic: pbr.metallic_factor().clamp(0.0, 1.0),
                roughness: pbr.roughness_factor().clamp(0.0, 1.0),
                double_sided: m.double_sided(),
                emissive,
                emissive_texture,
                unlit: m.unlit(),
            },
            uv_map,
        ))
    }

    fn texture(&mut self, t: &gltf::Texture) -> Result<Arc<Texture>> {
        let key = (t.source().index(), t.sampler().index());
        if let Some(tex) = self.textures.get(&key) {
            return Ok(tex.clone());
        }
        let image = self
            .images
            .get(t.source().index())
            .ok_or_else(|| self.fail(format!("texture {} refers to a missing image", t.index())))?;
        crate::model::check_texture_size(image.width, image.height).map_err(|m| Error::Image {
            path: self.path.to_path_buf(),
            message: format!("image {}: {m}", t.source().index()),
        })?;
        let rgba8 = to_rgba8(image).ok_or_else(|| Error::Image {
            path: self.path.to_path_buf(),
            message: format!(
                "image {} has an unsupported pixel format {:?}",
                t.source().index(),
                image.format
            ),
        })?;
        if rgba8.len() != image.width as usize * image.height as usize * 4 {
            return Err(Error::Image {
                path: self.path.to_path_buf(),
                message: format!("image {} has an inconsistent size", t.source().index()),
            });
        }
        let tex = Arc::new(Texture {
            width: image.width,
            height: image.height,
            rgba8,
            sampler: sampler(&t.sampler()),
        });
        self.textures.insert(key, tex.clone());
        Ok(tex)
    }
}

/// Which `TEXCOORD_n` a primitive's textures read, and the `KHR_texture_transform` applied to it
/// as `[m00, m10, m01, m11, t0, t1]` (column-major 2×3: uv' = M·uv + t).
#[derive(Debug, Clone, Copy, PartialEq)]
struct UvMap {
    set: u32,
    transform: Option<[f32; 6]>,
}

/// The UV map of a material's base-colour and emissive textures: meshes have one UV set, so
/// both must read the same set with the same transform.
fn uv_map(
    base: Option<&gltf::texture::Info>,
    emissive: Option<&gltf::texture::Info>,
) -> std::result::Result<UvMap, String> {
    let of = |info: &gltf::texture::Info| -> std::result::Result<UvMap, String> {
        let Some(t) = info.texture_transform() else {
            return Ok(UvMap {
                set: info.tex_coord(),
                transform: None,
            });
        };
        let ([ox, oy], r, [sx, sy]) = (t.offset(), t.rotation(), t.scale());
        if ![ox, oy, r, sx, sy].iter().all(|v| v.is_finite()) {
            return Err("KHR_texture_transform has a non-finite value".into());
        }
        // glTF: uv' = T(offset) · R(rotation) · S(scale) · uv, R = [cos sin; −sin cos].
        let (sin, cos) = r.sin_cos();
        Ok(UvMap {
            set: t.tex_coord().unwrap_or(info.tex_coord()),
            transform: Some([cos * sx, -sin * sx, sin * sy, cos * sy, ox, oy]),
        })
    };
    match (base.map(of).transpose()?, emissive.map(of).transpose()?) {
        (Some(a), Some(b)) if a != b => Err(format!(
            "the base colour texture reads TEXCOORD_{} {} and the emissive texture TEXCOORD_{} {}; \
             parallax keeps one UV set per mesh, so both must use the same set and transform",
            a.set,
            describe_transform(a.transform),
            b.set,
            describe_transform(b.transform)
        )),
        (Some(a), _) | (None, Some(a)) => Ok(a),
        (None, None) => Ok(UvMap {
            set: 0,
            transform: None,
        }),
    }
}

fn describe_transform(t: Option<[f32; 6]>) -> String {
    match t {
        None => "untransformed".into(),
        Some(m) => format!("with transform {m:?}"),
    }
}

/// An attribute as `f32` vectors: floats as they are, integers (core glTF normalized UVs,
/// `KHR_mesh_quantization`) divided by their type's maximum when `normalized`, as glTF defines
/// (signed: max(c / max, −1)), else converted as plain numbers. `None` when unreadable.
fn read_vectors<const N: usize>(
    accessor: &gltf::Accessor,
    buffers: &[gltf::buffer::Data],
) -> Option<Vec<[f32; N]>>
where
    [f32; N]: gltf::accessor::Item,
    [i8; N]: gltf::accessor::Item,
    [u8; N]: gltf::accessor::Item,
    [i16; N]: gltf::accessor::Item,
    [u16; N]: gltf::accessor::Item,
{
    use gltf::accessor::{DataType as T, Item, Iter};
    let get = |b: gltf::Buffer| buffers.get(b.index()).map(|d| &d.0[..]);
    let normalized = accessor.normalized();
    fn convert<C: Copy, const N: usize>(
        it: Option<Iter<'_, [C; N]>>,
        f: impl Fn(C) -> f32,
    ) -> Option<Vec<[f32; N]>>
    where
        [C; N]: Item,
    {
        Some(it?.map(|v| v.map(&f)).collect())
    }
    let scaled = |max: f32| move |c: f32| if normalized { (c / max).max(-1.0) } else { c };
    let accessor = accessor.clone();
    match accessor.data_type() {
        T::F32 => Iter::<[f32; N]>::new(accessor, get).map(|it| it.collect()),
        T::I8 => convert(Iter::<[i8; N]>::new(accessor, get), |c| {
            scaled(127.0)(f32::from(c))
        }),
        T::U8 => convert(Iter::<[u8; N]>::new(accessor, get), |c| {
            scaled(255.0)(f32::from(c))
        }),
        T::I16 => convert(Iter::<[i16; N]>::new(accessor, get), |c| {
            scaled(32767.0)(f32::from(c))
        }),
        T::U16 => convert(Iter::<[u16; N]>::new(accessor, get), |c| {
            scaled(65535.0)(f32::from(c))
        }),
        // check_type refuses 32-bit integer attributes before reading.
        T::U32 => None,
    }
}

/// glTF sampler → ours (mipmapped min filters map to their base filter; default linear/repeat).
fn sampler(s: &gltf::texture::Sampler) -> Sampler {
    use gltf::texture::{MagFilter, MinFilter, WrappingMode};
    let wrap = |w: WrappingMode| match w {
        WrappingMode::ClampToEdge => WrapMode::ClampToEdge,
        WrappingMode::MirroredRepeat => WrapMode::MirroredRepeat,
        WrappingMode::Repeat => WrapMode::Repeat,
    };
    Sampler {
        mag_filter: match s.mag_filter() {
            Some(MagFilter::Nearest) => FilterMode::Nearest,
            _ => FilterMode::Linear,
        },
        min_filter: match s.min_filter() {
            Some(
                MinFilter::Nearest
                | MinFilter::NearestMipmapNearest
                | MinFilter::NearestMipmapLinear,
            ) => FilterMode::Nearest,
            _ => FilterMode::Linear,
        },
        wrap_u: wrap(s.wrap_s()),
        wrap_v: wrap(s.wrap_t()),
    }
}

/// Decoded glTF image → tightly packed RGBA8 (16-bit channels keep their high byte).
fn to_rgba8(image: &gltf::image::Data) -> Option<Vec<u8>> {
    use gltf::image::Format;
    let p = &image.pixels;
    let px = |chunk: usize, f: &dyn Fn(&[u8]) -> [u8; 4]| -> Vec<u8> {
        p.chunks_exact(chunk).flat_map(f).collect()
    };
    let hi = |c: &[u8], k: usize| c[2 * k + 1]; // little-endian u16: high byte second
    let fl = |c: &[u8], k: usize| {
        let v = f32::from_le_bytes([c[4 * k], c[4 * k + 1], c[4 * k + 2], c[4 * k + 3]]);
        (v.clamp(0.0, 1.0) * 255.0).round() as u8
    };
    Some(match image.format {
        Format::R8 => px(1, &|c| [c[0], c[0], c[0], 255]),
        Format::R8G8 => px(2, &|c| [c[0], c[0], c[0], c[1]]),
        Format::R8G8B8 => px(3, &|c| [c[0], c[1], c[2], 255]),
        Format::R8G8B8A8 => p.clone(),
        Format::R16 => px(2, &|c| [hi(c, 0), hi(c, 0), hi(c, 0), 255]),
        Format::R16G16 => px(4, &|c| [hi(c, 0), hi(c, 0), hi(c, 0), hi(c, 1)]),
        Format::R16G16B16 => px(6, &|c| [hi(c, 0), hi(c, 1), hi(c, 2), 255]),
        Format::R16G16B16A16 => px(8, &|c| [hi(c, 0), hi(c, 1), hi(c, 2), hi(c, 3)]),
        Format::R32G32B32FLOAT => px(12, &|c| [fl(c, 0), fl(c, 1), fl(c, 2), 255]),
        Format::R32G32B32A32FLOAT => px(16, &|c| [fl(c, 0), fl(c, 1), fl(c, 2), fl(c, 3)]),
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
