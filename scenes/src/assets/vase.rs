//! The thesis's decorative *vase with sticks*: a thick-walled surface of revolution with an
//! open top, and three thin sticks leaning at different tilts out of its neck. Own frame: Z up,
//! normalised so the total height (stick tips included) is exactly 1 and the bounding-box
//! centre is the origin.

use glam::{Mat3, Vec3};

use super::normalise;
use super::surface::revolve;
use crate::model::{Material, Mesh};

/// Height of the vase body before normalisation (the sticks reach higher).
const BODY_HEIGHT: f32 = 1.0;
/// Wall thickness before normalisation.
const WALL: f32 = 0.02;
/// Stick radius before normalisation.
const STICK_RADIUS: f32 = 0.012;
/// Tilts of the three sticks from vertical, degrees.
pub const STICK_TILTS_DEG: [f32; 3] = [3.0, 8.0, 13.0];

/// Outer radius of the body at height `z` ∈ [0, 1]: Catmull-Rom through a hand-drawn profile
/// (foot, round belly, narrow neck, flared lip).
fn outer_radius(z: f32) -> f32 {
    const KEYS: [(f32, f32); 7] = [
        (0.0, 0.20),
        (0.1, 0.27),
        (0.35, 0.33),
        (0.6, 0.24),
        (0.8, 0.13),
        (0.92, 0.14),
        (1.0, 0.18),
    ];
    let z = z.clamp(0.0, 1.0);
    let i = KEYS
        .iter()
        .rposition(|k| k.0 <= z)
        .unwrap_or(0)
        .min(KEYS.len() - 2);
    let (p0, p1, p2, p3) = (
        KEYS[i.saturating_sub(1)],
        KEYS[i],
        KEYS[i + 1],
        KEYS[(i + 2).min(KEYS.len() - 1)],
    );
    let t = (z - p1.0) / (p2.0 - p1.0);
    // Tangents from the neighbouring keys (non-uniform Catmull-Rom, in z).
    let m1 = (p2.1 - p0.1) / (p2.0 - p0.0).max(1e-6) * (p2.0 - p1.0);
    let m2 = (p3.1 - p1.1) / (p3.0 - p1.0).max(1e-6) * (p2.0 - p1.0);
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * p1.1
        + (t3 - 2.0 * t2 + t) * m1
        + (-2.0 * t3 + 3.0 * t2) * p2.1
        + (t3 - t2) * m2
}

/// Inner radius of the rim and of the narrowest point of the neck, in the normalised frame of
/// `vase` (whose body is `body_height` tall there).
pub fn opening_radii(body_height: f32) -> (f32, f32) {
    let scale = body_height / (BODY_HEIGHT + WALL / 2.0);
    let neck = (0..=1000)
        .map(|k| outer_radius(WALL + (BODY_HEIGHT - WALL) * k as f32 / 1000.0) - WALL)
        .fold(f32::MAX, f32::min);
    ((outer_radius(BODY_HEIGHT) - WALL) * scale, neck * scale)
}

/// The closed (radius, z) profile: bottom centre → foot → outside up → rounded lip → inside
/// down → inner bottom centre.
fn profile() -> Vec<(f32, f32)> {
    let mut p = vec![
        (0.0, 0.0),
        (outer_radius(0.0) - 0.015, 0.0),
        (outer_radius(0.0) - 0.004, 0.004),
    ];
    let steps = 18;
    for k in 1..=steps {
        let z = 0.015 + (BODY_HEIGHT - 0.015) * k as f32 / steps as f32;
        p.push((outer_radius(z), z));
    }
    let top = outer_radius(BODY_HEIGHT);
    for k in 1..5 {
        let a = std::f32::consts::PI * k as f32 / 5.0;
        p.push((
            top - WALL / 2.0 + WALL / 2.0 * a.cos(),
            BODY_HEIGHT + WALL / 2.0 * a.sin(),
        ));
    }
    for k in (0..=steps).rev() {
        let z = WALL + (BODY_HEIGHT - WALL) * k as f32 / steps as f32;
        p.push((outer_radius(z) - WALL, z));
    }
    p.push((0.0, WALL));
    p
}

/// One capped cylinder from `base` along unit `axis` with `length`.
fn stick(base: Vec3, axis: Vec3, length: f32, material: Material) -> Mesh {
    let r = STICK_RADIUS;
    let mut m = revolve(
        &[(0.0, 0.0), (r, 0.0), (r, length), (0.0, length)],
        8,
        material,
    );
    let rot = Mat3::from_quat(glam::Quat::from_rotation_arc(Vec3::Z, axis));
    for p in &mut m.positions {
        *p = (base + rot * Vec3::from(*p)).to_array();
    }
    for n in &mut m.normals {
        *n = (rot * Vec3::from(*n)).to_array();
    }
    m
}

/// Build the vase meshes: `[body, stick0, stick1, stick2]`, normalised (see the module docs).
pub fn vase() -> Vec<Mesh> {
    let ceramic = Material {
        base_color: [0.13, 0.28, 0.55, 1.0],
        roughness: 0.3,
        ..Material::default()
    };
    let wood = Material {
        base_color: [0.42, 0.27, 0.13, 1.0],
        roughness: 0.85,
        ..Material::default()
    };
    let body = revolve(&profile(), 40, ceramic.clone());
    let neck_z = 0.8;
    let mut parts = vec![body];
    for (i, tilt) in STICK_TILTS_DEG.iter().enumerate() {
        let azimuth = (90.0 + 120.0 * i as f32).to_radians();
        let outward = Vec3::new(azimuth.cos(), azimuth.sin(), 0.0);
        let tilt = tilt.to_radians();
        let axis = (Vec3::Z * tilt.cos() + outward * tilt.sin()).normalize();
        // Each stick passes just off-centre through the neck and rests on the inner bottom.
        let through = outward * 0.025 + Vec3::Z * neck_z;
        let base_z = WALL + 0.01;
        let base = through - axis * ((neck_z - base_z) / axis.z);
        let top_z = 1.45 - 0.1 * i as f32;
        parts.push(stick(base, axis, (top_z - base_z) / axis.z, wood.clone()));
    }
    let mut refs: Vec<&mut Mesh> = parts.iter_mut().collect();
    normalise(&mut refs, 2);
    parts
}
