//! Camera-pair sampling: the thesis's rig (thesis §4.1.1), the parallel rig, target choice and
//! target-size variation, all drawn from one per-sample RNG.
//!
//! **Per-sample RNG.** Pair `i` of a dataset with seed `s` draws only from
//! `ChaCha8Rng::seed_from_u64(splitmix64(s ^ splitmix64(i)))`, so its content does not depend on
//! order, thread count, shard split or resume. Draw order: target (only for `order: random`,
//! once per pair), then per attempt: scale (only with `target_scale`), X, Y1, Z. A rejected
//! attempt simply continues with the next draws of the same RNG.

use glam::{DMat3, DVec3, Mat4, Vec3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use scenes::recipe::{Recipe, RigKind, ScaleVariation, TargetOrder, Targets};
use scenes::{Camera, Intrinsics, ObjectKind, Scene};

use crate::clearance::Aabb;
use crate::error::{Error, Result};

/// SplitMix64 finaliser: a bijective 64-bit mix (Steele et al.), used to derive seeds.
pub fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The RNG of pair `index` in a dataset with `seed` (see the module docs).
pub fn sample_rng(seed: u64, index: u64) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(splitmix64(seed ^ splitmix64(index)))
}

/// `random.uniform(a, b)` as Python defines it: a + (b − a)·u with u in [0, 1) (a may exceed b).
pub(crate) fn uniform(rng: &mut ChaCha8Rng, a: f64, b: f64) -> f64 {
    a + (b - a) * rng.random::<f64>()
}

/// Object indices of the recipe's targets, in list order (scene order within a pattern).
pub fn resolve_targets(scene: &Scene, targets: &Targets) -> Result<Vec<usize>> {
    let mut out = Vec::new();
    if targets.objects.is_empty() {
        out.extend(scene.objects.iter().enumerate().filter_map(|(i, o)| {
            (o.kind == ObjectKind::Item && !o.name.to_lowercase().contains("pedestal")).then_some(i)
        }));
    } else {
        for pattern in &targets.objects {
            let matches = |name: &str| match pattern.strip_suffix('*') {
                // A wildcard never picks the pedestal an object stands on ("NAME/pedestal");
                // naming one exactly still can.
                Some(prefix) => name.starts_with(prefix) && !name.ends_with("/pedestal"),
                None => name == pattern,
            };
            let found: Vec<usize> = scene
                .objects
                .iter()
                .enumerate()
                .filter(|(_, o)| matches(&o.name))
                .map(|(i, _)| i)
                .collect();
            if found.is_empty() {
                let names: Vec<&str> = scene.objects.iter().map(|o| o.name.as_str()).collect();
                return Err(Error::InvalidArgument(format!(
                    "recipe.targets: no object matches `{pattern}`; objects are: {}",
                    names.join(", ")
                )));
            }
            out.extend(
                found
                    .into_iter()
                    .filter(|i| !out.contains(i))
                    .collect::<Vec<_>>(),
            );
        }
    }
    out.retain(|&i| scene.objects[i].world_bounds().is_some());
    if out.is_empty() {
        return Err(Error::InvalidArgument(
            "the scene has no target object: list targets in recipe.targets.objects".into(),
        ));
    }
    Ok(out)
}

/// One drawn camera pair (before any rendering check).
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    /// Index of the target object in the scene.
    pub target: usize,
    /// Uniform scale applied to the target about `pivot`.
    pub scale: f64,
    /// Bottom centre of the target's unscaled world bounding box.
    pub pivot: DVec3,
    /// The target's world bounding box after scaling.
    pub target_bounds: Aabb,
    /// Target centre: centre of `target_bounds`.
    pub target_center: DVec3,
    /// The thesis's camera positions (X, Y1, Z) and (X, Y2, Z) — for the parallel rig the rig
    /// centre is their midpoint.
    pub thesis_positions: [DVec3; 2],
    /// Camera 1 and camera 2.
    pub cameras: [Camera; 2],
}

impl Draw {
    /// Object-to-world transforms with the target scaled, or `None` when the scale is 1.
    pub fn object_transforms(&self, scene: &Scene) -> Option<Vec<Mat4>> {
        if self.scale == 1.0 {
            return None;
        }
        let p = self.pivot.as_vec3();
        let s = Mat4::from_translation(p)
            * Mat4::from_scale(Vec3::splat(self.scale as f32))
            * Mat4::from_translation(-p);
        Some(
            scene
                .objects
                .iter()
                .enumerate()
                .map(|(i, o)| {
                    if i == self.target {
                        s * o.transform
                    } else {
                        o.transform
                    }
                })
                .collect(),
        )
    }

