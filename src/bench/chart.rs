//! Charts of bench results (plotters, PNG): speed against accuracy with its Pareto front, time and
//! memory against slices, and the half-angle flip sweep.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;

use super::BenchRow;
use crate::error::{Error, Result};

/// One line of a chart.
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // egui's bundled font: charts need no system fonts.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            epaint_default_fonts::UBUNTU_LIGHT,
        );
    });
}

fn err(path: &Path, e: impl std::fmt::Display) -> Error {
    Error::Image {
        path: path.to_path_buf(),
        msg: e.to_string(),
    }
}

/// A line chart of several series; `log_x` for times spanning decades; `front`, if given, is
/// drawn as a thick black line over the rest.
pub fn line_chart(
    path: &Path,
    title: &str,
    (x_label, y_label): (&str, &str),
    series: &[Series],
    log_x: bool,
    front: Option<&[(f64, f64)]>,
) -> Result<()> {
    register_font();
    let pts = series
        .iter()
        .flat_map(|s| s.points.iter())
        .filter(|p| p.0.is_finite() && p.1.is_finite());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        return Err(err(path, "nothing to plot"));
    }
    let (ypad, xpad) = ((y1 - y0).max(1e-9) * 0.05, (x1 - x0).max(1e-9) * 0.05);
    let root = BitMapBackend::new(path, (1000, 650)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(path, e))?;
    let mut b = ChartBuilder::on(&root);
    b.caption(title, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(45)
        .y_label_area_size(60);
    let colour = |i: usize| Palette99::pick(i).to_rgba();
    macro_rules! draw {
        ($chart:expr) => {{
            let mut chart = $chart;
            chart
                .configure_mesh()
                .x_label_formatter(&|x: &f64| tick(*x))
                .x_desc(x_label)
                .y_desc(y_label)
                .label_style(("sans-serif", 15))
                .draw()
                .map_err(|e| err(path, e))?;
            for (i, s) in series.iter().enumerate() {
                let c = colour(i);
                let p: Vec<(f64, f64)> = s
                    .points
                    .iter()
                    .copied()
                    .filter(|p| p.0.is_finite() && p.1.is_finite())
                    .collect();
                chart
                    .draw_series(LineSeries::new(p.clone(), c.stroke_width(2)))
                    .map_err(|e| err(path, e))?
                    .label(s.name.clone())
                    .legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(3))
                    });
                chart
                    .draw_series(p.iter().map(|&q| Circle::new(q, 3, c.filled())))
                    .map_err(|e| err(path, e))?;
            }
            if let Some(f) = front {
                chart
                    .draw_series(LineSeries::new(f.to_vec(), BLACK.stroke_width(4)))
                    .map_err(|e| err(path, e))?
                    .label("Pareto front")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 18, y)], BLACK.stroke_width(4))
                    });
            }
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK)
                .label_font(("sans-serif", 14))
                .position(SeriesLabelPosition::LowerRight)
                .draw()
                .map_err(|e| err(path, e))?;
        }};
    }
    if log_x {
        draw!(b
            .build_cartesian_2d((x0 * 0.9..x1 * 1.1).log_scale(), y0 - ypad..y1 + ypad)
            .map_err(|e| err(path, e))?);
    } else {
        draw!(b
            .build_cartesian_2d(x0 - xpad..x1 + xpad, y0 - ypad..y1 + ypad)
            .map_err(|e| err(path, e))?);
    }
    root.present().map_err(|e| err(path, e))?;
    Ok(())
}

/// Axis numbers without digits that say nothing (log axes crowd "90.0100.0" otherwise).
fn tick(x: f64) -> String {
    match x.abs() {
        a if a >= 10.0 || a == 0.0 => format!("{x:.0}"),
        a if a >= 1.0 => format!("{x:.1}"),
        _ => format!("{x:.2}"),
    }
}

