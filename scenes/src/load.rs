//! Loading scenes: native scene files (validated and resolved into a [`Scene`]), bare mesh
//! files (`.gltf`, `.glb`, `.obj`) and the built-in default scene.

use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use glam::{DVec3, Mat4, Quat, Vec3};

use crate::assets;
use crate::camera::Intrinsics;
use crate::error::{Error, Result};
use crate::gltf_loader::ImportedLight;
use crate::mesh_util::bake_transform;
use crate::model::{
    Light, Lighting, Material, Mesh, Object, ObjectKind, RangedLight, Sampler, Scene, Texture,
    parts,
};
use crate::primitives;
use crate::recipe::Recipe;
use crate::scene_file::{
    BoxSpec, CameraSpec, LightImport, LightSpec, MaterialSpec, ObjectSpec, PlaneSpec, RoomSpec,
    SceneFile, SurfaceSpec, default_background,
};
use crate::{gltf_loader, obj_loader};

/// Name under which the embedded default scene is reported.
pub const DEFAULT_SCENE_NAME: &str = "builtin:thesis-rooms";

/// Text of the built-in default scene (`scenes/scenes/thesis-rooms.json`).
pub const DEFAULT_SCENE_TEXT: &str = include_str!("../scenes/thesis-rooms.json");

/// Largest coordinate or length accepted in a scene file, metres (100 km).
const MAX_LENGTH: f64 = 1e5;
/// Largest uniform object scale accepted.
const MAX_SCALE: f64 = 1e4;
/// Largest light intensity accepted.
const MAX_INTENSITY: f64 = 1e6;
/// Largest image side accepted, pixels.
const MAX_IMAGE_SIDE: u32 = 16384;
/// Ambient light of a mesh file that brings its own lights: Blender's default world colour
/// (linear 0.0509 grey, strength 1), which lights a white diffuse surface to the same value.
pub const MESH_FILE_AMBIENT: [f32; 3] = [0.0509; 3];

/// A loaded scene together with where it came from.
#[derive(Debug, Clone)]
pub struct SceneDocument {
    /// The resolved scene.
    pub scene: Scene,
    /// The scene file's dataset recipe (default for mesh files).
    pub recipe: Recipe,
    /// The full scene-file text; for a mesh file, a small synthesized JSON describing it
    /// (`{"source": "mesh-file", ...}`), which is not itself a loadable scene file.
    pub text: String,
    /// The file it was read from (`None` for the built-in scene and [`load_scene_str`]).
    pub path: Option<PathBuf>,
    /// The file path as given, or `builtin:thesis-rooms`.
    pub source_name: String,
}

