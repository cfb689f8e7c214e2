//! Rendering through a lens, sensor effects and calibration boards, with real renders
//! (`docs/lens-and-sensor.md`). Small images: software rendering.

use std::path::{Path, PathBuf};

use dataset::ImageFormat;
use dataset::label::{CameraLabel, PairLabel};
use dataset::manifest::{AdapterInfo, RenderSettings, RunParams, SceneInfo};
use dataset::optics::lens::{DistCoeffs, Lens, WarpMap, lens_preset, warp_rgb8};
use dataset::{MadePair, PairMaker};
use glam::{DMat3, DVec2, DVec3};
use renderer::{Passes, RenderOptions, View};
use scenes::SceneDocument;
use scenes::camera::ImageSize;
use scenes::recipe::{LensSpec, Recipe, SensorSpec};
use scenes::{Camera, Distribution, Intrinsics};

const W: u32 = 160;
const H: u32 = 120;

fn examples() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../scenes/examples")
}

fn run_params(
    doc: &SceneDocument,
    recipe: Recipe,
    adapter: AdapterInfo,
    size: (u32, u32),
) -> RunParams {
    RunParams {
        parallax_version: "test".into(),
        scene: SceneInfo {
            source: doc.source_name.clone(),
            sha256: dataset::sha256_hex(doc.text.as_bytes()),
            text: doc.text.clone(),
        },
        seed: 21,
        pairs: 8,
        image_size: ImageSize {
            width: size.0,
            height: size.1,
        },
        image_format: ImageFormat::Png,
        jpeg_quality: 95,
        side_by_side: false,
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

/// Make pairs `indices` of `doc` with `recipe` at `size`.
fn make(
    doc: &SceneDocument,
    recipe: Recipe,
    size: (u32, u32),
    indices: std::ops::Range<u64>,
) -> Vec<MadePair> {
    let renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    let run = run_params(doc, recipe, AdapterInfo::from(renderer.adapter()), size);
    let mut maker = PairMaker::new(renderer, doc.scene.clone(), &run).unwrap();
    indices.map(|i| maker.make(i).unwrap()).collect()
}

fn mat(m: [[f64; 3]; 3]) -> DMat3 {
    DMat3::from_cols_array_2d(&m).transpose()
}

fn camera_of(c: &CameraLabel) -> Camera {
    let k = c.k;
    Camera {
        intrinsics: Intrinsics {
            width: c.image_size.width,
            height: c.image_size.height,
            fx: k[0][0],
            fy: k[1][1],
            cx: k[0][2],
            cy: k[1][2],
        },
        r_world_to_cam: mat(c.r_world_to_cam),
        t_world_to_cam: DVec3::from_array(c.t_world_to_cam),
    }
}

/// OpenCV's `projectPoints` written out independently of `dataset::optics::lens`: the label's K,
/// R, t and dist_coeffs applied to a world point.
fn project_points(c: &CameraLabel, p_world: DVec3) -> DVec2 {
    let p = mat(c.r_world_to_cam) * p_world + DVec3::from_array(c.t_world_to_cam);
    let (x, y) = (p.x / p.z, p.y / p.z);
    let [k1, k2, p1, p2, k3] = c.dist_coeffs;
    let r2 = x * x + y * y;
    let radial = 1.0 + k1 * r2 + k2 * r2 * r2 + k3 * r2 * r2 * r2;
    let xd = x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x);
    let yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y;
    DVec2::new(c.k[0][0] * xd + c.k[0][2], c.k[1][1] * yd + c.k[1][2])
}

fn drone_recipe() -> Recipe {
    Recipe {
        lens: LensSpec {
            preset: Some("drone-wide".into()),
            ..LensSpec::default()
        },
        ..Recipe::default()
    }
}

/// Thesis rooms through `drone-wide`: labels carry the lens, the target centre projected with
/// OpenCV's formula lands on the distorted mask (within 1 px), and every target pixel's ray
/// (undistortPoints) times its depth lies on the target.
#[test]
fn distorted_pairs_label_opencv_projections_that_land_on_their_masks() {
    let doc = scenes::default_scene().unwrap();
    let pairs = make(&doc, drone_recipe(), (W, H), 0..6);
    let preset = lens_preset("drone-wide").unwrap();
    for pair in &pairs {
        let label = &pair.label;
        let target = label.target.id;
        let centre = DVec3::from_array(label.target.center_world);
        let half = DVec3::from_array(label.target.extent_m) / 2.0;
        for (cam, frame) in label.cameras.iter().zip(&pair.frames) {
            assert_eq!(cam.dist_coeffs, preset.dist.to_opencv());
            assert_eq!((cam.image_size.width, cam.image_size.height), (W, H));
            assert_eq!((frame.width, frame.height), (W, H));
            assert_eq!(cam.k[0][0], 0.55 * f64::from(W));
            let px = project_points(cam, centre);
            assert!(
                (px - DVec2::from_array(cam.target_pixel)).length() < 1e-9,
                "label pixel {:?} vs {px}",
                cam.target_pixel
            );
            let nearest = (0..H)
                .flat_map(|v| (0..W).map(move |u| (u, v)))
                .filter(|&(u, v)| frame.ids[(v * W + u) as usize] == target)
                .map(|(u, v)| (DVec2::new(f64::from(u), f64::from(v)) - px).length())
                .fold(f64::INFINITY, f64::min);
            assert!(
                nearest <= 1.0,
                "target centre {px} is {nearest} px from the mask"
            );

            // Back-projection of the whole mask through the lens.
            let lens = Lens::new(
                camera_of(cam).intrinsics,
                DistCoeffs::from_opencv(&cam.dist_coeffs).unwrap(),
            )
            .unwrap();
            let r = mat(cam.r_world_to_cam);
            let t = DVec3::from_array(cam.t_world_to_cam);
            for v in 0..H {
                for u in 0..W {
                    let i = (v * W + u) as usize;
                    if frame.ids[i] != target {
                        continue;
                    }
                    let z = f64::from(frame.depth[i]);
                    let ray = lens
                        .pixel_to_normalized(DVec2::new(f64::from(u), f64::from(v)))
                        .unwrap();
                    let world = r.transpose() * (DVec3::new(ray.x * z, ray.y * z, z) - t);
                    // Nearest sampling: the depth is that of a source pixel up to ~0.7 px away.
                    let slack = 0.02 + 0.7 * z / cam.k[0][0];
                    let off = ((world - centre).abs() - half).max_element();
                    assert!(
                        off <= slack,
                        "pixel ({u}, {v}) back-projects {off} m outside the target"
                    );
                }
            }
        }
    }
}

/// A render through `drone-wide`, undistorted back to the lens's pinhole K, matches a pinhole
/// render of the same camera.
#[test]
fn undistorting_a_distorted_render_recovers_the_pinhole_render() {
    let doc = scenes::default_scene().unwrap();
    let pair = make(&doc, drone_recipe(), (W, H), 3..4).remove(0);
    let cam = &pair.label.cameras[0];
    let camera = camera_of(cam);
    let mut renderer = renderer::Renderer::new(renderer::Backend::Auto).unwrap();
    let gpu = renderer.upload(&doc.scene).unwrap();
    let options = RenderOptions {
        msaa: 1,
        shadows: true,
        shadow_map_size: 512,
        passes: Passes::default(),
    };
    let view = View {
        camera: &camera,
        lighting: &doc.scene.lighting,
        options: &options,
        object_transforms: None,
        visible: None,
        materials: &[],
    };
    let pinhole = renderer.render(&gpu, &view).unwrap();
    let lens = Lens::new(camera.intrinsics, lens_preset("drone-wide").unwrap().dist).unwrap();
    let map = WarpMap::undistort(&lens, &camera.intrinsics).unwrap();
    let back = warp_rgb8(&map, &pair.frames[0].rgb).unwrap();
    let (mut sum, mut n) = (0.0, 0usize);
    for v in 0..H {
        for u in 0..W {
            if map.source_coords(u, v).is_none() {
                continue;
            }
            let i = ((v * W + u) * 3) as usize;
            for c in 0..3 {
                sum += (f64::from(back[i + c]) - f64::from(pinhole.rgb[i + c])).abs();
            }
            n += 3;
        }
    }
    let mean = sum / n as f64;
    eprintln!(
        "undistorted vs pinhole render: mean abs error {mean:.2} grey levels over {} pixels",
        n / 3
    );
    assert!(
        n / 3 > (W * H) as usize * 9 / 10,
        "K's view lies inside the distorted image"
    );
    assert!(mean < 4.0, "mean abs error {mean}");
    // The same comparison without undistorting is far worse: the warp is what matters.
    let raw: f64 = pair.frames[0]
        .rgb
        .iter()
        .zip(&pinhole.rgb)
        .map(|(a, b)| (f64::from(*a) - f64::from(*b)).abs())
        .sum();
    assert!(
        raw / pinhole.rgb.len() as f64 > 2.0 * mean,
        "raw {}",
        raw / pinhole.rgb.len() as f64
    );
}

fn sensor_recipe() -> Recipe {
    let s: SensorSpec = serde_json::from_str(
        r#"{"exposure_ev": {"uniform": [-1, 1]}, "vignette": {"uniform": [0, 0.5]}, "blur_sigma_px": {"uniform": [0, 1]},
            "photons_at_white": {"uniform": [300, 3000]}, "noise_sigma": {"uniform": [0, 3]}, "jpeg_quality": {"choice": [60, 90]}}"#,
    )
    .unwrap();
    Recipe {
        sensor: s,
        ..Recipe::default()
    }
}

