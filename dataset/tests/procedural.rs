//! Procedural rooms (`recipe.procedural`, `docs/procedural.md`) rendered for real at a small
//! size: every target stands inside its room and is seen by both cameras, the cameras stand
//! inside the room clear of every box, the labels carry the documented values, and pairs are
//! byte-reproducible whatever order they are made in.

use std::path::{Path, PathBuf};

use dataset::label::BoxLabel;
use dataset::label::PairLabel;
use dataset::manifest::{AdapterInfo, RenderSettings, RunParams};
use dataset::{MadePair, PairMaker, encode_pair};
use glam::DVec3;
use scenes::SceneDocument;
use scenes::camera::ImageSize;

const W: u32 = 96;
const H: u32 = 72;

fn varied_rooms() -> SceneDocument {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/scenes/varied-rooms.json");
    scenes::load_path(&path).unwrap()
}

fn run_params(doc: &SceneDocument, seed: u64, adapter: AdapterInfo) -> RunParams {
    let size = ImageSize {
        width: W,
        height: H,
    };
    RunParams::png(doc, seed, 64, size, RenderSettings::new(1, true), adapter)
}

fn maker(doc: &SceneDocument, seed: u64) -> (PairMaker, RunParams) {
    let renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    let run = run_params(doc, seed, AdapterInfo::from(renderer.adapter()));
    (
        PairMaker::new(renderer, doc.scene.clone(), &run).unwrap(),
        run,
    )
}

/// Distance from `p` to a labelled box, computed from the label alone.
fn box_distance(b: &BoxLabel, p: DVec3) -> f64 {
    let (s, c) = b.yaw_deg.to_radians().sin_cos();
    let d = p - DVec3::from_array(b.center);
    let local = DVec3::new(c * d.x + s * d.y, -s * d.x + c * d.y, d.z);
    let q = local.abs() - DVec3::from_array(b.size_m) / 2.0;
    q.max(DVec3::ZERO).length()
}

/// An approach for labelling a world drawn without cameras (the tests read its room only).
fn placeholder_approach() -> dataset::Approach {
    dataset::Approach {
        yaw_deg: 0.0,
        distance_m: 1.0,
        lateral_m: [0.0, 1.0],
        height_m: 1.0,
        directions: 1,
    }
}

fn inside_interior(label: &PairLabel, x: f64, y: f64, margin: f64) -> bool {
    let room = &label.procedural.as_ref().unwrap().room;
    room.interior.iter().any(|r| {
        x >= r[0] + margin && x <= r[2] - margin && y >= r[1] + margin && y <= r[3] - margin
    })
}

