//! Camera jitter: aim errors (yaw, pitch, roll) applied after aiming, focal-length scale and
//! baseline, as a hand-flown drone never aims or spaces its photos perfectly.
//!
//! Angles turn the camera about its own OpenCV axes: yaw about y (positive turns the view to
//! the right), pitch about x (positive tilts it up), roll about z (positive turns the camera
//! clockwise as seen from behind, so the picture content turns counter-clockwise). The
//! rotation is yaw, then pitch, then roll (intrinsic): `R' = (Ry·Rx·Rz)ᵀ · R`, camera centre
//! unchanged.

use glam::{DMat3, DVec3};
use rand_chacha::ChaCha8Rng;
use scenes::Camera;
use scenes::recipe::randomize::CameraJitter;
use serde::{Deserialize, Serialize};

use super::draw::draw_opt;

/// Aim error of one camera, degrees.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct AimJitter {
    /// About camera y, positive = to the right.
    pub yaw_deg: f64,
    /// About camera x, positive = up.
    pub pitch_deg: f64,
    /// About camera z, positive = camera clockwise seen from behind.
    pub roll_deg: f64,
}

impl AimJitter {
    /// Draw yaw, pitch, roll (each only when given).
    pub fn draw(j: &CameraJitter, rng: &mut ChaCha8Rng) -> Self {
        Self {
            yaw_deg: draw_opt(&j.yaw_deg, rng).unwrap_or(0.0),
            pitch_deg: draw_opt(&j.pitch_deg, rng).unwrap_or(0.0),
            roll_deg: draw_opt(&j.roll_deg, rng).unwrap_or(0.0),
        }
    }

    /// The camera-body rotation (columns: the new camera axes in the old camera frame).
    pub fn body_rotation(&self) -> DMat3 {
        let rot = |deg: f64| {
            let a = deg.to_radians();
            (libm::sin(a), libm::cos(a))
        };
        let (sy, cy) = rot(self.yaw_deg);
        let (sp, cp) = rot(self.pitch_deg);
        let (sr, cr) = rot(self.roll_deg);
        let ry = DMat3::from_cols(DVec3::new(cy, 0.0, -sy), DVec3::Y, DVec3::new(sy, 0.0, cy));
        // Positive pitch tilts the optical axis toward −y (up in the image).
        let rx = DMat3::from_cols(DVec3::X, DVec3::new(0.0, cp, sp), DVec3::new(0.0, -sp, cp));
        let rz = DMat3::from_cols(DVec3::new(cr, sr, 0.0), DVec3::new(-sr, cr, 0.0), DVec3::Z);
        // Intrinsic order: yaw in the original frame, pitch about the new x, roll about the newest z.
        ry * rx * rz
    }

    /// The camera turned by this jitter about its own centre.
    pub fn apply(&self, camera: &Camera) -> Camera {
        let centre = camera.position_world();
        let r = self.body_rotation().transpose() * camera.r_world_to_cam;
        Camera {
            intrinsics: camera.intrinsics,
            r_world_to_cam: r,
            t_world_to_cam: -(r * centre),
        }
    }

    /// Whether every angle is zero.
    pub fn is_zero(&self) -> bool {
        self.yaw_deg == 0.0 && self.pitch_deg == 0.0 && self.roll_deg == 0.0
    }
}

/// Turn a parallel (rectified) rig as a whole: both cameras get the same jitter and are
/// re-placed at ± baseline/2 along the new camera x about the rig centre, so the pair stays
/// rectified.
pub fn jitter_parallel_rig(cameras: &[Camera; 2], jitter: &AimJitter) -> [Camera; 2] {
    let (p1, p2) = (cameras[0].position_world(), cameras[1].position_world());
    let centre = (p1 + p2) / 2.0;
    let half = (p2 - p1).length() / 2.0;
    let turned = jitter.apply(&cameras[0]);
    let right = turned.r_world_to_cam.row(0);
    let at = |eye: DVec3| Camera {
        t_world_to_cam: -(turned.r_world_to_cam * eye),
        ..turned
    };
    [at(centre - right * half), at(centre + right * half)]
}

#[cfg(test)]
mod tests {
    use super::*;
    use scenes::Intrinsics;

    fn camera() -> Camera {
        Camera::look_at(
            Intrinsics::centred(64, 48, 50.0),
            DVec3::new(0.0, 0.0, 1.0),
            DVec3::new(5.0, 0.0, 1.0),
        )
        .unwrap()
    }

    #[test]
    fn each_angle_turns_the_view_the_documented_way() {
        let c = camera();
        let ahead = DVec3::new(5.0, 0.0, 1.0);
        let turned = |yaw, pitch, roll| {
            AimJitter {
                yaw_deg: yaw,
                pitch_deg: pitch,
                roll_deg: roll,
            }
            .apply(&c)
        };
        // Yaw right: a point straight ahead now appears left of the centre (u < cx).
        let p = turned(5.0, 0.0, 0.0).project(ahead).unwrap();
        assert!(p.x < 31.5 - 1.0 && (p.y - 23.5).abs() < 1e-9, "{p}");
        // Pitch up: it appears below the centre (v > cy).
        let p = turned(0.0, 5.0, 0.0).project(ahead).unwrap();
        assert!(p.y > 23.5 + 1.0 && (p.x - 31.5).abs() < 1e-9, "{p}");
        // The angle between old and new optical axes equals the jitter.
        let t = turned(3.0, 4.0, 0.0);
        let cos = c.r_world_to_cam.row(2).dot(t.r_world_to_cam.row(2));
        let expected = 3f64.to_radians().cos() * 4f64.to_radians().cos();
        assert!((cos - expected).abs() < 1e-12);
        // Roll keeps the optical axis; a point right of the centre moves up.
        let right_of = DVec3::new(5.0, -1.0, 1.0);
        let p0 = c.project(right_of).unwrap();
        let p = turned(0.0, 0.0, 10.0).project(right_of).unwrap();
        assert!(p0.x > 31.5 && (p0.y - 23.5).abs() < 1e-9);
        assert!(
            p.y < 23.5,
            "camera clockwise → content counter-clockwise (up on the right): {p}"
        );
        // Rotation stays orthonormal and the centre stays put.
        let t = turned(7.0, -3.0, 20.0);
        assert!(
            (t.r_world_to_cam * t.r_world_to_cam.transpose()).abs_diff_eq(DMat3::IDENTITY, 1e-12)
        );
        assert!((t.position_world() - c.position_world()).length() < 1e-12);
    }

    #[test]
    fn a_jittered_parallel_rig_stays_rectified() {
        let c = camera();
        let right = c.r_world_to_cam.row(0);
        let pair = [
            Camera {
                t_world_to_cam: -(c.r_world_to_cam * (c.position_world() - right * 0.5)),
                ..c
            },
            Camera {
                t_world_to_cam: -(c.r_world_to_cam * (c.position_world() + right * 0.5)),
                ..c
            },
        ];
        let j = AimJitter {
            yaw_deg: 4.0,
            pitch_deg: -2.0,
            roll_deg: 6.0,
        };
        let [a, b] = jitter_parallel_rig(&pair, &j);
        let r = b.r_world_to_cam * a.r_world_to_cam.transpose();
        assert!(r.abs_diff_eq(DMat3::IDENTITY, 1e-12));
        let t = b.t_world_to_cam - r * a.t_world_to_cam;
        assert!((t - DVec3::new(-1.0, 0.0, 0.0)).length() < 1e-9, "{t}");
    }
}
