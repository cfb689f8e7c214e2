//! The procedural *monkey head*: skull with brow ridge and eye sockets, a muzzle with a
//! mouth line, two flat ears and two eyes. Own frame: face toward −Y, Z up, x from ear to
//! ear. Normalised so the full width (ear tip to ear tip, along x) is exactly 1 and the
//! bounding-box centre is the origin; ~3.4 k triangles.

use glam::{Mat3, Vec3};

use super::surface::shell;
use super::{merge, normalise};
use crate::model::{Material, Mesh};

/// Skin and eye materials.
fn materials() -> (Material, Material) {
    let skin = Material {
        base_color: [0.62, 0.42, 0.26, 1.0],
        roughness: 0.55,
        ..Material::default()
    };
    let eye = Material {
        base_color: [0.04, 0.04, 0.05, 1.0],
        roughness: 0.15,
        ..Material::default()
    };
    (skin, eye)
}

/// Unit direction for longitude `theta` and colatitude `phi`.
fn dir(theta: f32, phi: f32) -> Vec3 {
    Vec3::new(phi.sin() * theta.cos(), phi.sin() * theta.sin(), phi.cos())
}

/// A smooth bump: 1 at distance 0, falling off with `width`.
fn bump(d2: f32, width: f32) -> f32 {
    (-d2 / (width * width)).exp()
}

/// Skull radius in direction `d`: an ellipsoid, raised at the brow, dented at the eye sockets
/// and slightly flattened at the back of the head.
fn skull_point(d: Vec3) -> Vec3 {
    let radii = Vec3::new(0.95, 0.88, 1.0);
    let r = 1.0 / (d / radii).length();
    let front = (-d.y).max(0.0);
    // Brow ridge: a horizontal band above the eyes on the front.
    let brow = 0.10 * bump((d.z - 0.42).powi(2), 0.12) * bump(d.x * d.x, 0.55) * front;
    // Eye sockets: two round dents just below the brow.
    let socket = |sx: f32| 0.16 * bump((d.x - sx).powi(2) + (d.z - 0.16).powi(2), 0.2) * front;
    let sockets = socket(0.38) + socket(-0.38);
    // A slightly flatter back of the head.
    let back = 0.05 * bump((d.y - 1.0).powi(2), 0.5);
    d * (r + brow - sockets - back)
}

/// Build the monkey head meshes (skin, eyes), already normalised (see the module docs).
pub fn monkey_head() -> Vec<Mesh> {
    let (skin, eye) = materials();
    let skull = shell(36, 24, skin.clone(), |t, p| skull_point(dir(t, p)));

    // Muzzle: a flattened ellipsoid in front of and below the eyes, with a mouth groove.
    let muzzle_centre = Vec3::new(0.0, -0.55, -0.38);
    let muzzle = shell(24, 14, skin.clone(), |t, p| {
        let d = dir(t, p);
        let radii = Vec3::new(0.55, 0.42, 0.36);
        let mut q = d * radii;
        let front = (-d.y).max(0.0);
        let mouth = 0.06 * bump((d.z + 0.15).powi(2), 0.08) * front * bump(d.x * d.x, 0.6);
        q -= d * mouth;
        muzzle_centre + q
    });

    // Ears: thin ellipsoid discs out to the sides, tilted back a little, hollowed in front.
    let ear = |side: f32| {
        let centre = Vec3::new(side * 1.02, 0.12, 0.12);
        let tilt = Mat3::from_rotation_z(side * 0.35) * Mat3::from_rotation_y(side * 0.2);
        shell(20, 10, skin.clone(), move |t, p| {
            let d = dir(t, p);
            let radii = Vec3::new(0.40, 0.11, 0.34);
            let hollow = 0.05 * bump(d.x * d.x + d.z * d.z, 0.7) * (-d.y).max(0.0);
            centre + tilt * (d * radii - Vec3::new(0.0, -hollow, 0.0))
        })
    };

    // Eyes: balls sitting in the sockets.
    let eyeball = |side: f32| {
        let centre = Vec3::new(side * 0.36, -0.66, 0.14);
        shell(14, 8, eye.clone(), move |t, p| centre + dir(t, p) * 0.17)
    };

    let mut head = merge(&[skull, muzzle, ear(1.0), ear(-1.0)], skin);
    let mut eyes = merge(&[eyeball(1.0), eyeball(-1.0)], eye);
    normalise(&mut [&mut head, &mut eyes], 0);
    vec![head, eyes]
}