/// Every check reads the same pairs, made once: one function on purpose, as making the pairs is the
/// slow part.
#[test]
fn targets_stand_in_their_rooms_seen_by_both_cameras_clear_of_every_box() {
    let doc = varied_rooms();
    let proc = doc.recipe.procedural.clone().unwrap();
    let (mut maker, _) = maker(&doc, 4);
    let mut kinds = std::collections::BTreeSet::new();
    let mut meshes = std::collections::BTreeSet::new();
    let mut styles = std::collections::BTreeSet::new();
    let mut shapes = std::collections::BTreeSet::new();
    let mut furnished = 0;
    for index in 0..40u64 {
        let MadePair { label, frames } = maker.make(index).unwrap();
        let p = label.procedural.clone().expect("a procedural label");
        let room = &p.room;
        // Documented values: names from the recipe, numbers within its ranges.
        assert!(proc.styles.contains(&room.style), "{}", room.style);
        assert!(["box", "l_shape", "partition"].contains(&room.shape.as_str()));
        assert!((4.0..=20.0).contains(&room.length_m) && (3.0..=12.0).contains(&room.width_m));
        assert!((2.4..=5.0).contains(&room.height_m));
        assert_eq!(
            room.interior.len(),
            if room.shape == "l_shape" { 2 } else { 1 }
        );
        assert_eq!(room.partition.is_some(), room.shape == "partition");
        let entry = &proc.targets[p.target.entry];
        assert_eq!(p.target.mesh, entry.mesh);
        assert_eq!(label.target.name, entry.mesh);
        assert_eq!(p.target.source, "builtin");
        let (lo, hi) = entry.size_m.support();
        assert!(p.target.size_m >= lo && p.target.size_m <= hi);
        let extent = DVec3::from_array(label.target.extent_m);
        let measured = if p.target.measure == "height" {
            extent.z
        } else {
            // The world bounds of a turned mesh are at least its own largest side in z or
            // in the horizontal diagonal.
            extent.z.max(extent.x.hypot(extent.y))
        };
        assert!(
            measured >= p.target.size_m * 0.999 - 1e-6,
            "{measured} vs {}",
            p.target.size_m
        );
        let height = p.placement.height_m;
        match p.placement.kind.as_str() {
            "floor" => assert_eq!((height, p.placement.support.len()), (0.0, 0)),
            "pedestal" => {
                assert!((0.3..=1.5).contains(&height) && p.placement.support.len() == 1);
                let top = p.placement.support[0].center[2] + p.placement.support[0].size_m[2] / 2.0;
                assert!((top - height).abs() < 1e-9);
            }
            "table" => assert!((0.65..=0.9).contains(&height) && p.placement.support.len() == 5),
            other => panic!("placement {other}"),
        }
        // The target stands on its support, inside the room, below the walls' top.
        let centre = DVec3::from_array(label.target.center_world);
        assert!(
            (centre.z - extent.z / 2.0 - height).abs() < 1e-4,
            "pair {index}"
        );
        for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
            let (x, y) = (
                centre.x + sx * extent.x / 2.0,
                centre.y + sy * extent.y / 2.0,
            );
            assert!(
                inside_interior(&label, x, y, 0.0),
                "pair {index}: target outside the room"
            );
        }
        assert!(centre.z + extent.z / 2.0 < room.height_m);
        // Seen by both cameras: target pixels in each id image, as the label counts them.
        for (k, frame) in frames.iter().enumerate() {
            let id = label.target.id;
            let seen = frame.ids.iter().filter(|&&v| v == id).count() as u64;
            assert_eq!(seen, label.cameras[k].target_pixels);
            assert!(seen >= 20, "pair {index} view {k}: {seen} target pixels");
            assert!(label.cameras[k].visible_fraction >= 0.75);
        }
        // Cameras inside the room, at the recipe's heights, clear of walls and furniture.
        let mut boxes: Vec<BoxLabel> = p.placement.support.clone();
        boxes.extend(room.furniture.iter().flat_map(|f| f.boxes.iter().copied()));
        boxes.extend(room.partition);
        for c in &label.cameras {
            let pos = DVec3::from_array(c.position_world);
            assert!(
                inside_interior(&label, pos.x, pos.y, 0.1),
                "pair {index}: camera outside"
            );
            assert!((0.75..=2.0).contains(&pos.z));
            for b in &boxes {
                assert!(box_distance(b, pos) >= 0.1, "pair {index}: camera in {b:?}");
            }
        }
        // The approach: the thesis rule about the drawn direction.
        let a = p.approach;
        assert!((0.6..=8.6).contains(&a.distance_m) && (0.0..360.0).contains(&a.yaw_deg));
        assert!(((a.lateral_m[0] - a.lateral_m[1]).abs() - 1.0).abs() < 1e-9);
        assert!(a.lateral_m[0].abs() <= 1.85);
        let (s, co) = a.yaw_deg.to_radians().sin_cos();
        // Camera 1 stands at the thesis position for the converged rig; the parallel rig is
        // centred on the thesis positions' midpoint, camera 1's thesis position half a
        // baseline from it along the lateral axis (toward y1).
        let [c1, c2] = [0, 1].map(|k| DVec3::from_array(label.cameras[k].position_world));
        let rig = if label.rig.kind == "parallel" {
            let toward_2 = if a.lateral_m[0] < 0.0 { 1.0 } else { -1.0 };
            let lateral = DVec3::new(-s, co, 0.0);
            (c1 + c2) / 2.0 - lateral * (toward_2 * label.rig.baseline_m / 2.0)
        } else {
            c1
        };
        let expect = centre
            + DVec3::new(
                co * a.distance_m - s * a.lateral_m[0],
                s * a.distance_m + co * a.lateral_m[0],
                0.0,
            );
        assert!(
            (rig.truncate() - expect.truncate()).length() < 1e-9,
            "pair {index}"
        );
        assert!((label.rig.baseline_m - 1.0).abs() < 1e-9);
        kinds.insert(p.placement.kind.clone());
        meshes.insert(p.target.mesh.clone());
        styles.insert(room.style.clone());
        shapes.insert(room.shape.clone());
        furnished += usize::from(!room.furniture.is_empty());
    }
    assert_eq!(kinds.len(), 3, "{kinds:?}");
    // 40 draws from the 11-mesh pool (each checked above to be its pool entry): most appear,
    // and the four held-out library objects never do.
    assert!(meshes.len() >= 7, "{meshes:?}");
    for held_out in ["kettle", "plant-pot", "traffic-cone", "toy-robot"] {
        assert!(
            !meshes.contains(&format!("builtin:{held_out}")),
            "{meshes:?}"
        );
    }
    assert!(styles.len() >= 4, "{styles:?}");
    assert_eq!(shapes.len(), 3, "{shapes:?}");
    assert!(furnished >= 20, "{furnished} of 40 rooms have furniture");
}

