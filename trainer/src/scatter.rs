//! Scatter plots of a network's answers: predicted against true distance, with the diagonal
//! of perfect predictions (how a network errs across the distance range), and every answer's
//! error against its stated interval (whether the interval means what it says).

use std::path::Path;

use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::plot::{font_available, save_png};
use crate::{Error, Result};

/// Side of the square plots, pixels.
const SIDE: u32 = 700;

/// Draw a `SIDE × SIDE` picture with `draw` (errors as text) and save it as a PNG.
fn render_png(
    path: &Path,
    draw: impl FnOnce(&DrawingArea<BitMapBackend, Shift>) -> std::result::Result<(), String>,
) -> Result<()> {
    let mut buf = vec![255u8; (SIDE * SIDE * 3) as usize];
    let err = |e: String| Error::Invalid(format!("{}: plotting failed: {e}", path.display()));
    {
        let root = BitMapBackend::with_buffer(&mut buf, (SIDE, SIDE)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        draw(&root).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let img = RgbImage::from_raw(SIDE, SIDE, buf)
        .ok_or_else(|| err("bitmap has the wrong size".into()))?;
    save_png(path, &img)
}

/// A chart builder with the title and axis label areas when a font is there to write them.
fn builder<'a, 'b>(
    root: &'a DrawingArea<BitMapBackend<'b>, Shift>,
    title: &str,
) -> ChartBuilder<'a, 'b, BitMapBackend<'b>> {
    let mut builder = ChartBuilder::on(root);
    builder.margin(15);
    if font_available() {
        builder
            .caption(title, ("sans-serif", 20))
            .x_label_area_size(40)
            .y_label_area_size(50);
    }
    builder
}

/// Write a PNG of `(true, predicted)` distances (metres) with the line `predicted = true`.
pub fn plot_scatter(path: &Path, title: &str, points: &[(f64, f64)]) -> Result<()> {
    let finite: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|(t, p)| t.is_finite() && p.is_finite())
        .collect();
    // One square range for both axes, so the diagonal is at 45°.
    let hi = finite.iter().map(|&(t, p)| t.max(p)).fold(1.0, f64::max) * 1.05;
    let lo = finite.iter().map(|&(t, p)| t.min(p)).fold(0.0, f64::min);
    render_png(path, |root| {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let mut chart = builder(root, title)
            .build_cartesian_2d(lo..hi, lo..hi)
            .map_err(|x| e(&x))?;
        let mut mesh = chart.configure_mesh();
        if font_available() {
            mesh.x_desc("true distance (m)")
                .y_desc("predicted distance (m)");
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw().map_err(|x| e(&x))?;
        chart
            .draw_series(LineSeries::new(
                [(lo, lo), (hi, hi)],
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(|x| e(&x))?;
        chart
            .draw_series(
                finite
                    .iter()
                    .map(|&(t, p)| Circle::new((t, p), 3, BLUE.mix(0.6).filled())),
            )
            .map_err(|x| e(&x))?;
        Ok(())
    })
}

/// One answer of [`plot_interval_errors`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IntervalPoint {
    /// The stated interval's upper end above the answer, percent.
    pub half_width_percent: f64,
    /// The answer's error, percent of the truth (absolute).
    pub error_percent: f64,
    /// Whether the truth lay inside the interval.
    pub covered: bool,
}

/// Write a PNG of every answer's error against its stated interval's half-width, both in
/// percent on log axes, with the line `error = half-width`: answers whose truth lay outside
/// their interval are red (they sit above the line, or for answers below the truth just
/// under it), the others blue. A calibrated interval puts nine points in ten blue, and the
/// cloud follows the line: wide intervals where the errors are large.
pub fn plot_interval_errors(path: &Path, title: &str, points: &[IntervalPoint]) -> Result<()> {
    // Errors below 0.01 % are drawn at 0.01 % (a log axis has no zero).
    const FLOOR: f64 = 0.01;
    let shown: Vec<(f64, f64, bool)> = points
        .iter()
        .filter(|p| p.half_width_percent.is_finite() && p.error_percent.is_finite())
        .map(|p| {
            (
                p.half_width_percent.max(FLOOR),
                p.error_percent.max(FLOOR),
                p.covered,
            )
        })
        .collect();
    let hi = shown.iter().map(|&(w, e, _)| w.max(e)).fold(10.0, f64::max) * 1.5;
    render_png(path, |root| {
        let e = |e: &dyn std::fmt::Display| e.to_string();
        let mut chart = builder(root, title)
            .build_cartesian_2d((FLOOR..hi).log_scale(), (FLOOR..hi).log_scale())
            .map_err(|x| e(&x))?;
        let mut mesh = chart.configure_mesh();
        if font_available() {
            mesh.x_desc("stated 90 % interval, half-width (%)")
                .y_desc("error (%)");
        } else {
            mesh.disable_x_axis().disable_y_axis();
        }
        mesh.draw().map_err(|x| e(&x))?;
        chart
            .draw_series(LineSeries::new(
                [(FLOOR, FLOOR), (hi, hi)],
                BLACK.mix(0.5).stroke_width(1),
            ))
            .map_err(|x| e(&x))?;
        chart
            .draw_series(shown.iter().map(|&(w, err, covered)| {
                let colour = if covered { BLUE.mix(0.5) } else { RED.mix(0.8) };
                Circle::new((w, err), 3, colour.filled())
            }))
            .map_err(|x| e(&x))?;
        Ok(())
    })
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

    #[test]
    fn answers_outside_their_interval_are_red_and_above_the_line() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("intervals.png");
        let covered: Vec<IntervalPoint> = (1..=20)
            .map(|i| IntervalPoint {
                half_width_percent: f64::from(i),
                error_percent: 0.5 * f64::from(i),
                covered: true,
            })
            .collect();
        plot_interval_errors(&path, "test", &covered).unwrap();
        let red = |img: &RgbImage| img.pixels().filter(|p| p[0] > 200 && p[1] < 120).count();
        let img = image::open(&path).unwrap().to_rgb8();
        assert_eq!(img.dimensions(), (SIDE, SIDE));
        assert_eq!(red(&img), 0, "no answer missed its interval");
        // One answer 40 % off with a ±0.05 % interval: a red point in the upper left.
        let mut all = covered.clone();
        all.push(IntervalPoint {
            half_width_percent: 0.05,
            error_percent: 40.0,
            covered: false,
        });
        plot_interval_errors(&path, "test", &all).unwrap();
        let img = image::open(&path).unwrap().to_rgb8();
        assert!(red(&img) > 10, "the miss is drawn");
        let upper_left_red = (0..SIDE / 2)
            .flat_map(|y| (0..SIDE / 2).map(move |x| (x, y)))
            .filter(|&(x, y)| {
                let p = img.get_pixel(x, y);
                p[0] > 200 && p[1] < 120
            })
            .count();
        assert!(upper_left_red > 10, "{upper_left_red} red pixels up left");
    }
}
