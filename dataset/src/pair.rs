//! Making one pair: draw cameras, reject broken draws, render both views, build the label;
//! and turning a made pair into its files.
//!
//! Validity (in this order, each failure counted by reason and re-drawn from the same RNG):
//! 1. `camera_in_geometry`: a camera centre inside or within `camera_margin_m` of geometry
//!    (analytic, see [`crate::clearance`]);
//! 2. `target_too_small`: the target's silhouette (the target alone, everything else ignored)
//!    covers fewer than `min_target_pixels` pixels in a view;
//! 3. `target_occluded`: more than `max_occluded_percent` of those pixels are hidden by other
//!    geometry in the full render;
//! 4. `target_centre_hidden`: the pixel where the target centre projects is not a target pixel
//!    (or lies outside the image) in a view — for `recipe.procedural` pairs without a lens
//!    also tested before rendering, where the ray through that pixel missing the target's
//!    mesh already settles it ([`procedural::sightline`]), and where another box is crossed first
//!    ([`procedural::rejection`]);
//! 5. `board_corner_not_visible` (`recipe.calibration` only): a board corner is not on the board
//!    at least 2 px inside a view.
//!
//! Each view is one render: colour, depth and ids, plus the target's silhouette drawn in the
//! same submission ([`Passes::silhouette`]) — cheaper than a separate target-only render.
//!
//! With a `recipe.lens` every render is a margin render warped to the
//! distorted image before these checks, and projections go through the lens
//! ([`crate::optics`]); `recipe.sensor` effects are applied to an accepted pair's colour images.

use std::collections::BTreeMap;
use std::time::{Duration, Instant};

use rand_chacha::ChaCha8Rng;
use renderer::{Frame, GpuScene, Passes, RenderOptions, Renderer, View};
use scenes::recipe::{RigKind, Validity};
use scenes::{Camera, Lighting, Scene};

use crate::clearance::Obstacles;
use crate::encode;
use crate::error::{Error, Result};
use crate::label::{
    CONVENTIONS, CameraLabel, LightingLabel, PAIR_SCHEMA, PairLabel, RigLabel, TargetLabel,
};
use crate::layout::{ImageFormat, PairPaths};
use crate::manifest::{RenderSettings, RunParams};
use crate::optics::{self, Optics};
use crate::procedural::world::World;
use crate::procedural::{self, Approach, ProceduralRooms};
use crate::randomize::draw::randomize_rng;
use crate::randomize::room::Room;
use crate::randomize::{AttemptDraw, PairDraw, Randomizer};
use crate::rejection::Rejection;
use crate::sampling::{Draw, Sampler, sample_rng};

/// Draws a procedural world gets before the pair moves on to the next world (`recipe.procedural`).
pub const ATTEMPTS_PER_WORLD: u32 = 100;

/// A pair that passed every check, with its rendered frames.
#[derive(Debug, Clone)]
pub struct MadePair {
    /// The label.
    pub label: PairLabel,
    /// Frames of camera 1 and camera 2 (colour, depth, ids).
    pub frames: [Frame; 2],
}

/// What every draw of one pair shares: its index, camera pair, sweep value, target slot and
/// validity rules.
struct PairContext<'a> {
    index: u64,
    camera_pair: u64,
    value_index: Option<usize>,
    slot: usize,
    validity: &'a Validity,
}

/// The lights, materials and (procedural) world a pair's draws share until a procedural pair
/// moves on to its next world.
struct PairScene {
    pair: PairDraw,
    world: Option<World>,
    /// The randomiser's materials, then (procedural pairs) the boxes' style materials on top.
    materials: Vec<renderer::MaterialOverride>,
}

impl PairScene {
    fn new(pair: PairDraw, world: Option<World>) -> Self {
        let materials = match &world {
            Some(w) => pair.materials.iter().chain(&w.materials).cloned().collect(),
            None => pair.materials.clone(),
        };
        PairScene {
            pair,
            world,
            materials,
        }
    }
}

/// How one draw of a pair ended.
enum Attempt {
    /// It passed every check.
    Made(Box<MadePair>),
    /// It failed this check (drawn again).
    Rejected(Rejection),
}

