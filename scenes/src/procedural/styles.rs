//! Room style presets: the material and texture family of walls, floor, furniture and
//! pedestals. A training recipe lists some presets and a held-out recipe others
//! (`docs/procedural.md` describes each).
//!
//! A surface's material per pair is one colour of its palette (linear RGB), jittered and
//! textured by its [`MaterialRule`] exactly as `recipe.randomize.materials` rules are.

use crate::distribution::Distribution;
use crate::recipe::randomize::{MaterialRule, TextureKind, TextureRule};

/// Every preset name, in the order of [`preset`].
pub const STYLE_NAMES: [&str; 8] = [
    "plaster",
    "tiles",
    "wallpaper",
    "concrete",
    "patchwork",
    "gallery",
    "checkerboard",
    "warehouse",
];

/// How one kind of surface looks.
#[derive(Debug, Clone, PartialEq)]
pub struct SurfaceStyle {
    /// Base colours (linear RGB), one drawn per pair.
    pub colors: Vec<[f32; 3]>,
    /// Jitter and texture of the drawn colour (its `objects` and `kind` are not used).
    pub rule: MaterialRule,
}

/// A room style.
#[derive(Debug, Clone, PartialEq)]
pub struct Style {
    /// Walls and partitions.
    pub walls: SurfaceStyle,
    /// The floor.
    pub floor: SurfaceStyle,
    /// Furniture (tables, shelves, boxes, columns), one draw per piece.
    pub furniture: SurfaceStyle,
    /// The pedestal under a target.
    pub pedestal: SurfaceStyle,
}

/// The surfaces of a style, in the order their rules are numbered (style `s`, surface `k` is
/// rule `4·s + k` of a texture bank built from a style list).
pub const SURFACES: [&str; 4] = ["walls", "floor", "furniture", "pedestal"];

impl Style {
    /// The four surfaces in [`SURFACES`] order.
    pub fn surfaces(&self) -> [&SurfaceStyle; 4] {
        [&self.walls, &self.floor, &self.furniture, &self.pedestal]
    }
}

fn uniform(min: f64, max: f64) -> Distribution {
    Distribution::Uniform { min, max }
}

/// A texture rule with small pools (a style family has several rules: keep the upload small).
fn texture(
    probability: f64,
    kinds: &[TextureKind],
    tile: [f64; 2],
    features: [f64; 2],
) -> TextureRule {
    TextureRule {
        probability,
        kinds: kinds.to_vec(),
        tile_m: uniform(tile[0], tile[1]),
        features: uniform(features[0], features[1]),
        pool_size: 4,
        size_px: 128,
        ..TextureRule::default()
    }
}

fn surface(
    colors: &[[f32; 3]],
    value: [f64; 2],
    roughness: [f64; 2],
    texture: Option<TextureRule>,
) -> SurfaceStyle {
    SurfaceStyle {
        colors: colors.to_vec(),
        rule: MaterialRule {
            hue_shift_deg: Some(uniform(-12.0, 12.0)),
            saturation_delta: Some(uniform(-0.1, 0.1)),
            value_scale: Some(uniform(value[0], value[1])),
            roughness: Some(uniform(roughness[0], roughness[1])),
            texture,
            ..MaterialRule::default()
        },
    }
}

fn plain(colors: &[[f32; 3]], roughness: [f64; 2]) -> SurfaceStyle {
    surface(colors, [0.85, 1.15], roughness, None)
}

const WOODS: [[f32; 3]; 3] = [[0.32, 0.18, 0.08], [0.45, 0.28, 0.13], [0.22, 0.12, 0.06]];
const GREYS: [[f32; 3]; 3] = [[0.35, 0.35, 0.35], [0.5, 0.5, 0.48], [0.22, 0.22, 0.24]];
const OFF_WHITES: [[f32; 3]; 3] = [[0.8, 0.76, 0.66], [0.72, 0.74, 0.7], [0.85, 0.82, 0.78]];
const PAINTS: [[f32; 3]; 4] = [
    [0.55, 0.12, 0.1],
    [0.1, 0.3, 0.55],
    [0.15, 0.45, 0.18],
    [0.6, 0.5, 0.1],
];

use TextureKind::{Checker, Noise, Patches, Stripes};