/// Load a scene JSON (`.json`) or a mesh file (`.gltf`, `.glb`, `.obj`), decided by the
/// extension. Mesh files get the default sun, a grey background and default intrinsics.
pub fn load_path(path: &Path) -> Result<SceneDocument> {
    check_regular_file(path)?;
    let ext = extension(path);
    match ext.as_str() {
        "json" => {
            let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
                path: path.to_path_buf(),
                source,
            })?;
            let base = path.parent().unwrap_or(Path::new("."));
            let base = if base.as_os_str().is_empty() {
                Path::new(".")
            } else {
                base
            };
            let mut doc = load_scene_str(&text, &path.display().to_string(), base)?;
            doc.path = Some(path.to_path_buf());
            Ok(doc)
        }
        "gltf" | "glb" | "obj" => {
            let (objects, imported) = if ext == "obj" {
                (obj_loader::load_obj(path)?, Vec::new())
            } else {
                let file = gltf_loader::load_gltf_scene(path)?;
                (file.objects, file.lights)
            };
            // A file with lights is lit by them (over Blender's default world); one without
            // by the default sun, as before.
            let (lighting, lights_text) = if imported.is_empty() {
                (Lighting::default(), "default sun + ambient".to_string())
            } else {
                let mut lighting = Lighting {
                    lights: Vec::new(),
                    ambient: MESH_FILE_AMBIENT,
                    ranged: Vec::new(),
                };
                add_lights(&mut lighting, &imported, Mat4::IDENTITY);
                let names: Vec<&str> = imported.iter().map(|l| l.name.as_str()).collect();
                (
                    lighting,
                    format!("the file's lights ({}) + ambient", names.join(", ")),
                )
            };
            let scene = Scene {
                objects,
                lighting,
                background: default_background().map(|c| c as f32),
                intrinsics: default_intrinsics(),
            };
            let text = serde_json::json!({
                "source": "mesh-file",
                "path": path.display().to_string(),
                "objects": scene.objects.iter().map(|o| o.name.clone()).collect::<Vec<_>>(),
                "background": default_background(),
                "lights": lights_text,
                "camera": {"width": 640, "height": 480, "lens_mm": 50.0, "sensor_width_mm": 36.0},
            });
            Ok(SceneDocument {
                scene,
                recipe: Recipe::default(),
                text: serde_json::to_string_pretty(&text).unwrap_or_default(),
                path: Some(path.to_path_buf()),
                source_name: path.display().to_string(),
            })
        }
        _ => Err(Error::Invalid {
            path: path.to_path_buf(),
            message: format!(
                "unsupported file type {:?}: expected a scene .json or a .gltf, .glb or .obj mesh",
                if ext.is_empty() {
                    "(no extension)".to_string()
                } else {
                    format!(".{ext}")
                }
            ),
        }),
    }
}

/// Parse and resolve a scene file's text. `name` is used in error messages and as
/// `source_name`; relative mesh and texture paths are resolved against `base_dir`.
pub fn load_scene_str(text: &str, name: &str, base_dir: &Path) -> Result<SceneDocument> {
    let file = PathBuf::from(name);
    let spec: SceneFile = serde_json::from_str(text).map_err(|e| json_error(&file, &e))?;
    let mut resolver = Resolver {
        file,
        base_dir: base_dir.to_path_buf(),
        ..Resolver::default()
    };
    let scene = resolver.scene(&spec)?;
    Ok(SceneDocument {
        scene,
        recipe: spec.recipe,
        text: text.to_string(),
        path: None,
        source_name: name.to_string(),
    })
}

/// The built-in default scene, the thesis's Figure 4.1 (`scenes/scenes/thesis-rooms.json`).
pub fn default_scene() -> Result<SceneDocument> {
    load_scene_str(DEFAULT_SCENE_TEXT, DEFAULT_SCENE_NAME, Path::new("."))
}

/// Intrinsics used when a file gives none: 640×480, Blender's 50 mm lens on a 36 mm sensor.
pub fn default_intrinsics() -> Intrinsics {
    Intrinsics::from_lens(640, 480, 50.0, 36.0)
}

/// Add glTF lights (in their file's Z-up frame) to `lighting`, placed by `transform`: lights
/// with a range go to `lighting.ranged`.
fn add_lights(lighting: &mut Lighting, imported: &[ImportedLight], transform: Mat4) {
    for l in imported {
        let point = |p: Vec3| transform.transform_point3(p);
        let dir = |d: Vec3| transform.transform_vector3(d).normalize_or(d);
        let light = match l.light.clone() {
            Light::Sun {
                direction,
                color,
                intensity,
                softness,
            } => Light::Sun {
                direction: dir(direction),
                color,
                intensity,
                softness,
            },
            Light::Point {
                position,
                color,
                intensity,
            } => Light::Point {
                position: point(position),
                color,
                intensity,
            },
            Light::Spot {
                position,
                direction,
                color,
                intensity,
                inner_angle,
                outer_angle,
            } => Light::Spot {
                position: point(position),
                direction: dir(direction),
                color,
                intensity,
                inner_angle,
                outer_angle,
            },
        };
        match l.range {
            None => lighting.lights.push(light),
            Some(range) => lighting.ranged.push(RangedLight { light, range }),
        }
    }
}

/// Lower-case extension of a path ("" when none).
fn extension(path: &Path) -> String {
    path.extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase()
}

