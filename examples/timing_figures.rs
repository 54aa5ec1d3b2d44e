//! Draw the timed-movement experiments of thesis Figs. 3.1–3.8 into
//! `docs/timing/fig3_1.png` … `fig3_8.png` and print how close each run gets.
//!
//! Run with `cargo run --example timing_figures [OUT_DIR]`.

use std::path::PathBuf;

use dfc::plot::save_panels;
use dfc::thesis::timing_experiments::{figures, panels, run_figure};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let out = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| PathBuf::from("docs/timing"));
    std::fs::create_dir_all(&out)?;
    println!(
        "| fig | run | target | arrival (s) | error at arrival | error at MT | dx/dt at MT | peak speed | final error |"
    );
    println!("|---|---|---|---|---|---|---|---|---|");
    for fig in figures() {
        let runs = run_figure(&fig);
        for (spec, (_, o)) in fig.runs.iter().zip(&runs) {
            println!(
                "| {} | {} | {} | {:.2} | {:.4} | {:.4} | {:.3} | {:.3} | {:.4} |",
                fig.id,
                spec.label,
                o.target,
                o.movement_time,
                o.end_error,
                o.error_at_mt,
                o.velocity_at_mt,
                o.peak_speed,
                o.final_error
            );
        }
        let path = out.join(format!("{}.png", fig.stem()));
        let p = panels(&fig, &runs);
        save_panels(&path, &p, 900, 260)?;
    }
    Ok(())
}
