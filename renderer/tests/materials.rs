//! Per-view material overrides and override textures: the named object's mesh changes exactly as
//! if the scene had been uploaded with that material, everything else stays byte-identical.

mod common;

use std::sync::Arc;

use common::*;
use glam::{DVec3, Mat4, Vec3};
use renderer::{
    Error, Frame, GpuScene, MaterialOverride, RenderOptions, Renderer, TextureChoice, View,
};
use scenes::{
    Camera, FilterMode, Intrinsics, Light, Lighting, Material, Mesh, Object, ObjectKind, Sampler,
    Scene, Texture, WrapMode,
};

const W: u32 = 96;
const H: u32 = 72;
const F: f64 = 80.0;
/// Distance of the walls from the camera.
const D: f32 = 4.0;

/// A square wall of side `side` facing −X at x = `D` (uv (0,0) at the image's top-left corner).
fn wall(side: f32, material: Material) -> Mesh {
    let h = side / 2.0;
    Mesh {
        positions: vec![[D, h, h], [D, -h, h], [D, -h, -h], [D, h, -h]],
        normals: vec![[-1.0, 0.0, 0.0]; 4],
        uvs: vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]],
        colors: vec![[1.0; 4]; 4],
        indices: vec![0, 3, 2, 0, 2, 1],
        material,
    }
}

/// A 2×2 black/white checker, sampled nearest and repeating: each texel is one square.
fn checker() -> Texture {
    let (b, w) = ([0u8, 0, 0, 255], [255u8, 255, 255, 255]);
    Texture {
        width: 2,
        height: 2,
        rgba8: [b, w, w, b].concat(),
        sampler: Sampler {
            mag_filter: FilterMode::Nearest,
            min_filter: FilterMode::Nearest,
            wrap_u: WrapMode::Repeat,
            wrap_v: WrapMode::Repeat,
        },
    }
}

fn solid(rgba: [u8; 4]) -> Texture {
    Texture {
        width: 1,
        height: 1,
        rgba8: rgba.to_vec(),
        sampler: Sampler::default(),
    }
}

fn object(name: &str, mesh: &Arc<Mesh>, y: f32) -> Object {
    Object {
        name: name.to_owned(),
        meshes: vec![mesh.clone()],
        transform: Mat4::from_translation(Vec3::new(0.0, y, 0.0)),
        kind: ObjectKind::Item,
        mesh_source: name.to_owned(),
    }
}

fn scene_of(objects: Vec<Object>, lighting: Lighting) -> Scene {
    Scene {
        objects,
        lighting,
        background: [0.05, 0.1, 0.2],
        intrinsics: Intrinsics::centred(W, H, F),
    }
}

/// A sun hitting the walls at an angle, some ambient: diffuse and specular both matter.
fn sunny() -> Lighting {
    Lighting {
        lights: vec![Light::Sun {
            direction: Vec3::new(1.0, 0.3, -0.4).normalize(),
            color: [1.0, 0.95, 0.9],
            intensity: 2.0,
            softness: 1.0,
        }],
        ambient: [0.15, 0.15, 0.17],
        ranged: Vec::new(),
        environment: None,
    }
}

/// Ambient 1 and no lights: the linear colour is `b(1 − metallic) + mix(0.04, b, metallic)`.
fn ambient_only() -> Lighting {
    Lighting {
        lights: vec![],
        ambient: [1.0; 3],
        ranged: Vec::new(),
        environment: None,
    }
}

fn camera() -> Camera {
    Camera::look_at(
        Intrinsics::centred(W, H, F),
        DVec3::ZERO,
        DVec3::new(f64::from(D), 0.0, 0.0),
    )
    .unwrap()
}

fn grey() -> Material {
    colored([0.5, 0.5, 0.5])
}

fn view<'a>(
    camera: &'a Camera,
    scene: &'a Scene,
    options: &'a RenderOptions,
    materials: &'a [MaterialOverride],
) -> View<'a> {
    View {
        materials,
        ..scene_view(camera, scene, options)
    }
}

fn draw(
    r: &mut Renderer,
    gpu: &GpuScene,
    scene: &Scene,
    options: &RenderOptions,
    materials: &[MaterialOverride],
) -> Frame {
    let camera = camera();
    r.render(gpu, &view(&camera, scene, options, materials))
        .unwrap_or_else(|e| panic!("render failed: {e}"))
}

