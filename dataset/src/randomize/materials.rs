//! Material randomisation: per-mesh HSV jitter of the base colour, roughness and metalness, and
//! textures (procedural or from the user's folder) laid over room surfaces at a metre scale.
//!
//! **Textures are pooled.** At start each rule with a `texture` generates `pool_size`
//! procedural textures per kind from the dataset seed (an RNG separate from every pair's) and
//! uploads them with the images of `textures_dir` once; a pair only picks pool entries. This
//! keeps a pair's cost at a few uniform writes (generating a 256² noise texture and uploading
//! it per pair would cost more than rendering the pair at 320×240) while still giving
//! `pool_size × kinds` different textures, each with a per-pair colour jitter and tile size.
//!
//! **Metre UVs.** Room surfaces selected by a rule with a texture get UVs in metres before
//! upload (each vertex projected on the world plane most facing its normal: x-y for floors,
//! x-z or y-z for walls, v pointing down), so `uv_scale = 1 / tile_m` makes one repeat
//! `tile_m` metres wide on every face. Placed objects keep their own UVs (one repeat over
//! their UV range; `tile_m` is drawn but not used for them).
//!
//! Per pair, for every mesh a rule selects (the last matching rule wins), in scene order:
//! hue shift, saturation delta, value scale, roughness, metallic (each only when given), then
//! with a texture rule a uniform u (textured when u < probability) and, if textured, the kind,
//! the pool index and `tile_m`.

use std::path::Path;
use std::sync::Arc;

use glam::{Mat3, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use renderer::{MaterialOverride, TextureChoice, TextureId};
use scenes::recipe::randomize::{MaterialRule, TextureKind, TextureRule};
use scenes::texture_gen::{self, Checker, Patches, Stripes, TextureRecipe, ValueNoise};
use scenes::{Mesh, Object, ObjectKind, Sampler, Scene, Texture};
use serde::{Deserialize, Serialize};

use super::draw::{draw, draw_count, draw_opt};
use crate::error::{Error, Result};
use crate::file_pool::{FilePool, IMAGE_FILES};
use crate::sampling::splitmix64;

/// Key mixed into the dataset seed for the texture pools.
const POOL_KEY: u64 = 0x7465_7874_7572_6573;

/// What a pool texture is (written in labels where it is used).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextureInfo {
    /// Kind.
    pub kind: TextureKind,
    /// Position in its pool (for `image`: in the sorted file list).
    pub index: usize,
    /// Squares / stripes / cells across one repeat.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub features: Option<u32>,
    /// sRGB colours (checker, stripes, noise: two).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub colors: Vec<[u8; 3]>,
    /// Stripes: angle of the stripe normal, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// Stripes: painted fraction.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub duty: Option<f64>,
    /// Noise and patches: the generator seed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Image: file name inside `textures_dir`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub image: Option<String>,
}

struct BankTexture {
    id: TextureId,
    info: TextureInfo,
}

/// Uploaded textures: per rule and kind a pool, plus the user's images.
pub struct TextureBank {
    /// `pools[rule]`: (kind, textures) for each procedural kind of that rule.
    pools: Vec<Vec<(TextureKind, Vec<BankTexture>)>>,
    images: Vec<BankTexture>,
}

/// Which rule applies to each mesh (the last matching rule).
#[derive(Debug, Clone)]
pub struct MaterialPlan {
    /// (object, mesh, rule index), in scene order.
    targets: Vec<(usize, usize, usize)>,
}

/// What was drawn for one mesh (label).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MaterialLabel {
    /// Object name.
    pub object: String,
    /// Mesh index within the object.
    pub mesh: usize,
    /// Index of the rule in `recipe.randomize.materials`.
    pub rule: usize,
    /// Drawn hue shift, degrees.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hue_shift_deg: Option<f64>,
    /// Drawn saturation delta.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub saturation_delta: Option<f64>,
    /// Drawn value scale.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub value_scale: Option<f64>,
    /// Linear RGBA base colour used.
    pub base_color: [f32; 4],
    /// Roughness used.
    pub roughness: f32,
    /// Metalness used.
    pub metallic: f32,
    /// Texture chance draw (u < probability → textured).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture_draw: Option<f64>,
    /// The texture laid over the mesh, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub texture: Option<TextureUse>,
}

