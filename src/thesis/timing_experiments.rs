//! The timed-movement experiments of thesis Figs. 3.1–3.8 (sec. 3.1–3.2), shared by
//! `examples/timing_figures.rs` (which draws them) and `tests/it/timing.rs` (which
//! checks them).
//!
//! Every run is one timing system ([`crate::runtime::timing::step`]) integrated at the thesis's step
//! `Δt = 0.02 s` (Table A.2: `a = 3`, `τ = 1 s`, noise 0) from `x = 0`, with a
//! movement time `MT = 3 s`.
//!
//! How the experiments drive what the thesis leaves to the rest of the architecture:
//! - **Gates.** The thesis switches `c_post`/`c_hopf` with a competitive dynamics
//!   (sec. 2.2.2, eq. 2.5). Here they are sigmoided switches in time: `c_hopf` rises
//!   from 0 to 1 along a cubic smoothstep of [`GATE_RAMP`] seconds starting at
//!   [`MOVE_COMMAND`], and falls back the same way when the move ends;
//!   `c_post = 1 − c_hopf`. The movement *starts* (`t_start`) on the first step on
//!   which `c_hopf > ½`, which is also when the oscillator's timer starts.
//! - **End of the move** (the 'move' CoS of sec. 3.3): the timing system's guard
//!   reports arrival (`|x_target − x| < arrive`), or `x` turns back (its velocity
//!   changes sign against the direction of the movement: the half cycle is over),
//!   or `2 MT` have passed. The postural state `x_post` is then `x` at that moment:
//!   the 'fix' EB holds the effector where the movement left it, so the postural
//!   regime never hides a position error.
//! - **Time-to-impact** for the frequency rule (eq. 3.3) is the remaining movement
//!   time `b_tim = MT − (t − t_start)`.
//! - **Perturbations.** Targets change instantaneously at `t_start + 2 MT / 3`, or
//!   linearly from `t_start + MT / 3` to `t_start + 2 MT / 3` (the "gradual" move).
//!   The short perturbation of Fig. 3.1 pulls the oscillator state `(x, y)` radially
//!   30 % toward the cycle's centre at `t_start + MT / 3`.
//! - **Measures.** The arrival (movement) time is the time from `t_start` to the end
//!   of the move; the position error is `|x − x_target|` at that moment. Also
//!   recorded: error and velocity at `t_start + MT`, and the error at the end of the
//!   run, when the effector rests in the postural regime.

use crate::plot::{Panel, Series};
use crate::runtime::timing::{TimeRule, TimingInputs, TimingParams, TimingState, step};

/// Movement time of every experiment, s.
pub const MT: f64 = 3.0;
/// Plan step (Table A.2), s.
pub const DT: f64 = 0.02;
/// Time at which the move command is given, s.
pub const MOVE_COMMAND: f64 = 0.3;
/// Duration of the gate switching ramps, s.
pub const GATE_RAMP: f64 = 0.1;
/// Length of every run, s.
pub const DURATION: f64 = 5.0;
/// Radial factor of the Fig. 3.1 perturbation (0.7: 30 % toward the centre).
pub const KICK_FACTOR: f64 = 0.7;

/// How the movement target evolves, in times relative to `t_start`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Target {
    /// Constant target.
    Fixed(f64),
    /// `from` until `at`, then `to`.
    Jump {
        /// Initial target.
        from: f64,
        /// Target after the jump.
        to: f64,
        /// Time of the jump after `t_start`, s.
        at: f64,
    },
    /// `from` until `start`, linearly to `to` at `end`, then `to`.
    Ramp {
        /// Initial target.
        from: f64,
        /// Final target.
        to: f64,
        /// Start of the ramp after `t_start`, s.
        start: f64,
        /// End of the ramp after `t_start`, s.
        end: f64,
    },
}

impl Target {
    /// Target at `since` seconds after the movement start (before it: the initial one).
    pub fn at(&self, since: f64) -> f64 {
        match *self {
            Target::Fixed(v) => v,
            Target::Jump { from, to, at } => {
                if since < at {
                    from
                } else {
                    to
                }
            }
            Target::Ramp {
                from,
                to,
                start,
                end,
            } => {
                let s = ((since - start) / (end - start)).clamp(0.0, 1.0);
                from + s * (to - from)
            }
        }
    }

    /// The target the movement must finally reach.
    pub fn last(&self) -> f64 {
        match *self {
            Target::Fixed(v) => v,
            Target::Jump { to, .. } | Target::Ramp { to, .. } => to,
        }
    }

