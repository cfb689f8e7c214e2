//! Rendered pairs of the built-in thesis rooms: labels agree with the written images and read
//! back as the trainer's summary of them.

use std::path::Path;

use dataset::ImageFormat;
use dataset::Shard;
use dataset::generate;
use dataset::label::PairLabel;
use dataset::manifest::{AdapterInfo, Manifest, RenderSettings, RunParams, SceneInfo};
use dataset::reader::{self, CameraSummary, PairSummary, RigSummary, TargetSummary};
use glam::{DMat3, DVec3};
use scenes::camera::ImageSize;
use scenes::recipe::{Recipe, RigKind};

fn run_params(recipe: Recipe, pairs: u64, adapter: AdapterInfo, text: &str) -> RunParams {
    RunParams {
        parallax_version: "test".into(),
        scene: SceneInfo {
            source: "builtin:thesis-rooms".into(),
            sha256: dataset::sha256_hex(text.as_bytes()),
            text: text.into(),
        },
        seed: 11,
        pairs,
        image_size: ImageSize {
            width: 96,
            height: 72,
        },
        image_format: ImageFormat::Png,
        jpeg_quality: 95,
        side_by_side: true,
        render: RenderSettings {
            msaa: 1,
            shadows: true,
            shadow_map_size: 512,
        },
        recipe,
        adapter,
        coco: false,
    }
}

/// Generate `pairs` pairs of the default scene with `recipe` into `dir`.
fn make(dir: &Path, recipe: Recipe, pairs: u64) -> (Vec<PairLabel>, Manifest) {
    let doc = scenes::default_scene().unwrap();
    let renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    let run = run_params(
        recipe,
        pairs,
        AdapterInfo::from(renderer.adapter()),
        &doc.text,
    );
    generate(
        doc.scene,
        &run,
        Shard::WHOLE,
        dir,
        false,
        vec![renderer],
        &|_| {},
    )
    .unwrap();
    let manifest: Manifest =
        serde_json::from_slice(&std::fs::read(dir.join("manifest.json")).unwrap()).unwrap();
    let labels = (0..pairs)
        .map(|i| {
            serde_json::from_slice(&std::fs::read(dir.join(format!("labels/{i:06}.json"))).unwrap())
                .unwrap()
        })
        .collect();
    (labels, manifest)
}

fn ids(path: &Path) -> (u32, Vec<u16>) {
    let img = image::open(path).unwrap().into_luma16();
    (img.width(), img.into_raw())
}

fn depth(path: &Path) -> Vec<f32> {
    use exr::prelude::*;
    let image = read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap();
    let channel = &image.layer_data.channel_data.list[0];
    assert_eq!(channel.name, Text::from("Z"));
    channel.sample_data.values_as_f32().collect()
}

