//! glTF 2.0 (`.gltf` with embedded or external buffers, `.glb`) → scene objects.
//!
//! glTF is Y up; parallax is Z up. Every object's transform is `C · node_world`, where
//! `C` maps (x, y, z)_gltf → (x, −z, y): a +90° rotation about X. Meshes stay in their node's
//! local glTF frame (shared between nodes that reuse them).

use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Arc;

use glam::{Mat4, Vec4};
use gltf::mesh::Mode;

use crate::error::{Error, Result};
use crate::mesh_util::{
    check_mesh, compute_normals, normalize_all, normals_usable, reverse_winding,
};
use crate::model::{FilterMode, Material, Mesh, Object, ObjectKind, Sampler, Texture, WrapMode};

/// Largest number of elements accepted in one accessor (checked before anything is allocated).
pub const MAX_ACCESSOR_COUNT: usize = 1 << 24;
/// Deepest node hierarchy accepted (deeper is treated as a cycle).
const MAX_DEPTH: usize = 256;

/// The glTF (Y up) → parallax (Z up) change of basis: (x, y, z) → (x, −z, y).
pub fn y_up_to_z_up() -> Mat4 {
    Mat4::from_cols(Vec4::X, Vec4::Z, -Vec4::Y, Vec4::W)
}

/// Load every mesh-carrying node of the default scene (or scene 0) of a glTF/GLB file as one
/// [`Object`] (kind `Item`) named after the node (or its mesh, or `nodeN`), made unique with
/// `-2`, `-3`, ... suffixes.
pub fn load_gltf(path: &Path) -> Result<Vec<Object>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_gltf_slice(&bytes, path)
}

/// [`load_gltf`] on bytes already in memory (`.gltf` JSON or `.glb`). `path` names the file in
/// error messages and its folder resolves relative buffer and image URIs.
pub fn load_gltf_slice(bytes: &[u8], path: &Path) -> Result<Vec<Object>> {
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
    let json = document.into_json();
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
                name,
                meshes,
                transform: y_up_to_z_up() * world,
                kind: ObjectKind::Item,
            });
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
    Ok(objects)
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
    let ok = match semantic {
        S::Positions | S::Normals => t == T::F32 && d == D::Vec3,
        S::TexCoords(_) => matches!(t, T::F32 | T::U8 | T::U16) && d == D::Vec2,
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
        let positions: Vec<[f32; 3]> = reader
            .read_positions()
            .ok_or_else(|| self.fail(format!("{what} has no readable POSITION attribute")))?
            .collect();
        let n = positions.len();
        let indices: Vec<u32> = match reader.read_indices() {
            Some(ix) => ix.into_u32().collect(),
            None => (0..n as u32).collect(),
        };
        let mut normals: Vec<[f32; 3]> = reader
            .read_normals()
            .map(|it| it.collect())
            .unwrap_or_default();
        if normals_usable(&normals, n) {
            normalize_all(&mut normals);
        } else {
            normals = compute_normals(&positions, &indices);
        }
        let mut uvs: Vec<[f32; 2]> = reader
            .read_tex_coords(0)
            .map(|t| t.into_f32().collect())
            .unwrap_or_default();
        if uvs.len() != n {
            uvs = vec![[0.0; 2]; n];
        }
        let mut colors: Vec<[f32; 4]> = reader
            .read_colors(0)
            .map(|c| c.into_rgba_f32().collect())
            .unwrap_or_default();
        if colors.len() != n {
            colors = vec![[1.0; 4]; n];
        }
        let material = self.material(&primitive.material())?;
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

    fn material(&mut self, m: &gltf::Material) -> Result<Material> {
        let pbr = m.pbr_metallic_roughness();
        let base_color_texture = match pbr.base_color_texture() {
            Some(info) => Some(self.texture(&info.texture())?),
            None => None,
        };
        Ok(Material {
            base_color: pbr.base_color_factor(),
            base_color_texture,
            metallic: pbr.metallic_factor().clamp(0.0, 1.0),
            roughness: pbr.roughness_factor().clamp(0.0, 1.0),
            double_sided: m.double_sided(),
        })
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
