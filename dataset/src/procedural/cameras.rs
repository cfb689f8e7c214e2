//! The thesis's camera rule generalised to a target anywhere in a procedural room, and the
//! pre-render validity checks against that pair's geometry.
//!
//! Per attempt, from the pair's camera RNG (stream 0): the approach direction θ (uniform over
//! the circle), the distance d along it (`recipe.x_near_m`..`x_far_m`), camera 1's lateral
//! offset y1 (± `recipe.y_half_range_m`) and the height z (`recipe.z_range_m`, above the
//! floor). Camera k stands at target + d·(cos θ, sin θ) + y_k·(−sin θ, cos θ) at height z, with
//! y2 = y1 ± baseline toward the target's line exactly as the thesis's Y2 = Y1 ± 1. When a camera
//! would leave the room, the next of [`DIRECTIONS`] directions, each turned by the golden angle,
//! is tried (no new draws); if none fits the attempt is rejected as `camera_outside_room`.

use glam::DVec3;
use rand_chacha::ChaCha8Rng;
use scenes::procedural::Piece;
use scenes::recipe::Recipe;
use scenes::{Camera, Intrinsics};
use serde::{Deserialize, Serialize};

use super::world::World;
use crate::error::Result;
use crate::rejection::Rejection;
use crate::sampling::{Draw, rig_cameras, uniform};

/// Directions tried per attempt before `camera_outside_room`.
pub const DIRECTIONS: u32 = 8;
/// The golden angle, degrees: successive directions spread evenly over the circle.
const GOLDEN_DEG: f64 = 137.507_764_050_037_85;

/// How the cameras approach the target (label `procedural.approach`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Approach {
    /// Direction from the target to the rig, degrees counter-clockwise from world +x.
    pub yaw_deg: f64,
    /// Horizontal distance along that direction, metres (the thesis's X distance).
    pub distance_m: f64,
    /// Lateral offsets of camera 1 and camera 2 from the target's line, metres (the
    /// thesis's Y1 − y, Y2 − y), positive to the left seen from the target.
    pub lateral_m: [f64; 2],
    /// Camera height above the floor, metres.
    pub height_m: f64,
    /// Directions tried (1 = the drawn one).
    pub directions: u32,
}

/// Draw one attempt's cameras (see the module docs).
pub fn draw_cameras(
    world: &World,
    recipe: &Recipe,
    rng: &mut ChaCha8Rng,
    baseline_m: f64,
    intrinsics: &Intrinsics,
    margin: f64,
) -> Result<(Draw, Approach)> {
    let t = world.target_center();
    let yaw0 = uniform(rng, 0.0, 360.0);
    let d = uniform(rng, recipe.x_near_m, recipe.x_far_m);
    let h = recipe.y_half_range_m;
    let y1 = uniform(rng, -h, h);
    let y2 = if y1 < 0.0 {
        y1 + baseline_m
    } else {
        y1 - baseline_m
    };
    let z = uniform(rng, recipe.z_range_m[0], recipe.z_range_m[1]);
    let at = |yaw_deg: f64| {
        let (s, c) = yaw_deg.to_radians().sin_cos();
        [y1, y2].map(|y| DVec3::new(t.x + c * d - s * y, t.y + s * d + c * y, z))
    };
    let (mut yaw, mut directions) = (yaw0, 1);
    for k in 0..DIRECTIONS {
        let candidate = (yaw0 + GOLDEN_DEG * f64::from(k)) % 360.0;
        if at(candidate)
            .iter()
            .all(|p| world.room.inside(p.x, p.y, margin))
        {
            (yaw, directions) = (candidate, k + 1);
            break;
        }
    }
    let positions = at(yaw);
    let cameras = rig_cameras(recipe.rig, intrinsics, positions, t, baseline_m)?;
    let draw = Draw {
        target: world.target_object,
        scale: 1.0,
        pivot: world.position,
        target_bounds: world.target_bounds,
        target_center: t,
        thesis_positions: positions,
        cameras,
    };
    Ok((
        draw,
        Approach {
            yaw_deg: yaw,
            distance_m: d,
            lateral_m: [y1, y2],
            height_m: z,
            directions,
        },
    ))
}

/// The first pre-render check a camera pair fails, in order: `camera_outside_room`,
/// `camera_in_geometry` (within `margin` of a box of the room, of a support or furniture, or
/// of the target's bounds), `target_centre_hidden` (the ray to the target centre enters
/// another box before the target's bounds: the rendered centre pixel could not be the target).
pub fn rejection(world: &World, cameras: &[Camera; 2], margin: f64) -> Option<Rejection> {
    let positions = cameras.each_ref().map(|c| c.position_world());
    if positions.iter().any(|p| {
        !world.room.inside(p.x, p.y, margin) || p.z < margin || p.z > world.room.height - margin
    }) {
        return Some(Rejection::CameraOutsideRoom);
    }
    let b = world.target_bounds;
    let target_box = Piece::new((b.min + b.max) / 2.0, b.max - b.min, 0.0);
    if positions
        .iter()
        .any(|p| b.near(*p, margin) || world.obstacles.iter().any(|o| o.distance(*p) < margin))
    {
        return Some(Rejection::CameraInGeometry);
    }
    let centre = world.target_center();
    for p in positions {
        let to = centre - p;
        let (len, dir) = (to.length(), to.normalize());
        let reach = target_box.ray_entry(p, dir).unwrap_or(len).min(len);
        if world
            .obstacles
            .iter()
            .any(|o| o.ray_entry(p, dir).is_some_and(|s| s < reach))
        {
            return Some(Rejection::TargetCentreHidden);
        }
    }
    None
}