    /// Time after `t_start` at which the target stops changing (0 if it never does).
    pub fn settled_at(&self) -> f64 {
        match *self {
            Target::Fixed(_) => 0.0,
            Target::Jump { at, .. } => at,
            Target::Ramp { end, .. } => end,
        }
    }
}

/// One realization: a timing system, a movement-time rule and a target course.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Legend label.
    pub label: String,
    /// Movement-time rule.
    pub rule: TimeRule,
    /// Target course.
    pub target: Target,
    /// Radial perturbation `(time after t_start, factor)`, if any (Fig. 3.1).
    pub kick: Option<(f64, f64)>,
}

/// One figure: an id (`"3.3"`), a title and its realizations.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    /// Thesis figure number, e.g. `"3.3"`.
    pub id: &'static str,
    /// What the figure shows.
    pub title: &'static str,
    /// Realizations; the last one is the perturbed system when there is one.
    pub runs: Vec<RunSpec>,
}

impl Figure {
    /// File stem for the figure, e.g. `fig3_3`.
    pub fn stem(&self) -> String {
        format!("fig{}", self.id.replace('.', "_"))
    }
}

fn run(label: &str, rule: TimeRule, target: Target) -> RunSpec {
    RunSpec {
        label: label.to_owned(),
        rule,
        target,
        kick: None,
    }
}

/// The three realizations of Figs. 3.3–3.8 for one rule: initial, final and
/// perturbed system.
fn three(rule: TimeRule, initial: f64, last: f64, perturbed: Target) -> Vec<RunSpec> {
    vec![
        run(&format!("0 → {initial}"), rule, Target::Fixed(initial)),
        run(&format!("0 → {last}"), rule, Target::Fixed(last)),
        run("perturbed", rule, perturbed),
    ]
}

/// The instantaneous target move at two thirds of the cycle.
pub fn jump(from: f64, to: f64) -> Target {
    Target::Jump {
        from,
        to,
        at: 2.0 * MT / 3.0,
    }
}

/// The gradual target move from one third to two thirds of the cycle.
pub fn ramp(from: f64, to: f64) -> Target {
    Target::Ramp {
        from,
        to,
        start: MT / 3.0,
        end: 2.0 * MT / 3.0,
    }
}

/// Figures 3.1–3.8, in order.
pub fn figures() -> Vec<Figure> {
    use TimeRule::{Coupling, Fixed, Frequency};
    let mut kicked = run("perturbed", Fixed, Target::Fixed(2.0));
    kicked.kick = Some((MT / 3.0, KICK_FACTOR));
    vec![
        Figure {
            id: "3.1",
            title: "Half cycle 0 → 2 in 3 s, and recovery after a short perturbation",
            runs: vec![run("unperturbed", Fixed, Target::Fixed(2.0)), kicked],
        },
        Figure {
            id: "3.2",
            title: "Target moved 2 → 3 at 2/3 of the cycle, no modulation",
            runs: vec![
                run("0 → 2", Fixed, Target::Fixed(2.0)),
                run("perturbed", Fixed, jump(2.0, 3.0)),
            ],
        },
        Figure {
            id: "3.3",
            title: "Frequency rule (3.3): instantaneous move 2 → 3 at 2/3",
            runs: three(Frequency, 2.0, 3.0, jump(2.0, 3.0)),
        },
        Figure {
            id: "3.4",
            title: "Frequency rule (3.3): gradual move 2 → 3 from 1/3",
            runs: three(Frequency, 2.0, 3.0, ramp(2.0, 3.0)),
        },
        Figure {
            id: "3.5",
            title: "Frequency rule (3.3): instantaneous move 3 → 2.5 at 2/3",
            runs: three(Frequency, 2.5, 3.0, jump(3.0, 2.5)),
        },
        Figure {
            id: "3.6",
            title: "Coupling rule (3.6): instantaneous move 2 → 3 at 2/3",
            runs: three(Coupling, 2.0, 3.0, jump(2.0, 3.0)),
        },
        Figure {
            id: "3.7",
            title: "Coupling rule (3.6): gradual move 2 → 3 from 1/3",
            runs: three(Coupling, 2.0, 3.0, ramp(2.0, 3.0)),
        },
        Figure {
            id: "3.8",
            title: "Coupling rule (3.6): instantaneous move 3 → 2.5 at 2/3",
            runs: three(Coupling, 2.5, 3.0, jump(3.0, 2.5)),
        },
    ]
}

/// The figure with thesis number `id` (`"3.1"` … `"3.8"`).
pub fn figure(id: &str) -> Option<Figure> {
    figures().into_iter().find(|f| f.id == id)
}

