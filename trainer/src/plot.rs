//! PNG plots in the run folder: loss and MAPE curves (thesis Fig 5.1) drawn with plotters, and
//! the first convolution's filters (thesis Fig 4.10a) drawn pixel by pixel, and the error per
//! group of `parallax eval --by KEY`.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use dataset::write_atomic;
use image::{Rgb, RgbImage};
use plotters::prelude::*;

use crate::group::{GroupValue, GroupedReport};
use crate::metrics::Report;
use crate::model::Net;
use crate::run::{MetricsLine, RunDir};
use crate::{Error, Result};

/// Where the curve labels' font is looked for (Debian/Ubuntu package `fonts-dejavu-core`).
pub const FONT_PATHS: [&str; 2] = [
    "/usr/share/fonts/truetype/dejavu/DejaVuSans.ttf",
    "/usr/share/fonts/TTF/DejaVuSans.ttf",
];

/// Register DejaVu Sans with plotters once; `false` if no font file was found (plots are then
/// drawn without text).
pub(crate) fn font_available() -> bool {
    static FONT: OnceLock<bool> = OnceLock::new();
    *FONT.get_or_init(|| {
        for p in FONT_PATHS {
            if let Ok(bytes) = std::fs::read(p) {
                // plotters keeps the font for the process's lifetime.
                let bytes: &'static [u8] = Box::leak(bytes.into_boxed_slice());
                if plotters::style::register_font("sans-serif", FontStyle::Normal, bytes).is_ok() {
                    return true;
                }
            }
        }
        false
    })
}

/// Write `loss.png`, `mape.png` and `filters.png` into the run folder.
pub fn write_plots(run: &RunDir, history: &[MetricsLine], net: &Net) -> Result<()> {
    let curve = |get: fn(&MetricsLine) -> (Option<f64>, Option<f64>)| -> Vec<(f64, Option<f64>, Option<f64>)> {
        history
            .iter()
            .map(|l| {
                let (t, v) = get(l);
                (l.step as f64, t, v)
            })
            .collect()
    };
    let loss = curve(|l| (l.train_loss, l.val_loss));
    let mape = curve(|l| (l.train_mape, l.val_mape));
    plot_curves(&run.root.join("loss.png"), "Loss", &loss, true)?;
    plot_curves(&run.root.join("mape.png"), "MAPE (%)", &mape, false)?;
    if let Some((w, dims)) = net.first_conv_weights() {
        save_png(&run.root.join("filters.png"), &filter_grid(&w, dims))?;
    }
    Ok(())
}

pub(crate) fn save_png(path: &Path, image: &RgbImage) -> Result<()> {
    let mut bytes = Vec::new();
    image
        .write_to(
            &mut std::io::Cursor::new(&mut bytes),
            image::ImageFormat::Png,
        )
        .map_err(|e| Error::Invalid(format!("{}: cannot encode PNG: {e}", path.display())))?;
    Ok(write_atomic(path, &bytes)?)
}

