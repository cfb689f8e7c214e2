//! Sampling only (no rendering) on the built-in thesis rooms: 1 000 pairs follow the thesis's
//! ranges exactly and the clearance test keeps cameras out of walls, pedestals and targets.

use dataset::Obstacles;
use dataset::{Sampler, sample_rng};
use glam::DVec3;
use scenes::recipe::Recipe;

#[test]
fn thousand_thesis_room_pairs_stay_in_range_with_a_one_metre_baseline() {
    let doc = scenes::default_scene().unwrap();
    let scene = &doc.scene;
    let recipe = Recipe::default();
    let sampler = Sampler::new(scene, &recipe, scene.intrinsics).unwrap();
    let names: Vec<&str> = sampler
        .targets()
        .iter()
        .map(|&i| scene.objects[i].name.as_str())
        .collect();
    assert_eq!(
        names,
        [
            "monkey-020",
            "monkey-035",
            "monkey-050",
            "monkey-065",
            "monkey-080",
            "vase"
        ]
    );
    let obstacles = Obstacles::new(scene);
    let (mut clear, mut total) = (0, 0);
    for index in 0..1000u64 {
        let mut rng = sample_rng(42, index);
        let slot = sampler.pair_target(index, &mut rng);
        assert_eq!(slot, (index % 6) as usize);
        let draw = sampler.draw(slot, &mut rng).unwrap();
        let t = draw.target_center;
        let (lo, hi) = scene.objects[draw.target].world_bounds().unwrap();
        assert!(
            (t - (lo.as_dvec3() + hi.as_dvec3()) / 2.0).length() < 1e-12,
            "target centre = bounding-box centre"
        );
        let [c1, c2] = draw.cameras.map(|c| c.position_world());
        for p in [c1, c2] {
            let (x0, x1) = if t.x > 0.0 {
                (t.x - 8.6, t.x - 0.6)
            } else {
                (t.x + 0.6, t.x + 8.6)
            };
            assert!(
                p.x >= x0 - 1e-9 && p.x <= x1 + 1e-9,
                "x = {} outside [{x0}, {x1}]",
                p.x
            );
            assert!((p.y - t.y).abs() <= 1.85 + 1e-9, "y = {}", p.y);
            assert!(p.z >= 0.75 && p.z <= 2.0, "z = {}", p.z);
        }
        assert!(((c2 - c1).length() - 1.0).abs() < 1e-9);
        assert!(
            (c2 - c1 - DVec3::new(0.0, c2.y - c1.y, 0.0)).length() < 1e-12,
            "baseline along world y"
        );
        total += 1;
        let margin = recipe.validity.camera_margin_m;
        let ok = [c1, c2]
            .iter()
            .all(|&p| obstacles.check(p, margin, None).is_ok());
        if ok {
            clear += 1;
            // Independent check: clear cameras are outside every object's box (walls included).
            for p in [c1, c2] {
                for o in &scene.objects {
                    let (lo, hi) = o.world_bounds().unwrap();
                    assert!(
                        !(p.cmpge(lo.as_dvec3()).all() && p.cmple(hi.as_dvec3()).all()),
                        "{p} inside {}",
                        o.name
                    );
                }
            }
        }
    }
    // The thesis rooms hold the thesis ranges: almost every draw is clear of geometry.
    assert!(
        clear as f64 > 0.95 * total as f64,
        "{clear} of {total} draws clear"
    );
}

#[test]
fn a_camera_pushed_into_a_wall_or_pedestal_is_caught() {
    let doc = scenes::default_scene().unwrap();
    let obstacles = Obstacles::new(&doc.scene);
    // Room r1 spans y −2..2 with walls 3 cm thick at y = ±2; monkey-035 stands at (9, 0).
    assert!(
        obstacles
            .check(DVec3::new(5.0, 0.0, 1.5), 0.1, None)
            .is_ok()
    );
    assert!(
        obstacles
            .check(DVec3::new(5.0, 1.985, 1.5), 0.0, None)
            .is_err(),
        "inside the wall"
    );
    assert!(
        obstacles
            .check(DVec3::new(5.0, 1.93, 1.5), 0.1, None)
            .is_err(),
        "within the margin"
    );
    assert!(
        obstacles
            .check(DVec3::new(9.0, 0.0, 0.6), 0.1, None)
            .is_err(),
        "inside the pedestal"
    );
}