/// Fail with a clear message unless `path` is an existing regular file.
fn check_regular_file(path: &Path) -> Result<()> {
    let meta = std::fs::metadata(path).map_err(|source| Error::Io {
        path: path.to_path_buf(),
        source,
    })?;
    if meta.is_dir() {
        return Err(Error::Invalid {
            path: path.to_path_buf(),
            message: "is a directory, not a file".into(),
        });
    }
    Ok(())
}

/// A serde_json error as `Error::Json` with the file, line and column.
fn json_error(file: &Path, e: &serde_json::Error) -> Error {
    let full = e.to_string();
    // serde_json appends " at line L column C"; we report those as fields instead.
    let message = match full.rfind(" at line ") {
        Some(i) => full[..i].to_string(),
        None => full,
    };
    Error::Json {
        path: file.to_path_buf(),
        line: e.line(),
        column: e.column(),
        message,
    }
}

/// Resolves a parsed scene file into model types, with caches for meshes and textures.
#[derive(Default)]
struct Resolver {
    file: PathBuf,
    base_dir: PathBuf,
    /// Meshes of each `mesh` string, with the lights of a glTF file (in its own frame).
    meshes: HashMap<String, (Vec<Arc<Mesh>>, Vec<ImportedLight>)>,
    textures: HashMap<PathBuf, Arc<Texture>>,
}

impl Resolver {
    fn invalid(&self, message: impl Into<String>) -> Error {
        Error::Invalid {
            path: self.file.clone(),
            message: message.into(),
        }
    }

    fn scene(&mut self, spec: &SceneFile) -> Result<Scene> {
        let background = self.color3(&spec.background, "background", 1.0)?;
        let intrinsics = self.intrinsics(&spec.camera)?;
        let listed = match &spec.lights {
            None => None,
            Some(lights) => Some(self.lighting(lights)?),
        };
        self.check_names(spec)?;
        let mut objects = Vec::new();
        for room in &spec.rooms {
            self.room(room, &mut objects)?;
        }
        let mut imported = Lighting {
            lights: Vec::new(),
            ambient: MESH_FILE_AMBIENT,
            ranged: Vec::new(),
        };
        for object in &spec.objects {
            self.object(object, &mut objects, &mut imported)?;
        }
        let none_imported = imported.lights.is_empty() && imported.ranged.is_empty();
        let lighting = match listed {
            // The file's own lights, then the imported ones (its ambient stays).
            Some(mut lighting) => {
                lighting.lights.extend(imported.lights);
                lighting.ranged.extend(imported.ranged);
                lighting
            }
            None if none_imported => Lighting::default(),
            // No `lights` of its own: lit by the imported lights over Blender's default world,
            // as the same .glb given directly is — not by the default sun as well.
            None => imported,
        };
        Ok(Scene {
            objects,
            lighting,
            background,
            intrinsics,
        })
    }

    /// Room and object names: non-empty, no `/` (it separates generated parts), unique.
    fn check_names(&self, spec: &SceneFile) -> Result<()> {
        let mut seen = HashSet::new();
        let names = spec
            .rooms
            .iter()
            .map(|r| ("room", r.name.as_str()))
            .chain(spec.objects.iter().map(|o| ("object", o.name.as_str())));
        for (what, name) in names {
            check_name(name).map_err(|m| self.invalid(format!("{what} name {name:?}: {m}")))?;
            if !seen.insert(name) {
                return Err(self.invalid(format!(
                    "duplicate name {name:?}: room and object names must be unique"
                )));
            }
        }
        Ok(())
    }

