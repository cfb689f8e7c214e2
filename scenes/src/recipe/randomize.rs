//! The `recipe.randomize` section: distributions of lighting, material, distractor and camera
//! parameters drawn per pair (domain randomisation). `docs/randomization.md` documents every
//! field. An absent field keeps the scene file's value, so an empty section changes nothing.
//!
//! This module only describes and checks the section; the dataset crate draws from it.

use serde::{Deserialize, Serialize};

use crate::color::{KELVIN_MAX, KELVIN_MIN};
use crate::distribution::Distribution;

/// Largest point-light or distractor count accepted.
pub const MAX_COUNT: f64 = 64.0;
/// Largest light intensity accepted (as in scene files).
const MAX_INTENSITY: f64 = 1e6;

/// Per-pair randomisation of the scene (all optional).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Randomize {
    /// The scene's first sun (one is added when the scene has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub sun: Option<SunRandom>,
    /// The ambient light.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ambient: Option<AmbientRandom>,
    /// Extra point lights, added to the scene's lights.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub point_lights: Option<PointLightsRandom>,
    /// Aim, focal length and baseline jitter.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub camera: Option<CameraJitter>,
    /// Material rules, applied in order (a later rule that matches a mesh replaces an earlier).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub materials: Vec<MaterialRule>,
    /// The images of `texture.kinds: ["image"]`: one PNG/JPEG file, a folder of them, or a
    /// file-name wildcard (`"photos/*.jpg"`), relative to the scene file.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub textures: Option<String>,
    /// A folder of images, as `textures` (the older spelling; give one of the two).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub textures_dir: Option<String>,
    /// Extra objects placed on the floor of the target's room.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distractors: Option<Distractors>,
    /// The environment map: which, how turned, how bright.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub environment: Option<super::environment::EnvironmentRandom>,
}

/// Sun parameters; an absent field keeps the scene's sun value.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SunRandom {
    /// Where the sun stands: degrees counter-clockwise from +X.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub azimuth_deg: Option<Distribution>,
    /// Height above the horizon, degrees in [-90, 90].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub elevation_deg: Option<Distribution>,
    /// Intensity (renderer units, the scene file's `intensity`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub intensity: Option<Distribution>,
    /// Colour temperature in kelvin (replaces the colour).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kelvin: Option<Distribution>,
    /// Shadow softness, PCF radius in shadow-map texels, [0, 64].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub softness: Option<Distribution>,
}

/// Ambient light = colour × intensity.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AmbientRandom {
    /// Intensity (absent: the scene ambient's largest channel).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub intensity: Option<Distribution>,
    /// Colour temperature (absent: the scene ambient's colour).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kelvin: Option<Distribution>,
}

/// An axis-aligned box in world coordinates, metres.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Region {
    /// Minimum corner.
    pub min: [f64; 3],
    /// Maximum corner.
    pub max: [f64; 3],
}

/// 0–N point lights added per pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PointLightsRandom {
    /// Number of lights (draws are rounded to the nearest integer), within [0, 64].
    pub count: Distribution,
    /// Where lights are placed (uniformly). Absent: inside the target's room, from 0.5 m above
    /// its floor to 0.1 m below its walls' top.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub region: Option<Region>,
    /// Intensity at 1 m.
    pub intensity: Distribution,
    /// Colour temperature (absent: white).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kelvin: Option<Distribution>,
}

impl Default for PointLightsRandom {
    fn default() -> Self {
        Self {
            count: Distribution::Choice(vec![0.0, 1.0, 2.0]),
            region: None,
            intensity: Distribution::Uniform {
                min: 2.0,
                max: 10.0,
            },
            kelvin: None,
        }
    }
}

/// Camera jitter. Angles rotate each camera about its own axes (OpenCV frame) after aiming:
/// yaw about y (down), pitch about x (right), roll about z (forward).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CameraJitter {
    /// Yaw, degrees in [-90, 90].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub yaw_deg: Option<Distribution>,
    /// Pitch, degrees in [-90, 90].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pitch_deg: Option<Distribution>,
    /// Roll, degrees in [-180, 180].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_deg: Option<Distribution>,
    /// Factor on fx and fy (one draw per pair, both cameras), within (0, 10].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub focal_scale: Option<Distribution>,
    /// Baseline in metres (one draw per pair; replaces `recipe.baseline_m`), within (0, 100].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub baseline_m: Option<Distribution>,
}

