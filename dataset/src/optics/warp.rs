//! Warp maps from margin renders to distorted frames, one per camera geometry.
//!
//! A [`WarpMap`] depends only on the camera's intrinsics, the coefficients and the render
//! scale, so every pair of a dataset without focal-length jitter shares one map; with jitter
//! the cache holds the most recent few geometries.

use std::collections::HashMap;
use std::sync::Arc;

use renderer::Frame;
use scenes::Intrinsics;

use crate::error::{Error, Result};
use crate::optics::lens::{DistCoeffs, Lens, WarpMap, warp_depth, warp_ids, warp_rgb8};

/// Geometries kept at most (each map is 16 bytes per output pixel).
const CAPACITY: usize = 16;

/// The margin render and warp of one camera geometry.
#[derive(Debug)]
pub struct LensWarp {
    lens: Lens,
    render: Intrinsics,
    map: WarpMap,
}

impl LensWarp {
    /// Build the lens at `k`, its margin render at `scale` and the map between them.
    pub fn new(k: &Intrinsics, dist: &DistCoeffs, scale: f64) -> Result<Self> {
        let lens = Lens::new(*k, *dist)?;
        let render = lens.render_intrinsics(scale)?;
        let map = WarpMap::distort(&lens, &render)?;
        Ok(Self { lens, render, map })
    }

    /// The lens (K and coefficients of the distorted image).
    pub fn lens(&self) -> &Lens {
        &self.lens
    }

    /// Intrinsics of the pinhole margin render.
    pub fn render(&self) -> &Intrinsics {
        &self.render
    }

    /// Warp a margin-render frame to the distorted image: colour bilinear, depth, ids and the
    /// silhouette nearest (passes that did not run stay empty).
    pub fn apply(&self, frame: &Frame) -> Result<Frame> {
        if (frame.width, frame.height) != (self.render.width, self.render.height) {
            return Err(Error::InvalidArgument(format!(
                "margin render is {}×{}, the warp expects {}×{}",
                frame.width, frame.height, self.render.width, self.render.height
            )));
        }
        let rgb = if frame.rgb.is_empty() {
            Vec::new()
        } else {
            warp_rgb8(&self.map, &frame.rgb)?
        };
        let depth = if frame.depth.is_empty() {
            Vec::new()
        } else {
            warp_depth(&self.map, &frame.depth)?
        };
        let nearest = |labels: &[u16]| {
            if labels.is_empty() {
                Ok(Vec::new())
            } else {
                warp_ids(&self.map, labels)
            }
        };
        Ok(Frame {
            width: self.map.width(),
            height: self.map.height(),
            rgb,
            depth,
            ids: nearest(&frame.ids)?,
            silhouette: nearest(&frame.silhouette)?,
        })
    }
}

/// Warps by camera geometry (intrinsics bit patterns, coefficients and scale are fixed per
/// dataset).
#[derive(Debug, Default)]
pub struct WarpCache {
    maps: HashMap<[u64; 5], Arc<LensWarp>>,
    /// Keys in insertion order, to drop the oldest when full.
    order: Vec<[u64; 5]>,
}

impl WarpCache {
    /// The warp of intrinsics `k`, built on first use.
    pub fn get(&mut self, k: &Intrinsics, dist: &DistCoeffs, scale: f64) -> Result<Arc<LensWarp>> {
        let key = [
            (u64::from(k.width) << 32) | u64::from(k.height),
            k.fx.to_bits(),
            k.fy.to_bits(),
            k.cx.to_bits(),
            k.cy.to_bits(),
        ];
        if let Some(w) = self.maps.get(&key) {
            return Ok(w.clone());
        }
        let warp = Arc::new(LensWarp::new(k, dist, scale)?);
        if self.order.len() >= CAPACITY {
            let oldest = self.order.remove(0);
            self.maps.remove(&oldest);
        }
        self.order.push(key);
        self.maps.insert(key, warp.clone());
        Ok(warp)
    }

    /// Number of geometries held.
    pub fn len(&self) -> usize {
        self.maps.len()
    }

    /// Whether no warp has been built yet.
    pub fn is_empty(&self) -> bool {
        self.maps.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optics::lens::lens_preset;

    #[test]
    fn one_map_per_geometry_and_frames_keep_their_values() {
        let preset = lens_preset("drone-wide").unwrap();
        let k = preset.intrinsics(64, 48);
        let mut cache = WarpCache::default();
        let a = cache.get(&k, &preset.dist, 1.0).unwrap();
        let b = cache.get(&k, &preset.dist, 1.0).unwrap();
        assert!(Arc::ptr_eq(&a, &b));
        let other = Intrinsics {
            fx: k.fx * 1.1,
            fy: k.fy * 1.1,
            ..k
        };
        cache.get(&other, &preset.dist, 1.0).unwrap();
        assert_eq!(cache.len(), 2);
        for i in 0..CAPACITY + 3 {
            let k = Intrinsics {
                fx: k.fx + i as f64,
                ..k
            };
            cache.get(&k, &preset.dist, 1.0).unwrap();
        }
        assert_eq!(cache.len(), CAPACITY);

        let r = *a.render();
        let n = (r.width * r.height) as usize;
        let frame = Frame {
            width: r.width,
            height: r.height,
            rgb: vec![7; 3 * n],
            depth: (0..n).map(|i| i as f32).collect(),
            ids: (0..n).map(|i| (i % 5) as u16).collect(),
            silhouette: (0..n).map(|i| (i % 5) as u16).collect(),
        };
        let out = a.apply(&frame).unwrap();
        assert_eq!(
            out.silhouette, out.ids,
            "the silhouette is warped like the ids"
        );
        assert_eq!((out.width, out.height), (64, 48));
        assert!(out.rgb.iter().all(|&v| v == 7), "a flat colour stays flat");
        // Nearest sampling: every warped depth and id exists in the source, paired.
        for (d, id) in out.depth.iter().zip(&out.ids) {
            assert_eq!((*d as usize % 5) as u16, *id);
        }
        let ids_only = Frame {
            rgb: vec![],
            depth: vec![],
            silhouette: vec![],
            ..frame.clone()
        };
        let out = a.apply(&ids_only).unwrap();
        assert!(out.rgb.is_empty() && out.depth.is_empty() && out.silhouette.is_empty());
        assert_eq!(out.ids.len(), 64 * 48);
        let wrong = Frame {
            width: r.width - 1,
            ..frame
        };
        assert!(a.apply(&wrong).is_err());
    }
}