    fn intrinsics(&self, c: &CameraSpec) -> Result<Intrinsics> {
        let width = c.width.unwrap_or(640);
        let height = c.height.unwrap_or(480);
        for (what, v) in [("width", width), ("height", height)] {
            if v == 0 || v > MAX_IMAGE_SIDE {
                return Err(self.invalid(format!(
                    "camera.{what} = {v} must be in 1..={MAX_IMAGE_SIDE}"
                )));
            }
        }
        match (
            c.focal_px,
            c.lens_mm.is_some() || c.sensor_width_mm.is_some(),
        ) {
            (Some(_), true) => {
                Err(self
                    .invalid("camera: give either focal_px or lens_mm/sensor_width_mm, not both"))
            }
            (Some(f), false) => {
                self.positive(f, "camera.focal_px", 1e7)?;
                Ok(Intrinsics::centred(width, height, f))
            }
            (None, _) => {
                let lens = c.lens_mm.unwrap_or(50.0);
                let sensor = c.sensor_width_mm.unwrap_or(36.0);
                self.positive(lens, "camera.lens_mm", 1e5)?;
                self.positive(sensor, "camera.sensor_width_mm", 1e4)?;
                Ok(Intrinsics::from_lens(width, height, lens, sensor))
            }
        }
    }

    fn lighting(&self, specs: &[LightSpec]) -> Result<Lighting> {
        let mut lighting = Lighting {
            lights: Vec::new(),
            ambient: [0.0; 3],
            ranged: Vec::new(),
        };
        for (i, spec) in specs.iter().enumerate() {
            let what = format!("lights[{i}]");
            match spec {
                LightSpec::Sun {
                    direction,
                    azimuth_deg,
                    elevation_deg,
                    color,
                    intensity,
                    softness,
                } => {
                    let direction = match (direction, azimuth_deg, elevation_deg) {
                        (Some(d), None, None) => self.direction(d, &format!("{what}.direction"))?,
                        (None, Some(az), Some(el)) => {
                            self.finite_in(*az, &format!("{what}.azimuth_deg"), -360.0, 360.0)?;
                            self.finite_in(*el, &format!("{what}.elevation_deg"), -90.0, 90.0)?;
                            let (az, el) = (az.to_radians(), el.to_radians());
                            // The sun stands at (az, el); its light travels the opposite way.
                            -DVec3::new(el.cos() * az.cos(), el.cos() * az.sin(), el.sin())
                                .as_vec3()
                        }
                        _ => {
                            return Err(self.invalid(format!(
                                "{what}: a sun needs either `direction` or both `azimuth_deg` and `elevation_deg`"
                            )));
                        }
                    };
                    lighting.lights.push(Light::Sun {
                        direction,
                        color: self.light_color(color, &what)?,
                        intensity: self.intensity(*intensity, 3.0, &what)?,
                        softness: self.finite_in(
                            softness.unwrap_or(1.0),
                            &format!("{what}.softness"),
                            0.0,
                            64.0,
                        )? as f32,
                    });
                }
                LightSpec::Point {
                    position,
                    color,
                    intensity,
                } => lighting.lights.push(Light::Point {
                    position: self.point(position, &format!("{what}.position"))?,
                    color: self.light_color(color, &what)?,
                    intensity: self.intensity(*intensity, 10.0, &what)?,
                }),
                LightSpec::Spot {
                    position,
                    direction,
                    color,
                    intensity,
                    inner_angle_deg,
                    outer_angle_deg,
                } => {
                    let inner = inner_angle_deg.unwrap_or(20.0);
                    let outer = outer_angle_deg.unwrap_or(30.0);
                    self.finite_in(inner, &format!("{what}.inner_angle_deg"), 0.0, 89.0)?;
                    self.finite_in(outer, &format!("{what}.outer_angle_deg"), 0.0, 89.0)?;
                    if inner > outer || outer <= 0.0 {
                        return Err(self.invalid(format!(
                            "{what}: need 0 <= inner_angle_deg <= outer_angle_deg and outer_angle_deg > 0"
                        )));
                    }
                    lighting.lights.push(Light::Spot {
                        position: self.point(position, &format!("{what}.position"))?,
                        direction: self.direction(direction, &format!("{what}.direction"))?,
                        color: self.light_color(color, &what)?,
                        intensity: self.intensity(*intensity, 10.0, &what)?,
                        inner_angle: inner.to_radians() as f32,
                        outer_angle: outer.to_radians() as f32,
                    });
                }
                LightSpec::Ambient { color, intensity } => {
                    let c = self.light_color(color, &what)?;
                    let k = self.intensity(*intensity, 0.25, &what)?;
                    for (a, c) in lighting.ambient.iter_mut().zip(c) {
                        *a += c * k;
                    }
                }
            }
        }
        Ok(lighting)
    }

