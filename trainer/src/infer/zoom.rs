//! Zooming in on the middle of a photo pair whose target moves too little for the network.
//!
//! A network answers from the disparity it sees, in pixels of its small input: a rig with a
//! short baseline (or a far target) shows it a disparity below anything its training targets
//! showed, and it cannot tell the distance. The photos usually have several times the
//! network's pixels, though. Showing the network the middle of the photos at a narrower field
//! of view — the same training camera's principal point and pixel grid, a longer focal length
//! — multiplies every disparity by the zoom, exactly: a target at `Z` then moves as a target at
//! `Z / zoom` did in training, and the answer is multiplied back. The steps, in order:
//!
//! 1. The photos must already show the training camera's field of view per pixel
//!    (`--match-camera`): only then is a disparity's meaning known.
//! 2. Block matching on the network's input as it stands ([`StereoEvidence`]) gives what the
//!    middle of the view moves by ([`StereoEvidence::middle_disparity_px`]); without any
//!    parallax there is nothing to zoom for (the verdict refuses such views).
//! 3. The zoom takes that disparity to the middle of the training disparities (their
//!    geometric mean), never zooming out and never past the photos' own pixels (the crop keeps
//!    at least the network's input size); below [`MIN_ZOOM`] it is not worth a second look,
//!    and a zoom that cannot bring the middle's disparity up to the smallest trained one is
//!    not made either (the target is then farther than the network can tell, and the verdict
//!    says so of the photos as they are).
//!
//! The verdict then judges the zoomed input like any other: the zoom is a way to let the
//! network see its target, not evidence that its answer is right.

use scenes::Intrinsics;

use crate::verdict::StereoEvidence;

/// Zooms below this are not made: the disparity already lies close to the trained ones.
pub const MIN_ZOOM: f64 = 1.25;

/// A zoom chosen for a photo pair.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Zoom {
    /// How many times the middle of the photos is magnified (the focal length per pixel of
    /// width over the training camera's).
    pub factor: f64,
}

impl Zoom {
    /// The zoom for views with `evidence`, a network trained on disparities `trained_px`
    /// (`[min, max]`, pixels of its input), and photos `room` times the input's size in each
    /// direction (the smaller of the two); `None` when no zoom is needed or possible.
    pub fn choose(evidence: &StereoEvidence, trained_px: [f64; 2], room: f64) -> Option<Zoom> {
        let middle = evidence.middle_disparity_px()?;
        let [lo, hi] = trained_px;
        // Half a pixel or less is no parallax: nothing to magnify.
        if !(middle > 0.5 && lo > 0.0 && hi >= lo && room.is_finite()) {
            return None;
        }
        let factor = ((lo * hi).sqrt() / middle).min(room);
        (factor >= MIN_ZOOM && middle * factor >= lo).then_some(Zoom { factor })
    }

    /// The camera that sees the middle of `full`'s view magnified by the zoom: the same focal
    /// length in pixels on a grid [`Zoom::factor`] times smaller, with the principal point at
    /// the same fraction of it. Returns the camera and the zoom its whole-pixel size gives
    /// (its width's ratio).
    pub fn camera(&self, full: &Intrinsics) -> (Intrinsics, f64) {
        let shrink = |n: u32| ((f64::from(n) / self.factor).round() as u32).max(1);
        let (width, height) = (shrink(full.width), shrink(full.height));
        // Pixel centres at integers: the principal point's fraction is of (cx + ½) / width.
        let place = |c: f64, from: u32, to: u32| (c + 0.5) / f64::from(from) * f64::from(to) - 0.5;
        let camera = Intrinsics {
            width,
            height,
            fx: full.fx,
            fy: full.fy,
            cx: place(full.cx, full.width, width),
            cy: place(full.cy, full.height, height),
        };
        (camera, f64::from(full.width) / f64::from(width))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::verdict::Plane;

    /// Two views of a textured wall moving by `d` pixels (view 2 sees view 1's `x` at `x − d`).
    fn wall(d: f32) -> StereoEvidence {
        let texture = |x: f32, y: f32| crate::test_support::value_noise(3, x, y);
        let first = Plane::from_fn(128, 96, |x, y| texture(x as f32, y as f32));
        let second = Plane::from_fn(128, 96, |x, y| texture(x as f32 + d, y as f32));
        StereoEvidence::measure(&first, &second)
    }

    #[test]
    fn a_small_disparity_is_taken_to_the_middle_of_the_trained_ones() {
        // Trained 20–80 px: the middle is 40 px, so a wall at 10 px wants a zoom of 4.
        let middle = wall(10.0).middle_disparity_px().unwrap();
        assert!((middle - 10.0).abs() < 0.3, "{middle}");
        let z = Zoom::choose(&wall(10.0), [20.0, 80.0], 6.0).unwrap();
        assert!((z.factor - 4.0).abs() < 0.15, "{z:?}");
        // Not past the photos' pixels.
        let z = Zoom::choose(&wall(10.0), [20.0, 80.0], 2.5).unwrap();
        assert_eq!(z.factor, 2.5);
        // Not when the photos' pixels cannot bring it to the trained disparities: 10 px × 1.8
        // is still below 20.
        assert_eq!(Zoom::choose(&wall(10.0), [20.0, 80.0], 1.8), None);
        // Inside the trained disparities already, or no parallax, or no room: no zoom.
        assert_eq!(Zoom::choose(&wall(36.0), [20.0, 80.0], 6.0), None);
        assert_eq!(Zoom::choose(&wall(60.0), [20.0, 80.0], 6.0), None);
        assert_eq!(Zoom::choose(&wall(0.0), [20.0, 80.0], 6.0), None);
        assert_eq!(Zoom::choose(&wall(10.0), [20.0, 80.0], 1.0), None);
        assert_eq!(Zoom::choose(&wall(10.0), [20.0, 80.0], f64::NAN), None);
    }

    #[test]
    fn the_zoomed_camera_keeps_the_focal_length_and_the_principal_point_s_place() {
        let full = Intrinsics {
            width: 660,
            height: 495,
            fx: 916.7,
            fy: 916.7,
            cx: 329.5,
            cy: 247.0,
        };
        let zoom = Zoom { factor: 3.0 };
        let (k, factor) = zoom.camera(&full);
        assert_eq!((k.width, k.height), (220, 165));
        assert_eq!(factor, 3.0);
        assert_eq!((k.fx, k.fy), (full.fx, full.fy));
        // The middle stays the middle.
        assert!(
            (k.cx - 109.5).abs() < 1e-9 && (k.cy - 82.0).abs() < 1e-9,
            "{k:?}"
        );
        // Per pixel of width the focal length is three times the full view's: a disparity
        // at the network's input is three times as large.
        let ratio = (k.fx / f64::from(k.width)) / (full.fx / f64::from(full.width));
        assert!((ratio - 3.0).abs() < 1e-9);
    }
}