/// An accepted draw's frames (silhouettes dropped), each view's visible share of the target
/// and its visible pixels.
type Checked = ([Frame; 2], [f64; 2], [u64; 2]);

/// Where the time of making pairs went (console summary and benchmark only).
#[derive(Debug, Clone, Default)]
pub struct MakeTimings {
    /// Renders of both views: colour, depth, ids and the target's silhouette.
    pub renders: Duration,
    /// Everything else (sampling, clearance, pixel statistics, labels).
    pub other: Duration,
}

/// Makes pairs of one dataset: owns the renderer and the uploaded scene.
pub struct PairMaker {
    scene: Scene,
    gpu_scene: GpuScene,
    renderer: Renderer,
    sampler: Sampler,
    obstacles: Obstacles,
    lighting: Lighting,
    full: RenderOptions,
    seed: u64,
    format: ImageFormat,
    randomizer: Randomizer,
    rooms: Option<ProceduralRooms>,
    optics: Optics,
    /// Accumulated timings.
    pub timings: MakeTimings,
}

/// The renderer-free half of a [`PairMaker`]: the scene with every object a pair can show
/// (the file's, the randomiser's distractors, the procedural rooms and pool), the sampler and
/// the plans that draw a pair. `parallax coco` needs its object list without a renderer.
pub struct PreparedScene {
    scene: Scene,
    sampler: Sampler,
    obstacles: Obstacles,
    optics: Optics,
    randomizer: Randomizer,
    rooms: Option<ProceduralRooms>,
}

impl PreparedScene {
    /// Check the recipe against `scene` and append the objects the run's recipe adds.
    pub fn new(mut scene: Scene, run: &RunParams) -> Result<Self> {
        // The recipe's lens at the run's size; without one the scene's (sensor fitted
        // horizontally, square pixels kept).
        let (width, height) = (run.image_size.width, run.image_size.height);
        let (intrinsics, _) =
            optics::lens_at_size(&run.recipe.lens, &scene.intrinsics, width, height)?;
        // A procedural scene has no objects of its own: its targets are the pool's, added below.
        let thesis = match run.recipe.procedural {
            None => Some(Sampler::new(&scene, &run.recipe, intrinsics)?),
            Some(_) => None,
        };
        let optics = Optics::new(
            &run.recipe,
            &scene,
            &run.scene.text,
            thesis.as_ref().map_or(&[][..], |s| s.targets()),
            width,
            height,
        )?;
        // Obstacles are the scene's own geometry: distractors are placed clear of the cameras.
        let obstacles = Obstacles::new(&scene);
        crate::randomize::lighting::check_light_budget(&scene.lighting, &run.recipe)
            .map_err(|e| Error::InvalidArgument(format!("{}: {e}", run.scene.source)))?;
        let base_dir = run.scene.base_dir();
        let randomizer = Randomizer::prepare(&run.recipe, &mut scene, &base_dir)?;
        // After the randomiser's plan: its material rules never select procedural objects.
        let rooms = ProceduralRooms::prepare(&run.recipe, &mut scene, &base_dir)?;
        let sampler = match (thesis, &rooms) {
            (Some(s), _) => s,
            (None, Some(v)) => Sampler::with_targets(&scene, &run.recipe, intrinsics, v.targets())?,
            (None, None) => {
                return Err(Error::InvalidArgument(
                    "recipe.procedural was not prepared".into(),
                ));
            }
        };
        Ok(Self {
            scene,
            sampler,
            obstacles,
            optics,
            randomizer,
            rooms,
        })
    }

    /// Every object a pair can show (instance id = object index + 1).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// Scene indices of the objects a pair may take as its target.
    pub fn targets(&self) -> &[usize] {
        self.sampler.targets()
    }
}

