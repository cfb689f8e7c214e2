//! The built-in default scene (thesis Figure 4.1) holds the thesis camera ranges.

mod common;

use common::object;
use glam::Vec3;
use scenes::{Light, ObjectKind, default_scene};

const TARGETS: [(&str, f32); 6] = [
    ("monkey-020", 0.20),
    ("monkey-035", 0.35),
    ("monkey-050", 0.50),
    ("monkey-065", 0.65),
    ("monkey-080", 0.80),
    ("vase", 0.70),
];

fn overlaps(a: (Vec3, Vec3), b: (Vec3, Vec3)) -> bool {
    a.0.cmplt(b.1).all() && b.0.cmplt(a.1).all()
}

/// The thesis's camera range for a target at (tx, ty): X from 0.6 to 8.6 m back toward x = 0.
fn camera_box(t: Vec3) -> (Vec3, Vec3) {
    let (x0, x1) = if t.x > 0.0 {
        (t.x - 8.6, t.x - 0.6)
    } else {
        (t.x + 0.6, t.x + 8.6)
    };
    (
        Vec3::new(x0, t.y - 1.85, 0.75),
        Vec3::new(x1, t.y + 1.85, 2.0),
    )
}

#[test]
fn default_scene_has_six_targets_on_pedestals_and_one_sun() {
    let doc = default_scene().unwrap();
    assert_eq!(doc.source_name, "builtin:thesis-rooms");
    assert!(doc.path.is_none());
    let scene = &doc.scene;
    let suns = scene
        .lighting
        .lights
        .iter()
        .filter(|l| matches!(l, Light::Sun { .. }))
        .count();
    assert_eq!(suns, 1);
    let tris: usize = scene
        .objects
        .iter()
        .flat_map(|o| &o.meshes)
        .map(|m| m.indices.len() / 3)
        .sum();
    assert!(tris < 40_000, "{tris} triangles");
    let mut sides = [0, 0];
    for (name, size) in TARGETS {
        let target = object(&scene.objects, name);
        assert_eq!(target.kind, ObjectKind::Item);
        let centre = target.transform.transform_point3(Vec3::ZERO);
        assert!((centre.x.abs() - 9.0).abs() < 1e-6, "{name} at {centre}");
        assert!((1.2..=1.4).contains(&centre.z));
        sides[(centre.x < 0.0) as usize] += 1;
        let (lo, hi) = target.world_bounds().unwrap();
        // Facing the cameras (toward x = 0): the monkey's width lies along y; vase height = size.
        let measured = if name == "vase" {
            hi.z - lo.z
        } else {
            hi.y - lo.y
        };
        assert!((measured - size).abs() < 1e-3, "{name}: {measured} m");
        let facing = target.transform.transform_vector3(-Vec3::Y).normalize();
        assert!(
            facing.x * centre.x.signum() < -0.99,
            "{name} faces {facing}"
        );
        let (plo, phi) = object(&scene.objects, &format!("{name}/pedestal"))
            .world_bounds()
            .unwrap();
        assert!(
            plo.z.abs() < 1e-6 && (phi.z - lo.z).abs() < 1e-4,
            "{name} stands on its pedestal"
        );
    }
    assert_eq!(sides, [3, 3], "three rooms on each side of x = 0");
}

#[test]
fn every_camera_range_lies_inside_its_room_clear_of_walls_and_pedestals() {
    let scene = default_scene().unwrap().scene;
    for (name, _) in TARGETS {
        let t = object(&scene.objects, name)
            .transform
            .transform_point3(Vec3::ZERO);
        let (lo, hi) = camera_box(t);
        let grown = (lo - Vec3::splat(0.1), hi + Vec3::splat(0.1));
        for o in &scene.objects {
            let b = o.world_bounds().unwrap();
            assert!(
                !overlaps(grown, b),
                "{name}: camera range (+0.1 m) {grown:?} touches {} {b:?}",
                o.name
            );
        }
        // Inside its room: above that room's floor, and walls surround it on all four sides.
        let floor = scene
            .objects
            .iter()
            .filter(|o| o.name.ends_with("/floor"))
            .map(|o| (o, o.world_bounds().unwrap()))
            .find(|(_, (flo, fhi))| flo.x <= t.x && t.x <= fhi.x && flo.y <= t.y && t.y <= fhi.y)
            .expect("a floor under the target");
        let (flo, fhi) = floor.1;
        assert!(
            flo.x <= lo.x && hi.x <= fhi.x && flo.y <= lo.y && hi.y <= fhi.y,
            "{name} over {}",
            floor.0.name
        );
        let room = floor.0.name.trim_end_matches("/floor");
        let walls: Vec<_> = scene
            .objects
            .iter()
            .filter(|o| o.kind == ObjectKind::Room && o.name.starts_with(&format!("{room}/wall")))
            .map(|o| o.world_bounds().unwrap())
            .collect();
        assert_eq!(walls.len(), 4, "{room}");
        let centre = (lo + hi) / 2.0;
        let blocked = |dir: Vec3| {
            walls.iter().any(|(wlo, whi)| {
                // A wall ahead in `dir` that spans the camera box across and in height.
                let ahead = if dir.x > 0.0 {
                    wlo.x >= hi.x
                } else if dir.x < 0.0 {
                    whi.x <= lo.x
                } else if dir.y > 0.0 {
                    wlo.y >= hi.y
                } else {
                    whi.y <= lo.y
                };
                let spans = if dir.x != 0.0 {
                    wlo.y <= lo.y && whi.y >= hi.y
                } else {
                    wlo.x <= lo.x && whi.x >= hi.x
                };
                ahead && spans && wlo.z <= lo.z && whi.z >= hi.z + 0.5 && (centre.z > 0.0)
            })
        };
        for dir in [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y] {
            assert!(blocked(dir), "{name}: room {room} has no wall toward {dir}");
        }
    }
}

#[test]
fn rooms_have_their_own_colours() {
    let scene = default_scene().unwrap().scene;
    let colours: Vec<([f32; 4], [f32; 4])> = scene
        .objects
        .iter()
        .filter(|o| o.name.ends_with("/floor"))
        .map(|o| {
            let room = o.name.trim_end_matches("/floor");
            let wall = object(&scene.objects, &format!("{room}/wall-north"));
            (
                o.meshes[0].material.base_color,
                wall.meshes[0].material.base_color,
            )
        })
        .collect();
    assert_eq!(colours.len(), 6);
    for i in 0..6 {
        for j in i + 1..6 {
            assert_ne!(colours[i].0, colours[j].0, "floors {i} and {j}");
            assert_ne!(colours[i].1, colours[j].1, "walls {i} and {j}");
        }
    }
}
