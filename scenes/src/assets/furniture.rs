//! Real-size furniture built-ins: a dining chair, a round stool and a floor lamp. Own frame:
//! Z up, metres, standing on z = 0 with the footprint centred at the origin; the chair faces −Y
//! (its backrest is on the +Y side), like the monkey head.

use glam::Vec3;

use super::merge;
use super::solid::{block, lathe, lathe_ring, paint, rod, stand_on_floor};
use crate::model::Mesh;

/// A wooden dining chair 0.90 m tall with a seat 0.45 m high and a cushion, facing −Y:
/// `[frame, cushion]`.
pub fn chair() -> Vec<Mesh> {
    let wood = paint([0.36, 0.2, 0.09], 0.6, 0.0);
    let fabric = paint([0.16, 0.28, 0.45], 0.95, 0.0);
    let (leg, off) = (0.035, 0.1925);
    let mut frame = Vec::new();
    for (x, y) in [(-off, -off), (off, -off)] {
        frame.push(block(
            Vec3::new(x, y, 0.0),
            Vec3::new(leg, leg, 0.42),
            0.006,
            wood.clone(),
        ));
    }
    // The back legs run on up as the backrest's posts.
    for x in [-off, off] {
        frame.push(block(
            Vec3::new(x, off, 0.0),
            Vec3::new(leg, leg, 0.9),
            0.006,
            wood.clone(),
        ));
    }
    frame.push(block(
        Vec3::new(0.0, 0.0, 0.42),
        Vec3::new(0.44, 0.44, 0.03),
        0.008,
        wood.clone(),
    ));
    // Backrest: a deep top rail and a slimmer middle rail between the posts.
    for (z, h) in [(0.78, 0.09), (0.6, 0.05)] {
        frame.push(block(
            Vec3::new(0.0, off, z),
            Vec3::new(0.37, 0.022, h),
            0.006,
            wood.clone(),
        ));
    }
    // Stretchers low between the legs: two at the sides, one at the back.
    for x in [-off, off] {
        frame.push(block(
            Vec3::new(x, 0.0, 0.14),
            Vec3::new(0.02, 0.37, 0.025),
            0.005,
            wood.clone(),
        ));
    }
    frame.push(block(
        Vec3::new(0.0, off, 0.14),
        Vec3::new(0.37, 0.02, 0.025),
        0.005,
        wood.clone(),
    ));
    let cushion = block(
        Vec3::new(0.0, -0.015, 0.45),
        Vec3::new(0.4, 0.37, 0.04),
        0.015,
        fabric,
    );
    let mut parts = vec![merge(&frame, wood), cushion];
    stand_on_floor(&mut parts);
    parts
}

/// A round stool 0.45 m tall, 0.32 m across the seat, on four splayed metal legs with a
/// footrest ring: `[seat, legs and ring]`.
pub fn stool() -> Vec<Mesh> {
    let wood = paint([0.62, 0.43, 0.24], 0.55, 0.0);
    let metal = paint([0.06, 0.06, 0.07], 0.35, 0.85);
    let r = 0.16;
    let seat = lathe(
        &[
            (0.0, 0.415),
            (r - 0.008, 0.415),
            (r - 0.002, 0.417),
            (r, 0.421),
            (r, 0.443),
            (r - 0.003, 0.4485),
            (r - 0.01, 0.45),
            (0.0, 0.45),
        ],
        48,
        wood,
    );
    // Legs from under the seat (radius 0.1) splaying out to radius 0.2 on the floor.
    let (top_r, foot_r, top_z, leg_r) = (0.1, 0.2, 0.42, 0.013);
    let mut metal_parts = Vec::new();
    for k in 0..4 {
        let a = std::f32::consts::FRAC_PI_4 + std::f32::consts::FRAC_PI_2 * k as f32;
        let d = Vec3::new(a.cos(), a.sin(), 0.0);
        let (top, foot) = (d * top_r + Vec3::Z * top_z, d * foot_r + Vec3::Z * leg_r);
        metal_parts.push(rod(foot, top, leg_r, 12, metal.clone()));
    }
    // Footrest: a round ring through the legs at 0.16 m.
    let ring_z = 0.16;
    let ring_r = foot_r + (top_r - foot_r) * (ring_z - leg_r) / (top_z - leg_r);
    let section: Vec<(f32, f32)> = (0..10)
        .map(|k| {
            let a = std::f32::consts::TAU * k as f32 / 10.0;
            (ring_r + 0.008 * a.cos(), ring_z + 0.008 * a.sin())
        })
        .collect();
    metal_parts.push(lathe_ring(&section, 48, metal.clone()));
    let mut parts = vec![seat, merge(&metal_parts, metal)];
    stand_on_floor(&mut parts);
    parts
}

