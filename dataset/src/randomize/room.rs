//! The room a target stands in: the highest room floor under the target centre, and the height
//! of that room's walls. Point lights and distractors are placed inside it.

use glam::DVec3;
use scenes::{ObjectKind, Scene};

use crate::clearance::Aabb;

/// The room around a target.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Room {
    /// Scene index of the floor object.
    pub floor: usize,
    /// Floor bounds (x, y extent; z = its top).
    pub floor_bounds: Aabb,
    /// Highest point of the room's structure (its walls), or the floor top + 3 m without walls.
    pub top_z: f64,
}

impl Room {
    /// The room whose floor lies under `target`: room objects named `ROOM/floor` whose x-y
    /// extent contains the target and whose top is below it; the highest wins.
    pub fn around(scene: &Scene, target: DVec3) -> Option<Room> {
        let mut best: Option<(usize, Aabb)> = None;
        for (i, o) in scene.objects.iter().enumerate() {
            if o.kind != ObjectKind::Room || !o.name.ends_with("/floor") {
                continue;
            }
            let Some((lo, hi)) = o.world_bounds() else {
                continue;
            };
            let b = Aabb {
                min: lo.as_dvec3(),
                max: hi.as_dvec3(),
            };
            let inside = target.x >= b.min.x
                && target.x <= b.max.x
                && target.y >= b.min.y
                && target.y <= b.max.y;
            if inside && b.max.z <= target.z && best.is_none_or(|(_, old)| b.max.z > old.max.z) {
                best = Some((i, b));
            }
        }
        let (floor, floor_bounds) = best?;
        let prefix = scene.objects[floor].name.trim_end_matches("floor");
        let top_z = scene
            .objects
            .iter()
            .filter(|o| o.kind == ObjectKind::Room && o.name.starts_with(prefix))
            .filter_map(|o| o.world_bounds())
            .map(|(_, hi)| f64::from(hi.z))
            .fold(f64::NEG_INFINITY, f64::max);
        let top_z = if top_z > floor_bounds.max.z + 0.5 {
            top_z
        } else {
            floor_bounds.max.z + 3.0
        };
        Some(Room {
            floor,
            floor_bounds,
            top_z,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thesis_targets_find_their_rooms() {
        let scene = scenes::default_scene().unwrap().scene;
        let monkey = scene.object_index("monkey-035").unwrap();
        let (lo, hi) = scene.objects[monkey].world_bounds().unwrap();
        let centre = ((lo + hi) / 2.0).as_dvec3();
        let room = Room::around(&scene, centre).unwrap();
        assert_eq!(scene.objects[room.floor].name, "room-r1/floor");
        assert_eq!(room.floor_bounds.max.z, 0.0);
        assert!((room.top_z - 2.8).abs() < 1e-6, "{}", room.top_z);
        assert!(Room::around(&scene, DVec3::new(50.0, 0.0, 1.0)).is_none());
    }
}
