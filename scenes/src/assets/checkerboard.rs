//! A planar camera-calibration checkerboard, built from exact geometry (one quad per square),
//! so square edges are sharp at any resolution and inner corners are mesh vertices.
//!
//! **Board frame** (metres): the board lies in its own XY plane at z = 0 and faces **+Z** (the
//! printed side's normal; seen from +Z, +X points right and +Y up). The board is centred on the
//! origin, border included. The pattern has `(inner_cols + 1) × (inner_rows + 1)` squares;
//! square `(row, col)` — row 0 at the top (+Y), column 0 at the left (−X) — is black when
//! `row + col` is even, so the top-left square is black. A white border of `border_m`
//! surrounds the squares.
//!
//! **Inner corners** are where four squares meet. [`inner_corners`] lists them row-major like
//! OpenCV's `findChessboardCorners` on an upright board: left to right, then top to bottom;
//! corner `(r, c)` is at `x = (c − (inner_cols − 1)/2)·s`, `y = ((inner_rows − 1)/2 − r)·s`, z = 0.
//! OpenCV's usual object points `(c·s, r·s, 0)` are the same corners in a frame with its origin
//! at corner (0, 0), x along +X and y along −Y (so its z is −Z, pointing into the board).

use std::sync::Arc;

use glam::Vec3;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::model::{Material, Mesh};

/// The mesh name of a board in a scene file (`"mesh": "builtin:checkerboard"`); the object's
/// optional `checkerboard` entry is its [`CheckerboardSpec`] (default: [`Default`]).
pub const MESH_NAME: &str = "builtin:checkerboard";

/// Size and pattern of a calibration checkerboard (scene-file form:
/// `{"inner_cols": 9, "inner_rows": 6, "square_m": 0.025, "border_m": 0.025}`, each key
/// optional).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CheckerboardSpec {
    /// Inner corners per row (OpenCV's `patternSize.width`), ≥ 2.
    pub inner_cols: u32,
    /// Inner corners per column (OpenCV's `patternSize.height`), ≥ 2.
    pub inner_rows: u32,
    /// Side of one square, metres.
    pub square_m: f32,
    /// Width of the white border around the squares, metres (≥ 0).
    pub border_m: f32,
}

impl Default for CheckerboardSpec {
    /// OpenCV's sample board: 9 × 6 inner corners, here with 25 mm squares and a 25 mm border.
    fn default() -> Self {
        Self {
            inner_cols: 9,
            inner_rows: 6,
            square_m: 0.025,
            border_m: 0.025,
        }
    }
}

impl CheckerboardSpec {
    /// Check the counts and sizes.
    pub fn validate(&self) -> Result<()> {
        if self.inner_cols < 2
            || self.inner_rows < 2
            || self.inner_cols > 200
            || self.inner_rows > 200
        {
            return Err(Error::Value(format!(
                "checkerboard: {}×{} inner corners; each count must be 2..=200",
                self.inner_cols, self.inner_rows
            )));
        }
        if !(self.square_m.is_finite() && self.square_m > 0.0) {
            return Err(Error::Value(format!(
                "checkerboard: square size {} m must be positive",
                self.square_m
            )));
        }
        if !(self.border_m.is_finite() && self.border_m >= 0.0) {
            return Err(Error::Value(format!(
                "checkerboard: border {} m must be ≥ 0",
                self.border_m
            )));
        }
        Ok(())
    }

    /// The square side as written in the scene file, in `f64` (0.025, not the nearest `f32`).
    pub fn square_m_f64(&self) -> f64 {
        as_written(self.square_m)
    }

    /// Full board size (width along X, height along Y) including the border, metres.
    pub fn board_size(&self) -> [f32; 2] {
        [
            (self.inner_cols + 1) as f32 * self.square_m + 2.0 * self.border_m,
            (self.inner_rows + 1) as f32 * self.square_m + 2.0 * self.border_m,
        ]
    }
}

/// Linear base colour of the black squares (printed black reflects a few percent).
pub const BLACK: [f32; 4] = [0.02, 0.02, 0.02, 1.0];
/// Linear base colour of the white squares and the border (matte paper).
pub const WHITE: [f32; 4] = [0.85, 0.85, 0.85, 1.0];

