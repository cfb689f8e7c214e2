//! Wavefront OBJ + MTL (`tobj`) → scene objects.
//!
//! Faces are loaded untriangulated and ear-clipped here (tobj's own triangulation is a fan,
//! wrong for concave polygons). OBJ has no fixed up axis; like Blender's exporter we treat
//! it as Y up and apply the same (x, y, z) → (x, −z, y) change of basis as for glTF.

use std::cell::RefCell;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::Vec3;

use crate::error::{Error, Result};
use crate::gltf_loader::{unique_name, y_up_to_z_up};
use crate::mesh_util::{
    check_mesh, compute_normals, normalize_all, normals_usable, triangulate_polygon,
};
use crate::model::{Material, Mesh, Object, ObjectKind, Sampler, Texture, check_texture_size};

/// Load an OBJ file: one [`Object`] per OBJ object/group name, one [`Mesh`] per material
/// used by it.
pub fn load_obj(path: &Path) -> Result<Vec<Object>> {
    let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    load_obj_str(&text, path)
}

/// [`load_obj`] on text already in memory. `path` names the file in error messages and its
/// folder resolves `mtllib` files.
pub fn load_obj_str(text: &str, path: &Path) -> Result<Vec<Object>> {
    let fail = |message: String| Error::Mesh {
        path: path.to_path_buf(),
        message,
    };
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();

    let (models, materials, mtl_files) = match parse(text, &dir) {
        // Normal indices that point past the `vn` list: drop all normals and compute them.
        Err(tobj::LoadError::FaceNormalOutOfBounds) => parse(&strip_face_normals(text), &dir),
        other => other,
    }
    .map_err(|e| match first_bad_number_line(text) {
        Some(line) => fail(format!("line {line}: cannot parse OBJ: {e}")),
        None => fail(format!("cannot parse OBJ: {e}")),
    })?;
    let materials = materials.map_err(|e| {
        // tobj only says "open file failed": name the library and the OS reason when we can.
        let unreadable = mtl_files
            .iter()
            .find_map(|p| std::fs::File::open(p).err().map(|io| (p, io)));
        match unreadable {
            Some((file, io)) => fail(format!(
                "cannot load material library {}: {io}",
                file.display()
            )),
            None => {
                let files: Vec<String> =
                    mtl_files.iter().map(|p| p.display().to_string()).collect();
                fail(format!(
                    "cannot load material library {}: {e}",
                    files.join(", ")
                ))
            }
        }
    })?;
    // Textures are relative to the MTL file; with several libraries the first one's folder wins.
    let mtl_dir = mtl_files
        .first()
        .and_then(|p| p.parent())
        .map(Path::to_path_buf)
        .unwrap_or(dir);

    let mut converted: HashMap<Option<usize>, Material> = HashMap::new();
    let mut textures: HashMap<PathBuf, Arc<Texture>> = HashMap::new();
    let mut objects: Vec<Object> = Vec::new();
    let mut used = HashSet::new();
    let mut last_name: Option<String> = None;
    for model in &models {
        let material = match converted.get(&model.mesh.material_id) {
            Some(m) => m.clone(),
            None => {
                let m = match model.mesh.material_id.and_then(|i| materials.get(i)) {
                    Some(mtl) => convert_material(mtl, &mtl_dir, &mut textures)?,
                    None => Material::default(),
                };
                converted.insert(model.mesh.material_id, m.clone());
                m
            }
        };
        let Some(mesh) = convert_mesh(&model.mesh, material)
            .map_err(|m| fail(format!("object {:?}: {m}", model.name)))?
        else {
            continue;
        };
        // tobj starts a new model at every `usemtl`: consecutive models with one name form one object.
        match objects.last_mut() {
            Some(object) if last_name.as_deref() == Some(model.name.as_str()) => {
                object.meshes.push(Arc::new(mesh))
            }
            _ => {
                let base = if model.name.is_empty() {
                    "object".to_string()
                } else {
                    model.name.clone()
                };
                let name = unique_name(&base, &mut used);
                objects.push(Object {
                    mesh_source: format!("{}#{name}", path.display()),
                    name,
                    meshes: vec![Arc::new(mesh)],
                    transform: y_up_to_z_up(),
                    kind: ObjectKind::Item,
                });
                last_name = Some(model.name.clone());
            }
        }
    }
    if objects.is_empty() {
        return Err(fail("contains no faces".into()));
    }
    Ok(objects)
}