/// The preset of this name (see [`STYLE_NAMES`]).
// Long on purpose: a flat table of presets, one arm per style, reads best in one place.
pub fn preset(name: &str) -> Option<Style> {
    let pedestal = plain(&[[0.7, 0.7, 0.68], [0.5, 0.5, 0.5]], [0.5, 0.9]);
    Some(match name {
        // Warm off-white plaster (faint noise), wooden floor and furniture.
        "plaster" => Style {
            walls: surface(
                &OFF_WHITES,
                [0.9, 1.1],
                [0.8, 1.0],
                Some(texture(0.8, &[Noise], [1.0, 3.0], [2.0, 4.0])),
            ),
            floor: surface(
                &WOODS,
                [0.8, 1.3],
                [0.5, 0.8],
                Some(texture(0.9, &[Stripes, Noise], [0.6, 1.5], [4.0, 10.0])),
            ),
            furniture: plain(&WOODS, [0.4, 0.8]),
            pedestal,
        },
        // Checker floor tiles, pale painted walls.
        "tiles" => Style {
            walls: plain(
                &[[0.55, 0.68, 0.75], [0.62, 0.72, 0.58], [0.8, 0.78, 0.7]],
                [0.7, 0.9],
            ),
            floor: surface(
                &OFF_WHITES,
                [0.8, 1.1],
                [0.2, 0.5],
                Some(texture(1.0, &[Checker], [0.6, 2.0], [2.0, 6.0])),
            ),
            furniture: plain(&PAINTS, [0.3, 0.7]),
            pedestal,
        },
        // Striped wallpaper, carpet (noise) floor.
        "wallpaper" => Style {
            walls: surface(
                &OFF_WHITES,
                [0.8, 1.1],
                [0.8, 1.0],
                Some(texture(1.0, &[Stripes], [0.4, 1.2], [3.0, 8.0])),
            ),
            floor: surface(
                &[[0.3, 0.1, 0.1], [0.12, 0.15, 0.3], [0.25, 0.25, 0.22]],
                [0.8, 1.2],
                [0.9, 1.0],
                Some(texture(0.9, &[Noise], [0.5, 1.5], [6.0, 16.0])),
            ),
            furniture: plain(&WOODS, [0.4, 0.8]),
            pedestal,
        },
        // Grey concrete everywhere, metal furniture.
        "concrete" => Style {
            walls: surface(
                &GREYS,
                [0.8, 1.3],
                [0.8, 1.0],
                Some(texture(1.0, &[Noise], [1.0, 4.0], [3.0, 8.0])),
            ),
            floor: surface(
                &GREYS,
                [0.7, 1.1],
                [0.6, 0.9],
                Some(texture(1.0, &[Noise], [1.0, 4.0], [4.0, 12.0])),
            ),
            furniture: SurfaceStyle {
                colors: GREYS.to_vec(),
                rule: MaterialRule {
                    value_scale: Some(uniform(0.8, 1.4)),
                    roughness: Some(uniform(0.2, 0.5)),
                    metallic: Some(uniform(0.5, 0.9)),
                    ..MaterialRule::default()
                },
            },
            pedestal,
        },
        // Colourful patches on walls and floor, painted furniture.
        "patchwork" => Style {
            walls: surface(
                &[[0.8, 0.8, 0.8]],
                [0.8, 1.1],
                [0.7, 1.0],
                Some(texture(1.0, &[Patches], [1.0, 3.0], [3.0, 8.0])),
            ),
            floor: surface(
                &[[0.7, 0.7, 0.7]],
                [0.7, 1.0],
                [0.6, 0.9],
                Some(texture(1.0, &[Patches, Noise], [1.0, 3.0], [3.0, 8.0])),
            ),
            furniture: plain(&PAINTS, [0.3, 0.8]),
            pedestal,
        },
        // White plain walls, dark polished floor, black and white furniture.
        "gallery" => Style {
            walls: plain(&[[0.9, 0.9, 0.88], [0.85, 0.86, 0.9]], [0.8, 1.0]),
            floor: plain(&[[0.08, 0.08, 0.09], [0.2, 0.16, 0.12]], [0.15, 0.4]),
            furniture: plain(&[[0.05, 0.05, 0.05], [0.9, 0.9, 0.9]], [0.3, 0.6]),
            pedestal: plain(&[[0.92, 0.92, 0.92]], [0.4, 0.7]),
        },
        // Bold checkers on walls and floor.
        "checkerboard" => Style {
            walls: surface(
                &OFF_WHITES,
                [0.8, 1.1],
                [0.6, 0.9],
                Some(texture(1.0, &[Checker], [0.8, 2.5], [2.0, 8.0])),
            ),
            floor: surface(
                &OFF_WHITES,
                [0.8, 1.1],
                [0.4, 0.8],
                Some(texture(1.0, &[Checker], [0.5, 2.0], [2.0, 8.0])),
            ),
            furniture: plain(&PAINTS, [0.3, 0.8]),
            pedestal,
        },
        // Corrugated (striped) blue-grey walls, concrete floor, wooden crates.
        "warehouse" => Style {
            walls: surface(
                &[[0.3, 0.38, 0.45], [0.45, 0.45, 0.4]],
                [0.8, 1.2],
                [0.5, 0.8],
                Some(texture(1.0, &[Stripes], [0.2, 0.6], [4.0, 12.0])),
            ),
            floor: surface(
                &GREYS,
                [0.7, 1.1],
                [0.7, 0.9],
                Some(texture(0.8, &[Noise, Patches], [1.5, 5.0], [4.0, 10.0])),
            ),
            furniture: surface(
                &WOODS,
                [0.9, 1.4],
                [0.6, 0.9],
                Some(texture(0.6, &[Stripes], [0.3, 0.8], [4.0, 8.0])),
            ),
            pedestal,
        },
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_exists_and_its_rules_are_valid() {
        for name in STYLE_NAMES {
            let style = preset(name).unwrap();
            for s in style.surfaces() {
                assert!(!s.colors.is_empty(), "{name}");
                let recipe = crate::recipe::Randomize {
                    materials: vec![s.rule.clone()],
                    ..Default::default()
                };
                recipe.validate().unwrap();
            }
        }
        assert!(preset("baroque").is_none());
    }
}