impl PairMaker {
    /// Upload the scene and prepare sampling for the run parameters.
    pub fn new(mut renderer: Renderer, scene: Scene, run: &RunParams) -> Result<Self> {
        let PreparedScene {
            scene,
            sampler,
            obstacles,
            optics,
            mut randomizer,
            mut rooms,
        } = PreparedScene::new(scene, run)?;
        // Textures in this order (the randomiser's, then the styles'), as the renderer's
        // texture slots were always assigned.
        randomizer.upload_textures(run.seed, &run.scene.base_dir(), &mut renderer)?;
        if let Some(v) = &mut rooms {
            v.upload_textures(run.seed, &mut renderer)?;
        }
        let gpu_scene = renderer.upload(&scene)?;
        let RenderSettings {
            msaa,
            shadows,
            shadow_map_size,
        } = run.render;
        // A procedural room renders the shadow map again every pair: it asks for a smaller one.
        let shadow_map_size = match &run.recipe.procedural {
            Some(p) => shadow_map_size.min(p.shadow_map_px),
            None => shadow_map_size,
        };
        let full = RenderOptions {
            msaa,
            shadows,
            shadow_map_size,
            passes: Passes::default(),
        };
        Ok(Self {
            obstacles,
            randomizer,
            rooms,
            optics,
            lighting: scene.lighting.clone(),
            scene,
            gpu_scene,
            renderer,
            sampler,
            full,
            seed: run.seed,
            format: run.image_format,
            timings: MakeTimings::default(),
        })
    }

    /// The scene as rendered: the file's objects, the randomiser's distractors and, with a
    /// `recipe.procedural`, every room and pool slot (instance id = object index + 1).
    pub fn scene(&self) -> &Scene {
        &self.scene
    }

    /// The renderer (for its adapter description).
    pub fn renderer(&self) -> &Renderer {
        &self.renderer
    }

    /// The sampler.
    pub fn sampler(&self) -> &Sampler {
        &self.sampler
    }

    /// Make pair `index`: draws from its own RNG until a draw passes every check.
    pub fn make(&mut self, index: u64) -> Result<MadePair> {
        let started = Instant::now();
        let renders0 = self.timings.renders;
        let result = self.make_inner(index);
        let rendering = self.timings.renders - renders0;
        self.timings.other += started.elapsed().saturating_sub(rendering);
        result
    }

    fn make_inner(&mut self, index: u64) -> Result<MadePair> {
        let validity = self.sampler.recipe().validity.clone();
        // With a sweep, dataset pair `index` re-renders camera pair `camera_pair` (same RNGs).
        let (camera_pair, value_index) = self.randomizer.split_index(index);
        let mut rng = sample_rng(self.seed, camera_pair);
        let mut random = randomize_rng(self.seed, camera_pair);
        let mut world_rng = procedural::procedural_rng(self.seed, camera_pair);
        let world = match &self.rooms {
            Some(v) => Some(v.draw_world(&self.scene, &mut world_rng)?),
            None => None,
        };
        let (slot, room) = match (&self.rooms, &world) {
            (Some(v), Some(w)) => (0, Some(v.light_room(w))),
            _ => {
                let slot = self.sampler.pair_target(camera_pair, &mut rng);
                let centre = self.sampler.target_center(slot);
                (slot, Room::around(&self.scene, centre))
            }
        };
        let ctx = PairContext {
            index,
            camera_pair,
            value_index,
            slot,
            validity: &validity,
        };
        let pair = self.draw_lit_pair(&ctx, room, world.as_ref(), &mut random)?;
        let mut scene = PairScene::new(pair, world);
        let mut rejections: BTreeMap<String, u32> = BTreeMap::new();
        let mut full = self.full.clone();
        for attempt_no in 1..=validity.max_attempts {
            // A procedural world where the camera ranges found no valid pair in
            // ATTEMPTS_PER_WORLD draws (a target in a narrow corner, say) is replaced by the
            // next world of the same stream, with its own lights and materials.
            if let Some(v) = &self.rooms
                && attempt_no > 1
                && (attempt_no - 1).is_multiple_of(ATTEMPTS_PER_WORLD)
            {
                let w = v.draw_world(&self.scene, &mut world_rng)?;
                let room = Some(v.light_room(&w));
                let pair = self.draw_lit_pair(&ctx, room, Some(&w), &mut random)?;
                scene = PairScene::new(pair, Some(w));
            }
            let rngs = (&mut rng, &mut random);
            match self.attempt(&ctx, attempt_no, &scene, &mut full, rngs, &mut rejections)? {
                Attempt::Made(made) => return Ok(*made),
                Attempt::Rejected(reason) => {
                    *rejections.entry(reason.name().to_string()).or_insert(0) += 1;
                }
            }
        }
        Err(Error::TooManyRejections {
            index,
            attempts: validity.max_attempts,
            rejections: rejections
                .iter()
                .map(|(k, v)| format!("{k}: {v}"))
                .collect::<Vec<_>>()
                .join(", "),
        })
    }

