//! Figures: stacked panels — line plots (time courses) and heat maps
//! (kymographs of a field over time, with a colour bar) — as PNG or SVG.
//!
//! Text is drawn with an embedded DejaVu Sans (assets/), so plotting needs no
//! system fonts or C libraries.

pub mod histogram;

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
    /// Horizontal reference lines `(y, label)`, always inside the y range: a
    /// node panel's threshold u = 0, so "on" is read at a glance.
    pub hlines: Vec<(f64, String)>,
}

/// A kymograph: a field's activation over time (x) and its metric dimension (y)
/// as colours (the "jet" map of the thesis's Fig. 3.13), with a colour bar.
#[derive(Debug, Clone, Default)]
pub struct Heatmap {
    /// Panel title.
    pub title: String,
    /// x-axis label.
    pub x_label: String,
    /// y-axis label.
    pub y_label: String,
    /// Colour-bar label.
    pub z_label: String,
    /// Start time of each column (ascending); a column lasts until the next one
    /// (the last one as long as the one before it).
    pub times: Vec<f64>,
    /// Metric range of the dimension: sample 0 at `y_range.0`, the last at `.1`.
    pub y_range: (f64, f64),
    /// One column per time, each with the same number of samples.
    pub columns: Vec<Vec<f64>>,
    /// Colour range (automatic from the finite values when `None`).
    pub z_range: Option<(f64, f64)>,
    /// Vertical dotted lines (events) at these x values.
    pub vlines: Vec<f64>,
    /// Make the automatic colour range symmetric about 0 and mark 0 on the colour
    /// bar (activations: a sub-threshold preshape at −1.8 is then drawn on the
    /// cold side, never in the colour of a peak).
    pub symmetric: bool,
}

/// One panel of a figure.
#[derive(Debug, Clone)]
pub enum Plot {
    /// Line plot.
    Lines(Panel),
    /// Heat map with a colour bar.
    Heatmap(Heatmap),
}

/// Most columns a heat map draws (more are decimated, keeping every n-th), so a
/// long run still gives a small SVG.
const MAX_COLUMNS: usize = 600;