#[test]
fn procedural_pairs_are_byte_reproducible_in_any_order() {
    let open = varied_rooms();
    let mut closed = varied_rooms();
    closed.recipe.procedural.as_mut().unwrap().room.ceiling =
        Some(scenes::procedural::recipe::CeilingSpec::default());
    for doc in [open, closed] {
        assert_order_free(&doc);
    }
}

/// Pairs 0–3 made forward and backward give the same bytes; another seed other rooms.
fn assert_order_free(doc: &SceneDocument) {
    let (mut a, run) = maker(doc, 9);
    let (mut b, _) = maker(doc, 9);
    let bytes = |m: &mut PairMaker, i: u64| encode_pair(&m.make(i).unwrap(), &run).unwrap();
    let forward: Vec<_> = (0..4).map(|i| bytes(&mut a, i)).collect();
    let backward: Vec<_> = (0..4).rev().map(|i| bytes(&mut b, i)).collect();
    for i in 0..4 {
        assert_eq!(forward[i], backward[3 - i], "pair {i} depends on the order");
    }
    // Another seed draws other rooms.
    let (mut c, _) = maker(doc, 10);
    let other = c.make(0).unwrap().label.procedural.unwrap().room;
    let first = a.make(0).unwrap().label.procedural.unwrap().room;
    assert_ne!(other, first);
}

#[test]
fn a_scene_with_objects_of_its_own_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let path: PathBuf = dir.path().join("mixed.json");
    std::fs::write(
        &path,
        r#"{"objects": [{"name": "m", "mesh": "builtin:monkey-head"}], "recipe": {"procedural": {}}}"#,
    )
    .unwrap();
    let doc = scenes::load_path(&path).unwrap();
    let renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    let run = run_params(&doc, 1, AdapterInfo::from(renderer.adapter()));
    let err = PairMaker::new(renderer, doc.scene.clone(), &run)
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("recipe.procedural") && err.contains("\"m\""),
        "{err}"
    );
}