/// A sensor section changes only the colour images: same cameras, depth and ids as without
/// it; the same seed gives the same bytes; labelled values lie in their distributions.
#[test]
fn sensor_effects_change_only_colour_and_are_reproducible() {
    let doc = scenes::default_scene().unwrap();
    let plain = make(&doc, Recipe::default(), (96, 72), 0..3);
    let noisy = make(&doc, sensor_recipe(), (96, 72), 0..3);
    let again = make(&doc, sensor_recipe(), (96, 72), 0..3);
    let spec = sensor_recipe().sensor;
    let within = |v: f64, d: &Option<Distribution>| {
        let (lo, hi) = d.as_ref().unwrap().support();
        v >= lo && v <= hi
    };
    for ((p, s), a) in plain.iter().zip(&noisy).zip(&again) {
        for k in 0..2 {
            let (pc, sc) = (&p.label.cameras[k], &s.label.cameras[k]);
            assert_eq!(
                (pc.k, pc.r_world_to_cam, pc.t_world_to_cam),
                (sc.k, sc.r_world_to_cam, sc.t_world_to_cam)
            );
            assert_eq!(p.frames[k].ids, s.frames[k].ids);
            assert_eq!(p.frames[k].depth, s.frames[k].depth);
            assert_ne!(p.frames[k].rgb, s.frames[k].rgb);
            assert_eq!(s.frames[k].rgb, a.frames[k].rgb, "same seed, same bytes");
            assert!(pc.sensor.is_none());
            let v = sc.sensor.unwrap();
            assert!(within(f64::from(v.exposure_ev), &spec.exposure_ev), "{v:?}");
            assert!(within(f64::from(v.vignette), &spec.vignette), "{v:?}");
            assert!(
                within(f64::from(v.blur_sigma_px), &spec.blur_sigma_px),
                "{v:?}"
            );
            assert!(
                within(
                    f64::from(v.photons_at_white.unwrap()),
                    &spec.photons_at_white
                ),
                "{v:?}"
            );
            assert!(within(f64::from(v.noise_sigma), &spec.noise_sigma), "{v:?}");
            assert!(matches!(v.jpeg_quality, Some(60 | 90)), "{v:?}");
        }
        assert_eq!(s.label, a.label);
        assert_ne!(
            s.label.cameras[0].sensor, s.label.cameras[1].sensor,
            "each view draws its own"
        );
    }
}