/// Time courses of one run, sampled every [`DT`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Trace {
    /// Time, s.
    pub t: Vec<f64>,
    /// Timing variable `x`.
    pub x: Vec<f64>,
    /// Auxiliary variable `y`.
    pub y: Vec<f64>,
    /// Velocity `ẋ` (backward difference over one step; 0 at the first sample).
    pub xdot: Vec<f64>,
    /// Half-cycle time in use, s (NaN before the first movement).
    pub half_cycle: Vec<f64>,
    /// Movement target.
    pub target: Vec<f64>,
    /// Oscillatory gate.
    pub c_hopf: Vec<f64>,
    /// Oscillator radius `ρ = |(x − r − x_init, y)|` relative to `|r|` (1 on the cycle).
    pub radius: Vec<f64>,
    /// First time `c_hopf > ½`, s.
    pub t_start: f64,
    /// Time at which the move ended, s (NaN if it never did).
    pub t_end: f64,
    /// `x` when the move ended.
    pub x_end: f64,
}

/// What a run achieved (see the module doc for the definitions).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Outcome {
    /// Movement start, s.
    pub t_start: f64,
    /// Final target.
    pub target: f64,
    /// Movement time: from `t_start` to the end of the move, s.
    pub movement_time: f64,
    /// `|x − target|` when the move ended.
    pub end_error: f64,
    /// `|x − target|` at `t_start + MT`.
    pub error_at_mt: f64,
    /// `ẋ` at `t_start + MT`.
    pub velocity_at_mt: f64,
    /// `|x − target|` at the end of the run.
    pub final_error: f64,
    /// Largest `|ẋ|` during the run.
    pub peak_speed: f64,
}

fn smoothstep(z: f64) -> f64 {
    let z = z.clamp(0.0, 1.0);
    z * z * (3.0 - 2.0 * z)
}

/// Integrate one realization for [`DURATION`] seconds.
pub fn simulate(spec: &RunSpec) -> Trace {
    let params = TimingParams {
        rule: spec.rule,
        ..TimingParams::default()
    };
    let mut s = TimingState::at_rest(0.0);
    let mut tr = Trace {
        t_start: f64::NAN,
        t_end: f64::NAN,
        x_end: f64::NAN,
        ..Trace::default()
    };
    let steps = (DURATION / DT).round() as usize;
    let mut post = s.x;
    let mut kicked = false;
    let mut prev_x = s.x;
    for k in 0..=steps {
        let t = k as f64 * DT;
        let c_hopf = if tr.t_end.is_finite() {
            1.0 - smoothstep((t - tr.t_end) / GATE_RAMP)
        } else {
            smoothstep((t - MOVE_COMMAND) / GATE_RAMP)
        };
        if c_hopf > 0.5 && tr.t_start.is_nan() {
            tr.t_start = t;
        }
        // Time since the movement started (0 before it).
        let since = if tr.t_start.is_finite() {
            t - tr.t_start
        } else {
            0.0
        };
        let target = spec.target.at(since);
        if let Some((at, factor)) = spec.kick
            && !kicked
            && tr.t_start.is_finite()
            && since >= at
        {
            // Short perturbation: pull (x, y) radially toward the cycle's centre.
            let centre = s.x_init + s.radius(target);
            s.x = centre + factor * (s.x - centre);
            s.y *= factor;
            kicked = true;
        }
        let inp = TimingInputs {
            c_post: 1.0 - c_hopf,
            c_hopf,
            c_up: 0.0,
            target,
            current: s.x,
            post,
            half_cycle: MT,
            time_to_impact: MT - since,
            rule_gate: 1.0,
            rule_target: target,
        };
        let r = s.radius(target);
        let xs = s.x - r - s.x_init;
        tr.t.push(t);
        tr.x.push(s.x);
        tr.y.push(s.y);
        tr.xdot.push(if k == 0 { 0.0 } else { (s.x - prev_x) / DT });
        tr.target.push(target);
        tr.c_hopf.push(c_hopf);
        tr.radius
            .push((xs * xs + s.y * s.y).sqrt() / r.abs().max(1e-12));
        prev_x = s.x;

        step(&params, &mut s, &inp, DT, [0.0; 2]);
        tr.half_cycle.push(s.half_cycle);

        // End of the move: guard, half cycle completed, or timeout.
        if tr.t_start.is_finite() && tr.t_end.is_nan() && since > DT {
            let r = s.radius(target);
            // On the first half of the cycle `y = −r sin φ` has the sign of −r;
            // it changes sign when the half cycle is over.
            let half_done = s.y * r.signum() >= 0.0;
            if s.arrived || half_done || since >= 2.0 * MT {
                tr.t_end = t + DT;
                tr.x_end = s.x;
                post = s.x;
            }
        }
    }
    tr
}

