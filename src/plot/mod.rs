//! Figures: stacked line-plot panels (time courses) as PNG or SVG.
//!
//! Text is drawn with an embedded DejaVu Sans (assets/), so plotting needs no
//! system fonts or C libraries.

use std::path::Path;
use std::sync::Once;

use plotters::coord::Shift;
use plotters::prelude::*;

static FONT: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static REGISTER: Once = Once::new();

fn register_font() {
    REGISTER.call_once(|| {
        // The embedded font is known-good; a failure here would be a build defect.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// A plotting failure (I/O or drawing).
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// File being written.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// Line style of a series.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Stroke {
    /// Solid line.
    #[default]
    Solid,
    /// Dashed line.
    Dashed,
}

/// One line in a panel.
#[derive(Debug, Clone, Default)]
pub struct Series {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// `(x, y)` points; non-finite points break nothing, they are skipped.
    pub points: Vec<(f64, f64)>,
    /// Solid or dashed.
    pub stroke: Stroke,
}

impl Series {
    /// A solid series.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self {
            label: label.into(),
            points,
            stroke: Stroke::Solid,
        }
    }
    /// The same series, dashed.
    pub fn dashed(mut self) -> Self {
        self.stroke = Stroke::Dashed;
        self
    }
}

/// One panel of a figure: several series over a shared x axis.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Panel title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Lines.
    pub series: Vec<Series>,
    /// Vertical dotted lines (events) at these x values.
    pub vlines: Vec<f64>,
    /// Fixed y range (automatic when `None`).
    pub y_range: Option<(f64, f64)>,
}

const PALETTE: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(23, 190, 207),
];

/// Draw `panels` stacked vertically into `path` (`.png` or `.svg`), `width` pixels
/// wide and `panel_height` pixels per panel.
pub fn save_panels(
    path: &Path,
    panels: &[Panel],
    width: u32,
    panel_height: u32,
) -> Result<(), PlotError> {
    register_font();
    let height = panel_height * panels.len().max(1) as u32;
    let err = |e: String| PlotError {
        path: path.display().to_string(),
        message: e,
    };
    let is_svg = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("svg"));
    if is_svg {
        let root = SVGBackend::new(path, (width, height)).into_drawing_area();
        draw_all(&root, panels).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    } else {
        let root = BitMapBackend::new(path, (width, height)).into_drawing_area();
        draw_all(&root, panels).map_err(err)?;
        root.present().map_err(|e| err(e.to_string()))
    }
}

fn draw_all<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    panels: &[Panel],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(panels) {
        draw_panel(area, panel)?;
    }
    Ok(())
}

fn bounds(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let mut xr = (f64::INFINITY, f64::NEG_INFINITY);
    let mut yr = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &panel.series {
        for &(x, y) in &s.points {
            if x.is_finite() && y.is_finite() {
                xr = (xr.0.min(x), xr.1.max(x));
                yr = (yr.0.min(y), yr.1.max(y));
            }
        }
    }
    if !xr.0.is_finite() {
        xr = (0.0, 1.0);
    }
    if let Some(r) = panel.y_range {
        yr = r;
    }
    if !yr.0.is_finite() {
        yr = (0.0, 1.0);
    }
    if xr.1 - xr.0 < 1e-12 {
        xr.1 = xr.0 + 1.0;
    }
    if yr.1 - yr.0 < 1e-12 {
        yr = (yr.0 - 0.5, yr.1 + 0.5);
    } else if panel.y_range.is_none() {
        let pad = 0.05 * (yr.1 - yr.0);
        yr = (yr.0 - pad, yr.1 + pad);
    }
    (xr, yr)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (xr, yr) = bounds(panel);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        .map_err(e)?;
    chart
        .configure_mesh()
        .x_desc(panel.x_label.as_str())
        .y_desc(panel.y_label.as_str())
        .light_line_style(RGBColor(235, 235, 235))
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    for &t in &panel.vlines {
        chart
            .draw_series(DashedLineSeries::new(
                [(t, yr.0), (t, yr.1)],
                3,
                4,
                BLACK.mix(0.6).stroke_width(1),
            ))
            .map_err(e)?;
    }
    let mut any_label = false;
    for (i, s) in panel.series.iter().enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let pts: Vec<(f64, f64)> = s
            .points
            .iter()
            .copied()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect();
        let style = color.stroke_width(2);
        let anno = match s.stroke {
            Stroke::Solid => chart.draw_series(LineSeries::new(pts, style)).map_err(e)?,
            Stroke::Dashed => chart
                .draw_series(DashedLineSeries::new(pts, 6, 4, style))
                .map_err(e)?,
        };
        if !s.label.is_empty() {
            any_label = true;
            anno.label(s.label.clone()).legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2))
            });
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 13))
            .position(SeriesLabelPosition::UpperRight)
            .draw()
            .map_err(e)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_png_and_svg() {
        let dir = std::env::temp_dir().join(format!("dfc-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let panel = Panel {
            title: "sine".into(),
            x_label: "t (s)".into(),
            y_label: "x".into(),
            series: vec![
                Series::new(
                    "sin",
                    (0..100)
                        .map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin()))
                        .collect(),
                ),
                Series::new("flat", vec![(0.0, 0.0), (10.0, 0.0)]).dashed(),
            ],
            vlines: vec![3.0],
            y_range: None,
        };
        for name in ["a.png", "a.svg"] {
            let p = dir.join(name);
            save_panels(&p, &[panel.clone(), panel.clone()], 640, 240).unwrap();
            assert!(std::fs::metadata(&p).unwrap().len() > 1000);
        }
    }
}