/// 500 worlds drawn without rendering: furniture stands inside the room, apart and clear of
/// the target's support; only drawn objects are visible and only they get materials.
#[test]
fn furniture_stands_inside_the_room_apart_and_clear_of_the_target() {
    use dataset::ProceduralRooms;
    let doc = varied_rooms();
    let mut scene = doc.scene.clone();
    let mut rooms = ProceduralRooms::prepare(&doc.recipe, &mut scene, Path::new("."))
        .unwrap()
        .unwrap();
    let mut renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    rooms.upload_textures(3, &mut renderer).unwrap();
    let slots = rooms.slots().clone();
    let footprint = |b: &BoxLabel| {
        let (s, c) = b.yaw_deg.to_radians().sin_cos();
        let (hx, hy) = (b.size_m[0] / 2.0, b.size_m[1] / 2.0);
        let ex = (c * hx).abs() + (s * hy).abs();
        let ey = (s * hx).abs() + (c * hy).abs();
        [
            b.center[0] - ex,
            b.center[1] - ey,
            b.center[0] + ex,
            b.center[1] + ey,
        ]
    };
    let overlap =
        |a: [f64; 4], b: [f64; 4]| a[0] < b[2] && b[0] < a[2] && a[1] < b[3] && b[1] < a[3];
    let mut pieces = 0;
    for i in 0..500u64 {
        let world = rooms
            .draw_world(&scene, &mut dataset::procedural_rng(3, i))
            .unwrap();
        let label = rooms.label(&world, &placeholder_approach());
        let inside = |r: [f64; 4]| {
            label.room.interior.iter().any(|q| {
                r[0] >= q[0] - 1e-9
                    && r[1] >= q[1] - 1e-9
                    && r[2] <= q[2] + 1e-9
                    && r[3] <= q[3] + 1e-9
            })
        };
        let support: Vec<[f64; 4]> = label.placement.support.iter().map(footprint).collect();
        for s in &support {
            // At least wall_clearance_m (0.3 m) inside the walls.
            assert!(
                inside([s[0] - 0.3, s[1] - 0.3, s[2] + 0.3, s[3] + 0.3]),
                "pair {i}: support near a wall"
            );
        }
        let furniture: Vec<Vec<[f64; 4]>> = label
            .room
            .furniture
            .iter()
            .map(|f| f.boxes.iter().map(footprint).collect())
            .collect();
        for (k, f) in furniture.iter().enumerate() {
            for b in f {
                assert!(inside(*b), "pair {i}: furniture outside the room");
                for s in &support {
                    assert!(
                        !overlap(*b, *s),
                        "pair {i}: furniture on the target's support"
                    );
                }
                for other in &furniture[..k] {
                    assert!(
                        other.iter().all(|o| !overlap(*o, *b)),
                        "pair {i}: furniture overlaps"
                    );
                }
            }
        }
        pieces += furniture.len();
        // Visible: floor, walls, supports, furniture boxes and the one target.
        let shown = world.visible[slots.floor..slots.end]
            .iter()
            .filter(|v| **v)
            .count();
        assert_eq!(shown, world.obstacles.len() + 1, "pair {i}");
        assert!(world.materials.iter().all(|m| world.visible[m.object]));
        assert_eq!(world.materials.len(), world.obstacles.len());
        assert!(world.transforms.iter().all(|t| t.is_finite()));
    }
    assert!(pieces > 500, "{pieces} furniture pieces in 500 rooms");
}