/// Points no other point beats in both time (lower) and PSNR (higher), by time.
pub fn pareto_front(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let mut p: Vec<(f64, f64)> = points
        .iter()
        .copied()
        .filter(|q| q.0.is_finite() && q.1.is_finite())
        .collect();
    p.sort_by(|a, b| a.0.total_cmp(&b.0).then(b.1.total_cmp(&a.1)));
    let mut front: Vec<(f64, f64)> = Vec::new();
    for q in p {
        if front.last().is_none_or(|l| q.1 > l.1) {
            front.push(q);
        }
    }
    front
}

fn by_series(
    rows: &[BenchRow],
    shadows: bool,
    f: impl Fn(&BenchRow) -> Option<(f64, f64)>,
) -> Vec<Series> {
    let mut m: BTreeMap<String, Vec<(f64, f64)>> = BTreeMap::new();
    for r in rows.iter().filter(|r| r.shadows == shadows) {
        if let Some(p) = f(r) {
            m.entry(r.series()).or_default().push(p);
        }
    }
    m.into_iter()
        .map(|(name, mut points)| {
            points.sort_by(|a, b| a.0.total_cmp(&b.0));
            Series { name, points }
        })
        .collect()
}

/// The light volume's frames that build its light, a line of their own beside those that reuse
/// it: `f` of a row and its build time.
fn built_series(
    rows: &[BenchRow],
    shadows: bool,
    f: impl Fn(&BenchRow, f64) -> Option<(f64, f64)>,
) -> Vec<Series> {
    let built: Vec<BenchRow> = rows
        .iter()
        .filter(|r| r.build_ms.is_some())
        .cloned()
        .collect();
    let mut s = by_series(&built, shadows, |r| f(r, r.build_ms?));
    for x in &mut s {
        x.name += " (light built)";
    }
    s
}

/// x = median frame time, y = PSNR against the ground truth, one line per method (and m)
/// through its slice counts, with the Pareto front (of the frames a camera drag draws: the light
/// volume's reused light; its frames that build the light are a line beside).
pub fn speed_vs_accuracy(
    rows: &[BenchRow],
    shadows: bool,
    path: &Path,
    device: &str,
) -> Result<()> {
    let s = by_series(rows, shadows, |r| {
        r.psnr_db
            .filter(|p| p.is_finite())
            .map(|p| (r.median_ms, p))
    });
    let all: Vec<(f64, f64)> = s.iter().flat_map(|s| s.points.iter().copied()).collect();
    let front = pareto_front(&all);
    let mut s = s;
    s.extend(built_series(rows, shadows, |r, ms| {
        r.psnr_db.filter(|p| p.is_finite()).map(|p| (ms, p))
    }));
    let title = format!(
        "speed vs accuracy, shadows {} ({device})",
        if shadows { "on" } else { "off" }
    );
    line_chart(
        path,
        &title,
        ("median frame time, ms (log)", "PSNR vs ground truth, dB"),
        &s,
        true,
        Some(&front),
    )
}

/// Median frame time against slice count.
pub fn time_vs_slices(rows: &[BenchRow], shadows: bool, path: &Path, device: &str) -> Result<()> {
    let mut s = by_series(rows, shadows, |r| Some((r.slices as f64, r.median_ms)));
    s.extend(built_series(rows, shadows, |r, ms| {
        Some((r.slices as f64, ms))
    }));
    let title = format!(
        "frame time vs slices, shadows {} ({device})",
        if shadows { "on" } else { "off" }
    );
    line_chart(
        path,
        &title,
        ("slices", "median frame time, ms"),
        &s,
        true,
        None,
    )
}

/// GPU memory of all targets and buffers against slice count (the paper's Fig. 8).
pub fn memory_vs_slices(rows: &[BenchRow], shadows: bool, path: &Path, device: &str) -> Result<()> {
    let s = by_series(rows, shadows, |r| {
        Some((r.slices as f64, r.gpu_bytes as f64 / (1 << 20) as f64))
    });
    let title = format!(
        "GPU memory vs slices, shadows {} ({device})",
        if shadows { "on" } else { "off" }
    );
    line_chart(path, &title, ("slices", "GPU memory, MiB"), &s, true, None)
}