    fn room(&mut self, room: &RoomSpec, out: &mut Vec<Object>) -> Result<()> {
        if let Some(floor) = &room.floor {
            self.surface(&format!("{}/floor", room.name), parts::FLOOR, floor, out)?;
        }
        let mut wall_names = HashSet::new();
        for (i, wall) in room.walls.iter().enumerate() {
            let name = match &wall.name {
                Some(n) => {
                    check_name(n).map_err(|m| {
                        self.invalid(format!("room {:?} wall name {n:?}: {m}", room.name))
                    })?;
                    if n == "floor" || n == "ceiling" {
                        return Err(self.invalid(format!(
                            "room {:?}: a wall cannot be called {n:?}",
                            room.name
                        )));
                    }
                    n.clone()
                }
                None => format!("wall{i}"),
            };
            if !wall_names.insert(name.clone()) {
                return Err(self.invalid(format!(
                    "room {:?}: duplicate wall name {name:?}",
                    room.name
                )));
            }
            self.surface(&format!("{}/{name}", room.name), parts::WALL, wall, out)?;
        }
        if let Some(ceiling) = &room.ceiling {
            self.surface(
                &format!("{}/ceiling", room.name),
                parts::CEILING,
                ceiling,
                out,
            )?;
        }
        Ok(())
    }

    fn surface(
        &mut self,
        name: &str,
        part: &str,
        s: &SurfaceSpec,
        out: &mut Vec<Object>,
    ) -> Result<()> {
        let material = self.material(&s.material, Material::default(), name)?;
        let (mesh, transform) = match (&s.cuboid, &s.plane) {
            (Some(b), None) => self.box_mesh(b, name, material)?,
            (None, Some(p)) => self.plane_mesh(p, name, material)?,
            _ => return Err(self.invalid(format!("{name}: give exactly one of `box` or `plane`"))),
        };
        out.push(Object {
            name: name.to_string(),
            meshes: vec![Arc::new(mesh)],
            transform,
            kind: ObjectKind::Room,
            mesh_source: part.to_string(),
        });
        Ok(())
    }

    fn box_mesh(&self, b: &BoxSpec, name: &str, material: Material) -> Result<(Mesh, Mat4)> {
        let lo = self.point(&b.min, &format!("{name}: box.min"))?;
        let hi = self.point(&b.max, &format!("{name}: box.max"))?;
        let size = hi - lo;
        if size.min_element().is_nan() || size.min_element() <= 0.0 {
            return Err(self.invalid(format!("{name}: box.max must exceed box.min on every axis")));
        }
        // A unit-free box of the right size, placed by a pure translation.
        Ok((
            primitives::cuboid(size.to_array(), material),
            Mat4::from_translation((lo + hi) / 2.0),
        ))
    }

    fn plane_mesh(&self, p: &PlaneSpec, name: &str, material: Material) -> Result<(Mesh, Mat4)> {
        let centre = self.point(&p.center, &format!("{name}: plane.center"))?;
        for (k, v) in p.size.iter().enumerate() {
            self.positive(*v, &format!("{name}: plane.size[{k}]"), MAX_LENGTH)?;
        }
        let normal = self.direction(&p.normal, &format!("{name}: plane.normal"))?;
        // size[0] runs along the horizontal u = up × normal (x for floors and ceilings),
        // size[1] along v = normal × u (straight up for a vertical wall).
        let u = Vec3::Z.cross(normal);
        let u = if u.length() < 1e-6 {
            Vec3::X
        } else {
            u.normalize()
        };
        let v = normal.cross(u);
        let rotation = Quat::from_mat3(&glam::Mat3::from_cols(u, v, normal));
        let mesh = primitives::plane(p.size[0] as f32, p.size[1] as f32, material);
        Ok((mesh, Mat4::from_rotation_translation(rotation, centre)))
    }