/// Which objects a material rule selects by role.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum KindFilter {
    /// Rooms and items.
    #[default]
    Any,
    /// Room surfaces (floors, walls, ceilings).
    Room,
    /// Placed objects (including pedestals and distractors).
    Item,
}

/// One material rule: which meshes, and how their material is drawn.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialRule {
    /// Object name patterns (`*` matches any run of characters); empty = every object of `kind`.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub objects: Vec<String>,
    /// Role filter.
    pub kind: KindFilter,
    /// Hue rotation of the base colour, degrees.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hue_shift_deg: Option<Distribution>,
    /// Added to the saturation (result clamped to [0, 1]); within [-1, 1].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub saturation_delta: Option<Distribution>,
    /// Factor on the value (brightness); within [0, 10].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub value_scale: Option<Distribution>,
    /// Replaces the roughness; within [0, 1].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roughness: Option<Distribution>,
    /// Replaces the metalness; within [0, 1].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub metallic: Option<Distribution>,
    /// A texture laid over the surface.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub texture: Option<TextureRule>,
}

/// Texture kinds a rule may choose from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TextureKind {
    /// Two-colour checkerboard.
    Checker,
    /// Two-colour stripes.
    Stripes,
    /// Value noise between two colours.
    Noise,
    /// Random colour patches (Voronoi cells).
    Patches,
    /// An image of `textures_dir`.
    Image,
}

/// How a rule textures its meshes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct TextureRule {
    /// Chance that a mesh gets a texture in a pair, [0, 1].
    pub probability: f64,
    /// Kinds to choose from (uniformly).
    pub kinds: Vec<TextureKind>,
    /// Side of one texture repeat on the surface, metres.
    pub tile_m: Distribution,
    /// Procedural textures: squares / stripes / noise cells / patches across one repeat
    /// (rounded to an integer, at least 1).
    pub features: Distribution,
    /// Procedural textures generated per kind at start (from the dataset seed); pairs pick one.
    pub pool_size: u32,
    /// Side of each procedural texture, pixels (16..=2048).
    pub size_px: u32,
    /// Start the texture's repeats anywhere (a uniform UV offset in `[0, 1)²` per mesh and
    /// pair) instead of at the mesh's UV origin.
    #[serde(skip_serializing_if = "std::ops::Not::not")]
    pub random_offset: bool,
    /// Turn of the texture within the surface, degrees (within ±360); absent: upright.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<Distribution>,
}

impl Default for TextureRule {
    fn default() -> Self {
        Self {
            probability: 1.0,
            kinds: vec![
                TextureKind::Checker,
                TextureKind::Stripes,
                TextureKind::Noise,
                TextureKind::Patches,
            ],
            tile_m: Distribution::Uniform { min: 0.5, max: 2.0 },
            features: Distribution::Uniform { min: 2.0, max: 8.0 },
            pool_size: 8,
            size_px: 256,
            random_offset: false,
            rotation_deg: None,
        }
    }
}

/// 0–N extra objects per pair, standing on the floor of the target's room.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Distractors {
    /// Number of objects (rounded to the nearest integer), within [0, 64].
    pub count: Distribution,
    /// Meshes to choose from: `builtin:box`, another `builtin:NAME` asset, or a `.gltf` /
    /// `.glb` / `.obj` path relative to the scene file.
    pub meshes: Vec<String>,
    /// Largest side of a placed object, metres.
    pub size_m: Distribution,
    /// Rotation about +Z, degrees.
    pub yaw_deg: Distribution,
    /// Where objects stand: x and y uniformly in the box, bottom at `min[2]`. Absent: the floor
    /// of the target's room.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub region: Option<Region>,
}

impl Default for Distractors {
    fn default() -> Self {
        Self {
            count: Distribution::Choice(vec![0.0, 1.0, 2.0, 3.0]),
            meshes: vec!["builtin:box".into()],
            size_m: Distribution::Uniform { min: 0.2, max: 0.8 },
            yaw_deg: Distribution::Uniform {
                min: 0.0,
                max: 360.0,
            },
            region: None,
        }
    }
}

