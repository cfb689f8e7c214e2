//! Print the size and triangle count of every built-in asset (the figures in
//! `docs/scene-format.md`): `cargo run -p scenes --example asset_stats`.

use glam::Vec3;

fn main() {
    for name in scenes::assets::BUILTIN_NAMES {
        let Some(meshes) = scenes::assets::builtin(name) else {
            continue;
        };
        let (mut lo, mut hi) = (Vec3::MAX, Vec3::MIN);
        for p in meshes.iter().flat_map(|m| &m.positions) {
            lo = lo.min(Vec3::from(*p));
            hi = hi.max(Vec3::from(*p));
        }
        let tris: usize = meshes.iter().map(|m| m.indices.len() / 3).sum();
        println!(
            "{name}: {} meshes, {tris} triangles, size {:.3} x {:.3} x {:.3} m",
            meshes.len(),
            hi.x - lo.x,
            hi.y - lo.y,
            hi.z - lo.z
        );
        for (i, m) in meshes.iter().enumerate() {
            let (mut a, mut b) = (Vec3::MAX, Vec3::MIN);
            for p in &m.positions {
                a = a.min(Vec3::from(*p));
                b = b.max(Vec3::from(*p));
            }
            println!(
                "  mesh {i}: {} triangles, size {:.3} x {:.3} x {:.3}",
                m.indices.len() / 3,
                b.x - a.x,
                b.y - a.y,
                b.z - a.z
            );
        }
    }
}