/// The board's meshes: `[black squares, white squares + border]`, both in the board frame
/// (module docs), matte single-sided materials, normals +Z, UVs spanning the whole board
/// (0,0 = top-left, as glTF).
pub fn checkerboard(spec: &CheckerboardSpec) -> Result<Vec<Mesh>> {
    spec.validate()?;
    let matte = |base_color| Material {
        base_color,
        roughness: 0.9,
        ..Material::default()
    };
    let mut black = Mesh {
        material: matte(BLACK),
        ..Mesh::default()
    };
    let mut white = Mesh {
        material: matte(WHITE),
        ..Mesh::default()
    };
    let [bw, bh] = spec.board_size();
    let s = spec.square_m;
    let (cols, rows) = (spec.inner_cols + 1, spec.inner_rows + 1);
    // Left and top edges of the square area.
    let x0 = -(cols as f32) * s / 2.0;
    let y0 = rows as f32 * s / 2.0;
    for row in 0..rows {
        for col in 0..cols {
            let left = x0 + col as f32 * s;
            let top = y0 - row as f32 * s;
            let target = if (row + col) % 2 == 0 {
                &mut black
            } else {
                &mut white
            };
            push_quad(target, [left, top - s], [left + s, top], [bw, bh]);
        }
    }
    let (hx, hy) = (bw / 2.0, bh / 2.0);
    if spec.border_m > 0.0 {
        // Top and bottom strips span the full width; left and right strips fill between them.
        push_quad(&mut white, [-hx, y0], [hx, hy], [bw, bh]);
        push_quad(&mut white, [-hx, -hy], [hx, -y0], [bw, bh]);
        push_quad(&mut white, [-hx, -y0], [x0, y0], [bw, bh]);
        push_quad(&mut white, [-x0, -y0], [hx, y0], [bw, bh]);
    }
    Ok(vec![black, white])
}

/// The board's meshes shared behind `Arc`s, as a scene object holds them.
pub fn board_meshes(spec: &CheckerboardSpec) -> Result<Vec<Arc<Mesh>>> {
    Ok(checkerboard(spec)?.into_iter().map(Arc::new).collect())
}

/// OpenCV's object points of the inner corners, `(c·s, r·s, 0)` for corner (r, c), row-major:
/// the board frame moved to corner (0, 0) with y along −Y (module docs).
pub fn opencv_object_points(spec: &CheckerboardSpec) -> Result<Vec<[f64; 3]>> {
    spec.validate()?;
    let s = as_written(spec.square_m);
    Ok((0..spec.inner_rows)
        .flat_map(|r| (0..spec.inner_cols).map(move |c| [f64::from(c) * s, f64::from(r) * s, 0.0]))
        .collect())
}

/// Inner-corner positions in the board frame in `f64`, with the square size as written in the
/// scene file (0.025, not the nearest `f32`), row-major (module docs).
pub fn inner_corners_f64(spec: &CheckerboardSpec) -> Result<Vec<[f64; 3]>> {
    spec.validate()?;
    let s = as_written(spec.square_m);
    let half_c = f64::from(spec.inner_cols - 1) / 2.0;
    let half_r = f64::from(spec.inner_rows - 1) / 2.0;
    Ok((0..spec.inner_rows)
        .flat_map(|r| {
            (0..spec.inner_cols).map(move |c| {
                [
                    (f64::from(c) - half_c) * s,
                    (half_r - f64::from(r)) * s,
                    0.0,
                ]
            })
        })
        .collect())
}

/// The decimal value an `f32` was written as (its shortest round-trip form), as `f64`.
fn as_written(v: f32) -> f64 {
    v.to_string().parse().unwrap_or(f64::from(v))
}

/// Inner-corner positions in the board frame, row-major (module docs), `inner_cols ×
/// inner_rows` of them.
pub fn inner_corners(spec: &CheckerboardSpec) -> Result<Vec<Vec3>> {
    spec.validate()?;
    let s = spec.square_m;
    let half_c = (spec.inner_cols - 1) as f32 / 2.0;
    let half_r = (spec.inner_rows - 1) as f32 / 2.0;
    Ok((0..spec.inner_rows)
        .flat_map(|r| {
            (0..spec.inner_cols)
                .map(move |c| Vec3::new((c as f32 - half_c) * s, (half_r - r as f32) * s, 0.0))
        })
        .collect())
}

