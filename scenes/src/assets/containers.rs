//! Real-size container built-ins: a slatted crate, a bucket with a wire handle, a wooden barrel
//! with hoops and a plant pot with soil and foliage. Own frame: Z up, metres, standing on z = 0
//! with the footprint centred at the origin.

use std::f32::consts::{PI, TAU};

use glam::Vec3;

use super::merge;
use super::solid::{
    Ring, block, capped_loft, lathe, lathe_ring, paint, stand_on_floor, tube, vessel_profile,
};
use crate::model::Mesh;

/// Cubic ease from 0 (t ≤ 0) to 1 (t ≥ 1).
fn smoothstep(t: f32) -> f32 {
    let t = t.clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// A slatted wooden crate 0.50 × 0.36 × 0.30 m (long side along X): three slats a side with
/// gaps, corner posts and a slatted bottom: `[slats, posts]`.
pub fn crate_box() -> Vec<Mesh> {
    let pine = paint([0.72, 0.55, 0.32], 0.8, 0.0);
    let dark = paint([0.48, 0.32, 0.17], 0.8, 0.0);
    let (lx, ly, h, t, post) = (0.5, 0.36, 0.3, 0.012, 0.04);
    let slat_h = 0.075;
    let levels = [0.02, 0.1225, 0.225];
    let r = 0.003;
    let mut slats = Vec::new();
    for z in levels {
        for side in [-1.0, 1.0] {
            // Long sides (±Y) run the full length; short sides (±X) fit between them.
            slats.push(block(
                Vec3::new(0.0, side * (ly - t) / 2.0, z),
                Vec3::new(lx, t, slat_h),
                r,
                pine.clone(),
            ));
            slats.push(block(
                Vec3::new(side * (lx - t) / 2.0, 0.0, z),
                Vec3::new(t, ly - 2.0 * t, slat_h),
                r,
                pine.clone(),
            ));
        }
    }
    for k in 0..4 {
        let y = -0.12 + 0.08 * k as f32;
        slats.push(block(
            Vec3::new(0.0, y, 0.0),
            Vec3::new(lx - 2.0 * t, 0.06, t),
            r,
            pine.clone(),
        ));
    }
    let mut posts = Vec::new();
    for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
        posts.push(block(
            Vec3::new(
                sx * (lx / 2.0 - t - post / 2.0),
                sy * (ly / 2.0 - t - post / 2.0),
                0.0,
            ),
            Vec3::new(post, post, h),
            0.004,
            dark.clone(),
        ));
    }
    let mut parts = vec![merge(&slats, pine), merge(&posts, dark)];
    stand_on_floor(&mut parts);
    parts
}

/// Bucket outer radius at height `z`: 0.11 m at the bottom flaring to 0.15 m at 0.27 m.
fn bucket_radius(z: f32) -> f32 {
    0.11 + 0.04 * z / 0.27
}

/// A plastic bucket 0.27 m tall (0.34 m with its raised wire handle), 0.32 m across the rim:
/// `[bucket, handle]`.
pub fn bucket() -> Vec<Mesh> {
    let plastic = paint([0.08, 0.3, 0.65], 0.45, 0.0);
    let steel = paint([0.62, 0.62, 0.64], 0.3, 1.0);
    let (h, wall) = (0.27, 0.004);
    let body = lathe(
        &vessel_profile(bucket_radius, h, wall, 0.005, 0.004),
        48,
        plastic.clone(),
    );
    // A rolled rim just under the lip.
    let (rim_z, rim_r) = (h - 0.006, 0.006);
    let rim_c = bucket_radius(rim_z) + 0.001;
    let rim_section: Vec<(f32, f32)> = (0..10)
        .map(|k| {
            let a = TAU * k as f32 / 10.0;
            (rim_c + rim_r * a.cos(), rim_z + rim_r * a.sin())
        })
        .collect();
    let rim = lathe_ring(&rim_section, 48, plastic.clone());
    // Lugs for the handle on ±X, and the handle: a raised half ellipse between them.
    let lug_z = 0.225;
    let lug_x = bucket_radius(lug_z + 0.015) + 0.004;
    let mut body_parts = vec![body, rim];
    for side in [-1.0, 1.0] {
        body_parts.push(block(
            Vec3::new(side * lug_x, 0.0, lug_z),
            Vec3::new(0.012, 0.025, 0.03),
            0.003,
            plastic.clone(),
        ));
    }
    let handle_x = lug_x + 0.0025;
    let path: Vec<Vec3> = (0..=24)
        .map(|k| {
            let a = PI * k as f32 / 24.0;
            Vec3::new(handle_x * a.cos(), 0.0, lug_z + 0.015 + 0.1 * a.sin())
        })
        .collect();
    let handle = tube(&path, |_| 0.0035, 10, steel);
    let mut parts = vec![merge(&body_parts, plastic), handle];
    stand_on_floor(&mut parts);
    parts
}

