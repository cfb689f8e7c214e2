//! The `recipe.procedural` section: a new room, target, placement and furniture per pair
//! (`docs/procedural.md` documents every field). This module only describes and checks the
//! section; [`crate::procedural`] builds the geometry and the dataset crate draws the values.

use serde::{Deserialize, Serialize};

use super::styles;
use crate::distribution::Distribution;

/// Largest room side or height accepted, metres.
const MAX_ROOM_M: f64 = 100.0;
/// Most furniture pieces per room.
pub const MAX_FURNITURE: f64 = 16.0;

/// ProceduralRecipe scenes: every pair gets its own room (size, shape, style, furniture), target
/// mesh from a pool, placement and camera approach.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProceduralRecipe {
    /// Room size and shape ranges.
    pub room: RoomRanges,
    /// Style presets drawn from (uniformly), see [`crate::procedural::styles::STYLE_NAMES`].
    pub styles: Vec<String>,
    /// Furniture and clutter standing in the room.
    pub furniture: FurnitureSpec,
    /// The target pool: entries are drawn uniformly (a glob entry then draws one of its files).
    pub targets: Vec<PoolEntry>,
    /// How the target stands; drawn uniformly.
    pub placements: Vec<PlacementSpec>,
    /// Rotation of the target about +Z, degrees.
    pub target_yaw_deg: Distribution,
    /// Smallest gap between the target's support and a wall, metres.
    pub wall_clearance_m: f64,
    /// Side of the sun's shadow map, texels, at most the run's: a new room per pair renders
    /// the map again every pair (a fixed scene renders it once), so a smaller map keeps
    /// `generate` fast.
    pub shadow_map_px: u32,
    /// Photographs laid over the room's surfaces instead of their style's texture.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub photos: Option<PhotoTextures>,
}

/// Photographs as textures of a procedural room: per pair and surface, with `probability` the
/// surface shows one photo of the pool (uniformly drawn) instead of its style's texture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PhotoTextures {
    /// One PNG/JPEG file, a folder of them, or a file-name wildcard (`"photos/*.jpg"`),
    /// relative to the scene file.
    pub textures: String,
    /// Chance that a surface shows a photo in a pair, [0, 1].
    pub probability: f64,
    /// The surfaces that may: any of walls, floor, furniture, pedestal, ceiling.
    pub surfaces: Vec<PhotoSurface>,
    /// Side of one repeat of the photo on the surface, metres.
    pub tile_m: Distribution,
    /// Turn of the photo within the surface, degrees (within ±360), drawn per surface after
    /// its offset; absent: upright.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<Distribution>,
}

impl Default for PhotoTextures {
    fn default() -> Self {
        Self {
            textures: String::new(),
            probability: 0.5,
            surfaces: vec![
                PhotoSurface::Walls,
                PhotoSurface::Floor,
                PhotoSurface::Furniture,
                PhotoSurface::Pedestal,
                PhotoSurface::Ceiling,
            ],
            tile_m: Distribution::Uniform { min: 1.0, max: 3.0 },
            rotation_deg: None,
        }
    }
}

/// A surface of a procedural room that a photo may cover.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PhotoSurface {
    /// All walls (one draw for them all, as their style draws them).
    Walls,
    /// The floor.
    Floor,
    /// Each furniture piece (a draw per piece).
    Furniture,
    /// The target's pedestal.
    Pedestal,
    /// The ceiling.
    Ceiling,
}

impl PhotoSurface {
    /// The name used in scene files and labels.
    pub fn name(self) -> &'static str {
        match self {
            PhotoSurface::Walls => "walls",
            PhotoSurface::Floor => "floor",
            PhotoSurface::Furniture => "furniture",
            PhotoSurface::Pedestal => "pedestal",
            PhotoSurface::Ceiling => "ceiling",
        }
    }
}

impl Default for ProceduralRecipe {
    fn default() -> Self {
        Self {
            room: RoomRanges::default(),
            styles: styles::STYLE_NAMES.iter().map(|s| s.to_string()).collect(),
            furniture: FurnitureSpec::default(),
            targets: vec![
                PoolEntry {
                    mesh: "builtin:monkey-head".into(),
                    size_m: Distribution::Uniform { min: 0.2, max: 0.8 },
                    measure: SizeMeasure::LargestSide,
                },
                PoolEntry {
                    mesh: "builtin:vase".into(),
                    size_m: Distribution::Uniform { min: 0.3, max: 0.9 },
                    measure: SizeMeasure::Height,
                },
            ],
            placements: vec![
                PlacementSpec::of(PlacementKind::Floor),
                PlacementSpec::of(PlacementKind::Pedestal),
                PlacementSpec::of(PlacementKind::Table),
            ],
            target_yaw_deg: Distribution::Uniform {
                min: 0.0,
                max: 360.0,
            },
            wall_clearance_m: 0.3,
            shadow_map_px: 1024,
            photos: None,
        }
    }
}