fn mat(m: [[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols_array_2d(&m).transpose()
}

#[test]
fn converged_labels_match_masks_geometry_and_distance() {
    let dir = tempfile::tempdir().unwrap();
    let (labels, manifest) = make(dir.path(), Recipe::default(), 8);
    let scene = scenes::default_scene().unwrap().scene;
    assert_eq!(manifest.pairs_written, 8);
    assert_eq!(
        manifest.files.len(),
        8 * 8 + 1,
        "6 view files + side-by-side + label per pair, and the index"
    );
    for label in &labels {
        assert_eq!(label.schema, "parallax.pair/1");
        assert!(
            (label.distance_m - label.cameras[1].distance_m).abs() < 1e-12,
            "distance is camera 2's"
        );
        assert!((label.rig.baseline_m - 1.0).abs() < 1e-9);
        let target = DVec3::from_array(label.target.center_world);
        for cam in &label.cameras {
            // distance_m = |target_in_cam|, and target_in_cam = R·target + t.
            let in_cam = DVec3::from_array(cam.target_in_cam);
            assert!((in_cam.length() - cam.distance_m).abs() < 1e-9);
            let r = mat(cam.r_world_to_cam);
            let t = DVec3::from_array(cam.t_world_to_cam);
            assert!((r * target + t - in_cam).length() < 1e-9);
            assert!(
                (DVec3::from_array(cam.target_offset_world)
                    - (target - DVec3::from_array(cam.position_world)))
                .length()
                    < 1e-9
            );
            // The target centre projected with K, R, t lands on a target pixel of the written ids.
            let k = mat(cam.k);
            let p = k * in_cam;
            let (u, v) = ((p.x / p.z).round() as usize, (p.y / p.z).round() as usize);
            let (width, id_pixels) = ids(&dir.path().join(&cam.ids));
            assert_eq!(
                id_pixels[v * width as usize + u],
                label.target.id,
                "pair {} centre pixel",
                label.index
            );
            assert_eq!(
                scene.objects[label.target.id as usize - 1].name,
                label.target.name
            );
            let visible = id_pixels.iter().filter(|&&i| i == label.target.id).count() as u64;
            assert_eq!(visible, cam.target_pixels);
            assert!(cam.visible_fraction >= 0.75 && cam.visible_fraction <= 1.0 + 1e-12);
            // No camera inside or touching any object's bounding box (independent of clearance.rs).
            let pos = DVec3::from_array(cam.position_world);
            for object in &scene.objects {
                let (lo, hi) = object.world_bounds().unwrap();
                let inside =
                    pos.cmpge(lo.as_dvec3() - 0.05).all() && pos.cmple(hi.as_dvec3() + 0.05).all();
                assert!(
                    !inside,
                    "pair {}: camera {pos} inside {}",
                    label.index, object.name
                );
            }
            // Depth at the centre pixel is a point of the target's box: within its size of the centre.
            let z = depth(&dir.path().join(&cam.depth))[v * width as usize + u];
            assert!(
                (f64::from(z) - in_cam.z).abs() < label.target.size_m,
                "z {z} vs {}",
                in_cam.z
            );
        }
    }
    // Targets cycle through the six objects of the thesis rooms.
    let names: Vec<&str> = labels.iter().map(|l| l.target.name.as_str()).collect();
    assert_eq!(names[0], names[6]);
    assert_ne!(names[0], names[1]);
}

#[test]
fn parallel_rig_disparity_is_f_b_over_z_and_matches_the_other_view() {
    let dir = tempfile::tempdir().unwrap();
    let recipe = Recipe {
        rig: RigKind::Parallel,
        ..Recipe::default()
    };
    let (labels, _) = make(dir.path(), recipe, 3);
    for label in &labels {
        assert_eq!(label.rig.kind, "parallel");
        assert!(mat(label.rig.r_2_from_1).abs_diff_eq(DMat3::IDENTITY, 1e-12));
        let baseline = label.rig.baseline_m;
        assert!(
            (DVec3::from_array(label.rig.t_2_from_1) - DVec3::new(-baseline, 0.0, 0.0)).length()
                < 1e-9
        );
        let cam = &label.cameras[0];
        let (fx, cx, fy, cy) = (cam.k[0][0], cam.k[0][2], cam.k[1][1], cam.k[1][2]);
        let (width, ids1) = ids(&dir.path().join(&cam.ids));
        let (_, ids2) = ids(&dir.path().join(&label.cameras[1].ids));
        let z1 = depth(&dir.path().join(&cam.depth));
        let kitti = ids(&dir.path().join(cam.disparity.as_ref().unwrap())).1;
        let pfm = std::fs::read(dir.path().join(cam.disparity_pfm.as_ref().unwrap())).unwrap();
        let header = format!("Pf\n{width} 72\n-1.0\n");
        assert!(pfm.starts_with(header.as_bytes()));
        let floats: Vec<f32> = pfm[header.len()..]
            .chunks(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        let w = width as usize;
        let (mut target_pixels, mut matched) = (0, 0);
        for (i, &id) in ids1.iter().enumerate() {
            if id != label.target.id {
                continue;
            }
            target_pixels += 1;
            let (u, v) = ((i % w) as f64, (i / w) as f64);
            let z = f64::from(z1[i]);
            let d = fx * baseline / z;
            assert!(
                (f64::from(kitti[i]) / 256.0 - d).abs() <= 0.5 / 256.0 + 1e-9,
                "KITTI {} vs {d}",
                kitti[i]
            );
            let pfm_d = floats[(71 - i / w) * w + i % w];
            assert!((f64::from(pfm_d) - d).abs() < 1e-4 * d);
            // Back-project with camera 1, move to camera 2 with the label's pose: u2 = u1 − d.
            let p1 = DVec3::new((u - cx) / fx * z, (v - cy) / fy * z, z);
            let p2 = mat(label.rig.r_2_from_1) * p1 + DVec3::from_array(label.rig.t_2_from_1);
            let (u2, v2) = (fx * p2.x / p2.z + cx, fy * p2.y / p2.z + cy);
            assert!((u2 - (u - d)).abs() < 1e-6 && (v2 - v).abs() < 1e-6);
            let u2r = u2.round();
            if u2r >= 0.0 && (u2r as usize) < w && ids2[i / w * w + u2r as usize] == label.target.id
            {
                matched += 1;
            }
        }
        assert!(target_pixels >= 20);
        assert!(
            matched as f64 >= 0.8 * target_pixels as f64,
            "{matched} of {target_pixels} target pixels correspond"
        );
    }
}

#[test]
fn rerun_gives_identical_bytes() {
    let (a, b) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let (_, ma) = make(a.path(), Recipe::default(), 3);
    let (_, mb) = make(b.path(), Recipe::default(), 3);
    assert_eq!(ma, mb);
    for path in ma
        .files
        .keys()
        .chain(std::iter::once(&"manifest.json".to_string()))
    {
        assert_eq!(
            std::fs::read(a.path().join(path)).unwrap(),
            std::fs::read(b.path().join(path)).unwrap(),
            "{path}"
        );
    }
}

#[test]
fn scaled_targets_are_rendered_at_the_labelled_size() {
    use scenes::recipe::ScaleVariation;
    let dir = tempfile::tempdir().unwrap();
    let recipe = Recipe {
        target_scale: ScaleVariation::Choice(vec![1.6]),
        ..Recipe::default()
    };
    let (labels, _) = make(dir.path(), recipe, 6);
    let scene = scenes::default_scene().unwrap().scene;
    for label in &labels {
        assert_eq!(label.target.scale, 1.6);
        let (lo, hi) = scene.objects[label.target.id as usize - 1]
            .world_bounds()
            .unwrap();
        let unscaled = (hi - lo).max_element() as f64;
        assert!((label.target.size_m - 1.6 * unscaled).abs() < 1e-5);
        // Scaled about the bottom centre: the bottom stays on the pedestal.
        let c = label.target.center_world;
        assert!((c[2] - label.target.extent_m[2] / 2.0 - f64::from(lo.z)).abs() < 1e-5);
        for cam in &label.cameras {
            let k = mat(cam.k);
            let p = k * DVec3::from_array(cam.target_in_cam);
            let (u, v) = ((p.x / p.z).round() as usize, (p.y / p.z).round() as usize);
            let (width, id_pixels) = ids(&dir.path().join(&cam.ids));
            assert_eq!(id_pixels[v * width as usize + u], label.target.id);
        }
    }
}

/// What the trainer's reader should see of a written label: every field the two types share.
fn summary_of(label: &PairLabel) -> PairSummary {
    let json = |v: &[[f64; 3]; 3]| serde_json::to_value(v).unwrap();
    let camera = |c: &dataset::label::CameraLabel| CameraSummary {
        image: c.image.clone(),
        image_size: c.image_size,
        k: json(&c.k),
        r_world_to_cam: json(&c.r_world_to_cam),
        t_world_to_cam: c.t_world_to_cam,
        position_world: c.position_world,
        target_in_cam: c.target_in_cam,
        target_offset_world: c.target_offset_world,
        distance_m: c.distance_m,
    };
    PairSummary {
        schema: label.schema.clone(),
        index: label.index,
        seed: label.seed,
        target: TargetSummary {
            name: label.target.name.clone(),
            center_world: label.target.center_world,
            size_m: serde_json::to_value(label.target.size_m).unwrap(),
        },
        cameras: [camera(&label.cameras[0]), camera(&label.cameras[1])],
        distance_m: label.distance_m,
        rig: Some(RigSummary {
            kind: label.rig.kind.clone(),
            baseline_m: Some(label.rig.baseline_m),
        }),
    }
}

#[test]
fn generated_labels_read_back_as_the_trainers_summary() {
    for rig in [RigKind::Converged, RigKind::Parallel] {
        let dir = tempfile::tempdir().unwrap();
        let recipe = Recipe {
            rig,
            ..Recipe::default()
        };
        let (labels, _) = make(dir.path(), recipe, 3);
        let entries = reader::list_pairs(dir.path()).unwrap();
        assert_eq!(entries.len(), labels.len());
        for (label, entry) in labels.iter().zip(&entries) {
            assert_eq!(label.schema, dataset::label::PAIR_SCHEMA);
            assert_eq!(entry.load_label().unwrap(), summary_of(label), "{rig:?}");
            // The index line the reader lists agrees with the label too.
            assert_eq!(entry.index, label.index);
            assert_eq!(entry.distance_m, label.distance_m);
            assert_eq!(entry.target, label.target.name);
            assert_eq!(
                entry.images,
                [0, 1].map(|i| dir.path().join(&label.cameras[i].image))
            );
            assert_eq!(
                entry.label,
                dir.path().join(format!("labels/{:06}.json", label.index))
            );
        }
    }
}
