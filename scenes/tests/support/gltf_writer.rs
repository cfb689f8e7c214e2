//! Writes small glTF files for the tests: one base64 `data:` buffer, accessors from slices,
//! PNG textures as `data:` URIs. Shared by the scenes and renderer tests (`#[path]`).
#![allow(dead_code)]

use serde_json::{Value, json};

/// glTF component types.
pub const BYTE: u32 = 5120;
pub const UNSIGNED_BYTE: u32 = 5121;
pub const SHORT: u32 = 5122;
pub const UNSIGNED_SHORT: u32 = 5123;
pub const FLOAT: u32 = 5126;

/// Accumulates one binary buffer with its buffer views and accessors.
#[derive(Default)]
pub struct GltfWriter {
    bin: Vec<u8>,
    views: Vec<Value>,
    accessors: Vec<Value>,
}

impl GltfWriter {
    /// An accessor of `count` elements of `kind` ("VEC3", ...) over `bytes`, in a view of its
    /// own (4-byte aligned, `stride` when given).
    pub fn accessor(
        &mut self,
        bytes: &[u8],
        component_type: u32,
        count: usize,
        kind: &str,
        normalized: bool,
        stride: Option<usize>,
    ) -> usize {
        while !self.bin.len().is_multiple_of(4) {
            self.bin.push(0);
        }
        let mut view =
            json!({"buffer": 0, "byteOffset": self.bin.len(), "byteLength": bytes.len()});
        if let Some(s) = stride {
            view["byteStride"] = json!(s);
        }
        self.bin.extend_from_slice(bytes);
        self.views.push(view);
        let mut accessor = json!({
            "bufferView": self.views.len() - 1,
            "componentType": component_type,
            "count": count,
            "type": kind,
        });
        if normalized {
            accessor["normalized"] = json!(true);
        }
        self.accessors.push(accessor);
        self.accessors.len() - 1
    }

    /// `min`/`max` of an accessor (glTF requires them on POSITION).
    pub fn min_max(&mut self, accessor: usize, min: &[f64], max: &[f64]) {
        self.accessors[accessor]["min"] = json!(min);
        self.accessors[accessor]["max"] = json!(max);
    }

    /// f32 VEC3 positions with their bounds.
    pub fn positions(&mut self, points: &[[f32; 3]]) -> usize {
        let bytes: Vec<u8> = points
            .iter()
            .flatten()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let a = self.accessor(&bytes, FLOAT, points.len(), "VEC3", false, None);
        let lo: Vec<f64> = (0..3)
            .map(|k| {
                points
                    .iter()
                    .map(|p| f64::from(p[k]))
                    .fold(f64::MAX, f64::min)
            })
            .collect();
        let hi: Vec<f64> = (0..3)
            .map(|k| {
                points
                    .iter()
                    .map(|p| f64::from(p[k]))
                    .fold(f64::MIN, f64::max)
            })
            .collect();
        self.min_max(a, &lo, &hi);
        a
    }

    /// f32 VEC2 (texture coordinates).
    pub fn vec2(&mut self, uvs: &[[f32; 2]]) -> usize {
        let bytes: Vec<u8> = uvs.iter().flatten().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, FLOAT, uvs.len(), "VEC2", false, None)
    }

    /// u16 triangle indices.
    pub fn indices(&mut self, indices: &[u16]) -> usize {
        let bytes: Vec<u8> = indices.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.accessor(&bytes, UNSIGNED_SHORT, indices.len(), "SCALAR", false, None)
    }

    /// A square of side `2·half` in glTF's XZ plane facing +Y (our up), UV (0,0) at glTF
    /// (−half, 0, −half) (our (−half, +half, 0), top-left seen from above) and (1,1) at
    /// (half, 0, half): a primitive JSON with POSITION, TEXCOORD_0 and indices.
    pub fn square(&mut self, half: f32, material: Option<usize>) -> Value {
        let h = half;
        let positions = self.positions(&[[-h, 0.0, h], [h, 0.0, h], [h, 0.0, -h], [-h, 0.0, -h]]);
        let uvs = self.vec2(&[[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]]);
        let indices = self.indices(&[0, 1, 2, 0, 2, 3]);
        let mut p = json!({
            "attributes": {"POSITION": positions, "TEXCOORD_0": uvs},
            "indices": indices,
        });
        if let Some(m) = material {
            p["material"] = json!(m);
        }
        p
    }

    /// The glTF JSON text of `doc` with this writer's buffer, views and accessors added.
    pub fn finish(self, mut doc: Value) -> String {
        doc["asset"] = json!({"version": "2.0"});
        doc["buffers"] = json!([{
            "byteLength": self.bin.len(),
            "uri": format!("data:application/octet-stream;base64,{}", base64(&self.bin)),
        }]);
        doc["bufferViews"] = Value::Array(self.views);
        doc["accessors"] = Value::Array(self.accessors);
        doc.to_string()
    }
}

/// A PNG of `width`×`height` RGBA8 pixels (rows top first) as a `data:` URI.
pub fn png_uri(width: u32, height: u32, rgba: &[u8]) -> String {
    let image = image::RgbaImage::from_raw(width, height, rgba.to_vec()).expect("pixel count");
    let mut bytes = std::io::Cursor::new(Vec::new());
    image
        .write_to(&mut bytes, image::ImageFormat::Png)
        .expect("PNG encoding");
    format!("data:image/png;base64,{}", base64(bytes.get_ref()))
}

/// Standard base64 with padding.
pub fn base64(bytes: &[u8]) -> String {
    const ALPHABET: &[u8] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut out = String::new();
    for chunk in bytes.chunks(3) {
        let b = [
            chunk[0],
            *chunk.get(1).unwrap_or(&0),
            *chunk.get(2).unwrap_or(&0),
        ];
        let n = u32::from(b[0]) << 16 | u32::from(b[1]) << 8 | u32::from(b[2]);
        for k in 0..4 {
            if k <= chunk.len() {
                out.push(ALPHABET[(n >> (18 - 6 * k) & 63) as usize] as char);
            } else {
                out.push('=');
            }
        }
    }
    out
}

/// Quaternion [x, y, z, w] of a rotation by `deg` degrees about the unit `axis`.
pub fn quat(axis: [f32; 3], deg: f32) -> [f32; 4] {
    let (s, c) = (deg.to_radians() / 2.0).sin_cos();
    [axis[0] * s, axis[1] * s, axis[2] * s, c]
}