/// Room size and shape. The floor is at z = 0, the room centred on the world origin, its
/// length along world x and its width along world y.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RoomRanges {
    /// Inner length along x, metres.
    pub length_m: Distribution,
    /// Inner width along y, metres.
    pub width_m: Distribution,
    /// Wall height, metres.
    pub height_m: Distribution,
    /// Shapes drawn from (uniformly).
    pub shapes: Vec<RoomShape>,
    /// Wall thickness, metres.
    pub wall_thickness_m: f64,
    /// L-shape: the cut corner's side as a fraction of the room's length (and, drawn again,
    /// of its width).
    pub l_cut_fraction: Distribution,
    /// Partition: its length as a fraction of the side it stands across.
    pub partition_fraction: Distribution,
    /// A ceiling over the room, drawn per pair with a probability, lit by lamps under it.
    /// Absent: no ceiling (the sun lights the room from above, as in the thesis rooms).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<CeilingSpec>,
}

/// Most lamps under a ceiling (the renderer holds 16 lights a frame).
pub const MAX_LAMPS: f64 = 8.0;

/// A ceiling drawn per pair. A room with a ceiling is closed, so the sun is left out of the
/// pair's lights and the lamps (downlights under the ceiling) light it with the ambient.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CeilingSpec {
    /// Chance that a pair's room has a ceiling, in [0, 1].
    pub probability: f64,
    /// The lamps hanging under it.
    pub lamps: LampSpec,
}

impl Default for CeilingSpec {
    fn default() -> Self {
        Self {
            probability: 0.5,
            lamps: LampSpec::default(),
        }
    }
}

/// Downlights under a ceiling (spot lights pointing straight down), placed uniformly over the
/// free floor 0.1 m below the ceiling.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LampSpec {
    /// Number of lamps (rounded), within [1, 8].
    pub count: Distribution,
    /// Intensity of each (irradiance at 1 m, the sun's units).
    pub intensity: Distribution,
    /// Colour temperature of each, kelvin (`null`: white).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub kelvin: Option<Distribution>,
}

impl Default for LampSpec {
    fn default() -> Self {
        Self {
            count: Distribution::Uniform { min: 1.0, max: 4.0 },
            intensity: Distribution::Uniform {
                min: 8.0,
                max: 30.0,
            },
            kelvin: Some(Distribution::Uniform {
                min: 2700.0,
                max: 6500.0,
            }),
        }
    }
}

impl Default for RoomRanges {
    fn default() -> Self {
        Self {
            length_m: Distribution::Uniform {
                min: 4.0,
                max: 20.0,
            },
            width_m: Distribution::Uniform {
                min: 3.0,
                max: 12.0,
            },
            height_m: Distribution::Uniform { min: 2.4, max: 5.0 },
            shapes: vec![RoomShape::Box, RoomShape::LShape, RoomShape::Partition],
            wall_thickness_m: 0.1,
            l_cut_fraction: Distribution::Uniform { min: 0.3, max: 0.6 },
            partition_fraction: Distribution::Uniform { min: 0.4, max: 0.7 },
            ceiling: None,
        }
    }
}

/// The floor plan of a room.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RoomShape {
    /// A rectangle, four walls.
    Box,
    /// A rectangle with one corner cut away: six walls.
    LShape,
    /// A rectangle with a partition wall standing out from one long side.
    Partition,
}

impl RoomShape {
    /// The name used in scene files and labels.
    pub fn name(self) -> &'static str {
        match self {
            RoomShape::Box => "box",
            RoomShape::LShape => "l_shape",
            RoomShape::Partition => "partition",
        }
    }
}

/// Furniture and clutter.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FurnitureSpec {
    /// Pieces per room (rounded to the nearest integer), within [0, 16].
    pub count: Distribution,
    /// Kinds drawn from (uniformly).
    pub kinds: Vec<FurnitureKind>,
}

impl Default for FurnitureSpec {
    fn default() -> Self {
        Self {
            count: Distribution::Uniform { min: 0.0, max: 5.0 },
            kinds: vec![
                FurnitureKind::Table,
                FurnitureKind::Shelf,
                FurnitureKind::Box,
                FurnitureKind::Column,
            ],
        }
    }
}