/// Barrel radius at height `z`: 0.255 m at the heads, bulging to 0.30 m in the middle.
fn barrel_radius(z: f32) -> f32 {
    0.255 + 0.045 * (PI * z / 0.9).sin()
}

/// A wooden barrel 0.90 m tall, 0.60 m across the belly, with recessed heads and four iron
/// hoops: `[staves, hoops]`.
pub fn barrel() -> Vec<Mesh> {
    let wood = paint([0.42, 0.25, 0.12], 0.75, 0.0);
    let iron = paint([0.15, 0.15, 0.16], 0.5, 0.8);
    let h = 0.9;
    // Bottom head recessed 12 mm inside the stave ends (the chime), then the bulging side, then
    // the same at the top (mirrored).
    let head: [(f32, f32); 5] = [
        (0.228, 0.012),
        (0.234, 0.004),
        (0.24, 0.0),
        (0.25, 0.0),
        (0.254, 0.003),
    ];
    let mut profile = vec![(0.0, 0.012)];
    profile.extend(head);
    for k in 1..24 {
        let z = h * k as f32 / 24.0;
        profile.push((barrel_radius(z), z));
    }
    profile.extend(head.iter().rev().map(|&(r, z)| (r, h - z)));
    profile.push((0.0, h - 0.012));
    let staves = lathe(&profile, 56, wood);
    let mut hoops = Vec::new();
    for centre in [0.09, 0.27, 0.63, 0.81] {
        let (lo, hi) = (centre - 0.0225, centre + 0.0225);
        let mut section = vec![(barrel_radius(lo) - 0.004, lo)];
        for k in 0..=6 {
            let z = lo + (hi - lo) * k as f32 / 6.0;
            section.push((barrel_radius(z) + 0.004, z));
        }
        section.push((barrel_radius(hi) - 0.004, hi));
        hoops.push(lathe_ring(&section, 56, iron.clone()));
    }
    let mut parts = vec![staves, merge(&hoops, iron)];
    stand_on_floor(&mut parts);
    parts
}

/// Plant pot outer radius at height `z`: a tapered terracotta pot with a thicker rim band.
fn pot_radius(z: f32) -> f32 {
    0.1 + 0.035 * z / 0.26 + 0.014 * smoothstep((z - 0.2) / 0.012)
}

/// Foliage radius in the direction of longitude `theta` and colatitude `phi`: a lumpy ball.
fn foliage_radius(theta: f32, phi: f32) -> f32 {
    let lumps = 0.1 * (5.0 * theta + 1.3).sin() * (4.0 * phi).sin()
        + 0.06 * (9.0 * theta).sin() * (7.0 * phi).sin()
        + 0.04 * (3.0 * theta + 0.5).cos() * (2.0 * phi).sin();
    0.14 * (1.0 + lumps)
}

/// A terracotta plant pot 0.26 m tall with soil and a lumpy ball of foliage, 0.50 m tall in all:
/// `[pot, soil, foliage]`.
pub fn plant_pot() -> Vec<Mesh> {
    let clay = paint([0.6, 0.27, 0.14], 0.85, 0.0);
    let earth = paint([0.12, 0.07, 0.04], 0.95, 0.0);
    let leaves = paint([0.12, 0.36, 0.09], 0.8, 0.0);
    let (h, wall) = (0.26, 0.012);
    let pot = lathe(&vessel_profile(pot_radius, h, wall, 0.015, 0.006), 48, clay);
    let inner = |z: f32| pot_radius(z) - wall + 0.001;
    let soil = lathe(
        &[
            (0.0, 0.1),
            (inner(0.1), 0.1),
            (inner(0.2), 0.2),
            (inner(0.222), 0.222),
            (inner(0.222) - 0.006, 0.225),
            (0.0, 0.228),
        ],
        48,
        earth,
    );
    // Foliage: rings of a deformed sphere (0.14 m at the poles, lumpier round the sides)
    // centred 0.346 m up, so its lumps top out at about 0.50 m and its bottom sinks into the soil.
    let (segments, rows, centre) = (40, 20, Vec3::Z * 0.346);
    let rings: Vec<Ring> = (1..rows)
        .map(|j| {
            let phi = PI * j as f32 / rows as f32;
            (0..segments)
                .map(|s| {
                    let theta = TAU * s as f32 / segments as f32;
                    let d = Vec3::new(phi.sin() * theta.cos(), phi.sin() * theta.sin(), phi.cos());
                    centre + d * foliage_radius(theta, phi)
                })
                .collect()
        })
        .collect();
    let foliage = capped_loft(
        centre - Vec3::Z * 0.14,
        &rings,
        centre + Vec3::Z * 0.14,
        leaves,
    );
    let mut parts = vec![pot, soil, foliage];
    stand_on_floor(&mut parts);
    parts
}