/// A texture on a mesh in one pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TextureUse {
    /// The pool texture.
    #[serde(flatten)]
    pub info: TextureInfo,
    /// Side of one repeat, metres (room surfaces).
    pub tile_m: f64,
    /// UV multiplier used.
    pub uv_scale: [f32; 2],
    /// Where the repeats start, in repeats, when the rule draws it (`random_offset`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub uv_offset: Option<[f32; 2]>,
    /// Turn of the texture within the surface, degrees, when the rule draws one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<f64>,
}

impl MaterialPlan {
    /// Match the rules against every mesh of the scene.
    pub fn new(rules: &[MaterialRule], scene: &Scene) -> Self {
        let mut targets = Vec::new();
        for (i, o) in scene.objects.iter().enumerate() {
            let room = o.kind == ObjectKind::Room;
            if let Some(rule) = rules.iter().rposition(|r| r.selects(&o.name, room)) {
                targets.extend((0..o.meshes.len()).map(|m| (i, m, rule)));
            }
        }
        Self { targets }
    }

    /// Room objects that a rule with a texture selects (they get metre UVs).
    pub fn textured_rooms(&self, rules: &[MaterialRule], scene: &Scene) -> Vec<usize> {
        let mut out: Vec<usize> = self
            .targets
            .iter()
            .filter(|(o, _, r)| {
                scene.objects[*o].kind == ObjectKind::Room && rules[*r].texture.is_some()
            })
            .map(|(o, _, _)| *o)
            .collect();
        out.dedup();
        out
    }

    /// Draw the materials of a pair for the meshes of objects where `active` holds.
    pub fn draw(
        &self,
        rules: &[MaterialRule],
        bank: &TextureBank,
        scene: &Scene,
        active: &dyn Fn(usize) -> bool,
        rng: &mut ChaCha8Rng,
    ) -> (Vec<MaterialOverride>, Vec<MaterialLabel>) {
        let mut overrides = Vec::new();
        let mut labels = Vec::new();
        for &(object, mesh, r) in &self.targets {
            if !active(object) {
                continue;
            }
            let o = &scene.objects[object];
            let d = draw_material(&rules[r], r, bank, &o.meshes[mesh].material, rng);
            let mut uv_scale = [1.0f32; 2];
            if let (Some((_, tile_m)), ObjectKind::Room) = (&d.texture_info, o.kind) {
                uv_scale = [(1.0 / tile_m) as f32; 2];
            }
            let used = d.texture_info.as_ref().map(|(info, tile_m)| TextureUse {
                info: info.clone(),
                tile_m: *tile_m,
                uv_scale,
                uv_offset: d.uv_offset,
                rotation_deg: d.rotation_deg,
            });
            let uv_rotation_rad = d.uv_rotation_rad();
            let DrawnMaterial {
                hue,
                sat,
                val,
                base_color,
                roughness,
                metallic,
                texture,
                texture_draw,
                uv_offset,
                ..
            } = d;
            overrides.push(MaterialOverride {
                object,
                mesh,
                base_color,
                metallic,
                roughness,
                texture,
                uv_scale,
                uv_offset: uv_offset.unwrap_or([0.0; 2]),
                uv_rotation_rad,
            });
            labels.push(MaterialLabel {
                object: o.name.clone(),
                mesh,
                rule: r,
                hue_shift_deg: hue,
                saturation_delta: sat,
                value_scale: val,
                base_color,
                roughness,
                metallic,
                texture_draw,
                texture: used,
            });
        }
        (overrides, labels)
    }
}