/// Lamp shade outer radius at height `z` (a frustum from 0.22 m at 1.15 m to 0.14 m at 1.5 m).
fn shade_radius(z: f32) -> f32 {
    0.22 + (0.14 - 0.22) * (z - 1.15) / 0.35
}

/// A floor lamp 1.50 m tall: a domed base, a thin stem, a bulb and a fabric shade 0.45 m across
/// on three spokes: `[base, stem and spokes, shade, bulb]`.
pub fn lamp() -> Vec<Mesh> {
    let metal = paint([0.08, 0.08, 0.09], 0.3, 0.9);
    let brass = paint([0.7, 0.52, 0.25], 0.25, 1.0);
    let fabric = paint([0.9, 0.84, 0.68], 0.95, 0.0);
    let glass = paint([0.97, 0.96, 0.9], 0.1, 0.0);
    let base = lathe(
        &[
            (0.0, 0.0),
            (0.145, 0.0),
            (0.149, 0.002),
            (0.15, 0.006),
            (0.15, 0.012),
            (0.146, 0.018),
            (0.12, 0.026),
            (0.06, 0.032),
            (0.018, 0.036),
            (0.0, 0.036),
        ],
        48,
        metal,
    );
    let mut stem = vec![rod(
        Vec3::Z * 0.02,
        Vec3::Z * 1.245,
        0.011,
        12,
        brass.clone(),
    )];
    // Bulb socket, and spokes from it to the shade's inner wall.
    stem.push(lathe(
        &[
            (0.0, 1.235),
            (0.017, 1.235),
            (0.018, 1.24),
            (0.018, 1.285),
            (0.0, 1.285),
        ],
        16,
        brass.clone(),
    ));
    let wall = 0.004;
    let spoke_z = 1.42;
    for k in 0..3 {
        let a = std::f32::consts::TAU * k as f32 / 3.0;
        let d = Vec3::new(a.cos(), a.sin(), 0.0);
        let end = d * (shade_radius(spoke_z) - wall / 2.0 + 0.0005) + Vec3::Z * spoke_z;
        stem.push(rod(Vec3::Z * 1.275, end, 0.003, 8, brass.clone()));
    }
    // Shade: a thin frustum wall with rounded top and bottom edges, open at both ends.
    let (lo, hi) = (1.15 + wall / 2.0, 1.5 - wall / 2.0);
    let mut section = Vec::new();
    for k in 0..=10 {
        let z = lo + (hi - lo) * k as f32 / 10.0;
        section.push((shade_radius(z) + wall / 2.0, z));
    }
    for k in 1..6 {
        let a = std::f32::consts::PI * k as f32 / 6.0;
        let c = shade_radius(hi);
        section.push((c + wall / 2.0 * a.cos(), hi + wall / 2.0 * a.sin()));
    }
    for k in (0..=10).rev() {
        let z = lo + (hi - lo) * k as f32 / 10.0;
        section.push((shade_radius(z) - wall / 2.0, z));
    }
    for k in 1..6 {
        let a = std::f32::consts::PI * (1.0 + k as f32 / 6.0);
        let c = shade_radius(lo);
        section.push((c + wall / 2.0 * a.cos(), lo + wall / 2.0 * a.sin()));
    }
    let shade = lathe_ring(&section, 64, fabric);
    let bulb = lathe(
        &(0..=12)
            .map(|k| {
                let a = std::f32::consts::PI * k as f32 / 12.0;
                (0.032 * a.sin(), 1.31 - 0.034 * a.cos())
            })
            .collect::<Vec<_>>(),
        24,
        glass,
    );
    let mut parts = vec![base, merge(&stem, brass), shade, bulb];
    stand_on_floor(&mut parts);
    parts
}
