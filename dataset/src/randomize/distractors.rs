//! Distractors: extra objects standing on the floor of the target's room.
//!
//! A pool of objects is appended to the scene before upload (one per possible distractor slot
//! and mesh, all hidden unless drawn), so a pair only changes visibility and transforms. Per
//! pair the slots' meshes, sizes and yaws are drawn; per attempt their positions, uniformly on
//! the floor, re-drawn (up to [`PLACEMENT_TRIES`] times) while an object would overlap another
//! object, a wall, another distractor, leave the floor, or come within the camera margin of a
//! camera. A distractor that finds no place is left out (the label lists those placed). Hiding
//! the target is left to the occlusion check, which re-draws the whole attempt.

use std::path::Path;
use std::sync::Arc;

use glam::{DVec3, Mat4, Quat, Vec3};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use scenes::mesh_util::bake_transform;
use scenes::recipe::randomize::{Distractors, Region};
use scenes::{Material, Mesh, Object, ObjectKind, Scene};
use serde::{Deserialize, Serialize};

use super::draw::{draw, draw_count};
use crate::clearance::{Aabb, mesh_bounds};
use crate::error::{Error, Result};

/// Position draws per distractor and attempt before it is left out.
pub const PLACEMENT_TRIES: usize = 20;

/// A distractor chosen for a pair (before placement).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Chosen {
    /// Slot (0-based).
    pub slot: usize,
    /// Index into the recipe's `meshes`.
    pub mesh: usize,
    /// Largest side, metres.
    pub size_m: f64,
    /// Rotation about +Z, degrees.
    pub yaw_deg: f64,
}

/// A placed distractor, as written in the label.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlacedDistractor {
    /// Object name in the scene (`distractor-SLOT-MESH`).
    pub name: String,
    /// Instance id in the `ids` images.
    pub id: u16,
    /// The recipe's mesh name.
    pub mesh: String,
    /// World position of its bottom centre, metres.
    pub position: [f64; 3],
    /// Rotation about +Z, degrees.
    pub yaw_deg: f64,
    /// Largest side, metres.
    pub size_m: f64,
    /// Position draws needed in the accepted attempt.
    pub tries: u32,
}

/// The distractor pool appended to a scene.
#[derive(Debug, Clone)]
pub struct DistractorPool {
    config: Distractors,
    /// Scene index of the first pool object.
    first: usize,
    /// Slots (the largest possible count).
    slots: usize,
    /// Bounds of each normalised mesh (bottom centre at the origin, largest side 1).
    unit_bounds: Vec<Aabb>,
}

impl DistractorPool {
    /// Load the meshes and append the pool's (hidden) objects to `scene`. Relative mesh paths
    /// are resolved against `base_dir`.
    pub fn append(config: &Distractors, scene: &mut Scene, base_dir: &Path) -> Result<Self> {
        let slots = config.count.support().1.round().max(0.0) as usize;
        let mut normalised: Vec<Vec<Arc<Mesh>>> = Vec::new();
        let mut unit_bounds = Vec::new();
        for name in &config.meshes {
            let meshes = load_meshes(name, base_dir, "recipe.randomize.distractors.meshes")?;
            let (meshes, bounds) = normalise(meshes).ok_or_else(|| {
                Error::InvalidArgument(format!(
                    "recipe.randomize.distractors.meshes: {name} has no vertices"
                ))
            })?;
            normalised.push(meshes);
            unit_bounds.push(bounds);
        }
        let first = scene.objects.len();
        for slot in 0..slots {
            // Boxes get a distinct colour per slot (golden-angle hues); meshes keep theirs.
            let rgb = scenes::hsv_to_rgb([(slot as f32 * 137.5) % 360.0, 0.55, 0.7]);
            for (m, name) in config.meshes.iter().enumerate() {
                let meshes = if name == "builtin:box" {
                    normalised[m]
                        .iter()
                        .map(|mesh| {
                            let material = Material {
                                base_color: [rgb[0], rgb[1], rgb[2], 1.0],
                                ..mesh.material.clone()
                            };
                            Arc::new(Mesh {
                                material,
                                ..(**mesh).clone()
                            })
                        })
                        .collect()
                } else {
                    normalised[m].clone()
                };
                scene.objects.push(Object {
                    name: format!("distractor-{slot}-{m}"),
                    meshes,
                    transform: Mat4::IDENTITY,
                    kind: ObjectKind::Item,
                    mesh_source: name.clone(),
                });
            }
        }
        Ok(Self {
            config: config.clone(),
            first,
            slots,
            unit_bounds,
        })
    }