    /// Rotation and translation taking camera-1 coordinates to camera-2 coordinates.
    pub fn relative_pose(&self) -> (DMat3, DVec3) {
        let [c1, c2] = &self.cameras;
        let r = c2.r_world_to_cam * c1.r_world_to_cam.transpose();
        (r, c2.t_world_to_cam - r * c1.t_world_to_cam)
    }
}

/// The two cameras of a rig from the drawn positions of camera 1 and camera 2, aimed at
/// `target`: converged, each looks at it; parallel, one orientation aimed from the midpoint
/// and the cameras offset by ± baseline/2 along camera x.
pub fn rig_cameras(
    rig: RigKind,
    intrinsics: &Intrinsics,
    positions: [DVec3; 2],
    target: DVec3,
    baseline_m: f64,
) -> Result<[Camera; 2]> {
    Ok(match rig {
        RigKind::Converged => [
            Camera::look_at(*intrinsics, positions[0], target)?,
            Camera::look_at(*intrinsics, positions[1], target)?,
        ],
        RigKind::Parallel => {
            let centre = (positions[0] + positions[1]) / 2.0;
            let aim = Camera::look_at(*intrinsics, centre, target)?;
            let rot = aim.r_world_to_cam;
            let right = rot.row(0);
            let at = |eye: DVec3| Camera {
                intrinsics: *intrinsics,
                r_world_to_cam: rot,
                t_world_to_cam: -(rot * eye),
            };
            let half = right * (baseline_m / 2.0);
            [at(centre - half), at(centre + half)]
        }
    })
}

/// Draws camera pairs for one scene and recipe.
#[derive(Debug, Clone)]
pub struct Sampler {
    recipe: Recipe,
    intrinsics: Intrinsics,
    targets: Vec<usize>,
    /// Unscaled world bounds of every target (same order as `targets`).
    target_bounds: Vec<Aabb>,
}

impl Sampler {
    /// Resolve targets and check the recipe.
    pub fn new(scene: &Scene, recipe: &Recipe, intrinsics: Intrinsics) -> Result<Self> {
        recipe.validate().map_err(Error::InvalidArgument)?;
        let targets = resolve_targets(scene, &recipe.targets)?;
        Self::with_targets(scene, recipe, intrinsics, targets)
    }

    /// A sampler whose targets are these objects (procedural scenes: the target pool).
    pub fn with_targets(
        scene: &Scene,
        recipe: &Recipe,
        intrinsics: Intrinsics,
        targets: Vec<usize>,
    ) -> Result<Self> {
        recipe.validate().map_err(Error::InvalidArgument)?;
        let target_bounds = targets
            .iter()
            .map(|&i| {
                // An object without vertices gets an empty box at the origin, so the bounds
                // stay in the order of `targets`.
                let (a, b) = scene.objects[i].world_bounds().unwrap_or_default();
                Aabb {
                    min: a.as_dvec3(),
                    max: b.as_dvec3(),
                }
            })
            .collect();
        Ok(Self {
            recipe: recipe.clone(),
            intrinsics,
            targets,
            target_bounds,
        })
    }

    /// Object indices of the targets.
    pub fn targets(&self) -> &[usize] {
        &self.targets
    }

    /// The recipe in use.
    pub fn recipe(&self) -> &Recipe {
        &self.recipe
    }

    /// Which target (position in `targets()`) pair `index` uses; draws from `rng` only for
    /// `order: random`.
    pub fn pair_target(&self, index: u64, rng: &mut ChaCha8Rng) -> usize {
        let n = self.targets.len();
        match self.recipe.targets.order {
            TargetOrder::Cycle => (index % n as u64) as usize,
            TargetOrder::Random => rng.random_range(0..n),
        }
    }

    /// The intrinsics cameras get (before any focal-length jitter).
    pub fn intrinsics(&self) -> &Intrinsics {
        &self.intrinsics
    }

    /// Unscaled world bounds centre of target `slot` (a position in `targets()`).
    pub fn target_center(&self, slot: usize) -> DVec3 {
        let b = self.target_bounds[slot];
        (b.min + b.max) / 2.0
    }

    /// Draw one attempt for target `slot` (a position in `targets()`).
    pub fn draw(&self, slot: usize, rng: &mut ChaCha8Rng) -> Result<Draw> {
        self.draw_with(slot, rng, self.recipe.baseline_m, &self.intrinsics)
    }