fn options(msaa: u32) -> RenderOptions {
    RenderOptions {
        msaa,
        shadow_map_size: 256,
        ..Default::default()
    }
}

fn rgb(frame: &Frame, u: u32, v: u32) -> [u8; 3] {
    let i = frame.index(u, v) * 3;
    [frame.rgb[i], frame.rgb[i + 1], frame.rgb[i + 2]]
}

/// Whether some pixel within one pixel of (u, v) shows object id `id`.
fn near_id(frame: &Frame, u: u32, v: u32, id: u16) -> bool {
    (u.saturating_sub(1)..=(u + 1).min(frame.width - 1)).any(|x| {
        (v.saturating_sub(1)..=(v + 1).min(frame.height - 1))
            .any(|y| frame.ids[frame.index(x, y)] == id)
    })
}

fn red_override(object: usize) -> MaterialOverride {
    MaterialOverride {
        object,
        mesh: 0,
        base_color: [0.7, 0.12, 0.08, 1.0],
        metallic: 0.2,
        roughness: 0.35,
        texture: TextureChoice::Keep,
        uv_scale: [1.0, 1.0],
        uv_offset: [0.0, 0.0],
        uv_rotation_rad: 0.0,
    }
}

fn override_material(o: &MaterialOverride, texture: Option<Arc<Texture>>) -> Material {
    Material {
        base_color: o.base_color,
        base_color_texture: texture,
        metallic: o.metallic,
        roughness: o.roughness,
        double_sided: false,
        ..Material::default()
    }
}

#[test]
fn an_override_changes_only_the_named_objects_mesh() {
    // Two objects share one mesh (one material bind group in the upload); a third has its own.
    let shared = Arc::new(wall(1.2, grey()));
    let other = Arc::new(wall(0.8, colored([0.2, 0.6, 0.3])));
    let scene = scene_of(
        vec![
            object("left", &shared, 1.0),
            object("right", &shared, -1.0),
            object("middle", &other, 0.0),
        ],
        sunny(),
    );
    let over = [red_override(0)];
    // What the override must look like: the same scene uploaded with that material.
    let own = Arc::new(wall(1.2, override_material(&over[0], None)));
    let reference_scene = scene_of(
        vec![
            object("left", &own, 1.0),
            object("right", &shared, -1.0),
            object("middle", &other, 0.0),
        ],
        sunny(),
    );
    for (backend, mut r) in renderers() {
        let gpu = r.upload(&scene).unwrap();
        let reference_gpu = r.upload(&reference_scene).unwrap();
        for msaa in [1, 4] {
            let options = options(msaa);
            let base = draw(&mut r, &gpu, &scene, &options, &[]);
            let changed = draw(&mut r, &gpu, &scene, &options, &over);
            let reference = draw(&mut r, &reference_gpu, &reference_scene, &options, &[]);
            assert!(
                changed == reference,
                "{backend:?} msaa {msaa}: override differs from the scene with that material"
            );
            // Depth and ids never depend on materials.
            assert_eq!(changed.ids, base.ids, "{backend:?} msaa {msaa}");
            assert_eq!(changed.depth, base.depth, "{backend:?} msaa {msaa}");
            let (mut inside, mut outside) = (0, 0);
            for v in 0..H {
                for u in 0..W {
                    if base.ids[base.index(u, v)] == 1 {
                        inside += 1;
                        assert_ne!(
                            rgb(&changed, u, v),
                            rgb(&base, u, v),
                            "{backend:?} ({u},{v})"
                        );
                    } else if !near_id(&base, u, v, 1) {
                        // MSAA edges blend object 0 into its neighbours; everything else is exact.
                        outside += 1;
                        assert_eq!(
                            rgb(&changed, u, v),
                            rgb(&base, u, v),
                            "{backend:?} msaa {msaa}: pixel ({u},{v}) of another object changed"
                        );
                    }
                }
            }
            assert!(
                inside > 200 && outside > 3000,
                "{inside} / {outside} pixels"
            );
            // The next view without overrides is the scene's own again.
            assert!(draw(&mut r, &gpu, &scene, &options, &[]) == base);
        }
    }
}

