//! Calibration datasets: cameras posed around a checkerboard target (recipe section
//! `calibration`), and the board's inner corners in every label.
//!
//! Each of the two cameras of a pair gets its own pose (two independent calibration views per
//! label), drawn from the pair's camera RNG in this order per camera: distance, tilt, azimuth,
//! roll, aim offset along the board's X, aim offset along its Y. Angles go through `libm`, so
//! poses (and labels) are the same on every platform. See [`scenes::recipe::CalibrationPoses`]
//! for the geometry.

use glam::{DMat3, DMat4, DVec3};
use rand_chacha::ChaCha8Rng;
use renderer::Frame;
use scenes::assets::checkerboard::{self, CheckerboardSpec};
use scenes::recipe::{CalibrationPoses, Recipe, RigKind, ScaleVariation};
use scenes::scene_file::SceneFile;
use scenes::{Camera, Intrinsics, Scene};
use serde::{Deserialize, Serialize};

use crate::clearance::Aabb;
use crate::error::{Error, Result};
use crate::randomize::draw::draw;
use crate::sampling::Draw;

/// Labelled corners keep at least this distance from the image border, pixels (corner
/// detectors need a neighbourhood).
pub const CORNER_MARGIN_PX: f64 = 2.0;

/// The board part of a pair label (`calibration`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CalibrationLabel {
    /// Name of the board object.
    pub board: String,
    /// Inner corners per row (OpenCV `patternSize.width`).
    pub inner_cols: u32,
    /// Inner corners per column (OpenCV `patternSize.height`).
    pub inner_rows: u32,
    /// Side of one square, metres.
    pub square_m: f64,
    /// Inner corners in world coordinates, row-major (left to right, top to bottom).
    pub corners_world: Vec<[f64; 3]>,
    /// The same corners as OpenCV object points `(c·s, r·s, 0)`, row-major.
    pub object_points: Vec<[f64; 3]>,
}

/// One board target.
#[derive(Debug, Clone)]
struct Board {
    object: usize,
    name: String,
    spec: CheckerboardSpec,
    /// Board frame → world (object transform).
    to_world: DMat4,
    bounds: Aabb,
    corners_world: Vec<DVec3>,
}

/// The boards of a calibration dataset and how cameras are posed around them.
#[derive(Debug, Clone)]
pub struct BoardTarget {
    poses: CalibrationPoses,
    /// One per sampler target, same order.
    boards: Vec<Board>,
}

impl BoardTarget {
    /// Find every target's checkerboard in the scene file text; each target must be a
    /// `builtin:checkerboard` object.
    pub fn new(
        recipe: &Recipe,
        poses: &CalibrationPoses,
        scene: &Scene,
        scene_text: &str,
        targets: &[usize],
    ) -> Result<Self> {
        poses.validate().map_err(Error::InvalidArgument)?;
        if recipe.rig != RigKind::Converged {
            return Err(Error::InvalidArgument(
                "recipe.calibration poses each camera itself: remove recipe.rig (\"parallel\" does not apply)".into(),
            ));
        }
        if recipe.target_scale != ScaleVariation::None {
            return Err(Error::InvalidArgument(
                "recipe.calibration: a board has the size its scene file states; remove recipe.target_scale".into(),
            ));
        }
        let file: SceneFile = serde_json::from_str(scene_text).map_err(|e| {
            Error::InvalidArgument(format!(
                "recipe.calibration needs a scene file with a {} object ({e})",
                checkerboard::MESH_NAME
            ))
        })?;
        let mut boards = Vec::with_capacity(targets.len());
        for &object in targets {
            let o = &scene.objects[object];
            let spec = file
                .objects
                .iter()
                .find(|s| s.name == o.name && s.mesh == checkerboard::MESH_NAME)
                .map(|s| s.checkerboard.unwrap_or_default())
                .ok_or_else(|| {
                    Error::InvalidArgument(format!(
                        "recipe.calibration: target {:?} is not a {} object; list the board in recipe.targets.objects",
                        o.name,
                        checkerboard::MESH_NAME
                    ))
                })?;
            let (lo, hi) = o.world_bounds().ok_or_else(|| {
                Error::InvalidArgument(format!("board {:?} has no vertices", o.name))
            })?;
            let to_world = o.transform.as_dmat4();
            let corners_world = checkerboard::inner_corners_f64(&spec)?
                .into_iter()
                .map(|p| to_world.transform_point3(DVec3::from_array(p)))
                .collect();
            boards.push(Board {
                object,
                name: o.name.clone(),
                spec,
                to_world,
                bounds: Aabb {
                    min: lo.as_dvec3(),
                    max: hi.as_dvec3(),
                },
                corners_world,
            });
        }
        Ok(Self {
            poses: poses.clone(),
            boards,
        })
    }