    /// The randomiser's draw of a pair's lights and materials (in `room`), with a procedural
    /// world's own lights added.
    fn draw_lit_pair(
        &self,
        ctx: &PairContext,
        room: Option<Room>,
        world: Option<&World>,
        random: &mut ChaCha8Rng,
    ) -> Result<PairDraw> {
        let mut pair = self.randomizer.draw_pair(
            &self.scene,
            &self.lighting,
            self.sampler.intrinsics(),
            self.sampler.recipe().baseline_m,
            room,
            ctx.camera_pair,
            ctx.value_index,
            random,
        )?;
        if let (Some(v), Some(w)) = (&self.rooms, world) {
            v.light_world(w, &mut pair.lighting)?;
        }
        Ok(pair)
    }

    /// One draw of a pair: cameras, the checks before rendering, both renders, the checks on
    /// the images; an accepted draw gets its sensor effects and label.
    fn attempt(
        &mut self,
        ctx: &PairContext,
        attempt_no: u32,
        scene: &PairScene,
        full: &mut RenderOptions,
        (rng, random): (&mut ChaCha8Rng, &mut ChaCha8Rng),
        rejections: &mut BTreeMap<String, u32>,
    ) -> Result<Attempt> {
        let (mut draw, approach) = self.draw_cameras(ctx, scene, rng)?;
        let attempt = self.randomizer.draw_attempt(&scene.pair, &mut draw, random);
        if let Some(reason) = self.geometry_rejection(ctx, scene.world.as_ref(), &draw) {
            return Ok(Attempt::Rejected(reason));
        }
        let (mut frames, fractions, visible_pixels) =
            match self.render_and_check(ctx, scene, &draw, &attempt, full)? {
                Ok(checked) => checked,
                Err(reason) => return Ok(Attempt::Rejected(reason)),
            };
        let sensor = optics::effects::apply_to_views(
            self.optics.sensor(),
            self.seed,
            ctx.camera_pair,
            &mut frames,
        )?;
        let mut label = self.label(
            ctx.index,
            &draw,
            attempt_no,
            std::mem::take(rejections),
            fractions,
            visible_pixels,
        )?;
        for (c, s) in label.cameras.iter_mut().zip(sensor.iter().flatten()) {
            c.sensor = Some(*s);
        }
        let pair = &scene.pair;
        label.lighting = LightingLabel::from(&pair.lighting);
        label.randomization = self.randomizer.label(&self.scene, pair, &attempt);
        label.sweep_value = pair.sweep.as_ref().map(|s| s.value);
        label.sweep = pair.sweep.clone();
        if let (Some(v), Some(w), Some(a)) = (&self.rooms, &scene.world, &approach) {
            label.procedural = Some(v.label(w, a));
        }
        Ok(Attempt::Made(Box::new(MadePair { label, frames })))
    }

    /// The cameras of one draw: around the calibration board, by a procedural world's
    /// approach, or by the thesis's sampling.
    fn draw_cameras(
        &self,
        ctx: &PairContext,
        scene: &PairScene,
        rng: &mut ChaCha8Rng,
    ) -> Result<(Draw, Option<Approach>)> {
        let pair = &scene.pair;
        Ok(match (self.optics.calibration(), &scene.world) {
            (Some(board), _) => (board.draw(ctx.slot, &pair.intrinsics, rng)?, None),
            (None, Some(w)) => {
                let (draw, a) = procedural::draw_cameras(
                    w,
                    self.sampler.recipe(),
                    rng,
                    pair.baseline_m,
                    &pair.intrinsics,
                    ctx.validity.camera_margin_m,
                )?;
                (draw, Some(a))
            }
            (None, None) => (
                self.sampler
                    .draw_with(ctx.slot, rng, pair.baseline_m, &pair.intrinsics)?,
                None,
            ),
        })
    }