#[test]
fn override_colour_is_the_expected_shaded_colour() {
    let shared = Arc::new(wall(1.2, grey()));
    let scene = scene_of(
        vec![object("left", &shared, 0.8), object("right", &shared, -0.8)],
        ambient_only(),
    );
    let dielectric = MaterialOverride {
        metallic: 0.0,
        ..red_override(1)
    };
    let metal = MaterialOverride {
        metallic: 1.0,
        base_color: [0.25, 0.5, 0.9, 1.0],
        ..red_override(0)
    };
    let camera = camera();
    // Wall centres: image right = world −Y.
    let centre_u = |y: f64| {
        let p = camera.project(DVec3::new(f64::from(D), y, 0.0)).unwrap();
        (p.x.round() as u32, p.y.round() as u32)
    };
    for (backend, mut r) in renderers() {
        let gpu = r.upload(&scene).unwrap();
        let frame = draw(
            &mut r,
            &gpu,
            &scene,
            &options(4),
            &[metal.clone(), dielectric.clone()],
        );
        let (u, v) = centre_u(-0.8);
        let expected = dielectric.base_color.map(|b| srgb(b + 0.04));
        let got = rgb(&frame, u, v);
        for c in 0..3 {
            assert!(
                got[c].abs_diff(expected[c]) <= 1,
                "{backend:?}: dielectric {got:?}, expected {:?}",
                &expected[..3]
            );
        }
        let (u, v) = centre_u(0.8);
        let expected = metal.base_color.map(srgb);
        let got = rgb(&frame, u, v);
        for c in 0..3 {
            assert!(
                got[c].abs_diff(expected[c]) <= 1,
                "{backend:?}: metal {got:?}, expected {:?}",
                &expected[..3]
            );
        }
    }
}

/// Runs of dark/bright pixels along a line of pixels inside the wall.
fn runs(frame: &Frame, pixels: impl Iterator<Item = (u32, u32)>) -> usize {
    let mut count = 0;
    let mut last = None;
    for (u, v) in pixels {
        if frame.ids[frame.index(u, v)] != 1 {
            continue;
        }
        let bright = rgb(frame, u, v)[0] > 128;
        if last != Some(bright) {
            count += 1;
            last = Some(bright);
        }
    }
    count
}

/// A wall textured with the 2 × 2 checker under ambient light, and where it is in the view:
/// `(scene, [left, top, right, bottom])` in pixels.
fn checker_wall() -> (Scene, [f64; 4]) {
    let textured = Material {
        base_color: [1.0; 4],
        base_color_texture: Some(Arc::new(checker())),
        metallic: 1.0,
        roughness: 1.0,
        double_sided: false,
        ..Material::default()
    };
    // Side 3.2 m at 4 m with f = 80: 64 px, so each of up to 8 squares spans ≥ 8 px.
    let scene = scene_of(
        vec![object("wall", &Arc::new(wall(3.2, textured)), 0.0)],
        ambient_only(),
    );
    let camera = camera();
    let top_left = camera.project(DVec3::new(f64::from(D), 1.6, 1.6)).unwrap();
    let bottom_right = camera
        .project(DVec3::new(f64::from(D), -1.6, -1.6))
        .unwrap();
    (
        scene,
        [top_left.x, top_left.y, bottom_right.x, bottom_right.y],
    )
}

#[test]
fn uv_scale_tiles_a_repeating_texture() {
    let (scene, [left, top, right, bottom]) = checker_wall();
    // Lines through the wall that avoid square boundaries for every tested scale.
    let row = (top + (bottom - top) * 0.3) as u32;
    let column = (left + (right - left) * 0.3) as u32;
    for (backend, mut r) in renderers() {
        let gpu = r.upload(&scene).unwrap();
        for (scale, across, down) in [([1.0, 1.0], 2, 2), ([3.0, 2.0], 6, 4), ([4.0, 1.0], 8, 2)] {
            let over = [MaterialOverride {
                object: 0,
                mesh: 0,
                base_color: [1.0; 4],
                metallic: 1.0,
                roughness: 1.0,
                texture: TextureChoice::Keep,
                uv_scale: scale,
                uv_offset: [0.0, 0.0],
                uv_rotation_rad: 0.0,
            }];
            let frame = draw(&mut r, &gpu, &scene, &options(1), &over);
            assert_eq!(
                runs(&frame, (0..W).map(|u| (u, row))),
                across,
                "{backend:?}: squares along u for uv_scale {scale:?}"
            );
            assert_eq!(
                runs(&frame, (0..H).map(|v| (column, v))),
                down,
                "{backend:?}: squares along v for uv_scale {scale:?}"
            );
        }
    }
}