    /// Draw the two cameras of one attempt for target `slot` (a position in the sampler's
    /// targets) with intrinsics `k`.
    pub fn draw(&self, slot: usize, k: &Intrinsics, rng: &mut ChaCha8Rng) -> Result<Draw> {
        let b = &self.boards[slot];
        let cameras = [self.pose(b, k, rng)?, self.pose(b, k, rng)?];
        let centre = (b.bounds.min + b.bounds.max) / 2.0;
        Ok(Draw {
            target: b.object,
            scale: 1.0,
            pivot: DVec3::new(centre.x, centre.y, b.bounds.min.z),
            target_bounds: b.bounds,
            target_center: centre,
            thesis_positions: [cameras[0].position_world(), cameras[1].position_world()],
            cameras,
        })
    }

    fn pose(&self, b: &Board, k: &Intrinsics, rng: &mut ChaCha8Rng) -> Result<Camera> {
        let p = &self.poses;
        let distance = draw(&p.distance_m, rng);
        let tilt = draw(&p.tilt_deg, rng).to_radians();
        let azimuth = draw(&p.azimuth_deg, rng).to_radians();
        let roll = draw(&p.roll_deg, rng).to_radians();
        let (ox, oy) = (draw(&p.aim_offset, rng), draw(&p.aim_offset, rng));
        let m = &b.to_world;
        let (ex, ey) = (m.transform_vector3(DVec3::X), m.transform_vector3(DVec3::Y));
        let (bx, by, normal) = (ex.normalize(), ey.normalize(), ex.cross(ey).normalize());
        let [w, h] = b.spec.board_size();
        let aim = m.transform_point3(DVec3::new(
            ox * f64::from(w) / 2.0,
            oy * f64::from(h) / 2.0,
            0.0,
        ));
        let dir = normal * libm::cos(tilt)
            + (bx * libm::cos(azimuth) + by * libm::sin(azimuth)) * libm::sin(tilt);
        let eye = aim + dir * distance;
        // Optical axis toward the aim point; image "up" (−y) along the board's +Y before roll.
        let z = -dir;
        let up = -by;
        let y = (up - z * up.dot(z)).normalize();
        let x = y.cross(z);
        let (s, c) = (libm::sin(roll), libm::cos(roll));
        let (x, y) = (x * c + y * s, y * c - x * s);
        if !(x.is_finite() && y.is_finite() && eye.is_finite()) {
            return Err(Error::InvalidArgument(format!(
                "calibration pose of board {:?} is degenerate (distance {distance}, tilt {tilt} rad)",
                b.name
            )));
        }
        let r = DMat3::from_cols(x, y, z).transpose();
        Ok(Camera {
            intrinsics: *k,
            r_world_to_cam: r,
            t_world_to_cam: -(r * eye),
        })
    }

    /// Inner corners in the world of the board that is scene object `object` (a draw's
    /// `target`), row-major; `None` for an object that is not one of the boards.
    pub fn corners_world(&self, object: usize) -> Option<&[DVec3]> {
        self.board_of(object).map(|b| b.corners_world.as_slice())
    }

    fn board_of(&self, object: usize) -> Option<&Board> {
        self.boards.iter().find(|b| b.object == object)
    }

    /// Whether every inner corner of the draw's board projects (through `project`) inside
    /// `frame` with `CORNER_MARGIN_PX` to spare, onto a pixel showing the board.
    pub fn corners_visible(
        &self,
        draw: &Draw,
        camera: &Camera,
        frame: &Frame,
        project: impl Fn(&Camera, DVec3) -> Option<glam::DVec2>,
    ) -> bool {
        let Some(b) = self.board_of(draw.target) else {
            return false;
        };
        let id = (draw.target + 1) as u16;
        let (w, h) = (f64::from(frame.width), f64::from(frame.height));
        b.corners_world.iter().all(|&p| {
            let Some(px) = project(camera, p) else {
                return false;
            };
            let m = CORNER_MARGIN_PX;
            if !(px.x >= m && px.y >= m && px.x <= w - 1.0 - m && px.y <= h - 1.0 - m) {
                return false;
            }
            frame
                .ids
                .get(frame.index(px.x.round() as u32, px.y.round() as u32))
                == Some(&id)
        })
    }

