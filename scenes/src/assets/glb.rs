//! Writing meshes as a binary glTF 2.0 (`.glb`) file: one node, one mesh, one primitive per
//! [`Mesh`]. Geometry is converted from our Z-up world to glTF's Y up with
//! (x, y, z) → (x, z, −y), the inverse of the loader's conversion, so a round trip is exact.

use std::sync::Arc;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::model::{FilterMode, Mesh, Texture, WrapMode};

/// Encode `meshes` as a GLB file whose single node is called `name`.
pub fn export_glb_named(name: &str, meshes: &[Arc<Mesh>]) -> Result<Vec<u8>> {
    let mut glb = GlbBuilder::default();
    for (index, mesh) in meshes.iter().enumerate() {
        glb.add_mesh(index, mesh)?;
    }
    glb.finish(name)
}

const ARRAY_BUFFER: u32 = 34962;
const ELEMENT_ARRAY_BUFFER: u32 = 34963;
const FLOAT: u32 = 5126;
const UNSIGNED_INT: u32 = 5125;

/// The binary chunk and the glTF arrays of a file being written, one primitive per mesh.
#[derive(Default)]
struct GlbBuilder {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
    materials: Vec<Value>,
    images: Vec<Value>,
    textures: Vec<Value>,
    samplers: Vec<Value>,
    primitives: Vec<Value>,
}

impl GlbBuilder {
    /// Append bytes as a new buffer view (4-byte aligned) and return its index.
    fn push_view(&mut self, bytes: &[u8], target: Option<u32>) -> usize {
        self.pad_bin();
        let mut view =
            json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        self.views.len() - 1
    }

    /// Zero bytes up to a multiple of 4.
    fn pad_bin(&mut self) {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
    }

    /// A float vertex attribute of `count` elements of `kind` (with `extra` accessor keys);
    /// returns its accessor.
    fn attribute(&mut self, data: Vec<u8>, count: usize, kind: &str, extra: Value) -> usize {
        let view = self.push_view(&data, Some(ARRAY_BUFFER));
        let mut a =
            json!({"bufferView": view, "componentType": FLOAT, "count": count, "type": kind});
        if let Value::Object(map) = extra {
            for (k, v) in map {
                a[k] = v;
            }
        }
        self.accessors.push(a);
        self.accessors.len() - 1
    }