impl Randomize {
    /// Where `"image"` textures come from, with the field that says so: `textures`, or the
    /// older `textures_dir`.
    pub fn image_source(&self) -> Option<(&'static str, &str)> {
        match (&self.textures, &self.textures_dir) {
            (Some(t), _) => Some(("textures", t.as_str())),
            (None, Some(d)) => Some(("textures_dir", d.as_str())),
            (None, None) => None,
        }
    }

    /// True when the section changes nothing (the pair is rendered exactly as without it).
    pub fn is_empty(&self) -> bool {
        *self == Randomize::default()
    }

    /// Check every distribution and number; the message names the field.
    pub fn validate(&self) -> Result<(), String> {
        let p = "recipe.randomize";
        if let Some(s) = &self.sun {
            opt(
                &s.azimuth_deg,
                &format!("{p}.sun.azimuth_deg"),
                -360.0,
                360.0,
            )?;
            opt(
                &s.elevation_deg,
                &format!("{p}.sun.elevation_deg"),
                -90.0,
                90.0,
            )?;
            opt(
                &s.intensity,
                &format!("{p}.sun.intensity"),
                0.0,
                MAX_INTENSITY,
            )?;
            opt(
                &s.kelvin,
                &format!("{p}.sun.kelvin"),
                KELVIN_MIN,
                KELVIN_MAX,
            )?;
            opt(&s.softness, &format!("{p}.sun.softness"), 0.0, 64.0)?;
        }
        if let Some(a) = &self.ambient {
            opt(
                &a.intensity,
                &format!("{p}.ambient.intensity"),
                0.0,
                MAX_INTENSITY,
            )?;
            opt(
                &a.kelvin,
                &format!("{p}.ambient.kelvin"),
                KELVIN_MIN,
                KELVIN_MAX,
            )?;
        }
        if let Some(l) = &self.point_lights {
            l.count
                .validate_within(&format!("{p}.point_lights.count"), 0.0, MAX_COUNT)?;
            if let Some(r) = &l.region {
                r.validate(&format!("{p}.point_lights.region"))?;
            }
            l.intensity.validate_within(
                &format!("{p}.point_lights.intensity"),
                0.0,
                MAX_INTENSITY,
            )?;
            opt(
                &l.kelvin,
                &format!("{p}.point_lights.kelvin"),
                KELVIN_MIN,
                KELVIN_MAX,
            )?;
        }
        if let Some(c) = &self.camera {
            opt(&c.yaw_deg, &format!("{p}.camera.yaw_deg"), -90.0, 90.0)?;
            opt(&c.pitch_deg, &format!("{p}.camera.pitch_deg"), -90.0, 90.0)?;
            opt(&c.roll_deg, &format!("{p}.camera.roll_deg"), -180.0, 180.0)?;
            opt(
                &c.focal_scale,
                &format!("{p}.camera.focal_scale"),
                1e-3,
                10.0,
            )?;
            opt(
                &c.baseline_m,
                &format!("{p}.camera.baseline_m"),
                1e-4,
                100.0,
            )?;
        }
        for (i, m) in self.materials.iter().enumerate() {
            m.validate(
                &format!("{p}.materials[{i}]"),
                self.image_source().is_some(),
            )?;
        }
        for (key, value) in [
            ("textures", &self.textures),
            ("textures_dir", &self.textures_dir),
        ] {
            if value.as_ref().is_some_and(|d| d.trim().is_empty()) {
                return Err(format!("{p}.{key} must not be empty"));
            }
        }
        if self.textures.is_some() && self.textures_dir.is_some() {
            return Err(format!(
                "{p}: give textures or textures_dir, not both (textures_dir is the older spelling)"
            ));
        }
        if let Some(d) = &self.distractors {
            let q = format!("{p}.distractors");
            d.count
                .validate_within(&format!("{q}.count"), 0.0, MAX_COUNT)?;
            if d.meshes.is_empty() {
                return Err(format!(
                    "{q}.meshes must list at least one mesh (e.g. \"builtin:box\")"
                ));
            }
            if d.meshes.iter().any(|m| m.trim().is_empty()) {
                return Err(format!("{q}.meshes must not contain an empty name"));
            }
            d.size_m
                .validate_within(&format!("{q}.size_m"), 1e-3, 100.0)?;
            d.yaw_deg
                .validate_within(&format!("{q}.yaw_deg"), -36000.0, 36000.0)?;
            if let Some(r) = &d.region {
                r.validate(&format!("{q}.region"))?;
            }
        }
        if let Some(e) = &self.environment {
            e.validate(&format!("{p}.environment"))?;
        }
        Ok(())
    }
}