/// A kind of furniture, built from boxes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FurnitureKind {
    /// A table: top and four legs.
    Table,
    /// An open shelf: two sides and four boards.
    Shelf,
    /// One or two stacked boxes.
    Box,
    /// A square column from floor to wall top.
    Column,
}

impl FurnitureKind {
    /// The name used in scene files and labels.
    pub fn name(self) -> &'static str {
        match self {
            FurnitureKind::Table => "table",
            FurnitureKind::Shelf => "shelf",
            FurnitureKind::Box => "box",
            FurnitureKind::Column => "column",
        }
    }
}

/// One entry of the target pool.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PoolEntry {
    /// `builtin:NAME`, or a `.gltf` / `.glb` / `.obj` path relative to the scene file whose
    /// file name may hold `*` wildcards (`meshes/*.glb`).
    pub mesh: String,
    /// Drawn size, metres (see `measure`).
    pub size_m: Distribution,
    /// What `size_m` measures.
    #[serde(default)]
    pub measure: SizeMeasure,
}

/// What a pool entry's size is.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum SizeMeasure {
    /// The largest side of the mesh's own (unrotated) bounding box.
    #[default]
    LargestSide,
    /// The height (z extent) of the mesh's bounding box.
    Height,
}

impl SizeMeasure {
    /// The name used in scene files and labels.
    pub fn name(self) -> &'static str {
        match self {
            SizeMeasure::LargestSide => "largest_side",
            SizeMeasure::Height => "height",
        }
    }
}

/// One way the target stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlacementSpec {
    /// The kind.
    pub kind: PlacementKind,
    /// Height of the support's top above the floor, metres (pedestal default 0.3–1.5, table
    /// 0.65–0.9; not used for `floor`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub height_m: Option<Distribution>,
}

impl PlacementSpec {
    /// A placement of this kind with its default height range.
    pub fn of(kind: PlacementKind) -> Self {
        Self {
            kind,
            height_m: None,
        }
    }

    /// The support height range in use (`None` for the floor).
    pub fn height(&self) -> Option<Distribution> {
        match self.kind {
            PlacementKind::Floor => None,
            PlacementKind::Pedestal => Some(
                self.height_m
                    .clone()
                    .unwrap_or(Distribution::Uniform { min: 0.3, max: 1.5 }),
            ),
            PlacementKind::Table => Some(self.height_m.clone().unwrap_or(Distribution::Uniform {
                min: 0.65,
                max: 0.9,
            })),
        }
    }
}

/// Where the target stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlacementKind {
    /// On the floor.
    Floor,
    /// On a box pedestal.
    Pedestal,
    /// On a table.
    Table,
}

impl PlacementKind {
    /// The name used in scene files and labels.
    pub fn name(self) -> &'static str {
        match self {
            PlacementKind::Floor => "floor",
            PlacementKind::Pedestal => "pedestal",
            PlacementKind::Table => "table",
        }
    }
}

impl ProceduralRecipe {
    /// Check every number and name; the message names the field. `camera_z` is the recipe's
    /// camera height range (it must fit under the lowest wall top).
    pub fn validate(&self, camera_z: [f64; 2]) -> Result<(), String> {
        self.validate_room(camera_z)?;
        self.validate_styles_and_furniture()?;
        self.validate_targets()
    }

    /// The room: its sizes, shapes, walls, ceiling, and the cameras' heights inside it.
    fn validate_room(&self, camera_z: [f64; 2]) -> Result<(), String> {
        let p = "recipe.procedural";
        let r = &self.room;
        r.length_m
            .validate_within(&format!("{p}.room.length_m"), 2.0, MAX_ROOM_M)?;
        r.width_m
            .validate_within(&format!("{p}.room.width_m"), 2.0, MAX_ROOM_M)?;
        r.height_m
            .validate_within(&format!("{p}.room.height_m"), 1.0, MAX_ROOM_M)?;
        if r.shapes.is_empty() {
            return Err(format!(
                "{p}.room.shapes must list at least one of box, l_shape, partition"
            ));
        }
        if !(r.wall_thickness_m.is_finite() && (0.01..=1.0).contains(&r.wall_thickness_m)) {
            return Err(format!(
                "{p}.room.wall_thickness_m must be in [0.01, 1], got {}",
                r.wall_thickness_m
            ));
        }
        r.l_cut_fraction
            .validate_within(&format!("{p}.room.l_cut_fraction"), 0.1, 0.8)?;
        r.partition_fraction
            .validate_within(&format!("{p}.room.partition_fraction"), 0.1, 0.9)?;
        if let Some(c) = &r.ceiling {
            Self::validate_ceiling(c)?;
        }
        let lowest = r.height_m.support().0;
        if camera_z[1] >= lowest {
            return Err(format!(
                "recipe.z_range_m tops out at {} m, but {p}.room.height_m can be as low as {lowest} m: \
                 cameras must stay below the walls' top",
                camera_z[1]
            ));
        }
        if camera_z[0] <= 0.0 {
            return Err(format!(
                "recipe.z_range_m must stay above the floor (z = 0) with {p}, got [{}, {}]",
                camera_z[0], camera_z[1]
            ));
        }
        Ok(())
    }