/// Train (blue) and validation (red) curves against the step.
fn plot_curves(
    path: &Path,
    title: &str,
    points: &[(f64, Option<f64>, Option<f64>)],
    log: bool,
) -> Result<()> {
    let (w, h) = (800u32, 500u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let err = |e: String| Error::Invalid(format!("{}: plotting failed: {e}", path.display()));
    let finite = |v: f64| v.is_finite() && (!log || v > 0.0);
    let values: Vec<f64> = points
        .iter()
        .flat_map(|p| [p.1, p.2])
        .flatten()
        .filter(|&v| finite(v))
        .collect();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        if !values.is_empty() {
            let x1 = points.iter().map(|p| p.0).fold(1.0, f64::max);
            let lo = values.iter().cloned().fold(f64::INFINITY, f64::min);
            let hi = values.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let (lo, hi) = if hi > lo {
                (lo, hi)
            } else {
                (lo * 0.9 - 1e-9, hi * 1.1 + 1e-9)
            };
            let text = font_available();
            let mut builder = ChartBuilder::on(&root);
            builder.margin(15);
            if text {
                builder
                    .caption(title, ("sans-serif", 22))
                    .x_label_area_size(35)
                    .y_label_area_size(60);
            }
            let train: Vec<(f64, f64)> = points
                .iter()
                .filter_map(|p| p.1.filter(|&v| finite(v)).map(|v| (p.0, v)))
                .collect();
            let val: Vec<(f64, f64)> = points
                .iter()
                .filter_map(|p| p.2.filter(|&v| finite(v)).map(|v| (p.0, v)))
                .collect();
            macro_rules! draw {
                ($chart:expr) => {{
                    let mut chart = $chart;
                    let mut mesh = chart.configure_mesh();
                    if !text {
                        mesh.disable_x_axis().disable_y_axis();
                    } else {
                        mesh.x_desc("step")
                            .y_desc(title)
                            .x_label_formatter(&|v| format!("{v:.0}"))
                            .y_label_formatter(&|v| format!("{v:.3}"));
                    }
                    mesh.draw().map_err(|e| err(e.to_string()))?;
                    for (series, colour, name) in
                        [(&train, BLUE, "train"), (&val, RED, "validation")]
                    {
                        let drawn = chart
                            .draw_series(LineSeries::new(
                                series.iter().cloned(),
                                colour.stroke_width(2),
                            ))
                            .map_err(|e| err(e.to_string()))?;
                        if text {
                            drawn.label(name).legend(move |(x, y)| {
                                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                            });
                        }
                    }
                    if text {
                        chart
                            .configure_series_labels()
                            .background_style(WHITE.mix(0.8))
                            .border_style(BLACK)
                            .draw()
                            .map_err(|e| err(e.to_string()))?;
                    }
                }};
            }
            if log {
                draw!(
                    builder
                        .build_cartesian_2d(0.0..x1, (lo * 0.8..hi * 1.25).log_scale())
                        .map_err(|e| err(e.to_string()))?
                );
            } else {
                draw!(
                    builder
                        .build_cartesian_2d(0.0..x1, lo.min(0.0)..hi * 1.05)
                        .map_err(|e| err(e.to_string()))?
                );
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let img =
        RgbImage::from_raw(w, h, buf).ok_or_else(|| err("bitmap has the wrong size".into()))?;
    save_png(path, &img)
}

/// Viridis-like colour for `t` in [0, 1] (dark blue → green → yellow, as the thesis's figures).
fn viridis(t: f32) -> Rgb<u8> {
    const STOPS: [[f32; 3]; 5] = [
        [68.0, 1.0, 84.0],
        [59.0, 82.0, 139.0],
        [33.0, 145.0, 140.0],
        [94.0, 201.0, 98.0],
        [253.0, 231.0, 37.0],
    ];
    let x = t.clamp(0.0, 1.0) * 4.0;
    let i = (x.floor() as usize).min(3);
    let f = x - i as f32;
    Rgb(std::array::from_fn(|k| {
        (STOPS[i][k] * (1.0 - f) + STOPS[i + 1][k] * f).round() as u8
    }))
}

/// One `k × k` cell per (filter, input channel), each scaled to its own min/max, 10 px per
/// weight, filters in rows of 8.
pub fn filter_grid(weights: &[f32], [out, inp, kh, kw]: [usize; 4]) -> RgbImage {
    const PX: usize = 10;
    const GAP: usize = 4;
    let per_row = 8.min(out.max(1));
    let rows = out.div_ceil(per_row);
    let cell_w = inp * (kw * PX + GAP) + GAP * 2;
    let cell_h = kh * PX + GAP * 2;
    let mut img = RgbImage::from_pixel(
        (per_row * cell_w) as u32,
        (rows * cell_h) as u32,
        Rgb([255, 255, 255]),
    );
    for o in 0..out {
        for c in 0..inp {
            let base = (o * inp + c) * kh * kw;
            let w = &weights[base..base + kh * kw];
            let lo = w.iter().cloned().fold(f32::INFINITY, f32::min);
            let hi = w.iter().cloned().fold(f32::NEG_INFINITY, f32::max);
            let x0 = (o % per_row) * cell_w + GAP + c * (kw * PX + GAP);
            let y0 = (o / per_row) * cell_h + GAP;
            for (i, &v) in w.iter().enumerate() {
                let colour = viridis(if hi > lo { (v - lo) / (hi - lo) } else { 0.5 });
                for dy in 0..PX {
                    for dx in 0..PX {
                        img.put_pixel(
                            (x0 + (i % kw) * PX + dx) as u32,
                            (y0 + (i / kw) * PX + dy) as u32,
                            colour,
                        );
                    }
                }
            }
        }
    }
    img
}

/// The plot files a finished run has.
pub fn plot_files(run: &RunDir) -> [PathBuf; 3] {
    ["loss.png", "mape.png", "filters.png"].map(|f| run.root.join(f))
}

/// Default file name of the `eval --by KEY` plot inside the run folder: `eval_by_KEY.png`, with
/// every character other than letters, digits, `.`, `-` and `_` replaced by `_`.
pub fn grouped_plot_name(key: &str) -> String {
    let safe: String = key
        .chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || matches!(c, '.' | '-' | '_') {
                c
            } else {
                '_'
            }
        })
        .collect();
    format!("eval_by_{safe}.png")
}

/// One panel of the grouped plot: its title, colour and the metric it shows.
type GroupedPanel = (&'static str, RGBColor, fn(&Report) -> f64);

/// Plot MAPE (top, blue) and MAE (bottom, red) per group against the key's value: a line with
/// markers sorted by value for numeric keys, a bar chart for text keys. 800 × 700 px PNG,
/// written atomically.
pub fn plot_grouped(path: &Path, report: &GroupedReport) -> Result<()> {
    let (w, h) = (800u32, 700u32);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    let err = |e: String| Error::Invalid(format!("{}: plotting failed: {e}", path.display()));
    let text = font_available();
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(e.to_string()))?;
        let panels = root.split_evenly((2, 1));
        let metrics: [GroupedPanel; 2] = [
            ("MAPE (%)", BLUE, |r| r.mape_percent),
            ("MAE (m)", RED, |r| r.mae_m),
        ];
        for (panel, (name, colour, get)) in panels.iter().zip(metrics) {
            let ys: Vec<f64> = report.groups.iter().map(|g| get(&g.report)).collect();
            let y_max = ys
                .iter()
                .cloned()
                .filter(|v| v.is_finite())
                .fold(0.0, f64::max);
            let y_max = if y_max > 0.0 { y_max * 1.1 } else { 1.0 };
            let mut builder = ChartBuilder::on(panel);
            builder.margin(15);
            if text {
                builder
                    .caption(format!("{name} by {}", report.by), ("sans-serif", 20))
                    .x_label_area_size(35)
                    .y_label_area_size(60);
            }
            if report.numeric {
                let xs: Vec<f64> = report
                    .groups
                    .iter()
                    .map(|g| match g.value {
                        GroupValue::Number(v) => v,
                        GroupValue::Text(_) => f64::NAN,
                    })
                    .collect();
                let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min);
                let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
                let pad = if hi > lo { (hi - lo) * 0.05 } else { 1.0 };
                let mut chart = builder
                    .build_cartesian_2d(lo - pad..hi + pad, 0.0..y_max)
                    .map_err(|e| err(e.to_string()))?;
                let mut mesh = chart.configure_mesh();
                if text {
                    mesh.x_desc(report.by.as_str()).y_desc(name);
                } else {
                    mesh.disable_x_axis().disable_y_axis();
                }
                mesh.draw().map_err(|e| err(e.to_string()))?;
                let points: Vec<(f64, f64)> = xs.iter().cloned().zip(ys.iter().cloned()).collect();
                chart
                    .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))
                    .map_err(|e| err(e.to_string()))?;
                chart
                    .draw_series(points.iter().map(|&p| Circle::new(p, 4, colour.filled())))
                    .map_err(|e| err(e.to_string()))?;
            } else {
                let names: Vec<String> = report.groups.iter().map(|g| g.value.text()).collect();
                let n = names.len().max(1);
                let mut chart = builder
                    // A segmented 0..k range has k + 1 segments: one per group.
                    .build_cartesian_2d((0..n - 1).into_segmented(), 0.0..y_max)
                    .map_err(|e| err(e.to_string()))?;
                let label = |v: &SegmentValue<usize>| match v {
                    SegmentValue::CenterOf(i) => names.get(*i).cloned().unwrap_or_default(),
                    _ => String::new(),
                };
                let mut mesh = chart.configure_mesh();
                if text {
                    mesh.x_desc(report.by.as_str())
                        .y_desc(name)
                        .x_labels(n)
                        .x_label_formatter(&label);
                } else {
                    mesh.disable_x_axis().disable_y_axis();
                }
                mesh.draw().map_err(|e| err(e.to_string()))?;
                chart
                    .draw_series(ys.iter().enumerate().map(|(i, &y)| {
                        let mut bar = Rectangle::new(
                            [
                                (SegmentValue::Exact(i), 0.0),
                                (SegmentValue::Exact(i + 1), y),
                            ],
                            colour.filled(),
                        );
                        bar.set_margin(0, 0, 8, 8);
                        bar
                    }))
                    .map_err(|e| err(e.to_string()))?;
            }
        }
        root.present().map_err(|e| err(e.to_string()))?;
    }
    let img =
        RgbImage::from_raw(w, h, buf).ok_or_else(|| err("bitmap has the wrong size".into()))?;
    save_png(path, &img)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::target::Target;

    fn decoded(path: &Path) -> RgbImage {
        image::open(path).unwrap().to_rgb8()
    }

    #[test]
    fn grouped_plots_decode_and_show_both_metrics() {
        let dir = tempfile::tempdir().unwrap();
        let truths = vec![vec![2.0], vec![4.0], vec![3.0]];
        let preds = vec![vec![2.5], vec![4.4], vec![3.0]];
        for (values, file) in [
            (
                [10.0, 40.0, 70.0].map(GroupValue::Number).to_vec(),
                "numeric.png",
            ),
            (
                ["box", "vase", "box"]
                    .map(|s| GroupValue::Text(s.into()))
                    .to_vec(),
                "text.png",
            ),
        ] {
            let r = GroupedReport::compute(Target::Distance, "k", &values, &preds, &truths);
            let path = dir.path().join(file);
            plot_grouped(&path, &r).unwrap();
            let img = decoded(&path);
            assert_eq!(img.dimensions(), (800, 700));
            // MAPE in blue in the top half, MAE in red in the bottom half.
            let count = |y0: u32, y1: u32, want: [u8; 3]| {
                (y0..y1)
                    .flat_map(|y| (0..800).map(move |x| (x, y)))
                    .filter(|&(x, y)| img.get_pixel(x, y).0 == want)
                    .count()
            };
            assert!(
                count(0, 350, [0, 0, 255]) > 100,
                "{file}: no blue MAPE marks"
            );
            assert!(
                count(350, 700, [255, 0, 0]) > 100,
                "{file}: no red MAE marks"
            );
            assert_eq!(
                count(0, 350, [255, 0, 0]),
                0,
                "{file}: red in the MAPE panel"
            );
        }
        assert_eq!(
            grouped_plot_name("randomization.sun/elev"),
            "eval_by_randomization.sun_elev.png"
        );
    }
}