/// Rendered pairs of the shipped varied-rooms recipe with a ceiling in half of the rooms: a ceiling
/// closes the room at the walls' top (every pixel of both views hits geometry), hangs its
/// lamps inside the room just under it, and the pair's lights are those lamps without the
/// sun; a room without one keeps the sun.
#[test]
fn a_ceiling_closes_the_room_and_its_lamps_replace_the_sun() {
    use dataset::label::LightLabel;
    let mut doc = varied_rooms();
    let room = &mut doc.recipe.procedural.as_mut().unwrap().room;
    room.ceiling = Some(scenes::procedural::recipe::CeilingSpec::default());
    // A sky all around: open rooms are lit by it, closed ones not.
    let sky = scenes::environment::procedural_sky(&Default::default(), 32);
    doc.scene.lighting.environment = Some(scenes::Environment {
        map: std::sync::Arc::new(sky),
        intensity: 1.0,
        rotation_deg: 0.0,
    });
    let (mut maker, _) = maker(&doc, 12);
    let (mut closed, mut open) = (0, 0);
    for index in 0..24u64 {
        let MadePair { label, frames } = maker.make(index).unwrap();
        let room = label.procedural.clone().unwrap().room;
        let suns = label
            .lighting
            .lights
            .iter()
            .filter(|l| matches!(l, LightLabel::Sun { .. }))
            .count();
        let spots: Vec<[f32; 3]> = label
            .lighting
            .lights
            .iter()
            .filter_map(|l| match l {
                LightLabel::Spot {
                    position,
                    direction,
                    ..
                } => {
                    assert_eq!(*direction, [0.0, 0.0, -1.0]);
                    Some(*position)
                }
                _ => None,
            })
            .collect();
        match (room.ceiling, &room.ceiling_detail) {
            (Some(true), Some(c)) => {
                closed += 1;
                assert_eq!(suns, 0, "pair {index}: a sun under a ceiling");
                assert!(
                    label.lighting.environment.is_none(),
                    "pair {index}: sky indoors"
                );
                let (lo, hi) = (
                    DVec3::from_array(c.slab.center) - DVec3::from_array(c.slab.size_m) / 2.0,
                    DVec3::from_array(c.slab.center) + DVec3::from_array(c.slab.size_m) / 2.0,
                );
                assert!((lo.z - room.height_m).abs() < 1e-9, "pair {index}");
                for r in &room.interior {
                    assert!(lo.x < r[0] && lo.y < r[1] && hi.x > r[2] && hi.y > r[3]);
                }
                assert!((1..=4).contains(&c.lamps.len()), "{} lamps", c.lamps.len());
                assert_eq!(spots.len(), c.lamps.len());
                for (lamp, spot) in c.lamps.iter().zip(&spots) {
                    let [x, y, z] = lamp.position;
                    assert!(
                        inside_interior(&label, x, y, 0.0),
                        "pair {index}: lamp outside"
                    );
                    assert!((z - (room.height_m - 0.1)).abs() < 1e-9);
                    assert_eq!(*spot, DVec3::from_array(lamp.position).as_vec3().to_array());
                    assert!((8.0..=30.0).contains(&lamp.intensity));
                }
                for (k, frame) in frames.iter().enumerate() {
                    assert!(
                        frame.ids.iter().all(|&id| id != 0),
                        "pair {index} view {k}: the closed room shows background"
                    );
                    let cam = DVec3::from_array(label.cameras[k].position_world);
                    assert!(box_distance(&c.slab, cam) >= 0.1);
                }
            }
            (Some(false), None) => {
                open += 1;
                assert_eq!(suns, 1, "pair {index}: no sun in an open room");
                assert!(label.lighting.environment.is_some(), "pair {index}: no sky");
                assert!(spots.is_empty());
            }
            other => panic!("pair {index}: ceiling label {other:?}"),
        }
    }
    assert!(
        closed >= 6 && open >= 6,
        "{closed} closed, {open} open rooms"
    );
}

