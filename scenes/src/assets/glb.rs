//! Writing meshes as a binary glTF 2.0 (`.glb`) file: one node, one mesh, one primitive per
//! [`Mesh`]. Geometry is converted from our Z-up world to glTF's Y up with
//! (x, y, z) → (x, z, −y), the inverse of the loader's conversion, so a round trip is exact.

use std::sync::Arc;

use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::model::{FilterMode, Mesh, Texture, WrapMode};

/// Encode `meshes` as a GLB file whose single node is called `name`.
pub fn export_glb_named(name: &str, meshes: &[Arc<Mesh>]) -> Result<Vec<u8>> {
    let mut bin: Vec<u8> = Vec::new();
    let mut views: Vec<Value> = Vec::new();
    let mut accessors: Vec<Value> = Vec::new();
    let mut materials: Vec<Value> = Vec::new();
    let mut images: Vec<Value> = Vec::new();
    let mut textures: Vec<Value> = Vec::new();
    let mut samplers: Vec<Value> = Vec::new();
    let mut primitives: Vec<Value> = Vec::new();

    // Append bytes as a new buffer view (4-byte aligned) and return its index.
    let mut push_view = |bin: &mut Vec<u8>, bytes: &[u8], target: Option<u32>| -> usize {
        while !bin.len().is_multiple_of(4) {
            bin.push(0);
        }
        let mut view = json!({"buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len()});
        if let Some(t) = target {
            view["target"] = json!(t);
        }
        bin.extend_from_slice(bytes);
        views.push(view);
        views.len() - 1
    };
    const ARRAY_BUFFER: u32 = 34962;
    const ELEMENT_ARRAY_BUFFER: u32 = 34963;
    const FLOAT: u32 = 5126;
    const UNSIGNED_INT: u32 = 5125;

    for (index, mesh) in meshes.iter().enumerate() {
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
        let mut attribute = |bin: &mut Vec<u8>, data: Vec<u8>, kind: &str, extra: Value| -> usize {
            let view = push_view(bin, &data, Some(ARRAY_BUFFER));
            let mut a =
                json!({"bufferView": view, "componentType": FLOAT, "count": n, "type": kind});
            if let Value::Object(map) = extra {
                for (k, v) in map {
                    a[k] = v;
                }
            }
            accessors.push(a);
            accessors.len() - 1
        };
        let pos = attribute(
            &mut bin,
            f32_bytes(positions.iter().flatten()),
            "VEC3",
            json!({"min": lo, "max": hi}),
        );
        let nor = attribute(
            &mut bin,
            f32_bytes(normals.iter().flatten()),
            "VEC3",
            json!({}),
        );
        let uv = attribute(
            &mut bin,
            f32_bytes(mesh.uvs.iter().flatten()),
            "VEC2",
            json!({}),
        );
        let col = attribute(
            &mut bin,
            f32_bytes(mesh.colors.iter().flatten()),
            "VEC4",
            json!({}),
        );
        let index_bytes: Vec<u8> = mesh.indices.iter().flat_map(|i| i.to_le_bytes()).collect();
        let view = push_view(&mut bin, &index_bytes, Some(ELEMENT_ARRAY_BUFFER));
        accessors.push(
            json!({"bufferView": view, "componentType": UNSIGNED_INT, "count": mesh.indices.len(), "type": "SCALAR"}),
        );
        let ind = accessors.len() - 1;

        let m = &mesh.material;
        let mut pbr = json!({
            "baseColorFactor": m.base_color,
            "metallicFactor": m.metallic,
            "roughnessFactor": m.roughness,
        });
        if let Some(tex) = &m.base_color_texture {
            let png = encode_png(tex)?;
            let view = push_view(&mut bin, &png, None);
            images.push(json!({"bufferView": view, "mimeType": "image/png"}));
            samplers.push(sampler_json(tex));
            textures.push(json!({"source": images.len() - 1, "sampler": samplers.len() - 1}));
            pbr["baseColorTexture"] = json!({"index": textures.len() - 1});
        }
        materials.push(json!({"pbrMetallicRoughness": pbr, "doubleSided": m.double_sided}));
        primitives.push(json!({
            "attributes": {"POSITION": pos, "NORMAL": nor, "TEXCOORD_0": uv, "COLOR_0": col},
            "indices": ind,
            "material": materials.len() - 1,
            "mode": 4,
        }));
    }
    while !bin.len().is_multiple_of(4) {
        bin.push(0);
    }
    let mut doc = json!({
        "asset": {"version": "2.0", "generator": "parallax scenes"},
        "scene": 0,
        "scenes": [{"nodes": [0]}],
        "nodes": [{"name": name, "mesh": 0}],
        "meshes": [{"name": name, "primitives": primitives}],
        "materials": materials,
        "accessors": accessors,
        "bufferViews": views,
        "buffers": [{"byteLength": bin.len()}],
    });
    if !images.is_empty() {
        doc["images"] = json!(images);
        doc["textures"] = json!(textures);
        doc["samplers"] = json!(samplers);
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
