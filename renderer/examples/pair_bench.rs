//! Renderer-only pair throughput on the built-in thesis rooms, the way `parallax generate`
//! renders a pair: per view one colour + depth + ids render with the target's silhouette
//! (validity); the lighting changes every pair, so the sun's shadow map is drawn once per pair.
//!
//! `cargo run --release -p renderer --example pair_bench -- [PAIRS] [WIDTH HEIGHT] [MSAA] [SHADOWS 0/1] [vulkan|gl] [vary|fixed]`
//!
//! Prints pairs/s, wall and process-CPU ms per pair. Cameras follow the thesis rig
//! (X 0.6–8.6 m in front of the target, 1 m baseline, Z 0.75–2 m) from a fixed LCG, so runs are
//! comparable.

use std::time::{Duration, Instant};

use glam::{DVec3, Vec3};
use renderer::{Backend, Passes, RenderOptions, Renderer, View};
use scenes::{Camera, Light, ObjectKind};

struct Lcg(u64);

impl Lcg {
    fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1_442_695_040_888_963_407);
        lo + (hi - lo) * ((self.0 >> 11) as f64 / (1u64 << 53) as f64)
    }
}

/// CPU seconds (user + system) of this process, all threads (Linux `/proc/self/stat`): steadier
/// than wall time on a machine shared with other jobs.
fn cpu_seconds() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    let fields: Vec<&str> = stat
        .rsplit_once(')')
        .map_or(vec![], |(_, rest)| rest.split_whitespace().collect());
    let ticks = |i: usize| {
        fields
            .get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(0.0)
    };
    // Fields after the command: state is 0, utime 11, stime 12 (clock ticks, 100 per second).
    (ticks(11) + ticks(12)) / 100.0
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).cloned().unwrap_or(default.to_owned());
    let pairs: usize = arg(0, "40").parse()?;
    let width: u32 = arg(1, "320").parse()?;
    let height: u32 = arg(2, "240").parse()?;
    let msaa: u32 = arg(3, "4").parse()?;
    let shadows = arg(4, "1") == "1";
    let backend: Backend = arg(5, "vulkan").parse()?;
    // `fixed`: one lighting state for the whole run (shadow map drawn once, then cached).
    let fixed_sun = arg(6, "vary") == "fixed";
    // `color`: full renders without depth and ids (isolates the labels cost).
    let color_only = arg(7, "all") == "color";

    let doc = scenes::default_scene()?;
    let scene = &doc.scene;
    let mut renderer = Renderer::new(backend)?;
    let gpu = renderer.upload(scene)?;
    let intrinsics = scene.intrinsics.with_image_size(width, height);
    let targets: Vec<(usize, DVec3)> = scene
        .objects
        .iter()
        .enumerate()
        .filter(|(_, o)| o.kind == ObjectKind::Item)
        .filter_map(|(i, o)| {
            o.world_bounds()
                .map(|(a, b)| (i, ((a + b) / 2.0).as_dvec3()))
        })
        .collect();
    let full = RenderOptions {
        msaa,
        shadows,
        passes: Passes {
            color: true,
            depth: !color_only,
            ids: !color_only,
            silhouette: None,
        },
        ..Default::default()
    };
    let mut rng = Lcg(7);
    let mut checksum = 0u64;
    let mut render_time = Duration::ZERO;
    let mut cpu_start = 0.0;
    for p in 0..pairs + 2 {
        if p == 2 {
            // Two warm-up pairs: target allocation and first pipeline use.
            render_time = Duration::ZERO;
            cpu_start = cpu_seconds();
        }
        let (target, centre) = targets[p % targets.len()];
        let dx = rng.uniform(0.6, 8.6);
        let x = if centre.x > 0.0 {
            centre.x - dx
        } else {
            centre.x + dx
        };
        let y1 = rng.uniform(centre.y - 1.85, centre.y + 1.85);
        let y2 = if y1 - centre.y < 0.0 {
            y1 + 1.0
        } else {
            y1 - 1.0
        };
        let z = rng.uniform(0.75, 2.0);
        let cameras = [
            Camera::look_at(intrinsics, DVec3::new(x, y1, z), centre)?,
            Camera::look_at(intrinsics, DVec3::new(x, y2, z), centre)?,
        ];
        let mut lighting = scene.lighting.clone();
        let azimuth = rng.uniform(0.0, std::f64::consts::TAU) as f32;
        let azimuth = if fixed_sun { 0.3 } else { azimuth };
        for light in &mut lighting.lights {
            if let Light::Sun { direction, .. } = light {
                let (s, c) = azimuth.sin_cos();
                *direction = Vec3::new(
                    c * direction.x - s * direction.y,
                    s * direction.x + c * direction.y,
                    direction.z,
                );
            }
        }
        let mut options = full.clone();
        options.passes.silhouette = (!color_only).then_some(target);
        let t = Instant::now();
        for camera in &cameras {
            let view = View {
                camera,
                lighting: &lighting,
                options: &options,
                object_transforms: None,
                visible: None,
                materials: &[],
            };
            let frame = renderer.render(&gpu, &view)?;
            checksum += frame.rgb.iter().map(|&b| u64::from(b)).sum::<u64>();
            checksum += frame.silhouette.iter().filter(|&&id| id != 0).count() as u64;
        }
        render_time += t.elapsed();
    }
    let cpu_ms = (cpu_seconds() - cpu_start) * 1e3 / pairs as f64;
    let total = render_time;
    let load = std::fs::read_to_string("/proc/loadavg").unwrap_or_default();
    println!(
        "{width}x{height} msaa {msaa} shadows {shadows} {backend:?}: {:.1} pairs/s ({:.1} ms/pair; CPU {cpu_ms:.1} ms/pair) checksum {checksum} load {}",
        pairs as f64 / total.as_secs_f64(),
        total.as_secs_f64() * 1e3 / pairs as f64,
        load.split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" ")
    );
    Ok(())
}
