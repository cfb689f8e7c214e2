//! What each instance id of a dataset is: its object, its COCO category (one per distinct
//! mesh) and whether it may be a pair's target.
//!
//! The table comes from the prepared scene alone, never from the pairs a process saw, so a
//! shard, the whole run, `merge` and `parallax coco` number the categories alike.

use std::collections::BTreeMap;

use scenes::Scene;
use serde::{Deserialize, Serialize};

/// `supercategory` of a mesh some object of which may be a pair's target.
pub const TARGET: &str = "target";
/// `supercategory` of every other mesh (rooms, pedestals, furniture, distractors).
pub const SCENE: &str = "scene";

/// One COCO category.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Category {
    /// From 1, in name order.
    pub id: u32,
    /// The mesh: `builtin:NAME`, a file path as the scene gives it, or a generated part
    /// (`floor`, `wall`, …).
    pub name: String,
    /// [`TARGET`] or [`SCENE`].
    pub supercategory: String,
}

/// Categories and the object behind every instance id of a dataset.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectTable {
    categories: Vec<Category>,
    /// Per scene object (instance id − 1): its name and category id.
    objects: Vec<(String, u32)>,
}

impl ObjectTable {
    /// The table of a prepared scene whose objects `targets` may be targets.
    pub fn new(scene: &Scene, targets: &[usize]) -> Self {
        let mut meshes: BTreeMap<&str, bool> = BTreeMap::new();
        for (i, object) in scene.objects.iter().enumerate() {
            *meshes.entry(object.mesh_source.as_str()).or_default() |= targets.contains(&i);
        }
        let categories: Vec<Category> = meshes
            .iter()
            .zip(1..)
            .map(|((name, target), id)| Category {
                id,
                name: name.to_string(),
                supercategory: if *target { TARGET } else { SCENE }.into(),
            })
            .collect();
        let id_of: BTreeMap<&str, u32> =
            categories.iter().map(|c| (c.name.as_str(), c.id)).collect();
        // Every object's mesh is a key of `id_of`: the categories were made from them.
        let objects = scene
            .objects
            .iter()
            .map(|o| (o.name.clone(), id_of[o.mesh_source.as_str()]))
            .collect();
        Self {
            categories,
            objects,
        }
    }

    /// The table of the scene `maker` renders.
    pub fn of_maker(maker: &crate::pair::PairMaker) -> Self {
        Self::new(maker.scene(), maker.sampler().targets())
    }

    /// Every category, by id.
    pub fn categories(&self) -> &[Category] {
        &self.categories
    }

    /// Object name and category id of instance id `id` (`None` for 0 and unknown ids).
    pub fn object(&self, id: u16) -> Option<(&str, u32)> {
        let (name, category) = self.objects.get(usize::from(id).checked_sub(1)?)?;
        Some((name.as_str(), *category))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Mat4;
    use scenes::{Lighting, Object, ObjectKind};

    fn object(name: &str, mesh: &str) -> Object {
        Object {
            name: name.into(),
            meshes: Vec::new(),
            transform: Mat4::IDENTITY,
            kind: ObjectKind::Item,
            mesh_source: mesh.into(),
        }
    }

    #[test]
    fn one_category_per_mesh_in_name_order() {
        let scene = Scene {
            objects: vec![
                object("room/floor", "floor"),
                object("monkey-1", "builtin:monkey-head"),
                object("monkey-1/pedestal", "pedestal"),
                object("monkey-2", "builtin:monkey-head"),
                object("chair", "models/chair.glb"),
            ],
            lighting: Lighting::default(),
            background: [0.0; 3],
            intrinsics: scenes::Intrinsics::centred(8, 6, 8.0),
        };
        let table = ObjectTable::new(&scene, &[3]);
        let names: Vec<(u32, &str, &str)> = table
            .categories()
            .iter()
            .map(|c| (c.id, c.name.as_str(), c.supercategory.as_str()))
            .collect();
        assert_eq!(
            names,
            [
                (1, "builtin:monkey-head", TARGET),
                (2, "floor", SCENE),
                (3, "models/chair.glb", SCENE),
                (4, "pedestal", SCENE),
            ]
        );
        assert_eq!(table.object(2), Some(("monkey-1", 1)));
        assert_eq!(table.object(4), Some(("monkey-2", 1)));
        assert_eq!(table.object(5), Some(("chair", 3)));
        assert_eq!(table.object(0), None, "0 is the background");
        assert_eq!(table.object(6), None, "past the scene's objects");
    }
}
