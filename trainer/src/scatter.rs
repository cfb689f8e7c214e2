//! A scatter plot of predicted against true distance, with the diagonal of perfect
//! predictions: the picture of how a network errs across the distance range.

use std::path::Path;

use image::RgbImage;
use plotters::prelude::*;

use crate::plot::{font_available, save_png};
use crate::{Error, Result};

/// Write a PNG of `(true, predicted)` distances (metres) with the line `predicted = true`.
pub fn plot_scatter(path: &Path, title: &str, points: &[(f64, f64)]) -> Result<()> {
    let (w, h) = (700u32, 700u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let err = |e: String| Error::Invalid(format!("{}: plotting failed: {e}", path.display()));
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(t, p)| t.is_finite() && p.is_finite())
        .collect();
    // One square range for both axes, so the diagonal is at 45°.
    let hi = finite.iter().map(|&(t, p)| t.max(p)).fold(1.0, f64::max) * 1.05;
    let lo = finite.iter().map(|&(t, p)| t.min(p)).fold(0.0, f64::min);
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let text = font_available();
        let mut builder = ChartBuilder::on(&root);
        builder.margin(15);
        if text {
            builder
                .caption(title, ("sans-serif", 20))
                .x_label_area_size(40)
                .y_label_area_size(50);
        }
        let mut chart = builder
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(|e| err(e.to_string()))?;
        let mut mesh = chart.configure_mesh();
        if text {
            mesh.x_desc("true distance (m)")
                .y_desc("predicted distance (m)");
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw().map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(LineSeries::new(
                [(lo, lo), (hi, hi)],
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(|e| err(e.to_string()))?;
        chart
            .draw_series(
                finite
                    .iter()
                    .map(|&(t, p)| Circle::new((t, p), 3, BLUE.mix(0.6).filled())),
            )
            .map_err(|e| err(e.to_string()))?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let img =
        RgbImage::from_raw(w, h, buf).ok_or_else(|| err("bitmap has the wrong size".into()))?;
    save_png(path, &img)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_on_the_diagonal_are_drawn_on_it() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("scatter.png");
        let points: Vec<(f64, f64)> = (1..=8).map(|i| (i as f64, i as f64)).collect();
        plot_scatter(&path, "test", &points).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (700, 700));
        let blue = img.pixels().filter(|p| p[2] > 150 && p[0] < 150).count();
        assert!(blue > 8 * 10, "the points are drawn ({blue} blue pixels)");
        // A point far off the diagonal adds blue pixels away from it.
        plot_scatter(&path, "test", &[(1.0, 8.0)]).unwrap();
        let off = image::open(&path).unwrap().to_rgb8();
        let (w, h) = off.dimensions();
        let upper_left = (0..h / 2).flat_map(|y| (0..w / 2).map(move |x| (x, y)));
        assert!(
            upper_left
                .map(|(x, y)| off.get_pixel(x, y))
                .any(|p| p[2] > 150 && p[0] < 150)
        );
    }
}