type Parsed = (
    Vec<tobj::Model>,
    std::result::Result<Vec<tobj::Material>, tobj::LoadError>,
    Vec<PathBuf>,
);

/// Run tobj on the text, resolving `mtllib` against the OBJ's folder and remembering the files.
// Allowed: tobj's optional features add fields to LoadOptions, so no struct literal (below).
#[allow(clippy::field_reassign_with_default)]
fn parse(text: &str, dir: &Path) -> std::result::Result<Parsed, tobj::LoadError> {
    // Field by field: tobj's optional features add fields, so no struct literal.
    let mut options = tobj::LoadOptions::default();
    options.single_index = true;
    options.triangulate = false;
    options.ignore_points = true;
    options.ignore_lines = true;
    let mtl_files = RefCell::new(Vec::new());
    let (models, materials) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |p| {
        let full = dir.join(fix_separators(&p.to_string_lossy()));
        mtl_files.borrow_mut().push(full.clone());
        tobj::load_mtl(&full)
    })?;
    Ok((models, materials, mtl_files.into_inner()))
}

/// 1-based line of the first `v`, `vn` or `vt` record with a field that is not a number (tobj's
/// parse errors carry no line).
fn first_bad_number_line(text: &str) -> Option<usize> {
    text.lines().enumerate().find_map(|(i, line)| {
        let mut fields = line.split_whitespace();
        let numeric = matches!(fields.next(), Some("v" | "vn" | "vt"));
        (numeric && fields.any(|f| f.parse::<f32>().is_err())).then_some(i + 1)
    })
}