    fn object(
        &mut self,
        spec: &ObjectSpec,
        out: &mut Vec<Object>,
        lighting: &mut Lighting,
    ) -> Result<()> {
        let name = &spec.name;
        let ctx = |m: &str| format!("object {name:?}: {m}");
        let position = self.point(&spec.position, &ctx("position"))?;
        let rotation = match (spec.rotation_deg, spec.quaternion) {
            (Some(_), Some(_)) => {
                return Err(self.invalid(ctx("give rotation_deg or quaternion, not both")));
            }
            (Some(deg), None) => {
                self.finite_in(deg, &ctx("rotation_deg"), -36000.0, 36000.0)?;
                Quat::from_rotation_z(deg.to_radians() as f32)
            }
            (None, Some(q)) => {
                let q = glam::DQuat::from_array(q);
                if !q.is_finite() || (q.length() - 1.0).abs() > 1e-3 {
                    return Err(self.invalid(ctx(
                        "quaternion [x, y, z, w] must be finite with unit length",
                    )));
                }
                q.normalize().as_quat()
            }
            (None, None) => Quat::IDENTITY,
        };
        let scale = spec.scale.unwrap_or(1.0);
        self.positive(scale, &ctx("scale"), MAX_SCALE)?;
        let (mut meshes, file_lights) = self.object_meshes(spec)?;
        if let Some(m) = &spec.material {
            let material = self.material(m, Material::default(), name)?;
            meshes = meshes
                .iter()
                .map(|mesh| {
                    Arc::new(Mesh {
                        material: material.clone(),
                        ..(**mesh).clone()
                    })
                })
                .collect();
        }
        let transform =
            Mat4::from_scale_rotation_translation(Vec3::splat(scale as f32), rotation, position);
        if spec.lights.unwrap_or_default() == LightImport::Import {
            add_lights(lighting, &file_lights, transform);
        }
        let object = Object {
            name: name.clone(),
            meshes,
            transform,
            kind: ObjectKind::Item,
            mesh_source: spec.mesh.clone(),
        };
        let bounds = object.world_bounds();
        out.push(object);
        if let Some(p) = &spec.pedestal {
            let (lo, _) = bounds
                .ok_or_else(|| self.invalid(ctx("has no vertices to stand on a pedestal")))?;
            let size = p.size.unwrap_or([0.3, 0.3]);
            for (k, v) in size.iter().enumerate() {
                self.positive(*v, &ctx(&format!("pedestal.size[{k}]")), MAX_LENGTH)?;
            }
            let base = p.base_z.unwrap_or(0.0);
            self.finite_in(base, &ctx("pedestal.base_z"), -MAX_LENGTH, MAX_LENGTH)?;
            let height = f64::from(lo.z) - base;
            if height < 1e-3 {
                return Err(self.invalid(ctx(&format!(
                    "lowest point z = {:.3} m is not above pedestal.base_z = {base} m",
                    lo.z
                ))));
            }
            let default = Material {
                base_color: [0.7, 0.7, 0.7, 1.0],
                roughness: 0.8,
                ..Material::default()
            };
            let material = self.material(&p.material, default, name)?;
            let mesh =
                primitives::cuboid([size[0] as f32, size[1] as f32, height as f32], material);
            let centre = Vec3::new(position.x, position.y, (base + height / 2.0) as f32);
            out.push(Object {
                name: format!("{name}/pedestal"),
                meshes: vec![Arc::new(mesh)],
                transform: Mat4::from_translation(centre),
                kind: ObjectKind::Item,
                mesh_source: parts::PEDESTAL.to_string(),
            });
        }
        Ok(())
    }