/// The ceiling is drawn after everything else: a recipe with ceilings draws the same room,
/// target, placement, furniture and materials as one without, plus the ceiling; and a
/// recipe without `room.ceiling` writes no ceiling fields at all.
#[test]
fn ceilings_are_drawn_last_and_absent_ones_leave_no_trace() {
    use dataset::ProceduralRooms;
    let doc = varied_rooms();
    let prepared = |probability: Option<f64>| {
        let mut recipe = doc.recipe.clone();
        let room = &mut recipe.procedural.as_mut().unwrap().room;
        room.ceiling = probability.map(|p| scenes::procedural::recipe::CeilingSpec {
            probability: p,
            ..Default::default()
        });
        let mut scene = doc.scene.clone();
        let mut rooms = ProceduralRooms::prepare(&recipe, &mut scene, Path::new("."))
            .unwrap()
            .unwrap();
        let mut renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
        rooms.upload_textures(5, &mut renderer).unwrap();
        (rooms, scene)
    };
    let (without, scene_a) = prepared(None);
    let (always, scene_b) = prepared(Some(1.0));
    let (never, _) = prepared(Some(0.0));
    assert_eq!(scene_b.objects.len(), scene_a.objects.len() + 1);
    let approach = placeholder_approach();
    for i in 0..100u64 {
        let rng = || dataset::procedural_rng(5, i);
        let a = without.draw_world(&scene_a, &mut rng()).unwrap();
        let b = always.draw_world(&scene_b, &mut rng()).unwrap();
        let n = never.draw_world(&scene_b, &mut rng()).unwrap();
        assert_eq!((a.plan, a.position, a.mesh), (b.plan, b.position, b.mesh));
        assert_eq!(a.furniture, b.furniture);
        // Equal but for the texture handles (each world's bank lives in its own renderer).
        let look = |m: &renderer::MaterialOverride| {
            let texture = std::mem::discriminant(&m.texture);
            (
                m.object,
                m.base_color,
                m.metallic,
                m.roughness,
                m.uv_scale,
                texture,
            )
        };
        let (ma, mb): (Vec<_>, Vec<_>) = (
            a.materials.iter().map(look).collect(),
            b.materials.iter().map(look).collect(),
        );
        assert_eq!(mb[..ma.len()], ma[..], "pair {i}");
        assert_eq!(b.transforms[..a.transforms.len()], a.transforms[..]);
        assert!(a.ceiling.is_none() && n.ceiling.is_none() && b.ceiling.is_some());
        let label =
            |v: &ProceduralRooms, w| serde_json::to_value(v.label(w, &approach).room).unwrap();
        let (la, lb, ln) = (label(&without, &a), label(&always, &b), label(&never, &n));
        assert!(la.get("ceiling").is_none() && la.get("ceiling_detail").is_none());
        assert_eq!(lb["ceiling"], serde_json::json!(true));
        assert_eq!(ln["ceiling"], serde_json::json!(false));
        assert!(ln.get("ceiling_detail").is_none());
    }
}

/// `recipe.procedural.photos` with `probability: 1` on the walls and the floor: every pair's
/// walls and floor show a photo of the pool (the label names it and its repeat), no other
/// surface does, the pixels of the walls are the photos' colours, the pairs stay
/// byte-reproducible, and a photo that does not decode is refused naming it.
#[test]
fn photos_cover_the_listed_surfaces_and_the_label_names_them() {
    use scenes::procedural::recipe::{PhotoSurface, PhotoTextures};
    let dir = tempfile::tempdir().unwrap();
    let photos = dir.path().join("photos");
    std::fs::create_dir(&photos).unwrap();
    // Two flat photos of colours no style paints: pure red and pure blue.
    for (name, rgb) in [("red.png", [255, 0, 0]), ("blue.png", [0, 0, 255])] {
        image::RgbImage::from_pixel(32, 32, image::Rgb(rgb))
            .save(photos.join(name))
            .unwrap();
    }
    std::fs::write(photos.join("notes.txt"), "not an image").unwrap();
    let mut doc = varied_rooms();
    let proc = doc.recipe.procedural.as_mut().unwrap();
    proc.photos = Some(PhotoTextures {
        textures: format!("{}/*", photos.display()),
        probability: 1.0,
        surfaces: vec![PhotoSurface::Walls, PhotoSurface::Floor],
        ..PhotoTextures::default()
    });
    let (mut maker, _) = maker(&doc, 4);
    let mut seen = std::collections::BTreeSet::new();
    for index in 0..6u64 {
        let pair = maker.make(index).unwrap();
        let room = pair.label.procedural.unwrap().room;
        let surfaces: Vec<&str> = room.photos.iter().map(|p| p.surface.as_str()).collect();
        assert_eq!(surfaces, ["walls", "floor"], "pair {index}");
        for p in &room.photos {
            assert!(["blue.png", "red.png"].contains(&p.image.as_str()), "{p:?}");
            assert!((1.0..=3.0).contains(&p.tile_m), "{p:?}");
            // Where the repeats start: a UV offset of less than one repeat.
            assert!(p.offset.iter().all(|o| (0.0..1.0).contains(o)), "{p:?}");
            seen.insert(p.image.clone());
        }
        assert_eq!(
            (room.walls_texture.as_str(), room.floor_texture.as_str()),
            ("image", "image")
        );
        // The walls and floor fill much of every view: many pixels are the photos' colour
        // (lit, and with the lights' own reflection, so one channel dominates: red or blue at
        // least 2.5 times each other channel; no style paints such a colour).
        let rgb = &pair.frames[1].rgb;
        let dominant = |a: u8, b: u8, c: u8| a > 60 && f32::from(a) > 2.5 * f32::from(b.max(c));
        let photo_pixels = rgb
            .chunks_exact(3)
            .filter(|p| dominant(p[0], p[1], p[2]) || dominant(p[2], p[0], p[1]))
            .count();
        let pixels = rgb.len() / 3;
        assert!(
            photo_pixels * 10 > pixels,
            "pair {index}: {photo_pixels} of {pixels} pixels show a photo"
        );
    }
    assert_eq!(seen.len(), 2, "both photos drawn in six pairs");
    assert_order_free(&doc);

    std::fs::write(photos.join("broken.png"), b"not a png").unwrap();
    let renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    let run = run_params(&doc, 4, AdapterInfo::from(renderer.adapter()));
    let err = PairMaker::new(renderer, doc.scene.clone(), &run)
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("broken.png"), "{err}");
}

