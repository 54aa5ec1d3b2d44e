//! Histograms (filled bars over fixed bins), stacked or side by side, to PNG or
//! SVG with the embedded font.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::{PALETTE, PlotError, register_font};

/// One histogram panel.
#[derive(Debug, Clone, Default)]
pub struct Histogram {
    /// Panel title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Bin edges, ascending (`counts.len() + 1` of them).
    pub edges: Vec<f64>,
    /// Height of each bar.
    pub counts: Vec<f64>,
    /// Vertical dashed lines (a mean, region bounds) at these x values.
    pub vlines: Vec<f64>,
}

impl Histogram {
    /// Count `values` into `bins` equal bins over `[lo, hi]`; values outside go
    /// to the first or last bin, non-finite ones are skipped.
    pub fn of(values: &[f64], lo: f64, hi: f64, bins: usize) -> Histogram {
        let bins = bins.max(1);
        let (lo, hi) = if hi > lo { (lo, hi) } else { (lo, lo + 1.0) };
        let w = (hi - lo) / bins as f64;
        let mut counts = vec![0.0; bins];
        for v in values.iter().filter(|v| v.is_finite()) {
            let k = (((v - lo) / w).floor().max(0.0) as usize).min(bins - 1);
            counts[k] += 1.0;
        }
        Histogram {
            edges: (0..=bins).map(|k| lo + w * k as f64).collect(),
            counts,
            ..Histogram::default()
        }
    }

    /// The same, with titles.
    pub fn titled(mut self, title: &str, x_label: &str, y_label: &str) -> Histogram {
        self.title = title.to_owned();
        self.x_label = x_label.to_owned();
        self.y_label = y_label.to_owned();
        self
    }
}

/// Draw `panels` side by side (`columns` per row) into `path` (`.png` or
/// `.svg`), each `panel_w` × `panel_h` pixels.
pub fn save_histograms(
    path: &Path,
    panels: &[Histogram],
    columns: usize,
    panel_w: u32,
    panel_h: u32,
) -> Result<(), PlotError> {
    register_font();
    let columns = columns.clamp(1, panels.len().max(1));
    let rows = panels.len().max(1).div_ceil(columns);
    let size = (panel_w * columns as u32, panel_h * rows as u32);
    let err = |e: String| PlotError {
        path: path.display().to_string(),
        message: e,
    };
    let svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if svg {
        let root = SVGBackend::new(path, size).into_drawing_area();
        draw(&root, panels, rows, columns).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    } else {
        let root = BitMapBackend::new(path, size).into_drawing_area();
        draw(&root, panels, rows, columns).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    }
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Histogram],
    rows: usize,
    columns: usize,
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((rows, columns));
    for (k, (area, h)) in areas.iter().zip(panels).enumerate() {
        draw_one(area, h, PALETTE[k % PALETTE.len()])?;
    }
    Ok(())
}

fn draw_one<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &Histogram,
    colour: RGBColor,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let n = h.counts.len().min(h.edges.len().saturating_sub(1));
    let (x0, x1) = if n > 0 {
        (h.edges[0], h.edges[n])
    } else {
        (0.0, 1.0)
    };
    let top = h
        .counts
        .iter()
        .copied()
        .filter(|c| c.is_finite())
        .fold(0.0, f64::max);
    let top = if top > 0.0 { top * 1.08 } else { 1.0 };
    let mut chart = ChartBuilder::on(area)
        .caption(&h.title, ("sans-serif", 17))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(x0..x1, 0.0..top)
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_x_mesh()
        .max_light_lines(0)
        .y_label_formatter(&|v| {
            if v.fract() == 0.0 {
                format!("{v:.0}")
            } else {
                format!("{v:.1}")
            }
        })
        .x_desc(h.x_label.as_str())
        .y_desc(h.y_label.as_str())
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    chart
        .draw_series((0..n).map(|k| {
            Rectangle::new(
                [(h.edges[k], 0.0), (h.edges[k + 1], h.counts[k])],
                colour.mix(0.75).filled(),
            )
        }))
        .map_err(e)?;
    chart
        .draw_series((0..n).filter(|k| h.counts[*k] > 0.0).map(|k| {
            Rectangle::new(
                [(h.edges[k], 0.0), (h.edges[k + 1], h.counts[k])],
                colour.stroke_width(1),
            )
        }))
        .map_err(e)?;
    for &x in &h.vlines {
        chart
            .draw_series(DashedLineSeries::new(
                [(x, 0.0), (x, top)],
                4,
                4,
                BLACK.mix(0.7).stroke_width(1),
            ))
            .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn binning_clamps_and_skips() {
        let h = Histogram::of(&[0.0, 0.5, 0.99, 1.0, -3.0, 7.0, f64::NAN], 0.0, 1.0, 2);
        assert_eq!(h.counts, vec![2.0, 4.0]);
        assert_eq!(h.edges, vec![0.0, 0.5, 1.0]);
    }

    #[test]
    fn draws_a_png() {
        let dir = std::env::temp_dir().join(format!("dfc-hist-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("h.png");
        let h = Histogram::of(&[0.1, 0.2, 0.2, 0.7], 0.0, 1.0, 10).titled("t", "x", "n");
        save_histograms(&p, &[h.clone(), h], 2, 400, 300).unwrap();
        assert!(std::fs::metadata(&p).unwrap().len() > 1000);
    }
}