/// One material drawn by a rule from a base material (the per-mesh order of the module docs).
#[derive(Debug, Clone)]
pub struct DrawnMaterial {
    /// Drawn hue shift, degrees.
    pub hue: Option<f64>,
    /// Drawn saturation delta.
    pub sat: Option<f64>,
    /// Drawn value scale.
    pub val: Option<f64>,
    /// Linear RGBA base colour.
    pub base_color: [f32; 4],
    /// Roughness.
    pub roughness: f32,
    /// Metalness.
    pub metallic: f32,
    /// The texture to bind.
    pub texture: TextureChoice,
    /// Texture chance draw.
    pub texture_draw: Option<f64>,
    /// The pool texture used and its drawn repeat size (metres), if textured.
    pub texture_info: Option<(TextureInfo, f64)>,
    /// Where the texture's repeats start, in repeats, when the rule draws it
    /// (`random_offset`).
    pub uv_offset: Option<[f32; 2]>,
    /// Drawn turn of the texture, degrees.
    pub rotation_deg: Option<f64>,
}

impl DrawnMaterial {
    /// The drawn turn for the renderer, radians (0 when none was drawn).
    pub fn uv_rotation_rad(&self) -> f32 {
        self.rotation_deg.map_or(0.0, |d| d.to_radians() as f32)
    }
}

/// Draw one material of rule `rule_index` (its bank pools) from `material`: hue shift,
/// saturation delta, value scale, roughness, metallic (each only when given), then with a
/// texture rule a uniform u and, if u < probability, the kind, the pool index, `tile_m`, the
/// offset (u, v; with `random_offset`) and the turn (with `rotation_deg`).
pub fn draw_material(
    rule: &MaterialRule,
    rule_index: usize,
    bank: &TextureBank,
    material: &scenes::Material,
    rng: &mut ChaCha8Rng,
) -> DrawnMaterial {
    let hue = draw_opt(&rule.hue_shift_deg, rng);
    let sat = draw_opt(&rule.saturation_delta, rng);
    let val = draw_opt(&rule.value_scale, rng);
    let roughness = draw_opt(&rule.roughness, rng).map_or(material.roughness, |v| v as f32);
    let metallic = draw_opt(&rule.metallic, rng).map_or(material.metallic, |v| v as f32);
    let c = material.base_color;
    let rgb = scenes::jitter_hsv(
        [c[0], c[1], c[2]],
        hue.unwrap_or(0.0) as f32,
        sat.unwrap_or(0.0) as f32,
        val.unwrap_or(1.0) as f32,
    );
    let mut base_color = [rgb[0], rgb[1], rgb[2], c[3]];
    let mut texture = TextureChoice::Keep;
    let mut texture_draw = None;
    let mut texture_info = None;
    let mut uv_offset = None;
    let mut rotation_deg = None;
    if let Some(t) = &rule.texture {
        let u: f64 = rng.random();
        texture_draw = Some(u);
        if u < t.probability {
            let kind = t.kinds[rng.random_range(0..t.kinds.len())];
            let pool = bank.pool(rule_index, kind);
            let index = rng.random_range(0..pool.len().max(1));
            let tile_m = draw(&t.tile_m, rng);
            if t.random_offset {
                uv_offset = Some([rng.random::<f32>(), rng.random::<f32>()]);
            }
            rotation_deg = draw_opt(&t.rotation_deg, rng);
            if let Some(entry) = pool.get(index) {
                texture = TextureChoice::Use(entry.id);
                if kind == TextureKind::Image {
                    // An image is shown as it is, only its brightness follows value_scale.
                    let v = val.unwrap_or(1.0) as f32;
                    base_color = [v, v, v, c[3]];
                }
                texture_info = Some((entry.info.clone(), tile_m));
            }
        }
    }
    DrawnMaterial {
        hue,
        sat,
        val,
        base_color,
        roughness,
        metallic,
        texture,
        texture_draw,
        texture_info,
        uv_offset,
        rotation_deg,
    }
}

