//! Real-size tableware built-ins: a mug with a handle, a bottle with a cap and a label, and a
//! kettle with spout, arched handle and lid knob. Own frame: Z up, metres, standing on z = 0
//! with the footprint centred at the origin; handles and spouts point along +X (the mug's
//! handle) or ±X (the kettle: spout +X).

use glam::Vec3;

use super::solid::{lathe, lathe_ring, paint, stand_on_floor, tube, vessel_profile};
use crate::model::Mesh;

/// Mug body height, m (the whole mug's height).
const MUG_HEIGHT: f32 = 0.10;
/// Mug outer radius, m.
const MUG_RADIUS: f32 = 0.041;

/// A ceramic mug, 0.10 m tall and 0.082 m across the body, with a handle on the +X side:
/// `[mug]` (body and handle share one glaze).
pub fn mug() -> Vec<Mesh> {
    let glaze = paint([0.75, 0.12, 0.1], 0.25, 0.0);
    let (r, h) = (MUG_RADIUS, MUG_HEIGHT);
    // A slight waist makes it read as a mug rather than a tin.
    let outer = |z: f32| r - 0.002 * (std::f32::consts::PI * z / h).sin();
    let body = lathe(
        &vessel_profile(outer, h, 0.005, 0.007, 0.003),
        48,
        glaze.clone(),
    );
    // Handle: a half ellipse out on +X whose rounded ends sink into the wall.
    let (x0, z0, ax, az) = (r + 0.0005, 0.052, 0.03, 0.026);
    let path: Vec<Vec3> = (0..=16)
        .map(|k| {
            let t = std::f32::consts::FRAC_PI_2 - std::f32::consts::PI * k as f32 / 16.0;
            Vec3::new(x0 + ax * t.cos(), 0.0, z0 + az * t.sin())
        })
        .collect();
    let handle = tube(&path, |_| 0.0055, 12, glaze.clone());
    let mut parts = vec![super::merge(&[body, handle], glaze)];
    stand_on_floor(&mut parts);
    parts
}

/// A glass bottle 0.30 m tall (cap included), 0.072 m across: `[glass, cap, label]`.
pub fn bottle() -> Vec<Mesh> {
    let glass = paint([0.05, 0.22, 0.08], 0.08, 0.0);
    let cap = paint([0.8, 0.72, 0.2], 0.35, 0.9);
    let label = paint([0.9, 0.87, 0.78], 0.7, 0.0);
    let (body_r, neck_r) = (0.036, 0.0135);
    // Body, then a smooth shoulder into the neck (a cosine blend), then a bead under the cap.
    let mut profile = vec![(0.0, 0.0), (body_r - 0.004, 0.0), (body_r - 0.0012, 0.0012)];
    profile.push((body_r, 0.004));
    profile.push((body_r, 0.008));
    for k in 0..=8 {
        profile.push((body_r, 0.02 + 0.16 * k as f32 / 8.0));
    }
    for k in 1..=10 {
        let t = k as f32 / 10.0;
        let blend = 0.5 - 0.5 * (std::f32::consts::PI * t).cos();
        profile.push((body_r + (neck_r - body_r) * blend, 0.18 + 0.07 * t));
    }
    profile.extend([(neck_r, 0.265), (neck_r + 0.002, 0.268), (neck_r, 0.272)]);
    profile.extend([(neck_r, 0.285), (0.0, 0.285)]);
    let glass_mesh = lathe(&profile, 40, glass);
    // Screw cap: a short rounded cylinder over the neck top.
    let cr = neck_r + 0.0025;
    let cap_mesh = lathe(
        &[
            (0.0, 0.274),
            (cr, 0.274),
            (cr, 0.277),
            (cr, 0.296),
            (cr - 0.0012, 0.2992),
            (cr - 0.003, 0.30),
            (0.0, 0.30),
        ],
        32,
        cap,
    );
    // Paper label: a thin band just proud of the body.
    let (lo, hi, t) = (0.06, 0.15, 0.0008);
    let label_mesh = lathe_ring(
        &[
            (body_r - 0.001, lo),
            (body_r + t, lo),
            (body_r + t, lo + 0.001),
            (body_r + t, hi - 0.001),
            (body_r + t, hi),
            (body_r - 0.001, hi),
        ],
        40,
        label,
    );
    let mut parts = vec![glass_mesh, cap_mesh, label_mesh];
    stand_on_floor(&mut parts);
    parts
}

/// A stainless kettle 0.25 m tall (handle included), spout toward +X: `[body and spout,
/// handle and lid knob]`.
pub fn kettle() -> Vec<Mesh> {
    let steel = paint([0.78, 0.78, 0.8], 0.22, 1.0);
    let plastic = paint([0.03, 0.03, 0.035], 0.45, 0.0);
    // Body: a wide base, a belly and a shoulder rising to a flat lid.
    const KEYS: [(f32, f32); 6] = [
        (0.0, 0.088),
        (0.04, 0.1),
        (0.09, 0.096),
        (0.14, 0.078),
        (0.17, 0.062),
        (0.18, 0.056),
    ];
    let radius = |z: f32| {
        let i = KEYS
            .iter()
            .rposition(|k| k.0 <= z)
            .unwrap_or(0)
            .min(KEYS.len() - 2);
        let (a, b) = (KEYS[i], KEYS[i + 1]);
        let t = ((z - a.0) / (b.0 - a.0)).clamp(0.0, 1.0);
        let s = t * t * (3.0 - 2.0 * t);
        a.1 + (b.1 - a.1) * s
    };
    let mut profile = vec![(0.0, 0.0), (0.08, 0.0), (0.086, 0.002)];
    for k in 1..=18 {
        let z = 0.18 * k as f32 / 18.0;
        profile.push((radius(z), z));
    }
    // Lid: a shallow step and a dome.
    profile.extend([
        (0.054, 0.183),
        (0.05, 0.184),
        (0.048, 0.186),
        (0.035, 0.19),
        (0.0, 0.192),
    ]);
    let body = lathe(&profile, 48, steel.clone());
    // Spout: a tapering tube from low on the belly, out and up along +X.
    let spout_path: Vec<Vec3> = (0..=10)
        .map(|k| {
            let t = k as f32 / 10.0;
            Vec3::new(0.07 + 0.085 * t, 0.0, 0.05 + 0.1 * t * t.sqrt())
        })
        .collect();
    let spout = tube(&spout_path, |t| 0.017 - 0.009 * t, 16, steel.clone());
    // Handle: an arch over the lid from the back (−X) to the front, ends sunk into the body.
    let handle_path: Vec<Vec3> = (0..=20)
        .map(|k| {
            let a = std::f32::consts::PI * (1.0 - k as f32 / 20.0);
            Vec3::new(0.048 * a.cos(), 0.0, 0.165 + 0.075 * a.sin())
        })
        .collect();
    let handle = tube(&handle_path, |_| 0.009, 14, plastic.clone());
    let knob = lathe(
        &[
            (0.0, 0.189),
            (0.008, 0.189),
            (0.009, 0.197),
            (0.012, 0.2),
            (0.011, 0.204),
            (0.0, 0.206),
        ],
        24,
        plastic.clone(),
    );
    let mut parts = vec![
        super::merge(&[body, spout], steel),
        super::merge(&[handle, knob], plastic),
    ];
    stand_on_floor(&mut parts);
    parts
}
