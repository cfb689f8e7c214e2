//! A tiny hand-made parallax dataset for training tests (shared by the trainer's tests and the
//! binary's end-to-end tests): PNG views of a bright square whose size and disparity shrink with
//! distance, label JSON and `index.jsonl`, as `parallax generate` lays them out.
#![allow(dead_code)] // each test crate uses a different part

use std::path::Path;

/// View width in pixels.
pub const W: u32 = 32;
/// View height in pixels.
pub const H: u32 = 24;

/// How a toy dataset is made: view size, focal length, rig.
#[derive(Debug, Clone, Copy)]
pub struct Toy {
    /// View width, pixels.
    pub width: u32,
    /// View height, pixels.
    pub height: u32,
    /// Focal length as a multiple of the default camera's (30 px at 32 px width).
    pub focal_factor: f64,
    /// `rig.kind` of the labels (no `rig` at all when `None`).
    pub rig: Option<&'static str>,
}

impl Default for Toy {
    fn default() -> Self {
        Toy {
            width: W,
            height: H,
            focal_factor: 1.0,
            rig: None,
        }
    }
}

/// A pair whose views show a bright square: nearer looks bigger and shifts more.
pub fn write_pair(root: &Path, index: u64, distance: f64) {
    write_toy_pair(root, index, distance, Toy::default())
}

/// [`write_pair`] for another view size, focal length or a rig.
pub fn write_toy_pair(root: &Path, index: u64, distance: f64, toy: Toy) {
    let (w, h) = (toy.width, toy.height);
    // Sizes scale with the view width: the same scene seen by the same camera at another size.
    let px = f64::from(w) / f64::from(W);
    let size = (px * 40.0 / distance).round() as i64;
    let disparity = (px * 24.0 / distance).round() as i64;
    for (view, shift) in [(1, disparity / 2), (2, -disparity / 2)] {
        let (cx, cy) = (w as i64 / 2 + shift, h as i64 / 2);
        let img = image::RgbImage::from_fn(w, h, |x, y| {
            let inside = (x as i64 - cx).abs() <= size / 2 && (y as i64 - cy).abs() <= size / 2;
            if inside {
                image::Rgb([230, 200, 40])
            } else {
                image::Rgb([30, 40, 60])
            }
        });
        img.save(root.join(format!("images/{index:06}_{view}.png")))
            .unwrap();
    }
    let f = 30.0 * px * toy.focal_factor;
    let (kx, ky) = (f64::from(w) / 2.0, f64::from(h) / 2.0);
    let cam = |n: u32| {
        serde_json::json!({
            "image": format!("images/{index:06}_{n}.png"), "image_size": {"width": w, "height": h},
            "K": [[f, 0.0, kx], [0.0, f, ky], [0.0, 0.0, 1.0]],
            // A camera at the origin looking along world +x (Z up): camera x = world −y,
            // camera y = world −z, so target_offset_world = Rᵀ · target_in_cam.
            "R_world_to_cam": [[0.0, -1.0, 0.0], [0.0, 0.0, -1.0], [1.0, 0.0, 0.0]],
            "t_world_to_cam": [0.0, 0.0, 0.0], "position_world": [0.0, 0.0, 0.0],
            "target_in_cam": [0.1, -0.05, distance], "target_offset_world": [distance, -0.1, 0.05],
            "distance_m": distance, "visible_fraction": 1.0
        })
    };
    let mut label = serde_json::json!({
        "schema": "parallax.pair/1", "index": index, "seed": 1, "conventions": "test",
        "target": {"name": "box", "center_world": [0.0, 0.0, 0.0], "size_m": 0.2},
        "cameras": [cam(1), cam(2)], "distance_m": distance
    });
    if let Some(kind) = toy.rig {
        label["rig"] = serde_json::json!({"kind": kind, "baseline_m": 1.0});
    }
    std::fs::write(
        root.join(format!("labels/{index:06}.json")),
        label.to_string(),
    )
    .unwrap();
}

/// Write pairs `first_index..first_index + n` with `index.jsonl`; returns their distances.
pub fn make_dataset(root: &Path, n: u64, first_index: u64) -> Vec<f64> {
    make_toy_dataset(root, n, first_index, Toy::default())
}

/// [`make_dataset`] for another view size, focal length or a rig.
pub fn make_toy_dataset(root: &Path, n: u64, first_index: u64, toy: Toy) -> Vec<f64> {
    std::fs::create_dir_all(root.join("images")).unwrap();
    std::fs::create_dir_all(root.join("labels")).unwrap();
    let mut index = String::new();
    let mut distances = Vec::new();
    for i in first_index..first_index + n {
        let d = 2.0 + (i % 8) as f64 * 0.5;
        write_toy_pair(root, i, d, toy);
        distances.push(d);
        index += &serde_json::json!({
            "index": i, "label": format!("labels/{i:06}.json"),
            "images": [format!("images/{i:06}_1.png"), format!("images/{i:06}_2.png")],
            "distance_m": d, "target": "box"
        })
        .to_string();
        index.push('\n');
    }
    std::fs::write(root.join("index.jsonl"), index).unwrap();
    distances
}

/// The `train_loss` of every line of a run's `metrics.jsonl`, in order.
pub fn train_losses(metrics: &Path) -> Vec<f64> {
    std::fs::read_to_string(metrics)
        .unwrap()
        .lines()
        .map(|l| {
            serde_json::from_str::<serde_json::Value>(l).unwrap()["train_loss"]
                .as_f64()
                .unwrap()
        })
        .collect()
}