    /// The object's meshes in its own frame: a built-in asset or a mesh file with every node's
    /// transform baked in (so the object is one instance, one id).
    /// Also returns a glTF file's lights in the object's frame (none for other meshes).
    fn object_meshes(&mut self, spec: &ObjectSpec) -> Result<(Vec<Arc<Mesh>>, Vec<ImportedLight>)> {
        let name = &spec.name;
        let is_gltf = matches!(extension(Path::new(&spec.mesh)).as_str(), "gltf" | "glb")
            && !spec.mesh.starts_with("builtin:");
        if spec.lights.is_some() && !is_gltf {
            return Err(self.invalid(format!(
                "object {name:?}: `lights` goes with a .gltf or .glb mesh (it says what to do \
                 with the file's lights)"
            )));
        }
        // A board's meshes depend on its `checkerboard` entry, so they bypass the cache by name.
        if spec.mesh == assets::checkerboard::MESH_NAME {
            let board = spec.checkerboard.unwrap_or_default();
            return assets::checkerboard::board_meshes(&board)
                .map(|m| (m, Vec::new()))
                .map_err(|e| self.invalid(format!("object {:?}: {e}", spec.name)));
        }
        if spec.checkerboard.is_some() {
            return Err(self.invalid(format!(
                "object {:?}: `checkerboard` goes with \"mesh\": \"{}\"",
                spec.name,
                assets::checkerboard::MESH_NAME
            )));
        }
        if let Some(cached) = self.meshes.get(&spec.mesh) {
            return Ok(cached.clone());
        }
        let name = &spec.name;
        let entry = if let Some(builtin) = spec.mesh.strip_prefix("builtin:") {
            let meshes = assets::builtin(builtin).ok_or_else(|| {
                self.invalid(format!(
                    "object {name:?}: unknown built-in mesh {builtin:?} (known: {}, checkerboard)",
                    assets::BUILTIN_NAMES.join(", ")
                ))
            })?;
            (meshes, Vec::new())
        } else {
            let path = self.base_dir.join(&spec.mesh);
            let meta = std::fs::metadata(&path).map_err(|e| {
                self.invalid(format!(
                    "object {name:?}: mesh file {} cannot be read: {e}",
                    path.display()
                ))
            })?;
            if meta.is_dir() {
                return Err(self.invalid(format!(
                    "object {name:?}: mesh {} is a directory, not a file",
                    path.display()
                )));
            }
            let (objects, lights) = match extension(&path).as_str() {
                "gltf" | "glb" => gltf_loader::load_gltf_scene(&path).map(|f| (f.objects, f.lights)),
                "obj" => obj_loader::load_obj(&path).map(|o| (o, Vec::new())),
                other => {
                    return Err(self.invalid(format!(
                        "object {name:?}: mesh {} has unsupported extension {other:?} (use .gltf, .glb, .obj or builtin:NAME)",
                        path.display()
                    )));
                }
            }
            .map_err(|e| self.invalid(format!("object {name:?}: {e}")))?;
            let meshes: Vec<Arc<Mesh>> = objects
                .iter()
                .flat_map(|o| {
                    o.meshes
                        .iter()
                        .map(move |m| Arc::new(bake_transform(m, o.transform)))
                })
                .collect();
            if meshes.is_empty() {
                return Err(self.invalid(format!(
                    "object {name:?}: {} contains no meshes",
                    path.display()
                )));
            }
            (meshes, lights)
        };
        self.meshes.insert(spec.mesh.clone(), entry.clone());
        Ok(entry)
    }

