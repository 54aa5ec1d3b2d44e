//! Draw the plane world's figures of docs/plane.md (equivalents of the thesis's
//! Figs. 4.5, 4.6, 4.9 and 4.17) from recorded runs.
//!
//! `cargo run --release --example plane_figures -- --out docs/plane`

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clap::Parser;
use dfc::plot::{Panel, Series, save_panels};
use dfc::thesis::scripted_hitter::{Sample, play};
use dfc::world::World;
use dfc::world::plane::{PlaneConfig, PlaneWorld, port};

#[derive(Parser)]
struct Args {
    /// Output directory.
    #[arg(long, default_value = "docs/plane")]
    out: PathBuf,
    /// Seed.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Plane inclination, degrees.
    #[arg(long, default_value_t = 5.0)]
    inclination: f64,
}

const DT: f64 = 0.02;

fn world(scenario: Option<&str>, seed: u64, inclination: f64) -> Result<PlaneWorld, String> {
    let mut cfg = PlaneConfig::load(None, scenario).map_err(|e| e.to_string())?;
    cfg.plane.inclination_deg = inclination;
    PlaneWorld::new(cfg, seed).map_err(|e| e.to_string())
}

/// One throw with the racket parked in a corner; samples until the ball is lost.
fn throw(seed: u64, inclination: f64) -> Result<Vec<Sample>, String> {
    let mut w = world(Some("throw"), seed, inclination)?;
    let mut out = Vec::new();
    let mut ev = Vec::new();
    while w.time() < 10.0 {
        w.act(&[0.38, -0.15, 1.66]);
        out.push(Sample::now(&mut w));
        w.advance(DT).map_err(|e| e.to_string())?;
        w.drain_events(&mut ev);
        if ev.iter().any(|e| e.name() == "lost") {
            break;
        }
    }
    Ok(out)
}

fn series(samples: &[Sample], f: impl Fn(&Sample) -> (f64, f64)) -> Vec<(f64, f64)> {
    samples.iter().map(f).collect()
}

fn save(dir: &Path, name: &str, panels: &[Panel], height: u32) -> Result<(), String> {
    let p = dir.join(name);
    save_panels(&p, panels, 900, height).map_err(|e| e.to_string())?;
    println!("wrote {}", p.display());
    Ok(())
}