impl Region {
    /// Finite corners with `min <= max` on every axis.
    pub fn validate(&self, field: &str) -> Result<(), String> {
        let ok = (0..3).all(|k| {
            self.min[k].is_finite()
                && self.max[k].is_finite()
                && self.min[k] <= self.max[k]
                && self.max[k].abs() < 1e5
        });
        if !ok {
            return Err(format!(
                "{field} needs finite min <= max on every axis, got min {:?} max {:?}",
                self.min, self.max
            ));
        }
        Ok(())
    }
}

impl MaterialRule {
    fn validate(&self, field: &str, has_images: bool) -> Result<(), String> {
        if self.objects.iter().any(|o| o.is_empty()) {
            return Err(format!("{field}.objects must not contain an empty pattern"));
        }
        opt(
            &self.hue_shift_deg,
            &format!("{field}.hue_shift_deg"),
            -360.0,
            360.0,
        )?;
        opt(
            &self.saturation_delta,
            &format!("{field}.saturation_delta"),
            -1.0,
            1.0,
        )?;
        opt(
            &self.value_scale,
            &format!("{field}.value_scale"),
            0.0,
            10.0,
        )?;
        opt(&self.roughness, &format!("{field}.roughness"), 0.0, 1.0)?;
        opt(&self.metallic, &format!("{field}.metallic"), 0.0, 1.0)?;
        if let Some(t) = &self.texture {
            let f = format!("{field}.texture");
            if !(t.probability.is_finite() && (0.0..=1.0).contains(&t.probability)) {
                return Err(format!(
                    "{f}.probability must be in [0, 1], got {}",
                    t.probability
                ));
            }
            if t.kinds.is_empty() {
                return Err(format!(
                    "{f}.kinds must list at least one of checker, stripes, noise, patches, image"
                ));
            }
            if t.kinds.contains(&TextureKind::Image) && !has_images {
                return Err(format!(
                    "{f}.kinds contains \"image\" but recipe.randomize.textures (or textures_dir) is not set"
                ));
            }
            t.tile_m
                .validate_within(&format!("{f}.tile_m"), 1e-3, 1e3)?;
            t.features
                .validate_within(&format!("{f}.features"), 1.0, 256.0)?;
            if let Some(r) = &t.rotation_deg {
                r.validate_within(&format!("{f}.rotation_deg"), -360.0, 360.0)?;
            }
            if !(1..=256).contains(&t.pool_size) {
                return Err(format!(
                    "{f}.pool_size must be in 1..=256, got {}",
                    t.pool_size
                ));
            }
            if !(16..=2048).contains(&t.size_px) {
                return Err(format!(
                    "{f}.size_px must be in 16..=2048, got {}",
                    t.size_px
                ));
            }
        }
        Ok(())
    }

    /// Whether this rule selects an object of this name and kind (`room` = room structure).
    pub fn selects(&self, name: &str, room: bool) -> bool {
        let kind_ok = match self.kind {
            KindFilter::Any => true,
            KindFilter::Room => room,
            KindFilter::Item => !room,
        };
        kind_ok && (self.objects.is_empty() || self.objects.iter().any(|p| glob_match(p, name)))
    }
}

/// Whether `name` matches `pattern`, where `*` matches any run of characters (also none).
pub fn glob_match(pattern: &str, name: &str) -> bool {
    let parts: Vec<&str> = pattern.split('*').collect();
    if parts.len() == 1 {
        return pattern == name;
    }
    let (first, last) = (parts[0], parts[parts.len() - 1]);
    if !name.starts_with(first) || name.len() < first.len() + last.len() || !name.ends_with(last) {
        return false;
    }
    let mut rest = &name[first.len()..name.len() - last.len()];
    for part in &parts[1..parts.len() - 1] {
        match rest.find(part) {
            Some(i) => rest = &rest[i + part.len()..],
            None => return false,
        }
    }
    true
}