    /// Checks 1 and (for procedural pairs, where a ray settles it) 4 before rendering.
    fn geometry_rejection(
        &self,
        ctx: &PairContext,
        world: Option<&World>,
        draw: &Draw,
    ) -> Option<Rejection> {
        let margin = ctx.validity.camera_margin_m;
        let Some(w) = world else {
            let scaled = Some((draw.target, draw.pivot, draw.scale));
            let inside = draw.cameras.iter().any(|c| {
                self.obstacles
                    .check(c.position_world(), margin, scaled)
                    .is_err()
            });
            return inside.then_some(Rejection::CameraInGeometry);
        };
        if let Some(reason) = procedural::rejection(w, &draw.cameras, margin) {
            return Some(reason);
        }
        // Check 4 before rendering where a ray settles it (procedural::sightline).
        let hidden = !self.optics.distorts()
            && draw
                .cameras
                .iter()
                .any(|c| !self.centre_ray_may_hit(c, draw, w));
        hidden.then_some(Rejection::TargetCentreHidden)
    }

    /// Render both views and run checks 2 to 5 on them: the frames (silhouettes dropped), each
    /// view's visible share of the target and its visible pixels, or why the draw fails.
    fn render_and_check(
        &mut self,
        ctx: &PairContext,
        scene: &PairScene,
        draw: &Draw,
        attempt: &AttemptDraw,
        full: &mut RenderOptions,
    ) -> Result<std::result::Result<Checked, Rejection>> {
        let validity = ctx.validity;
        let owned = match &scene.world {
            Some(_) => None,
            None => Some(self.randomizer.transforms_and_visibility(
                &self.scene,
                draw.object_transforms(&self.scene),
                attempt,
            )),
        };
        let (transforms, vis): (Option<&[glam::Mat4]>, Option<&[bool]>) =
            match (&scene.world, &owned) {
                (Some(w), _) => (Some(&w.transforms), Some(&w.visible)),
                (None, Some((t, v))) => (t.as_deref(), v.as_deref()),
                (None, None) => (None, None),
            };
        let target_id = (draw.target + 1) as u16;

        // Both views back to back: the renderer reuses the sun's shadow map.
        full.passes.silhouette = Some(draw.target);
        let t = Instant::now();
        let lit = (&scene.pair.lighting, scene.materials.as_slice());
        let f1 = self.render(&draw.cameras[0], full, transforms, vis, lit)?;
        let f2 = self.render(&draw.cameras[1], full, transforms, vis, lit)?;
        self.timings.renders += t.elapsed();
        let mut frames = [f1, f2];
        // The silhouettes are only the reference for these counts: not kept in the pair.
        let silhouette_pixels = frames
            .each_mut()
            .map(|f| count(&std::mem::take(&mut f.silhouette), target_id));
        if silhouette_pixels
            .iter()
            .any(|&n| n < u64::from(validity.min_target_pixels))
        {
            return Ok(Err(Rejection::TargetTooSmall));
        }
        let visible_pixels = [
            count(&frames[0].ids, target_id),
            count(&frames[1].ids, target_id),
        ];
        let fractions = [0, 1].map(|k| visible_pixels[k] as f64 / silhouette_pixels[k] as f64);
        if fractions
            .iter()
            .any(|f| 100.0 * (1.0 - f) > validity.max_occluded_percent)
        {
            return Ok(Err(Rejection::TargetOccluded));
        }
        if (0..2)
            .any(|k| !centre_on_target(&self.optics, &draw.cameras[k], &frames[k], draw, target_id))
        {
            return Ok(Err(Rejection::TargetCentreHidden));
        }
        if let Some(board) = self.optics.calibration() {
            let project = |c: &Camera, p| self.optics.project(c, p);
            if (0..2).any(|k| !board.corners_visible(draw, &draw.cameras[k], &frames[k], project)) {
                return Ok(Err(Rejection::BoardCornerNotVisible));
            }
        }
        Ok(Ok((frames, fractions, visible_pixels)))
    }

