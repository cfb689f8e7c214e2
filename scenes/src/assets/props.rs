//! Real-size prop built-ins: a traffic cone, a stack of books and a toy robot. Own frame: Z up,
//! metres, standing on z = 0 with the footprint centred at the origin.

use glam::{Mat4, Vec3};

use super::merge;
use super::solid::{block, lathe, lathe_ring, moved, paint, rod, stand_on_floor};
use crate::model::Mesh;

/// Traffic cone outer radius at height `z` (straight taper from 0.155 m to 0.028 m).
fn cone_radius(z: f32) -> f32 {
    0.155 - (0.155 - 0.028) * (z - 0.03) / 0.66
}

/// A traffic cone 0.70 m tall on a 0.38 × 0.38 m square base, with two reflective bands:
/// `[cone, bands, base]`.
pub fn traffic_cone() -> Vec<Mesh> {
    let orange = paint([0.92, 0.22, 0.02], 0.5, 0.0);
    let white = paint([0.92, 0.92, 0.9], 0.3, 0.0);
    let rubber = paint([0.03, 0.03, 0.03], 0.85, 0.0);
    let segments = 48;
    let base = block(Vec3::ZERO, Vec3::new(0.38, 0.38, 0.03), 0.008, rubber);
    let mut profile = vec![(0.0, 0.02), (cone_radius(0.02), 0.02)];
    for k in 0..=12 {
        let z = 0.03 + 0.66 * k as f32 / 12.0;
        profile.push((cone_radius(z), z));
    }
    profile.extend([(0.024, 0.696), (0.015, 0.6995), (0.0, 0.7)]);
    let cone = lathe(&profile, segments, orange);
    // Bands: thin shells 1.5 mm proud of the cone, their inner side hidden inside it.
    let bands: Vec<Mesh> = [(0.36, 0.47), (0.52, 0.58)]
        .into_iter()
        .map(|(lo, hi)| {
            let out = |z: f32| (cone_radius(z) + 0.0015, z);
            lathe_ring(
                &[
                    (cone_radius(lo) - 0.003, lo),
                    out(lo),
                    out(lo + 0.001),
                    out(hi - 0.001),
                    out(hi),
                    (cone_radius(hi) - 0.003, hi),
                ],
                segments,
                white.clone(),
            )
        })
        .collect();
    let mut parts = vec![cone, merge(&bands, white), base];
    stand_on_floor(&mut parts);
    parts
}

/// A stack of four hardback books, 0.14 m high, the largest 0.30 × 0.22 m, each turned a little:
/// `[cover 1, cover 2, cover 3, cover 4, pages]` (bottom book first).
pub fn book_stack() -> Vec<Mesh> {
    // (length along X, depth along Y, thickness, yaw in degrees, cover colour)
    let books: [(f32, f32, f32, f32, [f32; 3]); 4] = [
        (0.3, 0.22, 0.045, 0.0, [0.45, 0.05, 0.05]),
        (0.27, 0.2, 0.03, 7.0, [0.05, 0.1, 0.35]),
        (0.25, 0.18, 0.04, -5.0, [0.1, 0.32, 0.12]),
        (0.22, 0.16, 0.025, 12.0, [0.75, 0.55, 0.15]),
    ];
    let paper = paint([0.92, 0.9, 0.82], 0.9, 0.0);
    let (board, inset) = (0.003, 0.004);
    let mut covers = Vec::new();
    let mut pages = Vec::new();
    let mut z = 0.0;
    for (l, d, t, yaw, colour) in books {
        let cloth = paint(colour, 0.7, 0.0);
        let place = Mat4::from_translation(Vec3::Z * z) * Mat4::from_rotation_z(yaw.to_radians());
        // Two boards and a spine on the −X edge; the page block sits recessed between them.
        let parts = [
            block(Vec3::ZERO, Vec3::new(l, d, board), 0.0012, cloth.clone()),
            block(
                Vec3::Z * (t - board),
                Vec3::new(l, d, board),
                0.0012,
                cloth.clone(),
            ),
            block(
                Vec3::new(-l / 2.0 + board, 0.0, 0.0),
                Vec3::new(2.0 * board, d, t),
                0.0015,
                cloth.clone(),
            ),
        ];
        let cover = merge(&parts, cloth);
        covers.push(moved(&cover, place));
        let block_pages = block(
            Vec3::new(0.0005, 0.0, board - 0.0005),
            Vec3::new(l - 0.009, d - 2.0 * inset, t - 2.0 * board + 0.001),
            0.001,
            paper.clone(),
        );
        pages.push(moved(&block_pages, place));
        z += t;
    }
    let mut parts = covers;
    parts.push(merge(&pages, paper));
    stand_on_floor(&mut parts);
    parts
}

/// A toy robot 0.30 m tall facing −Y: box legs, body and head, round arms, two eyes and an
/// antenna: `[body and antenna ball, legs arms and head, eyes]`.
pub fn toy_robot() -> Vec<Mesh> {
    let red = paint([0.7, 0.08, 0.06], 0.4, 0.0);
    let silver = paint([0.7, 0.72, 0.75], 0.3, 0.9);
    let glow = paint([0.2, 0.8, 0.9], 0.2, 0.0);
    let mut shell = vec![block(
        Vec3::new(0.0, 0.0, 0.085),
        Vec3::new(0.13, 0.08, 0.11),
        0.01,
        red.clone(),
    )];
    // Antenna ball: a small sphere on top of the antenna rod.
    shell.push(lathe(
        &(0..=10)
            .map(|k| {
                let a = std::f32::consts::PI * k as f32 / 10.0;
                (0.01 * a.sin(), 0.29 - 0.01 * a.cos())
            })
            .collect::<Vec<_>>(),
        16,
        red.clone(),
    ));
    let mut metal = Vec::new();
    for side in [-1.0, 1.0] {
        metal.push(block(
            Vec3::new(side * 0.035, 0.0, 0.0),
            Vec3::new(0.04, 0.05, 0.095),
            0.006,
            silver.clone(),
        ));
        metal.push(rod(
            Vec3::new(side * 0.075, 0.0, 0.175),
            Vec3::new(side * 0.095, -0.012, 0.105),
            0.014,
            12,
            silver.clone(),
        ));
    }
    metal.push(block(
        Vec3::new(0.0, 0.0, 0.195),
        Vec3::new(0.1, 0.08, 0.075),
        0.012,
        silver.clone(),
    ));
    metal.push(rod(
        Vec3::Z * 0.265,
        Vec3::Z * 0.285,
        0.004,
        8,
        silver.clone(),
    ));
    let eyes: Vec<Mesh> = [-1.0, 1.0]
        .into_iter()
        .map(|side| {
            rod(
                Vec3::new(side * 0.022, -0.034, 0.235),
                Vec3::new(side * 0.022, -0.042, 0.235),
                0.011,
                16,
                glow.clone(),
            )
        })
        .collect();
    let mut parts = vec![
        merge(&shell, red),
        merge(&metal, silver),
        merge(&eyes, glow),
    ];
    stand_on_floor(&mut parts);
    parts
}