fn run(args: &Args) -> Result<(), String> {
    std::fs::create_dir_all(&args.out).map_err(|e| e.to_string())?;
    let samples = throw(args.seed, args.inclination)?;
    let r_b = 0.03;
    let on = |s: &Sample| s.truth("truth.ball.y") >= r_b;
    let flight: Vec<Sample> = samples.iter().filter(|s| on(s)).cloned().collect();
    // Measurements: one point per camera frame.
    let mut meas = Vec::new();
    let mut last_t = f64::NAN;
    for s in &flight {
        let t = s.truth("vision.t_meas");
        if t.is_finite() && t != last_t {
            last_t = t;
            meas.push((t, s.truth("vision.x_meas"), s.truth("vision.y_meas")));
        }
    }
    let est: Vec<&Sample> = flight
        .iter()
        .filter(|s| s.sensors[port::TRACKED] > 0.0)
        .collect();

    // Fig. 4.5: measured, estimated and true positions.
    let truth_xy = series(&flight, |s| {
        (s.truth("truth.ball.x"), s.truth("truth.ball.y"))
    });
    let est_xy: Vec<(f64, f64)> = est
        .iter()
        .map(|s| (s.sensors[port::BALL_X], s.sensors[port::BALL_Y]))
        .collect();
    let meas_xy: Vec<(f64, f64)> = meas.iter().map(|m| (m.1, m.2)).collect();
    let time_panel = |title: &str, axis: usize, key: &str| Panel {
        title: title.into(),
        x_label: "t (s)".into(),
        y_label: format!("{} (m)", if axis == 0 { "x" } else { "y" }),
        series: vec![
            Series::new(
                "measured (back-projected)",
                meas.iter()
                    .map(|m| (m.0, if axis == 0 { m.1 } else { m.2 }))
                    .collect(),
            ),
            Series::new(
                "estimated (Kalman)",
                est.iter()
                    .map(|s| {
                        (
                            s.t,
                            s.sensors[if axis == 0 {
                                port::BALL_X
                            } else {
                                port::BALL_Y
                            }],
                        )
                    })
                    .collect(),
            ),
            Series::new("true", series(&flight, |s| (s.t, s.truth(key)))).dashed(),
        ],
        ..Panel::default()
    };
    let p_y = time_panel("(b) y over time", 1, "truth.ball.y");
    let p_x = time_panel("(c) x over time", 0, "truth.ball.x");
    save(
        &args.out,
        "fig4_5_tracking.png",
        &[
            Panel {
                title: format!("(a) ball on the plane, {}° (top view)", args.inclination),
                x_label: "x (m)".into(),
                y_label: "y (m)".into(),
                series: vec![
                    Series::new("measured (back-projected)", meas_xy),
                    Series::new("estimated (Kalman)", est_xy.clone()),
                    Series::new("true", truth_xy.clone()).dashed(),
                ],
                ..Panel::default()
            },
            p_y,
            p_x,
        ],
        330,
    )?;

    // Fig. 4.6: velocity vectors (scaled 0.1 s) every fifth step on the estimated
    // trajectory. Each arrow is its own two-point series (a thick polyline that turns
    // back on itself draws miter spikes); empty series in between keep every arrow on
    // the same palette colour.
    let mut panels_46 = vec![
        Series::new("estimated trajectory", est_xy.clone()),
        Series::new("true trajectory", truth_xy.clone()).dashed(),
    ];
    for (i, s) in est.iter().enumerate().filter(|(i, _)| i % 5 == 0) {
        let (x, y) = (s.sensors[port::BALL_X], s.sensors[port::BALL_Y]);
        let (vx, vy) = (s.sensors[port::BALL_VX], s.sensors[port::BALL_VY]);
        while panels_46.len() % 8 != 2 {
            panels_46.push(Series::default());
        }
        let label = if i == 0 {
            "estimated velocity x 0.1 s"
        } else {
            ""
        };
        panels_46.push(Series::new(
            label,
            vec![(x, y), (x + 0.1 * vx, y + 0.1 * vy)],
        ));
    }
    save(
        &args.out,
        "fig4_6_velocity.png",
        &[Panel {
            title: "estimated velocity on the estimated trajectory".into(),
            x_label: "x (m)".into(),
            y_label: "y (m)".into(),
            series: panels_46,
            ..Panel::default()
        }],
        520,
    )?;

    // Fig. 4.9: prediction of the perceptual parameters.
    let cross = flight.last().ok_or("empty throw")?;
    let (t_c, x_c) = (cross.t, cross.truth("truth.ball.x"));
    let first = samples
        .iter()
        .find(|s| s.sensors[port::B_TIM] >= 0.0)
        .map(|s| s.t);
    let vlines: Vec<f64> = first.into_iter().collect();
    let pred: Vec<&Sample> = samples.iter().filter(|s| s.t <= t_c + 0.3).collect();
    let ts = |f: &dyn Fn(&Sample) -> f64| pred.iter().map(|s| (s.t, f(s))).collect::<Vec<_>>();
    save(
        &args.out,
        "fig4_9_prediction.png",
        &[
            Panel {
                title: "(a) ball y".into(),
                x_label: "t (s)".into(),
                y_label: "y (m)".into(),
                series: vec![
                    Series::new("estimated", ts(&|s| s.sensors[port::BALL_Y])),
                    Series::new("true", ts(&|s| s.truth("truth.ball.y"))).dashed(),
                ],
                vlines: vlines.clone(),
                ..Panel::default()
            },
            Panel {
                title: "(b) hitting point x_hp".into(),
                x_label: "t (s)".into(),
                y_label: "x_hp (m)".into(),
                series: vec![
                    Series::new("x_hp", ts(&|s| s.sensors[port::X_HP])),
                    Series::new("true crossing", vec![(0.0, x_c), (t_c + 0.3, x_c)]).dashed(),
                ],
                vlines: vlines.clone(),
                ..Panel::default()
            },
            Panel {
                title: "(c) b_reachable".into(),
                x_label: "t (s)".into(),
                y_label: "b_reachable".into(),
                series: vec![Series::new(
                    "b_reachable",
                    ts(&|s| s.sensors[port::B_REACHABLE]),
                )],
                vlines: vlines.clone(),
                y_range: Some((-1.2, 1.2)),
                hlines: Vec::new(),
            },
            Panel {
                title: "(d) time-to-impact b_tim".into(),
                x_label: "t (s)".into(),
                y_label: "b_tim (s)".into(),
                series: vec![
                    Series::new("b_tim", ts(&|s| s.sensors[port::B_TIM])),
                    Series::new(
                        "true",
                        pred.iter()
                            .filter(|s| s.t <= t_c && first.is_some_and(|f| s.t >= f))
                            .map(|s| (s.t, t_c - s.t))
                            .collect(),
                    )
                    .dashed(),
                ],
                vlines,
                ..Panel::default()
            },
        ],
        220,
    )?;

    // Fig. 4.17: several consecutive hits by the scripted hitter.
    let mut w = world(Some("side"), args.seed, args.inclination)?;
    let p = play(&mut w, DT, 14.0, true).map_err(|e| e.to_string())?;
    let hits: Vec<f64> = p.hits().map(|e| e.t).collect();
    let ball = series(&p.samples, |s| {
        (s.truth("truth.ball.x"), s.truth("truth.ball.y"))
    });
    let racket = series(&p.samples, |s| {
        (s.sensors[port::RACKET_X], s.sensors[port::RACKET_Y])
    });
    save(
        &args.out,
        "fig4_17_hits.png",
        &[
            Panel {
                title: format!(
                    "ball and racket over {} consecutive hits (top view)",
                    hits.len()
                ),
                x_label: "x (m)".into(),
                y_label: "y (m)".into(),
                series: vec![Series::new("ball", ball), Series::new("racket", racket)],
                ..Panel::default()
            },
            Panel {
                title: "x of ball and racket; hits dotted".into(),
                x_label: "t (s)".into(),
                y_label: "x (m)".into(),
                series: vec![
                    Series::new(
                        "ball",
                        series(&p.samples, |s| (s.t, s.truth("truth.ball.x"))),
                    ),
                    Series::new(
                        "racket",
                        series(&p.samples, |s| (s.t, s.sensors[port::RACKET_X])),
                    ),
                    Series::new(
                        "x_hp (0: none)",
                        series(&p.samples, |s| (s.t, s.sensors[port::X_HP])),
                    )
                    .dashed(),
                ],
                vlines: hits.clone(),
                ..Panel::default()
            },
            Panel {
                title: "racket orientation".into(),
                x_label: "t (s)".into(),
                y_label: "phi (deg)".into(),
                series: vec![
                    Series::new(
                        "phi_eef",
                        series(&p.samples, |s| {
                            (s.t, s.sensors[port::RACKET_PHI].to_degrees())
                        }),
                    ),
                    Series::new(
                        "phi_des",
                        series(&p.samples, |s| (s.t, s.sensors[port::PHI_DES].to_degrees())),
                    )
                    .dashed(),
                ],
                vlines: hits,
                ..Panel::default()
            },
        ],
        320,
    )?;
    Ok(())
}

fn main() -> ExitCode {
    match run(&Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}