#[test]
fn uv_offset_moves_where_the_repeats_start() {
    let (scene, [left, top, right, bottom]) = checker_wall();
    let row = (top + (bottom - top) * 0.3) as u32;
    let column = (left + (right - left) * 0.3) as u32;
    let bright_at = |frame: &Frame, fraction: f64| {
        rgb(frame, (left + (right - left) * fraction) as u32, row)[0] > 128
    };
    for (backend, mut r) in renderers() {
        let gpu = r.upload(&scene).unwrap();
        let with = |offset: [f32; 2], r: &mut renderer::Renderer| {
            let over = [MaterialOverride {
                object: 0,
                mesh: 0,
                base_color: [1.0; 4],
                metallic: 1.0,
                roughness: 1.0,
                texture: TextureChoice::Keep,
                uv_scale: [1.0, 1.0],
                uv_offset: offset,
                uv_rotation_rad: 0.0,
            }];
            draw(r, &gpu, &scene, &options(1), &over)
        };
        let plain = with([0.0, 0.0], &mut r);
        // A quarter repeat along u: the 2 × 2 checker's squares split into three along the row,
        // the column (along v) keeps its two.
        let quarter = with([0.25, 0.0], &mut r);
        assert_eq!(runs(&quarter, (0..W).map(|u| (u, row))), 3, "{backend:?}");
        assert_eq!(
            runs(&quarter, (0..H).map(|v| (column, v))),
            2,
            "{backend:?}"
        );
        // Half a repeat: the same two squares along the row, swapped.
        let half = with([0.5, 0.0], &mut r);
        assert_eq!(runs(&half, (0..W).map(|u| (u, row))), 2, "{backend:?}");
        for fraction in [0.2, 0.8] {
            assert_ne!(
                bright_at(&half, fraction),
                bright_at(&plain, fraction),
                "{backend:?}: at {fraction} of the wall"
            );
        }
    }
}

/// An 8×8 texture with no symmetry (red rises along u, green along v, blue marks one corner),
/// sampled linearly and repeating; `turned` gives the texture whose texel (row j, column i)
/// is this one's (row i, column 7 − j): the image a 90° UV turn samples.
fn asymmetric(turned: bool) -> Texture {
    const N: usize = 8;
    let texel = |row: usize, col: usize| {
        let blue = if row < 2 && col < 3 { 255 } else { 0 };
        [(col * 32 + 16) as u8, (row * 32 + 16) as u8, blue, 255u8]
    };
    let mut rgba8 = Vec::with_capacity(N * N * 4);
    for j in 0..N {
        for i in 0..N {
            let t = if turned {
                texel(i, N - 1 - j)
            } else {
                texel(j, i)
            };
            rgba8.extend_from_slice(&t);
        }
    }
    Texture {
        width: N as u32,
        height: N as u32,
        rgba8,
        sampler: Sampler {
            mag_filter: FilterMode::Linear,
            min_filter: FilterMode::Linear,
            wrap_u: WrapMode::Repeat,
            wrap_v: WrapMode::Repeat,
        },
    }
}