fn opt(d: &Option<Distribution>, field: &str, lo: f64, hi: f64) -> Result<(), String> {
    match d {
        Some(d) => d.validate_within(field, lo, hi),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Randomize, String> {
        let r: Randomize = serde_json::from_str(text).map_err(|e| e.to_string())?;
        r.validate()?;
        Ok(r)
    }

    #[test]
    fn empty_section_is_empty_and_full_section_parses() {
        assert!(parse("{}").unwrap().is_empty());
        let r = parse(
            r#"{"sun": {"elevation_deg": {"uniform": [10, 80]}, "kelvin": 5500},
                "ambient": {"intensity": {"normal": {"mean": 0.4, "std": 0.1, "min": 0, "max": 1}}},
                "point_lights": {"count": {"choice": [0, 1]}, "region": {"min": [0,0,1], "max": [1,1,2]}},
                "camera": {"yaw_deg": {"normal": {"mean": 0, "std": 2, "min": -10, "max": 10}}, "focal_scale": {"uniform": [0.9, 1.1]}},
                "materials": [{"objects": ["room-*/wall-*"], "kind": "room", "hue_shift_deg": {"uniform": [-20, 20]},
                               "texture": {"probability": 0.5, "kinds": ["checker", "noise"]}}],
                "distractors": {"count": 2, "meshes": ["builtin:box", "builtin:vase"]}}"#,
        )
        .unwrap();
        assert!(!r.is_empty());
        assert_eq!(
            r.sun.as_ref().unwrap().kelvin,
            Some(Distribution::Fixed(5500.0))
        );
        assert_eq!(r.materials[0].texture.as_ref().unwrap().pool_size, 8);
        assert_eq!(
            r.distractors.as_ref().unwrap().size_m,
            Distractors::default().size_m
        );
        let again: Randomize = serde_json::from_str(&serde_json::to_string(&r).unwrap()).unwrap();
        assert_eq!(again, r);
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            (r#"{"sun": {"elevation": 10}}"#, "elevation"),
            (
                r#"{"sun": {"elevation_deg": {"uniform": [-100, 10]}}}"#,
                "recipe.randomize.sun.elevation_deg",
            ),
            (r#"{"sun": {"kelvin": 100}}"#, "recipe.randomize.sun.kelvin"),
            (
                r#"{"point_lights": {"count": -1}}"#,
                "recipe.randomize.point_lights.count",
            ),
            (
                r#"{"distractors": {"count": {"uniform": [-2, 3]}}}"#,
                "recipe.randomize.distractors.count",
            ),
            (
                r#"{"distractors": {"meshes": []}}"#,
                "recipe.randomize.distractors.meshes",
            ),
            (
                r#"{"materials": [{"roughness": 2}]}"#,
                "recipe.randomize.materials[0].roughness",
            ),
            (
                r#"{"materials": [{"texture": {"kinds": ["image"]}}]}"#,
                "textures_dir",
            ),
            (
                r#"{"materials": [{"texture": {"kinds": ["marble"]}}]}"#,
                "marble",
            ),
            (
                r#"{"camera": {"focal_scale": 0}}"#,
                "recipe.randomize.camera.focal_scale",
            ),
            (
                r#"{"point_lights": {"region": {"min": [0,0,2], "max": [1,1,1]}}}"#,
                "point_lights.region",
            ),
        ];
        for (text, want) in cases {
            let err = parse(text).unwrap_err();
            assert!(err.contains(want), "{text}: {err}");
        }
    }

    #[test]
    fn patterns_and_kinds_select_objects() {
        assert!(glob_match("room-*/wall-*", "room-r1/wall-north"));
        assert!(!glob_match("room-*/wall-*", "room-r1/floor"));
        assert!(glob_match("*floor", "room-l2/floor"));
        assert!(glob_match("vase", "vase") && !glob_match("vase", "vase2"));
        assert!(glob_match("a*b*c", "aXbYc") && !glob_match("a*b*c", "acb"));
        assert!(
            !glob_match("ab*ba", "aba"),
            "prefix and suffix must not overlap"
        );
        let rule = MaterialRule {
            kind: KindFilter::Room,
            ..MaterialRule::default()
        };
        assert!(rule.selects("room-r0/floor", true) && !rule.selects("vase", false));
        let rule = MaterialRule {
            objects: vec!["monkey*".into()],
            ..MaterialRule::default()
        };
        assert!(rule.selects("monkey-020", false) && rule.selects("monkey-020/pedestal", false));
        assert!(!rule.selects("vase", false));
    }
}