    /// Scene indices of all pool objects.
    pub fn objects(&self) -> std::ops::Range<usize> {
        self.first..self.first + self.slots * self.config.meshes.len()
    }

    /// Scene index of the pool object of a slot and mesh.
    pub fn object(&self, slot: usize, mesh: usize) -> usize {
        self.first + slot * self.config.meshes.len() + mesh
    }

    /// The recipe's region for distractors, if it gives one.
    pub fn region(&self) -> Option<&Region> {
        self.config.region.as_ref()
    }

    /// Draw the pair's distractors: count, then per distractor mesh, size, yaw.
    pub fn choose(&self, rng: &mut ChaCha8Rng) -> Vec<Chosen> {
        let n = draw_count(&self.config.count, rng).min(self.slots);
        (0..n)
            .map(|slot| {
                let mesh = rng.random_range(0..self.config.meshes.len());
                let size_m = draw(&self.config.size_m, rng);
                let yaw_deg = draw(&self.config.yaw_deg, rng);
                Chosen {
                    slot,
                    mesh,
                    size_m,
                    yaw_deg,
                }
            })
            .collect()
    }

    /// Object-to-world transform of a chosen distractor standing at `at` (its bottom centre).
    pub fn transform(c: &Chosen, at: DVec3) -> Mat4 {
        Mat4::from_scale_rotation_translation(
            Vec3::splat(c.size_m as f32),
            Quat::from_rotation_z(c.yaw_deg.to_radians() as f32),
            at.as_vec3(),
        )
    }

    /// Place the chosen distractors (see the module docs). `floor` gives x-y extent and the
    /// floor height (its `max.z`); `blockers` are boxes they must not overlap; cameras must stay
    /// `margin` clear of them. Returns (chosen, position, tries) of those placed.
    pub fn place(
        &self,
        chosen: &[Chosen],
        floor: &Aabb,
        blockers: &[Aabb],
        cameras: &[DVec3; 2],
        margin: f64,
        rng: &mut ChaCha8Rng,
    ) -> Vec<(Chosen, DVec3, u32)> {
        let mut placed: Vec<(Chosen, DVec3, u32)> = Vec::new();
        let mut boxes: Vec<Aabb> = Vec::new();
        for c in chosen {
            let unit = self.unit_bounds[c.mesh];
            for tries in 1..=PLACEMENT_TRIES as u32 {
                let x = floor.min.x + (floor.max.x - floor.min.x) * rng.random::<f64>();
                let y = floor.min.y + (floor.max.y - floor.min.y) * rng.random::<f64>();
                let at = DVec3::new(x, y, floor.max.z);
                let b = world_box(&unit, &Self::transform(c, at));
                let on_floor = b.min.x >= floor.min.x
                    && b.max.x <= floor.max.x
                    && b.min.y >= floor.min.y
                    && b.max.y <= floor.max.y;
                if on_floor
                    && !blockers.iter().chain(&boxes).any(|o| overlaps(o, &b))
                    && !cameras.iter().any(|p| b.near(*p, margin))
                {
                    placed.push((*c, at, tries));
                    boxes.push(b);
                    break;
                }
            }
        }
        placed
    }

    /// World bounds of a placed distractor.
    #[cfg(test)]
    pub fn placed_bounds(&self, c: &Chosen, at: DVec3) -> Aabb {
        world_box(&self.unit_bounds[c.mesh], &Self::transform(c, at))
    }

    /// The recipe's mesh names.
    pub fn mesh_names(&self) -> &[String] {
        &self.config.meshes
    }
}

/// Whether two boxes overlap with positive volume (touching faces do not count).
pub fn overlaps(a: &Aabb, b: &Aabb) -> bool {
    const EPS: f64 = 1e-6;
    (0..3).all(|k| a.min[k] < b.max[k] - EPS && b.min[k] < a.max[k] - EPS)
}