/// Append an axis-aligned rectangle `[min, max]` in the z = 0 plane facing +Z.
fn push_quad(mesh: &mut Mesh, min: [f32; 2], max: [f32; 2], board: [f32; 2]) {
    let base = mesh.positions.len() as u32;
    for (x, y) in [
        (min[0], min[1]),
        (max[0], min[1]),
        (max[0], max[1]),
        (min[0], max[1]),
    ] {
        mesh.positions.push([x, y, 0.0]);
        mesh.normals.push([0.0, 0.0, 1.0]);
        mesh.uvs.push([x / board[0] + 0.5, 0.5 - y / board[1]]);
        mesh.colors.push([1.0; 4]);
    }
    mesh.indices
        .extend_from_slice(&[base, base + 1, base + 2, base, base + 2, base + 3]);
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec() -> CheckerboardSpec {
        CheckerboardSpec {
            inner_cols: 5,
            inner_rows: 3,
            square_m: 0.04,
            border_m: 0.02,
        }
    }

    /// Quads of a mesh as (min corner, max corner).
    fn quads(m: &Mesh) -> Vec<(Vec3, Vec3)> {
        m.indices
            .chunks(6)
            .map(|q| {
                let ps: Vec<Vec3> = q
                    .iter()
                    .map(|&i| Vec3::from(m.positions[i as usize]))
                    .collect();
                let lo = ps.iter().fold(Vec3::splat(f32::MAX), |a, p| a.min(*p));
                let hi = ps.iter().fold(Vec3::splat(f32::MIN), |a, p| a.max(*p));
                (lo, hi)
            })
            .collect()
    }

    #[test]
    fn corners_have_the_count_order_and_spacing() {
        let c = inner_corners(&spec()).unwrap();
        assert_eq!(c.len(), 15);
        assert!(
            (c[0] - Vec3::new(-0.08, 0.04, 0.0)).length() < 1e-6,
            "first corner top-left: {}",
            c[0]
        );
        for r in 0..3 {
            for col in 0..4 {
                let step = c[r * 5 + col + 1] - c[r * 5 + col];
                assert!(
                    (step - Vec3::new(0.04, 0.0, 0.0)).length() < 1e-6,
                    "row step {step}"
                );
            }
        }
        for k in 0..10 {
            let step = c[k + 5] - c[k];
            assert!(
                (step - Vec3::new(0.0, -0.04, 0.0)).length() < 1e-6,
                "column step {step}"
            );
        }
        let centroid = c.iter().copied().sum::<Vec3>() / 15.0;
        assert!(centroid.length() < 1e-6, "board centred: {centroid}");
    }

    #[test]
    fn black_and_white_squares_meet_diagonally_at_each_inner_corner() {
        let meshes = checkerboard(&spec()).unwrap();
        let (black, white) = (quads(&meshes[0]), quads(&meshes[1]));
        assert_eq!(black.len(), 12, "6×4 squares, half black");
        assert_eq!(white.len(), 12 + 4, "white squares + 4 border strips");
        let touching = |qs: &[(Vec3, Vec3)], p: Vec3| -> Vec<Vec3> {
            qs.iter()
                .filter(|(lo, hi)| {
                    [(lo.x, lo.y), (hi.x, lo.y), (hi.x, hi.y), (lo.x, hi.y)]
                        .iter()
                        .any(|&(x, y)| (x - p.x).abs() < 1e-6 && (y - p.y).abs() < 1e-6)
                })
                .map(|(lo, hi)| (*lo + *hi) / 2.0 - p)
                .collect()
        };
        for p in inner_corners(&spec()).unwrap() {
            let b = touching(&black, p);
            let w = touching(&white, p);
            assert_eq!((b.len(), w.len()), (2, 2), "corner {p}");
            // The two black squares sit on opposite diagonals (their offsets cancel), as do the white.
            assert!(
                (b[0] + b[1]).length() < 1e-6 && (w[0] + w[1]).length() < 1e-6,
                "corner {p}"
            );
            assert!(
                (b[0].x * b[0].y) * (w[0].x * w[0].y) < 0.0,
                "black and white on different diagonals at {p}"
            );
        }
        // Top-left square is black.
        let top_left = black
            .iter()
            .any(|(lo, hi)| (lo.x + 0.12).abs() < 1e-6 && (hi.y - 0.08).abs() < 1e-6);
        assert!(top_left);
    }

    #[test]
    fn board_tiles_its_rectangle_exactly_and_faces_plus_z() {
        let meshes = checkerboard(&spec()).unwrap();
        let area: f32 = meshes
            .iter()
            .flat_map(quads)
            .map(|(lo, hi)| (hi.x - lo.x) * (hi.y - lo.y))
            .sum();
        let [w, h] = spec().board_size();
        assert!((w - 0.28).abs() < 1e-6 && (h - 0.2).abs() < 1e-6);
        assert!((area - w * h).abs() < 1e-6, "area {area} vs {}", w * h);
        for m in &meshes {
            for t in m.indices.chunks(3) {
                let [a, b, c] = [0, 1, 2].map(|k| Vec3::from(m.positions[t[k] as usize]));
                assert!(
                    (b - a).cross(c - a).z > 0.0,
                    "counter-clockwise seen from +Z"
                );
            }
            assert!(m.normals.iter().all(|n| *n == [0.0, 0.0, 1.0]));
            assert!(
                m.uvs
                    .iter()
                    .flatten()
                    .all(|u| (-1e-6..=1.0 + 1e-6).contains(u))
            );
        }
    }

    #[test]
    fn scene_files_place_configured_boards_and_reject_stray_specs() {
        let text = r#"{"objects": [
            {"name": "a", "mesh": "builtin:checkerboard", "position": [1, 0, 0],
             "checkerboard": {"inner_cols": 5, "inner_rows": 3, "square_m": 0.04, "border_m": 0.02}},
            {"name": "b", "mesh": "builtin:checkerboard"}]}"#;
        let doc =
            crate::load::load_scene_str(text, "boards.json", std::path::Path::new(".")).unwrap();
        let quads_of = |i: usize| {
            doc.scene.objects[i]
                .meshes
                .iter()
                .map(|m| m.indices.len() / 6)
                .sum::<usize>()
        };
        assert_eq!(
            quads_of(0),
            6 * 4 + 4,
            "5 × 3 inner corners: 6 × 4 squares + border"
        );
        assert_eq!(quads_of(1), 10 * 7 + 4, "default 9 × 6 board");
        let (lo, hi) = doc.scene.objects[0].world_bounds().unwrap();
        assert!((hi.x - lo.x - 0.28).abs() < 1e-5 && (lo.x + hi.x - 2.0).abs() < 1e-5);
        let stray = r#"{"objects": [{"name": "m", "mesh": "builtin:vase", "checkerboard": {}}]}"#;
        let err = crate::load::load_scene_str(stray, "s.json", std::path::Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(err.contains("builtin:checkerboard"), "{err}");
        let bad = r#"{"objects": [{"name": "m", "mesh": "builtin:checkerboard", "checkerboard": {"inner_cols": 1}}]}"#;
        let err = crate::load::load_scene_str(bad, "s.json", std::path::Path::new("."))
            .unwrap_err()
            .to_string();
        assert!(err.contains("inner corners"), "{err}");
        let unknown = r#"{"objects": [{"name": "m", "mesh": "builtin:checkerboard", "checkerboard": {"cols": 4}}]}"#;
        assert!(crate::load::load_scene_str(unknown, "s.json", std::path::Path::new(".")).is_err());
    }

    #[test]
    fn f64_corners_and_object_points_use_the_square_as_written() {
        let c = inner_corners_f64(&spec()).unwrap();
        assert_eq!(c[0], [-2.0 * 0.04, 0.04, 0.0]);
        let o = opencv_object_points(&spec()).unwrap();
        assert_eq!(
            (o[1], o[5], o.len()),
            ([0.04, 0.0, 0.0], [0.0, 0.04, 0.0], 15)
        );
        assert_eq!(spec().square_m_f64(), 0.04);
        for (a, b) in c.iter().zip(inner_corners(&spec()).unwrap()) {
            assert!((a[0] - f64::from(b.x)).abs() < 1e-7 && (a[1] - f64::from(b.y)).abs() < 1e-7);
        }
    }

    #[test]
    fn bad_specs_are_rejected() {
        for bad in [
            CheckerboardSpec {
                inner_cols: 1,
                ..spec()
            },
            CheckerboardSpec {
                square_m: 0.0,
                ..spec()
            },
            CheckerboardSpec {
                border_m: -0.1,
                ..spec()
            },
        ] {
            assert!(checkerboard(&bad).is_err() && inner_corners(&bad).is_err());
        }
        let no_border = CheckerboardSpec {
            border_m: 0.0,
            ..spec()
        };
        assert_eq!(checkerboard(&no_border).unwrap()[1].indices.len(), 12 * 6);
    }
}