/// Bilinear sample of channel-averaged grey at a sub-pixel position.
fn grey(rgb: &[u8], w: u32, p: DVec2) -> f64 {
    let (x0, y0) = (p.x.floor(), p.y.floor());
    let (tx, ty) = (p.x - x0, p.y - y0);
    let at = |x: f64, y: f64| {
        let i = ((y as u32 * w + x as u32) * 3) as usize;
        (f64::from(rgb[i]) + f64::from(rgb[i + 1]) + f64::from(rgb[i + 2])) / 3.0
    };
    let top = at(x0, y0) * (1.0 - tx) + at(x0 + 1.0, y0) * tx;
    let bottom = at(x0, y0 + 1.0) * (1.0 - tx) + at(x0 + 1.0, y0 + 1.0) * tx;
    top * (1.0 - ty) + bottom * ty
}

/// Per corner, whether `pixels` shows a dark/bright junction: sampled 1.5 px from the corner
/// along both board diagonals (directions from `project`), the two squares of one diagonal
/// must both be darker than both squares of the other. A pixel more than about 1 px off the
/// true corner puts a sample into a neighbouring square.
fn junctions(
    label: &PairLabel,
    k: usize,
    rgb: &[u8],
    pixels: &[[f64; 2]],
    project: &dyn Fn(DVec3) -> DVec2,
) -> Vec<bool> {
    let cal = label.calibration.as_ref().unwrap();
    let corners: Vec<DVec3> = cal
        .corners_world
        .iter()
        .map(|p| DVec3::from_array(*p))
        .collect();
    let cols = cal.inner_cols as usize;
    // Board axes in the world from neighbouring corners: +X along a row, +Y up the columns.
    let bx = (corners[1] - corners[0]).normalize();
    let by = (corners[0] - corners[cols]).normalize();
    let eps = cal.square_m * 0.1;
    let w = label.cameras[k].image_size.width;
    let mut good = Vec::with_capacity(corners.len());
    for (i, (p, px)) in corners.iter().zip(pixels).enumerate() {
        let px = DVec2::from_array(*px);
        let c = project(*p);
        let dir = |d: DVec3| (project(*p + d * eps) - c).normalize() * 1.5;
        let (up_left, up_right) = (dir(by - bx), dir(bx + by));
        // Square (r, c), up-left of corner (r, c), is black when r + c is even.
        let (dark_diag, bright_diag) = if (i / cols + i % cols).is_multiple_of(2) {
            (up_left, up_right)
        } else {
            (up_right, up_left)
        };
        let dark = [grey(rgb, w, px + dark_diag), grey(rgb, w, px - dark_diag)];
        let bright = [
            grey(rgb, w, px + bright_diag),
            grey(rgb, w, px - bright_diag),
        ];
        good.push(dark[0].max(dark[1]) + 20.0 < bright[0].min(bright[1]));
    }
    good
}

