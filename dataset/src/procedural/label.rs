//! The label entry of a procedural pair (`procedural` in `labels/NNNNNN.json`): the room,
//! the placement, the mesh drawn and the approach. World frame, metres, degrees
//! counter-clockwise about +Z; `docs/procedural.md` lists every field.

use scenes::procedural::{FurniturePlan, Piece, furniture_parts};
use serde::{Deserialize, Serialize};

use super::cameras::Approach;
use crate::randomize::lighting::PointLightValues;

/// Everything procedural about a pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProceduralLabel {
    /// The room.
    pub room: RoomLabel,
    /// How the target stands.
    pub placement: PlacementLabel,
    /// The mesh drawn.
    pub target: PoolTargetLabel,
    /// The accepted attempt's camera approach.
    pub approach: Approach,
}

/// A box of the scene: centre, size along its own axes, rotation about +Z.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct BoxLabel {
    /// Centre, world metres.
    pub center: [f64; 3],
    /// Full size along the box's own x, y, z, metres.
    pub size_m: [f64; 3],
    /// Rotation about +Z, degrees.
    pub yaw_deg: f64,
}

impl From<&Piece> for BoxLabel {
    fn from(p: &Piece) -> Self {
        Self {
            center: p.center.to_array(),
            size_m: p.size.to_array(),
            yaw_deg: p.yaw_deg,
        }
    }
}

/// The room of a pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomLabel {
    /// Style preset name.
    pub style: String,
    /// `box`, `l_shape` or `partition`.
    pub shape: String,
    /// Inner length along x, metres.
    pub length_m: f64,
    /// Inner width along y, metres.
    pub width_m: f64,
    /// Wall height, metres.
    pub height_m: f64,
    /// Wall thickness, metres.
    pub wall_thickness_m: f64,
    /// Free floor as rectangles `[x_min, y_min, x_max, y_max]` (their union is the room).
    pub interior: Vec<[f64; 4]>,
    /// The partition wall, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub partition: Option<BoxLabel>,
    /// Whether a drawn partition was dropped (the target found no place beside it).
    pub partition_dropped: bool,
    /// The walls' texture kind, or `plain`.
    pub walls_texture: String,
    /// The floor's texture kind, or `plain`.
    pub floor_texture: String,
    /// Furniture pieces drawn (some may have found no place).
    pub furniture_drawn: usize,
    /// Furniture placed.
    pub furniture: Vec<FurnitureLabel>,
    /// Whether the room has a ceiling; written only when the recipe draws ceilings, so
    /// `eval --by procedural.room.ceiling` splits the pairs with one from those without.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling: Option<bool>,
    /// The ceiling drawn, if any.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub ceiling_detail: Option<CeilingLabel>,
    /// The photographs laid over surfaces (`recipe.procedural.photos`), in drawing order.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub photos: Vec<SurfacePhoto>,
}

/// A photograph on a surface of the room in one pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SurfacePhoto {
    /// `walls`, `floor`, `furniture` (one entry per piece), `pedestal` or `ceiling`.
    pub surface: String,
    /// The file, as the pool names it (its name inside the pool's folder).
    pub image: String,
    /// Side of one repeat on the surface, metres.
    pub tile_m: f64,
    /// Where the repeats start: the UV offset added after the scale, in repeats, `[0, 1)²`.
    pub offset: [f32; 2],
    /// Turn of the photo within the surface, degrees, when the recipe draws one.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rotation_deg: Option<f64>,
}

/// A drawn ceiling. With it the pair's lights hold no sun (the room is closed) and the lamps
/// below are its downlights (also in the label's `lighting`, as spot lights).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CeilingLabel {
    /// The slab.
    pub slab: BoxLabel,
    /// Its texture kind, or `plain`.
    pub texture: String,
    /// The lamps under it.
    pub lamps: Vec<PointLightValues>,
}

/// One piece of furniture.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FurnitureLabel {
    /// `table`, `shelf`, `box` or `column`.
    pub kind: String,
    /// Its boxes.
    pub boxes: Vec<BoxLabel>,
}

impl From<&FurniturePlan> for FurnitureLabel {
    fn from(f: &FurniturePlan) -> Self {
        Self {
            kind: f.kind.name().into(),
            boxes: furniture_parts(f).iter().map(BoxLabel::from).collect(),
        }
    }
}

/// How the target stands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlacementLabel {
    /// `floor`, `pedestal` or `table`.
    pub kind: String,
    /// Height of the target's bottom above the floor, metres (0 on the floor).
    pub height_m: f64,
    /// The target's bottom centre, world metres.
    pub position: [f64; 3],
    /// Position draws needed.
    pub tries: u32,
    /// The boxes of its support (pedestal, or table top and legs); empty on the floor.
    pub support: Vec<BoxLabel>,
}

/// The pool mesh drawn.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PoolTargetLabel {
    /// `builtin:NAME` or the file path (relative to the scene file).
    pub mesh: String,
    /// Position of its entry in `recipe.procedural.targets`.
    pub entry: usize,
    /// `builtin` or `file`.
    pub source: String,
    /// Drawn size, metres (see `measure`).
    pub size_m: f64,
    /// `largest_side` or `height` (of the mesh's own, unrotated bounds).
    pub measure: String,
    /// Factor applied to the mesh normalised to a 1 m largest side.
    pub scale: f64,
    /// Rotation about +Z, degrees.
    pub yaw_deg: f64,
}