    /// False when the ray through the pixel where the target centre projects misses the
    /// target's mesh (or that pixel is outside the image): the centre pixel cannot show the
    /// target. True means "render and see".
    fn centre_ray_may_hit(
        &self,
        camera: &Camera,
        draw: &Draw,
        world: &procedural::world::World,
    ) -> bool {
        let Some(px) = self.optics.project(camera, draw.target_center) else {
            return false;
        };
        let pixel = glam::DVec2::new(px.x.round(), px.y.round());
        let i = &camera.intrinsics;
        if pixel.x < 0.0
            || pixel.y < 0.0
            || pixel.x >= f64::from(i.width)
            || pixel.y >= f64::from(i.height)
        {
            return false;
        }
        let (Some(object), Some(transform)) = (
            self.scene.objects.get(draw.target),
            world.transforms.get(draw.target),
        ) else {
            return true;
        };
        procedural::sightline::pixel_ray_hits(camera, pixel, &object.meshes, *transform)
    }

    fn render(
        &mut self,
        camera: &Camera,
        options: &RenderOptions,
        transforms: Option<&[glam::Mat4]>,
        visible: Option<&[bool]>,
        (lighting, materials): (&Lighting, &[renderer::MaterialOverride]),
    ) -> Result<Frame> {
        let (renderer, gpu_scene) = (&mut self.renderer, &self.gpu_scene);
        // With a lens: a pinhole margin render, warped to the distorted image.
        self.optics.render_view(camera, |camera| {
            let view = View {
                camera,
                lighting,
                options,
                object_transforms: transforms,
                visible,
                materials,
            };
            Ok(renderer.render(gpu_scene, &view)?)
        })
    }

    fn label(
        &self,
        index: u64,
        draw: &Draw,
        attempts: u32,
        rejections: BTreeMap<String, u32>,
        fractions: [f64; 2],
        pixels: [u64; 2],
    ) -> Result<PairLabel> {
        let paths = PairPaths::new(index, self.format);
        let recipe = self.sampler.recipe();
        let parallel = recipe.rig == RigKind::Parallel;
        let disparity = optics::writes_disparity(recipe);
        let cameras: Vec<CameraLabel> = (0..2)
            .map(|k| {
                let mut c = CameraLabel::new(
                    &draw.cameras[k],
                    draw.target_center,
                    [
                        paths.images[k].clone(),
                        paths.depth[k].clone(),
                        paths.ids[k].clone(),
                    ],
                );
                c.visible_fraction = fractions[k];
                c.target_pixels = pixels[k];
                // The distorted image's pixel labels: OpenCV's projectPoints(K, dist_coeffs).
                if self.optics.distorts() {
                    c.dist_coeffs = self.optics.dist().to_opencv();
                    if let Some(px) = self.optics.project(&draw.cameras[k], draw.target_center) {
                        c.target_pixel = px.to_array();
                    }
                }
                if let Some(corners) = self
                    .optics
                    .calibration()
                    .and_then(|b| b.corners_world(draw.target))
                {
                    let project = |p| {
                        self.optics
                            .project(&draw.cameras[k], p)
                            .map_or([f64::NAN; 2], |px| px.to_array())
                    };
                    c.board_corners_px = Some(corners.iter().map(|&p| project(p)).collect());
                }
                if disparity {
                    c.disparity = Some(paths.disparity_png[k].clone());
                    c.disparity_pfm = Some(paths.disparity_pfm[k].clone());
                }
                c
            })
            .collect();
        let (r, t) = draw.relative_pose();
        let b = draw.target_bounds;
        let extent = b.max - b.min;
        let calibration = match self.optics.calibration() {
            Some(board) => board.label(draw)?,
            None => None,
        };
        let kind = if calibration.is_some() {
            "calibration"
        } else if parallel {
            "parallel"
        } else {
            "converged"
        };
        Ok(PairLabel {
            schema: PAIR_SCHEMA.into(),
            index,
            seed: self.seed,
            conventions: CONVENTIONS.into(),
            target: TargetLabel {
                name: self.scene.objects[draw.target].name.clone(),
                id: (draw.target + 1) as u16,
                center_world: draw.target_center.to_array(),
                size_m: extent.max_element(),
                extent_m: extent.to_array(),
                scale: draw.scale,
            },
            rig: RigLabel {
                kind: kind.into(),
                baseline_m: (draw.cameras[1].position_world() - draw.cameras[0].position_world())
                    .length(),
                r_2_from_1: scenes::camera::rows(r),
                t_2_from_1: t.to_array(),
            },
            distance_m: cameras[1].distance_m,
            cameras,
            lighting: LightingLabel::from(&self.lighting),
            attempts,
            rejections,
            randomization: None,
            sweep_value: None,
            sweep: None,
            calibration,
            procedural: None,
        })
    }
}

