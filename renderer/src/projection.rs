//! OpenCV camera → wgpu clip space.
//!
//! Framebuffer pixel `u` spans `[u, u+1)`, so the OpenCV pixel centre `u` (centre of pixel 0 at 0)
//! sits at framebuffer `x = u + 0.5`: `x_ndc = 2(u+0.5)/W − 1`, `y_ndc = 1 − 2(v+0.5)/H`.
//! Depth uses reversed, infinite-far Z (`z_ndc = near / z`, depth test `Greater`): the depth
//! buffer only resolves visibility; depth labels come from interpolated camera-space z.

use glam::{DMat4, DVec4, Mat4};
use scenes::Camera;

/// Nearest rendered distance along the optical axis, metres.
pub const NEAR_PLANE: f64 = 0.05;

/// Camera frame (OpenCV axes) → clip space, honouring fx ≠ fy and any principal point.
pub fn projection(camera: &Camera) -> DMat4 {
    let i = &camera.intrinsics;
    let (w, h) = (f64::from(i.width), f64::from(i.height));
    // clip = (a·x + b·z, c·y + d·z, near, z); dividing by w = z gives the NDC formulas above.
    let a = 2.0 * i.fx / w;
    let b = 2.0 * (i.cx + 0.5) / w - 1.0;
    let c = -2.0 * i.fy / h;
    let d = 1.0 - 2.0 * (i.cy + 0.5) / h;
    DMat4::from_cols(
        DVec4::new(a, 0.0, 0.0, 0.0),
        DVec4::new(0.0, c, 0.0, 0.0),
        DVec4::new(b, d, 0.0, 1.0),
        DVec4::new(0.0, 0.0, NEAR_PLANE, 0.0),
    )
}

/// World → camera frame as a 4×4 matrix (`p_cam = R p_world + t`).
pub fn world_to_camera(camera: &Camera) -> DMat4 {
    let r = camera.r_world_to_cam;
    let t = camera.t_world_to_cam;
    DMat4::from_cols(
        r.x_axis.extend(0.0),
        r.y_axis.extend(0.0),
        r.z_axis.extend(0.0),
        t.extend(1.0),
    )
}

/// Object → camera frame, composed in f64 so large world offsets do not cost depth precision.
pub fn model_view(camera: &Camera, model: &Mat4) -> DMat4 {
    world_to_camera(camera) * model.as_dmat4()
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DVec2, DVec3};
    use scenes::Intrinsics;

    /// NDC of a world point through our matrices, mapped back to OpenCV pixel coordinates.
    fn pixel_via_clip(camera: &Camera, p: DVec3) -> (DVec2, f64) {
        let clip = projection(camera) * world_to_camera(camera) * p.extend(1.0);
        let ndc = clip.truncate() / clip.w;
        let (w, h) = (
            f64::from(camera.intrinsics.width),
            f64::from(camera.intrinsics.height),
        );
        let u = (ndc.x + 1.0) / 2.0 * w - 0.5;
        let v = (1.0 - ndc.y) / 2.0 * h - 0.5;
        (DVec2::new(u, v), ndc.z)
    }

    #[test]
    fn clip_space_reproduces_opencv_projection_with_off_centre_principal_point() {
        let intrinsics = Intrinsics {
            width: 317,
            height: 239,
            fx: 300.0,
            fy: 210.0,
            cx: 120.25,
            cy: 150.5,
        };
        let camera = Camera::look_at(
            intrinsics,
            DVec3::new(-1.0, 0.5, 1.2),
            DVec3::new(3.0, -0.2, 0.4),
        )
        .unwrap();
        for p in [
            DVec3::new(3.0, -0.2, 0.4),
            DVec3::new(2.0, 0.7, 1.5),
            DVec3::new(5.0, -1.5, -0.3),
        ] {
            let expected = camera.project(p).unwrap();
            let (got, z_ndc) = pixel_via_clip(&camera, p);
            assert!((got - expected).length() < 1e-9, "{got} vs {expected}");
            let z = camera.world_to_cam(p).z;
            assert!((z_ndc - NEAR_PLANE / z).abs() < 1e-12);
        }
    }
}
