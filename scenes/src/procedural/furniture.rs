//! Furniture and clutter made of boxes: tables, open shelves, (stacked) boxes and columns.

use glam::DVec3;

use super::Piece;
use super::recipe::FurnitureKind;

/// Most boxes one piece of furniture is made of (a shelf: two sides and four boards).
pub const MAX_PARTS: usize = 6;

/// A table top's thickness, metres.
pub const TABLE_TOP_M: f64 = 0.04;

/// One piece of furniture's drawn parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FurniturePlan {
    /// The kind.
    pub kind: FurnitureKind,
    /// Centre of its footprint on the floor (x, y), metres.
    pub center: [f64; 2],
    /// Rotation about +Z, degrees.
    pub yaw_deg: f64,
    /// Size along its own x, y and height, metres (a box kind's lower box).
    pub size: [f64; 3],
    /// Box kind: a second, smaller box stands on the first.
    pub stacked: bool,
}

impl FurniturePlan {
    /// The footprint bounds, world (min, max) — conservative for a turned piece.
    pub fn bounds(&self) -> (DVec3, DVec3) {
        Piece::new(
            DVec3::new(self.center[0], self.center[1], self.size[2] / 2.0),
            DVec3::from_array(self.size),
            self.yaw_deg,
        )
        .bounds()
    }
}

/// The boxes of a piece of furniture (at most [`MAX_PARTS`]).
pub fn furniture_parts(plan: &FurniturePlan) -> Vec<Piece> {
    let [l, w, h] = plan.size;
    let (s, c) = plan.yaw_deg.to_radians().sin_cos();
    let base = DVec3::new(plan.center[0], plan.center[1], 0.0);
    // A box given in the piece's own frame (x, y offsets from its centre, z from the floor).
    let part = |x: f64, y: f64, z: f64, size: [f64; 3]| {
        Piece::new(
            base + DVec3::new(c * x - s * y, s * x + c * y, z),
            DVec3::from_array(size),
            plan.yaw_deg,
        )
    };
    match plan.kind {
        FurnitureKind::Table => {
            let leg = 0.05;
            let (lx, ly) = (l / 2.0 - leg / 2.0 - 0.03, w / 2.0 - leg / 2.0 - 0.03);
            let leg_h = h - TABLE_TOP_M;
            let mut parts = vec![part(0.0, 0.0, h - TABLE_TOP_M / 2.0, [l, w, TABLE_TOP_M])];
            for (sx, sy) in [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)] {
                parts.push(part(sx * lx, sy * ly, leg_h / 2.0, [leg, leg, leg_h]));
            }
            parts
        }
        FurnitureKind::Shelf => {
            let t = 0.03;
            let mut parts = vec![
                part(-(l - t) / 2.0, 0.0, h / 2.0, [t, w, h]),
                part((l - t) / 2.0, 0.0, h / 2.0, [t, w, h]),
            ];
            for k in 0..4 {
                let z = 0.05 + (h - 0.05 - t / 2.0) * k as f64 / 3.0;
                parts.push(part(0.0, 0.0, z, [l - 2.0 * t, w, t]));
            }
            parts
        }
        FurnitureKind::Box => {
            let mut parts = vec![part(0.0, 0.0, h / 2.0, [l, w, h])];
            if plan.stacked {
                let k = 0.7;
                parts.push(part(0.0, 0.0, h + k * h / 2.0, [k * l, k * w, k * h]));
            }
            parts
        }
        FurnitureKind::Column => vec![part(0.0, 0.0, h / 2.0, [l, w, h])],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parts_stand_on_the_floor_within_the_footprint() {
        for kind in [
            FurnitureKind::Table,
            FurnitureKind::Shelf,
            FurnitureKind::Box,
            FurnitureKind::Column,
        ] {
            let plan = FurniturePlan {
                kind,
                center: [2.0, -1.0],
                yaw_deg: 30.0,
                size: [1.2, 0.6, 0.8],
                stacked: true,
            };
            let parts = furniture_parts(&plan);
            assert!(!parts.is_empty() && parts.len() <= MAX_PARTS);
            let (lo, hi) = plan.bounds();
            let bottom = parts
                .iter()
                .map(|p| p.bounds().0.z)
                .fold(f64::INFINITY, f64::min);
            assert!(bottom.abs() < 1e-9, "{kind:?} floats: {bottom}");
            for p in &parts {
                let (a, b) = p.bounds();
                assert!(a.x >= lo.x - 1e-9 && b.x <= hi.x + 1e-9, "{kind:?}");
                assert!(a.y >= lo.y - 1e-9 && b.y <= hi.y + 1e-9, "{kind:?}");
            }
            if kind == FurnitureKind::Table {
                // The top's upper face is at the table height.
                assert!((parts[0].bounds().1.z - 0.8).abs() < 1e-9);
            }
        }
    }
}