#[test]
fn uv_rotation_turns_the_texture_within_the_surface() {
    let scene = scene_of(
        vec![object("wall", &Arc::new(wall(3.2, grey())), 0.0)],
        ambient_only(),
    );
    for (backend, mut r) in renderers() {
        let gpu = r.upload(&scene).unwrap();
        let plain = r.upload_texture(&asymmetric(false)).unwrap();
        let turned = r.upload_texture(&asymmetric(true)).unwrap();
        let with = |texture, rotation: f32, offset: [f32; 2], r: &mut renderer::Renderer| {
            let over = [MaterialOverride {
                object: 0,
                mesh: 0,
                base_color: [1.0; 4],
                metallic: 1.0,
                roughness: 1.0,
                texture: TextureChoice::Use(texture),
                uv_scale: [1.5, 1.5],
                uv_offset: offset,
                uv_rotation_rad: rotation,
            }];
            draw(r, &gpu, &scene, &options(1), &over)
        };
        let wall_pixels = |f: &Frame| {
            (0..f.ids.len())
                .filter(|&i| f.ids[i] == 1)
                .collect::<Vec<_>>()
        };
        let compare = |a: &Frame, b: &Frame| {
            let pixels = wall_pixels(a);
            assert!(
                pixels.len() > 3000,
                "{backend:?}: wall covers {} px",
                pixels.len()
            );
            assert_eq!(
                pixels,
                wall_pixels(b),
                "{backend:?}: the turn moved the wall"
            );
            let diffs: Vec<i32> = pixels
                .iter()
                .flat_map(|&i| (0..3).map(move |c| 3 * i + c))
                .map(|k| (i32::from(a.rgb[k]) - i32::from(b.rgb[k])).abs())
                .collect();
            let max = diffs.iter().copied().max().unwrap_or(i32::MAX);
            let mean = diffs.iter().map(|&d| f64::from(d)).sum::<f64>() / diffs.len() as f64;
            (max, mean)
        };
        for offset in [[0.0, 0.0], [0.3, 0.7]] {
            // Turning the coordinates by 90° samples exactly the texture turned on the CPU,
            // whose offset is the same one turned back: R·x + o = R·(x + R⁻¹·o).
            let by_uv = with(plain, std::f32::consts::FRAC_PI_2, offset, &mut r);
            let by_texture = with(turned, 0.0, [offset[1], -offset[0]], &mut r);
            let (max, _) = compare(&by_uv, &by_texture);
            assert!(
                max <= 2,
                "{backend:?}: offset {offset:?}: max difference {max} levels"
            );
            // And the turn shows: the unturned texture looks clearly different.
            let upright = with(plain, 0.0, offset, &mut r);
            let (_, mean) = compare(&by_uv, &upright);
            assert!(
                mean > 20.0,
                "{backend:?}: offset {offset:?}: mean difference {mean}"
            );
        }
        // A full turn is the upright texture again, up to rounding.
        let full = with(plain, std::f32::consts::TAU, [0.0, 0.0], &mut r);
        let upright = with(plain, 0.0, [0.0, 0.0], &mut r);
        let (max, _) = compare(&full, &upright);
        assert!(max <= 2, "{backend:?}: a full turn differs by {max} levels");
    }
}

#[test]
fn uploaded_and_removed_textures_match_the_scene_with_that_texture() {
    let texture = Arc::new(checker());
    let plain = colored([0.6, 0.4, 0.2]);
    let textured = Material {
        base_color_texture: Some(texture.clone()),
        ..plain.clone()
    };
    let plain_scene = scene_of(
        vec![object("wall", &Arc::new(wall(2.0, plain.clone())), 0.0)],
        sunny(),
    );
    let textured_scene = scene_of(
        vec![object("wall", &Arc::new(wall(2.0, textured.clone())), 0.0)],
        sunny(),
    );
    let keep_colour = |texture| MaterialOverride {
        object: 0,
        mesh: 0,
        base_color: plain.base_color,
        metallic: plain.metallic,
        roughness: plain.roughness,
        texture,
        uv_scale: [1.0, 1.0],
        uv_offset: [0.0, 0.0],
        uv_rotation_rad: 0.0,
    };
    for (backend, mut r) in renderers() {
        let plain_gpu = r.upload(&plain_scene).unwrap();
        let textured_gpu = r.upload(&textured_scene).unwrap();
        let options = options(4);
        let plain_frame = draw(&mut r, &plain_gpu, &plain_scene, &options, &[]);
        let textured_frame = draw(&mut r, &textured_gpu, &textured_scene, &options, &[]);
        assert!(plain_frame != textured_frame);
        // Remove: the textured wall renders as the untextured one.
        let removed = draw(
            &mut r,
            &textured_gpu,
            &textured_scene,
            &options,
            &[keep_colour(TextureChoice::Remove)],
        );
        assert!(
            removed == plain_frame,
            "{backend:?}: Remove kept the texture"
        );
        // Use: an uploaded texture on the plain wall renders as the scene's textured wall.
        let id = r.upload_texture(&texture).unwrap();
        let used = draw(
            &mut r,
            &plain_gpu,
            &plain_scene,
            &options,
            &[keep_colour(TextureChoice::Use(id))],
        );
        assert!(used == textured_frame, "{backend:?}: Use(texture) differs");
        // Keep on a textured mesh keeps its texture.
        let kept = draw(
            &mut r,
            &textured_gpu,
            &textured_scene,
            &options,
            &[keep_colour(TextureChoice::Keep)],
        );
        assert!(kept == textured_frame, "{backend:?}: Keep lost the texture");
        r.release_texture(id);
    }
}