    /// Mesh `index` as one primitive: its attributes (converted to Y up), indices and
    /// material (with its texture as a PNG).
    fn add_mesh(&mut self, index: usize, mesh: &Mesh) -> Result<()> {
        crate::mesh_util::check_mesh(mesh)
            .map_err(|m| Error::Value(format!("cannot export mesh {index}: {m}")))?;
        if mesh.positions.is_empty() || mesh.indices.is_empty() {
            return Err(Error::Value(format!(
                "cannot export mesh {index}: it has no triangles"
            )));
        }
        let to_y_up = |v: &[f32; 3]| [v[0], v[2], -v[1]];
        let positions: Vec<[f32; 3]> = mesh.positions.iter().map(to_y_up).collect();
        let normals: Vec<[f32; 3]> = mesh.normals.iter().map(to_y_up).collect();
        let (mut lo, mut hi) = ([f32::MAX; 3], [f32::MIN; 3]);
        for p in &positions {
            for k in 0..3 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
        let n = positions.len();
        let pos = self.attribute(
            f32_bytes(positions.iter().flatten()),
            n,
            "VEC3",
            json!({"min": lo, "max": hi}),
        );
        let nor = self.attribute(f32_bytes(normals.iter().flatten()), n, "VEC3", json!({}));
        let uv = self.attribute(f32_bytes(mesh.uvs.iter().flatten()), n, "VEC2", json!({}));
        let col = self.attribute(
            f32_bytes(mesh.colors.iter().flatten()),
            n,
            "VEC4",
            json!({}),
        );
        let index_bytes: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = self.push_view(&index_bytes, Some(ELEMENT_ARRAY_BUFFER));
        self.accessors.push(
            json!({"bufferView": view, "componentType": UNSIGNED_INT, "count": mesh.indices.len(), "type": "SCALAR"}),
        );
        let ind = self.accessors.len() - 1;
        let material = self.add_material(mesh)?;
        self.primitives.push(json!({
            "attributes": {"POSITION": pos, "NORMAL": nor, "TEXCOORD_0": uv, "COLOR_0": col},
            "indices": ind,
            "material": material,
            "mode": 4,
        }));
        Ok(())
    }

    /// The mesh's material (metallic-roughness, its base colour texture embedded as a PNG);
    /// returns its index.
    fn add_material(&mut self, mesh: &Mesh) -> Result<usize> {
        let m = &mesh.material;
        let mut pbr = json!({
            "baseColorFactor": m.base_color,
            "metallicFactor": m.metallic,
            "roughnessFactor": m.roughness,
        });
        if let Some(tex) = &m.base_color_texture {
            let png = encode_png(tex)?;
            let view = self.push_view(&png, None);
            self.images
                .push(json!({"bufferView": view, "mimeType": "image/png"}));
            self.samplers.push(sampler_json(tex));
            self.textures
                .push(json!({"source": self.images.len() - 1, "sampler": self.samplers.len() - 1}));
            pbr["baseColorTexture"] = json!({"index": self.textures.len() - 1});
        }
        self.materials
            .push(json!({"pbrMetallicRoughness": pbr, "doubleSided": m.double_sided}));
        Ok(self.materials.len() - 1)
    }

    /// The GLB file: header, the JSON chunk (space-padded) and the binary chunk.
    fn finish(mut self, name: &str) -> Result<Vec<u8>> {
        self.pad_bin();
        let bin = self.bin;
        let mut doc = json!({
            "asset": {"version": "2.0", "generator": "parallax scenes"},
            "scene": 0,
            "scenes": [{"nodes": [0]}],
            "nodes": [{"name": name, "mesh": 0}],
            "meshes": [{"name": name, "primitives": self.primitives}],
            "materials": self.materials,
            "accessors": self.accessors,
            "bufferViews": self.views,
            "buffers": [{"byteLength": bin.len()}],
        });
        if !self.images.is_empty() {
            doc["images"] = json!(self.images);
            doc["textures"] = json!(self.textures);
            doc["samplers"] = json!(self.samplers);
        }
        let mut json_bytes = serde_json::to_vec(&doc)
            .map_err(|e| Error::Value(format!("cannot encode glTF JSON: {e}")))?;
        while !json_bytes.len().is_multiple_of(4) {
            json_bytes.push(b' ');
        }
        let total = 12 + 8 + json_bytes.len() + 8 + bin.len();
        let total = u32::try_from(total)
            .map_err(|_| Error::Value("meshes are too large for one GLB file (4 GiB)".into()))?;
        let mut out = Vec::with_capacity(total as usize);
        out.extend_from_slice(b"glTF");
        out.extend_from_slice(&2u32.to_le_bytes());
        out.extend_from_slice(&total.to_le_bytes());
        out.extend_from_slice(&(json_bytes.len() as u32).to_le_bytes());
        out.extend_from_slice(b"JSON");
        out.extend_from_slice(&json_bytes);
        out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
        out.extend_from_slice(b"BIN\0");
        out.extend_from_slice(&bin);
        Ok(out)
    }
}

fn f32_bytes<'a>(values: impl Iterator<Item = &'a f32>) -> Vec<u8> {
    values.flat_map(|v| v.to_le_bytes()).collect()
}

fn encode_png(tex: &Texture) -> Result<Vec<u8>> {
    use image::ImageEncoder;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(
            &tex.rgba8,
            tex.width,
            tex.height,
            image::ExtendedColorType::Rgba8,
        )
        .map_err(|e| Error::Value(format!("cannot encode texture as PNG: {e}")))?;
    Ok(png)
}

fn sampler_json(tex: &Texture) -> Value {
    let filter = |f: FilterMode| match f {
        FilterMode::Nearest => 9728,
        FilterMode::Linear => 9729,
    };
    let wrap = |w: WrapMode| match w {
        WrapMode::ClampToEdge => 33071,
        WrapMode::MirroredRepeat => 33648,
        WrapMode::Repeat => 10497,
    };
    let s = tex.sampler;
    json!({"magFilter": filter(s.mag_filter), "minFilter": filter(s.min_filter), "wrapS": wrap(s.wrap_u), "wrapT": wrap(s.wrap_v)})
}
