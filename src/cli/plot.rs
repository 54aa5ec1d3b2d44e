//! `dfc plot TRACE --out FILE.png|.svg [--channels GLOB] [--from T] [--to T]`.

use std::path::PathBuf;
use std::process::ExitCode;

use crate::plot::save_figure;
use crate::trace::Selector;
use crate::trace::layout::{LayoutOptions, figure};

/// Draw a trace: node time courses grouped by instance, fields as kymographs,
/// ports and timing variables as line plots, world events as dotted lines.
#[derive(Debug, Clone, clap::Args)]
pub struct PlotArgs {
    /// Trace file (MCAP).
    pub trace: PathBuf,
    /// Output image, `.png` or `.svg`.
    #[arg(long)]
    pub out: PathBuf,
    /// Draw only channels matching these globs (`*`, `?`; comma-separated or repeated).
    #[arg(long)]
    pub channels: Vec<String>,
    /// Start of the time window, s.
    #[arg(long)]
    pub from: Option<f64>,
    /// End of the time window, s.
    #[arg(long)]
    pub to: Option<f64>,
    /// Figure width, pixels.
    #[arg(long, default_value_t = 1000)]
    pub width: u32,
    /// Height of each panel, pixels.
    #[arg(long, default_value_t = 220)]
    pub panel_height: u32,
}

/// Run `dfc plot`.
pub fn run(args: &PlotArgs) -> ExitCode {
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
    let panels = figure(&trace, &opts);
    if panels.is_empty() {
        eprintln!("error: no channel to draw (check --channels)");
        return ExitCode::from(2);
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
