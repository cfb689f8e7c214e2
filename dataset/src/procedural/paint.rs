//! Step 7 of drawing a procedural world: the materials of its walls, floor, pedestal,
//! furniture and ceiling, each drawn from the style's surface rules and the texture bank.

use rand::Rng;
use rand_chacha::ChaCha8Rng;
use renderer::MaterialOverride;
use scenes::Material;
use scenes::procedural::recipe::{PhotoSurface, PhotoTextures, ProceduralRecipe};
use scenes::procedural::styles::{self, SurfaceStyle};
use scenes::procedural::{Piece, RoomGeometry};

use super::label::SurfacePhoto;
use super::world::{
    CeilingDraw, LAMP_DROP_M, LAMP_WALL_GAP_M, SceneSlots, Shown, Stand, SurfaceLook, pick_rect,
    point_in,
};
use crate::randomize::draw::{draw, draw_count, draw_opt};
use crate::randomize::lighting::PointLightValues;
use crate::randomize::materials::{TextureBank, draw_material};

/// The drawn style's surfaces and where their rules start in the texture bank.
pub(super) struct Surfaces<'a> {
    /// The drawn style.
    pub(super) style: &'a styles::Style,
    /// Rule of the style's walls; floor, furniture and pedestal follow.
    pub(super) first_rule: usize,
    /// The texture bank the rules index (and the photos, when there are any).
    pub(super) bank: &'a TextureBank,
    /// The recipe's photographs, if it has any.
    pub(super) photos: Option<&'a PhotoTextures>,
}

impl Surfaces<'_> {
    /// Paint `objects`, the room's `which` surface, with `surface` (rule `first_rule + k`),
    /// see [`paint`]; then, when the recipe has photos for it, maybe lay a photo over them.
    fn paint(
        &self,
        which: PhotoSurface,
        surface: &SurfaceStyle,
        k: usize,
        objects: &[(usize, [f64; 2])],
        shown: &mut Shown,
        rng: &mut ChaCha8Rng,
    ) -> SurfaceLook {
        let first = shown.materials.len();
        let mut look = paint(
            surface,
            self.first_rule + k,
            self.bank,
            objects,
            &mut shown.materials,
            rng,
        );
        let Some(photos) = self.photos.filter(|p| p.surfaces.contains(&which)) else {
            return look;
        };
        // Drawn after the style's own draws, so a recipe without photos draws as before.
        let shows_photo = rng.random::<f64>() < photos.probability;
        if !shows_photo || self.bank.image_count() == 0 {
            return look;
        }
        let index = rng.random_range(0..self.bank.image_count());
        let tile_m = draw(&photos.tile_m, rng);
        // Where the photo's repeats start on the surface, in repeats: anywhere.
        let offset = [rng.random::<f32>(), rng.random::<f32>()];
        let rotation_deg = draw_opt(&photos.rotation_deg, rng);
        let Some((texture, info)) = self.bank.image(index) else {
            return look;
        };
        for (m, &(_, [a, b])) in shown.materials[first..].iter_mut().zip(objects) {
            // A photo is shown as it is: white times the texture.
            m.base_color = [1.0, 1.0, 1.0, 1.0];
            m.texture = renderer::TextureChoice::Use(texture);
            m.uv_scale = [(a / tile_m) as f32, (b / tile_m) as f32];
            m.uv_offset = offset;
            m.uv_rotation_rad = rotation_deg.map_or(0.0, |d| d.to_radians() as f32);
        }
        let image = info.image.clone().unwrap_or_default();
        shown.photos.push(SurfacePhoto {
            surface: which.name().into(),
            image,
            tile_m,
            offset,
            rotation_deg,
        });
        look.texture = "image".into();
        look.tile_m = Some(tile_m);
        look
    }
}