    fn material(&mut self, m: &MaterialSpec, default: Material, owner: &str) -> Result<Material> {
        let ctx = |f: &str| format!("{owner}: material.{f}");
        let mut out = default;
        if let Some(c) = &m.color {
            if c.len() != 3 && c.len() != 4 {
                return Err(self.invalid(ctx("color must have 3 (RGB) or 4 (RGBA) components")));
            }
            for (k, v) in c.iter().enumerate() {
                self.finite_in(*v, &ctx(&format!("color[{k}]")), 0.0, 1.0)?;
                out.base_color[k] = *v as f32;
            }
            if c.len() == 3 {
                out.base_color[3] = 1.0;
            }
        }
        if let Some(v) = m.metallic {
            out.metallic = self.finite_in(v, &ctx("metallic"), 0.0, 1.0)? as f32;
        }
        if let Some(v) = m.roughness {
            out.roughness = self.finite_in(v, &ctx("roughness"), 0.0, 1.0)? as f32;
        }
        if let Some(v) = m.double_sided {
            out.double_sided = v;
        }
        if let Some(t) = &m.texture {
            let path = self.base_dir.join(t);
            let texture = match self.textures.get(&path) {
                Some(t) => t.clone(),
                None => {
                    let image = image::open(&path).map_err(|e| {
                        self.invalid(format!(
                            "{}: texture {}: {e}",
                            ctx("texture"),
                            path.display()
                        ))
                    })?;
                    crate::model::check_texture_size(image.width(), image.height()).map_err(
                        |m| {
                            self.invalid(format!(
                                "{}: texture {}: {m}",
                                ctx("texture"),
                                path.display()
                            ))
                        },
                    )?;
                    let rgba = image.to_rgba8();
                    let texture = Arc::new(Texture {
                        width: rgba.width(),
                        height: rgba.height(),
                        rgba8: rgba.into_raw(),
                        sampler: Sampler::default(),
                    });
                    self.textures.insert(path, texture.clone());
                    texture
                }
            };
            out.base_color_texture = Some(texture);
        }
        Ok(out)
    }

    fn light_color(&self, c: &Option<[f64; 3]>, what: &str) -> Result<[f32; 3]> {
        match c {
            None => Ok([1.0; 3]),
            Some(c) => self.color3(c, &format!("{what}.color"), 1e3),
        }
    }

    fn intensity(&self, v: Option<f64>, default: f64, what: &str) -> Result<f32> {
        Ok(self.finite_in(
            v.unwrap_or(default),
            &format!("{what}.intensity"),
            0.0,
            MAX_INTENSITY,
        )? as f32)
    }

    fn color3(&self, c: &[f64; 3], what: &str, max: f64) -> Result<[f32; 3]> {
        let mut out = [0.0f32; 3];
        for k in 0..3 {
            out[k] = self.finite_in(c[k], &format!("{what}[{k}]"), 0.0, max)? as f32;
        }
        Ok(out)
    }

    fn point(&self, p: &[f64; 3], what: &str) -> Result<Vec3> {
        for (k, v) in p.iter().enumerate() {
            self.finite_in(*v, &format!("{what}[{k}]"), -MAX_LENGTH, MAX_LENGTH)?;
        }
        Ok(DVec3::from_array(*p).as_vec3())
    }

    fn direction(&self, d: &[f64; 3], what: &str) -> Result<Vec3> {
        let v = DVec3::from_array(*d);
        if !v.is_finite() || v.length() < 1e-9 || v.abs().max_element() > MAX_LENGTH {
            return Err(self.invalid(format!(
                "{what} must be a finite, non-zero vector, got {d:?}"
            )));
        }
        Ok(v.normalize().as_vec3())
    }

    fn positive(&self, v: f64, what: &str, max: f64) -> Result<f64> {
        if !(v.is_finite() && v > 0.0 && v <= max) {
            return Err(self.invalid(format!(
                "{what} = {v} must be a finite number in (0, {max}]"
            )));
        }
        Ok(v)
    }

    fn finite_in(&self, v: f64, what: &str, lo: f64, hi: f64) -> Result<f64> {
        if !(v.is_finite() && v >= lo && v <= hi) {
            return Err(self.invalid(format!(
                "{what} = {v} must be a finite number in [{lo}, {hi}]"
            )));
        }
        Ok(v)
    }
}

/// A user-given name: non-empty, at most 200 characters, no `/` and no control characters.
fn check_name(name: &str) -> std::result::Result<(), &'static str> {
    if name.trim().is_empty() {
        return Err("must not be empty");
    }
    if name.len() > 200 {
        return Err("is longer than 200 bytes");
    }
    if name.contains('/') || name.chars().any(char::is_control) {
        return Err("must not contain '/' or control characters");
    }
    Ok(())
}