/// The "jet" colour map: blue (0) → cyan → yellow → red (1).
pub fn jet(x: f64) -> RGBColor {
    let x = if x.is_finite() {
        x.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let c = |v: f64| (255.0 * v.clamp(0.0, 1.0)).round() as u8;
    RGBColor(
        c(1.5 - (4.0 * x - 3.0).abs()),
        c(1.5 - (4.0 * x - 2.0).abs()),
        c(1.5 - (4.0 * x - 1.0).abs()),
    )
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
    let plots: Vec<Plot> = panels.iter().cloned().map(Plot::Lines).collect();
    save_figure(path, &plots, width, panel_height)
}

/// Draw line plots and heat maps stacked vertically into `path` (`.png` or
/// `.svg`), `width` pixels wide and `panel_height` pixels per panel.
pub fn save_figure(
    path: &Path,
    panels: &[Plot],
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
    panels: &[Plot],
) -> Result<(), String> {
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let areas = root.split_evenly((panels.len().max(1), 1));
    for (area, panel) in areas.iter().zip(panels) {
        match panel {
            Plot::Lines(p) => draw_panel(area, p)?,
            Plot::Heatmap(h) => draw_heatmap(area, h)?,
        }
    }
    Ok(())
}

fn z_bounds(h: &Heatmap) -> (f64, f64) {
    let (mut lo, mut hi) = h.z_range.unwrap_or((f64::INFINITY, f64::NEG_INFINITY));
    if h.z_range.is_none() {
        for v in h.columns.iter().flatten().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if h.symmetric && h.z_range.is_none() && lo.is_finite() && hi.is_finite() {
        let a = lo.abs().max(hi.abs());
        (lo, hi) = if a > 0.0 { (-a, a) } else { (-1.0, 1.0) };
    }
    if !lo.is_finite() || !hi.is_finite() {
        (0.0, 1.0)
    } else if hi - lo < 1e-12 {
        (lo - 0.5, hi + 0.5)
    } else {
        (lo, hi)
    }
}

fn draw_heatmap<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    h: &Heatmap,
) -> Result<(), String> {
    let e = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let (w, _) = area.dim_in_pixel();
    let (main, bar) = area.split_horizontally(w.saturating_sub(90));
    let (zlo, zhi) = z_bounds(h);
    let n = h.times.len().min(h.columns.len());
    let (t0, t1) = match n {
        0 => (0.0, 1.0),
        1 => (h.times[0], h.times[0] + 1.0),
        _ => (
            h.times[0],
            h.times[n - 1] + (h.times[n - 1] - h.times[n - 2]),
        ),
    };
    let (y0, y1) = if (h.y_range.1 - h.y_range.0).abs() < 1e-12 {
        (h.y_range.0 - 0.5, h.y_range.0 + 0.5)
    } else {
        h.y_range
    };
    let mut chart = ChartBuilder::on(&main)
        .caption(&h.title, ("sans-serif", 18))
        .margin(8)
        .x_label_area_size(36)
        .y_label_area_size(56)
        .build_cartesian_2d(t0..t1, y0.min(y1)..y0.max(y1))
        .map_err(e)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(h.x_label.as_str())
        .y_desc(h.y_label.as_str())
        .label_style(("sans-serif", 13))
        .draw()
        .map_err(e)?;
    let stride = n.div_ceil(MAX_COLUMNS).max(1);
    let norm = |v: f64| (v - zlo) / (zhi - zlo);
    let mut cells = Vec::new();
    for c in (0..n).step_by(stride) {
        let col = &h.columns[c];
        let next = c + stride;
        let ta = h.times[c];
        let tb = if next < n { h.times[next] } else { t1 };
        let m = col.len();
        if m == 0 {
            continue;
        }
        // Sample i covers the half-step around its position.
        let dy = if m > 1 {
            (y1 - y0) / (m - 1) as f64
        } else {
            y1 - y0
        };
        for (i, &v) in col.iter().enumerate() {
            if !v.is_finite() {
                continue;
            }
            let yc = y0 + dy * i as f64;
            let (ya, yb) = if m > 1 {
                (yc - dy / 2.0, yc + dy / 2.0)
            } else {
                (y0, y1)
            };
            let clamp = |y: f64| y.clamp(y0.min(y1), y0.max(y1));
            cells.push(Rectangle::new(
                [(ta, clamp(ya)), (tb, clamp(yb))],
                jet(norm(v)).filled(),
            ));
        }
    }
    chart.draw_series(cells).map_err(e)?;
    for &t in &h.vlines {
        chart
            .draw_series(DashedLineSeries::new(
                [(t, y0), (t, y1)],
                3,
                4,
                WHITE.mix(0.9).stroke_width(1),
            ))
            .map_err(e)?;
    }
    // Colour bar.
    let mut cb = ChartBuilder::on(&bar)
        .margin_top(34)
        .margin_bottom(44)
        .margin_right(8)
        .y_label_area_size(48)
        .build_cartesian_2d(0.0..1.0, zlo..zhi)
        .map_err(e)?;
    cb.configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_desc(h.z_label.as_str())
        .y_labels(5)
        .label_style(("sans-serif", 12))
        .draw()
        .map_err(e)?;
    let steps = 64;
    cb.draw_series((0..steps).map(|k| {
        let a = zlo + (zhi - zlo) * k as f64 / steps as f64;
        let b = zlo + (zhi - zlo) * (k + 1) as f64 / steps as f64;
        Rectangle::new(
            [(0.0, a), (1.0, b)],
            jet(k as f64 / (steps - 1) as f64).filled(),
        )
    }))
    .map_err(e)?;
    if h.symmetric && zlo < 0.0 && zhi > 0.0 {
        // The threshold, across the bar.
        cb.draw_series(std::iter::once(PathElement::new(
            vec![(0.0, 0.0), (1.0, 0.0)],
            BLACK.stroke_width(2),
        )))
        .map_err(e)?;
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
    for &(y, _) in &panel.hlines {
        if y.is_finite() {
            yr = (yr.0.min(y), yr.1.max(y));
        }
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
    for (y, label) in &panel.hlines {
        if !(yr.0..=yr.1).contains(y) {
            continue;
        }
        let anno = chart
            .draw_series(DashedLineSeries::new(
                [(xr.0, *y), (xr.1, *y)],
                8,
                4,
                BLACK.mix(0.7).stroke_width(1),
            ))
            .map_err(e)?;
        if !label.is_empty() {
            any_label = true;
            anno.label(label.clone()).legend(|(x, y)| {
                PathElement::new(vec![(x, y), (x + 18, y)], BLACK.mix(0.7).stroke_width(1))
            });
        }
    }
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
            hlines: vec![(0.5, "threshold".into())],
        };
        for name in ["a.png", "a.svg"] {
            let p = dir.join(name);
            save_panels(&p, &[panel.clone(), panel.clone()], 640, 240).unwrap();
            assert!(std::fs::metadata(&p).unwrap().len() > 1000);
        }
    }

    #[test]
    fn thresholds_are_in_view_and_activations_centred_on_zero() {
        // A node that stays at rest still shows its threshold.
        let panel = Panel {
            series: vec![Series::new("a", vec![(0.0, -5.0), (1.0, -4.0)])],
            hlines: vec![(0.0, "threshold u = 0".into())],
            ..Panel::default()
        };
        let (_, (lo, hi)) = bounds(&panel);
        assert!(lo < -5.0 && hi > 0.0, "{lo} {hi}");
        // A field between -5 and 2: the colour range is [-5, 5], so a preshape at
        // -1.8 maps below the middle of the map (cold), a peak above it.
        let heat = Heatmap {
            columns: vec![vec![-5.0, -1.8, 2.0]],
            times: vec![0.0],
            symmetric: true,
            ..Heatmap::default()
        };
        let (zlo, zhi) = z_bounds(&heat);
        assert_eq!((zlo, zhi), (-5.0, 5.0));
        assert!((-1.8 - zlo) / (zhi - zlo) < 0.5);
        let plain = Heatmap {
            symmetric: false,
            ..heat
        };
        assert_eq!(z_bounds(&plain), (-5.0, 2.0));
    }

    #[test]
    fn jet_runs_blue_to_red() {
        assert_eq!(jet(0.0), RGBColor(0, 0, 128));
        assert_eq!(jet(0.5), RGBColor(128, 255, 128));
        assert_eq!(jet(1.0), RGBColor(128, 0, 0));
        assert_eq!(jet(f64::NAN), jet(0.0));
    }

    #[test]
    fn draws_heatmap_beside_lines() {
        let dir = std::env::temp_dir().join(format!("dfc-heat-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let times: Vec<f64> = (0..1500).map(|k| k as f64 * 0.01).collect();
        let columns: Vec<Vec<f64>> = times
            .iter()
            .map(|t| {
                (0..50)
                    .map(|i| (-(i as f64 - 25.0 - 10.0 * t.sin()).powi(2) / 20.0).exp())
                    .collect()
            })
            .collect();
        let heat = Heatmap {
            title: "field".into(),
            x_label: "t (s)".into(),
            y_label: "x (m)".into(),
            z_label: "u".into(),
            times,
            y_range: (0.0, 1.0),
            columns,
            z_range: None,
            vlines: vec![2.0],
            symmetric: true,
        };
        let line = Panel {
            title: "node".into(),
            series: vec![Series::new("a", vec![(0.0, 0.0), (15.0, 1.0)])],
            ..Panel::default()
        };
        for name in ["h.png", "h.svg"] {
            let p = dir.join(name);
            save_figure(
                &p,
                &[Plot::Heatmap(heat.clone()), Plot::Lines(line.clone())],
                800,
                260,
            )
            .unwrap();
            let len = std::fs::metadata(&p).unwrap().len();
            assert!(len > 5000, "{name}: {len}");
        }
        // Decimated to at most MAX_COLUMNS columns: the SVG stays small.
        let svg = std::fs::read_to_string(dir.join("h.svg")).unwrap();
        let rects = svg.matches("<rect").count();
        assert!(rects <= MAX_COLUMNS * 50 + 200, "{rects}");
        assert!(rects >= 500 * 50 / 2, "{rects}");
    }
}
