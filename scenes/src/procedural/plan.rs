//! Room floor plans: a box, an L (one corner cut away) or a box with a partition wall, as
//! wall pieces, a floor slab and the interior as a union of rectangles.

use glam::DVec3;

use super::{Piece, Rect};

/// Floor slab thickness below z = 0, metres.
pub const FLOOR_THICKNESS_M: f64 = 0.1;

/// A room's drawn parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RoomPlan {
    /// Inner length along x, metres.
    pub length: f64,
    /// Inner width along y, metres.
    pub width: f64,
    /// Wall height, metres.
    pub height: f64,
    /// Wall thickness, metres.
    pub thickness: f64,
    /// The floor plan.
    pub shape: ShapePlan,
}

/// The drawn floor plan.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShapePlan {
    /// A rectangle.
    Box,
    /// A rectangle without one corner: `corner` 0..4 picks (+x if bit 0, +y if bit 1), `cut`
    /// is the removed corner's size along x and y, metres.
    LShape {
        /// Which corner.
        corner: usize,
        /// Size of the cut, metres (x, y).
        cut: [f64; 2],
    },
    /// A wall across the width (along y) at `x`, standing out `length` metres from the side
    /// at y = −width/2 (or +width/2 when `from_max`).
    Partition {
        /// Its x position, metres.
        x: f64,
        /// Its length, metres.
        length: f64,
        /// Whether it stands on the +y side.
        from_max: bool,
    },
}

impl ShapePlan {
    /// The recipe name of the shape.
    pub fn name(&self) -> &'static str {
        match self {
            ShapePlan::Box => "box",
            ShapePlan::LShape { .. } => "l_shape",
            ShapePlan::Partition { .. } => "partition",
        }
    }
}

/// A built room.
#[derive(Debug, Clone, PartialEq)]
pub struct RoomGeometry {
    /// The floor slab (top at z = 0, under the walls too).
    pub floor: Piece,
    /// The walls (a partition last); each wall's own x runs along it, y across it.
    pub walls: Vec<Piece>,
    /// Wall lengths along their own x (for texture scale), same order as `walls`.
    pub wall_lengths: Vec<f64>,
    /// Free floor as a union of overlapping rectangles (inner faces of the walls).
    pub interior: Vec<Rect>,
    /// The partition wall, if any (also the last of `walls`).
    pub partition: Option<Piece>,
    /// Wall height, metres.
    pub height: f64,
}

impl RoomGeometry {
    /// Whether floor point (x, y) is inside the room, at least `margin` from its walls
    /// (a partition is not tested here: it is an obstacle like furniture).
    pub fn inside(&self, x: f64, y: f64, margin: f64) -> bool {
        self.interior.iter().any(|r| r.contains(x, y, margin))
    }

    /// The bounding rectangle of the interior.
    pub fn bounding(&self) -> Rect {
        self.interior.iter().fold(self.interior[0], |a, r| Rect {
            min: [a.min[0].min(r.min[0]), a.min[1].min(r.min[1])],
            max: [a.max[0].max(r.max[0]), a.max[1].max(r.max[1])],
        })
    }

    /// The ceiling slab: the floor slab's footprint (walls included, so the room is closed)
    /// and thickness, its underside at the walls' top.
    pub fn ceiling(&self) -> Piece {
        let f = self.floor;
        Piece::new(
            DVec3::new(f.center.x, f.center.y, self.height + f.size.z / 2.0),
            f.size,
            f.yaw_deg,
        )
    }

    /// The largest interior rectangle.
    pub fn largest(&self) -> Rect {
        self.interior
            .iter()
            .copied()
            .fold(
                self.interior[0],
                |a, r| if r.area() > a.area() { r } else { a },
            )
    }
}

/// A wall between floor points `a` and `b` (axis-aligned), on the side away from `inward`
/// (a unit x or y direction pointing into the room), extended by the thickness at both ends
/// so corners close.
fn wall(a: [f64; 2], b: [f64; 2], inward: [f64; 2], t: f64, h: f64) -> (Piece, f64) {
    let along_x = (a[1] - b[1]).abs() < 1e-12;
    let mid = [(a[0] + b[0]) / 2.0, (a[1] + b[1]) / 2.0];
    let len = (a[0] - b[0]).abs() + (a[1] - b[1]).abs() + 2.0 * t;
    let centre = DVec3::new(
        mid[0] - inward[0] * t / 2.0,
        mid[1] - inward[1] * t / 2.0,
        h / 2.0,
    );
    let yaw = if along_x { 0.0 } else { 90.0 };
    (Piece::new(centre, DVec3::new(len, t, h), yaw), len)
}