    /// [`Sampler::draw`] with a per-pair baseline and intrinsics (camera jitter); the same RNG
    /// draws in the same order.
    pub fn draw_with(
        &self,
        slot: usize,
        rng: &mut ChaCha8Rng,
        baseline_m: f64,
        intrinsics: &Intrinsics,
    ) -> Result<Draw> {
        let r = &self.recipe;
        let scale = match &r.target_scale {
            ScaleVariation::None => 1.0,
            ScaleVariation::Uniform { min, max } => uniform(rng, *min, *max),
            ScaleVariation::Choice(list) => list[rng.random_range(0..list.len())],
        };
        let base = self.target_bounds[slot];
        let pivot = DVec3::new(
            (base.min.x + base.max.x) / 2.0,
            (base.min.y + base.max.y) / 2.0,
            base.min.z,
        );
        let bounds = base.scaled_about(pivot, scale);
        let t = (bounds.min + bounds.max) / 2.0;

        // The thesis's script, with its numbers as recipe fields.
        let (x_min, x_max) = if t.x > 0.0 {
            (t.x - r.x_near_m, t.x - r.x_far_m)
        } else {
            (t.x + r.x_near_m, t.x + r.x_far_m)
        };
        let x = uniform(rng, x_min, x_max);
        let y1 = uniform(rng, t.y - r.y_half_range_m, t.y + r.y_half_range_m);
        let y2 = if y1 - t.y < 0.0 {
            y1 + baseline_m
        } else {
            y1 - baseline_m
        };
        let z = uniform(rng, r.z_range_m[0], r.z_range_m[1]);
        let thesis_positions = [DVec3::new(x, y1, z), DVec3::new(x, y2, z)];

        let cameras = rig_cameras(r.rig, intrinsics, thesis_positions, t, baseline_m)?;
        Ok(Draw {
            target: self.targets[slot],
            scale,
            pivot,
            target_bounds: bounds,
            target_center: t,
            thesis_positions,
            cameras,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::primitives::cuboid;
    use scenes::{Lighting, Material, Object};
    use std::sync::Arc;

    fn scene() -> Scene {
        let object = |name: &str, at: Vec3| Object {
            name: name.into(),
            meshes: vec![Arc::new(cuboid([0.4, 0.4, 0.4], Material::default()))],
            transform: Mat4::from_translation(at),
            kind: ObjectKind::Item,
            mesh_source: name.into(),
        };
        Scene {
            objects: vec![
                object("monkey_a", Vec3::new(9.0, 0.0, 1.2)),
                object("pedestal_a", Vec3::new(9.0, 0.0, 0.5)),
                object("vase", Vec3::new(-9.0, 4.0, 1.2)),
            ],
            lighting: Lighting::default(),
            background: [0.0; 3],
            intrinsics: Intrinsics::from_lens(320, 240, 50.0, 36.0),
        }
    }

    #[test]
    fn default_targets_skip_pedestals_and_patterns_match() {
        let s = scene();
        assert_eq!(
            resolve_targets(&s, &Targets::default()).unwrap(),
            vec![0, 2]
        );
        let t = Targets {
            objects: vec!["vase".into(), "monkey*".into()],
            ..Targets::default()
        };
        assert_eq!(resolve_targets(&s, &t).unwrap(), vec![2, 0]);
        let bad = Targets {
            objects: vec!["cat".into()],
            ..Targets::default()
        };
        assert!(
            resolve_targets(&s, &bad)
                .unwrap_err()
                .to_string()
                .contains("cat")
        );
    }

    #[test]
    fn wildcards_skip_pedestals_but_exact_names_pick_them() {
        let mut s = scene();
        let mut pedestal = s.objects[1].clone();
        pedestal.name = "monkey_a/pedestal".into();
        s.objects.push(pedestal);
        let wildcard = Targets {
            objects: vec!["monkey*".into()],
            ..Targets::default()
        };
        assert_eq!(resolve_targets(&s, &wildcard).unwrap(), vec![0]);
        let exact = Targets {
            objects: vec!["monkey_a/pedestal".into()],
            ..Targets::default()
        };
        assert_eq!(resolve_targets(&s, &exact).unwrap(), vec![3]);
    }

    /// 1 000 sampled pairs: every camera in the thesis's ranges, baseline exactly 1 m, both
    /// cameras aimed at the target centre.
    #[test]
    fn thousand_pairs_follow_the_thesis_ranges() {
        let s = scene();
        let sampler = Sampler::new(&s, &Recipe::default(), s.intrinsics).unwrap();
        let mut seen = [0usize; 2];
        for index in 0..1000u64 {
            let mut rng = sample_rng(7, index);
            let slot = sampler.pair_target(index, &mut rng);
            seen[slot] += 1;
            let d = sampler.draw(slot, &mut rng).unwrap();
            let t = d.target_center;
            let [p1, p2] = [d.cameras[0].position_world(), d.cameras[1].position_world()];
            for p in [p1, p2] {
                if t.x > 0.0 {
                    assert!(p.x >= t.x - 8.6 - 1e-9 && p.x <= t.x - 0.6 + 1e-9, "x {p}");
                } else {
                    assert!(p.x >= t.x + 0.6 - 1e-9 && p.x <= t.x + 8.6 + 1e-9, "x {p}");
                }
                assert!(
                    p.y >= t.y - 1.85 - 1e-9 && p.y <= t.y + 1.85 + 1e-9,
                    "y {p}"
                );
                assert!(p.z >= 0.75 && p.z <= 2.0, "z {p}");
                // Aimed at the target: it projects to the principal point.
                let cam = if p == p1 {
                    &d.cameras[0]
                } else {
                    &d.cameras[1]
                };
                let px = cam.project(t).unwrap();
                assert!((px.x - 159.5).abs() < 1e-6 && (px.y - 119.5).abs() < 1e-6);
            }
            assert!(
                ((p2 - p1).length() - 1.0).abs() < 1e-9,
                "baseline {}",
                (p2 - p1).length()
            );
            assert!((p1.x - p2.x).abs() < 1e-12 && (p1.z - p2.z).abs() < 1e-12);
            // Y2 = Y1 + 1 when camera 1 is left of the target (Y1 < ty), else Y1 − 1.
            assert_eq!(p2.y - p1.y > 0.0, p1.y - t.y < 0.0);
        }
        assert_eq!(seen, [500, 500], "cycle alternates the targets");
    }

    #[test]
    fn same_seed_and_index_give_the_same_draw_and_others_differ() {
        let s = scene();
        let sampler = Sampler::new(&s, &Recipe::default(), s.intrinsics).unwrap();
        let a = sampler.draw(0, &mut sample_rng(1, 5)).unwrap();
        let b = sampler.draw(0, &mut sample_rng(1, 5)).unwrap();
        let c = sampler.draw(0, &mut sample_rng(1, 6)).unwrap();
        let d = sampler.draw(0, &mut sample_rng(2, 5)).unwrap();
        assert_eq!(a, b);
        assert_ne!(a.thesis_positions, c.thesis_positions);
        assert_ne!(a.thesis_positions, d.thesis_positions);
    }

    #[test]
    fn parallel_rig_is_rectified_with_the_baseline_along_camera_x() {
        let s = scene();
        let recipe = Recipe {
            rig: RigKind::Parallel,
            baseline_m: 0.5,
            ..Recipe::default()
        };
        let sampler = Sampler::new(&s, &recipe, s.intrinsics).unwrap();
        for index in 0..50 {
            let d = sampler.draw(0, &mut sample_rng(3, index)).unwrap();
            let (r, t) = d.relative_pose();
            assert!(r.abs_diff_eq(DMat3::IDENTITY, 1e-12));
            assert!((t - DVec3::new(-0.5, 0.0, 0.0)).length() < 1e-9, "t {t}");
            let mid = (d.cameras[0].position_world() + d.cameras[1].position_world()) / 2.0;
            assert!((mid - (d.thesis_positions[0] + d.thesis_positions[1]) / 2.0).length() < 1e-9);
        }
    }

    #[test]
    fn scale_variation_keeps_the_target_on_its_pedestal() {
        let s = scene();
        let recipe = Recipe {
            target_scale: ScaleVariation::Choice(vec![2.0]),
            ..Recipe::default()
        };
        let sampler = Sampler::new(&s, &recipe, s.intrinsics).unwrap();
        let d = sampler.draw(0, &mut sample_rng(0, 0)).unwrap();
        assert_eq!(d.scale, 2.0);
        assert!(
            (d.target_bounds.min.z - 1.0).abs() < 1e-6,
            "bottom stays at z = 1"
        );
        assert!((d.target_bounds.max.z - 1.8).abs() < 1e-6);
        assert!((d.target_center - DVec3::new(9.0, 0.0, 1.4)).length() < 1e-6);
        let m = d.object_transforms(&s).unwrap();
        let top = m[0].transform_point3(Vec3::new(0.2, 0.2, 0.2));
        assert!((top - Vec3::new(9.4, 0.4, 1.8)).length() < 1e-5);
        assert_eq!(m[1], s.objects[1].transform);
    }
}