impl TextureBank {
    /// Generate the procedural pools from `seed`, load the images of `images` (in file-name
    /// order) and upload everything once.
    pub fn build(
        rules: &[MaterialRule],
        images: Option<&FilePool>,
        seed: u64,
        renderer: &mut renderer::Renderer,
    ) -> Result<Self> {
        let mut pools = Vec::with_capacity(rules.len());
        for (r, rule) in rules.iter().enumerate() {
            let mut kinds = Vec::new();
            if let Some(t) = &rule.texture {
                let mut rng = ChaCha8Rng::seed_from_u64(splitmix64(seed ^ POOL_KEY));
                rng.set_stream(r as u64);
                let mut unique: Vec<TextureKind> = t.kinds.clone();
                unique.sort();
                unique.dedup();
                for kind in unique.into_iter().filter(|k| *k != TextureKind::Image) {
                    let mut textures = Vec::with_capacity(t.pool_size as usize);
                    for index in 0..t.pool_size as usize {
                        let (texture, info) = procedural_texture(kind, index, t, &mut rng)?;
                        textures.push(BankTexture {
                            id: renderer.upload_texture(&texture)?,
                            info,
                        });
                    }
                    kinds.push((kind, textures));
                }
            }
            pools.push(kinds);
        }
        let mut uploaded = Vec::new();
        if let Some(pool) = images {
            for (index, (name, texture)) in load_images(pool)?.into_iter().enumerate() {
                let info = TextureInfo {
                    kind: TextureKind::Image,
                    index,
                    features: None,
                    colors: Vec::new(),
                    angle_deg: None,
                    duty: None,
                    seed: None,
                    image: Some(name),
                };
                uploaded.push(BankTexture {
                    id: renderer.upload_texture(&texture)?,
                    info,
                });
            }
        }
        Ok(Self {
            pools,
            images: uploaded,
        })
    }

    /// Number of images in the bank.
    pub fn image_count(&self) -> usize {
        self.images.len()
    }

    /// Image `index` of the bank: its texture and what it is (file name included).
    pub fn image(&self, index: usize) -> Option<(TextureId, &TextureInfo)> {
        self.images.get(index).map(|t| (t.id, &t.info))
    }

    fn pool(&self, rule: usize, kind: TextureKind) -> &[BankTexture] {
        if kind == TextureKind::Image {
            return &self.images;
        }
        self.pools
            .get(rule)
            .and_then(|kinds| kinds.iter().find(|(k, _)| *k == kind))
            .map_or(&[], |(_, t)| t.as_slice())
    }

    /// Number of uploaded textures.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.images.len()
            + self
                .pools
                .iter()
                .flatten()
                .map(|(_, t)| t.len())
                .sum::<usize>()
    }
}

/// A light, moderately saturated sRGB colour (textures multiply the surface colour, so dark
/// texture colours would only darken it).
fn pastel(rng: &mut ChaCha8Rng) -> [u8; 3] {
    let h = 360.0 * rng.random::<f32>();
    let s = 0.6 * rng.random::<f32>();
    let v = 0.55 + 0.45 * rng.random::<f32>();
    scenes::hsv_to_rgb([h, s, v]).map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
}