/// `scenes/examples/calibration.json` rendered through its lens: every labelled (distorted)
/// corner pixel sits on a dark/bright square junction of the real render; pixels computed
/// without distortion miss the junction wherever they are more than 2 px off.
#[test]
fn calibration_example_labels_corners_on_the_rendered_junctions() {
    let doc = scenes::load_path(&examples().join("calibration.json")).unwrap();
    // 320×240: distortion moves the outer corners by several pixels (at 160×120 only ~2).
    let (w, h) = (320u32, 240u32);
    let pairs = make(&doc, doc.recipe.clone(), (w, h), 0..3);
    let (mut far, mut far_hits) = (0usize, 0usize);
    for pair in &pairs {
        let label = &pair.label;
        assert_eq!(label.rig.kind, "calibration");
        let cal = label.calibration.as_ref().unwrap();
        assert_eq!((cal.inner_cols, cal.inner_rows, cal.square_m), (9, 6, 0.03));
        assert_eq!(cal.corners_world.len(), 54);
        assert_eq!(cal.object_points[10], [0.03, 0.03, 0.0]);
        for k in 0..2 {
            let cam = &label.cameras[k];
            let pixels = cam.board_corners_px.as_ref().unwrap();
            assert_eq!(pixels.len(), 54);
            for (p, px) in cal.corners_world.iter().zip(pixels) {
                let want = project_points(cam, DVec3::from_array(*p));
                assert!(
                    (want - DVec2::from_array(*px)).length() < 1e-9,
                    "{px:?} vs {want}"
                );
            }
            let project = |p| project_points(cam, p);
            let hits = junctions(label, k, &pair.frames[k].rgb, pixels, &project);
            let misses: Vec<usize> = (0..hits.len()).filter(|&i| !hits[i]).collect();
            assert!(
                misses.is_empty(),
                "pair {} camera {k}: no junction at corners {misses:?}",
                label.index
            );
            // Without distortion the pixels are wrong, and the check sees it.
            let pinhole = CameraLabel {
                dist_coeffs: [0.0; 5],
                ..cam.clone()
            };
            let wrong: Vec<[f64; 2]> = cal
                .corners_world
                .iter()
                .map(|p| project_points(&pinhole, DVec3::from_array(*p)).to_array())
                .collect();
            let usable = |p: &[f64; 2]| {
                p[0] >= 3.0
                    && p[1] >= 3.0
                    && p[0] <= f64::from(w) - 4.0
                    && p[1] <= f64::from(h) - 4.0
            };
            // Corners whose undistorted pixel is still inside the image (others cannot be sampled).
            let clamped: Vec<[f64; 2]> = wrong
                .iter()
                .zip(pixels)
                .map(|(w, p)| if usable(w) { *w } else { *p })
                .collect();
            let hits = junctions(label, k, &pair.frames[k].rgb, &clamped, &project);
            for ((w, p), hit) in wrong.iter().zip(pixels).zip(hits) {
                if usable(w) && (DVec2::from_array(*w) - DVec2::from_array(*p)).length() > 2.0 {
                    far += 1;
                    far_hits += usize::from(hit);
                }
            }
        }
    }
    eprintln!(
        "pinhole corner pixels more than 2 px off: {far}, of which {far_hits} still pass the junction check"
    );
    assert!(
        far >= 20,
        "too few distorted corners to test the check: {far}"
    );
    assert!((far_hits as f64) < 0.1 * far as f64, "{far_hits} of {far}");
}