fn world_box(unit: &Aabb, transform: &Mat4) -> Aabb {
    let corners: Vec<[f32; 3]> = (0..8)
        .map(|i| {
            let pick = |bit: usize, k: usize| if i & bit == 0 { unit.min[k] } else { unit.max[k] } as f32;
            [pick(1, 0), pick(2, 1), pick(4, 2)]
        })
        .collect();
    mesh_bounds(&corners, transform).unwrap_or(*unit)
}

/// The meshes of a mesh entry (`builtin:NAME` or a file relative to `base_dir`), in their own
/// frame; `field` names the recipe field in errors.
pub(crate) fn load_meshes(name: &str, base_dir: &Path, field: &str) -> Result<Vec<Arc<Mesh>>> {
    if name == "builtin:box" {
        let material = Material {
            roughness: 0.7,
            ..Material::default()
        };
        return Ok(vec![Arc::new(scenes::primitives::cuboid(
            [1.0, 1.0, 1.0],
            material,
        ))]);
    }
    if let Some(builtin) = name.strip_prefix("builtin:") {
        return scenes::assets::builtin(builtin).ok_or_else(|| {
            Error::InvalidArgument(format!(
                "{field}: unknown built-in mesh {builtin:?} (known: box, {})",
                scenes::assets::BUILTIN_NAMES.join(", ")
            ))
        });
    }
    let path = base_dir.join(name);
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let objects = match ext.as_str() {
        "gltf" | "glb" => scenes::load_gltf(&path),
        "obj" => scenes::load_obj(&path),
        _ => {
            return Err(Error::InvalidArgument(format!(
                "{field}: {} must be builtin:NAME or a .gltf, .glb or .obj file",
                path.display()
            )));
        }
    }
    .map_err(|e| Error::InvalidArgument(format!("{field}: {e}")))?;
    Ok(objects
        .iter()
        .flat_map(|o| {
            o.meshes
                .iter()
                .map(move |m| Arc::new(bake_transform(m, o.transform)))
        })
        .collect())
}