/// Rewrite face vertices `v/vt/vn` → `v/vt` and `v//vn` → `v` (normals then get computed).
fn strip_face_normals(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.lines() {
        let trimmed = line.trim_start();
        if let Some(rest) = trimmed
            .strip_prefix("f ")
            .or_else(|| trimmed.strip_prefix("f\t"))
        {
            out.push('f');
            for vertex in rest.split_whitespace() {
                let parts: Vec<&str> = vertex.split('/').collect();
                out.push(' ');
                match parts.as_slice() {
                    [v, vt, _] if !vt.is_empty() => {
                        out.push_str(v);
                        out.push('/');
                        out.push_str(vt);
                    }
                    [v, ..] => out.push_str(v),
                    [] => {}
                }
            }
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

/// One tobj mesh → our mesh: polygons ear-clipped, UV v flipped to glTF's top-left origin,
/// normals computed when missing or partial. `None` for a mesh without faces.
fn convert_mesh(m: &tobj::Mesh, material: Material) -> std::result::Result<Option<Mesh>, String> {
    let n = m.positions.len() / 3;
    let positions: Vec<[f32; 3]> = m
        .positions
        .chunks_exact(3)
        .map(|p| [p[0], p[1], p[2]])
        .collect();
    let mut indices = Vec::with_capacity(m.indices.len());
    if m.face_arities.is_empty() {
        indices.extend_from_slice(&m.indices);
    } else {
        let mut start = 0usize;
        for &arity in &m.face_arities {
            let end = start + arity as usize;
            let face = m
                .indices
                .get(start..end)
                .ok_or("face list is shorter than its arities")?;
            if face.iter().any(|&i| i as usize >= n) {
                return Err("face index out of range".into());
            }
            let polygon: Vec<Vec3> = face
                .iter()
                .map(|&i| Vec3::from(positions[i as usize]))
                .collect();
            for t in triangulate_polygon(&polygon) {
                indices.extend(t.map(|k| face[k]));
            }
            start = end;
        }
    }
    if indices.is_empty() {
        return Ok(None);
    }
    let mut normals: Vec<[f32; 3]> = m
        .normals
        .chunks_exact(3)
        .map(|v| [v[0], v[1], v[2]])
        .collect();
    if normals_usable(&normals, n) {
        normalize_all(&mut normals);
    } else {
        normals = compute_normals(&positions, &indices);
    }
    let uvs: Vec<[f32; 2]> = if m.texcoords.len() == 2 * n {
        m.texcoords
            .chunks_exact(2)
            .map(|t| [t[0], 1.0 - t[1]])
            .collect()
    } else {
        vec![[0.0; 2]; n]
    };
    let colors: Vec<[f32; 4]> = if m.vertex_color.len() == 3 * n {
        m.vertex_color
            .chunks_exact(3)
            .map(|c| [c[0], c[1], c[2], 1.0])
            .collect()
    } else {
        vec![[1.0; 4]; n]
    };
    let mesh = Mesh {
        positions,
        normals,
        uvs,
        colors,
        indices,
        material,
    };
    check_mesh(&mesh)?;
    Ok(Some(mesh))
}

/// MTL material → ours: `Kd` base colour, `d` alpha, `map_Kd` texture, `Ns` → roughness.
fn convert_material(
    mtl: &tobj::Material,
    mtl_dir: &Path,
    textures: &mut HashMap<PathBuf, Arc<Texture>>,
) -> Result<Material> {
    let mut m = Material::default();
    if let Some(kd) = mtl.diffuse {
        m.base_color = [kd[0], kd[1], kd[2], 1.0].map(|c| {
            if c.is_finite() {
                c.clamp(0.0, 1.0)
            } else {
                0.8
            }
        });
    }
    if let Some(d) = mtl.dissolve.filter(|d| d.is_finite()) {
        m.base_color[3] = d.clamp(0.0, 1.0);
    }
    if let Some(ns) = mtl.shininess.filter(|s| s.is_finite() && *s >= 0.0) {
        // Blinn-Phong exponent → roughness, via the usual α² = 2 / (Ns + 2) correspondence.
        m.roughness = (2.0 / (ns + 2.0)).sqrt().sqrt().clamp(0.0, 1.0);
    }
    if let Some(map) = &mtl.diffuse_texture {
        let file = texture_file_name(map);
        let path = mtl_dir.join(fix_separators(&file));
        let texture = match textures.get(&path) {
            Some(t) => t.clone(),
            None => {
                let image = image::open(&path)
                    .map_err(|e| Error::Image {
                        path: path.clone(),
                        message: format!("map_Kd of material {:?}: {e}", mtl.name),
                    })?
                    .to_rgba8();
                check_texture_size(image.width(), image.height()).map_err(|m| Error::Image {
                    path: path.clone(),
                    message: format!("map_Kd of material {:?}: {m}", mtl.name),
                })?;
                let t = Arc::new(Texture {
                    width: image.width(),
                    height: image.height(),
                    rgba8: image.into_raw(),
                    sampler: Sampler::default(),
                });
                textures.insert(path, t.clone());
                t
            }
        };
        m.base_color_texture = Some(texture);
    }
    Ok(m)
}

/// The file name of a `map_Kd` value, skipping leading options such as `-bm 1` or `-s 1 1 1`.
fn texture_file_name(value: &str) -> String {
    let value = value.trim();
    if value.starts_with('-') {
        value.split_whitespace().last().unwrap_or("").to_string()
    } else {
        value.to_string()
    }
}

/// Windows-style separators → `/`, and a leading `./` dropped.
fn fix_separators(p: &str) -> String {
    let p = p.replace('\\', "/");
    p.strip_prefix("./").map(str::to_string).unwrap_or(p)
}