#[test]
fn released_texture_slots_are_reused_and_stale_ids_are_errors() {
    let scene = scene_of(
        vec![object("wall", &Arc::new(wall(2.0, grey())), 0.0)],
        ambient_only(),
    );
    let use_texture = |id| MaterialOverride {
        object: 0,
        mesh: 0,
        base_color: [1.0; 4],
        metallic: 1.0,
        roughness: 1.0,
        texture: TextureChoice::Use(id),
        uv_scale: [1.0, 1.0],
        uv_offset: [0.0, 0.0],
        uv_rotation_rad: 0.0,
    };
    let camera = camera();
    let (cu, cv) = ((W - 1) / 2, (H - 1) / 2);
    for (backend, mut r) in renderers() {
        let gpu = r.upload(&scene).unwrap();
        let options = options(1);
        let red = r.upload_texture(&solid([255, 0, 0, 255])).unwrap();
        assert_eq!(
            rgb(
                &draw(&mut r, &gpu, &scene, &options, &[use_texture(red)]),
                cu,
                cv
            ),
            [255, 0, 0]
        );
        r.release_texture(red);
        let stale = [use_texture(red)];
        assert!(
            matches!(
                r.render(&gpu, &view(&camera, &scene, &options, &stale)),
                Err(Error::View(_))
            ),
            "{backend:?}: a released texture rendered"
        );
        // The freed slot is reused by the next upload, under a new id.
        let green = r.upload_texture(&solid([0, 255, 0, 255])).unwrap();
        assert_ne!(green, red);
        assert!(
            r.render(&gpu, &view(&camera, &scene, &options, &stale))
                .is_err()
        );
        assert_eq!(
            rgb(
                &draw(&mut r, &gpu, &scene, &options, &[use_texture(green)]),
                cu,
                cv
            ),
            [0, 255, 0],
            "{backend:?}: the reused slot shows the old texture"
        );
        // Releasing twice is harmless; many upload/release cycles keep working.
        r.release_texture(red);
        r.release_texture(green);
        r.release_texture(green);
        for k in 0..50u8 {
            let id = r.upload_texture(&solid([k, 0, 255 - k, 255])).unwrap();
            let frame = draw(&mut r, &gpu, &scene, &options, &[use_texture(id)]);
            assert_eq!(
                rgb(&frame, cu, cv),
                [k, 0, 255 - k],
                "{backend:?} cycle {k}"
            );
            r.release_texture(id);
        }
    }
}

#[test]
fn bad_overrides_are_errors_not_panics() {
    let scene = scene_of(
        vec![object("wall", &Arc::new(wall(2.0, grey())), 0.0)],
        ambient_only(),
    );
    let camera = camera();
    let renderers = renderers();
    // An id of another renderer never resolves.
    let mut foreign_renderer = Renderer::new(renderers[0].0).unwrap();
    let foreign = foreign_renderer.upload_texture(&checker()).unwrap();
    for (backend, mut r) in renderers {
        let gpu = r.upload(&scene).unwrap();
        let options = options(1);
        let good = red_override(0);
        let cases = [
            vec![MaterialOverride {
                object: 1,
                ..good.clone()
            }],
            vec![MaterialOverride {
                mesh: 1,
                ..good.clone()
            }],
            vec![good.clone(), good.clone()],
            vec![MaterialOverride {
                roughness: f32::NAN,
                ..good.clone()
            }],
            vec![MaterialOverride {
                texture: TextureChoice::Use(foreign),
                ..good.clone()
            }],
        ];
        for (k, materials) in cases.iter().enumerate() {
            let result = r.render(&gpu, &view(&camera, &scene, &options, materials));
            assert!(
                matches!(result, Err(Error::View(_))),
                "{backend:?} case {k}: {:?}",
                result.map(|f| f.width)
            );
        }
        let bad_texture = Texture {
            rgba8: vec![0; 3],
            ..checker()
        };
        assert!(matches!(
            r.upload_texture(&bad_texture),
            Err(Error::Texture(_))
        ));
        // The renderer still works afterwards, overrides included.
        let frame = draw(&mut r, &gpu, &scene, &options, &[good]);
        assert_eq!(frame.ids.len(), (W * H) as usize);
    }
}