/// Meshes moved so their joint bottom centre is the origin and scaled so the largest side is 1.
pub(crate) fn normalise(meshes: Vec<Arc<Mesh>>) -> Option<(Vec<Arc<Mesh>>, Aabb)> {
    let mut acc: Option<Aabb> = None;
    for m in &meshes {
        if let Some(b) = mesh_bounds(&m.positions, &Mat4::IDENTITY) {
            acc = Some(match acc {
                None => b,
                Some(a) => Aabb {
                    min: a.min.min(b.min),
                    max: a.max.max(b.max),
                },
            });
        }
    }
    let b = acc?;
    let size = (b.max - b.min).max_element();
    // Also rejects NaN sizes.
    if size.is_nan() || size <= 0.0 {
        return None;
    }
    let bottom = DVec3::new(
        (b.min.x + b.max.x) / 2.0,
        (b.min.y + b.max.y) / 2.0,
        b.min.z,
    );
    let t = Mat4::from_scale(Vec3::splat((1.0 / size) as f32))
        * Mat4::from_translation(-bottom.as_vec3());
    let out: Vec<Arc<Mesh>> = meshes
        .iter()
        .map(|m| Arc::new(bake_transform(m, t)))
        .collect();
    let unit = Aabb {
        min: (b.min - bottom) / size,
        max: (b.max - bottom) / size,
    };
    Some((out, unit))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::randomize::draw::randomize_rng;

    #[test]
    fn placed_distractors_stay_on_the_floor_apart_and_clear_of_cameras() {
        let mut scene = scenes::default_scene().unwrap().scene;
        let before = scene.objects.len();
        let config = Distractors {
            count: scenes::Distribution::Uniform { min: 0.0, max: 6.0 },
            meshes: vec!["builtin:box".into(), "builtin:vase".into()],
            ..Distractors::default()
        };
        let pool = DistractorPool::append(&config, &mut scene, Path::new(".")).unwrap();
        assert_eq!(scene.objects.len(), before + 12);
        assert_eq!(pool.objects(), before..before + 12);
        let floor = Aabb {
            min: DVec3::new(0.0, -2.0, -0.05),
            max: DVec3::new(10.0, 2.0, 0.0),
        };
        let pedestal = Aabb {
            min: DVec3::new(8.85, -0.15, 0.0),
            max: DVec3::new(9.15, 0.15, 1.3),
        };
        let cameras = [DVec3::new(3.0, 0.0, 1.0), DVec3::new(3.0, 1.0, 1.0)];
        let mut total = 0;
        for pair in 0..300 {
            let mut rng = randomize_rng(2, pair);
            let chosen = pool.choose(&mut rng);
            assert!(chosen.len() <= 6);
            for c in &chosen {
                assert!((0.2..=0.8).contains(&c.size_m) && (0.0..=360.0).contains(&c.yaw_deg));
            }
            let placed = pool.place(&chosen, &floor, &[pedestal], &cameras, 0.1, &mut rng);
            total += placed.len();
            let boxes: Vec<Aabb> = placed
                .iter()
                .map(|(c, at, _)| pool.placed_bounds(c, *at))
                .collect();
            for (i, b) in boxes.iter().enumerate() {
                assert!(
                    b.min.x >= 0.0 && b.max.x <= 10.0 && b.min.y >= -2.0 && b.max.y <= 2.0,
                    "{b:?}"
                );
                assert!((b.min.z - 0.0).abs() < 1e-5, "stands on the floor: {b:?}");
                assert!((b.max - b.min).max_element() <= 0.8 * 1.5 + 1e-6);
                assert!(!overlaps(b, &pedestal));
                assert!(cameras.iter().all(|p| !b.near(*p, 0.1)));
                assert!(boxes[..i].iter().all(|o| !overlaps(o, b)));
            }
        }
        assert!(total > 500, "most distractors find a place: {total}");
    }

    #[test]
    fn user_meshes_are_normalised_to_one_metre_standing_at_the_origin() {
        let dir = tempfile::tempdir().unwrap();
        // A wedge 2 m along x, 4 m along OBJ's up axis y, 1 m along z (the OBJ loader turns
        // Y-up into Z-up: 2 × 1 × 4 m in world axes), floating.
        let obj = "v 0 0 3\nv 2 0 3\nv 2 4 3\nv 0 4 4\nf 1 2 3\nf 1 3 4\n";
        std::fs::write(dir.path().join("wedge.obj"), obj).unwrap();
        let mut scene = scenes::default_scene().unwrap().scene;
        let config = Distractors {
            count: scenes::Distribution::Fixed(1.0),
            meshes: vec!["wedge.obj".into()],
            ..Distractors::default()
        };
        let pool = DistractorPool::append(&config, &mut scene, dir.path()).unwrap();
        let object = &scene.objects[pool.object(0, 0)];
        assert_eq!(object.name, "distractor-0-0");
        let (lo, hi) = object.world_bounds().unwrap();
        assert!((lo - Vec3::new(-0.25, -0.125, 0.0)).length() < 1e-6, "{lo}");
        assert!((hi - Vec3::new(0.25, 0.125, 1.0)).length() < 1e-6, "{hi}");
        let c = Chosen {
            slot: 0,
            mesh: 0,
            size_m: 2.0,
            yaw_deg: 90.0,
        };
        let b = pool.placed_bounds(&c, DVec3::new(1.0, 1.0, 0.5));
        // Size 2 m, turned 90° about Z: x and y extents swap.
        assert!(
            (b.min - DVec3::new(0.75, 0.5, 0.5)).length() < 1e-5,
            "{b:?}"
        );
        assert!(
            (b.max - DVec3::new(1.25, 1.5, 2.5)).length() < 1e-5,
            "{b:?}"
        );
    }

    #[test]
    fn unknown_meshes_are_named() {
        let mut scene = scenes::default_scene().unwrap().scene;
        let config = Distractors {
            meshes: vec!["builtin:teapot".into()],
            ..Distractors::default()
        };
        let err = DistractorPool::append(&config, &mut scene, Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("teapot") && err.contains("monkey-head"),
            "{err}"
        );
        let config = Distractors {
            meshes: vec!["missing.obj".into()],
            ..Distractors::default()
        };
        let err = DistractorPool::append(&config, &mut scene, Path::new("/nonexistent"))
            .unwrap_err()
            .to_string();
        assert!(err.contains("missing.obj"), "{err}");
    }
}
