//! `dfc plot TRACE --out FILE.png|.svg [--channels GLOB] [--from T] [--to T] [--against TRACE]`.

use std::path::PathBuf;
use std::process::ExitCode;

use dfc::plot::{Plot, save_figure};
use dfc::trace::Selector;
use dfc::trace::layout::{LayoutOptions, figure};

/// Draw a trace: node time courses grouped by instance, fields as kymographs,
/// ports and timing variables as line plots, world events as dotted lines.
#[derive(Debug, Clone, clap::Args)]
pub(crate) struct PlotArgs {
    /// Trace file (MCAP).
    pub(crate) trace: PathBuf,
    /// Output image, `.png` or `.svg`.
    #[arg(long)]
    pub(crate) out: PathBuf,
    /// Draw only channels matching these globs (`*`, `?`; comma-separated or repeated).
    #[arg(long)]
    pub(crate) channels: Vec<String>,
    /// Start of the time window, s.
    #[arg(long)]
    pub(crate) from: Option<f64>,
    /// End of the time window, s.
    #[arg(long)]
    pub(crate) to: Option<f64>,
    /// Figure width, pixels.
    #[arg(long, default_value_t = 1000)]
    pub(crate) width: u32,
    /// Height of each panel, pixels.
    #[arg(long, default_value_t = 220)]
    pub(crate) panel_height: u32,
    /// Also draw the line plots of this trace, dashed, for comparison (say, the
    /// unperturbed run under a perturbed one, as the thesis's Figs. 3.18 and 3.26).
    #[arg(long, value_name = "TRACE")]
    pub(crate) against: Option<PathBuf>,
}

/// Run `dfc plot`.
pub(crate) fn run(args: &PlotArgs) -> ExitCode {
    let ext = args
        .out
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    if !matches!(ext.as_deref(), Some("png" | "svg")) {
        eprintln!("error: --out must end in .png or .svg");
        return ExitCode::from(2);
    }
    if let (Some(a), Some(b)) = (args.from, args.to)
        && a.partial_cmp(&b) != Some(std::cmp::Ordering::Less)
    {
        eprintln!("error: --from must be before --to");
        return ExitCode::from(2);
    }
    let trace = match super::open_trace(&args.trace) {
        Ok(t) => t,
        Err(code) => return code,
    };
    let opts = LayoutOptions {
        channels: Selector::new(&args.channels),
        from: args.from,
        to: args.to,
    };
    let mut panels = figure(&trace, &opts);
    if panels.is_empty() {
        eprintln!("error: no channel to draw (check --channels)");
        return ExitCode::from(2);
    }
    if let Some(path) = &args.against {
        let other = match super::open_trace(path) {
            Ok(t) => t,
            Err(code) => return code,
        };
        let name = path.file_stem().map_or_else(
            || path.display().to_string(),
            |s| s.to_string_lossy().into_owned(),
        );
        overlay(&mut panels, &figure(&other, &opts), &name);
    }
    match save_figure(
        &args.out,
        &panels,
        args.width.max(200),
        args.panel_height.max(80),
    ) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(2)
        }
    }
}

/// Add the series of `other`'s line panels, dashed and labelled with `name`, to
/// the panels of the same title in `panels` (heat maps are left alone: two
/// kymographs do not overlay).
fn overlay(panels: &mut [Plot], other: &[Plot], name: &str) {
    for p in panels.iter_mut() {
        let Plot::Lines(panel) = p else { continue };
        let twin = other.iter().find_map(|o| match o {
            Plot::Lines(q) if q.title == panel.title => Some(q),
            _ => None,
        });
        for series in twin.map(|q| q.series.as_slice()).unwrap_or_default() {
            let mut s = series.clone().dashed();
            s.label = format!("{} ({name})", s.label);
            panel.series.push(s);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use dfc::plot::{Panel, Series, Stroke};

    fn lines(title: &str, labels: &[&str]) -> Plot {
        Plot::Lines(Panel {
            title: title.into(),
            series: labels
                .iter()
                .map(|l| Series::new(*l, vec![(0.0, 1.0)]))
                .collect(),
            ..Panel::default()
        })
    }

    #[test]
    fn overlay_adds_the_other_runs_lines_dashed_to_panels_of_the_same_title() {
        let mut panels = vec![lines("ports (m)", &["arm.x"]), lines("mtc", &["int"])];
        let other = vec![lines("ports (m)", &["arm.x", "ball.catch_point"])];
        overlay(&mut panels, &other, "success");
        let Plot::Lines(p) = &panels[0] else { panic!() };
        let labels: Vec<_> = p
            .series
            .iter()
            .map(|s| (s.label.as_str(), s.stroke))
            .collect();
        assert_eq!(
            labels,
            [
                ("arm.x", Stroke::Solid),
                ("arm.x (success)", Stroke::Dashed),
                ("ball.catch_point (success)", Stroke::Dashed)
            ]
        );
        let Plot::Lines(q) = &panels[1] else { panic!() };
        assert_eq!(q.series.len(), 1, "no twin panel: unchanged");
    }
}
