//! Mesh primitives, materials, textures and samplers of a glTF file → our meshes and materials.

use std::collections::{HashMap, HashSet};
use std::path::Path;
use std::sync::Arc;

use gltf::mesh::Mode;

use super::MAX_ACCESSOR_COUNT;
use super::checks::check_type;
use crate::error::{Error, Result};
use crate::mesh_util::{
    check_mesh, compute_normals, normalize_all, normals_usable, reverse_winding,
};
use crate::model::{FilterMode, Material, Mesh, Sampler, Texture, WrapMode};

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

pub(super) struct Loader<'a> {
    pub(super) path: &'a Path,
    pub(super) buffers: &'a [gltf::buffer::Data],
    pub(super) images: &'a [gltf::image::Data],
    pub(super) meshes: HashMap<(usize, bool), Vec<Arc<Mesh>>>,
    pub(super) textures: HashMap<(usize, Option<usize>), Arc<Texture>>,
}

impl Loader<'_> {
    fn fail(&self, message: String) -> Error {
        Error::Mesh {
            path: self.path.to_path_buf(),
            message,
        }
    }

    /// All primitives of a glTF mesh (cached; a mirrored copy has reversed winding).
    pub(super) fn mesh(&mut self, mesh: &gltf::Mesh, mirrored: bool) -> Result<Vec<Arc<Mesh>>> {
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
pub(super) struct UvMap {
    pub(super) set: u32,
    pub(super) transform: Option<[f32; 6]>,
}

/// The UV map of a material's base-colour and emissive textures: meshes have one UV set, so
/// both must read the same set with the same transform.
pub(super) fn uv_map(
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

pub(super) fn describe_transform(t: Option<[f32; 6]>) -> String {
    match t {
        None => "untransformed".into(),
        Some(m) => format!("with transform {m:?}"),
    }
}

/// An attribute as `f32` vectors: floats as they are, integers (core glTF normalized UVs,
/// `KHR_mesh_quantization`) divided by their type's maximum when `normalized`, as glTF defines
/// (signed: max(c / max, −1)), else converted as plain numbers. `None` when unreadable.
pub(super) fn read_vectors<const N: usize>(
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
pub(super) fn sampler(s: &gltf::texture::Sampler) -> Sampler {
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
pub(super) fn to_rgba8(image: &gltf::image::Data) -> Option<Vec<u8>> {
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
