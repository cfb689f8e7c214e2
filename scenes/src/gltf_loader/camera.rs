//! The camera nodes of a glTF file and the render camera each one gives.

use glam::Mat4;

/// A node of the file that carries a camera.
#[derive(Debug, Clone, PartialEq)]
pub struct CameraNode {
    /// Node index in the file.
    pub node: usize,
    /// Node name, if it has one.
    pub name: Option<String>,
    /// Node → world transform in our Z-up world; the glTF camera looks down its −Z axis with
    /// +Y up.
    pub transform: Mat4,
    /// The camera's projection.
    pub projection: CameraProjection,
}

/// A glTF camera's projection.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum CameraProjection {
    /// Perspective: vertical field of view (radians) and optional width / height ratio.
    Perspective {
        /// Vertical field of view, radians, in (0, π).
        yfov: f64,
        /// Width / height of the field of view; `None`: the image's.
        aspect_ratio: Option<f64>,
    },
    /// Orthographic (not supported as a render camera).
    Orthographic,
}

/// Image height used when neither is given for a glTF camera (the scene default's).
pub(super) const DEFAULT_CAMERA_HEIGHT: u32 = 480;
/// Aspect ratio used to derive a missing image side when the camera has no `aspectRatio`.
pub(super) const DEFAULT_ASPECT: f64 = 4.0 / 3.0;

impl CameraNode {
    /// `name`, or `node N` for an unnamed node.
    pub fn label(&self) -> String {
        match &self.name {
            Some(n) => format!("{n:?} (node {})", self.node),
            None => format!("node {} (unnamed)", self.node),
        }
    }

    /// The node's camera as an OpenCV pinhole. Image size: `width`/`height` when given; a
    /// missing side follows from the other and `aspectRatio` (4:3 without one), rounded; with
    /// neither, 480 pixels high. Intrinsics follow glTF's projection matrix: `fy = (h/2) /
    /// tan(yfov/2)`, `fx = fy · (w/h) / aspectRatio` (the file's horizontal field of view spans
    /// the image width; `fx = fy` without an `aspectRatio`, or when a side was derived: square
    /// pixels), principal point centred. glTF cameras look down −Z with +Y up; ours down +Z
    /// with y down: the camera's x axis is kept and y, z are negated.
    pub fn opencv_camera(
        &self,
        width: Option<u32>,
        height: Option<u32>,
    ) -> std::result::Result<crate::Camera, String> {
        let CameraProjection::Perspective { yfov, aspect_ratio } = self.projection else {
            return Err(format!(
                "camera {} is orthographic: only perspective cameras can render a view",
                self.label()
            ));
        };
        let aspect = aspect_ratio.unwrap_or(DEFAULT_ASPECT);
        let side = |v: f64| (v.round().clamp(1.0, f64::from(u32::MAX))) as u32;
        let (w, h, derived) = match (width, height) {
            (Some(w), Some(h)) => (w, h, false),
            (Some(w), None) => (w, side(f64::from(w) / aspect), true),
            (None, Some(h)) => (side(f64::from(h) * aspect), h, true),
            (None, None) => (
                side(f64::from(DEFAULT_CAMERA_HEIGHT) * aspect),
                DEFAULT_CAMERA_HEIGHT,
                true,
            ),
        };
        let fy = f64::from(h) / 2.0 / (yfov / 2.0).tan();
        let fx = match aspect_ratio {
            Some(a) if !derived => fy * (f64::from(w) / f64::from(h)) / a,
            _ => fy,
        };
        let mut intrinsics = crate::Intrinsics::centred(w, h, fy);
        intrinsics.fx = fx;
        // Camera axes in the world: columns of the node transform, orthonormalised (a node may
        // carry scale). OpenCV z is the glTF camera's −Z, x its +X, y = z × x (down).
        let m = self.transform.as_dmat4();
        let forward = -m.z_axis.truncate();
        let right = m.x_axis.truncate();
        let position = m.w_axis.truncate();
        let z = forward.normalize_or_zero();
        let x = (right - z * right.dot(z)).normalize_or_zero();
        if z == glam::DVec3::ZERO || x == glam::DVec3::ZERO || !position.is_finite() {
            return Err(format!(
                "camera {}: the node's transform is degenerate",
                self.label()
            ));
        }
        let y = z.cross(x);
        // Rows of R are the camera axes in world coordinates.
        let r = glam::DMat3::from_cols(x, y, z).transpose();
        let camera = crate::Camera {
            intrinsics,
            r_world_to_cam: r,
            t_world_to_cam: -(r * position),
        };
        camera
            .validate()
            .map_err(|e| format!("camera {}: {e}", self.label()))?;
        Ok(camera)
    }
}

/// The camera node a user names: a node name, else a node index. The error lists the file's
/// camera nodes.
pub fn find_camera_node<'a>(
    cameras: &'a [CameraNode],
    selector: &str,
) -> std::result::Result<&'a CameraNode, String> {
    let by_name = cameras.iter().find(|c| c.name.as_deref() == Some(selector));
    let by_index = || {
        selector
            .parse::<usize>()
            .ok()
            .and_then(|i| cameras.iter().find(|c| c.node == i))
    };
    by_name.or_else(by_index).ok_or_else(|| {
        if cameras.is_empty() {
            format!("no camera node {selector:?}: the file's scene has no camera nodes")
        } else {
            let list: Vec<String> = cameras.iter().map(CameraNode::label).collect();
            format!(
                "no camera node {selector:?}; the file's camera nodes: {}",
                list.join(", ")
            )
        }
    })
}

/// A camera node with world transform `world` (Z up).
pub(super) fn camera_node(
    camera: &gltf::Camera,
    node: &gltf::Node,
    world: Mat4,
) -> std::result::Result<CameraNode, String> {
    let projection = match camera.projection() {
        gltf::camera::Projection::Orthographic(_) => CameraProjection::Orthographic,
        gltf::camera::Projection::Perspective(p) => {
            let yfov = f64::from(p.yfov());
            if !(yfov > 0.0 && yfov < std::f64::consts::PI) {
                return Err(format!(
                    "camera {} (node {}): yfov {yfov} rad must be in (0, π)",
                    camera.index(),
                    node.index()
                ));
            }
            let aspect_ratio = p.aspect_ratio().map(f64::from);
            if let Some(a) = aspect_ratio
                && !(a.is_finite() && a > 0.0)
            {
                return Err(format!(
                    "camera {} (node {}): aspectRatio {a} must be a positive number",
                    camera.index(),
                    node.index()
                ));
            }
            CameraProjection::Perspective { yfov, aspect_ratio }
        }
    };
    Ok(CameraNode {
        node: node.index(),
        name: node.name().map(str::to_string),
        transform: world,
        projection,
    })
}