/// Measure a run (see the module doc).
pub fn outcome(spec: &RunSpec, tr: &Trace) -> Outcome {
    let goal = spec.target.last();
    let at_mt =
        tr.t.iter()
            .position(|&t| t >= tr.t_start + MT - 1e-9)
            .unwrap_or(tr.t.len() - 1);
    let last = tr.x.len() - 1;
    Outcome {
        t_start: tr.t_start,
        target: goal,
        movement_time: tr.t_end - tr.t_start,
        end_error: (tr.x_end - goal).abs(),
        error_at_mt: (tr.x[at_mt] - goal).abs(),
        velocity_at_mt: tr.xdot[at_mt],
        final_error: (tr.x[last] - goal).abs(),
        peak_speed: tr.xdot.iter().fold(0.0, |m, v| m.max(v.abs())),
    }
}

/// Largest `ẋ` of a trace over `[from, to]` seconds after its `t_start`.
pub fn peak_velocity(tr: &Trace, from: f64, to: f64) -> f64 {
    tr.t.iter()
        .zip(&tr.xdot)
        .filter(|&(&t, _)| t >= tr.t_start + from && t <= tr.t_start + to)
        .fold(f64::NEG_INFINITY, |m, (_, &v)| m.max(v))
}

/// Simulate every run of a figure.
pub fn run_figure(fig: &Figure) -> Vec<(Trace, Outcome)> {
    fig.runs
        .iter()
        .map(|spec| {
            let tr = simulate(spec);
            let o = outcome(spec, &tr);
            (tr, o)
        })
        .collect()
}

fn series(label: &str, t: &[f64], v: &[f64]) -> Series {
    Series::new(label, t.iter().copied().zip(v.iter().copied()).collect())
}

/// The panels of a figure: `T_hcycle`, `x` (with the targets dashed) and `ẋ` over
/// time, as in Figs. 3.3–3.8; for Fig. 3.1 the radius `ρ / r` instead of the
/// (constant) `T_hcycle`, and the phase portrait `(x, y)`.
pub fn panels(fig: &Figure, runs: &[(Trace, Outcome)]) -> Vec<Panel> {
    let mut half = Panel {
        title: format!("Fig. {}: {} — half-cycle time", fig.id, fig.title),
        x_label: "t (s)".into(),
        y_label: "T_hcycle (s)".into(),
        y_range: Some((0.0, 11.0)),
        ..Panel::default()
    };
    let mut pos = Panel {
        title: "position x (targets dashed)".into(),
        x_label: "t (s)".into(),
        y_label: "x".into(),
        ..Panel::default()
    };
    let mut vel = Panel {
        title: "velocity dx/dt".into(),
        x_label: "t (s)".into(),
        y_label: "dx/dt (1/s)".into(),
        ..Panel::default()
    };
    let mut phase = Panel {
        title: "phase portrait (x, y)".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        ..Panel::default()
    };
    for (spec, (tr, _)) in fig.runs.iter().zip(runs) {
        half.series.push(series(&spec.label, &tr.t, &tr.half_cycle));
        pos.series.push(series(&spec.label, &tr.t, &tr.x));
        vel.series.push(series(&spec.label, &tr.t, &tr.xdot));
        phase.series.push(Series::new(
            spec.label.as_str(),
            tr.x.iter().copied().zip(tr.y.iter().copied()).collect(),
        ));
    }
    for (tr, _) in runs {
        pos.series.push(series("", &tr.t, &tr.target).dashed());
    }
    let start = runs.first().map(|(tr, _)| tr.t_start).unwrap_or(0.0);
    for p in [&mut half, &mut pos, &mut vel] {
        p.vlines = vec![start, start + MT];
    }
    if fig.id == "3.1" {
        // T_hcycle is constant here; show how far the state is off the cycle instead.
        let mut radius = Panel {
            title: format!("Fig. {}: {} — radius ρ / r", fig.id, fig.title),
            x_label: "t (s)".into(),
            y_label: "ρ / r".into(),
            vlines: pos.vlines.clone(),
            ..Panel::default()
        };
        for (spec, (tr, _)) in fig.runs.iter().zip(runs) {
            let moving: Vec<(f64, f64)> =
                tr.t.iter()
                    .zip(&tr.radius)
                    .filter(|&(&t, _)| t >= tr.t_start && t <= tr.t_end)
                    .map(|(&t, &r)| (t, r))
                    .collect();
            radius.series.push(Series::new(spec.label.as_str(), moving));
        }
        vec![radius, pos, vel, phase]
    } else {
        vec![half, pos, vel]
    }
}