/// `photos.rotation_deg` turns each photo by a drawn angle, labelled per surface and drawn
/// after the surface's offset: the walls keep the photo, repeat and offset they drew without
/// it. Without the key no turn is drawn or labelled.
#[test]
fn photo_rotation_is_drawn_after_the_offset_and_labelled() {
    use scenes::Distribution;
    use scenes::procedural::recipe::{PhotoSurface, PhotoTextures};
    let dir = tempfile::tempdir().unwrap();
    for (name, rgb) in [("red.png", [255, 0, 0]), ("blue.png", [0, 0, 255])] {
        image::RgbImage::from_pixel(16, 16, image::Rgb(rgb))
            .save(dir.path().join(name))
            .unwrap();
    }
    let with_rotation = |rotation: Option<Distribution>| {
        let mut doc = varied_rooms();
        doc.recipe.procedural.as_mut().unwrap().photos = Some(PhotoTextures {
            textures: format!("{}/*.png", dir.path().display()),
            probability: 1.0,
            surfaces: vec![PhotoSurface::Walls, PhotoSurface::Floor],
            rotation_deg: rotation,
            ..PhotoTextures::default()
        });
        let (mut maker, _) = maker(&doc, 2);
        (0..4u64)
            .map(|i| maker.make(i).unwrap().label.procedural.unwrap().room.photos)
            .collect::<Vec<_>>()
    };
    let upright = with_rotation(None);
    let turned = with_rotation(Some(Distribution::Uniform {
        min: -40.0,
        max: 40.0,
    }));
    let mut angles = Vec::new();
    for (up, tu) in upright.iter().zip(&turned) {
        assert!(up.iter().all(|p| p.rotation_deg.is_none()), "{up:?}");
        let (a, b) = (&up[0], &tu[0]);
        assert_eq!(
            (&a.surface, &a.image, a.tile_m, a.offset),
            (&b.surface, &b.image, b.tile_m, b.offset)
        );
        for p in tu {
            let r = p.rotation_deg.unwrap_or(f64::NAN);
            assert!((-40.0..=40.0).contains(&r), "{p:?}");
            angles.push(r);
        }
    }
    // Eight draws of a ±40° uniform spread out.
    let spread = angles.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - angles.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(spread > 20.0, "{angles:?}");
    let label = serde_json::to_value(&upright[0][0]).unwrap();
    assert!(label.get("rotation_deg").is_none(), "{label}");
}