/// Build the room of a plan.
pub fn build_room(plan: &RoomPlan) -> RoomGeometry {
    let (hl, hw, t, h) = (
        plan.length / 2.0,
        plan.width / 2.0,
        plan.thickness,
        plan.height,
    );
    let floor = Piece::new(
        DVec3::new(0.0, 0.0, -FLOOR_THICKNESS_M / 2.0),
        DVec3::new(
            plan.length + 2.0 * t,
            plan.width + 2.0 * t,
            FLOOR_THICKNESS_M,
        ),
        0.0,
    );
    let mut walls = Vec::new();
    let mut partition = None;
    let interior;
    match plan.shape {
        ShapePlan::Box | ShapePlan::Partition { .. } => {
            walls.push(wall([-hl, -hw], [hl, -hw], [0.0, 1.0], t, h));
            walls.push(wall([-hl, hw], [hl, hw], [0.0, -1.0], t, h));
            walls.push(wall([-hl, -hw], [-hl, hw], [1.0, 0.0], t, h));
            walls.push(wall([hl, -hw], [hl, hw], [-1.0, 0.0], t, h));
            interior = vec![Rect {
                min: [-hl, -hw],
                max: [hl, hw],
            }];
            if let ShapePlan::Partition {
                x,
                length,
                from_max,
            } = plan.shape
            {
                let side = if from_max { hw } else { -hw };
                let y = side - side.signum() * length / 2.0;
                let p = Piece::new(DVec3::new(x, y, h / 2.0), DVec3::new(length, t, h), 90.0);
                walls.push((p, length));
                partition = Some(p);
            }
        }
        ShapePlan::LShape { corner, cut } => {
            // Built for the cut at (+x, +y), then mirrored: (sx, sy) flip the axes.
            let sx = if corner & 1 == 1 { 1.0 } else { -1.0 };
            let sy = if corner & 2 == 2 { 1.0 } else { -1.0 };
            let m = |p: [f64; 2]| [p[0] * sx, p[1] * sy];
            let d = |v: [f64; 2]| [v[0] * sx, v[1] * sy];
            let (cx, cy) = (hl - cut[0], hw - cut[1]);
            let edges = [
                ([-hl, -hw], [hl, -hw], [0.0, 1.0]),
                ([-hl, -hw], [-hl, hw], [1.0, 0.0]),
                ([-hl, hw], [cx, hw], [0.0, -1.0]),
                ([cx, cy], [cx, hw], [-1.0, 0.0]),
                ([cx, cy], [hl, cy], [0.0, -1.0]),
                ([hl, -hw], [hl, cy], [-1.0, 0.0]),
            ];
            for (a, b, inward) in edges {
                walls.push(wall(m(a), m(b), d(inward), t, h));
            }
            let rect = |a: [f64; 2], b: [f64; 2]| {
                let (a, b) = (m(a), m(b));
                Rect {
                    min: [a[0].min(b[0]), a[1].min(b[1])],
                    max: [a[0].max(b[0]), a[1].max(b[1])],
                }
            };
            interior = vec![rect([-hl, -hw], [hl, cy]), rect([-hl, -hw], [cx, hw])];
        }
    }
    let (walls, wall_lengths) = walls.into_iter().unzip();
    RoomGeometry {
        floor,
        walls,
        wall_lengths,
        interior,
        partition,
        height: h,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(shape: ShapePlan) -> RoomPlan {
        RoomPlan {
            length: 10.0,
            width: 6.0,
            height: 3.0,
            thickness: 0.1,
            shape,
        }
    }

    /// Walls lie outside the interior, touch it, and close it: a ray from inside in any
    /// horizontal direction hits a wall.
    fn check_closed(room: &RoomGeometry) {
        for w in &room.walls {
            let (lo, hi) = w.bounds();
            assert!((hi.z - 3.0).abs() < 1e-9 && lo.z.abs() < 1e-9);
        }
        for r in &room.interior {
            let c = DVec3::new(
                (r.min[0] + r.max[0]) / 2.0,
                (r.min[1] + r.max[1]) / 2.0,
                1.0,
            );
            for k in 0..36 {
                let a = (k as f64 * 10.0).to_radians();
                let dir = DVec3::new(a.cos(), a.sin(), 0.0);
                assert!(
                    room.walls.iter().any(|w| w.ray_entry(c, dir).is_some()),
                    "open towards {dir}"
                );
            }
            for w in room
                .walls
                .iter()
                .take(room.walls.len() - room.partition.iter().count())
            {
                assert!(w.distance(c) > 0.0, "centre inside a wall");
            }
        }
    }

    #[test]
    fn the_ceiling_closes_every_shape_at_the_walls_top() {
        let shapes = [
            ShapePlan::Box,
            ShapePlan::LShape {
                corner: 3,
                cut: [4.0, 2.0],
            },
            ShapePlan::Partition {
                x: 1.0,
                length: 4.0,
                from_max: true,
            },
        ];
        for shape in shapes {
            let room = build_room(&plan(shape));
            let (lo, hi) = room.ceiling().bounds();
            assert!((lo.z - 3.0).abs() < 1e-9 && (hi.z - 3.1).abs() < 1e-9);
            for w in &room.walls {
                let (wl, wh) = w.bounds();
                assert!(wl.x >= lo.x - 1e-9 && wl.y >= lo.y - 1e-9, "{shape:?}");
                assert!(wh.x <= hi.x + 1e-9 && wh.y <= hi.y + 1e-9, "{shape:?}");
            }
            // Straight up from anywhere inside, the ray meets the ceiling 1.5 m above.
            for r in &room.interior {
                let c = DVec3::new(r.min[0] + 0.2, r.max[1] - 0.2, 1.5);
                let hit = room.ceiling().ray_entry(c, DVec3::Z);
                assert!(hit.is_some_and(|s| (s - 1.5).abs() < 1e-9), "{shape:?}");
            }
        }
    }

    #[test]
    fn a_box_room_has_four_walls_around_its_interior() {
        let room = build_room(&plan(ShapePlan::Box));
        assert_eq!(room.walls.len(), 4);
        check_closed(&room);
        assert!(room.inside(4.9, 2.9, 0.05) && !room.inside(5.1, 0.0, 0.0));
        // The inner face of the +y wall is at y = 3.
        let north = room.walls[1];
        assert!((north.distance(DVec3::new(0.0, 2.9, 1.0)) - 0.1).abs() < 1e-9);
        assert!((room.floor.bounds().1.z).abs() < 1e-12);
    }

    #[test]
    fn an_l_room_misses_its_cut_corner() {
        for corner in 0..4 {
            let room = build_room(&plan(ShapePlan::LShape {
                corner,
                cut: [4.0, 2.0],
            }));
            assert_eq!(room.walls.len(), 6);
            check_closed(&room);
            let (sx, sy) = (
                if corner & 1 == 1 { 1.0 } else { -1.0 },
                if corner & 2 == 2 { 1.0 } else { -1.0 },
            );
            assert!(!room.inside(4.0 * sx, 2.5 * sy, 0.0), "cut corner {corner}");
            assert!(room.inside(4.0 * sx, -2.5 * sy, 0.0));
            assert!(room.inside(-4.0 * sx, 2.5 * sy, 0.0));
            // The re-entrant corner's walls reject points next to it.
            let near = DVec3::new((1.0 + 0.05) * sx, (1.0 + 0.05) * sy, 1.0);
            assert!(room.walls.iter().any(|w| w.distance(near) < 0.1));
            // Two arms: 10 × 4 and 6 × 6 (overlapping in 6 × 4): 52 m² of floor.
            let areas: Vec<f64> = room.interior.iter().map(Rect::area).collect();
            assert_eq!(areas, vec![40.0, 36.0]);
        }
    }

    #[test]
    fn a_partition_stands_out_from_one_side() {
        let room = build_room(&plan(ShapePlan::Partition {
            x: 1.0,
            length: 4.0,
            from_max: false,
        }));
        assert_eq!(room.walls.len(), 5);
        let p = room.partition.unwrap();
        let (lo, hi) = p.bounds();
        assert!(
            (lo.y + 3.0).abs() < 1e-9 && (hi.y - 1.0).abs() < 1e-9,
            "{lo} {hi}"
        );
        assert!((lo.x - 0.95).abs() < 1e-9 && (hi.x - 1.05).abs() < 1e-9);
        assert_eq!(room.wall_lengths[4], 4.0);
    }
}