/// One pool texture. Draw order: features, then per kind: checker colours a, b; stripes
/// colours a, b, angle, duty; noise colours a, b, seed; patches seed.
fn procedural_texture(
    kind: TextureKind,
    index: usize,
    t: &TextureRule,
    rng: &mut ChaCha8Rng,
) -> Result<(Texture, TextureInfo)> {
    let n = draw_count(&t.features, rng).max(1) as u32;
    let size = t.size_px;
    let mut info = TextureInfo {
        kind,
        index,
        features: Some(n),
        colors: Vec::new(),
        angle_deg: None,
        duty: None,
        seed: None,
        image: None,
    };
    let recipe = match kind {
        TextureKind::Checker => {
            // An even count of squares per repeat keeps the repeat seamless.
            let squares = n + n % 2;
            info.features = Some(squares);
            let square_px = (size / squares).max(1);
            let (a, b) = (pastel(rng), pastel(rng));
            info.colors = vec![a, b];
            TextureRecipe::Checker(Checker {
                width: square_px * squares,
                height: square_px * squares,
                square_px,
                color_a: a,
                color_b: b,
            })
        }
        TextureKind::Stripes => {
            let period = (size / n).max(1);
            let (a, b) = (pastel(rng), pastel(rng));
            let angle = if rng.random::<bool>() { 90.0 } else { 0.0 };
            let duty = 0.3 + 0.4 * rng.random::<f64>();
            info.colors = vec![a, b];
            info.angle_deg = Some(angle);
            info.duty = Some(duty);
            TextureRecipe::Stripes(Stripes {
                width: period * n,
                height: period * n,
                period_px: period as f32,
                angle_deg: angle as f32,
                duty: duty as f32,
                color_a: a,
                color_b: b,
            })
        }
        TextureKind::Noise => {
            let (a, b) = (pastel(rng), pastel(rng));
            info.colors = vec![a, b];
            TextureRecipe::ValueNoise(ValueNoise {
                width: size,
                height: size,
                cell_px: size as f32 / n as f32,
                octaves: 4,
                persistence: 0.5,
                color_a: a,
                color_b: b,
            })
        }
        TextureKind::Patches => TextureRecipe::Patches(Patches {
            width: size,
            height: size,
            cell_px: size as f32 / n as f32,
            palette: Vec::new(),
        }),
        TextureKind::Image => {
            return Err(Error::InvalidArgument(
                "image textures come from textures_dir, not a generator".into(),
            ));
        }
    };
    let seed = match kind {
        TextureKind::Noise | TextureKind::Patches => {
            let s: u64 = rng.random();
            info.seed = Some(s);
            s
        }
        _ => 0,
    };
    let texture = texture_gen::generate(&recipe, seed)?;
    Ok((texture, info))
}

/// The image pool of a recipe field (`field` names it in errors): one image file, a folder
/// of them, or the images a file-name wildcard matches; relative to `base_dir`.
pub fn image_pool(source: &str, base_dir: &Path, field: &str) -> Result<FilePool> {
    if let Some(pool) = FilePool::expand(source, base_dir, field, &IMAGE_FILES, true)? {
        return Ok(pool);
    }
    let path = base_dir.join(source);
    match (path.parent(), path.file_name()) {
        (Some(folder), Some(name)) if path.is_file() => Ok(FilePool {
            folder: folder.to_path_buf(),
            written_folder: String::new(),
            names: vec![name.to_string_lossy().into_owned()],
        }),
        _ => Err(Error::InvalidArgument(format!(
            "{field}: {} is no image file, folder or wildcard pattern that exists",
            path.display()
        ))),
    }
}

/// Every image of a pool, in its (file-name) order; a broken image is an error naming it.
pub fn load_images(pool: &FilePool) -> Result<Vec<(String, Texture)>> {
    let names = &pool.names;
    let dir = &pool.folder;
    let mut out = Vec::with_capacity(names.len());
    for name in names {
        let path = dir.join(name);
        let bad = |message: String| Error::Image {
            path: path.clone(),
            message,
        };
        let image =
            image::open(&path).map_err(|e| bad(format!("cannot be read as a texture: {e}")))?;
        scenes::check_texture_size(image.width(), image.height()).map_err(bad)?;
        let rgba = image.to_rgba8();
        out.push((
            name.clone(),
            Texture {
                width: rgba.width(),
                height: rgba.height(),
                rgba8: rgba.into_raw(),
                sampler: Sampler::default(),
            },
        ));
    }
    Ok(out)
}