    /// The pair-level label of the draw's board.
    pub fn label(&self, draw: &Draw) -> Result<Option<CalibrationLabel>> {
        let Some(b) = self.board_of(draw.target) else {
            return Ok(None);
        };
        Ok(Some(CalibrationLabel {
            board: b.name.clone(),
            inner_cols: b.spec.inner_cols,
            inner_rows: b.spec.inner_rows,
            square_m: b.spec.square_m_f64(),
            corners_world: b.corners_world.iter().map(|p| p.to_array()).collect(),
            object_points: checkerboard::opencv_object_points(&b.spec)?,
        }))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sampling::sample_rng;

    const SCENE: &str = r#"{
        "camera": {"width": 160, "height": 120, "focal_px": 130},
        "objects": [
            {"name": "board", "mesh": "builtin:checkerboard", "position": [0, 0, 1],
             "quaternion": [0.5, 0.5, 0.5, 0.5],
             "checkerboard": {"inner_cols": 7, "inner_rows": 5, "square_m": 0.04, "border_m": 0.02}},
            {"name": "cube", "mesh": "builtin:monkey-head", "position": [3, 0, 1]}
        ],
        "recipe": {"targets": {"objects": ["board"]}, "calibration": {}}
    }"#;

    fn setup() -> (scenes::SceneDocument, BoardTarget) {
        let doc = scenes::load_scene_str(SCENE, "calibration-test.json", std::path::Path::new("."))
            .unwrap();
        let poses = doc.recipe.calibration.clone().unwrap();
        let target = BoardTarget::new(&doc.recipe, &poses, &doc.scene, SCENE, &[0]).unwrap();
        (doc, target)
    }

    #[test]
    fn board_corners_are_placed_by_the_object_transform() {
        let (_, t) = setup();
        let c = t.corners_world(0).unwrap();
        assert_eq!(c.len(), 35);
        // The quaternion turns the board's +X to world +Y and its normal +Z to world +X.
        assert!(
            (c[0] - DVec3::new(0.0, -0.12, 1.08)).length() < 1e-6,
            "{}",
            c[0]
        );
        assert!((c[1] - c[0] - DVec3::new(0.0, 0.04, 0.0)).length() < 1e-6);
        assert!((c[7] - c[0] - DVec3::new(0.0, 0.0, -0.04)).length() < 1e-6);
        let draw = t
            .draw(
                0,
                &Intrinsics::centred(160, 120, 130.0),
                &mut sample_rng(0, 0),
            )
            .unwrap();
        let label = t.label(&draw).unwrap().unwrap();
        assert_eq!(
            (label.inner_cols, label.inner_rows, label.square_m),
            (7, 5, 0.04)
        );
        assert_eq!(label.object_points[8], [0.04, 0.04, 0.0]);
    }

    #[test]
    fn poses_follow_the_distributions_and_look_at_the_front() {
        let (doc, t) = setup();
        let k = Intrinsics::centred(160, 120, 130.0);
        let p = CalibrationPoses::default();
        let normal = DVec3::X;
        let centre = DVec3::new(0.0, 0.0, 1.0);
        for i in 0..300 {
            let d = t.draw(0, &k, &mut sample_rng(4, i)).unwrap();
            for cam in &d.cameras {
                let eye = cam.position_world();
                let axis = cam.r_world_to_cam.row(2);
                // In front of the board, looking at it, within the tilt and distance ranges
                // (aim offsets move the aim point by up to a quarter board).
                assert!((eye - centre).dot(normal) > 0.0, "{eye}");
                assert!(
                    axis.dot(-normal) >= (40f64 + 1e-9).to_radians().cos(),
                    "tilt {axis}"
                );
                let along = (eye - centre).dot(-axis);
                assert!(along > 0.25 && along < 0.75, "distance {along}");
                let r = cam.r_world_to_cam;
                assert!(
                    (r * r.transpose()).abs_diff_eq(DMat3::IDENTITY, 1e-12)
                        && r.determinant() > 0.0
                );
                // Board +Y (world +Z here) is "up" in the image up to the roll (±15°).
                let up = -r.row(1);
                let up_in_plane = (DVec3::Z - axis * DVec3::Z.dot(axis)).normalize();
                assert!(up.dot(up_in_plane) >= 15f64.to_radians().cos() - 1e-9);
            }
            assert_ne!(d.cameras[0], d.cameras[1], "independent poses");
        }
        assert!(p.validate().is_ok());
        assert_eq!(doc.scene.objects[0].name, "board");
    }

    #[test]
    fn non_board_targets_and_the_parallel_rig_are_refused() {
        let (doc, _) = setup();
        let poses = CalibrationPoses::default();
        let err = BoardTarget::new(&doc.recipe, &poses, &doc.scene, SCENE, &[1])
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("\"cube\"") && err.contains("builtin:checkerboard"),
            "{err}"
        );
        let parallel = Recipe {
            rig: RigKind::Parallel,
            ..doc.recipe.clone()
        };
        let err = BoardTarget::new(&parallel, &poses, &doc.scene, SCENE, &[0])
            .unwrap_err()
            .to_string();
        assert!(err.contains("parallel"), "{err}");
    }
}