fn count(ids: &[u16], id: u16) -> u64 {
    ids.iter().filter(|&&v| v == id).count() as u64
}

/// Whether the target centre projects (through the lens) onto a target pixel of `frame`.
fn centre_on_target(optics: &Optics, camera: &Camera, frame: &Frame, draw: &Draw, id: u16) -> bool {
    let Some(px) = optics.project(camera, draw.target_center) else {
        return false;
    };
    let (u, v) = (px.x.round(), px.y.round());
    if u < 0.0 || v < 0.0 || u >= f64::from(frame.width) || v >= f64::from(frame.height) {
        return false;
    }
    frame.ids.get(frame.index(u as u32, v as u32)) == Some(&id)
}

/// Every file of a made pair as (relative path, bytes), the label last (it marks the pair as
/// complete for `--resume`).
pub fn encode_pair(pair: &MadePair, run: &RunParams) -> Result<Vec<(String, Vec<u8>)>> {
    let label = &pair.label;
    let (w, h) = (run.image_size.width, run.image_size.height);
    let colour = |rgb: &[u8], width: u32| match run.image_format {
        ImageFormat::Png => encode::png_rgb8(rgb, width, h),
        ImageFormat::Jpeg => encode::jpeg_rgb8(rgb, width, h, run.jpeg_quality),
    };
    let mut files = Vec::with_capacity(11);
    for (frame, cam) in pair.frames.iter().zip(&label.cameras) {
        files.push((cam.image.clone(), colour(&frame.rgb, w)?));
        files.push((cam.depth.clone(), encode::exr_depth(&frame.depth, w, h)?));
        files.push((cam.ids.clone(), encode::png_gray16(&frame.ids, w, h)?));
        if let (Some(png), Some(pfm)) = (&cam.disparity, &cam.disparity_pfm) {
            let d = encode::disparity_from_depth(&frame.depth, cam.k[0][0], label.rig.baseline_m);
            files.push((
                png.clone(),
                encode::png_gray16(&encode::kitti_disparity(&d), w, h)?,
            ));
            files.push((pfm.clone(), encode::pfm(&d, w, h)?));
        }
    }
    if run.side_by_side {
        let both = encode::side_by_side(&pair.frames[0].rgb, &pair.frames[1].rgb, w, h)?;
        files.push((
            PairPaths::new(label.index, run.image_format).side_by_side,
            colour(&both, 2 * w)?,
        ));
    }
    files.push((
        PairPaths::new(label.index, run.image_format).label,
        crate::label::label_bytes(label)?,
    ));
    Ok(files)
}

/// Relative paths of every file pair `index` has under `run`, in [`encode_pair`]'s order.
pub fn pair_files(index: u64, run: &RunParams) -> Vec<String> {
    let p = PairPaths::new(index, run.image_format);
    let disparity = optics::writes_disparity(&run.recipe);
    let mut files = Vec::new();
    for k in 0..2 {
        files.extend([p.images[k].clone(), p.depth[k].clone(), p.ids[k].clone()]);
        if disparity {
            files.extend([p.disparity_png[k].clone(), p.disparity_pfm[k].clone()]);
        }
    }
    if run.side_by_side {
        files.push(p.side_by_side.clone());
    }
    files.push(p.label);
    files
}