/// Step 7: materials of the walls, floor, pedestal, then each furniture piece (the table
/// last). Returns the walls' and the floor's looks.
pub(super) fn paint_boxes(
    surfaces: &Surfaces,
    shown: &mut Shown,
    slots: &SceneSlots,
    room: &RoomGeometry,
    stand: &Stand,
    furniture_parts_of: &[(usize, Vec<Piece>)],
    rng: &mut ChaCha8Rng,
) -> [SurfaceLook; 2] {
    let st = surfaces.style;
    let walls: Vec<(usize, [f64; 2])> = room
        .walls
        .iter()
        .zip(&room.wall_lengths)
        .enumerate()
        .map(|(k, (w, len))| (slots.walls + k, [*len, w.size.z]))
        .collect();
    let wall_look = surfaces.paint(PhotoSurface::Walls, &st.walls, 0, &walls, shown, rng);
    let f = room.floor.size;
    let floor = [(slots.floor, [f.x, f.y])];
    let floor_look = surfaces.paint(PhotoSurface::Floor, &st.floor, 1, &floor, shown, rng);
    if let Some(p) = stand.pedestal {
        let faces = [(slots.pedestal, [p.size.x, p.size.z])];
        surfaces.paint(PhotoSurface::Pedestal, &st.pedestal, 3, &faces, shown, rng);
    }
    for (s, parts) in furniture_parts_of {
        let faces: Vec<(usize, [f64; 2])> = parts
            .iter()
            .enumerate()
            .map(|(k, p)| (slots.part(*s, k), [p.size.x, p.size.z]))
            .collect();
        surfaces.paint(
            PhotoSurface::Furniture,
            &st.furniture,
            2,
            &faces,
            shown,
            rng,
        );
    }
    [wall_look, floor_look]
}

/// Step 8: with the recipe's probability, the ceiling (painted like the walls) and its lamps,
/// each at a point of the room away from the walls.
pub(super) fn draw_ceiling(
    cfg: &ProceduralRecipe,
    surfaces: &Surfaces,
    shown: &mut Shown,
    slots: &SceneSlots,
    room: &RoomGeometry,
    rng: &mut ChaCha8Rng,
) -> Option<CeilingDraw> {
    let (Some(spec), Some(object)) = (&cfg.room.ceiling, slots.ceiling) else {
        return None;
    };
    let drawn = rng.random::<f64>() < spec.probability;
    if !drawn {
        return None;
    }
    let piece = room.ceiling();
    shown.show(object, piece);
    let faces = [(object, [piece.size.x, piece.size.y])];
    let walls = &surfaces.style.walls;
    let look = surfaces.paint(PhotoSurface::Ceiling, walls, 0, &faces, shown, rng);
    let lamps = (0..draw_count(&spec.lamps.count, rng))
        .map(|_| {
            let rect = pick_rect(room, rng);
            let [x, y] = point_in(&rect, LAMP_WALL_GAP_M, rng).unwrap_or([
                (rect.min[0] + rect.max[0]) / 2.0,
                (rect.min[1] + rect.max[1]) / 2.0,
            ]);
            PointLightValues {
                position: [x, y, room.height - LAMP_DROP_M],
                intensity: draw(&spec.lamps.intensity, rng),
                kelvin: draw_opt(&spec.lamps.kelvin, rng),
            }
        })
        .collect();
    Some(CeilingDraw { piece, look, lamps })
}

/// Draw one material of a surface (palette colour, then its rule) and give it to every
/// `(object, [a, b])`, the texture repeating every `tile_m` over sides a × b metres.
fn paint(
    surface: &SurfaceStyle,
    rule: usize,
    bank: &TextureBank,
    objects: &[(usize, [f64; 2])],
    out: &mut Vec<MaterialOverride>,
    rng: &mut ChaCha8Rng,
) -> SurfaceLook {
    let c = surface.colors[rng.random_range(0..surface.colors.len())];
    let base = Material {
        base_color: [c[0], c[1], c[2], 1.0],
        ..Material::default()
    };
    let d = draw_material(&surface.rule, rule, bank, &base, rng);
    let tile = d.texture_info.as_ref().map(|(_, t)| *t);
    for &(object, [a, b]) in objects {
        let uv_scale = match tile {
            Some(t) => [(a / t) as f32, (b / t) as f32],
            None => [1.0, 1.0],
        };
        out.push(MaterialOverride {
            object,
            mesh: 0,
            base_color: d.base_color,
            metallic: d.metallic,
            roughness: d.roughness,
            texture: d.texture,
            uv_scale,
            uv_offset: d.uv_offset.unwrap_or([0.0; 2]),
            uv_rotation_rad: d.uv_rotation_rad(),
        });
    }
    SurfaceLook {
        texture: d
            .texture_info
            .as_ref()
            .map_or("plain".into(), |(info, _)| texture_name(info.kind)),
        tile_m: tile,
    }
}

fn texture_name(kind: scenes::recipe::randomize::TextureKind) -> String {
    serde_json::to_value(kind)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}