    /// A ceiling: its probability and its lamps.
    fn validate_ceiling(c: &CeilingSpec) -> Result<(), String> {
        let f = "recipe.procedural.room.ceiling";
        if !(c.probability.is_finite() && (0.0..=1.0).contains(&c.probability)) {
            return Err(format!(
                "{f}.probability must be in [0, 1], got {}",
                c.probability
            ));
        }
        c.lamps
            .count
            .validate_within(&format!("{f}.lamps.count"), 1.0, MAX_LAMPS)?;
        c.lamps
            .intensity
            .validate_within(&format!("{f}.lamps.intensity"), 0.0, 1000.0)?;
        if let Some(k) = &c.lamps.kelvin {
            k.validate_within(&format!("{f}.lamps.kelvin"), 1000.0, 40000.0)?;
        }
        Ok(())
    }

    /// The styles (known presets) and the furniture's count and kinds.
    fn validate_styles_and_furniture(&self) -> Result<(), String> {
        let p = "recipe.procedural";
        if self.styles.is_empty() {
            return Err(format!(
                "{p}.styles must list at least one style (known: {})",
                styles::STYLE_NAMES.join(", ")
            ));
        }
        for (i, name) in self.styles.iter().enumerate() {
            if styles::preset(name).is_none() {
                return Err(format!(
                    "{p}.styles[{i}]: unknown style {name:?} (known: {})",
                    styles::STYLE_NAMES.join(", ")
                ));
            }
        }
        self.furniture.count.validate_within(
            &format!("{p}.furniture.count"),
            0.0,
            MAX_FURNITURE,
        )?;
        if self.furniture.kinds.is_empty() && self.furniture.count.support().1 >= 0.5 {
            return Err(format!(
                "{p}.furniture.kinds must list at least one of table, shelf, box, column"
            ));
        }
        if let Some(photos) = &self.photos {
            let q = format!("{p}.photos");
            if photos.textures.trim().is_empty() {
                return Err(format!(
                    "{q}.textures must name an image file, a folder or a pattern like \"photos/*.jpg\""
                ));
            }
            if !(photos.probability.is_finite() && (0.0..=1.0).contains(&photos.probability)) {
                return Err(format!(
                    "{q}.probability must be in [0, 1], got {}",
                    photos.probability
                ));
            }
            if photos.surfaces.is_empty() {
                return Err(format!(
                    "{q}.surfaces must list at least one of walls, floor, furniture, pedestal, ceiling"
                ));
            }
            photos
                .tile_m
                .validate_within(&format!("{q}.tile_m"), 1e-3, 1e3)?;
            if let Some(r) = &photos.rotation_deg {
                r.validate_within(&format!("{q}.rotation_deg"), -360.0, 360.0)?;
            }
        }
        Ok(())
    }