/// The object's meshes with UVs in metres (see the module docs).
pub fn metre_uvs(object: &Object) -> Vec<Arc<Mesh>> {
    let normal_matrix = Mat3::from_mat4(object.transform).inverse().transpose();
    object
        .meshes
        .iter()
        .map(|mesh| {
            let mut m = (**mesh).clone();
            for (k, uv) in m.uvs.iter_mut().enumerate() {
                let p = object
                    .transform
                    .transform_point3(Vec3::from(mesh.positions[k]));
                let n = (normal_matrix
                    * Vec3::from(mesh.normals.get(k).copied().unwrap_or([0.0, 0.0, 1.0])))
                .abs();
                *uv = if n.z >= n.x && n.z >= n.y {
                    [p.x, -p.y]
                } else if n.x >= n.y {
                    [p.y, -p.z]
                } else {
                    [p.x, -p.z]
                };
            }
            Arc::new(m)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metre_uvs_span_the_surface_size() {
        let scene = scenes::default_scene().unwrap().scene;
        let floor = &scene.objects[scene.object_index("room-r1/floor").unwrap()];
        let meshes = metre_uvs(floor);
        let top: Vec<[f32; 2]> = meshes[0]
            .uvs
            .iter()
            .zip(&meshes[0].normals)
            .filter(|(_, n)| n[2] > 0.5)
            .map(|(uv, _)| *uv)
            .collect();
        let span = |k: usize| {
            let (lo, hi) = top.iter().fold((f32::MAX, f32::MIN), |(a, b), uv| {
                (a.min(uv[k]), b.max(uv[k]))
            });
            hi - lo
        };
        assert!(
            (span(0) - 10.0).abs() < 1e-4 && (span(1) - 4.0).abs() < 1e-4,
            "{top:?}"
        );
        let wall = &scene.objects[scene.object_index("room-r1/wall-north").unwrap()];
        let meshes = metre_uvs(wall);
        let (lo, hi) = meshes[0]
            .uvs
            .iter()
            .fold((f32::MAX, f32::MIN), |(a, b), uv| {
                (a.min(uv[1]), b.max(uv[1]))
            });
        assert!(
            (hi - lo - 2.8).abs() < 1e-4 || (hi - lo - 4.0).abs() < 1e-4,
            "wall height in v: {lo} {hi}"
        );
    }

    #[test]
    fn plans_take_the_last_matching_rule() {
        let scene = scenes::default_scene().unwrap().scene;
        let rules: Vec<MaterialRule> = serde_json::from_str(
            r#"[{"kind": "room", "roughness": 0.5}, {"objects": ["*floor"], "texture": {}}, {"objects": ["vase"]}]"#,
        )
        .unwrap();
        let plan = MaterialPlan::new(&rules, &scene);
        let rule_of = |name: &str| {
            let i = scene.object_index(name).unwrap();
            plan.targets.iter().find(|t| t.0 == i).map(|t| t.2)
        };
        assert_eq!(rule_of("room-r1/wall-north"), Some(0));
        assert_eq!(rule_of("room-r1/floor"), Some(1));
        assert_eq!(rule_of("vase"), Some(2));
        assert_eq!(rule_of("monkey-020"), None);
        let textured = plan.textured_rooms(&rules, &scene);
        assert_eq!(textured.len(), 6, "six floors");
    }

    #[test]
    fn broken_images_are_named() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.png"), b"not a png").unwrap();
        let pool = |d: &Path| image_pool(".", d, "textures");
        let err = load_images(&pool(dir.path()).unwrap())
            .unwrap_err()
            .to_string();
        assert!(err.contains("a.png"), "{err}");
        let empty = tempfile::tempdir().unwrap();
        let err = pool(empty.path()).unwrap_err().to_string();
        assert!(err.contains("matches no .png"), "{err}");
        let missing = image_pool("nothing.png", empty.path(), "textures").unwrap_err();
        assert!(missing.to_string().contains("nothing.png"), "{missing}");
        let ok = tempfile::tempdir().unwrap();
        image::RgbImage::from_pixel(4, 2, image::Rgb([10, 20, 30]))
            .save(ok.path().join("b.png"))
            .unwrap();
        let images = load_images(&pool(ok.path()).unwrap()).unwrap();
        assert_eq!(
            (images[0].0.as_str(), images[0].1.width, images[0].1.height),
            ("b.png", 4, 2)
        );
    }
}