    /// The target meshes and sizes, their placements, yaw and clearance, and the shadow map.
    fn validate_targets(&self) -> Result<(), String> {
        let p = "recipe.procedural";
        if self.targets.is_empty() {
            return Err(format!(
                "{p}.targets must list at least one mesh (e.g. {{\"mesh\": \"builtin:monkey-head\", \"size_m\": {{\"uniform\": [0.2, 0.8]}}}})"
            ));
        }
        for (i, t) in self.targets.iter().enumerate() {
            let f = format!("{p}.targets[{i}]");
            if t.mesh.trim().is_empty() {
                return Err(format!("{f}.mesh must not be empty"));
            }
            t.size_m
                .validate_within(&format!("{f}.size_m"), 0.01, 10.0)?;
        }
        if self.placements.is_empty() {
            return Err(format!(
                "{p}.placements must list at least one of floor, pedestal, table"
            ));
        }
        for (i, pl) in self.placements.iter().enumerate() {
            let f = format!("{p}.placements[{i}].height_m");
            match (pl.kind, &pl.height_m) {
                (PlacementKind::Floor, Some(_)) => {
                    return Err(format!("{f}: a floor placement has no height"));
                }
                (_, Some(d)) => d.validate_within(&f, 0.05, 3.0)?,
                _ => {}
            }
        }
        self.target_yaw_deg
            .validate_within(&format!("{p}.target_yaw_deg"), -36000.0, 36000.0)?;
        if !(self.wall_clearance_m.is_finite() && (0.0..=2.0).contains(&self.wall_clearance_m)) {
            return Err(format!(
                "{p}.wall_clearance_m must be in [0, 2], got {}",
                self.wall_clearance_m
            ));
        }
        if !(256..=8192).contains(&self.shadow_map_px) {
            return Err(format!(
                "{p}.shadow_map_px must be in 256..=8192, got {}",
                self.shadow_map_px
            ));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<ProceduralRecipe, String> {
        let p: ProceduralRecipe = serde_json::from_str(text).map_err(|e| e.to_string())?;
        p.validate([0.75, 2.0])?;
        Ok(p)
    }

    #[test]
    fn empty_section_takes_the_documented_defaults() {
        let p = parse("{}").unwrap();
        assert_eq!(p, ProceduralRecipe::default());
        assert_eq!(
            p.room.length_m,
            Distribution::Uniform {
                min: 4.0,
                max: 20.0
            }
        );
        assert_eq!(p.targets.len(), 2);
        assert_eq!(p.placements.len(), 3);
        assert_eq!(
            p.placements[1].height(),
            Some(Distribution::Uniform { min: 0.3, max: 1.5 })
        );
        let again: ProceduralRecipe =
            serde_json::from_str(&serde_json::to_string(&p).unwrap()).unwrap();
        assert_eq!(again, p);
        assert_eq!(p.room.ceiling, None);
        let c = parse(r#"{"room": {"ceiling": {}}}"#).unwrap();
        assert_eq!(c.room.ceiling, Some(CeilingSpec::default()));
        assert_eq!(c.room.ceiling.as_ref().map(|c| c.probability), Some(0.5));
    }

    #[test]
    fn errors_name_the_field() {
        let cases = [
            (
                r#"{"room": {"length_m": {"uniform": [1, 5]}}}"#,
                "recipe.procedural.room.length_m",
            ),
            (
                r#"{"room": {"height_m": 1.5}}"#,
                "recipe.procedural.room.height_m",
            ),
            (r#"{"room": {"shapes": ["round"]}}"#, "round"),
            (r#"{"styles": ["baroque"]}"#, "recipe.procedural.styles[0]"),
            (r#"{"targets": []}"#, "recipe.procedural.targets"),
            (
                r#"{"targets": [{"mesh": "builtin:vase", "size_m": -1}]}"#,
                "recipe.procedural.targets[0].size_m",
            ),
            (
                r#"{"placements": [{"kind": "floor", "height_m": 1}]}"#,
                "recipe.procedural.placements[0].height_m",
            ),
            (
                r#"{"furniture": {"count": 40}}"#,
                "recipe.procedural.furniture.count",
            ),
            (
                r#"{"wall_clearance_m": -1}"#,
                "recipe.procedural.wall_clearance_m",
            ),
            (
                r#"{"room": {"ceiling": {"probability": 1.5}}}"#,
                "recipe.procedural.room.ceiling.probability",
            ),
            (
                r#"{"room": {"ceiling": {"lamps": {"count": 12}}}}"#,
                "recipe.procedural.room.ceiling.lamps.count",
            ),
            (
                r#"{"room": {"ceiling": {"lamps": {"kelvin": 300}}}}"#,
                "recipe.procedural.room.ceiling.lamps.kelvin",
            ),
            (r#"{"room": {"ceiling": {"colour": "white"}}}"#, "colour"),
        ];
        for (text, want) in cases {
            let err = parse(text).unwrap_err();
            assert!(err.contains(want), "{text}: {err}");
        }
        let low = ProceduralRecipe {
            room: RoomRanges {
                height_m: Distribution::Fixed(1.8),
                ..RoomRanges::default()
            },
            ..ProceduralRecipe::default()
        };
        assert!(low.validate([0.75, 2.0]).unwrap_err().contains("z_range_m"));
    }
}
